//! The list of checks, `--select` / `--ignore`, and the runner that applies them.

use roboqc_model::{Episode, EpisodePixels, EpisodeReadError};
use serde::Serialize;

use crate::check::{Check, CheckInfo, CheckOutput, EpisodeContext};
use crate::checks::{
    CameraActionDesync, DroppedFrames, DuplicateFrameIndex, EpisodeDurationOutOfRange,
    ExcessiveJerk, GripperNeverActuated, IdleSegments, IrregularTimestamps, MetadataMismatch,
    MissingAnnotation, MissingFrameIndex, NonFiniteValues, NonMonotonicTimestamps, SaturatedSignal,
    UnreadableEpisode, ValueOutOfRange,
};
use crate::dataset::{EpisodeSummary, action_normality};
use crate::finding::{Finding, Severity};
use crate::measures::NumericMeasures;
use crate::score::Component;
use crate::spec::Settings;

/// The per-episode checks, in report order.
fn episode_checks() -> Vec<Box<dyn Check>> {
    vec![
        Box::new(UnreadableEpisode),
        Box::new(MetadataMismatch),
        Box::new(crate::checks::EpisodeStepFlags),
        Box::new(crate::checks::RewardDiscountInconsistent),
        Box::new(crate::checks::ContentFlagMismatch),
        Box::new(DroppedFrames),
        Box::new(DuplicateFrameIndex),
        Box::new(MissingFrameIndex),
        Box::new(NonMonotonicTimestamps),
        Box::new(IrregularTimestamps),
        Box::new(CameraActionDesync),
        Box::new(crate::checks::TopicRate),
        Box::new(crate::checks::FrozenTimestamps),
        Box::new(crate::checks::OutOfOrderReceipt),
        Box::new(crate::checks::StampLatency),
        Box::new(NonFiniteValues),
        Box::new(ValueOutOfRange),
        Box::new(SaturatedSignal),
        Box::new(ExcessiveJerk),
        Box::new(GripperNeverActuated),
        Box::new(IdleSegments),
        Box::new(MissingAnnotation),
        Box::new(crate::checks::UndecodableFrames),
        Box::new(crate::checks::BlackFrames),
        Box::new(crate::checks::FrozenCamera),
        Box::new(crate::checks::BlurryFrames),
        Box::new(crate::checks::BadExposure),
        Box::new(crate::checks::CameraMotion),
        Box::new(crate::checks::DepthHoles),
    ]
}

/// Every check's description, sorted by code.
pub fn all_checks() -> Vec<&'static CheckInfo> {
    let mut infos: Vec<&'static CheckInfo> = episode_checks().iter().map(|c| c.info()).collect();
    infos.push(EpisodeDurationOutOfRange::info());
    infos.sort_by_key(|info| info.code);
    infos
}

/// A check by code or name (case-insensitive).
pub fn find_check(key: &str) -> Option<&'static CheckInfo> {
    all_checks()
        .into_iter()
        .find(|info| info.code.eq_ignore_ascii_case(key) || info.name.eq_ignore_ascii_case(key))
}

/// A `--select`/`--ignore` entry that matches no check.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error(
    "`{0}` matches no check\nhint: `roboqc checks` lists every code and name; prefixes like `T` or `T00` select a family"
)]
pub struct SelectionError(pub String);

/// Which checks run: `select` minus `ignore`. Entries are `ALL`, a code (`T001`), a code prefix
/// (`T`, `T00`) or a name (`dropped_frames`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Selection {
    select: Vec<String>,
    ignore: Vec<String>,
}

impl Selection {
    /// Validates the entries.
    pub fn new(select: &[String], ignore: &[String]) -> Result<Self, SelectionError> {
        let infos = all_checks();
        for entry in select.iter().chain(ignore) {
            if !entry.eq_ignore_ascii_case("all") && !infos.iter().any(|info| matches(entry, info))
            {
                return Err(SelectionError(entry.clone()));
            }
        }
        let select = if select.is_empty() {
            vec!["ALL".to_owned()]
        } else {
            select.to_vec()
        };
        Ok(Self {
            select,
            ignore: ignore.to_vec(),
        })
    }

    /// Whether a check runs.
    pub fn enabled(&self, info: &CheckInfo) -> bool {
        let hit = |entries: &[String]| {
            entries
                .iter()
                .any(|e| e.eq_ignore_ascii_case("all") || matches(e, info))
        };
        hit(&self.select) && !hit(&self.ignore)
    }
}

fn matches(entry: &str, info: &CheckInfo) -> bool {
    let entry = entry.trim();
    info.name.eq_ignore_ascii_case(entry)
        || (!entry.is_empty()
            && info
                .code
                .to_ascii_uppercase()
                .starts_with(&entry.to_ascii_uppercase()))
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

/// Runs the selected checks with one spec.
pub struct Runner {
    settings: Settings,
    selection: Selection,
    checks: Vec<Box<dyn Check>>,
}

impl std::fmt::Debug for Runner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let codes: Vec<&str> = self.checks.iter().map(|c| c.info().code).collect();
        f.debug_struct("Runner")
            .field("checks", &codes)
            .field("selection", &self.selection)
            .finish_non_exhaustive()
    }
}

impl Runner {
    /// A runner for the given settings and selection.
    pub fn new(settings: Settings, selection: Selection) -> Self {
        let checks = episode_checks()
            .into_iter()
            .filter(|c| selection.enabled(c.info()))
            .collect();
        Self {
            settings,
            selection,
            checks,
        }
    }

