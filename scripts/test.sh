#!/usr/bin/env bash
# The whole test suite, exactly as CI runs it: formatting, lints, layer rules, every test.
# Real-data tests run when ROBOQC_REAL_DATA_DIR points at a folder of real datasets
# (CI sets it when ../shared/data/real exists); otherwise they print why they skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --tests
# The store tests run against a real PostgreSQL server too: a throwaway cluster on its own port.
if [ -z "${ROBOQC_TEST_POSTGRES_URL:-}" ]; then
  ROBOQC_TEST_POSTGRES_URL="$(scripts/start-postgres.sh)"
  export ROBOQC_TEST_POSTGRES_URL
  pg_started=1
  trap 'scripts/start-postgres.sh --stop' EXIT
fi
echo "PostgreSQL for the store tests: $ROBOQC_TEST_POSTGRES_URL" >&2
echo "== cargo fmt --check" >&2
cargo fmt --all --check
echo "== layer rules (ARCHITECTURE.md)" >&2
python3 scripts/check_layers.py
echo "== unused dependencies (cargo machete)" >&2
scripts/install-deps.sh --tools
cargo machete
echo "== licences, bans and sources (cargo deny)" >&2
# Advisories need the RustSec database from GitHub, which this network does not reach; the
# other three checks read only Cargo.lock and the registry's manifests.
cargo deny --locked check licenses bans sources
echo "== cargo clippy -D warnings (default features, then none)" >&2
cargo clippy --workspace --all-targets --locked -- -D warnings
cargo clippy --workspace --all-targets --locked --no-default-features -- -D warnings
echo "== cargo doc -D warnings (our crates)" >&2
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet
echo "== cargo test" >&2
# The real-data tests are #[ignore]d (reported as skipped) unless ROBOQC_REAL_DATA_DIR is set.
real=()
if [ -n "${ROBOQC_REAL_DATA_DIR:-}" ]; then
  echo "real-data tests on: $ROBOQC_REAL_DATA_DIR" >&2
  real=(-- --include-ignored)
else
  echo "real-data tests skipped (ignored): ROBOQC_REAL_DATA_DIR is not set" >&2
fi
log="$(mktemp)"
trap 'rm -f "$log"; [ -n "${pg_started:-}" ] && scripts/start-postgres.sh --stop' EXIT
cargo test --workspace --locked "${real[@]}" 2>&1 | tee "$log"
echo "== mutation harness: damaged copies of the fixtures (and real sets) never hang or crash roboqc" >&2
python3 scripts/mutate.py --binary "${CARGO_TARGET_DIR:-target}/debug/roboqc" --per-input 3 --seed 7 --jobs 2 >&2
echo "== --no-default-features (no HDF5, no FFmpeg): the binary builds, the libraries' tests pass" >&2
# The app's own tests assume the default build (they check HDF5 fixtures and decoded video).
cargo build -p roboqc --locked --no-default-features
cargo test --workspace --locked --no-default-features --exclude roboqc "${real[@]}" 2>&1 | tee -a "$log"
# One closing line for the whole suite (cargo prints one per test binary, the last often a
# doc-test run with 0 tests).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i ~ /^passed;?$/) p += $(i-1); if ($i ~ /^failed;?$/) f += $(i-1); if ($i ~ /^ignored;?$/) s += $(i-1) } }
     END { printf "roboqc: %d passed, %d failed, %d skipped\n", p, f, s }' "$log"
