//! MP4 (any codec the system `FFmpeg` decodes: AV1 through libdav1d, H.264, HEVC, MPEG-4 Part 2)
//! through `ffmpeg-next`.
//!
//! Only the frames asked for are decoded. When sampling, the packet index is read first (demux
//! only, no decoding): the keyframes of the episode's span, as frame indices. When the planned
//! bursts would cost more than [`MAX_DECODE_FACTOR`] times their frame count to decode (long
//! GOPs: each burst far from the keyframe before it), the bursts are moved to start on keyframes
//! ([`FramePlan::keyframe_aligned`]), so that decoding costs the budget whatever the GOP length.
//! Between two runs of wanted frames the decoder seeks when a keyframe lies between where it is
//! and the next run's first frame, else it goes straight on. Without an index (every frame
//! decoded) it seeks when the gap is longer than the longest pre-roll seen so far.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Once;

use ffmpeg::format::Pixel;
use ffmpeg::software::scaling;
use ffmpeg::util::frame::video::Video as VideoFrame;
use ffmpeg_next as ffmpeg;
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

fn init() {
    static INIT: Once = Once::new();
    INIT.call_once(|| {
        // Errors are reported as findings with FFmpeg's message; its own log would only repeat
        // them on stderr, once per corrupt packet.
        if ffmpeg::init().is_ok() {
            ffmpeg::util::log::set_level(ffmpeg::util::log::Level::Fatal);
        }
    });
}

/// Reads a video's codec, size, frame count and rate from its container.
pub fn probe_video(path: &Path) -> Result<VideoProbe, String> {
    init();
    let input = ffmpeg::format::input(path).map_err(|error| format!("cannot open: {error}"))?;
    let stream = input
        .streams()
        .best(ffmpeg::media::Type::Video)
        .ok_or_else(|| "the file has no video track".to_owned())?;
    let context = ffmpeg::codec::context::Context::from_parameters(stream.parameters())
        .map_err(|error| format!("cannot read the codec parameters: {error}"))?;
    let decoder = context
        .decoder()
        .video()
        .map_err(|error| format!("no decoder for this codec: {error}"))?;
    let rate = stream.avg_frame_rate();
    Ok(VideoProbe {
        codec: decoder
            .codec()
            .map_or_else(|| "unknown".to_owned(), |c| c.name().to_owned()),
        width: decoder.width(),
        height: decoder.height(),
        frames: u64::try_from(stream.frames()).unwrap_or(0),
        fps: if rate.denominator() == 0 {
            0.0
        } else {
            f64::from(rate.numerator()) / f64::from(rate.denominator())
        },
    })
}

