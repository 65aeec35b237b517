//! Reads LeRobot datasets into the roboqc episode model.
//!
//! What it does: detects the layout from `meta/info.json` (`codebase_version` v2.0, v2.1 or
//! v3.0), lists the episodes from the meta files without touching the data, and reads one
//! episode on demand: every numeric feature becomes a stream (values as `f64`, dimension names
//! from `names`, and what each column measures from LeRobot's naming conventions:
//! `column_kinds`), every video feature a camera stream whose frame count and times come from the
//! MP4 sample table (no decoding), and whatever the meta files declare (length, shapes, per-episode
//! min/max, video fps) is kept beside the data so that checks can compare the two. Missing or
//! misplaced videos, absent or mistyped columns and empty episodes become [`ReadIssue`]s; an
//! unreadable data file becomes an [`EpisodeReadError`]. Nothing here panics on bad input.
//!
//! [`read_image_cells`] reads some cells of an `image` feature back, for the pixel checks.
//!
//! Parquet is decoded by the `parquet` crate alone: the plain numeric columns of a whole
//! episode file through its column readers, straight into `f64` rows (`leaf_columns`),
//! anything else, and the episodes of a shared v3.0 file, through Arrow (`table`). The
//! example `read_episodes` measures reading alone (episodes/s, one thread).
//!
//! What it does not: decode video or PNG pixels, decode parquet pages itself, write anything, download missing files, or read
//! pre-v2 datasets (HF `datasets` arrow + `meta_data/`), which it refuses with a hint on how to
//! convert them. It runs no checks: it only says what the files hold.
//!
//! [`ReadIssue`]: roboqc_model::ReadIssue

mod column_kinds;
mod episode;
mod image_rows;
mod info;
mod leaf_columns;
mod meta;
mod stats;
mod table;
mod video;

// Opening only regular files inside the dataset (shared by every reader).
use roboqc_files as files;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use roboqc_model::{Episode, EpisodeEntry, EpisodeReadError, FormatInfo, ReadOptions};

pub use crate::image_rows::{CellVisit, read_image_cells};

/// Entry points for the fuzz targets in `fuzz/` (feature `fuzzing`, off by default): the
/// parsers that are otherwise only reached through a whole dataset.
#[cfg(feature = "fuzzing")]
pub mod fuzzing {
    /// The MP4 index of `bytes`: the box walk, then `re_mp4`'s sample tables.
    pub fn mp4_index(bytes: &[u8]) -> Result<Vec<f64>, String> {
        crate::video::index_times(std::io::Cursor::new(bytes), bytes.len() as u64)
    }
}

use crate::info::{Info, InfoProblem, Layout, TemplateValue, fill_template, parse_info};
use crate::meta::EpisodeRecord;

/// Pre-v2 datasets cannot be read; LeRobot's own scripts upgrade them step by step.
const CONVERT_V1_HINT: &str = "convert it with LeRobot's conversion scripts: \
     `convert_dataset_v1_to_v2.py` (lerobot/common/datasets/v2/ in LeRobot releases before v3.0), \
     then `convert_dataset_v20_to_v21.py` (…/datasets/v21/), and optionally \
     `lerobot/datasets/v30/convert_dataset_v21_to_v30.py`";

/// A dataset-level failure: the dataset cannot be listed at all.
#[derive(Debug, thiserror::Error)]
pub enum LeRobotError {
    /// Neither `meta/info.json` nor `meta_data/info.json` is there.
    #[error(
        "not a LeRobot dataset (no meta/info.json): {}\nhint: point roboqc at the dataset's root folder, the one holding `meta/`",
        path.display()
    )]
    NotADataset {
        /// The folder given.
        path: PathBuf,
    },
    /// `info.json` cannot be read from disk.
    #[error("cannot read the dataset description: {source}: {}", path.display())]
    ReadInfo {
        /// The `info.json` file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// `info.json` is not JSON.
    #[error(
        "the dataset description is not valid JSON ({source}): {}\nhint: the file is damaged; restore it from the dataset's source",
        path.display()
    )]
    ParseInfo {
        /// The `info.json` file.
        path: PathBuf,
        /// The parse error.
        source: serde_json::Error,
    },
    /// `info.json` lacks something the reader needs, or holds a template it cannot fill.
    #[error("{message}: {}\nhint: {hint}", path.display())]
    InvalidInfo {
        /// The `info.json` file.
        path: PathBuf,
        /// What is wrong.
        message: String,
        /// What to do.
        hint: String,
    },
    /// The dataset is a LeRobot version this reader does not read.
    #[error("unsupported LeRobot dataset version {version} (roboqc reads v2.0, v2.1 and v3.0): {}\nhint: {hint}", path.display())]
    UnsupportedVersion {
        /// `codebase_version`, or a description when the file has none.
        version: String,
        /// The `info.json` that says so.
        path: PathBuf,
        /// What to do.
        hint: String,
    },
    /// The per-episode meta files cannot be read.
    #[error("cannot list the episodes: {message}: {}\nhint: {hint}", path.display())]
    Meta {
        /// The meta file.
        path: PathBuf,
        /// What is wrong.
        message: String,
        /// What to do.
        hint: String,
    },
}

