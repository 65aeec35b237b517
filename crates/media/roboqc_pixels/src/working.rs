//! The working format: full-range 8-bit luma, at most [`WORKING_MAX_WIDTH`] pixels wide.

use roboqc_model::LumaImage;

/// Frames wider than this are box-downscaled by an integer factor until they fit, so that the
/// checks' thresholds (Laplacian variance, motion in pixels) mean the same at every camera
/// resolution up to 640 px and the checks cost the same per frame.
pub const WORKING_MAX_WIDTH: u32 = 640;

/// Step of the coarse grid motion energy is measured on (every 4th pixel of every 4th row).
pub(crate) const MOTION_GRID_STEP: usize = 4;

/// Luma rows (`stride` bytes apart) to the working format. `limited_range` luma (16–235, the
/// video default) is expanded to 0–255 so that exposure thresholds mean the same for every
/// source. Returns `None` when the buffer is too small for the size given.
pub fn to_working(
    width: u32,
    height: u32,
    stride: usize,
    rows: &[u8],
    limited_range: bool,
) -> Option<LumaImage> {
    let (w, h) = (width as usize, height as usize);
    if w == 0 || h == 0 || stride < w || rows.len() < stride * (h - 1) + w {
        return None;
    }
    let factor = width.div_ceil(WORKING_MAX_WIDTH).max(1) as usize;
    let (out_w, out_h) = (w / factor, h / factor);
    if out_w == 0 || out_h == 0 {
        return None;
    }
    let lut = range_lut(limited_range);
    let mut data = Vec::with_capacity(out_w * out_h);
    if factor == 1 {
        for row in rows.chunks(stride).take(h) {
            data.extend(row.iter().take(w).map(|&v| lut[usize::from(v)]));
        }
    } else {
        let area = (factor * factor) as u32;
        for y in 0..out_h {
            for x in 0..out_w {
                let mut sum = 0_u32;
                for dy in 0..factor {
                    let start = (y * factor + dy) * stride + x * factor;
                    if let Some(block) = rows.get(start..start + factor) {
                        sum += block.iter().map(|&v| u32::from(v)).sum::<u32>();
                    }
                }
                data.push(lut[(sum / area) as usize & 0xff]);
            }
        }
    }
    LumaImage::new(out_w as u32, out_h as u32, data)
}

fn range_lut(limited: bool) -> [u8; 256] {
    let mut lut = [0_u8; 256];
    for (value, slot) in lut.iter_mut().enumerate() {
        *slot = if limited {
            (((value as f64 - 16.0) * 255.0 / 219.0).round()).clamp(0.0, 255.0) as u8
        } else {
            value as u8
        };
    }
    lut
}

/// Rec. 601 luma of interleaved 8-bit pixels with `channels` values each, red first (or blue
/// first when `bgr`).
pub fn luma_from_rgb(pixels: &[u8], channels: usize, bgr: bool) -> Vec<u8> {
    let channels = channels.max(3);
    pixels
        .chunks_exact(channels)
        .map(|px| {
            let &[first, g, third, ..] = px else {
                return 0;
            };
            let (r, b) = if bgr { (third, first) } else { (first, third) };
            ((77 * u32::from(r) + 150 * u32::from(g) + 29 * u32::from(b) + 128) >> 8) as u8
        })
        .collect()
}

/// The coarse grid of a working image, for motion energy.
pub(crate) fn motion_grid(image: &LumaImage) -> Vec<u8> {
    let width = image.width as usize;
    image
        .data
        .chunks(width)
        .step_by(MOTION_GRID_STEP)
        .flat_map(|row| row.iter().step_by(MOTION_GRID_STEP).copied())
        .collect()
}

/// Mean absolute difference of two grids (0 when their sizes differ: a resolution change is not
/// motion energy).
pub(crate) fn grid_difference(a: &[u8], b: &[u8]) -> f32 {
    if a.len() != b.len() || a.is_empty() {
        return 0.0;
    }
    let sum: u64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    (sum as f64 / a.len() as f64) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limited_range_expands_and_wide_frames_shrink() {
        let rows = vec![16_u8; 1280 * 2];
        let image = to_working(1280, 2, 1280, &rows, true).unwrap();
        assert_eq!((image.width, image.height), (640, 1));
        assert!(image.data.iter().all(|&v| v == 0));
        let image = to_working(4, 2, 8, &[235; 16], true).unwrap();
        assert_eq!(image.data, vec![255; 8]);
        assert!(to_working(4, 2, 8, &[0; 5], false).is_none());
    }

    #[test]
    fn rgb_luma_weights() {
        assert_eq!(
            luma_from_rgb(&[255, 255, 255, 0, 0, 0], 3, false),
            vec![255, 0]
        );
        assert_eq!(luma_from_rgb(&[0, 0, 255], 3, true), vec![77]);
        assert_eq!(luma_from_rgb(&[0, 255, 0, 9], 4, false), vec![149]);
    }

    #[test]
    fn grid_difference_is_mean_abs() {
        assert!((grid_difference(&[0, 10], &[10, 0]) - 10.0).abs() < 1e-6);
        assert!(grid_difference(&[0], &[1, 2]).abs() < 1e-6);
    }
}
