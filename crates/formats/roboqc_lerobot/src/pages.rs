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
//! stability promise). Decoding is the RLE / bit-packed hybrid of the format's `Encodings.md`
//! plus little-endian numbers.
//!
//! The pages come from the crate's page reader ([`decode_chunk`]) or, for a chunk in memory
//! that is uncompressed or Snappy-compressed (pyarrow's default), from the chunk's bytes
//! ([`decode_chunk_bytes`]): page headers read here (the Thrift compact protocol, a few
//! fields: the crate's own Thrift reader is private to it) and Snappy undone with the `snap`
//! crate into a buffer reused page after page, because the crate's page reader cost more per
//! LeRobot file than decoding its values (see [`decode_chunk_bytes`]). The crate checks no page checksums
//! in this build (its `crc` feature is off), and neither does this module.
//!
//! Anything else (`DELTA_*` or `BYTE_STREAM_SPLIT` values, deprecated `BIT_PACKED` levels, a
//! data page before its dictionary, an index outside the dictionary, a page shorter than its
//! header says, more level entries than the chunk's rows can hold) answers `None`, and the
//! caller reads the chunk with the crate's column reader, so an unusual file costs time, never
//! a different value.

use std::cell::Cell;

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
    let mut state = ChunkState::start(layout, out)?;
    for page in pages {
        match page.ok()? {
            Page::DictionaryPage {
                buf,
                num_values,
                encoding,
                ..
            } => state.dictionary(&buf, num_values, encoding, out)?,
            Page::DataPage {
                buf,
                num_values,
                encoding,
                def_level_encoding,
                rep_level_encoding,
                ..
            } => {
                let page = DataPage::v1(
                    &buf,
                    num_values,
                    encoding,
                    def_level_encoding,
                    rep_level_encoding,
                    layout,
                )?;
                state.data(&page, out, values)?;
            }
            Page::DataPageV2 {
                buf,
                num_values,
                encoding,
                def_levels_byte_len,
                rep_levels_byte_len,
                ..
            } => {
                let page = DataPage::v2(
                    &buf,
                    num_values,
                    encoding,
                    usize::try_from(def_levels_byte_len).ok()?,
                    usize::try_from(rep_levels_byte_len).ok()?,
                )?;
                state.data(&page, out, values)?;
            }
        }
    }
    state.finish(out);
    Some(())
}

/// What decoding one chunk has seen so far, page after page.
struct ChunkState {
    layout: Layout,
    /// Bytes per PLAIN value.
    width: usize,
    has_dictionary: bool,
    /// Level entries the rest of the chunk may still hold (see [`Layout::max_entries`]).
    entries_left: usize,
}

impl ChunkState {
    /// Starts a chunk: `out` cleared.
    fn start(layout: Layout, out: &mut Levels) -> Option<Self> {
        out.def.clear();
        out.rep.clear();
        out.row_starts = 0;
        out.dictionary.clear();
        Some(Self {
            layout,
            width: value_width(layout.physical)?,
            has_dictionary: false,
            entries_left: layout.max_entries,
        })
    }

    /// A dictionary page: its PLAIN values become the chunk's dictionary.
    fn dictionary(
        &mut self,
        bytes: &[u8],
        num_values: u32,
        encoding: Encoding,
        out: &mut Levels,
    ) -> Option<()> {
        if !matches!(encoding, Encoding::PLAIN | Encoding::PLAIN_DICTIONARY) {
            return None;
        }
        let count = usize::try_from(num_values).ok()?;
        out.dictionary.clear();
        plain_values(
            bytes,
            self.layout.physical,
            self.width,
            count,
            &mut out.dictionary,
        )?;
        self.has_dictionary = true;
        Some(())
    }

    /// A data page: its levels appended to `out`, its values to `values`.
    fn data(&mut self, page: &DataPage<'_>, out: &mut Levels, values: &mut Vec<f64>) -> Option<()> {
        self.entries_left = self.entries_left.checked_sub(page.count)?;
        data_page(page, self.layout, self.has_dictionary, out, values)
    }

