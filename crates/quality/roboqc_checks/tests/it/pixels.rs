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
        ..EpisodePixels::default()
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
fn undecodable_frames_hint_follows_where_the_frames_are_stored() {
    let damaged = || {
        let mut camera = camera(vec![grey(120); 2], false);
        camera.requested.push(600);
        camera.failures.push(FrameFailure {
            index: Some(600),
            path: None,
            message: "the JPEG ends before its end-of-image marker".to_owned(),
        });
        camera
    };
    let video = run("P001", damaged());
    assert!(
        video.findings[0].hint.contains("ffmpeg"),
        "{:?}",
        video.findings[0].hint
    );

    let mut episode = EpisodeBuilder::clean(2.0, 30.0).build();
    let stream = episode
        .streams
        .iter_mut()
        .find(|stream| stream.name == "observation.images.wrist")
        .expect("the clean episode has a wrist camera");
    let roboqc_model::StreamData::Frames(frames) = &mut stream.data else {
        panic!("the wrist camera is not a frame stream");
    };
    frames.source = roboqc_model::FrameSource::BagMessages {
        path: "bag".into(),
        topic: "/camera/image_raw".to_owned(),
        msg_type: "sensor_msgs/msg/CompressedImage".to_owned(),
        log_times: Vec::new(),
    };
    let runner = Runner::new(
        Settings::defaults(),
        Selection::new(&["P001".to_owned()], &[]).unwrap(),
    );
    let pixels = EpisodePixels {
        cameras: vec![damaged()],
        ..EpisodePixels::default()
    };
    let bag = runner
        .check_episode_with_pixels(&mut episode, Some(&pixels))
        .0;
    let hint = &bag.findings[0].hint;
    assert!(
        !hint.contains("ffmpeg") && hint.contains("re-record"),
        "{hint:?}"
    );
}

#[test]
fn a_camera_not_judged_is_said_as_info_and_scores_nothing() {
    let mut episode = EpisodeBuilder::clean(2.0, 30.0).build();
    let runner = Runner::new(
        Settings::defaults(),
        Selection::new(&["P".to_owned()], &[]).unwrap(),
    );
    let pixels = EpisodePixels {
        cameras: Vec::new(),
        not_judged: vec![(
            "/camera/bayer".to_owned(),
            "its `bayer_rggb8` images are not decoded".to_owned(),
        )],
    };
    let out = runner
        .check_episode_with_pixels(&mut episode, Some(&pixels))
        .0;
    assert_eq!(out.findings.len(), 1, "{:#?}", out.findings);
    assert_eq!(out.findings[0].severity, Severity::Info);
    assert!(
        out.findings[0]
            .message
            .contains("/camera/bayer is not judged: its `bayer_rggb8`")
    );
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

/// A colour camera named `stream` with the given frames at the given indices (of 61).
fn frames_at(stream: &str, frames: Vec<(usize, LumaImage)>) -> CameraPixels {
    CameraPixels {
        stream: stream.to_owned(),
        depth: false,
        frame_count: 61,
        requested: frames.iter().map(|(i, _)| *i).collect(),
        frames: frames
            .into_iter()
            .map(|(index, image)| DecodedFrame {
                index,
                image: FrameImage::Luma(image),
            })
            .collect(),
        ..CameraPixels::default()
    }
}

fn image(width: u32, height: u32, f: impl Fn(u32, u32) -> u8) -> LumaImage {
    let data = (0..height)
        .flat_map(|y| (0..width).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y))
        .collect();
    LumaImage::new(width, height, data).unwrap()
}

/// Deterministic pseudo-random texture (sharp, well exposed: mean ≈ 127, spread ≈ 250).
fn texture(x: u32, y: u32) -> u8 {
    let v = (x.wrapping_mul(2_654_435_761) ^ y.wrapping_mul(40_503)).wrapping_mul(2_246_822_519);
    (v >> 24) as u8
}

/// The texture seen `seed` steps later: every pixel different.
fn scene(seed: u32) -> LumaImage {
    image(64, 48, move |x, y| texture(x + 97 * seed, y + 31 * seed))
}

