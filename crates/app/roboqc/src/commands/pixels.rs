//! Pixels for `roboqc check`: decodes what the selected checks need (sampled frames for the
//! pixel checks, every frame of one camera for content-based sync), writes the episode
//! thumbnails, and hands the decoded frames to the checks.
//!
//! The options are set once per process by `check` ([`configure`]); every other caller of the
//! shared episode path (`watch`) gets the spec's sampling without thumbnails.
//!
//! Frames kept inside a bag, a TFRecord or a parquet table are read back through
//! `roboqc_formats::StoredFrames`, handed to `roboqc_pixels` as a `FrameReader`: the decoder
//! (media layer) cannot depend on the format crates, and this way sampling, thumbnails, failures
//! and motion energy stay in one place for every storage (`roboqc_model::FrameReader` says why).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{Context, Result};
use roboqc_checks::{CheckOutput, EpisodeSummary, Runner, Settings};
use roboqc_model::{Episode, EpisodeEntry, TimeProvenance};
use roboqc_pixels::{DecodeRequest, EpisodeRequest};

use crate::cli::CheckArgs;

/// How camera frames are decoded in this process.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub(crate) struct PixelRun {
    /// `--all-frames`.
    pub all_frames: bool,
    /// `--thumbnails DIR` (or the `thumbnails` folder beside the `-o` report).
    pub thumbnails: Option<PathBuf>,
}

static PIXEL_RUN: OnceLock<PixelRun> = OnceLock::new();

/// Sets this process's pixel options from `roboqc check`'s arguments and creates the thumbnail
/// folder.
pub(crate) fn configure(args: &CheckArgs) -> Result<()> {
    // By default beside the report, when its folder exists (a report that cannot be written
    // is reported as such, not hidden by creating its folder here).
    let thumbnails = args.thumbnails.clone().or_else(|| {
        args.output
            .as_ref()
            .and_then(|report| match report.parent() {
                Some(dir) if dir.as_os_str().is_empty() => Some(PathBuf::from("thumbnails")),
                Some(dir) if dir.is_dir() => Some(dir.join("thumbnails")),
                Some(_) => None,
                None => Some(PathBuf::from("thumbnails")),
            })
    });
    if let Some(dir) = &thumbnails {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the thumbnail folder {}", dir.display()))?;
    }
    // `check` runs once per process; a second call keeps the first options.
    let _ = PIXEL_RUN.set(PixelRun {
        all_frames: args.all_frames,
        thumbnails,
    });
    Ok(())
}

fn pixel_run() -> &'static PixelRun {
    static DEFAULT: PixelRun = PixelRun {
        all_frames: false,
        thumbnails: None,
    };
    PIXEL_RUN.get().unwrap_or(&DEFAULT)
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

/// The thumbnail written for an episode in this run, if one was.
pub(crate) fn thumbnail_of(entry: &EpisodeEntry) -> Option<PathBuf> {
    let path = thumbnail_path(pixel_run().thumbnails.as_deref()?, entry);
    path.is_file().then_some(path)
}

/// What decoding needs, from the spec and the selection.
fn wants(settings: &Settings, runner: &Runner, episode: &Episode) -> (bool, bool) {
    let pixels = &settings.spec.pixels;
    let pixel_checks =
        runner.selects("P") && (pixels.frames_per_camera > 0 || pixel_run().all_frames);
    let nominal = episode
        .streams
        .iter()
        .any(|stream| stream.timestamps.provenance == TimeProvenance::Nominal);
    let content_sync = pixels.content_sync && runner.selects("T006") && nominal;
    (pixel_checks, content_sync)
}

/// Decodes what the selected checks need, writes the thumbnail, and checks the episode.
pub(crate) fn check_episode(
    runner: &Runner,
    episode: &mut Episode,
    entry: &EpisodeEntry,
) -> (CheckOutput, EpisodeSummary) {
    let run = pixel_run();
    let settings = runner.settings();
    let (pixel_checks, content_sync) = wants(settings, runner, episode);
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
    if let Some(dir) = &run.thumbnails {
        let path = thumbnail_path(dir, entry);
        if let Err(error) = decoded.write_thumbnail(&path) {
            eprintln!("warning: episode {}: {error}", entry.id);
        }
    }
    runner.check_episode_with_pixels(episode, Some(&decoded.pixels))
}
