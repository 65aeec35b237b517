//! Damaged copies of the fixtures: cut at many lengths, bytes flipped at many offsets. Every
//! copy must open or fail with an error, and read without panicking.

use roboqc_model::ReadOptions;
use roboqc_rosbag::{RosbagDataset, RosbagError};

use crate::fixture;

fn survive(name: &str, bytes: &[u8]) -> usize {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    let Ok(dataset) = RosbagDataset::open(&path, &ReadOptions::default()) else {
        return 0;
    };
    let mut read = 0;
    for entry in dataset.entries() {
        if let Ok(episode) = dataset.read_episode(entry) {
            read += episode.streams.len();
        }
    }
    read
}

#[test]
fn cut_and_flipped_bags_never_panic() {
    for name in [
        "lz4.mcap",
        "bad_crc.mcap",
        "lz4.bag",
        "bz2.bag",
        "two_takes.mcap",
    ] {
        let bytes = std::fs::read(fixture(name)).unwrap();
        let step = (bytes.len() / 40).max(1);
        let mut readable_cuts = 0;
        for cut in (0..bytes.len()).step_by(step) {
            if survive(name, &bytes[..cut]) > 0 {
                readable_cuts += 1;
            }
        }
        // A bag cut past its first chunk still yields streams.
        assert!(
            readable_cuts > 10,
            "{name}: only {readable_cuts} cuts readable"
        );
        for at in (0..bytes.len()).step_by(step / 2 + 1) {
            let mut flipped = bytes.clone();
            flipped[at] ^= 0x5A;
            survive(name, &flipped);
        }
    }
}

#[test]
fn corrupt_sqlite_never_panics() {
    let bytes = std::fs::read(fixture("ros2_db3/ros2_db3.db3")).unwrap();
    for cut in [0, 100, 4096, bytes.len() / 2, bytes.len() - 1] {
        survive("cut.db3", &bytes[..cut]);
    }
    for at in (0..bytes.len()).step_by(997) {
        let mut flipped = bytes.clone();
        flipped[at] ^= 0xFF;
        survive("flipped.db3", &flipped);
    }
}

#[test]
fn files_that_are_not_bags_are_precise_errors() {
    let dir = tempfile::tempdir().unwrap();
    let garbage = dir.path().join("garbage.mcap");
    std::fs::write(&garbage, b"this is not an mcap file at all").unwrap();
    assert!(!RosbagDataset::looks_like(&garbage));
    let error = RosbagDataset::open(&garbage, &ReadOptions::default()).unwrap_err();
    assert!(matches!(error, RosbagError::Open { .. }), "{error}");
    assert!(error.to_string().contains("neither MCAP"), "{error}");

    let folder = dir.path().join("bag");
    std::fs::create_dir(&folder).unwrap();
    std::fs::write(
        folder.join("metadata.yaml"),
        "rosbag2_bagfile_information: [oops",
    )
    .unwrap();
    let error = RosbagDataset::open(&folder, &ReadOptions::default()).unwrap_err();
    assert!(
        error.to_string().contains("metadata.yaml does not parse"),
        "{error}"
    );

    std::fs::write(
        folder.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n  relative_file_paths: [gone_0.mcap]\n",
    )
    .unwrap();
    let error = RosbagDataset::open(&folder, &ReadOptions::default()).unwrap_err();
    assert!(error.to_string().contains("not there"), "{error}");

    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    assert!(matches!(
        RosbagDataset::open(&empty, &ReadOptions::default()),
        Err(RosbagError::NoBags { .. })
    ));
}
