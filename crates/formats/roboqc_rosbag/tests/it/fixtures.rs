//! The committed fixtures: every container, every mapped message type, the defects.

use std::collections::BTreeMap;

use roboqc_model::{
    ChannelRef, ColumnKind, FrameSource, Quantity, ReadIssueKind, ReadOptions, StreamData,
    TimeProvenance,
};
use roboqc_rosbag::{RosbagDataset, RosbagError, SPLIT_GAP_KEY, SPLIT_TOPIC_KEY};

use crate::{fixture, frames, issues, numeric, only_episode};

const T0: i64 = 1_700_000_000_000_000_000;

use ColumnKind::{
    AbsoluteAction, DeltaAction, EeOrientation, EePosition, ForceTorque, GripperCommand,
    GripperPosition, JointEffort, JointPosition, JointVelocity, Other,
};

/// What a stream holds: camera frames, or numeric columns of these kinds (each kind once, in
/// column order: `[JointPosition, GripperPosition]` for arm joints then finger joints).
#[derive(Debug, Clone, PartialEq, Eq)]
enum Holds {
    Camera,
    Columns(Vec<ColumnKind>),
}

/// Numeric columns of one kind.
fn all(kind: ColumnKind) -> Holds {
    Holds::Columns(vec![kind])
}

/// Stream name → (what it holds, rows) of an episode.
fn layout(episode: &roboqc_model::Episode) -> BTreeMap<String, (Holds, usize)> {
    episode
        .streams
        .iter()
        .map(|stream| {
            let holds = match &stream.data {
                StreamData::Frames(_) => Holds::Camera,
                StreamData::Numeric(data) => {
                    let mut kinds = data.kinds().to_vec();
                    kinds.dedup();
                    Holds::Columns(kinds)
                }
            };
            (stream.name.clone(), (holds, stream.len()))
        })
        .collect()
}

/// The expected layout, from a list.
fn expect(list: Vec<(&str, Holds, usize)>) -> BTreeMap<String, (Holds, usize)> {
    list.into_iter()
        .map(|(name, holds, rows)| (name.to_owned(), (holds, rows)))
        .collect()
}

