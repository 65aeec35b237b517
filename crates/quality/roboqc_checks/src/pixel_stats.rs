//! Measurements on decoded frames (8-bit luma, at most 640 px wide): sharpness, exposure,
//! frame differences and global motion. Pure functions, shared by the pixel checks, and
//! [`PixelMeasures`], the per-episode record of what several checks measure on the same frames.
//!
//! Speed matters here: a 30 s, 3-camera episode has ~100 sampled 640×480 frames (thousands with
//! `--all-frames`), and every check looks at every one. So the loops are written in the shapes
//! the compiler vectorises (contiguous rows, small integer lanes, no per-pixel bounds checks),
//! a frame's exposure is measured once for the four checks that judge it, and the per-frame
//! work runs on rayon's pool (both cores for a lone episode; among the episode workers of
//! `roboqc check` otherwise). The results are bit-identical to the straightforward loops: every
//! sum is an exact integer before it becomes an `f64`.

use std::sync::OnceLock;

use rayon::prelude::*;
use roboqc_model::{CameraPixels, DecodedFrame, EpisodePixels, FrameImage, LumaImage};

/// What several pixel checks measure on the same decoded frames, measured once per episode on
/// first use (in parallel over every frame of every camera) and then shared: `black_frames`,
/// `frozen_camera`, `blurry_frames` and `bad_exposure` all start from each frame's exposure.
#[derive(Debug)]
pub struct PixelMeasures<'a> {
    pixels: &'a EpisodePixels,
    /// Per camera (as in `pixels.cameras`), per luma frame (as [`luma_frames`] lists them).
    exposures: OnceLock<Vec<Vec<Exposure>>>,
}

/// A decoded luma frame with its exposure.
#[derive(Debug, Clone, Copy)]
pub struct MeasuredFrame<'a> {
    /// Frame index in the stream.
    pub index: usize,
    /// The frame.
    pub image: &'a LumaImage,
    /// Its exposure statistics.
    pub exposure: Exposure,
}

impl<'a> PixelMeasures<'a> {
    /// Nothing measured yet.
    pub fn new(pixels: &'a EpisodePixels) -> Self {
        Self {
            pixels,
            exposures: OnceLock::new(),
        }
    }

    /// The decoded frames measured.
    pub fn pixels(&self) -> &'a EpisodePixels {
        self.pixels
    }

    /// The colour cameras, in stream order, each with its luma frames and their exposure.
    pub fn colour_cameras(
        &self,
    ) -> impl Iterator<Item = (&'a CameraPixels, Vec<MeasuredFrame<'a>>)> + '_ {
        let exposures = self.exposures.get_or_init(|| {
            let frames: Vec<(usize, &LumaImage)> = self
                .pixels
                .cameras
                .iter()
                .enumerate()
                .flat_map(|(camera, pixels)| luma_frames(pixels).map(move |(_, f)| (camera, f)))
                .collect();
            let measured: Vec<(usize, Exposure)> = frames
                .par_iter()
                .map(|&(camera, image)| (camera, exposure(image)))
                .collect();
            let mut exposures = vec![Vec::new(); self.pixels.cameras.len()];
            for (camera, exposure) in measured {
                if let Some(list) = exposures.get_mut(camera) {
                    list.push(exposure);
                }
            }
            exposures
        });
        self.pixels
            .cameras
            .iter()
            .zip(exposures)
            .filter(|(camera, _)| !camera.depth)
            .map(|(camera, exposures)| {
                let frames = luma_frames(camera)
                    .zip(exposures)
                    .map(|((index, image), &exposure)| MeasuredFrame {
                        index,
                        image,
                        exposure,
                    })
                    .collect();
                (camera, frames)
            })
    }
}

/// Pixels added up in 32-bit lanes before a 64-bit total takes them: small integer lanes are
/// what lets the compiler process 8–32 pixels per instruction, and 1024 squared Laplacians (at
/// most 1020² each) stay far below `i32::MAX`.
const LANE_CHUNK: usize = 1024;

