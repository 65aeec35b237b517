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

fn u32_at(bytes: &[u8], at: usize) -> usize {
    u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize
}

fn u64_at(bytes: &[u8], at: usize) -> usize {
    u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize
}

/// Offset of the value of `name=` in a ROS 1 record header starting at `at`.
fn ros1_field(bytes: &[u8], at: usize, name: &[u8]) -> Option<usize> {
    let header_len = u32_at(bytes, at);
    let mut field = at + 4;
    while field < at + 4 + header_len {
        let len = u32_at(bytes, field);
        let body = &bytes[field + 4..field + 4 + len];
        if body.starts_with(name) && body.get(name.len()) == Some(&b'=') {
            return Some(field + 4 + name.len() + 1);
        }
        field += 4 + len;
    }
    None
}

#[test]
fn stale_ros1_index_is_reported() {
    let mut bytes = std::fs::read(fixture("lz4.bag")).unwrap();
    let header = 13;
    let index_pos = u64_at(&bytes, ros1_field(&bytes, header, b"index_pos").unwrap());
    // Walk the index section to the first chunk info record (op 0x06) and add one message to
    // its first connection's count.
    let mut at = index_pos;
    loop {
        let op = bytes[ros1_field(&bytes, at, b"op").unwrap()];
        let header_len = u32_at(&bytes, at);
        let data = at + 4 + header_len + 4;
        if op == 0x06 {
            let count = u32_at(&bytes, data + 4) as u32 + 1;
            bytes[data + 4..data + 8].copy_from_slice(&count.to_le_bytes());
            break;
        }
        at = data + u32_at(&bytes, at + 4 + header_len);
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stale.bag");
    std::fs::write(&path, &bytes).unwrap();
    let episode = crate::only_episode(&path, &ReadOptions::default());
    let text = crate::issues(&episode);
    assert!(
        text.contains("the index counts") && text.contains("but the chunks hold"),
        "{text}"
    );
    assert_eq!(
        episode.stream("/joint_states/position").unwrap().len(),
        20,
        "the data is still read"
    );
}

#[test]
fn stale_mcap_summary_is_reported() {
    let mut bytes = std::fs::read(fixture("lz4.mcap")).unwrap();
    let footer = bytes.len() - 8 - 29;
    let summary_start = u64_at(&bytes, footer + 9);
    // Find the Statistics record (opcode 0x0b) and add one to its message count.
    let mut at = summary_start;
    while bytes[at] != 0x0b {
        at += 9 + u64_at(&bytes, at + 1);
    }
    let count = u64_at(&bytes, at + 9) as u64 + 1;
    bytes[at + 9..at + 17].copy_from_slice(&count.to_le_bytes());
    // Keep the summary CRC right, so that only the counts disagree.
    let crc = crc32fast::hash(&bytes[summary_start..footer + 25]);
    bytes[footer + 25..footer + 29].copy_from_slice(&crc.to_le_bytes());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stale.mcap");
    std::fs::write(&path, &bytes).unwrap();
    let episode = crate::only_episode(&path, &ReadOptions::default());
    let text = crate::issues(&episode);
    assert!(
        text.contains(
            "the summary's Statistics record counts 47 message(s) but the data section holds 46"
        ),
        "{text}"
    );
    // A broken summary CRC makes the summary unusable, and says so.
    bytes[footer + 25] ^= 1;
    std::fs::write(&path, &bytes).unwrap();
    let episode = crate::only_episode(&path, &ReadOptions::default());
    assert!(episode.meta.extra["mcap.summary:stale.mcap"].contains("fails its CRC"));
}
