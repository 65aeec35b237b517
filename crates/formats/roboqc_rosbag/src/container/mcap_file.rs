//! MCAP files (bare, or the storage of a rosbag2 folder), read with the `mcap` crate's sans-io
//! [`LinearReader`] from a buffered file: one pass, one chunk in memory at a time.
//!
//! Structural checks, after `mcap doctor`: the chunk CRCs (a chunk that fails is skipped, its
//! messages counted as lost), the data- and summary-section CRCs, the chunk count and the
//! per-channel message counts of the summary's Statistics record against what the data section
//! holds, and a file that ends early (a crashed recorder): everything before the break is
//! delivered, and the break is reported with how much was recovered and until when.
//!
//! The crate frames and parses every record and checks both section CRCs; what is written here
//! is what it cannot do on a damaged file:
//! - **The summary walk.** The crate's `SummaryReader` hands every record of the summary section
//!   to `mcap::parse_record`, which panics on an attachment record whose body ends inside its
//!   CRC (mcap 0.26, `read.rs`: a slice out of bounds; `tests/it/damage.rs` keeps a copy that
//!   trips it). So the 37-byte footer is located here (the crate parses it), and the section is
//!   walked with the crate's `LinearReader`, which parses nothing itself, handing only the record
//!   kinds a summary holds to `parse_record`. The data pass parses only the kinds it uses too.
//! - **Chunks.** The crate's reader ends its pass at the first chunk that fails its CRC or does
//!   not decompress, and sizes its buffer by the chunk header: chunks are yielded whole, their
//!   declared sizes checked for plausibility before anything is allocated, decompressed and
//!   CRC-checked here, and the records inside walked by [`for_each_record`], so one bad chunk
//!   costs its own messages and the pass goes on.
//! - **Length prefixes inside records.** `parse_record` (through `binrw`) reserves a string's or
//!   byte array's declared length before reading it: a flipped length in a Schema record asked
//!   for 3.5 GB. Every record is handed to it through [`parse_record`] here, which first walks
//!   the record's fields and refuses a length prefix beyond the bytes left in the record.

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use mcap::McapError;
use mcap::records::{Record, Statistics, op};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::bag::{Connection, Integrity, Visit, Window, holds_any, secs};

/// MCAP's magic bytes.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Footer record (opcode, length, 8 + 8 + 4 bytes) plus the closing magic.
const FOOTER_LEN: u64 = 1 + 8 + 20 + 8;

/// What the header and summary section say, read without touching the data section.
#[derive(Debug, Clone, Default)]
pub struct McapSummary {
    /// Header `profile` (`ros2`, `ros1`, empty).
    pub profile: String,
    /// Header `library`.
    pub library: String,
    /// Channels by id, with their schemas.
    pub channels: BTreeMap<u16, Connection>,
    /// The Statistics record, if the summary has one.
    pub statistics: Option<Statistics>,
    /// Number of `ChunkIndex` records.
    pub chunk_indexes: usize,
    /// Where each chunk is and which log times it spans, from the `ChunkIndex` records, so that a
    /// pass wanting a few log times can seek to the chunks holding them.
    pub chunks: Vec<ChunkSpan>,
    /// Why there is no usable summary (truncated file, bad CRC), if so.
    pub missing: Option<String>,
}

/// One chunk record's place in the file and the log times of its messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkSpan {
    /// Offset of the chunk record (its opcode) from the start of the file.
    pub offset: u64,
    /// Length of the record, opcode and length prefix included.
    pub length: u64,
    /// First and last message log time in it.
    pub times: (i64, i64),
}

/// Whether the file starts with the MCAP magic.
pub fn has_magic(path: &Path) -> bool {
    let mut magic = [0_u8; 8];
    crate::files::open_regular(path)
        .and_then(|mut file| file.read_exact(&mut magic))
        .is_ok()
        && &magic == MAGIC
}