/// Variance of the 4-neighbour Laplacian over the interior pixels: high for sharp edges, low
/// for defocus and motion blur (the evaluation guide's blur score). 0 for images under 3×3.
pub fn laplacian_variance(image: &LumaImage) -> f64 {
    let (w, h) = (image.width as usize, image.height as usize);
    if w < 3 || h < 3 {
        return 0.0;
    }
    // Whole rows only: a `data` shorter than width × height ends the image early.
    let rows = image.data.chunks_exact(w).take(h);
    let (mut sum, mut sum_sq, mut n) = (0.0_f64, 0.0_f64, 0_u64);
    for ((up, row), down) in rows.clone().zip(rows.clone().skip(1)).zip(rows.skip(2)) {
        let (row_sum, row_sq) = laplacian_row(up, row, down);
        // Exact integer sums per row, then f64 across rows.
        sum += row_sum as f64;
        sum_sq += row_sq as f64;
        n += (w - 2) as u64;
    }
    if n == 0 {
        return 0.0;
    }
    let mean = sum / n as f64;
    (sum_sq / n as f64 - mean * mean).max(0.0)
}

/// Sum and sum of squares of the Laplacian along one interior row (`row` between `up` and
/// `down`, all of the same length ≥ 3).
fn laplacian_row(up: &[u8], row: &[u8], down: &[u8]) -> (i64, i64) {
    let inner = row.len().saturating_sub(2);
    let (Some(left), Some(centre), Some(right), Some(up), Some(down)) = (
        row.get(..inner),
        row.get(1..=inner),
        row.get(2..2 + inner),
        up.get(1..=inner),
        down.get(1..=inner),
    ) else {
        return (0, 0);
    };
    let (mut sum, mut sum_sq) = (0_i64, 0_i64);
    let chunks = left
        .chunks(LANE_CHUNK)
        .zip(centre.chunks(LANE_CHUNK))
        .zip(right.chunks(LANE_CHUNK))
        .zip(up.chunks(LANE_CHUNK).zip(down.chunks(LANE_CHUNK)));
    for (((left, centre), right), (up, down)) in chunks {
        let (mut chunk_sum, mut chunk_sq) = (0_i32, 0_i32);
        for (((&l, &c), &r), (&u, &d)) in
            left.iter().zip(centre).zip(right).zip(up.iter().zip(down))
        {
            // In 16 bits (−1020..=1020): twice the lanes of 32.
            let laplacian =
                i16::from(l) + i16::from(r) + i16::from(u) + i16::from(d) - 4 * i16::from(c);
            chunk_sum += i32::from(laplacian);
            chunk_sq += i32::from(laplacian) * i32::from(laplacian);
        }
        sum += i64::from(chunk_sum);
        sum_sq += i64::from(chunk_sq);
    }
    (sum, sum_sq)
}

/// Exposure statistics of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exposure {
    /// Mean luma, 0–255.
    pub mean: f64,
    /// Histogram spread: 99th minus 1st percentile of luma.
    pub spread: f64,
    /// Fraction of pixels at or below 2 (crushed blacks).
    pub dark_clipped: f64,
    /// Fraction of pixels at or above 253 (blown highlights).
    pub bright_clipped: f64,
}

/// The exposure statistics of a frame, from its 256-bin histogram.
pub fn exposure(image: &LumaImage) -> Exposure {
    let histogram = histogram(&image.data);
    let total = image.data.len().max(1) as f64;
    let mean = histogram
        .iter()
        .enumerate()
        .map(|(value, &count)| value as f64 * count as f64)
        .sum::<f64>()
        / total;
    let percentile = |share: f64| {
        let target = share * total;
        let mut seen = 0.0;
        for (value, &count) in histogram.iter().enumerate() {
            seen += count as f64;
            if seen >= target {
                return value as f64;
            }
        }
        255.0
    };
    let dark: u64 = histogram.iter().take(3).sum();
    let bright: u64 = histogram.iter().skip(253).sum();
    Exposure {
        mean,
        spread: percentile(0.99) - percentile(0.01),
        dark_clipped: dark as f64 / total,
        bright_clipped: bright as f64 / total,
    }
}