#[test]
fn rosbag2_mcap_maps_every_message_type() {
    let dataset = RosbagDataset::open(&fixture("ros2_mcap"), &ReadOptions::default()).unwrap();
    assert_eq!(dataset.format().format, "rosbag2");
    assert_eq!(dataset.format().version, "v9 (mcap)");
    assert_eq!(
        dataset.entries()[0].task.as_deref(),
        Some("pick the red cube")
    );
    let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert!(episode.read_issues.is_empty(), "{}", issues(&episode));

    let expected = expect(vec![
        (
            "/arm_controller/joint_trajectory/positions",
            all(AbsoluteAction),
            15,
        ),
        ("/camera/image_raw", Holds::Camera, 6),
        ("/camera/image_raw/compressed", Holds::Camera, 6),
        ("/cmd_vel", all(DeltaAction), 15),
        ("/ee_pose/orientation", all(EeOrientation), 6),
        ("/ee_pose/position", all(EePosition), 6),
        ("/gripper/command", all(GripperCommand), 15),
        ("/imu/angular_velocity", all(Other), 6),
        ("/imu/linear_acceleration", all(Other), 6),
        ("/imu/orientation", all(Other), 6),
        ("/joint_states/position", all(JointPosition), 25),
        ("/joint_states/velocity", all(JointVelocity), 25),
        ("/tf/base_link->tool0/orientation", all(EeOrientation), 6),
        ("/tf/base_link->tool0/position", all(EePosition), 6),
        ("/wrench", all(ForceTorque), 30),
    ]);
    assert_eq!(layout(&episode), expected);

    // Joint states: names, values, capture stamps 2 ms before the log time, and the gap left
    // by the five messages that were never published.
    let joints = numeric(&episode, "/joint_states/position");
    assert_eq!(joints.names(), ["shoulder", "elbow", "wrist"]);
    assert_eq!(joints.row(1).unwrap(), [0.1, -0.05, 0.5]);
    let stream = episode.stream("/joint_states/position").unwrap();
    assert_eq!(stream.timestamps.provenance, TimeProvenance::Capture);
    let receipt = stream.timestamps.receipt.as_ref().unwrap();
    assert_eq!(receipt[0], T0);
    for (stamp, log) in stream.timestamps.nanos.iter().zip(receipt) {
        assert_eq!(log - stamp, 2_000_000);
    }
    let steps: Vec<i64> = stream
        .timestamps
        .nanos
        .windows(2)
        .map(|w| w[1] - w[0])
        .collect();
    assert_eq!(steps.iter().filter(|&&step| step == 120_000_000).count(), 1);
    assert_eq!(steps.iter().filter(|&&step| step == 20_000_000).count(), 23);
    assert!(
        episode.stream("/joint_states/effort").is_none(),
        "effort is empty in every message"
    );

    // Cameras: referenced by topic and log time, size and encoding from the messages.
    let raw = frames(&episode, "/camera/image_raw");
    assert_eq!(
        (raw.count, raw.size, raw.encoding.as_deref()),
        (6, Some((4, 3)), Some("rgb8"))
    );
    match &raw.source {
        FrameSource::BagMessages {
            path,
            topic,
            msg_type,
            log_times,
        } => {
            assert!(path.ends_with("ros2_mcap"));
            assert_eq!(topic, "/camera/image_raw");
            assert_eq!(msg_type, "sensor_msgs/msg/Image");
            assert_eq!(log_times.len(), 6);
            assert_eq!(log_times[1] - log_times[0], 100_000_000);
        }
        other => panic!("wrong source {other:?}"),
    }
    let camera = episode.stream("/camera/image_raw").unwrap();
    assert_eq!(camera.timestamps.provenance, TimeProvenance::Capture);
    assert_eq!(
        camera.timestamps.receipt.as_ref().unwrap()[0] - camera.timestamps.nanos[0],
        33_000_000
    );
    let png = frames(&episode, "/camera/image_raw/compressed");
    assert_eq!(
        (png.size, png.encoding.as_deref()),
        (Some((4, 3)), Some("png"))
    );

    // No header: log times, as receipt.
    let cmd = episode.stream("/cmd_vel").unwrap();
    assert_eq!(cmd.timestamps.provenance, TimeProvenance::Receipt);
    assert!(cmd.timestamps.receipt.is_none());
    assert_eq!(
        numeric(&episode, "/cmd_vel").row(2).unwrap(),
        [0.4, 0.0, 0.0, 0.0, 0.0, 0.2]
    );
    assert_eq!(numeric(&episode, "/wrench").row(0).unwrap()[2], -9.81);
    assert_eq!(
        numeric(&episode, "/ee_pose/position").row(1).unwrap(),
        [0.305, 0.0, 0.2]
    );
    assert_eq!(
        episode.stream("/ee_pose/position").unwrap().unit.as_deref(),
        Some("m")
    );
    assert_eq!(
        numeric(&episode, "/gripper/command").column(0)[4..6],
        [0.04, 0.0]
    );
    assert_eq!(
        numeric(&episode, "/arm_controller/joint_trajectory/positions").names(),
        ["shoulder", "elbow", "wrist"]
    );

    assert_eq!(
        episode.roles.action,
        Some(ChannelRef::whole(
            "/arm_controller/joint_trajectory/positions"
        ))
    );
    assert_eq!(
        episode.roles.grippers,
        [ChannelRef::whole("/gripper/command")]
    );
    assert_eq!(
        episode.roles.ee_position,
        Some(ChannelRef::whole("/ee_pose/position"))
    );
    assert_eq!(
        episode.roles.joint_positions,
        Some(ChannelRef::whole("/joint_states/position"))
    );

    // custom_data and the topics that are only counted.
    assert_eq!(episode.meta.operator.as_deref(), Some("alice"));
    assert_eq!(episode.meta.task.as_deref(), Some("pick the red cube"));
    let extra = &episode.meta.extra;
    assert_eq!(extra["rig"], "bench-2");
    assert_eq!(
        extra["topic:/motor/temperature"],
        "sensor_msgs/msg/Temperature, 6 msgs, 10.00 Hz"
    );
    assert_eq!(
        extra["camera_info:/camera/camera_info"],
        "4x3 plumb_bob (frame camera), 1 msgs"
    );
    assert_eq!(extra["messages_read"], "137");
}