impl LeRobotError {
    /// What the user can do about it, when there is something.
    pub fn hint(&self) -> Option<&str> {
        match self {
            Self::NotADataset { .. } => {
                Some("point roboqc at the dataset's root folder, the one holding `meta/`")
            }
            Self::ParseInfo { .. } => {
                Some("the file is damaged; restore it from the dataset's source")
            }
            Self::InvalidInfo { hint, .. }
            | Self::UnsupportedVersion { hint, .. }
            | Self::Meta { hint, .. } => Some(hint),
            Self::ReadInfo { .. } => None,
        }
    }
}

/// An opened LeRobot dataset: its description and episode list, read once; episodes are read on
/// demand and independently, so `read_episode` may run on several threads at once.
#[derive(Debug)]
pub struct LeRobotDataset {
    root: PathBuf,
    /// Every file the dataset names must resolve inside `root`.
    confinement: files::Confinement,
    name: String,
    info: Info,
    fps: f64,
    records: Vec<EpisodeRecord>,
    entries: Vec<EpisodeEntry>,
    tasks: BTreeMap<u64, String>,
    /// Every `.mp4` under the root (relative), to say where a video is when it is not where
    /// `video_path` puts it.
    videos_on_disk: Vec<PathBuf>,
}

impl LeRobotDataset {
    /// Whether `path` looks like a LeRobot dataset root (including pre-v2 ones, so that they get
    /// the "unsupported version" message rather than "unknown format"). Only checks two files.
    pub fn looks_like(path: &Path) -> bool {
        path.join("meta/info.json").is_file() || path.join("meta_data/info.json").is_file()
    }

    /// Reads `meta/info.json` and the episode list.
    pub fn open(root: &Path, options: &ReadOptions) -> Result<Self, LeRobotError> {
        let info_path = root.join("meta/info.json");
        let confinement = files::Confinement::new(root);
        // `exists`, not `is_file`: a FIFO or folder named info.json is refused when read, with
        // that said, rather than called "not a dataset".
        if !info_path.exists() {
            let legacy = root.join("meta_data/info.json");
            if legacy.is_file() {
                return Err(LeRobotError::UnsupportedVersion {
                    version: "before v2.0 (HF `datasets` arrow files with meta_data/)".to_owned(),
                    path: legacy,
                    hint: CONVERT_V1_HINT.to_owned(),
                });
            }
            return Err(LeRobotError::NotADataset {
                path: root.to_path_buf(),
            });
        }
        let text = confinement
            .read_text(&info_path, META_MAX_BYTES)
            .map_err(|source| LeRobotError::ReadInfo {
                path: info_path.clone(),
                source,
            })?;
        let json: serde_json::Value =
            serde_json::from_str(&text).map_err(|source| LeRobotError::ParseInfo {
                path: info_path.clone(),
                source,
            })?;
        let info = parse_info(&json).map_err(|problem| match problem {
            InfoProblem::Unsupported(version) => {
                let hint = if version.starts_with("v1.") || version.starts_with("(no") {
                    CONVERT_V1_HINT.to_owned()
                } else {
                    "this dataset is newer than this roboqc: update roboqc, or convert the dataset to v3.0 with LeRobot".to_owned()
                };
                LeRobotError::UnsupportedVersion {
                    version,
                    path: info_path.clone(),
                    hint,
                }
            }
            InfoProblem::Invalid(message) => LeRobotError::InvalidInfo {
                path: info_path.clone(),
                message,
                hint: "compare the file with the info.json LeRobot writes for this codebase_version".to_owned(),
            },
        })?;
        let Some(fps) = info.fps.or(options.fps).filter(|fps| *fps > 0.0) else {
            return Err(LeRobotError::InvalidInfo {
                path: info_path,
                message: "`fps` is missing or not positive".to_owned(),
                hint: "set `fps` in roboqc.toml to the rate the dataset was recorded at".to_owned(),
            });
        };

        let (records, tasks) = match info.layout {
            Layout::V2 => {
                let tasks = meta::read_v2_tasks(root, &confinement);
                let records = meta::read_v2(root, &confinement, &info.ranged_features(), &tasks);
                (records, tasks)
            }
            Layout::V3 => (
                meta::read_v3(root, &confinement),
                meta::read_v3_tasks(root, &confinement),
            ),
        };
        let mut records = records.map_err(|(path, message)| LeRobotError::Meta {
            path,
            message,
            hint: "the dataset's meta files are incomplete or damaged; restore them from the dataset's source".to_owned(),
        })?;
        records.sort_by_key(|record| record.index);
        records.dedup_by_key(|record| record.index);

        let mut dataset = Self {
            root: root.to_path_buf(),
            confinement,
            name: root.file_name().map_or_else(
                || root.to_string_lossy().into_owned(),
                |name| name.to_string_lossy().into_owned(),
            ),
            info,
            fps,
            records: Vec::new(),
            entries: Vec::new(),
            tasks,
            videos_on_disk: Vec::new(),
        };
        let entries =
            dataset
                .entries_of(&records)
                .map_err(|message| LeRobotError::InvalidInfo {
                    path: info_path.clone(),
                    message,
                    hint: "fix `data_path` in meta/info.json".to_owned(),
                })?;
        dataset.records = records;
        dataset.entries = entries;
        dataset.videos_on_disk = find_videos(root);
        Ok(dataset)
    }