/// Reads the header and the summary section. Errors only when the file cannot be read or is
/// not MCAP; a missing or damaged summary is [`McapSummary::missing`].
pub fn read_summary(path: &Path) -> Result<McapSummary, String> {
    let mut file = crate::files::open_regular(path).map_err(|error| error.to_string())?;
    let len = file.metadata().map_err(|error| error.to_string())?.len();
    let mut summary = McapSummary::default();
    // The header is the first record after the magic.
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_skip_end_magic(true)
            .with_record_length_limit(usize::try_from(len.min(1 << 20)).unwrap_or(1 << 20)),
    );
    let mut first_record = false;
    let started = pump(&mut file, &mut reader, |opcode, body| {
        first_record = true;
        if let (op::HEADER, Ok(Record::Header(header))) = (opcode, parse_record(opcode, body)) {
            summary.profile = header.profile;
            summary.library = header.library;
        }
        false
    });
    match started {
        Err(McapError::BadMagic) => {
            return Err("the file does not start with the MCAP magic".to_owned());
        }
        Err(_) if !first_record && len < 8 + 9 => {
            return Err(format!(
                "the file is {len} bytes, too short for an MCAP header"
            ));
        }
        _ => {}
    }
    match read_summary_section(&mut file, len, &mut summary) {
        Ok(()) => {}
        Err(missing) => {
            // A damaged summary is not trusted at all: the data pass finds the channels itself.
            summary = McapSummary {
                profile: summary.profile,
                library: summary.library,
                missing: Some(missing),
                ..McapSummary::default()
            };
        }
    }
    Ok(summary)
}

/// Where the footer says the summary section starts; why there is none otherwise.
fn summary_start(file: &mut File, len: u64) -> Result<u64, String> {
    if len < 8 + FOOTER_LEN {
        return Err("the file is too short to hold a footer".to_owned());
    }
    let footer_start = len - FOOTER_LEN;
    let mut tail = [0_u8; FOOTER_LEN as usize];
    file.seek(SeekFrom::Start(footer_start))
        .and_then(|_| file.read_exact(&mut tail))
        .map_err(|error| error.to_string())?;
    let (record, magic) = tail.split_at(tail.len() - MAGIC.len());
    let footer = match record.split_first() {
        Some((&op::FOOTER, rest)) if magic == MAGIC => {
            rest.get(8..).map(|body| parse_record(op::FOOTER, body))
        }
        _ => None,
    };
    let Some(Ok(Record::Footer(footer))) = footer else {
        return Err(
            "the file does not end with a footer and the closing magic: it was cut short or its recorder did not close it"
                .to_owned(),
        );
    };
    match footer.summary_start {
        0 => Err("the footer says the file has no summary section".to_owned()),
        start if start < 8 || start > footer_start => Err(format!(
            "the footer's summary start {start} is outside the file ({len} bytes)"
        )),
        start => Ok(start),
    }
}

/// The summary section's records into `summary`; why there is no usable summary otherwise.
fn read_summary_section(
    file: &mut File,
    len: u64,
    summary: &mut McapSummary,
) -> Result<(), String> {
    let summary_start = summary_start(file, len)?;
    file.seek(SeekFrom::Start(summary_start))
        .map_err(|error| error.to_string())?;
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            // A chunk inside a damaged summary is yielded, never decompressed.
            .with_emit_chunks(true)
            // The "data section" hasher starts at the first byte it is given, here the summary
            // start, and is checked at the footer: that is the summary section's CRC.
            .with_validate_data_section_crc(true)
            .with_record_length_limit(usize::try_from(len - summary_start).unwrap_or(usize::MAX)),
    );
    let mut schemas: HashMap<u16, (String, String, String)> = HashMap::new();
    let mut channels = Vec::new();
    let mut bad_record = None;
    let section = len - summary_start;
    let capacity = usize::try_from(section.min(1 << 16)).unwrap_or(1 << 16);
    let mut input = BufReader::with_capacity(capacity, file);
    let read = pump(&mut input, &mut reader, |opcode, body| {
        // Only the records a summary holds are parsed: the crate's parser panics on some
        // malformed records of other kinds (an attachment shorter than its CRC).
        if !matches!(
            opcode,
            op::SCHEMA | op::CHANNEL | op::STATISTICS | op::CHUNK_INDEX
        ) {
            return true;
        }
        match parse_record(opcode, body) {
            Ok(Record::Schema { header, data }) => {
                schemas.insert(
                    header.id,
                    (
                        header.name,
                        header.encoding,
                        String::from_utf8_lossy(&data).into_owned(),
                    ),
                );
            }
            Ok(Record::Channel(channel)) => channels.push(channel),
            Ok(Record::Statistics(statistics)) => summary.statistics = Some(statistics),
            Ok(Record::ChunkIndex(index)) => {
                summary.chunk_indexes += 1;
                summary.chunks.push(ChunkSpan {
                    offset: index.chunk_start_offset,
                    length: index.chunk_length,
                    times: (
                        index.message_start_time as i64,
                        index.message_end_time as i64,
                    ),
                });
            }
            Ok(_) => {}
            Err(error) => {
                bad_record = Some(error);
                return false;
            }
        }
        true
    });
    match (read, bad_record) {
        (_, Some(error)) | (Err(error), None) => {
            return Err(match error {
                McapError::BadDataCrc { saved, calculated }
                | McapError::BadSummaryCrc { saved, calculated } => format!(
                    "the summary section fails its CRC (stored {saved:08x}, computed {calculated:08x})"
                ),
                error => format!("the summary section does not parse: {error}"),
            });
        }
        (Ok(()), None) => {}
    }
    for channel in channels {
        let connection = connection(&channel, schemas.get(&channel.schema_id));
        summary.channels.insert(channel.id, connection);
    }
    Ok(())
}

