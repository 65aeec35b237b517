//! What each numeric column of a LeRobot feature measures ([`ColumnKind`]), from LeRobot's
//! naming conventions: the feature key, then each column's entry in the feature's `names`.
//!
//! Why here: checks judge a column by its kind (a joint velocity against the URDF's velocity
//! limit, a gripper resting at its open end as a gripper, not a stuck sensor), and only the
//! reader knows the format's words. LeRobot's own robots write `observation.state` as measured
//! joint positions (`shoulder_pan.pos`) and `action` as the leader arm's joint positions, that
//! is absolute targets (SO-100/101, Koch, ALOHA); `LeKiwi` adds base velocities (`x.vel`) to both;
//! humanoids with dexterous hands (Unitree G1 with Inspire hands) list the hand joints among the
//! arm joints (`kLeftHandThumbBend`), and those hands are the robot's grippers.
//!
//! The rules, in the order they are tried:
//! - the feature: `action`/`actions` (and `action.*`) are actions, `observation.state`/`state`
//!   (and `observation.state.*`, unless an end-effector part such as DROID's
//!   `observation.state.cartesian_position`) states, `observation.velocity` joint velocities,
//!   `observation.effort` joint efforts, `observation.eef*`/`observation.ee_pos*` end-effector
//!   positions (orientations where named: `observation.eef_quat`); any other `observation.*` feature is judged by its name as a column would be
//!   (`observation.joint_vel` holds velocities, `observation.wrench` force/torque); anything
//!   else (`next.reward`, `complementary_info.*`) is [`ColumnKind::Other`];
//! - a state column: a velocity name (`*.vel`, `*_vel`, `velocity`) is a joint velocity, an
//!   effort name (`*.effort`, `*.torque`, `*_current`) a joint effort, an end-effector name
//!   (`eef`, `ee_pos`, `tcp`, …) a position, or an orientation when it also names a quaternion
//!   or angles (`eef_qw`, `tcp_roll`; a bare `quat`/`rpy`/`qx` is one too), a
//!   `gripper`/`finger`/`hand` name a gripper position; everything else (`*.pos`, unnamed) is a
//!   joint position;
//! - an action column: a `delta` or velocity name is a delta action, a `gripper`/`finger`/`hand`
//!   name a gripper command, everything else an absolute action.
//!
//! Joint names such as `wrist_roll` or `kLeftShoulderPitch` name joints, not orientations:
//! angles count as an orientation only beside an end-effector word. Names are compared in ASCII
//! lower case, split into words at anything that is not a letter or a digit.
//!
//! What it does not do: look at the values (a 19-D Reachy 2 state without `names` stays joint
//! positions throughout), or say which stream plays which role (`episode::roles`).

use roboqc_model::ColumnKind;

/// What a whole feature is, from its key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FeatureRole {
    /// Measured robot state: joint positions unless a column's name says otherwise.
    State,
    /// The commanded action: absolute targets unless a column's name says otherwise.
    Action,
    /// Every column is of this kind, whatever its name (`observation.velocity`).
    Fixed(ColumnKind),
    /// End-effector features: `default` unless a column names an orientation.
    EndEffector { default: ColumnKind },
}

/// One kind per column of feature `feature`, `dims` columns whose names are `names` (ignored
/// unless there is one per column).
pub(crate) fn column_kinds(feature: &str, names: &[String], dims: usize) -> Vec<ColumnKind> {
    let role = feature_role(feature);
    let named = names.len() == dims;
    (0..dims)
        .map(|dim| {
            let name = names.get(dim).filter(|_| named).map(|name| Name::new(name));
            match (role, name) {
                (FeatureRole::Fixed(kind), _) => kind,
                (FeatureRole::State, name) => name
                    .and_then(|name| name.state_kind())
                    .unwrap_or(ColumnKind::JointPosition),
                (FeatureRole::Action, name) => {
                    name.map_or(ColumnKind::AbsoluteAction, |name| name.action_kind())
                }
                (FeatureRole::EndEffector { default }, name) => {
                    if name.is_some_and(|name| name.is_orientation(true)) {
                        ColumnKind::EeOrientation
                    } else {
                        default
                    }
                }
            }
        })
        .collect()
}