    fn finish(self, out: &mut Levels) {
        if self.layout.max_rep > 1 {
            // Deeper nesting than a list: [`data_page`] counted levels at 1, not at 0.
            out.row_starts = out.rep.iter().map(|&level| usize::from(level == 0)).sum();
        }
    }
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
    /// A v1 page's (decompressed) bytes: levels each a 4-byte length, then that many bytes
    /// (absent at maximum 0), then the values.
    fn v1(
        bytes: &'a [u8],
        count: u32,
        encoding: Encoding,
        def_encoding: Encoding,
        rep_encoding: Encoding,
        layout: Layout,
    ) -> Option<Self> {
        let rle = |wanted: bool, encoding| !wanted || encoding == Encoding::RLE;
        if !rle(layout.max_rep > 0, rep_encoding) || !rle(layout.max_def > 0, def_encoding) {
            return None;
        }
        let (rep, rest) = length_prefixed_if(layout.max_rep > 0, bytes)?;
        let (def, values) = length_prefixed_if(layout.max_def > 0, rest)?;
        Some(Self {
            count: usize::try_from(count).ok()?,
            rep,
            def,
            values,
            encoding,
        })
    }

    /// A v2 page's bytes: levels of the lengths its header gives, repetition then definition,
    /// then the (decompressed) values.
    fn v2(
        bytes: &'a [u8],
        count: u32,
        encoding: Encoding,
        def_len: usize,
        rep_len: usize,
    ) -> Option<Self> {
        let (rep, rest) = bytes.split_at_checked(rep_len)?;
        let (def, values) = rest.split_at_checked(def_len)?;
        Some(Self {
            count: usize::try_from(count).ok()?,
            rep,
            def,
            values,
            encoding,
        })
    }
}

/// The compressions [`decode_chunk_bytes`] undoes itself (pyarrow writes Snappy by default).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Compression {
    Uncompressed,
    Snappy,
}

/// [`decode_chunk`] for a column chunk held in memory (`chunk`: its page headers and pages,
/// as the footer's byte range gives them), reading the page headers and undoing the
/// compression here instead of through the parquet crate's page reader.
///
/// Why: per LeRobot file, the crate's page reader cost more than decoding the values: a Snappy
/// codec built per chunk (its compressor's table zeroed, ~2,000 instructions), every
/// decompressed page zeroed before it is written, a `Page` and a `Bytes` per page. Here the
/// decompressed page goes into one buffer reused for every page of the thread.
///
/// It is at least as strict as the crate: a page header that is not exactly what the crate
/// would read (a missing or mistyped field, a negative size, a page past the chunk), an index
/// page, a Snappy stream that is corrupt or not of the header's size, answer `None`, and the
/// caller reads the chunk through the crate, whose answer (values or error) then stands.
pub(crate) fn decode_chunk_bytes(
    chunk: &[u8],
    compression: Compression,
    layout: Layout,
    out: &mut Levels,
    values: &mut Vec<f64>,
) -> Option<()> {
    let mut state = ChunkState::start(layout, out)?;
    crate::spare::with(&PAGE_BUFFER, |buffer| {
        chunk_pages(chunk, compression, &mut state, buffer, out, values)
    })?;
    state.finish(out);
    Some(())
}

/// The pages of [`decode_chunk_bytes`], decompressed into `buffer` as needed.
fn chunk_pages(
    mut chunk: &[u8],
    compression: Compression,
    state: &mut ChunkState,
    buffer: &mut Vec<u8>,
    out: &mut Levels,
    values: &mut Vec<f64>,
) -> Option<()> {
    while !chunk.is_empty() {
        let (header, rest) = PageHeader::read(chunk)?;
        let (body, rest) = rest.split_at_checked(header.compressed_size)?;
        chunk = rest;
        let size = header.uncompressed_size;
        match header.kind {
            PageKind::Dictionary {
                num_values,
                encoding,
            } => {
                let bytes = decompress(body, 0, size, compression, buffer)?;
                state.dictionary(bytes, num_values, encoding, out)?;
            }
            PageKind::DataV1 {
                num_values,
                encoding,
                def_encoding,
                rep_encoding,
            } => {
                let bytes = decompress(body, 0, size, compression, buffer)?;
                let page = DataPage::v1(
                    bytes,
                    num_values,
                    encoding,
                    def_encoding,
                    rep_encoding,
                    state.layout,
                )?;
                state.data(&page, out, values)?;
            }
            PageKind::DataV2 {
                num_values,
                encoding,
                def_len,
                rep_len,
                is_compressed,
            } => {
                // As the crate: levels longer than the page are corrupt, compressed or not.
                let levels_len = def_len.checked_add(rep_len)?;
                if levels_len > size {
                    return None;
                }
                let bytes = if is_compressed {
                    decompress(body, levels_len, size, compression, buffer)?
                } else {
                    body
                };
                let page = DataPage::v2(bytes, num_values, encoding, def_len, rep_len)?;
                state.data(&page, out, values)?;
            }
        }
    }
    Some(())
}

