//! Markdown for CI job summaries (GitHub's `$GITHUB_STEP_SUMMARY`, GitLab notes).

use std::fmt::Write as _;

use roboqc_findings::{Severity, Verdict};

use crate::model::Report;

fn escape(text: &str) -> String {
    text.replace('|', "\\|").replace('\n', " ")
}

/// Renders the report as Markdown.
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
    if let Some(top) = &s.top_action {
        let _ = writeln!(out, "> **First:** {}\n", escape(&top.message));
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
        .collect();
    if !flagged.is_empty() {
        let _ = writeln!(
            out,
            "| episode | verdict | score | findings |\n|---|---|---:|---|"
        );
        for episode in flagged {
            let findings: Vec<String> = episode
                .worst(Severity::Warn)
                .iter()
                .map(|f| format!("**{}** `{}`: {}", f.code, f.check, escape(&f.message)))
                .collect();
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
    out
}
