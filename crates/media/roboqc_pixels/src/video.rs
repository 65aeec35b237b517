//! MP4 (any codec the system `FFmpeg` decodes: AV1 through libdav1d, H.264, HEVC, MPEG-4 Part 2)
//! through `FFmpeg`, loaded at the first video probed or decoded ([`ffmpeg_runtime`]: linking it
//! cost every `roboqc` start ~45 ms of dynamic loading). When its libraries are missing, each
//! video camera fails with the reason and the packages to install; the rest of a run is
//! unaffected.
//!
//! Only the frames asked for are decoded. When sampling, the packet index is read first (demux
//! only, no decoding): the keyframes of the episode's span, as frame indices. When the planned
//! bursts would cost more than [`MAX_DECODE_FACTOR`] times their frame count to decode (long
//! GOPs: each burst far from the keyframe before it), the bursts are moved to start on keyframes
//! ([`FramePlan::keyframe_aligned`]), so that decoding costs the budget whatever the GOP length.
//! Between two runs of wanted frames the decoder seeks when a keyframe lies between where it is
//! and the next run's first frame, else it goes straight on. Without an index (every frame
//! decoded) it seeks when the gap is longer than the longest pre-roll seen so far.

#[expect(
    unsafe_code,
    reason = "FFmpeg is called through function pointers; all unsafe code is in this one module"
)]
mod ffmpeg_runtime;

use std::collections::BTreeSet;
use std::ffi::c_int;
use std::path::Path;

use ffmpeg_runtime::{Decoder, Ffmpeg, Frame, Input, OpenError, Packet, Scaler};
use ffmpeg_sys_next::AVPixelFormat;
use image::RgbImage;
use roboqc_model::{DecodedFrame, FrameFailure, FrameImage, LumaImage};

use crate::plan::{FramePlan, MAX_DECODE_FACTOR, runs};
use crate::working::{grid_difference, motion_grid, to_working};

/// What to decode from one video.
#[derive(Debug, Clone)]
pub(crate) struct VideoRequest<'a> {
    /// The file.
    pub path: &'a Path,
    /// Start of the episode in the file, seconds.
    pub from_secs: f64,
    /// End of the episode in the file (exclusive), seconds.
    pub to_secs: Option<f64>,
    /// Presentation time of each of the episode's frames, seconds from `from_secs` (the
    /// stream's timestamps); empty when unknown (then the container's frame rate is used).
    pub frame_times_secs: &'a [f64],
    /// Frames to decode into the working format (sorted).
    pub frames: &'a [usize],
    /// Frames to also render in colour.
    pub thumbnails: &'a [usize],
    /// The frame budget the plan was made with and the frames in the episode (for re-planning
    /// on keyframes), and whether the plan is every frame (then no re-planning).
    pub budget: usize,
    pub frame_count: usize,
    pub every_frame: bool,
    /// Decode every frame and measure motion energy (content-based sync).
    pub motion_energy: bool,
    /// Decoder threads.
    pub threads: usize,
}

/// What came out.
#[derive(Debug, Default)]
pub(crate) struct VideoOutput {
    pub frames: Vec<DecodedFrame>,
    pub thumbnails: Vec<(usize, RgbImage)>,
    pub failures: Vec<FrameFailure>,
    pub motion_energy: Option<Vec<f32>>,
    /// Frames that went through the decoder (wanted or pre-roll): bounded by about the budget
    /// when sampling a long-GOP video.
    pub decoded: usize,
    /// The plan actually decoded, when the request's was moved to keyframes.
    pub replanned: Option<FramePlan>,
    /// Keyframes found in the episode's span (0 when the index was not read).
    pub keyframes: usize,
}

/// What the container says about a video, without decoding.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoProbe {
    /// Codec name (`av1`, `h264`, `hevc`, `mpeg4`).
    pub codec: String,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Frames the container declares (0 when it does not say).
    pub frames: u64,
    /// Average frame rate, Hz.
    pub fps: f64,
}

