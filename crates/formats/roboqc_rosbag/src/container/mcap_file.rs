//! MCAP files (bare, or the storage of a rosbag2 folder), read with the `mcap` crate's sans-io
//! [`LinearReader`] from a buffered file: one pass, one chunk in memory at a time.
//!
//! Structural checks, after `mcap doctor`: the chunk CRCs (a chunk that fails is skipped, its
//! messages counted as lost), the data- and summary-section CRCs, the chunk count and the
//! per-channel message counts of the summary's Statistics record against what the data section
//! holds, and a file that ends early (a crashed recorder): everything before the break is
//! delivered, and the break is reported with how much was recovered and until when.

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::{Record, Statistics};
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
    File::open(path)
        .and_then(|mut file| file.read_exact(&mut magic))
        .is_ok()
        && &magic == MAGIC
}

#[expect(
    clippy::too_many_lines,
    reason = "one linear walk: header, footer, summary CRC, summary records"
)]
/// Reads the header and the summary section. Errors only when the file cannot be read or is
/// not MCAP; a missing or damaged summary is [`McapSummary::missing`].
pub fn read_summary(path: &Path) -> Result<McapSummary, String> {
    let mut file = File::open(path).map_err(|error| error.to_string())?;
    let len = file.metadata().map_err(|error| error.to_string())?.len();
    let mut start = [0_u8; 8 + 9];
    file.read_exact(&mut start)
        .map_err(|_| format!("the file is {len} bytes, too short for an MCAP header"))?;
    if start.get(..8) != Some(&MAGIC[..]) {
        return Err("the file does not start with the MCAP magic".to_owned());
    }
    let mut summary = McapSummary::default();
    let header_len = start
        .get(9..17)
        .and_then(|bytes| bytes.try_into().ok())
        .map_or(0, u64::from_le_bytes);
    if start.get(8) == Some(&mcap::records::op::HEADER) && header_len < 1 << 20 {
        let mut body = vec![0_u8; header_len as usize];
        if file.read_exact(&mut body).is_ok()
            && let Ok(Record::Header(header)) = mcap::parse_record(mcap::records::op::HEADER, &body)
        {
            summary.profile = header.profile;
            summary.library = header.library;
        }
    }
    if len < 8 + FOOTER_LEN + 8 {
        summary.missing = Some("the file is too short to hold a footer".to_owned());
        return Ok(summary);
    }
    let mut tail = [0_u8; FOOTER_LEN as usize];
    file.seek(SeekFrom::Start(len - FOOTER_LEN))
        .and_then(|_| file.read_exact(&mut tail))
        .map_err(|error| error.to_string())?;
    let footer_record = tail.get(..29).unwrap_or_default();
    if tail.get(29..) != Some(&MAGIC[..])
        || footer_record.first() != Some(&mcap::records::op::FOOTER)
    {
        summary.missing = Some(
            "the file does not end with a footer and the closing magic: it was cut short or its recorder did not close it"
                .to_owned(),
        );
        return Ok(summary);
    }
    let field = |at: usize| {
        footer_record
            .get(at..at + 8)
            .and_then(|bytes| bytes.try_into().ok())
            .map_or(0, u64::from_le_bytes)
    };
    let summary_start = field(9);
    let summary_crc = footer_record
        .get(25..29)
        .and_then(|bytes| bytes.try_into().ok())
        .map_or(0, u32::from_le_bytes);
    let footer_start = len - FOOTER_LEN;
    if summary_start == 0 {
        summary.missing = Some("the footer says the file has no summary section".to_owned());
        return Ok(summary);
    }
    if summary_start < 8 || summary_start > footer_start {
        summary.missing = Some(format!(
            "the footer's summary start {summary_start} is outside the file ({len} bytes)"
        ));
        return Ok(summary);
    }
    let mut section = vec![0_u8; (footer_start - summary_start) as usize];
    file.seek(SeekFrom::Start(summary_start))
        .and_then(|_| file.read_exact(&mut section))
        .map_err(|error| error.to_string())?;
    if summary_crc != 0 {
        let mut hasher = crc32fast::Hasher::new();
        hasher.update(&section);
        hasher.update(footer_record.get(..25).unwrap_or_default());
        let calculated = hasher.finalize();
        if calculated != summary_crc {
            summary.missing = Some(format!(
                "the summary section fails its CRC (stored {summary_crc:08x}, computed {calculated:08x})"
            ));
            return Ok(summary);
        }
    }
    let mut schemas: HashMap<u16, (String, String, String)> = HashMap::new();
    let mut channels = Vec::new();
    for record in mcap::read::LinearReader::sans_magic(&section) {
        match record {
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
                summary.missing = Some(format!("the summary section does not parse: {error}"));
                break;
            }
        }
    }
    for channel in channels {
        let connection = connection(&channel, schemas.get(&channel.schema_id));
        summary.channels.insert(channel.id, connection);
    }
    Ok(summary)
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
                    if opcode != mcap::records::op::MESSAGE
                        && let Ok(record) = mcap::parse_record(opcode, body)
                    {
                        let _ = self.record(record);
                    }
                });
                return;
            }
        }
        let mut problems = Vec::new();
        let complete = for_each_record(&records, |opcode, body| {
            match mcap::parse_record(opcode, body) {
                Ok(record) => {
                    if let Err(message) = self.record(record) {
                        problems.push(message);
                    }
                }
                Err(error) => problems.push(format!(
                    "a record with opcode {opcode:#04x} in chunk {} does not parse: {error}",
                    self.chunks
                )),
            }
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
        if opcode == mcap::records::op::MESSAGE {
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
    let file = match File::open(path) {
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
                if opcode == mcap::records::op::FOOTER {
                    ended = true;
                }
                match mcap::parse_record(opcode, data) {
                    Ok(record) => {
                        if let Err(message) = pass.record(record) {
                            pass.integrity.defect(
                                path,
                                message,
                                "the file is corrupt; re-record or re-copy it",
                            );
                        }
                    }
                    Err(error) => pass.integrity.defect(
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
    let mut file = match File::open(pass.path) {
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
            .filter(|(opcode, _)| read && **opcode == mcap::records::op::CHUNK)
            .and_then(|(_, rest)| rest.get(8..))
            .map(|body| mcap::parse_record(mcap::records::op::CHUNK, body));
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
