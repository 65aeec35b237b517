//! Tests on the tiny files `tests/fixtures/generate.py` writes with h5py.

use std::collections::BTreeMap;

use roboqc_hdf5::{Hdf5Dataset, Hdf5Error};
use roboqc_model::{
    ChannelRef, ColumnKind, FrameSource, ReadIssueKind, ReadOptions, StreamData, TimeProvenance,
};

use crate::{fixtures_dir, kinds, numeric, stream_names};

fn open(name: &str) -> Hdf5Dataset {
    open_with(name, &ReadOptions::default())
}

fn open_with(name: &str, options: &ReadOptions) -> Hdf5Dataset {
    let path = fixtures_dir().join(name);
    Hdf5Dataset::open(&path, options).unwrap_or_else(|error| panic!("{error}"))
}

fn extra<'a>(episode: &'a roboqc_model::Episode, key: &str) -> Option<&'a str> {
    episode.meta.extra.get(key).map(String::as_str)
}

#[test]
fn robomimic_lists_demos_without_reading_data() {
    let dataset = open("robomimic_lift.hdf5");
    assert_eq!(dataset.format().format, "hdf5");
    assert_eq!(dataset.format().version, "robomimic");
    let ids: Vec<&str> = dataset.entries().iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids, ["demo_0", "demo_1", "demo_2"]);
    let lengths: Vec<Option<u64>> = dataset
        .entries()
        .iter()
        .map(|e| e.declared_length)
        .collect();
    assert_eq!(lengths, [Some(10), Some(12), Some(0)]);
    let indices: Vec<u64> = dataset.entries().iter().map(|e| e.index).collect();
    assert_eq!(indices, [0, 1, 2]);
}

#[test]
fn robomimic_demo_streams_roles_and_time() {
    let dataset = open("robomimic_lift.hdf5");
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert!(episode.read_issues.is_empty(), "{:?}", episode.read_issues);
    let names = stream_names(&episode);
    assert!(names.contains(&"actions"), "{names:?}");
    assert!(names.contains(&"rewards") && names.contains(&"dones") && names.contains(&"states"));
    assert!(
        !names.iter().any(|n| n.starts_with("next_obs")),
        "{names:?}"
    );

    let eef = episode.stream("obs/robot0_eef_pos").unwrap();
    assert_eq!(eef.unit.as_deref(), Some("m"));
    let eef_data = numeric(&episode, "obs/robot0_eef_pos");
    assert_eq!(eef_data.dims(), 3);
    assert_eq!(eef_data.row(1), Some(&[0.501, 1.501, 2.501][..]));
    assert_eq!(eef_data.names(), ["x", "y", "z"]);

    // float32 converted to f64: 0.02 * 9 + 6 in float32, within float32 precision.
    let joints = numeric(&episode, "obs/robot0_joint_pos");
    assert_eq!((joints.rows(), joints.dims()), (10, 7));
    assert!((joints.row(9).unwrap()[6] - 6.18).abs() < 1e-5);
    assert_eq!(numeric(&episode, "actions").dims(), 7);

    let camera = episode.stream("obs/agentview_image").unwrap();
    let StreamData::Frames(frames) = &camera.data else {
        panic!("camera is not frames");
    };
    assert_eq!(frames.count, 10);
    assert_eq!(frames.size, Some((8, 6)), "size is (width, height)");
    assert_eq!(frames.encoding.as_deref(), Some("rgb8"));
    match &frames.source {
        FrameSource::Hdf5 { path, dataset } => {
            assert!(path.ends_with("robomimic_lift.hdf5"));
            assert_eq!(dataset, "/data/demo_0/obs/agentview_image");
        }
        other => panic!("wrong source {other:?}"),
    }

    // control_freq 10 in env_args → nominal 100 ms grid.
    assert_eq!(episode.meta.fps, Some(10.0));
    let actions = episode.stream("actions").unwrap();
    assert_eq!(actions.timestamps.provenance, TimeProvenance::Nominal);
    assert_eq!(actions.timestamps.nanos[..3], [0, 100_000_000, 200_000_000]);
    assert_eq!(
        extra(&episode, "fps_source"),
        Some("env_args env_kwargs.control_freq")
    );
    assert_eq!(extra(&episode, "fps_assumed"), None);

    assert_eq!(episode.roles.action, Some(ChannelRef::whole("actions")));
    assert_eq!(
        episode.roles.grippers,
        [ChannelRef::whole("obs/robot0_gripper_qpos")]
    );
    assert_eq!(
        episode.roles.ee_position,
        Some(ChannelRef::whole("obs/robot0_eef_pos"))
    );
    assert_eq!(
        episode.roles.joint_positions,
        Some(ChannelRef::whole("obs/robot0_joint_pos"))
    );
}

