//! One small SQL surface over two drivers, so that every statement in this crate is written
//! once and runs unchanged on SQLite (`rusqlite`) and PostgreSQL (`postgres`).
//!
//! Why not an ORM or `sqlx`'s Any driver: the CLI is synchronous (rayon workers, one writer
//! thread), the statements are few and plain, and both drivers are the ecosystem's standard
//! synchronous clients. What this module does not do: build SQL. Statements use `$1…$n`
//! placeholders (PostgreSQL's spelling); for SQLite they are rewritten to `?1…?n`, which SQLite
//! binds by number.

use std::collections::HashMap;

use crate::StoreError;

/// A bound parameter or a read column. Typed nulls, because PostgreSQL checks a parameter's
/// type against its column even when the value is NULL.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// BIGINT.
    Int(Option<i64>),
    /// DOUBLE PRECISION.
    Real(Option<f64>),
    /// TEXT.
    Text(Option<String>),
}

impl Value {
    /// A text value.
    pub fn text(text: impl Into<String>) -> Self {
        Self::Text(Some(text.into()))
    }

    /// The column as text (`None` for NULL or another type).
    pub fn as_text(&self) -> Option<&str> {
        match self {
            Self::Text(text) => text.as_deref(),
            _ => None,
        }
    }

    /// The column as an integer.
    pub fn as_int(&self) -> Option<i64> {
        match self {
            Self::Int(value) => *value,
            Self::Real(value) => value.map(|v| v as i64),
            Self::Text(_) => None,
        }
    }

    /// The column as a float (integers convert).
    pub fn as_real(&self) -> Option<f64> {
        match self {
            Self::Real(value) => *value,
            Self::Int(value) => value.map(|v| v as f64),
            Self::Text(_) => None,
        }
    }
}

/// A row read back: one value per selected column.
pub type Row = Vec<Value>;

/// Something that runs statements: a connection or a transaction of either driver.
pub trait Sql {
    /// Runs a statement; returns the number of rows it changed.
    fn exec(&mut self, sql: &str, params: &[Value]) -> Result<u64, StoreError>;
    /// Runs a query; returns every row.
    fn query(&mut self, sql: &str, params: &[Value]) -> Result<Vec<Row>, StoreError>;
    /// Runs several statements separated by `;` (migrations), without parameters.
    fn batch(&mut self, sql: &str) -> Result<(), StoreError>;
}

fn sql_error(sql: &str, error: &impl std::fmt::Display) -> StoreError {
    let first_line = sql.trim().lines().next().unwrap_or_default();
    StoreError::Sql {
        statement: first_line.to_owned(),
        message: error.to_string(),
    }
}

/// A PostgreSQL error with its causes: the client's own text is only the kind ("db error"),
/// the server's message (and hint) is in the source.
pub(crate) fn postgres_message(error: &postgres::Error) -> String {
    let mut message = error.to_string();
    let mut source = std::error::Error::source(error);
    while let Some(cause) = source {
        message.push_str(": ");
        message.push_str(&cause.to_string());
        source = cause.source();
    }
    message
}

/// `$12` → `?12`, leaving string literals alone.
fn sqlite_placeholders(sql: &str) -> String {
    let mut out = String::with_capacity(sql.len());
    let mut in_literal = false;
    let mut chars = sql.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '\'' {
            in_literal = !in_literal;
        }
        if c == '$' && !in_literal && chars.peek().is_some_and(char::is_ascii_digit) {
            out.push('?');
        } else {
            out.push(c);
        }
    }
    out
}

fn sqlite_params(params: &[Value]) -> Vec<rusqlite::types::Value> {
    use rusqlite::types::Value as V;
    params
        .iter()
        .map(|value| match value {
            Value::Int(Some(v)) => V::Integer(*v),
            Value::Real(Some(v)) => V::Real(*v),
            Value::Text(Some(v)) => V::Text(v.clone()),
            Value::Int(None) | Value::Real(None) | Value::Text(None) => V::Null,
        })
        .collect()
}

