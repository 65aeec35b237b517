//! Single images: JPEG / PNG bytes (ROS `CompressedImage`, RLDS, ALOHA's compressed rows,
//! LeRobot `image` features) and raw arrays in the `sensor_msgs/Image` encodings.

use image::{DynamicImage, ImageFormat, RgbImage};
#[cfg(test)]
use roboqc_model::LumaImage;
use roboqc_model::{DepthImage, FrameImage};

use crate::working::{luma_from_rgb, to_working};

/// A decoded still: the working image, and colour for a thumbnail when the source has it.
pub(crate) type Still = (FrameImage, Option<RgbImage>);

/// Why one image does not decode. The caller knows which frame and file it is (a
/// `FrameFailure` says both), so no variant repeats them.
#[derive(Debug, thiserror::Error)]
pub enum StillError {
    /// The bytes are not a recognisable image.
    #[error("not a JPEG or PNG image: {source}")]
    NotAnImage {
        /// The `image` crate's error.
        source: image::ImageError,
    },
    /// An image format other than JPEG and PNG.
    #[error("{format:?} images are not supported (JPEG and PNG are)")]
    UnsupportedFormat {
        /// The format sniffed from the bytes.
        format: ImageFormat,
    },
    /// A JPEG without its end-of-image marker: cut off in transport or by a short write.
    #[error("the JPEG ends before its end-of-image marker: the frame is truncated ({len} bytes)")]
    TruncatedJpeg {
        /// The bytes there are.
        len: usize,
    },
    /// A JPEG or PNG whose data does not decode.
    #[error("the {format:?} image cannot be decoded: {source}")]
    Undecodable {
        /// JPEG or PNG.
        format: ImageFormat,
        /// The `image` crate's error.
        source: image::ImageError,
    },
    /// A size the working format cannot hold (zero, or too large).
    #[error("the image has an unusable size {width}×{height}")]
    UnusableSize {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// A raw `sensor_msgs/Image` encoding roboqc does not decode (Bayer, YUV 4:2:2, …).
    #[error("the raw encoding `{encoding}` is not supported")]
    UnsupportedEncoding {
        /// The encoding.
        encoding: String,
    },
    /// Fewer raw bytes than the size, encoding and row length need.
    #[error(
        "{len} bytes do not hold a {width}×{height} {encoding} image with rows of {step} bytes"
    )]
    ShortRaw {
        /// The bytes there are.
        len: usize,
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// The encoding.
        encoding: String,
        /// Row length in bytes.
        step: usize,
    },
    /// A ROS `compressedDepth` PNG (quantised inverse depth) that does not decode.
    #[error("the compressedDepth PNG cannot be decoded: {source}")]
    InverseDepthPng {
        /// The `image` crate's error.
        source: image::ImageError,
    },
    /// A ROS `compressedDepth` PNG that is not 16-bit grey.
    #[error("the compressedDepth PNG is not 16-bit grey (it is {color:?})")]
    InverseDepthNotGrey16 {
        /// What it is.
        color: image::ColorType,
    },
}

/// Decodes JPEG or PNG bytes (the format is sniffed from the bytes). For a depth stream
/// (`depth`), a 16-bit PNG holds millimetres (the ROS and `RealSense` convention) and 0 is
/// invalid; an 8-bit image in a depth stream is judged as grey.
pub fn decode_compressed(bytes: &[u8], depth: bool) -> Result<Still, StillError> {
    let format = image::guess_format(bytes).map_err(|source| StillError::NotAnImage { source })?;
    if !matches!(format, ImageFormat::Jpeg | ImageFormat::Png) {
        return Err(StillError::UnsupportedFormat { format });
    }
    if format == ImageFormat::Jpeg && !has_end_of_image(bytes) {
        // The JPEG decoder fills a cut-off scan with grey and succeeds, so a frame truncated in
        // transport (a dropped packet, a short write) would be judged as a real picture.
        return Err(StillError::TruncatedJpeg { len: bytes.len() });
    }
    let image = image::load_from_memory_with_format(bytes, format)
        .map_err(|source| StillError::Undecodable { format, source })?;
    let (width, height) = (image.width(), image.height());
    match image {
        DynamicImage::ImageLuma16(grey) if depth => {
            let metres = grey.as_raw().iter().map(|&mm| millimetres(mm)).collect();
            Ok((
                FrameImage::Depth(DepthImage {
                    width,
                    height,
                    metres,
                }),
                None,
            ))
        }
        other => {
            let rgb = other.to_rgb8();
            let luma = luma_from_rgb(rgb.as_raw(), 3, false);
            let working = to_working(width, height, width as usize, &luma, false)
                .ok_or(StillError::UnusableSize { width, height })?;
            Ok((FrameImage::Luma(working), Some(rgb)))
        }
    }
}

