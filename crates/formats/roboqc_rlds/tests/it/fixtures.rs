//! Tests on the committed fixtures written by `scripts/make_rlds_fixtures.py` (see
//! `tests/fixtures/README.md` for what each record holds).

use std::path::PathBuf;

use roboqc_model::{
    ColumnKind, Episode, FrameSource, NumericData, ReadIssueKind, ReadOptions, StreamData,
    TimeProvenance,
};
use roboqc_rlds::{RldsDataset, RldsError};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn open(name: &str) -> RldsDataset {
    RldsDataset::open(&fixture(name), &ReadOptions::default()).unwrap()
}

fn numeric<'a>(episode: &'a Episode, name: &str) -> &'a NumericData {
    match &episode.stream(name).unwrap().data {
        StreamData::Numeric(data) => data,
        StreamData::Frames(_) => panic!("{name} is not numeric"),
    }
}

#[test]
fn clean_lists_splits_and_shards_in_order() {
    assert!(RldsDataset::looks_like(&fixture("clean")));
    assert!(!RldsDataset::looks_like(&fixture(
        "clean/toy_rlds/1.0.0/features.json"
    )));
    let dataset = open("clean");
    assert_eq!(dataset.format().format, "rlds");
    assert_eq!(dataset.format().version, "1.0.0");
    let ids: Vec<&str> = dataset.entries().iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        ["train_000000", "train_000001", "train_000002", "val_000000"]
    );
    assert!(
        dataset.entries()[2]
            .file
            .ends_with("toy_rlds-train.tfrecord-00001-of-00002")
    );
}

#[test]
fn clean_episode_streams_metadata_and_declarations() {
    let dataset = open("clean");
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert!(episode.read_issues.is_empty(), "{:?}", episode.read_issues);
    let state = episode.stream("observation/state").unwrap();
    assert_eq!(state.timestamps.provenance, TimeProvenance::Nominal);
    assert_eq!(state.timestamps.nanos[1], 100_000_000, "default 10 Hz");
    let data = numeric(&episode, "observation/state");
    assert_eq!((data.rows(), data.dims()), (6, 4));
    assert!((data.row(1).unwrap()[2] - 0.1).abs() < 1e-6);
    assert_eq!(episode.roles.action.as_ref().unwrap().stream, "action");
    assert_eq!(
        episode.roles.joint_positions.as_ref().unwrap().stream,
        "observation/state"
    );
    assert_eq!(
        numeric(&episode, "is_first").column(0),
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    );
    assert_eq!(
        numeric(&episode, "is_last").column(0),
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    );
    assert_eq!(numeric(&episode, "discount").column(0)[5], 0.0);
    assert_eq!(numeric(&episode, "reward").column(0)[5], 1.0);

    let camera = episode.stream("observation/image_0").unwrap();
    let StreamData::Frames(frames) = &camera.data else {
        panic!("image_0 is not a camera")
    };
    assert_eq!(frames.count, 6);
    assert_eq!(frames.size, Some((8, 8)));
    assert_eq!(frames.encoding.as_deref(), Some("jpeg"));
    let FrameSource::Record {
        feature,
        frame_crc32c,
        ..
    } = &frames.source
    else {
        panic!("not a record reference")
    };
    assert_eq!(feature, "steps/observation/image_0");
    let mut distinct = frame_crc32c.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(distinct.len(), 6);
    let StreamData::Frames(wrist) = &episode.stream("observation/image_1").unwrap().data else {
        panic!("image_1 is not a camera")
    };
    let FrameSource::Record { frame_crc32c, .. } = &wrist.source else {
        panic!("not a record reference")
    };
    assert!(
        frame_crc32c.iter().all(|c| *c == frame_crc32c[0]),
        "a repeated placeholder"
    );

    assert_eq!(
        episode.meta.language_instruction.as_deref(),
        Some("put the cube in the bowl")
    );
    assert_eq!(episode.meta.episode_id.as_deref(), Some("1"));
    assert_eq!(episode.meta.split.as_deref(), Some("train"));
    assert_eq!(episode.meta.extra["file_path"], "/data/raw/demo_1.npy");
    assert_eq!(episode.meta.extra["has_image_1"], "false");
    assert!(episode.meta.extra["fps_source"].starts_with("default 10 Hz"));
    assert!(episode.declared.content["observation/image_0"].0);
    assert_eq!(
        episode.declared.content["observation/image_1"],
        (false, "episode_metadata/has_image_1 = false".to_owned())
    );
    assert!(episode.declared.content["language_instruction"].0);
    let reward = episode
        .declared
        .shapes
        .iter()
        .find(|s| s.stream == "reward")
        .unwrap();
    assert_eq!(
        (reward.shape.as_slice(), reward.dtype.as_str()),
        (&[][..], "float32")
    );
    let val = dataset.read_episode(&dataset.entries()[3]).unwrap();
    assert_eq!(val.meta.split.as_deref(), Some("val"));
    assert_eq!(
        val.meta.language_instruction.as_deref(),
        Some("stack the blocks")
    );
}

