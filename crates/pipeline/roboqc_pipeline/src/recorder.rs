//! Writing results to the quality database while a command runs, and finding that database.
//!
//! Workers hash an episode's files and hand its result to one writer thread, which owns the
//! database connection and commits the results in groups (up to 64, or what arrived within a
//! quarter of a second), each group one transaction. So a crash or `kill -9` loses at most the
//! group being written, nothing already committed, and a rerun restores it: results are keyed by
//! what determines them, so a rerun updates the same rows instead of adding to them (see
//! `roboqc_store`). A database that fails mid-run is reported once; the run and its report go
//! on.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use roboqc_report::EpisodeReport;
use roboqc_store::{
    ContentHasher, EpisodeRecord, Location, NewRun, ResultIdentity, RunStatus, Store,
};

use crate::{PipelineError, env};

/// Where results go: `--db URL` (or `$ROBOQC_DB`), or the default SQLite file.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DbChoice {
    /// `--db`: a SQLite file path, or a `postgres://USER:PASSWORD@HOST/DB` URL.
    pub db: Option<String>,
}

impl DbChoice {
    /// The location in force, and whether the user chose it (an explicit database that cannot
    /// be opened is an error; the default one is only a warning).
    pub fn location(&self) -> Option<(Location, bool)> {
        if let Some(url) = self.db.as_deref().filter(|u| !u.is_empty()) {
            return Some((Location::parse(url), true));
        }
        if let Some(url) = std::env::var(env::ROBOQC_DB).ok().filter(|u| !u.is_empty()) {
            return Some((Location::parse(&url), true));
        }
        let data_home = std::env::var_os("XDG_DATA_HOME")
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
            .or_else(|| {
                std::env::var_os("HOME")
                    .filter(|v| !v.is_empty())
                    .map(|home| PathBuf::from(home).join(".local/share"))
            })?;
        Some((
            Location::Sqlite(data_home.join("roboqc").join("roboqc.db")),
            false,
        ))
    }

    /// Opens (creating) the database for writing. `Ok(None)` when there is none to write: the
    /// default one could not be opened, which is said on stderr (an explicit `--db` that
    /// cannot be opened is an error).
    pub fn open_for_writing(&self) -> Result<Option<Store>, PipelineError> {
        let Some((location, explicit)) = self.location() else {
            eprintln!(
                "note: results are not stored: HOME is not set (pass --db PATH or set ROBOQC_DB)"
            );
            return Ok(None);
        };
        match Store::open(&location) {
            Ok(store) => Ok(Some(store)),
            Err(error) if !explicit => {
                eprintln!("warning: results are not stored: {error}");
                Ok(None)
            }
            Err(error) => Err(error.into()),
        }
    }

    /// Opens the database for reading (`history`, `show`): it must exist.
    pub fn open_existing(&self) -> Result<Store, PipelineError> {
        let (location, _) = self.location().ok_or_else(|| PipelineError::NoDatabase {
            message: "no quality database: HOME is not set".to_owned(),
            hint: "pass --db PATH or set ROBOQC_DB",
        })?;
        if let Location::Sqlite(path) = &location
            && !path.exists()
        {
            return Err(PipelineError::NoDatabase {
                message: format!("no quality database at {}", path.display()),
                hint: "`roboqc check DATASET` or `roboqc watch DIR` writes one; pass --db or set ROBOQC_DB if yours is elsewhere",
            });
        }
        Ok(Store::open_read_only(&location)?)
    }
}

/// What a worker knows about an episode besides its report.
#[derive(Debug, Clone, Default)]
pub struct EpisodeFacts {
    /// Task.
    pub task: Option<String>,
    /// Operator.
    pub operator: Option<String>,
    /// Session.
    pub session: Option<String>,
    /// Success label.
    pub success: Option<bool>,
    /// The files it was read from (for the content hash).
    pub files: Vec<PathBuf>,
}

impl EpisodeFacts {
    /// The database record of `report`, with these facts.
    pub fn record<'a>(
        &'a self,
        identity: &'a ResultIdentity,
        dataset_format: &'a str,
        report: &'a EpisodeReport,
        latency_secs: Option<f64>,
        amends: bool,
    ) -> EpisodeRecord<'a> {
        EpisodeRecord {
            identity,
            dataset_format,
            report,
            operator: self.operator.as_deref(),
            session: self.session.as_deref(),
            success: self.success,
            latency_secs,
            amends,
        }
    }
}

