//! Reading some encoded frames of one image feature back out of an episode's record, for the
//! pixel checks.
//!
//! An RLDS episode is one `tf.train.Example` whose image feature is a `BytesList` holding every
//! step's JPEG/PNG. Decoding the whole `Example` (as reading the episode does) would copy every
//! image of every camera; the pixel checks need a few of one camera. So the protobuf wire format
//! is walked here straight from the file: the map entries of other features and the images not
//! wanted are skipped with a seek, and only the wanted images are read, one at a time.

use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::Path;

/// The digest [`roboqc_model::FrameSource::Record`] keeps per frame (CRC-32C of the encoded
/// bytes), to tell whether a frame read back is the one the episode was read with.
pub fn frame_digest(bytes: &[u8]) -> u32 {
    crc32c::crc32c(bytes)
}

/// Protobuf wire types.
const VARINT: u64 = 0;
const FIXED64: u64 = 1;
const LEN: u64 = 2;
const FIXED32: u64 = 5;

/// Reads the encoded images `wanted` (sorted step indices) of the bytes feature `feature` in the
/// record whose data is `len` bytes at `offset` of the TFRecord shard `path` (as in
/// [`roboqc_model::FrameSource::Record`]), giving each to `visit` with its step index. Returns
/// the number of images the feature holds. Errors when the shard cannot be read or the record
/// is not a `tf.train.Example` holding that feature.
pub fn read_frames(
    path: &Path,
    offset: u64,
    len: u64,
    feature: &str,
    wanted: &[usize],
    visit: &mut dyn FnMut(usize, &[u8]),
) -> Result<usize, String> {
    let file = crate::files::open_regular(path)
        .map_err(|error| format!("cannot open the shard: {error}"))?;
    let mut input = Walker {
        input: BufReader::with_capacity(64 << 10, file),
        position: offset,
    };
    input
        .input
        .seek(std::io::SeekFrom::Start(offset))
        .map_err(|error| format!("cannot seek to the record: {error}"))?;
    let end = offset.saturating_add(len);
    // Example { 1: Features { 1: map<string, Feature> } }
    while input.position < end {
        let (field, wire) = input.tag()?;
        if field == 1 && wire == LEN {
            let features_end = input.len_end(end)?;
            while input.position < features_end {
                let (field, wire) = input.tag()?;
                if field == 1 && wire == LEN {
                    let entry_end = input.len_end(features_end)?;
                    if let Some(count) = input.entry(entry_end, feature, wanted, visit)? {
                        return Ok(count);
                    }
                } else {
                    input.skip(wire, features_end)?;
                }
            }
        } else {
            input.skip(wire, end)?;
        }
    }
    Err(format!("the record holds no feature `{feature}`"))
}

struct Walker {
    input: BufReader<File>,
    position: u64,
}

impl Walker {
    fn byte(&mut self) -> Result<u8, String> {
        let mut byte = [0_u8; 1];
        self.input
            .read_exact(&mut byte)
            .map_err(|error| format!("the record ends early: {error}"))?;
        self.position += 1;
        Ok(byte[0])
    }

