//! Reads ROS bags into the roboqc episode model, without a ROS installation.
//!
//! What it reads:
//! - rosbag2 folders (`metadata.yaml` versions 4–9, `.mcap` or `.db3` storage, split bags
//!   listed in `relative_file_paths`; `custom_data` goes into the episode metadata);
//! - bare `.mcap` files (the `ros2` profile; zstd and lz4 chunks), and a folder of rosbag2
//!   storage files without `metadata.yaml` (split files `name_0.mcap`, `name_1.mcap`, … are one
//!   bag);
//! - ROS 1 `.bag` files (format 2.0; uncompressed, lz4 and bz2 chunks);
//! - a folder holding several of the above (one bag per episode, up to three folders down).
//!
//! Messages are decoded from the definitions the bag embeds (MCAP schema records, ROS 1
//! connection headers, the `.db3` `message_definitions` table; built-in definitions of the
//! common types for older `.db3` files) by a hand-written CDR and ROS 1 decoder ([`msg`]), then
//! mapped to streams by message type (see `episode.rs`): joint states, cameras (frames are
//! referenced, never decoded here), poses, twists, wrenches, IMU, odometry, TF, trajectories,
//! `control_msgs` goals.
//! Each numeric column gets the [`roboqc_model::ColumnKind`] its message field, joint or frame
//! name says (`kinds.rs`): a `JointState`'s `velocity` is a joint velocity, a
//! `panda_finger_joint1` position a gripper's, `cmd_vel` a delta action.
//! One bag is one episode unless `ReadOptions.streams` holds `rosbag.split_topic` (a marker
//! topic: each message starts an episode) or `rosbag.split_gap_secs` (a silence that long
//! between two messages ends an episode). In `roboqc.toml` these go under `[dataset.layout]`:
//! `"rosbag.split_gap_secs" = "5"`; the other `layout` keys rename streams
//! (`action = "/arm/command"` makes that topic's stream the `action`).
//!
//! Structural integrity is checked on the way, after `mcap doctor`: chunk and section CRCs,
//! summary and index counts against the content, `metadata.yaml` counts against the storage,
//! and truncated or crashed recordings, whose readable part is still delivered and checked.
//! All of that becomes [`roboqc_model::ReadIssue`]s; a bag fails as a whole
//! ([`EpisodeReadError`]) only when nothing of it can be read.
//!
//! What it does not do: decode pixels, write bags, read ROS 1 bag format 1.2, or read rosbag2
//! files compressed whole (`compression_mode: FILE`: reported, not read; `MESSAGE` with zstd
//! is read).

mod bag;
mod container;
mod episode;
mod kinds;
pub mod msg;

// Opening only regular files inside the dataset (shared by every reader).
use roboqc_files as files;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use roboqc_model::{
    Episode, EpisodeEntry, EpisodeMetadata, EpisodeReadError, FormatInfo, ReadIssue, ReadIssueKind,
    ReadOptions,
};

use crate::bag::{Connection, Integrity, Window};
use crate::container::metadata::{self, BagInfo};
use crate::container::{StorageFile, has_extension};
pub use crate::episode::{SPLIT_GAP_KEY, SPLIT_TOPIC_KEY};

/// How far below the given folder bags are looked for.
const MAX_DEPTH: usize = 3;

/// Why a bag or a folder of bags cannot be opened at all.
#[derive(Debug, thiserror::Error)]
pub enum RosbagError {
    /// The path cannot be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The underlying error.
        source: std::io::Error,
        /// The path.
        path: PathBuf,
    },
    /// A folder holds no bag.
    #[error(
        "no ROS bag in {path} (no metadata.yaml, .mcap, .db3 or .bag up to {MAX_DEPTH} folders down)\nhint: point roboqc at a rosbag2 folder, an .mcap or .bag file, or a folder of them"
    )]
    NoBags {
        /// The folder.
        path: PathBuf,
    },
    /// A single bag that cannot be opened.
    #[error("cannot open ROS bag: {message}: {path}\nhint: {hint}")]
    Open {
        /// What is wrong.
        message: String,
        /// What to do.
        hint: String,
        /// The bag.
        path: PathBuf,
    },
    /// A split option that does not parse.
    #[error(
        "`{key} = \"{value}\"` is not valid: {reason}\nhint: `{SPLIT_GAP_KEY}` takes seconds (e.g. \"5\"), `{SPLIT_TOPIC_KEY}` a topic name"
    )]
    Option {
        /// The key.
        key: String,
        /// The value.
        value: String,
        /// Why.
        reason: String,
    },
}

/// Which kind of bag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum BagKind {
    Rosbag2,
    Mcap,
    Ros1,
}

/// One bag, opened: its storage files (or why one cannot be read) and what it declares.
#[derive(Debug, Clone)]
struct Bag {
    root: PathBuf,
    label: String,
    kind: BagKind,
    info: Option<BagInfo>,
    files: Vec<Result<StorageFile, (PathBuf, String)>>,
    /// Why the bag as a whole cannot be read.
    refused: Option<String>,
}