/// The 256-bin histogram of `values`.
fn histogram(values: &[u8]) -> [u64; 256] {
    let mut histogram = [0_u64; 256];
    // Blocks small enough for 32-bit counters.
    for block in values.chunks(1 << 24) {
        // Four tables filled in turn: with one, a run of equal pixels (a flat wall, clipped
        // highlights) makes every increment wait for the previous one to the same counter.
        // Indexing a 256-entry table with a `u8` cannot go out of bounds.
        let mut tables = [[0_u32; 256]; 4];
        let [t0, t1, t2, t3] = &mut tables;
        let quads = block.chunks_exact(4);
        for &value in quads.remainder() {
            t0[usize::from(value)] += 1;
        }
        for quad in quads {
            if let &[a, b, c, d] = quad {
                t0[usize::from(a)] += 1;
                t1[usize::from(b)] += 1;
                t2[usize::from(c)] += 1;
                t3[usize::from(d)] += 1;
            }
        }
        for (bin, (((a, b), c), d)) in histogram
            .iter_mut()
            .zip(t0.iter().zip(t1.iter()).zip(t2.iter()).zip(t3.iter()))
        {
            *bin += u64::from(*a) + u64::from(*b) + u64::from(*c) + u64::from(*d);
        }
    }
    histogram
}

/// Mean absolute difference of two frames of the same size (0–255); `None` when sizes differ.
pub fn mean_abs_difference(a: &LumaImage, b: &LumaImage) -> Option<f64> {
    if a.width != b.width || a.height != b.height || a.data.is_empty() {
        return None;
    }
    let sum = sum_over_pixels(&a.data, &b.data, |x, y| u32::from(x.abs_diff(y)));
    Some(sum as f64 / a.data.len() as f64)
}

/// Fraction of pixels whose luma differs by more than 2 grey levels between two frames of the
/// same size; `None` when sizes differ. A repeated frame changes none; a small object moving in
/// front of a still, compressed background still changes hundreds.
pub fn changed_fraction(a: &LumaImage, b: &LumaImage) -> Option<f64> {
    if a.width != b.width || a.height != b.height || a.data.is_empty() {
        return None;
    }
    let changed = sum_over_pixels(&a.data, &b.data, |x, y| u32::from(x.abs_diff(y) > 2));
    Some(changed as f64 / a.data.len() as f64)
}

/// `Σ f(a[i], b[i])` over the common length, for per-pixel values of at most 255: summed in
/// 32-bit lanes per [`LANE_CHUNK`] pixels (vectorised), then in 64 bits.
fn sum_over_pixels(a: &[u8], b: &[u8], f: impl Fn(u8, u8) -> u32) -> u64 {
    a.chunks(LANE_CHUNK)
        .zip(b.chunks(LANE_CHUNK))
        .map(|(a, b)| u64::from(a.iter().zip(b).map(|(&x, &y)| f(x, y)).sum::<u32>()))
        .sum()
}

/// A global (whole-image) shift between two frames, in working pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlobalMotion {
    /// Horizontal shift, pixels (positive: content moved right).
    pub dx: f64,
    /// Vertical shift, pixels (positive: content moved down).
    pub dy: f64,
    /// Share of textured blocks that agree with the shift (within one step).
    pub agreement: f64,
}

impl GlobalMotion {
    /// Length of the shift, pixels.
    pub fn magnitude(&self) -> f64 {
        self.dx.hypot(self.dy)
    }
}

/// Half-resolution block search range, pixels (±12 working pixels).
const SEARCH: i64 = 6;
/// Candidate shifts per axis.
const SHIFTS: usize = 2 * SEARCH as usize + 1;
/// Block side at half resolution.
const BLOCK: usize = 24;
/// Side of the part of the next frame a block's search covers.
const SPAN: usize = BLOCK + 2 * SEARCH as usize;

/// The global shift between two frames: a block-matching search (±6 px at half resolution) on
/// a grid of blocks; the median block shift when most textured blocks agree on it (a camera
/// that moves shifts everything; an arm moving in front of a fixed camera shifts a few blocks).
/// `None` when the frames differ in size, are too small or too flat to tell.
pub fn global_motion(previous: &LumaImage, current: &LumaImage) -> Option<GlobalMotion> {
    if previous.width != current.width || previous.height != current.height {
        return None;
    }
    global_motion_of_halves(&HalfImage::of(previous)?, &HalfImage::of(current)?)
}

