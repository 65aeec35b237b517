//! Frames stored one by one inside another container: ROS bag messages (`sensor_msgs/Image`,
//! `CompressedImage`), RLDS TFRecord image features, LeRobot `image` columns in parquet.
//!
//! Why the bytes come through a [`FrameReader`] and not from here: this crate is the media layer
//! and may not depend on the format crates, while only they can find a frame inside a bag, a
//! `tf.train.Example` or a parquet table. So the application passes the readers' implementation
//! (`roboqc_formats::StoredFrames`) and this module does the rest, the same way for every
//! container: which frames (the [`FramePlan`], plus the motion-energy frames when asked), decoding each as
//! it arrives (JPEG/PNG or a raw `sensor_msgs/Image` encoding, [`crate::still`]), failures per
//! frame, thumbnails and motion energy. Frames arrive one at a time and borrowed, so only the
//! working image of each sampled frame (and the colour of the three thumbnail frames) is kept:
//! an episode of 900 images with 32 sampled never has the other 868 decoded or held.
//!
//! Unlike a video, every stored frame decodes on its own (no keyframes, no pre-roll), so the
//! exact plan is always used and `decoded_frames` is the number of frames wanted.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Display;
use std::path::Path;

use image::RgbImage;
use roboqc_model::{
    DecodedFrame, EncodedFrame, FrameFailure, FrameImage, FrameReadError, FrameReader, FrameSource,
    LumaImage,
};

use crate::camera::{DecodeRequest, Decoded};
use crate::plan::FramePlan;
use crate::still::{Still, StillError, decode_compressed, decode_raw};
use crate::working::{grid_difference, motion_grid};

/// Decodes the planned frames of a stored-frame source through `reader`.
pub(crate) fn decode(
    source: &FrameSource,
    plan: &FramePlan,
    request: &DecodeRequest,
    depth: bool,
    reader: &dyn FrameReader,
    decoded: &mut Decoded,
) {
    let count = decoded.pixels.frame_count;
    let motion = request
        .motion_frames()
        .map(|(first, end)| first.min(count)..end.min(count));
    let mut wanted: BTreeSet<usize> = plan
        .frames
        .iter()
        .chain(&plan.thumbnails)
        .copied()
        .collect();
    wanted.extend(motion.clone().into_iter().flatten());
    let wanted: Vec<usize> = wanted.into_iter().collect();
    let path = source_path(source);
    let mut seen: BTreeSet<usize> = BTreeSet::new();
    let mut thumbnails: BTreeMap<usize, RgbImage> = BTreeMap::new();
    let mut grids: BTreeMap<usize, Vec<u8>> = BTreeMap::new();
    let mut visit = |index: usize, frame: Result<EncodedFrame<'_>, FrameReadError>| {
        if wanted.binary_search(&index).is_err() || !seen.insert(index) {
            return;
        }
        decoded.decoded_frames += 1;
        // The reader's reason or the decoder's: either is this frame's failure, with the
        // source's path beside it.
        let (image, rgb) = match frame.map(|frame| decode_frame(frame, depth)) {
            Ok(Ok(still)) => still,
            Ok(Err(error)) => return frame_failed(decoded, index, &path, &error),
            Err(error) => return frame_failed(decoded, index, &path, &error),
        };
        if motion
            .as_ref()
            .is_some_and(|motion| motion.contains(&index))
            && let FrameImage::Luma(luma) = &image
        {
            grids.insert(index, motion_grid(luma));
        }
        if plan.thumbnails.contains(&index)
            && let Some(rgb) = rgb.or_else(|| grey_rgb(&image))
        {
            thumbnails.insert(index, rgb);
        }
        if plan.frames.binary_search(&index).is_ok() {
            decoded.pixels.frames.push(DecodedFrame { index, image });
        }
    };
    let result = reader.read(source, &wanted, &mut visit);
    match result {
        Err(error) => decoded.pixels.failures.push(FrameFailure {
            index: None,
            path: Some(path.clone()),
            message: format!("the frames cannot be read: {error}"),
        }),
        Ok(()) => {
            for &index in plan.frames.iter().filter(|index| !seen.contains(index)) {
                decoded.pixels.failures.push(FrameFailure {
                    index: Some(index),
                    path: Some(path.clone()),
                    message: format!(
                        "frame {index} was listed when the episode was read but is not in the file now (did it change?)"
                    ),
                });
            }
        }
    }
    if motion.is_some() {
        let mut energy = vec![f32::NAN; count];
        for (&index, grid) in &grids {
            if let (Some(previous), Some(slot)) = (
                index.checked_sub(1).and_then(|i| grids.get(&i)),
                energy.get_mut(index),
            ) {
                *slot = grid_difference(grid, previous);
            }
        }
        decoded.pixels.motion_energy = Some(energy);
    }
    decoded.thumbnails = plan
        .thumbnails
        .iter()
        .map(|index| thumbnails.remove(index))
        .collect();
}

