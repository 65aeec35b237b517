//! What a run needs before its first episode: the resolved spec, the selected checks, the
//! reader, and the identity its results are stored under.

use std::collections::BTreeSet;
use std::path::Path;

use roboqc_checks::score::Weights;
use roboqc_checks::{Runner, Selection, Settings, Severity, all_checks};
use roboqc_formats::{Dataset, FormatChoice};
use roboqc_model::{EpisodeEntry, ReadOptions};

use crate::PipelineError;
use crate::recorder::{RunIdentity, dataset_key};
use crate::spec::{SpecChoice, load_settings};

/// What the user chose on the command line (or an embedder in code) about which checks run.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CheckOptions {
    /// `--select`: codes, prefixes or names; empty means the spec's `[checks] select`.
    pub select: Vec<String>,
    /// `--ignore`, added to the spec's `[checks] ignore`.
    pub ignore: Vec<String>,
    /// `--fail-on`; `None` means the spec's `[checks] fail_on`.
    pub fail_on: Option<Severity>,
    /// `--dataset-format`; [`FormatChoice::Auto`] defers to the spec's `[dataset] format`.
    pub format: FormatChoice,
    /// `--spec`, `--urdf`.
    pub spec: SpecChoice,
}

/// The checks configured for a dataset path, before the dataset is opened (`watch` opens it
/// again on every scan).
#[derive(Debug)]
pub struct Prepared {
    /// The checks.
    pub runner: Runner,
    /// Score weights.
    pub weights: Weights,
    /// Lowest severity that makes the exit code 1.
    pub fail_on: Severity,
    /// Which reader.
    pub choice: FormatChoice,
    /// Reader options from the spec.
    pub read: ReadOptions,
    /// The enabled check codes, comma-separated.
    pub checks: String,
}

/// A prepared run and its opened dataset.
#[derive(Debug)]
pub struct Plan {
    /// The opened dataset.
    pub dataset: Dataset,
    /// The checks, configured.
    pub runner: Runner,
    /// Score weights.
    pub weights: Weights,
    /// Lowest severity that makes the exit code 1.
    pub fail_on: Severity,
    /// Identity of this run's results (dataset, spec, enabled checks).
    pub identity: RunIdentity,
}

/// Resolves the spec, the check selection and the format choice for the dataset at `path`.
pub fn prepare(path: &Path, options: &CheckOptions) -> Result<Prepared, PipelineError> {
    let settings = load_settings(&options.spec, Some(path))?;
    let spec = &settings.spec;
    let select = if options.select.is_empty() {
        spec.checks.select.clone()
    } else {
        options.select.clone()
    };
    let ignore: Vec<String> = spec
        .checks
        .ignore
        .iter()
        .chain(&options.ignore)
        .cloned()
        .collect();
    let selection = Selection::new(&select, &ignore)?;
    let fail_on = options
        .fail_on
        .unwrap_or_else(|| Severity::parse(&spec.checks.fail_on).unwrap_or(Severity::Fail));
    let choice = match (options.format, &spec.dataset.format) {
        (FormatChoice::Auto, Some(text)) => {
            FormatChoice::parse(text).ok_or_else(|| PipelineError::UnknownFormat(text.clone()))?
        }
        (choice, _) => choice,
    };
    let read = read_options(&settings);
    let checks: Vec<&str> = all_checks()
        .into_iter()
        .filter(|info| selection.enabled(info))
        .map(|info| info.code)
        .collect();
    let weights = settings.spec.score.weights.clone();
    Ok(Prepared {
        runner: Runner::new(settings, selection),
        weights,
        fail_on,
        choice,
        read,
        checks: checks.join(","),
    })
}

impl Prepared {
    /// The identity shared by every result of a run over `dataset` at `path`.
    pub fn run_identity(&self, path: &Path, dataset: &Dataset) -> RunIdentity {
        let format = dataset.format();
        RunIdentity {
            dataset_path: dataset_key(path),
            dataset_format: format!("{} {}", format.format, format.version),
            spec_hash: self.runner.settings().hash.clone(),
            checks: self.checks.clone(),
        }
    }

    /// Opens the dataset at `path` with this preparation's reader.
    pub fn open(self, path: &Path) -> Result<Plan, PipelineError> {
        let dataset = roboqc_formats::open(path, self.choice, &self.read)?;
        let identity = self.run_identity(path, &dataset);
        Ok(Plan {
            dataset,
            runner: self.runner,
            weights: self.weights,
            fail_on: self.fail_on,
            identity,
        })
    }
}

/// Resolves the spec, the check selection and the format, and opens the dataset.
pub fn plan(path: &Path, options: &CheckOptions) -> Result<Plan, PipelineError> {
    prepare(path, options)?.open(path)
}

/// The reader options a spec asks for (`[dataset]`).
pub fn read_options(settings: &Settings) -> ReadOptions {
    let dataset = &settings.spec.dataset;
    ReadOptions {
        fps: dataset.fps,
        streams: dataset.layout.clone(),
        timestamps: dataset
            .timestamps
            .clone()
            .map(|path| (path, dataset.timestamps_to_secs.unwrap_or(1.0))),
    }
}

const EPISODES_HINT: &str =
    "give 0-based episode indices and ranges, comma-separated: `--episodes 3,7-9`";

/// The entries named by `--episodes 3,7-9` (all when `None`).
pub fn select_entries(
    entries: &[EpisodeEntry],
    list: Option<&str>,
) -> Result<Vec<EpisodeEntry>, PipelineError> {
    let Some(list) = list else {
        return Ok(entries.to_vec());
    };
    let error = |message: String| PipelineError::Episodes {
        message,
        hint: EPISODES_HINT,
    };
    let mut wanted = BTreeSet::new();
    for part in list.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let parse = |t: &str| {
            t.trim().parse::<u64>().map_err(|e| {
                error(format!(
                    "`{part}` is not an index or a range like 7-9 ({e})"
                ))
            })
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (parse(a)?, parse(b)?);
                if b < a {
                    return Err(error(format!("the range `{part}` is empty")));
                }
                wanted.extend(a..=b);
            }
            None => {
                wanted.insert(parse(part)?);
            }
        }
    }
    let known: BTreeSet<u64> = entries.iter().map(|e| e.index).collect();
    if let Some(missing) = wanted.iter().find(|i| !known.contains(i)) {
        let range = match (known.first(), known.last()) {
            (Some(a), Some(b)) => format!("{a}–{b}"),
            _ => "none".to_owned(),
        };
        return Err(PipelineError::Episodes {
            message: format!("episode {missing} is not in the dataset (its episodes: {range})"),
            hint: "episodes are 0-based indices; `--format json` lists every episode's index",
        });
    }
    Ok(entries
        .iter()
        .filter(|e| wanted.contains(&e.index))
        .cloned()
        .collect())
}