/// A frame at half resolution (2×2 means), the resolution [`global_motion`] searches at. Kept
/// so that a frame between two pairs is halved once.
#[derive(Debug, Clone)]
struct HalfImage(LumaImage);

impl HalfImage {
    /// The half-resolution image, or `None` when it would be too small to search (under
    /// 36×36 half-resolution pixels).
    fn of(image: &LumaImage) -> Option<Self> {
        let margin = SEARCH as usize;
        let (w, h) = (image.width as usize / 2, image.height as usize / 2);
        if w < BLOCK + 2 * margin || h < BLOCK + 2 * margin {
            return None;
        }
        Some(Self(half(image)))
    }
}

/// [`global_motion`] on frames already halved.
fn global_motion_of_halves(previous: &HalfImage, current: &HalfImage) -> Option<GlobalMotion> {
    let (a, b) = (&previous.0, &current.0);
    if a.width != b.width || a.height != b.height {
        return None;
    }
    let (w, h) = (a.width as usize, a.height as usize);
    let margin = SEARCH as usize;
    if w < BLOCK + 2 * margin || h < BLOCK + 2 * margin {
        return None;
    }
    let columns = ((w - 2 * margin) / BLOCK).min(6);
    let rows = ((h - 2 * margin) / BLOCK).min(4);
    let mut shifts: Vec<(i64, i64)> = Vec::new();
    let mut textured = 0_usize;
    for row in 0..rows {
        for column in 0..columns {
            let x0 = margin + column * (w - 2 * margin - BLOCK) / columns.saturating_sub(1).max(1);
            let y0 = margin + row * (h - 2 * margin - BLOCK) / rows.saturating_sub(1).max(1);
            if block_variance(a, x0, y0) < 25.0 {
                continue; // flat: any shift matches
            }
            textured += 1;
            if let Some(shift) = best_shift(a, b, x0, y0) {
                shifts.push(shift);
            }
        }
    }
    if textured < 4 || shifts.len() < 4 {
        return None;
    }
    let mut xs: Vec<i64> = shifts.iter().map(|s| s.0).collect();
    let mut ys: Vec<i64> = shifts.iter().map(|s| s.1).collect();
    xs.sort_unstable();
    ys.sort_unstable();
    let (mx, my) = (*xs.get(xs.len() / 2)?, *ys.get(ys.len() / 2)?);
    let agree = shifts
        .iter()
        .filter(|(x, y)| (x - mx).abs() <= 1 && (y - my).abs() <= 1)
        .count();
    Some(GlobalMotion {
        dx: 2.0 * mx as f64,
        dy: 2.0 * my as f64,
        agreement: agree as f64 / textured as f64,
    })
}

/// 2×2 means; pixels missing from a short `data` count as 0.
fn half(image: &LumaImage) -> LumaImage {
    let (w, h) = (image.width as usize / 2, image.height as usize / 2);
    let full_w = image.width as usize;
    let needed = 2 * h * full_w;
    let padded;
    let source: &[u8] = if image.data.len() >= needed {
        &image.data
    } else {
        let mut copy = image.data.clone();
        copy.resize(needed, 0);
        padded = copy;
        &padded
    };
    let mut data = vec![0_u8; w * h];
    if w > 0 {
        // Vertical sums of a stretch of the row pair first, then the horizontal pairs of
        // those: two plain loops the compiler vectorises, where one loop over 2×2 squares
        // does not.
        let mut vertical = [0_u16; 2 * LANE_CHUNK];
        for (rows, out) in source
            .chunks_exact(2 * full_w)
            .zip(data.chunks_exact_mut(w))
        {
            let (top, bottom) = rows.split_at(full_w);
            let stretches = top
                .chunks(2 * LANE_CHUNK)
                .zip(bottom.chunks(2 * LANE_CHUNK))
                .zip(out.chunks_mut(LANE_CHUNK));
            for ((top, bottom), out) in stretches {
                for ((sum, t), b) in vertical.iter_mut().zip(top).zip(bottom) {
                    *sum = u16::from(*t) + u16::from(*b);
                }
                for (value, pair) in out.iter_mut().zip(vertical.chunks_exact(2)) {
                    if let &[left, right] = pair {
                        *value = ((left + right) / 4) as u8;
                    }
                }
            }
        }
    }
    LumaImage {
        width: w as u32,
        height: h as u32,
        data,
    }
}

