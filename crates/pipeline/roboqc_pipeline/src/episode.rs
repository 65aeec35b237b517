//! One episode through the pipeline: read, decode the pixels the checks need, check — with the
//! panic boundary that turns a bug in a reader or a check into a finding for that episode only.

use std::panic::{AssertUnwindSafe, catch_unwind};

use roboqc_checks::{CheckOutput, EpisodeSummary, Runner};
use roboqc_formats::Dataset;
use roboqc_model::{Episode, EpisodeEntry, EpisodeReadError};

use crate::pixels::{PixelOptions, check_episode};
use crate::recorder::{EpisodeFacts, episode_files};

/// One episode, checked.
#[derive(Debug, Clone)]
pub struct Checked {
    /// Its findings, components and metrics.
    pub output: CheckOutput,
    /// What the dataset-level checks need (`None`: the episode could not be read).
    pub summary: Option<EpisodeSummary>,
    /// Metadata and files, for the database.
    pub facts: EpisodeFacts,
}

/// Reads and checks one episode. A panic anywhere below (a bug in a reader or a check) becomes
/// an unreadable-episode finding that says so, and the run goes on.
pub fn check_one(
    dataset: &Dataset,
    runner: &Runner,
    entry: &EpisodeEntry,
    pixels: &PixelOptions,
) -> Checked {
    let read = catch_unwind(AssertUnwindSafe(|| dataset.read_episode(entry)))
        .unwrap_or_else(|panic| Err(panicked(entry, &*panic)));
    check_read(runner, entry, read, pixels)
}

/// The unreadable-episode error that stands for a panic in roboqc's own code.
fn panicked(entry: &EpisodeEntry, panic: &(dyn std::any::Any + Send)) -> EpisodeReadError {
    let message = panic
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| panic.downcast_ref::<&str>().copied())
        .unwrap_or("unknown panic");
    EpisodeReadError {
        path: entry.file.clone(),
        stream: None,
        message: format!("this is a bug in roboqc: it panicked on this episode ({message})"),
        hint: "please report it with this episode attached; the other episodes were checked"
            .to_owned(),
    }
}

/// Checks an episode already read (or the error reading it gave).
pub fn check_read(
    runner: &Runner,
    entry: &EpisodeEntry,
    read: Result<Episode, EpisodeReadError>,
    pixels: &PixelOptions,
) -> Checked {
    let fallback_facts = || EpisodeFacts {
        task: entry.task.clone(),
        files: vec![entry.file.clone()],
        ..EpisodeFacts::default()
    };
    let attempt = catch_unwind(AssertUnwindSafe(|| match read {
        Ok(mut episode) => {
            let (output, summary) = check_episode(runner, &mut episode, entry, pixels);
            let meta = &episode.meta;
            let files = episode_files(&meta.source_files, &entry.file);
            Checked {
                output,
                summary: Some(summary),
                facts: EpisodeFacts {
                    task: meta.task.clone(),
                    operator: meta.operator.clone(),
                    session: meta.session.clone(),
                    success: meta.success,
                    files,
                },
            }
        }
        Err(error) => Checked {
            output: runner.unreadable(&error),
            summary: None,
            facts: fallback_facts(),
        },
    }));
    attempt.unwrap_or_else(|panic| Checked {
        output: runner.unreadable(&panicked(entry, &*panic)),
        summary: None,
        facts: fallback_facts(),
    })
}
