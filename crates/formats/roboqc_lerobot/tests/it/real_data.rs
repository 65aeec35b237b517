//! Opt-in tests on the real datasets described in `shared/data/real/README.md`.
//! Run with `ROBOQC_REAL_DATA_DIR=/path/to/real cargo test -p roboqc_lerobot`.

use std::path::PathBuf;
use std::time::Instant;

use roboqc_lerobot::{LeRobotDataset, LeRobotError};
use roboqc_model::{
    ColumnKind, Episode, FrameSource, ReadIssueKind, ReadOptions, StreamData, TimeProvenance,
};

fn real_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("ROBOQC_REAL_DATA_DIR") {
        return Some(PathBuf::from(dir));
    }
    eprintln!("skipped: set ROBOQC_REAL_DATA_DIR to run the real-data tests");
    None
}

fn open(name: &str) -> Option<LeRobotDataset> {
    let root = real_dir()?.join(name);
    Some(LeRobotDataset::open(&root, &ReadOptions::default()).unwrap())
}

#[test]
fn g1_v21_reads_all_episodes_and_reports_missing_videos() {
    let Some(dataset) = open("g1_lerobot_v21") else {
        return;
    };
    assert_eq!(dataset.format().version, "v2.1");
    assert_eq!(dataset.entries().len(), 100);
    let start = Instant::now();
    let mut missing = 0;
    let mut rows = 0;
    for entry in dataset.entries() {
        let episode = dataset.read_episode(entry).unwrap();
        rows += episode.stream("observation.state").unwrap().len();
        missing += episode
            .read_issues
            .iter()
            .filter(|issue| issue.kind == ReadIssueKind::MissingFile)
            .count();
    }
    eprintln!("read 100 g1 episodes in {:?}", start.elapsed());
    assert_eq!(rows, 35_965);
    assert_eq!(missing, 97);

    let episode = dataset.read_episode(&dataset.entries()[1]).unwrap();
    let state = episode.stream("observation.state").unwrap();
    assert_eq!(state.len(), 393);
    assert_eq!(state.timestamps.provenance, TimeProvenance::Nominal);
    let StreamData::Numeric(data) = &state.data else {
        panic!("state is not numeric")
    };
    assert_eq!(data.dims(), 26);
    assert_eq!(data.names()[0], "kLeftShoulderPitch");
    let camera = episode.stream("observation.images.cam_high").unwrap();
    let StreamData::Frames(frames) = &camera.data else {
        panic!("camera is not frames")
    };
    assert_eq!(frames.count, 393);
    assert_eq!(camera.timestamps.len(), 393);
    assert_eq!(camera.timestamps.nanos[1], 33_333_333);
    assert_eq!(frames.encoding.as_deref(), Some("av1"));
    assert_eq!(frames.size, Some((640, 480)));
    assert!(episode.read_issues.is_empty(), "{:?}", episode.read_issues);
    assert_eq!(
        episode.declared.length,
        Some((393, "meta/episodes.jsonl".to_owned()))
    );
    assert_eq!(
        episode.meta.task.as_deref(),
        Some("Pick up the yellow bottle on the table.")
    );
    assert_eq!(episode.meta.split.as_deref(), Some("train"));
    assert_eq!(episode.declared.ranges["observation.state"].0.len(), 26);

    let first = dataset.read_episode(&dataset.entries()[0]).unwrap();
    let camera = first.stream("observation.images.cam_high").unwrap();
    let StreamData::Frames(frames) = &camera.data else {
        panic!("camera is not frames")
    };
    assert!(matches!(frames.source, FrameSource::Missing { .. }));
    assert_eq!(frames.count, 0);
    let issue = &first.read_issues[0];
    assert_eq!(issue.kind, ReadIssueKind::MissingFile);
    assert!(
        issue.message.contains("episode_000000.mp4"),
        "{}",
        issue.message
    );
}

