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

/// Every MCAP fixture, and with `ROBOQC_REAL_DATA_DIR` every real MCAP.
fn mcap_files() -> Vec<std::path::PathBuf> {
    let mut files: Vec<_> = [
        "lz4.mcap",
        "bad_crc.mcap",
        "two_takes.mcap",
        "urdf.mcap",
        "panda.mcap",
        "truncated.mcap",
        "json.mcap",
        "ros2_mcap/ros2_mcap.mcap",
        "split_mcap/split_0.mcap",
        "pixels/defects_mcap/defects_mcap.mcap",
    ]
    .into_iter()
    .map(fixture)
    .collect();
    if let Some(real) = std::env::var_os("ROBOQC_REAL_DATA_DIR") {
        let mut pending = vec![std::path::PathBuf::from(real)];
        while let Some(dir) = pending.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    pending.push(path);
                } else if path.extension().is_some_and(|ext| ext == "mcap") {
                    files.push(path);
                }
            }
        }
    }
    files.sort();
    files
}

/// Opens the bag (which reads its header, footer and summary) and, now and then, reads it.
fn open_and_sometimes_read(path: &std::path::Path, read: bool) {
    if let Ok(dataset) = RosbagDataset::open(path, &ReadOptions::default())
        && read
    {
        for entry in dataset.entries() {
            let _ = dataset.read_episode(entry);
        }
    }
}

/// The whole reader on damaged MCAPs, a few hundred copies each (the summary reader alone meets
/// every flip and cut in `container::mcap_file`'s unit tests).
#[test]
fn mcap_files_damaged_near_their_summary_never_panic() {
    use std::io::{Seek, SeekFrom, Write};
    let mut runs = 0_usize;
    for source in mcap_files() {
        let bytes = std::fs::read(&source).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(source.file_name().unwrap());
        std::fs::write(&path, &bytes).unwrap();
        // The header, the summary and the footer: bytes there flipped, zeroed and made an
        // attachment opcode (0x09), about 300 of them.
        let footer = bytes.len().saturating_sub(8 + 29);
        let summary_start = if bytes.len() > 45 && bytes.ends_with(b"\x89MCAP0\r\n") {
            u64_at(&bytes, footer + 9).min(footer)
        } else {
            footer
        };
        let mut file = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
        let offsets: Vec<usize> = (0..bytes.len().min(64))
            .chain(summary_start.saturating_sub(32)..bytes.len())
            .collect();
        let step = offsets.len() / 300 + 1;
        for (n, &at) in offsets.iter().enumerate().filter(|(n, _)| n % step == 0) {
            for value in [bytes[at] ^ 0xFF, 0x00, 0x09] {
                file.seek(SeekFrom::Start(at as u64)).unwrap();
                file.write_all(&[value]).unwrap();
                open_and_sometimes_read(&path, n % (step * 17) == 0);
                runs += 1;
            }
            file.seek(SeekFrom::Start(at as u64)).unwrap();
            file.write_all(&bytes[at..=at]).unwrap();
        }
        // Cut at 100 lengths in the last 512 bytes, 64 in the first, and 100 spread over the
        // file, longest first (one copy, shortened in place).
        let mut cuts: Vec<usize> = (bytes.len().saturating_sub(512)..bytes.len())
            .step_by(5)
            .chain(0..bytes.len().min(64))
            .chain((0..bytes.len()).step_by(bytes.len() / 100 + 1))
            .collect();
        cuts.sort_unstable();
        cuts.dedup();
        for (n, &cut) in cuts.iter().rev().enumerate() {
            file.set_len(cut as u64).unwrap();
            open_and_sometimes_read(&path, n % 31 == 0);
            runs += 1;
        }
    }
    assert!(runs > 5_000, "{runs} damaged copies opened");
}

#[test]
fn an_attachment_shaped_record_in_the_summary_is_skipped() {
    // Replace the summary's Statistics record of lz4.mcap by an attachment record of the same
    // length whose body ends two bytes into its CRC, and keep the summary CRC right.
    let mut bytes = std::fs::read(fixture("lz4.mcap")).unwrap();
    let footer = bytes.len() - 8 - 29;
    let summary_start = u64_at(&bytes, footer + 9);
    let mut at = summary_start;
    while bytes[at] != 0x0b {
        at += 9 + u64_at(&bytes, at + 1);
    }
    let len = u64_at(&bytes, at + 1);
    let mut body = vec![0_u8; len];
    // log_time, create_time, name (len - 34 bytes), media_type "", data_len 0: 2 bytes left.
    body[16..20].copy_from_slice(&((len - 34) as u32).to_le_bytes());
    bytes[at] = 0x09;
    bytes[at + 9..at + 9 + len].copy_from_slice(&body);
    let crc = crc32fast::hash(&bytes[summary_start..footer + 25]);
    bytes[footer + 25..footer + 29].copy_from_slice(&crc.to_le_bytes());
    // The crate's own summary reader panics on it: the reason ours walks the summary itself.
    // If this starts to fail, mcap fixed it and `mcap::Summary`'s reader can take over.
    let crate_reader = std::panic::catch_unwind(|| mcap::Summary::read(&bytes));
    assert!(
        crate_reader.is_err(),
        "mcap::Summary::read no longer panics"
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("attachment.mcap");
    std::fs::write(&path, &bytes).unwrap();
    let episode = crate::only_episode(&path, &ReadOptions::default());
    let text = crate::issues(&episode);
    assert!(episode.read_issues.is_empty(), "{text}");
    assert!(
        !episode
            .meta
            .extra
            .contains_key("mcap.summary:attachment.mcap")
    );
    assert_eq!(episode.stream("/joint_states/position").unwrap().len(), 25);
}
