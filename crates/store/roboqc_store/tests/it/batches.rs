//! `Store::write_results`: a batch writes exactly what one call per record writes, and it is
//! all or nothing, whether a record fails or the process is killed in the middle.

use std::io::{BufRead, BufReader};
use std::process::Stdio;
use std::time::{Duration, Instant};

use roboqc_store::{EpisodeRecord, Location, ResultIdentity, RunStatus, Store, StoreError};
use roboqc_testkit::EpisodeBuilder;

use crate::{
    CHILD_DB, child, identity, location_arg, new_run, record, report, result_count, run, stores,
};

/// What one store holds, beyond `content_digest`: each result's `times_checked` and each
/// run's episode count.
fn bookkeeping(store: &mut Store) -> (Vec<(String, i64)>, Vec<i64>) {
    let mut checked = Vec::new();
    for index in 0..3 {
        let history = store
            .episode_history("/data/ds", &format!("episode_{index:06}"))
            .unwrap()
            .unwrap();
        for row in std::iter::once(&history.current).chain(&history.earlier) {
            checked.push((
                format!("{} {}", row.episode_id, row.content_hash),
                row.times_checked,
            ));
        }
    }
    checked.sort();
    let mut runs: Vec<i64> = store
        .recent_runs(10, &roboqc_store::HistoryFilter::default())
        .unwrap()
        .iter()
        .map(|r| r.episodes)
        .collect();
    runs.sort_unstable();
    (checked, runs)
}

#[test]
fn a_batch_writes_what_one_call_per_record_writes() {
    let bad = report(
        0,
        EpisodeBuilder::clean(10.0, 30.0).values(2, 50..60, f64::NAN),
    );
    let good = report(1, EpisodeBuilder::clean(10.0, 30.0));
    let ids = [
        identity(0, "c1", "spec"),
        identity(1, "c1", "spec"),
        identity(1, "c2", "spec"), // episode 1's file changed: a new result
        identity(2, "c1", "spec"),
    ];
    // Within one run: new, new, the same identity again (counted), an amend (not counted),
    // a changed file, another new one; then a second run checks episode 0 again.
    let writes = [
        (&ids[0], &bad, false),
        (&ids[1], &good, false),
        (&ids[0], &bad, false),
        (&ids[0], &good, true),
        (&ids[2], &bad, false),
        (&ids[3], &good, false),
    ];
    let records: Vec<EpisodeRecord<'_>> = writes
        .iter()
        .map(|(identity, report, amends)| EpisodeRecord {
            amends: *amends,
            ..record(identity, report, "ana")
        })
        .collect();
    for ((engine, one_by_one, _a), (_, batched, _b)) in stores().into_iter().zip(stores()) {
        let mut single = Store::open(&one_by_one).unwrap();
        let mut batch = Store::open(&batched).unwrap();
        let (run_a, run_b) = (run(&mut single), run(&mut batch));
        let expected: Vec<bool> = records
            .iter()
            .map(|r| single.write_result(&run_a, r).unwrap())
            .collect();
        // Two batches, the second holding the repeat, the amend and the changed file.
        let mut got = batch.write_results(&run_b, &records[..2]).unwrap();
        got.extend(batch.write_results(&run_b, &records[2..]).unwrap());
        assert_eq!(got, expected, "{engine}");
        assert_eq!(expected, [true, true, false, false, true, true], "{engine}");
        let again = [record(&ids[0], &good, "ana")];
        let (run_a, run_b) = (run(&mut single), run(&mut batch));
        assert_eq!(single.write_result(&run_a, &again[0]).ok(), Some(false));
        assert_eq!(batch.write_results(&run_b, &again).unwrap(), [false]);
        assert_eq!(
            batch.write_results(&run_b, &[]).unwrap(),
            Vec::<bool>::new()
        );
        assert_eq!(
            single.content_digest().unwrap(),
            batch.content_digest().unwrap(),
            "{engine}"
        );
        let (checked, runs) = bookkeeping(&mut batch);
        assert_eq!(checked, bookkeeping(&mut single).0, "{engine}");
        assert_eq!(runs, bookkeeping(&mut single).1, "{engine}");
        assert_eq!(
            checked,
            [
                ("episode_000000 c1".to_owned(), 3),
                ("episode_000001 c1".to_owned(), 1),
                ("episode_000001 c2".to_owned(), 1),
                ("episode_000002 c1".to_owned(), 1),
            ],
            "{engine}: the amend is not a check"
        );
        assert_eq!(runs, [1, 4], "{engine}: results per run, each once");
    }
}

