//! One camera stream in, its decoded sampled frames out, whatever the frames are stored in.

use std::panic::{AssertUnwindSafe, catch_unwind};

use image::RgbImage;
use roboqc_model::{
    CameraPixels, FrameFailure, FrameReader, FrameSource, NoFrameReader, Stream, StreamData,
};

use crate::plan::FramePlan;

/// How much to decode per camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DecodeRequest {
    /// Frames per camera when not decoding all (bursts of 4 spread over the episode).
    pub budget: usize,
    /// Decode every frame (`--all-frames`).
    pub all_frames: bool,
    /// Also measure motion energy, for content-based sync: on every frame of
    /// `motion_window` (decoding each of them), or of the whole stream without one.
    pub motion_energy: bool,
    /// The frames to measure motion energy on, `first..end` (clamped to the stream), when not
    /// every frame: decoding a whole 30 s camera costs seconds, a window of it a fraction.
    pub motion_window: Option<(usize, usize)>,
    /// Decoder threads per video.
    pub threads: usize,
}

impl DecodeRequest {
    /// The frames to measure motion energy on, `first..end`, when motion energy is asked for.
    pub(crate) fn motion_frames(&self) -> Option<(usize, usize)> {
        self.motion_energy
            .then(|| self.motion_window.unwrap_or((0, usize::MAX)))
    }
}

impl Default for DecodeRequest {
    fn default() -> Self {
        Self {
            budget: 32,
            all_frames: false,
            motion_energy: false,
            motion_window: None,
            threads: 2,
        }
    }
}

/// One camera's decoded frames and its thumbnail frames.
#[derive(Debug, Clone, Default)]
pub struct Decoded {
    /// The working-format frames for the checks.
    pub pixels: CameraPixels,
    /// First, middle and last frame in colour (`None` where that frame could not be decoded).
    pub thumbnails: Vec<Option<RgbImage>>,
    /// Why this camera was not decoded at all, when it was not (no video support in this build,
    /// a storage roboqc does not decode yet, a missing file reported elsewhere).
    pub skipped: Option<String>,
    /// Frames that went through a decoder, pre-roll included (for the benchmark).
    pub decoded_frames: usize,
}

/// Whether a camera stream holds depth: its name says so, or its encoding is a depth encoding.
pub fn is_depth_stream(stream: &Stream) -> bool {
    let name = stream.name.to_ascii_lowercase();
    let encoding = match &stream.data {
        StreamData::Frames(frames) => frames
            .encoding
            .as_deref()
            .unwrap_or("")
            .to_ascii_lowercase(),
        StreamData::Numeric(_) => String::new(),
    };
    name.contains("depth")
        || matches!(
            encoding.as_str(),
            "16uc1" | "32fc1" | "float32x1" | "float32" | "uint16x1"
        )
}

/// Decodes the planned frames of one camera stream. `None` for a numeric stream. Never panics
/// and never fails: problems are [`FrameFailure`]s in the result. Frames stored inside another
/// container (bag messages, TFRecord features, table cells) are skipped: see
/// [`decode_camera_with`].
pub fn decode_camera(stream: &Stream, request: &DecodeRequest) -> Option<Decoded> {
    decode_camera_with(stream, request, &NoFrameReader)
}

/// [`decode_camera`], reading frames stored inside another container (ROS bag messages, RLDS
/// TFRecord features, LeRobot table cells) through `reader` (the application passes
/// `roboqc_formats::StoredFrames`; this crate cannot know the formats).
pub fn decode_camera_with(
    stream: &Stream,
    request: &DecodeRequest,
    reader: &dyn FrameReader,
) -> Option<Decoded> {
    let StreamData::Frames(frames) = &stream.data else {
        return None;
    };
    let depth = is_depth_stream(stream);
    let plan = FramePlan::new(frames.count, request.budget, request.all_frames);
    let mut decoded = Decoded {
        pixels: CameraPixels {
            stream: stream.name.clone(),
            depth,
            frame_count: frames.count,
            requested: plan.frames.clone(),
            every_frame: plan.every_frame,
            ..CameraPixels::default()
        },
        ..Decoded::default()
    };
    let attempt = catch_unwind(AssertUnwindSafe(|| {
        decode_source(
            stream,
            &frames.source,
            &plan,
            request,
            depth,
            reader,
            &mut decoded,
        );
    }));
    if attempt.is_err() {
        decoded.pixels.failures.push(FrameFailure {
            index: None,
            path: None,
            message: "this is a bug in roboqc: the decoder panicked on this camera".to_owned(),
        });
    }
    decoded.pixels.frames.sort_by_key(|frame| frame.index);
    decoded.pixels.frames.dedup_by_key(|frame| frame.index);
    Some(decoded)
}