fn block_variance(image: &LumaImage, x0: usize, y0: usize) -> f64 {
    let w = image.width as usize;
    let (mut sum, mut sum_sq) = (0.0, 0.0);
    for y in y0..y0 + BLOCK {
        for x in x0..x0 + BLOCK {
            let v = f64::from(image.data.get(y * w + x).copied().unwrap_or(0));
            sum += v;
            sum_sq += v * v;
        }
    }
    let n = (BLOCK * BLOCK) as f64;
    sum_sq / n - (sum / n).powi(2)
}

/// The shift of the block at `(x0, y0)` of `a` that best matches `b` (least sum of absolute
/// differences), or `None` when the match is ambiguous (no better than the worst by 5%) or the
/// search window leaves `b`.
fn best_shift(a: &LumaImage, b: &LumaImage, x0: usize, y0: usize) -> Option<(i64, i64)> {
    let w = a.width as usize;
    let margin = SEARCH as usize;
    let (left, top) = (x0.checked_sub(margin)?, y0.checked_sub(margin)?);
    let mut block = [[0_u8; BLOCK]; BLOCK];
    for (y, row) in (y0..).zip(&mut block) {
        let start = y * w + x0;
        row.copy_from_slice(a.data.get(start..start + BLOCK)?);
    }
    // The part of `b` any candidate shift can land on.
    let mut window: [&[u8]; SPAN] = [&[]; SPAN];
    for (y, row) in (top..).zip(&mut window) {
        let start = y * w + left;
        *row = b.data.get(start..start + SPAN)?;
    }
    // The sum of absolute differences of every candidate shift, `[dy][dx]` from −SEARCH. Each
    // block row as its first 16 and last 8 bytes, each summed as `i32` absolute differences:
    // the form the compiler vectorises best (measured 3× faster than 24-wide `abs_diff`).
    let mut sads = [[0_i32; SHIFTS]; SHIFTS];
    for (dy, sads) in sads.iter_mut().enumerate() {
        let rows = window.get(dy..dy + BLOCK)?;
        for (dx, sad) in sads.iter_mut().enumerate() {
            for (row_a, row_b) in block.iter().zip(rows) {
                let (a16, a8) = row_a.split_at(16);
                let (b16, b8) = row_b.get(dx..dx + BLOCK)?.split_at(16);
                let mut head = 0_i32;
                for (p, q) in a16.iter().zip(b16) {
                    head += (i32::from(*p) - i32::from(*q)).abs();
                }
                let mut tail = 0_i32;
                for (p, q) in a8.iter().zip(b8) {
                    tail += (i32::from(*p) - i32::from(*q)).abs();
                }
                *sad += head + tail;
            }
        }
    }
    let mut best = (u64::MAX, 0_i64, 0_i64);
    let mut worst = 0_u64;
    for (dy, row) in (-SEARCH..=SEARCH).zip(&sads) {
        for (dx, &sad) in (-SEARCH..=SEARCH).zip(row) {
            let sad = u64::from(sad.unsigned_abs());
            worst = worst.max(sad);
            // Prefer the smaller shift on ties, so that a still camera reads as still.
            if sad < best.0 || (sad == best.0 && dx.abs() + dy.abs() < best.1.abs() + best.2.abs())
            {
                best = (sad, dx, dy);
            }
        }
    }
    (best.0 as f64 <= 0.95 * worst as f64).then_some((best.1, best.2))
}