thread_local! {
    /// The buffer [`decode_chunk_bytes`] decompresses pages into, kept for the next chunk.
    static PAGE_BUFFER: Cell<Vec<u8>> = const { Cell::new(Vec::new()) };
}

/// A page's bytes as the crate's page reader hands them on: `body` itself without
/// compression, else its first `offset` bytes (a v2 page's levels, never compressed) followed
/// by the rest decompressed, `size` bytes in all, at the start of `buffer`.
///
/// `buffer` only grows (zeroed once, as it grows) and is overwritten page after page: the
/// parquet crate zeroed every decompressed page before writing it.
fn decompress<'a>(
    body: &'a [u8],
    offset: usize,
    size: usize,
    compression: Compression,
    buffer: &'a mut Vec<u8>,
) -> Option<&'a [u8]> {
    match compression {
        Compression::Uncompressed => Some(body),
        Compression::Snappy => {
            let (levels, compressed) = body.split_at_checked(offset)?;
            if buffer.len() < size {
                buffer.resize(size, 0);
            }
            let page = &mut buffer[..size];
            let (page_levels, page_values) = page.split_at_mut_checked(offset)?;
            page_levels.copy_from_slice(levels);
            // A page of no values may have nothing to decompress.
            if !page_values.is_empty() {
                snappy(compressed, page_values)?;
            }
            Some(&buffer[..size])
        }
    }
}

/// Undoes the Snappy block `input` into `out`, which it must fill exactly (the page header's
/// size), with the `snap` crate (the one the parquet crate uses). `None` for anything that is
/// not a valid block of that size.
fn snappy(input: &[u8], out: &mut [u8]) -> Option<()> {
    if snap::raw::decompress_len(input).ok()? != out.len() {
        return None;
    }
    let written = snap::raw::Decoder::new().decompress(input, out).ok()?;
    (written == out.len()).then_some(())
}

/// What a page header says about its page (the format's `PageHeader`, read as the parquet
/// crate reads it, without statistics).
struct PageHeader {
    uncompressed_size: usize,
    compressed_size: usize,
    kind: PageKind,
}

enum PageKind {
    Dictionary {
        num_values: u32,
        encoding: Encoding,
    },
    DataV1 {
        num_values: u32,
        encoding: Encoding,
        def_encoding: Encoding,
        rep_encoding: Encoding,
    },
    DataV2 {
        num_values: u32,
        encoding: Encoding,
        def_len: usize,
        rep_len: usize,
        is_compressed: bool,
    },
}

/// Thrift compact protocol type codes (the format's `thrift` spec).
mod thrift_type {
    pub const TRUE: u8 = 1;
    pub const FALSE: u8 = 2;
    pub const I32: u8 = 5;
    pub const STRUCT: u8 = 12;
}

