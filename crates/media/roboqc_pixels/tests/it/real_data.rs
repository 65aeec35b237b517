//! Opt-in: the real LeRobot videos in `shared/data/real` decode and are checked.
//! Run with `ROBOQC_REAL_DATA_DIR=/path/to/real cargo test -p roboqc_pixels`.

use std::path::PathBuf;

use roboqc_checks::{Runner, Selection, Settings};
use roboqc_lerobot::LeRobotDataset;
use roboqc_model::ReadOptions;
use roboqc_pixels::{DecodeRequest, EpisodeRequest, decode_episode};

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
