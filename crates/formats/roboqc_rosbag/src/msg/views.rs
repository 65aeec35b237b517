//! Typed views of the message types a quality checker needs, read out of a decoded [`Struct`].
//! They work on ROS 1 and ROS 2 alike (the field names are the same; only the stamp type and
//! a few capitalisations differ: ROS 1 `CameraInfo` has `D`/`K`, ROS 2 `d`/`k`).

use super::value::{Struct, Value};

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    /// `header.stamp` in nanoseconds.
    pub stamp_nanos: Option<i64>,
    /// `header.frame_id`.
    pub frame_id: String,
}

impl Header {
    fn of(message: &Struct<'_>) -> Option<Self> {
        let header = message.child("header")?;
        Some(Self {
            stamp_nanos: header.get("stamp").and_then(Value::stamp_nanos),
            frame_id: header
                .get("frame_id")
                .and_then(Value::as_str)
                .unwrap_or_default()
                .to_owned(),
        })
    }
}

/// `sensor_msgs/JointState`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad or m).
    pub position: Vec<f64>,
    /// Velocities.
    pub velocity: Vec<f64>,
    /// Efforts (N·m or N).
    pub effort: Vec<f64>,
}

/// `sensor_msgs/Image` without its pixels.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Image {
    /// Header.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding (`rgb8`, `mono16`, …).
    pub encoding: String,
    /// Row length in bytes.
    pub step: u32,
    /// Length of `data`.
    pub data_len: usize,
}

/// `sensor_msgs/CompressedImage` without its bytes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CompressedImage {
    /// Header.
    pub header: Header,
    /// `jpeg`, `png`, `rgb8; jpeg compressed bgr8`, ….
    pub format: String,
    /// Size read from the JPEG/PNG header, when it has one.
    pub size: Option<(u32, u32)>,
    /// Length of `data`.
    pub data_len: usize,
}

/// `sensor_msgs/CameraInfo` (the parts a checker reports).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CameraInfo {
    /// Header.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// `plumb_bob`, `rational_polynomial`, ….
    pub distortion_model: String,
    /// Distortion coefficients.
    pub d: Vec<f64>,
    /// Intrinsic matrix, row-major.
    pub k: Vec<f64>,
}

/// `sensor_msgs/Imu`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Imu {
    /// Header.
    pub header: Header,
    /// Quaternion x, y, z, w.
    pub orientation: [f64; 4],
    /// rad/s.
    pub angular_velocity: [f64; 3],
    /// m/s².
    pub linear_acceleration: [f64; 3],
}

/// `geometry_msgs/PoseStamped` (and `PoseWithCovarianceStamped`, `Pose`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PoseStamped {
    /// Header (default when the message has none).
    pub header: Header,
    /// Metres.
    pub position: [f64; 3],
    /// Quaternion x, y, z, w.
    pub orientation: [f64; 4],
}

/// `geometry_msgs/TwistStamped` (and bare `Twist`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TwistStamped {
    /// Header (default when the message has none).
    pub header: Header,
    /// m/s.
    pub linear: [f64; 3],
    /// rad/s.
    pub angular: [f64; 3],
}

/// `geometry_msgs/WrenchStamped` (and bare `Wrench`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WrenchStamped {
    /// Header (default when the message has none).
    pub header: Header,
    /// N.
    pub force: [f64; 3],
    /// N·m.
    pub torque: [f64; 3],
}

/// `nav_msgs/Odometry`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Odometry {
    /// Header.
    pub header: Header,
    /// Frame of the twist.
    pub child_frame_id: String,
    /// Pose in `header.frame_id`.
    pub pose: PoseStamped,
    /// Twist in `child_frame_id`.
    pub twist: TwistStamped,
}

/// One `geometry_msgs/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Transform {
    /// Header (parent frame in `frame_id`).
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// Metres.
    pub translation: [f64; 3],
    /// Quaternion x, y, z, w.
    pub rotation: [f64; 4],
}

/// `tf2_msgs/TFMessage` (ROS 1 `tf/tfMessage`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<Transform>,
}