/// [`global_motion`] of each pair `(index, previous, current)`, in order, on rayon's pool in
/// runs of 8 pairs. Within a run, a pair whose `previous` is the last pair's `current` (a burst
/// of consecutive frames) reuses that frame's half-resolution image: each frame is halved once.
pub fn global_motions(pairs: &[(usize, &LumaImage, &LumaImage)]) -> Vec<Option<GlobalMotion>> {
    pairs
        .par_chunks(8)
        .flat_map_iter(|run| {
            let mut motions = Vec::with_capacity(run.len());
            let mut last: Option<(&LumaImage, Option<HalfImage>)> = None;
            for &(_, a, b) in run {
                let half_a = match last.take() {
                    Some((image, half)) if std::ptr::eq(image, a) => half,
                    _ => HalfImage::of(a),
                };
                let half_b = HalfImage::of(b);
                let same_size = a.width == b.width && a.height == b.height;
                motions.push(match (&half_a, &half_b) {
                    (Some(x), Some(y)) if same_size => global_motion_of_halves(x, y),
                    _ => None,
                });
                last = Some((b, half_b));
            }
            motions
        })
        .collect()
}

/// The luma frames of a camera, in index order (depth frames are skipped).
pub fn luma_frames(camera: &CameraPixels) -> impl Iterator<Item = (usize, &LumaImage)> {
    camera
        .frames
        .iter()
        .filter_map(|DecodedFrame { index, image }| match image {
            FrameImage::Luma(luma) => Some((*index, luma)),
            FrameImage::Depth(_) => None,
        })
}

/// Consecutive decoded frames `(i, i + 1)` of a camera.
pub fn consecutive_pairs(camera: &CameraPixels) -> Vec<(usize, &LumaImage, &LumaImage)> {
    let frames: Vec<(usize, &LumaImage)> = luma_frames(camera).collect();
    frames
        .windows(2)
        .filter_map(|pair| match pair {
            [(i, a), (j, b)] if i + 1 == *j => Some((*i, *a, *b)),
            _ => None,
        })
        .collect()
}

/// The frame range `start..=end` of a camera stream, with its times when the episode has them.
pub(crate) fn camera_range(
    cx: &crate::check::EpisodeContext<'_>,
    camera: &str,
    start: usize,
    end: usize,
) -> roboqc_findings::FrameRange {
    let nanos = cx
        .episode
        .stream(camera)
        .map(|stream| stream.timestamps.nanos.as_slice())
        .unwrap_or_default();
    crate::series::frame_range(nanos, start, end)
}

/// Seconds between two frames of a camera stream (from its timestamps, else its rate).
pub(crate) fn camera_span_secs(
    cx: &crate::check::EpisodeContext<'_>,
    camera: &str,
    start: usize,
    end: usize,
) -> f64 {
    let stream = cx.episode.stream(camera);
    let nanos = stream
        .map(|s| s.timestamps.nanos.as_slice())
        .unwrap_or_default();
    if let (Some(a), Some(b)) = (nanos.get(start), nanos.get(end)) {
        (b - a) as f64 / roboqc_model::NANOS_PER_SEC
    } else {
        let hz = stream.and_then(|s| cx.rate_hz(s)).unwrap_or(30.0);
        end.saturating_sub(start) as f64 / hz
    }
}

