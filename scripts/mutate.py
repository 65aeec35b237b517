#!/usr/bin/env python3
"""Mutation harness: damaged copies of real and fixture datasets must never hang or crash roboqc.

roboqc's promise is that a corrupt file is a finding for its episode and the run goes on: never
a hang, a crash, runaway memory or a read outside the dataset. This script checks the first
three at scale. It copies every input (the format crates' test fixtures, the sample LeRobot
dataset and, when `$ROBOQC_REAL_DATA_DIR` is set, each dataset found there) into a temporary
folder, writes `--per-input` mutants of each (a truncation, flipped bytes, a zeroed range, a
huge or tiny length field at an offset that looks like one, a duplicated chunk, or an MP4 box
size of 0/1/7), and runs

    roboqc check MUTANT --format json --no-db --no-progress

on each with a time limit (`--timeout`) and an address-space limit (`--memory-mb`, set with
`resource.setrlimit` before the program starts). Each run is classified:

    report       valid JSON on stdout, exit 0 or 1
    clean-error  exit 2 with a message on stderr
    panic        "this is a bug" in the report, or a Rust panic message
    signal       killed by a signal (a segfault, an abort)
    timeout      still running at the time limit
    memory       an allocation failed under the limit
    unexpected   anything else (exit 1 without a report, exit 2 without a message, ...)

It prints the totals per class and per input family, and the path of every bad case (kept on
disk; good mutants are deleted), and exits 1 when any run was panic, signal, timeout, memory or
unexpected. Mutants are chosen from `--seed` alone, so a run can be repeated exactly.

CI runs it small: `scripts/mutate.py --binary target/debug/roboqc --per-input 3`.
Python 3 standard library only.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
BAD_CLASSES = ("panic", "signal", "timeout", "memory", "unexpected")
CLASSES = ("report", "clean-error") + BAD_CLASSES
DATA_SUFFIXES = (".bag", ".mcap", ".db3", ".hdf5", ".h5")
# Files inside a dataset folder worth damaging (the ones a reader parses).
MUTABLE_SUFFIXES = DATA_SUFFIXES + (".parquet", ".mp4", ".json", ".jsonl", ".yaml", ".tfrecord")
MP4_BOXES = (b"moov", b"mvhd", b"trak", b"tkhd", b"mdia", b"mdhd", b"hdlr", b"minf", b"stbl",
             b"stsd", b"stts", b"stsc", b"stsz", b"stco", b"co64", b"ctts", b"stss", b"udta",
             b"edts", b"elst", b"mdat", b"ftyp", b"free", b"meta")


@dataclass
class Input:
    """One thing `roboqc check` is pointed at: a dataset folder or a single recording file."""

    name: str  # unique, for the report
    family: str
    path: Path  # the pristine copy in the work folder

    def mutable_files(self) -> list[Path]:
        if self.path.is_file():
            return [self.path]
        files = sorted(
            p for p in self.path.rglob("*")
            if p.is_file() and not p.is_symlink()
            and (p.suffix in MUTABLE_SUFFIXES or ".tfrecord" in p.name)
        )
        return files or sorted(p for p in self.path.rglob("*") if p.is_file())


@dataclass
class Outcome:
    input: Input
    mutant: Path
    what: str
    cls: str
    detail: str = ""
    seconds: float = 0.0


@dataclass
class Totals:
    by_class: dict[str, int] = field(default_factory=lambda: {c: 0 for c in CLASSES})
    by_family: dict[str, dict[str, int]] = field(default_factory=dict)


def family_of(path: Path) -> str | None:
    """The format family of a dataset folder or file, or None when it is not one."""
    if path.is_file():
        suffix = path.suffix
        return {".bag": "ros1", ".mcap": "mcap", ".db3": "rosbag2", ".hdf5": "hdf5",
                ".h5": "hdf5"}.get(suffix)
    if (path / "meta" / "info.json").is_file() or (path / "meta_data" / "info.json").is_file():
        return "lerobot"
    if (path / "metadata.yaml").is_file():
        return "rosbag2"
    if (path / "dataset_info.json").is_file() or (path / "features.json").is_file():
        return "rlds"
    return None


def display_name(path: Path, root: Path, prefix: str) -> str:
    """`crates/.../fixtures/v21` for the repository's inputs, `real/<set>/...` for real data."""
    try:
        return str(path.resolve().relative_to(REPO))
    except ValueError:
        return f"{prefix}/{path.relative_to(root.parent)}"


