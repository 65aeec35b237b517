//! `roboqc watch RECORDING_DIR`: check each new episode as soon as it is complete, print one
//! big PASS / WARN / FAIL line with the reasons, and store the result.
//!
//! How "complete" is decided, without knowing the recorder:
//! - every file the episode is read from exists and has not changed for `--settle-secs`
//!   (a LeRobot parquet and all its videos; an HDF5 file once its writer stopped; a video whose
//!   `moov` index is not written yet fails to parse and counts as still being written);
//! - a file the episode refers to but that is not there yet (LeRobot writes the parquet and
//!   metadata before encoding the videos) holds it back for up to `--grace-secs`, after which it
//!   is checked anyway and the missing file becomes its finding;
//! - what the format itself says is unfinished (`roboqc_formats::Dataset::incomplete`: a
//!   rosbag2 folder without the `metadata.yaml` the recorder writes when it closes the bag, a
//!   parquet file that does not end in its footer yet) waits the same way.
//!
//! Events from the filesystem watcher (inotify via `notify`) only say "look again soon"; a
//! periodic rescan makes missed events (bursts overflow inotify's queue), a deleted or
//! re-created folder, and grace expiry harmless. Results are written synchronously, one
//! transaction per episode, so Ctrl-C (handled between episodes) never leaves half a result,
//! and the database's result identity (content hash + spec) makes a restarted watcher skip
//! what it already checked.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::time::{Duration, Instant, SystemTime};

use anyhow::{Context, Result};
use notify::{RecursiveMode, Watcher};
use roboqc_checks::{Severity, Verdict};
use roboqc_formats::Dataset;
use roboqc_model::{EpisodeEntry, ReadIssueKind};
use roboqc_report::EpisodeReport;
use roboqc_store::{ContentHasher, NewRun, RunStatus, Store};

use crate::cli::WatchArgs;
use roboqc_pipeline::{
    EpisodeFacts, PixelOptions, Prepared, RunIdentity, check_read, episode_files, prepare,
};

use crate::commands::info::terminal_width;

/// Why an episode is not checked yet.
#[derive(Debug, Clone, PartialEq)]
enum Pending {
    /// A file changed less than the settle time ago.
    Settling,
    /// A file it needs is not there (yet).
    Missing(String),
}

/// What the watcher remembers between scans.
struct Watch<'a> {
    args: &'a WatchArgs,
    prepared: Prepared,
    hasher: ContentHasher,
    store: Option<Store>,
    run: Option<(String, RunIdentity)>,
    /// Episode id → content hash of the files it was checked with, and those files.
    done: HashMap<String, (String, Vec<PathBuf>)>,
    /// Episode id → when it was first seen incomplete.
    first_pending: HashMap<String, Instant>,
    /// Episodes already complete when the watcher started (no latency is measured for them).
    started: SystemTime,
    last_status: String,
    worst: Option<Severity>,
    checked: usize,
    skipped: usize,
}

/// Runs `roboqc watch`; returns whether something was at or above `--fail-on` (only
/// meaningful with `--once`).
pub fn run(args: &WatchArgs) -> Result<bool> {
    let prepared = prepare(&args.dir, &args.selection.check_options())?;
    let store = if args.no_db {
        None
    } else {
        args.db.choice().open_for_writing()?
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("cannot install the Ctrl-C handler")?;
    }
    let mut watch = Watch {
        args,
        prepared,
        hasher: ContentHasher::new(),
        store,
        run: None,
        done: HashMap::new(),
        first_pending: HashMap::new(),
        started: SystemTime::now(),
        last_status: String::new(),
        worst: None,
        checked: 0,
        skipped: 0,
    };
    if let Some(store) = &watch.store {
        eprintln!(
            "roboqc watch: {} → results in {} (Ctrl-C to stop)",
            args.dir.display(),
            store.location().display()
        );
    }
    let outcome = watch.main_loop(&stop);
    let status = if args.once {
        RunStatus::Complete
    } else {
        RunStatus::Stopped
    };
    if let (Some(store), Some((run_id, _))) = (&mut watch.store, &watch.run) {
        store.finish_run(run_id, status)?;
    }
    eprintln!(
        "roboqc watch: stopped; {} episode(s) checked, {} already in the database",
        watch.checked, watch.skipped
    );
    outcome?;
    // Watching ends with Ctrl-C, which is not a failure; `--once` gates like `check`.
    Ok(args.once && watch.worst.is_some_and(|w| w >= watch.prepared.fail_on))
}

