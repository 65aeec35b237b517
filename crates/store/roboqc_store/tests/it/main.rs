//! Integration tests of the quality database, run against SQLite always and against a real
//! PostgreSQL server when `ROBOQC_TEST_POSTGRES_URL` names one (`.ci/run` starts a throwaway
//! server and sets it). Each PostgreSQL test gets a database of its own.

#![expect(
    clippy::unwrap_used,
    reason = "tests and their helpers panic on purpose"
)]

mod batches;
mod racing;
mod read_only;

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use roboqc_checks::{Runner, Selection, Settings};
use roboqc_findings::EpisodeReport;
use roboqc_findings::score::Weights;
use roboqc_model::EpisodeEntry;
use roboqc_store::{
    EpisodeRecord, GroupBy, HistoryFilter, Location, NewRun, ResultIdentity, RunStatus, Store,
    StoreError,
};
use roboqc_testkit::EpisodeBuilder;

/// Environment variable naming a PostgreSQL server for these tests (an admin URL; each test
/// creates its own database there).
const POSTGRES_URL: &str = "ROBOQC_TEST_POSTGRES_URL";

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh SQLite store and, when configured, a fresh PostgreSQL store.
fn stores() -> Vec<(String, Location, Option<tempfile::TempDir>)> {
    let dir = tempfile::tempdir().unwrap();
    let mut stores = vec![(
        "sqlite".to_owned(),
        Location::Sqlite(dir.path().join("quality.db")),
        Some(dir),
    )];
    match std::env::var(POSTGRES_URL) {
        Ok(admin) if !admin.is_empty() => {
            let name = format!(
                "roboqc_it_{}_{}",
                std::process::id(),
                COUNTER.fetch_add(1, Ordering::SeqCst)
            );
            let mut client = postgres::Client::connect(&admin, postgres::NoTls)
                .unwrap_or_else(|e| panic!("{POSTGRES_URL}={admin}: cannot connect: {e}"));
            client
                .batch_execute(&format!("DROP DATABASE IF EXISTS {name}"))
                .unwrap();
            client
                .batch_execute(&format!("CREATE DATABASE {name}"))
                .unwrap();
            let url = match admin.rsplit_once('/') {
                Some((base, _)) => format!("{base}/{name}"),
                None => panic!("{POSTGRES_URL} must end in /DATABASE"),
            };
            stores.push(("postgres".to_owned(), Location::Postgres(url), None));
        }
        _ => eprintln!(
            "skipped the PostgreSQL half: set {POSTGRES_URL}=postgres://USER@HOST:PORT/postgres to run it"
        ),
    }
    stores
}

fn entry(index: u64) -> EpisodeEntry {
    EpisodeEntry {
        index,
        id: format!("episode_{index:06}"),
        task: Some("pick".to_owned()),
        declared_length: None,
        file: PathBuf::from(format!("/data/ds/episode_{index:06}.parquet")),
    }
}

/// A real report: a testkit episode checked by the real runner.
fn report(index: u64, builder: EpisodeBuilder) -> EpisodeReport {
    let runner = Runner::new(Settings::defaults(), Selection::new(&[], &[]).unwrap());
    let mut episode = builder.build();
    let (output, _) = runner.check_episode(&mut episode);
    EpisodeReport::new(
        &entry(index),
        Some("pick".to_owned()),
        output,
        &Weights::default(),
    )
}

fn identity(index: u64, content: &str, spec: &str) -> ResultIdentity {
    ResultIdentity {
        dataset_path: "/data/ds".to_owned(),
        episode_id: format!("episode_{index:06}"),
        content_hash: content.to_owned(),
        spec_hash: spec.to_owned(),
        checks: "ALL".to_owned(),
        roboqc_version: "0.1.0".to_owned(),
    }
}

fn new_run() -> NewRun {
    NewRun {
        command: "check".to_owned(),
        roboqc_version: "0.1.0".to_owned(),
        spec_hash: "spec".to_owned(),
        checks: "ALL".to_owned(),
        dataset_path: "/data/ds".to_owned(),
        dataset_format: "lerobot v2.1".to_owned(),
    }
}

fn run(store: &mut Store) -> String {
    store.begin_run(&new_run()).unwrap()
}

fn record<'a>(
    identity: &'a ResultIdentity,
    report: &'a EpisodeReport,
    operator: &'a str,
) -> EpisodeRecord<'a> {
    EpisodeRecord {
        identity,
        dataset_format: "lerobot v2.1",
        report,
        operator: Some(operator),
        session: None,
        success: Some(true),
        latency_secs: None,
        amends: false,
    }
}

