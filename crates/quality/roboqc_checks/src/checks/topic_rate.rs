use roboqc_model::NANOS_PER_SEC;

use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{frame_range, is_sorted, median, steps};
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** For every stream (ROS topic) whose timestamps are measured, the
    /// effective rate — samples per second over its span — against the expected rate: the
    /// stream's entry in `[rates]` of `roboqc.toml` (`"/camera/image_raw" = 30.0`), else the
    /// stream's own median sample period. Steps longer than `gap_periods` expected periods are
    /// gaps, listed with their times. Streams sharing one timeline are checked once; nominal
    /// timestamps carry no timing and are skipped, as are streams whose times go backwards
    /// (`non_monotonic_timestamps` reports those).
    ///
    /// **Why it matters.** A topic that runs slower than configured (a driver at 15 Hz instead
    /// of 30 Hz, a throttled bridge) or stalls for a while silently starves the policy of
    /// observations; models trained at one rate and deployed at another degrade.
    ///
    /// **Thresholds.** `[checks.topic_rate]`: the effective rate deviating from the expected one
    /// by more than `warn_fraction` (5%) warns, by more than `fail_fraction` (20%) fails; any gap
    /// longer than `gap_periods` (1.5) periods warns; at most `max_listed_gaps` (5) are listed.
    /// Only a rate configured in `[rates]` can fail: a stream's own median is a guess at its
    /// nominal rate, wrong for event-driven topics (teleop commands, AMCL poses), so against it
    /// the check warns at most.
    ///
    /// **How to fix.** Check the driver's configured rate and the recorder's CPU, disk and
    /// network load (`QoS` depth, dropped messages in `ros2 bag record` output); set the
    /// expected rate in `[rates]` when the median is not what the topic should run at.
    pub struct TopicRate {
        code: "T007",
        name: "topic_rate",
        category: Timing,
        summary: "effective rate per stream vs expected, gaps with their times",
        judges: [],
        scope: Episode,
        settings: TopicRateSettings,
    }
}

check_settings! {
    /// `[checks.topic_rate]`: effective rate per stream vs `[rates]` or its median period.
    pub struct TopicRateSettings {
        /// Warn when the effective rate deviates by more than this fraction.
        warn_fraction: f64 = 0.05,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.2,
        /// A step longer than this many expected periods is a gap.
        gap_periods: f64 = 1.5,
        /// Gaps listed with their times in a finding.
        max_listed_gaps: usize = 5,
    }
}

impl Check for TopicRate {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let thresholds = &cx.settings.spec.checks.topic_rate;
        let rates = &cx.settings.spec.rates;
        for timeline in cx.timelines() {
            let stream = timeline.stream;
            let nanos = &stream.timestamps.nanos;
            if !stream.timestamps.provenance.is_measured() || nanos.len() < 3 || !is_sorted(nanos) {
                continue;
            }
            let steps = steps(nanos);
            let configured = timeline
                .names
                .iter()
                .find_map(|name| rates.get(*name).copied());
            let positive: Vec<f64> = steps
                .iter()
                .filter(|s| **s > 0)
                .map(|s| *s as f64)
                .collect();
            let expected_hz = match configured {
                Some(hz) => hz,
                None => match median(&positive) {
                    Some(period) if period > 0.0 => NANOS_PER_SEC / period,
                    _ => continue,
                },
            };
            let Some(span) = stream.timestamps.span_secs().filter(|s| *s > 0.0) else {
                continue;
            };
            let effective_hz = (nanos.len() - 1) as f64 / span;
            out.metric(format!("rate_hz.{}", stream.name), effective_hz);
            let period = NANOS_PER_SEC / expected_hz;
            let gaps: Vec<(usize, i64)> = steps
                .iter()
                .enumerate()
                .filter(|(_, s)| **s as f64 > thresholds.gap_periods * period)
                .map(|(i, s)| (i, *s))
                .collect();
            let deviation = (effective_hz - expected_hz).abs() / expected_hz;
            let zone = Severity::zone(
                deviation,
                thresholds.warn_fraction,
                thresholds.fail_fraction,
            );
            if zone.is_none() && gaps.is_empty() {
                continue;
            }
            let severity = match (zone, configured) {
                (Some((severity, _)), Some(_)) => severity,
                _ => Severity::Warn,
            };
            let source = if configured.is_some() {
                "[rates] in roboqc.toml"
            } else {
                "the stream's median period; set [rates] in roboqc.toml to judge it strictly"
            };
            let mut message = vec![format!(
                "{} runs at {effective_hz:.2} Hz, expected {expected_hz:.2} Hz ({:+.1}%; expected from {source})",
                timeline.label(),
                100.0 * (effective_hz - expected_hz) / expected_hz
            )];
            if !gaps.is_empty() {
                message.push(describe_gaps(nanos, &gaps, thresholds));
            }
            let message = message.concat();
            let (first, last) = match (gaps.first(), gaps.last()) {
                (Some((a, _)), Some((b, _))) => (*a, *b + 1),
                _ => (0, nanos.len() - 1),
            };
            out.push(
                Finding::new(&Self::INFO, severity, message)
                    .stream(&stream.name)
                    .measured(effective_hz, Some(expected_hz), "Hz")
                    .range(frame_range(nanos, first, last))
                    .hint("check the driver's configured rate and the recorder's load (dropped messages, QoS depth, disk); set [rates] in roboqc.toml if the expected rate is not the median"),
            );
        }
    }
}

/// `; 2 gaps longer than 1.5 periods, at 3.30 s (+233 ms), 7.10 s (+100 ms)`.
fn describe_gaps(nanos: &[i64], gaps: &[(usize, i64)], thresholds: &TopicRateSettings) -> String {
    let origin = nanos.first().copied().unwrap_or(0);
    let listed: Vec<String> = gaps
        .iter()
        .take(thresholds.max_listed_gaps)
        .map(|(i, step)| {
            format!(
                "{:.2} s (+{:.0} ms)",
                nanos
                    .get(*i)
                    .map_or(0.0, |t| (t - origin) as f64 / NANOS_PER_SEC),
                *step as f64 / 1e6
            )
        })
        .collect();
    format!(
        "; {} gap{} longer than {:.1} periods, at {}{}",
        gaps.len(),
        if gaps.len() == 1 { "" } else { "s" },
        thresholds.gap_periods,
        listed.join(", "),
        if gaps.len() > listed.len() {
            ", …"
        } else {
            ""
        }
    )
}
