//! Reading HDF5 in worker processes: both cores, and a crash that stays in the worker.
//!
//! Why processes, not threads: libhdf5 (Debian's build, like most) is not thread-safe, so
//! `hdf5-metno` serialises every library call under one global lock, and a second reading
//! thread only waits. Each process has its own library and its own lock. And a hostile file
//! (a corrupted string attribute, a damaged object header) can make libhdf5 read out of bounds
//! and segfault or abort; in a worker that kills the worker, not the run: the episode gets an
//! [`EpisodeReadError`] saying so, the pool starts a new worker, and every other episode is read.
//!
//! How: the worker is the embedding binary re-executed with one hidden first argument
//! ([`WORKER_ARG`]); its `main` calls [`init_from_args`] (or [`run_worker`]) first. Requests
//! and replies cross the worker's stdin / stdout as frames: a little-endian `u32` length, then
//! a `postcard` encoding of [`Request`] or [`Reply`] (the model's serde derives). One request
//! is in flight per worker; workers start when first needed, up to the run's job count (rayon's
//! `current_num_threads`), are reused across episodes, run in a process group of their own (so
//! a terminal's Ctrl-C reaches only the parent, which decides when to stop), and exit when their
//! stdin closes (when the pool is dropped, or the parent dies). A request that outlives its
//! budget kills the worker. Without a configured worker command (library tests, other embedders) nothing here
//! runs and episodes are read in-process, as before.
//!
//! What it does not do: it does not retry an episode whose worker died (a crash on a file is
//! deterministic, and the retry would crash again), and it does not decode pixels: camera
//! frames are read later, through [`roboqc_model::FrameSource::Hdf5`], by the pixel decoder.

use std::collections::VecDeque;
use std::ffi::OsString;
use std::io::{BufReader, BufWriter, Read, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitCode, ExitStatus, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::{Arc, Condvar, Mutex, PoisonError, RwLock};
use std::time::{Duration, Instant};

use roboqc_model::{Episode, EpisodeReadError, ReadOptions, StreamData};
use serde::{Deserialize, Serialize};

use crate::episode::{self, Context, Plan};

/// The hidden first argument that turns the embedding binary into an HDF5 worker
/// (`roboqc __hdf5-worker`).
pub const WORKER_ARG: &str = "__hdf5-worker";

/// How long one request may take before its worker is killed, unless configured otherwise:
/// reading one episode's numbers takes milliseconds, so a minute means the library is stuck.
pub const DEFAULT_BUDGET: Duration = Duration::from_mins(1);

/// Frames larger than this are refused: a length prefix this large means the pipe carries
/// something else than our frames.
const MAX_FRAME_BYTES: usize = 1 << 30;

/// How to start worker processes, and how long a request may take.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Workers {
    /// The executable to start (the embedding binary, `std::env::current_exe()`).
    pub program: PathBuf,
    /// Its arguments (`[WORKER_ARG]` for a binary whose `main` calls [`init_from_args`]).
    pub args: Vec<OsString>,
    /// Number of workers; `None`: the run's job count (`rayon::current_num_threads()` on a
    /// rayon pool, else the number of cores), read each time a worker is wanted.
    pub count: Option<usize>,
    /// Time budget of one request.
    pub budget: Duration,
}

impl Workers {
    /// Workers running `program args…`, as many as the run has jobs, with the default budget.
    pub fn new(program: PathBuf, args: Vec<OsString>) -> Self {
        Self {
            program,
            args,
            count: None,
            budget: DEFAULT_BUDGET,
        }
    }
}

/// The process-wide worker configuration [`crate::Hdf5Dataset::open`] uses.
static CONFIGURED: RwLock<Option<Workers>> = RwLock::new(None);

/// Makes every dataset opened from now on read through worker processes running
/// `program args…` (with [`DEFAULT_BUDGET`]); see [`set_workers`] for more control.
pub fn set_worker_command(program: PathBuf, args: Vec<OsString>) {
    set_workers(Some(Workers::new(program, args)));
}

/// Sets (or, with `None`, clears) the worker configuration for datasets opened from now on.
pub fn set_workers(workers: Option<Workers>) {
    *CONFIGURED.write().unwrap_or_else(PoisonError::into_inner) = workers;
}

/// The worker configuration datasets opened now get.
pub fn configured_workers() -> Option<Workers> {
    CONFIGURED
        .read()
        .unwrap_or_else(PoisonError::into_inner)
        .clone()
}

