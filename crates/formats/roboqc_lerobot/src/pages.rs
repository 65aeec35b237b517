//! Decompressed parquet pages of one flat numeric column chunk turned into `f64` values and
//! their levels, for the encodings LeRobot's writers (pyarrow, Hugging Face `datasets`) use:
//! PLAIN or dictionary values (`RLE_DICTIONARY`, `PLAIN_DICTIONARY`), RLE definition and
//! repetition levels, data pages v1 and v2.
//!
//! Why hand-written: the parquet crate's `ColumnReaderImpl` is general (any batch size, record
//! boundaries across pages, every encoding), and for a LeRobot episode, ~6,000 values in seven
//! small chunks, its set-up per chunk cost more than the values: a typed copy of the
//! dictionary, level decoders that zero their buffers before every batch, a record counter
//! over the repetition levels. Measured with callgrind on the 1000-episode bench, those took
//! ~200 M instructions, as much as every numeric check together. The crate's own value and
//! level decoders are public only behind its `experimental` feature (hidden from its docs, no
//! stability promise). The page reader (page headers, decompression, checksums) stays the
//! crate's: only the last step, from a page's bytes to numbers, is done here, and it is the
//! RLE / bit-packed hybrid of the format's `Encodings.md` plus little-endian numbers.
//!
//! Anything else (`DELTA_*` or `BYTE_STREAM_SPLIT` values, deprecated `BIT_PACKED` levels, a
//! data page before its dictionary, an index outside the dictionary, a page shorter than its
//! header says, more level entries than the chunk's rows can hold) answers `None`, and the
//! caller reads the chunk with the crate's column reader, so an unusual file costs time, never
//! a different value.

use parquet::basic::{Encoding, Type as PhysicalType};
use parquet::column::page::Page;

/// One column chunk's decoded levels (its values go to the caller's vector).
#[derive(Debug, Default)]
pub(crate) struct Levels {
    /// Definition levels, one per level entry (empty when the column's maximum is 0).
    pub def: Vec<u8>,
    /// Repetition levels, one per level entry (empty when the column's maximum is 0).
    pub rep: Vec<u8>,
    /// How many of `rep` are 0, that is how many rows the chunk begins: counted while the
    /// levels are decoded, so that checking every row's length needs no second pass.
    pub row_starts: usize,
    /// Dictionary indices of the page being decoded (kept to reuse the allocation).
    indices: Vec<u32>,
    /// The chunk's dictionary, as `f64`.
    dictionary: Vec<f64>,
}

/// What the chunk's pages hold and how its levels are bounded.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    pub physical: PhysicalType,
    /// At most 8 bits' worth (255): levels are decoded as bytes.
    pub max_def: u8,
    pub max_rep: u8,
    /// At most this many level entries in the chunk (its rows × the values a row holds): a
    /// page header claiming more is corrupt, and believing it could allocate gigabytes for
    /// one short RLE run.
    pub max_entries: usize,
}