/// Decodes the requested frames. Never fails: problems become [`FrameFailure`]s, and every
/// requested frame that did not come out of the decoder is one.
pub(crate) fn decode(request: &VideoRequest<'_>) -> VideoOutput {
    init();
    let mut out = VideoOutput::default();
    let mut session = Session::new(request);
    if let Err(message) = session.run(&mut out) {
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
    grey_scaler: Option<(Pixel, u32, u32, scaling::Context)>,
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
        input: &mut ffmpeg::format::context::Input,
        stream_index: usize,
        place: impl Fn(i64) -> Place,
    ) -> Result<(), String> {
        let request = self.request;
        if request.from_secs > 0.5 {
            let micros = (request.from_secs * 1e6) as i64;
            input
                .seek(micros, ..micros + 1)
                .map_err(|error| format!("cannot seek to the episode's start: {error}"))?;
        }
        let mut keys: Vec<usize> = Vec::new();
        let mut packet = ffmpeg::Packet::empty();
        loop {
            match packet.read(input) {
                Ok(()) => {}
                Err(ffmpeg::Error::InvalidData) => continue,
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
    fn run(&mut self, out: &mut VideoOutput) -> Result<(), String> {
        let request = self.request;
        let mut input = ffmpeg::format::input(request.path)
            .map_err(|error| format!("cannot open the video: {error}"))?;
        let (stream_index, time_base, fps) = {
            let stream = input
                .streams()
                .best(ffmpeg::media::Type::Video)
                .ok_or_else(|| "the file has no video track".to_owned())?;
            let rate = stream.avg_frame_rate();
            let fps = if rate.denominator() == 0 || rate.numerator() == 0 {
                30.0
            } else {
                f64::from(rate.numerator()) / f64::from(rate.denominator())
            };
            (stream.index(), stream.time_base(), fps)
        };
        let mut decoder = {
            let stream = input
                .stream(stream_index)
                .ok_or_else(|| "the video track vanished".to_owned())?;
            let mut context = ffmpeg::codec::context::Context::from_parameters(stream.parameters())
                .map_err(|error| format!("cannot read the codec parameters: {error}"))?;
            context.set_threading(ffmpeg::codec::threading::Config {
                kind: ffmpeg::codec::threading::Type::Frame,
                count: request.threads.max(1),
                ..Default::default()
            });
            context
                .decoder()
                .video()
                .map_err(|error| format!("no decoder for this video's codec: {error}"))?
        };
        let seconds = |ts: i64| {
            ts as f64 * f64::from(time_base.numerator()) / f64::from(time_base.denominator().max(1))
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
            self.plan_on_keyframes(&mut input, stream_index, |ts| place(seconds(ts)))?;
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
        let mut frame = VideoFrame::empty();
        let mut packet = ffmpeg::Packet::empty();
        let mut at_eof = false;
        'decode: while run < self.runs.len() {
            if let Some(target) = seek_to.take() {
                // The last keyframe at or before the frame (which may be the frame itself).
                let micros = ((time_of(target) + tolerance_secs) * 1e6) as i64;
                input
                    .seek(micros.max(0), ..micros.max(0) + 1)
                    .map_err(|error| format!("cannot seek to frame {target}: {error}"))?;
                decoder.flush();
                since_seek = Some(0);
                at_eof = false;
            }
            if !at_eof {
                match packet.read(&mut input) {
                    Ok(()) => {
                        if packet.stream() != stream_index {
                            continue;
                        }
                        if let Err(error) = decoder.send_packet(&packet) {
                            self.bad_packets += 1;
                            self.packet_error.get_or_insert_with(|| error.to_string());
                            continue;
                        }
                    }
                    Err(ffmpeg::Error::Eof) => {
                        at_eof = true;
                        let _ = decoder.send_eof();
                    }
                    Err(ffmpeg::Error::InvalidData) => {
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
            while decoder.receive_frame(&mut frame).is_ok() {
                received_any = true;
                out.decoded += 1;
                let Some(ts) = frame.timestamp().or_else(|| frame.pts()) else {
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
                    if let Some(luma) = self.luma(&frame) {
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
                        && let Some(rgb) = rgb_of(&frame)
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
    fn luma(&mut self, frame: &VideoFrame) -> Option<LumaImage> {
        let format = frame.format();
        let full_range = frame.color_range() == ffmpeg::util::color::Range::JPEG
            || matches!(
                format,
                Pixel::YUVJ420P
                    | Pixel::YUVJ422P
                    | Pixel::YUVJ444P
                    | Pixel::YUVJ440P
                    | Pixel::GRAY8
            );
        let direct = matches!(
            format,
            Pixel::YUV420P
                | Pixel::YUVJ420P
                | Pixel::YUV422P
                | Pixel::YUVJ422P
                | Pixel::YUV444P
                | Pixel::YUVJ444P
                | Pixel::YUV440P
                | Pixel::YUVJ440P
                | Pixel::YUV411P
                | Pixel::YUV410P
                | Pixel::NV12
                | Pixel::NV21
                | Pixel::GRAY8
        );
        let (width, height) = (frame.width(), frame.height());
        if direct {
            return to_working(width, height, frame.stride(0), frame.data(0), !full_range);
        }
        let scaler_matches = self
            .grey_scaler
            .as_ref()
            .is_some_and(|(f, w, h, _)| *f == format && *w == width && *h == height);
        if !scaler_matches {
            let scaler = scaling::Context::get(
                format,
                width,
                height,
                Pixel::GRAY8,
                width,
                height,
                scaling::Flags::BILINEAR,
            )
            .ok()?;
            self.grey_scaler = Some((format, width, height, scaler));
        }
        let (_, _, _, scaler) = self.grey_scaler.as_mut()?;
        let mut grey = VideoFrame::empty();
        scaler.run(frame, &mut grey).ok()?;
        let rgb_source = matches!(
            format,
            Pixel::RGB24 | Pixel::BGR24 | Pixel::RGBA | Pixel::BGRA | Pixel::ARGB | Pixel::ABGR
        );
        to_working(
            width,
            height,
            grey.stride(0),
            grey.data(0),
            !(full_range || rgb_source),
        )
    }
}

/// A frame in colour (`RGB24` through the `FFmpeg` scaler), for the thumbnail.
fn rgb_of(frame: &VideoFrame) -> Option<RgbImage> {
    let (width, height) = (frame.width(), frame.height());
    let mut scaler = scaling::Context::get(
        frame.format(),
        width,
        height,
        Pixel::RGB24,
        width,
        height,
        scaling::Flags::BILINEAR,
    )
    .ok()?;
    let mut rgb = VideoFrame::empty();
    scaler.run(frame, &mut rgb).ok()?;
    let stride = rgb.stride(0);
    let row_bytes = width as usize * 3;
    let data: Vec<u8> = rgb
        .data(0)
        .chunks(stride)
        .take(height as usize)
        .flat_map(|row| row.get(..row_bytes).unwrap_or_default().iter().copied())
        .collect();
    RgbImage::from_raw(width, height, data)
}