/// Feeds `input` from where it stands to `reader` and hands each record to `each` until that
/// returns `false` or the reader ends; the reader's error, if any (a read error ends the input).
fn pump(
    input: &mut impl Read,
    reader: &mut LinearReader,
    mut each: impl FnMut(u8, &[u8]) -> bool,
) -> Result<(), McapError> {
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(need) => {
                let read = input.read(reader.insert(need)).unwrap_or(0);
                reader.notify_read(read);
            }
            LinearReadEvent::Record { opcode, data } => {
                if !each(opcode, data) {
                    return Ok(());
                }
            }
        }
    }
    Ok(())
}

fn connection(
    channel: &mcap::records::Channel,
    schema: Option<&(String, String, String)>,
) -> Connection {
    let (name, schema_encoding, definition) = schema.cloned().unwrap_or_default();
    Connection {
        topic: channel.topic.clone(),
        msg_type: name,
        encoding: channel.message_encoding.clone(),
        schema_encoding,
        definition,
    }
}

/// Per-pass state.
struct Pass<'p, 'v> {
    path: &'p Path,
    window: Option<Window>,
    visit: &'p mut Visit<'v>,
    schemas: HashMap<u16, (String, String, String)>,
    channels: HashMap<u16, Connection>,
    counts: BTreeMap<u16, u64>,
    integrity: Integrity,
    chunks: u32,
    lost_in_bad_chunks: u64,
    /// Whether chunks outside the window may be skipped undecompressed: only when the summary
    /// already defines every channel (writers put Channel records inside the first chunk).
    may_skip_chunks: bool,
    /// Only these log times are wanted (sorted): chunks holding none are skipped.
    times: Option<&'p [i64]>,
}

impl Pass<'_, '_> {
    fn record(&mut self, record: Record<'_>) -> Result<(), String> {
        match record {
            Record::Schema { header, data } => {
                self.schemas.insert(
                    header.id,
                    (
                        header.name,
                        header.encoding,
                        String::from_utf8_lossy(&data).into_owned(),
                    ),
                );
            }
            Record::Channel(channel) => {
                let connection = connection(&channel, self.schemas.get(&channel.schema_id));
                self.channels.insert(channel.id, connection);
            }
            Record::Message { header, data } => {
                *self.counts.entry(header.channel_id).or_default() += 1;
                let log_time = header.log_time as i64;
                if self.window.is_none_or(|window| window.contains(log_time)) {
                    match self.channels.get(&header.channel_id) {
                        Some(connection) => {
                            (self.visit)(connection, log_time, &data);
                            self.integrity.delivered(log_time);
                        }
                        None => {
                            return Err(format!(
                                "a message at log time {} refers to channel {}, which no Channel record defines",
                                secs(log_time),
                                header.channel_id
                            ));
                        }
                    }
                }
            }
            Record::Chunk { header, data } => self.chunk(&header, &data),
            Record::Metadata(metadata) => {
                for (key, value) in metadata.metadata {
                    // rosbag2 repeats its whole metadata.yaml here; the folder's copy is read.
                    if key == "serialized_metadata" {
                        continue;
                    }
                    self.integrity
                        .metadata
                        .push((format!("mcap.{}.{key}", metadata.name), value));
                }
            }
            _ => {}
        }
        Ok(())
    }

