use roboqc_model::{NANOS_PER_SEC, Stream, TimeProvenance};

use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{median, percentile};
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** For every stream with both a capture stamp (`header.stamp`) and a
    /// receipt time (ROS bag `log_time`) per sample, the latency `receipt − capture`: p50, p95
    /// and max, reported as info and judged on p95. A latency that is large (beyond
    /// `clock_offset_secs`) and near-constant (p5–p95 spread within `clock_spread_ms`, or within
    /// `clock_spread_fraction` of the offset, as when sim time drifts against wall time) is not
    /// latency but a clock offset — capture stamps in sim time recorded against wall time, or
    /// stamped by a host whose clock is not synchronised with the recorder's — and is reported
    /// as such, with the offset, instead of as a latency failure.
    ///
    /// **Why it matters.** Latency is the age of an observation when the policy would act on
    /// it; a p95 of hundreds of milliseconds means the recorded state lags what the robot did.
    /// A clock offset makes every cross-host sync judgement meaningless until the clocks are
    /// aligned, but is not itself lag.
    ///
    /// **Thresholds.** `[checks.stamp_latency]`: p95 above `warn_ms` (50 ms) warns, above
    /// `fail_ms` (200 ms) fails; `clock_offset_secs` (1 s), `clock_spread_ms` (50 ms) and
    /// `clock_spread_fraction` (0.1) decide what counts as a clock offset (reported at info).
    ///
    /// **How to fix.** High latency: lighten the driver's pipeline (compression, `QoS` depth,
    /// executor threads) or record on the sensor's host. A clock offset: synchronise the hosts
    /// (chrony / PTP), or record with `use_sim_time` consistently (`ros2 bag record
    /// --use-sim-time`) so capture and receipt share one clock.
    pub struct StampLatency {
        code: "T010",
        name: "stamp_latency",
        category: Timing,
        summary: "capture→receipt latency per stream (p50/p95/max); clock offsets told apart",
        judges: [],
        scope: Episode,
        settings: StampLatencySettings,
    }
}

check_settings! {
    /// `[checks.stamp_latency]`: capture→receipt latency, judged on its p95.
    pub struct StampLatencySettings {
        /// Warn above this p95, ms.
        warn_ms: f64 = 50.0,
        /// Fail above this p95, ms.
        fail_ms: f64 = 200.0,
        /// A median latency beyond this many seconds …
        clock_offset_secs: f64 = 1.0,
        /// … with a p5–p95 spread within this many ms is a clock offset, not latency …
        clock_spread_ms: f64 = 50.0,
        /// … and so is one whose spread is within this fraction of the offset (sim time drifting
        /// against wall time over a recording).
        clock_spread_fraction: f64 = 0.1,
    }
}

/// Offsets beyond this (about three years) mean one clock is Unix time and the other is not.
const EPOCH_SCALE_SECS: f64 = 1e8;

/// `receipt − capture` per sample in nanoseconds, for a stream that has both.
pub(crate) fn latencies(stream: &Stream) -> Option<Vec<i64>> {
    let timestamps = &stream.timestamps;
    let receipt = timestamps.receipt.as_ref()?;
    if matches!(
        timestamps.provenance,
        TimeProvenance::Nominal | TimeProvenance::Receipt
    ) || receipt.len() != timestamps.len()
        || receipt.is_empty()
    {
        return None;
    }
    Some(
        receipt
            .iter()
            .zip(&timestamps.nanos)
            .map(|(r, c)| r - c)
            .collect(),
    )
}

/// A near-constant offset between two clocks: its median and p5–p95 spread, when the median
/// exceeds `min_secs` and the spread is within `max_spread_ms` or within `max_spread_fraction`
/// of the median.
pub(crate) fn constant_offset(
    offsets_nanos: &[i64],
    min_secs: f64,
    max_spread_ms: f64,
    max_spread_fraction: f64,
) -> Option<(f64, f64)> {
    let secs: Vec<f64> = offsets_nanos
        .iter()
        .map(|o| *o as f64 / NANOS_PER_SEC)
        .collect();
    let offset = median(&secs)?;
    let spread_ms = (percentile(&secs, 0.95)? - percentile(&secs, 0.05)?) * 1e3;
    let near_constant =
        spread_ms <= max_spread_ms || spread_ms <= max_spread_fraction * offset.abs() * 1e3;
    (offset.abs() > min_secs && near_constant).then_some((offset, spread_ms))
}

