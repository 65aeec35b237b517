//! A whole run over a dataset's episodes: each episode read and checked on the run's worker
//! threads, stored as it is checked, then the dataset-level checks, then the report.
//!
//! Memory stays flat in the number of episodes: each worker holds one episode at a time and
//! keeps only its findings and a compact summary; the dataset-level checks run on summaries.

use std::path::Path;

use rayon::prelude::*;
use roboqc_checks::CheckOutput;
use roboqc_model::EpisodeEntry;
use roboqc_report::{DatasetInfo, EpisodeReport, Report, SCHEMA_VERSION, Summary};

use crate::episode::{Checked, check_one};
use crate::pixels::PixelOptions;
use crate::plan::Plan;
use crate::recorder::{EpisodeFacts, Recorder};

/// What a run over a dataset produced, before it is rendered.
#[derive(Debug)]
pub struct CheckedRun {
    /// Each episode's report, in entry order, with the dataset-level findings.
    pub episodes: Vec<EpisodeReport>,
    /// Each episode's metadata and files, in the same order.
    pub facts: Vec<EpisodeFacts>,
    /// Episodes that could not be read at all.
    pub unreadable: usize,
}

/// Checks `entries` of `plan`'s dataset on the current rayon pool, storing each result through
/// `recorder` as soon as it is checked, then runs the dataset-level checks (and stores the
/// results they changed). `on_episode` is called once per episode checked (a progress bar).
pub fn check_entries(
    plan: &Plan,
    entries: &[EpisodeEntry],
    pixels: &PixelOptions,
    recorder: Option<&Recorder>,
    on_episode: &(dyn Fn() + Sync),
) -> CheckedRun {
    let results: Vec<Checked> = entries
        .par_iter()
        // Pieces of at most 4 episodes: rayon otherwise stops splitting at about a quarter of
        // the run per thread, and the last thread then ran on alone at the end of a run.
        .with_max_len(4)
        .map(|entry| {
            let checked = check_one(&plan.dataset, &plan.runner, entry, pixels);
            if let Some(recorder) = recorder {
                let report = EpisodeReport::new(
                    entry,
                    checked.facts.task.clone(),
                    checked.output.clone(),
                    &plan.weights,
                );
                recorder.record(&report, &checked.facts, None);
            }
            on_episode();
            checked
        })
        .collect();

    let mut outputs: Vec<CheckOutput> = Vec::with_capacity(results.len());
    let mut summaries = Vec::with_capacity(results.len());
    let mut facts = Vec::with_capacity(results.len());
    for checked in results {
        outputs.push(checked.output);
        summaries.push(checked.summary);
        facts.push(checked.facts);
    }
    let before: Vec<usize> = outputs.iter().map(|o| o.findings.len()).collect();
    plan.runner.finish(&summaries, &mut outputs);
    let unreadable = summaries.iter().filter(|s| s.is_none()).count();
    let episodes: Vec<EpisodeReport> = entries
        .iter()
        .zip(outputs)
        .zip(&facts)
        .map(|((entry, output), facts)| {
            let mut report = EpisodeReport::new(entry, facts.task.clone(), output, &plan.weights);
            report.thumbnail = pixels.thumbnail_of(entry);
            report
        })
        .collect();
    if let Some(recorder) = recorder {
        // The dataset-level checks (M004) add findings after every episode was written:
        // update those results.
        for ((episode, facts), before) in episodes.iter().zip(&facts).zip(before) {
            if episode.findings.len() != before {
                recorder.amend(episode, facts);
            }
        }
    }
    CheckedRun {
        episodes,
        facts,
        unreadable,
    }
}

/// The report of a run over `plan`'s dataset at `path`.
pub fn assemble_report(path: &Path, plan: &Plan, run: CheckedRun, elapsed_secs: f64) -> Report {
    let summary = Summary::of(&run.episodes, run.unreadable, elapsed_secs);
    let format = plan.dataset.format();
    let settings = plan.runner.settings();
    Report {
        schema_version: SCHEMA_VERSION,
        roboqc_version: env!("CARGO_PKG_VERSION").to_owned(),
        spec_hash: settings.hash.clone(),
        spec_path: settings.source.clone(),
        dataset: DatasetInfo {
            path: path.to_owned(),
            format: format.format,
            format_version: format.version,
            episodes: plan.dataset.entries().len(),
        },
        episodes: run.episodes,
        summary,
    }
}