def find_inputs(root: Path, prefix: str) -> list[tuple[str, str, Path]]:
    """Dataset folders and loose recording files under `root` (not inside a found dataset)."""
    found = []
    stack = [root]
    while stack:
        here = stack.pop()
        family = family_of(here)
        if family is not None:
            found.append((display_name(here, root, prefix), family, here))
            continue
        if here.is_dir() and not here.is_symlink():
            for child in sorted(here.iterdir(), reverse=True):
                if child.is_dir() and not child.is_symlink():
                    stack.append(child)
                elif child.is_file() and child.suffix in DATA_SUFFIXES and child.suffix != ".db3":
                    found.append((display_name(child, root, prefix),
                                  family_of(child) or "other", child))
    return sorted(found)


def gather_inputs(work: Path) -> list[Input]:
    sources = [(p, "fixtures") for p in sorted(REPO.glob("crates/formats/*/tests/fixtures"))]
    sources.append((REPO / "examples" / "sample_lerobot", "example"))
    real = os.environ.get("ROBOQC_REAL_DATA_DIR")
    if real and Path(real).is_dir():
        sources += [(p, "real") for p in sorted(Path(real).iterdir()) if p.is_dir()]
    inputs = []
    pristine = work / "pristine"
    for source, prefix in sources:
        for name, family, path in find_inputs(source, prefix):
            target = pristine / f"{len(inputs):03d}_{path.name}"
            if path.is_dir():
                shutil.copytree(path, target, symlinks=True)
            else:
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(path, target)
            inputs.append(Input(name, family, target))
    return inputs


# --- mutations -------------------------------------------------------------------------------

def length_like_offsets(data: bytes, rng: random.Random, limit: int = 4096) -> list[int]:
    """Offsets whose 4 bytes, read LE or BE, are a small positive number: likely a length."""
    if len(data) < 8:
        return []
    size = len(data)
    offsets = []
    for _ in range(limit):
        at = rng.randrange(0, size - 4)
        le = int.from_bytes(data[at:at + 4], "little")
        be = int.from_bytes(data[at:at + 4], "big")
        if 0 < le < size or 0 < be < size:
            offsets.append(at)
            if len(offsets) >= 32:
                break
    return offsets


