//! What one episode's checks produced, and the verdict it leads to.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::finding::{Finding, Severity};
use crate::score::Component;

/// What running the checks on one episode produced.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CheckOutput {
    /// Findings, in check order.
    pub findings: Vec<Finding>,
    /// Score components in [0, 1] that could be computed.
    pub components: BTreeMap<Component, f64>,
    /// Components that could not be computed, with the reason.
    pub unavailable: BTreeMap<Component, String>,
    /// Named measurements worth storing even when they pass (`max_desync_ms`, `max_jerk`, …).
    pub metrics: BTreeMap<String, f64>,
}

impl CheckOutput {
    /// Records a finding.
    pub fn push(&mut self, finding: Finding) {
        self.findings.push(finding);
    }

    /// Records a score component (the lowest value wins when several checks report one).
    pub fn component(&mut self, component: Component, score: f64) {
        let score = score.clamp(0.0, 1.0);
        self.unavailable.remove(&component);
        self.components
            .entry(component)
            .and_modify(|existing| *existing = existing.min(score))
            .or_insert(score);
    }

    /// Records why a component cannot be computed (ignored if another check computed it).
    pub fn unavailable(&mut self, component: Component, reason: impl Into<String>) {
        if !self.components.contains_key(&component) {
            self.unavailable
                .entry(component)
                .or_insert_with(|| reason.into());
        }
    }

    /// Records a measurement.
    pub fn metric(&mut self, name: impl Into<String>, value: f64) {
        if value.is_finite() {
            self.metrics.insert(name.into(), value);
        }
    }

    /// Adds what another pass over the same episode produced (the dataset-level checks).
    pub fn merge(&mut self, extra: Self) {
        self.findings.extend(extra.findings);
        for (component, score) in extra.components {
            self.component(component, score);
        }
        for (component, reason) in extra.unavailable {
            self.unavailable(component, reason);
        }
        self.metrics.extend(extra.metrics);
    }
}

/// An episode's verdict: the worst severity among its findings (info counts as pass).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Nothing at warn or above.
    Pass,
    /// Something at warn, nothing at fail.
    Warn,
    /// Something at fail.
    Fail,
}

impl Verdict {
    /// From an episode's findings.
    pub fn of(findings: &[Finding]) -> Self {
        match findings.iter().map(|f| f.severity).max() {
            Some(Severity::Fail) => Self::Fail,
            Some(Severity::Warn) => Self::Warn,
            _ => Self::Pass,
        }
    }

    /// `pass`, `warn` or `fail`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Pass => "pass",
            Self::Warn => "warn",
            Self::Fail => "fail",
        }
    }
}