// The pixel formats the working image is taken from directly, or whose range is known.
const YUV420P: c_int = AVPixelFormat::AV_PIX_FMT_YUV420P as c_int;
const YUVJ420P: c_int = AVPixelFormat::AV_PIX_FMT_YUVJ420P as c_int;
const YUV422P: c_int = AVPixelFormat::AV_PIX_FMT_YUV422P as c_int;
const YUVJ422P: c_int = AVPixelFormat::AV_PIX_FMT_YUVJ422P as c_int;
const YUV444P: c_int = AVPixelFormat::AV_PIX_FMT_YUV444P as c_int;
const YUVJ444P: c_int = AVPixelFormat::AV_PIX_FMT_YUVJ444P as c_int;
const YUV440P: c_int = AVPixelFormat::AV_PIX_FMT_YUV440P as c_int;
const YUVJ440P: c_int = AVPixelFormat::AV_PIX_FMT_YUVJ440P as c_int;
const YUV411P: c_int = AVPixelFormat::AV_PIX_FMT_YUV411P as c_int;
const YUV410P: c_int = AVPixelFormat::AV_PIX_FMT_YUV410P as c_int;
const NV12: c_int = AVPixelFormat::AV_PIX_FMT_NV12 as c_int;
const NV21: c_int = AVPixelFormat::AV_PIX_FMT_NV21 as c_int;
const GRAY8: c_int = AVPixelFormat::AV_PIX_FMT_GRAY8 as c_int;
const RGB24: c_int = AVPixelFormat::AV_PIX_FMT_RGB24 as c_int;
const BGR24: c_int = AVPixelFormat::AV_PIX_FMT_BGR24 as c_int;
const RGBA: c_int = AVPixelFormat::AV_PIX_FMT_RGBA as c_int;
const BGRA: c_int = AVPixelFormat::AV_PIX_FMT_BGRA as c_int;
const ARGB: c_int = AVPixelFormat::AV_PIX_FMT_ARGB as c_int;
const ABGR: c_int = AVPixelFormat::AV_PIX_FMT_ABGR as c_int;

fn rate_hz(rate: ffmpeg_runtime::Rational) -> Option<f64> {
    (rate.denominator != 0).then(|| f64::from(rate.numerator) / f64::from(rate.denominator))
}

/// Reads a video's codec, size, frame count and rate from its container.
pub fn probe_video(path: &Path) -> Result<VideoProbe, String> {
    let ff = ffmpeg_runtime::ffmpeg()?;
    let input = Input::open(ff, path).map_err(|error| format!("cannot open: {error}"))?;
    let (stream, info) = input
        .best_video_stream()
        .and_then(|index| Some((index, input.stream_info(index)?)))
        .ok_or_else(|| "the file has no video track".to_owned())?;
    let decoder = Decoder::open(&input, stream, None).map_err(|error| match error {
        OpenError::Parameters(error) => format!("cannot read the codec parameters: {error}"),
        OpenError::Decoder(error) => format!("no decoder for this codec: {error}"),
    })?;
    let (width, height) = decoder.size();
    Ok(VideoProbe {
        codec: decoder.codec_name().unwrap_or_else(|| "unknown".to_owned()),
        width,
        height,
        frames: u64::try_from(info.frames).unwrap_or(0),
        fps: rate_hz(info.avg_frame_rate).unwrap_or(0.0),
    })
}

/// Decodes the requested frames. Never fails: problems become [`FrameFailure`]s, and every
/// requested frame that did not come out of the decoder is one.
pub(crate) fn decode(request: &VideoRequest<'_>) -> VideoOutput {
    decode_with(ffmpeg_runtime::ffmpeg(), request)
}