/// One episode: a bag, or a time window of one.
#[derive(Debug, Clone)]
struct Plan {
    bag: usize,
    window: Option<Window>,
}

/// How to cut bags into episodes.
#[derive(Debug, Clone, PartialEq)]
enum Split {
    WholeBag,
    MarkerTopic(String),
    Gap(i64),
}

/// A ROS bag or a folder of bags, listed up front, read one episode at a time. `Send + Sync`:
/// every [`RosbagDataset::read_episode`] opens its own file handles.
#[derive(Debug, Clone)]
pub struct RosbagDataset {
    name: String,
    options: ReadOptions,
    bags: Vec<Bag>,
    plans: Vec<Plan>,
    entries: Vec<EpisodeEntry>,
}

impl RosbagDataset {
    /// Whether `path` is a bag (an `.mcap`, `.bag` or `.db3` file, a folder with a rosbag2
    /// `metadata.yaml`) or a folder holding bags. Looks at names and magic bytes only.
    pub fn looks_like(path: &Path) -> bool {
        if path.is_file() {
            return is_bag_file(path);
        }
        path.is_dir() && !find_bags(path).is_empty()
    }

    #[expect(
        clippy::too_many_lines,
        reason = "listing, opening and naming the episodes in one place reads best top to bottom"
    )]
    /// Opens a bag or a folder of bags, reading only headers, summaries and indexes (and, when
    /// episodes are split by a marker topic or gaps, the log times of all messages).
    pub fn open(path: &Path, options: &ReadOptions) -> Result<Self, RosbagError> {
        let meta = std::fs::metadata(path).map_err(|source| RosbagError::Io {
            source,
            path: path.to_path_buf(),
        })?;
        let split = split_of(options)?;
        let single = meta.is_file() || path.join("metadata.yaml").is_file();
        let confinement = files::Confinement::new(path);
        let found = if single {
            vec![path.to_path_buf()]
        } else {
            find_bags(path)
        };
        if found.is_empty() {
            if meta.is_file() {
                return Err(RosbagError::Open {
                    message:
                        "the file is neither MCAP, a ROS 1 bag (format 2.0) nor rosbag2 SQLite"
                            .to_owned(),
                    hint: "check the file; roboqc reads .mcap, .db3 and .bag".to_owned(),
                    path: path.to_path_buf(),
                });
            }
            return Err(RosbagError::NoBags {
                path: path.to_path_buf(),
            });
        }
        let mut bags = Vec::new();
        for bag_path in found {
            let label = if single {
                String::new()
            } else {
                bag_path
                    .strip_prefix(path)
                    .unwrap_or(&bag_path)
                    .to_string_lossy()
                    .into_owned()
            };
            let bag = match confinement.check(&bag_path) {
                Ok(()) => open_bag(&bag_path, label),
                Err(message) => refused_bag(&bag_path, label, message),
            };
            if single && let Some(reason) = &bag.refused {
                return Err(RosbagError::Open {
                    message: reason.clone(),
                    hint: refusal_hint(reason),
                    path: bag_path,
                });
            }
            bags.push(bag);
        }
        let mut plans = Vec::new();
        for (index, bag) in bags.iter().enumerate() {
            let windows = match (&split, &bag.refused) {
                (Split::WholeBag, _) | (_, Some(_)) => vec![None],
                (split, None) => split_windows(bag, split).into_iter().map(Some).collect(),
            };
            plans.extend(
                windows
                    .into_iter()
                    .map(|window| Plan { bag: index, window }),
            );
        }
        let name = path.file_stem().map_or_else(
            || path.display().to_string(),
            |stem| stem.to_string_lossy().into_owned(),
        );
        let mut parts_of_bag: BTreeMap<usize, usize> = BTreeMap::new();
        for plan in &plans {
            *parts_of_bag.entry(plan.bag).or_default() += 1;
        }
        let entries = plans
            .iter()
            .enumerate()
            .map(|(index, plan)| {
                let bag = bags.get(plan.bag);
                let base = bag.map_or_else(String::new, |bag| {
                    if bag.label.is_empty() {
                        name.clone()
                    } else {
                        bag.label.clone()
                    }
                });
                let parts = parts_of_bag.get(&plan.bag).copied().unwrap_or(1);
                let id = if parts > 1 {
                    let part = plans
                        .iter()
                        .take(index)
                        .filter(|other| other.bag == plan.bag)
                        .count();
                    format!("{base}#{part}")
                } else {
                    base
                };
                EpisodeEntry {
                    index: index as u64,
                    id,
                    task: bag.and_then(task_of),
                    declared_length: None,
                    file: bag.map_or_else(|| path.to_path_buf(), |bag| bag.root.clone()),
                }
            })
            .collect();
        Ok(Self {
            name,
            options: options.clone(),
            bags,
            plans,
            entries,
        })
    }

    /// `rosbag2` (version `v<N> (<storage>)`), `mcap` (version: the profile) or `rosbag1`
    /// (`2.0`); `mixed` for a folder of different kinds.
    pub fn format(&self) -> FormatInfo {
        let mut kinds: Vec<BagKind> = self.bags.iter().map(|bag| bag.kind).collect();
        kinds.sort();
        kinds.dedup();
        let (format, version) = match kinds.as_slice() {
            [BagKind::Rosbag2] => {
                let mut versions: Vec<String> = self
                    .bags
                    .iter()
                    .filter_map(|bag| bag.info.as_ref())
                    .map(|info| format!("v{} ({})", info.version, info.storage_identifier))
                    .collect();
                versions.sort();
                versions.dedup();
                let version = match versions.as_slice() {
                    [one] => one.clone(),
                    _ => "mixed".to_owned(),
                };
                ("rosbag2", version)
            }
            [BagKind::Mcap] => {
                let mut profiles: Vec<String> = self
                    .bags
                    .iter()
                    .flat_map(|bag| bag.files.iter())
                    .filter_map(|file| match file {
                        Ok(StorageFile::Mcap { summary, .. }) => Some(summary.profile.clone()),
                        _ => None,
                    })
                    .collect();
                profiles.sort();
                profiles.dedup();
                let version = match profiles.as_slice() {
                    [one] if one.is_empty() => "no profile".to_owned(),
                    [one] => one.clone(),
                    _ => "mixed".to_owned(),
                };
                ("mcap", version)
            }
            [BagKind::Ros1] => ("rosbag1", "2.0".to_owned()),
            _ => ("rosbag", "mixed".to_owned()),
        };
        FormatInfo {
            format: format.to_owned(),
            version,
        }
    }

    /// The episodes: one per bag, or one per window when splitting.
    pub fn entries(&self) -> &[EpisodeEntry] {
        &self.entries
    }

    #[expect(
        clippy::too_many_lines,
        reason = "the one pass over the storage files and what it found, top to bottom"
    )]
    /// Reads one episode: one pass over its bag's storage files (only the chunks overlapping
    /// its window, when split), decoding the topics that map to streams.
    pub fn read_episode(&self, entry: &EpisodeEntry) -> Result<Episode, EpisodeReadError> {
        let plan = usize::try_from(entry.index)
            .ok()
            .and_then(|index| self.plans.get(index).zip(self.entries.get(index)))
            .filter(|(_, known)| known.id == entry.id)
            .map(|(plan, _)| plan)
            .ok_or_else(|| EpisodeReadError {
                path: entry.file.clone(),
                stream: None,
                message: format!("episode `{}` is not in this dataset", entry.id),
                hint: "list the episodes again; the dataset changed".to_owned(),
            })?;
        let bag = self.bags.get(plan.bag).ok_or_else(|| EpisodeReadError {
            path: entry.file.clone(),
            stream: None,
            message: "the episode's bag is not in this dataset".to_owned(),
            hint: String::new(),
        })?;
        if let Some(reason) = &bag.refused {
            return Err(EpisodeReadError {
                path: bag.root.clone(),
                stream: None,
                message: reason.clone(),
                hint: refusal_hint(reason),
            });
        }
        let mut episode = Episode {
            meta: EpisodeMetadata {
                dataset: self.name.clone(),
                episode_index: entry.index,
                episode_id: Some(entry.id.clone()),
                ..EpisodeMetadata::default()
            },
            ..Episode::default()
        };
        describe_bag(bag, &mut episode);
        let mut builder = episode::Builder::new(&bag.root);
        let mut integrity = Integrity::default();
        let overrides = bag_encodings(bag);
        let per_message_zstd = bag
            .info
            .as_ref()
            .is_some_and(|info| info.compression_mode.eq_ignore_ascii_case("message"));
        for file in &bag.files {
            match file {
                Ok(storage) => {
                    episode.meta.source_files.push(storage.path().to_path_buf());
                    for connection in storage.connections() {
                        builder.declare(&with_encoding(&connection, &overrides));
                    }
                    let mut unreadable = 0_u64;
                    let mut visit = |connection: &Connection, log_time: i64, data: &[u8]| {
                        let connection = with_encoding(connection, &overrides);
                        if per_message_zstd {
                            // rosbag2 `compression_mode: MESSAGE`: each message is a zstd frame.
                            match zstd::stream::decode_all(data) {
                                Ok(plain) => builder.message(&connection, log_time, &plain),
                                Err(_) => unreadable += 1,
                            }
                        } else {
                            builder.message(&connection, log_time, data);
                        }
                    };
                    let found = storage.read(plan.window, &mut visit);
                    if unreadable > 0 {
                        episode.read_issues.push(ReadIssue {
                            kind: ReadIssueKind::Corrupt,
                            stream: None,
                            path: Some(storage.path().to_path_buf()),
                            message: format!("{unreadable} message(s) are not valid zstd frames although the bag says every message is zstd-compressed"),
                            hint: "the bag is damaged".to_owned(),
                        });
                    }
                    merge(&mut integrity, found);
                }
                Err((path, message)) => {
                    episode.meta.source_files.push(path.clone());
                    episode.read_issues.push(ReadIssue {
                        kind: if path.exists() {
                            ReadIssueKind::Corrupt
                        } else {
                            ReadIssueKind::MissingFile
                        },
                        stream: None,
                        path: Some(path.clone()),
                        message: format!("storage file cannot be read: {message}"),
                        hint: "the rest of the bag is read; re-copy the file from the robot"
                            .to_owned(),
                    });
                    integrity.stopped_early = true;
                }
            }
        }
        for (key, value) in &integrity.metadata {
            episode.meta.extra.insert(key.clone(), value.clone());
        }
        for defect in &integrity.defects {
            episode.read_issues.push(ReadIssue {
                kind: ReadIssueKind::Corrupt,
                stream: None,
                path: Some(defect.path.clone()),
                message: defect.message.clone(),
                hint: defect.hint.clone(),
            });
        }
        episode
            .meta
            .extra
            .insert("messages_read".to_owned(), integrity.messages.to_string());
        if let Some(window) = plan.window {
            episode.meta.extra.insert(
                "window".to_owned(),
                format!(
                    "log time {} to {} ns",
                    if window.start == i64::MIN {
                        "the start".to_owned()
                    } else {
                        window.start.to_string()
                    },
                    if window.end == i64::MAX {
                        "the end".to_owned()
                    } else {
                        window.end.to_string()
                    }
                ),
            );
        }
        let declared = if plan.window.is_none() {
            declared_counts(bag)
        } else {
            BTreeMap::new()
        };
        if plan.window.is_none() && !integrity.stopped_early {
            check_declared_span(bag, &integrity, &mut episode);
        }
        builder.finish(&mut episode, &self.options, &declared, &integrity);
        Ok(episode)
    }
}

