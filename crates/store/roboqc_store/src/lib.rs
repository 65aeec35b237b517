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
//! - **Transactional.** One transaction per episode: a crash or `kill -9` loses nothing already
//!   written, and a rerun converges on what a clean run would have written.
//!
//! What this crate does not do: run checks, read datasets, or format tables.

mod content;
mod migrate;
mod query;
pub mod sql;
mod write;

use std::path::{Path, PathBuf};

pub use content::{ContentHasher, ResultIdentity};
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
    Postgres(Box<postgres::Client>),
}

/// An open quality database, migrated to the current schema.
pub struct Store {
    connection: Connection,
    location: Location,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store")
            .field("location", &self.location.display())
            .finish_non_exhaustive()
    }
}

impl Store {
    /// Opens (creating a SQLite file and its folder if needed) and migrates.
    pub fn open(location: &Location) -> Result<Self, StoreError> {
        let connection = match location {
            Location::Sqlite(path) => Connection::Sqlite(open_sqlite(path)?),
            Location::Postgres(url) => Connection::Postgres(Box::new(open_postgres(url)?)),
        };
        let mut store = Self {
            connection,
            location: location.clone(),
        };
        store.migrate()?;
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

    /// Runs `work` in one transaction: committed when it returns `Ok`, rolled back otherwise.
    fn transaction<T>(
        &mut self,
        work: impl FnOnce(&mut dyn Sql) -> Result<T, StoreError>,
    ) -> Result<T, StoreError> {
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
            Connection::Postgres(client) => {
                let mut tx = client.transaction().map_err(|e| StoreError::Sql {
                    statement: "BEGIN".to_owned(),
                    message: e.to_string(),
                })?;
                let value = work(&mut tx)?;
                tx.commit().map_err(|e| StoreError::Sql {
                    statement: "COMMIT".to_owned(),
                    message: e.to_string(),
                })?;
                Ok(value)
            }
        }
    }

    /// The connection for reads outside a transaction.
    fn reader(&mut self) -> &mut dyn Sql {
        match &mut self.connection {
            Connection::Sqlite(connection) => connection,
            Connection::Postgres(client) => client.as_mut(),
        }
    }
}

fn open_sqlite(path: &Path) -> Result<rusqlite::Connection, StoreError> {
    let fail = |message: String, hint: &str| StoreError::Open {
        url: path.display().to_string(),
        message,
        hint: hint.to_owned(),
    };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| {
            fail(
                format!("cannot create the folder {}: {e}", parent.display()),
                "give a writable path with --db or ROBOQC_DB, or --no-db to skip the database",
            )
        })?;
    }
    let connection = rusqlite::Connection::open(path).map_err(|e| {
        fail(
            e.to_string(),
            "give a writable path with --db or ROBOQC_DB, or --no-db to skip the database",
        )
    })?;
    // WAL: readers (`roboqc history`, the watcher's catch-up) never block the writer, and a
    // killed process leaves every committed transaction intact. NORMAL sync is durable across
    // a process crash, which is what "kill -9 loses nothing" needs.
    connection
        .execute_batch(
            "PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = ON;",
        )
        .map_err(|e| {
            fail(
                e.to_string(),
                "the file may not be a SQLite database; point --db at another file",
            )
        })?;
    connection
        .busy_timeout(std::time::Duration::from_secs(30))
        .map_err(|e| fail(e.to_string(), "point --db at another file"))?;
    Ok(connection)
}

fn open_postgres(url: &str) -> Result<postgres::Client, StoreError> {
    postgres::Client::connect(url, postgres::NoTls).map_err(|e| StoreError::Open {
        url: mask_password(url),
        message: e.to_string(),
        hint: "check that the server runs and the URL's user, password and database are right \
               (postgres://USER:PASSWORD@HOST:PORT/DATABASE)"
            .to_owned(),
    })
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
