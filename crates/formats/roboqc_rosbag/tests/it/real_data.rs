//! Opt-in tests on the real bags described in `shared/data/real/README.md` (sections 9–14).
//! Run with `ROBOQC_REAL_DATA_DIR=/path/to/real cargo test -p roboqc_rosbag`.

use std::path::PathBuf;

use roboqc_model::{ChannelRef, ColumnKind, Episode, ReadIssueKind, ReadOptions, TimeProvenance};
use roboqc_rosbag::RosbagDataset;

use crate::{frames, issues, numeric, only_episode};

fn real(name: &str) -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("ROBOQC_REAL_DATA_DIR") {
        return Some(PathBuf::from(dir).join(name));
    }
    eprintln!("skipped: set ROBOQC_REAL_DATA_DIR to run the real-data tests");
    None
}

fn episode(name: &str) -> Option<Episode> {
    real(name).map(|path| only_episode(&path, &ReadOptions::default()))
}

fn len(episode: &Episode, name: &str) -> usize {
    episode
        .stream(name)
        .unwrap_or_else(|| panic!("no stream {name}"))
        .len()
}

#[test]
fn evo_ros1_slam_poses() {
    let Some(episode) = episode("evo/ROS_example.bag") else {
        return;
    };
    assert!(episode.read_issues.is_empty(), "{}", issues(&episode));
    assert_eq!(len(&episode, "groundtruth/position"), 12_765);
    assert_eq!(len(&episode, "ORB-SLAM/position"), 8_362);
    assert_eq!(len(&episode, "S-PTAM/orientation"), 5_439);
    let truth = episode.stream("groundtruth/position").unwrap();
    // Header stamps equal the bag times (README).
    assert_eq!(truth.timestamps.provenance, TimeProvenance::Capture);
    assert_eq!(
        truth.timestamps.receipt.as_ref(),
        Some(&truth.timestamps.nanos)
    );
    let span = truth.timestamps.span_secs().unwrap();
    assert!((span - 889.0).abs() < 1.0, "{span}");
}

#[test]
fn evo_tf_as_ros1_lz4_and_rosbag2_sqlite() {
    let (Some(bag), Some(db3)) = (episode("evo/tf_example.bag"), episode("evo/tf_example")) else {
        return;
    };
    for episode in [&bag, &db3] {
        assert!(episode.read_issues.is_empty(), "{}", issues(episode));
        assert_eq!(len(episode, "/tf/odom->base_footprint/position"), 517);
        assert_eq!(
            episode.meta.extra["static_transforms:/tf_static"],
            "1 transform(s): base_footprint->base_link"
        );
    }
    assert_eq!(
        numeric(&bag, "/tf/odom->base_footprint/position"),
        numeric(&db3, "/tf/odom->base_footprint/position")
    );
    assert_eq!(db3.meta.extra["rosbag2.version"], "8");
}

#[test]
fn evo_nav2_mcap_odometry_tf_amcl() {
    let Some(episode) = episode("evo/nav2_turtlebot.mcap") else {
        return;
    };
    assert!(episode.read_issues.is_empty(), "{}", issues(&episode));
    assert_eq!(len(&episode, "/odom/position"), 2_639);
    assert_eq!(len(&episode, "/odom/twist"), 2_639);
    assert_eq!(len(&episode, "/amcl_pose/position"), 135);
    // A mobile base: no end effector, no joints.
    for stream in ["/odom/position", "/amcl_pose/position", "/odom/twist"] {
        let kinds = numeric(&episode, stream).kinds();
        assert!(
            kinds.iter().all(|&kind| kind == ColumnKind::Other),
            "{stream}: {kinds:?}"
        );
    }
    assert!(episode.roles.ee_position.is_none() && episode.roles.grippers.is_empty());
    assert!(
        episode.meta.extra["static_transforms:/tf_static"].starts_with("29 transform(s)"),
        "{}",
        episode.meta.extra["static_transforms:/tf_static"]
    );
    assert_eq!(
        episode.meta.extra["topic:/tf"],
        "tf2_msgs/msg/TFMessage, 5422 msgs, 55.68 Hz"
    );
}