#[test]
fn so101_v30_selects_episode_rows_from_a_shared_file() {
    let Some(dataset) = open("so101_record_test_v30") else {
        return;
    };
    assert_eq!(dataset.format().version, "v3.0");
    let lengths: Vec<usize> = dataset
        .entries()
        .iter()
        .map(|entry| {
            let episode = dataset.read_episode(entry).unwrap();
            let state = episode.stream("observation.state").unwrap();
            assert_eq!(state.frame_index.as_ref().unwrap()[0], 0);
            assert_eq!(episode.cameras().count(), 2);
            assert_eq!(
                episode.roles.grippers.len(),
                1,
                "gripper.pos is a gripper column"
            );
            assert_eq!(
                episode.meta.task.as_deref(),
                Some("Pick the orange cube and place it in the box")
            );
            state.len()
        })
        .collect();
    assert_eq!(lengths, [373, 374, 372, 373]);
}

#[test]
fn open50_reports_the_video_layout_mismatch() {
    let Some(dataset) = open("open50_lerobot_v30") else {
        return;
    };
    assert_eq!(dataset.entries().len(), 50);
    let mut frames_read = 0;
    for entry in dataset.entries() {
        let episode = dataset.read_episode(entry).unwrap();
        assert!(episode.stream("actions").is_some());
        assert_eq!(episode.roles.action.as_ref().unwrap().stream, "actions");
        assert_eq!(
            episode.roles.joint_positions.as_ref().unwrap().stream,
            "state"
        );
        let issue = episode
            .read_issues
            .iter()
            .find(|issue| issue.stream.as_deref() == Some("image"))
            .unwrap();
        assert_eq!(issue.kind, ReadIssueKind::MissingFile);
        let expected = format!("videos/image/chunk-000/file-{:03}.mp4", entry.index);
        if [0, 3, 4].contains(&entry.index) {
            let found = format!("found video/image/chunk-000/file-{:03}.mp4", entry.index);
            assert!(issue.message.contains(&expected), "{}", issue.message);
            assert!(issue.message.contains(&found), "{}", issue.message);
            // The misplaced MPEG-4 Part 2 file is still indexed. open_50 declares
            // `to_timestamp = (length - 1) / fps` for every episode, so the half-open span
            // `[from, to)` LeRobot defines holds one frame fewer than the table: a real defect
            // the frame-count checks should see.
            let camera = episode.stream("image").unwrap();
            assert_eq!(Some(camera.len() as u64 + 1), entry.declared_length);
            frames_read += 1;
        } else {
            assert!(issue.message.contains("is missing"), "{}", issue.message);
        }
    }
    assert_eq!(frames_read, 3);
}

#[test]
fn apple_storage_v30_has_three_episodes() {
    let Some(dataset) = open("rerun_lerobot_v30_apple_storage") else {
        return;
    };
    let lengths: Vec<usize> = dataset
        .entries()
        .iter()
        .map(|entry| {
            let episode = dataset.read_episode(entry).unwrap();
            assert_eq!(episode.declared.ranges["action"].0.len(), 19);
            episode.stream("action").unwrap().len()
        })
        .collect();
    assert_eq!(lengths, [299, 300, 300]);
}

#[test]
fn legacy_v1_is_refused_with_a_conversion_hint() {
    let Some(dir) = real_dir() else {
        return;
    };
    for name in ["pusht", "umi_cup_in_the_wild"] {
        let root = dir.join("lerobot_legacy_v1").join(name);
        assert!(LeRobotDataset::looks_like(&root));
        let error = LeRobotDataset::open(&root, &ReadOptions::default()).unwrap_err();
        assert!(matches!(error, LeRobotError::UnsupportedVersion { .. }));
        let text = error.to_string();
        assert!(
            text.starts_with("unsupported LeRobot dataset version"),
            "{text}"
        );
        assert!(
            text.contains("\nhint: ") && text.contains("convert_dataset_v1_to_v2"),
            "{text}"
        );
    }
}