fn severities(out: &CheckOutput) -> Vec<Severity> {
    out.findings.iter().map(|f| f.severity).collect()
}

/// The clean episode's robot moves in two strokes (0–1 s, 1–2 s); frozen runs count only
/// while it moves, so runs sit where it does. Distinct scenes before and after the run.
fn frozen_run(first: usize, last: usize, frame: impl Fn(usize) -> LumaImage) -> CameraPixels {
    let mut frames = vec![(first.wrapping_sub(1), scene(1000))];
    frames.retain(|(i, _)| *i < first);
    frames.extend((first..=last).map(|i| (i, frame(i))));
    frames.push((last + 1, scene(2000)));
    frames_at("observation.images.wrist", frames)
}

#[test]
fn frozen_camera_at_the_run_length_boundaries() {
    // Warn from a run spanning 8 frames: 7 repeats of one image say nothing.
    let seven = run("P003", frozen_run(12, 18, |_| scene(7)));
    assert!(seven.findings.is_empty(), "{:#?}", seven.findings);
    let eight = run("P003", frozen_run(12, 19, |_| scene(7)));
    assert_eq!(
        severities(&eight),
        [Severity::Warn],
        "{:#?}",
        eight.findings
    );
    // Fail from 1 s: frames 0–29 span 29/30 s, frames 0–30 exactly 1 s.
    let short = run("P003", frozen_run(0, 29, |_| scene(7)));
    assert_eq!(
        severities(&short),
        [Severity::Warn],
        "{:#?}",
        short.findings
    );
    let second = run("P003", frozen_run(0, 30, |_| scene(7)));
    assert_eq!(
        severities(&second),
        [Severity::Fail],
        "{:#?}",
        second.findings
    );
    // A clean camera: every frame a new scene.
    let clean = frames_at(
        "observation.images.wrist",
        (0..=30).map(|i| (i, scene(i as u32))).collect(),
    );
    assert!(run("P003", clean).findings.is_empty());
}

#[test]
fn frozen_camera_at_the_changed_pixels_boundary() {
    // 64×48 = 3072 pixels: 3 changed pixels (0.098%) are at most 0.1%, 4 (0.13%) are more.
    let changed = |pixels: usize| {
        move |i: usize| {
            let mut frame = scene(7);
            for p in frame.data.iter_mut().take(pixels) {
                *p = if i.is_multiple_of(2) { 10 } else { 200 };
            }
            frame
        }
    };
    let three = run("P003", frozen_run(12, 19, changed(3)));
    assert_eq!(
        severities(&three),
        [Severity::Warn],
        "{:#?}",
        three.findings
    );
    let four = run("P003", frozen_run(12, 19, changed(4)));
    assert!(four.findings.is_empty(), "{:#?}", four.findings);
    // A pixel changes when it differs by more than 2 grey levels: every pixel stepping by 2
    // per frame is still a frozen image, by 3 it is not.
    let stepping = |step: u8| {
        move |i: usize| {
            let level = 50 + step * (i - 12) as u8;
            image(64, 48, move |x, y| level + texture(x, y) / 2)
        }
    };
    let by_two = run("P003", frozen_run(12, 19, stepping(2)));
    assert_eq!(
        severities(&by_two),
        [Severity::Warn],
        "{:#?}",
        by_two.findings
    );
    let by_three = run("P003", frozen_run(12, 19, stepping(3)));
    assert!(by_three.findings.is_empty(), "{:#?}", by_three.findings);
}

/// 128×96 (the narrowest judged width), luma 40–135 down the rows (well exposed; a linear
/// ramp adds nothing to the Laplacian), plus `amplitude` on every `period`-th column: Laplacian
/// variance ≈ 6·amplitude²/period.
fn striped(period: u32, amplitude: u8) -> LumaImage {
    image(128, 96, move |x, y| {
        40 + y as u8 + if x % period == 0 { amplitude } else { 0 }
    })
}

