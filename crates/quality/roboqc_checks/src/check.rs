//! What a check is: a stable code, a name, a category, its documentation, and a function from
//! an in-memory episode to findings. Checks never touch files.

use std::collections::BTreeMap;

use roboqc_model::Episode;
use serde::Serialize;

use crate::finding::Finding;
use crate::score::Component;
use crate::spec::Settings;

/// The families checks are grouped in; the first letter of each code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    /// `I`: can the episode be read, does it match what it declares.
    Integrity,
    /// `T`: frame completeness, timestamps, synchronisation.
    Timing,
    /// `V`: sensor and action values.
    Values,
    /// `M`: demonstration quality (motion, gripper, pauses, duration).
    Motion,
    /// `A`: labels and instructions.
    Annotation,
    /// `P`: decoded pixels (blur, exposure, frozen or moving cameras, depth holes).
    Pixels,
}

impl Category {
    /// The snake-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Integrity => "integrity",
            Self::Timing => "timing",
            Self::Values => "values",
            Self::Motion => "motion",
            Self::Annotation => "annotation",
            Self::Pixels => "pixels",
        }
    }
}

/// Static description of a check.
#[derive(Debug, Serialize)]
pub struct CheckInfo {
    /// Stable code, never reused: `T001`.
    pub code: &'static str,
    /// The defect it detects, snake case: `dropped_frames`.
    pub name: &'static str,
    /// Its family.
    pub category: Category,
    /// One line for `roboqc checks`.
    pub summary: &'static str,
    /// Full documentation (What it checks / Why it matters / Thresholds / How to fix), the same
    /// text as the check's rustdoc.
    pub doc: &'static str,
}

/// Everything a check may look at for one episode.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeContext<'a> {
    /// The episode.
    pub episode: &'a Episode,
    /// The resolved settings (thresholds, limits, roles).
    pub settings: &'a Settings,
    /// The decoded sampled frames of its cameras, when the caller decoded them (the pixel
    /// checks report nothing without them, and the image score component is left out).
    pub pixels: Option<&'a roboqc_model::EpisodePixels>,
    /// Measurements of `pixels` that several pixel checks share (each frame's exposure),
    /// measured once on first use; `Some` whenever `pixels` is.
    pub pixel_measures: Option<&'a crate::pixel_stats::PixelMeasures<'a>>,
    /// Measurements of the episode's numeric streams that several checks and the episode
    /// summary share (each column's finite count, sum and extremes), measured once on first
    /// use.
    pub numeric: &'a crate::measures::NumericMeasures<'a>,
    /// The episode's timelines ([`EpisodeContext::timelines`]), grouped on first use: eight
    /// checks walk them, and grouping compares the streams' timestamps.
    pub timeline_groups: &'a std::sync::OnceLock<Vec<Timeline<'a>>>,
}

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
}

/// A per-episode check.
pub trait Check: Send + Sync {
    /// Its static description.
    fn info(&self) -> &'static CheckInfo;
    /// Runs on one episode, appending to `out`.
    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput);
}

/// Declares a check: a unit struct whose rustdoc and whose [`CheckInfo::doc`] are the same text,
/// so `roboqc explain` and the API docs cannot drift apart.
macro_rules! declare_check {
    (
        $(#[doc = $doc:expr])*
        $vis:vis struct $name:ident {
            code: $code:literal,
            name: $check:literal,
            category: $category:ident,
            summary: $summary:literal $(,)?
        }
    ) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, Copy, Default)]
        $vis struct $name;

        impl $name {
            /// The check's static description.
            pub const INFO: $crate::check::CheckInfo = $crate::check::CheckInfo {
                code: $code,
                name: $check,
                category: $crate::check::Category::$category,
                summary: $summary,
                doc: concat!($($doc, "\n"),*),
            };
        }
    };
}
pub(crate) use declare_check;