impl PageHeader {
    /// The header at the start of `bytes` and the bytes after it.
    fn read(bytes: &[u8]) -> Option<(Self, &[u8])> {
        let mut input = Thrift { bytes };
        let (mut kind, mut uncompressed, mut compressed) = (None, None, None);
        let (mut v1, mut dictionary, mut v2) = (None, None, None);
        input.fields(|input, id, field_type| {
            match (id, field_type) {
                (1, thrift_type::I32) => kind = Some(input.i32()?),
                (2, thrift_type::I32) => uncompressed = Some(input.i32()?),
                (3, thrift_type::I32) => compressed = Some(input.i32()?),
                (5, thrift_type::STRUCT) => v1 = Some(DataV1Header::read(input)?),
                (7, thrift_type::STRUCT) => dictionary = Some(DictionaryHeader::read(input)?),
                (8, thrift_type::STRUCT) => v2 = Some(DataV2Header::read(input)?),
                // A known field of another type is the crate's to judge.
                (1..=3 | 5 | 7 | 8, _) => return None,
                _ => input.skip(field_type, 0)?,
            }
            Some(())
        })?;
        let count = |value: i32| u32::try_from(value).ok();
        let kind = match (kind?, v1, dictionary, v2) {
            // DATA_PAGE, DICTIONARY_PAGE, DATA_PAGE_V2 with their own headers.
            (0, Some(v1), _, _) => PageKind::DataV1 {
                num_values: count(v1.num_values)?,
                encoding: page_encoding(v1.encoding)?,
                def_encoding: page_encoding(v1.def_encoding)?,
                rep_encoding: page_encoding(v1.rep_encoding)?,
            },
            (2, _, Some(dictionary), _) => PageKind::Dictionary {
                num_values: count(dictionary.num_values)?,
                encoding: page_encoding(dictionary.encoding)?,
            },
            (3, _, _, Some(v2)) => PageKind::DataV2 {
                num_values: count(v2.num_values)?,
                encoding: page_encoding(v2.encoding)?,
                def_len: usize::try_from(v2.def_len).ok()?,
                rep_len: usize::try_from(v2.rep_len).ok()?,
                is_compressed: v2.is_compressed,
            },
            _ => return None,
        };
        let header = Self {
            uncompressed_size: usize::try_from(uncompressed?).ok()?,
            compressed_size: usize::try_from(compressed?).ok()?,
            kind,
        };
        Some((header, input.bytes))
    }
}

/// The format's `DataPageHeader`, statistics skipped.
struct DataV1Header {
    num_values: i32,
    encoding: i32,
    def_encoding: i32,
    rep_encoding: i32,
}

impl DataV1Header {
    fn read(input: &mut Thrift<'_>) -> Option<Self> {
        let [num_values, encoding, def_encoding, rep_encoding] =
            input.leading_i32_fields(|input, _, field_type| input.skip(field_type, 1))?;
        Some(Self {
            num_values: num_values?,
            encoding: encoding?,
            def_encoding: def_encoding?,
            rep_encoding: rep_encoding?,
        })
    }
}

/// The format's `DictionaryPageHeader`.
struct DictionaryHeader {
    num_values: i32,
    encoding: i32,
}

impl DictionaryHeader {
    fn read(input: &mut Thrift<'_>) -> Option<Self> {
        let (mut num_values, mut encoding) = (None, None);
        input.fields(|input, id, field_type| {
            match (id, field_type) {
                (1, thrift_type::I32) => num_values = Some(input.i32()?),
                (2, thrift_type::I32) => encoding = Some(input.i32()?),
                (3, thrift_type::TRUE | thrift_type::FALSE) => {}
                (1..=3, _) => return None,
                _ => input.skip(field_type, 1)?,
            }
            Some(())
        })?;
        Some(Self {
            num_values: num_values?,
            encoding: encoding?,
        })
    }
}

/// The format's `DataPageHeaderV2`, statistics skipped.
struct DataV2Header {
    num_values: i32,
    encoding: i32,
    def_len: i32,
    rep_len: i32,
    is_compressed: bool,
}

impl DataV2Header {
    fn read(input: &mut Thrift<'_>) -> Option<Self> {
        let mut is_compressed = true;
        let [num_values, num_nulls, num_rows, encoding, def_len, rep_len] = input
            .leading_i32_fields(|input, id, field_type| {
                match (id, field_type) {
                    (7, thrift_type::TRUE) => is_compressed = true,
                    (7, thrift_type::FALSE) => is_compressed = false,
                    (7, _) => return None,
                    _ => input.skip(field_type, 1)?,
                }
                Some(())
            })?;
        // Required, and converted, by the crate although nothing here reads them.
        u32::try_from(num_nulls?).ok()?;
        u32::try_from(num_rows?).ok()?;
        Some(Self {
            num_values: num_values?,
            encoding: encoding?,
            def_len: def_len?,
            rep_len: rep_len?,
            is_compressed,
        })
    }
}

/// The encodings a page of this module may declare (others are declined).
fn page_encoding(code: i32) -> Option<Encoding> {
    match code {
        0 => Some(Encoding::PLAIN),
        2 => Some(Encoding::PLAIN_DICTIONARY),
        3 => Some(Encoding::RLE),
        8 => Some(Encoding::RLE_DICTIONARY),
        _ => None,
    }
}

/// Bytes read with the Thrift compact protocol.
struct Thrift<'a> {
    bytes: &'a [u8],
}

