use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{frame_range, steps};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** That each stream's timestamps never go backwards, and how often two
    /// consecutive samples carry the same timestamp.
    ///
    /// **Why it matters.** Backwards time breaks every nearest-timestamp lookup (sync, video frame
    /// decoding by time); repeated timestamps mean a frozen clock or a duplicated sample.
    ///
    /// **Thresholds.** Any backward step fails; repeated timestamps warn.
    ///
    /// **How to fix.** Backward steps usually come from mixing clocks (sim time and wall time,
    /// two hosts without NTP/PTP) or from writing samples out of order: sort by capture time or
    /// fix the clock source, then re-record.
    pub struct NonMonotonicTimestamps {
        code: "T004",
        name: "non_monotonic_timestamps",
        category: Timing,
        summary: "timestamps that go backwards or repeat",
        judges: [],
        scope: Episode,
        settings: crate::settings::NoSettings,
    }
}

impl Check for NonMonotonicTimestamps {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        for timeline in cx.timelines() {
            let nanos = &timeline.stream.timestamps.nanos;
            let steps = steps(nanos);
            let backwards: Vec<usize> = steps
                .iter()
                .enumerate()
                .filter(|(_, s)| **s < 0)
                .map(|(i, _)| i + 1)
                .collect();
            let repeated: Vec<usize> = steps
                .iter()
                .enumerate()
                .filter(|(_, s)| **s == 0)
                .map(|(i, _)| i + 1)
                .collect();
            if let (Some(&first), Some(&last)) = (backwards.first(), backwards.last()) {
                let worst = steps.iter().copied().min().unwrap_or(0);
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Fail,
                        format!(
                            "{} goes back in time {} times (first at row {first}; largest step back {:.1} ms)",
                            timeline.label(),
                            backwards.len(),
                            -worst as f64 / 1e6
                        ),
                    )
                    .stream(&timeline.stream.name)
                    .measured(backwards.len() as f64, Some(0.0), "count")
                    .range(frame_range(nanos, first, last))
                    .hint("samples were written out of order or two clocks were mixed (sim/wall time, unsynchronised hosts): fix the clock source, then re-record"),
                );
            }
            if let (Some(&first), Some(&last)) = (repeated.first(), repeated.last()) {
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Warn,
                        format!(
                            "{} repeats the previous timestamp {} times (first at row {first})",
                            timeline.label(),
                            repeated.len()
                        ),
                    )
                    .stream(&timeline.stream.name)
                    .measured(repeated.len() as f64, Some(0.0), "count")
                    .range(frame_range(nanos, first, last))
                    .hint("a frozen clock or a duplicated sample: check the driver's timestamping and drop exact duplicates"),
                );
            }
        }
    }
}
