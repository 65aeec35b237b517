//! What each column of a numeric step feature measures ([`ColumnKind`]), from the conventions
//! of RLDS and Open-X-Embodiment datasets.
//!
//! RLDS says nothing machine-readable about what a column holds: `steps/action` is "7 floats".
//! Three sources are tried, most trusted first:
//!
//! 1. **Conventions of a known dataset.** Bridge (`bridge_dataset`, `bridge`): a 7-D action is
//!    an end-effector delta (xyz, roll-pitch-yaw) and a gripper command, and a 7-D
//!    `observation/state` is the end-effector pose (xyz, roll-pitch-yaw) and the gripper
//!    opening, as Octo's Open-X loader reads them (`EEF_POS` actions, `POS_EULER` state with
//!    the gripper in the last column). Bridge's own `features.json` still carries the RLDS
//!    template's descriptions ("7x robot joint angles, 2x gripper position, 1x door opening
//!    angle" for 7 values), which is why a known dataset beats its description.
//! 2. **The feature's description**, when it lists the columns with counts that add up to the
//!    feature's size ("Robot state: 3 joint angles, 1 gripper opening.", or the RLDS template's
//!    "consists of [3x EEF position, 3x EEF orientation, 1x gripper open/close]").
//! 3. **The feature's name and size**: Open-X's flattened action dictionaries (RT-1's
//!    `action/world_vector`, `rotation_delta`, `gripper_closedness_action`), DROID's
//!    `action_dict/*`, and observation names (`joint_pos`, `joint_vel`, `effort`, `eef_state`,
//!    `base_pose_tool_reached`, `gripper_*`, `state`, `proprio`). A flat `action` is a delta,
//!    the Open-X convention (almost every Open-X dataset's action is an end-effector or joint
//!    delta); a 7-D one ends in the gripper command. A generic `state` or `proprio` is taken
//!    for joint positions.
//!
//! The RL signals (`reward`, `discount`, `is_first`, `is_last`, `is_terminal`) and anything
//! not recognised are [`ColumnKind::Other`]. `roboqc.toml` can override every column.

use roboqc_model::ColumnKind;

/// Whether a feature is (part of) the action or an observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Part {
    Action,
    Observation,
}

/// What a name or a described group of columns holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// Every column of one kind.
    All(ColumnKind),
    /// An end-effector pose: xyz, then the orientation (3 Euler angles or a quaternion).
    Pose,
}

/// The kind of each of the `dims` columns of step feature `name` (the key without `steps/`)
/// of dataset `dataset`, whose `features.json` describes it as `description`.
pub(crate) fn column_kinds(
    dataset: &str,
    name: &str,
    dims: usize,
    description: Option<&str>,
) -> Vec<ColumnKind> {
    if is_rl_signal(name) {
        return vec![ColumnKind::Other; dims];
    }
    let part = part_of(name);
    dataset_convention(dataset, name, dims)
        .or_else(|| description.and_then(|text| described(text, part, dims)))
        .unwrap_or_else(|| by_name(name, part, dims))
}

/// `is_first`, `is_last`, `is_terminal`, `reward`, `discount` (and any other `is_*` flag).
fn is_rl_signal(name: &str) -> bool {
    let last = last_segment(name);
    last.starts_with("is_") || matches!(last, "reward" | "discount")
}

fn last_segment(name: &str) -> &str {
    name.rsplit('/').next().unwrap_or(name)
}

/// `action`, `action/…`, `actions`, `action_dict/…` are the action; the rest observations.
fn part_of(name: &str) -> Part {
    let first = name.split('/').next().unwrap_or(name).to_ascii_lowercase();
    if first == "action" || first == "actions" || first.starts_with("action_") {
        Part::Action
    } else {
        Part::Observation
    }
}

/// Datasets whose layout is known and not written down in the files.
fn dataset_convention(dataset: &str, name: &str, dims: usize) -> Option<Vec<ColumnKind>> {
    let bridge = matches!(dataset, "bridge_dataset" | "bridge");
    match (bridge, name, dims) {
        (true, "action", 7) => Some(ee_delta_and_gripper()),
        (true, "observation/state", 7) => {
            let mut kinds = pose(6)?;
            kinds.push(ColumnKind::GripperPosition);
            Some(kinds)
        }
        _ => None,
    }
}

/// Open-X's `EEF_POS` action: xyz and roll-pitch-yaw deltas, then the gripper command.
fn ee_delta_and_gripper() -> Vec<ColumnKind> {
    let mut kinds = vec![ColumnKind::DeltaAction; 6];
    kinds.push(ColumnKind::GripperCommand);
    kinds
}