impl Thrift<'_> {
    fn byte(&mut self) -> Option<u8> {
        let (&byte, rest) = self.bytes.split_first()?;
        self.bytes = rest;
        Some(byte)
    }

    /// An unsigned LEB128 varint of at most 10 bytes.
    fn varint(&mut self) -> Option<u64> {
        let (value, used) = uleb128::<10>(self.bytes)?;
        self.bytes = &self.bytes[used..];
        Some(value)
    }

    /// A zigzag varint that fits an `i32`.
    fn i32(&mut self) -> Option<i32> {
        let value = u32::try_from(self.varint()?).ok()?;
        Some((value >> 1) as i32 ^ -((value & 1) as i32))
    }

    /// A struct whose fields 1 to `N` are `i32`s (each `None` when absent; another type there
    /// declines), with every other field handed to `other` to read or skip.
    fn leading_i32_fields<const N: usize>(
        &mut self,
        mut other: impl FnMut(&mut Self, i16, u8) -> Option<()>,
    ) -> Option<[Option<i32>; N]> {
        let mut fields = [None; N];
        self.fields(|input, id, field_type| {
            match usize::try_from(id).ok().filter(|&id| (1..=N).contains(&id)) {
                Some(id) if field_type == thrift_type::I32 => fields[id - 1] = Some(input.i32()?),
                Some(_) => return None,
                None => other(input, id, field_type)?,
            }
            Some(())
        })?;
        Some(fields)
    }

    /// Calls `field` with each field's id and type until the struct's stop byte; `field` reads
    /// or skips the value.
    fn fields(&mut self, mut field: impl FnMut(&mut Self, i16, u8) -> Option<()>) -> Option<()> {
        let mut last = 0i16;
        loop {
            let header = self.byte()?;
            if header == 0 {
                return Some(());
            }
            let field_type = header & 0x0f;
            let delta = header >> 4;
            let id = if delta == 0 {
                i16::try_from(self.i32()?).ok()?
            } else {
                last.checked_add(i16::from(delta))?
            };
            field(&mut *self, id, field_type)?;
            last = id;
        }
    }

    /// Skips one value of `field_type`, nested at most a few levels (page statistics hold
    /// flat values: deeper nesting is not a page header).
    fn skip(&mut self, field_type: u8, depth: u8) -> Option<()> {
        if depth > 8 {
            return None;
        }
        match field_type {
            thrift_type::TRUE | thrift_type::FALSE => {}
            3 => {
                self.byte()?;
            }
            4..=6 => {
                self.varint()?;
            }
            7 => {
                self.bytes = self.bytes.get(8..)?;
            }
            8 => {
                let length = usize::try_from(self.varint()?).ok()?;
                self.bytes = self.bytes.get(length..)?;
            }
            9 | 10 => {
                let header = self.byte()?;
                let mut count = u64::from(header >> 4);
                if count == 15 {
                    count = self.varint()?;
                }
                let element = header & 0x0f;
                for _ in 0..count {
                    // Booleans in lists are one byte each.
                    if matches!(element, thrift_type::TRUE | thrift_type::FALSE) {
                        self.byte()?;
                    } else {
                        self.skip(element, depth + 1)?;
                    }
                }
            }
            thrift_type::STRUCT => {
                self.fields(|input, _, field_type| input.skip(field_type, depth + 1))?;
            }
            _ => return None,
        }
        Some(())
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
            dictionary_values(
                encoded,
                u32::from(bits),
                present,
                &scratch.dictionary,
                values,
            )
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
                let here = if bits == 1 {
                    // 0 or 1: never above the maximum, which is 1.
                    unpack_bits(packed, slots);
                    ones(slots)
                } else {
                    unpack(packed, bits, slots, |value| value as u8);
                    if slots.iter().copied().max().is_some_and(|level| level > max) {
                        return None;
                    }
                    // Counted as a sum of 0/1, which vectorises (a filtered count does not).
                    slots.iter().map(|&level| usize::from(level == max)).sum()
                };
                at_max += here;
                left -= take;
            }
        }
    }
    debug_assert_eq!(out.len() - start, count);
    Some(at_max)
}