impl Watch<'_> {
    fn main_loop(&mut self, stop: &AtomicBool) -> Result<()> {
        let settle = Duration::from_secs_f64(self.args.settle_secs.max(0.0));
        let rescan = Duration::from_secs_f64(self.args.rescan_secs.max(0.05));
        let (events_tx, events) = channel::<()>();
        let mut watcher: Option<notify::RecommendedWatcher> = None;
        let mut last_scan: Option<Instant> = None;
        let mut dirty_since: Option<Instant> = None;
        loop {
            if stop.load(Ordering::SeqCst) {
                return Ok(());
            }
            // (Re)attach the watcher when the folder exists; drop it when the folder is gone.
            let exists = self.args.dir.is_dir();
            if exists && watcher.is_none() {
                let tx = events_tx.clone();
                let mut fresh = notify::recommended_watcher(move |_event| {
                    let _ = tx.send(());
                })
                .context("cannot start the filesystem watcher")?;
                if fresh
                    .watch(&self.args.dir, RecursiveMode::Recursive)
                    .is_ok()
                {
                    watcher = Some(fresh);
                    dirty_since = Some(Instant::now());
                }
            } else if !exists && watcher.is_some() {
                watcher = None;
            }
            let now = Instant::now();
            let due = last_scan.is_none_or(|at| now.duration_since(at) >= rescan)
                || dirty_since.is_some_and(|at| now.duration_since(at) >= settle);
            if due {
                dirty_since = None;
                last_scan = Some(now);
                let pending = self.scan(stop)?;
                if self.args.once && pending == 0 {
                    return Ok(());
                }
                if pending > 0 {
                    // Look again as soon as the settle time may have passed.
                    dirty_since = Some(Instant::now());
                }
            }
            match events.recv_timeout(Duration::from_millis(50)) {
                Ok(()) => {
                    while events.try_recv().is_ok() {}
                    dirty_since.get_or_insert_with(Instant::now);
                }
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => {}
            }
        }
    }

    fn status(&mut self, text: String) {
        if text != self.last_status {
            eprintln!("roboqc watch: {text}");
            self.last_status = text;
        }
    }

    /// Opens the folder as a dataset and checks every complete, unchecked episode. Returns how
    /// many episodes are still incomplete.
    fn scan(&mut self, stop: &AtomicBool) -> Result<usize> {
        if !self.args.dir.is_dir() {
            self.status(format!(
                "{} is not there; waiting for it to appear",
                self.args.dir.display()
            ));
            return Ok(0);
        }
        let dataset =
            match roboqc_formats::open(&self.args.dir, self.prepared.choice, &self.prepared.read) {
                Ok(dataset) => dataset,
                Err(error) => {
                    let first = format!("{error}");
                    let first = first.lines().next().unwrap_or_default().to_owned();
                    self.status(format!("waiting for a dataset: {first}"));
                    return Ok(0);
                }
            };
        self.status(format!(
            "watching {} ({} episodes so far)",
            self.args.dir.display(),
            dataset.entries().len()
        ));
        self.ensure_run(&dataset)?;
        let mut pending = 0;
        let entries: Vec<EpisodeEntry> = dataset.entries().to_vec();
        let ids: HashSet<&str> = entries.iter().map(|e| e.id.as_str()).collect();
        self.first_pending.retain(|id, _| ids.contains(id.as_str()));
        for entry in &entries {
            if stop.load(Ordering::SeqCst) {
                break;
            }
            if self.consider(&dataset, entry)? {
                pending += 1;
            }
        }
        Ok(pending)
    }

    /// Starts the database run once the dataset's format is known.
    fn ensure_run(&mut self, dataset: &Dataset) -> Result<()> {
        if self.run.is_some() {
            return Ok(());
        }
        let identity = self.prepared.run_identity(&self.args.dir, dataset);
        let run_id = match &mut self.store {
            Some(store) => store.begin_run(&NewRun {
                command: "watch".to_owned(),
                roboqc_version: env!("CARGO_PKG_VERSION").to_owned(),
                spec_hash: identity.spec_hash.clone(),
                checks: identity.checks.clone(),
                dataset_path: identity.dataset_path.clone(),
                dataset_format: identity.dataset_format.clone(),
            })?,
            None => String::new(),
        };
        self.run = Some((run_id, identity));
        Ok(())
    }

    /// Checks `entry` if it is complete and new. Returns whether it is still incomplete.
    fn consider(&mut self, dataset: &Dataset, entry: &EpisodeEntry) -> Result<bool> {
        let settle = Duration::from_secs_f64(self.args.settle_secs.max(0.0));
        let grace = Duration::from_secs_f64(self.args.grace_secs.max(0.0));
        // Checked already, and its files unchanged since (the hasher's cache makes this a stat
        // per file): nothing to do. Changed files (a re-recorded episode) are a new result.
        if let Some((hash, files)) = self.done.get(&entry.id)
            && self.hasher.hash_files(files) == *hash
        {
            return Ok(false);
        }
        let read = dataset.read_episode(entry);
        let files = match &read {
            Ok(episode) => episode_files(&episode.meta.source_files, &entry.file),
            Err(_) => vec![entry.file.clone()],
        };
        let waiting = dataset
            .incomplete(entry)
            .map(Pending::Missing)
            .or_else(|| pending_reason(read.as_ref().ok(), &files, settle));
        if let Some(reason) = &waiting {
            let since = *self
                .first_pending
                .entry(entry.id.clone())
                .or_insert_with(Instant::now);
            // Files still changing always wait; a missing file waits only for the grace time.
            if *reason == Pending::Settling || since.elapsed() < grace {
                return Ok(true);
            }
        }
        self.first_pending.remove(&entry.id);
        let Some((_, run_identity)) = &self.run else {
            return Ok(false);
        };
        let identity = run_identity.result_identity(&self.hasher, &entry.id, &files);
        if let Some(store) = &mut self.store
            && store.has_result(&identity)?
        {
            self.done
                .insert(entry.id.clone(), (identity.content_hash, files));
            self.skipped += 1;
            return Ok(false);
        }
        let completed_at = newest_mtime(&files);
        let mut checked = check_read(&self.prepared.runner, entry, read, &PixelOptions::default());
        if !self.args.once {
            live_hints(&mut checked.output.findings, self.args.grace_secs);
        }
        // A file deleted or rewritten while it was being checked: the result describes files
        // that no longer exist. Drop it; the next scan sees the new state.
        if self.hasher.hash_files(&files) != identity.content_hash || !entry.file.exists() {
            return Ok(true);
        }
        let report = EpisodeReport::new(
            entry,
            checked.facts.task.clone(),
            checked.output,
            &self.prepared.weights,
        );
        let latency = completed_at
            .filter(|at| *at >= self.started)
            .and_then(|at| SystemTime::now().duration_since(at).ok())
            .map(|d| d.as_secs_f64());
        if let (Some(store), Some((run_id, run))) = (&mut self.store, &self.run) {
            let record =
                checked
                    .facts
                    .record(&identity, &run.dataset_format, &report, latency, false);
            store.write_result(run_id, &record)?;
        }
        self.done
            .insert(entry.id.clone(), (identity.content_hash.clone(), files));
        self.checked += 1;
        let worst = report.findings.iter().map(|f| f.severity).max();
        self.worst = self.worst.max(worst);
        announce(self.args, &report, &checked.facts, latency);
        Ok(false)
    }
}