/// The identity of a result, short of the episode: the same for every episode of a run.
#[derive(Debug, Clone)]
pub struct RunIdentity {
    /// Absolute dataset path.
    pub dataset_path: String,
    /// Format and version.
    pub dataset_format: String,
    /// Spec hash.
    pub spec_hash: String,
    /// Enabled check codes, comma-separated.
    pub checks: String,
}

impl RunIdentity {
    /// The identity of one episode's result in this run.
    pub fn result_identity(
        &self,
        hasher: &ContentHasher,
        episode_id: &str,
        files: &[PathBuf],
    ) -> ResultIdentity {
        ResultIdentity {
            dataset_path: self.dataset_path.clone(),
            episode_id: episode_id.to_owned(),
            content_hash: hasher.hash_files(files),
            spec_hash: self.spec_hash.clone(),
            checks: self.checks.clone(),
            roboqc_version: env!("CARGO_PKG_VERSION").to_owned(),
        }
    }
}

struct Message {
    identity: ResultIdentity,
    report: EpisodeReport,
    facts: EpisodeFacts,
    latency_secs: Option<f64>,
    amends: bool,
}

/// The files whose contents identify an episode's result: the ones it was read from, less the
/// dataset-wide metadata (LeRobot's `meta/` folder), which grows with every recorded episode and
/// would otherwise make every earlier episode "changed" — and so checked again — each time.
pub fn episode_files(source_files: &[PathBuf], entry_file: &Path) -> Vec<PathBuf> {
    let files: Vec<PathBuf> = source_files
        .iter()
        .filter(|file| {
            file.parent()
                .and_then(Path::file_name)
                .is_none_or(|dir| dir != "meta")
        })
        .cloned()
        .collect();
    if files.is_empty() {
        vec![entry_file.to_owned()]
    } else {
        files
    }
}

/// The absolute form of a dataset path, as stored (so `./ds` and `/work/ds` are one dataset).
pub fn dataset_key(path: &Path) -> String {
    std::fs::canonicalize(path)
        .unwrap_or_else(|_| std::path::absolute(path).unwrap_or_else(|_| path.to_owned()))
        .display()
        .to_string()
}

/// Results that did not all reach the database.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A write failed; the results after it were not stored.
    #[error(
        "results after the first {written} were not stored in {location}: {message}\nhint: check that the database is reachable and writable, then run again: what was stored is kept and a rerun adds the rest"
    )]
    Lost {
        /// Results stored before the failure.
        written: usize,
        /// The database.
        location: String,
        /// What the driver said.
        message: String,
    },
    /// Closing the run failed.
    #[error(transparent)]
    Store(#[from] roboqc_store::StoreError),
    /// The writer thread panicked.
    #[error("this is a bug in roboqc: the database writer panicked")]
    WriterPanicked,
}

/// A run being recorded.
#[derive(Debug)]
pub struct Recorder {
    run: RunIdentity,
    hasher: ContentHasher,
    sender: Option<SyncSender<Message>>,
    writer: Option<JoinHandle<WriterOutcome>>,
    location: String,
    run_id: String,
}

#[derive(Debug)]
struct WriterOutcome {
    store: Store,
    written: usize,
    error: Option<String>,
}

impl Recorder {
    /// Opens the database and records the start of a run. `Ok(None)` when there is no database
    /// to write (the default one could not be opened: said on stderr; the run goes on).
    pub fn start(
        db: &DbChoice,
        command: &str,
        run: RunIdentity,
    ) -> Result<Option<Self>, PipelineError> {
        let Some(mut store) = db.open_for_writing()? else {
            return Ok(None);
        };
        let location = store.location().clone();
        let run_id = store.begin_run(&NewRun {
            command: command.to_owned(),
            roboqc_version: env!("CARGO_PKG_VERSION").to_owned(),
            spec_hash: run.spec_hash.clone(),
            checks: run.checks.clone(),
            dataset_path: run.dataset_path.clone(),
            dataset_format: run.dataset_format.clone(),
        })?;
        // A small bound: workers wait rather than queue a whole dataset's reports in memory.
        let (sender, receiver) = sync_channel::<Message>(64);
        let writer_run_id = run_id.clone();
        let format = run.dataset_format.clone();
        let writer = std::thread::Builder::new()
            .name("roboqc-db-writer".to_owned())
            .spawn(move || write_all(store, &writer_run_id, &format, &receiver))
            .map_err(|error| PipelineError::Thread {
                what: "database writer thread",
                message: error.to_string(),
            })?;
        Ok(Some(Self {
            run,
            hasher: ContentHasher::new(),
            sender: Some(sender),
            writer: Some(writer),
            location: location.display(),
            run_id,
        }))
    }