fn feature_role(feature: &str) -> FeatureRole {
    let lower = feature.to_ascii_lowercase();
    let under = |prefix: &str| {
        lower == prefix
            || lower
                .strip_prefix(prefix)
                .is_some_and(|rest| rest.starts_with('.'))
    };
    if under("action") || under("actions") {
        if lower.contains("delta") {
            return FeatureRole::Fixed(ColumnKind::DeltaAction);
        }
        return FeatureRole::Action;
    }
    if under("observation.state") || lower == "state" {
        // DROID-style parts of the state: `observation.state.cartesian_position`.
        let part = lower.strip_prefix("observation.state.").map(Name::new);
        return match part {
            Some(part) if part.is_end_effector() => end_effector_role(&part),
            _ => FeatureRole::State,
        };
    }
    if lower == "observation.velocity" {
        return FeatureRole::Fixed(ColumnKind::JointVelocity);
    }
    if lower == "observation.effort" {
        return FeatureRole::Fixed(ColumnKind::JointEffort);
    }
    let Some(tail) = lower.strip_prefix("observation.") else {
        return FeatureRole::Fixed(ColumnKind::Other);
    };
    let name = Name::new(tail);
    if name.is_end_effector() {
        return end_effector_role(&name);
    }
    if name.is_force_torque() {
        return FeatureRole::Fixed(ColumnKind::ForceTorque);
    }
    FeatureRole::Fixed(name.state_kind().unwrap_or(ColumnKind::Other))
}

/// An end-effector feature: positions, or orientations when its name says so
/// (`observation.eef_quat`).
fn end_effector_role(name: &Name) -> FeatureRole {
    let default = if name.is_orientation(true) {
        ColumnKind::EeOrientation
    } else {
        ColumnKind::EePosition
    };
    FeatureRole::EndEffector { default }
}

/// A column or feature name, lower-cased and split into words.
struct Name {
    lower: String,
}

impl Name {
    fn new(name: &str) -> Self {
        Self {
            lower: name.to_ascii_lowercase(),
        }
    }

    fn words(&self) -> impl Iterator<Item = &str> {
        self.lower
            .split(|c: char| !c.is_ascii_alphanumeric())
            .filter(|word| !word.is_empty())
    }

    fn has_word(&self, wanted: &[&str]) -> bool {
        self.words().any(|word| wanted.contains(&word))
    }

    fn last_word(&self) -> Option<&str> {
        self.words().last()
    }

    /// `*.vel`, `*_vel`, `qvel`, anything with `velocity` (`vel` only as a whole word, so that
    /// `level` or `travel` are no velocities).
    fn is_velocity(&self) -> bool {
        self.lower.contains("velocity") || self.has_word(&["vel", "qvel"])
    }

    /// `*.effort`, `*.torque`, `*_current` (a motor current stands for its torque).
    fn is_effort(&self) -> bool {
        self.has_word(&["effort", "torque", "tau"]) || self.last_word() == Some("current")
    }

    fn is_force_torque(&self) -> bool {
        self.has_word(&["wrench", "force", "ft"])
    }

    fn is_gripper(&self) -> bool {
        ["gripper", "finger", "hand"]
            .iter()
            .any(|part| self.lower.contains(part))
    }

    /// `eef`, `ee_pos`, `ee`, `tcp`, `end_effector`, `cartesian` (`eef` also inside a word:
    /// `eef0`).
    fn is_end_effector(&self) -> bool {
        self.lower.contains("eef")
            || self.lower.contains("cartesian")
            || self.lower.contains("end_effector")
            || self.lower.contains("endeffector")
            || self.has_word(&["ee", "tcp"])
    }

