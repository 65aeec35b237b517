//! Reading through worker processes (`src/worker.rs`): the same episodes as in-process, and a
//! worker that crashes or hangs costs only its own episode.
//!
//! `tests/hostile/corrupt_string_attr.hdf5` (written by `tests/fixtures/generate.py`) makes
//! Debian's libhdf5 segfault for real: it is read only through workers, never in-process.
//!
//! A hang is made with a named pipe put where a listed file was: libhdf5's `open` of a FIFO
//! without a writer blocks. A crash is a real `SIGABRT` sent to the worker blocked there, which
//! is what glibc's `free(): invalid pointer` or a failed assertion in libhdf5 raise. (A sent
//! `SIGSEGV` would not do: Rust's runtime handles it, to tell stack overflows apart, and the
//! process goes on; a real fault re-faults and dies, which the unit tests' messages cover.)

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use roboqc_hdf5::{Hdf5Dataset, Workers};
use roboqc_model::ReadOptions;

use crate::fixtures_dir;

/// Workers running the crate's bare worker binary, tagged with `marker` on their command line
/// so a test can find its own among the processes of the test binary.
fn workers(marker: &str, count: usize, budget: Duration) -> Workers {
    Workers {
        program: PathBuf::from(env!("CARGO_BIN_EXE_roboqc_hdf5_worker")),
        args: vec![OsString::from(format!("--test-marker={marker}"))],
        count: Some(count),
        budget,
    }
}

/// Pids of live (or zombie) child processes of this test whose command line holds `marker`.
fn worker_pids(marker: &str) -> Vec<u32> {
    let me = std::process::id().to_string();
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Some(pid) = entry
            .file_name()
            .to_str()
            .and_then(|n| n.parse::<u32>().ok())
        else {
            continue;
        };
        let stat = std::fs::read_to_string(entry.path().join("stat")).unwrap_or_default();
        // `pid (comm) state ppid …`: the parent is the fourth field, after the `)`.
        let ppid = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1));
        if ppid != Some(me.as_str()) {
            continue;
        }
        let cmdline = std::fs::read(entry.path().join("cmdline")).unwrap_or_default();
        if String::from_utf8_lossy(&cmdline).contains(&format!("--test-marker={marker}")) {
            pids.push(pid);
        }
    }
    pids
}

/// A folder holding copies of two fixtures.
fn two_file_dataset() -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("a temporary folder");
    for name in ["aloha_raw.hdf5", "robomimic_lift.hdf5"] {
        std::fs::copy(fixtures_dir().join(name), dir.path().join(name)).expect("a copy");
    }
    dir
}

/// Puts a named pipe where `path` was: opening it for reading blocks until a writer comes.
fn replace_with_fifo(path: &Path) {
    std::fs::remove_file(path).expect("the file to replace");
    make_fifo(path);
}

fn make_fifo(path: &Path) {
    let status = Command::new("mkfifo").arg(path).status().expect("mkfifo");
    assert!(status.success(), "mkfifo failed");
}

#[test]
fn workers_read_what_in_process_reading_reads() {
    let dir = fixtures_dir();
    let options = ReadOptions::default();
    let local = Hdf5Dataset::open_with(&dir, &options, None).unwrap();
    let remote = Hdf5Dataset::open_with(
        &dir,
        &options,
        Some(workers("same", 2, Duration::from_mins(1))),
    )
    .unwrap();
    assert!(remote.uses_workers() && !local.uses_workers());
    assert_eq!(remote.entries(), local.entries(), "listed by a worker");
    assert_eq!(remote.format(), local.format());
    let read_all = |dataset: &Hdf5Dataset| -> Vec<String> {
        std::thread::scope(|scope| {
            let handles: Vec<_> = dataset
                .entries()
                .iter()
                .map(|entry| scope.spawn(move || format!("{:?}", dataset.read_episode(entry))))
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        })
    };
    let remote_episodes = read_all(&remote);
    assert_eq!(remote_episodes, read_all(&local));
    assert!(
        remote_episodes.last().unwrap().starts_with("Err("),
        "the truncated file still reads as an error"
    );
    // Seven entries from four threads at a time, but never more than two workers.
    let pids = worker_pids("same");
    assert!(!pids.is_empty() && pids.len() <= 2, "{pids:?}");
    // Each in a process group of its own, out of reach of the terminal's Ctrl-C.
    let group = |pid: &str| {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        // `pid (comm) state ppid pgrp …`
        stat.rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(2).map(str::to_owned))
    };
    let ours = group("self");
    for pid in &pids {
        assert_eq!(
            group(&pid.to_string()),
            Some(pid.to_string()),
            "worker {pid}"
        );
        assert_ne!(group(&pid.to_string()), ours);
    }
    drop(remote);
    assert_eq!(
        worker_pids("same"),
        Vec::<u32>::new(),
        "no worker outlives its pool"
    );
}

