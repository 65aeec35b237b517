//! Findings: data about the dataset, never errors.

use serde::Serialize;

use crate::check_info::CheckInfo;

/// How bad a finding is. Ordered: `Info < Warn < Fail`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// Worth knowing; needs no action (e.g. "sync cannot be verified").
    Info,
    /// Yellow zone: flag for human review.
    Warn,
    /// Red zone: discard and re-collect, or fix before training.
    Fail,
}

impl Severity {
    /// `info`, `warn` or `fail`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Info => "info",
            Self::Warn => "warn",
            Self::Fail => "fail",
        }
    }

    /// The zone of a "higher is worse" measurement: `Some((Fail, fail))` above `fail`,
    /// `Some((Warn, warn))` above `warn`, `None` in the green zone. The threshold returned is
    /// the one crossed, for [`Finding::measured`].
    pub fn zone(value: f64, warn: f64, fail: f64) -> Option<(Self, f64)> {
        if value > fail {
            Some((Self::Fail, fail))
        } else if value > warn {
            Some((Self::Warn, warn))
        } else {
            None
        }
    }

    /// Parses `info`, `warn`/`warning` or `fail`.
    pub fn parse(text: &str) -> Option<Self> {
        match text.to_ascii_lowercase().as_str() {
            "info" => Some(Self::Info),
            "warn" | "warning" => Some(Self::Warn),
            "fail" | "error" => Some(Self::Fail),
            _ => None,
        }
    }
}

/// Where in the episode a finding is: a frame (row) range and the matching times.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameRange {
    /// First row or frame concerned (0-based).
    pub start_frame: usize,
    /// Last row or frame concerned (inclusive).
    pub end_frame: usize,
    /// Time of the first, seconds from the episode start.
    pub start_secs: f64,
    /// Time of the last, seconds from the episode start.
    pub end_secs: f64,
}

/// One thing a check found in one episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// Stable code, e.g. `T001`.
    pub code: &'static str,
    /// Check name, e.g. `dropped_frames`.
    pub check: &'static str,
    /// How bad.
    pub severity: Severity,
    /// The stream (and column) concerned.
    pub stream: Option<String>,
    /// The measured value the severity was decided on.
    pub value: Option<f64>,
    /// The threshold it was compared with (the one it crossed, or the fail threshold).
    pub threshold: Option<f64>,
    /// Unit of `value` and `threshold` (`ratio`, `ms`, `s`, `m/s^3`, `count`, …).
    pub unit: Option<String>,
    /// Where in the episode.
    pub range: Option<FrameRange>,
    /// What was found, with the numbers.
    pub message: String,
    /// What to do about it.
    pub hint: String,
    /// A small downsampled piece of the flagged signal around [`Finding::range`], for the HTML
    /// report's plot. Filled by the pipeline after checking, only when a report that draws it is
    /// asked for; checks never set it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub excerpt: Option<Excerpt>,
}

/// A downsampled piece of one numeric stream around a finding: at most a few hundred numbers,
/// so that a report of many episodes stays small.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Excerpt {
    /// The stream the values come from (`observation.state`).
    pub stream: String,
    /// Time of each point, seconds from the episode start.
    pub times_secs: Vec<f64>,
    /// The columns drawn, each with one value per time (non-finite values are `null`).
    pub columns: Vec<ExcerptColumn>,
}

/// One column of an [`Excerpt`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExcerptColumn {
    /// The column's name (`observation.state[25]`, `shoulder_pan`).
    pub name: String,
    /// One value per [`Excerpt::times_secs`].
    pub values: Vec<f64>,
}

impl Finding {
    /// A finding of `check` with the given severity and message; fill the rest with the
    /// builder methods.
    pub fn new(check: &CheckInfo, severity: Severity, message: impl Into<String>) -> Self {
        Self {
            code: check.code,
            check: check.name,
            severity,
            stream: None,
            value: None,
            threshold: None,
            unit: None,
            range: None,
            message: message.into(),
            hint: String::new(),
            excerpt: None,
        }
    }

    /// Sets the stream.
    #[must_use]
    pub fn stream(mut self, stream: impl Into<String>) -> Self {
        self.stream = Some(stream.into());
        self
    }

    /// Sets the measured value, the threshold and their unit (the column's own unit where the
    /// value is in it: `rad`, `m`).
    #[must_use]
    pub fn measured(mut self, value: f64, threshold: Option<f64>, unit: impl Into<String>) -> Self {
        self.value = Some(value);
        self.threshold = threshold;
        self.unit = Some(unit.into());
        self
    }

    /// Sets the frame range.
    #[must_use]
    pub fn range(mut self, range: FrameRange) -> Self {
        self.range = Some(range);
        self
    }

    /// Sets the hint.
    #[must_use]
    pub fn hint(mut self, hint: impl Into<String>) -> Self {
        self.hint = hint.into();
        self
    }
}