#[test]
fn clean_column_kinds_follow_the_descriptions() {
    use ColumnKind::{DeltaAction, GripperCommand, GripperPosition, JointPosition, Other};
    let dataset = open("clean");
    for entry in dataset.entries() {
        let episode = dataset.read_episode(entry).unwrap();
        // features.json: "Robot state: 3 joint angles, 1 gripper opening." and "Robot action:
        // 3 joint velocities, 1 gripper command.", whose counts add up to the 4 columns.
        assert_eq!(
            numeric(&episode, "observation/state").kinds(),
            [JointPosition, JointPosition, JointPosition, GripperPosition]
        );
        assert_eq!(
            numeric(&episode, "action").kinds(),
            [DeltaAction, DeltaAction, DeltaAction, GripperCommand]
        );
        for signal in ["is_first", "is_last", "is_terminal", "reward", "discount"] {
            assert_eq!(numeric(&episode, signal).kinds(), [Other], "{signal}");
        }
        // The roles are the whole streams, as before the kinds.
        assert_eq!(episode.roles.action.as_ref().unwrap().stream, "action");
        assert_eq!(
            episode.roles.joint_positions.as_ref().unwrap().stream,
            "observation/state"
        );
        assert!(episode.roles.grippers.is_empty());
    }
}

#[test]
fn fps_comes_from_the_options() {
    let options = ReadOptions {
        fps: Some(5.0),
        ..ReadOptions::default()
    };
    let dataset = RldsDataset::open(&fixture("clean/toy_rlds/1.0.0"), &options).unwrap();
    let episode = dataset.read_episode(&dataset.entries()[1]).unwrap();
    assert_eq!(episode.meta.fps, Some(5.0));
    assert_eq!(episode.meta.extra["fps_source"], "roboqc.toml fps");
    assert_eq!(
        episode.stream("action").unwrap().timestamps.nanos[1],
        200_000_000
    );
}

#[test]
fn a_single_shard_file_opens_alone() {
    let path = fixture("clean/toy_rlds/1.0.0/toy_rlds-val.tfrecord-00000-of-00001");
    assert!(RldsDataset::looks_like(&path));
    let dataset = RldsDataset::open(&path, &ReadOptions::default()).unwrap();
    assert_eq!(dataset.entries().len(), 1);
    assert_eq!(dataset.entries()[0].id, "val_000000");
}

#[test]
fn defects_semantic_records_read_as_they_were_written() {
    let dataset = open("defects");
    let read = |i: usize| dataset.read_episode(&dataset.entries()[i]).unwrap();
    let flags = read(1);
    assert!(flags.read_issues.is_empty(), "{:?}", flags.read_issues);
    assert_eq!(
        numeric(&flags, "is_first").column(0),
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    );
    assert_eq!(numeric(&flags, "is_last").column(0), [0.0; 6]);
    let reward = read(2);
    assert_eq!(numeric(&reward, "reward").column(0)[2], 0.5);
    let declared = reward
        .declared
        .shapes
        .iter()
        .find(|s| s.stream == "reward")
        .unwrap();
    assert_eq!(declared.dtype, "int32");
    let wrist = read(3);
    assert!(!wrist.declared.content["observation/image_1"].0);
    let StreamData::Frames(frames) = &wrist.stream("observation/image_1").unwrap().data else {
        panic!("image_1 is not a camera")
    };
    let FrameSource::Record { frame_crc32c, .. } = &frames.source else {
        panic!("not a record reference")
    };
    let mut distinct = frame_crc32c.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(distinct.len(), 6);
}

