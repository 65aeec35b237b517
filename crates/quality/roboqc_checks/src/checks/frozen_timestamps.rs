use roboqc_model::{NANOS_PER_SEC, TimeProvenance};

use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{frame_range, runs};
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Streams that keep a receipt time (ROS bag `log_time`) beside their
    /// capture stamps (`header.stamp`): runs of consecutive samples whose capture stamp does not
    /// advance while their receipt time does. A run of two is a duplicated stamp; a longer run
    /// is a frozen clock. Streams sharing one timeline are checked once. Streams without
    /// receipt times are left to `non_monotonic_timestamps`,
    /// which reports repeated timestamps of any stream.
    ///
    /// **Why it matters.** A driver that republishes its last message, or stamps with a clock
    /// that stopped (a camera whose hardware clock hung, a node stamping with a cached time),
    /// makes new data look old or old data look new: nearest-stamp sync then pairs actions with
    /// the wrong frames, and the latency and rate of the topic are meaningless.
    ///
    /// **Thresholds.** `[checks.frozen_timestamps]`: a run of `fail_run` (3) or more samples
    /// with one stamp fails; duplicated stamps (runs of 2) warn.
    ///
    /// **How to fix.** Check the driver's timestamping (hardware clock, `use_sim_time` with no
    /// `/clock` publisher), and drop republished duplicates before training.
    pub struct FrozenTimestamps {
        code: "T008",
        name: "frozen_timestamps",
        category: Timing,
        summary: "capture stamps that stop advancing while receipt times advance",
        judges: [],
        scope: Episode,
        settings: FrozenTimestampsSettings,
    }
}

check_settings! {
    /// `[checks.frozen_timestamps]`.
    pub struct FrozenTimestampsSettings {
        /// This many consecutive samples with one capture stamp (while receipt advances) fail.
        fail_run: usize = 3,
    }
}

impl Check for FrozenTimestamps {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let fail_run = cx.settings.spec.checks.frozen_timestamps.fail_run.max(2);
        for timeline in cx.timelines() {
            let stream = timeline.stream;
            let timestamps = &stream.timestamps;
            let Some(receipt) = &timestamps.receipt else {
                continue;
            };
            if timestamps.provenance == TimeProvenance::Nominal || receipt.len() != timestamps.len()
            {
                continue;
            }
            let capture = &timestamps.nanos;
            // Step i (between samples i and i+1) is frozen when the stamp repeats and the
            // receipt advances.
            let frozen = |i: usize| match (
                capture.get(i),
                capture.get(i + 1),
                receipt.get(i),
                receipt.get(i + 1),
            ) {
                (Some(a), Some(b), Some(ra), Some(rb)) => a == b && rb > ra,
                _ => false,
            };
            let found = runs(capture.len().saturating_sub(1), frozen);
            let Some(&(start, end)) = found.iter().max_by_key(|(s, e)| (e - s, usize::MAX - s))
            else {
                continue;
            };
            let samples = end - start + 2;
            let duplicated = found.iter().filter(|(s, e)| s == e).count();
            let severity = if samples >= fail_run {
                Severity::Fail
            } else {
                Severity::Warn
            };
            let advanced_ms = receipt
                .get(end + 1)
                .zip(receipt.get(start))
                .map_or(0.0, |(b, a)| (b - a) as f64 / 1e6);
            let stamp_secs = capture
                .get(start)
                .zip(capture.first())
                .map_or(0.0, |(t, origin)| (t - origin) as f64 / NANOS_PER_SEC);
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "{}: capture stamps stop advancing {} times ({duplicated} duplicated stamps); longest: {samples} samples stamped {stamp_secs:.3} s while their receipt time advanced {advanced_ms:.1} ms",
                        timeline.label(),
                        found.len()
                    ),
                )
                .stream(&stream.name)
                .measured(samples as f64, Some(fail_run as f64), "count")
                .range(frame_range(capture, start, end + 1))
                .hint("the driver republished old messages or stamped with a stopped clock (hardware clock, use_sim_time without /clock): fix its timestamping and drop the duplicates"),
            );
        }
    }
}