/// xyz, then an orientation: 3 columns are a position, 6 add Euler angles, 7 a quaternion.
fn pose(dims: usize) -> Option<Vec<ColumnKind>> {
    let orientation = match dims {
        3 => 0,
        6 => 3,
        7 => 4,
        _ => return None,
    };
    let mut kinds = vec![ColumnKind::EePosition; 3];
    kinds.extend(std::iter::repeat_n(ColumnKind::EeOrientation, orientation));
    Some(kinds)
}

fn expand(layout: Layout, dims: usize) -> Option<Vec<ColumnKind>> {
    match layout {
        Layout::All(kind) => Some(vec![kind; dims]),
        Layout::Pose => pose(dims),
    }
}

/// The kinds a description lists, when every group has a count and the counts add up to
/// `dims`: `"Robot state: 3 joint angles, 1 gripper opening."`, `"Robot action, consists of
/// [6x joint velocities, 1x gripper position]."`. A group it does not recognise is
/// [`ColumnKind::Other`]; a list that does not add up is not trusted at all.
fn described(description: &str, part: Part, dims: usize) -> Option<Vec<ColumnKind>> {
    let list = match (description.find('['), description.find(']')) {
        (Some(open), Some(close)) if open < close => description.get(open + 1..close)?,
        _ => description.split_once(':')?.1,
    };
    let list = list.trim().trim_end_matches('.');
    let mut kinds = Vec::with_capacity(dims);
    for group in list.split([',', ';']) {
        let (count, what) = counted(group)?;
        if count == 0 || kinds.len().checked_add(count).is_none_or(|n| n > dims) {
            return None;
        }
        let group_kinds = term_layout(what, part)
            .and_then(|layout| expand(layout, count))
            .unwrap_or_else(|| vec![ColumnKind::Other; count]);
        kinds.extend(group_kinds);
    }
    (kinds.len() == dims).then_some(kinds)
}

/// `"3x EEF position"`, `"3 x joints"`, `"1 gripper"` → `(3, "EEF position")`.
fn counted(group: &str) -> Option<(usize, &str)> {
    let group = group.trim();
    let digits = group.find(|c: char| !c.is_ascii_digit())?;
    let count = group.get(..digits)?.parse().ok()?;
    let rest = group.get(digits..)?.trim_start();
    let rest = rest
        .strip_prefix(['x', 'X', '×'])
        .filter(|after| after.starts_with(char::is_whitespace))
        .unwrap_or(rest)
        .trim();
    (!rest.is_empty()).then_some((count, rest))
}

/// The kinds of feature `name` from its name and size.
fn by_name(name: &str, part: Part, dims: usize) -> Vec<ColumnKind> {
    let last = last_segment(name).to_ascii_lowercase();
    if part == Part::Action && (last == "action" || last == "actions") {
        return if dims == 7 {
            ee_delta_and_gripper()
        } else {
            vec![ColumnKind::DeltaAction; dims]
        };
    }
    term_layout(&last, part)
        .and_then(|layout| expand(layout, dims))
        .unwrap_or_else(|| vec![ColumnKind::Other; dims])
}