/// The hook for a binary's `main`: when the first argument is [`WORKER_ARG`], serves requests
/// on stdin/stdout until stdin closes and returns the exit code to return from `main`;
/// otherwise configures the running executable as the worker command and returns `None`.
pub fn init_from_args() -> Option<ExitCode> {
    if std::env::args_os()
        .nth(1)
        .is_some_and(|arg| arg == WORKER_ARG)
    {
        return Some(run_worker());
    }
    if let Ok(exe) = std::env::current_exe() {
        set_worker_command(exe, vec![OsString::from(WORKER_ARG)]);
    }
    None
}

/// One request to a worker.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) enum Request {
    /// List the episodes of one file (`label`: its name inside a directory dataset).
    List {
        /// The file.
        path: PathBuf,
        /// Its label.
        label: String,
    },
    /// Read one episode.
    Read {
        /// Where it is.
        plan: Plan,
        /// Its entry index.
        index: u64,
        /// The dataset's name.
        dataset: String,
        /// The user's options.
        options: ReadOptions,
    },
}

/// A worker's answer to one [`Request`].
#[derive(Debug, Serialize, Deserialize)]
pub(crate) enum Reply {
    /// The episodes of the file, or why it cannot be listed.
    Listed(Result<Vec<Plan>, String>),
    /// The episode, or why it cannot be read.
    Read(Box<Result<Episode, EpisodeReadError>>),
    /// The request could not be decoded or the reply not encoded (a bug).
    Invalid(String),
}

/// Serves requests from stdin until it closes: the worker's whole life. Exit code 0 when stdin
/// closed, 1 when the pipe broke.
pub fn run_worker() -> ExitCode {
    let mut input = BufReader::new(std::io::stdin().lock());
    let mut output = BufWriter::new(std::io::stdout().lock());
    let mut last_file = LastFile::default();
    loop {
        let bytes = match read_frame(&mut input) {
            Ok(Some(bytes)) => bytes,
            Ok(None) => return ExitCode::SUCCESS,
            Err(_) => return ExitCode::FAILURE,
        };
        let reply = match postcard::from_bytes::<Request>(&bytes) {
            Ok(request) => serve(request, &mut last_file),
            Err(error) => Reply::Invalid(format!("cannot decode the request: {error}")),
        };
        let encoded = postcard::to_allocvec(&reply).or_else(|error| {
            postcard::to_allocvec(&Reply::Invalid(format!("cannot encode the reply: {error}")))
        });
        let Ok(encoded) = encoded else {
            return ExitCode::FAILURE;
        };
        if write_frame(&mut output, &encoded).is_err() {
            return ExitCode::FAILURE;
        }
    }
}

fn serve(request: Request, last_file: &mut LastFile) -> Reply {
    match request {
        Request::List { path, label } => Reply::Listed(crate::list_file(&path, &label)),
        Request::Read {
            plan,
            index,
            dataset,
            options,
        } => {
            let ctx = Context {
                dataset: &dataset,
                options: &options,
            };
            let read = catch_unwind(AssertUnwindSafe(|| {
                episode::read_with(&plan, index, &ctx, &mut |path| last_file.open(path))
            }))
            .unwrap_or_else(|_| Err(panicked(&plan)));
            Reply::Read(Box::new(read))
        }
    }
}

/// The file the worker read last, kept open: robomimic files hold thousands of demos, and
/// opening the file again for each (superblock, root group, metadata cache) was a large part
/// of a demo's cost. Reused only while its size, modification time and inode are the same,
/// so a file rewritten in place (`roboqc watch`) is opened afresh.
#[derive(Default)]
struct LastFile {
    open: Option<(PathBuf, FileStamp, hdf5::File)>,
}

/// What tells a file apart from the one that was at its path before.
type FileStamp = (u64, Option<std::time::SystemTime>, u64);

fn stamp(path: &Path) -> Option<FileStamp> {
    let metadata = std::fs::metadata(path).ok()?;
    #[cfg(unix)]
    let inode = std::os::unix::fs::MetadataExt::ino(&metadata);
    #[cfg(not(unix))]
    let inode = 0;
    Some((metadata.len(), metadata.modified().ok(), inode))
}

