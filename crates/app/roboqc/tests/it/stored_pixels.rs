//! Frames stored inside bags, `TFRecord` files and LeRobot tables reach the pixel checks: read back by
//! `roboqc_formats::StoredFrames`, decoded by `roboqc_pixels`, judged by the `P` checks, through
//! the library and through `roboqc check`.
//!
//! Fixtures: `crates/formats/roboqc_rosbag/tests/fixtures/pixels/` (rosbags' rosbag2 and ROS 1
//! writers, `scripts/make_ros_fixtures.py --pixels`) and
//! `crates/formats/roboqc_rlds/tests/fixtures/pixels/` (the `tfrecord` package's writer,
//! `scripts/make_rlds_fixtures.py`) and `crates/app/roboqc/tests/fixtures/lerobot_images/`
//! (pyarrow, `scripts/make_sample_dataset.py --images`); each README says what was injected where.

use std::path::{Path, PathBuf};

use roboqc_formats::{FormatChoice, StoredFrames};
use roboqc_model::{Episode, FrameImage, ReadOptions};
use roboqc_pixels::{DecodeRequest, Decoded, EpisodeRequest, FramePlan};

use super::{check_json, episode, pixel_findings, workspace};

fn ros_fixture(name: &str) -> PathBuf {
    workspace()
        .join("crates/formats/roboqc_rosbag/tests/fixtures/pixels")
        .join(name)
}

fn lerobot_images() -> PathBuf {
    workspace().join("crates/app/roboqc/tests/fixtures/lerobot_images")
}

fn rlds_fixture() -> PathBuf {
    workspace().join("crates/formats/roboqc_rlds/tests/fixtures/pixels")
}

/// Every episode of the dataset at `path`.
fn episodes(path: &Path) -> Vec<Episode> {
    let dataset = roboqc_formats::open(path, FormatChoice::Auto, &ReadOptions::default()).unwrap();
    dataset
        .entries()
        .iter()
        .map(|entry| dataset.read_episode(entry).unwrap())
        .collect()
}

/// One camera of `episode` decoded through the formats' frame reader.
fn decode(episode: &Episode, camera: &str, request: &DecodeRequest) -> Decoded {
    let stream = episode.stream(camera).unwrap();
    let reader = StoredFrames::for_episode(episode.meta.episode_index);
    roboqc_pixels::decode_camera_with(stream, request, &reader).unwrap()
}

fn budget(frames: usize) -> DecodeRequest {
    DecodeRequest {
        budget: frames,
        ..DecodeRequest::default()
    }
}

#[test]
fn bag_messages_decode_only_the_sampled_frames() {
    let episode = &episodes(&ros_fixture("defects_mcap"))[0];
    // 24 frames, a budget of 8: two bursts of 4 and the middle frame, nothing else read.
    let decoded = decode(episode, "/camera/color/image_raw", &budget(8));
    let plan = FramePlan::new(24, 8, false);
    assert_eq!(decoded.pixels.requested, plan.frames);
    assert_eq!(decoded.decoded_frames, plan.frames.len());
    let indices: Vec<usize> = decoded.pixels.frames.iter().map(|f| f.index).collect();
    assert_eq!(indices, plan.frames);
    assert!(
        decoded.pixels.failures.is_empty(),
        "{:?}",
        decoded.pixels.failures
    );
    assert_eq!(decoded.thumbnails.iter().flatten().count(), 3);
    // The truncated JPEG (frame 5) is a failure of that frame only.
    let compressed = decode(episode, "/camera/color/image_raw/compressed", &budget(32));
    assert_eq!(compressed.pixels.frames.len(), 23);
    let failed: Vec<Option<usize>> = compressed.pixels.failures.iter().map(|f| f.index).collect();
    assert_eq!(failed, vec![Some(5)]);
    // 16UC1 depth arrives as metres, the zero columns invalid.
    let depth = decode(episode, "/camera/depth/image_raw", &budget(32));
    assert!(depth.pixels.depth);
    let Some(FrameImage::Depth(first)) = depth.pixels.frames.first().map(|f| &f.image) else {
        panic!("depth frames are depth");
    };
    let invalid = first.metres.iter().filter(|m| m.is_nan()).count();
    assert_eq!(invalid, 24 * 8);
    assert!(
        first
            .metres
            .iter()
            .filter(|m| !m.is_nan())
            .all(|m| (0.5..1.5).contains(m))
    );
}

