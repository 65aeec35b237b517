//! roboqc's quality checks: the check table, the checks, the quality spec (`roboqc.toml`) and
//! the runner that applies them to episodes.
//!
//! Checks work like lint rules: each lives in its own file under `checks/`, declares its stable
//! code (`T001`), the name of the defect it detects (`dropped_frames`), its family, the column
//! kinds it judges, its settings with their defaults, and documentation with *What it checks /
//! Why it matters / Thresholds / How to fix*. One table ([`table`]) lists them; the registry,
//! the spec's `[checks]` section, the template and `roboqc explain` come from it. Checks run
//! on in-memory [`roboqc_model::Episode`]s and never touch files, so every check is testable
//! without I/O. A [`Runner`] applies the spec's role, kind and metadata overrides, runs the
//! selected checks on one episode at a time (safe to call from many threads), keeps a compact
//! [`EpisodeSummary`] of each, and finishes with the dataset-level checks (task-median
//! durations) and the action-normality score.
//!
//! What this crate does not do: read files (the format crates), define what a finding is
//! (`roboqc_findings`, re-exported here), render reports (`roboqc_report`), or store results.

mod check;
pub mod checks;
pub mod content_sync;
mod dataset;
mod measures;
pub mod pixel_stats;
mod registry;
mod series;
pub mod settings;
pub mod spec;
pub mod table;
pub mod urdf;

pub use check::{Check, CheckDef, EpisodeContext, Timeline};
pub use dataset::{ActionNormalitySettings, ColumnMoments, EpisodeSummary};
pub use measures::NumericMeasures;
pub use registry::{Runner, Selection, SelectionError, all_checks, find_check};
pub use roboqc_findings::{
    Category, CheckInfo, CheckOutput, Finding, FrameRange, Scope, Severity, Verdict, score,
};
pub use spec::{Settings, Spec, SpecError, spec_template};
