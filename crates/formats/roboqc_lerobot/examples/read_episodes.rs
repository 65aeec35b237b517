//! Reading speed of this crate alone: opens a LeRobot dataset and reads every episode, in
//! process and on one thread, `PASSES` times over, and prints episodes/s and MB/s (data-file
//! bytes / 1e6) of each pass, then of the median and the fastest pass. No checks, no report, no thread pool: what
//! `read_episode` costs, to compare one build of the reader with another on the same files.
//!
//! `cargo run --release -p roboqc_lerobot --example read_episodes -- DATASET [PASSES]`
//!
//! For the bench dataset of `bench/run.sh` (`target/bench-data/lerobot_1000`, made by
//! `scripts/make_sample_dataset.py --episodes 1000 --no-videos --no-defects --length-secs 10`)
//! or a real one (`$ROBOQC_REAL_DATA_DIR/g1_lerobot_v21`). Run it on a warm page cache: the
//! first pass warms it. It first prints a digest of everything the episodes hold, to show that
//! two builds read the same.

use std::hash::{DefaultHasher, Hash as _, Hasher as _};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use roboqc_lerobot::LeRobotDataset;
use roboqc_model::ReadOptions;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(root) = args.next().map(PathBuf::from) else {
        eprintln!("usage: read_episodes DATASET [PASSES]");
        return ExitCode::from(2);
    };
    let passes: usize = args.next().and_then(|text| text.parse().ok()).unwrap_or(5);
    let dataset = match LeRobotDataset::open(&root, &ReadOptions::default()) {
        Ok(dataset) => dataset,
        Err(error) => {
            eprintln!("error: {error}");
            return ExitCode::from(2);
        }
    };
    let entries = dataset.entries();
    let mut files: Vec<&PathBuf> = entries.iter().map(|entry| &entry.file).collect();
    files.sort();
    files.dedup();
    let bytes: u64 = files
        .iter()
        .filter_map(|file| std::fs::metadata(file).ok())
        .map(|metadata| metadata.len())
        .sum();
    let megabytes = bytes as f64 / 1e6;
    println!(
        "{}: {} episodes, {megabytes:.2} MB in {} data files",
        root.display(),
        entries.len(),
        files.len()
    );
    // Everything read (values, kinds, timestamps, declarations, issues, errors), hashed from its
    // `Debug` text (`f64`'s is exact), outside the timed passes: two builds of the reader that
    // print the same digest read the same episodes.
    let mut digest = DefaultHasher::new();
    for entry in entries {
        format!("{:?}", dataset.read_episode(entry)).hash(&mut digest);
    }
    println!("digest of everything read: {:016x}", digest.finish());
    let mut times = Vec::with_capacity(passes);
    for pass in 1..=passes {
        let start = Instant::now();
        let mut values = 0_usize;
        let mut failed = 0_usize;
        for entry in entries {
            match dataset.read_episode(entry) {
                Ok(episode) => {
                    values += episode
                        .numeric_streams()
                        .map(|(_, data)| data.values().len())
                        .sum::<usize>();
                }
                Err(_) => failed += 1,
            }
        }
        let secs = start.elapsed().as_secs_f64();
        times.push(secs);
        println!(
            "pass {pass}: {secs:.3} s, {:.0} episodes/s, {:.1} MB/s ({values} values, {failed} episodes failed)",
            entries.len() as f64 / secs,
            megabytes / secs
        );
    }
    times.sort_by(f64::total_cmp);
    for (what, secs) in [
        ("median", times.get(times.len() / 2)),
        ("fastest", times.first()),
    ] {
        let Some(&secs) = secs else { continue };
        println!(
            "{what} of {passes}: {secs:.4} s, {:.0} episodes/s, {:.1} MB/s",
            entries.len() as f64 / secs,
            megabytes / secs
        );
    }
    ExitCode::SUCCESS
}
