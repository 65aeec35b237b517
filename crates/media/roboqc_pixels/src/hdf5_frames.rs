//! Image arrays inside HDF5 files: `[T, H, W, C]` / `[T, H, W]` raw (uint8, uint16, float32) or
//! `[T, N]` uint8 rows each holding one JPEG or PNG (ACT/ALOHA's compressed episodes, padded).

use std::collections::BTreeSet;
use std::path::Path;

use hdf5::types::{FloatSize, IntSize, TypeDescriptor};
use ndarray::IxDyn;
use roboqc_model::{DecodedFrame, FrameFailure};

use crate::camera::Decoded;
use crate::plan::FramePlan;
use crate::still::{Still, StillError, decode_compressed, decode_raw};

/// Why an HDF5 image dataset, or one frame of it, does not decode. Each becomes a
/// `FrameFailure` of the camera (or of the frame) with the file's path beside it, so no variant
/// repeats the path.
#[derive(Debug, thiserror::Error)]
pub(crate) enum Hdf5FramesError {
    /// The file does not open.
    #[error("cannot open the HDF5 file: {source}")]
    Open { source: hdf5::Error },
    /// The image dataset does not open.
    #[error("cannot open the image dataset `{dataset}`: {source}")]
    Dataset {
        dataset: String,
        source: hdf5::Error,
    },
    /// The dataset's elements are not `uint8`, `uint16` or `float32`.
    #[error("image dataset `{dataset}` has an element type roboqc does not decode ({found:?})")]
    ElementType {
        dataset: String,
        found: Result<TypeDescriptor, hdf5::Error>,
    },
    /// A frame cannot be read from the file.
    #[error("frame {index}: cannot read the frame: {source}")]
    Read { index: usize, source: hdf5::Error },
    /// A frame too large for a `u32` size.
    #[error("frame {index}: the frame is too large ({width}×{height})")]
    TooLarge {
        index: usize,
        width: usize,
        height: usize,
    },
    /// A pixel layout that is not decoded.
    #[error(
        "frame {index}: {channels}-channel {kind:?} images are not decoded (rgb8, rgba8, mono8, mono16, 16UC1 and 32FC1 are)"
    )]
    Channels {
        index: usize,
        channels: usize,
        kind: Kind,
    },
    /// A dataset whose rank is not that of an image array.
    #[error("frame {index}: a rank-{rank} {kind:?} dataset is not an image array")]
    Rank {
        index: usize,
        rank: usize,
        kind: Kind,
    },
    /// The frame's image does not decode.
    #[error("frame {index}: {source}")]
    Still { index: usize, source: StillError },
}

impl Hdf5FramesError {
    /// The frame the error is about (`None`: the whole dataset).
    fn index(&self) -> Option<usize> {
        match self {
            Self::Open { .. } | Self::Dataset { .. } | Self::ElementType { .. } => None,
            Self::Read { index, .. }
            | Self::TooLarge { index, .. }
            | Self::Channels { index, .. }
            | Self::Rank { index, .. }
            | Self::Still { index, .. } => Some(*index),
        }
    }
}

