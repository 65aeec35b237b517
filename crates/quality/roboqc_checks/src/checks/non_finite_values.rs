use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::frame_range;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** NaN and ±Inf in every column of every numeric stream, with the first
    /// and last row where they occur.
    ///
    /// **Why it matters.** One NaN in an action poisons normalisation statistics and every
    /// gradient step that touches it.
    ///
    /// **Thresholds.** Any non-finite value fails.
    ///
    /// **How to fix.** A sensor or driver returned no reading (disconnected encoder, IK failure);
    /// discard and re-collect the episode. Do not interpolate over NaNs in actions.
    pub struct NonFiniteValues {
        code: "V001",
        name: "non_finite_values",
        category: Values,
        summary: "NaN or Inf in any numeric channel",
        judges: [JointPosition, JointVelocity, JointEffort, GripperPosition, GripperCommand, EePosition, EeOrientation, AbsoluteAction, DeltaAction, ForceTorque, Other],
        scope: Episode,
        settings: crate::settings::NoSettings,
    }
}

impl Check for NonFiniteValues {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        for (stream, data) in cx.episode.numeric_streams() {
            // Nearly every stream is all finite, and then the per-column walks below are not
            // needed. The shared column measurements (made once per episode, see
            // `NumericMeasures`) say so: every column counts all its rows as finite.
            let rows = data.rows() as u64;
            if cx
                .numeric
                .finite_columns(data)
                .iter()
                .all(|column| column.count == rows)
            {
                continue;
            }
            let dims = data.dims();
            for (dim, name) in data.names().iter().enumerate() {
                let mut count = 0usize;
                let mut nan = 0usize;
                let (mut first, mut last) = (usize::MAX, 0);
                for (row, value) in data.values().iter().skip(dim).step_by(dims).enumerate() {
                    if !value.is_finite() {
                        count += 1;
                        nan += usize::from(value.is_nan());
                        first = first.min(row);
                        last = row;
                    }
                }
                if count == 0 {
                    continue;
                }
                let what = match (nan, count - nan) {
                    (_, 0) => "NaN".to_owned(),
                    (0, _) => "Inf".to_owned(),
                    (n, i) => format!("NaN ({n}) / Inf ({i})"),
                };
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Fail,
                        format!(
                            "{}[{dim}] ({name}) has {count} {what} values of {} (first at row {first}, last at row {last})",
                            stream.name,
                            data.rows()
                        ),
                    )
                    .stream(format!("{}[{dim}]", stream.name))
                    .measured(count as f64, Some(0.0), "count")
                    .range(frame_range(&stream.timestamps.nanos, first, last))
                    .hint("a sensor or driver returned no reading (disconnected encoder, IK failure): discard and re-collect this episode"),
                );
            }
        }
    }
}