#[test]
fn db3_without_definitions_reads_like_the_mcap() {
    // The db3's message_definitions table was dropped (as rosbag2 before Iron wrote it): the
    // built-in definitions decode the same streams as the MCAP's embedded ones.
    let mcap = only_episode(&fixture("ros2_mcap"), &ReadOptions::default());
    let db3 = only_episode(&fixture("ros2_db3"), &ReadOptions::default());
    assert!(db3.read_issues.is_empty(), "{}", issues(&db3));
    assert_eq!(layout(&db3), layout(&mcap));
    for stream in &mcap.streams {
        let other = db3.stream(&stream.name).unwrap();
        assert_eq!(other.timestamps, stream.timestamps, "{}", stream.name);
    }
    assert_eq!(
        numeric(&db3, "/joint_states/position"),
        numeric(&mcap, "/joint_states/position")
    );
    let dataset = RosbagDataset::open(&fixture("ros2_db3"), &ReadOptions::default()).unwrap();
    assert_eq!(dataset.format().version, "v9 (sqlite3)");
}

#[test]
fn split_rosbag2_reads_both_files_as_one_episode() {
    let episode = only_episode(&fixture("split_mcap"), &ReadOptions::default());
    assert!(episode.read_issues.is_empty(), "{}", issues(&episode));
    assert_eq!(episode.meta.source_files.len(), 2);
    assert!(episode.meta.source_files[1].ends_with("split_1.mcap"));
    let joints = episode.stream("/joint_states/position").unwrap();
    assert_eq!(joints.len(), 30);
    assert!(
        joints
            .timestamps
            .nanos
            .windows(2)
            .all(|w| w[1] - w[0] == 20_000_000)
    );
}

#[test]
fn lz4_mcap_and_ros1_compressions() {
    let episode = only_episode(&fixture("lz4.mcap"), &ReadOptions::default());
    assert!(episode.read_issues.is_empty(), "{}", issues(&episode));
    assert_eq!(episode.stream("/joint_states/position").unwrap().len(), 25);
    let dataset = RosbagDataset::open(&fixture("lz4.mcap"), &ReadOptions::default()).unwrap();
    assert_eq!(
        (
            dataset.format().format.as_str(),
            dataset.format().version.as_str()
        ),
        ("mcap", "ros2")
    );

    let lz4 = only_episode(&fixture("lz4.bag"), &ReadOptions::default());
    let bz2 = only_episode(&fixture("bz2.bag"), &ReadOptions::default());
    assert!(lz4.read_issues.is_empty(), "{}", issues(&lz4));
    assert_eq!(layout(&lz4), layout(&bz2));
    let expected = expect(vec![
        ("/arm/command", all(AbsoluteAction), 20),
        ("/camera/image_raw", Holds::Camera, 5),
        ("/joint_states/effort", all(JointEffort), 20),
        ("/joint_states/position", all(JointPosition), 20),
        ("/joint_states/velocity", all(JointVelocity), 20),
    ]);
    assert_eq!(layout(&lz4), expected);
    // ROS 1 `time` stamps: 1 ms before the log time.
    let joints = lz4.stream("/joint_states/position").unwrap();
    assert_eq!(joints.timestamps.provenance, TimeProvenance::Capture);
    assert_eq!(
        joints.timestamps.receipt.as_ref().unwrap()[3] - joints.timestamps.nanos[3],
        1_000_000
    );
    assert_eq!(
        numeric(&lz4, "/joint_states/effort").row(0).unwrap(),
        [1.0, 2.0, 3.0]
    );
    assert_eq!(
        numeric(&bz2, "/arm/command").row(1).unwrap(),
        [0.02, 0.2, -0.3]
    );
    let image = frames(&lz4, "/camera/image_raw");
    assert_eq!(
        (image.size, image.encoding.as_deref()),
        (Some((2, 2)), Some("mono8"))
    );
    let dataset = RosbagDataset::open(&fixture("bz2.bag"), &ReadOptions::default()).unwrap();
    assert_eq!(
        (
            dataset.format().format.as_str(),
            dataset.format().version.as_str()
        ),
        ("rosbag1", "2.0")
    );
}