/// One image message read back from a bag, pixels included (for pixel checks).
#[derive(Debug, Clone, Copy)]
pub struct FrameMessage<'a> {
    /// Log time, ns (as in [`roboqc_model::FrameSource::BagMessages`]).
    pub log_time: i64,
    /// `header.stamp`, ns, when non-zero.
    pub stamp: Option<i64>,
    /// `sensor_msgs/Image`: the pixel encoding (`rgb8`, `mono16`, …); `CompressedImage`: the
    /// format (`jpeg`, `png`).
    pub encoding: &'a str,
    /// Width and height (raw images; for compressed ones, from the JPEG/PNG header if found).
    pub size: Option<(u32, u32)>,
    /// Row length in bytes (raw images), 0 for compressed ones.
    pub step: u32,
    /// Whether `data` is JPEG/PNG rather than raw pixels.
    pub compressed: bool,
    /// `sensor_msgs/Image`'s `is_bigendian` (multi-byte pixels); `false` for compressed ones.
    pub big_endian: bool,
    /// The pixel or encoded bytes.
    pub data: &'a [u8],
}

/// Reads the image messages of `topic` in the bag at `path` (a rosbag2 folder, an `.mcap`,
/// `.db3` or `.bag` file, as in [`roboqc_model::FrameSource::BagMessages`]) and gives each to
/// `visit`, in storage order. Returns how many were given; messages that do not decode are
/// skipped.
pub fn read_frames(
    path: &Path,
    topic: &str,
    visit: &mut dyn FnMut(FrameMessage<'_>),
) -> Result<u64, RosbagError> {
    read_topic(path, topic, None, &mut |_, frame| {
        if let Ok(frame) = frame {
            visit(frame);
        }
    })
}

/// Reads only the image messages of `topic` logged at one of `log_times` (as listed in
/// [`roboqc_model::FrameSource::BagMessages`]) and gives each to `visit` with its log time, in
/// storage order: `Err` for a message on the topic that does not decode as an image (so that a
/// damaged frame is reported as such). Messages of other topics and at other times are not
/// decoded, and storage holding none of the wanted times is skipped where the container allows:
/// an MCAP file with a summary is read only at the chunks whose time range holds a wanted time
/// (seeking through the chunk index), a ROS 1 bag with an index only at the chunks its chunk
/// infos say hold one (a bag without summary or index is read through, its chunks holding none
/// not decompressed); `.db3` rows outside the first to the last wanted time are not queried.
/// Returns how many messages were given.
pub fn read_frames_at(
    path: &Path,
    topic: &str,
    log_times: &[i64],
    visit: &mut dyn FnMut(i64, Result<FrameMessage<'_>, String>),
) -> Result<u64, RosbagError> {
    let mut wanted = log_times.to_vec();
    wanted.sort_unstable();
    wanted.dedup();
    let (Some(&first), Some(&last)) = (wanted.first(), wanted.last()) else {
        return Ok(0);
    };
    let filter = Filter {
        window: Window {
            start: first,
            end: last.saturating_add(1),
        },
        log_times: &wanted,
    };
    read_topic(path, topic, Some(&filter), visit)
}

/// Which messages of a topic [`read_topic`] decodes.
struct Filter<'w> {
    /// Storage outside it is not read.
    window: Window,
    /// Sorted log times to decode.
    log_times: &'w [i64],
}

fn read_topic(
    path: &Path,
    topic: &str,
    filter: Option<&Filter<'_>>,
    visit: &mut dyn FnMut(i64, Result<FrameMessage<'_>, String>),
) -> Result<u64, RosbagError> {
    let bag = open_bag(path, String::new());
    if let Some(reason) = bag.refused {
        return Err(RosbagError::Open {
            hint: refusal_hint(&reason),
            message: reason,
            path: path.to_path_buf(),
        });
    }
    let mut decoder: Option<Result<(msg::MessageSet, msg::Wire, String), String>> = None;
    let mut given = 0_u64;
    for storage in bag.files.iter().flatten() {
        let mut each = |connection: &Connection, log_time: i64, data: &[u8]| {
            if connection.topic != topic
                || filter.is_some_and(|filter| filter.log_times.binary_search(&log_time).is_err())
            {
                return;
            }
            let decoder = decoder.get_or_insert_with(|| {
                episode::decoder_for(connection).map(|(set, wire)| {
                    (
                        (*set).clone(),
                        wire,
                        msg::normalise_type_name(&connection.msg_type),
                    )
                })
            });
            given += 1;
            if let Err(message) = frame_message(decoder.as_ref(), log_time, data, visit) {
                visit(log_time, Err(message));
            }
        };
        storage.read_some(
            filter.map(|filter| filter.window),
            filter.map(|filter| filter.log_times),
            &mut each,
        );
    }
    Ok(given)
}

/// Gives `visit` one serialised image message as a [`FrameMessage`] borrowing its bytes from the
/// decoded tree; `Err` when it is not one.
fn frame_message(
    decoder: Result<&(msg::MessageSet, msg::Wire, String), &String>,
    log_time: i64,
    data: &[u8],
    visit: &mut dyn FnMut(i64, Result<FrameMessage<'_>, String>),
) -> Result<(), String> {
    let (set, wire, type_name) =
        decoder.map_err(|reason| format!("the topic's messages cannot be decoded: {reason}"))?;
    let decoded = msg::decode(set, *wire, data)
        .map_err(|error| format!("the {type_name} message does not decode: {error}"))?;
    let stamp = decoded
        .path("header.stamp")
        .and_then(msg::Value::stamp_nanos)
        .filter(|&stamp| stamp != 0);
    let text = |name: &str| {
        decoded
            .get(name)
            .and_then(msg::Value::as_str)
            .unwrap_or_default()
    };
    let bytes = decoded
        .get("data")
        .and_then(msg::Value::as_bytes)
        .ok_or_else(|| format!("the {type_name} message has no `data` bytes"))?;
    let frame = match type_name.as_str() {
        "sensor_msgs/Image" => FrameMessage {
            log_time,
            stamp,
            encoding: text("encoding"),
            size: decoded
                .f64("width")
                .zip(decoded.f64("height"))
                .map(|(width, height)| (width as u32, height as u32)),
            step: decoded.f64("step").unwrap_or(0.0) as u32,
            compressed: false,
            big_endian: decoded.f64("is_bigendian").is_some_and(|flag| flag != 0.0),
            data: bytes,
        },
        "sensor_msgs/CompressedImage" => FrameMessage {
            log_time,
            stamp,
            encoding: text("format"),
            size: msg::views::image_size(bytes),
            step: 0,
            compressed: true,
            big_endian: false,
            data: bytes,
        },
        other => return Err(format!("{other} is not an image message type")),
    };
    visit(log_time, Ok(frame));
    Ok(())
}

/// Per-topic serialisation formats from `metadata.yaml`, which rosbag2 treats as authoritative.
fn bag_encodings(bag: &Bag) -> BTreeMap<String, String> {
    bag.info
        .iter()
        .flat_map(|info| info.topics_with_message_count.iter())
        .filter(|topic| !topic.topic_metadata.serialization_format.is_empty())
        .map(|topic| {
            (
                topic.topic_metadata.name.clone(),
                topic.topic_metadata.serialization_format.clone(),
            )
        })
        .collect()
}

fn with_encoding<'c>(
    connection: &'c Connection,
    overrides: &BTreeMap<String, String>,
) -> Cow<'c, Connection> {
    match overrides.get(&connection.topic) {
        Some(encoding) if *encoding != connection.encoding => Cow::Owned(Connection {
            encoding: encoding.clone(),
            ..connection.clone()
        }),
        _ => Cow::Borrowed(connection),
    }
}

/// `metadata.yaml`'s `starting_time` and `duration` against the log times the storage holds
/// (exactly: rosbag2 writes the first log time and the last minus the first).
fn check_declared_span(bag: &Bag, integrity: &Integrity, episode: &mut Episode) {
    let (Some(info), Some(first), Some(last)) =
        (&bag.info, integrity.first_log_time, integrity.last_log_time)
    else {
        return;
    };
    let start = info.starting_time.nanoseconds_since_epoch;
    let end = start.saturating_add(info.duration.nanoseconds);
    if start != first || end != last {
        episode.read_issues.push(ReadIssue {
            kind: ReadIssueKind::Corrupt,
            stream: None,
            path: Some(bag.root.join("metadata.yaml")),
            message: format!(
                "metadata.yaml says the bag spans {start} to {end} ns since the epoch, but its messages span {first} to {last}"
            ),
            hint: "metadata.yaml is stale or was edited; `ros2 bag reindex` rewrites it".to_owned(),
        });
    }
}

fn declared_counts(bag: &Bag) -> BTreeMap<String, u64> {
    bag.info
        .iter()
        .flat_map(|info| info.topics_with_message_count.iter())
        .map(|topic| (topic.topic_metadata.name.clone(), topic.message_count))
        .collect()
}

fn merge(total: &mut Integrity, found: Integrity) {
    total.defects.extend(found.defects);
    total.messages += found.messages;
    total.first_log_time = match (total.first_log_time, found.first_log_time) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    total.last_log_time = match (total.last_log_time, found.last_log_time) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    };
    total.stopped_early |= found.stopped_early;
    total.metadata.extend(found.metadata);
}