    fn chunk(&mut self, header: &mcap::records::ChunkHeader, data: &[u8]) {
        self.chunks += 1;
        let (first, last) = (
            header.message_start_time as i64,
            header.message_end_time as i64,
        );
        let outside = self
            .window
            .is_some_and(|window| !window.overlaps(first, last))
            || self
                .times
                .is_some_and(|times| !holds_any(times, first, last));
        if outside && self.may_skip_chunks {
            // Counted for the summary comparison without decompressing: only the index tells
            // how many messages it holds, so the comparison is skipped for windowed passes.
            return;
        }
        if let Some(problem) = implausible(header) {
            self.integrity.stopped_early = true;
            self.integrity.defect(
                self.path,
                format!(
                    "chunk {} (log time {} to {}) {problem}: the header is corrupt; the chunk was skipped",
                    self.chunks,
                    secs(first),
                    secs(last),
                ),
                "the file was corrupted after it was written; re-copy it from the robot if you can",
            );
            return;
        }
        let records = match decompress(header, data) {
            Ok(records) => records,
            Err(message) => {
                self.integrity.stopped_early = true;
                self.integrity.defect(
                    self.path,
                    format!(
                        "chunk {} (log time {} to {}) cannot be read: {message}; its messages were skipped",
                        self.chunks,
                        secs(first),
                        secs(last)
                    ),
                    "the file was corrupted after it was written (disk, copy, transfer); re-copy it from the robot if you can",
                );
                return;
            }
        };
        if header.uncompressed_crc != 0 {
            let calculated = crc32fast::hash(&records);
            if calculated != header.uncompressed_crc {
                let messages = count_messages(&records);
                self.lost_in_bad_chunks += messages;
                self.integrity.defect(
                    self.path,
                    format!(
                        "chunk {} (log time {} to {}) fails its CRC (stored {:08x}, computed {calculated:08x}); {messages} message(s) in it were skipped",
                        self.chunks,
                        secs(first),
                        secs(last),
                        header.uncompressed_crc
                    ),
                    "the file was corrupted after it was written (disk, copy, transfer); re-copy it from the robot if you can",
                );
                // Its channels and schemas may still be needed by later chunks: they are
                // taken when they parse, the messages are not.
                for_each_record(&records, |opcode, body| {
                    if opcode != op::MESSAGE
                        && let Some(Ok(record)) = parse_used(opcode, body)
                    {
                        let _ = self.record(record);
                    }
                });
                return;
            }
        }
        let mut problems = Vec::new();
        let complete = for_each_record(&records, |opcode, body| match parse_used(opcode, body) {
            None => {}
            Some(Ok(record)) => {
                if let Err(message) = self.record(record) {
                    problems.push(message);
                }
            }
            Some(Err(error)) => problems.push(format!(
                "a record with opcode {opcode:#04x} in chunk {} does not parse: {error}",
                self.chunks
            )),
        });
        if !complete {
            problems.push(format!(
                "chunk {} ends inside a record; the records before it were read",
                self.chunks
            ));
        }
        for message in problems {
            self.integrity.defect(
                self.path,
                message,
                "the file is corrupt; re-record or re-copy it",
            );
        }
    }
}

/// One field of a record, for [`check_lengths`].
#[derive(Clone, Copy)]
enum Field {
    Fixed(usize),
    /// A `u32` length, then that many bytes (strings, schema data, maps).
    Prefixed32,
    /// A `u64` length, then that many bytes (chunk records).
    Prefixed64,
    /// A `u32` byte length, then `(string, string)` pairs filling it.
    StringMap,
    /// Whatever is left (message data).
    Rest,
}

/// The fields of the record kinds this module parses, after the MCAP specification.
fn layout(opcode: u8) -> Option<&'static [Field]> {
    use Field::{Fixed, Prefixed32, Prefixed64, Rest, StringMap};
    Some(match opcode {
        op::HEADER => &[Prefixed32, Prefixed32],
        op::FOOTER => &[Fixed(20)],
        op::SCHEMA => &[Fixed(2), Prefixed32, Prefixed32, Prefixed32],
        op::CHANNEL => &[Fixed(4), Prefixed32, Prefixed32, StringMap],
        op::MESSAGE => &[Fixed(22), Rest],
        op::CHUNK => &[Fixed(28), Prefixed32, Prefixed64],
        op::METADATA => &[Prefixed32, StringMap],
        op::STATISTICS => &[Fixed(42), Prefixed32],
        op::CHUNK_INDEX => &[Fixed(32), Prefixed32, Fixed(8), Prefixed32, Fixed(16)],
        _ => return None,
    })
}

