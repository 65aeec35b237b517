//! Writing runs and results. Each episode writes its result row (inserted, or updated when the
//! same identity was checked before), its findings and metrics (replaced), and the link to the
//! run that wrote it; [`Store::write_results`] does that for a batch of episodes in one
//! transaction, [`Store::write_result`] for one.
//!
//! Why batches: with one transaction per episode, storing 1,000 small episodes cost several
//! times what checking them did. Each commit (taking the write lock, appending to the WAL, the
//! run's episode count) cost as much as the episode's rows; in groups of 64 the same results
//! are written about four times as fast (`examples/write_bench.rs` measures both). A batch is
//! exactly the same writes in the same order as one call per record, so the idempotence rules
//! hold inside a batch too: the same identity twice is one row checked twice (or once, when
//! the second write amends), and `times_checked` comes out as it would one by one.

use roboqc_findings::EpisodeReport;
use roboqc_findings::{Finding, Severity};

use crate::sql::{Sql, Value};
use crate::{ResultIdentity, Store, StoreError, now_rfc3339};

/// A run about to start.
#[derive(Debug, Clone)]
pub struct NewRun {
    /// `check` or `watch`.
    pub command: String,
    /// roboqc version.
    pub roboqc_version: String,
    /// Hash of the resolved spec.
    pub spec_hash: String,
    /// Enabled check codes, comma-separated.
    pub checks: String,
    /// The dataset, absolute.
    pub dataset_path: String,
    /// Its format (`lerobot v2.1`).
    pub dataset_format: String,
}

/// How a run ended. A run killed before it could say stays `running` with no end time;
/// `roboqc history` shows it as interrupted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Every episode it set out to check was written.
    Complete,
    /// Stopped early on request (Ctrl-C).
    Stopped,
}

impl RunStatus {
    fn as_str(self) -> &'static str {
        match self {
            Self::Complete => "complete",
            Self::Stopped => "stopped",
        }
    }
}

/// One episode's result, ready to write.
#[derive(Debug, Clone)]
pub struct EpisodeRecord<'a> {
    /// What the result depends on.
    pub identity: &'a ResultIdentity,
    /// The dataset's format (`lerobot v2.1`).
    pub dataset_format: &'a str,
    /// The episode's entry of the report.
    pub report: &'a EpisodeReport,
    /// Operator, when the dataset records one.
    pub operator: Option<&'a str>,
    /// Recording session.
    pub session: Option<&'a str>,
    /// Success label.
    pub success: Option<bool>,
    /// `watch`: seconds from the episode being complete to this write.
    pub latency_secs: Option<f64>,
    /// This write amends a result the same run wrote before (dataset-level findings added
    /// after every episode was checked): not counted as another check.
    pub amends: bool,
}

fn opt_text(text: Option<&str>) -> Value {
    Value::Text(text.map(str::to_owned))
}

