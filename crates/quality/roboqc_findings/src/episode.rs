//! One episode's result as the report shows it and the quality database stores it: the
//! verdict, the composite score (capped for failing episodes), the components, metrics and
//! findings.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

use crate::score::{Component, Weights, composite};
use crate::{CheckOutput, Finding, Severity, Verdict};

/// The highest score a failing episode can have.
pub const FAIL_SCORE_CAP: f64 = 0.5;

/// One episode's result.
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeReport {
    /// Episode index.
    pub episode: u64,
    /// The source's identifier (`episode_000003`, `demo_3`).
    pub id: String,
    /// The file it was read from.
    pub source: PathBuf,
    /// Task, when known.
    pub task: Option<String>,
    /// `pass`, `warn` or `fail`.
    pub verdict: Verdict,
    /// Composite score in [0, 1], or `null` when no component could be computed. An episode
    /// that fails scores at most 0.5, the value a component has at its fail threshold: the
    /// guide's components do not cover integrity (NaNs, dropped frames, unreadable files), and
    /// "filter the bottom 15% by score" must never keep an episode the checks reject.
    pub score: Option<f64>,
    /// Whether `score` was capped at 0.5 because the episode fails.
    pub score_capped: bool,
    /// The components that went into the score.
    pub components: BTreeMap<Component, f64>,
    /// Components left out, with the reason.
    pub components_left_out: BTreeMap<Component, String>,
    /// Measurements (`desync_ms_max.<camera>`, `max_jerk_m_per_s3`, `idle_fraction`, …).
    pub metrics: BTreeMap<String, f64>,
    /// Findings, in check order.
    pub findings: Vec<Finding>,
    /// The episode's thumbnail PNG (first, middle and last frame of every camera), when one
    /// was written (`roboqc check --thumbnails DIR`, or beside the report given with `-o`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thumbnail: Option<PathBuf>,
}

impl EpisodeReport {
    /// Builds an episode's entry from its check output.
    pub fn new(
        entry: &roboqc_model::EpisodeEntry,
        task: Option<String>,
        output: CheckOutput,
        weights: &Weights,
    ) -> Self {
        let verdict = Verdict::of(&output.findings);
        let raw = composite(&output.components, weights);
        let capped = verdict == Verdict::Fail && raw.is_some_and(|s| s > FAIL_SCORE_CAP);
        let score = raw
            .map(|s| {
                if verdict == Verdict::Fail {
                    s.min(FAIL_SCORE_CAP)
                } else {
                    s
                }
            })
            .map(|s| (s * 1000.0).round() / 1000.0);
        Self {
            episode: entry.index,
            id: entry.id.clone(),
            source: entry.file.clone(),
            task,
            verdict,
            score,
            score_capped: capped,
            components: output.components,
            components_left_out: output.unavailable,
            metrics: output.metrics,
            findings: output.findings,
            thumbnail: None,
        }
    }

    /// Findings at or above `severity`, worst first (stable within a severity).
    pub fn worst(&self, severity: Severity) -> Vec<&Finding> {
        let mut findings: Vec<&Finding> = self
            .findings
            .iter()
            .filter(|f| f.severity >= severity)
            .collect();
        findings.sort_by_key(|f| std::cmp::Reverse(f.severity));
        findings
    }
}