#[test]
fn a_file_that_crashes_libhdf5_costs_only_its_episode() {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let hostile = fixtures_dir()
        .parent()
        .expect("tests/")
        .join("hostile/corrupt_string_attr.hdf5");
    std::fs::copy(&hostile, dir.path().join("a_hostile.hdf5")).unwrap();
    std::fs::copy(
        fixtures_dir().join("robomimic_lift.hdf5"),
        dir.path().join("b_robomimic.hdf5"),
    )
    .unwrap();
    let dataset = Hdf5Dataset::open_with(
        dir.path(),
        &ReadOptions::default(),
        Some(workers("segfault", 2, Duration::from_mins(1))),
    )
    .unwrap();
    let ids: Vec<&str> = dataset.entries().iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        [
            "a_hostile.hdf5:demo_0",
            "b_robomimic.hdf5:demo_0",
            "b_robomimic.hdf5:demo_1",
            "b_robomimic.hdf5:demo_2"
        ],
        "listing reads no attribute the damage is in"
    );
    let results: Vec<_> = dataset
        .entries()
        .iter()
        .map(|entry| dataset.read_episode(entry))
        .collect();
    let error = results[0].as_ref().unwrap_err();
    assert!(error.path.ends_with("a_hostile.hdf5"), "{error}");
    assert_eq!(
        error.message,
        "reading stopped: the HDF5 library crashed on this file (killed by SIGSEGV (signal 11))",
        "Debian's libhdf5 1.10.8 segfaults on this file; a libhdf5 that does not needs another \
         corruption in tests/fixtures/generate.py to keep this test meaningful"
    );
    for (result, steps) in results[1..].iter().zip([10, 12, 0]) {
        let episode = result.as_ref().unwrap();
        let eef = episode.stream("obs/robot0_eef_pos").unwrap();
        assert_eq!(eef.len(), steps);
    }
}

#[test]
fn a_worker_that_crashes_costs_only_its_episode() {
    let dir = two_file_dataset();
    let dataset = Hdf5Dataset::open_with(
        dir.path(),
        &ReadOptions::default(),
        Some(workers("crash", 1, Duration::from_mins(1))),
    )
    .unwrap();
    let ids: Vec<&str> = dataset.entries().iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids[0], "aloha_raw.hdf5");
    replace_with_fifo(&dir.path().join("aloha_raw.hdf5"));
    let started = Instant::now();
    let result = std::thread::scope(|scope| {
        let reading = scope.spawn(|| dataset.read_episode(&dataset.entries()[0]));
        // The one worker is now blocked inside libhdf5's open; abort it there.
        let pid = loop {
            if let Some(&pid) = worker_pids("crash").first() {
                break pid;
            }
            assert!(
                started.elapsed() < Duration::from_secs(20),
                "no worker started"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        std::thread::sleep(Duration::from_millis(200));
        let killed = Command::new("kill")
            .args(["-ABRT", &pid.to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        reading.join().unwrap()
    });
    let error = result.unwrap_err();
    assert!(error.path.ends_with("aloha_raw.hdf5"), "{error}");
    assert!(
        error.message.starts_with(
            "reading stopped: the HDF5 library crashed on this file (killed by SIGABRT"
        ),
        "{error}"
    );
    assert!(error.hint.contains("corrupt"), "{}", error.hint);
    // The pool replaced the worker: the other file's demos read.
    for entry in &dataset.entries()[1..3] {
        let episode = dataset.read_episode(entry).unwrap();
        assert!(episode.stream("actions").is_some(), "{}", entry.id);
    }
    assert_eq!(worker_pids("crash").len(), 1, "one worker, the replacement");
    drop(dataset);
    assert_eq!(worker_pids("crash"), Vec::<u32>::new(), "no zombie");
}

#[test]
fn a_read_that_outlives_its_budget_is_stopped() {
    let dir = two_file_dataset();
    let budget = Duration::from_secs(1);
    let dataset = Hdf5Dataset::open_with(
        dir.path(),
        &ReadOptions::default(),
        Some(workers("hang", 1, budget)),
    )
    .unwrap();
    replace_with_fifo(&dir.path().join("aloha_raw.hdf5"));
    let started = Instant::now();
    let error = dataset.read_episode(&dataset.entries()[0]).unwrap_err();
    let took = started.elapsed();
    assert!(took >= budget && took < Duration::from_secs(15), "{took:?}");
    assert_eq!(
        error.message,
        "reading stopped after 1 s: the file is probably corrupt"
    );
    assert!(error.path.ends_with("aloha_raw.hdf5"));
    let episode = dataset.read_episode(&dataset.entries()[1]).unwrap();
    assert_eq!(
        episode.meta.episode_id.as_deref(),
        Some("robomimic_lift.hdf5:demo_0")
    );
}

#[test]
fn a_single_file_that_hangs_while_listed_is_one_unreadable_episode() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stuck.hdf5");
    make_fifo(&path);
    let dataset = Hdf5Dataset::open_with(
        &path,
        &ReadOptions::default(),
        Some(workers("list", 1, Duration::from_secs(1))),
    )
    .unwrap();
    let error = dataset.read_episode(&dataset.entries()[0]).unwrap_err();
    let text = error.to_string();
    assert!(
        text.contains("reading stopped after 1 s") && text.contains("stuck.hdf5"),
        "{text}"
    );
}

#[test]
fn as_many_workers_as_the_rayon_pool_has_threads() {
    let dir = fixtures_dir();
    let mut config = workers("jobs", 1, Duration::from_mins(1));
    config.count = None;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let dataset = pool
        .install(|| Hdf5Dataset::open_with(&dir, &ReadOptions::default(), Some(config)))
        .unwrap();
    let read = std::sync::atomic::AtomicUsize::new(0);
    let most = std::sync::atomic::AtomicUsize::new(0);
    pool.install(|| {
        rayon::scope(|scope| {
            for _ in 0..12 {
                scope.spawn(|_| {
                    for entry in dataset.entries() {
                        let _ = dataset.read_episode(entry);
                    }
                    read.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    most.fetch_max(
                        worker_pids("jobs").len(),
                        std::sync::atomic::Ordering::Relaxed,
                    );
                });
            }
        });
    });
    assert_eq!(read.into_inner(), 12);
    assert!(most.into_inner() <= 3, "never more workers than jobs");
    // Three threads asked at once from the start: one worker each, all kept for reuse (this
    // machine has 2 cores, so the count is the pool's, not the cores').
    assert_eq!(worker_pids("jobs").len(), 3);
    drop(dataset);
    assert_eq!(worker_pids("jobs"), Vec::<u32>::new());
}
