//! The contract between the readers that keep frames inside their own containers and the pixel
//! decoder: "give me frames 0, 1, 2, 3, 450, … of this source, as the bytes you store them in".
//!
//! Why a trait here, in the model: the pixel decoder (`roboqc_pixels`, media layer) may not know
//! any format crate, and the format crates may not know the decoder, yet frames inside a ROS bag,
//! a TFRecord or a parquet table can only be found by the crate that parses that container. The
//! model is the one crate both already depend on, so it holds this small interface, as it holds
//! the reader contract ([`crate::FrameSource`] says where frames are). The readers' side
//! (`roboqc_formats::StoredFrames`) implements it; the decoder takes it as `&dyn FrameReader`
//! and keeps everything else to itself: the sampling plan, decoding, thumbnails, motion energy,
//! per-frame failures. The frames are handed over one at a time and borrowed, so a reader can
//! stream them (one bag chunk, one table page, one record at a time) and only the sampled frames
//! are ever decoded or kept.

use std::error::Error;

use crate::FrameSource;

/// One stored frame, as its container keeps it, borrowed for the duration of one visit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EncodedFrame<'a> {
    /// JPEG or PNG bytes (ROS `CompressedImage`, RLDS image features, LeRobot `image` features).
    Compressed(&'a [u8]),
    /// A 16-bit PNG of quantised inverse depth (ROS `compressedDepth` of a `32FC1` image):
    /// depth in metres is `depth_quant_a / (value - depth_quant_b)`, 0 is invalid.
    InverseDepthPng {
        /// The PNG bytes (after the 12-byte `compressedDepth` header).
        data: &'a [u8],
        /// `depthQuantA` from the header.
        depth_quant_a: f32,
        /// `depthQuantB` from the header.
        depth_quant_b: f32,
    },
    /// Raw pixels in a `sensor_msgs/Image` encoding.
    Raw {
        /// The pixel bytes.
        data: &'a [u8],
        /// `rgb8`, `bgr8`, `rgba8`, `mono8`, `mono16`, `16UC1`, `32FC1`, ….
        encoding: &'a str,
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// Row length in bytes (0: packed rows).
        step: usize,
        /// Whether multi-byte pixels are big-endian (`is_bigendian`).
        big_endian: bool,
    },
}

/// What a reader hands the decoder for one wanted frame: its bytes, or why they cannot be had
/// (a message that does not parse, a row without image bytes).
pub type FrameVisit<'v> = dyn FnMut(usize, Result<EncodedFrame<'_>, FrameReadError>) + 'v;

/// Why a [`FrameReader`] cannot read a source (from [`FrameReader::read`]) or one frame of it
/// (handed to the [`FrameVisit`]). The decoder reports it as a `FrameFailure` of the camera or
/// of that frame, whose path is the source's, so no variant repeats the path.
///
/// Why the reading crate's own error is boxed: the model sits below the format crates and cannot
/// name their error types, so an implementation passes its error as it is (`RosbagError`, …),
/// and its message is the one shown.
#[derive(Debug, thiserror::Error)]
pub enum FrameReadError {
    /// The container cannot be read at all (a missing or unparseable file): the reading crate's
    /// own error.
    #[error(transparent)]
    Container(Box<dyn Error + Send + Sync>),
    /// One stored frame cannot be had (a message that does not decode, a cell without image
    /// bytes): the reading crate's own error.
    #[error(transparent)]
    Frame(Box<dyn Error + Send + Sync>),
    /// The frame's bytes no longer match the digest taken when the episode was read: the file
    /// changed since, so the frame is not judged.
    #[error("its bytes changed since the episode was read")]
    Changed {
        /// The CRC-32C taken when the episode was read.
        read_crc32c: u32,
        /// The CRC-32C of the bytes now.
        now_crc32c: u32,
    },
    /// The frame is stored as an empty placeholder (RLDS steps of a camera the robot lacks).
    #[error("the step holds no image bytes (an empty placeholder)")]
    EmptyPlaceholder,
    /// A ROS `compressedDepth` image whose compression is not decoded (RVL).
    #[error("`{format}` (RVL-compressed depth) is not decoded")]
    UnsupportedDepthCompression {
        /// The message's `format` field.
        format: String,
    },
    /// A ROS `compressedDepth` image shorter than its 12-byte header.
    #[error("the compressedDepth message is shorter than its 12-byte header ({len} bytes)")]
    ShortDepthHeader {
        /// The message's length in bytes.
        len: usize,
    },
    /// This reader reads no frames of this kind of source.
    #[error("no reader for frames stored in this container")]
    NoReader,
    /// The source keeps its frames in files of their own (a video, an HDF5 dataset), not inside
    /// a bag, a record or a table.
    #[error("these frames are not stored inside a bag, a record or a table")]
    NotStored,
}

impl FrameReadError {
    /// The reading crate's error for a whole source: its message, as it is.
    pub fn container(error: impl Into<Box<dyn Error + Send + Sync>>) -> Self {
        Self::Container(error.into())
    }

    /// The reading crate's error for one frame: its message, as it is.
    pub fn frame(error: impl Into<Box<dyn Error + Send + Sync>>) -> Self {
        Self::Frame(error.into())
    }
}

/// Reads stored frames back from the container a [`FrameSource`] names.
pub trait FrameReader: Sync {
    /// Whether this reader can read frames of `source` at all (a `false` here means the decoder
    /// reports the camera as not decoded, with the reason, instead of as a failure).
    fn reads(&self, source: &FrameSource) -> bool;

    /// Gives `visit` each frame of `source` whose index (0-based, in the stream's order) is in
    /// `wanted` (sorted, unique), in any order, each at most once. Wanted frames never visited
    /// were not found. `Err` when the source cannot be read at all (a missing or unparseable
    /// file); frames visited before it stand.
    fn read(
        &self,
        source: &FrameSource,
        wanted: &[usize],
        visit: &mut FrameVisit<'_>,
    ) -> Result<(), FrameReadError>;
}

/// A reader that reads nothing: every source is reported as not decodable by this build.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoFrameReader;

impl FrameReader for NoFrameReader {
    fn reads(&self, _source: &FrameSource) -> bool {
        false
    }

    fn read(
        &self,
        _source: &FrameSource,
        _wanted: &[usize],
        _visit: &mut FrameVisit<'_>,
    ) -> Result<(), FrameReadError> {
        Err(FrameReadError::NoReader)
    }
}
