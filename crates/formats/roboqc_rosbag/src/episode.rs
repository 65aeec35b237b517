//! Messages → episode: which topic becomes which stream, with which timestamps.
//!
//! Only topics with a typed view are decoded (`JointState`, images, poses, twists, wrenches,
//! IMU, odometry, TF, trajectories, `control_msgs` trajectory and gripper goals and joint jogs,
//! `std_msgs` numbers); every other topic is counted (type,
//! messages, rate) into the metadata without decoding a byte, which keeps a pass over a bag
//! full of point clouds cheap.
//!
//! Time: a stream whose messages all carry a non-zero `header.stamp` gets those as
//! [`TimeProvenance::Capture`] and the bag's log times in [`Timestamps::receipt`]; messages
//! without a header (or with zero stamps, as many drivers publish) get the log times as
//! [`TimeProvenance::Receipt`].

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use roboqc_model::{
    Episode, FrameData, FrameSource, NumericData, ReadIssue, ReadIssueKind, ReadOptions, Stream,
    StreamData, TimeProvenance, Timestamps,
};

use crate::bag::{Connection, Integrity};
use crate::kinds::{self, Origin};
use crate::msg::{self, MessageSet, Typed, Wire, builtin, normalise_type_name};

/// Keys of `ReadOptions.streams` that configure the reader instead of naming a stream.
pub const SPLIT_TOPIC_KEY: &str = "rosbag.split_topic";
/// See [`SPLIT_TOPIC_KEY`].
pub const SPLIT_GAP_KEY: &str = "rosbag.split_gap_secs";

/// One numeric series being collected.
#[derive(Debug, Default)]
struct Series {
    names: Vec<String>,
    values: Vec<f64>,
    capture: Vec<Option<i64>>,
    receipt: Vec<i64>,
    /// Messages whose length or names did not match the first one.
    ragged: u64,
    unit: Option<&'static str>,
    /// The frame the series describes, when the message names one (odometry's
    /// `child_frame_id`, from the first message): it says whether a pose is an end effector's.
    child_frame: Option<String>,
}

impl Series {
    fn push(&mut self, names: &[String], row: &[f64], capture: Option<i64>, receipt: i64) {
        if row.is_empty() {
            return;
        }
        if self.names.is_empty() && self.values.is_empty() {
            self.names = if names.len() == row.len() {
                names.to_vec()
            } else {
                (0..row.len()).map(|i| i.to_string()).collect()
            };
        }
        if row.len() != self.names.len() {
            self.ragged += 1;
            return;
        }
        if names.len() == row.len() && names != self.names.as_slice() {
            // Same joints in another order: reorder by name; different joints: skip.
            let mut reordered = Vec::with_capacity(row.len());
            for name in &self.names {
                let Some(at) = names.iter().position(|candidate| candidate == name) else {
                    self.ragged += 1;
                    return;
                };
                reordered.push(row.get(at).copied().unwrap_or(f64::NAN));
            }
            self.values.extend(reordered);
        } else {
            self.values.extend_from_slice(row);
        }
        self.capture.push(capture.filter(|&stamp| stamp != 0));
        self.receipt.push(receipt);
    }
}

#[derive(Debug, Default)]
struct Camera {
    log_times: Vec<i64>,
    capture: Vec<Option<i64>>,
    size: Option<(u32, u32)>,
    encoding: Option<String>,
}

/// How a topic's messages are used.
#[derive(Debug)]
enum Sink {
    /// Counted only (unknown type, or not decodable).
    Count,
    /// Numeric series by suffix (`position`, `velocity`, …; empty for a single series).
    Series(BTreeMap<String, Series>),
    /// Camera frames.
    Camera(Camera),
    /// Camera calibration, reported in the metadata.
    CameraInfo(Option<msg::views::CameraInfo>),
    /// The robot's URDF (`/robot_description`, latched): its joint limits become the limits
    /// the dataset declares for `value_out_of_range`.
    RobotDescription(Option<String>),
    /// Text on any other topic: counted only.
    Text,
}