#[test]
fn truncated_mcap_keeps_the_recovered_part() {
    let episode = only_episode(&fixture("truncated.mcap"), &ReadOptions::default());
    let text = issues(&episode);
    assert!(
        text.contains("22 message(s) were recovered, the last at log time 1700000000.240 s"),
        "{text}"
    );
    assert_eq!(episode.read_issues[0].kind, ReadIssueKind::Corrupt);
    assert_eq!(episode.stream("/joint_states/position").unwrap().len(), 13);
    assert!(episode.meta.extra["mcap.summary:truncated.mcap"].contains("cut short"));
}

#[test]
fn bad_chunk_crc_skips_that_chunk_only() {
    let good = only_episode(&fixture("lz4.mcap"), &ReadOptions::default());
    let episode = only_episode(&fixture("bad_crc.mcap"), &ReadOptions::default());
    let text = issues(&episode);
    assert!(
        text.contains("chunk 2 (log time 1700000000.080 s to 1700000000.240 s) fails its CRC"),
        "{text}"
    );
    assert!(text.contains("15 message(s) in it were skipped"), "{text}");
    assert_eq!(episode.read_issues.len(), 1, "{text}");
    let read: usize = episode.streams.iter().map(roboqc_model::Stream::len).sum();
    let all: usize = good.streams.iter().map(roboqc_model::Stream::len).sum();
    // 15 messages lost: 9 joint states (a row in two streams each) and 6 others.
    assert_eq!(all - read, 9 * 2 + 6);
}

#[test]
fn truncated_ros1_bag_keeps_the_recovered_part() {
    let episode = only_episode(&fixture("truncated.bag"), &ReadOptions::default());
    let text = issues(&episode);
    assert!(
        text.contains("9 message(s) were recovered, the last at 1700000000.075 s"),
        "{text}"
    );
    assert!(text.contains("past the end of the file"), "{text}");
    assert_eq!(episode.stream("/joint_states/position").unwrap().len(), 4);
}

#[test]
fn non_ros_mcap_says_what_was_not_decoded() {
    let episode = only_episode(&fixture("json.mcap"), &ReadOptions::default());
    assert!(episode.streams.is_empty());
    assert_eq!(episode.read_issues.len(), 1);
    assert_eq!(episode.read_issues[0].kind, ReadIssueKind::Empty);
    assert!(
        episode.read_issues[0]
            .message
            .contains("1 topic(s) are not ROS-encoded and were only counted: mouse (json, Mouse)")
    );
    assert!(
        episode.meta.extra["topic:mouse"]
            .contains("not decoded: message encoding `json` is not ROS")
    );
}

#[test]
fn episodes_split_by_gap_or_marker_topic() {
    for (key, value) in [(SPLIT_GAP_KEY, "1.0"), (SPLIT_TOPIC_KEY, "/episode_start")] {
        let options = ReadOptions {
            streams: BTreeMap::from([(key.to_owned(), value.to_owned())]),
            ..ReadOptions::default()
        };
        let dataset = RosbagDataset::open(&fixture("two_takes.mcap"), &options).unwrap();
        let ids: Vec<&str> = dataset
            .entries()
            .iter()
            .map(|entry| entry.id.as_str())
            .collect();
        assert_eq!(ids, ["two_takes#0", "two_takes#1"], "{key}");
        let second = dataset.read_episode(&dataset.entries()[1]).unwrap();
        assert!(second.read_issues.is_empty(), "{}", issues(&second));
        let joints = second.stream("/joint_states/position").unwrap();
        assert_eq!(joints.len(), 15);
        assert_eq!(
            joints.timestamps.receipt.as_ref().unwrap()[0],
            T0 + 2_300_000_000
        );
        let first = dataset.read_episode(&dataset.entries()[0]).unwrap();
        assert_eq!(
            first
                .stream("/joint_states/position")
                .unwrap()
                .timestamps
                .receipt
                .as_ref()
                .unwrap()[0],
            T0
        );
    }
    let whole = only_episode(&fixture("two_takes.mcap"), &ReadOptions::default());
    assert_eq!(whole.stream("/joint_states/position").unwrap().len(), 30);

    let bad = ReadOptions {
        streams: BTreeMap::from([(SPLIT_GAP_KEY.to_owned(), "soon".to_owned())]),
        ..ReadOptions::default()
    };
    let error = RosbagDataset::open(&fixture("two_takes.mcap"), &bad).unwrap_err();
    assert!(matches!(error, RosbagError::Option { .. }), "{error}");
}

