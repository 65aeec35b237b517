//! The pipeline in-process: the bundled sample through plan → check → store, with no binary
//! spawned (the app's tests cover the command line on top of this).

use std::path::{Path, PathBuf};

use roboqc_checks::Verdict;
use roboqc_pipeline::{
    CheckOptions, DbChoice, PipelineError, PixelOptions, Recorder, check_entries, plan,
    select_entries,
};
use roboqc_store::{Location, RunStatus, Store};

fn sample() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../examples/sample_lerobot")
}

/// The sample's `DEFECTS.md`, as (episode, verdict, the checks that flag it at warn or above).
const EXPECTED: [(u64, Verdict, &[&str]); 12] = [
    (0, Verdict::Pass, &[]),
    (1, Verdict::Fail, &["V001"]),
    (2, Verdict::Fail, &["T001"]),
    (3, Verdict::Fail, &["M002"]),
    (4, Verdict::Warn, &["M001"]),
    (5, Verdict::Warn, &["M003"]),
    (6, Verdict::Warn, &["A001"]),
    (7, Verdict::Fail, &["M004"]),
    (8, Verdict::Fail, &["I002"]),
    (9, Verdict::Fail, &["V002", "V003"]),
    (10, Verdict::Fail, &["T002", "T003", "T004"]),
    (11, Verdict::Pass, &[]),
];

/// Numeric and metadata checks only: the pixel checks need `FFmpeg`, which this crate's tests do
/// not require.
fn numeric() -> CheckOptions {
    CheckOptions {
        select: vec!["I".into(), "T".into(), "V".into(), "M".into(), "A".into()],
        ignore: vec!["T006".into()],
        ..CheckOptions::default()
    }
}

#[test]
fn the_sample_gets_the_verdicts_its_defects_call_for() {
    let plan = plan(&sample(), &numeric()).unwrap();
    let entries = select_entries(plan.dataset.entries(), None).unwrap();
    let counted = std::sync::atomic::AtomicUsize::new(0);
    let run = check_entries(&plan, &entries, &PixelOptions::default(), None, &|| {
        counted.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    });
    assert_eq!(
        counted.into_inner(),
        12,
        "the progress callback runs once per episode"
    );
    assert_eq!(run.unreadable, 0);
    for (episode, (index, verdict, codes)) in run.episodes.iter().zip(EXPECTED) {
        assert_eq!(episode.episode, index);
        let mut flagged: Vec<&str> = episode
            .findings
            .iter()
            .filter(|f| f.severity >= roboqc_checks::Severity::Warn)
            .map(|f| f.code)
            .collect();
        flagged.sort_unstable();
        flagged.dedup();
        assert_eq!(
            episode.verdict, verdict,
            "episode {index}: {:#?}",
            episode.findings
        );
        assert_eq!(flagged, codes, "episode {index}");
    }
}

#[test]
fn a_rerun_updates_the_stored_results_instead_of_adding_to_them() {
    let dir = tempfile::tempdir().unwrap();
    let db_path = dir.path().join("roboqc.db");
    let db = DbChoice {
        db: Some(db_path.display().to_string()),
    };
    let entries =
        |plan: &roboqc_pipeline::Plan| select_entries(plan.dataset.entries(), Some("0-5")).unwrap();
    let mut dataset_path = String::new();
    for _ in 0..2 {
        let plan = plan(&sample(), &numeric()).unwrap();
        dataset_path.clone_from(&plan.identity.dataset_path);
        let recorder = Recorder::start(&db, "check", plan.identity.clone())
            .unwrap()
            .unwrap();
        let run = check_entries(
            &plan,
            &entries(&plan),
            &PixelOptions::default(),
            Some(&recorder),
            &|| {},
        );
        assert_eq!(run.episodes.len(), 6);
        let line = recorder.finish(RunStatus::Complete).unwrap();
        assert!(line.starts_with("stored 6 episode results"), "{line}");
    }
    // One result per episode, checked twice, no earlier versions; a read-only open sees them
    // (history and show use one).
    let mut store = Store::open_read_only(&Location::Sqlite(db_path)).unwrap();
    for index in 0..6 {
        let id = format!("episode_{index:06}");
        let history = store.episode_history(&dataset_path, &id).unwrap().unwrap();
        assert_eq!(history.current.times_checked, 2, "{id}");
        assert!(history.earlier.is_empty(), "{id}: {:#?}", history.earlier);
    }
    assert!(
        store
            .episode_history(&dataset_path, "episode_000006")
            .unwrap()
            .is_none()
    );
}

#[test]
fn a_missing_dataset_and_a_bad_selection_are_errors_before_any_episode() {
    let missing = plan(Path::new("/no/such/dataset"), &numeric());
    assert!(
        matches!(missing, Err(PipelineError::Open(_))),
        "{missing:?}"
    );
    let options = CheckOptions {
        select: vec!["Z9".into()],
        ..CheckOptions::default()
    };
    let bad = plan(&sample(), &options);
    assert!(matches!(bad, Err(PipelineError::Selection(_))), "{bad:?}");
    let plan = plan(&sample(), &numeric()).unwrap();
    let error = select_entries(plan.dataset.entries(), Some("3,40")).unwrap_err();
    assert!(
        error
            .to_string()
            .contains("episode 40 is not in the dataset"),
        "{error}"
    );
}