/// [`decode`] with `FFmpeg` as loaded (or why it could not be).
fn decode_with(ff: Result<&'static Ffmpeg, String>, request: &VideoRequest<'_>) -> VideoOutput {
    let mut out = VideoOutput::default();
    let mut session = Session::new(request);
    if let Err(message) = ff.and_then(|ff| session.run(ff, &mut out)) {
        out.failures.push(FrameFailure {
            index: None,
            path: Some(request.path.to_path_buf()),
            message,
        });
    }
    if let Some(error) = session.packet_error.take() {
        out.failures.push(FrameFailure {
            index: None,
            path: Some(request.path.to_path_buf()),
            message: format!(
                "{} packet(s) were rejected by the decoder (first: {error})",
                session.bad_packets
            ),
        });
    }
    out.keyframes = session.keyframes.len();
    if session.replanned {
        out.replanned = Some(FramePlan {
            frames: session.frames.clone(),
            thumbnails: session.thumbnails.iter().copied().collect(),
            every_frame: false,
        });
    }
    let decoded: BTreeSet<usize> = out.frames.iter().map(|f| f.index).collect();
    let whole_source_failed = out.failures.iter().any(|f| f.index.is_none()) && decoded.is_empty();
    if !whole_source_failed {
        for &index in &session.frames {
            if !decoded.contains(&index) {
                out.failures.push(FrameFailure {
                    index: Some(index),
                    path: Some(request.path.to_path_buf()),
                    message: format!("frame {index} did not come out of the decoder (corrupt or truncated stream)"),
                });
            }
        }
    }
    out
}

/// Where a decoded frame falls in the episode.
enum Place {
    Before,
    At(usize),
    After,
}

struct Session<'a> {
    request: &'a VideoRequest<'a>,
    /// The frames to decode into the working format (the request's, or keyframe-aligned).
    frames: Vec<usize>,
    replanned: bool,
    /// The episode's keyframes, as frame indices (empty when the index was not read).
    keyframes: Vec<usize>,
    wanted: BTreeSet<usize>,
    thumbnails: BTreeSet<usize>,
    runs: Vec<(usize, usize)>,
    tolerance_secs: f64,
    bad_packets: usize,
    packet_error: Option<String>,
    grey_scaler: Option<Scaler>,
}

impl<'a> Session<'a> {
    fn new(request: &'a VideoRequest<'a>) -> Self {
        let mut wanted: BTreeSet<usize> = request.frames.iter().copied().collect();
        wanted.extend(request.thumbnails);
        if request.motion_energy {
            wanted.extend(0..request.frame_times_secs.len());
        }
        let sorted: Vec<usize> = wanted.iter().copied().collect();
        let steps: Vec<f64> = request
            .frame_times_secs
            .windows(2)
            .filter_map(|w| match w {
                [a, b] if b > a => Some(b - a),
                _ => None,
            })
            .collect();
        let mut sorted_steps = steps;
        sorted_steps.sort_by(f64::total_cmp);
        let median_step = sorted_steps
            .get(sorted_steps.len() / 2)
            .copied()
            .unwrap_or(1.0 / 30.0);
        Self {
            request,
            frames: request.frames.to_vec(),
            replanned: false,
            keyframes: Vec::new(),
            wanted,
            thumbnails: request.thumbnails.iter().copied().collect(),
            runs: runs(&sorted),
            tolerance_secs: 0.45 * median_step,
            bad_packets: 0,
            packet_error: None,
            grey_scaler: None,
        }
    }

