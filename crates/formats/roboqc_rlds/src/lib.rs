//! Reads RLDS / TFDS datasets (Open-X-Embodiment style) into the roboqc episode model.
//!
//! What it does: finds the TFDS folder (`dataset_info.json`, `features.json` and shards named
//! `<name>-<split>.tfrecord-NNNNN-of-NNNNN`, also when pointed at a parent folder up to three
//! levels up), indexes every shard's records by reading only their 12-byte headers, and decodes
//! one `tf.train.Example` record into one episode on demand. Each `steps/…` feature becomes a
//! stream named as RLDS names it inside a step (`action`, `observation/state`, `is_first`,
//! `reward`, …; shapes from `features.json`) whose columns get a kind (joint position,
//! end-effector pose, delta action, gripper command, …) from the RLDS / Open-X conventions
//! (`kinds.rs`: a known dataset's layout, else the feature's description when its counts add up,
//! else its name and size), each encoded image feature a camera stream whose frames are
//! referenced, not decoded; `steps/language_instruction` and `episode_metadata/*`
//! become episode metadata, and the `has_*` flags are kept as [`Declared::content`].
//! Both TFRecord CRCs are verified: a damaged header, a truncated shard or a missing shard
//! becomes an entry whose read fails with an [`EpisodeReadError`] naming the shard, record
//! number and byte offset (the rest of the shard is still read); a bad data CRC becomes a
//! [`ReadIssue`] on an episode that is still decoded when it can be.
//!
//! Time: RLDS stores none. Timestamps are nominal, `step / fps`, with `fps` from `roboqc.toml`
//! ([`ReadOptions::fps`]), else from `dataset_info.json` when it names a rate, else
//! [`DEFAULT_FPS`]; where the rate came from is recorded as `fps_source` in the metadata.
//!
//! [`read_frames`] reads some of a camera's encoded images back, for the pixel checks, without
//! decoding the rest of the record.
//!
//! What it does not: decode JPEG/PNG pixels or serialized tensors (`encoding: bytes/zlib`),
//! read `tf.train.SequenceExample` records, or need TensorFlow. It runs no checks.
//!
//! [`Declared::content`]: roboqc_model::Declared::content
//! [`ReadIssue`]: roboqc_model::ReadIssue

mod episode;
mod example;
mod features;
mod frames;
mod kinds;
mod tfrecord;

// Opening only regular files inside the dataset (shared by every reader).
use roboqc_files as files;
use std::path::{Path, PathBuf};

use prost::Message;
use roboqc_model::{
    Episode, EpisodeEntry, EpisodeReadError, FormatInfo, ReadIssue, ReadIssueKind, ReadOptions,
};

pub use crate::frames::{frame_digest, read_frames};

use crate::features::{FeatureTree, parse_features};
use crate::tfrecord::{FramingProblem, RecordSpan, index_shard, read_record};

/// The rate assumed when neither `roboqc.toml` nor the dataset names one, Hz. RLDS stores no
/// time at all, and Open-X-Embodiment datasets run at anywhere from about 3 to 30 Hz, so every
/// duration and rate derived from it is only as right as this guess: set `fps` in `roboqc.toml`.
pub const DEFAULT_FPS: f64 = 10.0;

/// How deep below the given folder a TFDS version folder is looked for.
const SEARCH_DEPTH: usize = 3;

/// A dataset-level failure: the dataset cannot be listed at all.
#[derive(Debug, thiserror::Error)]
pub enum RldsError {
    /// No TFDS folder (`dataset_info.json` or tfrecord shards) at or below the path.
    #[error(
        "not an RLDS dataset (no dataset_info.json or *.tfrecord-* shards): {}\nhint: point roboqc at the TFDS version folder (`<name>/<version>/`) or a folder above it",
        path.display()
    )]
    NotADataset {
        /// The path given.
        path: PathBuf,
    },
    /// Several TFDS folders below the path.
    #[error(
        "{} holds several RLDS datasets ({}): {}\nhint: point roboqc at one of them",
        found.len(),
        found.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
        path.display()
    )]
    Ambiguous {
        /// The path given.
        path: PathBuf,
        /// The TFDS folders found.
        found: Vec<PathBuf>,
    },
    /// A metadata file cannot be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A metadata file is not JSON.
    #[error(
        "{} is not valid JSON ({source})\nhint: the file is damaged; restore it from the dataset's source",
        path.display()
    )]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parse error.
        source: serde_json::Error,
    },
    /// A folder with TFDS metadata but no shard.
    #[error(
        "no *.tfrecord-NNNNN-of-NNNNN shards next to the dataset description: {}\nhint: the shards were not downloaded or were moved; they belong in the same folder as dataset_info.json",
        path.display()
    )]
    NoShards {
        /// The folder.
        path: PathBuf,
    },
}

