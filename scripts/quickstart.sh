#!/usr/bin/env bash
# The README's first command: install what is needed, build roboqc, and check the bundled
# sample dataset (12 LeRobot v2.1 episodes, 10 of them with one injected defect each).
# Exit code: roboqc's (1 here, because the sample has failing episodes on purpose).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cargo build --release --locked -p roboqc
# Where cargo put it: ./target unless CARGO_TARGET_DIR says otherwise.
roboqc="${CARGO_TARGET_DIR:-target}/release/roboqc"
echo >&2
echo "+ $roboqc check examples/sample_lerobot" >&2
exec "$roboqc" check examples/sample_lerobot "$@"
