//! Turning one episode's table, videos and meta into an [`Episode`].

use std::path::{Path, PathBuf};

use roboqc_model::{
    ChannelRef, ColumnKind, Declared, DeclaredShape, Episode, EpisodeMetadata, EpisodeReadError,
    FrameData, FrameSource, NumericData, ReadIssue, ReadIssueKind, Stream, StreamData, StreamRoles,
    TimeProvenance, Timestamps,
};

use crate::LeRobotDataset;
use crate::column_kinds::column_kinds;
use crate::info::{Feature, FeatureClass, Layout, TemplateValue, fill_template};
use crate::meta::{EpisodeRecord, VideoSpan};
use crate::table::{Request, Selection, Table, read_table};
use crate::video::{TOLERANCE_SECS, frame_times};

/// LeRobot's default `video_path` per layout, for an `info.json` that has none.
const DEFAULT_VIDEO_PATH_V2: &str =
    "videos/chunk-{episode_chunk:03d}/{video_key}/episode_{episode_index:06d}.mp4";
const DEFAULT_VIDEO_PATH_V3: &str =
    "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4";

#[expect(
    clippy::too_many_lines,
    reason = "one pass over the features in info.json order; splitting it would scatter the issue bookkeeping"
)]
pub(crate) fn read(
    dataset: &LeRobotDataset,
    record: &EpisodeRecord,
) -> Result<Episode, EpisodeReadError> {
    let info = &dataset.info;
    let data_path = dataset
        .data_path(record)
        .map_err(|message| EpisodeReadError {
            path: dataset.root.join("meta/info.json"),
            stream: None,
            message,
            hint: "fix `data_path` in meta/info.json".to_owned(),
        })?;

    let numeric: Vec<&Feature> = info
        .features
        .iter()
        .filter(|feature| !feature.is_bookkeeping() && feature.class() == FeatureClass::Numeric)
        .collect();
    let mut requests: Vec<Request<'_>> = numeric
        .iter()
        .map(|feature| Request {
            name: &feature.name,
            dims: Some(feature.declared_dims()),
        })
        .collect();
    for name in ["timestamp", "frame_index", "task_index"] {
        requests.push(Request {
            name,
            dims: Some(1),
        });
    }
    let selection = record.v3.as_ref().map(|location| Selection {
        episode: record.index as i64,
        index_range: location.from_index.zip(location.to_index),
    });
    dataset
        .confinement
        .check(&data_path)
        .map_err(|message| EpisodeReadError {
            path: data_path.clone(),
            stream: None,
            message: format!("the data file of episode {}: {message}", record.index),
            hint: "replace the symlink with the file itself, inside the dataset's folder"
                .to_owned(),
        })?;
    // A missing file is told apart only once opening it failed.
    let mut table = read_table(&data_path, &requests, selection).map_err(|message| {
        let (message, hint) = if data_path.is_file() {
            (
                message,
                "the file is truncated or is not parquet: download or export this episode again",
            )
        } else if data_path.exists() {
            // A FIFO, socket, device or folder where the parquet file should be.
            (
                format!("the data file of episode {}: {message}", record.index),
                "replace it with the episode's parquet file",
            )
        } else {
            (
                format!("the data file of episode {} is missing", record.index),
                "the dataset is incomplete: download it again (data files are often in Git LFS: `git lfs pull`)",
            )
        };
        EpisodeReadError {
            path: data_path.clone(),
            stream: None,
            message,
            hint: hint.to_owned(),
        }
    })?;

    let mut issues = Vec::new();
    let (timestamps, frame_index) = table_timestamps(&table, dataset.fps);
    if table.rows == 0 {
        issues.push(ReadIssue {
            kind: ReadIssueKind::Empty,
            stream: None,
            path: Some(data_path.clone()),
            message: format!("episode {} has no rows in its data file", record.index),
            hint: "re-record the episode or remove it from the dataset's meta files".to_owned(),
        });
    }

    let mut streams = Vec::new();
    for feature in &numeric {
        if feature.shape.len() > 1 {
            issues.push(ReadIssue {
                kind: ReadIssueKind::WrongType,
                stream: Some(feature.name.clone()),
                path: Some(data_path.clone()),
                message: format!(
                    "feature {} has shape {:?}; roboqc reads only one-dimensional numeric features",
                    feature.name, feature.shape
                ),
                hint: "flatten the feature to shape [D] if it should be checked".to_owned(),
            });
            continue;
        }
        match table.take_column(&feature.name) {
            Some(Ok(column)) => {
                let dims = column.dims.max(1);
                match NumericData::new(dims, column.values, feature.names.clone()) {
                    Ok(data) => streams.push(Stream {
                        name: feature.name.clone(),
                        timestamps: timestamps.clone(),
                        frame_index: frame_index.clone(),
                        unit: None,
                        data: StreamData::Numeric(data.with_kinds(kinds_of(feature, dims))),
                    }),
                    Err(error) => issues.push(wrong_type(feature, &data_path, &error.to_string())),
                }
            }
            Some(Err(error)) if error != "absent" => {
                issues.push(wrong_type(feature, &data_path, &error));
            }
            _ => issues.push(ReadIssue {
                kind: ReadIssueKind::MissingStream,
                stream: Some(feature.name.clone()),
                path: Some(data_path.clone()),
                message: format!(
                    "feature {} is declared in meta/info.json but the data file has no such column",
                    feature.name
                ),
                hint: "remove the feature from meta/info.json or re-export the episode with it"
                    .to_owned(),
            }),
        }
    }

    let mut source_files = vec![data_path.clone()];
    for feature in &info.features {
        match feature.class() {
            FeatureClass::Video => {
                let (stream, issue, file) = camera(dataset, record, feature);
                streams.push(stream);
                issues.extend(issue);
                source_files.extend(file);
            }
            FeatureClass::Image => {
                if table.present.contains(&feature.name) {
                    streams.push(Stream {
                        name: feature.name.clone(),
                        timestamps: timestamps.clone(),
                        frame_index: frame_index.clone(),
                        unit: None,
                        data: StreamData::Frames(FrameData {
                            source: FrameSource::Table {
                                path: data_path.clone(),
                                column: feature.name.clone(),
                            },
                            count: table.rows,
                            size: frame_size(feature),
                            encoding: Some("png".to_owned()),
                        }),
                    });
                } else {
                    issues.push(ReadIssue {
                        kind: ReadIssueKind::MissingStream,
                        stream: Some(feature.name.clone()),
                        path: Some(data_path.clone()),
                        message: format!(
                            "image feature {} is declared in meta/info.json but the data file has no such column",
                            feature.name
                        ),
                        hint: "remove the feature from meta/info.json or re-export the episode with it".to_owned(),
                    });
                }
            }
            FeatureClass::Numeric | FeatureClass::Other => {}
        }
    }
    source_files.push(dataset.root.join("meta/info.json"));
    source_files.push(dataset.root.join(&*record.meta_source));

    let task = dataset.task_of(record).or_else(|| {
        // v2.0 exports without `tasks` in episodes.jsonl: the first row's task_index says.
        let index = table.column("task_index")?.as_ref().ok()?.values.first()?;
        dataset.tasks.get(&(*index as u64)).cloned()
    });
    let mut meta = EpisodeMetadata {
        dataset: dataset.name.clone(),
        episode_index: record.index,
        episode_id: Some(crate::episode_id(record.index)),
        task,
        robot_type: info.robot_type.clone(),
        fps: Some(dataset.fps),
        split: info
            .splits
            .iter()
            .find(|(_, start, end)| (*start..*end).contains(&record.index))
            .map(|(name, _, _)| name.clone()),
        source_files,
        ..EpisodeMetadata::default()
    };
    for (key, value) in &record.extra {
        meta.apply_key(key, value);
    }

    let declared = declared(dataset, record);
    let roles = roles(&streams);
    Ok(Episode {
        meta,
        streams,
        roles,
        declared,
        read_issues: issues,
    })
}