    fn varint(&mut self) -> Result<u64, String> {
        let mut value = 0_u64;
        for shift in (0..64).step_by(7) {
            let byte = self.byte()?;
            value |= u64::from(byte & 0x7f) << shift;
            if byte & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err("a varint is longer than 10 bytes: not a tf.train.Example".to_owned())
    }

    fn tag(&mut self) -> Result<(u64, u64), String> {
        let tag = self.varint()?;
        Ok((tag >> 3, tag & 7))
    }

    /// Reads a length prefix and returns where the field ends (checked against `limit`).
    fn len_end(&mut self, limit: u64) -> Result<u64, String> {
        let len = self.varint()?;
        let end = self.position.saturating_add(len);
        if end > limit {
            return Err(format!(
                "a field of {len} bytes runs past the end of its message: not a tf.train.Example"
            ));
        }
        Ok(end)
    }

    fn skip_to(&mut self, end: u64) -> Result<(), String> {
        let by = i64::try_from(end.saturating_sub(self.position))
            .map_err(|_| "a field is too long".to_owned())?;
        self.input
            .seek_relative(by)
            .map_err(|error| format!("cannot skip a field: {error}"))?;
        self.position = end;
        Ok(())
    }

    fn skip(&mut self, wire: u64, limit: u64) -> Result<(), String> {
        match wire {
            VARINT => self.varint().map(drop),
            FIXED64 => self.skip_to(self.position + 8),
            FIXED32 => self.skip_to(self.position + 4),
            LEN => {
                let end = self.len_end(limit)?;
                self.skip_to(end)
            }
            other => Err(format!(
                "wire type {other} does not occur in a tf.train.Example"
            )),
        }
    }

    fn bytes(&mut self, end: u64) -> Result<Vec<u8>, String> {
        let len = usize::try_from(end.saturating_sub(self.position))
            .map_err(|_| "a field is too long".to_owned())?;
        let mut bytes = vec![0_u8; len];
        self.input
            .read_exact(&mut bytes)
            .map_err(|error| format!("the record ends early: {error}"))?;
        self.position = end;
        Ok(bytes)
    }

    /// One map entry `{ 1: key, 2: Feature }`: `Some(image count)` when its key is `feature`
    /// (its wanted images visited), `None` for another feature (skipped).
    fn entry(
        &mut self,
        end: u64,
        feature: &str,
        wanted: &[usize],
        visit: &mut dyn FnMut(usize, &[u8]),
    ) -> Result<Option<usize>, String> {
        let mut matched = false;
        let mut found = None;
        while self.position < end {
            let (field, wire) = self.tag()?;
            match (field, wire) {
                (1, LEN) => {
                    let key_end = self.len_end(end)?;
                    matched = self.bytes(key_end)? == feature.as_bytes();
                    if !matched {
                        self.skip_to(end)?;
                        return Ok(None);
                    }
                }
                // Writers put the key first; a value before its key cannot be judged without
                // buffering it, and tf.train.Example writers never do that.
                (2, LEN) if matched => {
                    let value_end = self.len_end(end)?;
                    found = Some(self.feature(value_end, wanted, visit)?);
                }
                _ => self.skip(wire, end)?,
            }
        }
        Ok(found)
    }

    /// `Feature { oneof { 1: BytesList { 1: repeated bytes } … } }`.
    fn feature(
        &mut self,
        end: u64,
        wanted: &[usize],
        visit: &mut dyn FnMut(usize, &[u8]),
    ) -> Result<usize, String> {
        let mut count = 0;
        while self.position < end {
            let (field, wire) = self.tag()?;
            if field != 1 || wire != LEN {
                return Err("the feature is not a bytes list".to_owned());
            }
            let list_end = self.len_end(end)?;
            while self.position < list_end {
                let (field, wire) = self.tag()?;
                if field != 1 || wire != LEN {
                    self.skip(wire, list_end)?;
                    continue;
                }
                let value_end = self.len_end(list_end)?;
                if wanted.binary_search(&count).is_ok() {
                    let bytes = self.bytes(value_end)?;
                    visit(count, &bytes);
                } else {
                    self.skip_to(value_end)?;
                }
                count += 1;
            }
        }
        Ok(count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::example::{BytesList, Example, Feature, Features, FloatList, Kind};
    use prost::Message as _;

    #[test]
    fn wanted_images_are_read_and_the_rest_skipped() {
        let images: Vec<Vec<u8>> = (0..10_u8).map(|i| vec![i; usize::from(i) + 1]).collect();
        let mut feature = std::collections::BTreeMap::new();
        feature.insert(
            "steps/action".to_owned(),
            Feature {
                kind: Some(Kind::Float(FloatList {
                    value: vec![1.0; 20],
                })),
            },
        );
        feature.insert(
            "steps/observation/image_0".to_owned(),
            Feature {
                kind: Some(Kind::Bytes(BytesList {
                    value: images.clone(),
                })),
            },
        );
        let example = Example {
            features: Some(Features { feature }),
        };
        let mut bytes = vec![7_u8; 5]; // something before the record
        bytes.extend(example.encode_to_vec());
        let path = std::env::temp_dir().join(format!(
            "roboqc_rlds_frames_{}.tfrecord",
            std::process::id()
        ));
        std::fs::write(&path, &bytes).unwrap();
        let len = bytes.len() as u64 - 5;
        let mut got = Vec::new();
        let count = read_frames(
            &path,
            5,
            len,
            "steps/observation/image_0",
            &[0, 3, 9],
            &mut |i, b| got.push((i, b.to_vec())),
        )
        .unwrap();
        assert_eq!(count, 10);
        assert_eq!(
            got,
            vec![
                (0, images[0].clone()),
                (3, images[3].clone()),
                (9, images[9].clone())
            ]
        );
        let missing = read_frames(
            &path,
            5,
            len,
            "steps/observation/image_1",
            &[0],
            &mut |_, _| {},
        );
        assert!(missing.unwrap_err().contains("no feature"));
        // A record cut short is an error, not a panic.
        let short = read_frames(
            &path,
            5,
            len / 2,
            "steps/observation/image_0",
            &[9],
            &mut |_, _| {},
        );
        assert!(short.is_err());
        let _ = std::fs::remove_file(&path);
    }
}