    /// Reads the packet index of the episode's span (demux only) and, when the planned bursts
    /// would be expensive to decode from those keyframes, moves them onto keyframes.
    fn plan_on_keyframes(
        &mut self,
        input: &mut Input,
        packet: &mut Packet,
        stream_index: usize,
        place: impl Fn(i64) -> Place,
    ) -> Result<(), String> {
        let request = self.request;
        if request.from_secs > 0.5 {
            let micros = (request.from_secs * 1e6) as i64;
            input
                .seek(i64::MIN, micros, micros + 1)
                .map_err(|error| format!("cannot seek to the episode's start: {error}"))?;
        }
        let mut keys: Vec<usize> = Vec::new();
        loop {
            match input.read(packet) {
                Ok(()) => {}
                Err(error) if error.is_invalid_data() => continue,
                // The end of the file, or where it cannot be read further (the decoding pass
                // reports that).
                Err(_) => break,
            }
            if packet.stream() != stream_index {
                continue;
            }
            if let Some(dts) = packet.dts()
                && matches!(place(dts), Place::After)
            {
                break;
            }
            if packet.is_key()
                && let Some(pts) = packet.pts()
                && let Place::At(index) = place(pts)
            {
                keys.push(index);
            }
        }
        keys.sort_unstable();
        keys.dedup();
        let planned = FramePlan {
            frames: self.frames.clone(),
            thumbnails: self.thumbnails.iter().copied().collect(),
            every_frame: false,
        };
        if planned.decode_cost(&keys) > MAX_DECODE_FACTOR * planned.frames.len().max(1)
            && let Some(aligned) =
                FramePlan::keyframe_aligned(request.frame_count, request.budget, &keys)
        {
            self.wanted = aligned.frames.iter().copied().collect();
            self.wanted.extend(&aligned.thumbnails);
            self.thumbnails = aligned.thumbnails.iter().copied().collect();
            let sorted: Vec<usize> = self.wanted.iter().copied().collect();
            self.runs = runs(&sorted);
            self.frames = aligned.frames;
            self.replanned = true;
        }
        self.keyframes = keys;
        Ok(())
    }

