use roboqc_model::{FrameImage, Stream};
use roboqc_pixels::{DecodeRequest, Decoded, decode_camera, decode_compressed, probe_video};

use crate::{camera, fixture};

/// Decodes `stream` as `request` asks, asserting that no frame failed (`what` names the video
/// in the message).
fn decode_cleanly(stream: &Stream, request: &DecodeRequest, what: &str) -> Decoded {
    let decoded = decode_camera(stream, request).unwrap();
    assert!(
        decoded.pixels.failures.is_empty(),
        "{what}: {:?}",
        decoded.pixels.failures
    );
    decoded
}

#[test]
fn every_codec_decodes_the_planned_frames() {
    for (name, codec) in [
        ("clean_h264.mp4", "h264"),
        ("clean_av1.mp4", "libdav1d"),
        ("clean_hevc.mp4", "hevc"),
        ("clean_mpeg4.mp4", "mpeg4"),
    ] {
        let probe = probe_video(&fixture(name)).unwrap();
        assert_eq!(probe.codec, codec, "{name}");
        assert_eq!(
            (probe.width, probe.height, probe.frames),
            (320, 240, 60),
            "{name}"
        );
        let stream = camera("cam", fixture(name), 60);
        let request = DecodeRequest {
            budget: 16,
            ..DecodeRequest::default()
        };
        let decoded = decode_cleanly(&stream, &request, name);
        let indices: Vec<usize> = decoded.pixels.frames.iter().map(|f| f.index).collect();
        assert_eq!(indices, decoded.pixels.requested, "{name}");
        assert!(
            indices.contains(&0) && indices.contains(&30) && indices.contains(&59),
            "{name}"
        );
        assert_eq!(decoded.thumbnails.iter().flatten().count(), 3, "{name}");
        let FrameImage::Luma(first) = &decoded.pixels.frames[0].image else {
            panic!("{name}: colour video decoded as depth");
        };
        assert_eq!((first.width, first.height), (320, 240));
        // Full-range luma: the textured table averages ~110-130 after the range expansion.
        let mean = first.data.iter().map(|&v| f64::from(v)).sum::<f64>() / first.data.len() as f64;
        assert!((100.0..150.0).contains(&mean), "{name}: mean luma {mean}");
    }
}

#[test]
fn seeking_and_decoding_straight_through_give_the_same_frames() {
    let stream = camera("cam", fixture("clean_av1.mp4"), 60);
    let sampled = decode_camera(
        &stream,
        &DecodeRequest {
            budget: 8,
            ..DecodeRequest::default()
        },
    )
    .unwrap();
    let all = decode_camera(
        &stream,
        &DecodeRequest {
            all_frames: true,
            ..DecodeRequest::default()
        },
    )
    .unwrap();
    assert!(
        sampled.decoded_frames < all.decoded_frames,
        "{} vs {}",
        sampled.decoded_frames,
        all.decoded_frames
    );
    for frame in &sampled.pixels.frames {
        let same = all
            .pixels
            .frames
            .iter()
            .find(|f| f.index == frame.index)
            .unwrap();
        assert_eq!(frame, same, "frame {} differs after a seek", frame.index);
    }
}

#[test]
fn broken_and_missing_videos_are_failures_not_panics() {
    let truncated = decode_camera(
        &camera("cam", fixture("truncated_h264.mp4"), 60),
        &DecodeRequest::default(),
    )
    .unwrap();
    assert!(!truncated.pixels.failures.is_empty());
    assert!(
        truncated
            .pixels
            .failures
            .iter()
            .any(|f| f.index.is_some_and(|i| i >= 40)),
        "{:?}",
        truncated.pixels.failures
    );
    // Cut without its index (the moov box comes last by default): the file does not open.
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.mp4");
    let bytes = std::fs::read(fixture("clean_h264.mp4")).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let unopenable = decode_camera(&camera("cam", cut, 60), &DecodeRequest::default()).unwrap();
    assert!(unopenable.pixels.frames.is_empty());
    assert!(
        unopenable.pixels.failures.iter().any(|f| f.index.is_none()),
        "{:?}",
        unopenable.pixels.failures
    );
    let missing = decode_camera(
        &camera("cam", fixture("absent.mp4"), 60),
        &DecodeRequest::default(),
    )
    .unwrap();
    assert!(missing.pixels.frames.is_empty());
    assert!(
        missing
            .pixels
            .failures
            .iter()
            .any(|f| f.index.is_none() && f.message.contains("cannot open"))
    );
    let not_video = decode_camera(
        &camera("cam", fixture("frame.png"), 60),
        &DecodeRequest::default(),
    )
    .unwrap();
    assert!(!not_video.pixels.failures.is_empty());
}

