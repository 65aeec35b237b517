//! What each numeric column measures, and the limits that bound each kind of quantity.
//!
//! A column's [`ColumnKind`] is what lets a check judge it by the right rule: a joint velocity
//! is compared with the URDF's `velocity` attribute, never with the joint's position limits,
//! and a gripper resting at its open end is not a saturated sensor. Readers set the kind from
//! each format's conventions (ALOHA's `qvel`, a ROS `JointState`'s `velocity` field, LeRobot's
//! feature names); `roboqc.toml` can override it per column. Checks declare the kinds they judge
//! and the runner hands them only those columns.

use std::collections::BTreeMap;

use serde::Serialize;

/// What one numeric column measures.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, serde::Deserialize, Default,
)]
#[serde(rename_all = "snake_case")]
pub enum ColumnKind {
    /// A measured joint position (rad or m).
    JointPosition,
    /// A measured joint velocity (rad/s or m/s).
    JointVelocity,
    /// A measured joint effort (N·m or N).
    JointEffort,
    /// A measured gripper opening (finger position, normalised width).
    GripperPosition,
    /// A commanded gripper opening or open/close command.
    GripperCommand,
    /// An end-effector position (x, y, z).
    EePosition,
    /// An end-effector orientation (quaternion, axis-angle or Euler angles).
    EeOrientation,
    /// An absolute action: a target position the controller tracks (ALOHA's leader-arm joint
    /// positions, a joint-position controller's command).
    AbsoluteAction,
    /// A delta action: a change or a velocity command (robosuite's OSC deltas, `cmd_vel`).
    DeltaAction,
    /// A force/torque sensor reading.
    ForceTorque,
    /// Anything else: rewards, flags, simulator state, unknown columns.
    #[default]
    Other,
}

impl ColumnKind {
    /// Every kind, in declaration order.
    pub const ALL: [Self; 11] = [
        Self::JointPosition,
        Self::JointVelocity,
        Self::JointEffort,
        Self::GripperPosition,
        Self::GripperCommand,
        Self::EePosition,
        Self::EeOrientation,
        Self::AbsoluteAction,
        Self::DeltaAction,
        Self::ForceTorque,
        Self::Other,
    ];

    /// The snake-case name used in reports and in `roboqc.toml`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::JointPosition => "joint_position",
            Self::JointVelocity => "joint_velocity",
            Self::JointEffort => "joint_effort",
            Self::GripperPosition => "gripper_position",
            Self::GripperCommand => "gripper_command",
            Self::EePosition => "ee_position",
            Self::EeOrientation => "ee_orientation",
            Self::AbsoluteAction => "absolute_action",
            Self::DeltaAction => "delta_action",
            Self::ForceTorque => "force_torque",
            Self::Other => "other",
        }
    }

    /// The kind named `text` (its [`ColumnKind::as_str`] name).
    pub fn parse(text: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|kind| kind.as_str().eq_ignore_ascii_case(text.trim()))
    }

    /// The quantity whose joint limits bound a column of this kind, if any. Positions (and
    /// absolute actions and gripper commands, which are target positions) meet position limits,
    /// velocities velocity limits, efforts effort limits; nothing else meets joint limits.
    pub fn limited_quantity(self) -> Option<Quantity> {
        match self {
            Self::JointPosition
            | Self::GripperPosition
            | Self::GripperCommand
            | Self::AbsoluteAction => Some(Quantity::Position),
            Self::JointVelocity => Some(Quantity::Velocity),
            Self::JointEffort => Some(Quantity::Effort),
            Self::EePosition
            | Self::EeOrientation
            | Self::DeltaAction
            | Self::ForceTorque
            | Self::Other => None,
        }
    }

    /// Whether the column belongs to a gripper.
    pub fn is_gripper(self) -> bool {
        matches!(self, Self::GripperPosition | Self::GripperCommand)
    }

    /// Whether the column is part of an action (what the policy is trained to output).
    pub fn is_action(self) -> bool {
        matches!(
            self,
            Self::AbsoluteAction | Self::DeltaAction | Self::GripperCommand
        )
    }
}

impl std::fmt::Display for ColumnKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A physical quantity that joint limits bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Position (URDF `lower`/`upper`).
    Position,
    /// Velocity (URDF `velocity`, a bound on the magnitude).
    Velocity,
    /// Effort (URDF `effort`, a bound on the magnitude).
    Effort,
}

