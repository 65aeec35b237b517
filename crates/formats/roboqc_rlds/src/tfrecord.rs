//! TFRecord framing: `u64 length | masked_crc32c(length) | data | masked_crc32c(data)`, all
//! little-endian, with `mask(c) = ((c >> 15) | (c << 17)) + 0xa282_ead8`.
//!
//! [`index_shard`] walks a shard reading only the 12-byte headers and seeking over the data, so
//! opening a dataset costs one small read per record. A record whose length CRC is wrong cannot
//! be trusted to say where the next one starts, so the index scans forward for the next header
//! whose CRC holds (a false match has odds of 2⁻³² per position) and goes on from there.
//! [`read_record`] reads one record's data and verifies its CRC.

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

/// Header: 8 bytes of length, 4 of its CRC. Footer: 4 bytes of the data's CRC.
const HEADER_LEN: u64 = 12;
const FOOTER_LEN: u64 = 4;
/// How much of a shard the resynchronising scan reads at a time.
const SCAN_CHUNK: usize = 1 << 20;

/// The TFRecord CRC: CRC-32C, rotated and offset so that CRCs of CRCs do not degenerate.
pub(crate) fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

/// Where one record's data is in its shard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct RecordSpan {
    /// Position of the record in the shard, from 0.
    pub number: usize,
    /// Byte offset of the record's header.
    pub header_offset: u64,
    /// Byte offset of the record's data.
    pub data_offset: u64,
    /// Length of the data in bytes.
    pub len: u64,
}

/// Something wrong with a shard's framing, found while indexing it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum FramingProblem {
    /// A header's length CRC does not match: the bytes from `offset` to `resumed_at` (or to the
    /// end) could not be read as records.
    BadLengthCrc {
        /// The record number the damaged header would have had.
        number: usize,
        /// Byte offset of the damaged header.
        offset: u64,
        /// Where the next valid header was found, if one was.
        resumed_at: Option<u64>,
    },
    /// The shard ends inside a record (or its header).
    Truncated {
        /// The record number of the incomplete record.
        number: usize,
        /// Byte offset of its header.
        offset: u64,
        /// Bytes the record needs from its header on (12 for an incomplete header).
        needed: u64,
        /// Bytes the shard still holds from there.
        available: u64,
    },
}

/// A shard's records and framing problems, in file order.
#[derive(Debug, Clone, Default)]
pub(crate) struct ShardIndex {
    /// Records whose header is sound (their data CRC is checked when read).
    pub records: Vec<RecordSpan>,
    /// Framing problems; each comes after the records it follows.
    pub problems: Vec<(usize, FramingProblem)>,
}

/// Reads the headers of every record in a shard.
pub(crate) fn index_shard(path: &Path) -> std::io::Result<ShardIndex> {
    let file = crate::files::open_regular(path)?;
    let size = file.metadata()?.len();
    let mut reader = BufReader::with_capacity(64 * 1024, file);
    let mut index = ShardIndex::default();
    let mut offset = 0_u64;
    let mut number = 0_usize;
    while offset < size {
        let available = size - offset;
        if available < HEADER_LEN {
            index.problems.push((
                index.records.len(),
                FramingProblem::Truncated {
                    number,
                    offset,
                    needed: HEADER_LEN,
                    available,
                },
            ));
            break;
        }
        reader.seek(SeekFrom::Start(offset))?;
        let mut header = [0_u8; HEADER_LEN as usize];
        reader.read_exact(&mut header)?;
        let (len_bytes, crc_bytes) = header.split_at(8);
        let len = u64::from_le_bytes(len_bytes.try_into().unwrap_or([0; 8]));
        let stored = u32::from_le_bytes(crc_bytes.try_into().unwrap_or([0; 4]));
        if masked_crc(len_bytes) != stored {
            let resumed_at = resync(&mut reader, offset + 1, size)?;
            index.problems.push((
                index.records.len(),
                FramingProblem::BadLengthCrc {
                    number,
                    offset,
                    resumed_at,
                },
            ));
            number += 1;
            match resumed_at {
                Some(next) => {
                    offset = next;
                    continue;
                }
                None => break,
            }
        }
        let needed = HEADER_LEN.saturating_add(len).saturating_add(FOOTER_LEN);
        if needed > available {
            index.problems.push((
                index.records.len(),
                FramingProblem::Truncated {
                    number,
                    offset,
                    needed,
                    available,
                },
            ));
            break;
        }
        index.records.push(RecordSpan {
            number,
            header_offset: offset,
            data_offset: offset + HEADER_LEN,
            len,
        });
        number += 1;
        offset += needed;
    }
    Ok(index)
}