/// Walks a record's length prefixes; `Err` names the first that reaches past the record.
fn check_lengths(opcode: u8, body: &[u8]) -> Result<(), String> {
    let Some(fields) = layout(opcode) else {
        return Ok(());
    };
    let mut rest = body;
    for field in fields {
        rest = match *field {
            Field::Fixed(length) => rest.get(length..),
            Field::Prefixed32 => take_prefixed(rest, 4),
            Field::Prefixed64 => take_prefixed(rest, 8),
            Field::StringMap => take_prefixed(rest, 4).and_then(|after| {
                let map = rest.get(4..rest.len() - after.len())?;
                let mut entries = map;
                while !entries.is_empty() {
                    entries =
                        take_prefixed(entries, 4).and_then(|value| take_prefixed(value, 4))?;
                }
                Some(after)
            }),
            Field::Rest => Some(&[][..]),
        }
        .ok_or_else(|| {
            format!(
                "record 0x{opcode:02x} of {} bytes declares a field longer than the record",
                body.len()
            )
        })?;
    }
    Ok(())
}

/// `bytes` after a little-endian length of `width` bytes and that many bytes; `None` when the
/// length reaches past the end.
fn take_prefixed(bytes: &[u8], width: usize) -> Option<&[u8]> {
    let prefix = bytes.get(..width)?;
    let mut buffer = [0_u8; 8];
    buffer.get_mut(..width)?.copy_from_slice(prefix);
    let length = usize::try_from(u64::from_le_bytes(buffer)).ok()?;
    bytes.get(width..)?.get(length..)
}

/// `mcap::parse_record` behind [`check_lengths`], so that a damaged length prefix is an error and
/// not an allocation of what it claims.
fn parse_record(opcode: u8, body: &[u8]) -> mcap::McapResult<Record<'_>> {
    check_lengths(opcode, body).map_err(|_| McapError::UnexpectedEoc)?;
    mcap::parse_record(opcode, body)
}

/// The record, parsed, when it is one a pass uses (schemas, channels, messages, chunks,
/// metadata); `None` for the rest, which are skipped unparsed: the crate's parser panics on some
/// malformed records (an attachment whose body ends inside its CRC slices out of bounds).
fn parse_used(opcode: u8, body: &[u8]) -> Option<mcap::McapResult<Record<'_>>> {
    matches!(
        opcode,
        op::SCHEMA | op::CHANNEL | op::MESSAGE | op::CHUNK | op::METADATA
    )
    .then(|| parse_record(opcode, body))
}

/// A corrupt header could make decompression reserve any size: sizes no writer produces (over
/// 4 GiB, or a ratio above 1000:1 beyond the first MiB) are refused.
fn implausible(header: &mcap::records::ChunkHeader) -> Option<String> {
    let plausible = header.uncompressed_size <= 1 << 32
        && if header.compression.is_empty() {
            header.uncompressed_size == header.compressed_size
        } else {
            header.uncompressed_size <= header.compressed_size.saturating_mul(1000).max(1 << 20)
        };
    (!plausible).then(|| {
        format!(
            "declares {} uncompressed bytes for {} compressed ({})",
            header.uncompressed_size,
            header.compressed_size,
            if header.compression.is_empty() {
                "none"
            } else {
                &header.compression
            },
        )
    })
}

/// The chunk's records, decompressed (bounded by the declared size, checked plausible above).
fn decompress<'d>(
    header: &mcap::records::ChunkHeader,
    data: &'d [u8],
) -> Result<Cow<'d, [u8]>, String> {
    let size = usize::try_from(header.uncompressed_size).map_err(|_| "too large".to_owned())?;
    if header.compression.is_empty() {
        // Uncompressed chunks are parsed where they lie.
        return if data.len() == size {
            Ok(Cow::Borrowed(data))
        } else {
            Err(format!("it holds {} bytes but declares {size}", data.len()))
        };
    }
    let limit = header.uncompressed_size.saturating_add(1);
    let mut out = Vec::with_capacity(size.min(data.len().saturating_mul(16)));
    let result = match header.compression.as_str() {
        "zstd" => zstd::stream::read::Decoder::new(data)
            .and_then(|decoder| decoder.take(limit).read_to_end(&mut out)),
        "lz4" => {
            lz4::Decoder::new(data).and_then(|decoder| decoder.take(limit).read_to_end(&mut out))
        }
        other => return Err(format!("compression `{other}` is not zstd or lz4")),
    };
    result.map_err(|error| format!("{} data does not decompress: {error}", header.compression))?;
    if out.len() != size {
        return Err(format!(
            "it decompresses to {} bytes but declares {size}",
            out.len()
        ));
    }
    Ok(Cow::Owned(out))
}

