use crate::check::{Check, CheckInfo, CheckOutput, EpisodeContext, declare_check};
use crate::finding::{Finding, Severity};
use crate::series::frame_range;
use crate::spec::limit_by_joint_name;

declare_check! {
    /// **What it checks.** Every numeric column that has limits (from `[limits]` in roboqc.toml,
    /// by column name or `stream[i]`, or from the URDF given with `--urdf` / `[dataset] urdf`,
    /// matched by joint name, with LeRobot's `.pos` suffix ignored, or, when neither names a
    /// column, from a URDF the dataset carries itself, such as a ROS bag's `/robot_description`)
    /// against them.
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
    }
}

impl Check for ValueOutOfRange {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let margin = cx.settings.spec.checks.value_out_of_range.warn_margin;
        for (stream, data) in cx.episode.numeric_streams() {
            for (dim, name) in data.names().iter().enumerate() {
                // roboqc.toml and --urdf first; else what the dataset declares itself.
                let declared = &cx.episode.declared;
                let (low, high, from) = match cx.settings.limit_for(&stream.name, dim, name) {
                    Some((low, high)) => (low, high, String::new()),
                    None => match limit_by_joint_name(&declared.joint_limits.position, name) {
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
                let column = data.column(dim);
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
                let worst =
                    column
                        .iter()
                        .copied()
                        .filter(|v| v.is_finite())
                        .fold(f64::NAN, |acc, v| {
                            if acc.is_nan()
                                || (v - f64::midpoint(low, high)).abs()
                                    > (acc - f64::midpoint(low, high)).abs()
                            {
                                v
                            } else {
                                acc
                            }
                        });
                out.push(
                    Finding::new(
                        &Self::INFO,
                        severity,
                        format!(
                            "{}[{dim}] ({name}) is outside its limits [{low}, {high}]{from} in {} of {} rows (rows {first}–{last}; reaches {worst:.4}, {excess:.4} beyond)",
                            stream.name,
                            outside.len(),
                            column.len()
                        ),
                    )
                    .stream(format!("{}[{dim}]", stream.name))
                    .measured(excess, Some(margin * span), "excess")
                    .range(frame_range(&stream.timestamps.nanos, first, last))
                    .hint("check joint order and units (degrees vs radians) against the URDF and recalibrate; if the robot's real limits differ, correct [limits] in roboqc.toml"),
                );
            }
        }
    }
}
