//! Opening connections: for writing (creating and migrating, `Store::open`) and for reading
//! only (`Store::open_read_only`, what `roboqc history` and `show` need).
//!
//! Two processes may open the same new SQLite file at the same moment (two `roboqc check` runs
//! started together by a script). Everything that takes a lock therefore runs after the busy
//! timeout is set, and the switch to WAL is retried: SQLite turns a rollback-journal file into a
//! WAL file inside a read transaction that it then upgrades to a write, and an upgrade that
//! meets another connection's lock fails at once with "database is locked", without waiting in
//! the busy handler (waiting could deadlock two upgraders). Retrying after the failed statement
//! has released its read lock lets the other process finish the switch; the retry then finds
//! the file in WAL mode already. The migrations run in `BEGIN IMMEDIATE`, which waits in the
//! busy handler, so they are serialised between processes (see `migrate`).
//!
//! Reading only must leave the file and its folder as they were: no migration, no WAL switch,
//! and no `-wal` / `-shm` files created next to the database, which a read-only folder would
//! refuse anyway (SQLite cannot open a WAL database read-only when those files are missing and
//! cannot be created). See [`open_sqlite_read_only`].

use std::path::Path;
use std::time::{Duration, Instant};

use rusqlite::OpenFlags;

use crate::{StoreError, mask_password};

/// How long a statement waits for another process's lock before failing: longer than any one
/// transaction of ours takes (a batch of results, a migration).
pub(crate) const BUSY_TIMEOUT: Duration = Duration::from_secs(30);

/// Prepared statements kept per SQLite connection: every statement this crate runs, with room.
const STATEMENT_CACHE: usize = 64;

const WRITABLE_HINT: &str =
    "give a writable path with --db or ROBOQC_DB, or --no-db to skip the database";

pub(crate) fn open_sqlite(path: &Path) -> Result<rusqlite::Connection, StoreError> {
    let fail = |message: String, hint: &str| StoreError::Open {
        url: path.display().to_string(),
        message,
        hint: hint.to_owned(),
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        // `create_dir_all` succeeds when another process creates the folder at the same time.
        std::fs::create_dir_all(parent).map_err(|e| {
            fail(
                format!("cannot create the folder {}: {e}", parent.display()),
                WRITABLE_HINT,
            )
        })?;
    }
    let connection =
        rusqlite::Connection::open(path).map_err(|e| fail(e.to_string(), WRITABLE_HINT))?;
    // First, before any statement that locks: see the module documentation.
    connection
        .busy_timeout(BUSY_TIMEOUT)
        .map_err(|e| fail(e.to_string(), "point --db at another file"))?;
    connection.set_prepared_statement_cache_capacity(STATEMENT_CACHE);
    // WAL: readers (`roboqc history`, the watcher's catch-up) never block the writer, and a
    // killed process leaves every committed transaction intact and nothing of an uncommitted
    // one. NORMAL sync is durable across a process crash, which is what "kill -9 loses
    // nothing" needs (not across a power cut: the last transactions may be lost, never torn).
    switch_to_wal(&connection).map_err(|e| {
        fail(
            e.to_string(),
            "the file may not be a SQLite database, or another program holds it locked; point --db at another file",
        )
    })?;
    connection
        .execute_batch("PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = ON;")
        .map_err(|e| fail(e.to_string(), "point --db at another file"))?;
    Ok(connection)
}

/// `PRAGMA journal_mode = WAL`, retried while another connection holds the lock (up to the busy
/// timeout). Returns the mode in force: a file system without shared memory keeps `delete`,
/// which is slower for readers but just as safe.
fn switch_to_wal(connection: &rusqlite::Connection) -> rusqlite::Result<String> {
    let deadline = Instant::now() + BUSY_TIMEOUT;
    let mut pause = Duration::from_millis(1);
    loop {
        match connection
            .pragma_update_and_check(None, "journal_mode", "WAL", |row| row.get::<_, String>(0))
        {
            Err(rusqlite::Error::SqliteFailure(error, _))
                if matches!(
                    error.code,
                    rusqlite::ErrorCode::DatabaseBusy | rusqlite::ErrorCode::DatabaseLocked
                ) && Instant::now() < deadline =>
            {
                std::thread::sleep(pause);
                pause = (pause * 2).min(Duration::from_millis(50));
            }
            other => return other,
        }
    }
}

