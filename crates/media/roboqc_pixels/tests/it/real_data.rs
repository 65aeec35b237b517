//! Opt-in: the real LeRobot videos in `shared/data/real` decode and are checked.
//! Run with `ROBOQC_REAL_DATA_DIR=/path/to/real cargo test -p roboqc_pixels`.

use std::path::PathBuf;

use roboqc_checks::content_sync::{estimate, motion_window};
use roboqc_checks::{Runner, Selection, Settings};
use roboqc_lerobot::LeRobotDataset;
use roboqc_model::ReadOptions;
use roboqc_pixels::{DecodeRequest, EpisodeRequest, decode_episode, motion_energy_camera};

fn real_dir() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("ROBOQC_REAL_DATA_DIR") {
        return Some(PathBuf::from(dir));
    }
    eprintln!("skipped: set ROBOQC_REAL_DATA_DIR to run the real-data tests");
    None
}

fn check_videos(name: &str, episodes: &[u64]) -> Vec<(u64, Vec<String>)> {
    let Some(root) = real_dir().map(|dir| dir.join(name)) else {
        return Vec::new();
    };
    let dataset = LeRobotDataset::open(&root, &ReadOptions::default()).unwrap();
    let runner = Runner::new(
        Settings::defaults(),
        Selection::new(&["P".to_owned()], &[]).unwrap(),
    );
    let mut out = Vec::new();
    for entry in dataset
        .entries()
        .iter()
        .filter(|e| episodes.contains(&e.index))
    {
        let mut episode = dataset.read_episode(entry).unwrap();
        let decoded = decode_episode(
            &episode,
            &EpisodeRequest {
                frames: DecodeRequest::default(),
                motion_energy_camera: None,
                motion_energy_window: None,
            },
        );
        assert_eq!(decoded.pixels.cameras.len(), 1, "{name} {}", entry.id);
        let camera = &decoded.pixels.cameras[0];
        assert!(
            camera.failures.is_empty(),
            "{name} {}: {:?}",
            entry.id,
            camera.failures
        );
        assert_eq!(camera.frames.len(), camera.requested.len());
        assert!(decoded.thumbnails[0].1.iter().all(Option::is_some));
        let (output, _) = runner.check_episode_with_pixels(&mut episode, Some(&decoded.pixels));
        out.push((
            entry.index,
            output
                .findings
                .iter()
                .map(|f| format!("{} {}", f.code, f.message))
                .collect(),
        ));
    }
    out
}

#[test]
fn g1_av1_videos_decode_and_pass_the_pixel_checks() {
    for (episode, findings) in check_videos("g1_lerobot_v21", &[1, 2, 4]) {
        // Well-lit, sharp, fixed head camera: nothing to report (checked by eye on thumbnails).
        assert!(findings.is_empty(), "episode {episode}: {findings:#?}");
    }
}

#[test]
fn open50_mpeg4_videos_decode_and_are_checked() {
    let results = check_videos("open50_lerobot_v30", &[0, 3, 4]);
    if results.is_empty() {
        return;
    }
    assert_eq!(results.len(), 3);
    for (episode, findings) in &results {
        eprintln!("open50 episode {episode}: {findings:#?}");
    }
}

/// Content-based sync on the real g1 head camera (AV1, a keyframe every 2 frames), decoding only
/// the spec's default window, as `roboqc check` does: the window's frames are measured and
/// nothing else, and the estimate is made from them.
#[test]
fn g1_content_sync_measures_its_window() {
    let Some(root) = real_dir().map(|dir| dir.join("g1_lerobot_v21")) else {
        return;
    };
    let dataset = LeRobotDataset::open(&root, &ReadOptions::default()).unwrap();
    let secs = Settings::defaults().spec.pixels.content_sync_window_secs;
    for entry in dataset
        .entries()
        .iter()
        .filter(|e| [1, 2, 4].contains(&e.index))
    {
        let episode = dataset.read_episode(entry).unwrap();
        let camera = motion_energy_camera(&episode).unwrap();
        let window = motion_window(&episode, &camera, secs);
        let decoded = decode_episode(
            &episode,
            &EpisodeRequest {
                frames: DecodeRequest::default(),
                motion_energy_camera: Some(camera.clone()),
                motion_energy_window: window,
            },
        );
        let pixels = decoded.pixels.camera(&camera).unwrap();
        let energy = pixels.motion_energy.as_ref().unwrap();
        let measured = energy.iter().filter(|e| e.is_finite()).count();
        let lag = estimate(&episode, pixels);
        eprintln!(
            "g1 episode {}: window {window:?} of {} frames, {measured} measured, {} through the decoder, estimate {lag:?}",
            entry.index,
            energy.len(),
            decoded.decoded_frames
        );
        let (first, end) = window.unwrap();
        assert_eq!(end - first, (secs * 30.0) as usize);
        // From the keyframe at or before the window's first frame: at most 1 frame earlier.
        assert!(
            (end - first - 1..=end - first).contains(&measured),
            "{measured}"
        );
        assert!(
            decoded.decoded_frames < energy.len(),
            "{}",
            decoded.decoded_frames
        );
        assert!(lag.is_some());
    }
}