/// Hints that fit a live recording: a file missing after the grace time is one the recorder has
/// not written (yet), not one a copy left out, so "`git lfs pull`" is the wrong advice.
fn live_hints(findings: &mut [roboqc_checks::Finding], grace_secs: f64) {
    for finding in findings {
        if finding.code == "I001" && finding.message.starts_with("missing file") {
            finding.hint = format!(
                "the recorder had not written this file {grace_secs} s after the rest of the episode: check that it finished (LeRobot encodes the videos after the episode; a crash or a full disk stops it), or give it longer with --grace-secs"
            );
        }
    }
}

fn newest_mtime(files: &[PathBuf]) -> Option<SystemTime> {
    files
        .iter()
        .filter_map(|f| std::fs::metadata(f).and_then(|m| m.modified()).ok())
        .max()
}

/// Why `entry` is not complete yet, if it is not.
fn pending_reason(
    episode: Option<&roboqc_model::Episode>,
    files: &[PathBuf],
    settle: Duration,
) -> Option<Pending> {
    let now = SystemTime::now();
    let recent = |path: &Path| {
        std::fs::metadata(path)
            .and_then(|m| m.modified())
            .is_ok_and(|at| now.duration_since(at).unwrap_or_default() < settle)
    };
    if files.iter().any(|f| recent(f)) {
        return Some(Pending::Settling);
    }
    if let Some(episode) = episode {
        for issue in &episode.read_issues {
            match (issue.kind, &issue.path) {
                (ReadIssueKind::MissingFile, Some(path)) => {
                    return Some(Pending::Missing(path.display().to_string()));
                }
                (ReadIssueKind::Corrupt, Some(path)) if recent(path) => {
                    return Some(Pending::Settling);
                }
                _ => {}
            }
        }
    }
    None
}