    /// The settings in force.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Whether a selected per-episode check has a code starting with `prefix` (`P` for the
    /// pixel checks, `T006`), so that callers decode pixels only when something will use them.
    pub fn selects(&self, prefix: &str) -> bool {
        self.checks
            .iter()
            .any(|check| check.info().code.starts_with(prefix))
    }

    /// Applies the spec's overrides (roles, metadata keys), runs every selected per-episode
    /// check, and summarises the episode for the dataset-level checks.
    pub fn check_episode(&self, episode: &mut Episode) -> (CheckOutput, EpisodeSummary) {
        self.check_episode_with_pixels(episode, None)
    }

    /// [`Runner::check_episode`] with the decoded sampled frames of the episode's cameras, for
    /// the pixel checks (`P`) and the image score component.
    pub fn check_episode_with_pixels(
        &self,
        episode: &mut Episode,
        pixels: Option<&EpisodePixels>,
    ) -> (CheckOutput, EpisodeSummary) {
        self.apply_overrides(episode);
        let measures = pixels.map(crate::pixel_stats::PixelMeasures::new);
        let numeric = NumericMeasures::new(episode);
        let timeline_groups = std::sync::OnceLock::new();
        let cx = EpisodeContext {
            episode,
            settings: &self.settings,
            pixels,
            pixel_measures: measures.as_ref(),
            numeric: &numeric,
            timeline_groups: &timeline_groups,
        };
        let mut out = CheckOutput::default();
        for check in &self.checks {
            check.run(&cx, &mut out);
        }
        out.unavailable(
            Component::Image,
            if pixels.is_none() {
                "image quality needs decoded pixels, which were not decoded for this run"
            } else {
                "no camera frame of this episode could be judged"
            },
        );
        let summary = EpisodeSummary::measured(episode, &numeric);
        (out, summary)
    }

    /// The output for an episode that could not be read at all.
    pub fn unreadable(&self, error: &EpisodeReadError) -> CheckOutput {
        let mut out = CheckOutput::default();
        // Reported whatever the selection: an episode no check could look at must never pass.
        out.push(UnreadableEpisode::from_error(error));
        for component in Component::ALL {
            out.unavailable(component, "the episode could not be read");
        }
        out
    }

    /// Runs the checks that need the whole dataset; `outputs[i]` belongs to `summaries[i]`.
    /// Unreadable episodes have no summary: pass `None` for them.
    pub fn finish(&self, summaries: &[Option<EpisodeSummary>], outputs: &mut [CheckOutput]) {
        let (present, mut selected): (Vec<EpisodeSummary>, Vec<&mut CheckOutput>) = summaries
            .iter()
            .zip(outputs.iter_mut())
            .filter_map(|(s, o)| s.clone().map(|s| (s, o)))
            .unzip();
        let mut scratch: Vec<CheckOutput> = vec![CheckOutput::default(); present.len()];
        if self.selection.enabled(EpisodeDurationOutOfRange::info()) {
            EpisodeDurationOutOfRange::run_dataset(&present, &self.settings, &mut scratch);
        } else {
            for out in &mut scratch {
                out.unavailable(
                    Component::Duration,
                    "episode_duration_out_of_range is not selected",
                );
            }
        }
        action_normality(&present, &self.settings, &mut scratch);
        for (target, extra) in selected.iter_mut().zip(scratch) {
            target.findings.extend(extra.findings);
            for (component, score) in extra.components {
                target.component(component, score);
            }
            for (component, reason) in extra.unavailable {
                target.unavailable(component, reason);
            }
            target.metrics.extend(extra.metrics);
        }
    }

    fn apply_overrides(&self, episode: &mut Episode) {
        let roles = &self.settings.roles;
        if let Some(action) = &roles.action {
            episode.roles.action = Some(action.clone());
        }
        if !roles.grippers.is_empty() {
            episode.roles.grippers.clone_from(&roles.grippers);
        }
        if let Some(ee) = &roles.ee_position {
            episode.roles.ee_position = Some(ee.clone());
        }
        if let Some(joints) = &roles.joint_positions {
            episode.roles.joint_positions = Some(joints.clone());
        }
        for (field, key) in &self.settings.spec.metadata {
            if let Some(value) = episode.meta.extra.get(key).cloned() {
                episode.meta.apply_key(field, &value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_and_names_are_unique() {
        let infos = all_checks();
        let mut codes: Vec<&str> = infos.iter().map(|i| i.code).collect();
        let mut names: Vec<&str> = infos.iter().map(|i| i.name).collect();
        codes.dedup();
        names.sort_unstable();
        names.dedup();
        assert_eq!(codes.len(), infos.len());
        assert_eq!(names.len(), infos.len());
        for info in infos {
            assert!(
                info.doc.contains("**How to fix.**"),
                "{} lacks a How to fix section",
                info.code
            );
        }
    }

    #[test]
    fn selection_by_code_prefix_and_name() {
        let selection = Selection::new(&["T".to_owned()], &["T004".to_owned()]).unwrap();
        let t001 = find_check("dropped_frames").unwrap();
        let t004 = find_check("T004").unwrap();
        let v001 = find_check("V001").unwrap();
        assert!(selection.enabled(t001));
        assert!(!selection.enabled(t004));
        assert!(!selection.enabled(v001));
        assert_eq!(
            Selection::new(&["Z9".to_owned()], &[]),
            Err(SelectionError("Z9".to_owned()))
        );
    }
}
