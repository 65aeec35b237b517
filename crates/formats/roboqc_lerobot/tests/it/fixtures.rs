//! Tests on the tiny committed datasets written by `tests/fixtures/generate.py`.

use std::path::PathBuf;
use std::sync::Arc;

use roboqc_lerobot::{LeRobotDataset, LeRobotError};
use roboqc_model::{
    ChannelRef, ColumnKind, Episode, FrameSource, ReadIssueKind, ReadOptions, StreamData,
    TimeProvenance,
};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn open(name: &str) -> LeRobotDataset {
    LeRobotDataset::open(&fixture(name), &ReadOptions::default()).unwrap()
}

fn read(dataset: &LeRobotDataset, index: usize) -> Episode {
    dataset.read_episode(&dataset.entries()[index]).unwrap()
}

fn numeric<'a>(episode: &'a Episode, name: &str) -> &'a roboqc_model::NumericData {
    match &episode.stream(name).unwrap().data {
        StreamData::Numeric(data) => data,
        StreamData::Frames(_) => panic!("{name} is not numeric"),
    }
}

fn frames<'a>(episode: &'a Episode, name: &str) -> &'a roboqc_model::FrameData {
    match &episode.stream(name).unwrap().data {
        StreamData::Frames(frames) => frames,
        StreamData::Numeric(_) => panic!("{name} is not a camera"),
    }
}

#[test]
fn v21_lists_episodes_from_meta() {
    let dataset = open("v21");
    assert!(LeRobotDataset::looks_like(&fixture("v21")));
    assert!(!LeRobotDataset::looks_like(&fixture("v21/meta")));
    assert_eq!(dataset.format().format, "lerobot");
    assert_eq!(dataset.format().version, "v2.1");
    let entries = dataset.entries();
    assert_eq!(entries.len(), 3);
    assert_eq!(entries[2].id, "episode_000002");
    assert_eq!(entries[2].declared_length, Some(6));
    assert_eq!(
        entries[0].task.as_deref(),
        Some("Put the cube in the bowl.")
    );
    assert!(
        entries[1]
            .file
            .ends_with("data/chunk-000/episode_000001.parquet")
    );
}

#[test]
fn v21_numeric_streams_names_kinds_and_roles() {
    use ColumnKind::{
        AbsoluteAction, EePosition, GripperCommand, GripperPosition, JointPosition, JointVelocity,
    };
    let dataset = open("v21");
    let episode = read(&dataset, 0);
    let state = numeric(&episode, "observation.state");
    assert_eq!(state.rows(), 8);
    assert_eq!(state.names(), ["j0", "j1", "j2", "gripper_joint"]);
    assert!((state.row(3).unwrap()[2] - 2.03).abs() < 1e-6);
    assert_eq!(numeric(&episode, "observation.velocity").names()[3], "v3");
    assert_eq!(numeric(&episode, "action").column(2)[3], 1.0);
    // Column kinds from the features and their names (`gripper_joint` is the gripper).
    for (stream, kinds) in [
        (
            "action",
            &[AbsoluteAction, AbsoluteAction, GripperCommand][..],
        ),
        (
            "observation.state",
            &[JointPosition, JointPosition, JointPosition, GripperPosition],
        ),
        ("observation.velocity", &[JointVelocity; 4]),
        ("observation.eef_pos", &[EePosition; 3]),
    ] {
        assert_eq!(numeric(&episode, stream).kinds(), kinds, "{stream}");
    }
    frames(&episode, "observation.images.front");
    for name in [
        "timestamp",
        "frame_index",
        "episode_index",
        "index",
        "task_index",
    ] {
        assert!(episode.stream(name).is_none(), "{name} is bookkeeping");
    }
    assert_eq!(episode.roles.action, Some(ChannelRef::whole("action")));
    assert_eq!(
        episode.roles.joint_positions,
        Some(ChannelRef::whole("observation.state"))
    );
    assert_eq!(
        episode.roles.grippers,
        vec![ChannelRef::columns("observation.state", vec![3])]
    );
    assert_eq!(
        episode.roles.ee_position,
        Some(ChannelRef::whole("observation.eef_pos"))
    );
    let stream = episode.stream("action").unwrap();
    assert_eq!(stream.timestamps.provenance, TimeProvenance::Nominal);
    assert_eq!(stream.timestamps.nanos[5], 500_000_000);
    assert_eq!(
        stream.frame_index.as_deref(),
        Some(&[0, 1, 2, 3, 4, 5, 6, 7][..])
    );
}