/// Decodes every page of one column chunk: its levels into `out` (cleared first), its
/// non-null values appended to `values`. `None` when a page is not one this module decodes
/// (see the module docs) or does not decode; `values` may then hold part of the chunk.
pub(crate) fn decode_chunk(
    pages: impl Iterator<Item = parquet::errors::Result<Page>>,
    layout: Layout,
    out: &mut Levels,
    values: &mut Vec<f64>,
) -> Option<()> {
    out.def.clear();
    out.rep.clear();
    out.row_starts = 0;
    out.dictionary.clear();
    let width = value_width(layout.physical)?;
    let mut has_dictionary = false;
    let mut entries_left = layout.max_entries;
    for page in pages {
        let page = page.ok()?;
        let data = match &page {
            Page::DictionaryPage {
                buf,
                num_values,
                encoding,
                ..
            } => {
                if !matches!(encoding, Encoding::PLAIN | Encoding::PLAIN_DICTIONARY) {
                    return None;
                }
                let count = usize::try_from(*num_values).ok()?;
                out.dictionary.clear();
                plain_values(buf, layout.physical, width, count, &mut out.dictionary)?;
                has_dictionary = true;
                continue;
            }
            Page::DataPage {
                buf,
                num_values,
                encoding,
                def_level_encoding,
                rep_level_encoding,
                ..
            } => {
                // Levels: each a 4-byte length, then that many bytes (absent at maximum 0).
                let rle = |wanted: bool, encoding| !wanted || encoding == Encoding::RLE;
                if !rle(layout.max_rep > 0, *rep_level_encoding)
                    || !rle(layout.max_def > 0, *def_level_encoding)
                {
                    return None;
                }
                let (rep, rest) = length_prefixed_if(layout.max_rep > 0, buf)?;
                let (def, rest) = length_prefixed_if(layout.max_def > 0, rest)?;
                DataPage::new(*num_values, rep, def, rest, *encoding)?
            }
            Page::DataPageV2 {
                buf,
                num_values,
                encoding,
                def_levels_byte_len,
                rep_levels_byte_len,
                ..
            } => {
                // Levels: lengths in the header, then repetition, definition, values.
                let rep_len = usize::try_from(*rep_levels_byte_len).ok()?;
                let def_len = usize::try_from(*def_levels_byte_len).ok()?;
                let (rep, rest) = buf.split_at_checked(rep_len)?;
                let (def, rest) = rest.split_at_checked(def_len)?;
                DataPage::new(*num_values, rep, def, rest, *encoding)?
            }
        };
        entries_left = entries_left.checked_sub(data.count)?;
        data_page(&data, layout, has_dictionary, out, values)?;
    }
    if layout.max_rep > 1 {
        // Deeper nesting than a list: [`data_page`] counted levels at 1, not at 0.
        out.row_starts = out.rep.iter().map(|&level| usize::from(level == 0)).sum();
    }
    Some(())
}

/// One data page's parts, v1 or v2 alike.
struct DataPage<'a> {
    /// Level entries (values and nulls).
    count: usize,
    /// The hybrid-encoded repetition levels (empty at maximum 0).
    rep: &'a [u8],
    /// The hybrid-encoded definition levels (empty at maximum 0).
    def: &'a [u8],
    /// The values, PLAIN or dictionary indices as `encoding` says.
    values: &'a [u8],
    encoding: Encoding,
}

impl<'a> DataPage<'a> {
    fn new(
        count: u32,
        rep: &'a [u8],
        def: &'a [u8],
        values: &'a [u8],
        encoding: Encoding,
    ) -> Option<Self> {
        Some(Self {
            count: usize::try_from(count).ok()?,
            rep,
            def,
            values,
            encoding,
        })
    }
}

/// Appends one data page's levels to `out` and its values to `values`.
fn data_page(
    page: &DataPage<'_>,
    layout: Layout,
    has_dictionary: bool,
    out: &mut Levels,
    values: &mut Vec<f64>,
) -> Option<()> {
    if layout.max_rep > 0 {
        let at_max = levels(page.rep, layout.max_rep, page.count, &mut out.rep)?;
        // At maximum 1 every level not at the maximum is a row's first.
        out.row_starts += page.count - at_max;
    }
    let mut present = page.count;
    if layout.max_def > 0 {
        present = levels(page.def, layout.max_def, page.count, &mut out.def)?;
    }
    page_values(
        page.values,
        page.encoding,
        layout,
        present,
        has_dictionary,
        out,
        values,
    )
}

/// Bytes per PLAIN value of the physical types this module reads.
fn value_width(physical: PhysicalType) -> Option<usize> {
    match physical {
        PhysicalType::FLOAT | PhysicalType::INT32 => Some(4),
        PhysicalType::DOUBLE | PhysicalType::INT64 => Some(8),
        _ => None,
    }
}

/// Data page v1 levels when `present`: a 4-byte little-endian length, then that many bytes.
/// Answers the encoded levels (empty when absent) and the bytes after them.
fn length_prefixed_if(present: bool, bytes: &[u8]) -> Option<(&[u8], &[u8])> {
    if !present {
        return Some((&[], bytes));
    }
    let (length, rest) = bytes.split_first_chunk::<4>()?;
    rest.split_at_checked(usize::try_from(u32::from_le_bytes(*length)).ok()?)
}