/// One `trajectory_msgs/JointTrajectoryPoint`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrajectoryPoint {
    /// Positions.
    pub positions: Vec<f64>,
    /// Velocities.
    pub velocities: Vec<f64>,
    /// `time_from_start`, ns.
    pub time_from_start_nanos: i64,
}

/// `trajectory_msgs/JointTrajectory`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointTrajectory {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// Points.
    pub points: Vec<TrajectoryPoint>,
}

/// `control_msgs/GripperCommand`, alone or inside a `GripperCommandGoal` or (ROS 1)
/// `GripperCommandActionGoal`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GripperCommand {
    /// Header (the action goal's; empty for a bare command).
    pub header: Header,
    /// `position`: the commanded opening.
    pub position: f64,
    /// `max_effort`.
    pub max_effort: f64,
}

/// `control_msgs/JointJog`: joint displacements or velocities a servo node is told to make.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointJog {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// `displacements` (often empty).
    pub displacements: Vec<f64>,
    /// `velocities` (often empty).
    pub velocities: Vec<f64>,
}

/// `std_msgs/*MultiArray`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MultiArray {
    /// `layout.dim[*].label`.
    pub labels: Vec<String>,
    /// `data`, as `f64`.
    pub data: Vec<f64>,
}

/// A message of a type this crate knows.
#[derive(Debug, Clone, PartialEq)]
pub enum Typed {
    /// `sensor_msgs/JointState`.
    JointState(JointState),
    /// `sensor_msgs/Image`.
    Image(Image),
    /// `sensor_msgs/CompressedImage`.
    CompressedImage(CompressedImage),
    /// `sensor_msgs/CameraInfo`.
    CameraInfo(CameraInfo),
    /// `sensor_msgs/Imu`.
    Imu(Imu),
    /// `geometry_msgs/PoseStamped`, `PoseWithCovarianceStamped`, `Pose`.
    Pose(PoseStamped),
    /// `geometry_msgs/TwistStamped`, `Twist`.
    Twist(TwistStamped),
    /// `geometry_msgs/WrenchStamped`, `Wrench`.
    Wrench(WrenchStamped),
    /// `nav_msgs/Odometry`.
    Odometry(Odometry),
    /// `tf2_msgs/TFMessage`, `tf/tfMessage`.
    Tf(TfMessage),
    /// `trajectory_msgs/JointTrajectory`, also the trajectory of a `control_msgs`
    /// `FollowJointTrajectoryGoal` / (ROS 1) `FollowJointTrajectoryActionGoal`.
    JointTrajectory(JointTrajectory),
    /// `control_msgs/GripperCommand` and its goals.
    GripperCommand(GripperCommand),
    /// `control_msgs/JointJog`.
    JointJog(JointJog),
    /// `std_msgs/{Float64,Float32,Int*,UInt*,Bool}MultiArray`.
    MultiArray(MultiArray),
    /// `std_msgs/{Float64,Float32,Int*,UInt*,Bool}`: one number.
    Scalar(f64),
    /// `std_msgs/String` (e.g. a URDF on `/robot_description`).
    Text(String),
}

/// Which typed view, if any, a normalised type name (`pkg/Type`) has.
pub fn is_known(type_name: &str) -> bool {
    kind_of(type_name).is_some()
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    JointState,
    Image,
    CompressedImage,
    CameraInfo,
    Imu,
    Pose,
    Twist,
    Wrench,
    Odometry,
    Tf,
    JointTrajectory,
    GripperCommand,
    JointJog,
    MultiArray,
    Scalar,
    Text,
}

