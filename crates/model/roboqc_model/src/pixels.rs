//! Decoded pixels of sampled camera frames: what the pixel checks look at.
//!
//! Frames stay on disk in the episode model ([`crate::FrameData`] only says where they are). The
//! application decodes a budget of frames per camera (bursts of consecutive frames, so that
//! frozen and moving cameras show) into this small working format and hands it to the checks
//! beside the episode, so the checks still never touch files. Colour frames become 8-bit luma
//! (what blur, exposure, freeze and motion are measured on); depth frames become metres with
//! invalid pixels as NaN.

use std::path::PathBuf;

/// The decoded sampled frames of every camera of one episode.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EpisodePixels {
    /// One entry per camera stream, in the episode's stream order.
    pub cameras: Vec<CameraPixels>,
    /// Cameras deliberately not judged, with the reason (an encoding roboqc does not decode,
    /// frames too small to judge, a placeholder camera): the pixel checks say so instead of
    /// staying silent. Cameras whose files are missing are not listed (that is I001's finding).
    pub not_judged: Vec<(String, String)>,
}

impl EpisodePixels {
    /// The entry of the camera stream called `stream`.
    pub fn camera(&self, stream: &str) -> Option<&CameraPixels> {
        self.cameras.iter().find(|camera| camera.stream == stream)
    }
}

/// One camera's decoded frames.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CameraPixels {
    /// The camera stream's name.
    pub stream: String,
    /// Whether the stream holds depth (metres) rather than colour or grey.
    pub depth: bool,
    /// Frames in the stream (decoded or not).
    pub frame_count: usize,
    /// The frames that were asked for (sorted, unique), decoded or not.
    pub requested: Vec<usize>,
    /// The decoded frames, sorted by index.
    pub frames: Vec<DecodedFrame>,
    /// Frames (or the whole source) that could not be decoded.
    pub failures: Vec<FrameFailure>,
    /// Whether every frame of the stream was requested (`--all-frames`).
    pub every_frame: bool,
    /// Motion energy per frame for content-based sync: entry `i` is the mean absolute luma
    /// difference (0–255) between frame `i` and frame `i - 1` on a coarse grid, NaN where it was
    /// not measured (frame 0, frames outside the window decoded for it, frames next to one that
    /// failed). Present only when motion energy was asked for this camera.
    pub motion_energy: Option<Vec<f32>>,
}

/// One decoded frame.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedFrame {
    /// Its index in the stream (0-based, presentation order).
    pub index: usize,
    /// Its pixels.
    pub image: FrameImage,
}

/// The working format of a decoded frame.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameImage {
    /// 8-bit luma (full range 0–255), row-major.
    Luma(LumaImage),
    /// Depth in metres, row-major; invalid pixels (no return, 0 in 16-bit depth) are NaN.
    Depth(DepthImage),
}

/// An 8-bit grey image.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LumaImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` values, row-major.
    pub data: Vec<u8>,
}

impl LumaImage {
    /// An image, or `None` when `data` does not hold `width * height` values.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Option<Self> {
        (data.len() == width as usize * height as usize && width > 0 && height > 0).then_some(
            Self {
                width,
                height,
                data,
            },
        )
    }
}

/// A depth image in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` depths in metres, row-major; NaN where invalid.
    pub metres: Vec<f32>,
}

/// A frame, or a whole camera source, that could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameFailure {
    /// The frame, or `None` when the whole source failed (cannot open, no video track).
    pub index: Option<usize>,
    /// The file concerned.
    pub path: Option<PathBuf>,
    /// What went wrong.
    pub message: String,
}
