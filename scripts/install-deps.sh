#!/usr/bin/env bash
# Installs the Debian packages roboqc needs to build, (with --tests) the PostgreSQL server the
# store tests run against and the headless Chromium the HTML report is opened in, (with --tools) the lint tools the test script runs (cargo-machete,
# cargo-deny), and (with --python) a small Python venv with the ecosystem writers used to
# regenerate fixtures and sample data.
# Safe to run again: apt and pip are no-ops when everything is present.
set -euo pipefail
SUDO=""
if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
PACKAGES=(pkg-config libhdf5-dev build-essential libavcodec-dev libavformat-dev libavutil-dev libswscale-dev libclang-dev)
for arg in "$@"; do
  if [ "$arg" = "--tests" ]; then PACKAGES+=(postgresql chromium chromium-driver); fi
done
missing=()
for p in "${PACKAGES[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing Debian packages: ${missing[*]}" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
if ! command -v cargo >/dev/null 2>&1; then
  echo "error: cargo not found; install Rust (https://rustup.rs) first" >&2
  exit 2
fi
if [[ " $* " == *" --tools "* ]]; then
  # The lint tools scripts/test.sh runs, built from crates.io once (versions that build on the
  # machine's Rust 1.95; cargo-machete 0.10 needs a newer one).
  command -v cargo-machete >/dev/null 2>&1 || cargo install --locked --quiet cargo-machete --version '~0.9'
  command -v cargo-deny >/dev/null 2>&1 || cargo install --locked --quiet cargo-deny
fi
if [[ " $* " == *" --python "* ]]; then
  VENV="${ROBOQC_VENV:-$HOME/.cache/roboqc-venv}"
  [ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
  # The ecosystem writers the fixture generators use (scripts/make_*.py).
  "$VENV/bin/pip" install -q numpy pyarrow h5py pandas rosbags mcap mcap-ros2-support tfrecord protobuf pillow
  command -v ffmpeg >/dev/null 2>&1 || { $SUDO apt-get update -qq; DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends ffmpeg >/dev/null; }
  echo "python venv ready: $VENV" >&2
fi
