//! Reads every episode of an HDF5 dataset, computes per-column finite counts, extremes and the
//! largest step (what `bench/baseline_hdf5.py` computes), and prints how long it took: the
//! crate-level half of `bench/hdf5.sh`.
//!
//! `read_all PATH [--threads N] [--workers]`: N threads (default 1) read the episodes,
//! in-process, or with `--workers` through N worker processes, which are this executable
//! re-executed with [`roboqc_hdf5::WORKER_ARG`], exactly as `roboqc` does.

use std::ffi::OsString;
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use roboqc_hdf5::{Hdf5Dataset, WORKER_ARG, Workers};
use roboqc_model::{Episode, ReadOptions};

/// `roboqc`'s allocator (its `main.rs` says why), in the reader and in its workers alike.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    if std::env::args_os()
        .nth(1)
        .is_some_and(|arg| arg == WORKER_ARG)
    {
        return roboqc_hdf5::run_worker();
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        eprintln!("usage: read_all PATH [--threads N] [--workers]");
        return ExitCode::from(2);
    };
    let threads = args
        .iter()
        .position(|arg| arg == "--threads")
        .and_then(|at| args.get(at + 1))
        .and_then(|n| n.parse().ok())
        .unwrap_or(1_usize)
        .max(1);
    let workers = if args.iter().any(|arg| arg == "--workers") {
        let Ok(exe) = std::env::current_exe() else {
            eprintln!("cannot find this executable to start workers");
            return ExitCode::from(2);
        };
        let mut workers = Workers::new(exe, vec![OsString::from(WORKER_ARG)]);
        workers.count = Some(threads);
        Some(workers)
    } else {
        None
    };
    let mode = if workers.is_some() {
        "workers"
    } else {
        "in-process"
    };
    let started = Instant::now();
    let dataset = match Hdf5Dataset::open_with(
        std::path::Path::new(path),
        &ReadOptions::default(),
        workers,
    ) {
        Ok(dataset) => dataset,
        Err(error) => {
            eprintln!("{error}");
            return ExitCode::from(2);
        }
    };
    let opened = started.elapsed();
    let next = AtomicUsize::new(0);
    let entries = dataset.entries();
    let totals: Vec<(usize, usize, f64)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let (mut read, mut failed, mut checksum) = (0, 0, 0.0);
                    while let Some(entry) = entries.get(next.fetch_add(1, Ordering::Relaxed)) {
                        match dataset.read_episode(entry) {
                            Ok(episode) => {
                                read += 1;
                                checksum += summarise(&episode);
                            }
                            Err(_) => failed += 1,
                        }
                    }
                    (read, failed, checksum)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|handle| handle.join().unwrap_or((0, 0, f64::NAN)))
            .collect()
    });
    let read: usize = totals.iter().map(|t| t.0).sum();
    let failed: usize = totals.iter().map(|t| t.1).sum();
    let checksum: f64 = totals.iter().map(|t| t.2).sum();
    let secs = started.elapsed().as_secs_f64();
    println!(
        "roboqc_hdf5 {mode} x{threads}: {read} episodes read, {failed} failed, open {:.3} s, \
         total {secs:.3} s, {:.0} episodes/s (checksum {checksum:.6e})",
        opened.as_secs_f64(),
        read as f64 / secs
    );
    ExitCode::SUCCESS
}

/// Per numeric column: finite count, minimum, maximum, largest absolute step; summed into one
/// number so the work cannot be optimised away.
fn summarise(episode: &Episode) -> f64 {
    let mut total = 0.0;
    for (_, data) in episode.numeric_streams() {
        let dims = data.dims();
        let mut finite = vec![0_usize; dims];
        let mut low = vec![f64::INFINITY; dims];
        let mut high = vec![f64::NEG_INFINITY; dims];
        let mut step = vec![0.0_f64; dims];
        let mut previous: Option<&[f64]> = None;
        for row in data.values().chunks_exact(dims) {
            for (dim, &value) in row.iter().enumerate() {
                if value.is_finite() {
                    finite[dim] += 1;
                    low[dim] = low[dim].min(value);
                    high[dim] = high[dim].max(value);
                }
                if let Some(before) = previous {
                    step[dim] = step[dim].max((value - before[dim]).abs());
                }
            }
            previous = Some(row);
        }
        for dim in 0..dims {
            if finite[dim] > 0 {
                total += finite[dim] as f64 + high[dim] - low[dim] + step[dim];
            }
        }
    }
    total
}