impl Store {
    /// Records the start of a run; returns its id.
    pub fn begin_run(&mut self, run: &NewRun) -> Result<String, StoreError> {
        let started_at = now_rfc3339();
        let host = std::env::var("HOSTNAME")
            .ok()
            .or_else(|| std::fs::read_to_string("/etc/hostname").ok())
            .map(|h| h.trim().to_owned())
            .filter(|h| !h.is_empty())
            .unwrap_or_else(|| "unknown".to_owned());
        let run_id = format!(
            "{}-{}-{:04x}",
            started_at.replace([':', '-', '.'], ""),
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.subsec_nanos() & 0xffff)
                .unwrap_or_default()
        );
        self.transaction(|tx| {
            tx.exec(
                "INSERT INTO runs (run_id, command, status, started_at, roboqc_version, spec_hash,
                                   checks, dataset_path, dataset_format, host)
                 VALUES ($1, $2, 'running', $3, $4, $5, $6, $7, $8, $9)",
                &[
                    Value::text(&run_id),
                    Value::text(&run.command),
                    Value::text(started_at),
                    Value::text(&run.roboqc_version),
                    Value::text(&run.spec_hash),
                    Value::text(&run.checks),
                    Value::text(&run.dataset_path),
                    Value::text(&run.dataset_format),
                    Value::text(host),
                ],
            )?;
            Ok(())
        })?;
        Ok(run_id)
    }

    /// Records how a run ended.
    pub fn finish_run(&mut self, run_id: &str, status: RunStatus) -> Result<(), StoreError> {
        self.transaction(|tx| {
            tx.exec(
                "UPDATE runs SET status = $1, finished_at = $2 WHERE run_id = $3",
                &[
                    Value::text(status.as_str()),
                    Value::text(now_rfc3339()),
                    Value::text(run_id),
                ],
            )?;
            Ok(())
        })
    }

    /// Whether a result with this identity is already stored (the watcher's "seen it").
    pub fn has_result(&mut self, identity: &ResultIdentity) -> Result<bool, StoreError> {
        let rows = self.reader().query(
            "SELECT 1 FROM results WHERE result_id = $1",
            &[Value::text(identity.result_id())],
        )?;
        Ok(!rows.is_empty())
    }

    /// Writes one episode's result for `run_id`, in one transaction. Returns `true` when the
    /// result is new, `false` when an existing one (same identity) was updated.
    pub fn write_result(
        &mut self,
        run_id: &str,
        record: &EpisodeRecord<'_>,
    ) -> Result<bool, StoreError> {
        let written = self.write_results(run_id, std::slice::from_ref(record))?;
        Ok(written.first() == Some(&true))
    }

    /// Writes several episodes' results for `run_id` in one transaction, in order, exactly as
    /// that many [`Store::write_result`] calls would. Returns, per record, `true` when its
    /// result is new and `false` when an existing one (same identity, possibly written earlier
    /// in the same batch) was updated.
    ///
    /// All or nothing: when any record fails, the whole batch is rolled back and the error
    /// returned, so the caller can retry the batch (writes are idempotent) or report it. A
    /// process killed during the call leaves the database as it was before the batch.
    pub fn write_results(
        &mut self,
        run_id: &str,
        records: &[EpisodeRecord<'_>],
    ) -> Result<Vec<bool>, StoreError> {
        if records.is_empty() {
            return Ok(Vec::new());
        }
        // Serialised before the transaction, so the write lock is held for SQL only.
        let reports_json = records
            .iter()
            .map(|record| {
                serde_json::to_string(record.report).map_err(|e| StoreError::Sql {
                    statement: "serialise the episode report".to_owned(),
                    message: e.to_string(),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        self.transaction(|tx| {
            let written = records
                .iter()
                .zip(&reports_json)
                .map(|(record, report_json)| write_in(tx, run_id, record, report_json))
                .collect::<Result<Vec<_>, _>>()?;
            count_run_results(tx, run_id)?;
            Ok(written)
        })
    }
}

fn write_in(
    tx: &mut dyn Sql,
    run_id: &str,
    record: &EpisodeRecord<'_>,
    report_json: &str,
) -> Result<bool, StoreError> {
    let identity = record.identity;
    let report = record.report;
    let result_id = identity.result_id();
    let now = now_rfc3339();
    let count = |severity: Severity| {
        Value::Int(Some(
            report
                .findings
                .iter()
                .filter(|f| f.severity == severity)
                .count() as i64,
        ))
    };
    let existed = !tx
        .query(
            "SELECT 1 FROM results WHERE result_id = $1",
            &[Value::text(&result_id)],
        )?
        .is_empty();
    tx.exec(
        "INSERT INTO results (result_id, dataset_path, dataset_format, episode_index, episode_id,
                              source, content_hash, spec_hash, checks, roboqc_version, verdict,
                              score, task, operator, session, success, fail_count, warn_count,
                              info_count, first_run_id, last_run_id, first_checked_at,
                              last_checked_at, times_checked, report_json)
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, $16, $17, $18,
                 $19, $20, $20, $21, $21, 1, $22)
         ON CONFLICT (result_id) DO UPDATE SET
             dataset_format = excluded.dataset_format,
             episode_index = excluded.episode_index,
             source = excluded.source,
             verdict = excluded.verdict,
             score = excluded.score,
             task = excluded.task,
             operator = excluded.operator,
             session = excluded.session,
             success = excluded.success,
             fail_count = excluded.fail_count,
             warn_count = excluded.warn_count,
             info_count = excluded.info_count,
             last_run_id = excluded.last_run_id,
             last_checked_at = excluded.last_checked_at,
             times_checked = results.times_checked + $23,
             report_json = excluded.report_json",
        &[
            Value::text(&result_id),
            Value::text(&identity.dataset_path),
            Value::text(record.dataset_format),
            Value::Int(Some(report.episode as i64)),
            Value::text(&identity.episode_id),
            Value::text(report.source.display().to_string()),
            Value::text(&identity.content_hash),
            Value::text(&identity.spec_hash),
            Value::text(&identity.checks),
            Value::text(&identity.roboqc_version),
            Value::text(report.verdict.as_str()),
            Value::Real(report.score),
            opt_text(report.task.as_deref()),
            opt_text(record.operator),
            opt_text(record.session),
            Value::Int(record.success.map(i64::from)),
            count(Severity::Fail),
            count(Severity::Warn),
            count(Severity::Info),
            Value::text(run_id),
            Value::text(&now),
            Value::text(report_json),
            Value::Int(Some(i64::from(!record.amends))),
        ],
    )?;
    let id = Value::text(&result_id);
    replace_findings_and_metrics(tx, &id, report, existed)?;
    link_to_run(tx, run_id, &id, &now, record.latency_secs)?;
    Ok(!existed)
}

/// Rows per multi-row `INSERT`: a result's findings and metrics go in a few statements, not one
/// each (a statement is a round trip on PostgreSQL and a VM run on SQLite; ten metrics a result
/// were most of its statements). Bounded so that few distinct texts reach the statement caches.
const ROWS_PER_INSERT: usize = 32;

/// `($1, $2, $3), ($1, $4, $5)` for two rows of two values each after the shared `$1`.
fn values_clause(rows: usize, width: usize) -> String {
    use std::fmt::Write as _;
    let mut sql = String::new();
    for row in 0..rows {
        sql.push_str(if row == 0 { "($1" } else { ", ($1" });
        for column in 0..width {
            let _ = write!(sql, ", ${}", 2 + row * width + column);
        }
        sql.push(')');
    }
    sql
}

/// Replaces the result's findings and metrics with the report's (a new result has none to
/// delete: two statements fewer).
fn replace_findings_and_metrics(
    tx: &mut dyn Sql,
    id: &Value,
    report: &EpisodeReport,
    existed: bool,
) -> Result<(), StoreError> {
    if existed {
        tx.exec(
            "DELETE FROM findings WHERE result_id = $1",
            std::slice::from_ref(id),
        )?;
        tx.exec(
            "DELETE FROM metrics WHERE result_id = $1",
            std::slice::from_ref(id),
        )?;
    }
    let findings: Vec<(usize, &Finding)> = report.findings.iter().enumerate().collect();
    for chunk in findings.chunks(ROWS_PER_INSERT) {
        let mut params = vec![id.clone()];
        for (seq, finding) in chunk {
            params.extend([
                Value::Int(Some(*seq as i64)),
                Value::text(finding.code),
                Value::text(finding.check),
                Value::text(finding.severity.as_str()),
                opt_text(finding.stream.as_deref()),
                Value::Real(finding.value.filter(|v| v.is_finite())),
                Value::Real(finding.threshold.filter(|v| v.is_finite())),
                opt_text(finding.unit.as_deref()),
                Value::Real(finding.range.as_ref().map(|r| r.start_secs)),
                Value::Real(finding.range.as_ref().map(|r| r.end_secs)),
                Value::text(&finding.message),
                Value::text(&finding.hint),
            ]);
        }
        tx.exec(
            &format!(
                "INSERT INTO findings (result_id, seq, code, check_name, severity, stream, value,
                                       threshold, unit, start_secs, end_secs, message, hint)
                 VALUES {}",
                values_clause(chunk.len(), 12)
            ),
            &params,
        )?;
    }
    let metrics: Vec<(&String, &f64)> = report
        .metrics
        .iter()
        .filter(|(_, v)| v.is_finite())
        .collect();
    for chunk in metrics.chunks(ROWS_PER_INSERT) {
        let mut params = vec![id.clone()];
        for (name, value) in chunk {
            params.extend([Value::text(*name), Value::Real(Some(**value))]);
        }
        tx.exec(
            &format!(
                "INSERT INTO metrics (result_id, name, value) VALUES {}",
                values_clause(chunk.len(), 2)
            ),
            &params,
        )?;
    }
    Ok(())
}

/// Records that `run_id` wrote the result.
fn link_to_run(
    tx: &mut dyn Sql,
    run_id: &str,
    id: &Value,
    now: &str,
    latency_secs: Option<f64>,
) -> Result<(), StoreError> {
    tx.exec(
        "INSERT INTO run_results (run_id, result_id, written_at, latency_secs)
         VALUES ($1, $2, $3, $4)
         ON CONFLICT (run_id, result_id) DO UPDATE SET
             written_at = excluded.written_at, latency_secs = excluded.latency_secs",
        &[
            Value::text(run_id),
            id.clone(),
            Value::text(now),
            Value::Real(latency_secs),
        ],
    )?;
    Ok(())
}

/// Refreshes the run's count of results, once per transaction (a count, not an increment, so
/// that rewriting a result the run already wrote does not count it twice).
fn count_run_results(tx: &mut dyn Sql, run_id: &str) -> Result<(), StoreError> {
    tx.exec(
        "UPDATE runs SET episodes_written =
             (SELECT COUNT(*) FROM run_results WHERE run_id = $1)
         WHERE run_id = $1",
        &[Value::text(run_id)],
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_clauses_share_the_first_parameter() {
        assert_eq!(values_clause(1, 2), "($1, $2, $3)");
        assert_eq!(values_clause(2, 2), "($1, $2, $3), ($1, $4, $5)");
    }
}
