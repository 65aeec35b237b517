//! Pixels for the checks: decodes what the selected checks need (sampled frames for the pixel
//! checks, every frame of one camera for content-based sync), writes the episode thumbnails,
//! and hands the decoded frames to the checks. The options travel with each call
//! ([`PixelOptions`]), so two runs in one process (a server checking two datasets) never share
//! them.
//!
//! Frames kept inside a bag, a TFRecord or a parquet table are read back through
//! `roboqc_formats::StoredFrames`, handed to `roboqc_pixels` as a `FrameReader`: the decoder
//! (media layer) cannot depend on the format crates, and this way sampling, thumbnails, failures
//! and motion energy stay in one place for every storage (`roboqc_model::FrameReader` says why).

use std::path::{Path, PathBuf};

use roboqc_checks::{CheckOutput, EpisodeSummary, Runner, Settings};
use roboqc_model::{Episode, EpisodeEntry, TimeProvenance};
use roboqc_pixels::{DecodeRequest, EpisodeRequest};

use crate::PipelineError;

/// How camera frames are decoded in a run.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PixelOptions {
    /// `--all-frames`: decode every frame, not the spec's sample.
    pub all_frames: bool,
    /// Where to write one thumbnail strip per episode (`--thumbnails DIR`), if anywhere.
    pub thumbnails: Option<PathBuf>,
    /// `--no-media`: metadata and numeric streams only. Camera streams are dropped before the
    /// checks, so nothing is decoded and a missing or damaged video is no finding; every other
    /// read problem still is.
    pub no_media: bool,
    /// Cut a small excerpt of the flagged stream around each finding (for the HTML report).
    pub excerpts: bool,
}

impl PixelOptions {
    /// Creates the thumbnail folder, if thumbnails are asked for.
    pub fn create_folders(&self) -> Result<(), PipelineError> {
        if let Some(dir) = &self.thumbnails {
            std::fs::create_dir_all(dir).map_err(|source| PipelineError::Io {
                action: "create the thumbnail folder",
                path: dir.clone(),
                source,
            })?;
        }
        Ok(())
    }

    /// The thumbnail written for an episode in this run, if one was.
    pub fn thumbnail_of(&self, entry: &EpisodeEntry) -> Option<PathBuf> {
        let path = thumbnail_path(self.thumbnails.as_deref()?, entry);
        path.is_file().then_some(path)
    }
}

/// Where an episode's thumbnail goes.
fn thumbnail_path(dir: &Path, entry: &EpisodeEntry) -> PathBuf {
    let name: String = entry
        .id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    dir.join(format!("{name}.png"))
}

/// What decoding needs, from the spec and the selection.
fn wants(
    settings: &Settings,
    runner: &Runner,
    episode: &Episode,
    run: &PixelOptions,
) -> (bool, bool) {
    let pixels = &settings.spec.pixels;
    let pixel_checks = runner.selects("P") && (pixels.frames_per_camera > 0 || run.all_frames);
    let nominal = episode
        .streams
        .iter()
        .any(|stream| stream.timestamps.provenance == TimeProvenance::Nominal);
    let content_sync = pixels.content_sync && runner.selects("T006") && nominal;
    (pixel_checks, content_sync)
}

/// Decodes what the selected checks need, writes the thumbnail, and checks the episode.
pub fn check_episode(
    runner: &Runner,
    episode: &mut Episode,
    entry: &EpisodeEntry,
    run: &PixelOptions,
) -> (CheckOutput, EpisodeSummary) {
    let (mut output, summary) = decode_and_check(runner, episode, entry, run);
    if run.excerpts {
        crate::excerpt::add_excerpts(episode, &mut output.findings);
    }
    (output, summary)
}

/// Drops the camera streams and the read problems of their files (`--no-media`).
fn drop_media(episode: &mut Episode) {
    let cameras: Vec<String> = episode.cameras().map(|s| s.name.clone()).collect();
    episode.streams.retain(|s| !cameras.contains(&s.name));
    episode.read_issues.retain(|issue| {
        issue
            .stream
            .as_ref()
            .is_none_or(|stream| !cameras.contains(stream))
    });
}

fn decode_and_check(
    runner: &Runner,
    episode: &mut Episode,
    entry: &EpisodeEntry,
    run: &PixelOptions,
) -> (CheckOutput, EpisodeSummary) {
    if run.no_media {
        drop_media(episode);
    }
    let settings = runner.settings();
    let (pixel_checks, content_sync) = wants(settings, runner, episode, run);
    if episode.cameras().next().is_none()
        || (!pixel_checks && !content_sync && run.thumbnails.is_none())
    {
        return runner.check_episode(episode);
    }
    let motion_camera = content_sync
        .then(|| roboqc_pixels::motion_energy_camera(episode))
        .flatten();
    let request = EpisodeRequest {
        frames: DecodeRequest {
            budget: if pixel_checks {
                settings.spec.pixels.frames_per_camera
            } else {
                0
            },
            all_frames: run.all_frames && pixel_checks,
            ..DecodeRequest::default()
        },
        motion_energy_window: motion_camera.as_deref().and_then(|camera| {
            roboqc_checks::content_sync::motion_window(
                episode,
                camera,
                settings.spec.pixels.content_sync_window_secs,
            )
        }),
        motion_energy_camera: motion_camera,
    };
    let reader = roboqc_formats::StoredFrames::for_episode(episode.meta.episode_index);
    let decoded = roboqc_pixels::decode_episode_with(episode, &request, &reader);
    // An episode without a single decoded frame gets no thumbnail, and no warning: why its
    // cameras did not decode is already a finding.
    let any_frame = decoded
        .thumbnails
        .iter()
        .any(|(_, row)| row.iter().any(Option::is_some));
    if let (Some(dir), true) = (&run.thumbnails, any_frame) {
        let path = thumbnail_path(dir, entry);
        if let Err(error) = decoded.write_thumbnail(&path) {
            eprintln!("warning: episode {}: {error}", entry.id);
        }
    }
    runner.check_episode_with_pixels(episode, Some(&decoded.pixels))
}
