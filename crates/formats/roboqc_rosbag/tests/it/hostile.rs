//! Hostile bags: storage files listed outside the bag, symlinks out of the folder, symlink loops,
//! FIFOs named like bags. Each builds the smallest case from a committed fixture in a temporary
//! folder; a canary (a valid copy of the bag) sits outside the root, so reading it would show.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use roboqc_model::ReadOptions;
use roboqc_rosbag::RosbagDataset;

use crate::fixture;

/// `<tmp>/ds` and `<tmp>/outside/canary.mcap` (a valid bag).
fn workspace() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("ds");
    std::fs::create_dir_all(&root).unwrap();
    let outside = tmp.path().join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::copy(fixture("panda.mcap"), outside.join("canary.mcap")).unwrap();
    (tmp, root, outside)
}

fn within_deadline<T: Send + 'static>(work: impl FnOnce() -> T + Send + 'static) -> T {
    let (send, receive) = mpsc::channel();
    std::thread::spawn(move || send.send(work()));
    receive
        .recv_timeout(Duration::from_secs(20))
        .expect("the reader hung")
}

/// A rosbag2 folder whose metadata.yaml lists `listed` instead of its own file.
fn bag_listing(root: &Path, listed: &str) {
    std::fs::copy(
        fixture("ros2_mcap/ros2_mcap.mcap"),
        root.join("ros2_mcap.mcap"),
    )
    .unwrap();
    let yaml = std::fs::read_to_string(fixture("ros2_mcap/metadata.yaml"))
        .unwrap()
        .replace("ros2_mcap.mcap", listed);
    std::fs::write(root.join("metadata.yaml"), yaml).unwrap();
}

#[test]
fn storage_files_listed_outside_the_bag_are_refused() {
    let (_tmp, root, outside) = workspace();
    for listed in [
        "../outside/canary.mcap".to_owned(),
        format!("{}", outside.join("canary.mcap").display()),
    ] {
        bag_listing(&root, &listed);
        let error = RosbagDataset::open(&root, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(error.contains("outside the bag"), "{listed}: {error}");
        assert!(error.contains(&listed), "{listed}: {error}");
    }
}

#[test]
fn a_symlink_out_of_the_folder_is_refused_and_says_where() {
    let (_tmp, root, outside) = workspace();
    std::fs::copy(fixture("panda.mcap"), root.join("inside.mcap")).unwrap();
    std::os::unix::fs::symlink("../outside/canary.mcap", root.join("escape.mcap")).unwrap();
    std::os::unix::fs::symlink(&outside, root.join("escape_dir")).unwrap();
    let dataset = RosbagDataset::open(&root, &ReadOptions::default()).unwrap();
    let mut refused = 0;
    for entry in dataset.entries() {
        match dataset.read_episode(entry) {
            Ok(_) => assert!(
                entry.file.ends_with("inside.mcap"),
                "{}",
                entry.file.display()
            ),
            Err(error) => {
                assert!(error.to_string().contains("outside the dataset"), "{error}");
                assert!(
                    error.to_string().contains("canary.mcap")
                        || error.to_string().contains("outside")
                );
                refused += 1;
            }
        }
    }
    assert_eq!(refused, 2, "the file link and the folder link");
}

#[test]
fn symlink_loops_are_walked_once() {
    let (_tmp, root, _outside) = workspace();
    std::fs::copy(fixture("panda.mcap"), root.join("a.mcap")).unwrap();
    std::fs::create_dir_all(root.join("sub")).unwrap();
    std::fs::copy(fixture("panda.mcap"), root.join("sub/b.mcap")).unwrap();
    std::os::unix::fs::symlink("..", root.join("sub/back")).unwrap();
    std::os::unix::fs::symlink(".", root.join("sub/self")).unwrap();
    let dataset = RosbagDataset::open(&root, &ReadOptions::default()).unwrap();
    assert_eq!(dataset.entries().len(), 2, "{:?}", dataset.entries());
}

#[test]
fn non_utf8_names_are_read() {
    use std::os::unix::ffi::OsStrExt as _;
    let (_tmp, root, _outside) = workspace();
    let folder = root.join(std::ffi::OsStr::from_bytes(b"take-\xff"));
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::copy(
        fixture("panda.mcap"),
        folder.join(std::ffi::OsStr::from_bytes(b"\xfe_0.mcap")),
    )
    .unwrap();
    std::fs::copy(
        fixture("control.bag"),
        root.join(std::ffi::OsStr::from_bytes(b"\xff.bag")),
    )
    .unwrap();
    let dataset = RosbagDataset::open(&root, &ReadOptions::default()).unwrap();
    assert_eq!(dataset.entries().len(), 2);
    for entry in dataset.entries() {
        dataset.read_episode(entry).unwrap();
        assert!(entry.id.contains('\u{fffd}'), "{}", entry.id);
    }
}

#[test]
fn a_fifo_named_like_a_bag_is_refused_without_blocking() {
    let (_tmp, root, _outside) = workspace();
    std::fs::copy(fixture("panda.mcap"), root.join("a.mcap")).unwrap();
    for name in ["fifo.mcap", "fifo.bag", "fifo.db3"] {
        let status = std::process::Command::new("mkfifo")
            .arg(root.join(name))
            .status()
            .unwrap();
        assert!(status.success());
    }
    let (entries, errors) = within_deadline(move || {
        let dataset = RosbagDataset::open(&root, &ReadOptions::default()).unwrap();
        let errors: Vec<String> = dataset
            .entries()
            .iter()
            .filter_map(|entry| dataset.read_episode(entry).err())
            .map(|error| error.to_string())
            .collect();
        (dataset.entries().len(), errors)
    });
    assert_eq!(entries, 4);
    assert_eq!(errors.len(), 3, "{errors:?}");
    assert!(
        errors
            .iter()
            .all(|error| error.contains("not a regular file")),
        "{errors:?}"
    );
}