impl RldsError {
    /// What the user can do about it, when there is something.
    pub fn hint(&self) -> Option<&str> {
        match self {
            Self::NotADataset { .. } => Some(
                "point roboqc at the TFDS version folder (`<name>/<version>/`) or a folder above it",
            ),
            Self::Ambiguous { .. } => Some("point roboqc at one of them"),
            Self::Parse { .. } => Some("the file is damaged; restore it from the dataset's source"),
            Self::NoShards { .. } => Some(
                "the shards were not downloaded or were moved; they belong in the same folder as dataset_info.json",
            ),
            Self::Read { .. } => None,
        }
    }
}

/// One shard file.
#[derive(Debug, Clone)]
struct Shard {
    path: PathBuf,
    split: String,
}

/// Where an entry's episode is, or why it cannot be read.
#[derive(Debug, Clone)]
enum Location {
    Record {
        shard: usize,
        span: RecordSpan,
        /// Shard-level problems reported on this episode (a record count that disagrees with
        /// `dataset_info.json`).
        issues: Vec<ReadIssue>,
    },
    Broken(EpisodeReadError),
}

/// An opened RLDS dataset: its description and the record index of every shard; episodes are
/// decoded on demand and independently, so `read_episode` may run on several threads at once.
#[derive(Debug)]
pub struct RldsDataset {
    root: PathBuf,
    /// Every shard read must resolve inside the folder the user named.
    confinement: files::Confinement,
    name: String,
    version: String,
    features: FeatureTree,
    fps: f64,
    fps_source: String,
    shards: Vec<Shard>,
    entries: Vec<EpisodeEntry>,
    locations: Vec<Location>,
}

impl RldsDataset {
    /// Whether `path` is, or holds within three levels, a TFDS folder or TFRecord shards.
    /// Looks only at file names.
    pub fn looks_like(path: &Path) -> bool {
        if path.is_file() {
            return is_shard_name(path);
        }
        !find_roots(path).is_empty()
    }

    /// Reads `dataset_info.json`, `features.json` and every shard's record headers.
    pub fn open(path: &Path, options: &ReadOptions) -> Result<Self, RldsError> {
        let (root, only_file) = if path.is_file() && is_shard_name(path) {
            (
                path.parent()
                    .map_or_else(|| PathBuf::from("."), Path::to_path_buf),
                Some(path.to_path_buf()),
            )
        } else {
            let mut roots = find_roots(path);
            match roots.len() {
                0 => {
                    return Err(RldsError::NotADataset {
                        path: path.to_path_buf(),
                    });
                }
                1 => (roots.remove(0), None),
                _ => {
                    return Err(RldsError::Ambiguous {
                        path: path.to_path_buf(),
                        found: roots,
                    });
                }
            }
        };
        let confinement = files::Confinement::new(if only_file.is_some() { &root } else { path });
        let info = read_json(&confinement, &root.join("dataset_info.json"))?;
        let features = read_json(&confinement, &root.join("features.json"))?
            .map(|json| parse_features(&json))
            .unwrap_or_default();
        let info = info.unwrap_or(serde_json::Value::Null);
        let name = info
            .get("name")
            .and_then(serde_json::Value::as_str)
            .map_or_else(|| folder_name(&root), str::to_owned);
        let version = info
            .get("version")
            .and_then(serde_json::Value::as_str)
            .unwrap_or("unknown")
            .to_owned();
        let (fps, fps_source) = rate(options, &info);

        let mut files: Vec<PathBuf> = match &only_file {
            Some(file) => vec![file.clone()],
            None => std::fs::read_dir(&root)
                .map_err(|source| RldsError::Read {
                    path: root.clone(),
                    source,
                })?
                .flatten()
                .map(|entry| entry.path())
                // Not `is_file`: a FIFO or device named like a shard is listed, then refused
                // without being opened (its entry says so).
                .filter(|p| !p.is_dir() && is_shard_name(p))
                .collect(),
        };
        files.sort();
        if files.is_empty() {
            return Err(RldsError::NoShards { path: root });
        }
        let mut dataset = Self {
            root,
            confinement,
            name,
            version,
            features,
            fps,
            fps_source,
            shards: Vec::new(),
            entries: Vec::new(),
            locations: Vec::new(),
        };
        dataset.index(&files, &info, only_file.is_some());
        Ok(dataset)
    }

