//! What the fuzz targets share: a dataset copied once into a temporary folder, and one of its
//! files replaced by the fuzzer's bytes on every run, then opened and every episode read. The
//! readers' contract is that this returns (an error is fine); a panic, a hang or a huge
//! allocation is what libFuzzer reports.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use roboqc_model::ReadOptions;

/// A folder that lives as long as the fuzzing process.
pub fn scratch() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| tempfile::tempdir().expect("a temporary folder"))
        .path()
}

/// The repository's fixture `relative` (under `crates/formats/`).
pub fn fixture(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../crates/formats")
        .join(relative)
}

/// Copies the fixture folder `relative` into the scratch folder once, as `name`.
pub fn copied(relative: &str, name: &str) -> PathBuf {
    let target = scratch().join(name);
    if !target.exists() {
        copy_dir(&fixture(relative), &target);
    }
    target
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("create");
    for entry in std::fs::read_dir(from).expect("read fixture") {
        let entry = entry.expect("entry");
        let target = to.join(entry.file_name());
        if entry.file_type().expect("type").is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).expect("copy");
        }
    }
}

/// Opens `path` as a ROS bag and reads every episode.
pub fn read_rosbag(path: &Path) {
    if let Ok(dataset) = roboqc_rosbag::RosbagDataset::open(path, &ReadOptions::default()) {
        for entry in dataset.entries() {
            let _ = dataset.read_episode(entry);
        }
    }
}

/// Opens `path` as a LeRobot dataset and reads every episode.
pub fn read_lerobot(path: &Path) {
    if let Ok(dataset) = roboqc_lerobot::LeRobotDataset::open(path, &ReadOptions::default()) {
        for entry in dataset.entries() {
            let _ = dataset.read_episode(entry);
        }
    }
}

/// Opens `path` as an RLDS dataset and reads every episode.
pub fn read_rlds(path: &Path) {
    if let Ok(dataset) = roboqc_rlds::RldsDataset::open(path, &ReadOptions::default()) {
        for entry in dataset.entries() {
            let _ = dataset.read_episode(entry);
        }
    }
}