    /// A quaternion or a set of angles. A bare angle (`roll`, `wrist_pitch`) counts only with
    /// `end_effector` (joints are named after the angle they turn); `quat`, `rpy`, `qx`…`qw`
    /// and `orientation` count anywhere.
    fn is_orientation(&self, end_effector: bool) -> bool {
        let unambiguous = ["quat", "rpy", "orientation"]
            .iter()
            .any(|part| self.lower.contains(part))
            || self.has_word(&["qx", "qy", "qz", "qw"]);
        unambiguous
            || ((end_effector || self.is_end_effector())
                && (self.has_word(&[
                    "roll", "pitch", "yaw", "rx", "ry", "rz", "rot", "rotation", "euler", "axis",
                    "angle",
                ]) || self.words().any(|word| word.starts_with("rot"))))
    }

    /// The kind a state column's name asks for, `None` for a name that says nothing.
    fn state_kind(&self) -> Option<ColumnKind> {
        if self.is_velocity() {
            Some(ColumnKind::JointVelocity)
        } else if self.is_effort() {
            Some(ColumnKind::JointEffort)
        } else if self.is_orientation(false) {
            Some(ColumnKind::EeOrientation)
        } else if self.is_end_effector() {
            Some(ColumnKind::EePosition)
        } else if self.is_gripper() {
            Some(ColumnKind::GripperPosition)
        } else if self.has_word(&["pos", "position", "qpos", "joint", "joints"]) {
            Some(ColumnKind::JointPosition)
        } else {
            None
        }
    }

