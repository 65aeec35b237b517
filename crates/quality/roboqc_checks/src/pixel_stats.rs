//! Measurements on decoded frames (8-bit luma, at most 640 px wide): sharpness, exposure,
//! frame differences and global motion. Pure functions, shared by the pixel checks.

use roboqc_model::{CameraPixels, DecodedFrame, FrameImage, LumaImage};

/// Variance of the 4-neighbour Laplacian over the interior pixels: high for sharp edges, low
/// for defocus and motion blur (the evaluation guide's blur score). 0 for images under 3×3.
pub fn laplacian_variance(image: &LumaImage) -> f64 {
    let (w, h) = (image.width as usize, image.height as usize);
    if w < 3 || h < 3 {
        return 0.0;
    }
    let data = &image.data;
    let (mut sum, mut sum_sq, mut n) = (0.0_f64, 0.0_f64, 0_u64);
    for y in 1..h - 1 {
        let (Some(up), Some(row), Some(down)) = (
            data.get((y - 1) * w..y * w),
            data.get(y * w..(y + 1) * w),
            data.get((y + 1) * w..(y + 2) * w),
        ) else {
            continue;
        };
        let mut row_sum = 0_i64;
        let mut row_sq = 0_i64;
        for x in 1..w - 1 {
            let centre = i64::from(row.get(x).copied().unwrap_or(0));
            let around = i64::from(row.get(x - 1).copied().unwrap_or(0))
                + i64::from(row.get(x + 1).copied().unwrap_or(0))
                + i64::from(up.get(x).copied().unwrap_or(0))
                + i64::from(down.get(x).copied().unwrap_or(0));
            let laplacian = around - 4 * centre;
            row_sum += laplacian;
            row_sq += laplacian * laplacian;
        }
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
    let mut histogram = [0_u64; 256];
    for &value in &image.data {
        if let Some(bin) = histogram.get_mut(usize::from(value)) {
            *bin += 1;
        }
    }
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

/// Mean absolute difference of two frames of the same size (0–255); `None` when sizes differ.
pub fn mean_abs_difference(a: &LumaImage, b: &LumaImage) -> Option<f64> {
    if a.width != b.width || a.height != b.height || a.data.is_empty() {
        return None;
    }
    let sum: u64 = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    Some(sum as f64 / a.data.len() as f64)
}

/// Fraction of pixels whose luma differs by more than 2 grey levels between two frames of the
/// same size; `None` when sizes differ. A repeated frame changes none; a small object moving in
/// front of a still, compressed background still changes hundreds.
pub fn changed_fraction(a: &LumaImage, b: &LumaImage) -> Option<f64> {
    if a.width != b.width || a.height != b.height || a.data.is_empty() {
        return None;
    }
    let changed = a
        .data
        .iter()
        .zip(&b.data)
        .filter(|(x, y)| x.abs_diff(**y) > 2)
        .count();
    Some(changed as f64 / a.data.len() as f64)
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
/// Block side at half resolution.
const BLOCK: usize = 24;

/// The global shift between two frames: a block-matching search (±6 px at half resolution) on
/// a grid of blocks; the median block shift when most textured blocks agree on it (a camera
/// that moves shifts everything; an arm moving in front of a fixed camera shifts a few blocks).
/// `None` when the frames differ in size, are too small or too flat to tell.
pub fn global_motion(previous: &LumaImage, current: &LumaImage) -> Option<GlobalMotion> {
    if previous.width != current.width || previous.height != current.height {
        return None;
    }
    let a = half(previous);
    let b = half(current);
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
            if block_variance(&a, x0, y0) < 25.0 {
                continue; // flat: any shift matches
            }
            textured += 1;
            if let Some(shift) = best_shift(&a, &b, x0, y0) {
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

fn half(image: &LumaImage) -> LumaImage {
    let (w, h) = (image.width as usize / 2, image.height as usize / 2);
    let full_w = image.width as usize;
    let at = |x: usize, y: usize| u16::from(image.data.get(y * full_w + x).copied().unwrap_or(0));
    let mut data = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let sum = at(2 * x, 2 * y)
                + at(2 * x + 1, 2 * y)
                + at(2 * x, 2 * y + 1)
                + at(2 * x + 1, 2 * y + 1);
            data.push((sum / 4) as u8);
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
/// differences), or `None` when the match is ambiguous (no better than the worst by 5%).
fn best_shift(a: &LumaImage, b: &LumaImage, x0: usize, y0: usize) -> Option<(i64, i64)> {
    let w = a.width as usize;
    let mut best = (u64::MAX, 0_i64, 0_i64);
    let mut worst = 0_u64;
    for dy in -SEARCH..=SEARCH {
        for dx in -SEARCH..=SEARCH {
            let mut sad = 0_u64;
            for y in y0..y0 + BLOCK {
                let by = (y as i64 + dy) as usize;
                let (Some(row_a), Some(row_b)) = (
                    a.data.get(y * w + x0..y * w + x0 + BLOCK),
                    b.data.get(
                        by * w + (x0 as i64 + dx) as usize
                            ..by * w + (x0 as i64 + dx) as usize + BLOCK,
                    ),
                ) else {
                    return None;
                };
                sad += row_a
                    .iter()
                    .zip(row_b)
                    .map(|(p, q)| u64::from(p.abs_diff(*q)))
                    .sum::<u64>();
            }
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
) -> crate::finding::FrameRange {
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
}
