#!/usr/bin/env bash
# bench/run.sh [N_EPISODES]  (default 1000)
#
# Throughput of roboqc's numeric checks vs. a NumPy baseline and vs. plain `cat`
# on a synthetic LeRobot v2.1 dataset (no videos, no defects, 10 s episodes).
#
#   1. generates target/bench-data/lerobot_N if absent
#      (scripts/make_sample_dataset.py --episodes N --no-videos --no-defects --length-secs 10)
#   2. warms the page cache, then times, one line each:
#        cat       all parquet files > /dev/null                    (median of RUNS runs)
#        baseline  bench/baseline_numpy.py --warm                   (one run: seconds long)
#        roboqc    "${ROBOQC_BIN:-target/release/roboqc}" check DIR --format json --no-progress --no-db
#                                                                   (median of RUNS runs)
#        roboqc+db the same, also writing every result to a fresh SQLite quality database
#                                                                   (median of RUNS runs)
#   3. prints roboqc/numpy and roboqc/cat speed ratios (of the --no-db medians)
#
# The runs of cat and roboqc alternate, so that a burst of load elsewhere on the machine hits
# both; every run's time is printed on stderr.
#
# Env: PYTHON (default /root/.cache/roboqc-venv/bin/python, else python3), ROBOQC_BIN,
#      RUNS (default 5).
set -euo pipefail

N="${1:-1000}"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PY="${PYTHON:-/root/.cache/roboqc-venv/bin/python}"
[ -x "$PY" ] || PY="$(command -v python3)"
DIR="target/bench-data/lerobot_${N}"
BIN="${ROBOQC_BIN:-target/release/roboqc}"

if [ ! -f "$DIR/meta/info.json" ]; then
    echo "generating $DIR ($N episodes) ..." >&2
    rm -rf "$DIR.tmp"
    mkdir -p "$(dirname "$DIR")"
    "$PY" scripts/make_sample_dataset.py --out "$DIR.tmp" --episodes "$N" \
        --no-videos --no-defects --length-secs 10
    rm -rf "$DIR"
    mv "$DIR.tmp" "$DIR"
fi

mapfile -t FILES < <(find "$DIR/data" -name 'episode_*.parquet' | sort)
NEP=${#FILES[@]}
BYTES=$(cat "${FILES[@]}" | wc -c)
MB=$(awk -v b="$BYTES" 'BEGIN{printf "%.2f", b/1e6}')

now() { date +%s.%N; }
# line NAME SECONDS -> "NAME: N episodes, X MB, T s, E episodes/s, M MB/s"; echoes MB/s on fd 3
line() {
    awk -v n="$1" -v e="$NEP" -v mb="$MB" -v t="$2" 'BEGIN{
        printf "%-10s %d episodes, %s MB, %.3f s, %.1f episodes/s, %.2f MB/s\n", n":", e, mb, t, e/t, mb/t}'
}

echo "dataset: $DIR ($NEP episodes, $MB MB parquet)"

RUNS="${RUNS:-5}"
# seconds COMMAND...: wall time of one run (stdout to /dev/null; a failing exit is reported).
seconds() {
    local t0 t1
    t0=$(now)
    "$@" > /dev/null 2>&1 || echo "($1 exited with $?)" >&2
    t1=$(now)
    awk -v a="$t0" -v b="$t1" 'BEGIN{print b-a}'
}
median() { sort -g | awk '{v[NR]=$1} END{print (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2)}'; }

cat "${FILES[@]}" > /dev/null # warm the page cache

# NumPy baseline (its own timer, after a warm-up read)
BASE_LINE=$("$PY" bench/baseline_numpy.py "$DIR" --warm | tail -n 1)
BASE_T=$(echo "$BASE_LINE" | awk -F', ' '{for(i=1;i<=NF;i++) if ($i ~ / s$/ && $i !~ /\//) {sub(/ s$/,"",$i); print $i}}')

if [ ! -x "$BIN" ]; then
    line cat "$(for _ in $(seq "$RUNS"); do seconds cat "${FILES[@]}"; done | median)"
    echo "$BASE_LINE"
    echo "roboqc: not built (cargo build --release)"
    exit 0
fi
DB_DIR=$(mktemp -d)
trap 'rm -rf "$DB_DIR"' EXIT
CAT_RUNS=() RQ_RUNS=() DB_RUNS=()
for run in $(seq "$RUNS"); do
    CAT_RUNS+=("$(seconds cat "${FILES[@]}")")
    RQ_RUNS+=("$(seconds "$BIN" check "$DIR" --format json --no-progress --no-db)")
    # The same with the quality database (a fresh SQLite file: every episode is written).
    DB_RUNS+=("$(seconds "$BIN" check "$DIR" --format json --no-progress --db "$DB_DIR/bench$run.db")")
done
echo "runs (s): cat ${CAT_RUNS[*]}; roboqc ${RQ_RUNS[*]}; roboqc+db ${DB_RUNS[*]}" >&2
CAT_T=$(printf '%s\n' "${CAT_RUNS[@]}" | median)
RQ_T=$(printf '%s\n' "${RQ_RUNS[@]}" | median)
DB_T=$(printf '%s\n' "${DB_RUNS[@]}" | median)
line cat "$CAT_T"
echo "$BASE_LINE"
line roboqc "$RQ_T"
line roboqc+db "$DB_T"
awk -v r="$RQ_T" -v b="$BASE_T" -v c="$CAT_T" -v n="$RUNS" 'BEGIN{
    printf "roboqc speed / numpy speed: %.1fx\n", b/r
    printf "roboqc speed / cat speed:   %.2fx  (medians of %d runs)\n", c/r, n}'