#[test]
fn streams_option_renames_and_sets_kinds() {
    let options = ReadOptions {
        streams: BTreeMap::from([
            ("action".to_owned(), "/joint_states".to_owned()),
            ("gripper".to_owned(), "/no/such/topic".to_owned()),
        ]),
        ..ReadOptions::default()
    };
    let episode = only_episode(&fixture("lz4.bag"), &options);
    assert_eq!(numeric(&episode, "action").kinds(), [AbsoluteAction; 3]);
    assert_eq!(
        numeric(&episode, "action").names(),
        ["shoulder", "elbow", "wrist"]
    );
    assert!(episode.stream("/joint_states/position").is_none());
    assert_eq!(episode.roles.action, Some(ChannelRef::whole("action")));
    let missing = episode
        .read_issues
        .iter()
        .find(|issue| issue.kind == ReadIssueKind::MissingStream)
        .unwrap();
    assert_eq!(missing.stream.as_deref(), Some("gripper"));
    assert!(missing.message.contains("/no/such/topic"));
}

#[test]
fn a_folder_of_bags_is_a_dataset_of_episodes() {
    let root = fixture("");
    assert!(RosbagDataset::looks_like(&root));
    let dataset = RosbagDataset::open(&root, &ReadOptions::default()).unwrap();
    let ids: Vec<&str> = dataset
        .entries()
        .iter()
        .map(|entry| entry.id.as_str())
        .collect();
    assert_eq!(
        ids,
        [
            "bad_crc.mcap",
            "bz2.bag",
            "control.bag",
            "json.mcap",
            "lz4.bag",
            "lz4.mcap",
            "panda.mcap",
            "pixels/clean.bag",
            "pixels/defects_mcap",
            "ros2_db3",
            "ros2_mcap",
            "split_mcap",
            "truncated.bag",
            "truncated.mcap",
            "two_takes.mcap",
            "urdf.mcap",
            "zstd_messages"
        ]
    );
    assert_eq!(dataset.format().format, "rosbag");
    for entry in dataset.entries() {
        dataset.read_episode(entry).unwrap();
    }
    assert!(RosbagDataset::looks_like(&fixture("ros2_db3")));
    assert!(RosbagDataset::looks_like(&fixture("bz2.bag")));
    assert!(!RosbagDataset::looks_like(&fixture("README.md")));
}

#[test]
fn per_message_zstd_reads_like_plain() {
    let plain = only_episode(&fixture("lz4.mcap"), &ReadOptions::default());
    let zstd = only_episode(&fixture("zstd_messages"), &ReadOptions::default());
    assert!(zstd.read_issues.is_empty(), "{}", issues(&zstd));
    assert_eq!(layout(&zstd), layout(&plain));
    assert_eq!(
        numeric(&zstd, "/joint_states/position"),
        numeric(&plain, "/joint_states/position")
    );
}

#[test]
fn datasets_are_send_and_sync() {
    fn shared<T: Send + Sync>() {}
    shared::<RosbagDataset>();
}

#[test]
fn frames_read_back_with_their_pixels() {
    let mut raw = Vec::new();
    let count =
        roboqc_rosbag::read_frames(&fixture("ros2_mcap"), "/camera/image_raw", &mut |frame| {
            raw.push((
                frame.log_time,
                frame.encoding.to_owned(),
                frame.size,
                frame.step,
                frame.data.to_vec(),
            ));
        })
        .unwrap();
    assert_eq!(count, 6);
    assert_eq!(raw[1].1, "rgb8");
    assert_eq!((raw[1].2, raw[1].3), (Some((4, 3)), 12));
    assert_eq!(raw[1].4, vec![5_u8; 36], "image i holds the value i");
    let episode = only_episode(&fixture("ros2_mcap"), &ReadOptions::default());
    let FrameSource::BagMessages { log_times, .. } = &frames(&episode, "/camera/image_raw").source
    else {
        panic!("not bag messages")
    };
    let read: Vec<i64> = raw.iter().map(|frame| frame.0).collect();
    assert_eq!(&read, log_times);

    let mut png = Vec::new();
    roboqc_rosbag::read_frames(&fixture("lz4.bag"), "/camera/image_raw", &mut |frame| {
        png.push(frame.data.len());
    })
    .unwrap();
    assert_eq!(png, [4; 5]);
    let mut compressed = 0;
    roboqc_rosbag::read_frames(
        &fixture("ros2_db3"),
        "/camera/image_raw/compressed",
        &mut |frame| {
            assert!(frame.compressed && frame.data.starts_with(b"\x89PNG"));
            assert_eq!(frame.size, Some((4, 3)));
            compressed += 1;
        },
    )
    .unwrap();
    assert_eq!(compressed, 6);
}

