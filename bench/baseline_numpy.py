#!/usr/bin/env python3
"""NumPy baseline for roboqc's numeric checks on a LeRobot v2.1 dataset.

This is "the usual way" a Python user would write these checks: per episode
parquet, read with pyarrow, columns to numpy, vectorised numpy per check.
roboqc's Rust checks are benchmarked against it (see bench/run.sh).

Checks per episode (state and action columns, names from meta/info.json):
  * non-finite values per column (count, first row)
  * out of range vs fixed limits: +-3.0 rad joints, [0, 0.08] gripper (count, first row)
  * timestamps: non-monotonic steps, residual vs nominal grid (median period,
    max |residual|), gaps > 1.5 x period
  * frame_index duplicates and missing values
  * jerk: Savitzky-Golay 3rd derivative (window 9, polyorder 3, delta 1/fps;
    scipy.signal.savgol_filter if available, else the same SG weights via a
    sliding window) per joint; max |jerk| and spike windows |jerk| > 10 x median
  * idle: speed = |diff(state)| * fps < 1e-3 rad/s for >= 1 s (leading/trailing/middle)
  * gripper actuated: range of the gripper column > 0.005
  * saturation: runs >= 0.5 s within 1e-6 of the column min/max when that
    extreme is at (or beyond) a limit

Usage:
    python bench/baseline_numpy.py DATASET_DIR [--verbose] [--warm]

Always prints one final line:
    baseline: N episodes, X MB, T s, E episodes/s, M MB/s
(MB = total parquet bytes / 1e6; T covers reading + checking, not the warm-up).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

try:  # optional
    from scipy.signal import savgol_filter  # type: ignore
except Exception:  # pragma: no cover - scipy is not a requirement
    savgol_filter = None

JOINT_LIMITS = (-3.0, 3.0)
GRIPPER_LIMITS = (0.0, 0.08)
SG_WINDOW, SG_ORDER = 9, 3
IDLE_SPEED = 1e-3  # rad/s
IDLE_MIN_S = 1.0
SPIKE_FACTOR = 10.0
GRIPPER_MIN_RANGE = 0.005
SAT_MIN_S = 0.5
SAT_TOL = 1e-6
VECTOR_COLUMNS = ("observation.state", "action")


def sg_deriv_weights(window: int, order: int, deriv: int, delta: float) -> np.ndarray:
    """Savitzky-Golay correlation weights for the centre point of a window."""
    half = window // 2
    x = np.arange(-half, half + 1, dtype=np.float64)
    a = np.vander(x, order + 1, increasing=True)  # (window, order+1)
    return np.linalg.pinv(a)[deriv] * math.factorial(deriv) / delta**deriv


def jerk(x: np.ndarray, fps: float, weights: np.ndarray) -> np.ndarray:
    """3rd derivative along axis 0 of x (n, d).  Matches savgol_filter(mode='interp'):
    with polyorder 3 the edge-window fit has a constant 3rd derivative, i.e. the
    nearest valid value."""
    n = x.shape[0]
    if n < SG_WINDOW:
        return np.full_like(x, np.nan, dtype=np.float64)
    if savgol_filter is not None:
        return savgol_filter(x, SG_WINDOW, SG_ORDER, deriv=3, delta=1.0 / fps, axis=0)
    win = np.lib.stride_tricks.sliding_window_view(x.astype(np.float64), SG_WINDOW, axis=0)
    valid = win @ weights  # (n - window + 1, d)
    half = SG_WINDOW // 2
    return np.concatenate([np.repeat(valid[:1], half, 0), valid, np.repeat(valid[-1:], half, 0)])


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) of True runs in a 1-D bool array."""
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def first_or_none(mask: np.ndarray):
    i = int(np.argmax(mask)) if mask.size else 0
    return i if mask.size and mask[i] else None


