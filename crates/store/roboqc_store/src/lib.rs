//! The quality database: every run, episode result, finding and metric that `roboqc check` and
//! `roboqc watch` produce, for trends ("pass rate per operator this week") and root-cause work
//! ("every T006 finding on camera wrist since the USB hub changed").
//!
//! - **Two engines, one schema.** SQLite by default (a file, no set-up), PostgreSQL for a
//!   `postgres://` URL. The migrations in `migrations/` are plain SQL that both engines accept,
//!   and every statement is written once ([`sql`]).
//! - **Idempotent writes.** A result is keyed by what determines it: dataset, episode, the
//!   content hash of its files, the spec hash, the enabled checks and the roboqc version
//!   ([`ResultIdentity`]). Checking the same thing again updates the row (and counts it in
//!   `times_checked`); a changed file or spec is a new row, and the old one stays as history.
//! - **Transactional.** One transaction per call: [`Store::write_result`] commits one episode,
//!   [`Store::write_results`] a batch of them, all or nothing. A crash or `kill -9` loses only
//!   the batch being written (the database is as it was before it), and a rerun converges on
//!   what a clean run would have written. Batches exist because a commit costs more than the
//!   rows it writes: grouping episodes makes storing them cheap next to checking them.
//! - **Readable without write access.** [`Store::open_read_only`] neither migrates nor creates
//!   files, for `roboqc history` on a database in a read-only place.
//!
//! What this crate does not do: run checks, read datasets, or format tables.

mod content;
mod migrate;
mod open;
mod query;
pub mod sql;
mod write;

use std::path::PathBuf;

pub use content::{ContentHasher, ResultIdentity};
pub use migrate::SCHEMA_VERSION;
pub use query::{
    EpisodeHistory, GroupBy, GroupRow, HistoryFilter, ResultRow, RunRow, StoredFinding,
};
pub use write::{EpisodeRecord, NewRun, RunStatus};

use crate::sql::Sql;

/// What can go wrong with the database.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The database could not be opened or reached.
    #[error("cannot open the quality database {url}: {message}\nhint: {hint}")]
    Open {
        /// The URL or path, password masked.
        url: String,
        /// What the driver said.
        message: String,
        /// What to do.
        hint: String,
    },
    /// A statement failed.
    #[error("quality database statement failed ({statement}): {message}")]
    Sql {
        /// The statement's first line.
        statement: String,
        /// What the driver said.
        message: String,
    },
    /// The database was written by a newer roboqc.
    #[error(
        "the quality database {url} has schema version {found}, newer than this roboqc knows ({known})\nhint: upgrade roboqc, or point --db at another database"
    )]
    TooNew {
        /// The URL, password masked.
        url: String,
        /// Version in the database.
        found: i64,
        /// Newest version this build knows.
        known: i64,
    },
    /// A database opened read-only has an older schema than this roboqc reads, or none (an
    /// empty file, another program's database).
    #[error(
        "the quality database {url} has {}, older than this roboqc reads ({known})\nhint: if it is an older roboqc database, one `roboqc check` with it migrates it; otherwise point --db at the quality database",
        if *found == 0 { "no roboqc schema".to_owned() } else { format!("schema version {found}") }
    )]
    TooOld {
        /// The URL, password masked.
        url: String,
        /// Version in the database (0: none).
        found: i64,
        /// The version this build reads.
        known: i64,
    },
    /// A write on a store opened with [`Store::open_read_only`].
    #[error(
        "the quality database {url} is open read-only\nhint: this is a bug in roboqc: a command that writes must open the database with Store::open"
    )]
    ReadOnly {
        /// The URL, password masked.
        url: String,
    },
}

/// Where the database lives, parsed from `--db` / `ROBOQC_DB`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// A SQLite file.
    Sqlite(PathBuf),
    /// A PostgreSQL connection URL.
    Postgres(String),
}

impl Location {
    /// Parses `postgres://…`, `postgresql://…`, `sqlite://PATH`, `sqlite:PATH` or a plain path.
    pub fn parse(text: &str) -> Self {
        if text.starts_with("postgres://") || text.starts_with("postgresql://") {
            return Self::Postgres(text.to_owned());
        }
        let path = text
            .strip_prefix("sqlite://")
            .or_else(|| text.strip_prefix("sqlite:"))
            .unwrap_or(text);
        Self::Sqlite(PathBuf::from(path))
    }

    /// For messages: the path, or the URL with its password masked.
    pub fn display(&self) -> String {
        match self {
            Self::Sqlite(path) => path.display().to_string(),
            Self::Postgres(url) => mask_password(url),
        }
    }
}

fn mask_password(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_owned();
    };
    match rest.split_once('@') {
        Some((credentials, host)) if credentials.contains(':') => {
            let user = credentials.split(':').next().unwrap_or_default();
            format!("{scheme}://{user}:***@{host}")
        }
        _ => url.to_owned(),
    }
}