#[derive(Debug)]
struct Topic {
    msg_type: String,
    /// `msg_type` normalised (`pkg/Type`).
    type_name: String,
    encoding: String,
    count: u64,
    first_log: i64,
    last_log: i64,
    set: Option<Arc<MessageSet>>,
    wire: Wire,
    /// Why the topic is not decoded, when it would be.
    not_decoded: Option<String>,
    decode_errors: u64,
    first_error: Option<String>,
    other_types: u64,
    sink: Sink,
}

/// Builds one episode from the messages delivered to [`Builder::message`].
#[derive(Debug)]
pub struct Builder {
    topics: BTreeMap<String, Topic>,
    bag: PathBuf,
}

/// What to decode a connection with, or why not.
pub(crate) fn decoder_for(connection: &Connection) -> Result<(Arc<MessageSet>, Wire), String> {
    let wire = match connection.encoding.as_str() {
        "cdr" => Wire::Cdr,
        "ros1" => Wire::Ros1,
        other => {
            return Err(format!(
                "message encoding `{other}` is not ROS (roboqc decodes cdr and ros1)"
            ));
        }
    };
    let normalised = normalise_type_name(&connection.msg_type);
    let text = match connection.schema_encoding.as_str() {
        "ros2msg" | "ros1msg" | "" if !connection.definition.trim().is_empty() => {
            connection.definition.clone()
        }
        encoding => builtin::definition(&normalised).ok_or_else(|| {
            if encoding.is_empty() {
                "the bag carries no message definition and the type is not one roboqc knows"
                    .to_owned()
            } else {
                format!("schema encoding `{encoding}` is not parsed and the type is not one roboqc knows")
            }
        })?,
    };
    let set = msg::parse(&connection.msg_type, &text).map_err(|error| error.to_string())?;
    Ok((Arc::new(set), wire))
}

impl Builder {
    /// A builder for a bag at `bag`.
    pub fn new(bag: &Path) -> Self {
        Self {
            topics: BTreeMap::new(),
            bag: bag.to_path_buf(),
        }
    }

    /// Registers a topic the container declares, so that topics without messages are listed.
    pub fn declare(&mut self, connection: &Connection) {
        if !self.topics.contains_key(&connection.topic) {
            let topic = Self::new_topic(connection);
            self.topics.insert(connection.topic.clone(), topic);
        }
    }

    fn new_topic(connection: &Connection) -> Topic {
        let normalised = normalise_type_name(&connection.msg_type);
        let known = msg::views::is_known(&normalised)
            || matches!(
                normalised.as_str(),
                "sensor_msgs/CameraInfo" | "sensor_msgs/Image" | "sensor_msgs/CompressedImage"
            );
        let mut topic = Topic {
            msg_type: connection.msg_type.clone(),
            type_name: normalised.clone(),
            encoding: connection.encoding.clone(),
            count: 0,
            first_log: i64::MAX,
            last_log: i64::MIN,
            set: None,
            wire: Wire::Cdr,
            not_decoded: None,
            decode_errors: 0,
            first_error: None,
            other_types: 0,
            sink: Sink::Count,
        };
        if !matches!(connection.encoding.as_str(), "cdr" | "ros1") {
            topic.not_decoded = Some(format!(
                "message encoding `{}` is not ROS (roboqc decodes cdr and ros1)",
                connection.encoding
            ));
            return topic;
        }
        if !known {
            return topic;
        }
        match decoder_for(connection) {
            Ok((set, wire)) => {
                topic.set = Some(set);
                topic.wire = wire;
                topic.sink = match normalised.as_str() {
                    "sensor_msgs/Image" | "sensor_msgs/CompressedImage" => {
                        Sink::Camera(Camera::default())
                    }
                    "sensor_msgs/CameraInfo" => Sink::CameraInfo(None),
                    "std_msgs/String" if connection.topic.ends_with("robot_description") => {
                        Sink::RobotDescription(None)
                    }
                    "std_msgs/String" => Sink::Text,
                    _ => Sink::Series(BTreeMap::new()),
                };
            }
            Err(reason) => topic.not_decoded = Some(reason),
        }
        topic
    }