    #[expect(
        clippy::too_many_lines,
        reason = "one demux/decode loop with its seek decisions"
    )]
    fn run(&mut self, ff: &'static Ffmpeg, out: &mut VideoOutput) -> Result<(), String> {
        let request = self.request;
        let mut input = Input::open(ff, request.path)
            .map_err(|error| format!("cannot open the video: {error}"))?;
        let (stream_index, info) = input
            .best_video_stream()
            .and_then(|index| Some((index, input.stream_info(index)?)))
            .ok_or_else(|| "the file has no video track".to_owned())?;
        let time_base = info.time_base;
        let fps = match rate_hz(info.avg_frame_rate) {
            Some(rate) if rate != 0.0 => rate,
            _ => 30.0,
        };
        let mut decoder = Decoder::open(&input, stream_index, Some(request.threads.max(1)))
            .map_err(|error| match error {
                OpenError::Parameters(error) => {
                    format!("cannot read the codec parameters: {error}")
                }
                OpenError::Decoder(error) => {
                    format!("no decoder for this video's codec: {error}")
                }
            })?;
        let no_memory = || "out of memory for FFmpeg's packet or frame".to_owned();
        let mut packet = Packet::new(ff).map_err(|_| no_memory())?;
        let mut frame = Frame::new(ff).ok_or_else(no_memory)?;
        let seconds = |ts: i64| {
            ts as f64 * f64::from(time_base.numerator) / f64::from(time_base.denominator.max(1))
        };
        let times = request.frame_times_secs;
        let tolerance_secs = self.tolerance_secs;
        let place = |secs: f64| -> Place {
            let relative = secs - request.from_secs;
            if relative < -tolerance_secs {
                return Place::Before;
            }
            if request.to_secs.is_some_and(|to| secs >= to - 1e-4) {
                return Place::After;
            }
            if times.is_empty() {
                return Place::At((relative * fps).round().max(0.0) as usize);
            }
            let at = times.partition_point(|&t| t < relative);
            let candidates = [at.checked_sub(1), Some(at)];
            let nearest = candidates
                .iter()
                .flatten()
                .filter_map(|&i| times.get(i).map(|&t| (i, (t - relative).abs())))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match nearest {
                Some((i, distance)) if distance <= tolerance_secs => Place::At(i),
                Some((i, _)) if i + 1 >= times.len() && relative > 0.0 => Place::After,
                _ => Place::Before,
            }
        };
        let time_of = |index: usize| {
            request.from_secs + times.get(index).copied().unwrap_or(index as f64 / fps)
        };

        let scanned = !(request.every_frame || request.motion_energy);
        if scanned {
            self.plan_on_keyframes(&mut input, &mut packet, stream_index, |ts| {
                place(seconds(ts))
            })?;
        }
        let keyframes = std::mem::take(&mut self.keyframes);
        let keyframe_before = |index: usize| {
            keyframes
                .get(keyframes.partition_point(|&k| k <= index).wrapping_sub(1))
                .copied()
        };

        let mut run = 0_usize;
        let mut preroll_max = 0_usize;
        let mut last_index: Option<usize> = None;
        let mut since_seek: Option<usize> = None; // frames decoded since the last seek, before the run start
        let mut seek_to: Option<usize> = match self.runs.first() {
            Some(&(start, _)) if scanned || time_of(start) > 0.5 => Some(start),
            _ => None,
        };
        let mut previous_grid: Option<(usize, Vec<u8>)> = None;
        let mut energy: Vec<f32> = if request.motion_energy {
            vec![0.0; times.len()]
        } else {
            Vec::new()
        };
        let mut at_eof = false;
        'decode: while run < self.runs.len() {
            if let Some(target) = seek_to.take() {
                // The last keyframe at or before the frame (which may be the frame itself).
                let micros = ((time_of(target) + tolerance_secs) * 1e6) as i64;
                input
                    .seek(i64::MIN, micros.max(0), micros.max(0) + 1)
                    .map_err(|error| format!("cannot seek to frame {target}: {error}"))?;
                decoder.flush();
                since_seek = Some(0);
                at_eof = false;
            }
            if !at_eof {
                match input.read(&mut packet) {
                    Ok(()) => {
                        if packet.stream() != stream_index {
                            continue;
                        }
                        if let Err(error) = decoder.send(&packet) {
                            self.bad_packets += 1;
                            self.packet_error.get_or_insert_with(|| error.to_string());
                            continue;
                        }
                    }
                    Err(error) if error.is_eof() => {
                        at_eof = true;
                        let _ = decoder.send_eof();
                    }
                    Err(error) if error.is_invalid_data() => {
                        self.bad_packets += 1;
                        self.packet_error
                            .get_or_insert_with(|| "invalid data".to_owned());
                        continue;
                    }
                    Err(error) => {
                        return Err(format!("the file cannot be read to the end: {error}"));
                    }
                }
            }
            let mut received_any = false;
            while decoder.receive(&mut frame).is_ok() {
                received_any = true;
                out.decoded += 1;
                let Some(ts) = frame.best_effort_timestamp().or_else(|| frame.pts()) else {
                    continue;
                };
                let index = match place(seconds(ts)) {
                    Place::Before => continue,
                    Place::After => break 'decode,
                    Place::At(index) => index,
                };
                let Some(&(start, end)) = self.runs.get(run) else {
                    break 'decode;
                };
                if let Some(count) = since_seek.as_mut() {
                    if index < start {
                        *count += 1;
                    } else {
                        preroll_max = preroll_max.max(*count);
                        since_seek = None;
                    }
                }
                if last_index.is_some_and(|last| index <= last) {
                    continue; // a repeated or out-of-order frame after a seek
                }
                last_index = Some(index);
                let needs_grey = self.wanted.contains(&index);
                if needs_grey {
                    if let Some(luma) = self.luma(ff, &frame) {
                        if request.motion_energy {
                            let grid = motion_grid(&luma);
                            if let Some((previous, prev_grid)) = &previous_grid
                                && previous + 1 == index
                                && let Some(slot) = energy.get_mut(index)
                            {
                                *slot = grid_difference(&grid, prev_grid);
                            }
                            previous_grid = Some((index, grid));
                        }
                        if self.frames.binary_search(&index).is_ok() {
                            out.frames.push(DecodedFrame {
                                index,
                                image: FrameImage::Luma(luma),
                            });
                        }
                    }
                    if self.thumbnails.contains(&index)
                        && let Some(rgb) = rgb_of(ff, &frame)
                    {
                        out.thumbnails.push((index, rgb));
                    }
                }
                if index >= end {
                    run += 1;
                    while self.runs.get(run).is_some_and(|&(_, e)| e <= index) {
                        run += 1;
                    }
                    let Some(&(next_start, _)) = self.runs.get(run) else {
                        break 'decode;
                    };
                    let seek = if keyframes.is_empty() {
                        next_start > index + 1 + preroll_max.max(1)
                    } else {
                        keyframe_before(next_start).is_some_and(|k| k > index + 1)
                    };
                    if seek {
                        seek_to = Some(next_start);
                        continue 'decode;
                    }
                }
            }
            if at_eof && !received_any {
                break;
            }
        }
        if request.motion_energy {
            out.motion_energy = Some(energy);
        }
        self.keyframes = keyframes;
        Ok(())
    }

    /// The working image of a frame: the luma plane itself for planar/semi-planar 8-bit YUV and
    /// grey, the `FFmpeg` scaler to `GRAY8` for anything else (10-bit, RGB, palettes).
    fn luma(&mut self, ff: &'static Ffmpeg, frame: &Frame) -> Option<LumaImage> {
        let format = frame.format();
        let full_range = frame.full_range()
            || matches!(format, YUVJ420P | YUVJ422P | YUVJ444P | YUVJ440P | GRAY8);
        let direct = matches!(
            format,
            YUV420P
                | YUVJ420P
                | YUV422P
                | YUVJ422P
                | YUV444P
                | YUVJ444P
                | YUV440P
                | YUVJ440P
                | YUV411P
                | YUV410P
                | NV12
                | NV21
                | GRAY8
        );
        let (width, height) = (frame.width(), frame.height());
        if direct {
            let (stride, data) = frame.plane0()?;
            return to_working(width, height, stride, data, !full_range);
        }
        let scaler_matches = self
            .grey_scaler
            .as_ref()
            .is_some_and(|scaler| scaler.converts(format, width, height));
        if !scaler_matches {
            self.grey_scaler = Some(Scaler::new(ff, format, width, height, GRAY8)?);
        }
        let grey = self.grey_scaler.as_mut()?.run(frame)?;
        let rgb_source = matches!(format, RGB24 | BGR24 | RGBA | BGRA | ARGB | ABGR);
        let (stride, data) = grey.plane0()?;
        to_working(width, height, stride, data, !(full_range || rgb_source))
    }
}