/// How many of `levels`, each 0 or 1, are 1: eight at a time, as the top byte of a word times
/// `0x0101_0101_0101_0101` (which adds up the word's bytes, at most 8, without carries).
///
/// Why: the repetition levels of a LeRobot list column are 1-bit packed, and comparing and
/// summing them a byte at a time was most of decoding them (~2.5 of ~3.3 instructions a
/// level in callgrind).
fn ones(levels: &[u8]) -> usize {
    let mut words = levels.chunks_exact(8);
    let whole: usize = words
        .by_ref()
        .map(|eight| {
            let word =
                u64::from_le_bytes(eight.try_into().expect("chunks_exact(8) yields 8 bytes"));
            (word.wrapping_mul(0x0101_0101_0101_0101) >> 56) as usize
        })
        .sum();
    whole
        + words
            .remainder()
            .iter()
            .map(|&level| usize::from(level))
            .sum::<usize>()
}

/// Appends the `dictionary` values of `count` hybrid-encoded indices of `bits` bits (≤ 32) in
/// `bytes` to `values`; `None` when the runs end before `count` indices or an index is outside
/// the dictionary (`values` may then hold some of them).
///
/// Each index is looked up as it is unpacked, the bit-packed ones eight at a time with the
/// width a constant ([`lookup_groups`]). Why: unpacking all indices into a vector, finding the
/// largest, then a checked lookup each cost ~15 instructions a value in callgrind, and these
/// are the most numerous values of a LeRobot file. [`hybrid`] is the same decoding into
/// numbers, which the tests hold this to.
fn dictionary_values(
    bytes: &[u8],
    bits: u32,
    count: usize,
    dictionary: &[f64],
    values: &mut Vec<f64>,
) -> Option<()> {
    let mut runs = Runs::new(bytes, bits);
    let mut left = count;
    while left > 0 {
        let take = match runs.next()? {
            Run::Repeat { value, times } => {
                let take = left.min(times);
                let value = *dictionary.get(usize::try_from(value).ok()?)?;
                values.extend(std::iter::repeat_n(value, take));
                take
            }
            Run::Packed {
                packed,
                values: held,
            } => {
                let take = left.min(held);
                lookup_packed(packed, bits, take, dictionary, values)?;
                take
            }
        };
        left -= take;
    }
    Some(())
}

/// Appends the dictionary values of the first `take` indices bit-packed in `packed`.
fn lookup_packed(
    packed: &[u8],
    bits: u32,
    take: usize,
    dictionary: &[f64],
    values: &mut Vec<f64>,
) -> Option<()> {
    macro_rules! by_width {
        ($($width:literal)*) => {
            match bits {
                $($width => lookup_groups::<$width>(packed, take, dictionary, values)?,)*
                _ => 0,
            }
        };
    }
    let done = by_width!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27
        28 29 30 31 32);
    // The rest (groups too near the end to read 8 bytes after them, a last partial group,
    // width 0) through the general unpacking, 64 at a time: 64 values end on a byte.
    let width = bits as usize;
    let mut at = done;
    let mut indices = [0u32; 64];
    while at < take {
        let piece = (take - at).min(64);
        let slots = &mut indices[..piece];
        unpack(packed.get(at / 8 * width..)?, bits, slots, |value| {
            value as u32
        });
        for &index in &*slots {
            values.push(*dictionary.get(index as usize)?);
        }
        at += piece;
    }
    Some(())
}

/// [`unpack_groups`] with each index looked up in `dictionary` as it is unpacked: the whole
/// groups of eight at the start of `packed` (of the first `take` values) that can be read 8
/// bytes at a time; answers how many values that was, `None` for an index outside.
fn lookup_groups<const WIDTH: usize>(
    packed: &[u8],
    take: usize,
    dictionary: &[f64],
    values: &mut Vec<f64>,
) -> Option<usize> {
    let mask = u64::MAX >> (64 - WIDTH);
    let groups = (take / 8).min(packed.len().saturating_sub(8) / WIDTH);
    values.reserve(groups * 8);
    for group in 0..groups {
        let bytes = &packed[group * WIDTH..group * WIDTH + WIDTH + 8];
        let mut eight = [0.0; 8];
        for (index, slot) in eight.iter_mut().enumerate() {
            let bit = index * WIDTH;
            let word: [u8; 8] = bytes[bit / 8..bit / 8 + 8]
                .try_into()
                .expect("a group's slice holds 8 bytes past each value's first");
            let index = (u64::from_le_bytes(word) >> (bit % 8)) & mask;
            *slot = *dictionary.get(index as usize)?;
        }
        values.extend_from_slice(&eight);
    }
    Some(groups * 8)
}

