//! Every camera of an episode, decoded in parallel, and its thumbnail.

use std::path::Path;

use image::RgbImage;
use rayon::prelude::*;
use roboqc_model::{
    Episode, EpisodePixels, FrameReader, FrameSource, NoFrameReader, Stream, StreamData,
};

use crate::camera::{DecodeRequest, Decoded, decode_camera_with, is_depth_stream};
use crate::thumbnail::{ThumbnailError, tile_thumbnails, write_png};

/// How to decode one episode's cameras.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct EpisodeRequest {
    /// Per camera: budget, `--all-frames`, decoder threads.
    pub frames: DecodeRequest,
    /// The camera to measure motion energy on (content-based sync), decoding every frame of
    /// `motion_energy_window`.
    pub motion_energy_camera: Option<String>,
    /// That camera's frames to measure, `first..end`; `None`: all of them.
    pub motion_energy_window: Option<(usize, usize)>,
}

/// An episode's decoded cameras.
#[derive(Debug, Clone, Default)]
pub struct EpisodeDecoded {
    /// The working-format frames, for the checks.
    pub pixels: EpisodePixels,
    /// Per camera (in stream order): its name and its first, middle and last frame in colour.
    pub thumbnails: Vec<(String, Vec<Option<RgbImage>>)>,
    /// Cameras not decoded at all, with the reason.
    pub skipped: Vec<(String, String)>,
    /// Frames that went through a decoder, pre-roll included.
    pub decoded_frames: usize,
}

impl EpisodeDecoded {
    /// Tiles the thumbnail rows and writes them as one PNG.
    pub fn write_thumbnail(&self, path: &Path) -> Result<(), ThumbnailError> {
        let rows: Vec<Vec<Option<RgbImage>>> =
            self.thumbnails.iter().map(|(_, row)| row.clone()).collect();
        write_png(&tile_thumbnails(&rows)?, path)
    }
}

/// The camera content-based sync should measure: the first colour camera with frames.
pub fn motion_energy_camera(episode: &Episode) -> Option<String> {
    episode
        .cameras()
        .find(|stream| {
            !is_depth_stream(stream)
                && matches!(&stream.data, StreamData::Frames(frames) if frames.count > 1)
        })
        .map(|stream| stream.name.clone())
}

/// Frames with a shorter side than this are not judged: exposure spread, blockwise motion and
/// the frozen-pixel fraction are statistics over pixels, meaningless on a handful of them (the
/// reader fixtures store 2×2 placeholder PNGs; no camera records fewer than 16 px a side). Applied
/// to frames stored in bags, records and tables; videos and HDF5 arrays are judged at any size,
/// as before (their fixtures' tests rely on it).
const MIN_JUDGED_SIDE: u32 = 16;

/// Why a camera is not decoded although it has frames: its frames are too small to judge
/// ([`MIN_JUDGED_SIDE`]); it is a bag topic in an encoding roboqc does not decode (Bayer, YUV,
/// RVL: every frame would otherwise be an "undecodable" P001 failure, blaming the data for
/// roboqc's gap); or the source declares it absent
/// (`Declared::content`, RLDS `has_image_N = false`) and every frame is one repeated image, by the
/// digests the reader kept. Such a camera is padding (Bridge pads its fourth view with black
/// JPEGs), so black or frozen frames there are not a camera defect; `content_flag_mismatch`
/// judges the flag against the frames instead. A camera declared absent that holds real frames is
/// still decoded.
fn not_judged(episode: &Episode, stream: &Stream) -> Option<String> {
    let StreamData::Frames(frames) = &stream.data else {
        return None;
    };
    let stored = matches!(
        frames.source,
        FrameSource::Table { .. } | FrameSource::Record { .. } | FrameSource::BagMessages { .. }
    );
    if let Some((width, height)) = frames.size
        && stored
        && width.min(height) < MIN_JUDGED_SIDE
    {
        return Some(format!(
            "its frames are {width}×{height} px, too small to judge (the pixel checks need at least {MIN_JUDGED_SIDE} px a side)"
        ));
    }
    if let FrameSource::BagMessages { msg_type, .. } = &frames.source {
        let encoding = frames.encoding.as_deref().unwrap_or_default();
        let raw = msg_type.ends_with("/Image") || msg_type.ends_with("msg/Image");
        if raw && !encoding.is_empty() && crate::still::raw_bytes_per_pixel(encoding).is_none() {
            return Some(format!(
                "its `{encoding}` images are not decoded (rgb8, bgr8, rgba8, bgra8, mono8, mono16, 16UC1 and 32FC1 are), so its pixels are not judged"
            ));
        }
        if !raw && encoding.contains("rvl") {
            return Some(format!(
                "its `{encoding}` (RVL-compressed depth) images are not decoded, so its pixels are not judged"
            ));
        }
    }
    let (present, place) = episode.declared.content.get(&stream.name)?;
    let FrameSource::Record {
        frame_sizes,
        frame_crc32c,
        ..
    } = &frames.source
    else {
        return None;
    };
    let mut distinct: Vec<(u64, u32)> = frame_sizes
        .iter()
        .copied()
        .zip(frame_crc32c.iter().copied())
        .collect();
    distinct.sort_unstable();
    distinct.dedup();
    (!present && distinct.len() <= 1).then(|| {
        format!("{place} declares it absent and every frame is the same placeholder image")
    })
}

