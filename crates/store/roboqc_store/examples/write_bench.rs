//! How fast results are stored: 1,000 small episode results written one transaction each
//! (`Store::write_result`) and in groups (`Store::write_results`), into a new SQLite file in a
//! temporary folder, then rewritten (a rerun: every write an update).
//!
//! ```sh
//! cargo run --release -p roboqc_store --example write_bench
//! cargo run --release -p roboqc_store --example write_bench -- --count 5000 --groups 1,16,64
//! cargo run --release -p roboqc_store --example write_bench -- --postgres postgres://postgres@127.0.0.1:55432/postgres
//! ```
//!
//! `--postgres ADMIN_URL` measures a PostgreSQL server too (a new database per group size).
//! The reports are real: testkit episodes checked by the default checks, half of them with
//! NaNs (so with findings), the rest clean.

#![expect(
    clippy::unwrap_used,
    clippy::expect_used,
    reason = "a benchmark: any failure ends it"
)]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use roboqc_checks::{Runner, Selection, Settings};
use roboqc_findings::EpisodeReport;
use roboqc_findings::score::Weights;
use roboqc_model::EpisodeEntry;
use roboqc_store::{EpisodeRecord, Location, NewRun, ResultIdentity, RunStatus, Store};
use roboqc_testkit::EpisodeBuilder;

struct Options {
    count: usize,
    groups: Vec<usize>,
    postgres: Option<String>,
}

fn options() -> Options {
    let mut options = Options {
        count: 1000,
        groups: vec![1, 8, 64, 256],
        postgres: None,
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = || args.next().expect("a value after the option");
        match arg.as_str() {
            "--count" => options.count = value().parse().expect("--count N"),
            "--groups" => {
                options.groups = value()
                    .split(',')
                    .map(|g| g.parse().expect("--groups 1,64"))
                    .collect();
            }
            "--postgres" => options.postgres = Some(value()),
            other => panic!("unknown argument {other}: --count N, --groups 1,64, --postgres URL"),
        }
    }
    options
}

fn reports() -> [EpisodeReport; 2] {
    let runner = Runner::new(Settings::defaults(), Selection::new(&[], &[]).unwrap());
    let entry = EpisodeEntry {
        index: 0,
        id: "episode_000000".to_owned(),
        task: Some("pick".to_owned()),
        declared_length: None,
        file: PathBuf::from("/data/ds/episode_000000.parquet"),
    };
    let report = |builder: EpisodeBuilder| {
        let mut episode = builder.build();
        let (output, _) = runner.check_episode(&mut episode);
        EpisodeReport::new(&entry, Some("pick".to_owned()), output, &Weights::default())
    };
    [
        report(EpisodeBuilder::clean(5.0, 30.0)),
        report(EpisodeBuilder::clean(5.0, 30.0).values(2, 20..30, f64::NAN)),
    ]
}

/// Writes every identity once, `group` per transaction; the time taken.
fn write_all(
    store: &mut Store,
    ids: &[ResultIdentity],
    reports: &[EpisodeReport; 2],
    group: usize,
) -> Duration {
    let run_id = store
        .begin_run(&NewRun {
            command: "check".to_owned(),
            roboqc_version: "0.1.0".to_owned(),
            spec_hash: "spec".to_owned(),
            checks: "ALL".to_owned(),
            dataset_path: "/data/ds".to_owned(),
            dataset_format: "lerobot v2.1".to_owned(),
        })
        .unwrap();
    let records: Vec<EpisodeRecord<'_>> = ids
        .iter()
        .enumerate()
        .map(|(i, identity)| EpisodeRecord {
            identity,
            dataset_format: "lerobot v2.1",
            report: &reports[i % 2],
            operator: Some("ana"),
            session: None,
            success: Some(true),
            latency_secs: None,
            amends: false,
        })
        .collect();
    let start = Instant::now();
    if group == 1 {
        for record in &records {
            store.write_result(&run_id, record).unwrap();
        }
    } else {
        for chunk in records.chunks(group) {
            store.write_results(&run_id, chunk).unwrap();
        }
    }
    let took = start.elapsed();
    store.finish_run(&run_id, RunStatus::Complete).unwrap();
    took
}

fn line(engine: &str, group: usize, what: &str, count: usize, took: Duration) {
    let per_sec = count as f64 / took.as_secs_f64();
    println!(
        "{engine:<10} {group:>5} per transaction  {what:<7} {per_sec:>9.0} results/s  {:>7.3} ms/result",
        took.as_secs_f64() * 1000.0 / count as f64
    );
}

fn bench(engine: &str, location: &Location, options: &Options, group: usize) {
    let reports = reports();
    let ids: Vec<ResultIdentity> = (0..options.count)
        .map(|i| ResultIdentity {
            dataset_path: "/data/ds".to_owned(),
            episode_id: format!("episode_{i:06}"),
            content_hash: format!("{i:032x}"),
            spec_hash: "spec".to_owned(),
            checks: "ALL".to_owned(),
            roboqc_version: "0.1.0".to_owned(),
        })
        .collect();
    let mut store = Store::open(location).unwrap();
    let new = write_all(&mut store, &ids, &reports, group);
    let rerun = write_all(&mut store, &ids, &reports, group);
    line(engine, group, "new", options.count, new);
    line(engine, group, "rerun", options.count, rerun);
}

fn main() {
    let options = options();
    let [clean, with_nans] = reports();
    println!(
        "{} results, half clean ({} findings, {} metrics, {} bytes of report JSON), half with NaNs ({} findings, {} metrics, {} bytes)",
        options.count,
        clean.findings.len(),
        clean.metrics.len(),
        serde_json::to_string(&clean).unwrap().len(),
        with_nans.findings.len(),
        with_nans.metrics.len(),
        serde_json::to_string(&with_nans).unwrap().len(),
    );
    for &group in &options.groups {
        let dir = tempfile::tempdir().unwrap();
        let location = Location::Sqlite(dir.path().join("quality.db"));
        bench("sqlite", &location, &options, group);
    }
    if let Some(admin) = &options.postgres {
        let mut client = postgres::Client::connect(admin, postgres::NoTls).unwrap();
        for &group in &options.groups {
            let name = format!("roboqc_write_bench_{}_{group}", std::process::id());
            client
                .batch_execute(&format!("CREATE DATABASE {name}"))
                .unwrap();
            let (base, _) = admin.rsplit_once('/').expect("URL ending in /DATABASE");
            bench(
                "postgres",
                &Location::Postgres(format!("{base}/{name}")),
                &options,
                group,
            );
            client
                .batch_execute(&format!("DROP DATABASE {name}"))
                .unwrap();
        }
    }
}