def mutate(data: bytes, rng: random.Random, suffix: str) -> tuple[bytes, str]:
    """One random mutation of `data`, and a short description of it."""
    size = len(data)
    if size == 0:
        return b"\x00" * rng.randrange(1, 64), "filled an empty file"
    kinds = ["truncate", "flip", "zero", "huge-length", "duplicate"]
    if suffix == ".mp4":
        kinds += ["mp4-box", "mp4-box"]
    if suffix in (".json", ".jsonl", ".yaml"):
        kinds += ["huge-number"]
    kind = rng.choice(kinds)
    buf = bytearray(data)
    if kind == "truncate":
        at = rng.randrange(0, size)
        return bytes(buf[:at]), f"truncated to {at} of {size} bytes"
    if kind == "flip":
        count = rng.choice((1, 1, 2, 4, 16))
        spots = sorted(rng.randrange(0, size) for _ in range(count))
        for at in spots:
            buf[at] ^= rng.randrange(1, 256)
        return bytes(buf), f"flipped {count} byte(s) at {spots[:4]}"
    if kind == "zero":
        at = rng.randrange(0, size)
        length = min(size - at, rng.choice((4, 16, 256, 4096)))
        buf[at:at + length] = b"\x00" * length
        return bytes(buf), f"zeroed {length} bytes at {at}"
    if kind == "huge-length":
        offsets = length_like_offsets(data, rng)
        at = rng.choice(offsets) if offsets else rng.randrange(0, max(1, size - 4))
        value = rng.choice((0xFFFFFFFF, 0x7FFFFFFF, 0x80000000, 0x10000000, 0xFFFFFFF0, 0, 1))
        order = rng.choice(("little", "big"))
        buf[at:at + 4] = value.to_bytes(4, order)[: max(0, min(4, size - at))]
        return bytes(buf[:size]), f"length {value:#x} ({order}) at {at}"
    if kind == "duplicate":
        at = rng.randrange(0, size)
        length = min(size - at, rng.choice((8, 64, 1024, 65536)))
        chunk = buf[at:at + length]
        into = rng.randrange(0, size)
        return bytes(buf[:into] + chunk + buf[into:]), f"duplicated {length} bytes from {at} at {into}"
    if kind == "mp4-box":
        spots = [i - 4 for box in MP4_BOXES for i in find_all(data, box) if i >= 4]
        if spots:
            at = rng.choice(spots)
            value = rng.choice((0, 1, 7, 0xFFFFFFFF, 0x7FFFFFFF))
            buf[at:at + 4] = value.to_bytes(4, "big")
            return bytes(buf), f"box {bytes(data[at + 4:at + 8])!r} size {value:#x} at {at}"
        return bytes(buf[: size // 2]), f"truncated to {size // 2} (no box found)"
    # huge-number: replace a digit run in a text file with a huge value
    digits = [i for i in range(size) if chr(buf[i]).isdigit()]
    if not digits:
        return bytes(buf[: size // 2]), f"truncated to {size // 2}"
    at = rng.choice(digits)
    end = at
    while end < size and chr(buf[end]).isdigit():
        end += 1
    value = rng.choice((b"4294967296", b"18446744073709551615", b"2147483648", b"999999999999",
                        b"-1", b"0"))
    return bytes(buf[:at] + value + buf[end:]), f"number at {at} set to {value.decode()}"


def find_all(data: bytes, needle: bytes, cap: int = 64) -> list[int]:
    out, at = [], data.find(needle)
    while at >= 0 and len(out) < cap:
        out.append(at)
        at = data.find(needle, at + 1)
    return out


def write_mutant(inp: Input, index: int, seed: int, mutants: Path) -> tuple[Path, str]:
    rng = random.Random(f"{seed}:{inp.name}:{index}")
    target = mutants / f"{inp.path.name}.m{index:03d}"
    victim = rng.choice(inp.mutable_files())
    data = victim.read_bytes()
    mutated, what = mutate(data, rng, victim.suffix)
    if inp.path.is_file():
        target = target.with_name(f"{inp.path.stem}.m{index:03d}{inp.path.suffix}")
        target.write_bytes(mutated)
        return target, what
    # A folder: hard links to the pristine copy (roboqc never writes into a dataset), and a
    # fresh file for the one mutated.
    shutil.copytree(inp.path, target, symlinks=True, copy_function=os.link)
    mutated_path = target / victim.relative_to(inp.path)
    mutated_path.unlink()
    mutated_path.write_bytes(mutated)
    return target, f"{victim.relative_to(inp.path)}: {what}"


# --- running ---------------------------------------------------------------------------------

def limit_memory(megabytes: int):
    def apply() -> None:
        limit = megabytes * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

    return apply


def classify(rc: int | None, stdout: str, stderr: str) -> tuple[str, str]:
    memory_words = ("memory allocation of", "out of memory", "Cannot allocate memory",
                    "capacity overflow")
    if rc is None:
        return "timeout", ""
    tail = stderr.strip().splitlines()[-3:] if stderr.strip() else []
    if any(word in stderr for word in memory_words):
        return "memory", " | ".join(tail)
    if "panicked at" in stderr:
        line = next((l for l in stderr.splitlines() if "panicked at" in l), "")
        return "panic", line + " " + " | ".join(tail)
    if "this is a bug" in stdout:
        at = stdout.find("this is a bug")
        return "panic", stdout[max(0, at - 200):at + 200].replace("\n", " ")
    if rc < 0:
        return "signal", f"signal {-rc} " + " | ".join(tail)
    if rc in (0, 1):
        try:
            json.loads(stdout)
        except ValueError:
            return "unexpected", f"exit {rc} without a JSON report: " + " | ".join(tail)
        return "report", ""
    if rc == 2 and stderr.strip():
        return "clean-error", tail[0] if tail else ""
    return "unexpected", f"exit {rc}: " + " | ".join(tail)


def run_one(binary: Path, mutant: Path, timeout: float, memory_mb: int) -> tuple[str, str, float]:
    start = time.monotonic()
    env = dict(os.environ, NO_COLOR="1", RUST_BACKTRACE="0")
    env.pop("ROBOQC_SPEC", None)
    env.pop("ROBOQC_DB", None)
    proc = subprocess.Popen(
        [str(binary), "check", str(mutant), "--format", "json", "--no-db", "--no-progress"],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        preexec_fn=limit_memory(memory_mb), start_new_session=True, env=env,
        cwd=mutant.parent,
    )
    try:
        out, err = proc.communicate(timeout=timeout)
        rc: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        rc = None
    else:
        # HDF5 worker processes share the session; none may outlive the run.
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    cls, detail = classify(rc, out.decode("utf-8", "replace"), err.decode("utf-8", "replace"))
    return cls, detail, time.monotonic() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--binary", type=Path, default=REPO / "target" / "debug" / "roboqc",
                        help="the roboqc binary (debug or release); default target/debug/roboqc")
    parser.add_argument("--per-input", type=int, default=10, help="mutants per input (10)")
    parser.add_argument("--seed", type=int, default=1, help="seed; the same seed, the same mutants")
    parser.add_argument("--timeout", type=float, default=60.0,
                        help="seconds per run (60; or 3 times the intact input's time, if longer)")
    parser.add_argument("--memory-mb", type=int, default=2048,
                        help="address-space limit per run, MiB (2048)")
    parser.add_argument("--jobs", type=int, default=1, help="runs at once (1)")
    parser.add_argument("--only", default="", help="only inputs whose name contains this")
    parser.add_argument("--work-dir", type=Path, help="where to write mutants (default: a new temp dir)")
    args = parser.parse_args()

    binary = args.binary.resolve()
    if not binary.is_file():
        print(f"error: no roboqc binary at {binary}\nhint: cargo build -p roboqc", file=sys.stderr)
        return 2
    work = Path(tempfile.mkdtemp(prefix="roboqc-mutate-", dir=args.work_dir))
    mutants = work / "mutants"
    mutants.mkdir()
    inputs = [i for i in gather_inputs(work) if args.only in i.name]
    print(f"{len(inputs)} inputs, {args.per_input} mutants each, seed {args.seed}, "
          f"timeout {args.timeout:g} s, memory {args.memory_mb} MiB, work dir {work}",
          file=sys.stderr)

    # Each pristine input is run once first: a mutant may take longer than `--timeout` only
    # when its intact original already does (a big real set in a debug build), up to 3 times
    # the original's time. An original that does not give a report is said, not counted.
    limits: dict[str, float] = {}
    for inp in inputs:
        cls, detail, seconds = run_one(binary, inp.path, max(args.timeout, 600.0), args.memory_mb)
        limits[inp.name] = max(args.timeout, 3 * seconds)
        if cls not in ("report", "clean-error"):
            print(f"note: the intact {inp.name} is {cls} already: {detail[:200]}", file=sys.stderr)

    jobs = [(inp, index) for inp in inputs for index in range(args.per_input)]
    totals = Totals()
    bad: list[Outcome] = []

    def one(job: tuple[Input, int]) -> Outcome:
        inp, index = job
        mutant, what = write_mutant(inp, index, args.seed, mutants)
        cls, detail, seconds = run_one(binary, mutant, limits[inp.name], args.memory_mb)
        return Outcome(inp, mutant, what, cls, detail, seconds)

    done = 0
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for outcome in pool.map(one, jobs):
            done += 1
            totals.by_class[outcome.cls] += 1
            family = totals.by_family.setdefault(outcome.input.family, {c: 0 for c in CLASSES})
            family[outcome.cls] += 1
            if outcome.cls in BAD_CLASSES:
                bad.append(outcome)
                print(f"[{done}/{len(jobs)}] {outcome.cls}: {outcome.mutant} ({outcome.what}) "
                      f"{outcome.detail[:300]}", file=sys.stderr, flush=True)
            else:
                if outcome.mutant.is_dir():
                    shutil.rmtree(outcome.mutant, ignore_errors=True)
                else:
                    outcome.mutant.unlink(missing_ok=True)
                if done % 50 == 0:
                    print(f"[{done}/{len(jobs)}] ...", file=sys.stderr, flush=True)

    width = max(len(c) for c in CLASSES)
    print(f"mutants: {len(jobs)} (seed {args.seed})")
    print(f"{'family':<10} " + " ".join(f"{c:>{width}}" for c in CLASSES))
    for family, counts in sorted(totals.by_family.items()):
        print(f"{family:<10} " + " ".join(f"{counts[c]:>{width}}" for c in CLASSES))
    print(f"{'total':<10} " + " ".join(f"{totals.by_class[c]:>{width}}" for c in CLASSES))
    for outcome in bad:
        print(f"{outcome.cls}: {outcome.mutant}  [{outcome.input.name}; {outcome.what}; "
              f"{outcome.seconds:.1f} s] {outcome.detail[:500]}")
    if not bad:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
