//! What each column of a ROS stream measures ([`ColumnKind`]), and the stream roles that follow.
//!
//! ROS says what a number is through the message field it sits in, not through the topic: a
//! `sensor_msgs/JointState`'s `position`, `velocity` and `effort` arrays become three streams
//! whose columns are joint positions, velocities and efforts, so a velocity is never judged
//! against a position limit. The topic and the names add the rest, by ROS convention:
//!
//! - a joint named for a gripper or finger (`gripper_joint`, `panda_finger_joint1`,
//!   `left_finger`), or any joint on a gripper topic, is a gripper column;
//! - a topic named `cmd`, `command` or `action` holds commands: joint positions, trajectory
//!   points and numbers sent to a controller (`/forward_position_controller/commands`) are
//!   absolute actions (a gripper's are gripper commands), velocities (`cmd_vel`) delta actions;
//!   `control_msgs` say so by their type, whatever the topic: a `FollowJointTrajectory` goal's
//!   points are absolute actions, a `GripperCommand`'s `position` a gripper command, a
//!   `JointJog` delta actions;
//! - a pose, odometry or transform is an end effector's only when its topic or child frame says
//!   so (`ee`, `eef`, `end_effector`, `tool`, `tcp`, `gripper`, `hand` as a word of the name);
//!   a robot base's odometry, a SLAM pose or an IMU is [`ColumnKind::Other`].
//!
//! What it does not do: look inside the values (a reader does not guess units or ranges), or
//! override what `roboqc.toml` says per column (the checks' settings apply that later).

use roboqc_model::{ChannelRef, ColumnKind, Stream, StreamData, StreamRoles};

/// Where a series comes from: enough to say what its columns measure.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Origin<'a> {
    /// The topic.
    pub topic: &'a str,
    /// The normalised message type (`sensor_msgs/JointState`).
    pub type_name: &'a str,
    /// Which part of the message (`position`, `velocity`, `base_link->tool0/orientation`, or
    /// empty for a message that is one series).
    pub suffix: &'a str,
    /// The frame the series describes, when the message names one (odometry's
    /// `child_frame_id`).
    pub child_frame: Option<&'a str>,
}

/// One kind per column of the series from `origin` with columns `names`.
pub(crate) fn column_kinds(origin: &Origin<'_>, names: &[String]) -> Vec<ColumnKind> {
    use ColumnKind::{
        AbsoluteAction, DeltaAction, EeOrientation, EePosition, ForceTorque, GripperCommand,
        GripperPosition, JointEffort, JointPosition, JointVelocity, Other,
    };
    let topic = origin.topic;
    let command = is_command(topic);
    let gripper_topic = is_gripper(topic);
    let by_joint = |joint: ColumnKind, gripper: ColumnKind| -> Vec<ColumnKind> {
        names
            .iter()
            .map(|name| {
                if gripper_topic || is_gripper(name) {
                    gripper
                } else {
                    joint
                }
            })
            .collect()
    };
    let all = |kind: ColumnKind| vec![kind; names.len()];
    // The last part of the suffix says position or orientation (`a->b/position`).
    let part = origin.suffix.rsplit('/').next().unwrap_or_default();
    let pose = |end_effector: bool| match (part, end_effector) {
        ("position", true) => all(EePosition),
        ("orientation", true) => all(EeOrientation),
        _ => all(Other),
    };
    match origin.type_name {
        "sensor_msgs/JointState" => match (origin.suffix, command) {
            ("position", false) => by_joint(JointPosition, GripperPosition),
            ("position", true) => by_joint(AbsoluteAction, GripperCommand),
            ("velocity", false) => all(JointVelocity),
            ("velocity", true) => all(DeltaAction),
            ("effort", false) => all(JointEffort),
            // An effort command has no kind of its own: calling it an absolute action would
            // judge it against position limits.
            _ => all(Other),
        },
        "trajectory_msgs/JointTrajectory"
        | "control_msgs/FollowJointTrajectoryGoal"
        | "control_msgs/FollowJointTrajectoryActionGoal" => {
            by_joint(AbsoluteAction, GripperCommand)
        }
        "control_msgs/GripperCommand"
        | "control_msgs/GripperCommandGoal"
        | "control_msgs/GripperCommandActionGoal" => names
            .iter()
            .map(|name| {
                if name == "position" {
                    GripperCommand
                } else {
                    Other
                }
            })
            .collect(),
        "control_msgs/JointJog" => all(DeltaAction),
        "geometry_msgs/PoseStamped"
        | "geometry_msgs/Pose"
        | "geometry_msgs/PoseWithCovarianceStamped" => {
            if command {
                // A target pose sent to a controller is what it tracks.
                all(AbsoluteAction)
            } else {
                pose(is_end_effector(topic))
            }
        }
        "nav_msgs/Odometry" => {
            pose(is_end_effector(topic) || origin.child_frame.is_some_and(is_end_effector))
        }
        "tf2_msgs/TFMessage" | "tf/tfMessage" => {
            let child = origin
                .suffix
                .split('/')
                .next()
                .and_then(|pair| pair.split("->").nth(1));
            pose(child.is_some_and(is_end_effector))
        }
        "geometry_msgs/TwistStamped" | "geometry_msgs/Twist" if command => all(DeltaAction),
        "geometry_msgs/WrenchStamped" | "geometry_msgs/Wrench" => all(ForceTorque),
        name if name.starts_with("std_msgs/") => {
            if command {
                by_joint(AbsoluteAction, GripperCommand)
            } else {
                by_joint(Other, GripperPosition)
            }
        }
        _ => all(Other),
    }
}

