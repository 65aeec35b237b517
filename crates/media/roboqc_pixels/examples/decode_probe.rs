//! Decodes a video's sampled frames and prints what came out (a development aid).
use roboqc_model::{FrameData, FrameSource, Stream, StreamData, StreamKind, Timestamps};

fn main() {
    let path = std::env::args().nth(1).expect("a video path");
    let budget: usize = std::env::args()
        .nth(2)
        .and_then(|b| b.parse().ok())
        .unwrap_or(32);
    let motion = std::env::args().nth(3).is_some();
    let probe = roboqc_pixels::probe_video(path.as_ref()).expect("probe");
    let count = probe.frames as usize;
    let stream = Stream {
        name: "cam".into(),
        kind: StreamKind::Camera,
        timestamps: Timestamps::nominal(count, probe.fps),
        frame_index: None,
        unit: None,
        data: StreamData::Frames(FrameData {
            source: FrameSource::Video {
                path: path.clone().into(),
                from_secs: 0.0,
                to_secs: None,
            },
            count,
            size: None,
            encoding: None,
        }),
    };
    let request = roboqc_pixels::DecodeRequest {
        budget,
        motion_energy: motion,
        ..Default::default()
    };
    let started = std::time::Instant::now();
    let decoded = roboqc_pixels::decode_camera(&stream, &request).expect("camera");
    let secs = started.elapsed().as_secs_f64();
    println!(
        "{probe:?}: {} frames out, {} through the decoder, {} failures, {} thumbnails, {secs:.3} s",
        decoded.pixels.frames.len(),
        decoded.decoded_frames,
        decoded.pixels.failures.len(),
        decoded.thumbnails.iter().flatten().count()
    );
    for failure in decoded.pixels.failures.iter().take(3) {
        println!("  failure: {failure:?}");
    }
}
