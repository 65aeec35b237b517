use rayon::prelude::*;

use crate::check::{Check, EpisodeContext, declare_check};
use crate::pixel_stats::{camera_range, laplacian_variance, sample_note};
use crate::series::median;
use crate::settings::check_settings;
use roboqc_findings::score::{Component, zone_score};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Per colour camera, the sharpness of each decoded frame as the
    /// variance of its Laplacian (the evaluation guide's blur score), measured on 8-bit luma at
    /// most 640 px wide. A frame is blurry below `min_laplacian_variance`. Frames narrower than
    /// `min_width_px` are not judged: on thumbnail-sized images (robomimic's 84×84, a 96×72
    /// render) a low variance says more about how little the frame holds than about focus. Only well-exposed
    /// frames are judged (`bad_exposure`'s limits): a dark or flat frame has a low variance
    /// whatever the focus.
    ///
    /// **Why it matters.** Defocus, a smeared lens or motion blur from vibration remove the
    /// detail a policy needs to localise objects; the evaluation guide measures a 3–8% success
    /// loss from blur and exposure problems in augmentation-free training.
    ///
    /// **Thresholds.** `[checks.blurry_frames]`: blurry below `min_laplacian_variance` (the
    /// guides give no number; 25 separates a defocused 640×480 frame from a sharp but compressed
    /// one: sharp LeRobot AV1 frames measure 60–400, a Gaussian blur of σ = 3 brings them under
    /// 10), on frames at least `min_width_px` (128) wide. Warn above `warn_fraction` (20%) blurry frames, fail above `fail_fraction` (50%).
    ///
    /// **How to fix.** Clean the lens, refocus (or lock autofocus), raise the shutter speed or
    /// the light when the blur comes with motion, and tighten a vibrating mount; re-record.
    pub struct BlurryFrames {
        code: "P004",
        name: "blurry_frames",
        category: Pixels,
        summary: "frames whose Laplacian variance says defocus or motion blur",
        judges: [],
        scope: Episode,
        settings: BlurryFramesSettings,
    }
}

check_settings! {
    /// `[checks.blurry_frames]`: variance of the Laplacian.
    pub struct BlurryFramesSettings {
        /// A frame is blurry below this Laplacian variance (8-bit luma, at most 640 px wide).
        min_laplacian_variance: f64 = 25.0,
        /// Frames narrower than this (working pixels) are not judged.
        min_width_px: u32 = 128,
        /// Warn above this fraction of judged frames.
        warn_fraction: f64 = 0.2,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.5,
    }
}

impl Check for BlurryFrames {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let Some(measures) = cx.pixel_measures else {
            return;
        };
        let thresholds = &cx.settings.spec.checks.blurry_frames;
        let exposure_limits = &cx.settings.spec.checks.bad_exposure;
        for (camera, frames) in measures.colour_cameras() {
            // Sharpness is judged on well-exposed frames only: a dark or flat frame has a low
            // Laplacian variance whatever the focus, and is bad_exposure's (or black_frames')
            // finding. On thumbnail-sized frames the Laplacian's statistics say more about how
            // little the frame holds than about focus.
            let judged: Vec<_> = frames
                .iter()
                .filter(|frame| {
                    let stats = frame.exposure;
                    stats.mean >= exposure_limits.min_mean
                        && stats.mean <= exposure_limits.max_mean
                        && stats.spread >= exposure_limits.min_spread
                        && frame.image.width >= thresholds.min_width_px
                })
                .collect();
            let scores: Vec<(usize, f64)> = judged
                .par_iter()
                .map(|frame| (frame.index, laplacian_variance(frame.image)))
                .collect();
            if scores.is_empty() {
                continue;
            }
            let values: Vec<f64> = scores.iter().map(|(_, v)| *v).collect();
            let blurry: Vec<usize> = scores
                .iter()
                .filter(|(_, v)| *v < thresholds.min_laplacian_variance)
                .map(|(i, _)| *i)
                .collect();
            let fraction = blurry.len() as f64 / scores.len() as f64;
            let median_var = median(&values).unwrap_or(0.0);
            out.metric(
                format!("laplacian_variance_median.{}", camera.stream),
                median_var,
            );
            out.metric(format!("blurry_fraction.{}", camera.stream), fraction);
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
                blurry.first().copied().unwrap_or(0),
                blurry.last().copied().unwrap_or(0),
            );
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "camera {}: {} of {} are blurry ({:.0}%, limit {}: {:.0}%): Laplacian variance below {} (median {median_var:.1})",
                        camera.stream,
                        blurry.len(),
                        sample_note(camera),
                        100.0 * fraction,
                        severity.as_str(),
                        100.0 * crossed,
                        thresholds.min_laplacian_variance
                    ),
                )
                .stream(&camera.stream)
                .measured(fraction, Some(crossed), "ratio")
                .range(camera_range(cx, &camera.stream, first, last))
                .hint("clean the lens and refocus (lock autofocus); with motion blur raise the shutter speed or the light and tighten the mount; re-record"),
            );
        }
    }
}
