//! The quality database as `roboqc check`, `history` and `show` use it: results stored once per
//! identity, reruns updating them, a killed run losing nothing and a rerun converging on what a
//! clean run writes.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use roboqc_store::{Location, Store};
use serde_json::Value;

use crate::{copy_dir, roboqc, roboqc_cmd, sample};

/// A copy of the sample dataset in a fresh folder (a dataset path no other test uses).
pub fn sample_copy() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("sample");
    copy_dir(&sample(), &root);
    (dir, root)
}

fn check_into(db: &Path, dataset: &Path, extra: &[&str]) {
    let mut args = vec![
        "check".to_owned(),
        dataset.display().to_string(),
        "--no-progress".to_owned(),
        "--format".to_owned(),
        "json".to_owned(),
        "--db".to_owned(),
        db.display().to_string(),
    ];
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    let run = roboqc(&args);
    assert!(matches!(run.code, Some(0 | 1)), "{}", run.stderr);
    assert!(
        run.stderr.contains("stored 12 episode results"),
        "{}",
        run.stderr
    );
}

fn json(args: &[&str]) -> Value {
    roboqc(args).expect_code(0).json()
}

#[test]
fn check_stores_each_episode_once_and_a_rerun_updates_it() {
    let (dir, dataset) = sample_copy();
    let db = dir.path().join("quality.db");
    check_into(&db, &dataset, &[]);
    check_into(&db, &dataset, &[]);
    let db_arg = db.display().to_string();
    let history = json(&[
        "history", "--db", &db_arg, "--format", "json", "--by", "operator",
    ]);
    let runs = history["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "{history:#}");
    for run in runs {
        assert_eq!(run["status"], "complete");
        assert_eq!(run["episodes"], 12);
    }
    // Each episode counted once in the pass rates, although it was checked twice.
    let groups = history["groups"].as_array().unwrap();
    let total: i64 = groups.iter().map(|g| g["episodes"].as_i64().unwrap()).sum();
    assert_eq!(total, 12, "{history:#}");
    assert!(groups.iter().any(|g| g["group"] == "bob"), "{history:#}");
    // Episode 1 has the injected NaNs (DEFECTS.md): stored with its finding, checked twice.
    let shown = json(&[
        "show",
        "episode_000001",
        "--db",
        &db_arg,
        "--format",
        "json",
    ]);
    assert_eq!(shown["current"]["times_checked"], 2, "{shown:#}");
    assert_eq!(shown["current"]["verdict"], "fail");
    assert!(shown["earlier"].as_array().unwrap().is_empty());
    let findings = shown["findings"].as_array().unwrap();
    assert!(findings.iter().any(|f| f["code"] == "V001"), "{shown:#}");
    let table = roboqc(["show", "1", "--db", &db_arg]).expect_code(0).stdout;
    assert!(table.contains("FAIL") && table.contains("V001"), "{table}");
}

#[test]
fn a_changed_spec_or_file_is_a_new_result_and_the_old_one_stays() {
    let (dir, dataset) = sample_copy();
    let db = dir.path().join("quality.db");
    check_into(&db, &dataset, &[]);
    // Another spec: a new result for every episode.
    let spec = dir.path().join("strict.toml");
    std::fs::write(&spec, "[checks]\nfail_on = \"warn\"\n").unwrap();
    check_into(&db, &dataset, &["--spec", spec.to_str().unwrap()]);
    // Another file: episode 5's parquet replaced by episode 11's.
    let data = dataset.join("data/chunk-000");
    std::fs::copy(
        data.join("episode_000011.parquet"),
        data.join("episode_000005.parquet"),
    )
    .unwrap();
    check_into(&db, &dataset, &["--spec", spec.to_str().unwrap()]);
    let db_arg = db.display().to_string();
    let five = json(&[
        "show",
        "episode_000005",
        "--db",
        &db_arg,
        "--format",
        "json",
    ]);
    assert_eq!(five["earlier"].as_array().unwrap().len(), 2, "{five:#}");
    assert_eq!(five["current"]["times_checked"], 1);
    let four = json(&[
        "show",
        "episode_000004",
        "--db",
        &db_arg,
        "--format",
        "json",
    ]);
    assert_eq!(four["earlier"].as_array().unwrap().len(), 1, "{four:#}");
    assert_eq!(
        four["current"]["times_checked"], 2,
        "same file, same spec: updated"
    );
}

#[test]
fn history_and_show_without_a_database_say_how_to_make_one() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("none.db");
    let run = roboqc(["history", "--db", db.to_str().unwrap()]).expect_code(2);
    assert!(run.stderr.contains("roboqc check"), "{}", run.stderr);
    assert!(!db.exists(), "reading must not create a database");
}

/// A LeRobot v2.1 dataset of `count` episodes, each a copy (hard link) of the sample's clean
/// episode 11, without videos: enough episodes that a run can be killed in the middle.
fn many_episodes(root: &Path, count: usize) {
    let source = sample();
    std::fs::create_dir_all(root.join("meta")).unwrap();
    std::fs::create_dir_all(root.join("data/chunk-000")).unwrap();
    let mut info: Value =
        serde_json::from_str(&std::fs::read_to_string(source.join("meta/info.json")).unwrap())
            .unwrap();
    info["total_episodes"] = count.into();
    info["chunks_size"] = (count + 1).into();
    info["splits"]["train"] = format!("0:{count}").into();
    std::fs::write(root.join("meta/info.json"), info.to_string()).unwrap();
    std::fs::copy(
        source.join("meta/tasks.jsonl"),
        root.join("meta/tasks.jsonl"),
    )
    .unwrap();
    let line = |file: &str| -> Value {
        let text = std::fs::read_to_string(source.join(file)).unwrap();
        serde_json::from_str(text.lines().nth(11).unwrap()).unwrap()
    };
    let (mut episode, mut stats) = (
        line("meta/episodes.jsonl"),
        line("meta/episodes_stats.jsonl"),
    );
    let mut episodes = String::new();
    let mut all_stats = String::new();
    for i in 0..count {
        episode["episode_index"] = i.into();
        stats["episode_index"] = i.into();
        writeln!(episodes, "{episode}").unwrap();
        writeln!(all_stats, "{stats}").unwrap();
        std::fs::hard_link(
            source.join("data/chunk-000/episode_000011.parquet"),
            root.join(format!("data/chunk-000/episode_{i:06}.parquet")),
        )
        .unwrap();
    }
    std::fs::write(root.join("meta/episodes.jsonl"), episodes).unwrap();
    std::fs::write(root.join("meta/episodes_stats.jsonl"), all_stats).unwrap();
}

fn results_in(db: &Path) -> usize {
    Store::open(&Location::Sqlite(db.to_owned()))
        .and_then(|mut store| store.content_digest())
        .map_or(0, |lines| {
            lines.iter().filter(|l| l.starts_with("result ")).count()
        })
}

#[test]
fn kill_9_mid_run_then_rerun_holds_exactly_what_a_clean_run_holds() {
    let _one_at_a_time = crate::exclusive();
    let dir = tempfile::tempdir().unwrap();
    let dataset = dir.path().join("many");
    let count = 250;
    many_episodes(&dataset, count);
    let killed_db = dir.path().join("killed.db");
    let clean_db = dir.path().join("clean.db");
    let args = |db: &Path| {
        vec![
            "check".to_owned(),
            dataset.display().to_string(),
            "--no-progress".to_owned(),
            "-j1".to_owned(),
            "--format".to_owned(),
            "json".to_owned(),
            "--db".to_owned(),
            db.display().to_string(),
        ]
    };
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("roboqc"))
        .args(args(&killed_db))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_mins(2);
    while results_in(&killed_db) < 20 {
        assert!(Instant::now() < deadline, "the run wrote nothing in 120 s");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be killed"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL on Unix: no chance to clean up
    child.wait().unwrap();
    let partial = results_in(&killed_db);
    assert!(
        (20..count).contains(&partial),
        "killed mid-run: {partial} of {count} results written"
    );
    // The rerun and a clean run.
    for db in [&killed_db, &clean_db] {
        let run = roboqc_cmd().args(args(db)).output().unwrap();
        assert!(matches!(run.status.code(), Some(0 | 1)), "{run:?}");
    }
    let killed = Store::open(&Location::Sqlite(killed_db.clone()))
        .unwrap()
        .content_digest()
        .unwrap();
    let clean = Store::open(&Location::Sqlite(clean_db))
        .unwrap()
        .content_digest()
        .unwrap();
    assert_eq!(
        killed.iter().filter(|l| l.starts_with("result ")).count(),
        count
    );
    assert!(
        killed == clean,
        "the killed-and-rerun database differs from a clean run's"
    );
    let history = json(&[
        "history",
        "--db",
        killed_db.to_str().unwrap(),
        "--format",
        "json",
    ]);
    let statuses: Vec<&str> = history["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["status"].as_str().unwrap())
        .collect();
    assert_eq!(
        statuses,
        ["complete", "running"],
        "the killed run stays visible as unfinished"
    );
}