/// The kinds of a feature's `dims` columns: those worked out at opening, unless the data holds
/// another number of columns than the declaration.
fn kinds_of(feature: &Feature, dims: usize) -> Vec<ColumnKind> {
    if feature.kinds.len() == dims {
        feature.kinds.clone()
    } else {
        column_kinds(&feature.name, &feature.names, dims)
    }
}

fn wrong_type(feature: &Feature, path: &Path, error: &str) -> ReadIssue {
    ReadIssue {
        kind: ReadIssueKind::WrongType,
        stream: Some(feature.name.clone()),
        path: Some(path.to_path_buf()),
        message: format!(
            "column {} does not match its declaration ({} {:?}): {error}",
            feature.name, feature.dtype, feature.shape
        ),
        hint: "re-export the episode so the column matches meta/info.json, or fix the declaration"
            .to_owned(),
    }
}

/// The table's timestamps and frame indices (see [`timestamps_are_nominal`]).
fn table_timestamps(table: &Table, fps: f64) -> (Timestamps, Option<Vec<i64>>) {
    // Borrowed, not copied: only the `i64` frame indices below are kept.
    let frame_index: Option<&[f64]> = table
        .column("frame_index")
        .and_then(|column| column.as_ref().ok())
        .map(|column| column.values.as_slice());
    let timestamps = match table
        .column("timestamp")
        .and_then(|column| column.as_ref().ok())
    {
        Some(column) => {
            let provenance = if timestamps_are_nominal(&column.values, frame_index, fps) {
                TimeProvenance::Nominal
            } else {
                TimeProvenance::Recorded
            };
            Timestamps::from_secs(column.values.iter().copied(), provenance)
        }
        None => Timestamps::nominal(table.rows, fps),
    };
    let frame_index = frame_index.map(|values| values.iter().map(|&v| v as i64).collect());
    (timestamps, frame_index)
}

