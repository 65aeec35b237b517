//! Hostile datasets: paths that lead outside the dataset, FIFOs where files should be, MP4 boxes
//! that loop a parser, non-UTF-8 names. Each builds the smallest dataset showing the problem
//! from a committed fixture in a temporary folder, and asserts that roboqc refuses it with a
//! message (and, for paths, that a canary outside the root is not read: a canary is a valid
//! copy of the file, so reading it would change the result).

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use roboqc_lerobot::LeRobotDataset;
use roboqc_model::{Episode, EpisodeReadError, FrameSource, ReadOptions, StreamData};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// `<tmp>/ds` (a copy of fixture `name`) and `<tmp>/outside` (an empty folder beside it).
fn workspace(name: &str) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("ds");
    copy_dir(&fixture(name), &root);
    let outside = tmp.path().join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    (tmp, root, outside)
}

fn set_info(root: &Path, key: &str, value: &str) {
    let path = root.join("meta/info.json");
    let mut info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    info[key] = serde_json::Value::String(value.to_owned());
    std::fs::write(&path, serde_json::to_string_pretty(&info).unwrap()).unwrap();
}

fn open(root: &Path) -> Result<LeRobotDataset, String> {
    LeRobotDataset::open(root, &ReadOptions::default()).map_err(|error| error.to_string())
}

/// Runs `work` on a thread and fails the test if it has not returned within 20 s: a FIFO or a
/// looping parser must not hang the reader.
fn within_deadline<T: Send + 'static>(work: impl FnOnce() -> T + Send + 'static) -> T {
    let (send, receive) = mpsc::channel();
    std::thread::spawn(move || send.send(work()));
    receive
        .recv_timeout(Duration::from_secs(20))
        .expect("the reader hung")
}