/// Records why one frame was not decoded.
fn frame_failed(decoded: &mut Decoded, index: usize, path: &Path, error: &dyn Display) {
    decoded.pixels.failures.push(FrameFailure {
        index: Some(index),
        path: Some(path.to_path_buf()),
        message: format!("frame {index}: {error}"),
    });
}

/// One stored frame to the working format. A depth stream's `mono16` is millimetres (`RealSense`
/// bags publish their depth as `mono16`), as `16UC1` is.
fn decode_frame(frame: EncodedFrame<'_>, depth: bool) -> Result<Still, StillError> {
    match frame {
        EncodedFrame::Compressed(bytes) => decode_compressed(bytes, depth),
        EncodedFrame::InverseDepthPng {
            data,
            depth_quant_a,
            depth_quant_b,
        } => decode_inverse_depth_png(data, depth_quant_a, depth_quant_b),
        EncodedFrame::Raw {
            data,
            encoding,
            width,
            height,
            step,
            big_endian,
        } => {
            let encoding = if depth && encoding.eq_ignore_ascii_case("mono16") {
                "16UC1"
            } else {
                encoding
            };
            decode_raw(
                data,
                encoding,
                width,
                height,
                (step > 0).then_some(step),
                big_endian,
            )
        }
    }
}

/// A `32FC1` `compressedDepth` PNG: 16-bit quantised inverse depth, `a / (value - b)` metres, 0
/// invalid (as `compressed_depth_image_transport` decodes it).
fn decode_inverse_depth_png(bytes: &[u8], a: f32, b: f32) -> Result<Still, StillError> {
    let image = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
        .map_err(|source| StillError::InverseDepthPng { source })?;
    let image::DynamicImage::ImageLuma16(grey) = image else {
        return Err(StillError::InverseDepthNotGrey16 {
            color: image.color(),
        });
    };
    let (width, height) = grey.dimensions();
    let metres = grey
        .as_raw()
        .iter()
        .map(|&value| {
            let metres = a / (f32::from(value) - b);
            if value == 0 || !metres.is_finite() || metres <= 0.0 {
                f32::NAN
            } else {
                metres
            }
        })
        .collect();
    Ok((
        FrameImage::Depth(roboqc_model::DepthImage {
            width,
            height,
            metres,
        }),
        None,
    ))
}

/// A grey thumbnail for frames without colour: grey frames as they are, depth near = bright,
/// far = dark, invalid = black.
fn grey_rgb(image: &FrameImage) -> Option<RgbImage> {
    match image {
        FrameImage::Luma(LumaImage {
            width,
            height,
            data,
        }) => RgbImage::from_raw(
            *width,
            *height,
            data.iter().flat_map(|&v| [v, v, v]).collect(),
        ),
        FrameImage::Depth(depth) => {
            // The 95th percentile of valid depth is "far": a few far outliers must not turn
            // the whole scene white.
            let mut valid: Vec<f32> = depth
                .metres
                .iter()
                .copied()
                .filter(|m| m.is_finite())
                .step_by(7)
                .collect();
            valid.sort_unstable_by(f32::total_cmp);
            let far = valid.get(valid.len() * 95 / 100).copied().unwrap_or(0.0);
            let grey = |m: f32| {
                if m.is_finite() && far > 0.0 {
                    (255.0 * (1.0 - 0.8 * m / far)).clamp(0.0, 255.0) as u8
                } else {
                    0
                }
            };
            RgbImage::from_raw(
                depth.width,
                depth.height,
                depth
                    .metres
                    .iter()
                    .flat_map(|&m| {
                        let v = grey(m);
                        [v, v, v]
                    })
                    .collect(),
            )
        }
    }
}