fn describe_bag(bag: &Bag, episode: &mut Episode) {
    let extra = &mut episode.meta.extra;
    if let Some(info) = &bag.info {
        extra.insert("rosbag2.version".to_owned(), info.version.to_string());
        extra.insert(
            "rosbag2.storage".to_owned(),
            info.storage_identifier.clone(),
        );
        if !info.ros_distro.is_empty() {
            extra.insert("rosbag2.ros_distro".to_owned(), info.ros_distro.clone());
        }
        extra.insert(
            "rosbag2.message_count".to_owned(),
            info.message_count.to_string(),
        );
        extra.insert(
            "rosbag2.starting_time_nanos".to_owned(),
            info.starting_time.nanoseconds_since_epoch.to_string(),
        );
        extra.insert(
            "rosbag2.duration_nanos".to_owned(),
            info.duration.nanoseconds.to_string(),
        );
        if let Some(custom) = &info.custom_data {
            for (key, value) in custom {
                episode.meta.apply_key(key, &value.to_string());
            }
        }
    }
    for file in bag.files.iter().flatten() {
        if let StorageFile::Mcap { summary, path } = file {
            let name = path
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
            let extra = &mut episode.meta.extra;
            extra.insert(format!("mcap.profile:{name}"), summary.profile.clone());
            extra.insert(format!("mcap.library:{name}"), summary.library.clone());
            if let Some(missing) = &summary.missing {
                extra.insert(
                    format!("mcap.summary:{name}"),
                    format!("unusable: {missing}"),
                );
            }
        }
    }
}