#[test]
fn realsense_ros1_bag_cameras() {
    let Some(episode) = episode("lerobot_realsense_bag/test_rs.bag") else {
        return;
    };
    assert!(episode.read_issues.is_empty(), "{}", issues(&episode));
    let depth = frames(&episode, "/device_0/sensor_0/Depth_0/image/data");
    assert_eq!(
        (depth.count, depth.size, depth.encoding.as_deref()),
        (6, Some((640, 480)), Some("mono16"))
    );
    let color = frames(&episode, "/device_0/sensor_1/Color_0/image/data");
    assert_eq!((color.count, color.encoding.as_deref()), (5, Some("rgb8")));
    assert_eq!(episode.meta.extra["messages_read"], "375");
    assert!(
        episode.meta.extra["camera_info:/device_0/sensor_1/Color_0/info/camera_info"]
            .starts_with("640x480")
    );
}

#[test]
fn rosbagjs_none_lz4_bz2_hold_the_same_messages() {
    let (Some(plain), Some(lz4), Some(bz2)) = (
        episode("rosbagjs_fixtures/example.bag"),
        episode("rosbagjs_fixtures/example-lz4.bag"),
        episode("rosbagjs_fixtures/example-bz2.bag"),
    ) else {
        return;
    };
    for episode in [&plain, &lz4, &bz2] {
        assert!(episode.read_issues.is_empty(), "{}", issues(episode));
        assert_eq!(episode.meta.extra["messages_read"], "8647");
        assert_eq!(len(episode, "/turtle1/cmd_vel"), 357);
        assert_eq!(
            numeric(episode, "/turtle1/cmd_vel").kinds(),
            [ColumnKind::DeltaAction; 6]
        );
        assert_eq!(len(episode, "/tf/world->turtle2/position"), 1_344);
    }
    assert_eq!(
        numeric(&plain, "/turtle2/cmd_vel"),
        numeric(&bz2, "/turtle2/cmd_vel")
    );
    assert_eq!(
        plain.meta.extra["topic:/turtle1/pose"],
        "turtlesim/Pose, 1344 msgs, 62.50 Hz"
    );
}

#[test]
fn rosbagjs_unsorted_chunks_and_empty_bag() {
    let (Some(unsorted), Some(empty)) = (
        episode("rosbagjs_fixtures/example-unsorted-chunks.bag"),
        episode("rosbagjs_fixtures/no-messages.bag"),
    ) else {
        return;
    };
    assert_eq!(
        unsorted.meta.extra["topic:foo"],
        "std_msgs/String, 3 msgs, 1.00 Hz"
    );
    assert_eq!(empty.read_issues.len(), 1, "{}", issues(&empty));
    assert_eq!(empty.read_issues[0].kind, ReadIssueKind::Empty);
    assert!(
        empty.read_issues[0]
            .message
            .contains("the bag has no topics")
    );
}

#[test]
fn rerun_rosbag2_mcap_sensor_types() {
    use ColumnKind::{GripperPosition, JointEffort, JointPosition, JointVelocity};
    let Some(episode) = episode("rerun_rosbag2_mcap/rosbag2_2025_09_10-13_03_56_0.mcap") else {
        return;
    };
    assert!(episode.read_issues.is_empty(), "{}", issues(&episode));
    let joints = numeric(&episode, "/joint_state/position");
    assert_eq!(joints.rows(), 15);
    assert_eq!(
        joints.names(),
        [
            "shoulder_joint",
            "elbow_joint",
            "wrist_joint",
            "gripper_joint"
        ]
    );
    assert_eq!(len(&episode, "/joint_state/effort"), 15);
    assert_eq!(
        joints.kinds(),
        [JointPosition, JointPosition, JointPosition, GripperPosition]
    );
    assert_eq!(
        numeric(&episode, "/joint_state/velocity").kinds(),
        [JointVelocity; 4]
    );
    assert_eq!(
        numeric(&episode, "/joint_state/effort").kinds(),
        [JointEffort; 4]
    );
    assert_eq!(
        episode.roles.grippers,
        [ChannelRef::columns("/joint_state/position", vec![3])]
    );
    let jpeg = frames(&episode, "/compressed_image");
    assert_eq!(
        (jpeg.size, jpeg.encoding.as_deref()),
        (Some((640, 480)), Some("jpeg"))
    );
    assert_eq!(frames(&episode, "/image").size, Some((640, 480)));
    assert_eq!(len(&episode, "/imu/orientation"), 1);
    assert_eq!(episode.meta.extra["mcap.rosbag2.ROS_DISTRO"], "humble");
    assert_eq!(
        episode.meta.extra["topic:/point_cloud2"],
        "sensor_msgs/msg/PointCloud2, 1 msgs"
    );
    assert_eq!(
        episode.meta.extra["topic:/temperature"],
        "sensor_msgs/msg/Temperature, 0 msgs"
    );
    assert_eq!(episode.meta.extra["messages_read"], "194");
}

