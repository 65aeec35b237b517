//! `roboqc history` and `roboqc show`: the quality database read back, as tables or JSON.

use std::io::Write;

use anyhow::{Context, Result, bail};
use comfy_table::{ContentArrangement, Table, presets::UTF8_FULL_CONDENSED};
use roboqc_store::{GroupBy, HistoryFilter};
use serde::Serialize;

use crate::cli::{GroupByArg, HistoryArgs, ListFormat, ShowArgs};
use crate::commands::info::terminal_width;
use roboqc_pipeline::dataset_key;

fn table(header: Vec<&str>) -> Table {
    let mut table = Table::new();
    table
        .load_preset(UTF8_FULL_CONDENSED)
        .set_content_arrangement(ContentArrangement::Dynamic)
        .set_width(terminal_width())
        .set_header(header);
    table
}

/// `--since 7d`, `--since 2026-12-01` or a full RFC 3339 time → the RFC 3339 lower bound.
fn since(text: &str) -> Result<String> {
    if let Ok(duration) = humantime::parse_duration(text) {
        let at = std::time::SystemTime::now()
            .checked_sub(duration)
            .context("--since reaches before 1970")?;
        return Ok(humantime::format_rfc3339_millis(at).to_string());
    }
    let is_date = text.len() >= 10
        && text.is_char_boundary(10)
        && humantime::parse_rfc3339_weak(&format!("{}T00:00:00Z", &text[..10])).is_ok();
    if is_date {
        return Ok(text.to_owned());
    }
    bail!(
        "--since {text:?} is neither a duration nor a date\nhint: use a duration like 7d or 12h, or a date like 2026-12-01"
    )
}

fn percent(rate: f64) -> String {
    format!("{:.0}%", rate * 100.0)
}

fn score(score: Option<f64>) -> String {
    score.map_or_else(|| "—".to_owned(), |s| format!("{s:.2}"))
}

#[derive(Serialize)]
struct HistoryJson<'a> {
    runs: &'a [roboqc_store::RunRow],
    by: &'static str,
    groups: &'a [roboqc_store::GroupRow],
}

/// `roboqc history`.
pub fn history(args: &HistoryArgs, stdout: &mut impl Write) -> Result<()> {
    let mut store = args.db.choice().open_existing()?;
    let filter = HistoryFilter {
        dataset_path: args.dataset.as_deref().map(dataset_key),
        since: args.since.as_deref().map(since).transpose()?,
    };
    let (by, by_name) = match args.by {
        GroupByArg::Day => (GroupBy::Day, "day"),
        GroupByArg::Operator => (GroupBy::Operator, "operator"),
        GroupByArg::Task => (GroupBy::Task, "task"),
        GroupByArg::Session => (GroupBy::Session, "session"),
        GroupByArg::Dataset => (GroupBy::Dataset, "dataset"),
    };
    let runs = store.recent_runs(args.runs, &filter)?;
    let groups = store.pass_rates(by, &filter)?;
    if args.format == ListFormat::Json {
        let json = serde_json::to_string_pretty(&HistoryJson {
            runs: &runs,
            by: by_name,
            groups: &groups,
        })?;
        writeln!(stdout, "{json}")?;
        return Ok(());
    }
    if runs.is_empty() {
        writeln!(
            stdout,
            "No runs in {}{}.",
            store.location().display(),
            if filter.dataset_path.is_some() || filter.since.is_some() {
                " that match the filters"
            } else {
                ""
            }
        )?;
        return Ok(());
    }
    writeln!(stdout, "Recent runs ({}):", store.location().display())?;
    let mut runs_table = table(vec![
        "started (UTC)",
        "command",
        "status",
        "dataset",
        "episodes",
        "pass",
        "warn",
        "fail",
    ]);
    for run in &runs {
        let status = if run.status == "running" {
            "running or interrupted".to_owned()
        } else {
            run.status.clone()
        };
        runs_table.add_row(vec![
            run.started_at
                .get(..19)
                .unwrap_or(&run.started_at)
                .replace('T', " "),
            run.command.clone(),
            status,
            run.dataset_path.clone(),
            run.episodes.to_string(),
            run.pass.to_string(),
            run.warn.to_string(),
            run.fail.to_string(),
        ]);
    }
    writeln!(stdout, "{runs_table}")?;
    writeln!(
        stdout,
        "\nPass rate by {by_name} (each episode counted once, by its latest result):"
    )?;
    let mut groups_table = table(vec![
        by_name,
        "episodes",
        "pass",
        "warn",
        "fail",
        "pass rate",
        "mean score",
    ]);
    for group in &groups {
        groups_table.add_row(vec![
            group
                .group
                .clone()
                .unwrap_or_else(|| "(not recorded)".to_owned()),
            group.episodes.to_string(),
            group.pass.to_string(),
            group.warn.to_string(),
            group.fail.to_string(),
            percent(group.pass_rate),
            score(group.mean_score),
        ]);
    }
    writeln!(stdout, "{groups_table}")?;
    Ok(())
}