#[test]
fn pillow_images_decode() {
    let jpeg = decode_compressed(&std::fs::read(fixture("frame.jpg")).unwrap(), false).unwrap();
    let png = decode_compressed(&std::fs::read(fixture("frame.png")).unwrap(), false).unwrap();
    let (FrameImage::Luma(a), FrameImage::Luma(b)) = (&jpeg.0, &png.0) else {
        panic!("colour images decode to luma");
    };
    assert_eq!((a.width, a.height), (160, 120));
    assert_eq!(a.data.len(), b.data.len());
    let mad = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| f64::from(x.abs_diff(*y)))
        .sum::<f64>()
        / a.data.len() as f64;
    assert!(mad < 4.0, "JPEG and PNG of the same frame differ by {mad}");
    assert!(jpeg.1.is_some() && png.1.is_some());
    let depth = decode_compressed(&std::fs::read(fixture("depth16.png")).unwrap(), true).unwrap();
    let FrameImage::Depth(depth) = depth.0 else {
        panic!("a 16-bit PNG in a depth stream is depth");
    };
    let invalid =
        depth.metres.iter().filter(|m| m.is_nan()).count() as f64 / depth.metres.len() as f64;
    assert!((invalid - 0.4).abs() < 1e-9, "{invalid}");
    assert!(
        depth
            .metres
            .iter()
            .filter(|m| m.is_finite())
            .all(|m| (0.8..=1.2).contains(m))
    );
}

#[test]
fn long_gop_video_samples_keyframe_aligned_bursts_at_a_bounded_cost() {
    // 600 frames, a keyframe every 50 (`-g 50 -keyint_min 50 -sc_threshold 0`), B-frames.
    let stream = camera("cam", fixture("longgop_h264.mp4"), 600);
    let request = DecodeRequest {
        budget: 32,
        ..DecodeRequest::default()
    };
    let sampled = decode_cleanly(&stream, &request, "longgop_h264.mp4");
    let indices: Vec<usize> = sampled.pixels.frames.iter().map(|f| f.index).collect();
    assert_eq!(indices, sampled.pixels.requested);
    assert_eq!(indices.len(), 32);
    let runs = roboqc_pixels::FramePlan {
        frames: indices.clone(),
        thumbnails: Vec::new(),
        every_frame: false,
    }
    .runs();
    assert_eq!(runs.len(), 8, "{runs:?}");
    assert!(
        runs.iter().all(|&(a, b)| a % 50 == 0 && b == a + 3),
        "bursts not on keyframes: {runs:?}"
    );
    assert_eq!(runs.first(), Some(&(0, 3)));
    assert_eq!(runs.last(), Some(&(550, 553)));
    // Exact plan: ~25 frames of pre-roll per burst; aligned: the budget plus the B-frame delay.
    assert!(
        sampled.decoded_frames <= 2 * 32,
        "{} frames through the decoder",
        sampled.decoded_frames
    );
    assert_eq!(sampled.thumbnails.iter().flatten().count(), 3);
    // The frames are the ones their indices say: the same pixels as decoding every frame.
    let all = decode_camera(
        &stream,
        &DecodeRequest {
            all_frames: true,
            ..DecodeRequest::default()
        },
    )
    .unwrap();
    // Every frame once, but the keyframe where two decoders' chunks meet, decoded by both.
    assert_eq!(all.pixels.frames.len(), 600);
    assert!(
        (600..=600 + 2 * rayon::current_num_threads()).contains(&all.decoded_frames),
        "{} frames through the decoder",
        all.decoded_frames
    );
    for frame in &sampled.pixels.frames {
        assert_eq!(
            Some(frame),
            all.pixels.frames.get(frame.index),
            "frame {} differs",
            frame.index
        );
    }
}

#[test]
fn motion_energy_covers_its_window_from_the_keyframe_before_it() {
    // Keyframes every 50 frames: the window 130..260 is decoded from keyframe 100, so its
    // energy is measured from frame 101 (the difference to frame 100) to 259, and nowhere else.
    let stream = camera("cam", fixture("longgop_h264.mp4"), 600);
    let request = DecodeRequest {
        budget: 8,
        motion_energy: true,
        motion_window: Some((130, 260)),
        ..DecodeRequest::default()
    };
    let decoded = decode_cleanly(&stream, &request, "longgop_h264.mp4");
    let energy = decoded.pixels.motion_energy.as_ref().unwrap();
    assert_eq!(energy.len(), 600);
    let measured: Vec<usize> = (0..600).filter(|&i| energy[i].is_finite()).collect();
    assert_eq!(measured, (101..260).collect::<Vec<_>>());
    // The window and the 8 sampled frames (bursts on keyframes, some of them inside the window),
    // the chunks' shared keyframes, and B-frame delay: far from the 600 of every frame.
    assert!(
        decoded.decoded_frames < 160 + 8 + 16,
        "{} frames through the decoder",
        decoded.decoded_frames
    );
    // The same energy as measuring every frame, where both measured.
    let all = decode_camera(
        &stream,
        &DecodeRequest {
            motion_window: None,
            ..request
        },
    )
    .unwrap();
    let full = all.pixels.motion_energy.as_ref().unwrap();
    assert_eq!((0..600).filter(|&i| full[i].is_finite()).count(), 599);
    for &index in &measured {
        assert_eq!(
            energy[index].to_bits(),
            full[index].to_bits(),
            "frame {index}"
        );
    }
}