/// "frames 3–7 of 32 sampled" or "all 900 frames", for messages.
pub(crate) fn sample_note(camera: &CameraPixels) -> String {
    if camera.every_frame {
        format!("all {} frames", camera.frame_count)
    } else {
        format!(
            "{} sampled frames of {} (`--all-frames` checks every frame)",
            camera.frames.len(),
            camera.frame_count
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(width: u32, height: u32, f: impl Fn(u32, u32) -> u8) -> LumaImage {
        let data = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect();
        LumaImage::new(width, height, data).unwrap()
    }

    fn texture(x: u32, y: u32) -> u8 {
        // Deterministic pseudo-random texture.
        let v =
            (x.wrapping_mul(2_654_435_761) ^ y.wrapping_mul(40_503)).wrapping_mul(2_246_822_519);
        (v >> 24) as u8
    }

    #[test]
    fn laplacian_separates_sharp_from_flat() {
        let flat = image(32, 32, |_, _| 128);
        let checker = image(32, 32, |x, y| if (x + y) % 2 == 0 { 0 } else { 255 });
        assert!(laplacian_variance(&flat).abs() < 1e-9);
        assert!(laplacian_variance(&checker) > 10_000.0);
    }

    #[test]
    fn exposure_of_a_half_black_half_white_frame() {
        let frame = image(10, 10, |x, _| if x < 5 { 0 } else { 255 });
        let stats = exposure(&frame);
        assert!((stats.mean - 127.5).abs() < 1e-9);
        assert!((stats.spread - 255.0).abs() < 1e-9);
        assert!((stats.dark_clipped - 0.5).abs() < 1e-9);
        assert!((stats.bright_clipped - 0.5).abs() < 1e-9);
    }

    #[test]
    fn global_motion_finds_a_whole_image_shift() {
        let a = image(320, 240, texture);
        let shifted = image(320, 240, |x, y| {
            texture(x.wrapping_sub(6), y.wrapping_sub(4))
        });
        let motion = global_motion(&a, &shifted).unwrap();
        assert!((motion.dx - 6.0).abs() < 1e-9, "{motion:?}");
        assert!((motion.dy - 4.0).abs() < 1e-9, "{motion:?}");
        assert!(motion.agreement > 0.9);
        let still = global_motion(&a, &a).unwrap();
        assert!(still.magnitude() < 1e-9);
        assert!(global_motion(&image(320, 240, |_, _| 9), &image(320, 240, |_, _| 9)).is_none());
    }

    /// The straightforward per-pixel loops the vectorised kernels replaced: the kernels must
    /// give bit-identical results.
    mod reference {
        use super::super::{BLOCK, LumaImage, SEARCH};

        fn at(image: &LumaImage, x: usize, y: usize) -> i64 {
            i64::from(
                image
                    .data
                    .get(y * image.width as usize + x)
                    .copied()
                    .unwrap_or(0),
            )
        }

        pub fn laplacian_variance(image: &LumaImage) -> f64 {
            let (w, h) = (image.width as usize, image.height as usize);
            let (mut sum, mut sum_sq, mut n) = (0.0_f64, 0.0_f64, 0_u64);
            for y in 1..h - 1 {
                let (mut row_sum, mut row_sq) = (0_i64, 0_i64);
                for x in 1..w - 1 {
                    let l = at(image, x - 1, y)
                        + at(image, x + 1, y)
                        + at(image, x, y - 1)
                        + at(image, x, y + 1)
                        - 4 * at(image, x, y);
                    row_sum += l;
                    row_sq += l * l;
                }
                sum += row_sum as f64;
                sum_sq += row_sq as f64;
                n += (w - 2) as u64;
            }
            let mean = sum / n as f64;
            (sum_sq / n as f64 - mean * mean).max(0.0)
        }

        pub fn histogram(values: &[u8]) -> [u64; 256] {
            let mut histogram = [0_u64; 256];
            for &v in values {
                histogram[usize::from(v)] += 1;
            }
            histogram
        }

        pub fn half(image: &LumaImage) -> Vec<u8> {
            let (w, h) = (image.width as usize / 2, image.height as usize / 2);
            let mut data = Vec::new();
            for y in 0..h {
                for x in 0..w {
                    let sum = at(image, 2 * x, 2 * y)
                        + at(image, 2 * x + 1, 2 * y)
                        + at(image, 2 * x, 2 * y + 1)
                        + at(image, 2 * x + 1, 2 * y + 1);
                    data.push((sum / 4) as u8);
                }
            }
            data
        }

        /// All candidate SADs of the block at `(x0, y0)`, `[dy][dx]`.
        pub fn sads(a: &LumaImage, b: &LumaImage, x0: usize, y0: usize) -> Vec<Vec<u64>> {
            (-SEARCH..=SEARCH)
                .map(|dy| {
                    (-SEARCH..=SEARCH)
                        .map(|dx| {
                            let mut sad = 0_u64;
                            for y in y0..y0 + BLOCK {
                                for x in x0..x0 + BLOCK {
                                    let (bx, by) =
                                        ((x as i64 + dx) as usize, (y as i64 + dy) as usize);
                                    sad += at(a, x, y).abs_diff(at(b, bx, by));
                                }
                            }
                            sad
                        })
                        .collect()
                })
                .collect()
        }
    }

    #[test]
    fn vectorised_kernels_match_the_per_pixel_loops() {
        // Widths around the 16-byte vectors and the 1024-pixel lane chunks, odd sizes, flat and
        // clipped content, noise.
        for (w, h) in [
            (3, 3),
            (5, 4),
            (17, 9),
            (64, 48),
            (641, 37),
            (2051, 5),
            (320, 240),
        ] {
            for (name, f) in [
                ("texture", texture as fn(u32, u32) -> u8),
                ("flat", |_, _| 255),
                ("ramp", |x, y| ((x + 3 * y) % 256) as u8),
            ] {
                let frame = image(w, h, f);
                assert_eq!(
                    laplacian_variance(&frame).to_bits(),
                    reference::laplacian_variance(&frame).to_bits(),
                    "{name} {w}x{h}"
                );
                assert_eq!(
                    histogram(&frame.data),
                    reference::histogram(&frame.data),
                    "{name} {w}x{h}"
                );
                assert_eq!(half(&frame).data, reference::half(&frame), "{name} {w}x{h}");
                let other = image(w, h, |x, y| f(x + 1, y).wrapping_add(2));
                let changed = frame
                    .data
                    .iter()
                    .zip(&other.data)
                    .filter(|(p, q)| p.abs_diff(**q) > 2)
                    .count();
                assert_eq!(
                    changed_fraction(&frame, &other),
                    Some(changed as f64 / frame.data.len() as f64)
                );
            }
        }
        // A short `data` (not built by `LumaImage::new`) reads as black beyond its end.
        let mut short = image(64, 48, texture);
        short.data.truncate(64 * 30 + 7);
        assert_eq!(half(&short).data, reference::half(&short));
    }

    #[test]
    fn block_search_matches_the_per_pixel_loop() {
        let a = half(&image(320, 240, texture));
        let b = half(&image(320, 240, |x, y| {
            texture(x.wrapping_sub(5), y.wrapping_sub(3)) / 2 + (x % 7) as u8
        }));
        // Half images of 160×120: blocks at the grid's corners and inside.
        for (x0, y0) in [(6, 6), (50, 40), (130, 90), (130, 6)] {
            let sads = reference::sads(&a, &b, x0, y0);
            let worst = sads.iter().flatten().copied().max().unwrap();
            let mut best = (u64::MAX, 0_i64, 0_i64);
            for (dy, row) in (-SEARCH..=SEARCH).zip(&sads) {
                for (dx, &sad) in (-SEARCH..=SEARCH).zip(row) {
                    if sad < best.0
                        || (sad == best.0 && dx.abs() + dy.abs() < best.1.abs() + best.2.abs())
                    {
                        best = (sad, dx, dy);
                    }
                }
            }
            let expected = (best.0 as f64 <= 0.95 * worst as f64).then_some((best.1, best.2));
            assert_eq!(best_shift(&a, &b, x0, y0), expected, "block at {x0},{y0}");
        }
        // The search window leaving the image: no shift.
        assert_eq!(best_shift(&a, &b, 5, 6), None);
        assert_eq!(best_shift(&a, &b, 6, 100), None);
    }

    #[test]
    fn global_motions_of_a_burst_match_pair_by_pair() {
        // Two bursts of consecutive frames (chained pairs share the frame between them), a
        // frame of another size, more than one run of 8 pairs.
        let frames: Vec<LumaImage> = (0..19)
            .map(|k| {
                let (w, h) = if k == 11 { (322, 240) } else { (320, 240) };
                image(w, h, move |x, y| {
                    texture(x.wrapping_sub(k % 5), y.wrapping_sub(k % 3))
                })
            })
            .collect();
        let pairs: Vec<(usize, &LumaImage, &LumaImage)> = frames
            .windows(2)
            .enumerate()
            .filter(|(i, _)| *i != 6)
            .filter_map(|(i, pair)| match pair {
                [a, b] => Some((i, a, b)),
                _ => None,
            })
            .collect();
        let one_by_one: Vec<Option<GlobalMotion>> =
            pairs.iter().map(|(_, a, b)| global_motion(a, b)).collect();
        assert_eq!(global_motions(&pairs), one_by_one);
        assert!(
            one_by_one.iter().filter(|m| m.is_none()).count() == 2,
            "{one_by_one:?}"
        );
        assert!(one_by_one.iter().flatten().any(|m| m.magnitude() > 1.0));
    }
}