fn kind_of(type_name: &str) -> Option<Kind> {
    Some(match type_name {
        "sensor_msgs/JointState" => Kind::JointState,
        "sensor_msgs/Image" => Kind::Image,
        "sensor_msgs/CompressedImage" => Kind::CompressedImage,
        "sensor_msgs/CameraInfo" => Kind::CameraInfo,
        "sensor_msgs/Imu" => Kind::Imu,
        "geometry_msgs/PoseStamped"
        | "geometry_msgs/PoseWithCovarianceStamped"
        | "geometry_msgs/Pose" => Kind::Pose,
        "geometry_msgs/TwistStamped" | "geometry_msgs/Twist" => Kind::Twist,
        "geometry_msgs/WrenchStamped" | "geometry_msgs/Wrench" => Kind::Wrench,
        "nav_msgs/Odometry" => Kind::Odometry,
        "tf2_msgs/TFMessage" | "tf/tfMessage" => Kind::Tf,
        "trajectory_msgs/JointTrajectory"
        | "control_msgs/FollowJointTrajectoryGoal"
        | "control_msgs/FollowJointTrajectoryActionGoal" => Kind::JointTrajectory,
        "control_msgs/GripperCommand"
        | "control_msgs/GripperCommandGoal"
        | "control_msgs/GripperCommandActionGoal" => Kind::GripperCommand,
        "control_msgs/JointJog" => Kind::JointJog,
        name if name.starts_with("std_msgs/") && name.ends_with("MultiArray") => Kind::MultiArray,
        "std_msgs/Float64" | "std_msgs/Float32" | "std_msgs/Int8" | "std_msgs/Int16"
        | "std_msgs/Int32" | "std_msgs/Int64" | "std_msgs/UInt8" | "std_msgs/UInt16"
        | "std_msgs/UInt32" | "std_msgs/UInt64" | "std_msgs/Bool" => Kind::Scalar,
        "std_msgs/String" => Kind::Text,
        _ => return None,
    })
}