/// Appends a page's `present` values, PLAIN or dictionary indices, to `values`.
fn page_values(
    bytes: &[u8],
    encoding: Encoding,
    layout: Layout,
    present: usize,
    has_dictionary: bool,
    scratch: &mut Levels,
    values: &mut Vec<f64>,
) -> Option<()> {
    match encoding {
        Encoding::PLAIN => {
            let width = value_width(layout.physical)?;
            plain_values(bytes, layout.physical, width, present, values)
        }
        Encoding::RLE_DICTIONARY | Encoding::PLAIN_DICTIONARY if has_dictionary => {
            if present == 0 {
                return Some(());
            }
            let (&bits, encoded) = bytes.split_first()?;
            if bits > 32 {
                return None;
            }
            scratch.indices.clear();
            hybrid(encoded, u32::from(bits), present, &mut scratch.indices)?;
            let dictionary = &scratch.dictionary;
            let largest = scratch.indices.iter().copied().max().unwrap_or(0);
            if largest as usize >= dictionary.len() {
                return None;
            }
            values.extend(
                scratch
                    .indices
                    .iter()
                    .map(|&index| dictionary[index as usize]),
            );
            Some(())
        }
        _ => None,
    }
}

/// Appends `count` PLAIN little-endian values of `physical` (each `width` bytes) to `out`.
fn plain_values(
    bytes: &[u8],
    physical: PhysicalType,
    width: usize,
    count: usize,
    out: &mut Vec<f64>,
) -> Option<()> {
    let bytes = bytes.get(..count.checked_mul(width)?)?;
    match physical {
        PhysicalType::FLOAT => out.extend(
            bytes
                .chunks_exact(4)
                .map(|b| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
        ),
        PhysicalType::INT32 => out.extend(
            bytes
                .chunks_exact(4)
                .map(|b| f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]]))),
        ),
        PhysicalType::DOUBLE => out.extend(
            bytes
                .chunks_exact(8)
                .map(|b| f64::from_le_bytes(b.try_into().expect("chunks_exact(8) yields 8 bytes"))),
        ),
        PhysicalType::INT64 => out.extend(bytes.chunks_exact(8).map(|b| {
            i64::from_le_bytes(b.try_into().expect("chunks_exact(8) yields 8 bytes")) as f64
        })),
        _ => return None,
    }
    Some(())
}

/// Bits per level for levels up to `max` (the format's `bit_width(max_level)`).
fn level_bits(max: u8) -> u32 {
    u8::BITS - max.leading_zeros()
}

/// Appends `count` levels (each at most `max`) of the hybrid encoding in `bytes` to `out`;
/// answers how many are at `max`, or `None` when they do not decode or one is above `max`.
fn levels(bytes: &[u8], max: u8, count: usize, out: &mut Vec<u8>) -> Option<usize> {
    let bits = level_bits(max);
    let start = out.len();
    let mut at_max = 0;
    let mut runs = Runs::new(bytes, bits);
    let mut left = count;
    while left > 0 {
        match runs.next()? {
            Run::Repeat { value, times } => {
                let level = u8::try_from(value).ok().filter(|&level| level <= max)?;
                let take = left.min(times);
                out.resize(out.len() + take, level);
                if level == max {
                    at_max += take;
                }
                left -= take;
            }
            Run::Packed { packed, values } => {
                let take = left.min(values);
                let from = out.len();
                out.resize(from + take, 0);
                let slots = &mut out[from..];
                if bits == 1 {
                    unpack_bits(packed, slots); // 0 or 1: never above a maximum ≥ 1
                } else {
                    unpack(packed, bits, slots, |value| value as u8);
                    if slots.iter().copied().max().is_some_and(|level| level > max) {
                        return None;
                    }
                }
                // Counted as a sum of 0/1, which vectorises (a filtered count does not).
                let here: usize = slots.iter().map(|&level| usize::from(level == max)).sum();
                at_max += here;
                left -= take;
            }
        }
    }
    debug_assert_eq!(out.len() - start, count);
    Some(at_max)
}

