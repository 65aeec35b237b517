//! Integration tests of the ROS bag reader: committed fixtures written by rosbags and mcap
//! (`scripts/make_ros_fixtures.py`), damaged copies of them, and opt-in real bags.

#![expect(
    clippy::unwrap_used,
    clippy::float_cmp,
    clippy::too_many_lines,
    reason = "tests state expectations with unwrap, compare values the fixtures wrote exactly, and walk one fixture's every stream in one test"
)]

mod damage;
mod fixtures;
mod hostile;
mod read_only;
mod real_data;

use std::path::{Path, PathBuf};

use roboqc_model::{Episode, FrameData, NumericData, ReadOptions, StreamData};
use roboqc_rosbag::RosbagDataset;

/// A fixture's path.
fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// Opens a path and reads its only episode.
fn only_episode(path: &Path, options: &ReadOptions) -> Episode {
    let dataset = RosbagDataset::open(path, options).unwrap();
    assert_eq!(dataset.entries().len(), 1, "{}", path.display());
    dataset.read_episode(&dataset.entries()[0]).unwrap()
}

/// A numeric stream's data.
fn numeric<'e>(episode: &'e Episode, name: &str) -> &'e NumericData {
    match &episode
        .stream(name)
        .unwrap_or_else(|| panic!("no stream {name}"))
        .data
    {
        StreamData::Numeric(data) => data,
        StreamData::Frames(_) => panic!("{name} is frames"),
    }
}

/// A camera stream's frames.
fn frames<'e>(episode: &'e Episode, name: &str) -> &'e FrameData {
    match &episode
        .stream(name)
        .unwrap_or_else(|| panic!("no stream {name}"))
        .data
    {
        StreamData::Frames(frames) => frames,
        StreamData::Numeric(_) => panic!("{name} is numeric"),
    }
}

/// The read issues' messages, joined, for `contains` assertions.
fn issues(episode: &Episode) -> String {
    episode
        .read_issues
        .iter()
        .map(|issue| format!("[{}] {}", issue.kind.as_str(), issue.message))
        .collect::<Vec<_>>()
        .join("\n")
}
