use crate::check::{Check, CheckInfo, CheckOutput, EpisodeContext, declare_check};
use crate::finding::{Finding, Severity};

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
            for dim in dims {
                let column = data.column(dim);
                let finite: Vec<f64> = column.into_iter().filter(|v| v.is_finite()).collect();
                if finite.is_empty() {
                    continue;
                }
                let low = finite.iter().copied().fold(f64::INFINITY, f64::min);
                let high = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let travel = high - low;
                let name = data.names().get(dim).map_or("?", String::as_str);
                let (required, basis) = match cx.settings.limit_for(&stream.name, dim, name) {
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
                    .measured(travel, Some(required), "travel")
                    .hint("likely a failed recording: check the gripper driver and that the right channel was recorded; re-record, or --ignore M002 if the task needs no grasp"),
                );
            }
        }
    }
}