impl Quantity {
    /// Every quantity.
    pub const ALL: [Self; 3] = [Self::Position, Self::Velocity, Self::Effort];

    /// `position`, `velocity` or `effort`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Position => "position",
            Self::Velocity => "velocity",
            Self::Effort => "effort",
        }
    }
}

/// `[low, high]` bounds per joint name, for each limited quantity.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct JointLimits {
    /// Position limits (`lower`, `upper`).
    pub position: BTreeMap<String, (f64, f64)>,
    /// Velocity limits (`-velocity`, `velocity`).
    pub velocity: BTreeMap<String, (f64, f64)>,
    /// Effort limits (`-effort`, `effort`).
    pub effort: BTreeMap<String, (f64, f64)>,
}

impl JointLimits {
    /// The table for one quantity.
    pub fn of(&self, quantity: Quantity) -> &BTreeMap<String, (f64, f64)> {
        match quantity {
            Quantity::Position => &self.position,
            Quantity::Velocity => &self.velocity,
            Quantity::Effort => &self.effort,
        }
    }

    /// The table for one quantity, to fill.
    pub fn of_mut(&mut self, quantity: Quantity) -> &mut BTreeMap<String, (f64, f64)> {
        match quantity {
            Quantity::Position => &mut self.position,
            Quantity::Velocity => &mut self.velocity,
            Quantity::Effort => &mut self.effort,
        }
    }

    /// Whether no limit of any quantity is known.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty() && self.velocity.is_empty() && self.effort.is_empty()
    }

    /// Adds every limit of `other` whose joint this one does not bound yet.
    pub fn fill_from(&mut self, other: &Self) {
        for quantity in Quantity::ALL {
            let table = self.of_mut(quantity);
            for (joint, bounds) in other.of(quantity) {
                table.entry(joint.clone()).or_insert(*bounds);
            }
        }
    }

    /// The limits of `joint` for `quantity`, matched by name, also without a
    /// `.pos`/`_pos`/`.position`/`.vel`/`.effort`-style suffix (LeRobot writes `shoulder_pan.pos`
    /// for the URDF joint `shoulder_pan`).
    pub fn lookup(&self, quantity: Quantity, joint: &str) -> Option<(f64, f64)> {
        let table = self.of(quantity);
        table
            .get(joint)
            .or_else(|| {
                JOINT_SUFFIXES
                    .iter()
                    .find_map(|suffix| joint.strip_suffix(suffix))
                    .and_then(|base| table.get(base))
            })
            .copied()
    }
}

/// Suffixes datasets append to a URDF joint name to say which quantity a column holds.
const JOINT_SUFFIXES: [&str; 12] = [
    ".pos",
    "_pos",
    ".position",
    "_position",
    ".vel",
    "_vel",
    ".velocity",
    "_velocity",
    ".effort",
    "_effort",
    ".torque",
    "_torque",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for kind in ColumnKind::ALL {
            assert_eq!(ColumnKind::parse(kind.as_str()), Some(kind));
        }
        assert_eq!(ColumnKind::parse("wheel"), None);
    }

    #[test]
    fn only_positions_meet_position_limits() {
        assert_eq!(
            ColumnKind::JointVelocity.limited_quantity(),
            Some(Quantity::Velocity)
        );
        assert_eq!(
            ColumnKind::JointEffort.limited_quantity(),
            Some(Quantity::Effort)
        );
        for kind in ColumnKind::ALL {
            if kind.limited_quantity() == Some(Quantity::Position) {
                assert!(
                    !matches!(
                        kind,
                        ColumnKind::JointVelocity | ColumnKind::JointEffort | ColumnKind::Other
                    ),
                    "{kind}"
                );
            }
        }
    }

    #[test]
    fn lookup_strips_quantity_suffixes() {
        let mut limits = JointLimits::default();
        limits.position.insert("shoulder".to_owned(), (-1.0, 1.0));
        limits.velocity.insert("shoulder".to_owned(), (-2.0, 2.0));
        assert_eq!(
            limits.lookup(Quantity::Position, "shoulder.pos"),
            Some((-1.0, 1.0))
        );
        assert_eq!(
            limits.lookup(Quantity::Velocity, "shoulder_vel"),
            Some((-2.0, 2.0))
        );
        assert_eq!(limits.lookup(Quantity::Effort, "shoulder"), None);
    }
}