#[test]
fn frames_read_at_some_log_times_are_exactly_those() {
    // lz4.mcap has 2 KB chunks: the chunks holding none of the wanted times are skipped.
    for bag in [
        "pixels/defects_mcap",
        "pixels/clean.bag",
        "ros2_db3",
        "lz4.mcap",
    ] {
        let episode = only_episode(&fixture(bag), &ReadOptions::default());
        for camera in episode.cameras() {
            let FrameSource::BagMessages {
                path,
                topic,
                log_times,
                ..
            } = &frames(&episode, &camera.name).source
            else {
                panic!("not bag messages")
            };
            // The first, one in the middle and the last: chunks in between may be skipped.
            let wanted = [
                log_times[0],
                log_times[log_times.len() / 2],
                log_times[log_times.len() - 1],
            ];
            let mut got = Vec::new();
            roboqc_rosbag::read_frames_at(path, topic, &wanted, &mut |time, frame| {
                assert!(frame.is_ok(), "{bag} {topic}: {:?}", frame.err());
                got.push(time);
            })
            .unwrap();
            assert_eq!(got, wanted, "{bag} {topic}");
        }
    }
}

#[test]
fn the_urdf_on_robot_description_declares_the_joint_limits() {
    let episode = only_episode(&fixture("urdf.mcap"), &ReadOptions::default());
    let limits = &episode.declared.joint_limits;
    assert_eq!(limits.position.get("shoulder"), Some(&(-1.0, 1.0)));
    assert_eq!(limits.position.get("elbow"), Some(&(-2.0, 2.0)));
    // The URDF's `velocity` and `effort` attributes fill the other two tables.
    assert_eq!(
        limits.lookup(Quantity::Velocity, "shoulder"),
        Some((-2.0, 2.0))
    );
    assert_eq!(
        limits.lookup(Quantity::Effort, "elbow"),
        Some((-10.0, 10.0))
    );
    assert_eq!(limits.velocity.len(), 2);
    assert_eq!(limits.effort.len(), 2);
    assert_eq!(
        episode.declared.joint_limits_source.as_deref(),
        Some("the URDF on /robot_description in the bag")
    );
    // The URDF is metadata, not a stream.
    assert!(episode.stream("/robot_description").is_none());
    // A bag without one declares nothing.
    let plain = only_episode(&fixture("lz4.mcap"), &ReadOptions::default());
    assert!(plain.declared.joint_limits.is_empty());
}