/// The task `custom_data` names (under any spelling `EpisodeMetadata::apply_key` knows).
fn task_of(bag: &Bag) -> Option<String> {
    let custom = bag.info.as_ref()?.custom_data.as_ref()?;
    let mut meta = EpisodeMetadata::default();
    for (key, value) in custom {
        meta.apply_key(key, &value.to_string());
    }
    meta.task
}

fn refusal_hint(reason: &str) -> String {
    if reason.contains("serialization format") {
        "rosbag2 writes `cdr`; a bag with another serialization format cannot be decoded".to_owned()
    } else if reason.contains("metadata.yaml") {
        "fix or regenerate metadata.yaml (`ros2 bag reindex`)".to_owned()
    } else {
        "check the file; it may be truncated, corrupt or not a ROS bag".to_owned()
    }
}

/// The largest `metadata.yaml` read (the recorder writes a few kilobytes).
const METADATA_MAX_BYTES: u64 = 64 << 20;

fn is_bag_file(path: &Path) -> bool {
    (has_extension(path, "mcap") || has_extension(path, "bag") || has_extension(path, "db3"))
        && (container::mcap_file::has_magic(path)
            || container::ros1::has_magic(path)
            || has_extension(path, "db3"))
}

/// Bags under `dir`: folders with a `metadata.yaml` (not descended), bag files, and folders of
/// rosbag2 storage files without metadata (split files `x_0`, `x_1`, … together as one bag).
///
/// A symlink loop is walked once ([`files::Visited`]); a symlink leading out of `dir` is listed
/// so that opening it is refused with a message saying where it leads.
fn find_bags(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let confinement = files::Confinement::new(dir);
    let mut visited = files::Visited::default();
    walk(dir, 0, &mut found, &confinement, &mut visited);
    found.sort();
    found.dedup();
    found
}