/// What a feature name (`joint_vel`, `gripper_closedness_action`) or a described group
/// (`EEF orientation yaw/pitch/roll`) holds, if it says.
fn term_layout(term: &str, part: Part) -> Option<Layout> {
    let lower = term.to_ascii_lowercase();
    let words: Vec<&str> = lower
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty())
        .collect();
    let any = |prefixes: &[&str]| {
        words
            .iter()
            .any(|word| prefixes.iter().any(|p| word.starts_with(p)))
    };
    let exact = |names: &[&str]| words.iter().any(|word| names.contains(word));
    let end_effector = exact(&["ee", "eef", "tcp", "cartesian", "tool", "effector"]);
    let joint = any(&["joint"]) || exact(&["q", "qpos", "qvel", "qtorque"]);
    let velocity = any(&["vel"]) || exact(&["qvel", "twist"]);
    let all = |kind| Some(Layout::All(kind));
    if any(&["terminat"]) {
        return all(ColumnKind::Other);
    }
    if any(&["grip", "finger"]) {
        return all(match part {
            Part::Action => ColumnKind::GripperCommand,
            Part::Observation => ColumnKind::GripperPosition,
        });
    }
    if any(&["force", "wrench"]) || exact(&["ft"]) {
        return all(ColumnKind::ForceTorque);
    }
    if any(&["effort"]) || (any(&["torque"]) && joint) || exact(&["qtorque"]) {
        return all(ColumnKind::JointEffort);
    }
    if any(&["torque"]) {
        return all(ColumnKind::ForceTorque);
    }
    if part == Part::Action {
        if velocity || any(&["delta", "displace"]) || exact(&["world"]) {
            return all(ColumnKind::DeltaAction);
        }
        if joint || end_effector || any(&["pos", "target", "orient", "rot", "quat"]) {
            return all(ColumnKind::AbsoluteAction);
        }
        return None;
    }
    if velocity {
        // An end-effector or base velocity has no kind of its own.
        return (joint || !end_effector).then_some(Layout::All(ColumnKind::JointVelocity));
    }
    let orientation = exact(&["roll", "pitch", "yaw", "rpy", "euler", "quat", "quaternion"])
        || (end_effector && any(&["orient", "rot", "quat"]));
    let position = exact(&["xyz", "translation"]) || (end_effector && any(&["position"]));
    if orientation && !position {
        return all(ColumnKind::EeOrientation);
    }
    if position && !orientation && !end_effector {
        return all(ColumnKind::EePosition);
    }
    if end_effector {
        return Some(Layout::Pose);
    }
    if joint || exact(&["state", "states", "proprio", "proprioception"]) {
        return all(ColumnKind::JointPosition);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use roboqc_model::ColumnKind::{
        AbsoluteAction, DeltaAction, EeOrientation, EePosition, ForceTorque, GripperCommand,
        GripperPosition, JointEffort, JointPosition, JointVelocity, Other,
    };

    fn kinds(name: &str, dims: usize) -> Vec<ColumnKind> {
        column_kinds("some_dataset", name, dims, None)
    }

    fn repeat(kind: ColumnKind, n: usize) -> Vec<ColumnKind> {
        vec![kind; n]
    }

    #[test]
    fn bridge_action_is_an_ee_delta_and_a_gripper_command() {
        let expected = [repeat(DeltaAction, 6), vec![GripperCommand]].concat();
        for dataset in ["bridge_dataset", "bridge"] {
            assert_eq!(column_kinds(dataset, "action", 7, None), expected);
        }
    }

    #[test]
    fn bridge_state_is_the_ee_pose_and_the_gripper_despite_its_description() {
        // The description Bridge's features.json really carries (the RLDS template's).
        let template = "Robot state, consists of [7x robot joint angles, 2x gripper position, \
                        1x door opening angle].";
        assert_eq!(
            column_kinds("bridge_dataset", "observation/state", 7, Some(template)),
            [
                repeat(EePosition, 3),
                repeat(EeOrientation, 3),
                vec![GripperPosition]
            ]
            .concat()
        );
        // Not 7 values: not the layout the convention knows.
        assert_eq!(
            column_kinds("bridge_dataset", "observation/state", 8, None),
            repeat(JointPosition, 8)
        );
    }

    #[test]
    fn a_flat_action_is_a_delta_ending_in_the_gripper_when_7_d() {
        assert_eq!(
            kinds("action", 7),
            [repeat(DeltaAction, 6), vec![GripperCommand]].concat()
        );
        assert_eq!(kinds("action", 4), repeat(DeltaAction, 4));
    }

    #[test]
    fn descriptions_that_add_up_are_followed() {
        assert_eq!(
            column_kinds(
                "toy",
                "observation/state",
                4,
                Some("Robot state: 3 joint angles, 1 gripper opening.")
            ),
            [repeat(JointPosition, 3), vec![GripperPosition]].concat()
        );
        assert_eq!(
            column_kinds(
                "toy",
                "action",
                4,
                Some("Robot action: 3 joint velocities, 1 gripper command.")
            ),
            [repeat(DeltaAction, 3), vec![GripperCommand]].concat()
        );
        assert_eq!(
            column_kinds(
                "toy",
                "action",
                8,
                Some(
                    "Robot action, consists of [3x EEF positional delta, 3x EEF orientation \
                     delta, 1x gripper open/close, 1x terminate episode]."
                )
            ),
            [repeat(DeltaAction, 6), vec![GripperCommand, Other]].concat()
        );
        assert_eq!(
            column_kinds(
                "toy",
                "observation/state",
                8,
                Some(
                    "Robot state, consists of [3x EEF position, 4x EEF orientation quaternion, 1x gripper]."
                )
            ),
            [
                repeat(EePosition, 3),
                repeat(EeOrientation, 4),
                vec![GripperPosition]
            ]
            .concat()
        );
        // An unrecognised group is Other, the rest still counts.
        assert_eq!(
            column_kinds(
                "toy",
                "observation/state",
                3,
                Some("State: 2x joint positions, 1x door opening angle")
            ),
            [repeat(JointPosition, 2), vec![Other]].concat()
        );
    }

    #[test]
    fn descriptions_that_do_not_add_up_are_ignored() {
        // 10 values described for 7: the name decides.
        let template = "Robot action, consists of [7x joint velocities, 2x gripper velocities, \
                        1x terminate episode].";
        assert_eq!(
            column_kinds("toy", "action", 7, Some(template)),
            [repeat(DeltaAction, 6), vec![GripperCommand]].concat()
        );
        for text in [
            "Robot state.",
            "Robot state: joint angles and a gripper",
            "Kona language embedding. See https://tfhub.dev/google/universal-sentence-encoder-large/5",
            "State: 0x nothing, 4x joint angles",
        ] {
            assert_eq!(
                column_kinds("toy", "observation/state", 4, Some(text)),
                repeat(JointPosition, 4),
                "{text}"
            );
        }
    }

    #[test]
    fn open_x_action_dictionaries() {
        assert_eq!(kinds("action/world_vector", 3), repeat(DeltaAction, 3));
        assert_eq!(kinds("action/rotation_delta", 3), repeat(DeltaAction, 3));
        assert_eq!(
            kinds("action/gripper_closedness_action", 1),
            [GripperCommand]
        );
        assert_eq!(kinds("action/open_gripper", 1), [GripperCommand]);
        assert_eq!(kinds("action/terminate_episode", 3), repeat(Other, 3));
        assert_eq!(
            kinds("action/base_displacement_vertical_rotation", 1),
            [DeltaAction]
        );
        // DROID.
        assert_eq!(
            kinds("action_dict/cartesian_velocity", 6),
            repeat(DeltaAction, 6)
        );
        assert_eq!(
            kinds("action_dict/joint_position", 7),
            repeat(AbsoluteAction, 7)
        );
        assert_eq!(kinds("action_dict/gripper_position", 1), [GripperCommand]);
    }

    #[test]
    fn observation_names() {
        for name in [
            "observation/joint_pos",
            "observation/joint_positions",
            "observation/joint_states",
            "observation/qpos",
            "observation/state",
            "observation/proprio",
        ] {
            assert_eq!(kinds(name, 7), repeat(JointPosition, 7), "{name}");
        }
        for name in [
            "observation/joint_vel",
            "observation/joint_velocities",
            "observation/qvel",
        ] {
            assert_eq!(kinds(name, 7), repeat(JointVelocity, 7), "{name}");
        }
        for name in [
            "observation/effort",
            "observation/joint_effort",
            "observation/joint_torques",
        ] {
            assert_eq!(kinds(name, 7), repeat(JointEffort, 7), "{name}");
        }
        assert_eq!(kinds("observation/gripper_closed", 1), [GripperPosition]);
        assert_eq!(
            kinds("observation/gripper_state", 2),
            repeat(GripperPosition, 2)
        );
        assert_eq!(kinds("observation/wrench", 6), repeat(ForceTorque, 6));
        assert_eq!(kinds("observation/ee_pos", 3), repeat(EePosition, 3));
        assert_eq!(kinds("observation/eef_quat", 4), repeat(EeOrientation, 4));
        assert_eq!(
            kinds("observation/base_pose_tool_reached", 7),
            [repeat(EePosition, 3), repeat(EeOrientation, 4)].concat()
        );
        assert_eq!(
            kinds("observation/cartesian_position", 6),
            [repeat(EePosition, 3), repeat(EeOrientation, 3)].concat()
        );
        assert_eq!(kinds("observation/eef_state", 5), repeat(Other, 5));
        assert_eq!(kinds("observation/ee_vel", 6), repeat(Other, 6));
        assert_eq!(
            kinds("observation/rotation_delta_to_go", 3),
            repeat(Other, 3)
        );
        assert_eq!(kinds("language_embedding", 512), repeat(Other, 512));
    }

    #[test]
    fn rl_signals_are_other() {
        for name in ["reward", "discount", "is_first", "is_last", "is_terminal"] {
            assert_eq!(kinds(name, 1), [Other], "{name}");
            assert_eq!(
                column_kinds("bridge_dataset", name, 1, Some("Reward: 1x gripper")),
                [Other]
            );
        }
    }
}