/// LeRobot's recorder writes `timestamp = frame_index / fps` exactly, so a column on that grid
/// (within LeRobot's own 1e-4 s tolerance, which absorbs float32 rounding) carries no timing
/// information; anything off the grid was measured by someone. Without a `frame_index` column
/// the row position stands in for it.
pub(crate) fn timestamps_are_nominal(secs: &[f64], frame_index: Option<&[f64]>, fps: f64) -> bool {
    let on_grid = |t: f64, frame: f64| (t - frame / fps).abs() <= TOLERANCE_SECS;
    if let Some(index) = frame_index
        && index.len() >= secs.len()
    {
        // The usual case, a frame index per row, without the per-row lookup below.
        return secs.iter().zip(index).all(|(&t, &frame)| on_grid(t, frame));
    }
    secs.iter().enumerate().all(|(row, &t)| {
        let frame = frame_index
            .and_then(|index| index.get(row).copied())
            .unwrap_or(row as f64);
        on_grid(t, frame)
    })
}

/// Whether `name` is LeRobot's action feature (`actions` in some exports).
fn is_action(name: &str) -> bool {
    name.eq_ignore_ascii_case("action") || name.eq_ignore_ascii_case("actions")
}

/// Whether `name` is LeRobot's robot state feature (`state` in some exports).
fn is_state(name: &str) -> bool {
    name.eq_ignore_ascii_case("observation.state") || name.eq_ignore_ascii_case("state")
}

