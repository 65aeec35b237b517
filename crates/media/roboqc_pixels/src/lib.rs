//! Decodes camera frames into roboqc's working format ([`roboqc_model::CameraPixels`]) and tiles
//! thumbnails.
//!
//! What it decodes: MP4 (AV1, H.264, HEVC, MPEG-4 Part 2, anything the system `FFmpeg` decodes) with
//! the `video` feature; JPEG and PNG bytes; raw arrays in the `sensor_msgs/Image` encodings
//! (`rgb8`, `bgr8`, `rgba8`, `bgra8`, `mono8`, `mono16`, `16UC1`, `32FC1`); HDF5 image arrays
//! (`[T, H, W, C]` raw or `[T, N]` JPEG rows) with the `hdf5` feature; and frames stored one by one
//! inside other containers (ROS bag messages, RLDS TFRecord features, LeRobot `image` cells),
//! whose bytes a [`roboqc_model::FrameReader`] passed in by the application reads back.
//!
//! Only the frames a [`FramePlan`] asks for are decoded: bursts of consecutive frames spread over
//! the episode (so that frozen and moving cameras show), seeking between bursts when the video's
//! keyframes make that cheaper than decoding straight through, and moving the bursts onto
//! keyframes when the GOP is long (so that decoding costs about the budget whatever the GOP). Colour frames become 8-bit
//! full-range luma at most [`WORKING_MAX_WIDTH`] pixels wide; depth frames become metres.
//!
//! What it does not do: judge the pixels (that is `roboqc_checks`, on the decoded frames) or
//! know any dataset format beyond where a camera's frames live ([`roboqc_model::FrameSource`]):
//! frames inside bags, `TFRecord` files and tables come through the reader (see `stored.rs` for why).
//! Nothing here panics on bad input: a corrupt or missing source becomes a
//! [`roboqc_model::FrameFailure`].

mod camera;
mod episode;
#[cfg(feature = "hdf5")]
mod hdf5_frames;
mod plan;
mod still;
mod stored;
mod thumbnail;
#[cfg(feature = "video")]
mod video;
mod working;

pub use camera::{DecodeRequest, Decoded, decode_camera, decode_camera_with, is_depth_stream};
pub use episode::{
    EpisodeDecoded, EpisodeRequest, decode_episode, decode_episode_with, motion_energy_camera,
};
pub use plan::FramePlan;
pub use still::{StillError, decode_compressed, decode_raw};
pub use thumbnail::{RgbImage, ThumbnailError, tile_thumbnails, write_png};
#[cfg(feature = "video")]
pub use video::{AvError, FfmpegLoadError, VideoError, VideoErrorKind, VideoProbe, probe_video};
pub use working::{WORKING_MAX_WIDTH, luma_from_rgb, to_working};

/// Whether this build can decode MP4 video (the `video` feature).
pub const VIDEO_SUPPORTED: bool = cfg!(feature = "video");
