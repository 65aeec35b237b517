//! The terminal view: the most important action, a table of episodes, totals.

use std::fmt::Write as _;

use comfy_table::{Cell, ContentArrangement, Table, presets::UTF8_FULL_CONDENSED};
use console::{Style, style};
use roboqc_findings::{Severity, Verdict};

use crate::model::Report;

/// Episodes listed in full up to this many; beyond it only warned and failed ones are listed.
const LIST_ALL_UP_TO: usize = 40;

fn verdict_style(verdict: Verdict) -> Style {
    match verdict {
        Verdict::Pass => Style::new().green().bold(),
        Verdict::Warn => Style::new().yellow().bold(),
        Verdict::Fail => Style::new().red().bold(),
    }
}

/// Renders the report for a terminal `width` columns wide. Colour follows `console`'s own
/// detection (`NO_COLOR`, not a TTY).
#[expect(
    clippy::too_many_lines,
    reason = "one screen, top to bottom: heading, action, two tables, totals"
)]
pub fn render_terminal(report: &Report, width: u16) -> String {
    let mut out = String::new();
    let summary = &report.summary;
    let _ = write!(
        out,
        "{} {} ({} {}), {} episodes checked, spec {}\n\n",
        style("roboqc").bold(),
        report.dataset.path.display(),
        report.dataset.format,
        report.dataset.format_version,
        summary.checked,
        report.spec_hash
    );
    if let Some(top) = &summary.top_action {
        let label = if top.severity == Severity::Fail {
            style("FIRST, FIX:").red().bold()
        } else {
            style("FIRST, REVIEW:").yellow().bold()
        };
        let _ = write!(out, "{label} {}\n\n", top.message);
    }
    let listed: Vec<_> = if report.episodes.len() <= LIST_ALL_UP_TO {
        report.episodes.iter().collect()
    } else {
        report
            .episodes
            .iter()
            .filter(|e| e.verdict != Verdict::Pass)
            .collect()
    };
    if !listed.is_empty() {
        let mut table = Table::new();
        table
            .load_preset(UTF8_FULL_CONDENSED)
            .set_content_arrangement(ContentArrangement::Dynamic)
            .set_width(width)
            .set_header(vec!["episode", "verdict", "score", "worst findings"]);
        for episode in listed {
            let worst = episode.worst(Severity::Warn);
            let mut text: Vec<String> = worst
                .iter()
                .take(3)
                .map(|f| format!("{} {}: {}", f.code, f.check, f.message))
                .collect();
            if worst.len() > 3 {
                text.push(format!("… and {} more", worst.len() - 3));
            }
            table.add_row(vec![
                Cell::new(&episode.id),
                Cell::new(
                    verdict_style(episode.verdict)
                        .apply_to(episode.verdict.as_str().to_uppercase())
                        .to_string(),
                ),
                Cell::new(
                    episode
                        .score
                        .map_or_else(|| "–".to_owned(), |s| format!("{s:.2}")),
                ),
                Cell::new(text.join("\n")),
            ]);
        }
        out.push_str(&table.to_string());
        out.push('\n');
        if report.episodes.len() > LIST_ALL_UP_TO {
            let _ = writeln!(
                out,
                "({} passing episodes not listed; use --format json for all)",
                summary.pass
            );
        }
    }
    if !summary.by_check.is_empty() {
        let mut table = Table::new();
        table
            .load_preset(UTF8_FULL_CONDENSED)
            .set_content_arrangement(ContentArrangement::Dynamic)
            .set_width(width)
            .set_header(vec!["check", "fail", "warn", "info"]);
        for (check, counts) in &summary.by_check {
            let n = |s| counts.get(&s).copied().unwrap_or(0).to_string();
            table.add_row(vec![
                check.clone(),
                n(Severity::Fail),
                n(Severity::Warn),
                n(Severity::Info),
            ]);
        }
        out.push_str("\nepisodes per check and severity:\n");
        out.push_str(&table.to_string());
        out.push('\n');
    }
    let _ = write!(
        out,
        "\n{} {} pass, {} warn, {} fail{} — mean score {} — {:.2} s\n",
        style("total:").bold(),
        style(summary.pass).green().bold(),
        style(summary.warn).yellow().bold(),
        style(summary.fail).red().bold(),
        if summary.unreadable > 0 {
            format!(" ({} unreadable)", summary.unreadable)
        } else {
            String::new()
        },
        summary
            .mean_score
            .map_or_else(|| "n/a".to_owned(), |s| format!("{s:.2}")),
        summary.elapsed_secs
    );
    let left_out: std::collections::BTreeSet<&str> = report
        .episodes
        .iter()
        .flat_map(|e| e.components_left_out.keys().map(|c| c.as_str()))
        .collect();
    if !left_out.is_empty() {
        let _ = writeln!(
            out,
            "score components left out for some episodes: {} (see components_left_out in --format json)",
            left_out.into_iter().collect::<Vec<_>>().join(", ")
        );
    }
    out
}
