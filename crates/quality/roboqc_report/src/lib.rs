//! The quality report of one `roboqc check` run, and its three renderings: JSON for scripts
//! (versioned: [`SCHEMA_VERSION`], documented in `docs/report-schema.md`), Markdown for CI job
//! summaries, and the terminal view for people (the single most important action first, then a
//! table, then totals).
//!
//! Reports are deterministic: episodes in dataset order, findings in check order, maps sorted.
//! What this crate does not do: run checks or read datasets.

mod markdown;
mod model;
mod shared;
mod terminal;

pub use markdown::render_markdown;
pub use model::{DatasetInfo, Report, SCHEMA_VERSION, Summary, TopAction};
pub use roboqc_findings::EpisodeReport;
pub use shared::SharedFinding;
pub use terminal::render_terminal;
