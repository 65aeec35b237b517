//! The commands that describe roboqc: `spec init`, `config show`, `checks`, `explain`,
//! `--help`, `--version`.

use std::ffi::OsStr;

use serde_json::Value;

use crate::{check_json, lerobot_fixture, roboqc, sample};

const ALL_CODES: [&str; 30] = [
    "A001", "I001", "I002", "I003", "I004", "I005", "M001", "M002", "M003", "M004", "P001", "P002",
    "P003", "P004", "P005", "P006", "P007", "T001", "T002", "T003", "T004", "T005", "T006", "T007",
    "T008", "T009", "T010", "V001", "V002", "V003",
];

#[test]
fn spec_init_is_a_spec_with_the_default_hash() {
    let run = roboqc(["spec", "init"]).expect_code(0);
    assert!(
        run.stdout.contains("[checks.dropped_frames]"),
        "{}",
        run.stdout
    );
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("roboqc.toml");
    std::fs::write(&spec, &run.stdout).unwrap();

    let defaults = check_json(&lerobot_fixture("v30"), &[], 0);
    assert!(
        defaults["spec_path"].is_null(),
        "no spec file is used: {}",
        defaults["spec_path"]
    );
    let with_file = check_json(
        &lerobot_fixture("v30"),
        &["--spec", spec.to_str().unwrap()],
        0,
    );
    assert_eq!(with_file["spec_hash"], defaults["spec_hash"]);
    assert_eq!(with_file["episodes"], defaults["episodes"]);

    // config show agrees, and prints the hash.
    let shown = roboqc([
        OsStr::new("config"),
        OsStr::new("show"),
        OsStr::new("--spec"),
        spec.as_os_str(),
    ])
    .expect_code(0);
    let hash = defaults["spec_hash"].as_str().unwrap();
    assert!(
        shown.stdout.contains(&format!("# spec hash: {hash}")),
        "{}",
        shown.stdout
    );
}

#[test]
fn config_show_prints_source_and_hash() {
    let run = roboqc(["config", "show"]).expect_code(0);
    let hash = check_json(&lerobot_fixture("v30"), &[], 0)["spec_hash"]
        .as_str()
        .unwrap()
        .to_owned();
    assert!(
        run.stdout.starts_with("# spec: built-in defaults"),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout.contains(&format!("# spec hash: {hash}\n")),
        "{}",
        run.stdout
    );

    // With --dataset, the roboqc.toml beside the dataset (and its URDF limits) as `check` uses it.
    let path = sample();
    let run = roboqc([
        OsStr::new("config"),
        OsStr::new("show"),
        OsStr::new("--dataset"),
        path.as_os_str(),
    ])
    .expect_code(0);
    let check_hash = check_json(&sample(), &["--episodes", "0"], 0)["spec_hash"]
        .as_str()
        .unwrap()
        .to_owned();
    assert_ne!(check_hash, hash);
    assert!(
        run.stdout.contains(&format!("# spec hash: {check_hash}\n")),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout.contains("sample_lerobot/roboqc.toml"),
        "{}",
        run.stdout
    );
    assert!(
        run.stdout.contains("#   position joint_1 = [-3, 3]"),
        "{}",
        run.stdout
    );
    // The TOML part parses.
    let body: String = run
        .stdout
        .lines()
        .filter(|l| !l.starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n");
    assert!(body.contains("[checks]"), "{body}");
}

#[test]
fn config_show_json() {
    let path = sample();
    let run = roboqc([
        OsStr::new("config"),
        OsStr::new("show"),
        OsStr::new("--format"),
        OsStr::new("json"),
        OsStr::new("--dataset"),
        path.as_os_str(),
    ])
    .expect_code(0);
    let value = run.json();
    assert_eq!(
        value["spec_hash"],
        check_json(&sample(), &["--episodes", "0"], 0)["spec_hash"]
    );
    assert_eq!(
        value["limits"]["position"]["joint_1"],
        serde_json::json!([-3.0, 3.0])
    );
    assert_eq!(value["spec"]["checks"]["dropped_frames"]["fail"], 0.02);
}

#[test]
fn checks_lists_all_16_codes() {
    let run = roboqc(["checks"]).expect_code(0);
    for code in ALL_CODES {
        assert!(run.stdout.contains(code), "{code} missing:\n{}", run.stdout);
    }
    for name in [
        "dropped_frames",
        "unreadable_episode",
        "episode_duration_out_of_range",
        "missing_annotation",
    ] {
        assert!(run.stdout.contains(name), "{name} missing:\n{}", run.stdout);
    }
    assert!(run.stdout.contains("roboqc explain CODE"), "{}", run.stdout);
}

#[test]
fn checks_json() {
    let list = roboqc(["checks", "--format", "json"]).expect_code(0).json();
    let list = list.as_array().unwrap();
    let codes: Vec<&str> = list.iter().map(|c| c["code"].as_str().unwrap()).collect();
    assert_eq!(codes, ALL_CODES, "sorted by code");
    for check in list {
        let keys: Vec<&String> = check.as_object().unwrap().keys().collect();
        assert_eq!(keys, ["category", "code", "name", "summary"], "{check}");
        assert!(!check["summary"].as_str().unwrap().is_empty());
    }
    let t001: &Value = list.iter().find(|c| c["code"] == "T001").unwrap();
    assert_eq!(t001["name"], "dropped_frames");
    assert_eq!(t001["category"], "timing");
    let names: std::collections::BTreeSet<&str> =
        list.iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names.len(), ALL_CODES.len(), "names are unique");
}