#[test]
fn joint_state_fields_and_joint_names_give_the_column_kinds() {
    // A Panda as its driver publishes it: position, velocity and effort of seven arm joints and
    // two finger joints, a trajectory command over the arm and one finger, the hand's TF and
    // the base's odometry.
    let episode = only_episode(&fixture("panda.mcap"), &ReadOptions::default());
    assert!(episode.read_issues.is_empty(), "{}", issues(&episode));
    let expected = expect(vec![
        (
            "/joint_states/position",
            Holds::Columns(vec![JointPosition, GripperPosition]),
            10,
        ),
        ("/joint_states/velocity", all(JointVelocity), 10),
        ("/joint_states/effort", all(JointEffort), 10),
        (
            "/panda_arm_controller/joint_trajectory/positions",
            Holds::Columns(vec![AbsoluteAction, GripperCommand]),
            10,
        ),
        ("/tf/panda_link0->panda_hand/position", all(EePosition), 10),
        (
            "/tf/panda_link0->panda_hand/orientation",
            all(EeOrientation),
            10,
        ),
        ("/odom/position", all(Other), 10),
        ("/odom/orientation", all(Other), 10),
        ("/odom/twist", all(Other), 10),
    ]);
    assert_eq!(layout(&episode), expected);
    let position = numeric(&episode, "/joint_states/position");
    assert_eq!(position.names()[7], "panda_finger_joint1");
    assert_eq!(position.kind(6), JointPosition);
    assert_eq!(position.kind(7), GripperPosition);
    assert_eq!(position.kind(8), GripperPosition);
    assert_eq!(
        numeric(&episode, "/joint_states/effort").row(0).unwrap()[8],
        5.0
    );
    assert_eq!(
        numeric(&episode, "/panda_arm_controller/joint_trajectory/positions").kinds()[7],
        GripperCommand
    );
    let columns: BTreeMap<ColumnKind, usize> =
        episode
            .columns()
            .fold(BTreeMap::new(), |mut counts, column| {
                *counts.entry(column.kind).or_default() += 1;
                counts
            });
    assert_eq!(
        columns[&JointVelocity], 9,
        "every joint's velocity, fingers too"
    );
    assert_eq!(columns[&JointEffort], 9);
    assert_eq!(columns[&GripperPosition], 2);

    // Roles: the trajectory is the action; each finger a gripper of its own; the whole joint
    // state the joint positions; the hand's TF (in metres) the end-effector position.
    assert_eq!(
        episode.roles.action,
        Some(ChannelRef::whole(
            "/panda_arm_controller/joint_trajectory/positions"
        ))
    );
    assert_eq!(
        episode.roles.grippers,
        [
            ChannelRef::columns("/joint_states/position", vec![7]),
            ChannelRef::columns("/joint_states/position", vec![8]),
            ChannelRef::columns("/panda_arm_controller/joint_trajectory/positions", vec![7]),
        ]
    );
    assert_eq!(
        episode.roles.joint_positions,
        Some(ChannelRef::whole("/joint_states/position"))
    );
    assert_eq!(
        episode.roles.ee_position,
        Some(ChannelRef::whole("/tf/panda_link0->panda_hand/position"))
    );
}

#[test]
fn control_msgs_commands_are_actions() {
    // MoveIt-style trajectory goals (three arm joints and a finger), gripper command goals and
    // servo JointJog velocities, in a ROS 1 bag.
    let episode = only_episode(&fixture("control.bag"), &ReadOptions::default());
    assert!(episode.read_issues.is_empty(), "{}", issues(&episode));
    let expected = expect(vec![
        (
            "/arm_controller/follow_joint_trajectory/goal/positions",
            Holds::Columns(vec![AbsoluteAction, GripperCommand]),
            8,
        ),
        (
            "/gripper_controller/gripper_cmd/goal",
            Holds::Columns(vec![GripperCommand, Other]),
            8,
        ),
        (
            "/servo_node/delta_joint_cmds/velocities",
            all(DeltaAction),
            8,
        ),
    ]);
    assert_eq!(layout(&episode), expected);
    let goal = numeric(
        &episode,
        "/arm_controller/follow_joint_trajectory/goal/positions",
    );
    assert_eq!(goal.names(), ["shoulder", "elbow", "wrist", "finger_joint"]);
    assert_eq!(goal.row(2).unwrap(), [0.2, -0.2, 0.3, 0.03]);
    let gripper = numeric(&episode, "/gripper_controller/gripper_cmd/goal");
    assert_eq!(gripper.names(), ["position", "max_effort"]);
    assert_eq!(gripper.column(0)[..2], [0.0, 0.08]);
    // The goals' header stamps are the capture times.
    let stream = episode
        .stream("/gripper_controller/gripper_cmd/goal")
        .unwrap();
    assert_eq!(stream.timestamps.provenance, TimeProvenance::Capture);
    assert_eq!(
        episode.roles.action,
        Some(ChannelRef::whole(
            "/arm_controller/follow_joint_trajectory/goal/positions"
        ))
    );
    assert_eq!(
        episode.roles.grippers,
        [
            ChannelRef::columns(
                "/arm_controller/follow_joint_trajectory/goal/positions",
                vec![3]
            ),
            ChannelRef::columns("/gripper_controller/gripper_cmd/goal", vec![0]),
        ]
    );
}
