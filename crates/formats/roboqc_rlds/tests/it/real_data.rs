//! Opt-in tests on the real datasets described in `shared/data/real/README.md`.
//! Run with `ROBOQC_REAL_DATA_DIR=/path/to/real cargo test -p roboqc_rlds`.

use std::path::PathBuf;

use roboqc_checks::{Runner, Selection, Settings, Severity};
use roboqc_model::{ColumnKind, Episode, FrameSource, ReadOptions, StreamData, TimeProvenance};
use roboqc_rlds::RldsDataset;

/// The folder of real datasets. These tests are `#[ignore]`d unless it is set (`scripts/test.sh`
/// runs them with `--include-ignored` when it is), so reaching here without it is a mistake.
fn real_dir() -> PathBuf {
    match std::env::var_os("ROBOQC_REAL_DATA_DIR").filter(|v| !v.is_empty()) {
        Some(dir) => PathBuf::from(dir),
        None => panic!("set ROBOQC_REAL_DATA_DIR to a folder of real datasets to run this test"),
    }
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs these when it is set)"]
fn octo_bridge_debug_reads_all_50_episodes() {
    let dir = real_dir();
    let root = dir.join("octo_bridge_debug");
    assert!(RldsDataset::looks_like(&root));
    // Found from two levels above the version folder.
    let dataset = RldsDataset::open(&root, &ReadOptions::default()).unwrap();
    assert!(dataset.root().ends_with("bridge_dataset/1.0.0"));
    assert_eq!(dataset.format().format, "rlds");
    assert_eq!(dataset.format().version, "1.0.0");
    let entries = dataset.entries();
    assert_eq!(entries.len(), 50);
    assert_eq!(entries[0].id, "train_000000");
    assert_eq!(entries[25].id, "val_000000");
    let mut instructions = 0;
    for entry in entries {
        let episode = dataset.read_episode(entry).unwrap();
        assert!(
            episode.read_issues.is_empty(),
            "{}: {:?}",
            entry.id,
            episode.read_issues
        );
        let state = episode.stream("observation/state").unwrap();
        assert_eq!(state.len(), 10);
        assert_eq!(state.timestamps.provenance, TimeProvenance::Nominal);
        let StreamData::Numeric(action) = &episode.stream("action").unwrap().data else {
            panic!("action is not numeric")
        };
        assert_eq!((action.rows(), action.dims()), (10, 7));
        assert_eq!(episode.cameras().count(), 4);
        for flag in ["is_first", "is_last", "is_terminal", "reward", "discount"] {
            assert_eq!(episode.stream(flag).unwrap().len(), 10, "{flag}");
        }
        assert_eq!(
            episode.meta.split.as_deref(),
            Some(if entry.index < 25 { "train" } else { "val" })
        );
        assert!(
            episode.meta.extra["file_path"].starts_with("/nfs/kun2/users/homer/datasets/bridge_da")
        );
        assert!(episode.meta.episode_id.is_some());
        assert!(!episode.declared.content["observation/image_0"].0);
        assert!(episode.declared.content["language_instruction"].0);
        if episode.meta.language_instruction.is_some() {
            instructions += 1;
        }
    }
    assert_eq!(instructions, 50);

    let first = dataset.read_episode(&entries[0]).unwrap();
    assert_eq!(first.meta.episode_id.as_deref(), Some("5"));
    assert!(
        first
            .meta
            .language_instruction
            .as_deref()
            .unwrap()
            .starts_with("put cup from counter or drying rack into")
    );
    assert!(first.meta.extra["fps_source"].starts_with("default 10 Hz"));
    let camera = first.stream("observation/image_0").unwrap();
    let StreamData::Frames(frames) = &camera.data else {
        panic!("image_0 is not a camera")
    };
    assert_eq!(frames.count, 10);
    assert_eq!(frames.size, Some((64, 64)));
    assert_eq!(frames.encoding.as_deref(), Some("jpeg"));
    let FrameSource::Record {
        frame_sizes,
        frame_crc32c,
        ..
    } = &frames.source
    else {
        panic!("not a record reference")
    };
    assert_eq!(&frame_sizes[..3], [3807, 3791, 3813]);
    assert_eq!(frame_crc32c.len(), 10);
    let StreamData::Numeric(is_first) = &first.stream("is_first").unwrap().data else {
        panic!("is_first is not numeric")
    };
    assert_eq!(
        is_first.column(0),
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    );
}