#[test]
fn robomimic_column_kinds_follow_obs_keys_and_the_controller() {
    use ColumnKind as K;
    let dataset = open("robomimic_lift.hdf5");
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert_eq!(kinds(&episode, "obs/robot0_eef_pos"), [K::EePosition; 3]);
    assert_eq!(
        kinds(&episode, "obs/robot0_eef_quat"),
        [K::EeOrientation; 4]
    );
    assert_eq!(
        kinds(&episode, "obs/robot0_joint_pos"),
        [K::JointPosition; 7]
    );
    assert_eq!(
        kinds(&episode, "obs/robot0_joint_vel"),
        [K::JointVelocity; 7]
    );
    assert_eq!(
        kinds(&episode, "obs/robot0_gripper_qpos"),
        [K::GripperPosition; 2]
    );
    // The fingers' joint velocities: a velocity, not an opening, and not a gripper role.
    assert_eq!(
        kinds(&episode, "obs/robot0_gripper_qvel"),
        [K::JointVelocity; 2]
    );
    // env_args: OSC_POSE with control_delta true: six deltas, then the gripper command.
    let mut actions = vec![K::DeltaAction; 6];
    actions.push(K::GripperCommand);
    assert_eq!(kinds(&episode, "actions"), actions);
    assert_eq!(
        episode
            .meta
            .extra
            .get("action_convention")
            .map(String::as_str),
        Some("delta (OSC_POSE, env_args env_kwargs.controller_configs)")
    );
    for other in ["rewards", "dones", "states"] {
        assert!(
            kinds(&episode, other).iter().all(|&kind| kind == K::Other),
            "{other}"
        );
    }
}

#[test]
fn robomimic_metadata_from_attrs_ep_meta_and_masks() {
    let dataset = open("robomimic_lift.hdf5");
    let first = dataset.read_episode(&dataset.entries()[0]).unwrap();
    let meta = &first.meta;
    assert_eq!(meta.dataset, "robomimic_lift");
    assert_eq!(meta.episode_index, 0);
    assert_eq!(meta.episode_id.as_deref(), Some("demo_0"));
    assert_eq!(meta.operator.as_deref(), Some("alice"));
    assert_eq!(
        meta.language_instruction.as_deref(),
        Some("lift the cube (demo_0)")
    );
    assert_eq!(meta.scene.as_deref(), Some("3"));
    assert_eq!(meta.success, Some(true));
    assert_eq!(meta.split.as_deref(), Some("train"));
    assert_eq!(meta.robot_type.as_deref(), Some("Panda"));
    assert_eq!(meta.task.as_deref(), Some("Lift"));
    assert_eq!(extra(&first, "filter_keys"), Some("20_percent"));
    assert_eq!(extra(&first, "declared_total"), Some("22"));
    assert_eq!(extra(&first, "layout"), Some("[1,2]"));
    assert_eq!(extra(&first, "omitted_attrs"), Some("model_file"));
    assert_eq!(meta.source_files.len(), 1);
    assert_eq!(
        first.declared.length,
        Some((10, "data/demo_0 attrs num_samples".to_owned()))
    );

    let second = dataset.read_episode(&dataset.entries()[1]).unwrap();
    assert_eq!(second.meta.success, Some(false));
    assert_eq!(second.meta.split.as_deref(), Some("valid"));
    assert_eq!(second.meta.operator.as_deref(), Some("bob"));
    assert_eq!(extra(&second, "filter_keys"), None);
    assert_eq!(numeric(&second, "actions").rows(), 12);
}