#[test]
fn explain_by_code_and_by_name() {
    let run = roboqc(["explain", "T001"]).expect_code(0);
    assert!(
        run.stdout.starts_with("T001 dropped_frames (timing)"),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("How to fix"), "{}", run.stdout);
    assert!(
        !run.stdout.contains("**"),
        "markdown bold is stripped: {}",
        run.stdout
    );
    let by_name = roboqc(["explain", "dropped_frames"]).expect_code(0);
    assert_eq!(by_name.stdout, run.stdout);
    assert_eq!(
        roboqc(["explain", "t001"]).expect_code(0).stdout,
        run.stdout
    );
}

#[test]
fn explain_every_check_has_how_to_fix() {
    for code in ALL_CODES {
        let run = roboqc(["explain", code]).expect_code(0);
        assert!(run.stdout.starts_with(code), "{code}: {}", run.stdout);
        assert!(
            run.stdout.contains("How to fix"),
            "{code} has no \"How to fix\":\n{}",
            run.stdout
        );
    }
}

#[test]
fn explain_unknown_exits_2() {
    let run = roboqc(["explain", "nope"]).expect_code(2);
    assert!(run.stdout.is_empty());
    assert!(
        run.stderr.contains("`nope` is not a check"),
        "{}",
        run.stderr
    );
    assert!(
        run.stderr.contains("hint: `roboqc checks`"),
        "{}",
        run.stderr
    );
}

#[test]
fn help_mentions_exit_codes() {
    let run = roboqc(["--help"]).expect_code(0);
    assert!(run.stdout.contains("Exit codes: 0 = "), "{}", run.stdout);
    assert!(
        run.stdout.contains("2 = roboqc could not run"),
        "{}",
        run.stdout
    );
    for command in ["check", "spec", "config", "checks", "explain"] {
        assert!(
            run.stdout.contains(&format!("  {command} ")),
            "{command} missing: {}",
            run.stdout
        );
    }
    let check = roboqc(["check", "--help"]).expect_code(0);
    for option in [
        "--format",
        "--output",
        "--episodes",
        "--select",
        "--ignore",
        "--fail-on",
        "--spec",
        "--urdf",
    ] {
        assert!(
            check.stdout.contains(option),
            "{option} missing: {}",
            check.stdout
        );
    }
}

#[test]
fn version() {
    let run = roboqc(["--version"]).expect_code(0);
    let version = run.stdout.trim();
    assert!(
        version == format!("roboqc {}", env!("CARGO_PKG_VERSION"))
            || version.starts_with(&format!("roboqc {} (commit ", env!("CARGO_PKG_VERSION"))),
        "{version}"
    );
}

/// The `key = value` lines of each `[checks.<name>]` section of `roboqc spec init`.
fn template_sections(template: &str) -> std::collections::BTreeMap<String, Vec<String>> {
    let mut sections = std::collections::BTreeMap::new();
    let mut current: Option<String> = None;
    for line in template.lines() {
        let line = line.trim();
        if let Some(rest) = line.strip_prefix("[checks.") {
            let name = rest.split(']').next().unwrap_or_default().to_owned();
            sections.insert(name.clone(), Vec::new());
            current = Some(name);
        } else if line.starts_with('[') {
            current = None;
        } else if let Some(name) = &current
            && !line.starts_with('#')
            && line.contains(" = ")
        {
            sections.get_mut(name).unwrap().push(line.to_owned());
        }
    }
    sections
}

#[test]
fn the_check_table_the_template_and_explain_agree() {
    let template = roboqc(["spec", "init"]).expect_code(0).stdout;
    let sections = template_sections(&template);
    let checks = roboqc(["checks", "--format", "json"]).expect_code(0).json();
    let checks = checks.as_array().unwrap();
    assert_eq!(checks.len(), ALL_CODES.len());
    for check in checks {
        let (code, name) = (
            check["code"].as_str().unwrap(),
            check["name"].as_str().unwrap(),
        );
        let explained = roboqc(["explain", code]).expect_code(0).stdout;
        assert!(
            explained.starts_with(&format!("{code} {name} (")),
            "{explained}"
        );
        // Every setting the template gives the check, explain shows with the same value.
        let settings = sections.get(name).cloned().unwrap_or_default();
        for setting in &settings {
            assert!(
                explained.contains(&format!("  {setting}")),
                "{code}: `{setting}` is in the template but not in explain:\n{explained}"
            );
        }
        assert_eq!(
            explained.contains("Settings in force"),
            !settings.is_empty(),
            "{code}:\n{explained}"
        );
    }
    // A section for a check that does not exist would be refused by the spec parser; every
    // section of the template is a check's (or the action-normality score's).
    for name in sections.keys() {
        assert!(
            name == "action_normality" || checks.iter().any(|c| c["name"] == name.as_str()),
            "{name}"
        );
    }
}

#[test]
fn explain_shows_the_settings_in_force_beside_their_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("roboqc.toml");
    std::fs::write(&spec, "[checks.dropped_frames]\nfail = 0.05\n").unwrap();
    let run = roboqc([
        OsStr::new("explain"),
        OsStr::new("T001"),
        OsStr::new("--spec"),
        spec.as_os_str(),
    ])
    .expect_code(0);
    assert!(
        run.stdout.contains("  fail = 0.05   (default 0.02)"),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("  warn = 0.01\n"), "{}", run.stdout);
    // A check that judges columns says which kinds.
    let run = roboqc(["explain", "V002"]).expect_code(0);
    assert!(
        run.stdout
            .contains("Judges columns of kind: joint_position, joint_velocity"),
        "{}",
        run.stdout
    );
}