    /// One message.
    pub fn message(&mut self, connection: &Connection, log_time: i64, data: &[u8]) {
        if !self.topics.contains_key(&connection.topic) {
            let topic = Self::new_topic(connection);
            self.topics.insert(connection.topic.clone(), topic);
        }
        let Some(topic) = self.topics.get_mut(&connection.topic) else {
            return;
        };
        topic.count += 1;
        topic.first_log = topic.first_log.min(log_time);
        topic.last_log = topic.last_log.max(log_time);
        if topic.msg_type != connection.msg_type {
            topic.other_types += 1;
            return;
        }
        let Some(set) = topic.set.clone() else {
            return;
        };
        let decoded = match msg::decode(&set, topic.wire, data) {
            Ok(decoded) => decoded,
            Err(error) => {
                topic.decode_errors += 1;
                topic.first_error.get_or_insert_with(|| error.to_string());
                return;
            }
        };
        let type_name = &topic.type_name;
        let Some(typed) = msg::view(type_name, &decoded) else {
            topic.decode_errors += 1;
            topic.first_error.get_or_insert_with(|| {
                format!("the decoded message lacks fields the {type_name} view needs (a non-standard definition)")
            });
            return;
        };
        record(&mut topic.sink, typed, log_time);
    }

    /// Finishes the episode.
    pub fn finish(
        self,
        episode: &mut Episode,
        options: &ReadOptions,
        declared_counts: &BTreeMap<String, u64>,
        integrity: &Integrity,
    ) {
        let mut streams = Vec::new();
        let mut not_ros = Vec::new();
        for (name, topic) in &self.topics {
            if let Some(entry) =
                report_topic(name, topic, &self.bag, episode, declared_counts, integrity)
            {
                not_ros.push(entry);
            }
        }
        let topic_count = self.topics.len();
        // The collected values move into the streams (no copy of a long bag's series).
        for (name, topic) in self.topics {
            streams.extend(topic_streams(&name, topic, &self.bag, episode));
        }
        streams.sort_by(|a, b| a.name.cmp(&b.name));
        episode.streams = streams;
        apply_overrides(episode, options);
        episode.roles = kinds::roles(&episode.streams);
        if episode.streams.is_empty() {
            let detail = if !not_ros.is_empty() {
                format!(
                    "; {} topic(s) are not ROS-encoded and were only counted: {}",
                    not_ros.len(),
                    not_ros.join(", ")
                )
            } else if topic_count == 0 {
                "; the bag has no topics".to_owned()
            } else {
                String::new()
            };
            episode.read_issues.push(issue(
                ReadIssueKind::Empty,
                None,
                &self.bag,
                format!(
                    "no topic holds messages roboqc turns into streams ({} topic(s), {} message(s) read){detail}",
                    topic_count,
                    integrity.messages
                ),
                "roboqc maps sensor_msgs (JointState, Image, CompressedImage, Imu), geometry_msgs (Pose/Twist/Wrench[Stamped]), nav_msgs/Odometry, tf2_msgs/TFMessage, trajectory_msgs/JointTrajectory, control_msgs (FollowJointTrajectory and GripperCommand goals, JointJog) and std_msgs numbers; per-topic counts and rates are in the metadata",
            ));
        }
    }
}

