//! Reading throughput on large generated bags: messages/s and MB/s, and the peak memory.
//!
//! `cargo bench -p roboqc_rosbag` writes two ros2-profile MCAP files under
//! `target/bench-data/` on first use (with `scripts/make_ros_fixtures.py --bench`, through the
//! project venv or `ROBOQC_PYTHON`): a mixed bag (7-joint states at 500 Hz, 640×480 rgb8
//! images at ~30 Hz) of `ROBOQC_BENCH_BAG_MB` MB (default 1024) and a joint-states-only bag of
//! a tenth of that. Each is read as one episode, as `roboqc check` does, after one warm-up pass.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use roboqc_model::ReadOptions;
use roboqc_rosbag::RosbagDataset;

fn generate(path: &Path, size_mb: u64, joints_only: bool) {
    if path.exists() {
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../..");
    let python = std::env::var("ROBOQC_PYTHON")
        .unwrap_or_else(|_| "/root/.cache/roboqc-venv/bin/python".to_owned());
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).expect("cannot create target/bench-data");
    }
    eprintln!("writing {} ({size_mb} MB) …", path.display());
    let partial = path.with_extension("partial");
    let mut command = Command::new(&python);
    command
        .arg(root.join("scripts/make_ros_fixtures.py"))
        .args(["--bench", &size_mb.to_string()])
        .arg(&partial);
    if joints_only {
        command.arg("--joints-only");
    }
    let status = command
        .status()
        .expect("cannot run the generator (set ROBOQC_PYTHON)");
    assert!(status.success(), "the generator failed");
    std::fs::rename(&partial, path).expect("cannot move the generated bag");
}

/// Peak resident memory of this process, from /proc (Linux).
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|line| line.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn run(label: &str, path: &Path) {
    let bytes = std::fs::metadata(path).map_or(0, |meta| meta.len()) as f64;
    let dataset = RosbagDataset::open(path, &ReadOptions::default()).expect("cannot open");
    let entry = dataset.entries()[0].clone();
    let _ = dataset.read_episode(&entry).expect("cannot read"); // warm the page cache
    let start = Instant::now();
    let episode = dataset.read_episode(&entry).expect("cannot read");
    let secs = start.elapsed().as_secs_f64();
    let messages: f64 = episode.meta.extra["messages_read"].parse().unwrap_or(0.0);
    let rows: usize = episode.streams.iter().map(roboqc_model::Stream::len).sum();
    println!(
        "{label}: {:.0} MB, {messages:.0} messages ({rows} stream rows) in {secs:.2} s: {:.0} messages/s, {:.0} MB/s; peak RSS so far {:.0} MB; {} read issue(s)",
        bytes / 1e6,
        messages / secs,
        bytes / 1e6 / secs,
        peak_rss_mb().unwrap_or(f64::NAN),
        episode.read_issues.len()
    );
}

fn main() {
    let size_mb: u64 = std::env::var("ROBOQC_BENCH_BAG_MB")
        .ok()
        .and_then(|text| text.parse().ok())
        .unwrap_or(1024);
    let dir: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../target/bench-data");
    let mixed = dir.join(format!("ros2_mixed_{size_mb}mb.mcap"));
    let joints = dir.join(format!("ros2_joints_{}mb.mcap", (size_mb / 10).max(1)));
    generate(&mixed, size_mb, false);
    generate(&joints, (size_mb / 10).max(1), true);
    run("mixed (images + joint states)", &mixed);
    run("joint states only", &joints);
}
