use roboqc_model::{FrameSource, Stream, StreamData, TimeProvenance};

use crate::check::{Check, EpisodeContext, declare_check};
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Per camera, the frames present against the frames the episode's
    /// duration implies: `expected = round(duration × fps) + 1`, where the duration is the span of
    /// the action (or longest numeric) stream and fps is the camera's declared rate.
    ///
    /// **Why it matters.** A camera that drops frames pairs the wrong image with each action and
    /// usually means a saturated USB bus or an overloaded recorder.
    ///
    /// **Thresholds.** `[checks.dropped_frames]`: warn above `warn` (1%) missing, fail above
    /// `fail` (2%, the pipeline guide's frame-completeness threshold). More frames than expected
    /// is reported as info (the video may hold frames beyond the episode).
    ///
    /// **How to fix.** Check the camera's USB connection and bandwidth (one camera per USB
    /// controller, lower resolution or fps), and the recorder's CPU load; re-record the episode.
    pub struct DroppedFrames {
        code: "T001",
        name: "dropped_frames",
        category: Timing,
        summary: "camera frames present vs duration × fps",
        judges: [],
        scope: Episode,
        settings: DroppedFramesSettings,
    }
}

check_settings! {
    /// `[checks.dropped_frames]`: fraction of expected camera frames missing.
    pub struct DroppedFramesSettings {
        /// Warn above this fraction.
        warn: f64 = 0.01,
        /// Fail above this fraction (the pipeline guide: > 2% missing fails).
        fail: f64 = 0.02,
    }
}

impl Check for DroppedFrames {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let thresholds = &cx.settings.spec.checks.dropped_frames;
        let Some(table_duration) = cx.table_duration_secs() else {
            return;
        };
        for camera in cx.episode.cameras() {
            // A camera with measured stamps (a ROS topic) shows its own drops as gaps in its own
            // span; a camera that starts late or stops early is not dropping frames, and is
            // reported as such (info) instead.
            let measured = matches!(
                camera.timestamps.provenance,
                TimeProvenance::Capture | TimeProvenance::Receipt
            );
            let duration = match camera.timestamps.span_secs() {
                Some(span) if measured => {
                    report_coverage(camera, span, table_duration, out);
                    span
                }
                _ => table_duration,
            };
            let StreamData::Frames(frames) = &camera.data else {
                continue;
            };
            if matches!(frames.source, FrameSource::Missing { .. }) {
                continue; // unreadable_episode reports the missing file
            }
            let Some(fps) = cx.rate_hz(camera) else {
                continue;
            };
            let expected = (duration * fps).round() as usize + 1;
            let present = frames.count;
            let missing = expected.saturating_sub(present);
            let fraction = missing as f64 / expected as f64;
            out.metric(format!("dropped_frames.{}", camera.name), fraction);
            if present > expected + 1 {
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Info,
                        format!(
                            "camera {} has {present} frames, {} more than the episode's {duration:.2} s at {} fps implies ({expected})",
                            camera.name,
                            present - expected,
                            rate_text(fps)
                        ),
                    )
                    .stream(&camera.name)
                    .measured(present as f64, Some(expected as f64), "count")
                    .hint("check that the video's span matches the episode (from/to timestamps) and that the declared fps is right"),
                );
                continue;
            }
            let Some((severity, crossed)) =
                Severity::zone(fraction, thresholds.warn, thresholds.fail)
            else {
                continue;
            };
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "camera {} dropped {:.1}% of frames ({missing} of {expected}; {present} present over {duration:.2} s at {} fps)",
                        camera.name,
                        fraction * 100.0,
                        rate_text(fps)
                    ),
                )
                .stream(&camera.name)
                .measured(fraction, Some(crossed), "ratio")
                .hint("check the camera's USB connection and bandwidth (one camera per USB controller, or lower its resolution/fps) and the recorder's CPU load; re-record this episode"),
            );
        }
    }
}

/// Info when a measured camera covers less than 90% of the episode's table span.
fn report_coverage(camera: &Stream, span: f64, table_duration: f64, out: &mut CheckOutput) {
    if table_duration <= 0.0 || span >= 0.9 * table_duration {
        return;
    }
    out.push(
        Finding::new(
            &DroppedFrames::INFO,
            Severity::Info,
            format!(
                "camera {} covers {span:.2} s of the episode's {table_duration:.2} s ({:.0}%): it started late or stopped early",
                camera.name,
                span / table_duration * 100.0
            ),
        )
        .stream(&camera.name)
        .measured(span / table_duration, Some(0.9), "ratio")
        .hint("start the camera driver before recording begins (and stop it after), or trim the episode to the span every stream covers"),
    );
}

/// A rate for a message: `30` for a declared 30 fps, `29.97` for a measured one.
fn rate_text(hz: f64) -> String {
    let text = format!("{hz:.2}");
    text.trim_end_matches('0').trim_end_matches('.').to_owned()
}