/// Puts a topic's summary (type, count, rate, what was not decoded) into the metadata and its
/// problems into the read issues; returns the topic's description when it is not ROS-encoded.
fn report_topic(
    name: &str,
    topic: &Topic,
    bag: &Path,
    episode: &mut Episode,
    declared_counts: &BTreeMap<String, u64>,
    integrity: &Integrity,
) -> Option<String> {
    let mut not_ros = None;
    // In f64: log times from a damaged bag can be i64::MIN and i64::MAX (their difference
    // overflowed; found by the db3 fuzz target).
    let rate = if topic.count >= 2 && topic.last_log > topic.first_log {
        format!(
            ", {:.2} Hz",
            (topic.count - 1) as f64 * 1e9 / (topic.last_log as f64 - topic.first_log as f64)
        )
    } else {
        String::new()
    };
    let mut summary = format!("{}, {} msgs{rate}", topic.msg_type, topic.count);
    if let Some(reason) = &topic.not_decoded {
        let _ = write!(summary, ", not decoded: {reason}");
        if topic.encoding == "cdr" || topic.encoding == "ros1" {
            if topic.count > 0 {
                episode.read_issues.push(issue(
                        ReadIssueKind::WrongType,
                        Some(name),
                        bag,
                        format!("topic {name} ({}) holds {} message(s) that cannot be decoded: {reason}", topic.msg_type, topic.count),
                        "record with a rosbag2 version that stores message definitions (Iron or later), or map the topic to a supported type",
                    ));
            }
        } else {
            not_ros = Some(format!("{name} ({}, {})", topic.encoding, topic.msg_type));
        }
    }
    if topic.decode_errors > 0 {
        let _ = write!(summary, ", {} not decodable", topic.decode_errors);
        episode.read_issues.push(issue(
            ReadIssueKind::Corrupt,
            Some(name),
            bag,
            format!(
                "{} of {} message(s) on {name} ({}) do not decode: {}",
                topic.decode_errors,
                topic.count,
                topic.msg_type,
                topic.first_error.as_deref().unwrap_or("unknown error")
            ),
            "the messages do not match their definition (corrupt data or a wrong definition)",
        ));
    }
    if topic.other_types > 0 {
        episode.read_issues.push(issue(
            ReadIssueKind::WrongType,
            Some(name),
            bag,
            format!(
                "{} message(s) on {name} have another type than {}; they were skipped",
                topic.other_types, topic.msg_type
            ),
            "publish one type per topic",
        ));
    }
    if let Some(declared) = declared_counts.get(name)
        && *declared != topic.count
        && !integrity.stopped_early
    {
        episode.read_issues.push(issue(
            ReadIssueKind::Corrupt,
            Some(name),
            bag,
            format!(
                "metadata.yaml counts {declared} message(s) on {name} but the storage holds {}",
                topic.count
            ),
            "metadata.yaml is stale or was edited; `ros2 bag reindex` rewrites it",
        ));
    }
    episode.meta.extra.insert(format!("topic:{name}"), summary);
    not_ros
}

fn issue(
    kind: ReadIssueKind,
    stream: Option<&str>,
    path: &Path,
    message: String,
    hint: &str,
) -> ReadIssue {
    ReadIssue {
        kind,
        stream: stream.map(str::to_owned),
        path: Some(path.to_path_buf()),
        message,
        hint: hint.to_owned(),
    }
}

fn xyz(prefix: &str) -> Vec<String> {
    ["x", "y", "z"]
        .iter()
        .map(|axis| format!("{prefix}{axis}"))
        .collect()
}

/// The joint limits of the URDF on `topic`, as the limits the dataset declares.
fn declare_limits(topic: &str, urdf: Option<&str>, bag: &Path, episode: &mut Episode) {
    let Some(urdf) = urdf else { return };
    match roboqc_model::parse_urdf_limits(urdf) {
        Ok(limits) if !limits.is_empty() => {
            episode.declared.joint_limits = limits;
            episode.declared.joint_limits_source = Some(format!("the URDF on {topic} in the bag"));
        }
        Ok(_) => {
            episode.meta.extra.insert(
                format!("robot_description:{topic}"),
                "a URDF with no joint limits".to_owned(),
            );
        }
        Err(error) => episode.read_issues.push(issue(
            ReadIssueKind::WrongType,
            Some(topic),
            bag,
            format!("{topic} is not a valid URDF, so its joint limits are not used: {error}"),
            "publish the robot's URDF on /robot_description, or give the limits with --urdf or [limits] in roboqc.toml",
        )),
    }
}

fn quaternion_names() -> Vec<String> {
    ["qx", "qy", "qz", "qw"]
        .iter()
        .map(|n| (*n).to_owned())
        .collect()
}

fn series<'s>(map: &'s mut BTreeMap<String, Series>, suffix: &str) -> &'s mut Series {
    map.entry(suffix.to_owned()).or_default()
}

fn record(sink: &mut Sink, typed: Typed, log_time: i64) {
    match sink {
        Sink::Count | Sink::Text => {}
        Sink::RobotDescription(first) => {
            if first.is_none()
                && let Typed::Text(urdf) = typed
            {
                *first = Some(urdf);
            }
        }
        Sink::CameraInfo(first) => {
            if first.is_none()
                && let Typed::CameraInfo(info) = typed
            {
                *first = Some(info);
            }
        }
        Sink::Camera(camera) => {
            let (stamp, size, encoding) = match typed {
                Typed::Image(image) => (
                    image.header.stamp_nanos,
                    Some((image.width, image.height)),
                    image.encoding,
                ),
                Typed::CompressedImage(image) => {
                    (image.header.stamp_nanos, image.size, image.format)
                }
                _ => return,
            };
            camera.log_times.push(log_time);
            camera.capture.push(stamp.filter(|&stamp| stamp != 0));
            camera.size = camera.size.or(size);
            if camera.encoding.is_none() && !encoding.is_empty() {
                camera.encoding = Some(encoding);
            }
        }
        Sink::Series(map) => record_series(map, typed, log_time),
    }
}