/// Calls `each(opcode, body)` for the records of a chunk; `false` when the last is cut short.
fn for_each_record(mut records: &[u8], mut each: impl FnMut(u8, &[u8])) -> bool {
    while !records.is_empty() {
        let Some((&opcode, rest)) = records.split_first() else {
            return false;
        };
        let Some(len) = rest
            .get(..8)
            .and_then(|bytes| bytes.try_into().ok())
            .map(u64::from_le_bytes)
            .and_then(|len| usize::try_from(len).ok())
        else {
            return false;
        };
        let Some(body) = rest.get(8..8usize.saturating_add(len)) else {
            return false;
        };
        each(opcode, body);
        records = rest.get(8 + len..).unwrap_or_default();
    }
    true
}

fn count_messages(records: &[u8]) -> u64 {
    let mut count = 0;
    for_each_record(records, |opcode, _| {
        if opcode == op::MESSAGE {
            count += 1;
        }
    });
    count
}

/// Reads every message of `path` (inside `window`, if given) into `visit`, skipping the chunks that hold none of `times` (sorted log times), when given.
#[expect(
    clippy::too_many_lines,
    reason = "the sans-io event loop and its three outcomes read best in one place"
)]
pub fn read_some(
    path: &Path,
    summary: Option<&McapSummary>,
    window: Option<Window>,
    times: Option<&[i64]>,
    visit: &mut Visit<'_>,
) -> Integrity {
    let mut pass = Pass {
        path,
        window,
        visit,
        schemas: HashMap::new(),
        channels: HashMap::new(),
        counts: BTreeMap::new(),
        integrity: Integrity::default(),
        chunks: 0,
        lost_in_bad_chunks: 0,
        may_skip_chunks: false,
        times,
    };
    if let Some(summary) = summary
        && summary.missing.is_none()
        && !summary.channels.is_empty()
    {
        pass.channels = summary
            .channels
            .iter()
            .map(|(id, connection)| (*id, connection.clone()))
            .collect();
        pass.may_skip_chunks = true;
        if let Some(times) = times
            && !summary.chunks.is_empty()
        {
            read_indexed(&mut pass, &summary.chunks, times);
            return pass.integrity;
        }
    }
    let file = match crate::files::open_regular(path) {
        Ok(file) => file,
        Err(error) => {
            pass.integrity.defect(
                path,
                format!("cannot open: {error}"),
                "check the path and permissions",
            );
            pass.integrity.stopped_early = true;
            return pass.integrity;
        }
    };
    let file_len = file.metadata().map_or(u64::MAX, |meta| meta.len());
    let mut input = BufReader::with_capacity(1 << 20, file);
    let options = LinearReaderOptions::default()
        .with_emit_chunks(true)
        .with_validate_data_section_crc(true)
        .with_record_length_limit(usize::try_from(file_len).unwrap_or(usize::MAX));
    let mut reader = LinearReader::new_with_options(options);
    let mut ended = false;
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let read = input.read(reader.insert(need)).unwrap_or(0);
                reader.notify_read(read);
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                if opcode == op::FOOTER {
                    ended = true;
                }
                match parse_used(opcode, data) {
                    None => {}
                    Some(Ok(record)) => {
                        if let Err(message) = pass.record(record) {
                            pass.integrity.defect(
                                path,
                                message,
                                "the file is corrupt; re-record or re-copy it",
                            );
                        }
                    }
                    Some(Err(error)) => pass.integrity.defect(
                        path,
                        format!("a record with opcode {opcode:#04x} does not parse: {error}"),
                        "the file is corrupt; re-record or re-copy it",
                    ),
                }
            }
            Err(error) => {
                pass.integrity.stopped_early = true;
                let until = pass
                    .integrity
                    .last_log_time
                    .map_or_else(|| "no message".to_owned(), secs);
                pass.integrity.defect(
                    path,
                    format!(
                        "reading stopped: {error}; {} message(s) were recovered, the last at log time {until}",
                        pass.integrity.messages
                    ),
                    "the recording was cut short (crash, full disk, copy in progress); the recovered part is checked; `mcap recover` can rewrite it with a summary",
                );
                break;
            }
        }
    }
    if !ended && !pass.integrity.stopped_early {
        pass.integrity.stopped_early = true;
        pass.integrity.defect(
            path,
            format!(
                "the file ends without a footer; {} message(s) were recovered",
                pass.integrity.messages
            ),
            "the recording was cut short; the recovered part is checked",
        );
    }
    if pass.lost_in_bad_chunks > 0 {
        pass.integrity.stopped_early = true;
    }
    compare_with_summary(&mut pass, summary);
    pass.integrity
}

