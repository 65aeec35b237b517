//! What stops the pipeline before any episode is checked. An episode that cannot be read is
//! never an error: it is a finding for that episode, and the run goes on.

use std::path::PathBuf;

/// Why a run cannot start (or cannot record its results).
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The quality spec cannot be used.
    #[error(transparent)]
    Spec(#[from] roboqc_checks::SpecError),
    /// The URDF given with `--urdf` cannot be used.
    #[error("cannot use the URDF given with --urdf: {0}")]
    Urdf(roboqc_checks::SpecError),
    /// A `--select` / `--ignore` entry names no check.
    #[error(transparent)]
    Selection(#[from] roboqc_checks::SelectionError),
    /// `[dataset] format` names no reader.
    #[error("[dataset] format = {0:?} is not one of auto, lerobot, hdf5, rlds, rosbag")]
    UnknownFormat(String),
    /// The dataset cannot be opened at all.
    #[error(transparent)]
    Open(#[from] roboqc_formats::OpenError),
    /// The quality database cannot be opened or written.
    #[error(transparent)]
    Store(#[from] roboqc_store::StoreError),
    /// `--episodes` names episodes the dataset does not have, or does not parse.
    #[error("--episodes: {message}\nhint: {hint}")]
    Episodes {
        /// What is wrong.
        message: String,
        /// What to write instead.
        hint: &'static str,
    },
    /// A file or folder roboqc must create or write.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// `create the thumbnail folder`.
        action: &'static str,
        /// The path.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// No quality database can be found to read.
    #[error("{message}\nhint: {hint}")]
    NoDatabase {
        /// What is missing.
        message: String,
        /// What to do.
        hint: &'static str,
    },
    /// A worker thread could not be started.
    #[error("cannot start the {what}: {message}")]
    Thread {
        /// `worker threads`, `database writer thread`.
        what: &'static str,
        /// Why.
        message: String,
    },
}