#[test]
fn empty_demo_without_actions_is_still_returned() {
    let dataset = open("robomimic_lift.hdf5");
    let episode = dataset.read_episode(&dataset.entries()[2]).unwrap();
    let kinds: Vec<ReadIssueKind> = episode.read_issues.iter().map(|i| i.kind).collect();
    assert!(kinds.contains(&ReadIssueKind::MissingStream), "{kinds:?}");
    assert!(kinds.contains(&ReadIssueKind::Empty), "{kinds:?}");
    let missing = episode
        .read_issues
        .iter()
        .find(|issue| issue.kind == ReadIssueKind::MissingStream)
        .unwrap();
    assert_eq!(missing.stream.as_deref(), Some("actions"));
    assert!(episode.stream("actions").is_none());
    assert_eq!(
        episode
            .stream("obs/robot0_eef_pos")
            .map(roboqc_model::Stream::len),
        Some(0)
    );
    assert_eq!(episode.meta.split.as_deref(), Some("train"));
}

#[test]
fn aloha_raw_images_and_grippers() {
    use ColumnKind as K;
    let dataset = open("aloha_raw.hdf5");
    assert_eq!(dataset.format().version, "aloha");
    let entries = dataset.entries();
    assert_eq!(entries.len(), 1);
    assert_eq!(entries[0].id, "aloha_raw.hdf5");
    assert_eq!(entries[0].declared_length, Some(20));
    let episode = dataset.read_episode(&entries[0]).unwrap();
    assert!(episode.read_issues.is_empty(), "{:?}", episode.read_issues);
    assert_eq!(episode.meta.fps, Some(50.0));
    assert_eq!(extra(&episode, "fps_assumed"), Some("50"));
    assert_eq!(episode.meta.episode_id.as_deref(), Some("aloha_raw.hdf5"));
    assert_eq!(
        episode.meta.extra.get("sim").map(String::as_str),
        Some("true")
    );
    let qpos = episode.stream("observations/qpos").unwrap();
    assert_eq!(qpos.timestamps.nanos[1], 20_000_000);
    let qpos_data = numeric(&episode, "observations/qpos");
    assert_eq!(qpos_data.names()[6], "left_gripper");
    assert_eq!(qpos_data.names()[13], "right_gripper");
    assert_eq!(qpos_data.column(13).last(), Some(&0.0));
    // Bimanual 14-D: columns 6 and 13 are the grippers in qpos and action; qvel holds the
    // grippers' velocities, which stay velocities; effort is joint effort throughout.
    let arm_then_gripper = |arm: K, gripper: K| {
        let mut one = vec![arm; 6];
        one.push(gripper);
        [one.clone(), one].concat()
    };
    assert_eq!(
        kinds(&episode, "observations/qpos"),
        arm_then_gripper(K::JointPosition, K::GripperPosition)
    );
    assert_eq!(kinds(&episode, "observations/qvel"), [K::JointVelocity; 14]);
    assert_eq!(kinds(&episode, "observations/effort"), [K::JointEffort; 14]);
    assert_eq!(
        kinds(&episode, "action"),
        arm_then_gripper(K::AbsoluteAction, K::GripperCommand)
    );
    assert_eq!(
        episode.roles.grippers,
        [
            ChannelRef::columns("observations/qpos", vec![6]),
            ChannelRef::columns("observations/qpos", vec![13]),
        ]
    );
    assert_eq!(episode.roles.action, Some(ChannelRef::whole("action")));
    assert_eq!(
        episode.roles.joint_positions,
        Some(ChannelRef::whole("observations/qpos"))
    );
    let cameras: Vec<&str> = episode.cameras().map(|s| s.name.as_str()).collect();
    assert_eq!(
        cameras,
        [
            "observations/images/cam_high",
            "observations/images/cam_left_wrist"
        ]
    );
    let StreamData::Frames(frames) = &episode.stream("observations/images/cam_high").unwrap().data
    else {
        panic!("not frames");
    };
    assert_eq!((frames.count, frames.size), (20, Some((8, 6))));
    assert_eq!(frames.encoding.as_deref(), Some("rgb8"));
}