fn write(
    store: &mut Store,
    run_id: &str,
    identity: &ResultIdentity,
    report: &EpisodeReport,
    operator: &str,
) -> bool {
    store
        .write_result(run_id, &record(identity, report, operator))
        .unwrap()
}

/// How many results the database holds.
fn result_count(store: &mut Store) -> usize {
    store
        .content_digest()
        .unwrap()
        .iter()
        .filter(|line| line.starts_with("result "))
        .count()
}

/// Runs one `#[ignore]`d test of this binary as a child process, with `env` set; the child
/// tests do nothing unless [`CHILD_DB`] is set.
fn child(test: &str, env: &[(&str, String)]) -> std::process::Command {
    let mut command = std::process::Command::new(std::env::current_exe().unwrap());
    command.args([
        "--exact",
        test,
        "--ignored",
        "--nocapture",
        "--test-threads=1",
    ]);
    for (name, value) in env {
        command.env(name, value);
    }
    command
}

/// The database a child process writes to (a SQLite path or a PostgreSQL URL).
const CHILD_DB: &str = "ROBOQC_STORE_TEST_CHILD_DB";

/// The `--db` text of a location, for a child process.
fn location_arg(location: &Location) -> String {
    match location {
        Location::Sqlite(path) => path.display().to_string(),
        Location::Postgres(url) => url.clone(),
    }
}

#[test]
fn the_same_result_twice_updates_instead_of_duplicating() {
    for (engine, location, _dir) in stores() {
        let mut store = Store::open(&location).unwrap();
        let failing = report(
            0,
            EpisodeBuilder::clean(10.0, 30.0).values(2, 50..60, f64::NAN),
        );
        assert!(
            !failing.findings.is_empty(),
            "the NaN episode must have findings"
        );
        let id = identity(0, "c1", "spec");
        let first = run(&mut store);
        assert!(
            write(&mut store, &first, &id, &failing, "ana"),
            "{engine}: new"
        );
        let second = run(&mut store);
        assert!(
            !write(&mut store, &second, &id, &failing, "ana"),
            "{engine}: update"
        );
        let history = store
            .episode_history("/data/ds", "episode_000000")
            .unwrap()
            .unwrap();
        assert_eq!(history.current.times_checked, 2, "{engine}");
        assert!(
            history.earlier.is_empty(),
            "{engine}: one identity, one row"
        );
        assert_eq!(
            history.findings.len(),
            failing.findings.len(),
            "{engine}: not doubled"
        );
        for (stored, found) in history.findings.iter().zip(&failing.findings) {
            assert_eq!(
                (stored.code.as_str(), stored.message.as_str(), &stored.unit),
                (found.code, found.message.as_str(), &found.unit),
                "{engine}: in check order"
            );
        }
        let metrics: Vec<(String, f64)> = failing
            .metrics
            .iter()
            .filter(|(_, v)| v.is_finite())
            .map(|(k, v)| (k.clone(), *v))
            .collect();
        assert!(metrics.len() > 1, "several metrics, one statement");
        assert_eq!(history.metrics, metrics, "{engine}");
        assert_eq!(history.current.verdict, "fail", "{engine}");
        // Also found by index.
        assert!(
            store.episode_history("/data/ds", "0").unwrap().is_some(),
            "{engine}"
        );
    }
}

#[test]
fn a_changed_file_or_spec_is_a_new_result_and_history_is_kept() {
    for (engine, location, _dir) in stores() {
        let mut store = Store::open(&location).unwrap();
        let run_id = run(&mut store);
        let bad = report(
            3,
            EpisodeBuilder::clean(10.0, 30.0).values(2, 50..60, f64::NAN),
        );
        let good = report(3, EpisodeBuilder::clean(10.0, 30.0));
        assert!(write(
            &mut store,
            &run_id,
            &identity(3, "old", "spec"),
            &bad,
            "ana"
        ));
        std::thread::sleep(std::time::Duration::from_millis(5));
        assert!(write(
            &mut store,
            &run_id,
            &identity(3, "new", "spec"),
            &good,
            "ana"
        ));
        std::thread::sleep(std::time::Duration::from_millis(5));
        assert!(write(
            &mut store,
            &run_id,
            &identity(3, "new", "spec2"),
            &good,
            "ana"
        ));
        let history = store
            .episode_history("/data/ds", "episode_000003")
            .unwrap()
            .unwrap();
        assert_eq!(history.current.content_hash, "new", "{engine}");
        assert_eq!(history.current.spec_hash, "spec2", "{engine}");
        assert_eq!(
            history.earlier.len(),
            2,
            "{engine}: both older results kept"
        );
        assert_eq!(history.earlier[1].verdict, "fail", "{engine}");
        // Pass rates count the episode once, by its current result.
        let rates = store
            .pass_rates(GroupBy::Dataset, &HistoryFilter::default())
            .unwrap();
        assert_eq!(rates.len(), 1, "{engine}");
        assert_eq!((rates[0].episodes, rates[0].pass), (1, 1), "{engine}");
    }
}