#[test]
fn ros1_mono16_and_compressed_depth_are_depth_and_bgr8_is_colour() {
    let episode = &episodes(&ros_fixture("clean.bag"))[0];
    let depth = decode(episode, "/camera/depth/image_raw", &budget(32));
    assert!(depth.pixels.depth);
    assert_eq!(depth.pixels.frames.len(), 12);
    assert!(depth.pixels.frames.iter().all(|frame| matches!(
        &frame.image,
        FrameImage::Depth(d) if d.metres.iter().all(|m| (0.5..1.5).contains(m))
    )));
    // The same depth through compressed_depth_image_transport: 16UC1 millimetres, and 32FC1
    // quantised inverse depth (to within its quantisation, ~1 mm at 1.5 m).
    let raw: Vec<f32> = match &depth.pixels.frames[0].image {
        FrameImage::Depth(d) => d.metres.clone(),
        FrameImage::Luma(_) => panic!("depth frames are depth"),
    };
    for (topic, tolerance) in [
        ("/camera/depth/image_raw/compressedDepth", 1e-6),
        ("/camera/depth_registered/image_raw/compressedDepth", 2e-3),
    ] {
        let compressed = decode(episode, topic, &budget(32));
        assert!(compressed.pixels.depth, "{topic}");
        assert!(
            compressed.pixels.failures.is_empty(),
            "{topic}: {:?}",
            compressed.pixels.failures
        );
        assert_eq!(compressed.pixels.frames.len(), 12, "{topic}");
        let FrameImage::Depth(first) = &compressed.pixels.frames[0].image else {
            panic!("{topic} is depth");
        };
        assert_eq!(first.metres.len(), raw.len());
        assert!(
            first
                .metres
                .iter()
                .zip(&raw)
                .all(|(a, b)| (a - b).abs() < tolerance),
            "{topic}"
        );
    }
    let colour = decode(episode, "/camera/rgb/image_raw", &budget(32));
    assert!(!colour.pixels.depth);
    assert!(colour.pixels.failures.is_empty());
    assert!(colour.pixels.frames.iter().all(|frame| matches!(
        &frame.image,
        FrameImage::Luma(luma) if (luma.width, luma.height) == (32, 24)
    )));
}

#[test]
fn rlds_records_give_sampled_frames_and_motion_energy() {
    let all = episodes(&rlds_fixture());
    let clean = &all[0];
    let decoded = decode(clean, "observation/image_0", &budget(8));
    let plan = FramePlan::new(20, 8, false);
    assert_eq!(decoded.decoded_frames, plan.frames.len());
    assert_eq!(decoded.pixels.frames.len(), plan.frames.len());
    // Content-based sync: every frame's motion energy (noise frames: all well above 0).
    let request = EpisodeRequest {
        frames: budget(8),
        motion_energy_camera: Some("observation/image_0".to_owned()),
        motion_energy_window: None,
    };
    let reader = StoredFrames::for_episode(clean.meta.episode_index);
    let out = roboqc_pixels::decode_episode_with(clean, &request, &reader);
    let camera = out.pixels.camera("observation/image_0").unwrap();
    let energy = camera.motion_energy.as_ref().unwrap();
    assert_eq!(energy.len(), 20);
    assert!(energy.iter().skip(1).all(|&e| e > 10.0), "{energy:?}");
    // image_1 is declared absent and holds one repeated placeholder: not judged.
    assert!(out.pixels.camera("observation/image_1").is_none());
    assert!(
        out.skipped
            .iter()
            .any(|(name, reason)| name == "observation/image_1" && reason.contains("placeholder"))
    );
    // The truncated JPEG of the second episode.
    let damaged = decode(&all[1], "observation/image_0", &budget(32));
    let failed: Vec<Option<usize>> = damaged.pixels.failures.iter().map(|f| f.index).collect();
    assert_eq!(failed, vec![Some(7)]);
}

#[test]
fn lerobot_image_cells_decode() {
    let all = episodes(&workspace().join("crates/formats/roboqc_lerobot/tests/fixtures/v30"));
    // Episode 1 shares its parquet file with episode 0: only its own 5 rows are its frames.
    let second = &all[1];
    let decoded = decode(second, "observation.images.wrist", &budget(32));
    assert!(
        decoded.pixels.failures.is_empty(),
        "{:?}",
        decoded.pixels.failures
    );
    assert_eq!(decoded.pixels.frames.len(), 5);
    assert!(decoded.pixels.frames.iter().all(|frame| matches!(
        &frame.image,
        FrameImage::Luma(luma) if (luma.width, luma.height) == (2, 2)
    )));
    assert_eq!(decoded.thumbnails.iter().flatten().count(), 3);
}

