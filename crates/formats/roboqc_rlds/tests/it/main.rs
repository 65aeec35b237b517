//! Integration tests of the RLDS reader: committed fixtures, plus opt-in real datasets.

#![expect(
    clippy::unwrap_used,
    clippy::float_cmp,
    reason = "tests state expectations with unwrap, and compare values the fixtures wrote exactly"
)]

mod checks;
mod fixtures;
mod hostile;
mod real_data;
