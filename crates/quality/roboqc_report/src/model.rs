//! The report's data, exactly as serialised to JSON.

use std::collections::BTreeMap;
use std::path::PathBuf;

use roboqc_findings::{EpisodeReport, Finding, Severity, Verdict};
use serde::Serialize;

use crate::shared::{SharedFinding, shared_findings};

/// Version of the JSON layout. Bumped on any change a consumer could notice; additions of new
/// optional keys bump the minor part in `docs/report-schema.md`, not this number.
pub const SCHEMA_VERSION: u32 = 1;

/// A whole run.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// The roboqc version that produced it.
    pub roboqc_version: String,
    /// Hash of the resolved quality spec.
    pub spec_hash: String,
    /// The spec file used, if any.
    pub spec_path: Option<PathBuf>,
    /// What was checked.
    pub dataset: DatasetInfo,
    /// One entry per checked episode, in dataset order.
    pub episodes: Vec<EpisodeReport>,
    /// Totals.
    pub summary: Summary,
}

/// The dataset.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetInfo {
    /// The path given.
    pub path: PathBuf,
    /// Format family (`lerobot`, `hdf5`).
    pub format: String,
    /// Version or layout (`v2.1`, `robomimic`).
    pub format_version: String,
    /// Number of episodes in the dataset (checked or not).
    pub episodes: usize,
}

/// Totals of a run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Episodes checked.
    pub checked: usize,
    /// Episodes that passed.
    pub pass: usize,
    /// Episodes with warnings and no failures.
    pub warn: usize,
    /// Episodes that failed.
    pub fail: usize,
    /// Episodes that could not be read at all.
    pub unreadable: usize,
    /// Mean composite score over the episodes that have one.
    pub mean_score: Option<f64>,
    /// Per check name: how many episodes have a finding of each severity.
    pub by_check: BTreeMap<String, BTreeMap<Severity, usize>>,
    /// Findings at `info` or above, counted by severity.
    pub findings: BTreeMap<Severity, usize>,
    /// The single most important thing to do, if anything needs doing.
    pub top_action: Option<TopAction>,
    /// Wall-clock time of the run, seconds.
    pub elapsed_secs: f64,
    /// Findings most episodes share, with one cause, worst first: shown once at the top of
    /// the report instead of on every episode (the episodes keep them in JSON).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub shared_findings: Vec<SharedFinding>,
    /// The most important action among the findings that are not shared, when some shared
    /// finding is a warning or a failure (else it is `top_action`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub next_action: Option<TopAction>,
}

/// The most important action: the check that fails (else warns) the most episodes.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TopAction {
    /// Check code.
    pub code: String,
    /// Check name.
    pub check: String,
    /// Its severity.
    pub severity: Severity,
    /// How many episodes it concerns.
    pub episodes: usize,
    /// One sentence: what and what to do.
    pub message: String,
}

impl Summary {
    /// Totals over the episode reports.
    pub fn of(episodes: &[EpisodeReport], unreadable: usize, elapsed_secs: f64) -> Self {
        let count = |verdict| episodes.iter().filter(|e| e.verdict == verdict).count();
        let scores: Vec<f64> = episodes.iter().filter_map(|e| e.score).collect();
        let mean_score = (!scores.is_empty())
            .then(|| (scores.iter().sum::<f64>() / scores.len() as f64 * 1000.0).round() / 1000.0);
        let mut by_check: BTreeMap<String, BTreeMap<Severity, usize>> = BTreeMap::new();
        let mut findings: BTreeMap<Severity, usize> = BTreeMap::new();
        for episode in episodes {
            let mut seen: BTreeMap<&str, Severity> = BTreeMap::new();
            for finding in &episode.findings {
                *findings.entry(finding.severity).or_default() += 1;
                let slot = seen.entry(finding.check).or_insert(finding.severity);
                *slot = (*slot).max(finding.severity);
            }
            for (check, severity) in seen {
                *by_check
                    .entry(check.to_owned())
                    .or_default()
                    .entry(severity)
                    .or_default() += 1;
            }
        }
        let shared_findings = shared_findings(episodes);
        let next_action = shared_findings
            .iter()
            .any(|group| group.severity >= Severity::Warn)
            .then(|| {
                top_action(episodes, |episode, finding| {
                    !is_shared(&shared_findings, episode, finding)
                })
            })
            .flatten();
        Self {
            checked: episodes.len(),
            pass: count(Verdict::Pass),
            warn: count(Verdict::Warn),
            fail: count(Verdict::Fail),
            unreadable,
            mean_score,
            by_check,
            findings,
            top_action: top_action(episodes, |_, _| true),
            elapsed_secs: (elapsed_secs * 1000.0).round() / 1000.0,
            shared_findings,
            next_action,
        }
    }
}

/// Whether `finding` of `episode` belongs to one of the `groups`.
pub(crate) fn is_shared(
    groups: &[SharedFinding],
    episode: &EpisodeReport,
    finding: &Finding,
) -> bool {
    groups
        .iter()
        .any(|group| group.matches(finding) && group.episode_ids.contains(&episode.id))
}

