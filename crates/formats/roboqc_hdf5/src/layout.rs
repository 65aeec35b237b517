//! Pure decisions about HDF5 layouts, made from names and numbers only (no file access), so
//! they can be unit-tested without fixtures.

use roboqc_model::ColumnKind;

/// The HDF5 conventions this reader knows.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum Layout {
    /// robomimic: `data/demo_N/{actions, obs/*, next_obs/*, rewards, dones, states}`, `mask/*`.
    Robomimic,
    /// robosuite's raw demo files: `data/demo_N/{states, actions}` without `obs/`.
    Robosuite,
    /// ALOHA / ACT: one episode per file, `/observations/qpos`, `/action`.
    Aloha,
    /// Anything else: the whole file is one episode.
    Generic,
}

impl Layout {
    /// The name reported as [`roboqc_model::FormatInfo::version`].
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Robomimic => "robomimic",
            Self::Robosuite => "robosuite",
            Self::Aloha => "aloha",
            Self::Generic => "generic",
        }
    }

    /// Whether the file holds many episodes as `data/demo_N` groups.
    pub fn has_demos(self) -> bool {
        matches!(self, Self::Robomimic | Self::Robosuite)
    }
}

/// Whether `name` is a robomimic/robosuite demo group name (`demo_0`, `demo_12`).
pub fn is_demo_name(name: &str) -> bool {
    name.strip_prefix("demo_")
        .is_some_and(|rest| !rest.is_empty() && rest.bytes().all(|b| b.is_ascii_digit()))
}

/// The number in `demo_N`, for sorting demos numerically (`demo_10` after `demo_9`).
pub fn demo_number(name: &str) -> Option<u64> {
    name.strip_prefix("demo_")?.parse().ok()
}

/// Detects the layout from object paths relative to the file root, without leading `/`
/// (`data`, `data/demo_0`, `data/demo_0/obs`, `observations/qpos`, …). Only the first levels
/// are needed: the root, `data/*`, `data/demo_*/*` and `observations/*`.
pub fn detect_layout<S: AsRef<str>>(paths: &[S]) -> Layout {
    let has = |wanted: &str| paths.iter().any(|path| path.as_ref() == wanted);
    let mut demo_children = paths.iter().filter_map(|path| {
        let rest = path.as_ref().strip_prefix("data/")?;
        let (demo, child) = rest.split_once('/')?;
        is_demo_name(demo).then_some(child)
    });
    let demo_children: Vec<&str> = demo_children.by_ref().collect();
    let demo_has = |wanted: &str| demo_children.contains(&wanted);
    // `obs/` (or the `rewards`/`dones`/`mask` robomimic adds when it converts a robosuite
    // file) marks robomimic; robosuite's raw demos hold only the simulator states and actions.
    if demo_has("obs") || ((demo_has("rewards") || demo_has("dones")) && demo_has("actions")) {
        return Layout::Robomimic;
    }
    if demo_has("states") && demo_has("actions") {
        return Layout::Robosuite;
    }
    if has("mask") && !demo_children.is_empty() {
        return Layout::Robomimic;
    }
    if has("observations/qpos") && has("action") {
        return Layout::Aloha;
    }
    Layout::Generic
}

/// Which columns of a per-arm vector hold the gripper. ALOHA's `qpos`/`action` and robosuite's
/// OSC actions both put one gripper after each arm's six values: column 6 of a 7-D vector,
/// columns 6 and 13 of a 14-D (two arms). Other widths have no known gripper column.
pub fn gripper_columns(dims: usize) -> Vec<usize> {
    match dims {
        7 => vec![6],
        14 => vec![6, 13],
        _ => Vec::new(),
    }
}

/// ACT's joint names for the 14-D ALOHA `qpos` (`constants.py`: six arm joints then the
/// gripper, left arm first).
pub fn aloha_joint_names(dims: usize) -> Vec<String> {
    const ARM: [&str; 7] = [
        "waist",
        "shoulder",
        "elbow",
        "forearm_roll",
        "wrist_angle",
        "wrist_rotate",
        "gripper",
    ];
    let sides: &[&str] = match dims {
        7 => &["left"],
        14 => &["left", "right"],
        _ => return Vec::new(),
    };
    sides
        .iter()
        .flat_map(|side| ARM.iter().map(move |joint| format!("{side}_{joint}")))
        .collect()
}

