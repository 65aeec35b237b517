//! `roboqc check`: open, read each episode on a worker thread, run the checks, report.
//!
//! Memory stays flat in the number of episodes: each worker holds one episode at a time and
//! keeps only its findings and a compact summary; the dataset-level checks run on summaries.

use std::collections::BTreeSet;
use std::io::Write;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use roboqc_checks::{CheckOutput, EpisodeSummary, Runner, Selection, Settings, Severity};
use roboqc_formats::{Dataset, FormatChoice};
use roboqc_model::{EpisodeEntry, EpisodeReadError, ReadOptions};
use roboqc_report::{
    DatasetInfo, EpisodeReport, Report, SCHEMA_VERSION, Summary, render_markdown, render_terminal,
};

use crate::cli::{CheckArgs, DatasetFormat, FailOn, OutputFormat};
use crate::commands::info::terminal_width;
use crate::settings;

/// Runs `roboqc check`; returns whether something is at or above `--fail-on`.
pub fn run(args: &CheckArgs, stdout: &mut impl Write) -> Result<bool> {
    let started = Instant::now();
    let settings = settings::load(&args.spec, Some(&args.path))?;
    let spec = &settings.spec;
    let select = if args.select.is_empty() {
        spec.checks.select.clone()
    } else {
        args.select.clone()
    };
    let ignore: Vec<String> = spec
        .checks
        .ignore
        .iter()
        .chain(&args.ignore)
        .cloned()
        .collect();
    let selection = Selection::new(&select, &ignore)?;
    let fail_on = match args.fail_on {
        Some(FailOn::Info) => Severity::Info,
        Some(FailOn::Warn) => Severity::Warn,
        Some(FailOn::Fail) => Severity::Fail,
        None => Severity::parse(&spec.checks.fail_on).unwrap_or(Severity::Fail),
    };
    let choice = match args.dataset_format {
        DatasetFormat::Lerobot => FormatChoice::LeRobot,
        DatasetFormat::Hdf5 => FormatChoice::Hdf5,
        DatasetFormat::Auto => match &spec.dataset.format {
            Some(text) => FormatChoice::parse(text).with_context(|| {
                format!("[dataset] format = {text:?} is not one of auto, lerobot, hdf5")
            })?,
            None => FormatChoice::Auto,
        },
    };
    let options = read_options(&settings);
    let dataset = roboqc_formats::open(&args.path, choice, &options)?;
    let entries = select_entries(dataset.entries(), args.episodes.as_deref())?;
    let weights = settings.spec.score.weights.clone();
    let runner = Runner::new(settings, selection);

    let progress = progress_bar(entries.len() as u64, args.no_progress);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let results: Vec<(CheckOutput, Option<EpisodeSummary>, Option<String>)> = pool.install(|| {
        entries
            .par_iter()
            .map(|entry| {
                let result = check_one(&dataset, &runner, entry);
                progress.inc(1);
                result
            })
            .collect()
    });
    progress.finish_and_clear();

    let (mut outputs, summaries, tasks): (Vec<_>, Vec<_>, Vec<_>) = results.into_iter().fold(
        (Vec::new(), Vec::new(), Vec::new()),
        |(mut o, mut s, mut t), (output, summary, task)| {
            o.push(output);
            s.push(summary);
            t.push(task);
            (o, s, t)
        },
    );
    runner.finish(&summaries, &mut outputs);
    let unreadable = summaries.iter().filter(|s| s.is_none()).count();
    let episodes: Vec<EpisodeReport> = entries
        .iter()
        .zip(outputs)
        .zip(tasks)
        .map(|((entry, output), task)| EpisodeReport::new(entry, task, output, &weights))
        .collect();
    let format = dataset.format();
    let summary = Summary::of(&episodes, unreadable, started.elapsed().as_secs_f64());
    let report = Report {
        schema_version: SCHEMA_VERSION,
        roboqc_version: env!("CARGO_PKG_VERSION").to_owned(),
        spec_hash: runner.settings().hash.clone(),
        spec_path: runner.settings().source.clone(),
        dataset: DatasetInfo {
            path: args.path.clone(),
            format: format.format,
            format_version: format.version,
            episodes: dataset.entries().len(),
        },
        episodes,
        summary,
    };
    let text = match args.format {
        OutputFormat::Json => report.to_json() + "\n",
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

fn read_options(settings: &Settings) -> ReadOptions {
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

/// Reads and checks one episode. A panic anywhere below (a bug in a reader or a check) becomes
/// an unreadable-episode finding that says so, and the run goes on.
fn check_one(
    dataset: &Dataset,
    runner: &Runner,
    entry: &EpisodeEntry,
) -> (CheckOutput, Option<EpisodeSummary>, Option<String>) {
    let attempt = catch_unwind(AssertUnwindSafe(|| match dataset.read_episode(entry) {
        Ok(mut episode) => {
            let (output, summary) = runner.check_episode(&mut episode);
            (output, Some(summary), episode.meta.task.clone())
        }
        Err(error) => (runner.unreadable(&error), None, entry.task.clone()),
    }));
    attempt.unwrap_or_else(|panic| {
        let message = panic
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| panic.downcast_ref::<&str>().copied())
            .unwrap_or("unknown panic");
        let error = EpisodeReadError {
            path: entry.file.clone(),
            stream: None,
            message: format!("this is a bug in roboqc: it panicked on this episode ({message})"),
            hint: "please report it with this episode attached; the other episodes were checked"
                .to_owned(),
        };
        (runner.unreadable(&error), None, entry.task.clone())
    })
}

const EPISODES_HINT: &str =
    "give 0-based episode indices and ranges, comma-separated: `--episodes 3,7-9`";

/// The entries named by `--episodes 3,7-9` (all when `None`).
fn select_entries(entries: &[EpisodeEntry], list: Option<&str>) -> Result<Vec<EpisodeEntry>> {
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