/// Decodes every camera of `episode` (cameras in parallel on the current rayon pool). Frames
/// stored inside another container are skipped: see [`decode_episode_with`].
pub fn decode_episode(episode: &Episode, request: &EpisodeRequest) -> EpisodeDecoded {
    decode_episode_with(episode, request, &NoFrameReader)
}

/// [`decode_episode`], reading frames stored inside bags, `TFRecord` files and tables through `reader`.
pub fn decode_episode_with(
    episode: &Episode,
    request: &EpisodeRequest,
    reader: &dyn FrameReader,
) -> EpisodeDecoded {
    let cameras: Vec<_> = episode.cameras().collect();
    // Cameras decode in parallel, one decoder thread each: for sampled bursts the decoder's
    // frame threads gained nothing measurable once the cores decode cameras side by side
    // (`bench/pixels.sh`, docs/pixels.md). A video's frames are also split into chunks with a
    // decoder each (`video::split_runs`), which share the pool with the other cameras; a video
    // left in one chunk, and a lone camera's stored frames, get the request's decoder threads
    // when it is the lone camera or the motion-energy camera.
    let sampled_threads = if cameras.len() > 1 {
        1
    } else {
        request.frames.threads.max(1)
    };
    let results: Vec<_> = cameras
        .par_iter()
        .filter_map(|stream| {
            if let Some(reason) = not_judged(episode, stream) {
                return Some((
                    stream.name.clone(),
                    Decoded {
                        skipped: Some(reason),
                        ..Decoded::default()
                    },
                ));
            }
            let mut camera_request = request.frames;
            camera_request.motion_energy =
                request.motion_energy_camera.as_deref() == Some(stream.name.as_str());
            camera_request.motion_window = request
                .motion_energy_window
                .filter(|_| camera_request.motion_energy);
            camera_request.threads = if camera_request.motion_energy {
                request.frames.threads.max(1)
            } else {
                sampled_threads
            };
            decode_camera_with(stream, &camera_request, reader)
                .map(|decoded| (stream.name.clone(), decoded))
        })
        .collect();
    let mut out = EpisodeDecoded::default();
    for (name, decoded) in results {
        out.decoded_frames += decoded.decoded_frames;
        if let Some(reason) = decoded.skipped {
            let missing = episode.stream(&name).is_some_and(|stream| {
                matches!(
                    &stream.data,
                    StreamData::Frames(frames) if matches!(frames.source, FrameSource::Missing { .. })
                )
            });
            if !missing {
                out.pixels.not_judged.push((name.clone(), reason.clone()));
            }
            out.skipped.push((name, reason));
            continue;
        }
        out.thumbnails.push((name, decoded.thumbnails));
        out.pixels.cameras.push(decoded.pixels);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use roboqc_model::{FrameData, Timestamps};

    fn bag_camera(name: &str, msg_type: &str, encoding: &str, size: (u32, u32)) -> Stream {
        Stream {
            name: name.to_owned(),
            timestamps: Timestamps::nominal(5, 10.0),
            frame_index: None,
            unit: None,
            data: StreamData::Frames(FrameData {
                source: FrameSource::BagMessages {
                    path: "bag.mcap".into(),
                    topic: name.to_owned(),
                    msg_type: msg_type.to_owned(),
                    log_times: (0..5).collect(),
                },
                count: 5,
                size: Some(size),
                encoding: Some(encoding.to_owned()),
            }),
        }
    }

    #[test]
    fn cameras_roboqc_cannot_judge_say_why() {
        let episode = Episode {
            streams: vec![
                bag_camera("/bayer", "sensor_msgs/msg/Image", "bayer_rggb8", (640, 480)),
                bag_camera(
                    "/rvl",
                    "sensor_msgs/msg/CompressedImage",
                    "16UC1; compressedDepth rvl",
                    (64, 48),
                ),
                bag_camera("/tiny", "sensor_msgs/msg/Image", "rgb8", (8, 6)),
                bag_camera("/fine", "sensor_msgs/msg/Image", "rgb8", (64, 48)),
            ],
            ..Episode::default()
        };
        let reason = |name: &str| episode.stream(name).and_then(|s| not_judged(&episode, s));
        assert!(reason("/bayer").is_some_and(|r| r.contains("bayer_rggb8")));
        assert!(reason("/rvl").is_some_and(|r| r.contains("RVL")));
        assert!(reason("/tiny").is_some_and(|r| r.contains("too small")));
        assert_eq!(reason("/fine"), None);
    }
}