#[expect(clippy::too_many_lines, reason = "one short arm per typed view")]
fn record_series(map: &mut BTreeMap<String, Series>, typed: Typed, log: i64) {
    let metres = |series: &mut Series| series.unit = Some("m");
    match typed {
        Typed::JointState(joints) => {
            let stamp = joints.header.stamp_nanos;
            series(map, "position").push(&joints.name, &joints.position, stamp, log);
            series(map, "velocity").push(&joints.name, &joints.velocity, stamp, log);
            series(map, "effort").push(&joints.name, &joints.effort, stamp, log);
        }
        Typed::Pose(pose) => {
            let stamp = pose.header.stamp_nanos;
            let position = series(map, "position");
            metres(position);
            position.push(&xyz(""), &pose.position, stamp, log);
            series(map, "orientation").push(&quaternion_names(), &pose.orientation, stamp, log);
        }
        Typed::Twist(twist) => {
            let names: Vec<String> = xyz("linear.").into_iter().chain(xyz("angular.")).collect();
            let row: Vec<f64> = twist.linear.iter().chain(&twist.angular).copied().collect();
            series(map, "").push(&names, &row, twist.header.stamp_nanos, log);
        }
        Typed::Wrench(wrench) => {
            let names: Vec<String> = xyz("force.").into_iter().chain(xyz("torque.")).collect();
            let row: Vec<f64> = wrench.force.iter().chain(&wrench.torque).copied().collect();
            series(map, "").push(&names, &row, wrench.header.stamp_nanos, log);
        }
        Typed::Imu(imu) => {
            let stamp = imu.header.stamp_nanos;
            series(map, "orientation").push(&quaternion_names(), &imu.orientation, stamp, log);
            series(map, "angular_velocity").push(&xyz(""), &imu.angular_velocity, stamp, log);
            series(map, "linear_acceleration").push(&xyz(""), &imu.linear_acceleration, stamp, log);
        }
        Typed::Odometry(odometry) => {
            let stamp = odometry.header.stamp_nanos;
            let child = odometry.child_frame_id.trim_start_matches('/');
            for suffix in ["position", "orientation"] {
                let part = series(map, suffix);
                if part.child_frame.is_none() && !child.is_empty() {
                    part.child_frame = Some(child.to_owned());
                }
            }
            let position = series(map, "position");
            metres(position);
            position.push(&xyz(""), &odometry.pose.position, stamp, log);
            series(map, "orientation").push(
                &quaternion_names(),
                &odometry.pose.orientation,
                stamp,
                log,
            );
            let names: Vec<String> = xyz("linear.").into_iter().chain(xyz("angular.")).collect();
            let row: Vec<f64> = odometry
                .twist
                .linear
                .iter()
                .chain(&odometry.twist.angular)
                .copied()
                .collect();
            series(map, "twist").push(&names, &row, stamp, log);
        }
        Typed::Tf(tf) => {
            for transform in tf.transforms {
                let pair = format!(
                    "{}->{}",
                    transform.header.frame_id.trim_start_matches('/'),
                    transform.child_frame_id.trim_start_matches('/')
                );
                let stamp = transform.header.stamp_nanos;
                let position = series(map, &format!("{pair}/position"));
                metres(position);
                position.push(&xyz(""), &transform.translation, stamp, log);
                series(map, &format!("{pair}/orientation")).push(
                    &quaternion_names(),
                    &transform.rotation,
                    stamp,
                    log,
                );
            }
        }
        Typed::JointTrajectory(trajectory) => {
            if let Some(point) = trajectory.points.first() {
                series(map, "positions").push(
                    &trajectory.joint_names,
                    &point.positions,
                    trajectory.header.stamp_nanos,
                    log,
                );
            }
        }
        Typed::GripperCommand(command) => {
            let names = ["position".to_owned(), "max_effort".to_owned()];
            let row = [command.position, command.max_effort];
            series(map, "").push(&names, &row, command.header.stamp_nanos, log);
        }
        Typed::JointJog(jog) => {
            let stamp = jog.header.stamp_nanos;
            series(map, "displacements").push(&jog.joint_names, &jog.displacements, stamp, log);
            series(map, "velocities").push(&jog.joint_names, &jog.velocities, stamp, log);
        }
        Typed::MultiArray(array) => {
            series(map, "").push(&array.labels, &array.data, None, log);
        }
        Typed::Scalar(value) => series(map, "").push(&[], &[value], None, log),
        Typed::Image(_) | Typed::CompressedImage(_) | Typed::CameraInfo(_) | Typed::Text(_) => {}
    }
}

