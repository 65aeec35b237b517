use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{frame_range, steps};
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Streams that keep receipt times (ROS bag `log_time`) beside their
    /// capture stamps: receipt times that go backwards in the order the samples are stored.
    /// (Streams whose only timestamps are receipt times are checked by
    /// `non_monotonic_timestamps`.)
    ///
    /// **Why it matters.** The recorder writes receipt times from one clock in arrival order;
    /// when they go backwards the host clock jumped (NTP step, suspend/resume, a VM migration)
    /// or the bag was merged or rewritten out of order, and every time-based tool (playback,
    /// `ros2 bag` filters, the latency measurement here) sees the wrong order.
    ///
    /// **Thresholds.** `[checks.out_of_order_receipt]`: any backward step warns; backward steps
    /// in more than `fail_fraction` (1%) of the samples fail.
    ///
    /// **How to fix.** Keep the recording host's clock monotonic (slew instead of step:
    /// chrony `makestep` only at boot), and sort merged bags by log time
    /// (`ros2 bag convert`, `mcap sort`).
    pub struct OutOfOrderReceipt {
        code: "T009",
        name: "out_of_order_receipt",
        category: Timing,
        summary: "receipt (log) times that go backwards",
        judges: [],
        scope: Episode,
        settings: OutOfOrderReceiptSettings,
    }
}

check_settings! {
    /// `[checks.out_of_order_receipt]`.
    pub struct OutOfOrderReceiptSettings {
        /// Fail when receipt times go backwards in more than this fraction of the samples.
        fail_fraction: f64 = 0.01,
    }
}

impl Check for OutOfOrderReceipt {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let thresholds = &cx.settings.spec.checks.out_of_order_receipt;
        for timeline in cx.timelines() {
            let stream = timeline.stream;
            let Some(receipt) = &stream.timestamps.receipt else {
                continue;
            };
            let steps = steps(receipt);
            let backwards: Vec<usize> = steps
                .iter()
                .enumerate()
                .filter(|(_, s)| **s < 0)
                .map(|(i, _)| i + 1)
                .collect();
            let (Some(&first), Some(&last)) = (backwards.first(), backwards.last()) else {
                continue;
            };
            let fraction = backwards.len() as f64 / receipt.len().max(1) as f64;
            let severity = if fraction > thresholds.fail_fraction {
                Severity::Fail
            } else {
                Severity::Warn
            };
            let worst = steps.iter().copied().min().unwrap_or(0);
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "{}: receipt times go backwards {} times in {} samples (first at sample {first}; largest step back {:.1} ms)",
                        timeline.label(),
                        backwards.len(),
                        receipt.len(),
                        -worst as f64 / 1e6
                    ),
                )
                .stream(&stream.name)
                .measured(fraction, Some(thresholds.fail_fraction), "ratio")
                .range(frame_range(receipt, first, last))
                .hint("the recording host's clock jumped or the bag was merged out of order: keep the clock monotonic (slew, do not step) and sort the bag by log time"),
            );
        }
    }
}
