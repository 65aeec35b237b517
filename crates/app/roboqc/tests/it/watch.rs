//! `roboqc watch` against episodes written the way recorders write them: LeRobot's metadata
//! and parquet first, each file in pieces, the videos later; then a corrupt episode, Ctrl-C,
//! and a restart that must not check anything twice.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use crate::sample;

/// Writes `bytes` to `path` in three pieces with pauses, as a recorder streaming a file does.
fn write_in_pieces(path: &Path, bytes: &[u8]) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let mut file = std::fs::File::create(path).unwrap();
    for piece in bytes.chunks(bytes.len().div_ceil(3).max(1)) {
        file.write_all(piece).unwrap();
        file.flush().unwrap();
        std::thread::sleep(Duration::from_millis(60));
    }
}

fn append_line(path: &Path, line: &str) {
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .unwrap();
    writeln!(file, "{line}").unwrap();
}

/// Records episode `index` of the sample into `root` like LeRobot v2.1's `save_episode`:
/// parquet, then the metadata lines, then (after a pause) each camera's video.
fn record_episode(root: &Path, index: usize) {
    let source = sample();
    let name = format!("episode_{index:06}");
    let parquet = std::fs::read(source.join(format!("data/chunk-000/{name}.parquet"))).unwrap();
    write_in_pieces(
        &root.join(format!("data/chunk-000/{name}.parquet")),
        &parquet,
    );
    for file in ["meta/episodes.jsonl", "meta/episodes_stats.jsonl"] {
        let text = std::fs::read_to_string(source.join(file)).unwrap();
        append_line(&root.join(file), text.lines().nth(index).unwrap());
    }
    std::thread::sleep(Duration::from_millis(400));
    for camera in ["observation.images.top", "observation.images.wrist"] {
        let relative = format!("videos/chunk-000/{camera}/{name}.mp4");
        let video = std::fs::read(source.join(&relative)).unwrap();
        write_in_pieces(&root.join(&relative), &video);
    }
}

/// The dataset's fixed metadata, with `total` episodes declared (LeRobot rewrites info.json
/// as episodes are added; the watcher only needs it once).
fn start_dataset(root: &Path, total: usize) {
    let source = sample();
    std::fs::create_dir_all(root.join("meta")).unwrap();
    let mut info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(source.join("meta/info.json")).unwrap())
            .unwrap();
    info["total_episodes"] = total.into();
    std::fs::write(root.join("meta/info.json"), info.to_string()).unwrap();
    std::fs::copy(
        source.join("meta/tasks.jsonl"),
        root.join("meta/tasks.jsonl"),
    )
    .unwrap();
}

