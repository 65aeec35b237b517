use rayon::prelude::*;

use crate::check::{Check, EpisodeContext, declare_check};
use crate::pixel_stats::{camera_range, camera_span_secs, changed_fraction, sample_note};
use crate::settings::check_settings;
use roboqc_findings::score::{Component, zone_score};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Per colour camera, runs of decoded frames that are identical or
    /// nearly so: at most `max_changed_fraction` of the pixels differ by more than 2 grey
    /// levels between neighbouring decoded frames (a small object moving in front of a still,
    /// compressed background still changes hundreds of pixels). Frames are compared in index order; two sampled bursts whose edges
    /// are identical join one run, so a camera frozen for seconds shows even when only bursts of
    /// frames are decoded. Real sensors never produce bit-identical frames: noise alone differs
    /// by more than one grey level per pixel on average.
    ///
    /// **Why it matters.** A frozen camera (a driver that repeats the last frame, a stalled USB
    /// stream) pairs one stale image with many different actions, which teaches the policy that
    /// the scene does not respond to what the robot does.
    ///
    /// A run counts only while the robot moves (its speed above `moving_speed_fraction` of its
    /// 95th percentile for at least half the run): with the robot still, a fixed camera is
    /// expected to show a still scene, and compressed or rendered video then repeats frames.
    ///
    /// **Thresholds.** `[checks.frozen_camera]`: identical when at most `max_changed_fraction`
    /// (0.1%) of the pixels change by more than 2 grey levels. Warn for a run spanning at least `warn_frames` frames (8,
    /// 0.27 s at 30 fps: longer than one sampled burst, so sampled runs must join bursts), fail for a run of `fail_secs` (1 s) or more.
    ///
    /// **How to fix.** Check the camera driver's logs for stalls and the USB bandwidth (one
    /// camera per controller); restart the camera node. Re-record the episode.
    pub struct FrozenCamera {
        code: "P003",
        name: "frozen_camera",
        category: Pixels,
        summary: "runs of identical consecutive frames (stalled camera stream)",
        judges: [],
        scope: Episode,
        settings: FrozenCameraSettings,
    }
}

check_settings! {
    /// `[checks.frozen_camera]`: identical consecutive frames.
    pub struct FrozenCameraSettings {
        /// Neighbouring frames are identical when at most this fraction of their pixels differs
        /// by more than 2 grey levels.
        max_changed_fraction: f64 = 0.001,
        /// Warn for a run spanning at least this many frames.
        warn_frames: usize = 8,
        /// Fail for a run of at least this many seconds.
        fail_secs: f64 = 1.0,
        /// A still image counts only while the robot moves: its speed above this share of its
        /// 95th-percentile speed for at least half of the run (a still scene looks still).
        moving_speed_fraction: f64 = 0.2,
    }
}

impl Check for FrozenCamera {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    #[expect(
        clippy::too_many_lines,
        reason = "one pass per camera: runs, the robot-motion gate, severity, finding"
    )]
    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let Some(measures) = cx.pixel_measures else {
            return;
        };
        let thresholds = &cx.settings.spec.checks.frozen_camera;
        let black = &cx.settings.spec.checks.black_frames;
        // The robot's speed, for the motion gate below (the same for every camera).
        let speed = crate::content_sync::robot_speed(cx.episode);
        for (camera, frames) in measures.colour_cameras() {
            // Black frames (a lens cap) are black_frames' finding, not a frozen stream.
            let frames: Vec<_> = frames
                .iter()
                .filter(|frame| {
                    let stats = frame.exposure;
                    !(stats.mean <= black.max_mean && stats.spread <= black.max_spread)
                })
                .map(|frame| (frame.index, frame.image))
                .collect();
            if frames.len() < 2 {
                continue;
            }
            // Whether each neighbour pair is identical, pairs in parallel.
            let same: Vec<bool> = frames
                .par_windows(2)
                .map(|pair| match pair {
                    [(_, a), (_, b)] => {
                        changed_fraction(a, b).is_some_and(|f| f <= thresholds.max_changed_fraction)
                    }
                    _ => false,
                })
                .collect();
            // Runs of identical neighbours, as (first index, last index).
            let mut runs: Vec<(usize, usize)> = Vec::new();
            let mut open: Option<(usize, usize)> = None;
            for (pair, &same) in frames.windows(2).zip(&same) {
                let [(i, _), (j, _)] = pair else { continue };
                match (&mut open, same) {
                    (Some(run), true) => run.1 = *j,
                    (None, true) => open = Some((*i, *j)),
                    (Some(run), false) => {
                        runs.push(*run);
                        open = None;
                    }
                    (None, false) => {}
                }
            }
            runs.extend(open);
            // A still image matters while the robot moves; with the robot still, a fixed
            // camera is expected to show a still scene.
            let nanos = cx
                .episode
                .stream(&camera.stream)
                .map(|s| s.timestamps.nanos.clone())
                .unwrap_or_default();
            if let Some((_, times, speeds)) = &speed {
                let p95 = crate::series::percentile(speeds, 0.95).unwrap_or(0.0);
                let moving = |a: usize, b: usize| {
                    let (Some(&from), Some(&to)) = (nanos.get(a), nanos.get(b)) else {
                        return true;
                    };
                    let (from, to) = (from as f64 / 1e9, to as f64 / 1e9);
                    let inside: Vec<f64> = times
                        .iter()
                        .zip(speeds)
                        .filter(|(t, _)| **t >= from && **t <= to)
                        .map(|(_, s)| *s)
                        .collect();
                    inside.is_empty()
                        || inside
                            .iter()
                            .filter(|s| **s > thresholds.moving_speed_fraction * p95)
                            .count()
                            * 2
                            >= inside.len()
                };
                runs.retain(|&(a, b)| p95 > 0.0 && moving(a, b));
            }
            let longest = runs
                .iter()
                .map(|&(a, b)| (a, b, camera_span_secs(cx, &camera.stream, a, b)))
                .max_by(|x, y| x.2.total_cmp(&y.2));
            let frozen_frames: usize = runs.iter().map(|(a, b)| b - a + 1).sum();
            let Some((first, last, secs)) = longest else {
                out.metric(format!("frozen_secs_max.{}", camera.stream), 0.0);
                out.component(Component::Image, 1.0);
                continue;
            };
            out.metric(format!("frozen_secs_max.{}", camera.stream), secs);
            let spanned = last - first + 1;
            let severity = if secs >= thresholds.fail_secs {
                Some(Severity::Fail)
            } else if spanned >= thresholds.warn_frames {
                Some(Severity::Warn)
            } else {
                None
            };
            out.component(
                Component::Image,
                match severity {
                    Some(Severity::Fail) => {
                        zone_score(secs, thresholds.fail_secs / 2.0, thresholds.fail_secs)
                    }
                    Some(_) => 0.75,
                    None => 1.0,
                },
            );
            let Some(severity) = severity else {
                continue;
            };
            let whole = runs.len() == 1
                && first == frames.first().map_or(0, |f| f.0)
                && last == frames.last().map_or(0, |f| f.0);
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "camera {} shows the same image for {secs:.2} s (frames {first}–{last}{}); {frozen_frames} of {} are repeats",
                        camera.stream,
                        if whole { ", the whole episode" } else { "" },
                        sample_note(camera),
                    ),
                )
                .stream(&camera.stream)
                .measured(secs, Some(thresholds.fail_secs), "s")
                .range(camera_range(cx, &camera.stream, first, last))
                .hint("check the camera driver for stalls and the USB bandwidth (one camera per controller), restart the camera node, and re-record"),
            );
        }
    }
}
