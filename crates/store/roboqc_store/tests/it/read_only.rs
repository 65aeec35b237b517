//! `Store::open_read_only`: reading a database without changing anything on disk, beside a
//! live writer, and refusing databases it cannot read.

use std::collections::BTreeMap;
use std::os::unix::fs::PermissionsExt;
use std::path::Path;

use roboqc_store::{GroupBy, HistoryFilter, Location, RunStatus, Store, StoreError};
use roboqc_testkit::EpisodeBuilder;

use crate::{identity, new_run, record, report, result_count, run, stores, write};

/// Every file in `dir` with its bytes.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|entry| {
            let entry = entry.unwrap();
            (
                entry.file_name().to_string_lossy().into_owned(),
                std::fs::read(entry.path()).unwrap(),
            )
        })
        .collect()
}

fn assert_writes_refused(store: &mut Store) {
    let good = report(7, EpisodeBuilder::clean(2.0, 30.0));
    let id = identity(7, "c", "spec");
    for error in [
        store.begin_run(&new_run()).unwrap_err(),
        store
            .write_result("some-run", &record(&id, &good, "ana"))
            .unwrap_err(),
        store
            .finish_run("some-run", RunStatus::Stopped)
            .unwrap_err(),
    ] {
        assert!(matches!(error, StoreError::ReadOnly { .. }), "{error}");
    }
}

#[test]
fn a_read_only_open_of_a_read_only_file_changes_nothing_on_disk() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("archive");
    let path = folder.join("quality.db");
    let location = Location::Sqlite(path.clone());
    {
        let mut store = Store::open(&location).unwrap();
        let run_id = run(&mut store);
        let bad = report(
            1,
            EpisodeBuilder::clean(5.0, 30.0).values(2, 50..60, f64::NAN),
        );
        write(&mut store, &run_id, &identity(1, "c", "spec"), &bad, "ana");
        store.finish_run(&run_id, RunStatus::Complete).unwrap();
    }
    let before = files(&folder);
    assert_eq!(
        before.keys().collect::<Vec<_>>(),
        ["quality.db"],
        "a clean close checkpoints and removes -wal and -shm"
    );
    // Tests run as root, who may write anyway: the permissions are what a user would see, and
    // the read-only open must not rely on them.
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o444)).unwrap();
    std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(0o555)).unwrap();
    {
        let mut store = Store::open_read_only(&location).unwrap();
        assert!(store.is_read_only());
        let runs = store.recent_runs(10, &HistoryFilter::default()).unwrap();
        assert_eq!(
            (runs.len(), runs[0].status.as_str(), runs[0].fail),
            (1, "complete", 1)
        );
        let history = store
            .episode_history("/data/ds", "episode_000001")
            .unwrap()
            .unwrap();
        assert_eq!(history.current.verdict, "fail");
        assert!(!history.findings.is_empty());
        let rates = store
            .pass_rates(GroupBy::Operator, &HistoryFilter::default())
            .unwrap();
        assert_eq!(rates.len(), 1);
        assert!(store.has_result(&identity(1, "c", "spec")).unwrap());
        assert_writes_refused(&mut store);
        assert_eq!(files(&folder), before, "nothing created while open");
    }
    assert_eq!(
        files(&folder),
        before,
        "no -wal, -shm or -journal, same bytes"
    );
    std::fs::set_permissions(&folder, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn a_read_only_open_reads_beside_a_live_writer() {
    let good = report(0, EpisodeBuilder::clean(2.0, 30.0));
    for (engine, location, _dir) in stores() {
        let mut writer = Store::open(&location).unwrap();
        let run_id = run(&mut writer);
        write(
            &mut writer,
            &run_id,
            &identity(0, "c", "spec"),
            &good,
            "ana",
        );
        let folder = match &location {
            Location::Sqlite(path) => Some(path.parent().unwrap().to_owned()),
            Location::Postgres(_) => None,
        };
        let names = || {
            folder
                .as_deref()
                .map(|dir| files(dir).into_keys().collect::<Vec<_>>())
        };
        let before = names();
        // The writer's results are in its WAL, not yet in the main file.
        let mut reader = Store::open_read_only(&location).unwrap();
        assert_eq!(result_count(&mut reader), 1, "{engine}");
        write(
            &mut writer,
            &run_id,
            &identity(1, "c", "spec"),
            &good,
            "ana",
        );
        assert_eq!(result_count(&mut reader), 2, "{engine}: sees new commits");
        assert_writes_refused(&mut reader);
        assert_eq!(names(), before, "{engine}: the reader adds no file");
        // The writer goes on while the reader is open.
        write(
            &mut writer,
            &run_id,
            &identity(2, "c", "spec"),
            &good,
            "ana",
        );
        writer.finish_run(&run_id, RunStatus::Complete).unwrap();
        assert_eq!(result_count(&mut reader), 3, "{engine}");
    }
}

#[test]
fn a_read_only_open_refuses_what_it_cannot_read() {
    let dir = tempfile::tempdir().unwrap();
    // Missing: an error, and still missing.
    let missing = dir.path().join("none.db");
    let error = Store::open_read_only(&Location::Sqlite(missing.clone())).unwrap_err();
    assert!(matches!(error, StoreError::Open { .. }), "{error}");
    assert!(error.to_string().contains("hint: "), "{error}");
    assert!(!missing.exists());
    // Not a database at all.
    let text = dir.path().join("notes.db");
    std::fs::write(&text, "not a database, ".repeat(20)).unwrap();
    let error = Store::open_read_only(&Location::Sqlite(text)).unwrap_err();
    assert!(matches!(error, StoreError::Open { .. }), "{error}");
    // Another program's database, and an empty file: no roboqc schema.
    let other = dir.path().join("other.db");
    rusqlite::Connection::open(&other)
        .unwrap()
        .execute_batch("CREATE TABLE notes (text TEXT)")
        .unwrap();
    let empty = dir.path().join("empty.db");
    std::fs::write(&empty, b"").unwrap();
    for path in [other, empty] {
        let error = Store::open_read_only(&Location::Sqlite(path)).unwrap_err();
        assert!(
            matches!(error, StoreError::TooOld { found: 0, .. }),
            "{error}"
        );
        assert!(error.to_string().contains("no roboqc schema"), "{error}");
    }
    // Too new, on both engines; an empty PostgreSQL database is too old.
    for (engine, location, _dir) in stores() {
        if let Location::Postgres(_) = &location {
            let error = Store::open_read_only(&location).unwrap_err();
            assert!(
                matches!(error, StoreError::TooOld { found: 0, .. }),
                "{engine}: {error}"
            );
        }
        drop(Store::open(&location).unwrap());
        assert!(Store::open_read_only(&location).is_ok(), "{engine}");
        match &location {
            Location::Sqlite(path) => {
                rusqlite::Connection::open(path)
                    .unwrap()
                    .execute("INSERT INTO roboqc_schema VALUES (99, 'future', 'x')", [])
                    .unwrap();
            }
            Location::Postgres(url) => {
                postgres::Client::connect(url, postgres::NoTls)
                    .unwrap()
                    .execute("INSERT INTO roboqc_schema VALUES (99, 'future', 'x')", &[])
                    .unwrap();
            }
        }
        let error = Store::open_read_only(&location).unwrap_err();
        assert!(
            matches!(error, StoreError::TooNew { found: 99, .. }),
            "{engine}: {error}"
        );
    }
}
