//! ROS 1 `.bag` files (format 2.0): uncompressed, lz4 and bz2 chunks.
//!
//! Why not the `rosbag` crate (0.6.3, the only ROS 1 reader on crates.io): it memory-maps the
//! file and slices `data[start..index_pos]` with the header's `index_pos`, which panics on
//! exactly the bags a quality checker must survive: a recording that crashed before writing its
//! index (`index_pos` 0) or a truncated copy (`index_pos` past the end); it also unwraps and
//! needs the C lz4 and bzip2 libraries. The record format is small (a `uint32` header length,
//! `name=value` fields, a `uint32` data length), so it is parsed here with bounds checks
//! everywhere, streaming from a buffered file one chunk at a time.
//!
//! Structural checks: records that run past the end of the file (truncation; everything
//! before is delivered), chunks that do not decompress to their declared size, and the index
//! section's per-connection counts (chunk info records) and the bag header's chunk and
//! connection counts against what the chunks hold.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use crate::bag::{Connection, Integrity, Visit, Window, holds_any, secs};

/// First line of every ROS 1 bag of format 2.0.
pub const MAGIC: &[u8; 13] = b"#ROSBAG V2.0\n";

const OP_MESSAGE: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// A record header's fields.
#[derive(Debug, Default)]
struct Fields<'a> {
    fields: Vec<(&'a [u8], &'a [u8])>,
}

impl<'a> Fields<'a> {
    fn parse(mut bytes: &'a [u8]) -> Option<Self> {
        let mut fields = Vec::new();
        while !bytes.is_empty() {
            let len = u32_at(bytes, 0)? as usize;
            let field = bytes.get(4..4usize.checked_add(len)?)?;
            let equals = field.iter().position(|&byte| byte == b'=')?;
            fields.push((field.get(..equals)?, field.get(equals + 1..)?));
            bytes = bytes.get(4 + len..)?;
        }
        Some(Self { fields })
    }

    fn get(&self, name: &str) -> Option<&'a [u8]> {
        self.fields
            .iter()
            .find(|(key, _)| *key == name.as_bytes())
            .map(|(_, value)| *value)
    }

    fn op(&self) -> Option<u8> {
        self.get("op").and_then(|value| value.first().copied())
    }

    fn u32(&self, name: &str) -> Option<u32> {
        self.get(name).and_then(|value| u32_at(value, 0))
    }

    fn u64(&self, name: &str) -> Option<u64> {
        self.get(name)
            .and_then(|value| value.get(..8))
            .and_then(|bytes| bytes.try_into().ok())
            .map(u64::from_le_bytes)
    }

    /// A ROS 1 `time` field (two `uint32`) in nanoseconds.
    fn time(&self, name: &str) -> Option<i64> {
        let value = self.get(name)?;
        Some(i64::from(u32_at(value, 0)?) * 1_000_000_000 + i64::from(u32_at(value, 4)?))
    }

    fn text(&self, name: &str) -> String {
        self.get(name)
            .map(|value| String::from_utf8_lossy(value).into_owned())
            .unwrap_or_default()
    }
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    bytes
        .get(at..at.checked_add(4)?)
        .and_then(|slice| slice.try_into().ok())
        .map(u32::from_le_bytes)
}

/// The bag header and index section, read without the chunks.
#[derive(Debug, Clone, Default)]
pub struct Ros1Index {
    /// Connections by id (from the index section).
    pub connections: BTreeMap<u32, Connection>,
    /// Messages per connection, summed over the chunk info records.
    pub counts: BTreeMap<u32, u64>,
    /// Chunk count in the bag header.
    pub chunk_count: u32,
    /// Connection count in the bag header.
    pub conn_count: u32,
    /// Chunk info records found.
    pub chunk_infos: u32,
    /// Earliest and latest message time from the chunk infos.
    pub time_range: Option<(i64, i64)>,
    /// Each chunk's first and last message time, by the chunk record's byte offset (chunk info
    /// `chunk_pos`), so that a pass wanting some times only can skip the other chunks.
    pub chunk_times: BTreeMap<u64, (i64, i64)>,
    /// Why the index cannot be used (a crashed recording has none), if so.
    pub missing: Option<String>,
}

