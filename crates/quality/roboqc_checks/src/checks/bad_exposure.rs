use crate::check::{Check, EpisodeContext, declare_check};
use crate::pixel_stats::{Exposure, camera_range, sample_note};
use crate::series::median;
use crate::settings::check_settings;
use roboqc_findings::score::{Component, zone_score};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Per colour camera, the exposure of each decoded frame from its luma
    /// histogram: the mean (too dark / too bright), the spread between the 1st and 99th
    /// percentiles (the evaluation guide's exposure score: a flat, washed-out image has little),
    /// and the fractions clipped at 0 and 255 (crushed shadows, blown highlights). Black frames
    /// are left to `black_frames`.
    ///
    /// **Why it matters.** Under- and over-exposure erase texture where the policy needs it
    /// (a shiny object under a lamp, a dark bin); auto-exposure hunting changes the image while
    /// nothing moves. The evaluation guide measures 3–8% success loss from exposure and blur.
    ///
    /// **Thresholds.** `[checks.bad_exposure]`: a frame is badly exposed with mean below
    /// `min_mean` (40) or above `max_mean` (215), spread below `min_spread` (40), or more than
    /// `max_clipped_fraction` (25%) of its pixels at 0–2 or 253–255. Warn above `warn_fraction`
    /// (20%) of the judged frames, fail above `fail_fraction` (50%).
    ///
    /// **How to fix.** Fix the lighting (diffuse light, no lamp in view), set a manual exposure
    /// and gain instead of auto-exposure, and re-record.
    pub struct BadExposure {
        code: "P005",
        name: "bad_exposure",
        category: Pixels,
        summary: "frames too dark, too bright, flat, or clipped at 0/255",
        judges: [],
        scope: Episode,
        settings: BadExposureSettings,
    }
}

check_settings! {
    /// `[checks.bad_exposure]`: luma histogram.
    pub struct BadExposureSettings {
        /// Too dark below this mean luma.
        min_mean: f64 = 40.0,
        /// Too bright above this mean luma.
        max_mean: f64 = 215.0,
        /// Flat below this spread (99th − 1st percentile).
        min_spread: f64 = 40.0,
        /// Clipped when more than this fraction of pixels sits at 0–2 or at 253–255.
        max_clipped_fraction: f64 = 0.25,
        /// Warn above this fraction of judged frames.
        warn_fraction: f64 = 0.2,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.5,
    }
}

impl Check for BadExposure {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let Some(measures) = cx.pixel_measures else {
            return;
        };
        let thresholds = &cx.settings.spec.checks.bad_exposure;
        let black = &cx.settings.spec.checks.black_frames;
        for (camera, frames) in measures.colour_cameras() {
            let judged: Vec<(usize, Exposure)> = frames
                .iter()
                .map(|frame| (frame.index, frame.exposure))
                .filter(|(_, s)| !(s.mean <= black.max_mean && s.spread <= black.max_spread))
                .collect();
            if judged.is_empty() {
                continue;
            }
            let problem = |s: &Exposure| -> Option<&'static str> {
                if s.mean < thresholds.min_mean {
                    Some("too dark")
                } else if s.mean > thresholds.max_mean {
                    Some("too bright")
                } else if s.bright_clipped > thresholds.max_clipped_fraction {
                    Some("blown highlights")
                } else if s.dark_clipped > thresholds.max_clipped_fraction {
                    Some("crushed shadows")
                } else if s.spread < thresholds.min_spread {
                    Some("flat, low contrast")
                } else {
                    None
                }
            };
            let bad: Vec<(usize, &'static str)> = judged
                .iter()
                .filter_map(|(i, s)| problem(s).map(|p| (*i, p)))
                .collect();
            let fraction = bad.len() as f64 / judged.len() as f64;
            let means: Vec<f64> = judged.iter().map(|(_, s)| s.mean).collect();
            let spreads: Vec<f64> = judged.iter().map(|(_, s)| s.spread).collect();
            out.metric(
                format!("luma_mean_median.{}", camera.stream),
                median(&means).unwrap_or(0.0),
            );
            out.metric(
                format!("luma_spread_median.{}", camera.stream),
                median(&spreads).unwrap_or(0.0),
            );
            out.metric(format!("bad_exposure_fraction.{}", camera.stream), fraction);
            out.component(
                Component::Image,
                zone_score(fraction, thresholds.warn_fraction, thresholds.fail_fraction),
            );
            let Some((severity, crossed)) =
                Severity::zone(fraction, thresholds.warn_fraction, thresholds.fail_fraction)
            else {
                continue;
            };
            let mut kinds: Vec<&str> = bad.iter().map(|(_, p)| *p).collect();
            kinds.sort_unstable();
            kinds.dedup();
            let (first, last) = (
                bad.first().map_or(0, |b| b.0),
                bad.last().map_or(0, |b| b.0),
            );
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "camera {}: {} of {} are badly exposed ({:.0}%, limit {}: {:.0}%): {} (median luma {:.0}, spread {:.0})",
                        camera.stream,
                        bad.len(),
                        sample_note(camera),
                        100.0 * fraction,
                        severity.as_str(),
                        100.0 * crossed,
                        kinds.join(", "),
                        median(&means).unwrap_or(0.0),
                        median(&spreads).unwrap_or(0.0),
                    ),
                )
                .stream(&camera.stream)
                .measured(fraction, Some(crossed), "ratio")
                .range(camera_range(cx, &camera.stream, first, last))
                .hint("fix the lighting (diffuse, no lamp in view) and set a manual exposure and gain instead of auto-exposure; re-record"),
            );
        }
    }
}
