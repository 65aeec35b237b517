#!/usr/bin/env bash
# Pixel-path benchmark: per codec, frames/s decoded by roboqc_pixels (every frame, 1 and 2
# threads) beside `ffmpeg -f null` on the same file, and the wall-clock of the pixel checks of a
# 30 s, 3-camera episode sampled as `roboqc check` samples it (`--select P`; then with every
# check, where content-based sync decodes a 6 s window of one camera, and the thumbnail).
# Videos: target/bench-data/pixels/*.mp4, 640x480 30 fps 30 s of noisy testsrc2 (camera-like
# entropy), made on first use with ffmpeg. Delete the folder to regenerate.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=target/bench-data/pixels
mkdir -p "$DATA"
SRC="testsrc2=size=640x480:rate=30:duration=30,noise=alls=12:allf=t"
make() { [ -f "$DATA/$1.mp4" ] || { echo "making $DATA/$1.mp4" >&2; ffmpeg -v error -y -f lavfi -i "$SRC" "${@:2}" -pix_fmt yuv420p "$DATA/$1.mp4"; }; }
make av1 -c:v libsvtav1 -g 2 -crf 30 -preset 8 -svtav1-params loglevel=0
make h264 -c:v libx264 -preset veryfast -crf 23
make hevc -c:v libx265 -preset veryfast -crf 28 -x265-params log-level=error
make mpeg4 -c:v mpeg4 -q:v 5
cargo build --release -q -p roboqc_pixels --example pixel_bench
for codec in av1 h264 hevc mpeg4; do
  file="$DATA/$codec.mp4"
  start=$(date +%s.%N)
  ffmpeg -v error -threads 2 -i "$file" -f null -
  end=$(date +%s.%N)
  echo "$codec: ffmpeg -f null (2 threads): $(echo "$end - $start" | bc -l | cut -c1-5) s, $(echo "900 / ($end - $start)" | bc -l | cut -d. -f1) frames/s"
  target/release/examples/pixel_bench "$file" 3
done
