use roboqc_model::FrameImage;

use crate::check::{Check, EpisodeContext, declare_check};
use crate::pixel_stats::{camera_range, sample_note};
use crate::settings::check_settings;
use roboqc_findings::score::{Component, zone_score};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Per depth camera, the fraction of invalid pixels in each decoded
    /// frame: 0 in 16-bit millimetre depth (`16UC1`, 16-bit PNG), and 0, NaN or ±∞ in float
    /// metres (`32FC1`). The episode's value is the mean over the judged frames; the worst frame
    /// is reported too.
    ///
    /// **Why it matters.** The pipeline guide lists depth holes with dropped frames as the most
    /// common sensor corruption (2–5% of episodes). Holes come from reflective or dark
    /// surfaces, sunlight, objects closer than the minimum range, or a dirty projector, and a
    /// policy trained on them learns that objects vanish.
    ///
    /// **Thresholds.** `[checks.depth_holes]`: warn above `warn_fraction` (10%) invalid pixels
    /// on average, fail above `fail_fraction` (30%).
    ///
    /// **How to fix.** Clean the projector and lenses, keep the workspace beyond the camera's
    /// minimum range, avoid direct sunlight and cover very reflective surfaces; check the depth
    /// preset (e.g. the `RealSense` high-density preset). Re-record.
    pub struct DepthHoles {
        code: "P007",
        name: "depth_holes",
        category: Pixels,
        summary: "fraction of invalid pixels in depth frames",
        judges: [],
        scope: Episode,
        settings: DepthHolesSettings,
    }
}

check_settings! {
    /// `[checks.depth_holes]`: invalid depth pixels.
    pub struct DepthHolesSettings {
        /// Warn above this mean fraction of invalid pixels.
        warn_fraction: f64 = 0.1,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.3,
    }
}

impl Check for DepthHoles {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let Some(pixels) = cx.pixels else {
            return;
        };
        let thresholds = &cx.settings.spec.checks.depth_holes;
        for camera in pixels.cameras.iter().filter(|c| c.depth) {
            let fractions: Vec<(usize, f64)> = camera
                .frames
                .iter()
                .filter_map(|frame| match &frame.image {
                    FrameImage::Depth(depth) if !depth.metres.is_empty() => Some((
                        frame.index,
                        depth.metres.iter().filter(|m| !m.is_finite()).count() as f64
                            / depth.metres.len() as f64,
                    )),
                    _ => None,
                })
                .collect();
            if fractions.is_empty() {
                continue;
            }
            let mean = fractions.iter().map(|(_, f)| f).sum::<f64>() / fractions.len() as f64;
            let Some(&(worst_index, worst)) = fractions.iter().max_by(|a, b| a.1.total_cmp(&b.1))
            else {
                continue;
            };
            out.metric(format!("depth_invalid_fraction.{}", camera.stream), mean);
            out.component(
                Component::Image,
                zone_score(mean, thresholds.warn_fraction, thresholds.fail_fraction),
            );
            let Some((severity, crossed)) =
                Severity::zone(mean, thresholds.warn_fraction, thresholds.fail_fraction)
            else {
                continue;
            };
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "depth camera {}: {:.0}% of pixels are invalid on average over {} (limit {}: {:.0}%); worst frame {worst_index}: {:.0}%",
                        camera.stream,
                        100.0 * mean,
                        sample_note(camera),
                        severity.as_str(),
                        100.0 * crossed,
                        100.0 * worst
                    ),
                )
                .stream(&camera.stream)
                .measured(mean, Some(crossed), "ratio")
                .range(camera_range(cx, &camera.stream, worst_index, worst_index))
                .hint("clean the projector and lenses, keep objects beyond the minimum range, avoid sunlight and cover reflective surfaces; re-record"),
            );
        }
    }
}