/// Whether a JPEG holds its end-of-image marker (`FF D9`) near its end: writers end every JPEG
/// with it; some pad after it (ALOHA's fixed-length rows, with zeros), hence the search over the
/// last KiB. Inside the entropy-coded data `FF` is always followed by `00` or a restart marker,
/// so a cut-off scan does not hold it by chance.
fn has_end_of_image(bytes: &[u8]) -> bool {
    let tail = bytes
        .get(bytes.len().saturating_sub(1024)..)
        .unwrap_or(bytes);
    tail.windows(2).any(|pair| pair == [0xff, 0xd9])
}

/// Bytes per pixel of the raw `sensor_msgs/Image` encodings [`decode_raw`] decodes; `None` for
/// the others (Bayer mosaics, YUV 4:2:2, 16-bit colour, …).
pub(crate) fn raw_bytes_per_pixel(encoding: &str) -> Option<usize> {
    match encoding.to_ascii_lowercase().as_str() {
        "rgb8" | "bgr8" | "8uc3" => Some(3),
        "rgba8" | "bgra8" | "8uc4" | "32fc1" => Some(4),
        "mono8" | "8uc1" => Some(1),
        "mono16" | "16uc1" => Some(2),
        _ => None,
    }
}

/// Decodes one raw frame in a `sensor_msgs/Image` encoding: `rgb8`, `bgr8`, `rgba8`, `bgra8`,
/// `mono8` / `8UC1`, `mono16` (grey, scaled to 8 bits), `16UC1` (depth in millimetres, 0 is
/// invalid) and `32FC1` (depth in metres; 0, NaN and ±∞ are invalid). `step` is the row length in
/// bytes (`width × bytes per pixel` when rows are packed); `big_endian` is the message's
/// `is_bigendian`.
pub fn decode_raw(
    bytes: &[u8],
    encoding: &str,
    width: u32,
    height: u32,
    step: Option<usize>,
    big_endian: bool,
) -> Result<Still, StillError> {
    let (cols, lines) = (width as usize, height as usize);
    let Some(bytes_per_pixel) = raw_bytes_per_pixel(encoding) else {
        return Err(StillError::UnsupportedEncoding {
            encoding: encoding.to_owned(),
        });
    };
    let step = step.unwrap_or(cols * bytes_per_pixel);
    if cols == 0
        || lines == 0
        || step < cols * bytes_per_pixel
        || bytes.len() < step * (lines - 1) + cols * bytes_per_pixel
    {
        return Err(StillError::ShortRaw {
            len: bytes.len(),
            width,
            height,
            encoding: encoding.to_owned(),
            step,
        });
    }
    let rows = || {
        bytes
            .chunks(step)
            .take(lines)
            .map(move |row| row.get(..cols * bytes_per_pixel).unwrap_or_default())
    };
    let u16_at = |pair: &[u8]| match *pair {
        [hi, lo] if big_endian => u16::from_be_bytes([hi, lo]),
        [lo, hi] => u16::from_le_bytes([lo, hi]),
        _ => 0,
    };
    let depth = |metres: Vec<f32>| {
        Ok((
            FrameImage::Depth(DepthImage {
                width,
                height,
                metres,
            }),
            None,
        ))
    };
    match encoding.to_ascii_lowercase().as_str() {
        "16uc1" => depth(
            rows()
                .flat_map(|row| row.chunks_exact(2).map(|p| millimetres(u16_at(p))))
                .collect(),
        ),
        "32fc1" => depth(
            rows()
                .flat_map(|row| {
                    row.chunks_exact(4).map(|p| {
                        let raw = match <[u8; 4]>::try_from(p) {
                            Ok(quad) if big_endian => f32::from_be_bytes(quad),
                            Ok(quad) => f32::from_le_bytes(quad),
                            Err(_) => f32::NAN,
                        };
                        if raw.is_finite() && raw > 0.0 {
                            raw
                        } else {
                            f32::NAN
                        }
                    })
                })
                .collect(),
        ),
        kind => {
            let (luma, rgb): (Vec<u8>, Option<Vec<u8>>) = match kind {
                "mono8" | "8uc1" => (rows().flatten().copied().collect(), None),
                "mono16" => (
                    rows()
                        .flat_map(|row| row.chunks_exact(2).map(|p| (u16_at(p) >> 8) as u8))
                        .collect(),
                    None,
                ),
                _ => {
                    let bgr = kind.starts_with("bgr");
                    let packed: Vec<u8> = rows().flatten().copied().collect();
                    let rgb: Vec<u8> = packed
                        .chunks_exact(bytes_per_pixel)
                        .flat_map(|px| match *px {
                            [blue, green, red, ..] if bgr => [red, green, blue],
                            [red, green, blue, ..] => [red, green, blue],
                            _ => [0, 0, 0],
                        })
                        .collect();
                    (luma_from_rgb(&rgb, 3, false), Some(rgb))
                }
            };
            let working = to_working(width, height, cols, &luma, false)
                .ok_or(StillError::UnusableSize { width, height })?;
            let rgb = rgb.and_then(|data| RgbImage::from_raw(width, height, data));
            Ok((FrameImage::Luma(working), rgb))
        }
    }
}

