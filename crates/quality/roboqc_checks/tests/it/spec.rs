//! `Selection` (`--select` / `--ignore`) and the spec template.

use std::path::Path;

use roboqc_checks::{
    Runner, Selection, SelectionError, Settings, Spec, all_checks, find_check, spec_template,
};

use crate::clean;

fn enabled(select: &[&str], ignore: &[&str]) -> Vec<&'static str> {
    let own = |v: &[&str]| v.iter().map(|s| (*s).to_owned()).collect::<Vec<_>>();
    let selection = Selection::new(&own(select), &own(ignore)).unwrap();
    all_checks()
        .into_iter()
        .filter(|c| selection.enabled(c))
        .map(|c| c.code)
        .collect()
}

#[test]
fn selection_by_all_prefix_code_and_name() {
    // Nothing selected and `all` both mean every check.
    assert_eq!(enabled(&[], &[]).len(), all_checks().len());
    assert_eq!(enabled(&["all"], &[]).len(), all_checks().len());
    assert_eq!(
        enabled(&["T"], &[]),
        [
            "T001", "T002", "T003", "T004", "T005", "T006", "T007", "T008", "T009", "T010"
        ]
    );
    assert_eq!(
        enabled(&["t00"], &["T004", "irregular_timestamps"]),
        ["T001", "T002", "T003", "T006", "T007", "T008", "T009"]
    );
    assert_eq!(
        enabled(&["I00"], &["I001"]),
        ["I002", "I003", "I004", "I005"]
    );
    assert_eq!(enabled(&["dropped_frames", "V002"], &[]), ["T001", "V002"]);
    assert_eq!(enabled(&["ALL"], &["T", "V", "I", "M", "P"]), ["A001"]);
    assert_eq!(
        enabled(&["P"], &[]),
        ["P001", "P002", "P003", "P004", "P005", "P006", "P007"]
    );
    assert_eq!(enabled(&["M004"], &[]), ["M004"]);
}

#[test]
fn unknown_entries_are_errors() {
    assert_eq!(
        Selection::new(&["Z9".to_owned()], &[]),
        Err(SelectionError("Z9".to_owned()))
    );
    assert_eq!(
        Selection::new(&[], &["dropped_frame".to_owned()]),
        Err(SelectionError("dropped_frame".to_owned()))
    );
    assert!(Selection::new(&[String::new()], &[]).is_err());
    let message = SelectionError("Z9".to_owned()).to_string();
    assert!(message.contains("hint:"), "{message}");
}

#[test]
fn runner_runs_only_the_selected_checks() {
    let episode = clean().frame_index_values(10..11, 9).gripper_constant(0.05);
    let runner = Runner::new(
        Settings::defaults(),
        Selection::new(&["T".to_owned()], &["T003".to_owned()]).unwrap(),
    );
    let (out, _) = runner.check_episode(&mut episode.build());
    let codes: Vec<&str> = out.findings.iter().map(|f| f.code).collect();
    assert_eq!(codes, ["T002"], "{:#?}", out.findings);
}

#[test]
fn find_check_by_code_or_name() {
    assert_eq!(find_check("t006").unwrap().name, "camera_action_desync");
    assert_eq!(
        find_check("EPISODE_DURATION_OUT_OF_RANGE").unwrap().code,
        "M004"
    );
    assert!(find_check("T0").is_none());
    for info in all_checks() {
        assert!(info.doc.contains("**Thresholds.**"), "{}", info.code);
        assert!(
            info.code
                .starts_with(&info.category.as_str()[..1].to_ascii_uppercase()),
            "{}",
            info.code
        );
    }
}

#[test]
fn spec_template_round_trips_to_the_defaults() {
    let parsed = Spec::from_toml(&spec_template(), Path::new("roboqc.toml")).unwrap();
    assert_eq!(parsed, Spec::default());
    let resolved = Settings::resolve(parsed, Path::new("."), None, None).unwrap();
    assert_eq!(resolved, Settings::defaults());
    // Uncommenting nothing and resolving gives the defaults' hash: results stay comparable.
    assert_eq!(resolved.hash, Settings::defaults().hash);
}

#[test]
fn spec_rejects_unknown_keys_and_bad_values() {
    let error = Spec::from_toml(
        "[checks.camera_action_desync]\nwarn = 3\n",
        Path::new("roboqc.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        error.contains("roboqc.toml") && error.contains("warn"),
        "{error}"
    );
    let spec = Spec::from_toml("[dataset]\nfps = -30.0\n", Path::new("x")).unwrap();
    assert!(Settings::resolve(spec, Path::new("."), None, None).is_err());
    let spec = Spec::from_toml("[score.weights]\nsync = -1.0\n", Path::new("x")).unwrap();
    assert!(Settings::resolve(spec, Path::new("."), None, None).is_err());
    let window = |secs: &str| {
        let toml = format!("[pixels]\ncontent_sync_window_secs = {secs}\n");
        Settings::resolve(
            Spec::from_toml(&toml, Path::new("x")).unwrap(),
            Path::new("."),
            None,
            None,
        )
    };
    let error = window("-6.0").unwrap_err().to_string();
    assert!(error.contains("content_sync_window_secs"), "{error}");
    assert!(window("nan").is_err());
    assert!(window("0.0").is_ok() && window("10.0").is_ok());
}