enum Connection {
    Sqlite(rusqlite::Connection),
    Postgres(Box<sql::PgConnection>),
}

/// An open quality database at the current schema: migrated by [`Store::open`], checked by
/// [`Store::open_read_only`].
pub struct Store {
    connection: Connection,
    location: Location,
    read_only: bool,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store")
            .field("location", &self.location.display())
            .field("read_only", &self.read_only)
            .finish_non_exhaustive()
    }
}

impl Store {
    /// Opens (creating a SQLite file and its folder if needed) and migrates. Safe when several
    /// processes open the same new database at once: one migrates, the others wait for it.
    pub fn open(location: &Location) -> Result<Self, StoreError> {
        let connection = match location {
            Location::Sqlite(path) => Connection::Sqlite(open::open_sqlite(path)?),
            Location::Postgres(url) => {
                Connection::Postgres(Box::new(sql::PgConnection::new(open::open_postgres(url)?)))
            }
        };
        let mut store = Self {
            connection,
            location: location.clone(),
            read_only: false,
        };
        store.migrate()?;
        Ok(store)
    }

    /// Opens an existing database for reading only (`roboqc history`, `show`): no migration, no
    /// switch to WAL, nothing created (a missing SQLite file is an error, not a new database),
    /// and every write fails with [`StoreError::ReadOnly`]. Works on a file the process may not
    /// write, in a folder it may not write. PostgreSQL sessions are made read-only too.
    ///
    /// The schema must be the one this build knows: [`StoreError::TooOld`] or
    /// [`StoreError::TooNew`] otherwise.
    pub fn open_read_only(location: &Location) -> Result<Self, StoreError> {
        let connection = match location {
            Location::Sqlite(path) => Connection::Sqlite(open::open_sqlite_read_only(path)?),
            Location::Postgres(url) => {
                let mut client = open::open_postgres(url)?;
                client
                    .batch_execute("SET SESSION CHARACTERISTICS AS TRANSACTION READ ONLY")
                    .map_err(|e| StoreError::Open {
                        url: mask_password(url),
                        message: sql::postgres_message(&e),
                        hint: "check that the URL names a PostgreSQL server".to_owned(),
                    })?;
                Connection::Postgres(Box::new(sql::PgConnection::new(client)))
            }
        };
        let mut store = Self {
            connection,
            location: location.clone(),
            read_only: true,
        };
        store.check_schema()?;
        Ok(store)
    }

    /// Where it is.
    pub fn location(&self) -> &Location {
        &self.location
    }

    /// Whether this is PostgreSQL.
    pub fn is_postgres(&self) -> bool {
        matches!(self.connection, Connection::Postgres(_))
    }

    /// Whether this store was opened with [`Store::open_read_only`].
    pub fn is_read_only(&self) -> bool {
        self.read_only
    }

    /// Runs `work` in one transaction: committed when it returns `Ok`, rolled back otherwise
    /// (also when the process dies before the commit: the engines guarantee that).
    fn transaction<T>(
        &mut self,
        work: impl FnOnce(&mut dyn Sql) -> Result<T, StoreError>,
    ) -> Result<T, StoreError> {
        if self.read_only {
            return Err(StoreError::ReadOnly {
                url: self.location.display(),
            });
        }
        match &mut self.connection {
            Connection::Sqlite(connection) => {
                let mut tx = connection
                    .transaction_with_behavior(rusqlite::TransactionBehavior::Immediate)
                    .map_err(|e| StoreError::Sql {
                        statement: "BEGIN IMMEDIATE".to_owned(),
                        message: e.to_string(),
                    })?;
                let value = work(&mut tx)?;
                tx.commit().map_err(|e| StoreError::Sql {
                    statement: "COMMIT".to_owned(),
                    message: e.to_string(),
                })?;
                Ok(value)
            }
            Connection::Postgres(connection) => connection.transaction(work),
        }
    }

    /// The connection for reads outside a transaction.
    fn reader(&mut self) -> &mut dyn Sql {
        match &mut self.connection {
            Connection::Sqlite(connection) => connection,
            Connection::Postgres(connection) => connection.as_mut(),
        }
    }
}

/// Now, as RFC 3339 UTC with milliseconds (sorts chronologically as text).
pub fn now_rfc3339() -> String {
    humantime::format_rfc3339_millis(std::time::SystemTime::now()).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locations_parse() {
        assert_eq!(
            Location::parse("postgres://u:secret@h/db").display(),
            "postgres://u:***@h/db"
        );
        assert_eq!(
            Location::parse("sqlite:///tmp/x.db"),
            Location::Sqlite(PathBuf::from("/tmp/x.db"))
        );
        assert_eq!(
            Location::parse("results.db"),
            Location::Sqlite(PathBuf::from("results.db"))
        );
    }
}