/// Roles from the streams that were actually read: the action and state features, the
/// `gripper`-named columns of the state (else of the action), and a three-wide `eef_pos` /
/// `ee_pos` feature. (The columns' kinds say more, e.g. that a humanoid's hand joints are
/// grippers; the roles stay what checks have always been given.)
pub(crate) fn roles(streams: &[Stream]) -> StreamRoles {
    let numeric = |wanted: fn(&str) -> bool| {
        streams.iter().find_map(|stream| match &stream.data {
            StreamData::Numeric(data) if wanted(&stream.name) => Some((stream, data)),
            _ => None,
        })
    };
    let action = numeric(is_action);
    let state = numeric(is_state);
    let grippers = state
        .or(action)
        .map(|(stream, data)| {
            data.names()
                .iter()
                .enumerate()
                .filter(|(_, name)| name.to_ascii_lowercase().contains("gripper"))
                .map(|(dim, _)| ChannelRef::columns(stream.name.clone(), vec![dim]))
                .collect()
        })
        .unwrap_or_default();
    let ee_position = streams.iter().find_map(|stream| {
        let lower = stream.name.to_ascii_lowercase();
        match &stream.data {
            StreamData::Numeric(data)
                if data.dims() == 3 && (lower.contains("eef_pos") || lower.contains("ee_pos")) =>
            {
                Some(ChannelRef::whole(stream.name.clone()))
            }
            _ => None,
        }
    });
    StreamRoles {
        action: action.map(|(stream, _)| ChannelRef::whole(stream.name.clone())),
        grippers,
        ee_position,
        joint_positions: state.map(|(stream, _)| ChannelRef::whole(stream.name.clone())),
    }
}

fn frame_size(feature: &Feature) -> Option<(u32, u32)> {
    if let (Some(width), Some(height)) = (feature.video.width, feature.video.height) {
        return Some((width, height));
    }
    // Without an `info` block, the shape's `names` say which axis is which.
    let axis = |wanted: &str| {
        let position = feature.names.iter().position(|name| name == wanted)?;
        u32::try_from(*feature.shape.get(position)?).ok()
    };
    Some((axis("width")?, axis("height")?))
}