    /// The format family and `codebase_version`.
    pub fn format(&self) -> FormatInfo {
        FormatInfo {
            format: "lerobot".to_owned(),
            version: self.info.version.clone(),
        }
    }

    /// The episodes listed by the meta files, sorted by `episode_index`.
    pub fn entries(&self) -> &[EpisodeEntry] {
        &self.entries
    }

    /// Reads one episode's table and video indexes.
    pub fn read_episode(&self, entry: &EpisodeEntry) -> Result<Episode, EpisodeReadError> {
        let record = self
            .records
            .binary_search_by_key(&entry.index, |record| record.index)
            .ok()
            .and_then(|position| self.records.get(position))
            .ok_or_else(|| EpisodeReadError {
                path: entry.file.clone(),
                stream: None,
                message: format!(
                    "episode {} is not listed in this dataset's meta files",
                    entry.index
                ),
                hint: "read only entries returned by this dataset's `entries()`".to_owned(),
            })?;
        episode::read(self, record)
    }

    /// The entries of `records`, in their order; the error is the first bad `data_path`'s.
    /// In parallel: a path template filled, an id and a task per episode, ~4,000 instructions
    /// each, were the largest part of opening left on one thread.
    ///
    /// Collected straight into the result (not a `Vec` of `Result`s converted afterwards, which
    /// held every entry twice); the first record is tried alone first so that a bad template is
    /// reported for it, whichever thread would have met an error first.
    fn entries_of(&self, records: &[EpisodeRecord]) -> Result<Vec<EpisodeEntry>, String> {
        let entry = |record: &EpisodeRecord| {
            Ok(EpisodeEntry {
                index: record.index,
                id: episode_id(record.index),
                task: self.task_of(record),
                declared_length: record.length,
                file: self.data_path(record)?,
            })
        };
        if let Some(first) = records.first() {
            entry(first)?;
        }
        records.par_iter().with_min_len(64).map(entry).collect()
    }

    /// The episode's data file, from `data_path`.
    fn data_path(&self, record: &EpisodeRecord) -> Result<PathBuf, String> {
        let relative = match &record.v3 {
            None => fill_template(
                &self.info.data_path,
                &[
                    (
                        "episode_chunk",
                        TemplateValue::Int(record.index / self.info.chunks_size),
                    ),
                    ("episode_index", TemplateValue::Int(record.index)),
                ],
            )?,
            Some(location) => fill_template(
                &self.info.data_path,
                &[
                    ("chunk_index", TemplateValue::Int(location.data_chunk)),
                    ("file_index", TemplateValue::Int(location.data_file)),
                ],
            )?,
        };
        let relative = PathBuf::from(relative);
        files::check_relative(&relative)
            .map_err(|message| format!("`data_path` fills to {message}"))?;
        Ok(self.root.join(relative))
    }

    fn task_of(&self, record: &EpisodeRecord) -> Option<String> {
        record.task.clone().or_else(|| {
            // With a single task, LeRobot's meta may omit it per episode; it is still the task.
            (self.tasks.len() == 1)
                .then(|| self.tasks.values().next().cloned())
                .flatten()
        })
    }
}

/// The largest meta file read (`info.json`, `episodes.jsonl`, …): a million-episode
/// `episodes.jsonl` is a few hundred megabytes.
pub(crate) const META_MAX_BYTES: u64 = 1 << 30;

/// LeRobot's own episode naming (`episode_000042`).
fn episode_id(index: u64) -> String {
    format!("episode_{index:06}")
}

/// Lists `.mp4` files under `root` (relative, sorted), skipping `data/` and `meta/` and going no
/// deeper than LeRobot layouts do, so that a stray huge tree costs little.
fn find_videos(root: &Path) -> Vec<PathBuf> {
    const MAX_DEPTH: usize = 5;
    let mut found = Vec::new();
    let mut stack = vec![(root.to_path_buf(), 0_usize)];
    while let Some((dir, depth)) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let Ok(kind) = entry.file_type() else {
                continue;
            };
            if kind.is_dir() {
                let skip = depth == 0
                    && path
                        .file_name()
                        .is_some_and(|name| name == "data" || name == "meta");
                if !skip && depth < MAX_DEPTH {
                    stack.push((path, depth + 1));
                }
            } else if path.extension().is_some_and(|ext| ext == "mp4")
                && let Ok(relative) = path.strip_prefix(root)
            {
                found.push(relative.to_path_buf());
            }
        }
    }
    found.sort();
    found
}
