//! roboqc never writes into a dataset: every command that reads one, run on a copy of each
//! fixture family, leaves the copy byte-identical, with no file added (a rosbag2 `.db3` opened
//! read-write in WAL mode used to leave `-shm` and `-wal` files beside the user's bag).

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use crate::{copy_dir, hdf5_fixture, lerobot_fixture, roboqc, sample, test_db, workspace};

/// Every file under `root` (relative path → bytes), and every folder.
fn snapshot(root: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    let mut found = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let relative = path.strip_prefix(root).unwrap().to_path_buf();
            if path.is_dir() {
                found.insert(relative, None);
                stack.push(path);
            } else {
                found.insert(relative, Some(std::fs::read(&path).unwrap()));
            }
        }
    }
    found
}

/// A copy of `source` (a file or a folder) in its own temporary folder.
fn copy_of(source: &Path, into: &Path) -> PathBuf {
    let target = into.join(source.file_name().unwrap());
    if source.is_dir() {
        copy_dir(source, &target);
    } else {
        std::fs::copy(source, &target).unwrap();
    }
    target
}

#[test]
fn no_command_writes_into_a_dataset() {
    let rosbag = workspace().join("crates/formats/roboqc_rosbag/tests/fixtures");
    let families: Vec<(&str, PathBuf)> = vec![
        ("LeRobot v2.1 with videos", sample()),
        ("LeRobot v3.0", lerobot_fixture("v30")),
        ("LeRobot with damaged files", lerobot_fixture("v21_broken")),
        ("robomimic HDF5", hdf5_fixture("robomimic_lift.hdf5")),
        ("ALOHA HDF5", hdf5_fixture("aloha_jpeg.hdf5")),
        (
            "RLDS",
            workspace().join("crates/formats/roboqc_rlds/tests/fixtures/clean"),
        ),
        ("rosbag2 SQLite", rosbag.join("ros2_db3")),
        ("rosbag2 MCAP", rosbag.join("ros2_mcap")),
        ("bare MCAP", rosbag.join("lz4.mcap")),
        ("ROS 1 bag", rosbag.join("lz4.bag")),
    ];
    let db = test_db();
    for (family, source) in families {
        let dir = tempfile::tempdir().unwrap();
        let copy = copy_of(&source, dir.path());
        let before = snapshot(dir.path());
        let copy = copy.as_os_str();
        let db = db.as_os_str();
        let runs: Vec<Vec<&OsStr>> = vec![
            vec![OsStr::new("check"), copy, OsStr::new("--db"), db],
            vec![
                OsStr::new("check"),
                copy,
                OsStr::new("--format"),
                OsStr::new("json"),
                OsStr::new("--no-db"),
            ],
            vec![
                OsStr::new("check"),
                copy,
                OsStr::new("--all-frames"),
                OsStr::new("--no-db"),
            ],
            vec![
                OsStr::new("watch"),
                copy,
                OsStr::new("--once"),
                OsStr::new("--db"),
                db,
            ],
            vec![
                OsStr::new("config"),
                OsStr::new("show"),
                OsStr::new("--dataset"),
                copy,
            ],
        ];
        for args in runs {
            let run = roboqc(args.clone());
            assert!(
                matches!(run.code, Some(0..=2)),
                "{family}: {args:?} ended with {:?}",
                run.code
            );
            let after = snapshot(dir.path());
            let added: Vec<&PathBuf> = after.keys().filter(|k| !before.contains_key(*k)).collect();
            let changed: Vec<&PathBuf> = before
                .iter()
                .filter(|(path, bytes)| after.get(*path) != Some(bytes))
                .map(|(path, _)| path)
                .collect();
            assert!(
                added.is_empty() && changed.is_empty(),
                "{family}: {args:?} added {added:?} and changed {changed:?}"
            );
        }
    }
}