    /// The kind of an action column with this name.
    fn action_kind(&self) -> ColumnKind {
        if self.lower.contains("delta") || self.is_velocity() {
            ColumnKind::DeltaAction
        } else if self.is_gripper() {
            ColumnKind::GripperCommand
        } else {
            ColumnKind::AbsoluteAction
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ColumnKind::{
        AbsoluteAction, DeltaAction, EeOrientation, EePosition, ForceTorque, GripperCommand,
        GripperPosition, JointEffort, JointPosition, JointVelocity, Other,
    };

    fn kinds(feature: &str, names: &[&str]) -> Vec<ColumnKind> {
        let names: Vec<String> = names.iter().map(|&name| name.to_owned()).collect();
        column_kinds(feature, &names, names.len())
    }

    fn kind(feature: &str, name: &str) -> ColumnKind {
        kinds(feature, &[name])[0]
    }

    #[test]
    fn state_columns_are_joint_positions_by_default() {
        assert_eq!(
            column_kinds("observation.state", &[], 3),
            [JointPosition; 3]
        );
        assert_eq!(column_kinds("state", &[], 2), [JointPosition; 2]);
        assert_eq!(kind("observation.state", "j0"), JointPosition);
        assert_eq!(
            kind("observation.state", "kLeftShoulderPitch"),
            JointPosition
        );
        // Names that do not fit the dimensions are not used.
        let names = ["gripper".to_owned()];
        assert_eq!(
            column_kinds("observation.state", &names, 2),
            [JointPosition; 2]
        );
    }

    #[test]
    fn state_pos_names_are_joint_positions() {
        assert_eq!(kind("observation.state", "shoulder_pan.pos"), JointPosition);
        assert_eq!(kind("observation.state", "elbow_pos"), JointPosition);
        assert_eq!(kind("observation.state", "wrist_roll.pos"), JointPosition);
        assert_eq!(kind("observation.state", "left.joint_3.pos"), JointPosition);
    }

    #[test]
    fn state_velocity_names_are_joint_velocities() {
        assert_eq!(kind("observation.state", "shoulder_pan.vel"), JointVelocity);
        assert_eq!(kind("observation.state", "elbow_vel"), JointVelocity);
        assert_eq!(kind("observation.state", "joint_velocity_2"), JointVelocity);
        assert_eq!(kind("observation.state", "x.vel"), JointVelocity);
        assert_eq!(kind("observation.state", "battery_level"), JointPosition);
    }

    #[test]
    fn state_effort_names_are_joint_efforts() {
        assert_eq!(kind("observation.state", "elbow.effort"), JointEffort);
        assert_eq!(kind("observation.state", "elbow.torque"), JointEffort);
        assert_eq!(kind("observation.state", "elbow_current"), JointEffort);
        assert_eq!(kind("observation.state", "current_elbow"), JointPosition);
    }

    #[test]
    fn state_gripper_finger_and_hand_names_are_grippers() {
        assert_eq!(kind("observation.state", "gripper.pos"), GripperPosition);
        assert_eq!(kind("observation.state", "gripper_joint"), GripperPosition);
        assert_eq!(kind("observation.state", "finger_joint1"), GripperPosition);
        assert_eq!(
            kind("observation.state", "kLeftHandThumbBend"),
            GripperPosition
        );
        assert_eq!(
            kind("observation.state", "right_hand.joint_4.pos"),
            GripperPosition
        );
        // A gripper's velocity is a velocity.
        assert_eq!(kind("observation.state", "gripper.vel"), JointVelocity);
    }

    #[test]
    fn state_end_effector_names_are_positions_and_orientations() {
        for name in ["eef_pos_x", "ee_pos.y", "tcp_z", "end_effector_x"] {
            assert_eq!(kind("observation.state", name), EePosition, "{name}");
        }
        for name in [
            "eef_quat_w",
            "tcp_roll",
            "ee_rot_x",
            "quat_x",
            "qw",
            "eef_rpy_0",
        ] {
            assert_eq!(kind("observation.state", name), EeOrientation, "{name}");
        }
        // Joints named after the angle they turn stay joints.
        assert_eq!(kind("observation.state", "wrist_roll"), JointPosition);
        assert_eq!(kind("observation.state", "kRightWristYaw"), JointPosition);
    }

    #[test]
    fn velocity_and_effort_features_are_whole() {
        assert_eq!(
            kinds("observation.velocity", &["v0", "gripper"]),
            [JointVelocity; 2]
        );
        assert_eq!(column_kinds("observation.effort", &[], 2), [JointEffort; 2]);
        assert_eq!(
            column_kinds("observation.joint_vel", &[], 1),
            [JointVelocity]
        );
    }

    #[test]
    fn end_effector_features_are_positions_unless_named_orientation() {
        assert_eq!(column_kinds("observation.eef_pos", &[], 3), [EePosition; 3]);
        assert_eq!(column_kinds("observation.ee_pos", &[], 3), [EePosition; 3]);
        assert_eq!(
            kinds(
                "observation.eef_pose",
                &["x", "y", "z", "qx", "qy", "qz", "qw"]
            ),
            [
                EePosition,
                EePosition,
                EePosition,
                EeOrientation,
                EeOrientation,
                EeOrientation,
                EeOrientation
            ]
        );
        assert_eq!(kinds("observation.eef_pose", &["roll"]), [EeOrientation]);
        assert_eq!(
            column_kinds("observation.eef_quat", &[], 4),
            [EeOrientation; 4]
        );
    }

    #[test]
    fn actions_are_absolute_unless_named_gripper_or_delta() {
        assert_eq!(column_kinds("action", &[], 2), [AbsoluteAction; 2]);
        assert_eq!(column_kinds("actions", &[], 1), [AbsoluteAction]);
        assert_eq!(
            kinds(
                "action",
                &["shoulder_pan.pos", "gripper.pos", "x.vel", "delta_x"]
            ),
            [AbsoluteAction, GripperCommand, DeltaAction, DeltaAction]
        );
        assert_eq!(kind("action", "kLeftHandPinky"), GripperCommand);
        assert_eq!(column_kinds("action.delta_eef", &[], 2), [DeltaAction; 2]);
    }

    #[test]
    fn everything_else_is_other() {
        assert_eq!(column_kinds("next.reward", &[], 1), [Other]);
        assert_eq!(column_kinds("next.done", &[], 1), [Other]);
        assert_eq!(column_kinds("observation.battery_level", &[], 1), [Other]);
        assert_eq!(
            column_kinds("observation.environment_state", &[], 2),
            [Other; 2]
        );
        assert_eq!(column_kinds("observation.wrench", &[], 6), [ForceTorque; 6]);
        assert_eq!(column_kinds("actionable", &[], 1), [Other]);
    }
}