impl LastFile {
    fn open(&mut self, path: &Path) -> hdf5::Result<hdf5::File> {
        let now = stamp(path);
        if let Some((open_path, open_stamp, file)) = &self.open
            && open_path == path
            && now.is_some()
            && Some(*open_stamp) == now
        {
            return Ok(file.clone());
        }
        self.open = None;
        let file = hdf5::File::open(path)?;
        if let Some(now) = now {
            self.open = Some((path.to_path_buf(), now, file.clone()));
        }
        Ok(file)
    }
}

/// Reads one frame: `Ok(None)` at a clean end of the stream (before a length).
fn read_frame(input: &mut impl Read) -> std::io::Result<Option<Vec<u8>>> {
    let mut length = [0_u8; 4];
    match input.read_exact(&mut length) {
        Ok(()) => {}
        Err(error) if error.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(error) => return Err(error),
    }
    let length = u32::from_le_bytes(length) as usize;
    if length > MAX_FRAME_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("a frame of {length} bytes is not one of ours"),
        ));
    }
    let mut bytes = vec![0_u8; length];
    input.read_exact(&mut bytes)?;
    Ok(Some(bytes))
}

fn write_frame(output: &mut impl Write, bytes: &[u8]) -> std::io::Result<()> {
    let length = u32::try_from(bytes.len())
        .ok()
        .filter(|&length| length as usize <= MAX_FRAME_BYTES)
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidData, "frame too large"))?;
    output.write_all(&length.to_le_bytes())?;
    output.write_all(bytes)?;
    output.flush()
}

/// Why a request got no reply.
#[derive(Debug)]
pub(crate) enum Failure {
    /// The worker process could not be started: read in-process instead.
    Spawn(String),
    /// The worker died before replying (a crash inside libhdf5, the OOM killer).
    Died {
        /// How it ended.
        status: Option<ExitStatus>,
        /// The last line it wrote on stderr, if any.
        said: Option<String>,
    },
    /// The request outlived the budget; the worker was killed.
    TimedOut(Duration),
    /// The reply did not decode (a bug).
    Protocol(String),
}

impl Failure {
    /// The episode error for a request about `path` that failed this way.
    pub(crate) fn into_error(self, path: &Path) -> EpisodeReadError {
        let (message, hint) = match self {
            Self::Died { status, said } => {
                let how = status.map_or_else(|| "it stopped".to_owned(), describe_status);
                let said = said
                    .map(|line| format!("; it said: {line}"))
                    .unwrap_or_default();
                (
                    format!("reading stopped: the HDF5 library crashed on this file ({how}{said})"),
                    "the file is probably corrupt (a damaged attribute or object header); \
                     re-copy or re-export it, and look at it with `h5dump -H`; the other \
                     episodes were read"
                        .to_owned(),
                )
            }
            Self::TimedOut(budget) => (
                format!(
                    "reading stopped after {} s: the file is probably corrupt",
                    budget.as_secs()
                ),
                "the HDF5 library did not finish this episode within its budget; re-copy or \
                 re-export the file (on a slow network disk, copy it locally first)"
                    .to_owned(),
            ),
            Self::Protocol(why) => (
                format!("the HDF5 worker process sent a reply roboqc cannot use: {why}"),
                "this is a bug in roboqc; please report it with the file".to_owned(),
            ),
            Self::Spawn(why) => (
                format!("cannot start an HDF5 worker process: {why}"),
                "check that the roboqc executable is still there and runnable".to_owned(),
            ),
        };
        EpisodeReadError {
            path: path.to_path_buf(),
            stream: None,
            message,
            hint,
        }
    }
}

/// `killed by SIGSEGV (signal 11)`, `exit code 3`.
fn describe_status(status: ExitStatus) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::process::ExitStatusExt;
        if let Some(signal) = status.signal() {
            let name = match signal {
                2 => "SIGINT",
                4 => "SIGILL",
                6 => "SIGABRT",
                7 => "SIGBUS",
                8 => "SIGFPE",
                9 => "SIGKILL",
                11 => "SIGSEGV",
                15 => "SIGTERM",
                _ => "a signal",
            };
            return format!("killed by {name} (signal {signal})");
        }
    }
    match status.code() {
        Some(code) => format!("exit code {code}"),
        None => status.to_string(),
    }
}

/// One running worker.
struct Worker {
    child: Child,
    /// `None` once closed: the worker then exits at the end of its input.
    stdin: Option<BufWriter<ChildStdin>>,
    replies: Receiver<std::io::Result<Vec<u8>>>,
    /// The end of what the worker wrote on stderr (libhdf5's and glibc's last words).
    stderr_tail: Arc<Mutex<VecDeque<u8>>>,
}