/// A frame in colour (`RGB24` through the `FFmpeg` scaler), for the thumbnail.
fn rgb_of(ff: &'static Ffmpeg, frame: &Frame) -> Option<RgbImage> {
    let (width, height) = (frame.width(), frame.height());
    let rgb = Scaler::new(ff, frame.format(), width, height, RGB24)?.run(frame)?;
    let (stride, plane) = rgb.plane0()?;
    let row_bytes = width as usize * 3;
    let data: Vec<u8> = plane
        .chunks(stride.max(1))
        .take(height as usize)
        .flat_map(|row| row.get(..row_bytes).unwrap_or_default().iter().copied())
        .collect();
    RgbImage::from_raw(width, height, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_ffmpeg_each_video_fails_once_with_the_reason() {
        let frames = [0, 1, 2, 3, 10, 11];
        let request = VideoRequest {
            path: Path::new("episode.mp4"),
            from_secs: 0.0,
            to_secs: None,
            frame_times_secs: &[],
            frames: &frames,
            thumbnails: &[0, 11],
            budget: 8,
            frame_count: 12,
            every_frame: false,
            motion_energy: true,
            threads: 1,
        };
        let reason = "video decoding needs FFmpeg 5's libavcodec.so.59 (…)".to_owned();
        let out = decode_with(Err(reason.clone()), &request);
        assert_eq!(out.failures.len(), 1, "{:?}", out.failures);
        assert_eq!(out.failures[0].index, None);
        assert_eq!(out.failures[0].message, reason);
        assert!(out.frames.is_empty() && out.thumbnails.is_empty());
        assert_eq!((out.decoded, out.motion_energy), (0, None));
    }
}