/// Makes every insert of a result for episode `poison` fail, as a full disk or a broken
/// connection would, but at a chosen record.
fn poison(location: &Location) {
    match location {
        Location::Sqlite(path) => rusqlite::Connection::open(path)
            .unwrap()
            .execute_batch(
                "CREATE TRIGGER poison BEFORE INSERT ON results WHEN NEW.episode_id = 'poison'
                 BEGIN SELECT RAISE(ABORT, 'poisoned episode'); END;",
            )
            .unwrap(),
        Location::Postgres(url) => postgres::Client::connect(url, postgres::NoTls)
            .unwrap()
            .batch_execute(
                "CREATE FUNCTION poison() RETURNS trigger LANGUAGE plpgsql AS $$
                 BEGIN
                     IF NEW.episode_id = 'poison' THEN RAISE EXCEPTION 'poisoned episode'; END IF;
                     RETURN NEW;
                 END $$;
                 CREATE TRIGGER poison BEFORE INSERT ON results
                     FOR EACH ROW EXECUTE FUNCTION poison();",
            )
            .unwrap(),
    }
}

#[test]
fn a_failing_record_rolls_the_whole_batch_back() {
    let good = report(0, EpisodeBuilder::clean(5.0, 30.0));
    for (engine, location, _dir) in stores() {
        let mut store = Store::open(&location).unwrap();
        poison(&location);
        let run_id = run(&mut store);
        let mut bad = identity(9, "c", "spec");
        bad.episode_id = "poison".to_owned();
        let before: Vec<ResultIdentity> = (0..3).map(|i| identity(i, "c", "spec")).collect();
        let mut records: Vec<EpisodeRecord<'_>> =
            before.iter().map(|id| record(id, &good, "ana")).collect();
        // First the store's very first batch fails, after preparing its statements (PostgreSQL
        // keeps prepared statements across the rollback, and the store reuses them).
        records.push(record(&bad, &good, "ana"));
        assert!(store.write_results(&run_id, &records).is_err(), "{engine}");
        assert_eq!(result_count(&mut store), 0, "{engine}");
        records.pop();
        store.write_results(&run_id, &records).unwrap();
        let digest = store.content_digest().unwrap();
        // A batch that updates a stored result, adds new ones and then meets a bad record.
        let ids = [
            identity(0, "c", "spec"),
            identity(5, "c", "spec"),
            identity(6, "c", "spec"),
            bad,
        ];
        let batch: Vec<EpisodeRecord<'_>> = ids.iter().map(|id| record(id, &good, "ben")).collect();
        let error = store.write_results(&run_id, &batch).unwrap_err();
        assert!(
            matches!(&error, StoreError::Sql { message, .. } if message.contains("poisoned episode")),
            "{engine}: {error}"
        );
        // Nothing of it is stored: no new result, no update, no count.
        assert_eq!(store.content_digest().unwrap(), digest, "{engine}");
        let history = store
            .episode_history("/data/ds", "episode_000000")
            .unwrap()
            .unwrap();
        assert_eq!(history.current.times_checked, 1, "{engine}");
        assert_eq!(history.current.operator.as_deref(), Some("ana"), "{engine}");
        let runs = store
            .recent_runs(1, &roboqc_store::HistoryFilter::default())
            .unwrap();
        assert_eq!(runs[0].episodes, 3, "{engine}");
        // The same store goes on: the batch without the bad record is written.
        assert_eq!(
            store.write_results(&run_id, &batch[..3]).unwrap(),
            [false, true, true],
            "{engine}"
        );
        assert_eq!(result_count(&mut store), 5, "{engine}");
        store.finish_run(&run_id, RunStatus::Complete).unwrap();
    }
}

/// Episodes the killed child writes in its first (committed) batch, and in the batch it is
/// killed in.
const COMMITTED: u64 = 64;
const KILLED_BATCH: u64 = 2_000;