fn sqlite_row(row: &rusqlite::Row<'_>, columns: usize) -> rusqlite::Result<Row> {
    use rusqlite::types::ValueRef;
    (0..columns)
        .map(|i| {
            Ok(match row.get_ref(i)? {
                ValueRef::Null => Value::Text(None),
                ValueRef::Integer(v) => Value::Int(Some(v)),
                ValueRef::Real(v) => Value::Real(Some(v)),
                ValueRef::Text(bytes) | ValueRef::Blob(bytes) => {
                    Value::Text(Some(String::from_utf8_lossy(bytes).into_owned()))
                }
            })
        })
        .collect()
}

/// Runs statements on a SQLite connection (a `rusqlite::Transaction` derefs to one).
pub(crate) fn sqlite_exec(
    connection: &rusqlite::Connection,
    sql: &str,
    params: &[Value],
) -> Result<u64, StoreError> {
    let mut statement = connection
        .prepare_cached(&sqlite_placeholders(sql))
        .map_err(|e| sql_error(sql, &e))?;
    let changed = statement
        .execute(rusqlite::params_from_iter(sqlite_params(params)))
        .map_err(|e| sql_error(sql, &e))?;
    Ok(changed as u64)
}

pub(crate) fn sqlite_query(
    connection: &rusqlite::Connection,
    sql: &str,
    params: &[Value],
) -> Result<Vec<Row>, StoreError> {
    let mut statement = connection
        .prepare_cached(&sqlite_placeholders(sql))
        .map_err(|e| sql_error(sql, &e))?;
    let columns = statement.column_count();
    let rows = statement
        .query_map(rusqlite::params_from_iter(sqlite_params(params)), |row| {
            sqlite_row(row, columns)
        })
        .map_err(|e| sql_error(sql, &e))?;
    rows.collect::<rusqlite::Result<Vec<Row>>>()
        .map_err(|e| sql_error(sql, &e))
}

macro_rules! impl_sqlite {
    ($ty:ty) => {
        impl Sql for $ty {
            fn exec(&mut self, sql: &str, params: &[Value]) -> Result<u64, StoreError> {
                sqlite_exec(self, sql, params)
            }
            fn query(&mut self, sql: &str, params: &[Value]) -> Result<Vec<Row>, StoreError> {
                sqlite_query(self, sql, params)
            }
            fn batch(&mut self, sql: &str) -> Result<(), StoreError> {
                self.execute_batch(sql).map_err(|e| sql_error(sql, &e))
            }
        }
    };
}