impl EpisodeContext<'_> {
    /// The nominal rate of a stream in Hz: a camera's declared video fps, else the episode's fps,
    /// else the median step of its measured timestamps.
    pub fn rate_hz(&self, stream: &roboqc_model::Stream) -> Option<f64> {
        self.episode
            .declared
            .video_fps
            .get(&stream.name)
            .copied()
            .or(self.episode.meta.fps)
            .or(self.settings.spec.dataset.fps)
            .or_else(|| {
                let steps: Vec<f64> = crate::series::steps(&stream.timestamps.nanos)
                    .into_iter()
                    .filter(|s| *s > 0)
                    .map(|s| s as f64)
                    .collect();
                crate::series::median(&steps).map(|step| roboqc_model::NANOS_PER_SEC / step)
            })
            .filter(|hz| hz.is_finite() && *hz > 0.0)
    }

    /// The episode's table duration in seconds: the span of the action stream, else of the
    /// longest numeric stream.
    pub fn table_duration_secs(&self) -> Option<f64> {
        let episode = self.episode;
        episode
            .roles
            .action
            .as_ref()
            .and_then(|action| episode.stream(&action.stream))
            .and_then(|stream| stream.timestamps.span_secs())
            .or_else(|| {
                episode
                    .numeric_streams()
                    .filter_map(|(stream, _)| stream.timestamps.span_secs())
                    .reduce(f64::max)
            })
    }
}

/// Streams that share one timeline (all columns of one table do), checked once.
#[derive(Debug)]
pub struct Timeline<'a> {
    /// The first stream on it.
    pub stream: &'a roboqc_model::Stream,
    /// Names of every stream on it.
    pub names: Vec<&'a str>,
}

impl Timeline<'_> {
    /// `action` or `action (+2 streams sharing its timestamps)`.
    pub fn label(&self) -> String {
        match self.names.len() {
            0 | 1 => self.stream.name.clone(),
            n => format!(
                "{} (+{} streams sharing its timestamps)",
                self.stream.name,
                n - 1
            ),
        }
    }
}

impl<'a> EpisodeContext<'a> {
    /// The episode's distinct timelines: streams grouped by identical timestamps and frame
    /// indices (grouped once per episode, in `timeline_groups`).
    pub fn timelines(&self) -> &'a [Timeline<'a>] {
        self.timeline_groups
            .get_or_init(|| group_timelines(self.episode))
    }
}

/// An episode's streams grouped by identical timestamps and frame indices, in stream order.
fn group_timelines(episode: &Episode) -> Vec<Timeline<'_>> {
    let mut timelines: Vec<Timeline<'_>> = Vec::new();
    for stream in &episode.streams {
        if let Some(timeline) = timelines.iter_mut().find(|t| {
            t.stream.timestamps == stream.timestamps && t.stream.frame_index == stream.frame_index
        }) {
            timeline.names.push(&stream.name);
        } else {
            timelines.push(Timeline {
                stream,
                names: vec![&stream.name],
            });
        }
    }
    timelines
}

#[cfg(test)]
mod tests {
    use roboqc_model::{NumericData, Stream, StreamData, Timestamps};

    use super::*;

    fn stream(name: &str, rows: usize, fps: f64) -> Stream {
        Stream {
            name: name.to_owned(),
            timestamps: Timestamps::nominal(rows, fps),
            frame_index: None,
            unit: None,
            data: StreamData::Numeric(NumericData::new(1, vec![0.0; rows], Vec::new()).unwrap()),
        }
    }

    #[test]
    fn timelines_are_grouped_once() {
        let episode = Episode {
            streams: vec![
                stream("a", 5, 10.0),
                stream("b", 5, 20.0),
                stream("c", 5, 10.0),
            ],
            ..Episode::default()
        };
        let settings = Settings::defaults();
        let numeric = crate::measures::NumericMeasures::new(&episode);
        let groups = std::sync::OnceLock::new();
        let cx = EpisodeContext {
            episode: &episode,
            settings: &settings,
            pixels: None,
            pixel_measures: None,
            numeric: &numeric,
            timeline_groups: &groups,
        };
        let timelines = cx.timelines();
        let names: Vec<&Vec<&str>> = timelines.iter().map(|t| &t.names).collect();
        assert_eq!(names, [&vec!["a", "c"], &vec!["b"]]);
        assert_eq!(
            timelines[0].label(),
            "a (+1 streams sharing its timestamps)"
        );
        assert_eq!(cx.timelines().as_ptr(), timelines.as_ptr());
        assert!(groups.get().is_some());
    }
}