/// How much of a worker's stderr is kept.
const STDERR_TAIL_BYTES: usize = 4096;

impl Worker {
    fn spawn(workers: &Workers) -> std::io::Result<Self> {
        let mut command = Command::new(&workers.program);
        command
            .args(&workers.args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        // A process group of its own: Ctrl-C in the terminal signals the whole foreground
        // group, and `roboqc watch` stops between episodes on it; a worker in that group would
        // die mid-read and its episode would be reported as a crash. The worker still ends
        // with its parent, at the end of its stdin.
        #[cfg(unix)]
        std::os::unix::process::CommandExt::process_group(&mut command, 0);
        let mut child = command.spawn()?;
        let (Some(stdin), Some(stdout), Some(stderr)) =
            (child.stdin.take(), child.stdout.take(), child.stderr.take())
        else {
            let _ = child.kill();
            let _ = child.wait();
            return Err(std::io::Error::other("the worker's pipes were not created"));
        };
        let (sender, replies) = std::sync::mpsc::channel();
        let stderr_tail = Arc::new(Mutex::new(VecDeque::new()));
        // Built before its threads, so that a thread that cannot start drops (and so reaps)
        // the worker.
        let worker = Self {
            child,
            stdin: Some(BufWriter::new(stdin)),
            replies,
            stderr_tail: Arc::clone(&stderr_tail),
        };
        // Replies are read on a thread so that the caller can wait with a timeout (std pipes
        // have none); the thread ends at the worker's end of stdout.
        std::thread::Builder::new()
            .name("hdf5-worker-replies".to_owned())
            .spawn(move || {
                let mut stdout = BufReader::new(stdout);
                loop {
                    let frame = match read_frame(&mut stdout) {
                        Ok(Some(bytes)) => Ok(bytes),
                        Ok(None) => Err(std::io::ErrorKind::UnexpectedEof.into()),
                        Err(error) => Err(error),
                    };
                    let end = frame.is_err();
                    if sender.send(frame).is_err() || end {
                        return;
                    }
                }
            })?;
        std::thread::Builder::new()
            .name("hdf5-worker-stderr".to_owned())
            .spawn(move || {
                let mut stderr = stderr;
                let mut buffer = [0_u8; 1024];
                while let Ok(read) = stderr.read(&mut buffer) {
                    if read == 0 {
                        return;
                    }
                    let mut tail = stderr_tail.lock().unwrap_or_else(PoisonError::into_inner);
                    tail.extend(buffer.iter().take(read));
                    let excess = tail.len().saturating_sub(STDERR_TAIL_BYTES);
                    tail.drain(..excess);
                }
            })?;
        Ok(worker)
    }

    /// Sends one request and waits for its reply, at most `budget`. On `Err` the worker is
    /// gone (killed and reaped).
    fn call(&mut self, request: &[u8], budget: Duration) -> Result<Vec<u8>, Failure> {
        let sent = match self.stdin.as_mut() {
            Some(stdin) => write_frame(stdin, request),
            None => Err(std::io::ErrorKind::BrokenPipe.into()),
        };
        if sent.is_err() {
            return Err(self.died());
        }
        match self.replies.recv_timeout(budget) {
            Ok(Ok(bytes)) => Ok(bytes),
            Ok(Err(_)) | Err(RecvTimeoutError::Disconnected) => Err(self.died()),
            Err(RecvTimeoutError::Timeout) => {
                self.end();
                Err(Failure::TimedOut(budget))
            }
        }
    }

    /// The failure of a worker whose pipe broke: waits for it to end (it has closed stdout,
    /// so it is ending) and reads its last words.
    fn died(&mut self) -> Failure {
        let status = self.wait_briefly();
        // The stderr thread may still be copying the last bytes.
        std::thread::sleep(Duration::from_millis(20));
        let tail = self
            .stderr_tail
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        let bytes: Vec<u8> = tail.iter().copied().collect();
        drop(tail);
        let text = String::from_utf8_lossy(&bytes);
        let said = text
            .lines()
            .rev()
            .map(str::trim)
            .find(|line| !line.is_empty())
            .map(|line| line.chars().take(200).collect());
        Failure::Died { status, said }
    }

    /// Waits up to a second for the worker to exit, then kills it; always reaps it.
    fn wait_briefly(&mut self) -> Option<ExitStatus> {
        let started = Instant::now();
        while started.elapsed() < Duration::from_secs(1) {
            match self.child.try_wait() {
                Ok(Some(status)) => return Some(status),
                Ok(None) => std::thread::sleep(Duration::from_millis(5)),
                Err(_) => break,
            }
        }
        let _ = self.child.kill();
        self.child.wait().ok()
    }

    /// Kills and reaps the worker.
    fn end(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Worker {
    /// Closes the worker's stdin (it exits at the end of its input) and reaps it, so no
    /// worker outlives its pool as a zombie.
    fn drop(&mut self) {
        drop(self.stdin.take());
        self.wait_briefly();
    }
}

/// The worker processes of one dataset (shared by its clones).
pub(crate) struct Pool {
    workers: Workers,
    state: Mutex<PoolState>,
    freed: Condvar,
}

#[derive(Default)]
struct PoolState {
    idle: Vec<Worker>,
    /// Workers alive, idle or busy.
    live: usize,
}

impl std::fmt::Debug for Pool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pool")
            .field("workers", &self.workers)
            .finish_non_exhaustive()
    }
}

impl Pool {
    pub(crate) fn new(workers: Workers) -> Self {
        Self {
            workers,
            state: Mutex::new(PoolState::default()),
            freed: Condvar::new(),
        }
    }

