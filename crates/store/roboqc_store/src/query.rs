//! Reading the database back: recent runs, pass rates grouped by day / operator / task /
//! session / dataset, and one episode's findings with its earlier results.
//!
//! "Current" results: an episode can have several results (one per version of its files, spec
//! or roboqc). Pass rates count each episode once, by its most recently checked result.

use serde::Serialize;

use crate::sql::{Row, Value};
use crate::{Store, StoreError};

/// One run.
#[derive(Debug, Clone, Serialize)]
pub struct RunRow {
    /// Its id.
    pub run_id: String,
    /// `check` or `watch`.
    pub command: String,
    /// `complete`, `stopped`, `running` (still going, or killed: see `finished_at`).
    pub status: String,
    /// Start, RFC 3339 UTC.
    pub started_at: String,
    /// End, when it ended cleanly.
    pub finished_at: Option<String>,
    /// The dataset.
    pub dataset_path: String,
    /// Spec hash.
    pub spec_hash: String,
    /// roboqc version.
    pub roboqc_version: String,
    /// Episode results it wrote.
    pub episodes: i64,
    /// Of those: passed, warned, failed.
    pub pass: i64,
    /// Warned.
    pub warn: i64,
    /// Failed.
    pub fail: i64,
}

/// What to group pass rates by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GroupBy {
    /// The UTC day the current result was first checked.
    Day,
    /// The operator.
    Operator,
    /// The task.
    Task,
    /// The recording session.
    Session,
    /// The dataset path.
    Dataset,
}

impl GroupBy {
    fn column(self) -> &'static str {
        match self {
            Self::Day => "substr(r.first_checked_at, 1, 10)",
            Self::Operator => "r.operator",
            Self::Task => "r.task",
            Self::Session => "r.session",
            Self::Dataset => "r.dataset_path",
        }
    }
}

/// Which results to count.
#[derive(Debug, Clone, Default)]
pub struct HistoryFilter {
    /// Only this dataset (absolute path).
    pub dataset_path: Option<String>,
    /// Only results checked at or after this RFC 3339 time.
    pub since: Option<String>,
}

/// Pass rate of one group.
#[derive(Debug, Clone, Serialize)]
pub struct GroupRow {
    /// The group's value (`None`: the datasets do not record it).
    pub group: Option<String>,
    /// Episodes.
    pub episodes: i64,
    /// Passed.
    pub pass: i64,
    /// Warned.
    pub warn: i64,
    /// Failed.
    pub fail: i64,
    /// `pass / episodes`.
    pub pass_rate: f64,
    /// Mean score of those with one.
    pub mean_score: Option<f64>,
}

/// One stored result.
#[derive(Debug, Clone, Serialize)]
pub struct ResultRow {
    /// Its key.
    pub result_id: String,
    /// The dataset.
    pub dataset_path: String,
    /// Episode index.
    pub episode_index: i64,
    /// Episode id.
    pub episode_id: String,
    /// Verdict.
    pub verdict: String,
    /// Score.
    pub score: Option<f64>,
    /// Task.
    pub task: Option<String>,
    /// Operator.
    pub operator: Option<String>,
    /// Spec hash.
    pub spec_hash: String,
    /// roboqc version.
    pub roboqc_version: String,
    /// Content hash of the episode's files.
    pub content_hash: String,
    /// First checked.
    pub first_checked_at: String,
    /// Last checked.
    pub last_checked_at: String,
    /// How many times this identity was checked.
    pub times_checked: i64,
}

/// One stored finding.
#[derive(Debug, Clone, Serialize)]
pub struct StoredFinding {
    /// Check code.
    pub code: String,
    /// Check name.
    pub check: String,
    /// Severity.
    pub severity: String,
    /// Stream.
    pub stream: Option<String>,
    /// Measured value.
    pub value: Option<f64>,
    /// Threshold crossed.
    pub threshold: Option<f64>,
    /// Unit of both.
    pub unit: Option<String>,
    /// Start of the range, seconds.
    pub start_secs: Option<f64>,
    /// End of the range, seconds.
    pub end_secs: Option<f64>,
    /// Message.
    pub message: String,
    /// Hint.
    pub hint: String,
}

/// An episode's current result, its findings and metrics, and its earlier results.
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeHistory {
    /// The most recently checked result.
    pub current: ResultRow,
    /// Its findings, in check order.
    pub findings: Vec<StoredFinding>,
    /// Its metrics, by name.
    pub metrics: Vec<(String, f64)>,
    /// Earlier results of the same episode (other file contents, spec or version), newest
    /// first.
    pub earlier: Vec<ResultRow>,
}

