//! `roboqc check`: the pipeline over a dataset (`roboqc_pipeline`), then the report in the
//! format asked for, and whether something reached `--fail-on`.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use roboqc_pipeline::{
    PixelOptions, Recorder, assemble_report, check_entries, plan, select_entries,
};
use roboqc_report::{render_markdown, render_terminal};
use roboqc_store::RunStatus;

use crate::cli::{CheckArgs, OutputFormat};
use crate::commands::info::terminal_width;

/// Runs `roboqc check`; returns whether something is at or above `--fail-on`.
pub fn run(args: &CheckArgs, stdout: &mut impl Write) -> Result<bool> {
    let started = Instant::now();
    // One pool for the whole run (`-j`): the meta files are parsed and the episodes checked
    // on it.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let options = args.selection.check_options();
    let plan = pool.install(|| plan(&args.path, &options))?;
    let entries = select_entries(plan.dataset.entries(), args.episodes.as_deref())?;
    let pixels = pixel_options(args);
    pixels.create_folders()?;
    let recorder = if args.no_db {
        None
    } else {
        Recorder::start(&args.db.choice(), "check", plan.identity.clone())?
    };

    let progress = progress_bar(entries.len() as u64, args.no_progress);
    let run = pool.install(|| {
        check_entries(&plan, &entries, &pixels, recorder.as_ref(), &|| {
            progress.inc(1);
        })
    });
    progress.finish_and_clear();
    // The report is written whatever happened to the database; a result that was not stored
    // is then an error (exit 2): the run's record is incomplete and a rerun completes it.
    let stored = recorder.map(|recorder| recorder.finish(RunStatus::Complete));
    let report = assemble_report(&args.path, &plan, run, started.elapsed().as_secs_f64());
    let text = match args.format {
        OutputFormat::Json => report.to_json(),
        OutputFormat::Markdown => render_markdown(&report),
        OutputFormat::Table => render_terminal(&report, terminal_width()),
    };
    match &args.output {
        Some(path) => std::fs::write(path, text)
            .with_context(|| format!("cannot write the report to {}", path.display()))?,
        None => stdout.write_all(text.as_bytes())?,
    }
    match stored {
        Some(Ok(line)) => eprintln!("{line}"),
        Some(Err(error)) => return Err(error.into()),
        None => {}
    }
    Ok(report
        .worst_severity()
        .is_some_and(|worst| worst >= plan.fail_on))
}

/// `--all-frames`, and thumbnails where `--thumbnails` says, else beside the `-o` report when
/// its folder exists (a report that cannot be written is reported as such, not hidden by
/// creating its folder here).
fn pixel_options(args: &CheckArgs) -> PixelOptions {
    let thumbnails = args.thumbnails.clone().or_else(|| {
        args.output
            .as_ref()
            .and_then(|report| match report.parent() {
                Some(dir) if dir.as_os_str().is_empty() => Some(PathBuf::from("thumbnails")),
                Some(dir) if dir.is_dir() => Some(dir.join("thumbnails")),
                Some(_) => None,
                None => Some(PathBuf::from("thumbnails")),
            })
    });
    PixelOptions {
        all_frames: args.all_frames,
        thumbnails,
    }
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