/// 16-bit depth in millimetres to metres; 0 (no return) is invalid.
fn millimetres(mm: u16) -> f32 {
    if mm == 0 {
        f32::NAN
    } else {
        f32::from(mm) / 1000.0
    }
}

/// A grey working image from a plain grey buffer (used by tests and by readers of `mono8`).
#[cfg(test)]
fn luma_of(still: &Still) -> Option<&LumaImage> {
    match &still.0 {
        FrameImage::Luma(luma) => Some(luma),
        FrameImage::Depth(_) => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_encodings() {
        let rgb = decode_raw(&[255, 0, 0, 0, 0, 255], "rgb8", 2, 1, None, false).unwrap();
        assert_eq!(luma_of(&rgb).unwrap().data, vec![77, 29]);
        let bgr = decode_raw(&[255, 0, 0, 0, 0, 255], "bgr8", 2, 1, None, false).unwrap();
        assert_eq!(luma_of(&bgr).unwrap().data, vec![29, 77]);
        let mono16 = decode_raw(&[0x00, 0x80, 0xff, 0xff], "mono16", 2, 1, None, false).unwrap();
        assert_eq!(luma_of(&mono16).unwrap().data, vec![128, 255]);
        let FrameImage::Depth(depth) = decode_raw(&[0xe8, 0x03, 0, 0], "16UC1", 2, 1, None, false)
            .unwrap()
            .0
        else {
            panic!("16UC1 is depth");
        };
        assert!((depth.metres[0] - 1.0).abs() < 1e-6 && depth.metres[1].is_nan());
        let mut floats = 1.5_f32.to_le_bytes().to_vec();
        floats.extend(0.0_f32.to_le_bytes());
        let FrameImage::Depth(depth) = decode_raw(&floats, "32FC1", 2, 1, None, false).unwrap().0
        else {
            panic!("32FC1 is depth");
        };
        assert!((depth.metres[0] - 1.5).abs() < 1e-6 && depth.metres[1].is_nan());
    }

    #[test]
    fn raw_rows_with_padding_and_short_buffers() {
        // 2×2 mono8 with rows padded to 4 bytes.
        let padded = [1, 2, 0, 0, 3, 4, 0, 0];
        let still = decode_raw(&padded, "mono8", 2, 2, Some(4), false).unwrap();
        assert_eq!(luma_of(&still).unwrap().data, vec![1, 2, 3, 4]);
        assert!(decode_raw(&[0; 3], "rgb8", 2, 1, None, false).is_err());
        assert!(decode_raw(&[0; 8], "yuv422", 2, 2, None, false).is_err());
    }

    #[test]
    fn garbage_is_an_error() {
        assert!(decode_compressed(b"not an image", false).is_err());
        assert!(decode_compressed(&[0xff, 0xd8, 0xff, 0xe0, 0, 0], false).is_err());
    }

    #[test]
    fn a_truncated_jpeg_is_an_error_a_padded_one_is_not() {
        let pixels: Vec<u8> = (0..64 * 48 * 3).map(|i| (i * 7 % 251) as u8).collect();
        let image = RgbImage::from_raw(64, 48, pixels).unwrap();
        let mut jpeg = Vec::new();
        image
            .write_to(&mut std::io::Cursor::new(&mut jpeg), ImageFormat::Jpeg)
            .unwrap();
        assert!(decode_compressed(&jpeg, false).is_ok());
        let error = decode_compressed(&jpeg[..jpeg.len() / 2], false).unwrap_err();
        assert!(
            matches!(error, StillError::TruncatedJpeg { len } if len == jpeg.len() / 2),
            "{error:?}"
        );
        let message = error.to_string();
        assert!(
            message.starts_with(
                "the JPEG ends before its end-of-image marker: the frame is truncated"
            ),
            "{message}"
        );
        let mut padded = jpeg.clone();
        padded.extend([0_u8; 300]);
        assert!(decode_compressed(&padded, false).is_ok());
    }
}