/// Appends `count` values of the hybrid encoding of `bits`-bit numbers (`bits` ≤ 32) in
/// `bytes` to `out`; `None` when the runs end before `count` values.
fn hybrid(bytes: &[u8], bits: u32, count: usize, out: &mut Vec<u32>) -> Option<()> {
    debug_assert!(bits <= 32);
    let mut runs = Runs::new(bytes, bits);
    let mut left = count;
    while left > 0 {
        let take = match runs.next()? {
            Run::Repeat { value, times } => {
                let take = left.min(times);
                out.resize(out.len() + take, value);
                take
            }
            Run::Packed { packed, values } => {
                let take = left.min(values);
                let from = out.len();
                out.resize(from + take, 0);
                unpack_indices(packed, bits, &mut out[from..]);
                take
            }
        };
        left -= take;
    }
    Some(())
}

/// One run of the RLE / bit-packed hybrid encoding (the format's `Encodings.md`).
enum Run<'a> {
    /// One value repeated.
    Repeat { value: u32, times: usize },
    /// `values` numbers bit-packed least significant bit first in `packed`, a multiple of 8.
    Packed { packed: &'a [u8], values: usize },
}

/// The runs of a hybrid-encoded byte string.
///
/// Each run starts with a ULEB128 header: an odd header is `header >> 1` groups of eight
/// bit-packed values (`bits` bytes a group); an even one repeats one value, stored in
/// `ceil(bits / 8)` little-endian bytes, `header >> 1` times. The last bit-packed group may
/// hold padding beyond the values wanted.
struct Runs<'a> {
    bytes: &'a [u8],
    bits: u32,
}

impl<'a> Runs<'a> {
    fn new(bytes: &'a [u8], bits: u32) -> Self {
        Self { bytes, bits }
    }

    /// The next run; `None` at the end of the bytes or on a malformed run (a truncated
    /// header or body, or a run of zero values, which would never end).
    fn next(&mut self) -> Option<Run<'a>> {
        let (header, used) = uleb128(self.bytes)?;
        let rest = &self.bytes[used..];
        let length = usize::try_from(header >> 1).ok()?;
        if length == 0 {
            return None;
        }
        let bits = usize::try_from(self.bits).ok()?;
        if header & 1 == 1 {
            let (packed, rest) = rest.split_at_checked(length.checked_mul(bits)?)?;
            self.bytes = rest;
            Some(Run::Packed {
                packed,
                values: length.checked_mul(8)?,
            })
        } else {
            let (stored, rest) = rest.split_at_checked(bits.div_ceil(8))?;
            self.bytes = rest;
            let value = stored
                .iter()
                .rev()
                .fold(0u32, |value, &byte| (value << 8) | u32::from(byte));
            Some(Run::Repeat {
                value,
                times: length,
            })
        }
    }
}

/// Fills `out` with the first `out.len()` of the `bits`-bit values (1 ≤ `bits` ≤ 32) packed
/// least significant bit first in `packed`, which holds at least that many.
fn unpack<T>(packed: &[u8], bits: u32, out: &mut [T], narrow: impl Fn(u64) -> T) {
    if bits == 0 {
        for slot in out.iter_mut() {
            *slot = narrow(0);
        }
        return;
    }
    let width = bits as usize;
    let mask = u64::MAX >> (64 - bits);
    // A value spans at most 5 bytes (7 + 32 bits): read 8 at a time while 8 are there, then
    // from a zero-padded copy of the tail.
    let fast = if packed.len() >= 8 {
        ((packed.len() - 8) * 8 / width + 1).min(out.len())
    } else {
        0
    };
    let (head, tail) = out.split_at_mut(fast);
    for (index, slot) in head.iter_mut().enumerate() {
        let bit = index * width;
        let eight: [u8; 8] = packed[bit / 8..bit / 8 + 8]
            .try_into()
            .expect("8 bytes are there for the first `fast` values");
        *slot = narrow((u64::from_le_bytes(eight) >> (bit % 8)) & mask);
    }
    let skipped = fast * width / 8;
    let mut padded = [0u8; 40];
    let rest = &packed[skipped.min(packed.len())..];
    let rest = &rest[..rest.len().min(32)];
    padded[..rest.len()].copy_from_slice(rest);
    for (index, slot) in tail.iter_mut().enumerate() {
        let bit = (fast + index) * width - skipped * 8;
        let eight: [u8; 8] = padded[bit / 8..bit / 8 + 8]
            .try_into()
            .expect("the padded tail holds 8 bytes past every value");
        *slot = narrow((u64::from_le_bytes(eight) >> (bit % 8)) & mask);
    }
}