/// Reads only the chunks whose time range holds one of `times`, seeking to each through the
/// summary's chunk index: a few sampled frames of a long recording cost a few chunks, not the
/// file. The summary's channels are already in `pass`.
fn read_indexed(pass: &mut Pass<'_, '_>, chunks: &[ChunkSpan], times: &[i64]) {
    let hint = "the file is corrupt; re-record or re-copy it";
    let mut file = match crate::files::open_regular(pass.path) {
        Ok(file) => file,
        Err(error) => {
            pass.integrity
                .defect(pass.path, format!("cannot open: {error}"), hint);
            return;
        }
    };
    let file_len = file.metadata().map_or(0, |meta| meta.len());
    for chunk in chunks {
        let (first, last) = chunk.times;
        if !holds_any(times, first, last)
            || pass
                .window
                .is_some_and(|window| !window.overlaps(first, last))
        {
            continue;
        }
        let fits = chunk.length > 9 && chunk.offset.saturating_add(chunk.length) <= file_len;
        let mut record = vec![0_u8; if fits { chunk.length as usize } else { 0 }];
        let read = fits
            && file.seek(SeekFrom::Start(chunk.offset)).is_ok()
            && file.read_exact(&mut record).is_ok();
        let parsed = record
            .split_first()
            .filter(|(opcode, _)| read && **opcode == op::CHUNK)
            .and_then(|(_, rest)| rest.get(8..))
            .map(|body| parse_record(op::CHUNK, body));
        match parsed {
            Some(Ok(Record::Chunk { header, data })) => pass.chunk(&header, &data),
            _ => pass.integrity.defect(
                pass.path,
                format!(
                    "the summary indexes a chunk at byte {} ({} bytes) that cannot be read there",
                    chunk.offset, chunk.length
                ),
                hint,
            ),
        }
    }
}

