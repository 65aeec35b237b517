#!/usr/bin/env bash
# bench/hdf5.sh [N_DEMOS]  (default 2000)
#
# Throughput of roboqc's HDF5 reading on one robomimic file of N demos with image observations
# (~1.7 GB for 2,000), beside a NumPy/h5py script on 2 worker processes.
#
#   1. generates target/bench-data/robomimic_N.hdf5 if absent (bench/make_robomimic.py, h5py)
#   2. warms the page cache (the whole file, once), then times, one line each:
#        baseline       bench/baseline_hdf5.py --workers 2        (per-demo finite counts,
#                       min/max, largest step over every numeric dataset; images not read)
#        read_all       roboqc_hdf5's example reader, every episode read and summed the same
#                       way: in-process with 1 and 2 threads, and through 1 and 2 worker
#                       processes (the crate-level measurement, needing only roboqc_hdf5)
#        roboqc -j1/-j2 "${ROBOQC_BIN:-target/release/roboqc}" check FILE --no-db --format json
#                       --no-progress $ROBOQC_CHECK_ARGS -j 1 / -j 2   (when that binary exists)
#      every line except the baseline is the median of RUNS runs (default 3), the baseline one run.
#   3. prints each line's wall time, demos/s and speed relative to the baseline (higher is
#      faster), and its CPU time (user + system, worker processes included) with the same ratio.
#
# Env: PYTHON (default /root/.cache/roboqc-venv/bin/python, else python3), ROBOQC_BIN,
#      READ_ALL (default $CARGO_TARGET_DIR or target, then release/examples/read_all; build it
#      with `cargo build --release -p roboqc_hdf5 --example read_all`), RUNS,
#      ROBOQC_CHECK_ARGS (default "--ignore P,T006": numeric checks only; pixels are decoded
#      through FrameSource::Hdf5 and are another benchmark, bench/pixels.sh).
set -euo pipefail

N="${1:-2000}"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="${PYTHON:-/root/.cache/roboqc-venv/bin/python}"
[ -x "$PY" ] || PY="$(command -v python3)"
FILE="target/bench-data/robomimic_${N}.hdf5"
BIN="${ROBOQC_BIN:-target/release/roboqc}"
READ_ALL="${READ_ALL:-${CARGO_TARGET_DIR:-target}/release/examples/read_all}"
RUNS="${RUNS:-3}"
CHECK_ARGS="${ROBOQC_CHECK_ARGS:---ignore P,T006}"

if [ ! -f "$FILE" ]; then
    echo "generating $FILE ($N demos) ..." >&2
    mkdir -p "$(dirname "$FILE")"
    "$PY" bench/make_robomimic.py "$FILE" --demos "$N" >&2
fi
cat "$FILE" > /dev/null
MB=$(( $(stat -c %s "$FILE") / 1000000 ))
echo "file: $FILE, $N demos, $MB MB; $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"

# "WALL CPU": the medians over RUNS runs of "$@" (stdout discarded) of the wall-clock seconds
# and of the CPU seconds (user + system, the worker processes included: /usr/bin/time counts
# the children a process waited for). CPU time says what the work costs when the machine is
# shared; wall time what a user waits.
median() {
    local walls=() cpus=() out
    out=$(mktemp)
    for _ in $(seq "$RUNS"); do
        # roboqc check exits 1 when it finds something: that is a run, not a failure.
        /usr/bin/time -f "%e %U %S" -o "$out" "$@" > /dev/null \
            || { rc=$?; [ "$rc" -eq 1 ] || { echo "failed ($rc): $*" >&2; exit "$rc"; }; }
        read -r wall user sys < <(tail -1 "$out")
        walls+=("$wall")
        cpus+=("$(echo "$user + $sys" | bc -l)")
        echo "  run: ${wall} s wall, ${cpus[-1]} s CPU  ($*)" >&2
    done
    rm -f "$out"
    local mid=$(( (RUNS + 1) / 2 ))
    echo "$(printf '%s\n' "${walls[@]}" | sort -g | sed -n "${mid}p")" \
         "$(printf '%s\n' "${cpus[@]}" | sort -g | sed -n "${mid}p")"
}

line() { # name "wall cpu"
    local wall cpu
    read -r wall cpu <<< "$2"
    printf '%-26s %7.3f s  %6.0f demos/s  %5.2fx baseline   CPU %6.3f s (%5.2fx)\n' "$1" "$wall" \
        "$(echo "$N / $wall" | bc -l)" "$(echo "$BASE / $wall" | bc -l)" \
        "$cpu" "$(echo "$BASE_CPU / $cpu" | bc -l)"
}

read -r BASE BASE_CPU <<< "$(RUNS=1 median "$PY" bench/baseline_hdf5.py "$FILE" --workers 2)"
line "baseline numpy/h5py x2" "$BASE $BASE_CPU"

if [ -x "$READ_ALL" ]; then
    line "read_all in-process x1" "$(median "$READ_ALL" "$FILE" --threads 1)"
    line "read_all in-process x2" "$(median "$READ_ALL" "$FILE" --threads 2)"
    line "read_all workers x1" "$(median "$READ_ALL" "$FILE" --threads 1 --workers)"
    line "read_all workers x2" "$(median "$READ_ALL" "$FILE" --threads 2 --workers)"
else
    echo "read_all: not built ($READ_ALL)"
fi

if [ -x "$BIN" ]; then
    # shellcheck disable=SC2086 # CHECK_ARGS is a list of arguments
    line "roboqc check -j1" "$(median "$BIN" check "$FILE" --no-db --format json --no-progress $CHECK_ARGS -j 1)"
    # shellcheck disable=SC2086
    line "roboqc check -j2" "$(median "$BIN" check "$FILE" --no-db --format json --no-progress $CHECK_ARGS -j 2)"
else
    echo "roboqc: not built ($BIN)"
fi