impl_sqlite!(rusqlite::Connection);
impl_sqlite!(rusqlite::Transaction<'_>);

fn pg_params(params: &[Value]) -> Vec<&(dyn postgres::types::ToSql + Sync)> {
    params
        .iter()
        .map(|value| -> &(dyn postgres::types::ToSql + Sync) {
            match value {
                Value::Int(v) => v,
                Value::Real(v) => v,
                Value::Text(v) => v,
            }
        })
        .collect()
}

fn pg_row(row: &postgres::Row) -> Result<Row, postgres::Error> {
    use postgres::types::Type;
    row.columns()
        .iter()
        .enumerate()
        .map(|(i, column)| {
            let ty = column.type_();
            Ok(if *ty == Type::INT8 {
                Value::Int(row.try_get::<_, Option<i64>>(i)?)
            } else if *ty == Type::INT4 {
                Value::Int(row.try_get::<_, Option<i32>>(i)?.map(i64::from))
            } else if *ty == Type::INT2 {
                Value::Int(row.try_get::<_, Option<i16>>(i)?.map(i64::from))
            } else if *ty == Type::FLOAT8 {
                Value::Real(row.try_get::<_, Option<f64>>(i)?)
            } else if *ty == Type::FLOAT4 {
                Value::Real(row.try_get::<_, Option<f32>>(i)?.map(f64::from))
            } else if *ty == Type::BOOL {
                Value::Int(row.try_get::<_, Option<bool>>(i)?.map(i64::from))
            } else {
                Value::Text(row.try_get::<_, Option<String>>(i)?)
            })
        })
        .collect()
}

/// A PostgreSQL connection with the statements it has prepared, by SQL text. `postgres`
/// prepares a `&str` statement anew at every call (a round trip of its own); cached, a batch of
/// results sends each statement's text once per connection. Statements live as long as the
/// session and survive a rolled-back transaction, so the cache needs no invalidation.
pub(crate) struct PgConnection {
    client: postgres::Client,
    statements: HashMap<String, postgres::Statement>,
}

impl PgConnection {
    pub(crate) fn new(client: postgres::Client) -> Self {
        Self {
            client,
            statements: HashMap::new(),
        }
    }

    /// Runs `work` in one transaction: committed when it returns `Ok`, rolled back otherwise.
    pub(crate) fn transaction<T>(
        &mut self,
        work: impl FnOnce(&mut dyn Sql) -> Result<T, StoreError>,
    ) -> Result<T, StoreError> {
        let mut tx = self
            .client
            .transaction()
            .map_err(|e| sql_error("BEGIN", &postgres_message(&e)))?;
        let value = work(&mut PgSession {
            client: &mut tx,
            statements: &mut self.statements,
        })?;
        tx.commit()
            .map_err(|e| sql_error("COMMIT", &postgres_message(&e)))?;
        Ok(value)
    }
}

/// A client or a transaction of one [`PgConnection`], with its statement cache.
struct PgSession<'a, C> {
    client: &'a mut C,
    statements: &'a mut HashMap<String, postgres::Statement>,
}

impl<C: postgres::GenericClient> PgSession<'_, C> {
    fn statement(&mut self, sql: &str) -> Result<postgres::Statement, StoreError> {
        if let Some(statement) = self.statements.get(sql) {
            return Ok(statement.clone());
        }
        let statement = self
            .client
            .prepare(sql)
            .map_err(|e| sql_error(sql, &postgres_message(&e)))?;
        self.statements.insert(sql.to_owned(), statement.clone());
        Ok(statement)
    }
}

impl<C: postgres::GenericClient> Sql for PgSession<'_, C> {
    fn exec(&mut self, sql: &str, params: &[Value]) -> Result<u64, StoreError> {
        let statement = self.statement(sql)?;
        self.client
            .execute(&statement, &pg_params(params))
            .map_err(|e| sql_error(sql, &postgres_message(&e)))
    }
    fn query(&mut self, sql: &str, params: &[Value]) -> Result<Vec<Row>, StoreError> {
        let statement = self.statement(sql)?;
        let rows = self
            .client
            .query(&statement, &pg_params(params))
            .map_err(|e| sql_error(sql, &postgres_message(&e)))?;
        rows.iter()
            .map(pg_row)
            .collect::<Result<_, _>>()
            .map_err(|e| sql_error(sql, &postgres_message(&e)))
    }
    fn batch(&mut self, sql: &str) -> Result<(), StoreError> {
        self.client
            .batch_execute(sql)
            .map_err(|e| sql_error(sql, &postgres_message(&e)))
    }
}

impl Sql for PgConnection {
    fn exec(&mut self, sql: &str, params: &[Value]) -> Result<u64, StoreError> {
        self.session().exec(sql, params)
    }
    fn query(&mut self, sql: &str, params: &[Value]) -> Result<Vec<Row>, StoreError> {
        self.session().query(sql, params)
    }
    fn batch(&mut self, sql: &str) -> Result<(), StoreError> {
        self.session().batch(sql)
    }
}

impl PgConnection {
    fn session(&mut self) -> PgSession<'_, postgres::Client> {
        PgSession {
            client: &mut self.client,
            statements: &mut self.statements,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_become_numbered_sqlite_parameters() {
        assert_eq!(
            sqlite_placeholders("SELECT $1, '$2' WHERE a = $12"),
            "SELECT ?1, '$2' WHERE a = ?12"
        );
    }
}