fn text(row: &Row, i: usize) -> String {
    row.get(i)
        .and_then(Value::as_text)
        .unwrap_or_default()
        .to_owned()
}
fn opt_text(row: &Row, i: usize) -> Option<String> {
    row.get(i).and_then(Value::as_text).map(str::to_owned)
}
fn int(row: &Row, i: usize) -> i64 {
    row.get(i).and_then(Value::as_int).unwrap_or_default()
}
fn real(row: &Row, i: usize) -> Option<f64> {
    row.get(i).and_then(Value::as_real)
}

const CURRENT: &str = "NOT EXISTS (SELECT 1 FROM results n
     WHERE n.dataset_path = r.dataset_path AND n.episode_id = r.episode_id
       AND (n.last_checked_at > r.last_checked_at
            OR (n.last_checked_at = r.last_checked_at AND n.result_id > r.result_id)))";

const RESULT_COLUMNS: &str = "r.result_id, r.dataset_path, r.episode_index, r.episode_id,
     r.verdict, r.score, r.task, r.operator, r.spec_hash, r.roboqc_version, r.content_hash,
     r.first_checked_at, r.last_checked_at, r.times_checked";

fn result_row(row: &Row) -> ResultRow {
    ResultRow {
        result_id: text(row, 0),
        dataset_path: text(row, 1),
        episode_index: int(row, 2),
        episode_id: text(row, 3),
        verdict: text(row, 4),
        score: real(row, 5),
        task: opt_text(row, 6),
        operator: opt_text(row, 7),
        spec_hash: text(row, 8),
        roboqc_version: text(row, 9),
        content_hash: text(row, 10),
        first_checked_at: text(row, 11),
        last_checked_at: text(row, 12),
        times_checked: int(row, 13),
    }
}

impl Store {
    /// The most recent runs, newest first.
    pub fn recent_runs(
        &mut self,
        limit: usize,
        filter: &HistoryFilter,
    ) -> Result<Vec<RunRow>, StoreError> {
        let rows = self.reader().query(
            "SELECT u.run_id, u.command, u.status, u.started_at, u.finished_at, u.dataset_path,
                    u.spec_hash, u.roboqc_version,
                    CAST(COUNT(r.result_id) AS BIGINT),
                    CAST(COALESCE(SUM(CASE WHEN r.verdict = 'pass' THEN 1 ELSE 0 END), 0) AS BIGINT),
                    CAST(COALESCE(SUM(CASE WHEN r.verdict = 'warn' THEN 1 ELSE 0 END), 0) AS BIGINT),
                    CAST(COALESCE(SUM(CASE WHEN r.verdict = 'fail' THEN 1 ELSE 0 END), 0) AS BIGINT)
             FROM runs u
             LEFT JOIN run_results rr ON rr.run_id = u.run_id
             LEFT JOIN results r ON r.result_id = rr.result_id
             WHERE ($1 = '' OR u.dataset_path = $1) AND ($2 = '' OR u.started_at >= $2)
             GROUP BY u.run_id, u.command, u.status, u.started_at, u.finished_at, u.dataset_path,
                      u.spec_hash, u.roboqc_version
             ORDER BY u.started_at DESC, u.run_id DESC
             LIMIT $3",
            &[
                Value::text(filter.dataset_path.clone().unwrap_or_default()),
                Value::text(filter.since.clone().unwrap_or_default()),
                Value::Int(Some(limit as i64)),
            ],
        )?;
        Ok(rows
            .iter()
            .map(|row| RunRow {
                run_id: text(row, 0),
                command: text(row, 1),
                status: text(row, 2),
                started_at: text(row, 3),
                finished_at: opt_text(row, 4),
                dataset_path: text(row, 5),
                spec_hash: text(row, 6),
                roboqc_version: text(row, 7),
                episodes: int(row, 8),
                pass: int(row, 9),
                warn: int(row, 10),
                fail: int(row, 11),
            })
            .collect())
    }

    /// Pass rates of the current results, grouped.
    pub fn pass_rates(
        &mut self,
        by: GroupBy,
        filter: &HistoryFilter,
    ) -> Result<Vec<GroupRow>, StoreError> {
        let column = by.column();
        let sql = format!(
            "SELECT {column},
                    CAST(COUNT(*) AS BIGINT),
                    CAST(SUM(CASE WHEN r.verdict = 'pass' THEN 1 ELSE 0 END) AS BIGINT),
                    CAST(SUM(CASE WHEN r.verdict = 'warn' THEN 1 ELSE 0 END) AS BIGINT),
                    CAST(SUM(CASE WHEN r.verdict = 'fail' THEN 1 ELSE 0 END) AS BIGINT),
                    CAST(AVG(r.score) AS DOUBLE PRECISION)
             FROM results r
             WHERE {CURRENT}
               AND ($1 = '' OR r.dataset_path = $1) AND ($2 = '' OR r.last_checked_at >= $2)
             GROUP BY {column}
             ORDER BY {column}"
        );
        let rows = self.reader().query(
            &sql,
            &[
                Value::text(filter.dataset_path.clone().unwrap_or_default()),
                Value::text(filter.since.clone().unwrap_or_default()),
            ],
        )?;
        Ok(rows
            .iter()
            .map(|row| {
                let episodes = int(row, 1);
                let pass = int(row, 2);
                GroupRow {
                    group: opt_text(row, 0),
                    episodes,
                    pass,
                    warn: int(row, 3),
                    fail: int(row, 4),
                    pass_rate: if episodes > 0 {
                        pass as f64 / episodes as f64
                    } else {
                        0.0
                    },
                    mean_score: real(row, 5).map(|s| (s * 1000.0).round() / 1000.0),
                }
            })
            .collect())
    }

