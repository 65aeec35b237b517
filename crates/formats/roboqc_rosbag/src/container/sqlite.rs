//! rosbag2 SQLite storage (`.db3`): the `topics` and `messages` tables, and since Iron the
//! `message_definitions` table. Read with `rusqlite` (bundled SQLite), rows streamed in timestamp
//! order (rosbag2 indexes `messages.timestamp`).
//!
//! A bag is the user's data and is never written. rosbag2 records in WAL mode, and SQLite opens a
//! WAL database, even with `SQLITE_OPEN_READ_ONLY`, by creating `-shm` and `-wal` files beside
//! it (and writes the `-shm` on every open). So every `.db3` is opened through a `file:` URI with
//! `mode=ro&immutable=1`: no lock, no journal, no side file. The price: a `-wal` left by a
//! recorder that crashed before checkpointing is not read (SQLite would have to write to read
//! it); such a file is reported, with how to fold it in.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use rusqlite::{Connection as Db, OpenFlags};

use crate::bag::{Connection, Integrity, Visit, Window, secs};

/// The topics of a `.db3` and their message counts.
#[derive(Debug, Clone, Default)]
pub struct Db3Topics {
    /// Topics by row id.
    pub topics: BTreeMap<i64, Connection>,
    /// Messages per topic id.
    pub counts: BTreeMap<i64, u64>,
}

fn open(path: &Path) -> Result<Db, String> {
    crate::files::open_regular(path).map_err(|error| error.to_string())?;
    Db::open_with_flags(
        read_only_uri(path),
        OpenFlags::SQLITE_OPEN_READ_ONLY
            | OpenFlags::SQLITE_OPEN_URI
            | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|error| error.to_string())
}

/// `file:/abs/path?mode=ro&immutable=1`, the path made absolute and every byte that is not
/// unreserved in a URI percent-encoded: SQLite ends the path at `?` or `#` and decodes `%XX`, so
/// a bag in `runs/50%/take#2?` would otherwise open another file or none.
fn read_only_uri(path: &Path) -> String {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut uri = String::from("file:");
    for &byte in path_bytes(&absolute).iter() {
        if byte.is_ascii_alphanumeric() || matches!(byte, b'/' | b'-' | b'.' | b'_' | b'~') {
            uri.push(char::from(byte));
        } else {
            let _ = write!(uri, "%{byte:02X}");
        }
    }
    uri.push_str("?mode=ro&immutable=1");
    uri
}

#[cfg(unix)]
fn path_bytes(path: &Path) -> std::borrow::Cow<'_, [u8]> {
    use std::os::unix::ffi::OsStrExt as _;
    std::borrow::Cow::Borrowed(path.as_os_str().as_bytes())
}

#[cfg(not(unix))]
fn path_bytes(path: &Path) -> std::borrow::Cow<'_, [u8]> {
    // SQLite takes UTF-8 URIs; Windows separators become `/`.
    std::borrow::Cow::Owned(path.to_string_lossy().replace('\\', "/").into_bytes())
}

/// The size of the `-wal` file beside `path`, when one holds transactions: an immutable open
/// does not see them.
fn unread_wal(path: &Path) -> Option<u64> {
    let mut wal = path.as_os_str().to_owned();
    wal.push("-wal");
    std::fs::metadata(wal)
        .ok()
        .map(|meta| meta.len())
        .filter(|&len| len > 0)
}

/// Lists the topics (with the embedded definitions when the file has them).
pub fn read_topics(path: &Path) -> Result<Db3Topics, String> {
    let db = open(path)?;
    let mut definitions: BTreeMap<String, (String, String)> = BTreeMap::new();
    let has_definitions: bool = db
        .query_row(
            "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'message_definitions'",
            [],
            |row| row.get::<_, i64>(0),
        )
        .map_err(|error| error.to_string())?
        > 0;
    if has_definitions {
        let mut statement = db
            .prepare(
                "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions",
            )
            .map_err(|error| error.to_string())?;
        let rows = statement
            .query_map([], |row| {
                Ok((
                    row.get::<_, String>(0)?,
                    row.get::<_, String>(1)?,
                    row.get::<_, String>(2)?,
                ))
            })
            .map_err(|error| error.to_string())?;
        for row in rows.flatten() {
            definitions.insert(row.0, (row.1, row.2));
        }
    }
    let mut statement = db
        .prepare("SELECT id, name, type, serialization_format FROM topics")
        .map_err(|error| format!("no `topics` table ({error}): not a rosbag2 SQLite file"))?;
    let rows = statement
        .query_map([], |row| {
            Ok((
                row.get::<_, i64>(0)?,
                row.get::<_, String>(1)?,
                row.get::<_, String>(2)?,
                row.get::<_, String>(3)?,
            ))
        })
        .map_err(|error| error.to_string())?;
    let mut topics = Db3Topics::default();
    for row in rows {
        let (id, name, msg_type, encoding) = row.map_err(|error| error.to_string())?;
        let (schema_encoding, definition) = definitions.get(&msg_type).cloned().unwrap_or_default();
        topics.topics.insert(
            id,
            Connection {
                topic: name,
                msg_type,
                encoding,
                schema_encoding,
                definition,
            },
        );
    }
    let mut statement = db
        .prepare("SELECT topic_id, count(*) FROM messages GROUP BY topic_id")
        .map_err(|error| error.to_string())?;
    let rows = statement
        .query_map([], |row| Ok((row.get::<_, i64>(0)?, row.get::<_, i64>(1)?)))
        .map_err(|error| error.to_string())?;
    for row in rows {
        let (id, count) = row.map_err(|error| error.to_string())?;
        topics.counts.insert(id, count.max(0) as u64);
    }
    Ok(topics)
}

