//! The HTML report: one self-contained file for people, that opens offline and can be mailed or
//! attached to a CI run. Summary and the actions first, then a sortable table of episodes, then
//! every episode with every finding (its hint and time range), the episode's thumbnail
//! (embedded as a base64 PNG) and, for findings the pipeline cut an excerpt for, a small inline
//! SVG plot of the signal around the flagged window.
//!
//! No JavaScript library and nothing fetched: the plots are SVG polylines written here, the
//! sorting is a dozen lines of inline script. What this module does not do: read files (the
//! thumbnails come in as bytes) or decide anything the other renderings do not.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use base64::Engine as _;
use roboqc_findings::{EpisodeReport, Excerpt, Finding, FrameRange, Severity, Verdict};

use crate::model::Report;

/// Plot size in SVG user units (the SVG scales to the page width).
const PLOT_WIDTH: f64 = 640.0;
const PLOT_HEIGHT: f64 = 150.0;
/// Room for the axis labels.
const PLOT_LEFT: f64 = 56.0;
const PLOT_BOTTOM: f64 = 18.0;
/// One colour per drawn column.
const COLOURS: [&str; 4] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"];

const STYLE: &str = "
body{font:14px/1.45 system-ui,-apple-system,'Segoe UI',sans-serif;margin:0 auto;max-width:1100px;padding:1em 1.5em;color:#222}
h1{font-size:1.5em;margin:.2em 0}h2{margin-top:1.6em;border-bottom:1px solid #ddd}h3{margin:.2em 0}
code{background:#f3f3f3;padding:0 .25em;border-radius:3px}
.meta{color:#555}.cards{display:flex;gap:1em;margin:1em 0}
.card{border:1px solid #ddd;border-radius:6px;padding:.5em 1em;min-width:6em;text-align:center}
.card b{display:block;font-size:1.6em}
.pass{color:#1a7f37}.warn{color:#9a6700}.fail{color:#cf222e}.info{color:#57606a}
.badge{display:inline-block;font-weight:600;font-size:.8em;padding:0 .45em;border-radius:3px;color:#fff}
.badge.pass{background:#1a7f37}.badge.warn{background:#bf8700}.badge.fail{background:#cf222e}.badge.info{background:#6e7781}
table{border-collapse:collapse;width:100%}th,td{border-bottom:1px solid #e5e5e5;padding:.3em .5em;text-align:left;vertical-align:top}
th{background:#f6f8fa;cursor:pointer;user-select:none;white-space:nowrap}th:after{content:' \\2195';color:#aaa}
td.num{text-align:right;font-variant-numeric:tabular-nums}td.task{min-width:10em}
.action{border-left:4px solid #cf222e;background:#fff5f5;padding:.5em 1em;margin:.5em 0}
.action.warn{border-color:#bf8700;background:#fffbea}.action.info{border-color:#6e7781;background:#f6f8fa}
.episode{border:1px solid #ddd;border-radius:6px;padding:.6em 1em;margin:1em 0}
.finding{margin:.6em 0;padding-left:.6em;border-left:3px solid #ddd}
.finding.shared{opacity:.75}.hint{color:#333}.hint:before{content:'\\2192  '}
.where{color:#555;font-size:.9em}
img.thumb{max-width:100%;image-rendering:pixelated;border:1px solid #ddd;margin:.3em 0}
svg.plot{width:100%;max-width:720px;height:auto;display:block;margin:.3em 0}
svg.plot text{font:10px sans-serif;fill:#555}
";

const SCRIPT: &str = "
document.querySelectorAll('table.sortable').forEach(function(table){
  table.querySelectorAll('th').forEach(function(th,i){
    th.addEventListener('click',function(){
      var body=table.tBodies[0],rows=Array.prototype.slice.call(body.rows);
      var asc=th.getAttribute('data-asc')!=='1';th.setAttribute('data-asc',asc?'1':'0');
      rows.sort(function(a,b){
        var x=a.cells[i].getAttribute('data-v')||a.cells[i].textContent;
        var y=b.cells[i].getAttribute('data-v')||b.cells[i].textContent;
        var nx=parseFloat(x),ny=parseFloat(y);
        var r=(!isNaN(nx)&&!isNaN(ny))?nx-ny:x.localeCompare(y);
        return asc?r:-r;
      });
      rows.forEach(function(row){body.appendChild(row);});
    });
  });
});
";

/// Text for HTML element content and attribute values.
fn esc(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// An id usable in `href="#…"`.
fn anchor(id: &str) -> String {
    let name: String = id
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    format!("ep-{name}")
}

fn verdict_class(verdict: Verdict) -> &'static str {
    match verdict {
        Verdict::Pass => "pass",
        Verdict::Warn => "warn",
        Verdict::Fail => "fail",
    }
}

fn score_text(score: Option<f64>) -> String {
    score.map_or_else(|| "–".to_owned(), |s| format!("{s:.2}"))
}

/// Renders the report as one self-contained HTML page. `thumbnails` holds each episode's
/// thumbnail PNG by episode id, to embed.
pub fn render_html(report: &Report, thumbnails: &BTreeMap<String, Vec<u8>>) -> String {
    let mut out = String::new();
    let s = &report.summary;
    let path = report.dataset.path.display().to_string();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <link rel=\"icon\" href=\"data:,\">\n<title>roboqc: {}</title>\n<style>{STYLE}</style>\n\
         </head>\n<body>\n",
        esc(&path)
    );
    let _ = writeln!(
        out,
        "<h1>roboqc report</h1>\n<p class=\"meta\"><code>{}</code> · {} {} · {} of {} episodes checked · spec <code>{}</code> · roboqc {} · {:.2} s</p>",
        esc(&path),
        esc(&report.dataset.format),
        esc(&report.dataset.format_version),
        s.checked,
        report.dataset.episodes,
        esc(&report.spec_hash),
        esc(&report.roboqc_version),
        s.elapsed_secs
    );
    let _ = writeln!(
        out,
        "<div class=\"cards\"><div class=\"card pass\"><b>{}</b>pass</div><div class=\"card warn\"><b>{}</b>warn</div><div class=\"card fail\"><b>{}</b>fail</div><div class=\"card\"><b>{}</b>unreadable</div><div class=\"card\"><b>{}</b>mean score</div></div>",
        s.pass,
        s.warn,
        s.fail,
        s.unreadable,
        score_text(s.mean_score)
    );
    actions(&mut out, report);
    episode_table(&mut out, report);
    let _ = writeln!(out, "<h2>Episodes</h2>");
    for episode in &report.episodes {
        episode_section(&mut out, report, episode, thumbnails.get(&episode.id));
    }
    let _ = write!(out, "<script>{SCRIPT}</script>\n</body>\n</html>\n");
    out
}

/// The shared findings, then the most important action.
fn actions(out: &mut String, report: &Report) {
    let s = &report.summary;
    let _ = writeln!(out, "<h2>What to do first</h2>");
    if s.shared_findings.is_empty() && s.top_action.is_none() {
        let _ = writeln!(
            out,
            "<p>Nothing: no episode has a warning or a failure.</p>"
        );
        return;
    }
    for group in &s.shared_findings {
        let class = group.severity.as_str();
        let _ = writeln!(
            out,
            "<div class=\"action {class}\"><span class=\"badge {class}\">{}</span> <b>{} of {} episodes</b>: <code>{}</code> {}: {}{}</div>",
            class.to_uppercase(),
            group.episodes,
            group.of,
            esc(&group.code),
            esc(&group.check),
            esc(&group.message),
            if group.hint.is_empty() {
                String::new()
            } else {
                format!("<div class=\"hint\">{}</div>", esc(&group.hint))
            }
        );
    }
    let action = if s.shared_findings.is_empty() {
        s.top_action.as_ref()
    } else {
        s.next_action.as_ref()
    };
    if let Some(top) = action {
        let class = top.severity.as_str();
        let _ = writeln!(
            out,
            "<div class=\"action {class}\"><b>{}</b> {}</div>",
            if s.shared_findings.is_empty() {
                "First:"
            } else {
                "Then:"
            },
            esc(&top.message)
        );
    }
}

/// The sortable table of every episode.
fn episode_table(out: &mut String, report: &Report) {
    let _ = writeln!(
        out,
        "<h2>Episodes at a glance</h2>\n<p class=\"meta\">Click a column to sort; click an episode to see its findings.</p>\n<table class=\"sortable\">\n<thead><tr><th>episode</th><th>verdict</th><th>score</th><th>findings</th><th>worst finding (not counting the ones on most episodes)</th><th>task</th></tr></thead>\n<tbody>"
    );
    for episode in &report.episodes {
        let own = report.own_findings(episode, Severity::Warn);
        let worst = own.first().map_or_else(
            || {
                if episode.verdict == Verdict::Pass {
                    String::new()
                } else {
                    "<span class=\"meta\">only the findings on most episodes (above)</span>"
                        .to_owned()
                }
            },
            |f| format!("<code>{}</code> {}", esc(f.code), esc(&f.message)),
        );
        let rank = match episode.verdict {
            Verdict::Pass => 0,
            Verdict::Warn => 1,
            Verdict::Fail => 2,
        };
        let class = verdict_class(episode.verdict);
        let _ = writeln!(
            out,
            "<tr><td data-v=\"{:012}\"><a href=\"#{}\">{}</a></td><td data-v=\"{rank}\"><span class=\"badge {class}\">{}</span></td><td class=\"num\" data-v=\"{}\">{}</td><td class=\"num\">{}</td><td>{worst}</td><td class=\"task\">{}</td></tr>",
            episode.episode,
            anchor(&episode.id),
            esc(&episode.id),
            class.to_uppercase(),
            episode.score.map_or(-1.0, |s| s),
            score_text(episode.score),
            episode.findings.len(),
            esc(episode.task.as_deref().unwrap_or(""))
        );
    }
    let _ = writeln!(out, "</tbody>\n</table>");
}

/// One episode: verdict, thumbnail, every finding with its plot.
fn episode_section(
    out: &mut String,
    report: &Report,
    episode: &EpisodeReport,
    thumbnail: Option<&Vec<u8>>,
) {
    let class = verdict_class(episode.verdict);
    let _ = writeln!(
        out,
        "<section class=\"episode\" id=\"{}\">\n<h3>{} <span class=\"badge {class}\">{}</span> <span class=\"meta\">score {}{}</span></h3>\n<div class=\"meta\"><code>{}</code>{}</div>",
        anchor(&episode.id),
        esc(&episode.id),
        class.to_uppercase(),
        score_text(episode.score),
        if episode.score_capped {
            " (capped: the episode fails)"
        } else {
            ""
        },
        esc(&episode.source.display().to_string()),
        episode
            .task
            .as_deref()
            .map_or_else(String::new, |t| format!(" · task: {}", esc(t)))
    );
    if let Some(png) = thumbnail {
        let _ = writeln!(
            out,
            "<img class=\"thumb\" alt=\"first, middle and last frame of each camera of {}\" src=\"data:image/png;base64,{}\">",
            esc(&episode.id),
            base64::engine::general_purpose::STANDARD.encode(png)
        );
    }
    if episode.findings.is_empty() {
        let _ = writeln!(out, "<p>No findings.</p>");
    }
    for finding in episode.worst(Severity::Info) {
        finding_block(out, finding, report.is_shared(episode, finding));
    }
    let _ = writeln!(out, "</section>");
}

fn finding_block(out: &mut String, finding: &Finding, shared: bool) {
    let class = finding.severity.as_str();
    let mut place = Vec::new();
    if let Some(stream) = &finding.stream {
        place.push(format!("stream <code>{}</code>", esc(stream)));
    }
    if let Some(range) = &finding.range {
        place.push(range_text(range));
    }
    if let (Some(value), Some(unit)) = (finding.value, &finding.unit) {
        place.push(match finding.threshold {
            Some(threshold) => format!(
                "measured {} {} (threshold {})",
                number(value),
                esc(unit),
                number(threshold)
            ),
            None => format!("measured {} {}", number(value), esc(unit)),
        });
    }
    if shared {
        place.push("shared with most episodes (see the top)".to_owned());
    }
    let _ = writeln!(
        out,
        "<div class=\"finding {class}{}\"><span class=\"badge {class}\">{}</span> <code>{}</code> {}: {}",
        if shared { " shared" } else { "" },
        class.to_uppercase(),
        esc(finding.code),
        esc(finding.check),
        esc(&finding.message)
    );
    if !place.is_empty() {
        let _ = writeln!(out, "<div class=\"where\">{}</div>", place.join(" · "));
    }
    if !finding.hint.is_empty() {
        let _ = writeln!(out, "<div class=\"hint\">{}</div>", esc(&finding.hint));
    }
    if let Some(excerpt) = &finding.excerpt {
        plot(out, excerpt, finding.range.as_ref());
    }
    let _ = writeln!(out, "</div>");
}

fn range_text(range: &FrameRange) -> String {
    format!(
        "frames {}–{}, {:.2}–{:.2} s",
        range.start_frame, range.end_frame, range.start_secs, range.end_secs
    )
}

/// A number for people: at most 4 significant digits, no exponent for everyday sizes.
fn number(value: f64) -> String {
    if !value.is_finite() {
        return value.to_string();
    }
    let magnitude = value.abs();
    if magnitude != 0.0 && !(1e-3..1e6).contains(&magnitude) {
        return format!("{value:.3e}");
    }
    let text = format!("{value:.4}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".to_owned()
    } else {
        text.to_owned()
    }
}

/// An inline SVG line plot of the excerpt, the flagged range shaded.
fn plot(out: &mut String, excerpt: &Excerpt, range: Option<&FrameRange>) {
    let times: Vec<f64> = excerpt.times_secs.clone();
    let finite = |v: &&f64| v.is_finite();
    let (t0, t1) = bounds(times.iter().filter(finite).copied());
    let (v0, v1) = bounds(
        excerpt
            .columns
            .iter()
            .flat_map(|c| c.values.iter())
            .filter(finite)
            .copied(),
    );
    let (Some((t0, t1)), Some((v0, v1))) = (t0.zip(t1), v0.zip(v1)) else {
        return;
    };
    let (v0, v1) = if v1 > v0 {
        (v0, v1)
    } else {
        (v0 - 0.5, v1 + 0.5)
    };
    let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
    let inner_w = PLOT_WIDTH - PLOT_LEFT - 8.0;
    let inner_h = PLOT_HEIGHT - PLOT_BOTTOM - 8.0;
    let x = |t: f64| PLOT_LEFT + (t - t0) / (t1 - t0) * inner_w;
    let y = |v: f64| 8.0 + (v1 - v) / (v1 - v0) * inner_h;
    let _ = write!(
        out,
        "<svg class=\"plot\" viewBox=\"0 0 {PLOT_WIDTH} {PLOT_HEIGHT}\" xmlns=\"http://www.w3.org/2000/svg\" role=\"img\"><title>{} around the finding</title>",
        esc(&excerpt.stream)
    );
    let _ = write!(
        out,
        "<rect x=\"{PLOT_LEFT}\" y=\"8\" width=\"{inner_w:.1}\" height=\"{inner_h:.1}\" fill=\"#fafafa\" stroke=\"#ccc\"/>"
    );
    if let Some(range) = range {
        let (a, b) = (range.start_secs.clamp(t0, t1), range.end_secs.clamp(t0, t1));
        let _ = write!(
            out,
            "<rect x=\"{:.1}\" y=\"8\" width=\"{:.1}\" height=\"{inner_h:.1}\" fill=\"#cf222e\" fill-opacity=\"0.12\"/>",
            x(a),
            (x(b) - x(a)).max(1.5)
        );
    }
    for (i, column) in excerpt.columns.iter().enumerate() {
        let colour = COLOURS.get(i).copied().unwrap_or("#555");
        // A gap (a non-finite value) ends one polyline and starts the next.
        let mut points: Vec<String> = Vec::new();
        let flush = |points: &mut Vec<String>, out: &mut String| {
            if points.len() > 1 {
                let _ = write!(
                    out,
                    "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.2\" points=\"{}\"/>",
                    points.join(" ")
                );
            }
            points.clear();
        };
        for (t, v) in times.iter().zip(&column.values) {
            if t.is_finite() && v.is_finite() {
                points.push(format!("{:.1},{:.1}", x(*t), y(*v)));
            } else {
                flush(&mut points, out);
            }
        }
        flush(&mut points, out);
        let _ = write!(
            out,
            "<text x=\"{:.1}\" y=\"{}\" fill=\"{colour}\" style=\"fill:{colour}\">{}</text>",
            PLOT_LEFT + 6.0 + (i as f64) * (inner_w / 4.0).floor(),
            20,
            esc(&column.name)
        );
    }
    let _ = write!(
        out,
        "<text x=\"{:.1}\" y=\"14\" text-anchor=\"end\">{}</text><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
        PLOT_LEFT - 4.0,
        number(v1),
        PLOT_LEFT - 4.0,
        8.0 + inner_h,
        number(v0)
    );
    let _ = writeln!(
        out,
        "<text x=\"{PLOT_LEFT}\" y=\"{:.1}\">{:.2} s</text><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{:.2} s</text></svg>",
        PLOT_HEIGHT - 4.0,
        t0,
        PLOT_LEFT + inner_w,
        PLOT_HEIGHT - 4.0,
        t1
    );
}

/// Smallest and largest of the values.
fn bounds(values: impl Iterator<Item = f64>) -> (Option<f64>, Option<f64>) {
    values.fold((None, None), |(low, high), v| {
        (
            Some(low.map_or(v, |l: f64| l.min(v))),
            Some(high.map_or(v, |h: f64| h.max(v))),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped() {
        assert_eq!(
            esc("<a href=\"x\">&'</a>"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;&lt;/a&gt;"
        );
        assert_eq!(anchor("file.hdf5:demo_3"), "ep-file-hdf5-demo-3");
    }

    #[test]
    fn numbers_for_people() {
        assert_eq!(number(0.5), "0.5");
        assert_eq!(number(812.4), "812.4");
        assert_eq!(number(2.5e-7), "2.500e-7");
        assert_eq!(number(-0.0), "0");
    }
}