def column_limits(names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([GRIPPER_LIMITS[0] if "gripper" in n else JOINT_LIMITS[0] for n in names])
    hi = np.array([GRIPPER_LIMITS[1] if "gripper" in n else JOINT_LIMITS[1] for n in names])
    return lo, hi


def check_vector(x: np.ndarray, names: list[str], lo: np.ndarray, hi: np.ndarray,
                 fps: float, w: np.ndarray) -> dict:
    res: dict = {}
    finite = np.isfinite(x)
    bad = ~finite
    nf = bad.sum(0)
    res["non_finite"] = {names[j]: {"count": int(nf[j]), "first": int(np.argmax(bad[:, j]))}
                         for j in np.flatnonzero(nf)}
    oor = (x < lo) | (x > hi)  # NaN compares False
    no = oor.sum(0)
    res["out_of_range"] = {names[j]: {"count": int(no[j]), "first": int(np.argmax(oor[:, j]))}
                           for j in np.flatnonzero(no)}

    # jerk per joint (non-gripper columns)
    joints = [j for j, n in enumerate(names) if "gripper" not in n]
    jk = np.abs(jerk(x[:, joints], fps, w))
    spikes = {}
    with np.errstate(invalid="ignore"):
        if np.isfinite(jk).any():
            has_nan = np.isnan(jk).any()
            # np.nanmedian on small arrays goes through numpy.ma (slow); only use it if needed
            med = np.nanmedian(jk, axis=0) if has_nan else np.median(jk, axis=0)
            mx = np.nanmax(jk, axis=0) if has_nan else jk.max(axis=0)
            for c, j in enumerate(joints):
                s, e = runs(jk[:, c] > SPIKE_FACTOR * med[c])
                if len(s):
                    spikes[names[j]] = [[int(a), int(b)] for a, b in zip(s, e)]
            res["max_jerk"] = {names[j]: float(mx[c]) for c, j in enumerate(joints)}
    res["jerk_spikes"] = spikes

    # saturation: flat run at the column extreme when the extreme is at/beyond a limit
    sat = {}
    min_len = int(round(SAT_MIN_S * fps))
    with np.errstate(invalid="ignore"):
        cmin, cmax = np.nanmin(x, 0), np.nanmax(x, 0)
    for j in range(x.shape[1]):
        for ext, at_limit in ((cmax[j], cmax[j] >= hi[j] - SAT_TOL), (cmin[j], cmin[j] <= lo[j] + SAT_TOL)):
            if not at_limit:
                continue
            s, e = runs(np.abs(x[:, j] - ext) <= SAT_TOL)
            long = (e - s) >= min_len
            if long.any():
                sat.setdefault(names[j], []).extend(
                    [[int(a), int(b), float(ext)] for a, b in zip(s[long], e[long])])
    res["saturation"] = sat
    return res


def check_episode(path: Path, names: list[str], lo, hi, fps: float, w: np.ndarray) -> dict:
    t = pq.read_table(path, columns=list(VECTOR_COLUMNS) + ["timestamp", "frame_index"])
    n = t.num_rows
    out: dict = {"rows": n}
    cols = {}
    for c in VECTOR_COLUMNS:
        arr = t.column(c).combine_chunks()
        cols[c] = arr.values.to_numpy(zero_copy_only=False).reshape(n, -1)
        out[c] = check_vector(cols[c], names, lo, hi, fps, w)

    # timestamps
    ts = t.column("timestamp").to_numpy().astype(np.float64)
    dt = np.diff(ts)
    period = float(np.median(dt)) if dt.size else 1.0 / fps
    tsr: dict = {"non_monotonic": int((dt <= 0).sum()), "period": period}
    if period > 0:
        k = np.round((ts - ts[0]) / period)
        r = ts - ts[0] - k * period
        r -= np.median(r)
        tsr["max_residual"] = float(np.abs(r).max())
        g = dt > 1.5 * period
        tsr["gaps"] = int(g.sum())
        tsr["first_gap"] = first_or_none(g)
    out["timestamp"] = tsr

    # frame_index
    fi = t.column("frame_index").to_numpy()
    u = np.unique(fi)
    out["frame_index"] = {"duplicates": int(n - u.size),
                          "missing": int(u[-1] - u[0] + 1 - u.size) if n else 0}

    # idle segments on state speed
    st = cols["observation.state"]
    speed = np.linalg.norm(np.diff(st.astype(np.float64), axis=0), axis=1) * fps
    s, e = runs(speed < IDLE_SPEED)  # NaN speed is not idle
    keep = (e - s) >= int(round(IDLE_MIN_S * fps))
    idle = []
    for a, b in zip(s[keep], e[keep]):
        kind = "leading" if a == 0 else ("trailing" if b == speed.size else "middle")
        idle.append({"kind": kind, "start": int(a), "end": int(b) + 1,  # rows
                     "secs": float((b - a) / fps)})
    out["idle"] = idle

    # gripper
    gj = [j for j, nm in enumerate(names) if "gripper" in nm]
    if gj:
        g = st[:, gj[0]]
        with np.errstate(invalid="ignore"):
            rng = float(np.nanmax(g) - np.nanmin(g)) if np.isfinite(g).any() else 0.0
        out["gripper"] = {"range": rng, "actuated": bool(rng > GRIPPER_MIN_RANGE)}
    return out


def summarize(ep: str, r: dict) -> list[str]:
    """Only the findings, one per line."""
    f = []
    for c in VECTOR_COLUMNS:
        v = r[c]
        for k, d in v["non_finite"].items():
            f.append(f"{c}.{k}: {d['count']} non-finite from row {d['first']}")
        for k, d in v["out_of_range"].items():
            f.append(f"{c}.{k}: {d['count']} out of range from row {d['first']}")
        for k, s in v["jerk_spikes"].items():
            f.append(f"{c}.{k}: jerk spikes at rows {s}")
        for k, s in v["saturation"].items():
            f.append(f"{c}.{k}: saturated {s}")
    ts = r["timestamp"]
    if ts["non_monotonic"] or ts.get("gaps") or ts.get("max_residual", 0) > 1e-3:
        f.append(f"timestamp: {ts}")
    if r["frame_index"]["duplicates"] or r["frame_index"]["missing"]:
        f.append(f"frame_index: {r['frame_index']}")
    for i in r["idle"]:
        f.append(f"idle: {i}")
    if "gripper" in r and not r["gripper"]["actuated"]:
        f.append(f"gripper not actuated (range {r['gripper']['range']:.3g})")
    return [f"{ep}: rows={r['rows']}"] + ["    " + x for x in f]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="NumPy baseline of roboqc numeric checks")
    ap.add_argument("dataset", type=Path)
    ap.add_argument("--verbose", action="store_true", help="print per-episode findings")
    ap.add_argument("--json", action="store_true", help="with --verbose: full per-episode JSON")
    ap.add_argument("--warm", action="store_true", help="read every file once before timing")
    args = ap.parse_args(argv)

    info = json.loads((args.dataset / "meta" / "info.json").read_text())
    fps = float(info["fps"])
    names = info["features"]["observation.state"]["names"]
    while isinstance(names, dict):  # {"motors": [...]} style
        names = next(iter(names.values()))
    while names and isinstance(names[0], list):  # [[...]] style
        names = names[0]
    lo, hi = column_limits(names)
    w = sg_deriv_weights(SG_WINDOW, SG_ORDER, 3, 1.0 / fps)
    files = sorted((args.dataset / "data").glob("chunk-*/episode_*.parquet"))
    total_bytes = sum(p.stat().st_size for p in files)
    if args.warm:
        for p in files:
            pq.read_table(p)

    t0 = time.perf_counter()
    results = {}
    for p in files:
        results[p.stem] = check_episode(p, names, lo, hi, fps, w)
    elapsed = time.perf_counter() - t0

    if args.verbose:
        for ep, r in results.items():
            if args.json:
                print(json.dumps({"episode": ep, **r}))
            else:
                print("\n".join(summarize(ep, r)))
    n, mb = len(files), total_bytes / 1e6
    print(f"baseline: {n} episodes, {mb:.2f} MB, {elapsed:.3f} s, "
          f"{n / elapsed:.1f} episodes/s, {mb / elapsed:.2f} MB/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