#[expect(
    clippy::too_many_lines,
    reason = "a dispatch table, one short arm per message type"
)]
/// Reads the typed view of `message`, a decoded `type_name`. `None` for other types or when a
/// field the view needs is missing (a definition that differs from the standard one).
pub fn view(type_name: &str, message: &Struct<'_>) -> Option<Typed> {
    Some(match kind_of(type_name)? {
        Kind::Text => Typed::Text(message.get("data")?.as_str()?.to_owned()),
        Kind::JointState => Typed::JointState(JointState {
            header: Header::of(message).unwrap_or_default(),
            name: message.get("name")?.strings(),
            position: message.get("position")?.floats(),
            velocity: message
                .get("velocity")
                .map(Value::floats)
                .unwrap_or_default(),
            effort: message.get("effort").map(Value::floats).unwrap_or_default(),
        }),
        Kind::Image => Typed::Image(Image {
            header: Header::of(message).unwrap_or_default(),
            height: u32_of(message, "height")?,
            width: u32_of(message, "width")?,
            encoding: message.get("encoding")?.as_str()?.to_owned(),
            step: u32_of(message, "step").unwrap_or(0),
            data_len: message.get("data")?.as_bytes().map_or(0, <[u8]>::len),
        }),
        Kind::CompressedImage => {
            let data = message.get("data")?.as_bytes()?;
            Typed::CompressedImage(CompressedImage {
                header: Header::of(message).unwrap_or_default(),
                format: message.get("format")?.as_str()?.to_owned(),
                size: image_size(data),
                data_len: data.len(),
            })
        }
        Kind::CameraInfo => Typed::CameraInfo(CameraInfo {
            header: Header::of(message).unwrap_or_default(),
            height: u32_of(message, "height")?,
            width: u32_of(message, "width")?,
            distortion_model: message
                .get("distortion_model")
                .and_then(Value::as_str)
                .unwrap_or_default()
                .to_owned(),
            d: message
                .get("d")
                .or_else(|| message.get("D"))
                .map(Value::floats)
                .unwrap_or_default(),
            k: message
                .get("k")
                .or_else(|| message.get("K"))
                .map(Value::floats)
                .unwrap_or_default(),
        }),
        Kind::Imu => Typed::Imu(Imu {
            header: Header::of(message).unwrap_or_default(),
            orientation: quaternion(message.child("orientation")?)?,
            angular_velocity: vector(message.child("angular_velocity")?)?,
            linear_acceleration: vector(message.child("linear_acceleration")?)?,
        }),
        Kind::Pose => Typed::Pose(pose_of(message)?),
        Kind::Twist => Typed::Twist(twist_of(message)?),
        Kind::Wrench => {
            let wrench = message.child("wrench").unwrap_or(message);
            Typed::Wrench(WrenchStamped {
                header: Header::of(message).unwrap_or_default(),
                force: vector(wrench.child("force")?)?,
                torque: vector(wrench.child("torque")?)?,
            })
        }
        Kind::Odometry => Typed::Odometry(Odometry {
            header: Header::of(message).unwrap_or_default(),
            child_frame_id: message
                .get("child_frame_id")
                .and_then(Value::as_str)
                .unwrap_or_default()
                .to_owned(),
            pose: pose_of(message)?,
            twist: twist_of(message)?,
        }),
        Kind::Tf => Typed::Tf(TfMessage {
            transforms: message
                .get("transforms")?
                .items()
                .iter()
                .filter_map(Value::as_struct)
                .filter_map(|stamped| {
                    let transform = stamped.child("transform")?;
                    Some(Transform {
                        header: Header::of(stamped).unwrap_or_default(),
                        child_frame_id: stamped.get("child_frame_id")?.as_str()?.to_owned(),
                        translation: vector(transform.child("translation")?)?,
                        rotation: quaternion(transform.child("rotation")?)?,
                    })
                })
                .collect(),
        }),
        Kind::JointTrajectory => {
            // A goal's trajectory is at `goal.trajectory` (ROS 1 action goal) or `trajectory`;
            // its own stamp is often zero ("start now"), so the goal's header comes first.
            let goal = message.child("goal").unwrap_or(message);
            let trajectory = goal.child("trajectory").unwrap_or(goal);
            let header = Header::of(message)
                .filter(|header| header.stamp_nanos.is_some_and(|stamp| stamp != 0))
                .or_else(|| Header::of(trajectory))
                .unwrap_or_default();
            Typed::JointTrajectory(JointTrajectory {
                header,
                joint_names: trajectory.get("joint_names")?.strings(),
                points: trajectory
                    .get("points")?
                    .items()
                    .iter()
                    .filter_map(Value::as_struct)
                    .map(|point| TrajectoryPoint {
                        positions: point
                            .get("positions")
                            .map(Value::floats)
                            .unwrap_or_default(),
                        velocities: point
                            .get("velocities")
                            .map(Value::floats)
                            .unwrap_or_default(),
                        time_from_start_nanos: point
                            .get("time_from_start")
                            .and_then(Value::stamp_nanos)
                            .unwrap_or(0),
                    })
                    .collect(),
            })
        }
        Kind::GripperCommand => {
            let goal = message.child("goal").unwrap_or(message);
            let command = goal.child("command").unwrap_or(goal);
            Typed::GripperCommand(GripperCommand {
                header: Header::of(message).unwrap_or_default(),
                position: command.f64("position")?,
                max_effort: command.f64("max_effort").unwrap_or(f64::NAN),
            })
        }
        Kind::JointJog => Typed::JointJog(JointJog {
            header: Header::of(message).unwrap_or_default(),
            joint_names: message.get("joint_names")?.strings(),
            displacements: message
                .get("displacements")
                .map(Value::floats)
                .unwrap_or_default(),
            velocities: message
                .get("velocities")
                .map(Value::floats)
                .unwrap_or_default(),
        }),
        Kind::MultiArray => Typed::MultiArray(MultiArray {
            labels: message
                .child("layout")
                .and_then(|layout| layout.get("dim"))
                .map(|dims| {
                    dims.items()
                        .iter()
                        .filter_map(Value::as_struct)
                        .map(|dim| {
                            dim.get("label")
                                .and_then(Value::as_str)
                                .unwrap_or_default()
                                .to_owned()
                        })
                        .collect()
                })
                .unwrap_or_default(),
            data: message.get("data")?.floats(),
        }),
        Kind::Scalar => Typed::Scalar(message.f64("data")?),
    })
}