fn camera_issue(episode: &Episode) -> String {
    episode
        .read_issues
        .iter()
        .map(|issue| issue.message.clone())
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn v2_data_path_leading_outside_is_refused() {
    let (_tmp, root, outside) = workspace("v21");
    std::fs::create_dir_all(outside.join("data")).unwrap();
    std::fs::copy(
        root.join("data/chunk-000/episode_000000.parquet"),
        outside.join("data/episode_000000.parquet"),
    )
    .unwrap();
    set_info(
        &root,
        "data_path",
        "../outside/data/episode_{episode_index:06d}.parquet",
    );
    let error = open(&root).unwrap_err();
    assert!(error.contains("leads out of the dataset"), "{error}");
    assert!(
        error.contains("../outside/data/episode_000000.parquet"),
        "{error}"
    );

    let absolute = format!(
        "{}/data/episode_{{episode_index:06d}}.parquet",
        outside.display()
    );
    set_info(&root, "data_path", &absolute);
    let error = open(&root).unwrap_err();
    assert!(error.contains("absolute path"), "{error}");
}

#[test]
fn v3_data_path_leading_outside_is_refused() {
    let (_tmp, root, outside) = workspace("v30");
    std::fs::copy(
        root.join("data/chunk-000/file-000.parquet"),
        outside.join("file-000.parquet"),
    )
    .unwrap();
    set_info(
        &root,
        "data_path",
        "../outside/file-{file_index:03d}.parquet",
    );
    let error = open(&root).unwrap_err();
    assert!(error.contains("leads out of the dataset"), "{error}");
    let absolute = format!("{}/file-{{file_index:03d}}.parquet", outside.display());
    set_info(&root, "data_path", &absolute);
    assert!(open(&root).unwrap_err().contains("absolute path"));
}

/// The camera of every episode: refused with a message, no frames read from the canary.
fn assert_videos_refused(root: &Path, expected: &str) {
    let dataset = open(root).unwrap();
    for entry in dataset.entries() {
        let episode = dataset.read_episode(entry).unwrap();
        let camera = episode.stream("observation.images.front").unwrap();
        let StreamData::Frames(frames) = &camera.data else {
            panic!("not a camera");
        };
        assert!(matches!(frames.source, FrameSource::Missing { .. }));
        assert_eq!(frames.count, 0, "the canary outside the dataset was read");
        let issues = camera_issue(&episode);
        assert!(issues.contains(expected), "{issues}");
    }
}

#[test]
fn video_path_leading_outside_is_refused_v2_and_v3() {
    let (_tmp, root, outside) = workspace("v21");
    std::fs::copy(
        root.join("videos/chunk-000/observation.images.front/episode_000000.mp4"),
        outside.join("episode_000000.mp4"),
    )
    .unwrap();
    set_info(
        &root,
        "video_path",
        "../outside/episode_{episode_index:06d}.mp4",
    );
    assert_videos_refused(&root, "leads out of the dataset");
    let absolute = format!("{}/episode_{{episode_index:06d}}.mp4", outside.display());
    set_info(&root, "video_path", &absolute);
    assert_videos_refused(&root, "absolute path");

    let (_tmp, root, outside) = workspace("v30");
    std::fs::copy(
        root.join("videos/observation.images.front/chunk-000/file-000.mp4"),
        outside.join("file-000.mp4"),
    )
    .unwrap();
    set_info(&root, "video_path", "../outside/file-{file_index:03d}.mp4");
    assert_videos_refused(&root, "leads out of the dataset");
}

#[test]
fn symlinks_leading_outside_are_refused() {
    let (_tmp, root, outside) = workspace("v21");
    // The data file of episode 0 and the video of episode 2 become links to copies outside.
    let data = root.join("data/chunk-000/episode_000000.parquet");
    std::fs::rename(&data, outside.join("episode_000000.parquet")).unwrap();
    std::os::unix::fs::symlink("../../../outside/episode_000000.parquet", &data).unwrap();
    let video = root.join("videos/chunk-000/observation.images.front/episode_000002.mp4");
    std::fs::rename(&video, outside.join("episode_000002.mp4")).unwrap();
    std::os::unix::fs::symlink(outside.join("episode_000002.mp4"), &video).unwrap();

    let dataset = open(&root).unwrap();
    let entries = dataset.entries();
    let error: EpisodeReadError = dataset.read_episode(&entries[0]).unwrap_err();
    assert!(error.message.contains("outside the dataset"), "{error}");
    assert!(
        error.message.contains("outside/episode_000000.parquet"),
        "{error}"
    );
    let episode = dataset.read_episode(&entries[2]).unwrap();
    let issues = camera_issue(&episode);
    assert!(issues.contains("outside the dataset"), "{issues}");
    // An episode that names nothing outside reads as before.
    assert!(dataset.read_episode(&entries[1]).is_ok());

    // A meta file linked out of the dataset: the dataset cannot be listed from it.
    let episodes = root.join("meta/episodes.jsonl");
    std::fs::rename(&episodes, outside.join("episodes.jsonl")).unwrap();
    std::os::unix::fs::symlink(outside.join("episodes.jsonl"), &episodes).unwrap();
    let error = open(&root).unwrap_err();
    assert!(error.contains("outside the dataset"), "{error}");
}

fn mkfifo(path: &Path) {
    let status = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn fifos_are_refused_without_blocking() {
    let (_tmp, root, _outside) = workspace("v21");
    let data = root.join("data/chunk-000/episode_000001.parquet");
    std::fs::remove_file(&data).unwrap();
    mkfifo(&data);
    let video = root.join("videos/chunk-000/observation.images.front/episode_000000.mp4");
    std::fs::remove_file(&video).unwrap();
    mkfifo(&video);
    let result = within_deadline(move || {
        let dataset = open(&root).unwrap();
        let entries = dataset.entries().to_vec();
        let data_error = dataset.read_episode(&entries[1]).unwrap_err().to_string();
        let episode = dataset.read_episode(&entries[0]).unwrap();
        (data_error, camera_issue(&episode))
    });
    assert!(result.0.contains("not a regular file"), "{}", result.0);
    assert!(result.1.contains("not a regular file"), "{}", result.1);

    // meta/info.json as a FIFO: the dataset is refused, not waited for.
    let (_tmp, root, _outside) = workspace("v21");
    std::fs::remove_file(root.join("meta/info.json")).unwrap();
    mkfifo(&root.join("meta/info.json"));
    let error = within_deadline(move || open(&root).unwrap_err());
    assert!(error.contains("not a regular file"), "{error}");
}

/// The offset of the size field of the first `kind` box in `bytes`.
fn box_size_offset(bytes: &[u8], kind: [u8; 4]) -> usize {
    bytes.windows(4).position(|window| window == kind).unwrap() - 4
}

#[test]
fn mp4_boxes_that_would_loop_the_parser_are_refused() {
    let (_tmp, root, _outside) = workspace("v21");
    let video = root.join("videos/chunk-000/observation.images.front/episode_000000.mp4");
    let pristine = std::fs::read(&video).unwrap();
    for kind in [*b"mvhd", *b"mdhd", *b"trak", *b"stsz"] {
        for size in [0_u32, 1, 7, u32::MAX] {
            let mut bytes = pristine.clone();
            let at = box_size_offset(&bytes, kind);
            bytes[at..at + 4].copy_from_slice(&size.to_be_bytes());
            std::fs::write(&video, &bytes).unwrap();
            let root = root.clone();
            let issues = within_deadline(move || {
                let dataset = open(&root).unwrap();
                let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
                camera_issue(&episode)
            });
            let name = std::str::from_utf8(&kind).unwrap();
            assert!(
                issues.contains("the MP4 index is damaged") && issues.contains(name),
                "{name} of size {size}: {issues}"
            );
        }
    }
}

#[test]
fn a_non_utf8_folder_name_reads() {
    use std::os::unix::ffi::OsStrExt as _;
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join(std::ffi::OsStr::from_bytes(b"ds-\xff\xfe"));
    copy_dir(&fixture("v21"), &root);
    let dataset = open(&root).unwrap();
    for entry in dataset.entries() {
        let episode = dataset.read_episode(entry).unwrap();
        assert!(episode.meta.dataset.contains('\u{fffd}'));
    }
}