/// Whether the file starts with the ROS 1 bag magic.
pub fn has_magic(path: &Path) -> bool {
    let mut magic = [0_u8; 13];
    crate::files::open_regular(path)
        .and_then(|mut file| file.read_exact(&mut magic))
        .is_ok()
        && &magic == MAGIC
}

/// A record's header and data bytes.
type RawRecord = (Vec<u8>, Vec<u8>);

/// Reads one record (header and data) from `input`; `None` at a clean end of file,
/// `Err` for a record cut short or larger than the `limit` bytes left.
fn next_record(input: &mut impl Read, limit: u64) -> Result<Option<RawRecord>, String> {
    let mut len = [0_u8; 4];
    match read_full(input, &mut len) {
        0 => return Ok(None),
        4 => {}
        n => {
            return Err(format!(
                "the file ends {n} byte(s) into a record header length"
            ));
        }
    }
    let header_len = u64::from(u32::from_le_bytes(len));
    if header_len > limit {
        return Err(format!(
            "a record header of {header_len} bytes runs past the end of the file"
        ));
    }
    let mut header = vec![0_u8; header_len as usize];
    if read_full(input, &mut header) != header.len() {
        return Err("the file ends inside a record header".to_owned());
    }
    if read_full(input, &mut len) != 4 {
        return Err("the file ends before a record's data length".to_owned());
    }
    let data_len = u64::from(u32::from_le_bytes(len));
    if data_len > limit.saturating_sub(header_len) {
        return Err(format!(
            "a record's {data_len} data bytes run past the end of the file"
        ));
    }
    let mut data = vec![0_u8; data_len as usize];
    let got = read_full(input, &mut data);
    if got != data.len() {
        return Err(format!(
            "the file ends {got} of {data_len} bytes into a record's data"
        ));
    }
    Ok(Some((header, data)))
}

fn read_full(input: &mut impl Read, buf: &mut [u8]) -> usize {
    let mut filled = 0;
    while filled < buf.len() {
        match input.read(buf.get_mut(filled..).unwrap_or_default()) {
            Ok(0) | Err(_) => break,
            Ok(n) => filled += n,
        }
    }
    filled
}

fn connection_of(header: &Fields<'_>, data: &[u8]) -> Option<(u32, Connection)> {
    let id = header.u32("conn")?;
    let fields = Fields::parse(data)?;
    let topic = match fields.text("topic") {
        topic if topic.is_empty() => header.text("topic"),
        topic => topic,
    };
    Some((
        id,
        Connection {
            topic,
            msg_type: fields.text("type"),
            encoding: "ros1".to_owned(),
            schema_encoding: "ros1msg".to_owned(),
            definition: fields.text("message_definition"),
        },
    ))
}