fn timestamps(capture: &[Option<i64>], receipt: Vec<i64>) -> Timestamps {
    if !capture.is_empty() && capture.iter().all(Option::is_some) {
        Timestamps {
            nanos: capture.iter().map(|stamp| stamp.unwrap_or(0)).collect(),
            provenance: TimeProvenance::Capture,
            receipt: Some(receipt),
        }
    } else {
        Timestamps::measured(receipt, TimeProvenance::Receipt)
    }
}

#[expect(
    clippy::too_many_lines,
    reason = "one match over the sinks, each short"
)]
fn topic_streams(name: &str, topic: Topic, bag: &Path, episode: &mut Episode) -> Vec<Stream> {
    let type_name = normalise_type_name(&topic.msg_type);
    let mut streams = Vec::new();
    match topic.sink {
        Sink::Count | Sink::Text => {}
        Sink::RobotDescription(urdf) => declare_limits(name, urdf.as_deref(), bag, episode),
        Sink::CameraInfo(info) => {
            if let Some(info) = &info {
                episode.meta.extra.insert(
                    format!("camera_info:{name}"),
                    format!(
                        "{}x{} {} (frame {}), {} msgs",
                        info.width,
                        info.height,
                        info.distortion_model,
                        info.header.frame_id,
                        topic.count
                    ),
                );
            }
        }
        Sink::Camera(camera) => {
            if camera.log_times.is_empty() {
                return streams;
            }
            let zero_stamps = camera
                .capture
                .iter()
                .filter(|stamp| stamp.is_none())
                .count();
            if zero_stamps > 0 {
                episode.meta.extra.insert(
                    format!("header_stamp_missing:{name}"),
                    format!(
                        "{zero_stamps} of {} messages have a zero header.stamp; log times used",
                        camera.log_times.len()
                    ),
                );
            }
            streams.push(Stream {
                name: name.to_owned(),
                timestamps: timestamps(&camera.capture, camera.log_times.clone()),
                frame_index: None,
                unit: None,
                data: StreamData::Frames(FrameData {
                    source: FrameSource::BagMessages {
                        path: bag.to_path_buf(),
                        topic: name.to_owned(),
                        msg_type: topic.msg_type.clone(),
                        log_times: camera.log_times.clone(),
                    },
                    count: camera.log_times.len(),
                    size: camera.size,
                    encoding: camera.encoding.clone(),
                }),
            });
        }
        Sink::Series(map) if name.ends_with("tf_static") => {
            // Static transforms are the robot's geometry, not a time series.
            let pairs: Vec<&str> = map
                .keys()
                .filter_map(|suffix| suffix.strip_suffix("/position"))
                .collect();
            episode.meta.extra.insert(
                format!("static_transforms:{name}"),
                format!("{} transform(s): {}", pairs.len(), pairs.join(", ")),
            );
        }
        Sink::Series(map) => {
            for (suffix, series) in map {
                if series.receipt.is_empty() {
                    continue;
                }
                let stream_name = if suffix.is_empty() {
                    name.to_owned()
                } else {
                    format!("{}/{suffix}", name.trim_end_matches('/'))
                };
                if series.ragged > 0 {
                    episode.read_issues.push(issue(
                        ReadIssueKind::WrongType,
                        Some(&stream_name),
                        bag,
                        format!(
                            "{} message(s) on {name} have another length or other names than the first ({} columns: {}); they were skipped",
                            series.ragged,
                            series.names.len(),
                            series.names.join(", ")
                        ),
                        "publish the same joints in every message",
                    ));
                }
                let zero_stamps = series
                    .capture
                    .iter()
                    .filter(|stamp| stamp.is_none())
                    .count();
                if zero_stamps > 0 && zero_stamps < series.capture.len() {
                    episode.meta.extra.insert(
                        format!("header_stamp_missing:{stream_name}"),
                        format!(
                            "{zero_stamps} of {} messages have a zero header.stamp; log times used",
                            series.capture.len()
                        ),
                    );
                }
                let origin = Origin {
                    topic: name,
                    type_name: &type_name,
                    suffix: &suffix,
                    child_frame: series.child_frame.as_deref(),
                };
                let kinds = kinds::column_kinds(&origin, &series.names);
                let timestamps = timestamps(&series.capture, series.receipt);
                let Ok(data) = NumericData::new(series.names.len(), series.values, series.names)
                else {
                    continue;
                };
                streams.push(Stream {
                    name: stream_name,
                    timestamps,
                    frame_index: None,
                    unit: series.unit.map(str::to_owned),
                    data: StreamData::Numeric(data.with_kinds(kinds)),
                });
            }
        }
    }
    streams
}

