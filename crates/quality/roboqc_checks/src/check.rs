//! What a check is: a stable code, a name, a family, the column kinds it judges, its settings
//! with their defaults, its documentation, and a function from an in-memory episode (or, for a
//! dataset-level check, every episode's summary) to findings. Checks never touch files.
//!
//! A check is declared in one file with [`declare_check!`] (its description) and
//! [`check_settings!`] (its `[checks.<name>]` settings); the table in `table.rs` lists it once,
//! and the registry, the spec's `[checks]` section, `roboqc spec init`'s template and
//! `roboqc explain` all come from that table.

use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_model::{Column, Episode};

use crate::dataset::EpisodeSummary;
use crate::spec::Settings;

/// Everything a check may look at for one episode.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeContext<'a> {
    /// The check being run (what it judges: [`EpisodeContext::columns`]).
    pub check: &'static CheckInfo,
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

impl<'a> EpisodeContext<'a> {
    /// The numeric columns of the kinds the running check declared it judges
    /// ([`CheckInfo::judges`]), stream by stream. A check that judges positions never sees a
    /// velocity column.
    pub fn columns(&self) -> impl Iterator<Item = Column<'a>> + use<'a> {
        let check = self.check;
        self.episode
            .columns()
            .filter(move |column| check.judges(column.kind))
    }
}

/// A check.
pub trait Check: Send + Sync {
    /// Its static description.
    fn info(&self) -> &'static CheckInfo;

    /// Runs on one episode, appending to `out` (checks of [`roboqc_findings::Scope::Episode`]).
    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let _ = (cx, out);
    }

    /// Runs over every episode's summary, after the last episode was read; `outputs[i]` belongs
    /// to `summaries[i]` (checks of [`roboqc_findings::Scope::Dataset`]).
    fn run_dataset(
        &self,
        summaries: &[EpisodeSummary],
        settings: &Settings,
        outputs: &mut [CheckOutput],
    ) {
        let _ = (summaries, settings, outputs);
    }

    /// Says in `out` what is missing because the check was not selected (a score component
    /// it alone computes).
    fn not_selected(&self, out: &mut CheckOutput) {
        let _ = out;
    }
}

/// What the table needs of a check type beyond [`Check`]: its settings type.
pub trait CheckDef: Check + Default + 'static {
    /// Its `[checks.<name>]` settings ([`crate::settings::NoSettings`] when it has none).
    type Settings: crate::settings::CheckSettings;
    /// Its static description.
    const INFO: CheckInfo;
}

/// Declares a check: a unit struct whose rustdoc and whose [`CheckInfo::doc`] are the same text,
/// so `roboqc explain` and the API docs cannot drift apart, with the column kinds it judges,
/// its scope and its settings type.
macro_rules! declare_check {
    (
        $(#[doc = $doc:expr])*
        $vis:vis struct $name:ident {
            code: $code:literal,
            name: $check:literal,
            category: $category:ident,
            summary: $summary:literal,
            judges: [$($kind:ident),* $(,)?],
            scope: $scope:ident,
            settings: $settings:ty $(,)?
        }
    ) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, Copy, Default)]
        $vis struct $name;

        impl $name {
            /// The check's static description.
            pub const INFO: roboqc_findings::CheckInfo = roboqc_findings::CheckInfo {
                code: $code,
                name: $check,
                category: roboqc_findings::Category::$category,
                summary: $summary,
                doc: concat!($($doc, "\n"),*),
                judges: &[$(roboqc_model::ColumnKind::$kind),*],
                scope: roboqc_findings::Scope::$scope,
            };
        }

        impl $crate::check::CheckDef for $name {
            type Settings = $settings;
            const INFO: roboqc_findings::CheckInfo = $name::INFO;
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
            check: &crate::checks::DroppedFrames::INFO,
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