/// Reads the bag header and, when it points at one, the index section.
pub fn read_index(path: &Path) -> Result<Ros1Index, String> {
    let mut file = crate::files::open_regular(path).map_err(|error| error.to_string())?;
    let len = file.metadata().map_err(|error| error.to_string())?.len();
    let mut magic = [0_u8; 13];
    if read_full(&mut file, &mut magic) != 13 || &magic != MAGIC {
        return Err("the file does not start with `#ROSBAG V2.0`".to_owned());
    }
    let mut input = BufReader::new(file);
    let (header, _) = next_record(&mut input, len)?
        .ok_or_else(|| "the file ends before the bag header".to_owned())?;
    let fields = Fields::parse(&header).ok_or("the bag header does not parse")?;
    if fields.op() != Some(OP_BAG_HEADER) {
        return Err("the first record is not a bag header".to_owned());
    }
    let mut index = Ros1Index {
        chunk_count: fields.u32("chunk_count").unwrap_or(0),
        conn_count: fields.u32("conn_count").unwrap_or(0),
        ..Ros1Index::default()
    };
    let index_pos = fields.u64("index_pos").unwrap_or(0);
    if index_pos == 0 {
        index.missing = Some(
            "the bag header's index position is 0: the recording was not closed (crashed or still running)"
                .to_owned(),
        );
        return Ok(index);
    }
    if index_pos > len {
        index.missing = Some(format!(
            "the bag header puts the index at byte {index_pos}, past the end of the file ({len} bytes): the file is truncated"
        ));
        return Ok(index);
    }
    let mut file = input.into_inner();
    file.seek(SeekFrom::Start(index_pos))
        .map_err(|error| error.to_string())?;
    let mut input = BufReader::new(file);
    let mut limit = len - index_pos;
    loop {
        match next_record(&mut input, limit) {
            Ok(Some((header, data))) => {
                limit = limit.saturating_sub(8 + header.len() as u64 + data.len() as u64);
                let Some(fields) = Fields::parse(&header) else {
                    index.missing = Some("a record of the index section does not parse".to_owned());
                    break;
                };
                match fields.op() {
                    Some(OP_CONNECTION) => {
                        if let Some((id, connection)) = connection_of(&fields, &data) {
                            index.connections.insert(id, connection);
                        }
                    }
                    Some(OP_CHUNK_INFO) => {
                        index.chunk_infos += 1;
                        if let (Some(start), Some(end)) =
                            (fields.time("start_time"), fields.time("end_time"))
                        {
                            if let Some(position) = fields.u64("chunk_pos") {
                                index.chunk_times.insert(position, (start, end));
                            }
                            index.time_range =
                                Some(index.time_range.map_or((start, end), |(first, last)| {
                                    (first.min(start), last.max(end))
                                }));
                        }
                        for pair in data.chunks_exact(8) {
                            if let (Some(conn), Some(count)) = (u32_at(pair, 0), u32_at(pair, 4)) {
                                *index.counts.entry(conn).or_default() += u64::from(count);
                            }
                        }
                    }
                    _ => {}
                }
            }
            Ok(None) => break,
            Err(message) => {
                index.missing = Some(format!("the index section is damaged: {message}"));
                break;
            }
        }
    }
    Ok(index)
}

/// Per-pass state.
struct Pass<'p, 'v> {
    path: &'p Path,
    window: Option<Window>,
    visit: &'p mut Visit<'v>,
    connections: BTreeMap<u32, Connection>,
    counts: BTreeMap<u32, u64>,
    chunks: u32,
    integrity: Integrity,
}

impl Pass<'_, '_> {
    /// Handles a message or connection record (inside a chunk or, for unchunked writers, not).
    fn record(&mut self, fields: &Fields<'_>, data: &[u8]) {
        match fields.op() {
            Some(OP_CONNECTION) => {
                if let Some((id, connection)) = connection_of(fields, data) {
                    self.connections.insert(id, connection);
                }
            }
            Some(OP_MESSAGE) => {
                let (Some(conn), Some(time)) = (fields.u32("conn"), fields.time("time")) else {
                    self.integrity.defect(
                        self.path,
                        "a message record lacks its `conn` or `time` field".to_owned(),
                        "the bag is corrupt",
                    );
                    return;
                };
                *self.counts.entry(conn).or_default() += 1;
                if self.window.is_some_and(|window| !window.contains(time)) {
                    return;
                }
                match self.connections.get(&conn) {
                    Some(connection) => {
                        (self.visit)(connection, time, data);
                        self.integrity.delivered(time);
                    }
                    None => self.integrity.defect(
                        self.path,
                        format!(
                            "a message at {} refers to connection {conn}, which no connection record defines",
                            secs(time)
                        ),
                        "the bag is corrupt",
                    ),
                }
            }
            _ => {}
        }
    }

