//! Image arrays inside HDF5 files: `[T, H, W, C]` / `[T, H, W]` raw (uint8, uint16, float32) or
//! `[T, N]` uint8 rows each holding one JPEG or PNG (ACT/ALOHA's compressed episodes, padded).

use std::collections::BTreeSet;
use std::path::Path;

use hdf5::types::{FloatSize, IntSize, TypeDescriptor};
use ndarray::IxDyn;
use roboqc_model::{DecodedFrame, FrameFailure};

use crate::camera::Decoded;
use crate::plan::FramePlan;
use crate::still::{decode_compressed, decode_raw};

pub(crate) fn decode(
    path: &Path,
    dataset: &str,
    encoding: Option<&str>,
    plan: &FramePlan,
    depth: bool,
    decoded: &mut Decoded,
) {
    let fail = |decoded: &mut Decoded, index: Option<usize>, message: String| {
        decoded.pixels.failures.push(FrameFailure {
            index,
            path: Some(path.to_path_buf()),
            message,
        });
    };
    let file = match hdf5::File::open(path) {
        Ok(file) => file,
        Err(error) => return fail(decoded, None, format!("cannot open the HDF5 file: {error}")),
    };
    let data = match file.dataset(dataset) {
        Ok(data) => data,
        Err(error) => {
            return fail(
                decoded,
                None,
                format!("cannot open the image dataset `{dataset}`: {error}"),
            );
        }
    };
    let shape = data.shape();
    let descriptor = data.dtype().and_then(|dtype| dtype.to_descriptor());
    let kind = match &descriptor {
        Ok(TypeDescriptor::Unsigned(IntSize::U1)) => Kind::U8,
        Ok(TypeDescriptor::Unsigned(IntSize::U2)) => Kind::U16,
        Ok(TypeDescriptor::Float(FloatSize::U4)) => Kind::F32,
        other => {
            return fail(
                decoded,
                None,
                format!(
                    "image dataset `{dataset}` has an element type roboqc does not decode ({other:?})"
                ),
            );
        }
    };
    let wanted: BTreeSet<usize> = plan
        .frames
        .iter()
        .chain(&plan.thumbnails)
        .copied()
        .collect();
    let mut thumbnails = Vec::new();
    for index in wanted {
        let result = read_frame(&data, &shape, kind, index, encoding, depth);
        decoded.decoded_frames += 1;
        match result {
            Ok((image, rgb)) => {
                if plan.frames.binary_search(&index).is_ok() {
                    decoded.pixels.frames.push(DecodedFrame { index, image });
                }
                if plan.thumbnails.contains(&index) {
                    thumbnails.push((index, rgb));
                }
            }
            Err(message) => fail(decoded, Some(index), format!("frame {index}: {message}")),
        }
    }
    decoded.thumbnails = plan
        .thumbnails
        .iter()
        .map(|index| {
            thumbnails
                .iter()
                .find(|(i, _)| i == index)
                .and_then(|(_, rgb)| rgb.clone())
        })
        .collect();
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    U8,
    U16,
    F32,
}

fn read_frame(
    data: &hdf5::Dataset,
    shape: &[usize],
    kind: Kind,
    index: usize,
    encoding: Option<&str>,
    depth: bool,
) -> Result<crate::still::Still, String> {
    let read_error = |error: hdf5::Error| format!("cannot read the frame: {error}");
    let dims = |i: usize| shape.get(i).copied().unwrap_or(1);
    match (shape.len(), kind) {
        (2, Kind::U8) => {
            let row = data
                .read_slice_1d::<u8, _>((index, ..))
                .map_err(read_error)?;
            decode_compressed(&row.to_vec(), depth)
        }
        (3 | 4, _) => {
            let (height, width, channels) =
                (dims(1), dims(2), if shape.len() == 4 { dims(3) } else { 1 });
            let (w, h) = (
                u32::try_from(width).map_err(|_| "frame too wide".to_owned())?,
                u32::try_from(height).map_err(|_| "frame too high".to_owned())?,
            );
            let bytes: Vec<u8> = match kind {
                Kind::U8 => read_slice::<u8>(data, shape.len(), index)?,
                Kind::U16 => read_slice::<u16>(data, shape.len(), index)?
                    .into_iter()
                    .flat_map(u16::to_le_bytes)
                    .collect(),
                Kind::F32 => read_slice::<f32>(data, shape.len(), index)?
                    .into_iter()
                    .flat_map(f32::to_le_bytes)
                    .collect(),
            };
            let raw_encoding = match (kind, channels) {
                (Kind::U8, 3) => encoding
                    .filter(|e| e.eq_ignore_ascii_case("bgr8"))
                    .unwrap_or("rgb8"),
                (Kind::U8, 4) => "rgba8",
                (Kind::U8, 1) => "mono8",
                (Kind::U16, 1) if depth => "16UC1",
                (Kind::U16, 1) => "mono16",
                (Kind::F32, 1) => "32FC1",
                (kind, channels) => {
                    return Err(format!(
                        "{channels}-channel {kind:?} images are not decoded (rgb8, rgba8, mono8, mono16, 16UC1 and 32FC1 are)"
                    ));
                }
            };
            decode_raw(&bytes, raw_encoding, w, h, None, false)
        }
        (rank, kind) => Err(format!(
            "a rank-{rank} {kind:?} dataset is not an image array"
        )),
    }
}

fn read_slice<T: hdf5::H5Type + Copy>(
    data: &hdf5::Dataset,
    rank: usize,
    index: usize,
) -> Result<Vec<T>, String> {
    let array = if rank == 4 {
        data.read_slice::<T, _, IxDyn>((index, .., .., ..))
    } else {
        data.read_slice::<T, _, IxDyn>((index, .., ..))
    }
    .map_err(|error| format!("cannot read the frame: {error}"))?;
    Ok(array.iter().copied().collect())
}