/// The kinds of a stream the user renamed in `roboqc.toml` (`action = "/joint_states"`): the new
/// name says what the stream is where the message did not. Renaming to `action`/`cmd`/`command`
/// makes every column an action, to `gripper…` a gripper; `ee…`/`eef`/`end_effector` and
/// `joint…`/`qpos`/`state` name only columns whose kind was unknown, so a velocity renamed
/// `joint_vel` stays a velocity.
pub(crate) fn renamed_kinds(name: &str, names: &[String], kinds: &[ColumnKind]) -> Vec<ColumnKind> {
    use ColumnKind::{
        AbsoluteAction, DeltaAction, EeOrientation, EePosition, GripperCommand, GripperPosition,
        JointPosition, JointVelocity, Other,
    };
    let lower = name.to_ascii_lowercase();
    let column = |dim: usize| names.get(dim).map_or("", String::as_str);
    kinds
        .iter()
        .enumerate()
        .map(|(dim, &kind)| {
            if lower.contains("action") || lower.contains("cmd") || lower.contains("command") {
                match kind {
                    kind if kind.is_action() => kind,
                    GripperPosition => GripperCommand,
                    JointVelocity => DeltaAction,
                    _ if is_gripper(column(dim)) => GripperCommand,
                    _ => AbsoluteAction,
                }
            } else if lower.contains("gripper") {
                if kind.is_action() {
                    GripperCommand
                } else {
                    GripperPosition
                }
            } else if kind != Other {
                kind
            } else if lower.starts_with("ee")
                || lower.contains("eef")
                || lower.contains("end_effector")
            {
                if matches!(column(dim), "qx" | "qy" | "qz" | "qw") {
                    EeOrientation
                } else {
                    EePosition
                }
            } else if lower.contains("joint") || lower.contains("qpos") || lower.contains("state") {
                if is_gripper(column(dim)) {
                    GripperPosition
                } else {
                    JointPosition
                }
            } else {
                kind
            }
        })
        .collect()
}