#[test]
fn blurry_frames_at_the_laplacian_boundary() {
    let (soft, crisp) = (striped(4, 4), striped(5, 5));
    let (soft_var, crisp_var) = (
        roboqc_checks::pixel_stats::laplacian_variance(&soft),
        roboqc_checks::pixel_stats::laplacian_variance(&crisp),
    );
    assert!((20.0..25.0).contains(&soft_var), "{soft_var}");
    assert!((25.0..35.0).contains(&crisp_var), "{crisp_var}");
    let one = |frame: &LumaImage| {
        run(
            "P004",
            frames_at("observation.images.wrist", vec![(0, frame.clone())]),
        )
    };
    assert_eq!(severities(&one(&soft)), [Severity::Fail]);
    assert!(one(&crisp).findings.is_empty());
    // 127 px wide: not judged at all.
    let narrow = image(127, 96, |x, y| soft.data[(y * 128 + x) as usize]);
    let out = run(
        "P004",
        frames_at("observation.images.wrist", vec![(0, narrow)]),
    );
    assert!(
        out.findings.is_empty() && out.metrics.is_empty(),
        "{out:#?}"
    );
}

/// `bad` frames made by `bad_frame` among `total`, the rest `good`.
fn mix(total: usize, bad: usize, bad_frame: &LumaImage, good: &LumaImage) -> CameraPixels {
    frames_at(
        "observation.images.wrist",
        (0..total)
            .map(|i| (i, if i < bad { bad_frame } else { good }.clone()))
            .collect(),
    )
}

#[test]
fn blurry_frames_at_the_fraction_boundaries() {
    let (soft, crisp) = (striped(4, 4), striped(5, 5));
    let at = |total, bad| severities(&run("P004", mix(total, bad, &soft, &crisp)));
    assert_eq!(at(5, 1), []); // 20%: not above the warn limit
    assert_eq!(at(9, 2), [Severity::Warn]); // 22%
    assert_eq!(at(2, 1), [Severity::Warn]); // 50%: not above the fail limit
    assert_eq!(at(5, 3), [Severity::Fail]); // 60%
}

/// Half the pixels at `low`, half at `high`: mean (low + high) / 2, spread high − low.
fn two_levels(low: u8, high: u8) -> LumaImage {
    image(64, 48, move |x, _| if x % 2 == 0 { low } else { high })
}

/// A frame with `share_permille`‰ of its pixels at `clipped`, the rest at 100 and 160.
fn clipped(clipped: u8, share_permille: usize) -> LumaImage {
    let mut frame = two_levels(100, 160);
    let count = frame.data.len() * share_permille / 1000;
    for p in frame.data.iter_mut().take(count) {
        *p = clipped;
    }
    frame
}

#[test]
fn bad_exposure_at_the_frame_limits() {
    let judge = |frame: LumaImage| {
        severities(&run(
            "P005",
            frames_at("observation.images.wrist", vec![(0, frame)]),
        ))
    };
    // Mean: 40 and 215 are fine, 39 and 216 are not (spread 40 in all four).
    assert_eq!(judge(two_levels(20, 60)), []);
    assert_eq!(judge(two_levels(19, 59)), [Severity::Fail]);
    assert_eq!(judge(two_levels(195, 235)), []);
    assert_eq!(judge(two_levels(196, 236)), [Severity::Fail]);
    // Spread: 40 is fine, 39 is flat.
    assert_eq!(judge(two_levels(100, 140)), []);
    assert_eq!(judge(two_levels(100, 139)), [Severity::Fail]);
    // Clipping: 25% of the pixels at 0 or 255 is fine, 25.1% is not (3072 pixels: 768 vs 771).
    assert_eq!(judge(clipped(0, 250)), []);
    assert_eq!(judge(clipped(0, 251)), [Severity::Fail]);
    assert_eq!(judge(clipped(255, 250)), []);
    assert_eq!(judge(clipped(255, 251)), [Severity::Fail]);
    // Black frames are black_frames' finding, not judged here.
    assert_eq!(judge(two_levels(0, 12)), []);
}