#[test]
fn lerobot_image_features_read_only_the_sampled_rows() {
    let all = episodes(&lerobot_images());
    let second = &all[1];
    let count = 80;
    let decoded = decode(second, "observation.images.top", &budget(8));
    let plan = FramePlan::new(count, 8, false);
    assert_eq!(decoded.pixels.frame_count, count);
    assert_eq!(decoded.decoded_frames, plan.frames.len());
    let indices: Vec<usize> = decoded.pixels.frames.iter().map(|f| f.index).collect();
    assert_eq!(indices, plan.frames);
    assert!(decoded.pixels.frames.iter().all(|frame| matches!(
        &frame.image,
        FrameImage::Luma(luma) if (luma.width, luma.height) == (96, 72)
    )));
}

#[test]
fn check_judges_the_pixels_of_lerobot_image_features() {
    let thumbnails = tempfile::tempdir().unwrap();
    let dir = thumbnails.path().to_str().unwrap();
    let report = check_json(&lerobot_images(), &["--no-db", "--thumbnails", dir], 0);
    for index in [0, 1] {
        let clean = episode(&report, index);
        assert!(pixel_findings(clean).is_empty(), "{clean}");
        assert!(clean["components"].get("image").is_some(), "{clean}");
    }
    let png = image_size(&thumbnails.path().join("episode_000000.png"));
    assert_eq!(png.1, 2 * 160 + 3 * 4);
}

#[test]
fn check_judges_the_pixels_of_a_bag() {
    let thumbnails = tempfile::tempdir().unwrap();
    let dir = thumbnails.path().to_str().unwrap();
    let report = check_json(
        &ros_fixture("defects_mcap"),
        &["--no-db", "--thumbnails", dir],
        1,
    );
    let found = pixel_findings(episode(&report, 0));
    let expect = |severity: &str, check: &str, stream: &str| {
        (severity.to_owned(), check.to_owned(), stream.to_owned())
    };
    assert_eq!(
        found,
        vec![
            expect("fail", "black_frames", "/camera/color/image_raw"),
            expect(
                "fail",
                "undecodable_frames",
                "/camera/color/image_raw/compressed"
            ),
            expect("warn", "depth_holes", "/camera/depth/image_raw"),
        ]
    );
    // One PNG, a row of first/middle/last per camera (3 cameras × 160 px + gaps).
    let png = image_size(&thumbnails.path().join("defects_mcap.png"));
    assert_eq!(png.1, 3 * 160 + 4 * 4);

    let clean = check_json(&ros_fixture("clean.bag"), &["--no-db"], 0);
    let clean = episode(&clean, 0);
    assert!(pixel_findings(clean).is_empty(), "{clean}");
    assert!(clean["components"].get("image").is_some(), "{clean}");
}

#[test]
fn check_judges_the_pixels_of_rlds_records() {
    let report = check_json(&rlds_fixture(), &["--no-db"], 1);
    let clean = episode(&report, 0);
    assert!(pixel_findings(clean).is_empty(), "{clean}");
    assert!(clean["components"].get("image").is_some(), "{clean}");
    // The placeholder camera (declared absent, one repeated image) is said to be not judged.
    let said = clean["findings"].as_array().unwrap().iter().any(|f| {
        f["code"] == "P001"
            && f["severity"] == "info"
            && f["stream"] == "observation/image_1"
            && f["message"]
                .as_str()
                .unwrap_or_default()
                .contains("is not judged")
    });
    assert!(said, "{clean}");
    assert_eq!(
        pixel_findings(episode(&report, 1)),
        vec![(
            "fail".to_owned(),
            "undecodable_frames".to_owned(),
            "observation/image_0".to_owned()
        )]
    );
    assert_eq!(
        pixel_findings(episode(&report, 2)),
        vec![(
            "fail".to_owned(),
            "black_frames".to_owned(),
            "observation/image_0".to_owned()
        )]
    );
}

/// Width and height from a PNG's IHDR.
fn image_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert!(
        bytes.starts_with(b"\x89PNG"),
        "{} is not a PNG",
        path.display()
    );
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (be(16), be(20))
}