#[test]
fn robosuite_actions_follow_the_named_controller() {
    use ColumnKind as K;
    let dataset = open("robosuite_raw.hdf5");
    assert_eq!(dataset.format().version, "robosuite");
    let ids: Vec<&str> = dataset.entries().iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids, ["demo_1", "demo_2"]);
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert!(episode.read_issues.is_empty(), "{:?}", episode.read_issues);
    let mut actions = vec![K::DeltaAction; 6];
    actions.push(K::GripperCommand);
    assert_eq!(kinds(&episode, "actions"), actions);
    assert_eq!(
        extra(&episode, "action_convention"),
        Some("delta (OSC_POSE, env_info controller_configs)")
    );
    // The torques robosuite's controller applied at each joint: joint efforts.
    assert_eq!(kinds(&episode, "joint_torques"), [K::JointEffort; 7]);
    assert_eq!(kinds(&episode, "states"), [K::Other; 10]);
    assert_eq!(episode.roles.action, Some(ChannelRef::whole("actions")));
    assert_eq!(
        episode.roles.grippers,
        [ChannelRef::columns("actions", vec![6])]
    );
    assert_eq!(episode.meta.robot_type.as_deref(), Some("Panda"));
    assert_eq!(episode.meta.fps, Some(20.0), "robosuite's default rate");
    assert_eq!(extra(&episode, "omitted_attrs"), Some("model_file"));
}

#[test]
fn robosuite_without_a_controller_assumes_osc_deltas() {
    use ColumnKind as K;
    let dataset = open("robosuite_twoarm_bare.hdf5");
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    let mut arm = vec![K::DeltaAction; 6];
    arm.push(K::GripperCommand);
    assert_eq!(kinds(&episode, "actions"), [arm.clone(), arm].concat());
    assert!(
        extra(&episode, "action_convention").is_some_and(|text| text.contains("assumed")),
        "{:?}",
        extra(&episode, "action_convention")
    );
    assert_eq!(
        episode.roles.grippers,
        [
            ChannelRef::columns("actions", vec![6]),
            ChannelRef::columns("actions", vec![13])
        ]
    );
}

#[test]
fn aloha_jpeg_rows_are_referenced_as_jpeg() {
    let dataset = open("aloha_jpeg.hdf5");
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert!(episode.read_issues.is_empty(), "{:?}", episode.read_issues);
    let StreamData::Frames(frames) = &episode.stream("observations/images/cam_high").unwrap().data
    else {
        panic!("not frames");
    };
    assert_eq!(frames.count, 5);
    assert_eq!(frames.encoding.as_deref(), Some("jpeg"));
    assert_eq!(frames.size, Some((8, 6)), "from the first JPEG's header");
    assert!(episode.stream("compress_len").is_none());
    // One arm (7-D qpos): one gripper, column 6.
    assert_eq!(
        episode.roles.grippers,
        [ChannelRef::columns("observations/qpos", vec![6])]
    );
    let qpos = kinds(&episode, "observations/qpos");
    assert_eq!(qpos[5], ColumnKind::JointPosition);
    assert_eq!(qpos[6], ColumnKind::GripperPosition);
    assert_eq!(kinds(&episode, "action")[6], ColumnKind::GripperCommand);
    assert_eq!(
        kinds(&episode, "observations/qvel"),
        [ColumnKind::JointVelocity; 7]
    );
}