    /// Lists every split's shards in order and indexes them.
    fn index(&mut self, files: &[PathBuf], info: &serde_json::Value, single_file: bool) {
        let parsed: Vec<ShardName> = files
            .iter()
            .map(|path| ShardName::parse(path, &self.name))
            .collect();
        let declared_splits: Vec<(String, Vec<u64>)> = info
            .get("splits")
            .and_then(serde_json::Value::as_array)
            .map(|splits| {
                splits
                    .iter()
                    .filter_map(|split| {
                        let name = split.get("name")?.as_str()?.to_owned();
                        let lengths = split
                            .get("shardLengths")
                            .and_then(serde_json::Value::as_array)
                            .map(|lengths| lengths.iter().filter_map(json_u64).collect())
                            .unwrap_or_default();
                        Some((name, lengths))
                    })
                    .collect()
            })
            .unwrap_or_default();
        let mut split_order: Vec<String> = declared_splits.iter().map(|(n, _)| n.clone()).collect();
        let mut others: Vec<String> = parsed
            .iter()
            .map(|s| s.split.clone())
            .filter(|s| !split_order.contains(s))
            .collect();
        others.sort();
        others.dedup();
        split_order.extend(others);

        if single_file {
            split_order.retain(|split| parsed.iter().any(|s| &s.split == split));
        }
        for split in &split_order {
            let mut shards: Vec<&ShardName> = parsed.iter().filter(|s| &s.split == split).collect();
            shards.sort_by_key(|s| (s.number, s.path.clone()));
            let lengths = declared_splits
                .iter()
                .find(|(n, _)| n == split)
                .map(|(_, l)| l.as_slice())
                .unwrap_or_default();
            let total = shards
                .iter()
                .filter_map(|s| s.of)
                .max()
                .unwrap_or(0)
                .max(u64::try_from(lengths.len()).unwrap_or(0));
            let mut within_split = 0_u64;
            let mut present = shards.iter().peekable();
            for number in 0..total.max(1) {
                let mut found = false;
                while let Some(shard) = present.next_if(|s| s.number.is_none_or(|n| n <= number)) {
                    let declared = shard.number.and_then(|n| lengths.get(n as usize).copied());
                    self.index_one(shard, declared, &mut within_split);
                    found = true;
                }
                if !found && !single_file && number < total {
                    let declared = lengths.get(number as usize).copied();
                    let id = self.next_id(split, &mut within_split);
                    let file = self.root.join(format!(
                        "{}-{split}.tfrecord-{number:05}-of-{total:05}",
                        self.name
                    ));
                    let message = format!(
                        "shard {number} of {total} of split `{split}` is missing{}",
                        declared.map_or_else(String::new, |n| format!(
                            " (dataset_info.json declares {n} episodes in it)"
                        ))
                    );
                    self.push_broken(
                        &id,
                        file,
                        message,
                        "download or copy the missing shard; its episodes are not checked",
                    );
                }
            }
            // Shards numbered beyond what the names and dataset_info.json declare.
            for shard in present {
                let declared = shard.number.and_then(|n| lengths.get(n as usize).copied());
                self.index_one(shard, declared, &mut within_split);
            }
        }
    }

    fn next_id(&self, split: &str, within_split: &mut u64) -> String {
        let id = format!("{split}_{within_split:06}");
        *within_split += 1;
        let _ = self;
        id
    }

    fn push_broken(&mut self, id: &str, file: PathBuf, message: String, hint: &str) {
        self.entries.push(EpisodeEntry {
            index: self.entries.len() as u64,
            id: id.to_owned(),
            task: None,
            declared_length: None,
            file: file.clone(),
        });
        self.locations.push(Location::Broken(EpisodeReadError {
            path: file,
            stream: None,
            message,
            hint: hint.to_owned(),
        }));
    }