/// The kind of the column called `column` in numeric stream `stream`.
fn kind_of(episode: &Episode, stream: &str, column: &str) -> ColumnKind {
    let StreamData::Numeric(data) = &episode.stream(stream).unwrap().data else {
        panic!("{stream} is not numeric")
    };
    let dim = data.names().iter().position(|name| name == column);
    data.kind(dim.unwrap_or_else(|| panic!("{stream} has no column {column}")))
}

#[test]
fn real_sets_get_column_kinds_from_their_names() {
    use ColumnKind::{AbsoluteAction, GripperCommand, GripperPosition, JointPosition};
    let Some(dir) = real_dir() else {
        return;
    };
    let first = |name: &str| {
        let dataset = LeRobotDataset::open(&dir.join(name), &ReadOptions::default()).unwrap();
        dataset.read_episode(&dataset.entries()[0]).unwrap()
    };

    // Unitree G1 + Inspire hands: 7 + 7 arm joints, then 6 + 6 hand joints, the grippers.
    let g1 = first("g1_lerobot_v21");
    for (column, state, action) in [
        ("kLeftShoulderPitch", JointPosition, AbsoluteAction),
        ("kRightWristYaw", JointPosition, AbsoluteAction),
        ("kLeftHandPinky", GripperPosition, GripperCommand),
        ("kRightHandThumbRotation", GripperPosition, GripperCommand),
    ] {
        assert_eq!(kind_of(&g1, "observation.state", column), state, "{column}");
        assert_eq!(kind_of(&g1, "action", column), action, "{column}");
    }
    let StreamData::Numeric(state) = &g1.stream("observation.state").unwrap().data else {
        panic!("state is not numeric")
    };
    assert_eq!(state.kinds()[..14], [JointPosition; 14]);
    assert_eq!(state.kinds()[14..], [GripperPosition; 12]);

    // SO-101: five arm joints and the gripper, `*.pos`.
    let so101 = first("so101_record_test_v30");
    assert_eq!(
        kind_of(&so101, "observation.state", "shoulder_pan.pos"),
        JointPosition
    );
    assert_eq!(
        kind_of(&so101, "observation.state", "wrist_roll.pos"),
        JointPosition
    );
    assert_eq!(
        kind_of(&so101, "observation.state", "gripper.pos"),
        GripperPosition
    );
    assert_eq!(kind_of(&so101, "action", "elbow_flex.pos"), AbsoluteAction);
    assert_eq!(kind_of(&so101, "action", "gripper.pos"), GripperCommand);

    // open_50: `state` and `actions` (no `observation.` prefix, plural), 7 + 7 arm joints and
    // 10 + 10 hand joints.
    let open50 = first("open50_lerobot_v30");
    assert_eq!(kind_of(&open50, "state", "left.joint_1.pos"), JointPosition);
    assert_eq!(
        kind_of(&open50, "state", "right.joint_7.pos"),
        JointPosition
    );
    assert_eq!(
        kind_of(&open50, "state", "left_hand.joint_1.pos"),
        GripperPosition
    );
    assert_eq!(
        kind_of(&open50, "state", "right_hand.joint_10.pos"),
        GripperPosition
    );
    assert_eq!(
        kind_of(&open50, "actions", "right.joint_3.pos"),
        AbsoluteAction
    );
    assert_eq!(
        kind_of(&open50, "actions", "left_hand.joint_5.pos"),
        GripperCommand
    );

    // Reachy 2 (apple_storage) names no columns: the conventions' defaults.
    let reachy = first("rerun_lerobot_v30_apple_storage");
    let numeric = |name: &str| match &reachy.stream(name).unwrap().data {
        StreamData::Numeric(data) => data.kinds().to_vec(),
        StreamData::Frames(_) => panic!("{name} is not numeric"),
    };
    assert_eq!(numeric("observation.state"), [JointPosition; 19]);
    assert_eq!(numeric("action"), [AbsoluteAction; 19]);
}