#[test]
fn v21_metadata_and_declarations() {
    let dataset = open("v21");
    let episode = read(&dataset, 0);
    let meta = &episode.meta;
    assert_eq!(meta.dataset, "v21");
    assert_eq!(meta.episode_id.as_deref(), Some("episode_000000"));
    assert_eq!(meta.task.as_deref(), Some("Put the cube in the bowl."));
    assert_eq!(meta.robot_type.as_deref(), Some("so100"));
    assert_eq!(meta.fps, Some(10.0));
    assert_eq!(meta.split.as_deref(), Some("train"));
    assert_eq!(meta.operator.as_deref(), Some("alice"));
    assert_eq!(meta.success, Some(true));
    assert_eq!(meta.scene.as_deref(), Some("kitchen_2"));
    assert!(meta.extra.is_empty(), "{:?}", meta.extra);
    assert!(
        meta.source_files
            .iter()
            .any(|file| file.ends_with("observation.images.front/episode_000000.mp4"))
    );
    assert_eq!(read(&dataset, 2).meta.split.as_deref(), Some("test"));

    let declared = &episode.declared;
    assert_eq!(declared.length, Some((8, "meta/episodes.jsonl".to_owned())));
    let state = declared
        .shapes
        .iter()
        .find(|shape| shape.stream == "observation.state")
        .unwrap();
    assert_eq!(
        (state.shape.as_slice(), state.dtype.as_str()),
        (&[4][..], "float32")
    );
    assert_eq!(state.source, "meta/info.json");
    let (min, max, source) = &declared.ranges["action"];
    assert_eq!(source, "meta/episodes_stats.jsonl");
    assert_eq!(min[2], 0.0);
    assert!((max[0] - 0.7).abs() < 1e-9);
    assert_eq!(declared.video_fps["observation.images.front"], 10.0);
}

#[test]
fn v21_camera_frames_come_from_the_mp4_index() {
    let dataset = open("v21");
    let episode = read(&dataset, 0);
    let camera = episode.stream("observation.images.front").unwrap();
    let frames = frames(&episode, "observation.images.front");
    // libx264 with B-frames: decode order differs, presentation times are sorted.
    assert_eq!(frames.count, 8);
    assert_eq!(
        camera.timestamps.nanos,
        (0..8).map(|i| i * 100_000_000).collect::<Vec<i64>>()
    );
    assert_eq!(camera.timestamps.provenance, TimeProvenance::Nominal);
    assert_eq!(frames.size, Some((64, 48)));
    assert_eq!(frames.encoding.as_deref(), Some("h264"));
    assert!(matches!(
        &frames.source,
        FrameSource::Video { path, from_secs, to_secs: None }
            if path.ends_with("episode_000000.mp4") && *from_secs == 0.0
    ));
}

#[test]
fn v21_missing_video_and_bad_columns_are_read_issues() {
    let dataset = open("v21");
    let first = read(&dataset, 0);
    assert_eq!(first.read_issues.len(), 1, "{:?}", first.read_issues);
    let issue = &first.read_issues[0];
    assert_eq!(issue.kind, ReadIssueKind::MissingStream);
    assert_eq!(issue.stream.as_deref(), Some("observation.effort"));

    let second = read(&dataset, 1);
    let frames = frames(&second, "observation.images.front");
    assert_eq!(frames.count, 0);
    assert!(matches!(&frames.source, FrameSource::Missing { path }
        if path.ends_with("videos/chunk-000/observation.images.front/episode_000001.mp4")));
    let missing = second
        .read_issues
        .iter()
        .find(|issue| issue.kind == ReadIssueKind::MissingFile)
        .unwrap();
    assert!(
        missing
            .message
            .starts_with("video for camera observation.images.front is missing: "),
        "{}",
        missing.message
    );
    assert!(missing.message.ends_with("episode_000001.mp4"));
    assert!(!missing.hint.is_empty());
    let wrong = second
        .read_issues
        .iter()
        .find(|issue| issue.kind == ReadIssueKind::WrongType)
        .unwrap();
    assert_eq!(wrong.stream.as_deref(), Some("observation.effort"));
    assert!(second.stream("observation.effort").is_none());
    assert_eq!(numeric(&second, "action").rows(), 6);
}

#[test]
fn v21_declared_length_disagreement_and_recorded_timestamps() {
    let dataset = open("v21");
    let episode = read(&dataset, 2);
    assert_eq!(episode.declared.length.as_ref().map(|(n, _)| *n), Some(6));
    assert_eq!(numeric(&episode, "action").rows(), 5);
    let action = episode.stream("action").unwrap();
    assert_eq!(action.timestamps.provenance, TimeProvenance::Recorded);
    assert_eq!(numeric(&episode, "observation.effort").dims(), 2);
    assert!(episode.read_issues.is_empty(), "{:?}", episode.read_issues);
    assert_eq!(frames(&episode, "observation.images.front").count, 5);
}