/// [`unpack`] for `u32` values, with the width known at compile time for the whole groups of
/// eight that have 8 readable bytes after them: the shifts and offsets are then constants and
/// a group unrolls into eight loads. Dictionary indices, the most numerous values of a
/// LeRobot file, come this way.
fn unpack_indices(packed: &[u8], bits: u32, out: &mut [u32]) {
    macro_rules! by_width {
        ($($width:literal)*) => {
            match bits {
                $($width => unpack_groups::<$width>(packed, out),)*
                _ => 0,
            }
        };
    }
    let done = by_width!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27
        28 29 30 31 32);
    let skipped = done / 8 * bits as usize;
    unpack(&packed[skipped..], bits, &mut out[done..], |value| {
        value as u32
    });
}

/// The whole groups of eight `WIDTH`-bit values at the start of `packed` that can be read
/// 8 bytes at a time, unpacked into `out`; answers how many values that was.
fn unpack_groups<const WIDTH: usize>(packed: &[u8], out: &mut [u32]) -> usize {
    let mask = u64::MAX >> (64 - WIDTH);
    // The group at byte `base` reads up to byte `base + 7 * WIDTH / 8 + 8 ≤ base + WIDTH + 8`.
    let groups = (out.len() / 8).min(packed.len().saturating_sub(8) / WIDTH);
    for (group, slots) in out.chunks_exact_mut(8).take(groups).enumerate() {
        let bytes = &packed[group * WIDTH..group * WIDTH + WIDTH + 8];
        for (index, slot) in slots.iter_mut().enumerate() {
            let bit = index * WIDTH;
            let eight: [u8; 8] = bytes[bit / 8..bit / 8 + 8]
                .try_into()
                .expect("a group's slice holds 8 bytes past each value's first");
            *slot = ((u64::from_le_bytes(eight) >> (bit % 8)) & mask) as u32;
        }
    }
    groups * 8
}

/// [`unpack`] for 1-bit values (repetition levels of lists, definition levels of nullable
/// scalars): a byte at a time.
fn unpack_bits(packed: &[u8], out: &mut [u8]) {
    let mut chunks = out.chunks_exact_mut(8);
    for (chunk, &byte) in (&mut chunks).zip(packed) {
        chunk.copy_from_slice(&SPREAD[usize::from(byte)].to_le_bytes());
    }
    let whole = out.len() / 8;
    let remainder = &mut out[whole * 8..];
    if let Some(&byte) = packed.get(whole) {
        for (bit, slot) in remainder.iter_mut().enumerate() {
            *slot = (byte >> bit) & 1;
        }
    }
}

/// Each byte's 8 bits spread over the 8 bytes of a little-endian `u64`, bit `i` in byte `i`.
const SPREAD: [u64; 256] = {
    let mut table = [0u64; 256];
    let mut byte = 0;
    while byte < 256 {
        let mut bit = 0;
        while bit < 8 {
            table[byte] |= ((byte as u64 >> bit) & 1) << (8 * bit);
            bit += 1;
        }
        byte += 1;
    }
    table
};