    /// Every dataset that has a result for `episode` (an id like `episode_000003` / `demo_3`,
    /// or an index), most recently checked first.
    pub fn datasets_with_episode(&mut self, episode: &str) -> Result<Vec<String>, StoreError> {
        let rows = self.reader().query(
            "SELECT r.dataset_path, MAX(r.last_checked_at) AS latest FROM results r
             WHERE r.episode_id = $1 OR CAST(r.episode_index AS TEXT) = $1
             GROUP BY r.dataset_path ORDER BY latest DESC",
            &[Value::text(episode)],
        )?;
        Ok(rows.iter().map(|row| text(row, 0)).collect())
    }

    /// One episode of one dataset: its current result with findings, and earlier results.
    /// `None` when the database has no result for it.
    pub fn episode_history(
        &mut self,
        dataset_path: &str,
        episode: &str,
    ) -> Result<Option<EpisodeHistory>, StoreError> {
        let sql = format!(
            "SELECT {RESULT_COLUMNS} FROM results r
             WHERE r.dataset_path = $1 AND (r.episode_id = $2 OR CAST(r.episode_index AS TEXT) = $2)
             ORDER BY r.last_checked_at DESC, r.result_id DESC"
        );
        let rows = self
            .reader()
            .query(&sql, &[Value::text(dataset_path), Value::text(episode)])?;
        let mut results = rows.iter().map(result_row);
        let Some(current) = results.next() else {
            return Ok(None);
        };
        let earlier = results.collect();
        let id = [Value::text(&current.result_id)];
        let findings = self
            .reader()
            .query(
                "SELECT code, check_name, severity, stream, value, threshold, unit, start_secs,
                        end_secs, message, hint
                 FROM findings WHERE result_id = $1 ORDER BY seq",
                &id,
            )?
            .iter()
            .map(|row| StoredFinding {
                code: text(row, 0),
                check: text(row, 1),
                severity: text(row, 2),
                stream: opt_text(row, 3),
                value: real(row, 4),
                threshold: real(row, 5),
                unit: opt_text(row, 6),
                start_secs: real(row, 7),
                end_secs: real(row, 8),
                message: text(row, 9),
                hint: text(row, 10),
            })
            .collect();
        let metrics = self
            .reader()
            .query(
                "SELECT name, value FROM metrics WHERE result_id = $1 ORDER BY name",
                &id,
            )?
            .iter()
            .map(|row| (text(row, 0), real(row, 1).unwrap_or(f64::NAN)))
            .collect();
        Ok(Some(EpisodeHistory {
            current,
            findings,
            metrics,
            earlier,
        }))
    }

    /// Every stored result with its findings and metrics, as comparable text lines without
    /// the bookkeeping that differs between runs (run ids, times, counts of checks). Two
    /// databases that hold the same results give the same lines; the kill-and-rerun tests
    /// compare them.
    pub fn content_digest(&mut self) -> Result<Vec<String>, StoreError> {
        let mut lines: Vec<String> = Vec::new();
        for row in self.reader().query(
            "SELECT result_id, dataset_path, episode_id, verdict, score, fail_count, warn_count,
                    info_count, report_json
             FROM results ORDER BY result_id",
            &[],
        )? {
            lines.push(format!(
                "result {} {} {} {} {:?} {} {} {} {}",
                text(&row, 0),
                text(&row, 1),
                text(&row, 2),
                text(&row, 3),
                real(&row, 4),
                int(&row, 5),
                int(&row, 6),
                int(&row, 7),
                text(&row, 8)
            ));
        }
        for row in self.reader().query(
            "SELECT result_id, seq, code, severity, stream, value, message FROM findings
             ORDER BY result_id, seq",
            &[],
        )? {
            lines.push(format!(
                "finding {} {} {} {} {:?} {:?} {}",
                text(&row, 0),
                int(&row, 1),
                text(&row, 2),
                text(&row, 3),
                opt_text(&row, 4),
                real(&row, 5),
                text(&row, 6)
            ));
        }
        for row in self.reader().query(
            "SELECT result_id, name, value FROM metrics ORDER BY result_id, name",
            &[],
        )? {
            lines.push(format!(
                "metric {} {} {:?}",
                text(&row, 0),
                text(&row, 1),
                real(&row, 2)
            ));
        }
        Ok(lines)
    }
}