/// Returns once another connection holds a write transaction open on `location`: the child's
/// batch has begun and has not committed (it takes far longer than this takes to notice).
fn wait_until_in_a_write_transaction(location: &Location) {
    let deadline = Instant::now() + Duration::from_mins(1);
    match location {
        Location::Sqlite(path) => {
            let probe = rusqlite::Connection::open(path).unwrap();
            probe.busy_timeout(Duration::ZERO).unwrap();
            // Taking the write lock fails exactly while another transaction holds it.
            while probe.execute_batch("BEGIN IMMEDIATE; ROLLBACK;").is_ok() {
                assert!(Instant::now() < deadline, "the batch never began");
                std::thread::sleep(Duration::from_millis(1));
            }
            // Past BEGIN IMMEDIATE: let it write some rows (2,000 take far longer).
            std::thread::sleep(Duration::from_millis(20));
        }
        Location::Postgres(url) => {
            // `backend_xid` is set at a transaction's first write.
            let mut probe = postgres::Client::connect(url, postgres::NoTls).unwrap();
            loop {
                let open: i64 = probe
                    .query_one(
                        "SELECT COUNT(*) FROM pg_stat_activity
                         WHERE datname = current_database() AND pid <> pg_backend_pid()
                           AND backend_xid IS NOT NULL",
                        &[],
                    )
                    .unwrap()
                    .get(0);
                if open > 0 {
                    break;
                }
                assert!(Instant::now() < deadline, "the batch never began");
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    }
}

#[test]
fn a_process_killed_mid_batch_leaves_the_database_as_before_the_batch() {
    for (engine, location, _dir) in stores() {
        drop(Store::open(&location).unwrap());
        let mut writer = child(
            "batches::child_killed_mid_batch",
            &[(CHILD_DB, location_arg(&location))],
        )
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
        let mut lines = BufReader::new(writer.stdout.take().unwrap()).lines();
        let mut seen = Vec::new();
        for line in lines.by_ref() {
            let line = line.unwrap();
            seen.push(line.clone());
            // libtest prints the test's name on the same line.
            if line.ends_with("writing the second batch") {
                break;
            }
        }
        assert!(
            seen.last()
                .is_some_and(|l| l.ends_with("writing the second batch")),
            "{engine}: the child said {seen:?}"
        );
        wait_until_in_a_write_transaction(&location);
        writer.kill().unwrap(); // SIGKILL: no rollback by us, no destructor runs
        writer.wait().unwrap();
        let rest: Vec<String> = lines.map_while(Result::ok).collect();
        assert!(
            !rest.iter().any(|l| l == "second batch committed"),
            "{engine}: the batch committed before the kill"
        );
        let mut store = Store::open(&location).unwrap();
        assert_eq!(
            result_count(&mut store),
            usize::try_from(COMMITTED).unwrap(),
            "{engine}: exactly the committed batch"
        );
        let runs = store
            .recent_runs(1, &roboqc_store::HistoryFilter::default())
            .unwrap();
        assert_eq!(
            (runs[0].status.as_str(), runs[0].episodes),
            ("running", i64::try_from(COMMITTED).unwrap()),
            "{engine}"
        );
        if let Location::Sqlite(path) = &location {
            let check: String = rusqlite::Connection::open(path)
                .unwrap()
                .query_row("PRAGMA integrity_check", [], |row| row.get(0))
                .unwrap();
            assert_eq!(check, "ok", "{engine}");
        }
    }
}

#[test]
#[ignore = "the child process of a_process_killed_mid_batch_leaves_the_database_as_before_the_batch"]
fn child_killed_mid_batch() {
    let Ok(db) = std::env::var(CHILD_DB) else {
        return;
    };
    let mut store = Store::open(&Location::parse(&db)).unwrap();
    let run_id = store.begin_run(&new_run()).unwrap();
    let good = report(0, EpisodeBuilder::clean(2.0, 30.0));
    let ids: Vec<ResultIdentity> = (0..COMMITTED + KILLED_BATCH)
        .map(|i| identity(i, "c", "spec"))
        .collect();
    let records: Vec<EpisodeRecord<'_>> = ids.iter().map(|id| record(id, &good, "ana")).collect();
    let (first, second) = records.split_at(usize::try_from(COMMITTED).unwrap());
    store.write_results(&run_id, first).unwrap();
    println!("writing the second batch");
    store.write_results(&run_id, second).unwrap();
    println!("second batch committed");
}
