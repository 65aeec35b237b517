//! roboqc's quality checks: findings, the check registry, the quality spec (`roboqc.toml`) and
//! the composite score.
//!
//! Checks work like lint rules: each lives in its own file under `checks/`, has a stable code
//! (`T001`), a name for the defect it detects (`dropped_frames`), documentation with *What it
//! checks / Why it matters / Thresholds / How to fix*, and defaults taken from the two guides
//! the project grew from. They run on in-memory [`roboqc_model::Episode`]s and never touch
//! files, so every check is testable without I/O. A [`Runner`] applies the spec's role and
//! metadata overrides, runs the selected checks on one episode at a time (safe to call from
//! many threads), keeps a compact [`EpisodeSummary`] of each, and finishes with the checks that
//! need the whole dataset (task-median durations, action normality).
//!
//! What this crate does not do: read files (see the format crates), decide output formats
//! (`roboqc_report`), or store results.

mod check;
pub mod checks;
pub mod content_sync;
mod dataset;
mod finding;
mod measures;
pub mod pixel_stats;
mod registry;
pub mod score;
mod series;
pub mod spec;
pub mod urdf;

pub use check::{Category, Check, CheckInfo, CheckOutput, EpisodeContext, Timeline};
pub use dataset::{ColumnMoments, EpisodeSummary};
pub use finding::{Finding, FrameRange, Severity};
pub use measures::NumericMeasures;
pub use registry::{Runner, Selection, SelectionError, Verdict, all_checks, find_check};
pub use spec::{SPEC_TEMPLATE, Settings, Spec, SpecError};