/// A camera stream, the read issue it comes with (if any), and the video file read (if any).
#[expect(
    clippy::too_many_lines,
    reason = "the three outcomes (present, misplaced, missing) read best side by side"
)]
fn camera(
    dataset: &LeRobotDataset,
    record: &EpisodeRecord,
    feature: &Feature,
) -> (Stream, Option<ReadIssue>, Option<PathBuf>) {
    let key = feature.name.as_str();
    let (template, span) = match &record.v3 {
        None => (
            dataset
                .info
                .video_path
                .as_deref()
                .unwrap_or(DEFAULT_VIDEO_PATH_V2),
            VideoSpan::default(),
        ),
        Some(location) => (
            dataset
                .info
                .video_path
                .as_deref()
                .unwrap_or(DEFAULT_VIDEO_PATH_V3),
            location.videos.get(key).copied().unwrap_or(VideoSpan {
                chunk: location.data_chunk,
                file: location.data_file,
                from_secs: 0.0,
                to_secs: None,
            }),
        ),
    };
    let relative = match dataset.info.layout {
        Layout::V2 => fill_template(
            template,
            &[
                (
                    "episode_chunk",
                    TemplateValue::Int(record.index / dataset.info.chunks_size),
                ),
                ("episode_index", TemplateValue::Int(record.index)),
                ("video_key", TemplateValue::Text(key)),
            ],
        ),
        Layout::V3 => fill_template(
            template,
            &[
                ("chunk_index", TemplateValue::Int(span.chunk)),
                ("file_index", TemplateValue::Int(span.file)),
                ("video_key", TemplateValue::Text(key)),
            ],
        ),
    };
    let to_secs = span.to_secs;
    let base = |source: FrameSource, times: Vec<f64>| Stream {
        name: key.to_owned(),
        // Nominal: LeRobot encodes a fixed-rate image sequence, so the container's presentation
        // times are `i / fps` by construction and say nothing about when frames were captured.
        timestamps: Timestamps::from_secs(times.iter().copied(), TimeProvenance::Nominal),
        frame_index: None,
        unit: None,
        data: StreamData::Frames(FrameData {
            source,
            count: times.len(),
            size: frame_size(feature),
            encoding: feature.video.codec.clone(),
        }),
    };
    let expected = match relative.and_then(|relative| {
        let relative = PathBuf::from(relative);
        crate::files::check_relative(&relative)
            .map(|()| relative)
            .map_err(|message| format!("`video_path` fills to {message}"))
    }) {
        Ok(relative) => relative,
        Err(message) => {
            let path = dataset.root.join("meta/info.json");
            let issue = ReadIssue {
                kind: ReadIssueKind::MissingFile,
                stream: Some(key.to_owned()),
                path: Some(path.clone()),
                message: format!("cannot locate the video for camera {key}: {message}"),
                hint: "fix `video_path` in meta/info.json".to_owned(),
            };
            return (
                base(FrameSource::Missing { path }, Vec::new()),
                Some(issue),
                None,
            );
        }
    };
    let expected_path = dataset.root.join(&expected);
    let (path, issue) = if expected_path.is_file() {
        (expected_path.clone(), None)
    } else if let Err(error) = crate::files::open_regular(&expected_path)
        && expected_path.exists()
    {
        // A FIFO, socket, device or folder where the video should be: never opened.
        let issue = ReadIssue {
            kind: ReadIssueKind::MissingFile,
            stream: Some(key.to_owned()),
            path: Some(expected_path.clone()),
            message: format!(
                "video for camera {key} is {error}: {}",
                expected_path.display()
            ),
            hint: "replace it with the camera's MP4 file".to_owned(),
        };
        return (
            base(
                FrameSource::Missing {
                    path: expected_path,
                },
                Vec::new(),
            ),
            Some(issue),
            None,
        );
    } else if let Some(found) = misplaced_video(&dataset.videos_on_disk, &expected, key) {
        let found_path = dataset.root.join(found);
        let issue = ReadIssue {
            kind: ReadIssueKind::MissingFile,
            stream: Some(key.to_owned()),
            path: Some(expected_path.clone()),
            message: format!(
                "video for camera {key} is not where meta/info.json `video_path` ({template}) puts it: expected {}, found {}",
                expected.display(),
                found.display()
            ),
            hint: format!(
                "move the videos into the `video_path` layout (LeRobot will not find them where they are), or correct `video_path` in meta/info.json; roboqc read {} for now",
                found.display()
            ),
        };
        (found_path, Some(issue))
    } else {
        let issue = ReadIssue {
            kind: ReadIssueKind::MissingFile,
            stream: Some(key.to_owned()),
            path: Some(expected_path.clone()),
            message: format!(
                "video for camera {key} is missing: {}",
                expected_path.display()
            ),
            hint: "the dataset was copied without this video: download it again (videos are often in Git LFS: `git lfs pull`)".to_owned(),
        };
        return (
            base(
                FrameSource::Missing {
                    path: expected_path,
                },
                Vec::new(),
            ),
            Some(issue),
            None,
        );
    };
    if let Err(message) = dataset.confinement.check(&path) {
        let issue = ReadIssue {
            kind: ReadIssueKind::MissingFile,
            stream: Some(key.to_owned()),
            path: Some(path.clone()),
            message: format!("video for camera {key}: {message}"),
            hint: "replace the symlink with the video itself, inside the dataset's folder"
                .to_owned(),
        };
        return (
            base(FrameSource::Missing { path }, Vec::new()),
            Some(issue),
            None,
        );
    }
    let source = FrameSource::Video {
        path: path.clone(),
        from_secs: span.from_secs,
        to_secs,
    };
    match frame_times(&path, span.from_secs, to_secs) {
        Ok(times) => (base(source, times), issue, Some(path)),
        Err(message) => {
            // The misplacement (if any) is the more useful message; the parse failure is still
            // reported when there is none.
            let issue = issue.or_else(|| {
                Some(ReadIssue {
                    kind: ReadIssueKind::Corrupt,
                    stream: Some(key.to_owned()),
                    path: Some(path.clone()),
                    message: format!("cannot read the frame index of the video for camera {key}: {message}"),
                    hint: "check the file with `ffprobe`; re-encode or download it again if it is damaged".to_owned(),
                })
            });
            (base(source, Vec::new()), issue, Some(path))
        }
    }
}