fn walk(
    dir: &Path,
    depth: usize,
    found: &mut Vec<PathBuf>,
    confinement: &files::Confinement,
    visited: &mut files::Visited,
) {
    if confinement.check(dir).is_err() {
        found.push(dir.to_path_buf());
        return;
    }
    if !visited.enter(dir) {
        return;
    }
    if dir.join("metadata.yaml").is_file() {
        found.push(dir.to_path_buf());
        return;
    }
    let Ok(read) = std::fs::read_dir(dir) else {
        return;
    };
    let mut children: Vec<PathBuf> = read.flatten().map(|entry| entry.path()).collect();
    children.sort();
    let mut split_groups: BTreeMap<String, usize> = BTreeMap::new();
    for child in &children {
        if child.is_file()
            && is_bag_file(child)
            && !has_extension(child, "bag")
            && let Some(prefix) = split_prefix(child)
        {
            *split_groups.entry(prefix).or_default() += 1;
        }
    }
    for child in children {
        if child.is_dir() {
            if depth < MAX_DEPTH {
                walk(&child, depth + 1, found, confinement, visited);
            }
        } else if confinement.check(&child).is_err() {
            if has_extension(&child, "mcap")
                || has_extension(&child, "bag")
                || has_extension(&child, "db3")
            {
                found.push(child);
            }
        } else if !child.is_file()
            && child.exists()
            && (has_extension(&child, "mcap")
                || has_extension(&child, "bag")
                || has_extension(&child, "db3"))
        {
            // A FIFO, socket or device named like a bag: listed, so that opening it is refused
            // with that said (it is never opened).
            found.push(child);
        } else if is_bag_file(&child) {
            match split_prefix(&child) {
                Some(prefix) if split_groups.get(&prefix).copied().unwrap_or(0) > 1 => {
                    // The folder is one split bag without metadata: it is listed once.
                    if !found.iter().any(|known| known == dir) {
                        found.push(dir.to_path_buf());
                    }
                }
                _ => found.push(child),
            }
        }
    }
}