/// A ULEB128 number and the bytes it took (at most 5: run headers are 32-bit).
fn uleb128(bytes: &[u8]) -> Option<(u64, usize)> {
    let mut value = 0u64;
    for (index, &byte) in bytes.iter().enumerate().take(5) {
        value |= u64::from(byte & 0x7f) << (7 * index);
        if byte & 0x80 == 0 {
            return Some((value, index + 1));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `values` bit-packed at `bits`, as one run with its header.
    fn packed_run(values: &[u32], bits: u32) -> Vec<u8> {
        assert_eq!(values.len() % 8, 0);
        let mut bytes = vec![u8::try_from(values.len() / 8 * 2 + 1).unwrap()];
        let mut acc = 0u128;
        let mut held = 0;
        for &value in values {
            acc |= u128::from(value) << held;
            held += bits;
            while held >= 8 {
                bytes.push(acc as u8);
                acc >>= 8;
                held -= 8;
            }
        }
        bytes
    }

    #[test]
    fn rle_run_then_bit_packed_run() {
        // RLE: 5 × value 3 (header 5 << 1, one value byte at 3 bits), then one bit-packed
        // group of 0..8 at 3 bits.
        let mut bytes = vec![10, 3];
        bytes.extend(packed_run(&(0..8).collect::<Vec<_>>(), 3));
        let mut out = Vec::new();
        hybrid(&bytes, 3, 13, &mut out).unwrap();
        assert_eq!(out, [3, 3, 3, 3, 3, 0, 1, 2, 3, 4, 5, 6, 7]);
        // Fewer values stop inside the packed group (its padding is ignored).
        let mut out = Vec::new();
        hybrid(&bytes, 3, 7, &mut out).unwrap();
        assert_eq!(out, [3, 3, 3, 3, 3, 0, 1]);
        // More than the runs hold is corrupt input.
        assert_eq!(hybrid(&bytes, 3, 14, &mut Vec::new()), None);
    }

    #[test]
    fn every_width_round_trips_through_long_packed_runs() {
        // 200 values per width: the 8-byte loads, then the padded tail.
        for bits in 1..=32u32 {
            let mask = u64::MAX >> (64 - bits);
            let values: Vec<u32> = (0..200u64)
                .map(|i| ((i * 2_654_435_761 + 12_345) & mask) as u32)
                .collect();
            let bytes = packed_run(&values, bits);
            for count in [200, 199, 193, 1] {
                let mut out = vec![7];
                hybrid(&bytes, bits, count, &mut out).unwrap();
                assert_eq!(out[1..], values[..count], "{bits} bits, {count} values");
            }
        }
    }

    #[test]
    fn wide_repeats_multi_byte_headers_and_zero_width() {
        // 200 × 0x12345 at 17 bits as one RLE run: header 400 = ULEB128 [0x90, 0x03], the
        // value in 3 bytes.
        let mut out = Vec::new();
        hybrid(&[0x90, 0x03, 0x45, 0x23, 0x01], 17, 200, &mut out).unwrap();
        assert!(out.len() == 200 && out.iter().all(|&v| v == 0x12345));
        // Width 0 (a one-entry dictionary): no value bytes, no packed bytes.
        let mut out = Vec::new();
        hybrid(&[8], 0, 4, &mut out).unwrap();
        assert_eq!(out, [0, 0, 0, 0]);
        let mut out = Vec::new();
        hybrid(&[3], 0, 8, &mut out).unwrap();
        assert_eq!(out, [0; 8]);
    }

    #[test]
    fn corrupt_runs_are_errors_not_loops_or_panics() {
        // A zero-length run, a truncated header, a truncated packed run, a truncated value.
        assert_eq!(hybrid(&[0, 1], 1, 1, &mut Vec::new()), None);
        assert_eq!(hybrid(&[0x80], 1, 1, &mut Vec::new()), None);
        assert_eq!(hybrid(&[5, 0xff], 4, 16, &mut Vec::new()), None);
        assert_eq!(hybrid(&[2], 9, 1, &mut Vec::new()), None);
        assert_eq!(hybrid(&[], 1, 1, &mut Vec::new()), None);
        // Arbitrary bytes never panic.
        for seed in 0..2000u32 {
            let bytes: Vec<u8> = (0..(seed % 23))
                .map(|i| (seed.wrapping_mul(31).wrapping_add(i * 97) >> 3) as u8)
                .collect();
            let _ = hybrid(&bytes, seed % 33, (seed % 50) as usize, &mut Vec::new());
            let _ = levels(
                &bytes,
                (seed % 4) as u8 + 1,
                (seed % 50) as usize,
                &mut Vec::new(),
            );
        }
    }

    #[test]
    fn levels_count_those_at_the_maximum_and_reject_higher_ones() {
        // 1-bit levels: one RLE run of 9 ones, then a packed group 0,1,1,0,1,0,0,1.
        let mut bytes = vec![18, 1];
        bytes.extend(packed_run(&[0, 1, 1, 0, 1, 0, 0, 1], 1));
        let mut out = Vec::new();
        assert_eq!(levels(&bytes, 1, 17, &mut out), Some(13));
        assert_eq!(out, [1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 1, 1, 0, 1, 0, 0, 1]);
        // 2-bit levels with maximum 2: a packed 3 is corrupt, and so is a repeated 3.
        assert_eq!(
            levels(
                &packed_run(&[2, 2, 3, 0, 0, 0, 0, 0], 2),
                2,
                8,
                &mut Vec::new()
            ),
            None
        );
        assert_eq!(levels(&[2, 3], 2, 1, &mut Vec::new()), None);
        assert_eq!(levels(&[2, 2], 2, 1, &mut Vec::new()), Some(1));
        // The byte-at-a-time 1-bit path agrees with the general one.
        let values: Vec<u32> = (0..64).map(|i| (i * 7 % 3 == 0).into()).collect();
        let bytes = packed_run(&values, 1);
        for count in [64, 61, 8, 3] {
            let mut out = Vec::new();
            levels(&bytes, 1, count, &mut out).unwrap();
            let expected: Vec<u8> = values[..count].iter().map(|&v| v as u8).collect();
            assert_eq!(out, expected, "{count}");
        }
    }

    #[test]
    fn level_widths_follow_the_format() {
        assert_eq!(level_bits(1), 1);
        assert_eq!(level_bits(2), 2);
        assert_eq!(level_bits(3), 2);
        assert_eq!(level_bits(4), 3);
    }

    #[test]
    fn plain_values_of_every_physical_type() {
        let mut out = Vec::new();
        let floats: Vec<u8> = [1.5f32, -0.0, f32::INFINITY]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        plain_values(&floats, PhysicalType::FLOAT, 4, 3, &mut out).unwrap();
        let ints: Vec<u8> = [-7i64, 1 << 40]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        plain_values(&ints, PhysicalType::INT64, 8, 2, &mut out).unwrap();
        let bits: Vec<u64> = out.iter().map(|v| v.to_bits()).collect();
        let expected: Vec<u64> = [1.5, -0.0, f64::INFINITY, -7.0, (1u64 << 40) as f64]
            .iter()
            .map(|v: &f64| v.to_bits())
            .collect();
        assert_eq!(bits, expected);
        // Fewer bytes than values.
        assert_eq!(
            plain_values(&ints, PhysicalType::INT64, 8, 3, &mut Vec::new()),
            None
        );
        assert_eq!(value_width(PhysicalType::BYTE_ARRAY), None);
    }

    #[test]
    fn a_chunk_claiming_more_entries_than_its_rows_hold_is_declined() {
        let values: Vec<u8> = (0..10i64).flat_map(i64::to_le_bytes).collect();
        let page = || Page::DataPage {
            buf: bytes::Bytes::from(values.clone()),
            num_values: 10,
            encoding: Encoding::PLAIN,
            def_level_encoding: Encoding::RLE,
            rep_level_encoding: Encoding::RLE,
            statistics: None,
        };
        let layout = |max_entries| Layout {
            physical: PhysicalType::INT64,
            max_def: 0,
            max_rep: 0,
            max_entries,
        };
        let mut levels = Levels::default();
        let mut out = Vec::new();
        assert_eq!(
            decode_chunk([Ok(page())].into_iter(), layout(10), &mut levels, &mut out),
            Some(())
        );
        assert_eq!(out, (0..10).map(f64::from).collect::<Vec<_>>());
        // Two such pages in a chunk of 15 entries, or one in a chunk of 9.
        let two = [Ok(page()), Ok(page())].into_iter();
        assert_eq!(
            decode_chunk(two, layout(15), &mut levels, &mut Vec::new()),
            None
        );
        let one = [Ok(page())].into_iter();
        assert_eq!(
            decode_chunk(one, layout(9), &mut levels, &mut Vec::new()),
            None
        );
    }
}
