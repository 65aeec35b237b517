//! The quality report of one `roboqc check` run, and its renderings: JSON for scripts
//! (versioned: [`SCHEMA_VERSION`], documented in `docs/report-schema.md`), Markdown for CI job
//! summaries, the terminal view for people (the single most important action first, then a
//! table, then totals), and a self-contained HTML page with thumbnails and plots.
//!
//! Reports are deterministic: episodes in dataset order, findings in check order, maps sorted.
//! What this crate does not do: run checks or read datasets.

mod html;
mod markdown;
mod model;
mod shared;
mod terminal;

pub use html::render_html;
pub use markdown::render_markdown;
pub use model::{DatasetInfo, Report, SCHEMA_VERSION, Summary, TopAction};
pub use roboqc_findings::{EpisodeReport, Excerpt, ExcerptColumn};
pub use shared::SharedFinding;
pub use terminal::render_terminal;
