//! Schema migrations: numbered SQL files applied in order, in one transaction, with the applied
//! versions recorded in `roboqc_schema`.
//!
//! Two processes opening a new database at once must not both migrate: PostgreSQL takes an
//! advisory lock for the transaction; SQLite's `BEGIN IMMEDIATE` takes the write lock at the
//! start, so the second process waits and then finds the tables there. A store opened
//! read-only runs no migration and only checks the version ([`Store::check_schema`]).
//!
//! Hand-written (about forty lines) rather than `refinery`: the runner needs one table and one
//! loop, and a migration crate would pin its own rusqlite/postgres versions against ours.

use crate::sql::{Sql, Value};
use crate::{Store, StoreError};

/// `(version, name, sql)`, oldest first. Never edit a released migration: add a new one.
const MIGRATIONS: &[(i64, &str, &str)] =
    &[(1, "initial", include_str!("../migrations/0001_initial.sql"))];

/// The newest schema version this build knows.
pub const SCHEMA_VERSION: i64 = 1;

impl Store {
    /// Applies the migrations the database has not seen yet.
    pub(crate) fn migrate(&mut self) -> Result<(), StoreError> {
        let postgres = self.is_postgres();
        let url = self.location.display();
        self.transaction(|tx| {
            if postgres {
                // Two roboqc processes starting at once must not both create the tables.
                tx.exec("SELECT pg_advisory_xact_lock(7265727)", &[])?;
            }
            tx.batch(
                "CREATE TABLE IF NOT EXISTS roboqc_schema (
                     version BIGINT PRIMARY KEY,
                     name TEXT NOT NULL,
                     applied_at TEXT NOT NULL
                 )",
            )?;
            let found = applied_version(tx)?;
            if found > SCHEMA_VERSION {
                return Err(StoreError::TooNew {
                    url,
                    found,
                    known: SCHEMA_VERSION,
                });
            }
            for (version, name, sql) in MIGRATIONS.iter().filter(|(v, _, _)| *v > found) {
                tx.batch(sql)?;
                tx.exec(
                    "INSERT INTO roboqc_schema (version, name, applied_at) VALUES ($1, $2, $3)",
                    &[
                        Value::Int(Some(*version)),
                        Value::text(*name),
                        Value::text(crate::now_rfc3339()),
                    ],
                )?;
            }
            Ok(())
        })
    }
}

/// The newest applied migration (0 when `roboqc_schema` is empty).
fn applied_version(sql: &mut dyn Sql) -> Result<i64, StoreError> {
    Ok(sql
        .query("SELECT MAX(version) FROM roboqc_schema", &[])?
        .first()
        .and_then(|row| row.first())
        .and_then(Value::as_int)
        .unwrap_or(0))
}

impl Store {
    /// For a store opened read-only: the schema must be exactly this build's, since reading an
    /// older one would need the migrations this store may not run.
    pub(crate) fn check_schema(&mut self) -> Result<(), StoreError> {
        let url = self.location.display();
        let exists = if self.is_postgres() {
            "SELECT CAST(COUNT(*) AS BIGINT) FROM information_schema.tables
             WHERE table_schema = current_schema() AND table_name = 'roboqc_schema'"
        } else {
            "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'roboqc_schema'"
        };
        let reader = self.reader();
        // The first statement is where a file that is not a database says so.
        let exists = reader
            .query(exists, &[])
            .map_err(|error| StoreError::Open {
                url: url.clone(),
                message: error.to_string(),
                hint: "the file may not be a roboqc quality database; point --db at another one"
                    .to_owned(),
            })?
            .first()
            .and_then(|row| row.first())
            .and_then(Value::as_int)
            .unwrap_or(0)
            > 0;
        let found = if exists { applied_version(reader)? } else { 0 };
        match found.cmp(&SCHEMA_VERSION) {
            std::cmp::Ordering::Equal => Ok(()),
            std::cmp::Ordering::Greater => Err(StoreError::TooNew {
                url,
                found,
                known: SCHEMA_VERSION,
            }),
            std::cmp::Ordering::Less => Err(StoreError::TooOld {
                url,
                found,
                known: SCHEMA_VERSION,
            }),
        }
    }
}
