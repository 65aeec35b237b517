//! Benchmark of the pixel path (`bench/pixels.sh` runs it): for one video, decode every frame
//! (frames/s), then the pixel checks of an episode with `cameras` copies of that video as its
//! cameras, sampled as `roboqc check` does (wall-clock for the whole episode).
//!
//! The "pixel checks" line is what `roboqc check --select P` does per episode: decode the
//! sampled frames (`decode_episode`, the spec's default budget), then the runner with the `P`
//! checks (`check_episode_with_pixels`). "checking" is the runner's share (the checks, the
//! role overrides and the episode summary; the episode copy it works on is made before the
//! clock starts). With every check selected, `roboqc check` does more for an episode with
//! nominal timestamps (every LeRobot episode, and this one): content-based sync decodes every
//! frame of one camera over the spec's window (`[pixels] content_sync_window_secs`) for T006,
//! and with `-o`/`--thumbnails` it writes the thumbnail; the "as `roboqc check`" line measures
//! that too.
//!
//! `cargo run --release -p roboqc_pixels --example pixel_bench -- VIDEO [CAMERAS]`

use std::time::Instant;

use roboqc_checks::content_sync::motion_window;
use roboqc_checks::{Runner, Selection, Settings};
use roboqc_model::{Episode, FrameData, FrameSource, Stream, StreamData, Timestamps};
use roboqc_pixels::{
    DecodeRequest, EpisodeRequest, decode_camera, decode_episode, motion_energy_camera, probe_video,
};

