#!/usr/bin/env python3
"""The NumPy/h5py baseline of bench/hdf5.sh: what a careful Python script does with the same
robomimic file, on 2 worker processes (h5py, like roboqc, holds one global lock per process).

    baseline_hdf5.py FILE [--workers 2]

Each worker opens the file once and, per demo, reads every numeric dataset roboqc reads
(`actions`, `rewards`, `dones`, `states`, `obs/*` except images; never `next_obs/*` or
pixels) and computes per column: the non-finite count, minimum, maximum and the largest
absolute step (the numbers roboqc's finite, range and jump checks start from). It prints one
line: demos, seconds, demos/s.
"""
import argparse
import multiprocessing as mp
import time

import h5py
import numpy as np

_FILE = None


def _open(path):
    global _FILE
    _FILE = h5py.File(path, "r")


def _numeric(group, prefix=""):
    """The group's numeric datasets, images left out (uint8 [T, H, W, C]), one lookup each."""
    for key, dataset in group.items():
        if isinstance(dataset, h5py.Dataset) and not (dataset.dtype == np.uint8 and dataset.ndim == 4):
            yield prefix + key, dataset


def _demo(name):
    demo = _FILE["data"][name]
    datasets = [d for key, d in _numeric(demo) if key in ("actions", "rewards", "dones", "states")]
    obs = demo.get("obs")
    if obs is not None:
        datasets.extend(d for _, d in _numeric(obs, "obs/"))
    total = 0.0
    for dataset in datasets:
        values = np.asarray(dataset[()], dtype=np.float64)
        values = values.reshape(values.shape[0], -1) if values.ndim > 1 else values[:, None]
        if values.shape[0] == 0:
            continue
        finite = np.isfinite(values)
        if finite.all():
            low, high = values.min(axis=0), values.max(axis=0)
        else:
            total += float((~finite).sum())
            masked = np.where(finite, values, np.nan)
            low, high = np.nanmin(masked, axis=0), np.nanmax(masked, axis=0)
        step = np.abs(np.diff(values, axis=0)).max(axis=0) if values.shape[0] > 1 else 0.0
        total += float(np.nansum(high - low) + np.nansum(step))
    return total


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    started = time.perf_counter()
    with h5py.File(args.file, "r") as f:
        names = sorted(f["data"].keys(), key=lambda n: int(n.split("_")[1]))
    with mp.Pool(args.workers, initializer=_open, initargs=(args.file,)) as pool:
        checksum = sum(pool.imap_unordered(_demo, names, chunksize=16))
    secs = time.perf_counter() - started
    print(f"baseline numpy/h5py x{args.workers}: {len(names)} demos, {secs:.3f} s, "
          f"{len(names) / secs:.0f} demos/s (checksum {checksum:.6e})")


if __name__ == "__main__":
    main()