fn kinds<'a>(episode: &'a Episode, name: &str) -> &'a [ColumnKind] {
    match &episode.stream(name).unwrap().data {
        StreamData::Numeric(data) => data.kinds(),
        StreamData::Frames(_) => panic!("{name} is not numeric"),
    }
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs these when it is set)"]
fn octo_bridge_debug_column_kinds() {
    use ColumnKind::{
        DeltaAction, EeOrientation, EePosition, GripperCommand, GripperPosition, Other,
    };
    let dir = real_dir();
    let dataset =
        RldsDataset::open(&dir.join("octo_bridge_debug"), &ReadOptions::default()).unwrap();
    for entry in dataset.entries() {
        let episode = dataset.read_episode(entry).unwrap();
        // Bridge's state is the end-effector pose (xyz in m, roll-pitch-yaw) and the gripper,
        // its action an end-effector delta and a gripper command (Octo's `POS_EULER` state and
        // `EEF_POS` action for `bridge_dataset`). Its features.json keeps the RLDS template's
        // descriptions (10 columns listed for 7), which are not followed.
        assert_eq!(
            kinds(&episode, "observation/state"),
            [
                EePosition,
                EePosition,
                EePosition,
                EeOrientation,
                EeOrientation,
                EeOrientation,
                GripperPosition
            ],
            "{}",
            entry.id
        );
        assert_eq!(
            kinds(&episode, "action"),
            [
                DeltaAction,
                DeltaAction,
                DeltaAction,
                DeltaAction,
                DeltaAction,
                DeltaAction,
                GripperCommand
            ],
            "{}",
            entry.id
        );
        for other in [
            "is_first",
            "is_last",
            "is_terminal",
            "reward",
            "discount",
            "language_embedding",
        ] {
            let kinds = kinds(&episode, other);
            assert!(
                !kinds.is_empty() && kinds.iter().all(|k| *k == Other),
                "{other}"
            );
        }
        // The roles are still chosen by stream name, as before the column kinds.
        assert_eq!(episode.roles.action.as_ref().unwrap().stream, "action");
        assert_eq!(
            episode.roles.joint_positions.as_ref().unwrap().stream,
            "observation/state"
        );
    }
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs these when it is set)"]
fn octo_bridge_debug_findings() {
    let dir = real_dir();
    let dataset =
        RldsDataset::open(&dir.join("octo_bridge_debug"), &ReadOptions::default()).unwrap();
    let runner = Runner::new(Settings::defaults(), Selection::new(&[], &[]).unwrap());
    for entry in dataset.entries() {
        let mut episode = dataset.read_episode(entry).unwrap();
        let (out, _) = runner.check_episode(&mut episode);
        let mut serious: Vec<(&str, Option<&str>)> = out
            .findings
            .iter()
            .filter(|f| f.severity >= Severity::Warn)
            .map(|f| (f.code, f.stream.as_deref()))
            .collect();
        serious.sort_unstable();
        // Verified by hand with the tfrecord package: is_last is 0 on every step of all 50
        // (the debug episodes are 10-step cuts), and has_image_0..3 are all false although
        // image_0..2 hold 10 distinct real frames each; image_3 is one black placeholder.
        assert_eq!(
            serious,
            [
                ("I003", Some("is_last")),
                ("I005", Some("observation/image_0")),
                ("I005", Some("observation/image_1")),
                ("I005", Some("observation/image_2")),
            ],
            "{}",
            entry.id
        );
    }
}