fn decode_source(
    stream: &Stream,
    source: &FrameSource,
    plan: &FramePlan,
    request: &DecodeRequest,
    depth: bool,
    reader: &dyn FrameReader,
    decoded: &mut Decoded,
) {
    match source {
        FrameSource::Video {
            path,
            from_secs,
            to_secs,
        } => decode_video(stream, path, *from_secs, *to_secs, plan, request, decoded),
        FrameSource::Hdf5 { path, dataset } => {
            decode_hdf5(path, dataset, stream, plan, depth, decoded);
        }
        FrameSource::Table { .. }
        | FrameSource::Record { .. }
        | FrameSource::BagMessages { .. }
            if reader.reads(source) =>
        {
            crate::stored::decode(source, plan, request, depth, reader, decoded);
        }
        FrameSource::Table { .. }
        | FrameSource::Record { .. }
        | FrameSource::BagMessages { .. } => {
            decoded.skipped = Some(
                "frames stored inside a table, a TFRecord or a bag need a frame reader, and none was given"
                    .to_owned(),
            );
        }
        // A missing file is reported by unreadable_episode.
        FrameSource::Missing { .. } => {
            decoded.skipped = Some("the frames' file is missing".to_owned());
        }
    }
}

#[cfg(feature = "video")]
fn decode_video(
    stream: &Stream,
    path: &std::path::Path,
    from_secs: f64,
    to_secs: Option<f64>,
    plan: &FramePlan,
    request: &DecodeRequest,
    decoded: &mut Decoded,
) {
    let times: Vec<f64> = stream
        .timestamps
        .nanos
        .iter()
        .map(|&n| n as f64 / roboqc_model::NANOS_PER_SEC)
        .collect();
    let video_request = crate::video::VideoRequest {
        path,
        from_secs,
        to_secs,
        frame_times_secs: &times,
        frames: &plan.frames,
        thumbnails: &plan.thumbnails,
        budget: request.budget,
        frame_count: decoded.pixels.frame_count,
        every_frame: plan.every_frame,
        motion_frames: request.motion_frames(),
        threads: request.threads,
    };
    let out = crate::video::decode(&video_request);
    let plan = out.replanned.as_ref().unwrap_or(plan);
    decoded.pixels.requested.clone_from(&plan.frames);
    decoded.pixels.frames = out.frames;
    decoded.pixels.failures = out.failures;
    decoded.pixels.motion_energy = out.motion_energy;
    decoded.decoded_frames = out.decoded;
    decoded.thumbnails = plan
        .thumbnails
        .iter()
        .map(|index| {
            out.thumbnails
                .iter()
                .find(|(i, _)| i == index)
                .map(|(_, image)| image.clone())
        })
        .collect();
}

#[cfg(not(feature = "video"))]
fn decode_video(
    _stream: &Stream,
    _path: &std::path::Path,
    _from_secs: f64,
    _to_secs: Option<f64>,
    _plan: &FramePlan,
    _request: &DecodeRequest,
    decoded: &mut Decoded,
) {
    decoded.skipped =
        Some("this roboqc was built without video decoding (the `video` feature)".to_owned());
}

#[cfg(feature = "hdf5")]
fn decode_hdf5(
    path: &std::path::Path,
    dataset: &str,
    stream: &Stream,
    plan: &FramePlan,
    depth: bool,
    decoded: &mut Decoded,
) {
    let encoding = match &stream.data {
        StreamData::Frames(frames) => frames.encoding.clone(),
        StreamData::Numeric(_) => None,
    };
    crate::hdf5_frames::decode(path, dataset, encoding.as_deref(), plan, depth, decoded);
}

#[cfg(not(feature = "hdf5"))]
fn decode_hdf5(
    _path: &std::path::Path,
    _dataset: &str,
    _stream: &Stream,
    _plan: &FramePlan,
    _depth: bool,
    decoded: &mut Decoded,
) {
    decoded.skipped =
        Some("this roboqc was built without HDF5 support (the `hdf5` feature)".to_owned());
}