#[test]
fn rerun_non_ros_mcap_says_what_was_not_decoded() {
    let Some(root) = real("rerun_mcap_nonros") else {
        return;
    };
    let dataset = RosbagDataset::open(&root, &ReadOptions::default()).unwrap();
    assert_eq!(dataset.entries().len(), 2);
    let first = dataset.read_episode(&dataset.entries()[0]).unwrap();
    assert!(first.streams.is_empty());
    assert!(first.read_issues[0].message.contains(
        "2 topic(s) are not ROS-encoded and were only counted: mouse (json, MouseEvent), pose (protobuf, foxglove.PoseInFrame)"
    ), "{}", issues(&first));
    assert_eq!(first.meta.extra["messages_read"], "293");
    let second = dataset.read_episode(&dataset.entries()[1]).unwrap();
    assert!(
        second.meta.extra["topic:/test/points"]
            .contains("5 msgs, 10.00 Hz, not decoded: message encoding `protobuf`")
    );
}

#[test]
fn ros2_rosbag2_test_bags_each_open_or_refuse_precisely() {
    let Some(root) = real("ros2_rosbag2_test_bags") else {
        return;
    };
    let dataset = RosbagDataset::open(&root, &ReadOptions::default()).unwrap();
    let ids: Vec<&str> = dataset
        .entries()
        .iter()
        .map(|entry| entry.id.as_str())
        .collect();
    assert_eq!(
        ids,
        [
            "mcap/bag_with_topics_and_service_events",
            "mcap/cdr_test",
            "mcap/reindex_multiple_files_no_metadata",
            "mcap/talker",
            "mcap/test_bag_for_seek",
            "mcap/wbag",
            "mcap/wrong_rmw_test",
            "sqlite3/cdr_test",
            "sqlite3/empty_bag",
            "sqlite3/talker",
        ]
    );
    let read = |index: usize| dataset.read_episode(&dataset.entries()[index]);
    let reindex = read(2).unwrap();
    assert_eq!(
        reindex.meta.source_files.len(),
        3,
        "three split files without metadata"
    );
    assert_eq!(
        reindex.meta.extra["topic:/chatter"],
        "std_msgs/msg/String, 3177 msgs, 499.99 Hz"
    );
    let seek = read(4).unwrap();
    assert_eq!(
        seek.meta.extra["topic:topic1"],
        "test_msgs/BasicTypes, 5 msgs, 10.00 Hz"
    );
    let wbag = read(5).unwrap();
    assert!(issues(&wbag).contains("metadata.yaml says the bag spans 2623 to 3034 ns since the epoch, but its messages span 1000 to 2998"), "{}", issues(&wbag));
    assert_eq!(wbag.meta.source_files.len(), 5);
    let wrong = read(6).unwrap_err();
    assert!(
        wrong
            .message
            .contains("serialization format `wrong_format` for all 2 topic(s)"),
        "{}",
        wrong.message
    );
    let empty = read(8).unwrap();
    assert_eq!(empty.meta.extra["messages_read"], "0");
    for (mcap, sqlite) in [(1, 7), (3, 9)] {
        let (a, b) = (read(mcap).unwrap(), read(sqlite).unwrap());
        let topics = |episode: &Episode| {
            episode
                .meta
                .extra
                .iter()
                .filter(|(key, _)| key.starts_with("topic:"))
                .map(|(key, value)| format!("{key}={value}"))
                .collect::<Vec<_>>()
        };
        assert_eq!(topics(&a), topics(&b), "the same bag in both storages");
    }
    for index in [0, 1, 3, 7, 9] {
        let episode = read(index).unwrap();
        assert_eq!(episode.read_issues.len(), 1, "{}", issues(&episode));
        assert_eq!(episode.read_issues[0].kind, ReadIssueKind::Empty);
    }
}
