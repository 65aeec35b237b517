//! Every environment variable roboqc reads, in one place.

/// Path of the quality spec to use when `--spec` is not given.
pub const ROBOQC_SPEC: &str = "ROBOQC_SPEC";
/// The quality database (`--db`): a SQLite path or a `postgres://` URL.
pub const ROBOQC_DB: &str = "ROBOQC_DB";
/// Folder of real robot datasets for the opt-in real-data tests (laid out like the workplace's
/// `shared/data/real`). Only tests read it.
pub const ROBOQC_REAL_DATA_DIR: &str = "ROBOQC_REAL_DATA_DIR";
/// Admin URL of a PostgreSQL server for the store tests (`scripts/test.sh` starts one and sets
/// it); without it they test SQLite only and say so. Only tests read it.
pub const ROBOQC_TEST_POSTGRES_URL: &str = "ROBOQC_TEST_POSTGRES_URL";
/// Set to anything to turn colour off (<https://no-color.org>); honoured through `console`.
pub const NO_COLOR: &str = "NO_COLOR";
