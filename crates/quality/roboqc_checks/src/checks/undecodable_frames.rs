use roboqc_model::{FrameSource, StreamData};

use crate::check::{Check, EpisodeContext, declare_check};
use crate::pixel_stats::camera_range;
use crate::settings::check_settings;
use roboqc_findings::score::{Component, zone_score};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** Per camera, whether the frames roboqc asked for could be decoded: a
    /// video that cannot be opened or has no video track, packets the decoder rejects, frames
    /// that never come out of the decoder (truncated or corrupt stream), JPEG/PNG rows that do
    /// not decode, raw arrays of the wrong size.
    ///
    /// **Why it matters.** A frame that does not decode is a hole in the observation stream:
    /// training loaders either crash on it or silently repeat a neighbour, and a video that does
    /// not open makes the whole episode useless for visual policies.
    ///
    /// **Thresholds.** `[checks.undecodable_frames]`: fail when the camera cannot be decoded at
    /// all; otherwise warn above `warn_fraction` (0: any frame) of the requested frames, fail
    /// above `fail_fraction` (2%, the pipeline guide's frame-completeness limit).
    ///
    /// **How to fix.** For a video: check the file with `ffprobe -v error FILE` and
    /// `ffmpeg -v error -i FILE -f null -`; download or copy it again (an interrupted transfer
    /// truncates videos), or re-encode it from the source frames. For images in a ROS bag: check
    /// the camera driver's image transport and compression and the disk the bag was written to,
    /// and re-record. For images in an RLDS record or a LeRobot table: copy the file again or
    /// re-export the episode from its source images.
    pub struct UndecodableFrames {
        code: "P001",
        name: "undecodable_frames",
        category: Pixels,
        summary: "camera frames (or whole videos) that cannot be decoded",
        judges: [],
        scope: Episode,
        settings: UndecodableFramesSettings,
    }
}

check_settings! {
    /// `[checks.undecodable_frames]`: requested camera frames that do not decode.
    pub struct UndecodableFramesSettings {
        /// Warn above this fraction of the requested frames (0: any).
        warn_fraction: f64 = 0.0,
        /// Fail above this fraction (the pipeline guide: > 2% missing frames fails).
        fail_fraction: f64 = 0.02,
    }
}

impl Check for UndecodableFrames {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let Some(pixels) = cx.pixels else {
            return;
        };
        let thresholds = &cx.settings.spec.checks.undecodable_frames;
        for (camera, reason) in &pixels.not_judged {
            // Said once per camera, so that a camera left out is never a silent pass; it adds
            // nothing to the image score.
            out.push(
                Finding::new(
                    &Self::INFO,
                    Severity::Info,
                    format!("camera {camera} is not judged: {reason}"),
                )
                .stream(camera)
                .hint("its pixels are left out of the image score; record it in a supported encoding and size if it should be checked"),
            );
        }
        for camera in &pixels.cameras {
            let hint = hint_for(cx, &camera.stream);
            if let Some(whole) = camera.failures.iter().find(|f| f.index.is_none())
                && camera.frames.is_empty()
            {
                out.component(Component::Image, 0.0);
                let mut finding = Finding::new(
                    &Self::INFO,
                    Severity::Fail,
                    format!(
                        "camera {} cannot be decoded: {}",
                        camera.stream, whole.message
                    ),
                )
                .stream(&camera.stream)
                .measured(1.0, Some(thresholds.fail_fraction), "ratio")
                .hint(hint);
                if let Some(path) = &whole.path {
                    use std::fmt::Write as _;
                    let _ = write!(finding.message, " ({})", path.display());
                }
                out.push(finding);
                continue;
            }
            let failed: Vec<usize> = camera.failures.iter().filter_map(|f| f.index).collect();
            let requested = camera.requested.len().max(1);
            let fraction = failed.len() as f64 / requested as f64;
            out.metric(format!("undecodable_fraction.{}", camera.stream), fraction);
            out.component(
                Component::Image,
                zone_score(fraction, thresholds.warn_fraction, thresholds.fail_fraction),
            );
            let other = camera.failures.iter().find(|f| f.index.is_none());
            let Some((severity, crossed)) =
                Severity::zone(fraction, thresholds.warn_fraction, thresholds.fail_fraction)
            else {
                if let Some(other) = other {
                    out.push(
                        Finding::new(
                            &Self::INFO,
                            Severity::Warn,
                            format!(
                                "camera {}: the decoder reported damage although every requested frame decoded: {}",
                                camera.stream, other.message
                            ),
                        )
                        .stream(&camera.stream)
                        .hint(hint),
                    );
                }
                continue;
            };
            let first = failed.iter().min().copied().unwrap_or(0);
            let last = failed.iter().max().copied().unwrap_or(first);
            let example = camera
                .failures
                .iter()
                .find(|f| f.index.is_some())
                .map(|f| f.message.clone())
                .unwrap_or_default();
            out.push(
                Finding::new(
                    &Self::INFO,
                    severity,
                    format!(
                        "camera {}: {} of {} requested frames cannot be decoded ({:.1}%, limit {}: {:.1}%), frames {first}–{last}; first: {example}",
                        camera.stream,
                        failed.len(),
                        camera.requested.len(),
                        100.0 * fraction,
                        severity.as_str(),
                        100.0 * crossed
                    ),
                )
                .stream(&camera.stream)
                .measured(fraction, Some(crossed), "ratio")
                .range(camera_range(cx, &camera.stream, first, last))
                .hint(hint),
            );
        }
    }
}

/// What to do depends on where the frames are stored: a video file can be checked with ffmpeg
/// and re-encoded; images inside a bag, a TFRecord or a table were damaged when recorded or
/// written, and only re-recording or re-exporting brings them back.
fn hint_for(cx: &EpisodeContext<'_>, camera: &str) -> &'static str {
    let source = cx
        .episode
        .stream(camera)
        .and_then(|stream| match &stream.data {
            StreamData::Frames(frames) => Some(&frames.source),
            StreamData::Numeric(_) => None,
        });
    match source {
        Some(FrameSource::BagMessages { .. }) => BAG_HINT,
        Some(FrameSource::Record { .. } | FrameSource::Table { .. }) => STORED_HINT,
        _ => VIDEO_HINT,
    }
}

const VIDEO_HINT: &str = "check the file with `ffmpeg -v error -i FILE -f null -`; copy or download it again (interrupted transfers truncate videos), or re-encode it from the source frames";
const BAG_HINT: &str = "the image messages themselves are damaged or in an unexpected encoding: check the camera driver's image transport and compression settings and the disk the bag was written to, then re-record the episode";
const STORED_HINT: &str = "the stored image bytes are damaged: copy or download the file again, or re-export the episode from its source images";
