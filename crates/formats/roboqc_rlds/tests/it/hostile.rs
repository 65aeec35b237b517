//! Hostile RLDS folders: a shard that is a symlink out of the dataset, a FIFO named like a
//! shard, a metadata file linked out. Each is a copy of the clean fixture in a temporary folder;
//! the canary outside is a valid shard, so reading it would add episodes.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use roboqc_model::ReadOptions;
use roboqc_rlds::RldsDataset;

const SHARD: &str = "toy_rlds-val.tfrecord-00000-of-00001";

fn workspace() -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let source = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/clean/toy_rlds/1.0.0");
    let root = tmp.path().join("toy_rlds/1.0.0");
    std::fs::create_dir_all(&root).unwrap();
    for entry in std::fs::read_dir(&source).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), root.join(entry.file_name())).unwrap();
    }
    let outside = tmp.path().join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    (tmp, root, outside)
}

fn within_deadline<T: Send + 'static>(work: impl FnOnce() -> T + Send + 'static) -> T {
    let (send, receive) = mpsc::channel();
    std::thread::spawn(move || send.send(work()));
    receive
        .recv_timeout(Duration::from_secs(20))
        .expect("the reader hung")
}

/// Entry count, and the messages of the entries that cannot be read.
fn read_all(root: &Path) -> (usize, Vec<String>) {
    let dataset = RldsDataset::open(root, &ReadOptions::default()).unwrap();
    let errors = dataset
        .entries()
        .iter()
        .filter_map(|entry| dataset.read_episode(entry).err())
        .map(|error| error.to_string())
        .collect();
    (dataset.entries().len(), errors)
}

#[test]
fn a_shard_linked_out_of_the_dataset_is_refused() {
    let (_tmp, root, outside) = workspace();
    let (clean_entries, clean_errors) = read_all(&root);
    assert!(clean_errors.is_empty(), "{clean_errors:?}");
    // The val shard moves outside and is linked back in.
    std::fs::rename(root.join(SHARD), outside.join(SHARD)).unwrap();
    std::os::unix::fs::symlink(outside.join(SHARD), root.join(SHARD)).unwrap();
    let (entries, errors) = read_all(&root);
    // The canary's records are not listed: its shard is one broken entry.
    assert!(entries <= clean_entries, "the canary's records were listed");
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(errors[0].contains("outside the dataset"), "{errors:?}");
    assert!(
        errors[0].contains(&outside.display().to_string()),
        "{errors:?}"
    );
}

#[test]
fn a_fifo_named_like_a_shard_is_refused_without_blocking() {
    let (_tmp, root, _outside) = workspace();
    std::fs::remove_file(root.join(SHARD)).unwrap();
    let status = std::process::Command::new("mkfifo")
        .arg(root.join(SHARD))
        .status()
        .unwrap();
    assert!(status.success());
    let (_, errors) = within_deadline(move || read_all(&root));
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(errors[0].contains("not a regular file"), "{errors:?}");
}

#[test]
fn a_non_utf8_shard_name_is_read() {
    use std::os::unix::ffi::OsStrExt as _;
    let (_tmp, root, _outside) = workspace();
    let (entries, _) = read_all(&root);
    let renamed = root.join(std::ffi::OsStr::from_bytes(
        b"toy_rlds-val.tfrecord-00000-of-00001-\xff",
    ));
    std::fs::rename(root.join(SHARD), &renamed).unwrap();
    let (after, errors) = read_all(&root);
    assert_eq!(after, entries);
    assert!(errors.is_empty(), "{errors:?}");
}

#[test]
fn metadata_linked_out_of_the_dataset_is_refused() {
    let (_tmp, root, outside) = workspace();
    let info = root.join("dataset_info.json");
    std::fs::rename(&info, outside.join("dataset_info.json")).unwrap();
    std::os::unix::fs::symlink(outside.join("dataset_info.json"), &info).unwrap();
    let error = RldsDataset::open(&root, &ReadOptions::default()).unwrap_err();
    assert!(error.to_string().contains("outside the dataset"), "{error}");
}
