//! The pixel checks on frames decoded from the fixtures: each defect video raises its check and
//! only its check; the clean videos raise none.

use roboqc_checks::{CheckOutput, Runner, Selection, Settings, Severity};
use roboqc_pixels::{DecodeRequest, EpisodeRequest, decode_episode};

use crate::{camera, episode, fixture};

fn check(video: &str, budget: usize) -> CheckOutput {
    let mut episode = episode(
        vec![camera("observation.images.top", fixture(video), 60)],
        None,
    );
    let request = EpisodeRequest {
        frames: DecodeRequest {
            budget,
            ..DecodeRequest::default()
        },
        motion_energy_camera: None,
        motion_energy_window: None,
    };
    let decoded = decode_episode(&episode, &request);
    let runner = Runner::new(
        Settings::defaults(),
        Selection::new(&["P".to_owned()], &[]).unwrap(),
    );
    runner
        .check_episode_with_pixels(&mut episode, Some(&decoded.pixels))
        .0
}

fn codes(out: &CheckOutput, at_least: Severity) -> Vec<&'static str> {
    let mut codes: Vec<&str> = out
        .findings
        .iter()
        .filter(|f| f.severity >= at_least)
        .map(|f| f.code)
        .collect();
    codes.dedup();
    codes
}

#[test]
fn clean_videos_pass_every_pixel_check() {
    for video in [
        "clean_h264.mp4",
        "clean_av1.mp4",
        "clean_hevc.mp4",
        "clean_mpeg4.mp4",
    ] {
        let out = check(video, 32);
        assert!(out.findings.is_empty(), "{video}: {:#?}", out.findings);
        assert!(
            (out.components[&roboqc_checks::score::Component::Image] - 1.0).abs() < 1e-9,
            "{video}"
        );
    }
}

#[test]
fn each_defect_raises_its_own_check() {
    for (video, code, severity) in [
        ("blurry_h264.mp4", "P004", Severity::Fail),
        ("black_h264.mp4", "P002", Severity::Fail),
        ("dark_h264.mp4", "P005", Severity::Fail),
        ("frozen_h264.mp4", "P003", Severity::Fail),
        ("shaking_h264.mp4", "P006", Severity::Warn),
        ("truncated_h264.mp4", "P001", Severity::Fail),
    ] {
        let out = check(video, 32);
        let raised = codes(&out, Severity::Warn);
        assert_eq!(raised, vec![code], "{video}: {:#?}", out.findings);
        let finding = out.findings.iter().find(|f| f.code == code).unwrap();
        assert!(finding.severity >= severity, "{video}: {finding:#?}");
        assert!(!finding.hint.is_empty());
        assert!(
            out.components[&roboqc_checks::score::Component::Image] <= 0.75,
            "{video}"
        );
    }
}

#[test]
fn all_frames_judges_every_frame() {
    let out = check("frozen_h264.mp4", usize::MAX);
    let finding = out.findings.iter().find(|f| f.code == "P003").unwrap();
    // Frames 15-59 are one image: 45 frames, 1.47 s at 30 fps.
    assert!(
        (finding.value.unwrap() - 44.0 / 30.0).abs() < 0.05,
        "{finding:#?}"
    );
    assert!(
        finding.message.contains("all 60 frames"),
        "{}",
        finding.message
    );
}
