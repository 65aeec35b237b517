#!/usr/bin/env bash
# The whole test suite, exactly as CI runs it: formatting, lints, layer rules, every test.
# Real-data tests run when ROBOQC_REAL_DATA_DIR points at a folder of real datasets
# (CI sets it when ../shared/data/real exists); otherwise they print why they skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
echo "== cargo fmt --check" >&2
cargo fmt --all --check
echo "== layer rules (ARCHITECTURE.md)" >&2
python3 scripts/check_layers.py
echo "== cargo clippy -D warnings" >&2
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "== cargo test" >&2
if [ -n "${ROBOQC_REAL_DATA_DIR:-}" ]; then echo "real-data tests on: $ROBOQC_REAL_DATA_DIR" >&2; else echo "real-data tests skipped: ROBOQC_REAL_DATA_DIR is not set" >&2; fi
cargo test --workspace --locked