#[test]
fn v30_selects_each_episode_from_the_shared_files() {
    let dataset = open("v30");
    assert_eq!(dataset.format().version, "v3.0");
    assert_eq!(dataset.entries().len(), 2);
    assert!(
        dataset.entries()[1]
            .file
            .ends_with("data/chunk-000/file-000.parquet")
    );

    let second = read(&dataset, 1);
    let action = numeric(&second, "action");
    assert_eq!(action.rows(), 5);
    assert_eq!(action.column(1), [0.0, 10.0, 0.0, 10.0, 0.0]);
    let stream = second.stream("action").unwrap();
    assert_eq!(stream.frame_index.as_deref(), Some(&[0, 1, 2, 3, 4][..]));
    assert_eq!(stream.timestamps.provenance, TimeProvenance::Nominal);
    assert_eq!(second.meta.task.as_deref(), Some("Stack the blocks."));
    assert_eq!(second.meta.success, Some(false));
    assert_eq!(
        second.declared.length,
        Some((5, "meta/episodes/chunk-000/file-000.parquet".to_owned()))
    );
    let (min, max, _) = &second.declared.ranges["action"];
    assert_eq!((min[1], max[1]), (0.0, 10.0));
    assert_eq!(
        second.roles.grippers,
        vec![ChannelRef::columns("observation.state", vec![1])]
    );
    // SO-100 style names: `shoulder.pos`, `gripper.pos`.
    assert_eq!(
        action.kinds(),
        [ColumnKind::AbsoluteAction, ColumnKind::GripperCommand]
    );
    assert_eq!(
        numeric(&second, "observation.state").kinds(),
        [ColumnKind::JointPosition, ColumnKind::GripperPosition]
    );
    assert!(second.read_issues.is_empty(), "{:?}", second.read_issues);
    assert_eq!(read(&dataset, 0).meta.success, Some(true));
    assert_eq!(numeric(&read(&dataset, 0), "action").rows(), 4);
}

#[test]
fn v30_camera_keeps_only_the_episode_span_of_the_video() {
    let dataset = open("v30");
    let second = read(&dataset, 1);
    let camera = second.stream("observation.images.front").unwrap();
    let frames = frames(&second, "observation.images.front");
    // Frames 4..9 of the concatenated MPEG-4 Part 2 file, relative to from_timestamp = 0.4 s.
    assert_eq!(frames.count, 5);
    assert_eq!(camera.timestamps.nanos.first(), Some(&0));
    assert_eq!(camera.timestamps.nanos.last(), Some(&400_000_000));
    assert!(
        matches!(&frames.source, FrameSource::Video { from_secs, to_secs: Some(to), .. }
        if (*from_secs - 0.4).abs() < 1e-9 && (*to - 0.9).abs() < 1e-9)
    );
    assert_eq!(frames.encoding.as_deref(), Some("mpeg4"));
    assert_eq!(
        self::frames(&read(&dataset, 0), "observation.images.front").count,
        4
    );

    let wrist = self::frames(&second, "observation.images.wrist");
    assert_eq!(wrist.count, 5);
    assert!(matches!(&wrist.source, FrameSource::Table { column, .. }
        if column == "observation.images.wrist"));
    assert_eq!(wrist.size, Some((2, 2)));
}

#[test]
fn broken_files_become_errors_and_issues() {
    let dataset = open("v21_broken");
    let error = dataset.read_episode(&dataset.entries()[0]).unwrap_err();
    assert!(error.path.ends_with("episode_000000.parquet"));
    assert!(error.message.contains("parquet"), "{}", error.message);
    assert!(!error.hint.is_empty());

    let empty = read(&dataset, 1);
    assert_eq!(empty.read_issues.len(), 1, "{:?}", empty.read_issues);
    assert_eq!(empty.read_issues[0].kind, ReadIssueKind::Empty);
    assert_eq!(empty.stream("action").unwrap().len(), 0);

    let mut gone = dataset.entries()[1].clone();
    gone.index = 7;
    assert!(dataset.read_episode(&gone).is_err());
}