/// A video on disk that is evidently the one `expected` names, stored elsewhere: same file name
/// (and chunk folder, when the template has one) and a path that mentions the camera key, or
/// its last component (`open_50` stores `observation.images.x` as `video/x/…`).
fn misplaced_video<'a>(on_disk: &'a [PathBuf], expected: &Path, key: &str) -> Option<&'a Path> {
    let tail: Vec<_> = expected.components().rev().take(2).collect();
    let short_key = key.rsplit('.').next().unwrap_or(key);
    on_disk
        .iter()
        .filter(|path| path.as_path() != expected)
        .find(|path| {
            let same_tail = path
                .components()
                .rev()
                .take(2)
                .zip(&tail)
                .all(|(a, b)| a == *b);
            let names_key = path.components().any(|part| {
                let part = part.as_os_str();
                part == key || part == short_key
            });
            same_tail && names_key
        })
        .map(PathBuf::as_path)
}

fn declared(dataset: &LeRobotDataset, record: &EpisodeRecord) -> Declared {
    let mut declared = Declared {
        length: record
            .length
            .map(|length| (length, record.meta_source.to_string())),
        ..Declared::default()
    };
    for feature in &dataset.info.features {
        if feature.is_bookkeeping() {
            continue;
        }
        declared.shapes.push(DeclaredShape {
            stream: feature.name.clone(),
            shape: feature.shape.clone(),
            dtype: feature.dtype.clone(),
            source: "meta/info.json".to_owned(),
        });
        if let Some(fps) = feature.video.fps {
            declared.video_fps.insert(feature.name.clone(), fps);
        }
        // The features `Info::ranged_features` names: meta::read_v2 keeps only theirs.
        if feature.class() == FeatureClass::Numeric
            && let Some((min, max)) = record.ranges.get(&feature.name)
        {
            declared.ranges.insert(
                feature.name.clone(),
                (min.clone(), max.clone(), record.ranges_source.to_string()),
            );
        }
    }
    declared
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_timestamps_are_nominal_and_jitter_is_recorded() {
        let fps = 30.0;
        let grid: Vec<f64> = (0..100).map(|i| f64::from(i as f32 / 30.0)).collect();
        assert!(timestamps_are_nominal(&grid, None, fps));
        let frames: Vec<f64> = (0..100).map(f64::from).collect();
        assert!(timestamps_are_nominal(&grid, Some(&frames), fps));
        // A frame index shorter than the timestamps: the rows past it stand in for it.
        assert!(timestamps_are_nominal(&grid, Some(&frames[..50]), fps));
        assert!(!timestamps_are_nominal(&grid, Some(&frames[1..50]), fps));
        let mut jitter = grid.clone();
        jitter[50] += 0.002;
        assert!(!timestamps_are_nominal(&jitter, Some(&frames), fps));
        // A v3 episode whose frame_index restarts at 0 is on its own grid.
        let shifted: Vec<f64> = (0..10).map(|i| f64::from(i) / fps).collect();
        assert!(timestamps_are_nominal(&shifted, Some(&frames[..10]), fps));
        // The boundary: 1e-4 s off is still nominal, 2e-4 s is not.
        assert!(timestamps_are_nominal(
            &[0.0, 1.0 / fps + 0.9e-4],
            None,
            fps
        ));
        assert!(!timestamps_are_nominal(&[0.0, 1.0 / fps + 2e-4], None, fps));
    }

    #[test]
    fn misplaced_videos_are_found_by_tail_and_key() {
        let on_disk = vec![
            PathBuf::from("video/image/chunk-000/file-000.mp4"),
            PathBuf::from("video/other/chunk-000/file-001.mp4"),
        ];
        let found = misplaced_video(
            &on_disk,
            Path::new("videos/image/chunk-000/file-000.mp4"),
            "image",
        );
        assert_eq!(found, Some(Path::new("video/image/chunk-000/file-000.mp4")));
        assert_eq!(
            misplaced_video(
                &on_disk,
                Path::new("videos/image/chunk-000/file-001.mp4"),
                "image"
            ),
            None
        );
    }
}
