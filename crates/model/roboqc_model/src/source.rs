//! The contract between a format reader and the pipeline: a list of episodes known up front,
//! each read on demand, one at a time, so memory does not grow with the dataset.

use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

use serde::Serialize;

/// One episode as listed by a dataset before any of its data is read.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeEntry {
    /// Position in the dataset (LeRobot `episode_index`; for HDF5 the order of `demo_N`).
    pub index: u64,
    /// Human-readable identifier: `episode_000003`, `demo_3`, `episode_0.hdf5`.
    pub id: String,
    /// Task, when the listing knows it.
    pub task: Option<String>,
    /// Declared number of frames/steps, when the listing knows it.
    pub declared_length: Option<u64>,
    /// The main file holding this episode (shown in messages).
    pub file: PathBuf,
}

/// Which format and version a dataset is.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct FormatInfo {
    /// Format family: `lerobot`, `hdf5`.
    pub format: String,
    /// Layout or version within the family: `v2.1`, `v3.0`, `robomimic`, `aloha`, `robosuite`.
    pub version: String,
}

/// An episode that could not be read at all. Becomes an `unreadable_episode` finding; the run
/// goes on with the next episode.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct EpisodeReadError {
    /// The file that failed.
    pub path: PathBuf,
    /// The stream or dataset inside the file, if the failure is that specific.
    pub stream: Option<String>,
    /// What went wrong, with the numbers.
    pub message: String,
    /// What the user can do.
    pub hint: String,
}

impl fmt::Display for EpisodeReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.stream {
            Some(stream) => write!(
                f,
                "{} (stream {stream}): {}",
                self.path.display(),
                self.message
            ),
            None => write!(f, "{}: {}", self.path.display(), self.message),
        }
    }
}

impl std::error::Error for EpisodeReadError {}

/// Options a user gives a reader through `roboqc.toml` or the command line.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct ReadOptions {
    /// Sample rate to assume when the source does not declare one, Hz.
    pub fps: Option<f64>,
    /// Explicit layout for files no convention describes: stream name → dataset path inside an
    /// episode (HDF5), e.g. `action = "end_position"`.
    pub streams: BTreeMap<String, String>,
    /// Dataset path holding per-step timestamps, and the factor turning its values into seconds.
    pub timestamps: Option<(String, f64)>,
}
