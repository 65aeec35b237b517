use roboqc_model::NANOS_PER_SEC;

use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{frame_range, is_sorted, median, percentile, steps};
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** How far measured timestamps stray from the stream's nominal grid
    /// (`1 / fps`): jitter (each sample's distance to its nearest grid point, after removing the
    /// median offset, so a constant offset is not jitter) and gaps (steps longer than
    /// `gap_periods` periods). Nominal timestamps carry no timing and are skipped.
    ///
    /// **Why it matters.** Jitter and gaps mean samples were not taken when the dataset claims;
    /// a policy trained on them sees uneven time steps.
    ///
    /// **Thresholds.** `[checks.irregular_timestamps]`: jitter warns above `jitter_warn` (0.25)
    /// of a period and fails above `jitter_fail` (0.5); any gap warns, and gaps totalling more
    /// than `gap_fail_fraction` (2%) of the episode fail.
    ///
    /// **How to fix.** Jitter: timestamp at capture (driver/hardware stamps) rather than on
    /// receipt, and reduce recorder load. Gaps: find the stall (disk, USB, a blocking callback)
    /// and re-record.
    pub struct IrregularTimestamps {
        code: "T005",
        name: "irregular_timestamps",
        category: Timing,
        summary: "jitter and gaps against the nominal fps grid",
        judges: [],
        scope: Episode,
        settings: IrregularTimestampsSettings,
    }
}

check_settings! {
    /// `[checks.irregular_timestamps]`.
    pub struct IrregularTimestampsSettings {
        /// Warn when the largest deviation from the sample grid exceeds this fraction of a period.
        jitter_warn: f64 = 0.25,
        /// Fail above this fraction of a period.
        jitter_fail: f64 = 0.5,
        /// A step longer than this many periods is a gap.
        gap_periods: f64 = 1.5,
        /// Fail when gaps add up to more than this fraction of the episode.
        gap_fail_fraction: f64 = 0.02,
    }
}

impl Check for IrregularTimestamps {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    #[expect(
        clippy::too_many_lines,
        reason = "one pass per timeline: jitter, then gaps"
    )]
    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let thresholds = &cx.settings.spec.checks.irregular_timestamps;
        for timeline in cx.timelines() {
            let stream = timeline.stream;
            let nanos = &stream.timestamps.nanos;
            if !stream.timestamps.provenance.is_measured() || nanos.len() < 3 || !is_sorted(nanos) {
                continue; // non_monotonic_timestamps reports unsorted streams
            }
            let Some(rate) = cx.rate_hz(stream) else {
                continue;
            };
            let period = NANOS_PER_SEC / rate;
            let origin = nanos[0];
            // Distance of each sample to its nearest grid point, then remove the median offset.
            let residuals: Vec<f64> = nanos
                .iter()
                .map(|t| {
                    let elapsed = (t - origin) as f64;
                    elapsed - (elapsed / period).round() * period
                })
                .collect();
            let offset = median(&residuals).unwrap_or(0.0);
            let jitter: Vec<f64> = residuals
                .iter()
                .map(|r| {
                    let centred = r - offset;
                    // Wrap into [-period/2, period/2]: removing the offset can push a sample over.
                    centred - (centred / period).round() * period
                })
                .map(f64::abs)
                .collect();
            // The wrap above caps each residual at half a period, so a sample more than half a
            // period off lands on its neighbour's grid point. Two consecutive samples on the same
            // grid point reveal it: one of them is off by at least `period - step`. (Repeated
            // timestamps are non_monotonic_timestamps' finding.)
            let slot = |t: i64| (((t - origin) as f64 - offset) / period).round();
            let collisions: Vec<(usize, f64)> = nanos
                .windows(2)
                .enumerate()
                .filter(|(_, pair)| {
                    pair[1] > pair[0] && slot(pair[0]).total_cmp(&slot(pair[1])).is_eq()
                })
                .map(|(i, pair)| (i + 1, period - (pair[1] - pair[0]) as f64))
                .collect();
            let mut jitter = jitter;
            for (row, off) in collisions {
                if let Some(j) = jitter.get_mut(row) {
                    *j = j.max(off);
                }
            }
            let max_jitter = jitter.iter().copied().fold(0.0, f64::max);
            let p95_jitter = percentile(&jitter, 0.95).unwrap_or(0.0);
            let max_fraction = max_jitter / period;
            out.metric(format!("jitter_ms_p95.{}", stream.name), p95_jitter / 1e6);
            let label = timeline.label();
            if let Some((severity, crossed)) =
                Severity::zone(max_fraction, thresholds.jitter_warn, thresholds.jitter_fail)
            {
                let worst = jitter
                    .iter()
                    .position(|j| j.total_cmp(&max_jitter).is_eq())
                    .unwrap_or(0);
                out.push(
                    Finding::new(
                        &Self::INFO,
                        severity,
                        format!(
                            "{label} timestamps jitter up to {:.1} ms ({:.0}% of the {:.1} ms period at {rate:.2} Hz; p95 {:.1} ms), worst at row {worst}",
                            max_jitter / 1e6,
                            max_fraction * 100.0,
                            period / 1e6,
                            p95_jitter / 1e6
                        ),
                    )
                    .stream(&stream.name)
                    .measured(max_fraction, Some(crossed), "period fraction")
                    .range(frame_range(nanos, worst, worst))
                    .hint("timestamp at capture (driver or hardware stamps) instead of on receipt, and reduce load on the recording machine"),
                );
            }
            let steps = steps(nanos);
            let gap_limit = period * thresholds.gap_periods;
            let gaps: Vec<(usize, i64)> = steps
                .iter()
                .enumerate()
                .filter(|(_, s)| **s as f64 > gap_limit)
                .map(|(i, s)| (i, *s))
                .collect();
            if gaps.is_empty() {
                continue;
            }
            let lost: f64 = gaps.iter().map(|(_, s)| *s as f64 - period).sum();
            let span = (nanos[nanos.len() - 1] - origin) as f64;
            let lost_fraction = if span > 0.0 { lost / span } else { 0.0 };
            let (longest_row, longest) = gaps
                .iter()
                .copied()
                .max_by_key(|(_, s)| *s)
                .unwrap_or((0, 0));
            let severity = if lost_fraction > thresholds.gap_fail_fraction {
                Severity::Fail
            } else {
                Severity::Warn
            };
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "{label} has {} gaps longer than {:.1} periods (longest {:.1} ms after row {longest_row}, at {:.2} s); {:.1}% of the episode is missing",
                        gaps.len(),
                        thresholds.gap_periods,
                        longest as f64 / 1e6,
                        (nanos[longest_row] - origin) as f64 / NANOS_PER_SEC,
                        lost_fraction * 100.0
                    ),
                )
                .stream(&stream.name)
                .measured(lost_fraction, Some(thresholds.gap_fail_fraction), "ratio")
                .range(frame_range(nanos, longest_row, longest_row + 1))
                .hint("the recorder stalled: check disk throughput, USB bandwidth and blocking callbacks; re-record if the gap falls in the task's critical phase"),
            );
        }
    }
}
