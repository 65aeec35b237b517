//! `--select` / `--ignore`, and the runner that applies the selected checks of the table.

use roboqc_findings::score::Component;
use roboqc_findings::{CheckInfo, CheckOutput, Scope};
use roboqc_model::{ColumnKind, Episode, EpisodePixels, EpisodeReadError, StreamData};

use crate::check::{Check, EpisodeContext};
use crate::checks::UnreadableEpisode;
use crate::dataset::{EpisodeSummary, action_normality};
use crate::measures::NumericMeasures;
use crate::spec::Settings;
use crate::table::CHECKS;

/// Every check's description, sorted by code.
pub fn all_checks() -> Vec<&'static CheckInfo> {
    let mut infos: Vec<&'static CheckInfo> = CHECKS.iter().map(|entry| entry.info).collect();
    infos.sort_by_key(|info| info.code);
    infos
}

/// A check by code or name (case-insensitive).
pub fn find_check(key: &str) -> Option<&'static CheckInfo> {
    crate::table::entry(key).map(|entry| entry.info)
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

/// Runs the selected checks with one spec.
pub struct Runner {
    settings: Settings,
    selection: Selection,
    checks: Vec<&'static dyn Check>,
    dataset_checks: Vec<&'static dyn Check>,
    not_selected: Vec<&'static dyn Check>,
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
        let mut checks = Vec::new();
        let mut dataset_checks = Vec::new();
        let mut not_selected = Vec::new();
        for entry in CHECKS {
            if !selection.enabled(entry.info) {
                not_selected.push(entry.check);
            } else if entry.info.scope == Scope::Dataset {
                dataset_checks.push(entry.check);
            } else {
                checks.push(entry.check);
            }
        }
        Self {
            settings,
            selection,
            checks,
            dataset_checks,
            not_selected,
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
        let base = EpisodeContext {
            check: &UnreadableEpisode::INFO,
            episode,
            settings: &self.settings,
            pixels,
            pixel_measures: measures.as_ref(),
            numeric: &numeric,
            timeline_groups: &timeline_groups,
        };
        let mut out = CheckOutput::default();
        for check in &self.checks {
            let cx = EpisodeContext {
                check: check.info(),
                ..base
            };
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
        for check in &self.dataset_checks {
            check.run_dataset(&present, &self.settings, &mut scratch);
        }
        for check in &self.not_selected {
            for out in &mut scratch {
                check.not_selected(out);
            }
        }
        action_normality(&present, &self.settings, &mut scratch);
        for (target, extra) in selected.iter_mut().zip(scratch) {
            target.merge(extra);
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
        for (channel, kind) in &self.settings.kinds {
            set_kinds(episode, channel, *kind);
        }
        for (field, key) in &self.settings.spec.metadata {
            if let Some(value) = episode.meta.extra.get(key).cloned() {
                episode.meta.apply_key(field, &value);
            }
        }
    }
}

/// Sets the kind of the columns `channel` names (`[kinds]` in roboqc.toml); a stream the
/// episode lacks, or columns beyond its width, are left alone.
fn set_kinds(episode: &mut Episode, channel: &roboqc_model::ChannelRef, kind: ColumnKind) {
    let Some(stream) = episode
        .streams
        .iter_mut()
        .find(|s| s.name == channel.stream)
    else {
        return;
    };
    let StreamData::Numeric(data) = &mut stream.data else {
        return;
    };
    let dims: Vec<usize> = match &channel.dims {
        Some(dims) => dims.clone(),
        None => (0..data.dims()).collect(),
    };
    for dim in dims {
        data.set_kind(dim, kind);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