    fn index_one(&mut self, shard: &ShardName, declared: Option<u64>, within_split: &mut u64) {
        let shard_index = self.shards.len();
        self.shards.push(Shard {
            path: shard.path.clone(),
            split: shard.split.clone(),
        });
        let display = file_name(&shard.path);
        let confined = self
            .confinement
            .check(&shard.path)
            .map_err(|message| std::io::Error::new(std::io::ErrorKind::PermissionDenied, message));
        let index = match confined.and_then(|()| index_shard(&shard.path)) {
            Ok(index) => index,
            Err(error) => {
                let id = self.next_id(&shard.split, within_split);
                self.push_broken(
                    &id,
                    shard.path.clone(),
                    format!("cannot read shard {display}: {error}"),
                    "check the file's permissions and that it is complete",
                );
                return;
            }
        };
        let mut problems = index.problems.iter().peekable();
        let mut first_entry = None;
        for (position, span) in index.records.iter().enumerate() {
            while let Some((_, problem)) = problems.next_if(|(at, _)| *at == position) {
                self.push_problem(shard, problem, within_split);
            }
            let id = self.next_id(&shard.split, within_split);
            first_entry.get_or_insert(self.entries.len());
            self.entries.push(EpisodeEntry {
                index: self.entries.len() as u64,
                id,
                task: None,
                declared_length: self.features.steps_length,
                file: shard.path.clone(),
            });
            self.locations.push(Location::Record {
                shard: shard_index,
                span: *span,
                issues: Vec::new(),
            });
        }
        for (_, problem) in problems {
            self.push_problem(shard, problem, within_split);
        }
        let found = index.records.len() + index.problems.len();
        if let Some(declared) = declared
            && declared != found as u64
            && let Some(Location::Record { issues, .. }) =
                first_entry.and_then(|at| self.locations.get_mut(at))
        {
            issues.push(ReadIssue {
                kind: ReadIssueKind::Corrupt,
                stream: None,
                path: Some(shard.path.clone()),
                message: format!(
                    "dataset_info.json declares {declared} episodes in {display}, the shard holds {found} records{}",
                    if index.problems.is_empty() { "" } else { " (counting damaged ones)" }
                ),
                hint: "the shard was rewritten or cut after dataset_info.json was generated; regenerate the dataset or restore the shard".to_owned(),
            });
        }
    }

    fn push_problem(
        &mut self,
        shard: &ShardName,
        problem: &FramingProblem,
        within_split: &mut u64,
    ) {
        let display = file_name(&shard.path);
        let id = self.next_id(&shard.split, within_split);
        let (message, hint) = match *problem {
            FramingProblem::BadLengthCrc {
                number,
                offset,
                resumed_at,
            } => (
                match resumed_at {
                    Some(next) => format!(
                        "record {number} at byte {offset} of {display}: the length field's CRC does not match; bytes {offset}..{next} were skipped and reading resumed at the next valid record"
                    ),
                    None => format!(
                        "record {number} at byte {offset} of {display}: the length field's CRC does not match and no valid record follows; the rest of the shard is unreadable"
                    ),
                },
                "the shard is damaged (a bad copy or disk); restore it from the dataset's source",
            ),
            FramingProblem::Truncated {
                number,
                offset,
                needed,
                available,
            } => (
                format!(
                    "{display} is truncated: record {number} at byte {offset} needs {needed} bytes, {available} are left"
                ),
                "the shard was cut short (an interrupted download or write); download it again",
            ),
        };
        self.push_broken(&id, shard.path.clone(), message, hint);
    }

    /// The format family (`rlds`) and the dataset's version from `dataset_info.json`.
    pub fn format(&self) -> FormatInfo {
        FormatInfo {
            format: "rlds".to_owned(),
            version: self.version.clone(),
        }
    }

    /// One entry per record, split by split in `dataset_info.json` order, shard by shard, plus
    /// one per damaged region or missing shard (whose read fails with the reason).
    pub fn entries(&self) -> &[EpisodeEntry] {
        &self.entries
    }