    /// The identity `report` will be stored under.
    pub fn identity(&self, episode_id: &str, files: &[PathBuf]) -> ResultIdentity {
        self.run.result_identity(&self.hasher, episode_id, files)
    }

    /// Queues one episode's result (called from worker threads).
    pub fn record(&self, report: &EpisodeReport, facts: &EpisodeFacts, latency_secs: Option<f64>) {
        let identity = self.identity(&report.id, &facts.files);
        self.send(identity, report, facts, latency_secs, false);
    }

    /// Queues a corrected result for an episode this run already recorded (the dataset-level
    /// checks added findings): updates it without counting another check.
    pub fn amend(&self, report: &EpisodeReport, facts: &EpisodeFacts) {
        let identity = self.identity(&report.id, &facts.files);
        self.send(identity, report, facts, None, true);
    }

    fn send(
        &self,
        identity: ResultIdentity,
        report: &EpisodeReport,
        facts: &EpisodeFacts,
        latency_secs: Option<f64>,
        amends: bool,
    ) {
        if let Some(sender) = &self.sender {
            // A send fails only when the writer stopped on an error, which `finish` reports.
            let _ = sender.send(Message {
                identity,
                report: report.clone(),
                facts: facts.clone(),
                latency_secs,
                amends,
            });
        }
    }

    /// Waits for every queued result to be committed, then records how the run ended.
    /// Returns a one-line summary for stderr.
    pub fn finish(mut self, status: RunStatus) -> Result<String, RecordError> {
        drop(self.sender.take());
        let outcome = self
            .writer
            .take()
            .ok_or(RecordError::WriterPanicked)?
            .join()
            .map_err(|_| RecordError::WriterPanicked)?;
        let WriterOutcome {
            mut store,
            written,
            error,
        } = outcome;
        store.finish_run(&self.run_id, status)?;
        if let Some(error) = error {
            return Err(RecordError::Lost {
                written,
                location: self.location.clone(),
                message: error,
            });
        }
        Ok(format!(
            "stored {written} episode results in {} (run {})",
            self.location, self.run_id
        ))
    }
}

/// Results committed in one transaction at the most: a kill loses at most this many (a rerun
/// restores them), and the per-transaction cost (a WAL commit, an fsync) is paid once per
/// group instead of once per episode.
const GROUP_SIZE: usize = 64;

/// How long a result waits for others to share its transaction: the database never lags the
/// checks by more than this, so a slow dataset's results land as they come.
const GROUP_WAIT: Duration = Duration::from_millis(250);

/// The writer thread: receives results and commits them in groups of up to [`GROUP_SIZE`], or
/// whatever arrived within [`GROUP_WAIT`] of a group's first result.
fn write_all(
    mut store: Store,
    run_id: &str,
    dataset_format: &str,
    receiver: &Receiver<Message>,
) -> WriterOutcome {
    let mut written = 0;
    let mut error = None;
    let mut group: Vec<Message> = Vec::with_capacity(GROUP_SIZE);
    let mut opened: Option<Instant> = None;
    loop {
        let received = match opened {
            Some(at) => receiver.recv_timeout(GROUP_WAIT.saturating_sub(at.elapsed())),
            None => receiver.recv().map_err(|_| RecvTimeoutError::Disconnected),
        };
        let closed = match received {
            Ok(message) => {
                if error.is_none() {
                    group.push(message);
                    opened.get_or_insert_with(Instant::now);
                }
                // Drain when a write failed, so workers never block on a full channel.
                if group.len() < GROUP_SIZE {
                    continue;
                }
                false
            }
            Err(RecvTimeoutError::Timeout) => false,
            Err(RecvTimeoutError::Disconnected) => true,
        };
        if !group.is_empty() {
            match commit(&mut store, run_id, dataset_format, &group) {
                Ok(count) => written += count,
                Err(e) => error = Some(e.to_string()),
            }
            group.clear();
        }
        opened = None;
        if closed {
            break;
        }
    }
    WriterOutcome {
        store,
        written,
        error,
    }
}

/// Commits one group in one transaction; returns how many new results (not amendments) it held.
fn commit(
    store: &mut Store,
    run_id: &str,
    dataset_format: &str,
    group: &[Message],
) -> Result<usize, roboqc_store::StoreError> {
    let records: Vec<EpisodeRecord<'_>> = group
        .iter()
        .map(|message| {
            message.facts.record(
                &message.identity,
                dataset_format,
                &message.report,
                message.latency_secs,
                message.amends,
            )
        })
        .collect();
    store.write_results(run_id, &records)?;
    Ok(group.iter().filter(|message| !message.amends).count())
}
