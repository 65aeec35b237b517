//! MP4 (any codec the system `FFmpeg` decodes: AV1 through libdav1d, H.264, HEVC, MPEG-4 Part 2)
//! through `FFmpeg`, loaded at the first video probed or decoded ([`ffmpeg_runtime`]: linking it
//! cost every `roboqc` start ~45 ms of dynamic loading). When its libraries are missing, each
//! video camera fails with the reason and the packages to install; the rest of a run is
//! unaffected.
//!
//! Only the frames asked for are decoded. The packet index is read first (demux only, no
//! decoding): the keyframes of the episode's span, as frame indices. When the planned bursts
//! would cost more than [`MAX_DECODE_FACTOR`] times their frame count to decode (long GOPs: each
//! burst far from the keyframe before it), the bursts are moved to start on keyframes
//! ([`FramePlan::keyframe_aligned`]), so that decoding costs the budget whatever the GOP length.
//! The wanted frames are then shared out into chunks, each decoded by its own decoder on rayon's
//! pool ([`split_runs`]): a camera's decoding spreads over both cores instead of one camera of
//! three being left to finish alone on one. Within a chunk, between two runs of wanted frames the
//! decoder seeks when a keyframe lies between where it is and the next run's first frame, else it
//! goes straight on; without keyframes in the index it seeks when the gap is longer than the
//! longest pre-roll seen so far.

#[expect(
    unsafe_code,
    reason = "FFmpeg is called through function pointers; all unsafe code is in this one module"
)]
mod ffmpeg_runtime;

use std::collections::BTreeSet;
use std::ffi::c_int;
use std::path::{Path, PathBuf};

pub use ffmpeg_runtime::{AvError, FfmpegLoadError};
use ffmpeg_runtime::{Decoder, Ffmpeg, Frame, Input, OpenError, Packet, Scaler};
use ffmpeg_sys_next::AVPixelFormat;
use image::RgbImage;
use rayon::prelude::*;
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
    /// Decode frames `first..end` (clamped to the episode) and measure their motion energy
    /// (content-based sync).
    pub motion_frames: Option<(usize, usize)>,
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

/// A video that cannot be probed (or decoded), and why.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{kind} ({})", path.display())]
pub struct VideoError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong.
    pub kind: VideoErrorKind,
}

/// What went wrong with a video. A camera's failure (`FrameFailure`) says this, its path beside
/// it; [`VideoError`] joins the two for [`probe_video`].
#[derive(Debug, Clone, thiserror::Error)]
pub enum VideoErrorKind {
    /// `FFmpeg` is not loaded: every video fails the same way.
    #[error(transparent)]
    Ffmpeg(#[from] FfmpegLoadError),
    /// The file does not open as a media container (missing, not a video, cut before its index).
    #[error("cannot open the video: {source}")]
    Open {
        /// `FFmpeg`'s error.
        source: AvError,
    },
    /// The container holds no video track.
    #[error("the file has no video track")]
    NoVideoTrack,
    /// The video track's codec parameters do not fit a decoder.
    #[error("cannot read the codec parameters: {source}")]
    CodecParameters {
        /// `FFmpeg`'s error.
        source: AvError,
    },
    /// This `FFmpeg` has no decoder for the track's codec, or it does not open.
    #[error(
        "no decoder for this video's codec ({codec}): {source}; install an FFmpeg build that decodes {codec}"
    )]
    NoDecoder {
        /// `FFmpeg`'s name for the codec (`av1`, `h264`, `hevc`, …).
        codec: String,
        /// `FFmpeg`'s error.
        source: AvError,
    },
    /// `FFmpeg` could not allocate a packet or a frame.
    #[error("out of memory for FFmpeg's packet or frame")]
    OutOfMemory,
    /// Seeking to the episode's start in the file failed.
    #[error("cannot seek to the episode's start ({from_secs} s): {source}")]
    SeekToStart {
        /// Where the episode starts in the file, seconds.
        from_secs: f64,
        /// `FFmpeg`'s error.
        source: AvError,
    },
    /// Seeking to a run of wanted frames failed.
    #[error("cannot seek to frame {frame}: {source}")]
    Seek {
        /// The frame (index in the episode).
        frame: usize,
        /// `FFmpeg`'s error.
        source: AvError,
    },
    /// Reading the file stopped before its end (other than at damaged packets).
    #[error("the file cannot be read to the end: {source}")]
    Read {
        /// `FFmpeg`'s error.
        source: AvError,
    },
    /// Packets the demuxer or the decoder rejected (the frames around them may still decode).
    #[error("{count} packet(s) were rejected by the decoder (first: {first})")]
    RejectedPackets {
        /// How many.
        count: usize,
        /// `FFmpeg`'s error for the first.
        first: AvError,
    },
    /// A wanted frame never came out of the decoder.
    #[error("frame {frame} did not come out of the decoder (corrupt or truncated stream)")]
    FrameMissing {
        /// The frame (index in the episode).
        frame: usize,
    },
}

