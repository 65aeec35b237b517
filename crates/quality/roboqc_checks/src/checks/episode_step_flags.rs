use roboqc_model::{Episode, StreamData};

use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::frame_range;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** The RLDS step flags, read from the numeric streams named exactly
    /// `is_first`, `is_last` and `is_terminal` (one value per step, non-zero meaning true; the
    /// RLDS reader produces them from `steps/is_first|is_last|is_terminal`, and any reader that
    /// carries such flags can use the same names): `is_first` is true on step 0 and nowhere
    /// else, `is_last` is true on the final step and nowhere else, and `is_terminal` is true at
    /// most on the final step. Episodes without these streams are not judged.
    ///
    /// **Why it matters.** RLDS loaders and the `rlds` transformations cut and batch episodes by
    /// these flags: an `is_first` in the middle splits one demonstration into two, a missing
    /// `is_last` merges it with the next one (or marks it as cut short), and an early
    /// `is_terminal` tells value-based learners that the task ended where it did not.
    ///
    /// **Thresholds.** None: every misplaced or missing flag fails.
    ///
    /// **How to fix.** Regenerate the episode with the flags set by position (`is_first` =
    /// step 0, `is_last` = final step, `is_terminal` = final step of episodes that ended in a
    /// terminal state); if `is_last` is missing because the episode was cut, find where the rest
    /// went.
    pub struct EpisodeStepFlags {
        code: "I003",
        name: "episode_step_flags",
        category: Integrity,
        summary: "RLDS is_first / is_last / is_terminal on the right steps",
        judges: [],
        scope: Episode,
        settings: crate::settings::NoSettings,
    }
}

/// The flag stream `name` as booleans, when the episode has one numeric column of that name.
pub(crate) fn flag(episode: &Episode, name: &str) -> Option<Vec<bool>> {
    let stream = episode.stream(name)?;
    let StreamData::Numeric(data) = &stream.data else {
        return None;
    };
    (data.dims() == 1).then(|| data.values().iter().map(|v| *v != 0.0).collect())
}

/// `3, 5, 8` (at most `limit` entries, then `…`).
fn list(steps: &[usize], limit: usize) -> String {
    let mut text: Vec<String> = steps.iter().take(limit).map(ToString::to_string).collect();
    if steps.len() > limit {
        text.push("…".to_owned());
    }
    text.join(", ")
}

impl Check for EpisodeStepFlags {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let episode = cx.episode;
        for name in ["is_first", "is_last", "is_terminal"] {
            let Some(values) = flag(episode, name) else {
                continue;
            };
            let Some(last) = values.len().checked_sub(1) else {
                continue;
            };
            let expected = match name {
                "is_first" => 0,
                _ => last,
            };
            let set: Vec<usize> = values
                .iter()
                .enumerate()
                .filter(|(_, v)| **v)
                .map(|(i, _)| i)
                .collect();
            let misplaced: Vec<usize> = set.iter().copied().filter(|i| *i != expected).collect();
            let missing = name != "is_terminal" && !values.get(expected).copied().unwrap_or(false);
            let nanos = &episode
                .stream(name)
                .map(|s| s.timestamps.nanos.clone())
                .unwrap_or_default();
            if missing {
                let (what, hint) = if name == "is_first" {
                    (
                        "step 0",
                        "set is_first on step 0 only; a dataset writer that starts episodes mid-stream loses their beginning",
                    )
                } else {
                    (
                        "the final step",
                        "set is_last on the final step; if the episode was cut short, find the rest of it or drop the episode",
                    )
                };
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Fail,
                        format!(
                            "{name} is not set on {what} (step {expected} of {}){}",
                            values.len(),
                            if set.is_empty() {
                                format!(": {name} is never set")
                            } else {
                                format!(": it is set on step {}", list(&set, 5))
                            }
                        ),
                    )
                    .stream(name)
                    .measured(set.len() as f64, Some(1.0), "count")
                    .range(frame_range(nanos, expected, expected))
                    .hint(hint),
                );
            }
            if let (Some(&first), Some(&end)) = (misplaced.first(), misplaced.last()) {
                let rule = match name {
                    "is_first" => "only step 0",
                    "is_last" => "only the final step",
                    _ => "at most the final step",
                };
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Fail,
                        format!(
                            "{name} is set on step {} of {} ({rule} may carry it)",
                            list(&misplaced, 5),
                            values.len()
                        ),
                    )
                    .stream(name)
                    .measured(misplaced.len() as f64, Some(0.0), "count")
                    .range(frame_range(nanos, first, end))
                    .hint("the flags split or end the episode in the wrong place for every RLDS loader: regenerate them from the step positions"),
                );
            }
        }
    }
}