#[test]
fn generic_file_with_millisecond_timestamps() {
    let dataset = open("generic_ms.h5");
    assert_eq!(dataset.format().version, "generic");
    assert_eq!(dataset.entries()[0].declared_length, Some(30));
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    let width = episode.stream("gripper_width").unwrap();
    assert_eq!(
        kinds(&episode, "gripper_width"),
        [ColumnKind::GripperPosition]
    );
    assert_eq!(kinds(&episode, "pose"), [ColumnKind::Other; 6]);
    assert_eq!(kinds(&episode, "flag"), [ColumnKind::Other]);
    assert_eq!(width.timestamps.provenance, TimeProvenance::Recorded);
    assert_eq!(width.timestamps.nanos[..2], [1_000_000_000, 1_020_000_000]);
    assert!(extra(&episode, "timestamp_unit").unwrap().starts_with("ms"));
    assert!((episode.meta.fps.unwrap() - 50.0).abs() < 1e-9);
    assert_eq!(extra(&episode, "fps_assumed"), None);
    assert!(
        episode.stream("timestamp").is_none(),
        "timestamps are not a stream"
    );
    assert_eq!(
        numeric(&episode, "pose").dims(),
        6,
        "[T, 2, 3] flattens to [T, 6]"
    );
    assert_eq!(
        numeric(&episode, "pose").row(1),
        Some(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0][..])
    );
    assert_eq!(numeric(&episode, "flag").column(0)[..3], [1.0, 0.0, 1.0]);
    assert!(episode.stream("calibration").is_none());
    assert_eq!(extra(&episode, "unaligned_datasets"), Some("calibration"));
    let wrong: Vec<&str> = episode
        .read_issues
        .iter()
        .filter(|issue| issue.kind == ReadIssueKind::WrongType)
        .filter_map(|issue| issue.stream.as_deref())
        .collect();
    assert_eq!(wrong, ["mode", "note"]);
    assert_eq!(episode.roles.grippers, [ChannelRef::whole("gripper_width")]);
    assert_eq!(episode.meta.operator.as_deref(), Some("carol"));
    assert_eq!(extra(&episode, "rig"), Some("bench-2"));
}

#[test]
fn options_override_streams_timestamps_and_fps() {
    let options = ReadOptions {
        fps: Some(25.0),
        streams: BTreeMap::from([("action".to_owned(), "pose".to_owned())]),
        // Treat the ms values as seconds on purpose: the configured factor must win.
        timestamps: Some(("timestamp".to_owned(), 1.0)),
    };
    let dataset = open_with("generic_ms.h5", &options);
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert_eq!(episode.roles.action, Some(ChannelRef::whole("action")));
    assert_eq!(numeric(&episode, "action").dims(), 6);
    assert_eq!(
        kinds(&episode, "action"),
        [ColumnKind::AbsoluteAction; 6],
        "a configured `action` is an action, absolute when nothing says delta"
    );
    assert!(
        episode.stream("pose").is_none(),
        "a mapped dataset is not read twice"
    );
    let action = episode.stream("action").unwrap();
    assert_eq!(action.timestamps.nanos[1], 1_020_000_000_000);
    assert_eq!(episode.meta.fps, Some(25.0));

    // fps alone overrides robomimic's control_freq.
    let options = ReadOptions {
        fps: Some(15.0),
        ..ReadOptions::default()
    };
    let dataset = open_with("robomimic_lift.hdf5", &options);
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert_eq!(episode.meta.fps, Some(15.0));
    assert_eq!(
        episode.stream("actions").unwrap().timestamps.nanos[3],
        200_000_000
    );
}

#[test]
fn generic_without_timestamps_assumes_30_hz() {
    // Pointing the timestamps at a dataset that is not there: a MissingStream issue, and the
    // generic fallback rate, said so in the metadata.
    let options = ReadOptions {
        timestamps: Some(("no/such".to_owned(), 1.0)),
        ..ReadOptions::default()
    };
    let dataset = open_with("generic_ms.h5", &options);
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert!(
        episode
            .read_issues
            .iter()
            .any(|issue| issue.kind == ReadIssueKind::MissingStream
                && issue.stream.as_deref() == Some("no/such"))
    );
    // The file's own `timestamp` dataset was not used (the configured path wins), so the rate
    // is assumed and said so.
    assert_eq!(episode.meta.fps, Some(30.0));
    assert_eq!(extra(&episode, "fps_assumed"), Some("30"));
    let width = episode.stream("gripper_width").unwrap();
    assert_eq!(width.timestamps.provenance, TimeProvenance::Nominal);
}