#[test]
fn pass_rates_group_by_operator_and_runs_count_their_results() {
    for (engine, location, _dir) in stores() {
        let mut store = Store::open(&location).unwrap();
        let run_id = run(&mut store);
        let good = report(0, EpisodeBuilder::clean(10.0, 30.0));
        let bad = report(
            1,
            EpisodeBuilder::clean(10.0, 30.0).values(2, 50..60, f64::NAN),
        );
        write(&mut store, &run_id, &identity(0, "a", "spec"), &good, "ana");
        write(&mut store, &run_id, &identity(1, "b", "spec"), &bad, "ana");
        write(&mut store, &run_id, &identity(2, "c", "spec"), &good, "ben");
        store.finish_run(&run_id, RunStatus::Complete).unwrap();
        let killed = run(&mut store); // never finished: a killed run
        let rates = store
            .pass_rates(GroupBy::Operator, &HistoryFilter::default())
            .unwrap();
        let ana = rates
            .iter()
            .find(|r| r.group.as_deref() == Some("ana"))
            .unwrap();
        assert_eq!((ana.episodes, ana.pass, ana.fail), (2, 1, 1), "{engine}");
        assert!((ana.pass_rate - 0.5).abs() < 1e-12, "{engine}");
        let ben = rates
            .iter()
            .find(|r| r.group.as_deref() == Some("ben"))
            .unwrap();
        assert_eq!((ben.episodes, ben.pass), (1, 1), "{engine}");
        let runs = store.recent_runs(10, &HistoryFilter::default()).unwrap();
        assert_eq!(runs.len(), 2, "{engine}");
        assert_eq!(runs[0].run_id, killed, "{engine}: newest first");
        assert_eq!(
            (runs[0].status.as_str(), runs[0].episodes),
            ("running", 0),
            "{engine}"
        );
        assert_eq!(runs[1].status, "complete", "{engine}");
        assert_eq!(
            (runs[1].episodes, runs[1].pass, runs[1].fail),
            (3, 2, 1),
            "{engine}"
        );
        let days = store
            .pass_rates(GroupBy::Day, &HistoryFilter::default())
            .unwrap();
        assert_eq!(days.len(), 1, "{engine}");
        assert_eq!(
            days[0].group.as_ref().map(String::len),
            Some(10),
            "{engine}: YYYY-MM-DD"
        );
    }
}

#[test]
fn reopening_migrates_once_and_a_newer_schema_is_refused() {
    for (engine, location, _dir) in stores() {
        drop(Store::open(&location).unwrap());
        let mut store = Store::open(&location).unwrap();
        let run_id = run(&mut store);
        write(
            &mut store,
            &run_id,
            &identity(0, "a", "spec"),
            &report(0, EpisodeBuilder::clean(5.0, 30.0)),
            "ana",
        );
        drop(store);
        match &location {
            Location::Sqlite(path) => {
                let connection = rusqlite::Connection::open(path).unwrap();
                connection
                    .execute("INSERT INTO roboqc_schema VALUES (99, 'future', 'x')", [])
                    .unwrap();
            }
            Location::Postgres(url) => {
                let mut client = postgres::Client::connect(url, postgres::NoTls).unwrap();
                client
                    .execute("INSERT INTO roboqc_schema VALUES (99, 'future', 'x')", &[])
                    .unwrap();
            }
        }
        let error = Store::open(&location).unwrap_err();
        assert!(
            matches!(error, StoreError::TooNew { found: 99, .. }),
            "{engine}: {error}"
        );
    }
}

#[test]
fn an_unreachable_postgres_server_is_a_clear_error() {
    let error = Store::open(&Location::parse(
        "postgres://roboqc:secret@127.0.0.1:1/none",
    ))
    .unwrap_err();
    let text = error.to_string();
    assert!(
        text.contains("postgres://roboqc:***@127.0.0.1:1/none"),
        "{text}"
    );
    assert!(!text.contains("secret"), "{text}");
    assert!(text.contains("hint:"), "{text}");
}