/// Whether a dataset holds camera frames, guessed from its path, element type and rank:
/// `[T, H, W, C]` bytes, or a name saying image, rgb or depth.
pub fn is_camera(path: &str, is_uint8: bool, ndim: usize) -> bool {
    let name = last_component(path);
    (is_uint8 && ndim == 4) || ["image", "rgb", "depth"].iter().any(|w| name.contains(w))
}

fn last_component(path: &str) -> String {
    path.rsplit('/').next().unwrap_or(path).to_ascii_lowercase()
}

/// What each column of a numeric dataset measures, guessed from its name alone (robomimic's
/// `obs/*` keys, generic layouts). `dims` is the number of columns.
///
/// - `action(s)`: an action, absolute unless the name says delta or velocity (a generic file
///   names no controller; teleop recorders mostly store target positions);
/// - `gripper…`: a gripper opening, a command when the name says `cmd`/`command`, and a joint
///   velocity when it says `vel` (robomimic's `robot0_gripper_qvel` is the fingers' joint
///   velocity: judged as an opening, a resting gripper would look stuck);
/// - `eef_pos` / `ee_pos` end-effector position, `eef_quat` / `ee_quat` orientation, `ee_pose` /
///   `eef_pose` both (three positions, then the orientation);
/// - `joint_pos` / `qpos` joint positions (not robomimic's `joint_pos_cos` / `_sin` features),
///   `joint_vel` / `qvel` joint velocities, `effort` and joint torques (robosuite's
///   `joint_torques`) joint efforts, other force, wrench, torque or `ft` names force/torque;
/// - anything else [`ColumnKind::Other`].
pub fn kinds_by_name(path: &str, dims: usize) -> Vec<ColumnKind> {
    let name = last_component(path);
    let tokens: Vec<&str> = name.split(['_', '.', '-', '/']).collect();
    let token = |wanted: &str| tokens.contains(&wanted);
    let says = |words: &[&str]| words.iter().any(|w| name.contains(w));
    let all = |kind| vec![kind; dims];
    if token("action") || token("actions") {
        return if says(&["delta", "vel", "twist", "relative"]) {
            all(ColumnKind::DeltaAction)
        } else {
            all(ColumnKind::AbsoluteAction)
        };
    }
    if name.contains("gripper") {
        return if says(&["vel"]) {
            all(ColumnKind::JointVelocity)
        } else if says(&["cmd", "command", "target"]) {
            all(ColumnKind::GripperCommand)
        } else {
            all(ColumnKind::GripperPosition)
        };
    }
    if says(&["eef_pose", "ee_pose"]) {
        return (0..dims)
            .map(|dim| {
                if dim < 3 {
                    ColumnKind::EePosition
                } else {
                    ColumnKind::EeOrientation
                }
            })
            .collect();
    }
    if says(&["eef_pos", "ee_pos"]) {
        return all(ColumnKind::EePosition);
    }
    if says(&["eef_quat", "ee_quat", "eef_ori", "ee_ori"]) {
        return all(ColumnKind::EeOrientation);
    }
    // robomimic also stores `joint_pos_cos` / `joint_pos_sin`: features, not positions.
    if name.ends_with("_cos") || name.ends_with("_sin") {
        return all(ColumnKind::Other);
    }
    if name.contains("joint_pos") || token("qpos") {
        return all(ColumnKind::JointPosition);
    }
    if name.contains("joint_vel") || token("qvel") {
        return all(ColumnKind::JointVelocity);
    }
    if says(&["effort"]) || (name.contains("joint") && says(&["torque", "tau"])) {
        return all(ColumnKind::JointEffort);
    }
    if says(&["force", "wrench", "torque"]) || token("ft") {
        return all(ColumnKind::ForceTorque);
    }
    all(ColumnKind::Other)
}

/// How a file's actions are to be read: what the arm columns command, and where the gripper
/// columns are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ActionConvention {
    /// The kind of the arm columns: [`ColumnKind::DeltaAction`] or
    /// [`ColumnKind::AbsoluteAction`] (or [`ColumnKind::Other`] for a torque controller).
    pub arm: ColumnKind,
    /// Action columns per arm without the gripper (6 for `OSC_POSE`), when the controller
    /// fixes it.
    pub arm_dims: Option<usize>,
    /// Number of arms (robots in `env_kwargs.robots`), when the file says.
    pub arms: Option<usize>,
    /// In words, for the metadata (`delta (OSC_POSE, env_args)`).
    pub source: String,
}

