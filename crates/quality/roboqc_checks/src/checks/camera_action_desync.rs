use roboqc_model::TimeProvenance;

use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{median, nearest_offsets};
use crate::settings::check_settings;
use roboqc_findings::score::{Component, zone_score};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** For every camera frame, the distance to the nearest action timestamp:
    /// the maximum and median |Δ|. A drift whose sign is consistent (at least
    /// `constant_sign_share` of frames) and whose spread is small is a constant offset, which is
    /// fixable by shifting timestamps; otherwise it is jitter, which is not. When either stream's
    /// timestamps are nominal (derived from `frame_index / fps`), sync cannot be verified and an
    /// info finding says so: it is never reported as a pass. When the camera's and the action's
    /// stamps are `clock_offset_secs` or more apart consistently — judged from their receipt
    /// times when both keep them (one recorder clock), else from both streams starting and
    /// ending that far apart — they come from different clocks (sim time vs wall clock, two
    /// unsynchronised hosts): a warning names the offset and says that sync cannot be judged
    /// until the clocks are aligned, instead of reporting it as desync.
    ///
    /// **Why it matters.** The evaluation guide ranks desynchronisation as the most damaging
    /// defect: 50 ms of drift costs 10–20% policy success, because the policy learns the wrong
    /// observation for each action.
    ///
    /// **Thresholds.** `[checks.camera_action_desync]` `warn_ms` / `fail_ms`. By default warn
    /// above 10 ms, or 100 ms ÷ control rate when lower (10 ms at 10 Hz, 5 ms at 20 Hz), and fail
    /// above twice that, at most 20 ms (the pipeline guide: 20+ ms is problematic at 30 Hz video).
    /// `clock_offset_secs` (1 s) is where a consistent offset counts as two clocks.
    ///
    /// **How to fix.** A constant offset below 20 ms: shift the action timestamps by the reported
    /// offset (re-interpolate actions onto frame times). Larger or jittery drift: the sync
    /// hardware or clock failed for this episode; restart the recording node and re-record.
    pub struct CameraActionDesync {
        code: "T006",
        name: "camera_action_desync",
        category: Timing,
        summary: "camera frame vs nearest action timestamp (constant offset vs jitter)",
        judges: [],
        scope: Episode,
        settings: CameraActionDesyncSettings,
    }
}

check_settings! {
    /// `[checks.camera_action_desync]`: nearest-action distance per camera frame.
    pub struct CameraActionDesyncSettings {
        /// Warn above this many ms. Unset: 10 ms, or 100 ms / control rate when that is
        /// lower (the evaluation guide: < 10 ms at 10 Hz control, < 5 ms at 20 Hz).
        warn_ms: Option<f64> = None,
        /// Fail above this many ms. Unset: twice the warn threshold, at most 20 ms (the
        /// pipeline guide: 20+ ms is problematic).
        fail_ms: Option<f64> = None,
        /// Share of frames whose offset has the median's sign for the offset to count as constant.
        constant_sign_share: f64 = 0.9,
        /// Camera and action stamps this many seconds apart, consistently, are on different
        /// clocks (reported as such, not judged as desync).
        clock_offset_secs: f64 = 1.0,
    }
}