fn spawn_watch(dir: &Path, db: &Path, extra: &[&str], log: &Path) -> Child {
    std::process::Command::new(assert_cmd::cargo::cargo_bin("roboqc"))
        .arg("watch")
        .arg(dir)
        .args([
            "--db",
            db.to_str().unwrap(),
            "--no-bell",
            "--settle-secs",
            "0.2",
        ])
        // Numeric checks: the budget the issue sets is theirs (pixels come after).
        .args(["--select", "I,T,V,M,A"])
        .args(extra)
        .env("NO_COLOR", "1")
        .stdout(std::fs::File::create(log).unwrap())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Per episode: `(episode_id, how many times it was checked, latency_secs)`, counting every
/// result the episode has (a re-check with other file contents would be a second result).
fn results(db: &Path) -> Vec<(String, i64, Option<f64>)> {
    let Ok(connection) = rusqlite::Connection::open(db) else {
        return Vec::new();
    };
    let Ok(mut statement) = connection.prepare(
        "SELECT r.episode_id, SUM(r.times_checked), MAX(rr.latency_secs) FROM results r
         JOIN run_results rr ON rr.result_id = r.result_id
         GROUP BY r.episode_id ORDER BY r.episode_id",
    ) else {
        return Vec::new();
    };
    statement
        .query_map([], |row| Ok((row.get(0)?, row.get(1)?, row.get(2)?)))
        .map(|rows| rows.flatten().collect())
        .unwrap_or_default()
}

fn wait_for(db: &Path, count: usize, child: &mut Child) -> Vec<(String, i64, Option<f64>)> {
    let deadline = Instant::now() + Duration::from_secs(90);
    loop {
        let now = results(db);
        if now.len() >= count {
            return now;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the watcher exited early"
        );
        assert!(
            Instant::now() < deadline,
            "only {} of {count} results after 90 s",
            now.len()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn interrupt(child: &mut Child) -> std::process::ExitStatus {
    let pid = child.id().to_string();
    let sent = std::process::Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap();
    assert!(sent.success());
    child.wait().unwrap()
}

#[test]
fn each_recorded_episode_is_checked_once_within_the_budget_and_a_restart_checks_nothing_again() {
    let _one_at_a_time = crate::exclusive();
    let dir = tempfile::tempdir().unwrap();
    let root: PathBuf = dir.path().join("recording");
    let db = dir.path().join("watch.db");
    let log = dir.path().join("watch.log");
    // The watcher starts before the folder exists.
    let mut watcher = spawn_watch(&root, &db, &[], &log);
    std::thread::sleep(Duration::from_millis(500));
    start_dataset(&root, 4);
    for index in [0, 1, 11] {
        record_episode(&root, index);
    }
    let seen = wait_for(&db, 3, &mut watcher);
    // A corrupt episode: its parquet is garbage that ends like a finished parquet file (a file
    // without its footer is held back for --grace-secs: it may still be being written), its
    // videos are there.
    let name = "episode_000003";
    write_in_pieces(
        &root.join(format!("data/chunk-000/{name}.parquet")),
        b"PAR1 this is not a parquet file PAR1",
    );
    for file in ["meta/episodes.jsonl", "meta/episodes_stats.jsonl"] {
        let text = std::fs::read_to_string(sample().join(file)).unwrap();
        append_line(&root.join(file), text.lines().nth(3).unwrap());
    }
    for camera in ["observation.images.top", "observation.images.wrist"] {
        let relative = format!("videos/chunk-000/{camera}/{name}.mp4");
        write_in_pieces(
            &root.join(&relative),
            &std::fs::read(sample().join(&relative)).unwrap(),
        );
    }
    let all = wait_for(&db, 4, &mut watcher);
    // Settle once more: nothing may be checked again while the watcher keeps scanning.
    std::thread::sleep(Duration::from_secs(3));
    let status = interrupt(&mut watcher);
    assert!(status.success(), "Ctrl-C is a clean exit: {status:?}");
    let out = std::fs::read_to_string(&log).unwrap();
    let after = results(&db);
    assert_eq!(after.len(), 4, "{after:?}\n{out}");
    for (episode, times, latency) in &after {
        assert_eq!(*times, 1, "{episode} checked {times} times\n{out}");
        let latency = latency.unwrap_or_else(|| panic!("{episode}: no latency recorded"));
        assert!(
            latency < 2.0,
            "{episode}: result {latency:.2} s after the episode was complete (budget 2 s)"
        );
    }
    assert_eq!(seen.len(), 3);
    assert_eq!(all.len(), 4);
    // One banner per episode, each with its verdict; the corrupt one fails and says why.
    assert!(out.matches("episode_0000").count() >= 4, "{out}");
    let corrupt = out
        .lines()
        .skip_while(|l| !l.contains(name))
        .take(4)
        .collect::<Vec<_>>()
        .join("\n");
    assert!(
        corrupt.contains("FAIL") && corrupt.contains("I001"),
        "{out}"
    );
    // Episode 1 has NaNs (DEFECTS.md).
    assert!(
        out.lines()
            .any(|l| l.contains("FAIL") && l.contains("episode_000001")),
        "{out}"
    );

    // A restart catches up: everything is in the database already, nothing is checked again.
    let mut again = std::process::Command::new(assert_cmd::cargo::cargo_bin("roboqc"))
        .arg("watch")
        .arg(&root)
        .args([
            "--db",
            db.to_str().unwrap(),
            "--once",
            "--select",
            "I,T,V,M,A",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status = again.wait().unwrap();
    let mut stderr = String::new();
    std::io::Read::read_to_string(again.stderr.as_mut().unwrap(), &mut stderr).unwrap();
    assert!(matches!(status.code(), Some(0 | 1)), "{stderr}");
    assert!(
        stderr.contains("0 episode(s) checked, 4 already in the database"),
        "{stderr}"
    );
    assert!(results(&db).iter().all(|(_, times, _)| *times == 1));
}

#[test]
fn the_folder_may_vanish_and_come_back() {
    let _one_at_a_time = crate::exclusive();
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("recording");
    let db = dir.path().join("watch.db");
    let log = dir.path().join("watch.log");
    start_dataset(&root, 2);
    record_episode(&root, 0);
    let mut watcher = spawn_watch(&root, &db, &["--rescan-secs", "0.5"], &log);
    wait_for(&db, 1, &mut watcher);
    std::fs::remove_dir_all(&root).unwrap();
    std::thread::sleep(Duration::from_secs(1));
    start_dataset(&root, 2);
    record_episode(&root, 0);
    record_episode(&root, 11);
    let after = wait_for(&db, 2, &mut watcher);
    let status = interrupt(&mut watcher);
    assert!(status.success());
    // Episode 0 came back with the same bytes: the same result, not checked again.
    assert_eq!(after.len(), 2, "{after:?}");
    assert!(after.iter().all(|(_, times, _)| *times == 1), "{after:?}");
}

#[test]
fn a_burst_of_episodes_landing_at_once_is_each_checked_once() {
    let _one_at_a_time = crate::exclusive();
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("recording");
    let db = dir.path().join("watch.db");
    let log = dir.path().join("watch.log");
    std::fs::create_dir_all(&root).unwrap();
    let mut watcher = spawn_watch(&root, &db, &[], &log);
    std::thread::sleep(Duration::from_millis(300));
    // All twelve sample episodes, metadata, parquet and videos, copied in one go.
    crate::copy_dir(&sample(), &root);
    let after = wait_for(&db, 12, &mut watcher);
    std::thread::sleep(Duration::from_secs(2));
    let status = interrupt(&mut watcher);
    assert!(status.success());
    let after_wait = results(&db);
    assert_eq!(after.len(), 12);
    assert_eq!(after_wait.len(), 12, "{after_wait:?}");
    assert!(
        after_wait.iter().all(|(_, times, _)| *times == 1),
        "{after_wait:?}"
    );
}