impl ActionConvention {
    /// robosuite's default: `OSC_POSE` deltas (6 per arm) then the gripper, unless stated.
    pub fn robosuite_default() -> Self {
        Self {
            arm: ColumnKind::DeltaAction,
            arm_dims: Some(6),
            arms: None,
            source: "delta (assumed: robosuite's default OSC_POSE controller; the file names none)"
                .to_owned(),
        }
    }

    /// The gripper columns of a `dims`-wide action.
    pub fn gripper_columns(&self, dims: usize) -> Vec<usize> {
        match (self.arms, self.arm_dims) {
            (Some(arms), Some(arm)) if arms > 0 && dims == arms * (arm + 1) => {
                (0..arms).map(|k| k * (arm + 1) + arm).collect()
            }
            (Some(arms), Some(arm)) if arms > 0 && dims == arms * arm => Vec::new(),
            (Some(arms), None) if arms > 0 && dims.is_multiple_of(arms) && dims / arms >= 2 => {
                let share = dims / arms;
                (0..arms).map(|k| k * share + share - 1).collect()
            }
            (None, Some(arm)) if dims == arm => Vec::new(),
            _ => gripper_columns(dims),
        }
    }

    /// One kind per action column: the arm's kind, [`ColumnKind::GripperCommand`] for the
    /// gripper columns.
    pub fn kinds(&self, dims: usize) -> Vec<ColumnKind> {
        with_grippers(dims, self.arm, &self.gripper_columns(dims))
    }
}

/// `dims` columns of `kind`, the `grippers` columns [`ColumnKind::GripperCommand`] when `kind`
/// is an action and [`ColumnKind::GripperPosition`] otherwise.
pub fn with_grippers(dims: usize, kind: ColumnKind, grippers: &[usize]) -> Vec<ColumnKind> {
    let gripper = if kind.is_action() {
        ColumnKind::GripperCommand
    } else {
        ColumnKind::GripperPosition
    };
    (0..dims)
        .map(|dim| {
            if grippers.contains(&dim) {
                gripper
            } else {
                kind
            }
        })
        .collect()
}

/// The action convention a robosuite controller configuration states
/// (`env_kwargs.controller_configs` of robomimic's `env_args`, `controller_configs` of
/// robosuite's `env_info`). robosuite ≤ 1.4 names one part controller (`"type": "OSC_POSE"`,
/// `"control_delta": true`); robosuite 1.5 a composite one (`"type": "BASIC"`) whose arm
/// controllers sit under `body_parts` and say `"input_type": "delta"` or `"absolute"`.
/// Position controllers (OSC, IK, joint position) take deltas unless told otherwise
/// (robosuite's controller docs); joint velocity commands are deltas too.
pub fn controller_convention(
    configs: &serde_json::Value,
    arms: Option<usize>,
    place: &str,
) -> Option<ActionConvention> {
    let part = arm_controller(configs, 0)?;
    let name = part.get("type")?.as_str()?.to_ascii_uppercase();
    let absolute = part
        .get("control_delta")
        .and_then(serde_json::Value::as_bool)
        .map(|delta| !delta)
        .or_else(|| {
            part.get("input_type")
                .and_then(serde_json::Value::as_str)
                .map(|input| input.eq_ignore_ascii_case("absolute"))
        })
        .unwrap_or(false);
    let (arm, arm_dims) = match name.as_str() {
        "OSC_POSE" => (ColumnKind::DeltaAction, Some(6)),
        "OSC_POSITION" => (ColumnKind::DeltaAction, Some(3)),
        "IK_POSE" => (ColumnKind::DeltaAction, Some(7)),
        "JOINT_POSITION" | "JOINT_VELOCITY" => (ColumnKind::DeltaAction, None),
        // A torque command is neither a target position nor a change of one.
        "JOINT_TORQUE" => (ColumnKind::Other, None),
        _ => return None,
    };
    let arm = if absolute && name != "JOINT_VELOCITY" && arm == ColumnKind::DeltaAction {
        ColumnKind::AbsoluteAction
    } else {
        arm
    };
    let words = match arm {
        ColumnKind::AbsoluteAction => "absolute",
        ColumnKind::DeltaAction => "delta",
        _ => "torque",
    };
    Some(ActionConvention {
        arm,
        arm_dims,
        arms,
        source: format!("{words} ({name}, {place})"),
    })
}