impl CameraActionDesync {
    /// Reports a confident content-based lag for a camera whose timestamps are nominal: the
    /// estimate against the thresholds, and at least an info finding, never a silent pass.
    fn report_content_lag(
        camera: &roboqc_model::Stream,
        action: &roboqc_model::Stream,
        lag: &crate::content_sync::ContentLag,
        (warn_ms, fail_ms): (f64, f64),
        out: &mut CheckOutput,
    ) {
        let magnitude = lag.lag_ms.abs();
        out.component(Component::Sync, zone_score(magnitude, warn_ms, fail_ms));
        let direction = if lag.lag_ms >= 0.0 { "late" } else { "early" };
        let basis = format!(
            "estimated from the pixels: motion in camera {} aligned with the speed of {} (correlation {:.2}, confidence {:.2}); the timestamps are nominal, so this estimate is all there is (accuracy ±{} ms on generated episodes, docs/pixels.md)",
            camera.name,
            lag.motion_stream,
            lag.correlation,
            lag.confidence,
            crate::content_sync::VALIDATED_ACCURACY_MS
        );
        let (severity, crossed, hint) = match Severity::zone(magnitude, warn_ms, fail_ms) {
            Some((severity, crossed)) => (
                severity,
                Some(crossed),
                format!(
                    "the frames are {magnitude:.0} ms {direction} relative to the rows of {}: shift the video timestamps by {:+.0} ms (or the actions by {:+.0} ms) when re-exporting, and record capture timestamps to measure it",
                    action.name,
                    -lag.lag_ms,
                    lag.lag_ms
                ),
            ),
            None => (
                Severity::Info,
                None,
                "record capture timestamps per frame and per action (e.g. ROS header.stamp) to measure sync instead of estimating it".to_owned(),
            ),
        };
        let verdict = match crossed {
            Some(limit) => format!("limit {}: {limit:.1} ms", severity.as_str()),
            None => format!("within the {warn_ms:.1} ms warn limit"),
        };
        let mut finding = Finding::new(
            &Self::INFO,
            severity,
            format!(
                "camera {} lags {} by {:+.1} ms ({verdict}), {basis}",
                camera.name, action.name, lag.lag_ms
            ),
        )
        .stream(&camera.name)
        .hint(hint);
        if let Some(limit) = crossed {
            finding = finding.measured(magnitude, Some(limit), "ms");
        }
        out.push(finding);
    }
}