/// `name_3.mcap` → `name.mcap` (rosbag2's split-file naming).
fn split_prefix(path: &Path) -> Option<String> {
    let stem = path.file_stem()?.to_str()?;
    let extension = path.extension()?.to_str()?;
    let (prefix, number) = stem.rsplit_once('_')?;
    number
        .chars()
        .all(|c| c.is_ascii_digit())
        .then(|| format!("{prefix}.{extension}"))
        .filter(|_| !number.is_empty())
}

/// A bag that is not opened, and why.
fn refused_bag(path: &Path, label: String, message: String) -> Bag {
    Bag {
        root: path.to_path_buf(),
        label,
        kind: BagKind::Mcap,
        info: None,
        files: Vec::new(),
        refused: Some(message),
    }
}

#[expect(
    clippy::too_many_lines,
    reason = "the three kinds of bag folder, each a short branch"
)]
fn open_bag(path: &Path, label: String) -> Bag {
    let mut bag = Bag {
        root: path.to_path_buf(),
        label,
        kind: BagKind::Mcap,
        info: None,
        files: Vec::new(),
        refused: None,
    };
    // Not `is_file`: a FIFO or device named like a bag goes to `StorageFile::open`, which
    // refuses it without opening it.
    if !path.is_dir() {
        bag.kind = if container::ros1::has_magic(path) {
            BagKind::Ros1
        } else if has_extension(path, "db3") {
            BagKind::Rosbag2
        } else {
            BagKind::Mcap
        };
        match StorageFile::open(path) {
            Ok(file) => bag.files.push(Ok(file)),
            Err(message) => bag.refused = Some(message),
        }
        return bag;
    }
    let metadata_path = path.join("metadata.yaml");
    bag.kind = BagKind::Rosbag2;
    let file_names: Vec<PathBuf> = if metadata_path.is_file() {
        let parsed = files::read_regular_text(&metadata_path, METADATA_MAX_BYTES)
            .map_err(|error| error.to_string())
            .and_then(|text| metadata::parse(&text));
        match parsed {
            Ok(info) => {
                let names = if info.relative_file_paths.is_empty() {
                    info.files.iter().map(|file| file.path.clone()).collect()
                } else {
                    info.relative_file_paths.clone()
                };
                let formats: Vec<&str> = info
                    .topics_with_message_count
                    .iter()
                    .map(|topic| topic.topic_metadata.serialization_format.as_str())
                    .collect();
                if !formats.is_empty()
                    && formats
                        .iter()
                        .all(|format| *format != "cdr" && *format != "ros1")
                {
                    bag.refused = Some(format!(
                        "metadata.yaml gives serialization format `{}` for all {} topic(s); roboqc decodes `cdr`",
                        formats.first().copied().unwrap_or_default(),
                        formats.len()
                    ));
                }
                let mode = info.compression_mode.to_ascii_lowercase();
                if mode == "message" && !info.compression_format.eq_ignore_ascii_case("zstd") {
                    bag.refused = Some(format!(
                        "the bag compresses every message with `{}` (compression_mode MESSAGE); roboqc reads zstd only",
                        info.compression_format
                    ));
                }
                if mode == "file" {
                    bag.refused = Some(format!(
                        "the bag's files are compressed whole with `{}` (compression_mode FILE); decompress them first (`ros2 bag decompress`)",
                        info.compression_format
                    ));
                }
                bag.info = Some(info);
                let confinement = files::Confinement::new(path);
                let mut inside = Vec::new();
                for name in &names {
                    let file = path.join(name);
                    match files::check_relative(Path::new(name))
                        .and_then(|()| confinement.check(&file))
                    {
                        Ok(()) => inside.push(file),
                        Err(message) => bag.files.push(Err((
                            file,
                            format!(
                                "metadata.yaml lists a storage file outside the bag: {message}"
                            ),
                        ))),
                    }
                }
                if inside.is_empty() && !names.is_empty() && bag.refused.is_none() {
                    bag.refused = Some(format!(
                        "every storage file metadata.yaml lists is outside the bag folder ({}); refused",
                        names.join(", ")
                    ));
                }
                inside
            }
            Err(message) => {
                bag.refused = Some(format!("metadata.yaml does not parse: {message}"));
                return bag;
            }
        }
    } else {
        let Ok(read) = std::fs::read_dir(path) else {
            bag.refused = Some("the folder cannot be listed".to_owned());
            return bag;
        };
        let mut files: Vec<PathBuf> = read
            .flatten()
            .map(|entry| entry.path())
            .filter(|file| file.is_file() && is_bag_file(file))
            .collect();
        files.sort_by_key(|file| {
            let number = file
                .file_stem()
                .and_then(|stem| stem.to_str())
                .and_then(|stem| stem.rsplit_once('_'))
                .and_then(|(_, number)| number.parse::<u64>().ok())
                .unwrap_or(0);
            (number, file.clone())
        });
        bag.kind = if files.iter().all(|file| has_extension(file, "mcap")) {
            BagKind::Mcap
        } else {
            BagKind::Rosbag2
        };
        files
    };
    if file_names.is_empty() && bag.refused.is_none() {
        bag.refused = Some("metadata.yaml lists no storage files".to_owned());
    }
    for file in file_names {
        if !file.exists() {
            bag.files.push(Err((
                file.clone(),
                "the file metadata.yaml lists is not there".to_owned(),
            )));
            continue;
        }
        match StorageFile::open(&file) {
            Ok(storage) => bag.files.push(Ok(storage)),
            Err(message) => bag.files.push(Err((file, message))),
        }
    }
    if bag.refused.is_none() && bag.files.iter().all(Result::is_err) {
        let reasons: Vec<String> = bag
            .files
            .iter()
            .filter_map(|file| file.as_ref().err())
            .map(|(file, message)| format!("{}: {message}", file.display()))
            .collect();
        bag.refused = Some(format!(
            "no storage file can be read ({})",
            reasons.join("; ")
        ));
    }
    bag
}