/// robosuite's part controllers that drive an arm.
const ARM_CONTROLLERS: [&str; 6] = [
    "OSC_POSE",
    "OSC_POSITION",
    "IK_POSE",
    "JOINT_POSITION",
    "JOINT_VELOCITY",
    "JOINT_TORQUE",
];

/// The first arm controller of a configuration: the configuration itself when it names a
/// part controller, else the first one found under `body_parts` (robosuite 1.5: `arms`, then
/// `right` before `left`).
fn arm_controller(
    config: &serde_json::Value,
    depth: usize,
) -> Option<&serde_json::Map<String, serde_json::Value>> {
    let object = config.as_object()?;
    if let Some(name) = object.get("type").and_then(serde_json::Value::as_str)
        && ARM_CONTROLLERS
            .iter()
            .any(|part| part.eq_ignore_ascii_case(name))
    {
        return Some(object);
    }
    if depth > 4 {
        return None;
    }
    let inner = object
        .get("body_parts")
        .and_then(serde_json::Value::as_object)
        .unwrap_or(object);
    ["arms", "right", "left"]
        .iter()
        .filter_map(|key| inner.get(*key))
        .chain(inner.values())
        .find_map(|value| arm_controller(value, depth + 1))
}

/// A unit a timestamp dataset may be stored in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    /// Seconds.
    Seconds,
    /// Milliseconds.
    Millis,
    /// Microseconds.
    Micros,
    /// Nanoseconds.
    Nanos,
}

impl TimeUnit {
    /// The factor turning a value in this unit into seconds.
    pub fn to_secs(self) -> f64 {
        match self {
            Self::Seconds => 1.0,
            Self::Millis => 1e-3,
            Self::Micros => 1e-6,
            Self::Nanos => 1e-9,
        }
    }

    /// The unit symbol.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Seconds => "s",
            Self::Millis => "ms",
            Self::Micros => "us",
            Self::Nanos => "ns",
        }
    }
}

/// Guesses the unit of a timestamp dataset, with the reason in words.
///
/// Values that look like a Unix epoch (2001–2286 in s, ms, µs or ns) decide by magnitude alone.
/// Otherwise the median positive step decides, assuming a sample rate between 2 Hz and a few
/// kHz: a step below 0.5 is seconds, below 1 000 milliseconds, below 10⁶ microseconds, and
/// anything larger nanoseconds. With no positive step at all the values cannot tell, and
/// seconds are assumed.
pub fn guess_time_unit(values: &[f64]) -> (TimeUnit, String) {
    let first = values
        .iter()
        .copied()
        .find(|v| v.is_finite())
        .unwrap_or(0.0);
    let epoch = [
        (1e9, TimeUnit::Seconds),
        (1e12, TimeUnit::Millis),
        (1e15, TimeUnit::Micros),
        (1e18, TimeUnit::Nanos),
    ];
    for (low, unit) in epoch {
        if (low..low * 10.0).contains(&first.abs()) {
            return (
                unit,
                format!(
                    "{} (values near {first:.3e} look like a Unix epoch in {})",
                    unit.as_str(),
                    unit.as_str()
                ),
            );
        }
    }
    let Some(step) = median_positive_step(values) else {
        return (
            TimeUnit::Seconds,
            "s (assumed: the timestamps never increase, so their unit cannot be told)".to_owned(),
        );
    };
    let unit = if step < 0.5 {
        TimeUnit::Seconds
    } else if step < 1e3 {
        TimeUnit::Millis
    } else if step < 1e6 {
        TimeUnit::Micros
    } else {
        TimeUnit::Nanos
    };
    (
        unit,
        format!(
            "{} (guessed from the median step {step} assuming 2 Hz to a few kHz)",
            unit.as_str()
        ),
    )
}

/// The median of the positive differences between consecutive finite values.
pub fn median_positive_step(values: &[f64]) -> Option<f64> {
    let mut steps: Vec<f64> = values
        .windows(2)
        .filter_map(|pair| match pair {
            [a, b] if a.is_finite() && b.is_finite() && b > a => Some(b - a),
            _ => None,
        })
        .collect();
    if steps.is_empty() {
        return None;
    }
    steps.sort_by(f64::total_cmp);
    steps.get(steps.len() / 2).copied()
}