/// Summary vs content, like `mcap doctor`: chunk count and per-channel message counts.
fn compare_with_summary(pass: &mut Pass<'_, '_>, summary: Option<&McapSummary>) {
    let Some(summary) = summary else {
        return;
    };
    if pass.integrity.stopped_early || pass.window.is_some() {
        return;
    }
    if summary.chunk_indexes > 0 && summary.chunk_indexes != pass.chunks as usize {
        pass.integrity.defect(
            pass.path,
            format!(
                "the summary indexes {} chunk(s) but the data section holds {}",
                summary.chunk_indexes, pass.chunks
            ),
            "the summary is stale; `mcap recover` rebuilds it",
        );
    }
    let Some(statistics) = &summary.statistics else {
        return;
    };
    let counted: u64 = pass.counts.values().sum();
    if statistics.message_count != counted {
        pass.integrity.defect(
            pass.path,
            format!(
                "the summary's Statistics record counts {} message(s) but the data section holds {counted}",
                statistics.message_count
            ),
            "the summary is stale; `mcap recover` rebuilds it",
        );
    }
    for (channel, declared) in &statistics.channel_message_counts {
        let found = pass.counts.get(channel).copied().unwrap_or(0);
        if *declared != found {
            let topic = summary
                .channels
                .get(channel)
                .map_or_else(|| format!("channel {channel}"), |c| c.topic.clone());
            pass.integrity.defect(
                pass.path,
                format!(
                    "the summary counts {declared} message(s) on {topic} but the data section holds {found}"
                ),
                "the summary is stale; `mcap recover` rebuilds it",
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use std::io::Write as _;
    use std::path::PathBuf;

    use super::*;

    /// Every MCAP fixture, and with `ROBOQC_REAL_DATA_DIR` every real MCAP.
    fn mcap_files() -> Vec<PathBuf> {
        let mut pending = vec![Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")];
        pending.extend(std::env::var_os("ROBOQC_REAL_DATA_DIR").map(PathBuf::from));
        let mut files = Vec::new();
        while let Some(dir) = pending.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    pending.push(path);
                } else if path.extension().is_some_and(|ext| ext == "mcap") {
                    files.push(path);
                }
            }
        }
        files.sort();
        files
    }

    /// One of three damages per byte (`EVERY` = 1: all three); cuts at every length of the
    /// last `CUT_TAIL` bytes and `CUT_SPREAD` more over the file. Run once with 1, 8192 and
    /// 2000 over the 11 fixtures and the 17 real MCAPs of `shared/data/real`: 688 020 damaged
    /// copies, 86 024 summaries still read, none panicked.
    const EVERY: usize = 3;
    const CUT_TAIL: usize = 1024;
    const CUT_SPREAD: usize = 300;

    /// The summary reader meets every byte of each MCAP's header (64 bytes), summary section
    /// and footer damaged (flipped, zeroed or made an attachment opcode, in turn), and cuts at
    /// every length near the end: it returns, it never panics, and it never allocates what the
    /// file cannot hold (that would abort the test).
    #[test]
    fn summary_reader_survives_every_flip_and_cut() {
        let (mut runs, mut read, mut missing) = (0_usize, 0_usize, 0_usize);
        let mut outcome = |result: Result<McapSummary, String>| {
            runs += 1;
            match result {
                Ok(summary) if summary.missing.is_none() => read += 1,
                Ok(_) => missing += 1,
                Err(_) => {}
            }
        };
        let files = mcap_files();
        for source in &files {
            let bytes = std::fs::read(source).unwrap();
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("copy.mcap");
            std::fs::write(&path, &bytes).unwrap();
            let len = bytes.len();
            let summary_start = bytes
                .get(len.saturating_sub(FOOTER_LEN as usize) + 9..)
                .and_then(|field| field.get(..8))
                .map_or(0, |field| {
                    u64::from_le_bytes(field.try_into().unwrap()) as usize
                })
                .min(len);
            let mut file = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
            let offsets = (0..len.min(64)).chain(summary_start.saturating_sub(16).max(64)..len);
            for at in offsets {
                let values = [bytes[at] ^ 0xFF, 0x00, op::ATTACHMENT];
                for value in values.into_iter().skip(at % EVERY).step_by(EVERY) {
                    file.seek(SeekFrom::Start(at as u64)).unwrap();
                    file.write_all(&[value]).unwrap();
                    outcome(read_summary(&path));
                }
                file.seek(SeekFrom::Start(at as u64)).unwrap();
                file.write_all(&bytes[at..=at]).unwrap();
            }
            let mut cuts: Vec<usize> = (len.saturating_sub(CUT_TAIL)..len)
                .chain((0..len).step_by(len / CUT_SPREAD + 1))
                .collect();
            cuts.sort_unstable();
            cuts.dedup();
            for &cut in cuts.iter().rev() {
                file.set_len(cut as u64).unwrap();
                outcome(read_summary(&path));
            }
        }
        eprintln!(
            "{} MCAP files, {runs} damaged copies: {read} summaries read, {missing} reported missing or damaged, {} not MCAP",
            files.len(),
            runs - read - missing
        );
        assert!(read > 0 && missing > 0);
    }

    #[test]
    fn length_prefixes_past_the_record_are_refused_before_parsing() {
        // From fuzzing: a Schema whose name length says 3.5 GB made binrw reserve it.
        let mut schema = 1_u16.to_le_bytes().to_vec();
        schema.extend(0xD5FF_FFF0_u32.to_le_bytes());
        schema.extend(b"sensor_msgs/msg/JointState");
        assert!(check_lengths(op::SCHEMA, &schema).is_err());
        assert!(parse_record(op::SCHEMA, &schema).is_err());
        // A well-formed one passes.
        let mut schema = 1_u16.to_le_bytes().to_vec();
        for field in [&b"pkg/T"[..], b"ros2msg", b"int32 x"] {
            schema.extend((field.len() as u32).to_le_bytes());
            schema.extend(field);
        }
        assert!(check_lengths(op::SCHEMA, &schema).is_ok());
        assert!(parse_record(op::SCHEMA, &schema).is_ok());
        // A channel whose metadata map holds a string longer than the map.
        let mut channel = [1_u16.to_le_bytes(), 1_u16.to_le_bytes()].concat();
        for field in [&b"/t"[..], b"cdr"] {
            channel.extend((field.len() as u32).to_le_bytes());
            channel.extend(field);
        }
        channel.extend(8_u32.to_le_bytes());
        channel.extend(u32::MAX.to_le_bytes());
        channel.extend(0_u32.to_le_bytes());
        assert!(check_lengths(op::CHANNEL, &channel).is_err());
    }

    #[test]
    fn summary_of_an_intact_file_is_read() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/lz4.mcap");
        let summary = read_summary(&path).unwrap();
        assert!(summary.missing.is_none(), "{:?}", summary.missing);
        assert_eq!(summary.profile, "ros2");
        assert_eq!(summary.statistics.map(|s| s.message_count), Some(46));
        assert_eq!(summary.chunk_indexes, summary.chunks.len());
        assert!(summary.chunk_indexes > 1);
        assert!(
            summary
                .channels
                .values()
                .any(|c| c.msg_type == "sensor_msgs/msg/JointState" && !c.definition.is_empty())
        );
    }
}
