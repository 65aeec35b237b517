#!/bin/sh
# Fills fuzz/corpus/<target>/ with the committed fixtures (the corpus is not committed: it is a
# copy of files that are, and libFuzzer grows it).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
formats="$here/../crates/formats"
put() { target=$1; shift; mkdir -p "$here/corpus/$target"; for file in "$@"; do cp "$file" "$here/corpus/$target/$(echo "$file" | tr / _)"; done; }
cd "$formats"
put mcap $(find roboqc_rosbag/tests/fixtures -name '*.mcap')
put ros1_bag $(find roboqc_rosbag/tests/fixtures -name '*.bag')
put db3 $(find roboqc_rosbag/tests/fixtures -name '*.db3')
put tfrecord $(find roboqc_rlds/tests/fixtures -name '*.tfrecord*')
put mp4_index $(find roboqc_lerobot/tests/fixtures -name '*.mp4')
# lerobot: the selector byte, then the file (0: an episode's parquet, 1: info.json, 2: episodes.jsonl).
mkdir -p "$here/corpus/lerobot"
i=0
for file in roboqc_lerobot/tests/fixtures/v21/data/chunk-000/episode_000000.parquet \
    roboqc_lerobot/tests/fixtures/v21/meta/info.json roboqc_lerobot/tests/fixtures/v21/meta/episodes.jsonl \
    roboqc_lerobot/tests/fixtures/v21/meta/episodes_stats.jsonl roboqc_lerobot/tests/fixtures/v21/meta/tasks.jsonl \
    roboqc_lerobot/tests/fixtures/v30/data/chunk-000/file-000.parquet \
    roboqc_lerobot/tests/fixtures/v30/meta/episodes/chunk-000/file-000.parquet; do
    { printf "\\$(printf '%03o' "$i")"; cat "$file"; } > "$here/corpus/lerobot/seed_$i"
    i=$((i + 1))
done
# msg_definition: a definition, NUL, no message.
mkdir -p "$here/corpus/msg_definition"
printf 'std_msgs/Header header\nstring[] name\nfloat64[] position\n===\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\0' > "$here/corpus/msg_definition/joint_state"
printf 'float64[3] k\nuint8[] data\nEmpty e\n===\nMSG: p/Empty\n\0\0\1\0\0' > "$here/corpus/msg_definition/fixed"
