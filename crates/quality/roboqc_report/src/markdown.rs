//! Markdown for CI job summaries (GitHub's `$GITHUB_STEP_SUMMARY`, GitLab notes).

use std::fmt::Write as _;

use roboqc_findings::{Severity, Verdict};

use crate::model::Report;

fn escape(text: &str) -> String {
    text.replace('|', "\\|").replace('\n', " ")
}

/// ` — hint`, or nothing.
fn hint(hint: &str) -> String {
    if hint.is_empty() {
        String::new()
    } else {
        format!(" — *{}*", escape(hint))
    }
}

/// Renders the report as Markdown.
#[expect(
    clippy::too_many_lines,
    reason = "one page, top to bottom: heading, shared findings, action, two tables"
)]
pub fn render_markdown(report: &Report) -> String {
    let s = &report.summary;
    let mut out = String::new();
    let _ = writeln!(out, "## roboqc: `{}`\n", report.dataset.path.display());
    let _ = writeln!(
        out,
        "{} {} · {} episodes checked · **{} pass, {} warn, {} fail**{} · mean score {} · spec `{}` · roboqc {}\n",
        report.dataset.format,
        report.dataset.format_version,
        s.checked,
        s.pass,
        s.warn,
        s.fail,
        if s.unreadable > 0 {
            format!(" ({} unreadable)", s.unreadable)
        } else {
            String::new()
        },
        s.mean_score
            .map_or_else(|| "n/a".to_owned(), |m| format!("{m:.2}")),
        report.spec_hash,
        report.roboqc_version
    );
    let shared: Vec<_> = s
        .shared_findings
        .iter()
        .filter(|group| group.severity >= Severity::Warn)
        .collect();
    if shared.is_empty() {
        if let Some(top) = &s.top_action {
            let _ = writeln!(out, "> **First:** {}\n", escape(&top.message));
        }
    } else {
        let _ = writeln!(out, "**On most episodes, one cause each:**\n");
        for group in &shared {
            let _ = writeln!(
                out,
                "- **{}** {} of {} episodes: **{}** `{}`: {}{}",
                group.severity.as_str().to_uppercase(),
                group.episodes,
                group.of,
                group.code,
                group.check,
                escape(&group.message),
                hint(&group.hint)
            );
        }
        out.push('\n');
        if let Some(next) = &s.next_action {
            let _ = writeln!(out, "> **Then:** {}\n", escape(&next.message));
        }
    }
    if !s.by_check.is_empty() {
        let _ = writeln!(out, "| check | fail | warn | info |\n|---|---:|---:|---:|");
        for (check, counts) in &s.by_check {
            let n = |sev| counts.get(&sev).copied().unwrap_or(0);
            let _ = writeln!(
                out,
                "| `{check}` | {} | {} | {} |",
                n(Severity::Fail),
                n(Severity::Warn),
                n(Severity::Info)
            );
        }
        out.push('\n');
    }
    let flagged: Vec<_> = report
        .episodes
        .iter()
        .filter(|e| e.verdict != Verdict::Pass)
        .filter(|e| !report.own_findings(e, Severity::Warn).is_empty())
        .collect();
    let only_shared = report
        .episodes
        .iter()
        .filter(|e| e.verdict != Verdict::Pass)
        .count()
        - flagged.len();
    if !flagged.is_empty() {
        let _ = writeln!(
            out,
            "| episode | verdict | score | findings |\n|---|---|---:|---|"
        );
        for episode in &flagged {
            let own = report.own_findings(episode, Severity::Warn);
            let mut findings: Vec<String> = own
                .iter()
                .map(|f| {
                    format!(
                        "**{}** `{}`: {}{}",
                        f.code,
                        f.check,
                        escape(&f.message),
                        hint(&f.hint)
                    )
                })
                .collect();
            if own.len() < episode.worst(Severity::Warn).len() {
                findings.push("+ the findings on most episodes, above".to_owned());
            }
            let _ = writeln!(
                out,
                "| {} | {} | {} | {} |",
                episode.id,
                episode.verdict.as_str(),
                episode
                    .score
                    .map_or_else(|| "–".to_owned(), |v| format!("{v:.2}")),
                findings.join("<br>")
            );
        }
    }
    if only_shared > 0 {
        let _ = writeln!(
            out,
            "\n{only_shared} flagged episodes not listed: their only findings are the ones on most episodes, above."
        );
    }
    out
}
