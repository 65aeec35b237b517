//! Reading a bag never writes beside it: every fixture family (rosbag2 SQLite, in WAL mode too,
//! MCAP, ROS 1, split bags, damaged files) is read from a copy, episodes and camera frames, and
//! the copy must hold the same files with the same bytes afterwards. The copy sits in a folder
//! named with `?`, `#`, `%` and a space, which SQLite's `file:` URIs must escape.

use std::collections::BTreeMap;
use std::hash::{DefaultHasher, Hasher};
use std::path::{Path, PathBuf};

use roboqc_model::{FrameSource, ReadOptions, StreamData};
use roboqc_rosbag::RosbagDataset;

use crate::fixture;

/// Every file under `root` (relative path → size and hash of its bytes).
fn snapshot(root: &Path) -> BTreeMap<PathBuf, (u64, u64)> {
    let mut files = BTreeMap::new();
    let mut pending = vec![root.to_path_buf()];
    while let Some(dir) = pending.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                pending.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                let mut hasher = DefaultHasher::new();
                hasher.write(&bytes);
                let relative = path.strip_prefix(root).unwrap().to_path_buf();
                files.insert(relative, (bytes.len() as u64, hasher.finish()));
            }
        }
    }
    files
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let target = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_tree(&path, &target);
        } else {
            std::fs::copy(&path, &target).unwrap();
        }
    }
}

/// Reads every episode of the dataset at `root` and every camera's frames; returns how many
/// episodes and frames were read.
fn read_everything(root: &Path) -> (usize, usize) {
    let dataset = RosbagDataset::open(root, &ReadOptions::default()).unwrap();
    let mut frames = 0;
    for entry in dataset.entries() {
        let Ok(episode) = dataset.read_episode(entry) else {
            continue;
        };
        for camera in episode.cameras() {
            let StreamData::Frames(data) = &camera.data else {
                continue;
            };
            let FrameSource::BagMessages {
                path,
                topic,
                log_times,
                ..
            } = &data.source
            else {
                continue;
            };
            let _ = roboqc_rosbag::read_frames(path, topic, &mut |_| frames += 1);
            let wanted = [log_times[0], log_times[log_times.len() - 1]];
            let _ = roboqc_rosbag::read_frames_at(path, topic, &wanted, &mut |_, _| frames += 1);
        }
    }
    (dataset.entries().len(), frames)
}

/// Copies `sources` (name in the copy → folder or file) under one odd-named folder, reads it all
/// and asserts nothing changed; returns the counts read.
fn assert_read_leaves_no_trace(sources: &[(&str, PathBuf)], wal: &[&str]) -> (usize, usize) {
    let temp = tempfile::tempdir().unwrap();
    let root = temp.path().join("bags ?#%41 copy");
    std::fs::create_dir_all(&root).unwrap();
    for (name, source) in sources {
        if source.is_dir() {
            copy_tree(source, &root.join(name));
        } else {
            std::fs::copy(source, root.join(name)).unwrap();
        }
    }
    // rosbag2 records in WAL mode; rosbags' writer does not, so some copies are switched to it
    // (SQLite removes the -wal and -shm files again when this connection closes).
    for db3 in wal {
        let db = rusqlite::Connection::open(root.join(db3)).unwrap();
        let mode: String = db
            .query_row("PRAGMA journal_mode=WAL", [], |row| row.get(0))
            .unwrap();
        assert_eq!(mode, "wal");
        db.close().unwrap();
    }
    let before = snapshot(&root);
    assert!(
        before
            .keys()
            .all(|file| !file.to_string_lossy().ends_with("-shm")),
        "{before:?}"
    );
    let read = read_everything(&root);
    let after = snapshot(&root);
    let added: Vec<&PathBuf> = after.keys().filter(|f| !before.contains_key(*f)).collect();
    assert!(added.is_empty(), "reading created {added:?}");
    assert_eq!(before, after, "reading changed a file");
    read
}

#[test]
fn reading_every_fixture_family_writes_nothing() {
    let sources: Vec<(&str, PathBuf)> = [
        "ros2_db3",
        "zstd_messages",
        "ros2_mcap",
        "split_mcap",
        "lz4.mcap",
        "truncated.mcap",
        "bad_crc.mcap",
        "lz4.bag",
        "truncated.bag",
        "pixels",
    ]
    .into_iter()
    .map(|name| (name, fixture(name)))
    .chain([("wal_db3", fixture("ros2_db3"))])
    .collect();
    let (episodes, frames) = assert_read_leaves_no_trace(&sources, &["wal_db3/ros2_db3.db3"]);
    assert_eq!(episodes, 12);
    assert!(frames > 100, "{frames} frames read");
}

#[test]
fn reading_the_real_bags_writes_nothing() {
    let Some(dir) = std::env::var_os("ROBOQC_REAL_DATA_DIR") else {
        eprintln!("skipped: set ROBOQC_REAL_DATA_DIR to run the real-data tests");
        return;
    };
    let real = Path::new(&dir);
    // The real sqlite3 bags come with the -shm and -wal files a read-write open left: copied
    // without them, as a recorder leaves a bag it closed cleanly.
    let temp = tempfile::tempdir().unwrap();
    let clean = temp.path().join("ros2_rosbag2_test_bags");
    copy_tree(&real.join("ros2_rosbag2_test_bags"), &clean);
    for side in ["empty_bag/empty_bag_0.db3", "talker/talker.db3"] {
        for suffix in ["-shm", "-wal"] {
            let _ = std::fs::remove_file(clean.join(format!("sqlite3/{side}{suffix}")));
        }
    }
    let sources: Vec<(&str, PathBuf)> = [
        "evo",
        "lerobot_realsense_bag",
        "rosbagjs_fixtures",
        "rerun_rosbag2_mcap",
        "rerun_mcap_nonros",
    ]
    .into_iter()
    .map(|name| (name, real.join(name)))
    .chain([("ros2_rosbag2_test_bags", clean)])
    .collect();
    let (episodes, frames) = assert_read_leaves_no_trace(&sources, &[]);
    assert!(episodes >= 20, "{episodes} episodes");
    assert!(frames > 0, "{frames} frames");
}

#[test]
fn transactions_left_in_a_wal_file_are_reported_not_read() {
    // A recorder that stopped before a checkpoint leaves messages in `-wal`: reading them would
    // need SQLite to write the `-shm`, so they are reported instead.
    let temp = tempfile::tempdir().unwrap();
    let bag = temp.path().join("crashed");
    copy_tree(&fixture("ros2_db3"), &bag);
    let db = rusqlite::Connection::open(bag.join("ros2_db3.db3")).unwrap();
    let _: String = db
        .query_row("PRAGMA journal_mode=WAL", [], |row| row.get(0))
        .unwrap();
    db.execute_batch(
        "PRAGMA wal_autocheckpoint=0; INSERT INTO messages (topic_id, timestamp, data) SELECT topic_id, timestamp + 1, data FROM messages;",
    )
    .unwrap();
    // The writer stays open, as a crashed recorder's file does: the -wal holds the copies.
    let wal = std::fs::metadata(bag.join("ros2_db3.db3-wal"))
        .unwrap()
        .len();
    assert!(wal > 0);
    let episode = crate::only_episode(&bag, &ReadOptions::default());
    let text = crate::issues(&episode);
    assert!(
        text.contains(&format!(
            "a {wal}-byte `-wal` file beside it holds transactions"
        )),
        "{text}"
    );
    assert_eq!(episode.stream("/joint_states/position").unwrap().len(), 25);
    drop(db);
}