fn source_path(source: &FrameSource) -> std::path::PathBuf {
    match source {
        FrameSource::Video { path, .. }
        | FrameSource::Hdf5 { path, .. }
        | FrameSource::Table { path, .. }
        | FrameSource::Record { path, .. }
        | FrameSource::BagMessages { path, .. }
        | FrameSource::Missing { path } => path.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use roboqc_model::FrameVisit;

    /// What a container crate reports for a frame it cannot parse.
    #[derive(Debug, thiserror::Error)]
    #[error("truncated message")]
    struct Truncated;

    /// Frames as a reader would store them: PNG bytes per index, `None` for a broken frame.
    struct Fake(Vec<Option<Vec<u8>>>);

    impl FrameReader for Fake {
        fn reads(&self, _source: &FrameSource) -> bool {
            true
        }

        fn read(
            &self,
            _source: &FrameSource,
            wanted: &[usize],
            visit: &mut FrameVisit<'_>,
        ) -> Result<(), FrameReadError> {
            // Deliver in reverse, to show that order does not matter.
            for &index in wanted.iter().rev() {
                match self.0.get(index) {
                    Some(Some(bytes)) => visit(index, Ok(EncodedFrame::Compressed(bytes))),
                    Some(None) => visit(index, Err(FrameReadError::frame(Truncated))),
                    None => {}
                }
            }
            Ok(())
        }
    }

    fn png(value: u8) -> Vec<u8> {
        let image = image::GrayImage::from_pixel(8, 8, image::Luma([value]));
        let mut bytes = Vec::new();
        image
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .unwrap();
        bytes
    }

    fn run(frames: Vec<Option<Vec<u8>>>, request: DecodeRequest) -> Decoded {
        let count = frames.len();
        let plan = FramePlan::new(count, request.budget, request.all_frames);
        let mut decoded = Decoded::default();
        decoded.pixels.frame_count = count;
        let source = FrameSource::Missing { path: "bag".into() };
        decode(&source, &plan, &request, false, &Fake(frames), &mut decoded);
        decoded
    }

    #[test]
    fn only_planned_frames_are_decoded_and_failures_are_per_frame() {
        let mut frames: Vec<Option<Vec<u8>>> = (0..100).map(|i| Some(png(i as u8))).collect();
        frames[0] = None;
        let request = DecodeRequest {
            budget: 8,
            ..DecodeRequest::default()
        };
        let decoded = run(frames, request);
        let plan = FramePlan::new(100, 8, false);
        assert_eq!(decoded.decoded_frames, plan.frames.len());
        assert_eq!(decoded.pixels.frames.len(), plan.frames.len() - 1);
        assert_eq!(decoded.pixels.failures.len(), 1);
        assert_eq!(decoded.pixels.failures[0].index, Some(0));
        assert_eq!(
            decoded.pixels.failures[0].message,
            "frame 0: truncated message"
        );
        // The first thumbnail failed, the middle and last are there.
        assert_eq!(decoded.thumbnails.len(), 3);
        assert!(decoded.thumbnails[0].is_none() && decoded.thumbnails[2].is_some());
        assert!(decoded.pixels.motion_energy.is_none());
    }

    #[test]
    fn motion_energy_over_every_frame_and_missing_frames_fail() {
        let mut frames: Vec<Option<Vec<u8>>> = (0..40).map(|i| Some(png(i as u8 * 2))).collect();
        let request = DecodeRequest {
            budget: 8,
            motion_energy: true,
            ..DecodeRequest::default()
        };
        let decoded = run(frames.clone(), request);
        let energy = decoded.pixels.motion_energy.unwrap();
        assert_eq!(energy.len(), 40);
        assert!(energy[0].is_nan());
        assert!(
            energy[1..].iter().all(|&e| (e - 2.0).abs() < 1e-6),
            "{energy:?}"
        );
        assert_eq!(decoded.decoded_frames, 40);
        // A window: only its frames (and the plan's) are read, energy only inside it.
        let windowed = DecodeRequest {
            motion_window: Some((10, 20)),
            ..request
        };
        let decoded = run(frames.clone(), windowed);
        let energy = decoded.pixels.motion_energy.unwrap();
        let measured: Vec<usize> = (0..40).filter(|&i| energy[i].is_finite()).collect();
        assert_eq!(measured, (11..20).collect::<Vec<_>>());
        let plan = FramePlan::new(40, 8, false);
        let wanted: BTreeSet<usize> = plan
            .frames
            .iter()
            .chain(&plan.thumbnails)
            .copied()
            .chain(10..20)
            .collect();
        assert_eq!(decoded.decoded_frames, wanted.len());
        // A reader that no longer finds the last frames: each planned one is a failure.
        frames.truncate(30);
        let mut decoded = Decoded::default();
        decoded.pixels.frame_count = 40;
        let plan = FramePlan::new(40, 8, false);
        let source = FrameSource::Missing { path: "x".into() };
        decode(
            &source,
            &plan,
            &DecodeRequest::default(),
            false,
            &Fake(frames),
            &mut decoded,
        );
        let missing: Vec<_> = decoded.pixels.failures.iter().map(|f| f.index).collect();
        assert_eq!(missing, vec![Some(36), Some(37), Some(38), Some(39)]);
    }

    #[test]
    fn depth_mono16_is_millimetres() {
        let data = [0xe8, 0x03, 0, 0];
        let frame = EncodedFrame::Raw {
            data: &data,
            encoding: "mono16",
            width: 2,
            height: 1,
            step: 4,
            big_endian: false,
        };
        let Ok((FrameImage::Depth(depth), None)) = decode_frame(frame, true) else {
            panic!("depth mono16 is depth");
        };
        assert!((depth.metres[0] - 1.0).abs() < 1e-6 && depth.metres[1].is_nan());
        assert!(matches!(
            decode_frame(frame, false),
            Ok((FrameImage::Luma(_), None))
        ));
        assert!(grey_rgb(&FrameImage::Depth(depth)).is_some());
    }
}