pub(crate) fn decode(
    path: &Path,
    dataset: &str,
    encoding: Option<&str>,
    plan: &FramePlan,
    depth: bool,
    decoded: &mut Decoded,
) {
    let fail = |decoded: &mut Decoded, error: &Hdf5FramesError| {
        decoded.pixels.failures.push(FrameFailure {
            index: error.index(),
            path: Some(path.to_path_buf()),
            message: error.to_string(),
        });
    };
    // The file stays open while its dataset is read.
    let (_file, data) = match open_dataset(path, dataset) {
        Ok(opened) => opened,
        Err(error) => return fail(decoded, &error),
    };
    let shape = data.shape();
    let kind = match data.dtype().and_then(|dtype| dtype.to_descriptor()) {
        Ok(TypeDescriptor::Unsigned(IntSize::U1)) => Kind::U8,
        Ok(TypeDescriptor::Unsigned(IntSize::U2)) => Kind::U16,
        Ok(TypeDescriptor::Float(FloatSize::U4)) => Kind::F32,
        found => {
            let dataset = dataset.to_owned();
            return fail(decoded, &Hdf5FramesError::ElementType { dataset, found });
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
            Err(error) => fail(decoded, &error),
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

/// The element type of an image dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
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
) -> Result<Still, Hdf5FramesError> {
    let read_error = |source: hdf5::Error| Hdf5FramesError::Read { index, source };
    let still_error = |source: StillError| Hdf5FramesError::Still { index, source };
    let dims = |i: usize| shape.get(i).copied().unwrap_or(1);
    match (shape.len(), kind) {
        (2, Kind::U8) => {
            let row = data
                .read_slice_1d::<u8, _>((index, ..))
                .map_err(read_error)?;
            decode_compressed(&row.to_vec(), depth).map_err(still_error)
        }
        (3 | 4, _) => {
            let (height, width, channels) =
                (dims(1), dims(2), if shape.len() == 4 { dims(3) } else { 1 });
            let (Ok(w), Ok(h)) = (u32::try_from(width), u32::try_from(height)) else {
                return Err(Hdf5FramesError::TooLarge {
                    index,
                    width,
                    height,
                });
            };
            let bytes: Vec<u8> = match kind {
                Kind::U8 => read_slice::<u8>(data, shape.len(), index).map_err(read_error)?,
                Kind::U16 => read_slice::<u16>(data, shape.len(), index)
                    .map_err(read_error)?
                    .into_iter()
                    .flat_map(u16::to_le_bytes)
                    .collect(),
                Kind::F32 => read_slice::<f32>(data, shape.len(), index)
                    .map_err(read_error)?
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
                    return Err(Hdf5FramesError::Channels {
                        index,
                        channels,
                        kind,
                    });
                }
            };
            decode_raw(&bytes, raw_encoding, w, h, None, false).map_err(still_error)
        }
        (rank, kind) => Err(Hdf5FramesError::Rank { index, rank, kind }),
    }
}

fn read_slice<T: hdf5::H5Type + Copy>(
    data: &hdf5::Dataset,
    rank: usize,
    index: usize,
) -> Result<Vec<T>, hdf5::Error> {
    let array = if rank == 4 {
        data.read_slice::<T, _, IxDyn>((index, .., .., ..))
    } else {
        data.read_slice::<T, _, IxDyn>((index, .., ..))
    }?;
    Ok(array.iter().copied().collect())
}

/// Opens the file and its image dataset.
fn open_dataset(
    path: &Path,
    dataset: &str,
) -> Result<(hdf5::File, hdf5::Dataset), Hdf5FramesError> {
    let file = hdf5::File::open(path).map_err(|source| Hdf5FramesError::Open { source })?;
    let data = file
        .dataset(dataset)
        .map_err(|source| Hdf5FramesError::Dataset {
            dataset: dataset.to_owned(),
            source,
        })?;
    Ok((file, data))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The failures of decoding `dataset` of a file holding a few unusable image datasets.
    fn failures(dataset: &str) -> Vec<(Option<usize>, String)> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("images.hdf5");
        let file = hdf5::File::create(&path).unwrap();
        file.new_dataset::<i32>()
            .shape([2, 4, 4])
            .create("ints")
            .unwrap();
        file.new_dataset::<u8>().shape([2]).create("flat").unwrap();
        file.new_dataset::<u8>()
            .shape([2, 4, 4, 2])
            .create("two_channels")
            .unwrap();
        drop(file);
        let mut decoded = Decoded::default();
        let plan = FramePlan::new(2, 8, false);
        decode(&path, dataset, None, &plan, false, &mut decoded);
        assert!(
            decoded
                .pixels
                .failures
                .iter()
                .all(|failure| failure.path.as_deref() == Some(path.as_path()))
        );
        decoded
            .pixels
            .failures
            .into_iter()
            .map(|failure| (failure.index, failure.message))
            .collect()
    }

    #[test]
    fn unusable_datasets_fail_whole_or_per_frame_with_the_reason() {
        assert_eq!(
            failures("ints"),
            vec![(
                None,
                "image dataset `ints` has an element type roboqc does not decode (Ok(Integer(U4)))"
                    .to_owned()
            )]
        );
        let missing = failures("absent");
        assert!(
            matches!(&missing[..], [(None, message)] if message.starts_with("cannot open the image dataset `absent`: ")),
            "{missing:?}"
        );
        assert_eq!(
            failures("flat"),
            [0, 1]
                .map(|i| (
                    Some(i),
                    format!("frame {i}: a rank-1 U8 dataset is not an image array")
                ))
                .to_vec()
        );
        let two = failures("two_channels");
        assert_eq!(two.len(), 2, "{two:?}");
        assert!(
            two[0]
                .1
                .starts_with("frame 0: 2-channel U8 images are not decoded (rgb8, "),
            "{two:?}"
        );
    }
}