/// The streams that play each role, from their columns' kinds. Conventional names come first
/// (`action`, `/joint_states…`), then the streams in name order:
/// - the action: the first stream whose columns are all actions, not all a gripper's;
/// - grippers: a stream of gripper columns as a whole, else each gripper column of a mixed
///   stream on its own (a `JointState` with `panda_finger_joint1` beside the arm joints);
/// - the end-effector position: the first stream of three end-effector positions in metres;
/// - joint positions: the first stream of measured joint (and gripper) positions, whole.
pub(crate) fn roles(streams: &[Stream]) -> StreamRoles {
    let mut roles = StreamRoles::default();
    let mut ordered: Vec<&Stream> = streams.iter().collect();
    ordered.sort_by_key(|stream| {
        (
            !(stream.name == "action" || stream.name.starts_with("/joint_states")),
            stream.name.clone(),
        )
    });
    for stream in ordered {
        let StreamData::Numeric(data) = &stream.data else {
            continue;
        };
        let kinds = data.kinds();
        if kinds.is_empty() {
            continue;
        }
        let grippers: Vec<usize> = (0..kinds.len())
            .filter(|&dim| data.kind(dim).is_gripper())
            .collect();
        let all_gripper = grippers.len() == kinds.len();
        if roles.action.is_none() && !all_gripper && kinds.iter().all(|kind| kind.is_action()) {
            roles.action = Some(ChannelRef::whole(&stream.name));
        }
        if all_gripper {
            roles.grippers.push(ChannelRef::whole(&stream.name));
        } else {
            roles.grippers.extend(
                grippers
                    .into_iter()
                    .map(|dim| ChannelRef::columns(&stream.name, vec![dim])),
            );
        }
        if roles.ee_position.is_none()
            && kinds.len() == 3
            && stream.unit.as_deref() == Some("m")
            && kinds.iter().all(|&kind| kind == ColumnKind::EePosition)
        {
            roles.ee_position = Some(ChannelRef::whole(&stream.name));
        }
        if roles.joint_positions.is_none()
            && kinds.contains(&ColumnKind::JointPosition)
            && kinds.iter().all(|&kind| {
                matches!(
                    kind,
                    ColumnKind::JointPosition | ColumnKind::GripperPosition
                )
            })
        {
            roles.joint_positions = Some(ChannelRef::whole(&stream.name));
        }
    }
    roles.grippers.sort();
    roles
}

fn lower_contains(text: &str, words: &[&str]) -> bool {
    let text = text.to_ascii_lowercase();
    words.iter().any(|word| text.contains(word))
}

/// Command topics: `cmd`, `command`, `action` in the name.
fn is_command(topic: &str) -> bool {
    lower_contains(topic, &["cmd", "command", "action"])
}

/// A gripper's topic or joint: `gripper` or `finger` anywhere in the name
/// (`panda_finger_joint1`, `/gripper/command`, `left_finger`).
fn is_gripper(name: &str) -> bool {
    lower_contains(name, &["gripper", "finger"])
}