    /// The TFDS folder being read.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Decodes one episode.
    pub fn read_episode(&self, entry: &EpisodeEntry) -> Result<Episode, EpisodeReadError> {
        let not_listed = || EpisodeReadError {
            path: entry.file.clone(),
            stream: None,
            message: format!("episode {} is not listed in this dataset", entry.index),
            hint: "read only entries returned by this dataset's `entries()`".to_owned(),
        };
        let position = usize::try_from(entry.index).map_err(|_| not_listed())?;
        let (location, listed) = self
            .locations
            .get(position)
            .zip(self.entries.get(position))
            .ok_or_else(not_listed)?;
        let (shard_index, span, shard_issues) = match location {
            Location::Broken(error) => return Err(error.clone()),
            Location::Record {
                shard,
                span,
                issues,
            } => (*shard, span, issues),
        };
        let shard = self.shards.get(shard_index).ok_or_else(not_listed)?;
        let display = file_name(&shard.path);
        let where_ = format!(
            "record {} at byte {} of {display}",
            span.number, span.header_offset
        );
        let record = read_record(&shard.path, span).map_err(|error| EpisodeReadError {
            path: shard.path.clone(),
            stream: None,
            message: format!("cannot read {where_}: {error}"),
            hint: "check that the shard is complete and readable".to_owned(),
        })?;
        let mut issues = shard_issues.clone();
        let crc_note = record.crc_mismatch.map(|(stored, computed)| {
            format!(
                "{where_}: data CRC mismatch (stored {stored:#010x}, computed {computed:#010x})"
            )
        });
        let example = crate::example::Example::decode(record.data.as_slice()).map_err(|error| {
            EpisodeReadError {
                path: shard.path.clone(),
                stream: None,
                message: match &crc_note {
                    Some(note) => format!("{note}, and it does not decode as a tf.train.Example ({error})"),
                    None => format!("{where_} does not decode as a tf.train.Example ({error})"),
                },
                hint: "the shard is damaged, or not a TFRecord of tf.train.Example; restore it from the dataset's source".to_owned(),
            }
        })?;
        if let Some(note) = crc_note {
            issues.push(ReadIssue {
                kind: ReadIssueKind::Corrupt,
                stream: None,
                path: Some(shard.path.clone()),
                message: format!("{note}; the record was decoded anyway, but its values may be wrong"),
                hint: "the shard is damaged (a bad copy or disk); restore it from the dataset's source".to_owned(),
            });
        }
        let cx = episode::EpisodeContext {
            dataset: &self.name,
            split: &shard.split,
            features: &self.features,
            fps: self.fps,
            fps_source: &self.fps_source,
            shard: &shard.path,
            span,
            index: entry.index,
            id: &listed.id,
        };
        Ok(episode::convert(example, &cx, issues))
    }
}

/// The rate and where it came from.
fn rate(options: &ReadOptions, info: &serde_json::Value) -> (f64, String) {
    if let Some(fps) = options.fps.filter(|f| f.is_finite() && *f > 0.0) {
        return (fps, "roboqc.toml fps".to_owned());
    }
    for key in [
        "fps",
        "control_frequency",
        "control_frequency_hz",
        "frequency_hz",
    ] {
        let value = info
            .get(key)
            .or_else(|| info.get("metadata").and_then(|m| m.get(key)));
        if let Some(fps) = value
            .and_then(|v| {
                v.as_f64()
                    .or_else(|| v.as_str().and_then(|s| s.parse().ok()))
            })
            .filter(|f| f.is_finite() && *f > 0.0)
        {
            return (fps, format!("dataset_info.json {key}"));
        }
    }
    (
        DEFAULT_FPS,
        format!(
            "default {DEFAULT_FPS} Hz: RLDS stores no time and this dataset names no rate; set `fps` in roboqc.toml"
        ),
    )
}

fn json_u64(value: &serde_json::Value) -> Option<u64> {
    value
        .as_u64()
        .or_else(|| value.as_str().and_then(|s| s.trim().parse().ok()))
}

/// The largest `dataset_info.json` / `features.json` read (TFDS writes kilobytes).
const JSON_MAX_BYTES: u64 = 64 << 20;