#[test]
fn defects_framing_problems_name_shard_record_and_offset() {
    let dataset = open("defects");
    let entries = dataset.entries();
    // Shard 0: 4 records; shard 1: a bad-data-CRC record, a damaged header, a sound record;
    // shard 2: a sound record and a truncated one.
    assert_eq!(entries.len(), 9);
    let bad_crc = dataset.read_episode(&entries[4]).unwrap();
    let issue = bad_crc
        .read_issues
        .iter()
        .find(|i| i.kind == ReadIssueKind::Corrupt && i.message.contains("data CRC"))
        .unwrap();
    assert!(
        issue
            .message
            .contains("record 0 at byte 0 of defects-train.tfrecord-00001-of-00003"),
        "{}",
        issue.message
    );
    assert_eq!(numeric(&bad_crc, "action").rows(), 6, "still decoded");

    let header = dataset.read_episode(&entries[5]).unwrap_err();
    assert!(
        header.message.starts_with("record 1 at byte "),
        "{}",
        header.message
    );
    assert!(
        header.message.contains("length field's CRC does not match"),
        "{}",
        header.message
    );
    assert!(
        header.message.contains("reading resumed"),
        "{}",
        header.message
    );
    let after = dataset.read_episode(&entries[6]).unwrap();
    assert_eq!(
        after.meta.episode_id.as_deref(),
        Some("22"),
        "the record after the damage"
    );
    assert!(after.read_issues.is_empty(), "{:?}", after.read_issues);

    let first_of_cut = dataset.read_episode(&entries[7]).unwrap();
    assert_eq!(first_of_cut.meta.episode_id.as_deref(), Some("30"));
    let count = first_of_cut
        .read_issues
        .iter()
        .find(|i| i.message.contains("dataset_info.json declares"));
    assert!(
        count.is_none(),
        "2 declared, 2 found (one damaged): {count:?}"
    );
    let truncated = dataset.read_episode(&entries[8]).unwrap_err();
    assert!(
        truncated
            .message
            .starts_with("defects-train.tfrecord-00002-of-00003 is truncated: record 1 at byte "),
        "{}",
        truncated.message
    );
    assert!(
        truncated
            .path
            .ends_with("defects-train.tfrecord-00002-of-00003")
    );
    assert!(truncated.hint.contains("download it again"));
}

#[test]
fn missing_shards_and_non_datasets() {
    let dir = std::env::temp_dir().join(format!("roboqc-rlds-missing-{}", std::process::id()));
    let version = dir.join("toy_rlds/1.0.0");
    std::fs::create_dir_all(&version).unwrap();
    let source = fixture("clean/toy_rlds/1.0.0");
    for name in [
        "dataset_info.json",
        "features.json",
        "toy_rlds-train.tfrecord-00000-of-00002",
    ] {
        std::fs::copy(source.join(name), version.join(name)).unwrap();
    }
    let dataset = RldsDataset::open(&dir, &ReadOptions::default()).unwrap();
    let ids: Vec<&str> = dataset.entries().iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        ["train_000000", "train_000001", "train_000002", "val_000000"]
    );
    let missing = dataset.read_episode(&dataset.entries()[2]).unwrap_err();
    assert_eq!(
        missing.message,
        "shard 1 of 2 of split `train` is missing (dataset_info.json declares 1 episodes in it)"
    );
    let val = dataset.read_episode(&dataset.entries()[3]).unwrap_err();
    assert!(
        val.message.contains("split `val` is missing"),
        "{}",
        val.message
    );
    std::fs::remove_dir_all(&dir).unwrap();

    let empty = std::env::temp_dir().join(format!("roboqc-rlds-empty-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    assert!(!RldsDataset::looks_like(&empty));
    let error = RldsDataset::open(&empty, &ReadOptions::default()).unwrap_err();
    assert!(matches!(error, RldsError::NotADataset { .. }));
    assert!(error.to_string().contains("\nhint: "), "{error}");
    std::fs::remove_dir_all(&empty).unwrap();
}

#[test]
fn bad_input_never_panics() {
    let dir = std::env::temp_dir().join(format!("roboqc-rlds-garbage-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Valid framing around bytes that are not a tf.train.Example.
    let garbage = [0xff_u8; 40];
    let len = (garbage.len() as u64).to_le_bytes();
    let mask = |data: &[u8]| {
        crc32c::crc32c(data)
            .rotate_right(15)
            .wrapping_add(0xa282_ead8)
            .to_le_bytes()
    };
    let mut bytes = len.to_vec();
    bytes.extend(mask(&len));
    bytes.extend(garbage);
    bytes.extend(mask(&garbage));
    std::fs::write(dir.join("junk-train.tfrecord-00000-of-00001"), &bytes).unwrap();
    std::fs::write(dir.join("features.json"), "{not json").unwrap();
    assert!(matches!(
        RldsDataset::open(&dir, &ReadOptions::default()),
        Err(RldsError::Parse { .. })
    ));
    std::fs::remove_file(dir.join("features.json")).unwrap();
    let dataset = RldsDataset::open(&dir, &ReadOptions::default()).unwrap();
    let error = dataset.read_episode(&dataset.entries()[0]).unwrap_err();
    assert!(
        error
            .message
            .contains("does not decode as a tf.train.Example"),
        "{}",
        error.message
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
