//! Pixel checks at their thresholds, on synthetic decoded frames (no I/O): just inside the
//! green zone no finding, just past it the finding.

use roboqc_checks::{CheckOutput, Runner, Selection, Settings, Severity};
use roboqc_model::{
    CameraPixels, DecodedFrame, DepthImage, EpisodePixels, FrameFailure, FrameImage, LumaImage,
};
use roboqc_testkit::EpisodeBuilder;

fn run(select: &str, camera: CameraPixels) -> CheckOutput {
    let mut episode = EpisodeBuilder::clean(2.0, 30.0).build();
    let pixels = EpisodePixels {
        cameras: vec![camera],
    };
    let runner = Runner::new(
        Settings::defaults(),
        Selection::new(&[select.to_owned()], &[]).unwrap(),
    );
    runner
        .check_episode_with_pixels(&mut episode, Some(&pixels))
        .0
}

fn camera(frames: Vec<FrameImage>, depth: bool) -> CameraPixels {
    let count = frames.len();
    CameraPixels {
        stream: "observation.images.wrist".to_owned(),
        depth,
        frame_count: 61,
        requested: (0..count).map(|i| i * 10).collect(),
        frames: frames
            .into_iter()
            .enumerate()
            .map(|(i, image)| DecodedFrame {
                index: i * 10,
                image,
            })
            .collect(),
        ..CameraPixels::default()
    }
}

fn grey(value: u8) -> FrameImage {
    FrameImage::Luma(LumaImage::new(64, 48, vec![value; 64 * 48]).unwrap())
}

#[test]
fn black_frames_at_the_mean_boundary() {
    // Mean 10 with no spread is black (at the limit); mean 11 is not (it is flat: P005's).
    let black = run("P002", camera(vec![grey(10), grey(120)], false));
    assert_eq!(black.findings.len(), 1, "{:#?}", black.findings);
    assert_eq!(black.findings[0].severity, Severity::Fail); // 50% > 10%
    let dim = run("P002", camera(vec![grey(11), grey(120)], false));
    assert!(dim.findings.is_empty(), "{:#?}", dim.findings);
}

#[test]
fn depth_holes_at_the_warn_boundary() {
    let depth = |invalid: usize| {
        let mut metres = vec![1.0_f32; 100];
        for m in metres.iter_mut().take(invalid) {
            *m = f32::NAN;
        }
        FrameImage::Depth(DepthImage {
            width: 10,
            height: 10,
            metres,
        })
    };
    assert!(
        run("P007", camera(vec![depth(10)], true))
            .findings
            .is_empty()
    );
    let warn = run("P007", camera(vec![depth(11)], true));
    assert_eq!(
        warn.findings[0].severity,
        Severity::Warn,
        "{:#?}",
        warn.findings
    );
    let fail = run("P007", camera(vec![depth(31)], true));
    assert_eq!(fail.findings[0].severity, Severity::Fail);
}

#[test]
fn undecodable_frames_any_warns_and_a_dead_source_fails() {
    let mut one_bad = camera(vec![grey(120); 60], false);
    one_bad.requested.push(600);
    one_bad.failures.push(FrameFailure {
        index: Some(600),
        path: None,
        message: "frame 600 did not come out".to_owned(),
    });
    let out = run("P001", one_bad);
    assert_eq!(
        out.findings[0].severity,
        Severity::Warn,
        "{:#?}",
        out.findings
    ); // 1 of 61 < 2%
    let mut dead = camera(Vec::new(), false);
    dead.failures.push(FrameFailure {
        index: None,
        path: None,
        message: "cannot open the video".to_owned(),
    });
    let out = run("P001", dead);
    assert_eq!(out.findings[0].severity, Severity::Fail);
    assert!(
        run("P001", camera(vec![grey(120)], false))
            .findings
            .is_empty()
    );
}

#[test]
fn without_pixels_the_pixel_checks_say_nothing_and_image_is_left_out() {
    let mut episode = EpisodeBuilder::clean(2.0, 30.0).build();
    let runner = Runner::new(
        Settings::defaults(),
        Selection::new(&["P".to_owned()], &[]).unwrap(),
    );
    let out = runner.check_episode(&mut episode).0;
    assert!(out.findings.is_empty());
    assert!(
        out.unavailable
            .contains_key(&roboqc_checks::score::Component::Image)
    );
}