/// The big line, the reasons, the bell and the hooks.
fn announce(args: &WatchArgs, report: &EpisodeReport, facts: &EpisodeFacts, latency: Option<f64>) {
    let (word, symbol) = match report.verdict {
        Verdict::Pass => ("PASS", "✔"),
        Verdict::Warn => ("WARN", "▲"),
        Verdict::Fail => ("FAIL", "✖"),
    };
    let score = report
        .score
        .map_or_else(String::new, |s| format!("   score {s:.2}"));
    let timing = latency.map_or_else(String::new, |s| {
        format!("   ({s:.2} s after it was complete)")
    });
    let headline = format!(" {symbol} {word}   {}{score}{timing} ", report.id);
    let width = usize::from(terminal_width()).max(headline.chars().count());
    let banner = format!("{headline:<width$}");
    let styled = match report.verdict {
        Verdict::Pass => console::style(banner).black().on_green().bold(),
        Verdict::Warn => console::style(banner).black().on_yellow().bold(),
        Verdict::Fail => console::style(banner).white().on_red().bold(),
    };
    println!("{styled}");
    for finding in report.worst(Severity::Warn).into_iter().take(args.reasons) {
        println!(
            "    {} {} {}",
            finding.code,
            finding.check,
            finding.stream.as_deref().unwrap_or_default()
        );
        println!("      {}", finding.message);
        println!("      → {}", finding.hint);
    }
    if report.verdict == Verdict::Fail && !args.no_bell {
        print!("\x07");
    }
    let hook = match report.verdict {
        Verdict::Pass => args.on_pass.as_deref(),
        Verdict::Warn => args.on_warn.as_deref(),
        Verdict::Fail => args.on_fail.as_deref(),
    };
    if let Some(command) = hook {
        run_hook(command, report, facts);
    }
}

/// Runs a hook through `sh -c` with the result in its environment; it must not hold up the
/// next episode, so it is not waited for here (a thread reaps it).
fn run_hook(command: &str, report: &EpisodeReport, facts: &EpisodeFacts) {
    let reason = report
        .worst(Severity::Warn)
        .first()
        .map(|f| f.message.clone())
        .unwrap_or_default();
    let spawned = std::process::Command::new("sh")
        .arg("-c")
        .arg(command)
        .env("ROBOQC_VERDICT", report.verdict.as_str())
        .env("ROBOQC_EPISODE", &report.id)
        .env("ROBOQC_EPISODE_INDEX", report.episode.to_string())
        .env("ROBOQC_SOURCE", &report.source)
        .env(
            "ROBOQC_SCORE",
            report.score.map(|s| format!("{s:.3}")).unwrap_or_default(),
        )
        .env("ROBOQC_REASON", reason)
        .env("ROBOQC_TASK", facts.task.clone().unwrap_or_default())
        .stdin(std::process::Stdio::null())
        .spawn();
    match spawned {
        Ok(mut child) => {
            std::thread::spawn(move || {
                let _ = child.wait();
            });
        }
        Err(error) => eprintln!("warning: cannot run the hook `{command}`: {error}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_file_is_not_a_git_lfs_problem() {
        let info = roboqc_checks::all_checks()
            .iter()
            .find(|info| info.code == "I001")
            .copied();
        let Some(info) = info else {
            panic!("no I001 check");
        };
        let mut findings = vec![
            roboqc_checks::Finding::new(
                info,
                roboqc_checks::Severity::Fail,
                "missing file: video for camera cam is missing: videos/episode_000003.mp4",
            )
            .hint("download it again (videos are often in Git LFS: `git lfs pull`)"),
        ];
        live_hints(&mut findings, 30.0);
        assert!(!findings[0].hint.contains("lfs"), "{}", findings[0].hint);
        assert!(findings[0].hint.contains("--grace-secs"));
    }
}