fn read_json(
    confinement: &files::Confinement,
    path: &Path,
) -> Result<Option<serde_json::Value>, RldsError> {
    if !path.is_file() {
        return Ok(None);
    }
    let text = confinement
        .read_text(path, JSON_MAX_BYTES)
        .map_err(|source| RldsError::Read {
            path: path.to_path_buf(),
            source,
        })?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|source| RldsError::Parse {
            path: path.to_path_buf(),
            source,
        })
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The dataset's name from its folder: `bridge_dataset/1.0.0` is `bridge_dataset`.
fn folder_name(root: &Path) -> String {
    let last = file_name(root);
    let looks_like_version = last.chars().next().is_some_and(|c| c.is_ascii_digit());
    match root.parent() {
        Some(parent) if looks_like_version && parent.file_name().is_some() => file_name(parent),
        _ => last,
    }
}

/// `…tfrecord-00000-of-00004` or `….tfrecord`.
/// Lossy, so a non-UTF-8 byte elsewhere in the name does not hide the shard.
fn is_shard_name(path: &Path) -> bool {
    path.file_name()
        .map(|n| n.to_string_lossy())
        .is_some_and(|n| n.contains(".tfrecord") || n.ends_with(".tfrecords"))
}

/// Folders at or below `path` (to [`SEARCH_DEPTH`]) that hold TFRecord shards, sorted.
fn find_roots(path: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut stack = vec![(path.to_path_buf(), 0_usize)];
    while let Some((dir, depth)) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut has_shard = false;
        for entry in entries.flatten() {
            let child = entry.path();
            let Ok(kind) = entry.file_type() else {
                continue;
            };
            if kind.is_dir() {
                if depth < SEARCH_DEPTH {
                    stack.push((child, depth + 1));
                }
            } else if is_shard_name(&child) {
                has_shard = true;
            }
        }
        if has_shard {
            found.push(dir);
        }
    }
    found.sort();
    found
}

/// What a shard's file name says.
#[derive(Debug, Clone)]
struct ShardName {
    path: PathBuf,
    split: String,
    number: Option<u64>,
    of: Option<u64>,
}

impl ShardName {
    /// `<dataset>-<split>.tfrecord-<x>-of-<y>`; anything else is one shard of split `train`.
    fn parse(path: &Path, dataset: &str) -> Self {
        let name = file_name(path);
        let (stem, numbers) = match name.split_once(".tfrecord") {
            Some((stem, rest)) => (stem.to_owned(), rest.to_owned()),
            None => (name.clone(), String::new()),
        };
        let mut parts = numbers.trim_start_matches('-').split("-of-");
        let number = parts.next().and_then(|x| x.parse().ok());
        let of = parts.next().and_then(|y| y.parse().ok());
        let split = stem
            .strip_prefix(dataset)
            .and_then(|rest| rest.strip_prefix('-'))
            .map(str::to_owned)
            .or_else(|| stem.rsplit_once('-').map(|(_, split)| split.to_owned()))
            .unwrap_or_else(|| "train".to_owned());
        Self {
            path: path.to_path_buf(),
            split,
            number: number.or(Some(0)),
            of: of.or(Some(1)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_names() {
        let shard = ShardName::parse(
            Path::new("/d/bridge_dataset-val.tfrecord-00002-of-00004"),
            "bridge_dataset",
        );
        assert_eq!(shard.split, "val");
        assert_eq!((shard.number, shard.of), (Some(2), Some(4)));
        let other = ShardName::parse(Path::new("/d/my-data-test.tfrecord-00000-of-00001"), "x");
        assert_eq!(other.split, "test");
        let bare = ShardName::parse(Path::new("/d/episodes.tfrecord"), "x");
        assert_eq!(bare.split, "train");
        assert_eq!((bare.number, bare.of), (Some(0), Some(1)));
    }

    #[test]
    fn dataset_name_skips_the_version_folder() {
        assert_eq!(folder_name(Path::new("/x/bridge/1.0.0")), "bridge");
        assert_eq!(folder_name(Path::new("/x/bridge")), "bridge");
    }

    #[test]
    fn rate_sources() {
        let info = serde_json::json!({"metadata": {"control_frequency": "5"}});
        assert!((rate(&ReadOptions::default(), &info).0 - 5.0).abs() < 1e-12);
        let options = ReadOptions {
            fps: Some(15.0),
            ..ReadOptions::default()
        };
        assert_eq!(rate(&options, &info), (15.0, "roboqc.toml fps".to_owned()));
        let (fps, source) = rate(&ReadOptions::default(), &serde_json::Value::Null);
        assert!((fps - DEFAULT_FPS).abs() < 1e-12);
        assert!(source.starts_with("default"), "{source}");
    }
}
