#!/usr/bin/env bash
# bench/run.sh [N_EPISODES]  (default 1000)
#
# Throughput of roboqc's numeric checks vs. a NumPy baseline and vs. plain `cat`
# on a synthetic LeRobot v2.1 dataset (no videos, no defects, 10 s episodes).
#
#   1. generates target/bench-data/lerobot_N if absent
#      (scripts/make_sample_dataset.py --episodes N --no-videos --no-defects --length-secs 10)
#   2. warms the page cache, then times, one line each:
#        cat       all parquet files > /dev/null
#        baseline  bench/baseline_numpy.py --warm
#        roboqc    "${ROBOQC_BIN:-target/release/roboqc}" check DIR --format json --no-progress --no-db
#        roboqc+db the same, also writing every result to a fresh SQLite quality database
#   3. prints roboqc/numpy and roboqc/cat speed ratios (of the --no-db run)
#
# Env: PYTHON (default /root/.cache/roboqc-venv/bin/python, else python3), ROBOQC_BIN.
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

# cat: warm the cache once, then time
cat "${FILES[@]}" > /dev/null
t0=$(now); cat "${FILES[@]}" > /dev/null; t1=$(now)
CAT_T=$(awk -v a="$t0" -v b="$t1" 'BEGIN{print b-a}')
line cat "$CAT_T"

# NumPy baseline (its own timer, after a warm-up read)
BASE_LINE=$("$PY" bench/baseline_numpy.py "$DIR" --warm | tail -n 1)
echo "$BASE_LINE"
BASE_T=$(echo "$BASE_LINE" | awk -F', ' '{for(i=1;i<=NF;i++) if ($i ~ / s$/ && $i !~ /\//) {sub(/ s$/,"",$i); print $i}}')

# roboqc
if [ -x "$BIN" ]; then
    t0=$(now)
    "$BIN" check "$DIR" --format json --no-progress --no-db > /dev/null || echo "(roboqc exited with $?)" >&2
    t1=$(now)
    RQ_T=$(awk -v a="$t0" -v b="$t1" 'BEGIN{print b-a}')
    line roboqc "$RQ_T"
    # The same with the quality database (a fresh SQLite file: every episode is written).
    DB_DIR=$(mktemp -d)
    t0=$(now)
    "$BIN" check "$DIR" --format json --no-progress --db "$DB_DIR/bench.db" > /dev/null 2>&1 || echo "(roboqc exited with $?)" >&2
    t1=$(now)
    rm -rf "$DB_DIR"
    DB_T=$(awk -v a="$t0" -v b="$t1" 'BEGIN{print b-a}')
    line roboqc+db "$DB_T"
    awk -v r="$RQ_T" -v b="$BASE_T" -v c="$CAT_T" 'BEGIN{
        printf "roboqc speed / numpy speed: %.1fx\n", b/r
        printf "roboqc speed / cat speed:   %.2fx\n", c/r}'
else
    echo "roboqc: not built (cargo build --release)"
fi
