use crate::check::{Check, EpisodeContext, declare_check};
use crate::pixel_stats::{camera_range, consecutive_pairs, global_motions, sample_note};
use crate::series::median;
use crate::settings::check_settings;
use roboqc_findings::score::{Component, zone_score};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Per colour camera that should be fixed, the global (whole-image)
    /// motion between consecutive decoded frames: a block-matching search on a grid of blocks,
    /// counted as camera motion when most textured blocks agree on one shift of at least
    /// `min_shift_px`. An arm moving in front of a fixed camera moves a few blocks; a loose or
    /// moving mount moves them all. Cameras whose name says they ride on the robot (`wrist`,
    /// `hand`, `gripper`, …, see `moving_mounts`) move by design and are only measured.
    ///
    /// **Why it matters.** The evaluation guide's third image metric. A fixed camera that moves
    /// changes the image-to-world mapping the policy learns, within an episode (vibration, a
    /// loose clamp) or between episodes (a bumped tripod); the pipeline guide lists "camera blur
    /// from vibration" as sensor corruption and "gradually loosening camera mounts" as a slow
    /// degradation to watch.
    ///
    /// **Thresholds.** `[checks.camera_motion]`: a pair of frames moves when at least
    /// `min_agreement` (60%) of textured blocks agree on a shift of `min_shift_px` (2 working
    /// pixels) or more. Warn above `warn_fraction` (30%) of the measured pairs, fail above
    /// `fail_fraction` (60%).
    ///
    /// **How to fix.** Tighten the camera mount (or add a second clamp), decouple it from
    /// vibrating parts of the rig, and mark its position so that a bump is noticed; if the
    /// camera is meant to move, add its name to `moving_mounts`.
    pub struct CameraMotion {
        code: "P006",
        name: "camera_motion",
        category: Pixels,
        summary: "global image motion of a fixed camera (loose or moving mount)",
        judges: [],
        scope: Episode,
        settings: CameraMotionSettings,
    }
}

check_settings! {
    /// `[checks.camera_motion]`: global motion of fixed cameras.
    pub struct CameraMotionSettings {
        /// A pair of frames moves when its global shift is at least this many working pixels...
        min_shift_px: f64 = 2.0,
        /// ... and at least this share of textured blocks agrees on it.
        min_agreement: f64 = 0.6,
        /// Warn above this fraction of measured pairs.
        warn_fraction: f64 = 0.3,
        /// Fail above this fraction.
        fail_fraction: f64 = 0.6,
        /// Cameras whose name contains one of these ride on the robot: measured, not judged.
        moving_mounts: Vec<String> = ["wrist", "hand", "gripper", "eef", "eye_in_hand", "arm"].iter().map(|s| (*s).to_owned()).collect(),
    }
}

impl Check for CameraMotion {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let Some(pixels) = cx.pixels else {
            return;
        };
        let thresholds = &cx.settings.spec.checks.camera_motion;
        for camera in pixels.cameras.iter().filter(|c| !c.depth) {
            let lower = camera.stream.to_ascii_lowercase();
            let moving_mount = thresholds
                .moving_mounts
                .iter()
                .any(|word| lower.contains(&word.to_ascii_lowercase()));
            let pairs = consecutive_pairs(camera);
            let measured: Vec<(usize, f64, f64)> = pairs
                .iter()
                .zip(global_motions(&pairs))
                .filter_map(|(&(index, _, _), motion)| {
                    motion.map(|m| (index, m.magnitude(), m.agreement))
                })
                .collect();
            if measured.is_empty() {
                continue;
            }
            let moving: Vec<(usize, f64)> = measured
                .iter()
                .filter(|(_, magnitude, agreement)| {
                    *agreement >= thresholds.min_agreement && *magnitude >= thresholds.min_shift_px
                })
                .map(|(i, m, _)| (*i, *m))
                .collect();
            let fraction = moving.len() as f64 / measured.len() as f64;
            let magnitudes: Vec<f64> = moving.iter().map(|(_, m)| *m).collect();
            let typical = median(&magnitudes).unwrap_or(0.0);
            out.metric(
                format!("camera_motion_fraction.{}", camera.stream),
                fraction,
            );
            out.metric(
                format!("camera_motion_px_median.{}", camera.stream),
                typical,
            );
            if moving_mount {
                continue;
            }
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
                moving.first().map_or(0, |m| m.0),
                moving.last().map_or(0, |m| m.0 + 1),
            );
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "camera {} moves as a whole between {} of {} measured frame pairs ({:.0}%, limit {}: {:.0}%), typically {typical:.0} px per frame, over {}",
                        camera.stream,
                        moving.len(),
                        measured.len(),
                        100.0 * fraction,
                        severity.as_str(),
                        100.0 * crossed,
                        sample_note(camera)
                    ),
                )
                .stream(&camera.stream)
                .measured(fraction, Some(crossed), "ratio")
                .range(camera_range(cx, &camera.stream, first, last))
                .hint("tighten the camera mount and decouple it from vibrating parts of the rig; if this camera rides on the robot, add its name to [checks.camera_motion] moving_mounts"),
            );
        }
    }
}