    /// The configured count, else the job count: the size of the rayon pool the caller runs
    /// on, or the number of cores outside one (asking rayon there would start its global pool).
    fn capacity(&self) -> usize {
        self.workers
            .count
            .unwrap_or_else(|| {
                if rayon::current_thread_index().is_some() {
                    rayon::current_num_threads()
                } else {
                    std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
                }
            })
            .max(1)
    }

    /// An idle worker, a new one when fewer than the capacity are alive, else the next one
    /// freed.
    fn acquire(&self) -> Result<Worker, Failure> {
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            if let Some(worker) = state.idle.pop() {
                return Ok(worker);
            }
            if state.live < self.capacity() {
                state.live += 1;
                drop(state);
                return Worker::spawn(&self.workers).map_err(|error| {
                    self.forget_one();
                    Failure::Spawn(format!("{}: {error}", self.workers.program.display()))
                });
            }
            state = self
                .freed
                .wait(state)
                .unwrap_or_else(PoisonError::into_inner);
        }
    }

    fn forget_one(&self) {
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        state.live = state.live.saturating_sub(1);
        drop(state);
        self.freed.notify_one();
    }

    fn give_back(&self, worker: Worker) {
        let mut state = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        state.idle.push(worker);
        drop(state);
        self.freed.notify_one();
    }

    /// Sends `request` to a worker and decodes its reply.
    pub(crate) fn call(&self, request: &Request) -> Result<Reply, Failure> {
        let bytes = postcard::to_allocvec(request)
            .map_err(|error| Failure::Protocol(format!("cannot encode the request: {error}")))?;
        let mut worker = self.acquire()?;
        match worker.call(&bytes, self.workers.budget) {
            Ok(reply) => {
                self.give_back(worker);
                postcard::from_bytes(&reply)
                    .map_err(|error| Failure::Protocol(format!("cannot decode the reply: {error}")))
            }
            Err(failure) => {
                // The worker is gone; a new one starts when next wanted.
                drop(worker);
                self.forget_one();
                Err(failure)
            }
        }
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        let state = self.state.get_mut().unwrap_or_else(PoisonError::into_inner);
        // Every stdin first, so the workers end together; dropping each then reaps it.
        for worker in &mut state.idle {
            drop(worker.stdin.take());
        }
        state.idle.clear();
    }
}

/// Reads one episode through the pool; `None` when no worker could be started (the caller
/// reads in-process then).
pub(crate) fn read_episode(
    pool: &Pool,
    plan: &Plan,
    index: u64,
    ctx: &Context<'_>,
) -> Option<Result<Episode, EpisodeReadError>> {
    let request = Request::Read {
        plan: plan.clone(),
        index,
        dataset: ctx.dataset.to_owned(),
        options: ctx.options.clone(),
    };
    match pool.call(&request) {
        Ok(Reply::Read(result)) => Some((*result).and_then(|episode| checked(episode, plan))),
        Ok(Reply::Listed(_)) => Some(Err(Failure::Protocol(
            "a listing in reply to a read".to_owned(),
        )
        .into_error(&plan.file))),
        Ok(Reply::Invalid(why)) => Some(Err(Failure::Protocol(why).into_error(&plan.file))),
        Err(Failure::Spawn(_)) => None,
        Err(failure) => Some(Err(failure.into_error(&plan.file))),
    }
}

