//! Schema migrations: numbered SQL files applied in order, each in its own transaction, with
//! the applied versions recorded in `roboqc_schema`.
//!
//! Hand-written (about forty lines) rather than `refinery`: the runner needs one table and one
//! loop, and a migration crate would pin its own rusqlite/postgres versions against ours.

use crate::sql::Value;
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
            let found = tx
                .query("SELECT MAX(version) FROM roboqc_schema", &[])?
                .first()
                .and_then(|row| row.first())
                .and_then(Value::as_int)
                .unwrap_or(0);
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