#[test]
fn missing_data_file_is_an_episode_error() {
    let dir = std::env::temp_dir().join(format!("roboqc_lerobot_it_{}", std::process::id()));
    let root = dir.join("no_data");
    std::fs::create_dir_all(root.join("meta")).unwrap();
    for file in ["info.json", "episodes.jsonl", "tasks.jsonl"] {
        std::fs::copy(
            fixture("v21_broken/meta").join(file),
            root.join("meta").join(file),
        )
        .unwrap();
    }
    let dataset = LeRobotDataset::open(&root, &ReadOptions::default()).unwrap();
    let error = dataset.read_episode(&dataset.entries()[0]).unwrap_err();
    assert!(error.message.contains("missing"), "{}", error.message);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn dataset_level_errors_name_the_file_and_hint() {
    let error = LeRobotDataset::open(&fixture("legacy_v1"), &ReadOptions::default()).unwrap_err();
    assert!(matches!(error, LeRobotError::UnsupportedVersion { .. }));
    let text = error.to_string();
    assert!(
        text.starts_with("unsupported LeRobot dataset version"),
        "{text}"
    );
    assert!(text.contains("meta_data/info.json\nhint: "), "{text}");
    assert!(error.hint().unwrap().contains("convert_dataset_v1_to_v2"));
    assert!(LeRobotDataset::looks_like(&fixture("legacy_v1")));

    let error = LeRobotDataset::open(&fixture("v21/data"), &ReadOptions::default()).unwrap_err();
    assert!(matches!(error, LeRobotError::NotADataset { .. }), "{error}");
}

#[test]
fn episodes_read_concurrently() {
    let dataset = Arc::new(open("v30"));
    let handles: Vec<_> = (0..4)
        .map(|thread| {
            let dataset = Arc::clone(&dataset);
            std::thread::spawn(move || {
                let entry = &dataset.entries()[thread % 2];
                dataset.read_episode(entry).unwrap().streams.len()
            })
        })
        .collect();
    for handle in handles {
        assert_eq!(handle.join().unwrap(), 4);
    }
}

/// A v2.1 copy of the `v21` fixture's meta files with `episodes.jsonl` replaced by `lines`.
fn with_episode_lines(
    name: &str,
    lines: &[&str],
) -> (PathBuf, Result<LeRobotDataset, LeRobotError>) {
    let dir = std::env::temp_dir().join(format!("roboqc_lerobot_it_{}_{name}", std::process::id()));
    let root = dir.join("ds");
    std::fs::create_dir_all(root.join("meta")).unwrap();
    for file in ["info.json", "tasks.jsonl"] {
        std::fs::copy(fixture("v21/meta").join(file), root.join("meta").join(file)).unwrap();
    }
    std::fs::write(root.join("meta/episodes.jsonl"), lines.join("\n")).unwrap();
    let opened = LeRobotDataset::open(&root, &ReadOptions::default());
    (dir, opened)
}

#[test]
fn a_bad_episodes_line_is_reported_by_its_number_first_in_file_order() {
    // Lines are parsed on several threads; the error is still the first bad line's. Many good
    // lines around them give the threads something to race over.
    let good: Vec<String> = (0..400)
        .map(|i| format!(r#"{{"episode_index": {i}, "tasks": ["t"], "length": 6}}"#))
        .collect();
    let mut lines: Vec<&str> = good.iter().map(String::as_str).collect();
    lines[250] = r#"{"episode_index": 250, "tasks": ["t"]"#; // truncated: line 251
    lines[300] = r#"{"tasks": ["no index"]}"#; // line 301
    lines[390] = "not json at all"; // line 391
    let (dir, opened) = with_episode_lines("bad_lines", &lines);
    let text = opened.unwrap_err().to_string();
    assert!(text.contains("meta/episodes.jsonl"), "{text}");
    assert!(text.contains("line 251 is not JSON"), "{text}");

    lines[250] = &good[250];
    let (dir2, opened) = with_episode_lines("no_index", &lines);
    let text = opened.unwrap_err().to_string();
    assert!(
        text.contains(r#"a line has no integer `episode_index`: {"tasks":["no index"]}"#),
        "{text}"
    );

    lines[300] = &good[300];
    lines[390] = &good[390];
    let (dir3, opened) = with_episode_lines("good", &lines);
    let dataset = opened.unwrap();
    let indexes: Vec<u64> = dataset.entries().iter().map(|e| e.index).collect();
    assert_eq!(indexes, (0..400).collect::<Vec<u64>>());
    assert!(
        dataset.entries()[399]
            .file
            .ends_with("episode_000399.parquet")
    );
    for dir in [dir, dir2, dir3] {
        std::fs::remove_dir_all(&dir).ok();
    }
}