/// The check that fails (else warns) the most episodes, among the findings `keep` keeps.
fn top_action(
    episodes: &[EpisodeReport],
    keep: impl Fn(&EpisodeReport, &Finding) -> bool,
) -> Option<TopAction> {
    // (code, name) → (worst severity, episodes at it, its first finding)
    let mut worst_per_check: BTreeMap<(&str, &str), (Severity, usize, &Finding)> = BTreeMap::new();
    for episode in episodes {
        let mut seen: BTreeMap<(&str, &str), (Severity, &Finding)> = BTreeMap::new();
        for finding in episode.findings.iter().filter(|f| keep(episode, f)) {
            let slot = seen
                .entry((finding.code, finding.check))
                .or_insert((finding.severity, finding));
            if finding.severity > slot.0 {
                *slot = (finding.severity, finding);
            }
        }
        for (key, (severity, finding)) in seen {
            if severity == Severity::Info {
                continue;
            }
            let slot = worst_per_check.entry(key).or_insert((severity, 0, finding));
            if severity > slot.0 {
                *slot = (severity, 0, finding);
            }
            if severity == slot.0 {
                slot.1 += 1;
            }
        }
    }
    worst_per_check
        .iter()
        .max_by(|a, b| {
            (a.1.0, a.1.1)
                .cmp(&(b.1.0, b.1.1))
                .then_with(|| b.0.cmp(a.0))
        })
        .map(|((code, name), (severity, count, finding))| TopAction {
            code: (*code).to_owned(),
            check: (*name).to_owned(),
            severity: *severity,
            episodes: *count,
            message: format!(
                "{count} of {} episodes {} {name} ({code}): {}",
                episodes.len(),
                if *severity == Severity::Fail {
                    "fail"
                } else {
                    "warn on"
                },
                if finding.hint.is_empty() {
                    finding.message.as_str()
                } else {
                    finding.hint.as_str()
                }
            ),
        })
}

impl Report {
    /// Whether `finding` of `episode` is one of the [`Summary::shared_findings`].
    pub fn is_shared(&self, episode: &EpisodeReport, finding: &Finding) -> bool {
        is_shared(&self.summary.shared_findings, episode, finding)
    }

    /// The episode's findings at or above `severity` that are not shared with most episodes,
    /// worst first.
    pub fn own_findings<'a>(
        &self,
        episode: &'a EpisodeReport,
        severity: Severity,
    ) -> Vec<&'a Finding> {
        episode
            .worst(severity)
            .into_iter()
            .filter(|finding| !self.is_shared(episode, finding))
            .collect()
    }

    /// The worst severity among all findings (`None` when there are none).
    pub fn worst_severity(&self) -> Option<Severity> {
        self.episodes
            .iter()
            .flat_map(|e| &e.findings)
            .map(|f| f.severity)
            .max()
    }

    /// JSON, pretty-printed (`serde_json::to_string_pretty`), with a final newline.
    pub fn to_json(&self) -> String {
        match serde_json::to_string_pretty(self) {
            Ok(mut text) => {
                text.push('\n');
                text
            }
            Err(error) => bug(&error),
        }
    }
}

/// The JSON that stands for a report that failed to serialise (a bug in roboqc).
fn bug(error: &dyn std::fmt::Display) -> String {
    format!("{{\"error\": \"this is a bug in roboqc: {error}\"}}\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn episode(index: u64, findings: usize) -> EpisodeReport {
        let findings = (0..findings)
            .map(|i| Finding {
                code: "X001",
                check: "example_check",
                severity: if i % 2 == 0 {
                    Severity::Warn
                } else {
                    Severity::Fail
                },
                stream: Some(format!("observation.state[{i}]")),
                value: Some(0.1 * i as f64),
                threshold: (i % 3 == 0).then_some(2.5e-7),
                unit: Some("ms".to_owned()),
                range: None,
                // Quotes, a backslash, a newline and non-ASCII: all escaped or kept in strings.
                message: format!("line one \"{i}\"\nline two \\ µs → ok"),
                hint: String::new(),
                excerpt: None,
            })
            .collect();
        EpisodeReport {
            episode: index,
            id: format!("episode_{index:06}"),
            source: PathBuf::from(format!("data/chunk-000/episode_{index:06}.parquet")),
            task: index
                .is_multiple_of(2)
                .then(|| "pick the \"cube\"".to_owned()),
            verdict: Verdict::Warn,
            score: Some(0.75),
            score_capped: false,
            components: BTreeMap::new(),
            components_left_out: BTreeMap::new(),
            metrics: BTreeMap::from([
                ("a".to_owned(), 1.0),
                ("nan".to_owned(), f64::NAN),
                ("tiny".to_owned(), 1e-300),
            ]),
            findings,
            thumbnail: (index == 1).then(|| PathBuf::from("thumbs/1.png")),
        }
    }

    fn report(episodes: Vec<EpisodeReport>) -> Report {
        let summary = Summary::of(&episodes, 1, 0.25);
        Report {
            schema_version: SCHEMA_VERSION,
            roboqc_version: "0.0.0".to_owned(),
            spec_hash: "abc".to_owned(),
            spec_path: None,
            dataset: DatasetInfo {
                // Quotes and a key's text inside a string.
                path: PathBuf::from("/data/\"episodes\": []"),
                format: "lerobot".to_owned(),
                format_version: "v2.1".to_owned(),
                episodes: episodes.len(),
            },
            episodes,
            summary,
        }
    }

    #[test]
    fn to_json_is_valid_json_and_serde_jsons_pretty_text() {
        for episodes in [
            vec![],
            vec![episode(0, 0)],
            (0..40).map(|i| episode(i, (i % 4) as usize)).collect(),
        ] {
            let report = report(episodes);
            let text = report.to_json();
            assert_eq!(text, serde_json::to_string_pretty(&report).unwrap() + "\n");
            // It parses back to what the report is (NaN becomes null).
            let parsed: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(parsed, serde_json::to_value(&report).unwrap());
            assert_eq!(
                parsed["episodes"].as_array().unwrap().len(),
                report.episodes.len()
            );
            assert!(text.ends_with("}\n") && !text.ends_with("\n\n"));
        }
    }
}
