//! Frames stored inside the formats' own containers, read back for the pixel decoder.
//!
//! `roboqc_pixels` (media layer) decodes and may not know the formats; the format crates find
//! frames and may not know the decoder. [`StoredFrames`] is where the two meet: it implements the
//! model's [`FrameReader`] by dispatching on the [`FrameSource`] to the crate that wrote it there
//! (`roboqc_rosbag::read_frames_at`, `roboqc_rlds::read_frames`,
//! `roboqc_lerobot::read_image_cells`), each of which reads only the frames asked for. It lives
//! here because this crate already is the one place that knows every format.

use std::collections::{BTreeMap, VecDeque};

use roboqc_model::{EncodedFrame, FrameReadError, FrameReader, FrameSource, FrameVisit};

/// Reads the frames of bag messages, RLDS records and LeRobot table cells for one episode.
#[derive(Debug, Clone, Copy, Default)]
pub struct StoredFrames {
    /// The episode's `episode_index`, which selects its rows in a LeRobot v3.0 table holding
    /// several episodes.
    pub episode_index: Option<u64>,
}

impl StoredFrames {
    /// The reader for the episode with this `episode_index`.
    pub fn for_episode(episode_index: u64) -> Self {
        Self {
            episode_index: Some(episode_index),
        }
    }
}

impl FrameReader for StoredFrames {
    fn reads(&self, source: &FrameSource) -> bool {
        matches!(
            source,
            FrameSource::BagMessages { .. }
                | FrameSource::Record { .. }
                | FrameSource::Table { .. }
        )
    }

    fn read(
        &self,
        source: &FrameSource,
        wanted: &[usize],
        visit: &mut FrameVisit<'_>,
    ) -> Result<(), FrameReadError> {
        match source {
            FrameSource::BagMessages {
                path,
                topic,
                log_times,
                ..
            } => {
                // Frame i is the i-th message of the episode on the topic; find it by log time
                // (several messages may share one: they are taken in storage order).
                let mut index_of: BTreeMap<i64, VecDeque<usize>> = BTreeMap::new();
                for &frame in wanted {
                    if let Some(&time) = log_times.get(frame) {
                        index_of.entry(time).or_default().push_back(frame);
                    }
                }
                let times: Vec<i64> = index_of.keys().copied().collect();
                roboqc_rosbag::read_frames_at(path, topic, &times, &mut |time, message| {
                    let Some(frame) = index_of.get_mut(&time).and_then(VecDeque::pop_front) else {
                        return;
                    };
                    let encoded = message.map_err(FrameReadError::frame).and_then(|message| {
                        Ok(
                            if message.compressed && message.encoding.contains("compressedDepth") {
                                compressed_depth(message.encoding, message.data)?
                            } else if message.compressed {
                                EncodedFrame::Compressed(message.data)
                            } else {
                                let (width, height) = message.size.unwrap_or((0, 0));
                                EncodedFrame::Raw {
                                    data: message.data,
                                    encoding: message.encoding,
                                    width,
                                    height,
                                    step: message.step as usize,
                                    big_endian: message.big_endian,
                                }
                            },
                        )
                    });
                    visit(frame, encoded);
                })
                .map(drop)
                .map_err(FrameReadError::container)
            }
            FrameSource::Record {
                path,
                offset,
                len,
                feature,
                frame_crc32c,
                ..
            } => roboqc_rlds::read_frames(
                path,
                *offset,
                *len,
                feature,
                wanted,
                &mut |frame, bytes| {
                    // The digest taken when the episode was read: a frame that no longer matches
                    // was changed on disk since, and is not judged.
                    let digests = frame_crc32c
                        .get(frame)
                        .map(|&read| (read, roboqc_rlds::frame_digest(bytes)));
                    match digests {
                        Some((read_crc32c, now_crc32c)) if read_crc32c != now_crc32c => visit(
                            frame,
                            Err(FrameReadError::Changed {
                                read_crc32c,
                                now_crc32c,
                            }),
                        ),
                        _ if bytes.is_empty() => {
                            visit(frame, Err(FrameReadError::EmptyPlaceholder));
                        }
                        _ => visit(frame, Ok(EncodedFrame::Compressed(bytes))),
                    }
                },
            )
            .map(drop)
            .map_err(FrameReadError::container),
            FrameSource::Table { path, column } => roboqc_lerobot::read_image_cells(
                path,
                column,
                self.episode_index,
                wanted,
                &mut |frame, bytes| {
                    visit(
                        frame,
                        bytes
                            .map(EncodedFrame::Compressed)
                            .map_err(FrameReadError::frame),
                    );
                },
            )
            .map(drop)
            .map_err(FrameReadError::container),
            FrameSource::Video { .. } | FrameSource::Hdf5 { .. } | FrameSource::Missing { .. } => {
                Err(FrameReadError::NotStored)
            }
        }
    }
}

/// A `CompressedImage` from ROS `compressed_depth_image_transport` (format
/// `16UC1; compressedDepth png` or `32FC1; compressedDepth png`): a 12-byte header (the
/// compression format as `int32`, then `depthQuantA`, `depthQuantB` as `float32`, little-endian)
/// before a 16-bit PNG. `16UC1` PNGs hold millimetres as they are; `32FC1` ones quantised
/// inverse depth. RVL-compressed depth (`compressedDepth rvl`) is not decoded.
fn compressed_depth<'d>(format: &str, data: &'d [u8]) -> Result<EncodedFrame<'d>, FrameReadError> {
    if format.contains("rvl") {
        return Err(FrameReadError::UnsupportedDepthCompression {
            format: format.to_owned(),
        });
    }
    let (header, png) = data
        .split_at_checked(12)
        .ok_or(FrameReadError::ShortDepthHeader { len: data.len() })?;
    let float = |at: usize| {
        header
            .get(at..at + 4)
            .and_then(|bytes| <[u8; 4]>::try_from(bytes).ok())
            .map_or(f32::NAN, f32::from_le_bytes)
    };
    if format.starts_with("32FC1") {
        Ok(EncodedFrame::InverseDepthPng {
            data: png,
            depth_quant_a: float(4),
            depth_quant_b: float(8),
        })
    } else {
        Ok(EncodedFrame::Compressed(png))
    }
}
