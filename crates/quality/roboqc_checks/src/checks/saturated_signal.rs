use roboqc_model::{ColumnKind, NANOS_PER_SEC};

use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{frame_range, runs};
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Runs where a column sits flat at the edge of its valid range for longer
    /// than a set time: at a known limit of the quantity its kind measures (from `[limits]` or the
    /// URDF, as for `value_out_of_range`), or, for force/torque columns without limits, exactly
    /// constant at the column's own extreme (a saturated sensor repeats its maximum reading).
    /// Other columns need limits: a teleoperated arm that holds still at the far end of its
    /// motion is not clipping, so observed extremes alone would raise false alarms. Gripper
    /// columns are not judged: a gripper resting fully open or fully closed is what grippers do.
    ///
    /// **Why it matters.** Action clipping is the evaluation guide's second most damaging defect:
    /// flat regions teach the policy to stop at the workspace boundary. A saturated force sensor
    /// reports its maximum, not the force.
    ///
    /// **Thresholds.** `[checks.saturated_signal]`: flat within `tolerance` (0.1% of the span)
    /// of the edge for longer than `warn_secs` (0.5 s) warns, longer than `fail_secs` (2 s) fails.
    ///
    /// **How to fix.** Keep the teleoperated arm away from its joint limits (re-plan the task
    /// layout), or raise the command limits if they are a software clamp; for force sensors use a
    /// larger range.
    pub struct SaturatedSignal {
        code: "V003",
        name: "saturated_signal",
        category: Values,
        summary: "flat at the range edge (clipping, force saturation)",
        judges: [JointPosition, JointVelocity, JointEffort, EePosition, EeOrientation, AbsoluteAction, DeltaAction, ForceTorque, Other],
        scope: Episode,
        settings: SaturatedSignalSettings,
    }
}

check_settings! {
    /// `[checks.saturated_signal]`: flat at the edge of the valid range.
    pub struct SaturatedSignalSettings {
        /// Warn when flat at a limit for longer than this, seconds.
        warn_secs: f64 = 0.5,
        /// Fail when longer than this, seconds.
        fail_secs: f64 = 2.0,
        /// Distance to the edge that still counts as "at" it, as a fraction of the span.
        tolerance: f64 = 0.001,
    }
}

impl Check for SaturatedSignal {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let thresholds = &cx.settings.spec.checks.saturated_signal;
        for column_ref in cx.columns() {
            let (stream, dim, name) = (column_ref.stream, column_ref.dim, column_ref.name);
            let nanos = &stream.timestamps.nanos;
            {
                let self_limited = column_ref.kind == ColumnKind::ForceTorque;
                let limits = cx.settings.limit_for(&column_ref);
                if limits.is_none() && !self_limited {
                    continue; // nothing to be flat at: no copy of the column needed
                }
                let column = column_ref.values();
                let (low, high, source) = match limits {
                    Some((low, high)) => (low, high, "limit"),
                    None if self_limited => {
                        let finite = column.iter().copied().filter(|v| v.is_finite());
                        let low = finite.clone().fold(f64::INFINITY, f64::min);
                        let high = finite.fold(f64::NEG_INFINITY, f64::max);
                        if high <= low {
                            continue; // constant column: idle or never actuated, not clipping
                        }
                        (low, high, "observed extreme")
                    }
                    None => continue,
                };
                // Observed extremes count only when exactly repeated (see the doc above).
                let tolerance = if limits.is_some() {
                    thresholds.tolerance * (high - low)
                } else {
                    0.0
                };
                for (edge, edge_name) in [(low, "lower"), (high, "upper")] {
                    let at_edge = |i: usize| {
                        let v = column[i];
                        if edge_name == "lower" {
                            v <= edge + tolerance
                        } else {
                            v >= edge - tolerance
                        }
                    };
                    // Most columns never touch their limits: one test per value, and no run
                    // bookkeeping, finds that.
                    if !(0..column.len()).any(at_edge) {
                        continue;
                    }
                    for (start, end) in runs(column.len(), at_edge) {
                        let (Some(t0), Some(t1)) = (nanos.get(start), nanos.get(end)) else {
                            continue;
                        };
                        let secs = (t1 - t0) as f64 / NANOS_PER_SEC;
                        let Some((severity, crossed)) =
                            Severity::zone(secs, thresholds.warn_secs, thresholds.fail_secs)
                        else {
                            continue;
                        };
                        out.push(
                            Finding::new(
                                &Self::INFO,
                                severity,
                                format!(
                                    "{}[{dim}] ({name}) stays flat at its {edge_name} {source} {edge:.4} for {secs:.2} s (rows {start}–{end})",
                                    stream.name
                                ),
                            )
                            .stream(format!("{}[{dim}]", stream.name))
                            .measured(secs, Some(crossed), "s")
                            .range(frame_range(nanos, start, end))
                            .hint("the signal is clipped: keep the arm away from its joint limits (re-plan the layout), raise a software command clamp, or use a sensor with a larger range"),
                        );
                    }
                }
            }
        }
    }
}