/// The dataset `roboqc show` means: `--dataset`, else the one that has the episode and was
/// checked last (the others are named on stderr).
fn dataset_of(store: &mut roboqc_store::Store, args: &ShowArgs) -> Result<String> {
    if let Some(path) = &args.dataset {
        return Ok(dataset_key(path));
    }
    let datasets = store.datasets_with_episode(&args.episode)?;
    match datasets.as_slice() {
        [] => bail!(
            "no result for episode {:?} in {}\nhint: give the episode's id (episode_000003, demo_3) or index, as `roboqc check` reports it",
            args.episode,
            store.location().display()
        ),
        [only] => Ok(only.clone()),
        [latest, others @ ..] => {
            eprintln!(
                "note: episode {:?} is in {} datasets; showing {latest} (checked last). Pass --dataset to choose: {}",
                args.episode,
                datasets.len(),
                others.join(", ")
            );
            Ok(latest.clone())
        }
    }
}

/// `roboqc show EPISODE`.
pub fn show(args: &ShowArgs, stdout: &mut impl Write) -> Result<()> {
    let mut store = args.db.choice().open_existing()?;
    let dataset = dataset_of(&mut store, args)?;
    let Some(history) = store.episode_history(&dataset, &args.episode)? else {
        bail!(
            "no result for episode {:?} of {dataset} in {}\nhint: `roboqc history --by dataset` lists the datasets it holds",
            args.episode,
            store.location().display()
        );
    };
    if args.format == ListFormat::Json {
        writeln!(stdout, "{}", serde_json::to_string_pretty(&history)?)?;
        return Ok(());
    }
    let current = &history.current;
    writeln!(
        stdout,
        "{} {} of {}: {} (score {}), checked {} time(s), last {} (roboqc {}, spec {})",
        current.episode_id,
        current.episode_index,
        current.dataset_path,
        current.verdict.to_uppercase(),
        score(current.score),
        current.times_checked,
        current.last_checked_at,
        current.roboqc_version,
        current.spec_hash.get(..12).unwrap_or(&current.spec_hash),
    )?;
    if history.findings.is_empty() {
        writeln!(stdout, "No findings.")?;
    } else {
        // Worst first; one block per finding, so long messages stay readable in any width.
        let rank = |severity: &str| match severity {
            "fail" => 0,
            "warn" => 1,
            _ => 2,
        };
        let mut findings: Vec<_> = history.findings.iter().collect();
        findings.sort_by_key(|f| rank(&f.severity));
        for finding in findings {
            let range = match (finding.start_secs, finding.end_secs) {
                (Some(a), Some(b)) => format!("  {a:.2}–{b:.2} s"),
                _ => String::new(),
            };
            writeln!(
                stdout,
                "\n{:<4}  {} {}  {}{range}\n      {}\n      hint: {}",
                finding.severity.to_uppercase(),
                finding.code,
                finding.check,
                finding.stream.as_deref().unwrap_or("(episode)"),
                finding.message,
                finding.hint
            )?;
        }
    }
    if !history.earlier.is_empty() {
        writeln!(
            stdout,
            "\nEarlier results (other file contents, spec or roboqc version):"
        )?;
        let mut earlier = table(vec![
            "last checked",
            "verdict",
            "score",
            "spec",
            "roboqc",
            "content",
        ]);
        for result in &history.earlier {
            earlier.add_row(vec![
                result.last_checked_at.clone(),
                result.verdict.clone(),
                score(result.score),
                result
                    .spec_hash
                    .get(..12)
                    .unwrap_or(&result.spec_hash)
                    .to_owned(),
                result.roboqc_version.clone(),
                result
                    .content_hash
                    .get(..12)
                    .unwrap_or(&result.content_hash)
                    .to_owned(),
            ]);
        }
        writeln!(stdout, "{earlier}")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn since_accepts_durations_and_dates() {
        assert!(since("7d").unwrap().starts_with("20"));
        assert_eq!(since("2026-12-01").unwrap(), "2026-12-01");
        assert!(since("last tuesday").is_err());
    }
}