/// The most common value of `lengths`; ties go to the larger length, so that a long time
/// series beats a pair of short calibration tables.
pub fn most_common_length(lengths: &[usize]) -> Option<usize> {
    let mut counts: std::collections::BTreeMap<usize, usize> = std::collections::BTreeMap::new();
    for &length in lengths {
        *counts.entry(length).or_default() += 1;
    }
    counts
        .into_iter()
        .max_by_key(|&(length, count)| (count, length))
        .map(|(length, _)| length)
}

/// Width and height from a JPEG's start-of-frame header, without decoding (`None` when the
/// bytes are not a JPEG or end before the header).
pub fn jpeg_size(bytes: &[u8]) -> Option<(u32, u32)> {
    if bytes.get(..2)? != [0xFF, 0xD8] {
        return None;
    }
    let u16_at = |at: usize| -> Option<usize> {
        let pair = bytes.get(at..at + 2)?;
        Some(usize::from(pair.first()?.to_owned()) << 8 | usize::from(*pair.get(1)?))
    };
    let mut at = 2;
    loop {
        if *bytes.get(at)? != 0xFF {
            return None;
        }
        let marker = *bytes.get(at + 1)?;
        match marker {
            // Fill bytes before a marker.
            0xFF => at += 1,
            // Markers without a length (restart markers, TEM).
            0x01 | 0xD0..=0xD7 => at += 2,
            // Start of frame (all SOFn; C4, C8 and CC are DHT, JPG and DAC).
            0xC0..=0xCF if !matches!(marker, 0xC4 | 0xC8 | 0xCC) => {
                let height = u16_at(at + 5)?;
                let width = u16_at(at + 7)?;
                return Some((u32::try_from(width).ok()?, u32::try_from(height).ok()?));
            }
            // End of image or start of scan before any frame header: no size to find.
            0xD9 | 0xDA => return None,
            _ => at += 2 + u16_at(at + 2)?,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detects_each_layout_from_names() {
        let robomimic = [
            "data",
            "mask",
            "data/demo_0",
            "data/demo_0/obs",
            "data/demo_0/actions",
        ];
        assert_eq!(detect_layout(&robomimic), Layout::Robomimic);
        let robosuite = [
            "data",
            "data/demo_1",
            "data/demo_1/states",
            "data/demo_1/actions",
        ];
        assert_eq!(detect_layout(&robosuite), Layout::Robosuite);
        let converted = [
            "data",
            "data/demo_1/states",
            "data/demo_1/actions",
            "data/demo_1/dones",
        ];
        assert_eq!(detect_layout(&converted), Layout::Robomimic);
        let aloha = ["observations", "observations/qpos", "action"];
        assert_eq!(detect_layout(&aloha), Layout::Aloha);
        // qpos alone (no action) is not ALOHA, and `data/demo` (no number) is not a demo.
        assert_eq!(detect_layout(&["observations/qpos"]), Layout::Generic);
        assert_eq!(
            detect_layout(&["data/demo/states", "data/demo/actions"]),
            Layout::Generic
        );
        assert_eq!(detect_layout::<&str>(&[]), Layout::Generic);
    }

    #[test]
    fn demo_names() {
        assert!(is_demo_name("demo_12"));
        assert!(!is_demo_name("demo_"));
        assert!(!is_demo_name("demo_1a"));
        assert!(!is_demo_name("mask"));
        assert_eq!(demo_number("demo_10"), Some(10));
    }

    #[test]
    fn gripper_columns_follow_arm_count() {
        assert_eq!(gripper_columns(7), vec![6]);
        assert_eq!(gripper_columns(14), vec![6, 13]);
        assert!(gripper_columns(6).is_empty());
        assert!(gripper_columns(8).is_empty());
        let names = aloha_joint_names(14);
        assert_eq!(names.get(6).map(String::as_str), Some("left_gripper"));
        assert_eq!(names.get(13).map(String::as_str), Some("right_gripper"));
    }

    #[test]
    fn recognises_cameras() {
        assert!(is_camera("obs/agentview_image", true, 4));
        assert!(is_camera("obs/wrist", true, 4), "[T, H, W, C] bytes");
        assert!(is_camera("obs/depth", false, 3), "by name");
        assert!(!is_camera("obs/robot0_eef_pos", false, 2));
        assert!(!is_camera("states", true, 2));
    }

    #[test]
    fn kinds_from_robomimic_and_generic_names() {
        use ColumnKind as K;
        let one = |path: &str| kinds_by_name(path, 1)[0];
        assert_eq!(kinds_by_name("obs/robot0_eef_pos", 3), [K::EePosition; 3]);
        assert_eq!(one("obs/robot0_eef_quat"), K::EeOrientation);
        assert_eq!(one("obs/robot0_joint_pos"), K::JointPosition);
        assert_eq!(one("obs/robot0_joint_pos_cos"), K::Other);
        assert_eq!(one("obs/robot0_joint_pos_sin"), K::Other);
        assert_eq!(one("obs/robot0_joint_vel"), K::JointVelocity);
        assert_eq!(one("obs/robot0_gripper_qpos"), K::GripperPosition);
        assert_eq!(
            one("obs/robot0_gripper_qvel"),
            K::JointVelocity,
            "a finger velocity is not an opening"
        );
        assert_eq!(one("obs/robot0_eef_vel_lin"), K::Other);
        assert_eq!(one("obs/object"), K::Other);
        assert_eq!(one("obs/robot0_eef_force"), K::ForceTorque);
        assert_eq!(one("obs/ft_sensor"), K::ForceTorque);
        assert_eq!(one("wrench"), K::ForceTorque);
        assert_eq!(one("joint_torques"), K::JointEffort, "robosuite raw demos");
        assert_eq!(one("observations/effort"), K::JointEffort);
        assert_eq!(one("qvel"), K::JointVelocity);
        assert_eq!(one("gripper_width"), K::GripperPosition);
        assert_eq!(one("gripper_cmd"), K::GripperCommand);
        assert_eq!(one("action"), K::AbsoluteAction);
        assert_eq!(one("actions"), K::AbsoluteAction);
        assert_eq!(one("delta_action"), K::DeltaAction);
        assert_eq!(one("obs/left_arm"), K::Other);
        assert_eq!(one("rewards"), K::Other);
        assert_eq!(
            kinds_by_name("ee_pose", 7),
            [
                K::EePosition,
                K::EePosition,
                K::EePosition,
                K::EeOrientation,
                K::EeOrientation,
                K::EeOrientation,
                K::EeOrientation
            ]
        );
    }

    fn controller(json: &str, arms: Option<usize>) -> Option<ActionConvention> {
        let value: serde_json::Value = serde_json::from_str(json).unwrap();
        controller_convention(&value, arms, "env_args")
    }

    #[test]
    fn controller_conventions_of_robosuite() {
        use ColumnKind as K;
        let osc = controller(r#"{"type": "OSC_POSE", "control_delta": true}"#, Some(1)).unwrap();
        assert_eq!(osc.arm, K::DeltaAction);
        assert_eq!(osc.source, "delta (OSC_POSE, env_args)");
        assert_eq!(
            osc.kinds(7),
            [[K::DeltaAction; 6].as_slice(), &[K::GripperCommand]].concat()
        );
        // Wipe: 6-D, the wiping tool has no gripper.
        assert_eq!(osc.kinds(6), [K::DeltaAction; 6]);
        let two = controller(r#"{"type": "OSC_POSE"}"#, Some(2)).unwrap();
        assert_eq!(two.gripper_columns(14), [6, 13]);
        let position = controller(r#"{"type": "OSC_POSITION"}"#, Some(1)).unwrap();
        assert_eq!(position.gripper_columns(4), [3]);
        let absolute = controller(r#"{"type": "OSC_POSE", "control_delta": false}"#, None).unwrap();
        assert_eq!(absolute.arm, K::AbsoluteAction);
        // JOINT_POSITION takes deltas unless told absolute; without a fixed arm width the
        // gripper is the last column of each arm's share.
        let joints = controller(r#"{"type": "JOINT_POSITION"}"#, Some(1)).unwrap();
        assert_eq!(joints.arm, K::DeltaAction);
        assert_eq!(joints.gripper_columns(8), [7]);
        let joints = controller(
            r#"{"type": "JOINT_POSITION", "input_type": "absolute"}"#,
            Some(1),
        )
        .unwrap();
        assert_eq!(joints.arm, K::AbsoluteAction);
        assert_eq!(joints.kinds(8)[7], K::GripperCommand);
        // robosuite 1.5 composite controllers: the arm's part controller is found inside.
        let composite = controller(
            r#"{"type": "BASIC", "body_parts": {"arms": {"right": {"type": "OSC_POSE",
                "input_type": "absolute", "gripper": {"type": "GRIP"}}}}}"#,
            Some(1),
        )
        .unwrap();
        assert_eq!(composite.arm, K::AbsoluteAction);
        assert_eq!(controller(r#"{"type": "MYSTERY"}"#, None), None);
        assert_eq!(controller("[1, 2]", None), None);
        let torque = controller(r#"{"type": "JOINT_TORQUE"}"#, Some(1)).unwrap();
        assert_eq!(torque.arm, K::Other);
    }

    #[test]
    fn robosuite_default_is_osc_deltas_then_gripper() {
        use ColumnKind as K;
        let default = ActionConvention::robosuite_default();
        assert_eq!(default.gripper_columns(7), [6]);
        assert_eq!(default.gripper_columns(14), [6, 13]);
        assert!(default.gripper_columns(6).is_empty());
        assert_eq!(default.kinds(14)[13], K::GripperCommand);
        assert_eq!(default.kinds(14)[12], K::DeltaAction);
        assert_eq!(
            with_grippers(3, K::JointPosition, &[2]),
            [K::JointPosition, K::JointPosition, K::GripperPosition]
        );
    }

    #[test]
    fn guesses_time_units() {
        let grid = |step: f64| -> Vec<f64> { (0..10).map(|i| 5.0 + step * f64::from(i)).collect() };
        assert_eq!(guess_time_unit(&grid(0.02)).0, TimeUnit::Seconds);
        assert_eq!(guess_time_unit(&grid(20.0)).0, TimeUnit::Millis);
        assert_eq!(guess_time_unit(&grid(33_333.0)).0, TimeUnit::Micros);
        assert_eq!(guess_time_unit(&grid(33_333_333.0)).0, TimeUnit::Nanos);
        // Epoch magnitudes decide even when the step would say otherwise.
        assert_eq!(guess_time_unit(&[1.7e9, 1.7e9]).0, TimeUnit::Seconds);
        assert_eq!(
            guess_time_unit(&[1.7e12, 1.7e12 + 33.0]).0,
            TimeUnit::Millis
        );
        assert_eq!(
            guess_time_unit(&[1.7e18, 1.7e18 + 3.3e7]).0,
            TimeUnit::Nanos
        );
        let (unit, why) = guess_time_unit(&[3.0, 3.0, 3.0]);
        assert_eq!(unit, TimeUnit::Seconds);
        assert!(why.contains("assumed"), "{why}");
        assert!((TimeUnit::Millis.to_secs() - 1e-3).abs() < f64::EPSILON);
    }

    #[test]
    fn reads_jpeg_size_from_the_frame_header() {
        // SOI, an APP0 segment of length 4, then SOF0: precision 8, height 6, width 8.
        let jpeg = [
            0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x04, 0xAA, 0xBB, 0xFF, 0xC0, 0x00, 0x11, 0x08, 0x00,
            0x06, 0x00, 0x08, 0x03,
        ];
        assert_eq!(jpeg_size(&jpeg), Some((8, 6)));
        assert_eq!(jpeg_size(&jpeg[..14]), None, "cut inside the header");
        assert_eq!(jpeg_size(&[0x89, b'P', b'N', b'G']), None);
        assert_eq!(jpeg_size(&[0xFF, 0xD8, 0xFF, 0xD9]), None);
        assert_eq!(jpeg_size(&[]), None);
    }

    #[test]
    fn median_step_ignores_repeats_and_nan() {
        assert_eq!(
            median_positive_step(&[0.0, 1.0, 1.0, 3.0, f64::NAN, 4.0]),
            Some(2.0)
        );
        assert_eq!(median_positive_step(&[1.0]), None);
    }

    #[test]
    fn most_common_length_prefers_count_then_size() {
        assert_eq!(most_common_length(&[158, 158, 4, 158, 4]), Some(158));
        assert_eq!(most_common_length(&[4, 100]), Some(100));
        assert_eq!(most_common_length(&[]), None);
    }
}