/// `ReadOptions.streams`: `new name → existing stream or topic`. The stream is renamed and its
/// columns' kinds taken from the new name where that says one ([`kinds::renamed_kinds`]).
fn apply_overrides(episode: &mut Episode, options: &ReadOptions) {
    for (name, source) in &options.streams {
        if name == SPLIT_TOPIC_KEY || name == SPLIT_GAP_KEY {
            continue;
        }
        let found = episode
            .streams
            .iter()
            .position(|stream| stream.name == *source)
            .or_else(|| {
                let preferred = [format!("{source}/position"), format!("{source}/positions")];
                episode
                    .streams
                    .iter()
                    .position(|stream| preferred.contains(&stream.name))
            })
            .or_else(|| {
                let prefix = format!("{}/", source.trim_end_matches('/'));
                episode
                    .streams
                    .iter()
                    .position(|stream| stream.name.starts_with(&prefix))
            });
        let Some(at) = found else {
            episode.read_issues.push(ReadIssue {
                kind: ReadIssueKind::MissingStream,
                stream: Some(name.clone()),
                path: None,
                message: format!(
                    "stream `{name}` is configured as `{source}`, which is neither a topic nor a stream of this bag"
                ),
                hint: "fix the topic name in roboqc.toml (`roboqc check` lists the topics in the episode metadata)".to_owned(),
            });
            continue;
        };
        let Some(stream) = episode.streams.get_mut(at) else {
            continue;
        };
        stream.name.clone_from(name);
        if let StreamData::Numeric(data) = &mut stream.data {
            let renamed = kinds::renamed_kinds(name, data.names(), data.kinds());
            for (dim, kind) in renamed.into_iter().enumerate() {
                data.set_kind(dim, kind);
            }
        }
    }
    episode.streams.sort_by(|a, b| a.name.cmp(&b.name));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_reorders_joints_and_counts_ragged_rows() {
        let names = |list: &[&str]| list.iter().map(|n| (*n).to_owned()).collect::<Vec<_>>();
        let mut series = Series::default();
        series.push(&names(&["a", "b"]), &[1.0, 2.0], Some(5), 6);
        series.push(&names(&["b", "a"]), &[4.0, 3.0], Some(7), 8);
        series.push(&names(&["a"]), &[9.0], Some(9), 10);
        series.push(&names(&["a", "c"]), &[9.0, 9.0], Some(9), 10);
        series.push(&names(&["a", "b"]), &[5.0, 6.0], Some(0), 12);
        assert_eq!(series.values, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(series.ragged, 2);
        let ts = timestamps(&series.capture, series.receipt.clone());
        assert_eq!(
            ts.provenance,
            TimeProvenance::Receipt,
            "a zero stamp means unstamped"
        );
        assert_eq!(ts.nanos, [6, 8, 12]);
        let ts = timestamps(&[Some(1), Some(2)], vec![3, 4]);
        assert_eq!(ts.provenance, TimeProvenance::Capture);
        assert_eq!(ts.receipt, Some(vec![3, 4]));
    }
}