/// Opens an existing SQLite file without writing anything: `SQLITE_OPEN_READ_ONLY` through a
/// `file:` URI, never creating the file.
///
/// A WAL database whose `-wal` file is absent (every connection closed cleanly, so the file is
/// fully checkpointed) is opened `immutable=1`: SQLite would otherwise create `-wal` and `-shm`
/// to read it, even read-only, and fail where it cannot (a read-only folder). Immutable skips
/// locking, which is safe because no writer has the file open (a writer's connection keeps the
/// `-wal` file in place) and a writer starting meanwhile appends to its own new `-wal` and
/// touches the main file only when it checkpoints (every ~4 MB of results), so a read racing
/// with such a checkpoint is the one case that can see an inconsistent state. With a `-wal`
/// present, the normal read-only mode reads it and the writer's `-shm`, creating nothing.
pub(crate) fn open_sqlite_read_only(path: &Path) -> Result<rusqlite::Connection, StoreError> {
    let fail = |message: String, hint: &str| StoreError::Open {
        url: path.display().to_string(),
        message,
        hint: hint.to_owned(),
    };
    let absolute = std::fs::canonicalize(path).map_err(|e| {
        fail(
            e.to_string(),
            "`roboqc check DATASET` or `roboqc watch DIR` writes one; pass --db or set ROBOQC_DB if yours is elsewhere",
        )
    })?;
    let immutable = is_wal_file(&absolute) && !sibling(&absolute, "-wal").exists();
    let uri = format!(
        "file:{}?mode=ro{}",
        uri_path(&absolute),
        if immutable { "&immutable=1" } else { "" }
    );
    let connection = rusqlite::Connection::open_with_flags(
        &uri,
        OpenFlags::SQLITE_OPEN_READ_ONLY
            | OpenFlags::SQLITE_OPEN_URI
            | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|e| fail(e.to_string(), "check that the file is readable"))?;
    connection
        .busy_timeout(BUSY_TIMEOUT)
        .map_err(|e| fail(e.to_string(), "point --db at another file"))?;
    connection.set_prepared_statement_cache_capacity(STATEMENT_CACHE);
    Ok(connection)
}

/// Whether the file's header says WAL (file format versions at offsets 18 and 19 are 2,
/// <https://sqlite.org/fileformat2.html#the_database_header>). A file too short for a header,
/// or unreadable, is not.
fn is_wal_file(path: &Path) -> bool {
    use std::io::Read;
    let mut header = [0_u8; 20];
    std::fs::File::open(path)
        .and_then(|mut file| file.read_exact(&mut header))
        .is_ok_and(|()| header.get(18..20) == Some(&[2, 2][..]))
}

fn sibling(path: &Path, suffix: &str) -> std::path::PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(suffix);
    name.into()
}

/// The path for a `file:` URI: unreserved bytes and `/` as they are, the rest percent-encoded
/// (`?`, `#` and `%` would otherwise end or change the path).
fn uri_path(path: &Path) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    for &byte in path.as_os_str().as_encoded_bytes() {
        if byte.is_ascii_alphanumeric() || b"/-._~".contains(&byte) {
            out.push(char::from(byte));
        } else {
            let _ = write!(out, "%{byte:02X}");
        }
    }
    out
}

pub(crate) fn open_postgres(url: &str) -> Result<postgres::Client, StoreError> {
    postgres::Client::connect(url, postgres::NoTls).map_err(|e| StoreError::Open {
        url: mask_password(url),
        message: crate::sql::postgres_message(&e),
        hint: "check that the server runs and the URL's user, password and database are right \
               (postgres://USER:PASSWORD@HOST:PORT/DATABASE)"
            .to_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uri_paths_escape_what_would_end_the_path() {
        assert_eq!(
            uri_path(Path::new("/tmp/a b/q?.db#1%")),
            "/tmp/a%20b/q%3F.db%231%25"
        );
    }
}