/// How far `a`'s capture clock is ahead of `b`'s, in seconds, when the two clearly differ by
/// more than `min_secs`. With receipt times on both (one recorder clock), it is the difference
/// of their median latencies; without, the two streams must start and end about the same
/// amount apart (shifted copies of one time span), which is what an offset clock produces.
pub(crate) fn inter_stream_offset(a: &Stream, b: &Stream, min_secs: f64) -> Option<f64> {
    if let (Some(la), Some(lb)) = (latencies(a), latencies(b)) {
        let to_secs = |values: Vec<i64>| -> Vec<f64> {
            values.iter().map(|v| *v as f64 / NANOS_PER_SEC).collect()
        };
        let offset = median(&to_secs(lb))? - median(&to_secs(la))?;
        return (offset.abs() > min_secs).then_some(offset);
    }
    let bounds = |s: &Stream| {
        let nanos = &s.timestamps.nanos;
        Some((*nanos.iter().min()?, *nanos.iter().max()?))
    };
    let ((a_start, a_end), (b_start, b_end)) = (bounds(a)?, bounds(b)?);
    let start = (a_start - b_start) as f64 / NANOS_PER_SEC;
    let end = (a_end - b_end) as f64 / NANOS_PER_SEC;
    let consistent = start.signum() == end.signum()
        && start.abs() > min_secs
        && end.abs() > min_secs
        && (start - end).abs() <= 0.5 * start.abs().min(end.abs());
    consistent.then_some(0.5 * (start + end))
}

impl Check for StampLatency {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let thresholds = &cx.settings.spec.checks.stamp_latency;
        for timeline in cx.timelines() {
            let stream = timeline.stream;
            let Some(latency) = latencies(stream) else {
                continue;
            };
            let ms: Vec<f64> = latency.iter().map(|l| *l as f64 / 1e6).collect();
            let (Some(p50), Some(p95)) = (percentile(&ms, 0.5), percentile(&ms, 0.95)) else {
                continue;
            };
            let max = ms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            out.metric(format!("latency_ms_p50.{}", stream.name), p50);
            out.metric(format!("latency_ms_p95.{}", stream.name), p95);
            out.metric(format!("latency_ms_max.{}", stream.name), max);
            if let Some((offset, spread)) = constant_offset(
                &latency,
                thresholds.clock_offset_secs,
                thresholds.clock_spread_ms,
                thresholds.clock_spread_fraction,
            ) {
                out.metric(format!("clock_offset_secs.{}", stream.name), offset);
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Info,
                        format!(
                            "{}: receipt times are {offset:+.3} s from the capture stamps, near-constant (p5–p95 spread {spread:.1} ms): the capture and receipt clocks differ ({}); latency cannot be judged across clocks without clock alignment",
                            timeline.label(),
                            if offset.abs() > EPOCH_SCALE_SECS {
                                "one counts from 1970, the other from boot or simulation start"
                            } else {
                                "sim time vs wall clock, or an unsynchronised host"
                            }
                        ),
                    )
                    .stream(&stream.name)
                    .measured(offset, Some(thresholds.clock_offset_secs), "s")
                    .hint("synchronise the hosts (chrony / PTP), or record with use_sim_time consistently, so capture and receipt share one clock"),
                );
                continue;
            }
            let zone = Severity::zone(p95, thresholds.warn_ms, thresholds.fail_ms);
            let negative = ms.iter().filter(|l| **l < 0.0).count();
            let mut message = vec![format!(
                "{} capture→receipt latency p50 {p50:.1} ms, p95 {p95:.1} ms, max {max:.1} ms",
                timeline.label()
            )];
            if let Some((severity, crossed)) = zone {
                message.push(format!(
                    " (p95 above the {} limit of {crossed:.0} ms)",
                    severity.as_str()
                ));
            }
            if negative > 0 {
                message.push(format!(
                    "; {negative} samples were received before they were captured: the two clocks are not the same"
                ));
            }
            let message = message.concat();
            let severity = zone.map_or(Severity::Info, |(severity, _)| severity);
            let hint = match (zone, negative) {
                (None, 0) => "no action needed",
                (None, _) => {
                    "capture and receipt are stamped by different clocks: synchronise them (chrony / PTP)"
                }
                _ => {
                    "the samples reached the recorder late: lighten the driver's pipeline (compression, QoS depth, executor threads) or record on the sensor's host"
                }
            };
            out.push(
                Finding::new(&Self::INFO, severity, message)
                    .stream(&stream.name)
                    .measured(p95, Some(zone.map_or(thresholds.warn_ms, |(_, t)| t)), "ms")
                    .hint(hint),
            );
        }
    }
}
