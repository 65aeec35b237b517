use crate::check::{Check, EpisodeContext, declare_check};
use crate::pixel_stats::{camera_range, sample_note};
use crate::settings::check_settings;
use roboqc_findings::score::{Component, zone_score};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Per colour camera, the decoded frames that are black: mean luma at or
    /// below `max_mean` and a histogram spread (99th − 1st percentile) at or below `max_spread`,
    /// i.e. dark *and* featureless, which a dim but real scene is not.
    ///
    /// **Why it matters.** The pipeline guide's first example of what operators must catch: a
    /// lens cap left on, a camera that lost power or a driver that streams black frames. The
    /// episode's numbers can look perfect while the policy sees nothing.
    ///
    /// **Thresholds.** `[checks.black_frames]`: a frame is black at mean ≤ `max_mean` (10 of
    /// 255) and spread ≤ `max_spread` (12). Warn above `warn_fraction` (0: any black frame),
    /// fail above `fail_fraction` (10%) of the judged frames.
    ///
    /// **How to fix.** Look at the episode's thumbnail: remove the lens cap, check the camera's
    /// cable and power, and re-record. A few black frames at the very start are a camera
    /// warming up: start recording after the stream is up.
    pub struct BlackFrames {
        code: "P002",
        name: "black_frames",
        category: Pixels,
        summary: "black, featureless frames (lens cap, dead camera)",
        judges: [],
        scope: Episode,
        settings: BlackFramesSettings,
    }
}

check_settings! {
    /// `[checks.black_frames]`: dark and featureless frames.
    pub struct BlackFramesSettings {
        /// A frame is black at or below this mean luma (0–255)...
        max_mean: f64 = 10.0,
        /// ... and at or below this spread (99th − 1st percentile of luma).
        max_spread: f64 = 12.0,
        /// Warn above this fraction of judged frames (0: any).
        warn_fraction: f64 = 0.0,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.1,
    }
}

impl Check for BlackFrames {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let Some(measures) = cx.pixel_measures else {
            return;
        };
        let thresholds = &cx.settings.spec.checks.black_frames;
        for (camera, frames) in measures.colour_cameras() {
            let judged: Vec<(usize, bool)> = frames
                .iter()
                .map(|frame| {
                    let stats = frame.exposure;
                    (
                        frame.index,
                        stats.mean <= thresholds.max_mean && stats.spread <= thresholds.max_spread,
                    )
                })
                .collect();
            if judged.is_empty() {
                continue;
            }
            let black: Vec<usize> = judged.iter().filter(|(_, b)| *b).map(|(i, _)| *i).collect();
            let fraction = black.len() as f64 / judged.len() as f64;
            out.metric(format!("black_fraction.{}", camera.stream), fraction);
            out.component(
                Component::Image,
                zone_score(fraction, thresholds.warn_fraction, thresholds.fail_fraction),
            );
            let Some((severity, crossed)) =
                Severity::zone(fraction, thresholds.warn_fraction, thresholds.fail_fraction)
            else {
                continue;
            };
            let (first, last) = (
                black.first().copied().unwrap_or(0),
                black.last().copied().unwrap_or(0),
            );
            let what = if black.len() == judged.len() {
                "every judged frame is black: lens cap on or camera dead".to_owned()
            } else {
                format!("black between frames {first} and {last}")
            };
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "camera {}: {} of {} is black ({:.0}%, limit {}: {:.0}%); {what}",
                        camera.stream,
                        black.len(),
                        sample_note(camera),
                        100.0 * fraction,
                        severity.as_str(),
                        100.0 * crossed
                    ),
                )
                .stream(&camera.stream)
                .measured(fraction, Some(crossed), "ratio")
                .range(camera_range(cx, &camera.stream, first, last))
                .hint("look at the episode thumbnail; remove the lens cap or fix the camera's power/cable, then re-record"),
            );
        }
    }
}