#[test]
fn directory_dataset_keeps_unreadable_file_as_entry() {
    let dataset = Hdf5Dataset::open(&fixtures_dir(), &ReadOptions::default()).unwrap();
    assert_eq!(dataset.format().version, "mixed");
    let ids: Vec<&str> = dataset.entries().iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "aloha_jpeg.hdf5",
            "aloha_raw.hdf5",
            "generic_ms.h5",
            "robomimic_lift.hdf5:demo_0",
            "robomimic_lift.hdf5:demo_1",
            "robomimic_lift.hdf5:demo_2",
            "robosuite_raw.hdf5:demo_1",
            "robosuite_raw.hdf5:demo_2",
            "robosuite_twoarm_bare.hdf5:demo_0",
            "truncated.hdf5",
        ]
    );
    let truncated = &dataset.entries()[9];
    assert_eq!(truncated.declared_length, None);
    let error = dataset.read_episode(truncated).unwrap_err();
    assert!(error.path.ends_with("truncated.hdf5"));
    assert!(!error.message.is_empty() && !error.hint.is_empty());
    let demo = dataset.read_episode(&dataset.entries()[4]).unwrap();
    assert_eq!(demo.meta.dataset, "fixtures");
    assert_eq!(demo.meta.episode_index, 4);
    assert_eq!(
        demo.meta.episode_id.as_deref(),
        Some("robomimic_lift.hdf5:demo_1")
    );
    assert_eq!(demo.meta.split.as_deref(), Some("valid"));
}

#[test]
fn a_single_unreadable_file_is_one_unreadable_episode() {
    // Alone or in a folder, a corrupt file is a finding for its episode, not an open error.
    let path = fixtures_dir().join("truncated.hdf5");
    let dataset = Hdf5Dataset::open(&path, &ReadOptions::default()).unwrap();
    assert_eq!(dataset.entries().len(), 1);
    let error = dataset.read_episode(&dataset.entries()[0]).unwrap_err();
    assert_eq!(error.path, path);
    let missing = fixtures_dir().join("nope.hdf5");
    assert!(matches!(
        Hdf5Dataset::open(&missing, &ReadOptions::default()),
        Err(Hdf5Error::Io { .. })
    ));
}

#[test]
fn entries_from_another_dataset_are_refused() {
    let robomimic = open("robomimic_lift.hdf5");
    let aloha = open("aloha_raw.hdf5");
    let error = aloha.read_episode(&robomimic.entries()[0]).unwrap_err();
    assert!(error.message.contains("not an entry"), "{error}");
}

#[test]
fn looks_like_is_cheap_and_strict() {
    let dir = fixtures_dir();
    assert!(Hdf5Dataset::looks_like(&dir.join("robomimic_lift.hdf5")));
    assert!(Hdf5Dataset::looks_like(&dir.join("generic_ms.h5")));
    assert!(Hdf5Dataset::looks_like(&dir));
    assert!(
        Hdf5Dataset::looks_like(dir.parent().unwrap()),
        "one level down"
    );
    assert!(!Hdf5Dataset::looks_like(&dir.join("generate.py")));
    assert!(!Hdf5Dataset::looks_like(&dir.join("missing.hdf5")));
    assert!(!Hdf5Dataset::looks_like(&dir.join("..").join("it")));
}

#[test]
fn episodes_read_from_many_threads() {
    let dataset = Hdf5Dataset::open(&fixtures_dir(), &ReadOptions::default()).unwrap();
    let counts: Vec<Vec<usize>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..4)
            .map(|_| {
                scope.spawn(|| {
                    dataset
                        .entries()
                        .iter()
                        .map(|entry| dataset.read_episode(entry).map_or(0, |e| e.streams.len()))
                        .collect::<Vec<usize>>()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert!(
        counts.windows(2).all(|pair| pair[0] == pair[1]),
        "{counts:?}"
    );
    assert_eq!(
        counts[0].last(),
        Some(&0),
        "the truncated file reads as an error"
    );
}