fn camera(name: String, path: &str, count: usize, fps: f64) -> Stream {
    Stream {
        name,
        timestamps: Timestamps::nominal(count, fps),
        frame_index: None,
        unit: None,
        data: StreamData::Frames(FrameData {
            source: FrameSource::Video {
                path: path.into(),
                from_secs: 0.0,
                to_secs: None,
            },
            count,
            size: None,
            encoding: None,
        }),
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next() else {
        eprintln!("usage: pixel_bench VIDEO [CAMERAS]");
        std::process::exit(2);
    };
    let cameras: usize = args.next().and_then(|c| c.parse().ok()).unwrap_or(3);
    let probe = match probe_video(path.as_ref()) {
        Ok(probe) => probe,
        Err(error) => {
            eprintln!("{error}");
            std::process::exit(2);
        }
    };
    let count = probe.frames as usize;
    let one = camera("cam".into(), &path, count, probe.fps);
    for threads in [1, 2] {
        let started = Instant::now();
        let all = decode_camera(
            &one,
            &DecodeRequest {
                all_frames: true,
                threads,
                ..DecodeRequest::default()
            },
        );
        let secs = started.elapsed().as_secs_f64();
        let decoded = all.map_or(0, |d| d.pixels.frames.len());
        println!(
            "{}: {}x{} {} frames, decode every frame to luma, {threads} thread(s): {secs:.3} s, {:.0} frames/s",
            probe.codec,
            probe.width,
            probe.height,
            decoded,
            decoded as f64 / secs
        );
    }
    let episode = Episode {
        streams: (0..cameras)
            .map(|i| {
                camera(
                    format!("observation.images.cam{i}"),
                    &path,
                    count,
                    probe.fps,
                )
            })
            .collect(),
        ..Episode::default()
    };
    let runner = Runner::new(
        Settings::defaults(),
        Selection::new(&["P".to_owned()], &[]).unwrap_or_else(|e| panic!("{e}")),
    );
    let mut checked = episode.clone();
    let started = Instant::now();
    let decoded = decode_episode(&episode, &EpisodeRequest::default());
    let decode_secs = started.elapsed().as_secs_f64();
    let (output, _) = runner.check_episode_with_pixels(&mut checked, Some(&decoded.pixels));
    let total = started.elapsed().as_secs_f64();
    let frames: usize = decoded.pixels.cameras.iter().map(|c| c.frames.len()).sum();
    println!(
        "{}: pixel checks of a {:.0} s episode with {cameras} cameras ({frames} sampled frames, {} through the decoder): {total:.3} s ({decode_secs:.3} s decoding, {:.3} s checking, {} findings)",
        probe.codec,
        count as f64 / probe.fps,
        decoded.decoded_frames,
        total - decode_secs,
        output.findings.len()
    );
    as_roboqc_check(&probe.codec, &episode);
    compare_threads(&probe.codec, &episode, cameras);
}

/// The same episode as `roboqc check -o report.json` (every check selected) handles it: the
/// sampled frames plus every frame of one camera's window for content-based sync (the
/// timestamps are nominal), all the checks, and the thumbnail written.
fn as_roboqc_check(codec: &str, episode: &Episode) {
    let runner = Runner::new(
        Settings::defaults(),
        Selection::new(&[], &[]).unwrap_or_else(|e| panic!("{e}")),
    );
    let folder = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let mut checked = episode.clone();
    let (first, end) = window(episode);
    let started = Instant::now();
    let decoded = decode_episode(
        episode,
        &EpisodeRequest {
            frames: DecodeRequest::default(),
            motion_energy_window: Some((first, end)),
            motion_energy_camera: motion_energy_camera(episode),
        },
    );
    let decode_secs = started.elapsed().as_secs_f64();
    if let Err(error) = decoded.write_thumbnail(&folder.path().join("episode.png")) {
        eprintln!("thumbnail: {error}");
    }
    let thumbnail_secs = started.elapsed().as_secs_f64() - decode_secs;
    let (output, _) = runner.check_episode_with_pixels(&mut checked, Some(&decoded.pixels));
    let total = started.elapsed().as_secs_f64();
    println!(
        "{codec}: as `roboqc check` with every check (content-based sync decodes {} frames of one camera) and the thumbnail: {total:.3} s ({decode_secs:.3} s decoding, {} through the decoder; {thumbnail_secs:.3} s thumbnail; {:.3} s checking, {} findings)",
        end - first,
        decoded.decoded_frames,
        total - decode_secs - thumbnail_secs,
        output.findings.len()
    );
}

/// The bench videos' frame rate (`bench/pixels.sh`).
const FPS: f64 = 30.0;

/// The frames content-based sync decodes with the spec's default window: `motion_window`'s
/// choice needs the robot's speed, which this camera-only episode lacks, so a window of the
/// same length in the middle of the episode (the cost is the same wherever it lies).
fn window(episode: &Episode) -> (usize, usize) {
    let secs = Settings::defaults().spec.pixels.content_sync_window_secs;
    let camera = motion_energy_camera(episode).unwrap_or_default();
    if let Some(window) = motion_window(episode, &camera, secs) {
        return window;
    }
    let count = episode
        .stream(&camera)
        .map_or(0, |s| s.timestamps.nanos.len());
    let frames = ((secs * FPS).round() as usize).min(count);
    let first = (count - frames) / 2;
    (first, first + frames)
}

/// Decoder threading with several cameras: the episode decode in `main` runs the cameras in
/// parallel with 2 decoder threads each; this runs them with 1 thread each in parallel, and with
/// 2 threads each in turn.
fn compare_threads(codec: &str, episode: &Episode, cameras: usize) {
    for (threads, parallel) in [(1, true), (2, false)] {
        let started = Instant::now();
        let request = DecodeRequest {
            threads,
            ..DecodeRequest::default()
        };
        let through: usize = if parallel {
            use rayon::prelude::*;
            episode
                .streams
                .par_iter()
                .filter_map(|s| decode_camera(s, &request))
                .map(|d| d.decoded_frames)
                .sum()
        } else {
            episode
                .streams
                .iter()
                .filter_map(|s| decode_camera(s, &request))
                .map(|d| d.decoded_frames)
                .sum()
        };
        println!(
            "{}: the same {cameras} cameras with {threads} decoder thread(s) each, {}: {:.3} s decoding ({through} through the decoder)",
            codec,
            if parallel {
                "in parallel"
            } else {
                "one after another"
            },
            started.elapsed().as_secs_f64()
        );
    }
}
