use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::FiniteColumn;
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** That every gripper channel moves during the episode: its travel
    /// (max − min) must exceed `min_travel_fraction` of its limit span when limits are known,
    /// else `min_travel` in its own units. Gripper channels come from the format's conventions
    /// (a column named `gripper`, robomimic `robot0_gripper_qpos`, ALOHA `qpos[6]`/`qpos[13]`) or from
    /// `[streams] gripper` in roboqc.toml. Episodes with no gripper identified get an info finding.
    ///
    /// **Why it matters.** The pipeline guide: a manipulation episode where the gripper never
    /// opens or closes is likely a failed recording, not a demonstration.
    ///
    /// **Thresholds.** `[checks.gripper_never_actuated]` `min_travel_fraction` (5%) /
    /// `min_travel` (0.005). Fails when not met.
    ///
    /// **How to fix.** Check that the gripper was recorded (the right topic or column, a
    /// connected gripper driver); if the task needs no grasp, `--ignore M002`.
    pub struct GripperNeverActuated {
        code: "M002",
        name: "gripper_never_actuated",
        category: Motion,
        summary: "the gripper never opens or closes",
        judges: [],
        scope: Episode,
        settings: GripperNeverActuatedSettings,
    }
}

check_settings! {
    /// `[checks.gripper_never_actuated]`.
    pub struct GripperNeverActuatedSettings {
        /// Minimum travel, as a fraction of the channel's limit span (when limits are known).
        min_travel_fraction: f64 = 0.05,
        /// Minimum travel in the channel's own units (when no limits are known).
        min_travel: f64 = 0.005,
    }
}

impl Check for GripperNeverActuated {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let thresholds = &cx.settings.spec.checks.gripper_never_actuated;
        let episode = cx.episode;
        if episode.roles.grippers.is_empty() {
            out.push(
                Finding::new(
                    &Self::INFO,
                    Severity::Info,
                    "no gripper channel identified, so gripper actuation was not checked",
                )
                .hint(
                    "name it in roboqc.toml, e.g. [streams] gripper = [\"observation.state[6]\"]",
                ),
            );
            return;
        }
        for gripper in &episode.roles.grippers {
            let Some((stream, data, dims)) = episode.resolve(gripper) else {
                continue; // unreadable_episode / metadata_mismatch report absent streams
            };
            let measured = cx.numeric.finite_columns(data);
            for dim in dims {
                let Some((low, high)) = measured_extremes(measured.get(dim))
                    .or_else(|| finite_extremes(data.values(), data.dims(), dim))
                else {
                    continue;
                };
                let travel = high - low;
                let name = data.names().get(dim).map_or("?", String::as_str);
                // The role says this column is a gripper, whatever kind the reader gave it.
                let kind = match data.kind(dim) {
                    roboqc_model::ColumnKind::Other => roboqc_model::ColumnKind::GripperPosition,
                    kind => kind,
                };
                let (required, basis) = match cx.settings.limit_of(&stream.name, dim, name, kind) {
                    Some((l, h)) => (
                        thresholds.min_travel_fraction * (h - l),
                        format!(
                            "{:.0}% of its limit span",
                            thresholds.min_travel_fraction * 100.0
                        ),
                    ),
                    None => (thresholds.min_travel, "the minimum travel".to_owned()),
                };
                out.metric(format!("gripper_travel.{}[{dim}]", stream.name), travel);
                if travel >= required {
                    continue;
                }
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Fail,
                        format!(
                            "gripper {}[{dim}] ({name}) never actuated: it moves {travel:.4} over the episode (between {low:.4} and {high:.4}), less than {basis} ({required:.4})",
                            stream.name
                        ),
                    )
                    .stream(format!("{}[{dim}]", stream.name))
                    .measured(
                        travel,
                        Some(required),
                        stream.unit.as_deref().unwrap_or("unitless"),
                    )
                    .hint("likely a failed recording: check the gripper driver and that the right channel was recorded; re-record, or --ignore M002 if the task needs no grasp"),
                );
            }
        }
    }
}

/// The column's finite extremes from the episode's shared measurement, when they are exactly
/// what [`finite_extremes`] finds: some value is finite and neither extreme is a zero. (Both
/// take the smallest and largest finite value, but `f64::min` and `f64::max` may return
/// either zero of a tie between `-0.0` and `0.0`, and the sign shows in the message.) `None`
/// sends the caller to [`finite_extremes`].
fn measured_extremes(column: Option<&FiniteColumn>) -> Option<(f64, f64)> {
    column
        .filter(|column| column.count > 0 && column.min != 0.0 && column.max != 0.0)
        .map(|column| (column.min, column.max))
}

/// The smallest and largest finite value of column `dim` of row-major `[rows, dims]` values
/// (`None` when it has none), folded with `f64::min`/`f64::max` in row order, straight from
/// the rows: no copy of the column, no vector of its finite values.
fn finite_extremes(values: &[f64], dims: usize, dim: usize) -> Option<(f64, f64)> {
    if dim >= dims {
        return None;
    }
    let finite = values
        .chunks_exact(dims)
        .map(|row| row[dim])
        .filter(|v| v.is_finite());
    let (count, low, high) = finite.fold(
        (0_usize, f64::INFINITY, f64::NEG_INFINITY),
        |(count, low, high), v| (count + 1, low.min(v), high.max(v)),
    );
    (count > 0).then_some((low, high))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finite_extremes_skip_non_finite_values() {
        let values = [
            1.0,
            f64::NAN,
            -2.0,
            f64::INFINITY,
            0.5,
            3.0,
            f64::NEG_INFINITY,
            -7.0,
        ];
        assert_eq!(finite_extremes(&values, 2, 0), Some((-2.0, 1.0)));
        assert_eq!(finite_extremes(&values, 2, 1), Some((-7.0, 3.0)));
        assert_eq!(finite_extremes(&values, 1, 0), Some((-7.0, 3.0)));
        assert_eq!(finite_extremes(&[f64::NAN, f64::INFINITY], 1, 0), None);
        assert_eq!(finite_extremes(&[], 3, 1), None);
        assert_eq!(finite_extremes(&[4.0], 1, 0), Some((4.0, 4.0)));
        assert_eq!(finite_extremes(&values, 2, 2), None);
    }

    #[test]
    fn measured_extremes_equal_finite_extremes_or_defer_to_them() {
        let bits = |extremes: Option<(f64, f64)>| extremes.map(|(l, h)| (l.to_bits(), h.to_bits()));
        let columns: [&[f64]; 7] = [
            &[1.0, f64::NAN, -2.0, f64::INFINITY, 0.5],
            &[4.0],
            &[f64::NAN, f64::NEG_INFINITY],
            &[],
            &[-0.0, 0.0, 3.0],
            &[0.0, -0.0, -1.0],
            &[2.0, 2.0, -7.5, f64::MAX],
        ];
        for column in columns {
            let measured = crate::series::finite_columns(column, 1, &[0]);
            let direct = finite_extremes(column, 1, 0);
            match measured_extremes(measured.first()) {
                Some(extremes) => assert_eq!(bits(Some(extremes)), bits(direct), "{column:?}"),
                // Deferred: no finite value, or a zero extreme whose sign could differ.
                None => assert!(
                    direct.is_none_or(|(l, h)| l == 0.0 || h == 0.0),
                    "{column:?}"
                ),
            }
        }
        assert_eq!(measured_extremes(None), None);
    }
}
