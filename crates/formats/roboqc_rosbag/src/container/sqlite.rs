//! rosbag2 SQLite storage (`.db3`): the `topics` and `messages` tables, and since Iron the
//! `message_definitions` table. Read with `rusqlite` (bundled SQLite), read-only, rows streamed
//! in timestamp order (rosbag2 indexes `messages.timestamp`).

use std::collections::BTreeMap;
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
    Db::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|error| error.to_string())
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