fn split_of(options: &ReadOptions) -> Result<Split, RosbagError> {
    if let Some(topic) = options.streams.get(SPLIT_TOPIC_KEY) {
        if topic.trim().is_empty() {
            return Err(RosbagError::Option {
                key: SPLIT_TOPIC_KEY.to_owned(),
                value: topic.clone(),
                reason: "the topic is empty".to_owned(),
            });
        }
        return Ok(Split::MarkerTopic(topic.clone()));
    }
    if let Some(gap) = options.streams.get(SPLIT_GAP_KEY) {
        let secs: f64 = gap.trim().parse().map_err(|_| RosbagError::Option {
            key: SPLIT_GAP_KEY.to_owned(),
            value: gap.clone(),
            reason: "not a number".to_owned(),
        })?;
        if !(secs > 0.0 && secs.is_finite()) {
            return Err(RosbagError::Option {
                key: SPLIT_GAP_KEY.to_owned(),
                value: gap.clone(),
                reason: "the gap must be a positive number of seconds".to_owned(),
            });
        }
        return Ok(Split::Gap((secs * 1e9) as i64));
    }
    Ok(Split::WholeBag)
}

/// Episode windows of one bag: a pass over its log times (nothing is decoded).
fn split_windows(bag: &Bag, split: &Split) -> Vec<Window> {
    let mut times = Vec::new();
    let mut markers = Vec::new();
    for storage in bag.files.iter().flatten() {
        let mut visit = |connection: &Connection, log_time: i64, _: &[u8]| {
            times.push(log_time);
            if let Split::MarkerTopic(topic) = split
                && connection.topic == *topic
            {
                markers.push(log_time);
            }
        };
        storage.read(None, &mut visit);
    }
    times.sort_unstable();
    markers.sort_unstable();
    let (Some(&first), Some(&last)) = (times.first(), times.last()) else {
        return vec![Window {
            start: i64::MIN,
            end: i64::MAX,
        }];
    };
    let mut starts: Vec<i64> = match split {
        Split::WholeBag => Vec::new(),
        Split::MarkerTopic(_) => markers,
        Split::Gap(gap) => times
            .windows(2)
            .filter_map(|pair| match pair {
                [a, b] if b - a > *gap => Some(*b),
                _ => None,
            })
            .collect(),
    };
    if starts.first().is_none_or(|&start| start > first) {
        starts.insert(0, first);
    }
    starts.dedup();
    let mut windows: Vec<Window> = starts
        .windows(2)
        .filter_map(|pair| match pair {
            [a, b] => Some(Window { start: *a, end: *b }),
            _ => None,
        })
        .collect();
    if let Some(&start) = starts.last() {
        windows.push(Window {
            start,
            end: last.saturating_add(1).max(start + 1),
        });
    }
    // The first and last window are open-ended so that nothing falls outside.
    if let Some(window) = windows.first_mut() {
        window.start = i64::MIN;
    }
    if let Some(window) = windows.last_mut() {
        window.end = i64::MAX;
    }
    windows
}
