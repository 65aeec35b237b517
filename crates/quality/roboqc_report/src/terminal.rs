//! The terminal view: the most important action, a table of episodes, totals.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use comfy_table::{Cell, ContentArrangement, Table, presets::UTF8_FULL_CONDENSED};
use console::{Style, measure_text_width, style};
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
/// detection (`NO_COLOR`, not a TTY); widths are measured without the colour codes, and no
/// line ends in spaces.
#[expect(
    clippy::too_many_lines,
    reason = "one screen, top to bottom: heading, actions, two tables, totals"
)]
pub fn render_terminal(report: &Report, width: u16) -> String {
    let width = usize::from(width.max(40));
    let mut out = String::new();
    let summary = &report.summary;
    let heading = format!(
        "{} {} ({} {}), {} episodes checked, spec {}",
        style("roboqc").bold(),
        report.dataset.path.display(),
        report.dataset.format,
        report.dataset.format_version,
        summary.checked,
        report.spec_hash
    );
    push_wrapped(&mut out, &heading, width, 0, 2);
    out.push('\n');
    let shared: Vec<_> = summary
        .shared_findings
        .iter()
        .filter(|group| group.severity >= Severity::Warn)
        .collect();
    if !shared.is_empty() {
        let _ = writeln!(
            out,
            "{}",
            style("ON MOST EPISODES, ONE CAUSE EACH (listed once, not per episode):").bold()
        );
        for group in &shared {
            let label = verdict_style(if group.severity == Severity::Fail {
                Verdict::Fail
            } else {
                Verdict::Warn
            })
            .apply_to(group.severity.as_str().to_uppercase())
            .to_string();
            push_wrapped(
                &mut out,
                &format!("{label} {}", group.headline()),
                width,
                2,
                7,
            );
            if !group.hint.is_empty() {
                push_wrapped(&mut out, &format!("→ {}", group.hint), width, 7, 9);
            }
            if group.is_media() {
                push_wrapped(
                    &mut out,
                    "→ or check everything else without the videos: add --no-media",
                    width,
                    7,
                    9,
                );
            }
        }
        out.push('\n');
    }
    // After the shared findings, the next action in one line: its hint is in the table below.
    let action = if shared.is_empty() {
        summary
            .top_action
            .as_ref()
            .map(|top| (top, "FIRST", top.message.clone()))
    } else {
        summary.next_action.as_ref().map(|next| {
            let text = format!(
                "{} of {} episodes {} {} ({}), listed below",
                next.episodes,
                summary.checked,
                if next.severity == Severity::Fail {
                    "fail"
                } else {
                    "warn on"
                },
                next.check,
                next.code
            );
            (next, "THEN", text)
        })
    };
    if let Some((top, when, text)) = action {
        let label = if top.severity == Severity::Fail {
            style(format!("{when}, FIX:")).red().bold()
        } else {
            style(format!("{when}, REVIEW:")).yellow().bold()
        };
        push_wrapped(&mut out, &format!("{label} {text}"), width, 0, 2);
        out.push('\n');
    }
    let many = report.episodes.len() > LIST_ALL_UP_TO;
    let listed: Vec<_> = report
        .episodes
        .iter()
        .filter(|e| {
            !report.own_findings(e, Severity::Warn).is_empty()
                || (!many && e.verdict == Verdict::Pass)
        })
        .collect();
    if !listed.is_empty() {
        let mut table = Table::new();
        table
            .load_preset(UTF8_FULL_CONDENSED)
            .set_content_arrangement(ContentArrangement::Dynamic)
            .set_width(u16::try_from(width).unwrap_or(u16::MAX))
            .set_header(vec!["episode", "verdict", "worst findings, and what to do"]);
        // A hint already shown for an earlier episode is referred to, not repeated.
        let mut hinted: BTreeMap<&str, &str> = BTreeMap::new();
        for episode in &listed {
            let own = report.own_findings(episode, Severity::Warn);
            let mut text: Vec<String> = Vec::new();
            for f in own.iter().take(3) {
                text.push(format!("{} {}: {}", f.code, f.check, f.message));
                if f.hint.is_empty() {
                    continue;
                }
                if let Some(first) = hinted.get(f.hint.as_str()) {
                    text.push(format!("→ as for {first}"));
                } else {
                    text.push(format!("→ {}", f.hint));
                    hinted.insert(&f.hint, &episode.id);
                }
            }
            if own.len() > 3 {
                text.push(format!("… and {} more (--format json)", own.len() - 3));
            }
            let shared: std::collections::BTreeSet<&str> = episode
                .worst(Severity::Warn)
                .into_iter()
                .filter(|f| report.is_shared(episode, f))
                .map(|f| f.code)
                .collect();
            let id = if shared.is_empty() {
                episode.id.clone()
            } else {
                format!(
                    "{}\n+ {} (above)",
                    episode.id,
                    shared.into_iter().collect::<Vec<_>>().join(", ")
                )
            };
            table.add_row(vec![
                Cell::new(id),
                Cell::new(format!(
                    "{} {}",
                    verdict_style(episode.verdict)
                        .apply_to(episode.verdict.as_str().to_uppercase()),
                    episode
                        .score
                        .map_or_else(|| "–".to_owned(), |s| format!("{s:.2}"))
                )),
                Cell::new(text.join("\n")),
            ]);
        }
        out.push_str(&table.trim_fmt());
        out.push('\n');
    }
    let not_listed = report.episodes.len() - listed.len();
    if not_listed > 0 {
        let passing = if many { summary.pass } else { 0 };
        let mut parts = Vec::new();
        if passing > 0 {
            parts.push(format!("{passing} passing"));
        }
        if not_listed > passing {
            parts.push(format!(
                "{} flagged only by the findings on most episodes",
                not_listed - passing
            ));
        }
        let text = format!(
            "({not_listed} episodes not listed: {}; --format json or -o report.html lists all)",
            parts.join(", ")
        );
        push_wrapped(&mut out, &text, width, 0, 1);
    }
    if !summary.by_check.is_empty() {
        let mut table = Table::new();
        table
            .load_preset(UTF8_FULL_CONDENSED)
            .set_content_arrangement(ContentArrangement::Dynamic)
            .set_width(u16::try_from(width).unwrap_or(u16::MAX))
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
        out.push_str(&table.trim_fmt());
        out.push('\n');
    }
    out.push('\n');
    let total = format!(
        "{} {} pass, {} warn, {} fail{} — mean score {} — {:.2} s",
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
    push_wrapped(&mut out, &total, width, 0, 2);
    let left_out: std::collections::BTreeSet<&str> = report
        .episodes
        .iter()
        .flat_map(|e| e.components_left_out.keys().map(|c| c.as_str()))
        .collect();
    let notes: Vec<_> = summary
        .shared_findings
        .iter()
        .filter(|group| group.severity == Severity::Info)
        .collect();
    if !notes.is_empty() {
        out.push_str("notes on most episodes (info):\n");
        for group in notes {
            push_wrapped(&mut out, &group.headline(), width, 2, 4);
            if !group.hint.is_empty() {
                push_wrapped(&mut out, &format!("→ {}", group.hint), width, 4, 6);
            }
        }
    }
    if !left_out.is_empty() {
        let text = format!(
            "score components left out for some episodes: {} (see components_left_out in --format json)",
            left_out.into_iter().collect::<Vec<_>>().join(", ")
        );
        push_wrapped(&mut out, &text, width, 0, 2);
    }
    out
}

/// Appends `text` word-wrapped to `width` visible columns (colour codes do not count): the
/// first line indented by `first`, the others by `rest`; no line ends in a space.
fn push_wrapped(out: &mut String, text: &str, width: usize, first: usize, rest: usize) {
    let mut line = " ".repeat(first);
    let mut line_width = first;
    let mut empty = true;
    for word in text.split(' ').filter(|w| !w.is_empty()) {
        let word_width = measure_text_width(word);
        if !empty && line_width + 1 + word_width > width {
            out.push_str(&line);
            out.push('\n');
            line = " ".repeat(rest);
            line_width = rest;
            empty = true;
        }
        if !empty {
            line.push(' ');
            line_width += 1;
        }
        line.push_str(word);
        line_width += word_width;
        empty = false;
    }
    out.push_str(line.trim_end());
    out.push('\n');
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_counts_visible_columns_only() {
        console::set_colors_enabled(true);
        let red = style("FAIL").red().to_string();
        let mut out = String::new();
        push_wrapped(&mut out, &format!("{red} aaaa bbbb cccc"), 14, 0, 2);
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines.len(), 2, "{out:?}");
        assert_eq!(measure_text_width(lines[0]), 14);
        assert_eq!(lines[1], "  cccc");
    }
}