/// An end effector's topic or frame: one of its words (split at `/`, `_`, `-`, `.`, `>` and
/// with trailing digits dropped, so `tool0` is `tool`) is `ee`, `eef`, `tool`, `tcp`,
/// `gripper` or `hand`, or it says `end_effector`. Words, not substrings: `wheel`, `speed` and
/// `handle` are no end effectors.
fn is_end_effector(name: &str) -> bool {
    let lower = name.to_ascii_lowercase();
    lower.contains("end_effector")
        || lower.contains("endeffector")
        || lower
            .split(|c: char| !c.is_ascii_alphanumeric())
            .map(|word| word.trim_end_matches(|c: char| c.is_ascii_digit()))
            .any(|word| matches!(word, "ee" | "eef" | "tool" | "tcp" | "gripper" | "hand"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ColumnKind::{
        AbsoluteAction, DeltaAction, EeOrientation, EePosition, ForceTorque, GripperCommand,
        GripperPosition, JointEffort, JointPosition, JointVelocity, Other,
    };

    fn kinds(topic: &str, type_name: &str, suffix: &str, names: &[&str]) -> Vec<ColumnKind> {
        let names: Vec<String> = names.iter().map(|name| (*name).to_owned()).collect();
        let origin = Origin {
            topic,
            type_name,
            suffix,
            child_frame: None,
        };
        column_kinds(&origin, &names)
    }

    #[test]
    fn joint_state_fields_and_gripper_joints() {
        let joints = [
            "panda_joint1",
            "panda_finger_joint1",
            "left_finger",
            "gripper_joint",
        ];
        let state = "sensor_msgs/JointState";
        assert_eq!(
            kinds("/joint_states", state, "position", &joints),
            [
                JointPosition,
                GripperPosition,
                GripperPosition,
                GripperPosition
            ]
        );
        assert_eq!(
            kinds("/joint_states", state, "velocity", &joints),
            [JointVelocity; 4]
        );
        assert_eq!(
            kinds("/joint_states", state, "effort", &joints),
            [JointEffort; 4]
        );
        assert_eq!(
            kinds("/gripper/joint_states", state, "position", &["a", "b"]),
            [GripperPosition; 2]
        );
        assert_eq!(
            kinds(
                "/arm/joint_cmd",
                state,
                "position",
                &["shoulder", "gripper_joint"]
            ),
            [AbsoluteAction, GripperCommand]
        );
        assert_eq!(
            kinds("/arm/joint_cmd", state, "velocity", &["shoulder"]),
            [DeltaAction]
        );
        assert_eq!(
            kinds("/arm/joint_cmd", state, "effort", &["shoulder"]),
            [Other]
        );
    }

    #[test]
    fn commands_trajectories_and_sensors() {
        assert_eq!(
            kinds(
                "/arm_controller/joint_trajectory",
                "trajectory_msgs/JointTrajectory",
                "positions",
                &["shoulder", "panda_finger_joint1"]
            ),
            [AbsoluteAction, GripperCommand]
        );
        assert_eq!(
            kinds("/cmd_vel", "geometry_msgs/Twist", "", &["linear.x"]),
            [DeltaAction]
        );
        assert_eq!(
            kinds("/odom_twist", "geometry_msgs/Twist", "", &["linear.x"]),
            [Other]
        );
        assert_eq!(
            kinds("/ft", "geometry_msgs/WrenchStamped", "", &["force.x"]),
            [ForceTorque]
        );
        assert_eq!(
            kinds("/imu", "sensor_msgs/Imu", "orientation", &["qx"]),
            [Other]
        );
        assert_eq!(
            kinds("/gripper_width", "std_msgs/Float64", "", &["0"]),
            [GripperPosition]
        );
        assert_eq!(
            kinds("/gripper/command", "std_msgs/Float64", "", &["0"]),
            [GripperCommand]
        );
        assert_eq!(
            kinds(
                "/forward_position_controller/commands",
                "std_msgs/Float64MultiArray",
                "",
                &["0", "1"]
            ),
            [AbsoluteAction; 2]
        );
        assert_eq!(
            kinds("/motor/temperature_c", "std_msgs/Float64", "", &["0"]),
            [Other]
        );
    }

    #[test]
    fn poses_are_an_end_effector_only_where_the_name_says_so() {
        let pose = "geometry_msgs/PoseStamped";
        assert_eq!(kinds("/ee_pose", pose, "position", &["x"]), [EePosition]);
        assert_eq!(
            kinds("/ee_pose", pose, "orientation", &["qx"]),
            [EeOrientation]
        );
        assert_eq!(kinds("groundtruth", pose, "position", &["x"]), [Other]);
        assert_eq!(kinds("/wheel/pose", pose, "position", &["x"]), [Other]);
        assert_eq!(kinds("/handle/pose", pose, "position", &["x"]), [Other]);
        assert_eq!(
            kinds("/target_pose_cmd", pose, "position", &["x"]),
            [AbsoluteAction]
        );
        let tf = "tf2_msgs/TFMessage";
        assert_eq!(
            kinds("/tf", tf, "base_link->tool0/position", &["x"]),
            [EePosition]
        );
        assert_eq!(
            kinds("/tf", tf, "panda_link0->panda_hand/orientation", &["qx"]),
            [EeOrientation]
        );
        assert_eq!(
            kinds("/tf", tf, "odom->base_footprint/position", &["x"]),
            [Other]
        );
        let names = ["x".to_owned()];
        let odometry = |child| Origin {
            topic: "/odom",
            type_name: "nav_msgs/Odometry",
            suffix: "position",
            child_frame: Some(child),
        };
        assert_eq!(column_kinds(&odometry("base_footprint"), &names), [Other]);
        assert_eq!(column_kinds(&odometry("tcp"), &names), [EePosition]);
    }

    #[test]
    fn renaming_names_only_what_the_message_did_not() {
        let names: Vec<String> = ["shoulder", "gripper_joint"].map(str::to_owned).to_vec();
        let measured = [JointPosition, GripperPosition];
        assert_eq!(
            renamed_kinds("action", &names, &measured),
            [AbsoluteAction, GripperCommand]
        );
        assert_eq!(
            renamed_kinds("joint_vel", &names, &[JointVelocity; 2]),
            [JointVelocity; 2]
        );
        assert_eq!(
            renamed_kinds("observation.state", &names, &[Other; 2]),
            [JointPosition, GripperPosition]
        );
        assert_eq!(
            renamed_kinds("gripper", &names[..1], &[Other]),
            [GripperPosition]
        );
        let quaternion: Vec<String> = ["x", "qw"].map(str::to_owned).to_vec();
        assert_eq!(
            renamed_kinds("ee_pose", &quaternion, &[Other; 2]),
            [EePosition, EeOrientation]
        );
    }
}
