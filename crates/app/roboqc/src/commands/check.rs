//! `roboqc check`: the pipeline over a dataset (`roboqc_pipeline`), then the report in the
//! format asked for (or the one the `-o` file's extension names), and whether something
//! reached `--fail-on`.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use roboqc_pipeline::{
    PixelOptions, Recorder, assemble_report, check_entries, plan, select_entries,
};
use roboqc_report::{Report, render_html, render_markdown, render_terminal};
use roboqc_store::RunStatus;

use crate::cli::{CheckArgs, OutputFormat};
use crate::commands::info::terminal_width;

/// Runs `roboqc check`; returns whether something is at or above `--fail-on`.
pub fn run(args: &CheckArgs, stdout: &mut impl Write) -> Result<bool> {
    let started = Instant::now();
    let format = output_format(args.format, args.output.as_deref());
    let to_file = args
        .output
        .as_deref()
        .filter(|path| *path != Path::new("-"));
    // One pool for the whole run (`-j`): the meta files are parsed and the episodes checked
    // on it.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let mut options = args.selection.check_options();
    if args.no_media {
        // No frames, no pixel checks; and a run without them is stored as such, not over the
        // full run's results.
        options.ignore.push("P".to_owned());
    }
    let dataset_path = crate::commands::hub::resolve(&args.path)?;
    let plan = pool.install(|| plan(&dataset_path, &options))?;
    let entries = select_entries(plan.dataset.entries(), args.episodes.as_deref())?;
    // The HTML report embeds the thumbnails: without `--thumbnails` they go to a folder that
    // is removed after the run.
    let scratch = (format == OutputFormat::Html && args.thumbnails.is_none() && !args.no_media)
        .then(tempfile::TempDir::new)
        .transpose()
        .context("cannot create a temporary folder for the thumbnails")?;
    let pixels = PixelOptions {
        all_frames: args.all_frames,
        thumbnails: args
            .thumbnails
            .clone()
            .or_else(|| scratch.as_ref().map(|dir| dir.path().to_owned())),
        no_media: args.no_media,
        excerpts: format == OutputFormat::Html,
    };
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
    let mut report = assemble_report(&dataset_path, &plan, run, started.elapsed().as_secs_f64());
    if scratch.is_some() {
        // Those files are gone after the run: the report does not point at them.
        for episode in &mut report.episodes {
            episode.thumbnail = None;
        }
    }
    if to_file.is_some() {
        // A file is read later, not in this terminal: no colour codes in it.
        console::set_colors_enabled(false);
    }
    let text = match format {
        OutputFormat::Json => report.to_json(),
        OutputFormat::Markdown => render_markdown(&report),
        OutputFormat::Table => render_terminal(&report, terminal_width()),
        OutputFormat::Html => render_html(&report, &thumbnails(&report, &pixels, &entries)),
    };
    match to_file {
        Some(path) => write_report(path, &text)?,
        None => stdout.write_all(text.as_bytes())?,
    }
    if let Some(path) = to_file {
        eprintln!(
            "wrote the {} report to {} ({} KB)",
            format_name(format),
            path.display(),
            text.len().div_ceil(1024)
        );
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

/// `--format`, else the `-o` file's extension, else the table.
fn output_format(format: Option<OutputFormat>, output: Option<&Path>) -> OutputFormat {
    if let Some(format) = format {
        return format;
    }
    let extension = output
        .and_then(Path::extension)
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match extension.as_deref() {
        Some("json") => OutputFormat::Json,
        Some("md" | "markdown") => OutputFormat::Markdown,
        Some("html" | "htm") => OutputFormat::Html,
        _ => OutputFormat::Table,
    }
}

fn format_name(format: OutputFormat) -> &'static str {
    match format {
        OutputFormat::Table => "table",
        OutputFormat::Json => "JSON",
        OutputFormat::Markdown => "Markdown",
        OutputFormat::Html => "HTML",
    }
}

/// Writes the report, creating its folder.
fn write_report(path: &Path, text: &str) -> Result<()> {
    if let Some(dir) = path.parent().filter(|dir| !dir.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the report's folder {}", dir.display()))?;
    }
    std::fs::write(path, text)
        .with_context(|| format!("cannot write the report to {}", path.display()))
}

/// Each episode's thumbnail PNG, by episode id, for the HTML report to embed.
fn thumbnails(
    report: &Report,
    pixels: &PixelOptions,
    entries: &[roboqc_model::EpisodeEntry],
) -> BTreeMap<String, Vec<u8>> {
    let by_id: BTreeMap<&str, &roboqc_model::EpisodeEntry> =
        entries.iter().map(|e| (e.id.as_str(), e)).collect();
    report
        .episodes
        .iter()
        .filter_map(|episode| {
            let path: PathBuf = pixels.thumbnail_of(by_id.get(episode.id.as_str())?)?;
            Some((episode.id.clone(), std::fs::read(path).ok()?))
        })
        .collect()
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