/// Streams the messages of `path` in timestamp order (inside `window`, if given).
pub fn read(
    path: &Path,
    topics: &Db3Topics,
    window: Option<Window>,
    visit: &mut Visit<'_>,
) -> Integrity {
    let mut integrity = Integrity::default();
    let hint = "the SQLite file is damaged; `sqlite3 file.db3 .recover` may save the rest";
    let db = match open(path) {
        Ok(db) => db,
        Err(message) => {
            integrity.defect(path, format!("cannot open: {message}"), hint);
            integrity.stopped_early = true;
            return integrity;
        }
    };
    let (start, end) = window.map_or((i64::MIN, i64::MAX), |window| (window.start, window.end));
    let statement = db.prepare(
        "SELECT topic_id, timestamp, data FROM messages WHERE timestamp >= ?1 AND timestamp < ?2 ORDER BY timestamp, id",
    );
    let mut statement = match statement {
        Ok(statement) => statement,
        Err(error) => {
            integrity.defect(path, format!("cannot query the messages: {error}"), hint);
            integrity.stopped_early = true;
            return integrity;
        }
    };
    let mut rows = match statement.query([start, end]) {
        Ok(rows) => rows,
        Err(error) => {
            integrity.defect(path, format!("cannot query the messages: {error}"), hint);
            integrity.stopped_early = true;
            return integrity;
        }
    };
    if let Some(len) = unread_wal(path) {
        integrity.defect(
            path,
            format!(
                "a {len}-byte `-wal` file beside it holds transactions not yet written into the .db3 (the recorder stopped before a checkpoint); roboqc opens bags read-only and did not read them"
            ),
            "copy the .db3 with its -wal, fold them in with `sqlite3 copy.db3 'PRAGMA wal_checkpoint'` and check the copy",
        );
    }
    let mut unknown_topics = 0_u64;
    loop {
        match rows.next() {
            Ok(Some(row)) => {
                let topic_id: i64 = row.get(0).unwrap_or(-1);
                let time: i64 = row.get(1).unwrap_or(0);
                let data = row.get_ref(2).ok().and_then(|value| value.as_blob().ok());
                match (topics.topics.get(&topic_id), data) {
                    (Some(connection), Some(data)) => {
                        visit(connection, time, data);
                        integrity.delivered(time);
                    }
                    _ => unknown_topics += 1,
                }
            }
            Ok(None) => break,
            Err(error) => {
                integrity.stopped_early = true;
                let until = integrity
                    .last_log_time
                    .map_or_else(|| "no message".to_owned(), secs);
                integrity.defect(
                    path,
                    format!(
                        "reading stopped: {error}; {} message(s) were recovered, the last at {until}",
                        integrity.messages
                    ),
                    hint,
                );
                break;
            }
        }
    }
    if unknown_topics > 0 {
        integrity.defect(
            path,
            format!("{unknown_topics} message(s) refer to a topic id the `topics` table lacks, or hold no data"),
            "the bag is damaged",
        );
    }
    integrity
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uri_escapes_what_sqlite_would_read_as_query_or_escape() {
        let uri = read_only_uri(Path::new("/data/runs 50%/take#2?.db3"));
        assert_eq!(
            uri,
            "file:/data/runs%2050%25/take%232%3F.db3?mode=ro&immutable=1"
        );
        let relative = read_only_uri(Path::new("bag.db3"));
        assert!(relative.starts_with("file:/"), "{relative}");
        assert!(
            relative.ends_with("/bag.db3?mode=ro&immutable=1"),
            "{relative}"
        );
    }
}
