use std::collections::BTreeMap;

use crate::check::{Check, declare_check};
use crate::dataset::EpisodeSummary;
use crate::series::median;
use crate::settings::check_settings;
use crate::spec::Settings;
use roboqc_findings::score::Component;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Each episode's duration against its task's expected duration:
    /// `[tasks."<task>"] expected_duration_secs` in roboqc.toml, else the median duration of that
    /// task's episodes in the dataset (needs `min_episodes_for_median`, 3, of them). The ratio is
    /// also the score's duration component (the evaluation guide's "duration efficiency").
    ///
    /// **Why it matters.** Too short usually means the task was not completed (or the recording
    /// stopped early); too long means the operator struggled.
    ///
    /// **Thresholds.** `[checks.episode_duration_out_of_range]`: fail outside
    /// [`fail_below`, `fail_above`] = [0.5×, 3×] (the pipeline guide), warn outside
    /// [`warn_below`, `warn_above`] = [0.67×, 2×].
    ///
    /// **How to fix.** Review the episode: re-record a short one that did not finish the task;
    /// keep a long one only if the struggle is worth learning from (label it).
    pub struct EpisodeDurationOutOfRange {
        code: "M004",
        name: "episode_duration_out_of_range",
        category: Motion,
        summary: "duration outside [0.5×, 3×] of the task's expected duration",
        judges: [],
        scope: Dataset,
        settings: EpisodeDurationOutOfRangeSettings,
    }
}

check_settings! {
    /// `[checks.episode_duration_out_of_range]`: duration / expected duration.
    pub struct EpisodeDurationOutOfRangeSettings {
        /// Fail below this ratio (the pipeline guide: 0.5×).
        fail_below: f64 = 0.5,
        /// Fail above this ratio (the pipeline guide: 3×).
        fail_above: f64 = 3.0,
        /// Warn below this ratio.
        warn_below: f64 = 0.67,
        /// Warn above this ratio.
        warn_above: f64 = 2.0,
        /// Episodes of a task needed before its median serves as the expectation.
        min_episodes_for_median: u64 = 3,
    }
}

impl Check for EpisodeDurationOutOfRange {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn not_selected(&self, out: &mut CheckOutput) {
        out.unavailable(
            Component::Duration,
            "episode_duration_out_of_range is not selected",
        );
    }

    fn run_dataset(
        &self,
        summaries: &[EpisodeSummary],
        settings: &Settings,
        outputs: &mut [CheckOutput],
    ) {
        let thresholds = &settings.spec.checks.episode_duration_out_of_range;
        let mut by_task: BTreeMap<Option<&str>, Vec<f64>> = BTreeMap::new();
        for summary in summaries {
            if let Some(duration) = summary.duration_secs {
                by_task
                    .entry(summary.task.as_deref())
                    .or_default()
                    .push(duration);
            }
        }
        // One median per task, not one per episode.
        let medians: BTreeMap<Option<&str>, Option<f64>> = by_task
            .iter()
            .map(|(task, durations)| (*task, median(durations)))
            .collect();
        for (summary, out) in summaries.iter().zip(outputs.iter_mut()) {
            let Some(duration) = summary.duration_secs else {
                out.unavailable(Component::Duration, "the episode has no duration");
                continue;
            };
            let task = summary.task.as_deref();
            let configured = task
                .and_then(|t| settings.spec.tasks.get(t))
                .and_then(|t| t.expected_duration_secs);
            let (expected, basis) = if let Some(expected) = configured {
                (expected, "the expected duration in roboqc.toml".to_owned())
            } else {
                let durations = by_task.get(&task).map_or(&[][..], Vec::as_slice);
                if (durations.len() as u64) < thresholds.min_episodes_for_median {
                    out.unavailable(Component::Duration, "too few episodes of this task for a median, and no expected duration in roboqc.toml");
                    continue;
                }
                let Some(median) = medians.get(&task).copied().flatten() else {
                    continue;
                };
                (
                    median,
                    format!("the median of this task's {} episodes", durations.len()),
                )
            };
            if expected <= 0.0 {
                continue;
            }
            let ratio = duration / expected;
            out.metric("duration_ratio", ratio);
            // Score in log space, so 0.5× and 2× are equally far from 1.
            let distance = ratio.ln().abs();
            let warn = (1.0 / thresholds.warn_below)
                .ln()
                .min(thresholds.warn_above.ln());
            let fail = (1.0 / thresholds.fail_below)
                .ln()
                .min(thresholds.fail_above.ln());
            out.component(
                Component::Duration,
                crate::score::zone_score(distance, warn, fail),
            );
            let (severity, bound) = if ratio < thresholds.fail_below {
                (Severity::Fail, thresholds.fail_below)
            } else if ratio > thresholds.fail_above {
                (Severity::Fail, thresholds.fail_above)
            } else if ratio < thresholds.warn_below {
                (Severity::Warn, thresholds.warn_below)
            } else if ratio > thresholds.warn_above {
                (Severity::Warn, thresholds.warn_above)
            } else {
                continue;
            };
            let (word, hint) = if ratio < 1.0 {
                (
                    "short",
                    "too short usually means the task was not completed or the recording stopped early: review and re-record",
                )
            } else {
                (
                    "long",
                    "the operator struggled: review the episode; keep it only if the recovery is worth learning from",
                )
            };
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "episode is too {word}: {duration:.1} s is {ratio:.2}× {basis} ({expected:.1} s; limit {bound}×)"
                    ),
                )
                .measured(ratio, Some(bound), "ratio")
                .hint(hint),
            );
        }
    }
}