fn u32_of(message: &Struct<'_>, name: &str) -> Option<u32> {
    message.f64(name).map(|value| value as u32)
}

fn vector(message: &Struct<'_>) -> Option<[f64; 3]> {
    Some([message.f64("x")?, message.f64("y")?, message.f64("z")?])
}

fn quaternion(message: &Struct<'_>) -> Option<[f64; 4]> {
    Some([
        message.f64("x")?,
        message.f64("y")?,
        message.f64("z")?,
        message.f64("w")?,
    ])
}

/// `PoseStamped.pose`, `PoseWithCovarianceStamped.pose.pose`, `Odometry.pose.pose`, `Pose`.
fn pose_of(message: &Struct<'_>) -> Option<PoseStamped> {
    let mut pose = message;
    while let Some(inner) = pose.child("pose") {
        pose = inner;
    }
    Some(PoseStamped {
        header: Header::of(message).unwrap_or_default(),
        position: vector(pose.child("position")?)?,
        orientation: quaternion(pose.child("orientation")?)?,
    })
}

/// `TwistStamped.twist`, `Odometry.twist.twist`, `Twist`.
fn twist_of(message: &Struct<'_>) -> Option<TwistStamped> {
    let mut twist = message;
    while let Some(inner) = twist.child("twist") {
        twist = inner;
    }
    Some(TwistStamped {
        header: Header::of(message).unwrap_or_default(),
        linear: vector(twist.child("linear")?)?,
        angular: vector(twist.child("angular")?)?,
    })
}

/// Width and height from a PNG `IHDR` or a JPEG start-of-frame marker.
pub fn image_size(data: &[u8]) -> Option<(u32, u32)> {
    let be32 = |at: usize| {
        data.get(at..at + 4)
            .and_then(|bytes| bytes.try_into().ok())
            .map(u32::from_be_bytes)
    };
    let be16 = |at: usize| {
        data.get(at..at + 2)
            .and_then(|bytes| bytes.try_into().ok())
            .map(|bytes| u32::from(u16::from_be_bytes(bytes)))
    };
    if data.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Some((be32(16)?, be32(20)?));
    }
    if !data.starts_with(&[0xFF, 0xD8]) {
        return None;
    }
    let mut at = 2;
    // Walk the marker segments up to the first SOFn (C0–CF except C4, C8, CC).
    for _ in 0..512 {
        if data.get(at) != Some(&0xFF) {
            return None;
        }
        let marker = *data.get(at + 1)?;
        if (0xC0..=0xCF).contains(&marker) && !matches!(marker, 0xC4 | 0xC8 | 0xCC) {
            return Some((be16(at + 7)?, be16(at + 5)?));
        }
        let length = be16(at + 2)? as usize;
        at = at.checked_add(2 + length)?;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn image_size_from_headers() {
        let mut png = b"\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR".to_vec();
        png.extend(640_u32.to_be_bytes());
        png.extend(480_u32.to_be_bytes());
        assert_eq!(image_size(&png), Some((640, 480)));
        // SOI, APP0 (length 4), SOF0 with height 2 width 3.
        let jpeg = [
            0xFF, 0xD8, 0xFF, 0xE0, 0, 4, 0, 0, 0xFF, 0xC0, 0, 11, 8, 0, 2, 0, 3, 1,
        ];
        assert_eq!(image_size(&jpeg), Some((3, 2)));
        assert_eq!(image_size(&jpeg[..12]), None);
        assert_eq!(image_size(b"nope"), None);
    }

    #[test]
    fn known_types() {
        assert!(is_known("sensor_msgs/JointState"));
        assert!(is_known("std_msgs/Float64MultiArray"));
        assert!(is_known("tf/tfMessage"));
        assert!(is_known("control_msgs/FollowJointTrajectoryActionGoal"));
        assert!(is_known("control_msgs/JointJog"));
        assert!(!is_known("sensor_msgs/LaserScan"));
    }
}