/// Appends `count` values of the hybrid encoding of `bits`-bit numbers (`bits` ≤ 32) in
/// `bytes` to `out`; `None` when the runs end before `count` values. The reference the tests
/// hold [`dictionary_values`] to.
#[cfg(test)]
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
        let (header, used) = uleb128::<5>(self.bytes)?;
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
#[cfg(test)]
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
#[cfg(test)]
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

/// A ULEB128 number and the bytes it took, at most `MAX_BYTES` (5 for a run header, which is
/// 32-bit; 10 for a Thrift varint, 64-bit).
fn uleb128<const MAX_BYTES: usize>(bytes: &[u8]) -> Option<(u64, usize)> {
    let mut value = 0u64;
    for (index, &byte) in bytes.iter().enumerate().take(MAX_BYTES) {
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
    fn dictionary_values_are_the_decoded_indices_looked_up() {
        let dictionary: Vec<f64> = (0..300).map(|i| f64::from(i) * 1.5).collect();
        for bits in 0..=32u32 {
            let mask = if bits == 0 {
                0
            } else {
                u64::MAX >> (64 - bits)
            };
            // A repeated index 7 (3 times, in ceil(bits / 8) bytes), then 200 packed ones.
            let indices: Vec<u32> = (0..200u64)
                .map(|i| (((i * 2_654_435_761 + 12_345) & mask) % 300) as u32)
                .collect();
            let mut bytes = vec![6];
            bytes.extend(&7u32.to_le_bytes()[..bits.div_ceil(8) as usize]);
            if bits > 0 {
                bytes.extend(packed_run(&indices, bits));
            }
            for count in [203, 202, 196, 4, 3, 1] {
                let mut reference = Vec::new();
                if hybrid(&bytes, bits, count, &mut reference).is_none() {
                    assert_eq!(bits, 0, "only width 0 has no packed run");
                    continue;
                }
                let expected: Vec<f64> = reference
                    .iter()
                    .map(|&index| dictionary[index as usize])
                    .collect();
                let mut out = vec![-1.0];
                let decoded = dictionary_values(&bytes, bits, count, &dictionary, &mut out);
                assert_eq!(decoded, Some(()), "{bits} bits, {count}");
                assert_eq!(out[1..], expected, "{bits} bits, {count}");
            }
            // An index past the dictionary, repeated or packed, is declined (at width 0 the
            // repeated index is 0, stored in no bytes).
            let past = dictionary_values(&bytes, bits, 1, &dictionary[..7], &mut Vec::new());
            assert_eq!(past.is_none(), bits > 0, "{bits} bits");
            let width = bits.max(4);
            let packed = packed_run(&[8; 16], width);
            assert_eq!(
                dictionary_values(&packed, width, 16, &dictionary[..8], &mut Vec::new()),
                None
            );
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

    /// `snappy` into a buffer of `size` bytes, or `None`.
    fn unsnap(stream: &[u8], size: usize) -> Option<Vec<u8>> {
        let mut out = vec![0xee; size];
        snappy(stream, &mut out).map(|()| out)
    }

    #[test]
    fn snappy_literals_copies_and_runs() {
        // 14 bytes: literal "abcd", a copy of 4 from 4 back, a run of 6 copied from 1 back.
        let stream = [
            14, 0x0c, b'a', b'b', b'c', b'd', 0x01, 0x04, 0x16, 0x01, 0x00,
        ];
        assert_eq!(unsnap(&stream, 14).unwrap(), b"abcdabcddddddd");
        // What the snap crate's own encoder writes round-trips.
        let data: Vec<u8> = (0..5000u32).map(|i| (i % 7 + i / 500) as u8).collect();
        let compressed = snap::raw::Encoder::new().compress_vec(&data).unwrap();
        assert!(compressed.len() < data.len() / 4);
        assert_eq!(unsnap(&compressed, data.len()).unwrap(), data);
    }

    #[test]
    fn v2_levels_stay_before_the_decompressed_values() {
        let values = b"values, values, values";
        let compressed = snap::raw::Encoder::new().compress_vec(values).unwrap();
        let body = [b"LEVELS".as_slice(), &compressed].concat();
        let size = 6 + values.len();
        // A buffer left longer by an earlier page: only the first `size` bytes are the page.
        let mut buffer = vec![7; 100];
        let page = decompress(&body, 6, size, Compression::Snappy, &mut buffer).unwrap();
        assert_eq!(page, [b"LEVELS".as_slice(), values].concat());
        // Levels longer than the page, or a page size the block does not fill, decline.
        let mut buffer = Vec::new();
        assert!(decompress(&body, 6, 5, Compression::Snappy, &mut buffer).is_none());
        assert!(decompress(&body, 6, size + 1, Compression::Snappy, &mut buffer).is_none());
        assert!(
            decompress(
                &body,
                body.len() + 1,
                size,
                Compression::Snappy,
                &mut buffer
            )
            .is_none()
        );
    }

    #[test]
    fn corrupt_snappy_is_declined_not_guessed() {
        let declined = |stream: &[u8], size| unsnap(stream, size).is_none();
        let good = [
            14, 0x0c, b'a', b'b', b'c', b'd', 0x01, 0x04, 0x16, 0x01, 0x00,
        ];
        assert!(!declined(&good, 14));
        // Another size than the header's, a stream cut short, bytes past the end.
        assert!(declined(&good, 13));
        assert!(declined(&good, 15));
        assert!(declined(&good[..10], 14));
        assert!(declined(&[good.as_slice(), &[0x00, b'z']].concat(), 14));
        // A copy from offset 0, and one reaching before the block.
        assert!(declined(&[5, 0x00, b'a', 0x01, 0x00], 5));
        assert!(declined(&[5, 0x00, b'a', 0x01, 0x02], 5));
        // Arbitrary bytes never panic.
        for seed in 0..3000u32 {
            let bytes: Vec<u8> = (0..(seed % 29))
                .map(|i| (seed.wrapping_mul(2_654_435_761).wrapping_add(i * 40_503) >> 7) as u8)
                .collect();
            let _ = unsnap(&bytes, (seed % 70) as usize);
            let _ = PageHeader::read(&bytes);
        }
    }

    /// A v1 data page header as the Thrift compact protocol writes it: type 0, sizes 100 and
    /// 50, then the data page header (10 values, `RLE_DICTIONARY`, RLE levels, statistics).
    const V1_HEADER: [u8; 20] = [
        0x15, 0x00, 0x15, 0xc8, 0x01, 0x15, 0x64, 0x2c, 0x15, 0x14, 0x15, 0x10, 0x15, 0x06, 0x15,
        0x06, 0x1c, 0x18, 0x00, 0x00,
    ];

    #[test]
    fn page_headers_read_as_the_format_writes_them() {
        let mut bytes = V1_HEADER.to_vec();
        bytes.extend([0x00, 0x00, 0xaa]); // end of both structs, then the page
        let (header, rest) = PageHeader::read(&bytes).unwrap();
        assert_eq!(rest, [0xaa]);
        assert_eq!(
            (header.uncompressed_size, header.compressed_size),
            (100, 50)
        );
        let PageKind::DataV1 {
            num_values,
            encoding,
            def_encoding,
            rep_encoding,
        } = header.kind
        else {
            panic!("a v1 data page");
        };
        assert_eq!(num_values, 10);
        assert_eq!(encoding, Encoding::RLE_DICTIONARY);
        assert_eq!((def_encoding, rep_encoding), (Encoding::RLE, Encoding::RLE));
        // The compressed size as another type, an index page, a missing data page header.
        let mut mistyped = bytes.clone();
        mistyped[5] = 0x18;
        assert!(PageHeader::read(&mistyped).is_none());
        let mut index = bytes.clone();
        index[1] = 0x02;
        assert!(PageHeader::read(&index).is_none());
        let mut headless = V1_HEADER[..7].to_vec();
        headless.push(0x00);
        assert!(PageHeader::read(&headless).is_none());
    }

    #[test]
    fn ones_counts_the_ones_of_any_length() {
        for length in [0, 1, 7, 8, 9, 64, 100, 503] {
            let levels: Vec<u8> = (0..length).map(|i| u8::from(i * 7 % 3 != 1)).collect();
            let naive: usize = levels.iter().map(|&level| usize::from(level == 1)).sum();
            assert_eq!(ones(&levels), naive, "{length}");
        }
        assert_eq!(ones(&[1; 8]), 8);
        assert_eq!(ones(&[1; 4096]), 4096);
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