    fn chunk(&mut self, fields: &Fields<'_>, data: &[u8]) -> Result<(), String> {
        self.chunks += 1;
        let compression = fields.text("compression");
        let size = fields.u32("size").unwrap_or(0) as usize;
        let decompressed;
        let records: &[u8] = match compression.as_str() {
            "none" => data,
            "lz4" | "bz2" => {
                // The declared size is only a hint: a corrupt header must not reserve gigabytes.
                let mut out = Vec::with_capacity(size.min(data.len().saturating_mul(16)));
                let limit = size as u64 + 1;
                let result = if compression == "lz4" {
                    lz4::Decoder::new(data)
                        .and_then(|decoder| decoder.take(limit).read_to_end(&mut out))
                } else {
                    bzip2::read::BzDecoder::new(data)
                        .take(limit)
                        .read_to_end(&mut out)
                };
                if let Err(error) = result {
                    return Err(format!(
                        "chunk {} ({compression}) does not decompress: {error}",
                        self.chunks
                    ));
                }
                decompressed = out;
                &decompressed
            }
            other => {
                return Err(format!(
                    "chunk {} uses compression `{other}`, which ROS 1 does not define",
                    self.chunks
                ));
            }
        };
        if records.len() != size {
            self.integrity.defect(
                self.path,
                format!(
                    "chunk {} holds {} bytes but its header declares {size}",
                    self.chunks,
                    records.len()
                ),
                "the bag is corrupt; re-copy it",
            );
        }
        let mut rest = records;
        while !rest.is_empty() {
            let parsed = (|| {
                let header_len = u32_at(rest, 0)? as usize;
                let header = rest.get(4..4usize.checked_add(header_len)?)?;
                let data_len = u32_at(rest, 4 + header_len)? as usize;
                let start = 8 + header_len;
                let data = rest.get(start..start.checked_add(data_len)?)?;
                Some((header, data, start + data_len))
            })();
            let Some((header, data, used)) = parsed else {
                self.integrity.defect(
                    self.path,
                    format!(
                        "chunk {} ends inside a record; the records before it were read",
                        self.chunks
                    ),
                    "the bag is corrupt; re-copy it",
                );
                break;
            };
            match Fields::parse(header) {
                Some(fields) => self.record(&fields, data),
                None => self.integrity.defect(
                    self.path,
                    format!("a record header in chunk {} does not parse", self.chunks),
                    "the bag is corrupt",
                ),
            }
            rest = rest.get(used..).unwrap_or_default();
        }
        Ok(())
    }
}

/// Reads every message of `path` (inside `window`, if given) into `visit`, from the start of
/// the file to its end, so that a bag without an index (a crashed recording) is still read. With
/// `times` (sorted log times) and an index, only the chunks the index says hold one are read.
pub fn read_some(
    path: &Path,
    index: Option<&Ros1Index>,
    window: Option<Window>,
    times: Option<&[i64]>,
    visit: &mut Visit<'_>,
) -> Integrity {
    let mut pass = Pass {
        path,
        window,
        visit,
        // Connections normally precede their messages inside each chunk; the index section's
        // copies cover writers that put them elsewhere.
        connections: index
            .map(|index| index.connections.clone())
            .unwrap_or_default(),
        counts: BTreeMap::new(),
        chunks: 0,
        integrity: Integrity::default(),
    };
    let opened =
        crate::files::open_regular(path).and_then(|file| Ok((file.metadata()?.len(), file)));
    let (len, file) = match opened {
        Ok(opened) => opened,
        Err(error) => {
            pass.integrity
                .defect(path, format!("cannot open: {error}"), "check the path");
            pass.integrity.stopped_early = true;
            return pass.integrity;
        }
    };
    if let (Some(times), Some(index)) = (times, index)
        && index.missing.is_none()
        && !index.chunk_times.is_empty()
    {
        read_indexed(&mut pass, file, len, index, times);
        return pass.integrity;
    }
    let mut input = BufReader::with_capacity(1 << 20, file);
    let mut magic = [0_u8; 13];
    if read_full(&mut input, &mut magic) != 13 || &magic != MAGIC {
        pass.integrity.defect(
            path,
            "the file does not start with `#ROSBAG V2.0`".to_owned(),
            "only ROS 1 bag format 2.0 is read",
        );
        pass.integrity.stopped_early = true;
        return pass.integrity;
    }
    let mut left = len - 13;
    loop {
        match next_record(&mut input, left) {
            Ok(Some((header, data))) => {
                left = left.saturating_sub(8 + header.len() as u64 + data.len() as u64);
                let Some(fields) = Fields::parse(&header) else {
                    pass.integrity.stopped_early = true;
                    pass.integrity.defect(
                        path,
                        format!(
                            "a record header at byte {} does not parse; {} message(s) were read before it",
                            len - left,
                            pass.integrity.messages
                        ),
                        "the bag is corrupt; the part before the damage is checked",
                    );
                    break;
                };
                match fields.op() {
                    Some(OP_CHUNK) => {
                        if let Err(message) = pass.chunk(&fields, &data) {
                            pass.integrity
                                .defect(path, message, "the bag is corrupt; re-copy it");
                        }
                    }
                    Some(OP_MESSAGE | OP_CONNECTION) => pass.record(&fields, &data),
                    Some(OP_BAG_HEADER | OP_INDEX | OP_CHUNK_INFO) => {}
                    other => pass.integrity.defect(
                        path,
                        format!("a record has unknown op {other:?}"),
                        "the bag is corrupt or not format 2.0",
                    ),
                }
            }
            Ok(None) => break,
            Err(message) => {
                pass.integrity.stopped_early = true;
                let until = pass
                    .integrity
                    .last_log_time
                    .map_or_else(|| "no message".to_owned(), secs);
                pass.integrity.defect(
                    path,
                    format!(
                        "reading stopped: {message}; {} message(s) were recovered, the last at {until}",
                        pass.integrity.messages
                    ),
                    "the recording was cut short (crash, full disk, copy in progress); the recovered part is checked; `rosbag reindex` can repair the index",
                );
                break;
            }
        }
    }
    compare_with_index(&mut pass, index);
    pass.integrity
}