/// Lists one file through the pool; `None` when no worker could be started.
pub(crate) fn list_file(
    pool: &Pool,
    path: &Path,
    label: &str,
) -> Option<Result<Vec<Plan>, String>> {
    let request = Request::List {
        path: path.to_path_buf(),
        label: label.to_owned(),
    };
    match pool.call(&request) {
        Ok(Reply::Listed(listed)) => Some(listed),
        Ok(Reply::Read(_)) => Some(Err(
            "the HDF5 worker answered a listing with an episode (a bug in roboqc)".to_owned(),
        )),
        Ok(Reply::Invalid(why)) => Some(Err(why)),
        Err(Failure::Spawn(_)) => None,
        Err(failure) => Some(Err(failure.into_error(path).message)),
    }
}

/// The episode as received, after checking what the model's constructors would have: every
/// numeric stream has whole rows and one name and kind per column (serde fills private fields
/// without them).
fn checked(episode: Episode, plan: &Plan) -> Result<Episode, EpisodeReadError> {
    for stream in &episode.streams {
        if let StreamData::Numeric(data) = &stream.data {
            let dims = data.dims();
            if dims == 0
                || !data.values().len().is_multiple_of(dims)
                || data.names().len() != dims
                || data.kinds().len() != dims
            {
                return Err(Failure::Protocol(format!(
                    "stream `{}` arrived with {} values, {} names and {} kinds for {dims} columns",
                    stream.name,
                    data.values().len(),
                    data.names().len(),
                    data.kinds().len()
                ))
                .into_error(&plan.file));
            }
        }
    }
    Ok(episode)
}

/// Reads in-process, a panic becoming this episode's error.
pub(crate) fn read_in_process(
    plan: &Plan,
    index: u64,
    ctx: &Context<'_>,
) -> Result<Episode, EpisodeReadError> {
    catch_unwind(AssertUnwindSafe(|| episode::read(plan, index, ctx)))
        .unwrap_or_else(|_| Err(panicked(plan)))
}

fn panicked(plan: &Plan) -> EpisodeReadError {
    EpisodeReadError {
        path: plan.file.clone(),
        stream: None,
        message: "the HDF5 reader panicked on this episode".to_owned(),
        hint: "this is a bug in roboqc; please report it with the file".to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_and_end_cleanly() {
        let mut pipe = Vec::new();
        write_frame(&mut pipe, b"hello").unwrap();
        write_frame(&mut pipe, b"").unwrap();
        let mut input = pipe.as_slice();
        assert_eq!(read_frame(&mut input).unwrap(), Some(b"hello".to_vec()));
        assert_eq!(read_frame(&mut input).unwrap(), Some(Vec::new()));
        assert_eq!(read_frame(&mut input).unwrap(), None);
        // Cut inside a frame: an error, not a clean end.
        let mut cut = &pipe[..6];
        assert!(read_frame(&mut cut).is_err());
        // A length no frame of ours has.
        let mut garbage: &[u8] = &[0xFF, 0xFF, 0xFF, 0xFF, 0];
        assert!(read_frame(&mut garbage).is_err());
    }

    #[test]
    fn failures_name_the_file_and_the_signal() {
        use std::os::unix::process::ExitStatusExt;
        let path = Path::new("/data/bad.hdf5");
        let error = Failure::Died {
            status: Some(ExitStatus::from_raw(11)),
            said: Some("free(): invalid pointer".to_owned()),
        }
        .into_error(path);
        assert_eq!(error.path, path);
        assert_eq!(
            error.message,
            "reading stopped: the HDF5 library crashed on this file (killed by SIGSEGV \
             (signal 11); it said: free(): invalid pointer)"
        );
        assert!(error.hint.contains("corrupt"), "{}", error.hint);
        let error = Failure::TimedOut(Duration::from_mins(1)).into_error(path);
        assert_eq!(
            error.message,
            "reading stopped after 60 s: the file is probably corrupt"
        );
        assert_eq!(describe_status(ExitStatus::from_raw(3 << 8)), "exit code 3");
    }
}
