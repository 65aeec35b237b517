use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::frame_range;
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Every numeric column that has limits against them. A column is
    /// compared with the limits of the quantity its kind measures: joint positions, gripper
    /// positions and commands, and absolute actions with position limits (`[limits]` by joint
    /// name or `[limits.position]`, or the URDF's `lower`/`upper`); joint velocities with
    /// velocity limits (`[limits.velocity]`, the URDF's `velocity`); joint efforts with effort
    /// limits (`[limits.effort]`, the URDF's `effort`). Joints are matched by name, with
    /// LeRobot-style `.pos`/`.vel`/`.effort` suffixes ignored; a `"stream[i]"` key in `[limits]`
    /// bounds that one column whatever its kind. When neither roboqc.toml nor `--urdf` bounds a
    /// joint, a URDF the dataset carries itself (a ROS bag's `/robot_description`) is used.
    ///
    /// **Why it matters.** A joint beyond its limit is a calibration error, a unit mix-up
    /// (degrees written as radians) or a wrong joint order; a policy trained on it commands
    /// impossible positions.
    ///
    /// **Thresholds.** `[checks.value_out_of_range]`: beyond the limit by at most `warn_margin`
    /// (2%) of the limit span warns (calibration slack), further fails.
    ///
    /// **How to fix.** Check the joint order and units against the URDF, recalibrate the arm, or
    /// correct the limits in roboqc.toml if the robot's real limits differ.
    pub struct ValueOutOfRange {
        code: "V002",
        name: "value_out_of_range",
        category: Values,
        summary: "joint and sensor values outside their limits",
        judges: [JointPosition, JointVelocity, JointEffort, GripperPosition, GripperCommand, EePosition, EeOrientation, AbsoluteAction, DeltaAction, ForceTorque, Other],
        scope: Episode,
        settings: ValueOutOfRangeSettings,
    }
}

check_settings! {
    /// `[checks.value_out_of_range]`.
    pub struct ValueOutOfRangeSettings {
        /// Excess beyond a limit, as a fraction of the limit span, up to which it is only a warning.
        warn_margin: f64 = 0.02,
    }
}

impl Check for ValueOutOfRange {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let margin = cx.settings.spec.checks.value_out_of_range.warn_margin;
        let declared = &cx.episode.declared;
        for column_ref in cx.columns() {
            let (stream, dim, name) = (column_ref.stream, column_ref.dim, column_ref.name);
            // roboqc.toml and --urdf first; else what the dataset declares itself. Either way
            // by the quantity the column's kind measures: a velocity meets velocity limits.
            let (low, high, from) = match cx.settings.limit_for(&column_ref) {
                Some((low, high)) => (low, high, String::new()),
                None => match column_ref
                    .kind
                    .limited_quantity()
                    .and_then(|quantity| declared.joint_limits.lookup(quantity, name))
                {
                    Some((low, high)) => (
                        low,
                        high,
                        format!(
                            " (limits declared by the dataset: {})",
                            declared
                                .joint_limits_source
                                .as_deref()
                                .unwrap_or("its metadata")
                        ),
                    ),
                    None => continue,
                },
            };
            let quantity = column_ref
                .kind
                .limited_quantity()
                .map_or("", |quantity| quantity.as_str());
            let column = column_ref.values();
            let outside: Vec<usize> = column
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite() && (**v < low || **v > high))
                .map(|(row, _)| row)
                .collect();
            let (Some(&first), Some(&last)) = (outside.first(), outside.last()) else {
                continue;
            };
            let excess = outside
                .iter()
                .map(|row| {
                    let v = column[*row];
                    if v < low { low - v } else { v - high }
                })
                .fold(0.0, f64::max);
            let span = high - low;
            let severity = if excess > margin * span {
                Severity::Fail
            } else {
                Severity::Warn
            };
            let middle = f64::midpoint(low, high);
            let worst =
                column
                    .iter()
                    .copied()
                    .filter(|v| v.is_finite())
                    .fold(f64::NAN, |acc, v| {
                        if acc.is_nan() || (v - middle).abs() > (acc - middle).abs() {
                            v
                        } else {
                            acc
                        }
                    });
            let what = if quantity.is_empty() {
                "limits".to_owned()
            } else {
                format!("{quantity} limits")
            };
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "{}[{dim}] ({name}) is outside its {what} [{low}, {high}]{from} in {} of {} rows (rows {first}–{last}; reaches {worst:.4}, {excess:.4} beyond)",
                        stream.name,
                        outside.len(),
                        column.len()
                    ),
                )
                .stream(format!("{}[{dim}]", stream.name))
                .measured(excess, Some(margin * span), stream.unit.as_deref().unwrap_or("unitless"))
                .range(frame_range(&stream.timestamps.nanos, first, last))
                .hint("check joint order and units (degrees vs radians) against the URDF and recalibrate; if the robot's real limits differ, correct [limits] in roboqc.toml"),
            );
        }
    }
}