/// Reads only the chunks whose time range (from the index's chunk infos) holds one of `times`,
/// seeking to each: a few sampled frames of a long recording cost a few chunks, not the file.
fn read_indexed(
    pass: &mut Pass<'_, '_>,
    mut file: File,
    len: u64,
    index: &Ros1Index,
    times: &[i64],
) {
    for (&position, &(first, last)) in &index.chunk_times {
        if !holds_any(times, first, last)
            || pass
                .window
                .is_some_and(|window| !window.overlaps(first, last))
        {
            continue;
        }
        let record = file
            .seek(SeekFrom::Start(position))
            .map_err(|error| error.to_string())
            .and_then(|_| next_record(&mut file, len.saturating_sub(position)));
        let chunk = match &record {
            Ok(Some((header, data))) => Fields::parse(header)
                .filter(|fields| fields.op() == Some(OP_CHUNK))
                .map(|fields| (fields, data)),
            _ => None,
        };
        match chunk {
            Some((fields, data)) => {
                if let Err(message) = pass.chunk(&fields, data) {
                    pass.integrity
                        .defect(pass.path, message, "the bag is corrupt; re-copy it");
                }
            }
            None => pass.integrity.defect(
                pass.path,
                format!("the index puts a chunk at byte {position}, but none can be read there"),
                "the index is stale or the bag is corrupt; `rosbag reindex` rebuilds the index",
            ),
        }
    }
}

fn compare_with_index(pass: &mut Pass<'_, '_>, index: Option<&Ros1Index>) {
    let Some(index) = index else {
        return;
    };
    if let Some(missing) = &index.missing {
        pass.integrity.defect(
            pass.path,
            missing.clone(),
            "`rosbag reindex` rebuilds the index of a bag whose recorder crashed",
        );
        return;
    }
    if pass.integrity.stopped_early || pass.window.is_some() {
        return;
    }
    if index.conn_count as usize != index.connections.len() {
        pass.integrity.defect(
            pass.path,
            format!(
                "the bag header declares {} connection(s) but the index section holds {}",
                index.conn_count,
                index.connections.len()
            ),
            "the index is stale; `rosbag reindex` rebuilds it",
        );
    }
    if index.chunk_count != pass.chunks {
        pass.integrity.defect(
            pass.path,
            format!(
                "the bag header declares {} chunk(s) but the file holds {}",
                index.chunk_count, pass.chunks
            ),
            "the index is stale; `rosbag reindex` rebuilds it",
        );
    }
    for (conn, declared) in &index.counts {
        let found = pass.counts.get(conn).copied().unwrap_or(0);
        if *declared != found {
            let topic = index
                .connections
                .get(conn)
                .map_or_else(|| format!("connection {conn}"), |c| c.topic.clone());
            pass.integrity.defect(
                pass.path,
                format!(
                    "the index counts {declared} message(s) on {topic} but the chunks hold {found}"
                ),
                "the index is stale; `rosbag reindex` rebuilds it",
            );
        }
    }
}
