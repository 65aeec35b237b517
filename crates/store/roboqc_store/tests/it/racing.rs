//! Several writers opening the same new database at the same moment (two `roboqc check` runs
//! started together): every one succeeds, and the counts come out exact.

use std::sync::Barrier;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use roboqc_findings::EpisodeReport;
use roboqc_store::{HistoryFilter, Location, RunStatus, Store, StoreError};
use roboqc_testkit::EpisodeBuilder;

use crate::{
    CHILD_DB, child, identity, location_arg, new_run, record, report, result_count, stores,
};

const WRITERS: usize = 6;
/// Results each writer writes, one transaction each (the most lock traffic).
const EACH: u64 = 10;
/// When the child processes start writing (Unix milliseconds), so they open the file together.
const START_AT: &str = "ROBOQC_STORE_TEST_START_AT";
const WRITER: &str = "ROBOQC_STORE_TEST_WRITER";

fn write_as(location: &Location, writer: u64, report: &EpisodeReport) -> Result<(), StoreError> {
    let mut store = Store::open(location)?;
    let run_id = store.begin_run(&new_run())?;
    for i in 0..EACH {
        let id = identity(writer * EACH + i, "c", "spec");
        store.write_result(&run_id, &record(&id, report, "ana"))?;
    }
    store.finish_run(&run_id, RunStatus::Complete)
}

fn assert_exact(engine: &str, location: &Location) {
    let mut store = Store::open(location).unwrap();
    let runs = store.recent_runs(100, &HistoryFilter::default()).unwrap();
    assert_eq!(runs.len(), WRITERS, "{engine}");
    for run in &runs {
        assert_eq!(
            (run.status.as_str(), run.episodes),
            ("complete", i64::try_from(EACH).unwrap()),
            "{engine}"
        );
    }
    assert_eq!(
        result_count(&mut store),
        WRITERS * usize::try_from(EACH).unwrap(),
        "{engine}"
    );
}

/// A location nobody has created yet: for SQLite a file in a folder that does not exist.
fn fresh(location: Location) -> Location {
    match location {
        Location::Sqlite(path) => {
            let parent = path.parent().unwrap().to_owned();
            Location::Sqlite(parent.join("new").join("quality.db"))
        }
        postgres @ Location::Postgres(_) => postgres,
    }
}

/// Opens `location` from `threads` threads released at the same moment; the errors.
fn open_at_once(location: &Location, threads: usize) -> Vec<StoreError> {
    let barrier = Barrier::new(threads);
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                let barrier = &barrier;
                scope.spawn(move || {
                    barrier.wait();
                    Store::open(location).err()
                })
            })
            .collect();
        handles
            .into_iter()
            .filter_map(|h| h.join().unwrap())
            .collect()
    })
}

/// The switch of a new file to WAL is where two processes met "database is locked" (an
/// upgrade from a read to a write lock, which SQLite fails at once instead of waiting). The
/// window is microseconds wide: before the fix, 12 threads failed in about 2 rounds of 100.
#[test]
fn threads_opening_a_new_sqlite_file_at_once_all_succeed() {
    for round in 0..100 {
        let dir = tempfile::tempdir().unwrap();
        let location = Location::Sqlite(dir.path().join("quality.db"));
        let errors = open_at_once(&location, 12);
        assert!(
            errors.is_empty(),
            "round {round}: {} opens failed, the first: {}",
            errors.len(),
            errors[0]
        );
    }
}

#[test]
fn threads_opening_a_new_database_at_once_all_write() {
    let report = report(0, EpisodeBuilder::clean(2.0, 30.0));
    for round in 0..2 {
        for (engine, location, _dir) in stores() {
            let location = fresh(location);
            let barrier = Barrier::new(WRITERS);
            let outcomes: Vec<Result<(), StoreError>> = std::thread::scope(|scope| {
                let handles: Vec<_> = (0..WRITERS as u64)
                    .map(|writer| {
                        let (barrier, location, report) = (&barrier, &location, &report);
                        scope.spawn(move || {
                            barrier.wait();
                            write_as(location, writer, report)
                        })
                    })
                    .collect();
                handles.into_iter().map(|h| h.join().unwrap()).collect()
            });
            for (writer, outcome) in outcomes.iter().enumerate() {
                assert!(
                    outcome.is_ok(),
                    "{engine}, round {round}: writer {writer}: {}",
                    outcome.as_ref().unwrap_err()
                );
            }
            assert_exact(&engine, &location);
        }
    }
}

#[test]
fn processes_opening_a_new_database_at_once_all_write() {
    for (engine, location, _dir) in stores() {
        let location = fresh(location);
        let start_at = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap()
            .saturating_add(Duration::from_millis(700))
            .as_millis();
        // All spawned first, then waited for: they run at the same time.
        let children: Vec<_> = (0..WRITERS)
            .map(|writer| {
                child(
                    "racing::child_writer",
                    &[
                        (CHILD_DB, location_arg(&location)),
                        (WRITER, writer.to_string()),
                        (START_AT, start_at.to_string()),
                    ],
                )
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
            })
            .collect();
        for (writer, child) in children.into_iter().enumerate() {
            let output = child.wait_with_output().unwrap();
            assert!(
                output.status.success(),
                "{engine}: writer {writer}:\n{}{}",
                String::from_utf8_lossy(&output.stdout),
                String::from_utf8_lossy(&output.stderr)
            );
        }
        assert_exact(&engine, &location);
    }
}

#[test]
#[ignore = "a child process of processes_opening_a_new_database_at_once_all_write"]
fn child_writer() {
    let Ok(db) = std::env::var(CHILD_DB) else {
        return;
    };
    let writer: u64 = std::env::var(WRITER).unwrap().parse().unwrap();
    let start_at: u128 = std::env::var(START_AT).unwrap().parse().unwrap();
    let report = report(0, EpisodeBuilder::clean(2.0, 30.0));
    let now = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_millis();
    std::thread::sleep(Duration::from_millis(
        u64::try_from(start_at.saturating_sub(now)).unwrap(),
    ));
    write_as(&Location::parse(&db), writer, &report).unwrap();
}