/// The first offset at or after `from` holding a header whose length CRC matches and whose
/// record fits in the shard.
fn resync(reader: &mut BufReader<File>, from: u64, size: u64) -> std::io::Result<Option<u64>> {
    let mut start = from;
    let mut buffer = vec![0_u8; SCAN_CHUNK + HEADER_LEN as usize];
    while start + HEADER_LEN <= size {
        reader.seek(SeekFrom::Start(start))?;
        let want = usize::try_from((size - start).min(buffer.len() as u64)).unwrap_or(SCAN_CHUNK);
        let Some(window) = buffer.get_mut(..want) else {
            return Ok(None);
        };
        reader.read_exact(window)?;
        for (position, header) in window.windows(HEADER_LEN as usize).enumerate() {
            let (len_bytes, crc_bytes) = header.split_at(8);
            let stored = u32::from_le_bytes(crc_bytes.try_into().unwrap_or([0; 4]));
            if masked_crc(len_bytes) != stored {
                continue;
            }
            let len = u64::from_le_bytes(len_bytes.try_into().unwrap_or([0; 8]));
            let at = start + position as u64;
            if HEADER_LEN
                .saturating_add(len)
                .saturating_add(FOOTER_LEN)
                .saturating_add(at)
                <= size
            {
                return Ok(Some(at));
            }
        }
        // Windows overlap by a header's length minus one, so no position is skipped.
        start += (want as u64).saturating_sub(HEADER_LEN - 1).max(1);
    }
    Ok(None)
}

/// One record's data, and whether its CRC matched.
#[derive(Debug)]
pub(crate) struct RecordData {
    /// The record's bytes.
    pub data: Vec<u8>,
    /// `Some((stored, computed))` when the data CRC does not match.
    pub crc_mismatch: Option<(u32, u32)>,
}

/// Reads one indexed record (each call opens the file, so calls may run on several threads).
pub(crate) fn read_record(path: &Path, span: &RecordSpan) -> std::io::Result<RecordData> {
    let mut file = crate::files::open_regular(path)?;
    file.seek(SeekFrom::Start(span.data_offset))?;
    let len = usize::try_from(span.len).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "record longer than this machine can address",
        )
    })?;
    let mut data = vec![0_u8; len];
    file.read_exact(&mut data)?;
    let mut footer = [0_u8; FOOTER_LEN as usize];
    file.read_exact(&mut footer)?;
    let stored = u32::from_le_bytes(footer);
    let computed = masked_crc(&data);
    Ok(RecordData {
        data,
        crc_mismatch: (stored != computed).then_some((stored, computed)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(data: &[u8]) -> Vec<u8> {
        let len = (data.len() as u64).to_le_bytes();
        let mut out = len.to_vec();
        out.extend(masked_crc(&len).to_le_bytes());
        out.extend(data);
        out.extend(masked_crc(data).to_le_bytes());
        out
    }

    fn write(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let path = std::env::temp_dir().join(format!(
            "roboqc-rlds-{}-{name}.tfrecord",
            std::process::id()
        ));
        std::fs::write(&path, bytes).unwrap();
        path
    }

    #[test]
    fn masked_crc_matches_the_python_writer() {
        // Values from `tfrecord.writer.TFRecordWriter.masked_crc` (tfrecord 1.14.6).
        assert_eq!(masked_crc(b"123456789"), 0xc78a_b0e5);
        assert_eq!(masked_crc(&5_u64.to_le_bytes()), 0x3e04_b2ea);
    }

    #[test]
    fn indexes_and_reads_records() {
        let mut bytes = frame(b"first");
        bytes.extend(frame(b"second record"));
        let path = write("two", &bytes);
        let index = index_shard(&path).unwrap();
        assert!(index.problems.is_empty());
        assert_eq!(index.records.len(), 2);
        assert_eq!(index.records[1].header_offset, 21);
        let second = read_record(&path, &index.records[1]).unwrap();
        assert_eq!(second.data, b"second record");
        assert_eq!(second.crc_mismatch, None);
        std::fs::remove_file(path).unwrap();
    }

    #[test]
    fn resynchronises_after_a_damaged_header_and_reports_truncation() {
        let mut bytes = frame(b"one");
        let damaged_at = bytes.len() as u64;
        let mut second = frame(b"two");
        second[0] ^= 0xff;
        bytes.extend(second);
        let third_at = bytes.len() as u64;
        bytes.extend(frame(b"three"));
        let fourth_at = bytes.len() as u64;
        let fourth = frame(b"four, cut short");
        bytes.extend(&fourth[..20]);
        let path = write("damaged", &bytes);
        let index = index_shard(&path).unwrap();
        let numbers: Vec<usize> = index.records.iter().map(|r| r.number).collect();
        assert_eq!(numbers, [0, 2]);
        assert_eq!(index.records[1].header_offset, third_at);
        assert_eq!(
            index.problems,
            [
                (
                    1,
                    FramingProblem::BadLengthCrc {
                        number: 1,
                        offset: damaged_at,
                        resumed_at: Some(third_at)
                    }
                ),
                (
                    2,
                    FramingProblem::Truncated {
                        number: 3,
                        offset: fourth_at,
                        needed: fourth.len() as u64,
                        available: 20
                    }
                )
            ]
        );
        std::fs::remove_file(path).unwrap();
    }

    #[test]
    fn detects_a_bad_data_crc() {
        let mut bytes = frame(b"payload");
        bytes[14] ^= 0x01;
        let path = write("badcrc", &bytes);
        let index = index_shard(&path).unwrap();
        let record = read_record(&path, &index.records[0]).unwrap();
        assert!(record.crc_mismatch.is_some());
        std::fs::remove_file(path).unwrap();
    }
}
