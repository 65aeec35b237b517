//! `roboqc check`: open, read each episode on a worker thread, run the checks, report.
//!
//! Memory stays flat in the number of episodes: each worker holds one episode at a time and
//! keeps only its findings and a compact summary; the dataset-level checks run on summaries.

use std::collections::BTreeSet;
use std::io::Write;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use roboqc_checks::score::Weights;
use roboqc_checks::{
    CheckOutput, EpisodeSummary, Runner, Selection, Settings, Severity, all_checks,
};
use roboqc_formats::{Dataset, FormatChoice};
use roboqc_model::{Episode, EpisodeEntry, EpisodeReadError, ReadOptions};
use roboqc_report::{
    DatasetInfo, EpisodeReport, Report, SCHEMA_VERSION, Summary, render_markdown, render_terminal,
};
use roboqc_store::RunStatus;

use crate::cli::{CheckArgs, DatasetFormat, FailOn, OutputFormat, SelectionArgs};
use crate::commands::info::terminal_width;
use crate::recording::{EpisodeFacts, Recorder, RunIdentity, dataset_key, episode_files};
use crate::settings;

/// What every command that checks episodes needs: the settings, the opened dataset, the
/// runner, and the severity the exit code gates on.
pub(crate) struct Plan {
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

/// The checks configured for a dataset path, before the dataset is opened (`watch` opens it
/// again on every scan).
pub(crate) struct Prepared {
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

/// Resolves the spec, the check selection and the format choice.
pub(crate) fn prepare(path: &Path, options: &SelectionArgs) -> Result<Prepared> {
    let settings = settings::load(&options.spec, Some(path))?;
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
    let fail_on = match options.fail_on {
        Some(FailOn::Info) => Severity::Info,
        Some(FailOn::Warn) => Severity::Warn,
        Some(FailOn::Fail) => Severity::Fail,
        None => Severity::parse(&spec.checks.fail_on).unwrap_or(Severity::Fail),
    };
    let choice = match options.dataset_format {
        DatasetFormat::Lerobot => FormatChoice::LeRobot,
        DatasetFormat::Hdf5 => FormatChoice::Hdf5,
        DatasetFormat::Rlds => FormatChoice::Rlds,
        DatasetFormat::Rosbag => FormatChoice::Rosbag,
        DatasetFormat::Auto => match &spec.dataset.format {
            Some(text) => FormatChoice::parse(text).with_context(|| {
                format!(
                    "[dataset] format = {text:?} is not one of auto, lerobot, hdf5, rlds, rosbag"
                )
            })?,
            None => FormatChoice::Auto,
        },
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
    pub(crate) fn run_identity(&self, path: &Path, dataset: &Dataset) -> RunIdentity {
        let format = dataset.format();
        RunIdentity {
            dataset_path: dataset_key(path),
            dataset_format: format!("{} {}", format.format, format.version),
            spec_hash: self.runner.settings().hash.clone(),
            checks: self.checks.clone(),
        }
    }
}

/// Resolves the spec, the check selection and the format, and opens the dataset.
pub(crate) fn plan(path: &Path, options: &SelectionArgs) -> Result<Plan> {
    let prepared = prepare(path, options)?;
    let dataset = roboqc_formats::open(path, prepared.choice, &prepared.read)?;
    let identity = prepared.run_identity(path, &dataset);
    Ok(Plan {
        dataset,
        runner: prepared.runner,
        weights: prepared.weights,
        fail_on: prepared.fail_on,
        identity,
    })
}

/// Runs `roboqc check`; returns whether something is at or above `--fail-on`.
pub fn run(args: &CheckArgs, stdout: &mut impl Write) -> Result<bool> {
    let started = Instant::now();
    // One pool for the whole run (`-j`): the meta files are parsed, the episodes checked and
    // the report serialised on it.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let Plan {
        dataset,
        runner,
        weights,
        fail_on,
        identity,
    } = pool.install(|| plan(&args.path, &args.selection))?;
    let entries = select_entries(dataset.entries(), args.episodes.as_deref())?;
    super::pixels::configure(args)?;
    let recorder = if args.no_db {
        None
    } else {
        Recorder::start(&args.db, "check", identity)?
    };

    let progress = progress_bar(entries.len() as u64, args.no_progress);
    let results: Vec<Checked> = pool.install(|| {
        entries
            .par_iter()
            // Pieces of at most 4 episodes: rayon otherwise stops splitting at about a quarter
            // of the run per thread, and the last thread then ran on alone for ~10 ms of a
            // 1000-episode run (a thread per core, each episode ~0.2 ms).
            .with_max_len(4)
            .map(|entry| {
                let checked = check_one(&dataset, &runner, entry);
                if let Some(recorder) = &recorder {
                    let report = EpisodeReport::new(
                        entry,
                        checked.facts.task.clone(),
                        checked.output.clone(),
                        &weights,
                    );
                    recorder.record(&report, &checked.facts, None);
                }
                progress.inc(1);
                checked
            })
            .collect()
    });
    progress.finish_and_clear();

    let mut outputs: Vec<CheckOutput> = Vec::with_capacity(results.len());
    let mut summaries = Vec::with_capacity(results.len());
    let mut facts = Vec::with_capacity(results.len());
    for checked in results {
        outputs.push(checked.output);
        summaries.push(checked.summary);
        facts.push(checked.facts);
    }
    let before: Vec<usize> = outputs.iter().map(|o| o.findings.len()).collect();
    runner.finish(&summaries, &mut outputs);
    let unreadable = summaries.iter().filter(|s| s.is_none()).count();
    let episodes: Vec<EpisodeReport> = entries
        .iter()
        .zip(outputs)
        .zip(&facts)
        .map(|((entry, output), facts)| {
            let mut report = EpisodeReport::new(entry, facts.task.clone(), output, &weights);
            report.thumbnail = super::pixels::thumbnail_of(entry);
            report
        })
        .collect();
    if let Some(recorder) = recorder {
        // The dataset-level checks (M004) add findings after every episode was written:
        // update those results, then close the run.
        for ((episode, facts), before) in episodes.iter().zip(&facts).zip(before) {
            if episode.findings.len() != before {
                recorder.amend(episode, facts);
            }
        }
        match recorder.finish(RunStatus::Complete) {
            Ok(line) => eprintln!("{line}"),
            Err(error) => eprintln!("warning: {error:#}"),
        }
    }
    let summary = Summary::of(&episodes, unreadable, started.elapsed().as_secs_f64());
    let report = assemble_report(&args.path, &dataset, &runner, episodes, summary);
    let text = match args.format {
        OutputFormat::Json => pool.install(|| report.to_json()),
        OutputFormat::Markdown => render_markdown(&report),
        OutputFormat::Table => render_terminal(&report, terminal_width()),
    };
    match &args.output {
        Some(path) => std::fs::write(path, text)
            .with_context(|| format!("cannot write the report to {}", path.display()))?,
        None => stdout.write_all(text.as_bytes())?,
    }
    Ok(report
        .worst_severity()
        .is_some_and(|worst| worst >= fail_on))
}

/// The report of a run over `dataset`.
pub(crate) fn assemble_report(
    path: &Path,
    dataset: &Dataset,
    runner: &Runner,
    episodes: Vec<EpisodeReport>,
    summary: Summary,
) -> Report {
    let format = dataset.format();
    Report {
        schema_version: SCHEMA_VERSION,
        roboqc_version: env!("CARGO_PKG_VERSION").to_owned(),
        spec_hash: runner.settings().hash.clone(),
        spec_path: runner.settings().source.clone(),
        dataset: DatasetInfo {
            path: path.to_owned(),
            format: format.format,
            format_version: format.version,
            episodes: dataset.entries().len(),
        },
        episodes,
        summary,
    }
}

pub(crate) fn read_options(settings: &Settings) -> ReadOptions {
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

/// One episode, checked.
pub(crate) struct Checked {
    /// Its findings, components and metrics.
    pub output: CheckOutput,
    /// What the dataset-level checks need (`None`: the episode could not be read).
    pub summary: Option<EpisodeSummary>,
    /// Metadata and files, for the database.
    pub facts: EpisodeFacts,
}

/// Reads and checks one episode. A panic anywhere below (a bug in a reader or a check) becomes
/// an unreadable-episode finding that says so, and the run goes on.
pub(crate) fn check_one(dataset: &Dataset, runner: &Runner, entry: &EpisodeEntry) -> Checked {
    let read = catch_unwind(AssertUnwindSafe(|| dataset.read_episode(entry)))
        .unwrap_or_else(|panic| Err(panicked(entry, &*panic)));
    check_read(runner, entry, read)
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
pub(crate) fn check_read(
    runner: &Runner,
    entry: &EpisodeEntry,
    read: Result<Episode, EpisodeReadError>,
) -> Checked {
    let fallback_facts = || EpisodeFacts {
        task: entry.task.clone(),
        files: vec![entry.file.clone()],
        ..EpisodeFacts::default()
    };
    let attempt = catch_unwind(AssertUnwindSafe(|| match read {
        Ok(mut episode) => {
            let (output, summary) = super::pixels::check_episode(runner, &mut episode, entry);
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

const EPISODES_HINT: &str =
    "give 0-based episode indices and ranges, comma-separated: `--episodes 3,7-9`";

/// The entries named by `--episodes 3,7-9` (all when `None`).
pub(crate) fn select_entries(
    entries: &[EpisodeEntry],
    list: Option<&str>,
) -> Result<Vec<EpisodeEntry>> {
    let Some(list) = list else {
        return Ok(entries.to_vec());
    };
    let mut wanted = BTreeSet::new();
    for part in list.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let parse = |t: &str| {
            t.trim()
                .parse::<u64>()
                .map_err(|error| anyhow!("--episodes: `{part}` is not an index or a range like 7-9 ({error})\nhint: {EPISODES_HINT}"))
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (parse(a)?, parse(b)?);
                if b < a {
                    bail!("--episodes: the range `{part}` is empty\nhint: {EPISODES_HINT}");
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
        bail!(
            "--episodes: episode {missing} is not in the dataset (its episodes: {range})\nhint: episodes are 0-based indices; `--format json` lists every episode's index"
        );
    }
    Ok(entries
        .iter()
        .filter(|e| wanted.contains(&e.index))
        .cloned()
        .collect())
}

fn progress_bar(total: u64, hidden: bool) -> ProgressBar {
    if hidden {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{spinner} checking {pos}/{len} episodes [{bar:30}] {per_sec} eta {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}