impl From<OpenError> for VideoErrorKind {
    fn from(error: OpenError) -> Self {
        match error {
            OpenError::Parameters(source) => Self::CodecParameters { source },
            OpenError::Decoder { codec, error } => Self::NoDecoder {
                codec,
                source: error,
            },
        }
    }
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
pub fn probe_video(path: &Path) -> Result<VideoProbe, VideoError> {
    probe(path).map_err(|kind| VideoError {
        path: path.to_path_buf(),
        kind,
    })
}

fn probe(path: &Path) -> Result<VideoProbe, VideoErrorKind> {
    let ff = ffmpeg_runtime::ffmpeg()?;
    let input = Input::open(ff, path).map_err(|source| VideoErrorKind::Open { source })?;
    let (stream, info) = input
        .best_video_stream()
        .and_then(|index| Some((index, input.stream_info(index)?)))
        .ok_or(VideoErrorKind::NoVideoTrack)?;
    let decoder = Decoder::open(&input, stream, None)?;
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
fn decode_with(
    ff: Result<&'static Ffmpeg, FfmpegLoadError>,
    request: &VideoRequest<'_>,
) -> VideoOutput {
    let mut out = VideoOutput::default();
    let whole_failure = |message: String| FrameFailure {
        index: None,
        path: Some(request.path.to_path_buf()),
        message,
    };
    let planned = ff
        .map_err(VideoErrorKind::from)
        .and_then(|ff| Planned::new(ff, request).map(|planned| (ff, planned)));
    let (ff, planned) = match planned {
        Ok(planned) => planned,
        Err(error) => {
            out.failures.push(whole_failure(error.to_string()));
            return out;
        }
    };
    // One decoder per chunk, the chunks on rayon's pool (shared with the other cameras): a lone
    // chunk gets the request's decoder threads instead.
    let threads = if planned.chunks.len() > 1 {
        1
    } else {
        request.threads.max(1)
    };
    let chunks: Vec<ChunkOutput> = planned
        .chunks
        .par_iter()
        .map(|runs| {
            let mut chunk = Chunk::new(&planned, runs);
            let result = chunk.run(ff, threads);
            chunk.out.error = result.err();
            chunk.out
        })
        .collect();
    let mut energy: Vec<f32> = if request.motion_frames.is_some() {
        vec![f32::NAN; request.frame_times_secs.len()]
    } else {
        Vec::new()
    };
    let (mut bad_packets, mut packet_error) = (0, None);
    // Two chunks that stop for the same reason say it once.
    let mut errors: Vec<String> = Vec::new();
    for chunk in chunks {
        out.frames.extend(chunk.frames);
        out.thumbnails.extend(chunk.thumbnails);
        out.decoded += chunk.decoded;
        for (index, value) in chunk.energy {
            if let Some(slot) = energy.get_mut(index) {
                *slot = value;
            }
        }
        bad_packets += chunk.bad_packets;
        packet_error = packet_error.or(chunk.packet_error);
        if let Some(error) = chunk.error.map(|error| error.to_string())
            && !errors.contains(&error)
        {
            errors.push(error);
        }
    }
    // A frame where two chunks meet is decoded by both.
    out.frames.sort_by_key(|frame| frame.index);
    out.frames.dedup_by_key(|frame| frame.index);
    out.thumbnails.sort_by_key(|(index, _)| *index);
    out.thumbnails.dedup_by_key(|(index, _)| *index);
    out.failures.extend(errors.into_iter().map(whole_failure));
    if let Some(first) = packet_error {
        let rejected = VideoErrorKind::RejectedPackets {
            count: bad_packets,
            first,
        };
        out.failures.push(whole_failure(rejected.to_string()));
    }
    if request.motion_frames.is_some() {
        out.motion_energy = Some(energy);
    }
    out.keyframes = planned.keyframes.len();
    if planned.replanned {
        out.replanned = Some(FramePlan {
            frames: planned.frames.clone(),
            thumbnails: planned.thumbnails.iter().copied().collect(),
            every_frame: false,
        });
    }
    let decoded: BTreeSet<usize> = out.frames.iter().map(|f| f.index).collect();
    let whole_source_failed = out.failures.iter().any(|f| f.index.is_none()) && decoded.is_empty();
    if !whole_source_failed {
        for &index in &planned.frames {
            if !decoded.contains(&index) {
                out.failures.push(FrameFailure {
                    index: Some(index),
                    path: Some(request.path.to_path_buf()),
                    message: VideoErrorKind::FrameMissing { frame: index }.to_string(),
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

/// Where the episode lies in the file, and which episode frame a timestamp is.
struct Timeline<'a> {
    request: &'a VideoRequest<'a>,
    time_base: ffmpeg_runtime::Rational,
    /// The container's frame rate, for frames without timestamps in the request.
    fps: f64,
    /// How far a frame's time may be from its timestamp: 0.45 of the median frame period.
    tolerance_secs: f64,
}

impl Timeline<'_> {
    /// A timestamp in the stream's time base, as seconds.
    fn seconds(&self, ts: i64) -> f64 {
        ts as f64 * f64::from(self.time_base.numerator)
            / f64::from(self.time_base.denominator.max(1))
    }

    /// The episode frame at a timestamp in the stream's time base.
    fn place(&self, ts: i64) -> Place {
        let request = self.request;
        let secs = self.seconds(ts);
        let relative = secs - request.from_secs;
        if relative < -self.tolerance_secs {
            return Place::Before;
        }
        if request.to_secs.is_some_and(|to| secs >= to - 1e-4) {
            return Place::After;
        }
        let times = request.frame_times_secs;
        if times.is_empty() {
            return Place::At((relative * self.fps).round().max(0.0) as usize);
        }
        let at = times.partition_point(|&t| t < relative);
        let candidates = [at.checked_sub(1), Some(at)];
        let nearest = candidates
            .iter()
            .flatten()
            .filter_map(|&i| times.get(i).map(|&t| (i, (t - relative).abs())))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match nearest {
            Some((i, distance)) if distance <= self.tolerance_secs => Place::At(i),
            Some((i, _)) if i + 1 >= times.len() && relative > 0.0 => Place::After,
            _ => Place::Before,
        }
    }

    /// The time of an episode frame in the file, seconds.
    fn time_of(&self, index: usize) -> f64 {
        let request = self.request;
        request.from_secs
            + request
                .frame_times_secs
                .get(index)
                .copied()
                .unwrap_or(index as f64 / self.fps)
    }
}

/// What to decode, decided once per video before any decoding: the packet index read, the plan
/// moved onto keyframes if that is much cheaper, and the wanted frames shared out into chunks.
struct Planned<'a> {
    timeline: Timeline<'a>,
    /// The frames to decode into the working format (the request's, or keyframe-aligned).
    frames: Vec<usize>,
    thumbnails: BTreeSet<usize>,
    replanned: bool,
    /// The episode's keyframes, as frame indices.
    keyframes: Vec<usize>,
    /// Every frame to decode (working frames, thumbnails, the motion-energy frames).
    wanted: BTreeSet<usize>,
    /// The frames to measure motion energy on, `first..end`.
    motion: Option<(usize, usize)>,
    /// Runs of wanted frames per decoder.
    chunks: Vec<Vec<(usize, usize)>>,
}

impl<'a> Planned<'a> {
    fn new(ff: &'static Ffmpeg, request: &'a VideoRequest<'a>) -> Result<Self, VideoErrorKind> {
        let mut input =
            Input::open(ff, request.path).map_err(|source| VideoErrorKind::Open { source })?;
        let (stream_index, info) = input
            .best_video_stream()
            .and_then(|index| Some((index, input.stream_info(index)?)))
            .ok_or(VideoErrorKind::NoVideoTrack)?;
        // Opened once here so that a missing decoder is one failure, not one per chunk.
        open_decoder(&input, stream_index, 1)?;
        let fps = match rate_hz(info.avg_frame_rate) {
            Some(rate) if rate != 0.0 => rate,
            _ => 30.0,
        };
        let mut steps: Vec<f64> = request
            .frame_times_secs
            .windows(2)
            .filter_map(|w| match w {
                [a, b] if b > a => Some(b - a),
                _ => None,
            })
            .collect();
        steps.sort_by(f64::total_cmp);
        let median_step = steps.get(steps.len() / 2).copied().unwrap_or(1.0 / 30.0);
        let timeline = Timeline {
            request,
            time_base: info.time_base,
            fps,
            tolerance_secs: 0.45 * median_step,
        };
        let mut packet = Packet::new(ff).map_err(|_| VideoErrorKind::OutOfMemory)?;
        let keyframes = scan_keyframes(&mut input, &mut packet, stream_index, &timeline)?;
        let mut frames = request.frames.to_vec();
        let mut thumbnails: BTreeSet<usize> = request.thumbnails.iter().copied().collect();
        let mut replanned = false;
        if !request.every_frame {
            let planned = FramePlan {
                frames: frames.clone(),
                thumbnails: thumbnails.iter().copied().collect(),
                every_frame: false,
            };
            if planned.decode_cost(&keyframes) > MAX_DECODE_FACTOR * planned.frames.len().max(1)
                && let Some(aligned) =
                    FramePlan::keyframe_aligned(request.frame_count, request.budget, &keyframes)
            {
                thumbnails = aligned.thumbnails.iter().copied().collect();
                frames = aligned.frames;
                replanned = true;
            }
        }
        // Decoding the window starts at the keyframe at or before its first frame anyway, so
        // the motion energy is measured from there: more of it for no more decoding.
        let motion = request.motion_frames.map(|(first, end)| {
            let keyframe = keyframes
                .get(keyframes.partition_point(|&k| k <= first).wrapping_sub(1))
                .copied()
                .unwrap_or(first);
            (keyframe.min(first), end.min(request.frame_times_secs.len()))
        });
        let mut wanted: BTreeSet<usize> = frames.iter().copied().collect();
        wanted.extend(&thumbnails);
        if let Some((first, end)) = motion {
            wanted.extend(first..end);
        }
        let sorted: Vec<usize> = wanted.iter().copied().collect();
        let chunks = split_runs(&runs(&sorted), &keyframes, 2 * rayon::current_num_threads());
        Ok(Self {
            timeline,
            frames,
            thumbnails,
            replanned,
            keyframes,
            wanted,
            motion,
            chunks,
        })
    }
}

fn open_decoder(
    input: &Input,
    stream_index: usize,
    threads: usize,
) -> Result<Decoder, VideoErrorKind> {
    Ok(Decoder::open(input, stream_index, Some(threads.max(1)))?)
}

/// The keyframes of the episode's span, as frame indices, from the packet index (demux only:
/// no decoding).
fn scan_keyframes(
    input: &mut Input,
    packet: &mut Packet,
    stream_index: usize,
    timeline: &Timeline<'_>,
) -> Result<Vec<usize>, VideoErrorKind> {
    let from_secs = timeline.request.from_secs;
    if from_secs > 0.5 {
        let micros = (from_secs * 1e6) as i64;
        input
            .seek(i64::MIN, micros, micros + 1)
            .map_err(|source| VideoErrorKind::SeekToStart { from_secs, source })?;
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
            && matches!(timeline.place(dts), Place::After)
        {
            break;
        }
        if packet.is_key()
            && let Some(pts) = packet.pts()
            && let Place::At(index) = timeline.place(pts)
        {
            keys.push(index);
        }
    }
    keys.sort_unstable();
    keys.dedup();
    Ok(keys)
}

/// A chunk shorter than this many frames is not worth its own decoder (opening the file and
/// the decoder, and the pre-roll after its first seek, cost about a frame each).
const MIN_CHUNK_FRAMES: usize = 8;

/// Shares runs of wanted frames (`(first, last)` inclusive, sorted) out between at most about
/// `parts` decoders, in order, about the same number of frames each, so that the cores share a
/// camera's decoding (`FFmpeg`'s frame threads gain 1.4–1.8× on two cores for a long run, less
/// after every seek; separate decoders on separate stretches gain ~2×). A run longer than a
/// share is cut on keyframes (`keyframes`: sorted frame indices), so that each later piece
/// starts on a keyframe and needs no pre-roll; the piece before a cut ends on that keyframe,
/// one frame more than it must, so that the keyframe's motion energy (its difference to the
/// frame before) is still measured. A run without keyframes inside stays whole.
fn split_runs(
    runs: &[(usize, usize)],
    keyframes: &[usize],
    parts: usize,
) -> Vec<Vec<(usize, usize)>> {
    let total: usize = runs.iter().map(|&(first, last)| last + 1 - first).sum();
    if total == 0 {
        return Vec::new();
    }
    let share = total.div_ceil(parts.max(1)).max(MIN_CHUNK_FRAMES);
    let mut pieces: Vec<(usize, usize)> = Vec::new();
    for &(first, last) in runs {
        let mut start = first;
        while last + 1 - start > share + share / 2 {
            let target = start + share;
            let inside = keyframes.partition_point(|&k| k <= start)
                ..keyframes.partition_point(|&k| k < last);
            let Some(cut) = keyframes
                .get(inside)
                .and_then(|inside| inside.iter().copied().min_by_key(|k| k.abs_diff(target)))
            else {
                break;
            };
            pieces.push((start, cut));
            start = cut;
        }
        pieces.push((start, last));
    }
    let mut chunks: Vec<Vec<(usize, usize)>> = Vec::new();
    let mut size = 0;
    for piece in pieces {
        match chunks.last_mut() {
            Some(chunk) if size < share => chunk.push(piece),
            _ => {
                chunks.push(vec![piece]);
                size = 0;
            }
        }
        size += piece.1 + 1 - piece.0;
    }
    chunks
}

/// What one chunk's decoder produced.
#[derive(Default)]
struct ChunkOutput {
    frames: Vec<DecodedFrame>,
    thumbnails: Vec<(usize, RgbImage)>,
    /// Motion energy per frame index, where measured.
    energy: Vec<(usize, f32)>,
    decoded: usize,
    bad_packets: usize,
    /// The first rejected packet's error.
    packet_error: Option<AvError>,
    /// Why the chunk stopped early (cannot seek, cannot read on).
    error: Option<VideoErrorKind>,
}

/// One decoder over one chunk's runs of wanted frames.
struct Chunk<'a> {
    planned: &'a Planned<'a>,
    runs: &'a [(usize, usize)],
    grey_scaler: Option<Scaler>,
    out: ChunkOutput,
}

impl<'a> Chunk<'a> {
    fn new(planned: &'a Planned<'a>, runs: &'a [(usize, usize)]) -> Self {
        Self {
            planned,
            runs,
            grey_scaler: None,
            out: ChunkOutput::default(),
        }
    }

    /// Decodes the chunk's runs: between two runs it seeks when a keyframe lies between where
    /// it is and the next run's first frame (without keyframes: when the gap is longer than the
    /// longest pre-roll seen so far), else it goes straight on.
    #[expect(
        clippy::too_many_lines,
        reason = "one demux/decode loop with its seek decisions"
    )]
    fn run(&mut self, ff: &'static Ffmpeg, threads: usize) -> Result<(), VideoErrorKind> {
        let planned = self.planned;
        let timeline = &planned.timeline;
        let request = timeline.request;
        let mut input =
            Input::open(ff, request.path).map_err(|source| VideoErrorKind::Open { source })?;
        let stream_index = input
            .best_video_stream()
            .ok_or(VideoErrorKind::NoVideoTrack)?;
        let mut decoder = open_decoder(&input, stream_index, threads)?;
        let mut packet = Packet::new(ff).map_err(|_| VideoErrorKind::OutOfMemory)?;
        let mut frame = Frame::new(ff).ok_or(VideoErrorKind::OutOfMemory)?;
        let keyframes = &planned.keyframes;
        let keyframe_before = |index: usize| {
            keyframes
                .get(keyframes.partition_point(|&k| k <= index).wrapping_sub(1))
                .copied()
        };
        let motion = planned.motion;
        let runs = self.runs;

        let mut run = 0_usize;
        let mut preroll_max = 0_usize;
        let mut last_index: Option<usize> = None;
        let mut since_seek: Option<usize> = None; // frames decoded since the last seek, before the run start
        // From the file's start, decoding up to a first run within 0.5 s costs no more than the
        // seek's pre-roll would.
        let mut seek_to: Option<usize> = runs
            .first()
            .map(|&(start, _)| start)
            .filter(|&start| timeline.time_of(start) > -1.0);
        let mut previous_grid: Option<(usize, Vec<u8>)> = None;
        let mut at_eof = false;
        'decode: while run < runs.len() {
            if let Some(target) = seek_to.take() {
                // The last keyframe at or before the frame (which may be the frame itself).
                let micros = ((timeline.time_of(target) + timeline.tolerance_secs) * 1e6) as i64;
                input
                    .seek(i64::MIN, micros.max(0), micros.max(0) + 1)
                    .map_err(|source| VideoErrorKind::Seek {
                        frame: target,
                        source,
                    })?;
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
                            self.out.bad_packets += 1;
                            self.out.packet_error.get_or_insert(error);
                            continue;
                        }
                    }
                    Err(error) if error.is_eof() => {
                        at_eof = true;
                        let _ = decoder.send_eof();
                    }
                    Err(error) if error.is_invalid_data() => {
                        self.out.bad_packets += 1;
                        self.out.packet_error.get_or_insert(error);
                        continue;
                    }
                    Err(source) => return Err(VideoErrorKind::Read { source }),
                }
            }
            let mut received_any = false;
            while decoder.receive(&mut frame).is_ok() {
                received_any = true;
                self.out.decoded += 1;
                let Some(ts) = frame.best_effort_timestamp().or_else(|| frame.pts()) else {
                    continue;
                };
                let index = match timeline.place(ts) {
                    Place::Before => continue,
                    Place::After => break 'decode,
                    Place::At(index) => index,
                };
                let Some(&(start, end)) = runs.get(run) else {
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
                if planned.wanted.contains(&index) {
                    if let Some(luma) = self.luma(ff, &frame) {
                        if motion.is_some_and(|(first, end)| (first..end).contains(&index)) {
                            let grid = motion_grid(&luma);
                            if let Some((previous, prev_grid)) = &previous_grid
                                && previous + 1 == index
                            {
                                self.out
                                    .energy
                                    .push((index, grid_difference(&grid, prev_grid)));
                            }
                            previous_grid = Some((index, grid));
                        }
                        if planned.frames.binary_search(&index).is_ok() {
                            self.out.frames.push(DecodedFrame {
                                index,
                                image: FrameImage::Luma(luma),
                            });
                        }
                    }
                    if planned.thumbnails.contains(&index)
                        && let Some(rgb) = rgb_of(ff, &frame)
                    {
                        self.out.thumbnails.push((index, rgb));
                    }
                }
                if index >= end {
                    run += 1;
                    while runs.get(run).is_some_and(|&(_, e)| e <= index) {
                        run += 1;
                    }
                    let Some(&(next_start, _)) = runs.get(run) else {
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
    fn runs_are_shared_out_in_order_and_cut_on_keyframes() {
        let frames = |chunks: &[Vec<(usize, usize)>]| -> usize {
            chunks.iter().flatten().map(|&(a, b)| b + 1 - a).sum()
        };
        // Eight bursts of 4 over four decoders: two bursts each, in order.
        let bursts: Vec<(usize, usize)> = (0..8).map(|b| (b * 100, b * 100 + 3)).collect();
        let chunks = split_runs(&bursts, &[], 4);
        assert_eq!(chunks.len(), 4);
        assert!(chunks.iter().all(|chunk| chunk.len() == 2));
        assert_eq!(chunks.concat(), bursts);
        // One long run, keyframes every 50: cut on keyframes, each cut frame in both pieces.
        let keys: Vec<usize> = (0..600).step_by(50).collect();
        let chunks = split_runs(&[(0, 599)], &keys, 4);
        assert_eq!(
            chunks,
            vec![
                vec![(0, 150)],
                vec![(150, 300)],
                vec![(300, 450)],
                vec![(450, 599)]
            ]
        );
        assert_eq!(frames(&chunks), 600 + 3);
        // Without a keyframe inside, a run stays whole; tiny plans stay in one decoder.
        assert_eq!(split_runs(&[(10, 599)], &[0], 4), vec![vec![(10, 599)]]);
        assert_eq!(split_runs(&[(0, 3), (9, 12)], &keys, 4).len(), 1);
        assert!(split_runs(&[], &keys, 4).is_empty());
        // Never more than about `parts` decoders, whatever the keyframes.
        let every: Vec<usize> = (0..900).step_by(2).collect();
        let chunks = split_runs(&[(0, 899)], &every, 4);
        assert!((4..=5).contains(&chunks.len()), "{chunks:?}");
        assert!(
            chunks
                .windows(2)
                .all(|w| w[0].last().map(|r| r.1) == w[1].first().map(|r| r.0))
        );
    }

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
            motion_frames: Some((0, 12)),
            threads: 1,
        };
        let reason = FfmpegLoadError::Version {
            soname: "libavcodec.so.59".to_owned(),
            found_major: 59,
            found_minor: 18,
            major: 59,
            minor: 37,
        };
        let out = decode_with(Err(reason.clone()), &request);
        assert_eq!(out.failures.len(), 1, "{:?}", out.failures);
        assert_eq!(out.failures[0].index, None);
        assert_eq!(out.failures[0].path.as_deref(), Some(request.path));
        let message = &out.failures[0].message;
        assert_eq!(*message, reason.to_string());
        assert!(
            message.starts_with("video decoding needs FFmpeg"),
            "{message}"
        );
        assert!(
            message.contains("(libavcodec.so.59 is version 59.18, "),
            "{message}"
        );
        assert!(
            message.contains("; install them (Debian/Ubuntu: apt install libavcodec"),
            "{message}"
        );
        assert!(out.frames.is_empty() && out.thumbnails.is_empty());
        assert_eq!((out.decoded, out.motion_energy), (0, None));
    }
}