impl Check for CameraActionDesync {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    #[expect(
        clippy::too_many_lines,
        reason = "one pass per camera: nominal, measure, classify, report"
    )]
    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let thresholds = &cx.settings.spec.checks.camera_action_desync;
        let episode = cx.episode;
        let Some(action) = episode
            .roles
            .action
            .as_ref()
            .and_then(|a| episode.stream(&a.stream))
        else {
            if episode.cameras().next().is_some() {
                out.unavailable(Component::Sync, "no action stream identified");
            }
            return;
        };
        let control_hz = cx.rate_hz(action);
        let warn_ms = thresholds
            .warn_ms
            .unwrap_or_else(|| control_hz.map_or(10.0, |hz| (100.0 / hz).min(10.0)));
        let fail_ms = thresholds
            .fail_ms
            .unwrap_or_else(|| (2.0 * warn_ms).min(20.0));
        let mut action_nanos = action.timestamps.nanos.clone();
        action_nanos.sort_unstable();
        for camera in episode.cameras() {
            if camera.timestamps.is_empty() {
                continue; // missing video: unreadable_episode reports it
            }
            let nominal: Vec<&str> = [
                (camera, camera.timestamps.provenance),
                (action, action.timestamps.provenance),
            ]
            .iter()
            .filter(|(_, p)| *p == TimeProvenance::Nominal)
            .map(|(s, _)| s.name.as_str())
            .collect();
            if !nominal.is_empty() {
                let content = cx
                    .pixels
                    .and_then(|pixels| pixels.camera(&camera.name))
                    .and_then(|pixels| crate::content_sync::estimate(episode, pixels));
                let min_confidence = cx.settings.spec.pixels.content_sync_min_confidence;
                if let Some(lag) = &content {
                    out.metric(format!("content_lag_ms.{}", camera.name), lag.lag_ms);
                    out.metric(
                        format!("content_lag_confidence.{}", camera.name),
                        lag.confidence,
                    );
                }
                if let Some(lag) = content
                    .as_ref()
                    .filter(|lag| lag.confidence >= min_confidence)
                {
                    Self::report_content_lag(camera, action, lag, (warn_ms, fail_ms), out);
                    continue;
                }
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Info,
                        format!(
                            "sync of camera {} with {} cannot be verified: the timestamps of {} are nominal (derived from frame index and fps), not measured",
                            camera.name,
                            action.name,
                            nominal.join(" and ")
                        ),
                    )
                    .stream(&camera.name)
                    .hint("record capture timestamps per frame and per action (e.g. ROS header.stamp) to make sync checkable"),
                );
                if let Some(lag) = &content
                    && let Some(finding) = out.findings.last_mut()
                {
                    use std::fmt::Write as _;
                    let _ = write!(
                        finding.message,
                        "; the content-based estimate ({:+.1} ms against {}) has confidence {:.2}, below the {min_confidence} needed to report it",
                        lag.lag_ms, lag.motion_stream, lag.confidence
                    );
                }
                out.unavailable(Component::Sync, "timestamps are nominal");
                continue;
            }
            if let Some(offset) = crate::checks::stamp_latency::inter_stream_offset(
                camera,
                action,
                thresholds.clock_offset_secs,
            ) {
                out.metric(format!("clock_offset_secs.{}", camera.name), offset);
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Warn,
                        format!(
                            "the clocks of camera {} and {} differ by {offset:+.3} s (near-constant): sync cannot be judged across hosts without clock alignment",
                            camera.name, action.name
                        ),
                    )
                    .stream(&camera.name)
                    .measured(offset, Some(thresholds.clock_offset_secs), "s")
                    .hint("synchronise the recording hosts' clocks (chrony / PTP) or stamp both streams with one clock (use_sim_time everywhere or nowhere), then re-check; if the offset is known, subtract it before training"),
                );
                out.unavailable(Component::Sync, "the camera and action clocks differ");
                continue;
            }
            let offsets = nearest_offsets(&camera.timestamps.nanos, &action_nanos);
            let offsets_ms: Vec<f64> = offsets.iter().map(|o| *o as f64 / 1e6).collect();
            let abs_ms: Vec<f64> = offsets_ms.iter().map(|o| o.abs()).collect();
            let max_ms = abs_ms.iter().copied().fold(0.0, f64::max);
            let median_abs = median(&abs_ms).unwrap_or(0.0);
            let median_signed = median(&offsets_ms).unwrap_or(0.0);
            let same_sign = offsets_ms
                .iter()
                .filter(|o| o.signum() == median_signed.signum() && **o != 0.0)
                .count();
            let share = same_sign as f64 / offsets_ms.len().max(1) as f64;
            let deviations: Vec<f64> = offsets_ms
                .iter()
                .map(|o| (o - median_signed).abs())
                .collect();
            let spread = median(&deviations).unwrap_or(0.0);
            let constant = share >= thresholds.constant_sign_share
                && spread <= 0.25 * median_signed.abs().max(1e-9);
            out.metric(format!("desync_ms_max.{}", camera.name), max_ms);
            out.metric(format!("desync_ms_median.{}", camera.name), median_abs);
            out.component(Component::Sync, zone_score(max_ms, warn_ms, fail_ms));
            let Some((severity, crossed)) = Severity::zone(max_ms, warn_ms, fail_ms) else {
                continue;
            };
            let worst = abs_ms
                .iter()
                .position(|v| v.total_cmp(&max_ms).is_eq())
                .unwrap_or(0);
            let (kind, hint) = if constant {
                (
                    format!(
                        "a constant offset of {median_signed:+.1} ms (camera {} action; fixable)",
                        if median_signed > 0.0 {
                            "after"
                        } else {
                            "before"
                        }
                    ),
                    if median_signed.abs() < 20.0 {
                        format!(
                            "shift the action timestamps by {median_signed:+.1} ms (re-interpolate actions onto frame times); if every episode shows it, fix the offset in the recorder"
                        )
                    } else {
                        format!(
                            "an offset of {median_signed:+.1} ms is too large to trust a shift: restart the recording node, check clock sync between hosts, and re-record"
                        )
                    },
                )
            } else {
                (
                    format!("random jitter (median |Δ| {median_abs:.1} ms, spread {spread:.1} ms; not fixable)"),
                    "the synchronisation failed for this episode: check hardware triggering and clock sync, restart the recording node, and re-record".to_owned(),
                )
            };
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "camera {} is up to {max_ms:.1} ms away from the nearest {} timestamp (limit {}: {:.1} ms): {kind}",
                        camera.name,
                        action.name,
                        severity.as_str(),
                        crossed
                    ),
                )
                .stream(&camera.name)
                .measured(max_ms, Some(crossed), "ms")
                .range(crate::series::frame_range(&camera.timestamps.nanos, worst, worst))
                .hint(hint),
            );
        }
    }
}