#[test]
fn bad_exposure_at_the_fraction_boundaries() {
    let (dark, good) = (two_levels(19, 59), two_levels(20, 60));
    let at = |total, bad| severities(&run("P005", mix(total, bad, &dark, &good)));
    assert_eq!(at(5, 1), []); // 20%
    assert_eq!(at(9, 2), [Severity::Warn]); // 22%
    assert_eq!(at(2, 1), [Severity::Warn]); // 50%
    assert_eq!(at(5, 3), [Severity::Fail]); // 60%
}

/// 320×240 texture with everything at `x ≥ moving_from_x` (and, between x = 118 and 168, only
/// rows above `moving_above_y`) shifted right by `shift` pixels.
fn partly_shifted(shift: u32, moving_above_y: u32) -> LumaImage {
    image(320, 240, move |x, y| {
        let moving = x >= 168 || (x >= 118 && y < moving_above_y);
        if moving {
            texture(x.wrapping_sub(shift), y)
        } else {
            texture(x, y)
        }
    })
}

fn fixed_camera(frames: Vec<LumaImage>) -> CameraPixels {
    frames_at(
        "observation.images.top",
        frames.into_iter().enumerate().collect(),
    )
}

#[test]
fn camera_motion_at_the_agreement_boundary() {
    // 6×4 textured blocks; the right three block columns move 8 px, and of the fourth column
    // the top two blocks (14 of 24: 58%, under the 60% agreement) or top three (15: 62.5%).
    let still = partly_shifted(0, 0);
    let pairs = |moving_above_y| {
        let moved = partly_shifted(8, moving_above_y);
        fixed_camera(vec![still.clone(), moved.clone(), still.clone(), moved])
    };
    let fourteen = run("P006", pairs(120));
    assert!(fourteen.findings.is_empty(), "{:#?}", fourteen.findings);
    assert_eq!(
        fourteen.metrics["camera_motion_fraction.observation.images.top"],
        0.0
    );
    let fifteen = run("P006", pairs(176));
    assert_eq!(
        severities(&fifteen),
        [Severity::Fail],
        "{:#?}",
        fifteen.findings
    );
    assert_eq!(
        fifteen.metrics["camera_motion_px_median.observation.images.top"],
        8.0
    );
}

/// Frames 0..=10 of a texture that moves `shift` px right at each step in `moving`.
fn steps(shift: u32, moving: &[usize]) -> CameraPixels {
    let mut offset = 0;
    let mut frames = vec![image(320, 240, texture)];
    for step in 0..10 {
        if moving.contains(&step) {
            offset += shift;
        }
        frames.push(image(320, 240, move |x, y| {
            texture(x.wrapping_sub(offset), y)
        }));
    }
    fixed_camera(frames)
}

#[test]
fn camera_motion_at_the_shift_and_fraction_boundaries() {
    let at = |moving: &[usize]| severities(&run("P006", steps(4, moving)));
    assert_eq!(at(&[]), []);
    assert_eq!(at(&[1, 4, 7]), []); // 3 of 10 pairs: 30%, not above the warn limit
    assert_eq!(at(&[1, 4, 7, 8]), [Severity::Warn]); // 40%
    assert_eq!(at(&[0, 1, 2, 4, 6, 8]), [Severity::Warn]); // 60%, not above the fail limit
    assert_eq!(at(&[0, 1, 2, 4, 6, 7, 8]), [Severity::Fail]); // 70%
    // A 2 px shift is the smallest that counts (1 px at the half resolution searched).
    let two = run("P006", steps(2, &[0, 1, 2, 3, 4, 5, 6]));
    assert_eq!(severities(&two), [Severity::Fail], "{:#?}", two.findings);
    // The same motion on a camera that rides on the robot is measured, not judged.
    let mut wrist = steps(4, &[0, 1, 2, 3, 4, 5, 6]);
    wrist.stream = "observation.images.wrist".to_owned();
    let out = run("P006", wrist);
    assert!(out.findings.is_empty());
    assert!(out.metrics["camera_motion_fraction.observation.images.wrist"] > 0.6);
}
