//! `roboqc check` options: `--episodes`, `--select`/`--ignore`, `--output`, `--format`,
//! `--jobs`, `--spec`.

use std::ffi::OsStr;

use serde_json::Value;

use crate::{
    check_json, episode, episode_indices, flagged_checks, lerobot_fixture, roboqc, sample,
};

#[test]
fn episodes_list_checks_exactly_those() {
    let report = check_json(&sample(), &["--episodes", "3,7-9"], 1);
    assert_eq!(episode_indices(&report), [3, 7, 8, 9]);
    assert_eq!(report["summary"]["checked"], 4);
    // The dataset still counts all of its episodes.
    assert_eq!(report["dataset"]["episodes"], 12);
    assert_eq!(
        flagged_checks(episode(&report, 3)),
        ["gripper_never_actuated"]
    );
    assert_eq!(flagged_checks(episode(&report, 8)), ["metadata_mismatch"]);

    // Order and repeats do not matter; spaces are allowed.
    let report = check_json(&sample(), &["--episodes", "9, 3,3,7-8"], 1);
    assert_eq!(episode_indices(&report), [3, 7, 8, 9]);
}

#[test]
fn episodes_single_index_and_range() {
    let report = check_json(&sample(), &["--episodes", "11"], 0);
    assert_eq!(episode_indices(&report), [11]);
    let report = check_json(&sample(), &["--episodes", "0-2"], 1);
    assert_eq!(episode_indices(&report), [0, 1, 2]);
}

/// The codes of every finding in a report.
fn codes(report: &Value) -> Vec<String> {
    let mut codes: Vec<String> = report["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|e| e["findings"].as_array().unwrap())
        .map(|f| f["code"].as_str().unwrap().to_owned())
        .collect();
    codes.sort();
    codes.dedup();
    codes
}

#[test]
fn select_timing_minus_t004() {
    // Without the option, the sample has findings outside the timing family and a T004.
    let all = codes(&check_json(&sample(), &[], 1));
    assert!(
        all.iter().any(|c| c == "T004") && all.iter().any(|c| !c.starts_with('T')),
        "{all:?}"
    );

    let report = check_json(&sample(), &["--select", "T", "--ignore", "T004"], 1);
    let codes = codes(&report);
    assert!(!codes.is_empty());
    assert!(
        codes.iter().all(|c| c.starts_with('T') && c != "T004"),
        "{codes:?}"
    );
    // Episode 10 keeps its frame-index findings, loses the timestamp warning.
    assert_eq!(
        flagged_checks(episode(&report, 10)),
        ["duplicate_frame_index", "missing_frame_index"]
    );
    assert_eq!(flagged_checks(episode(&report, 2)), ["dropped_frames"]);
    // Non-timing defects no longer flag their episodes.
    for index in [1, 3, 4, 5, 6, 7, 8, 9] {
        assert_eq!(
            episode(&report, index)["verdict"],
            "pass",
            "episode {index}"
        );
    }
    for name in report["summary"]["by_check"].as_object().unwrap().keys() {
        assert!(
            [
                "dropped_frames",
                "duplicate_frame_index",
                "missing_frame_index",
                "irregular_timestamps",
                "camera_action_desync"
            ]
            .contains(&name.as_str()),
            "{name} is not a timing check other than T004"
        );
    }
}

#[test]
fn select_and_ignore_by_name_and_comma_list() {
    let report = check_json(
        &sample(),
        &["--select", "non_finite_values,dropped_frames"],
        1,
    );
    assert_eq!(codes(&report), ["T001", "V001"]);
    let report = check_json(&sample(), &["--ignore", "non_finite_values"], 1);
    assert_eq!(episode(&report, 1)["verdict"], "pass");
}

#[test]
fn ignore_everything_that_fails_exits_0() {
    // The warn-only episodes stay; the failing checks are all ignored.
    let report = check_json(
        &sample(),
        &["--ignore", "V,T,M,I", "--episodes", "1,2,6"],
        0,
    );
    assert_eq!(codes(&report), ["A001"]);
}

#[test]
fn output_writes_the_file_and_nothing_to_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("report.json");
    let path = sample();
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--format"),
        OsStr::new("json"),
        OsStr::new("--no-progress"),
        OsStr::new("--output"),
        file.as_os_str(),
    ])
    .expect_code(1);
    assert!(run.stdout.is_empty(), "{}", run.stdout);
    let report: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(report["schema_version"], 1);
    assert_eq!(report["summary"]["checked"], 12);

    let markdown = dir.path().join("report.md");
    roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--format"),
        OsStr::new("markdown"),
        OsStr::new("-o"),
        markdown.as_os_str(),
        OsStr::new("--episodes"),
        OsStr::new("0"),
    ])
    .expect_code(0);
    assert!(
        std::fs::read_to_string(&markdown)
            .unwrap()
            .starts_with("## roboqc")
    );

    // Missing folders are created.
    let nested = dir.path().join("no/such/dir/r.json");
    roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("-o"),
        nested.as_os_str(),
        OsStr::new("--episodes"),
        OsStr::new("0"),
    ])
    .expect_code(0);
    assert!(nested.is_file());

    // A report that cannot be written is an error: here its folder would be a file.
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("-o"),
        file.join("r.json").as_os_str(),
        OsStr::new("--episodes"),
        OsStr::new("0"),
    ])
    .expect_code(2);
    assert!(
        run.stderr.contains("cannot create the report's folder"),
        "{}",
        run.stderr
    );
}

/// `N pass, N warn, N fail` of the JSON report of `path`.
fn totals(path: &std::path::Path) -> String {
    let report = check_json(path, &[], 1);
    let n = |key: &str| report["summary"][key].as_u64().unwrap();
    format!("{} pass, {} warn, {} fail", n("pass"), n("warn"), n("fail"))
}

#[test]
fn markdown_has_the_summary_and_check_tables() {
    let path = sample();
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--format"),
        OsStr::new("markdown"),
    ])
    .expect_code(1);
    let text = run.stdout;
    assert!(text.starts_with("## roboqc: `"), "{text}");
    let totals = totals(&sample());
    assert!(text.contains(&format!("**{totals}**")), "{totals}: {text}");
    assert!(text.contains("> **First:**"), "{text}");
    assert!(
        text.contains("| check | fail | warn | info |\n|---|---:|---:|---:|"),
        "{text}"
    );
    assert!(text.contains("| `dropped_frames` | 1 | 0 | 0 |"), "{text}");
    assert!(
        text.contains("| `camera_action_desync` | 0 | 0 | 12 |"),
        "{text}"
    );
    assert!(
        text.contains("| episode | verdict | score | findings |"),
        "{text}"
    );
    assert!(text.contains("| episode_000001 | fail |"), "{text}");
    // Passing episodes are not listed.
    assert!(!text.contains("| episode_000000 |"), "{text}");
}

#[test]
fn table_has_the_first_line_and_the_per_check_table() {
    let path = sample();
    let run = roboqc([OsStr::new("check"), path.as_os_str()]).expect_code(1);
    let text = run.stdout;
    assert!(
        !text.contains('\u{1b}'),
        "no colour when NO_COLOR is set and stdout is a pipe"
    );
    let first = text
        .lines()
        .find(|l| l.starts_with("FIRST, FIX: "))
        .unwrap_or_else(|| panic!("no FIRST line:\n{text}"));
    assert!(first.contains(" of 12 episodes fail "), "{first}");
    assert!(text.contains("episodes per check and severity:"), "{text}");
    let header = text.lines().find(|l| {
        l.contains("check") && l.contains("fail") && l.contains("warn") && l.contains("info")
    });
    assert!(header.is_some(), "{text}");
    let per_check = &text[text.find("episodes per check and severity:").unwrap()..];
    let row = per_check
        .lines()
        .find(|l| l.contains("non_finite_values"))
        .unwrap_or_else(|| panic!("{text}"));
    assert_eq!(
        row.split(|c: char| !c.is_ascii_digit())
            .filter(|n| !n.is_empty())
            .collect::<Vec<_>>(),
        ["1", "0", "0"],
        "{row}"
    );
    assert!(
        text.contains("episode_000011") && text.contains("PASS"),
        "{text}"
    );
    let totals = totals(&sample());
    assert!(
        text.contains(&format!("total: {totals}")),
        "{totals}: {text}"
    );
    // The progress bar goes to stderr, never into the report.
    assert!(!text.contains("checking "), "{text}");
}

#[test]
fn warn_only_table_says_review() {
    let path = sample();
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--episodes"),
        OsStr::new("5,6"),
    ])
    .expect_code(0);
    assert!(
        run.stdout.lines().any(|l| l.starts_with("FIRST, REVIEW: ")),
        "{}",
        run.stdout
    );
}

#[test]
fn jobs_do_not_change_the_report() {
    let strip = |mut report: Value| {
        report["summary"]["elapsed_secs"] = Value::Null;
        report
    };
    let one = strip(check_json(&sample(), &["--jobs", "1"], 1));
    let two = strip(check_json(&sample(), &["-j", "2"], 1));
    assert_eq!(one, two);
}

#[test]
fn spec_option_changes_thresholds_and_hash() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("lenient.toml");
    // Dropped frames: warn only above 50%, fail above 60% — episode 2's 15% then passes.
    std::fs::write(&spec, "[checks.dropped_frames]\nwarn = 0.5\nfail = 0.6\n").unwrap();
    let default = check_json(&lerobot_fixture("v30"), &[], 0);
    let lenient = check_json(
        &sample(),
        &["--episodes", "2", "--spec", spec.to_str().unwrap()],
        0,
    );
    assert_eq!(
        episode(&lenient, 2)["verdict"],
        "pass",
        "{:#}",
        episode(&lenient, 2)["findings"]
    );
    assert_ne!(lenient["spec_hash"], default["spec_hash"]);
    assert_eq!(
        lenient["spec_path"].as_str().map(std::path::PathBuf::from),
        Some(spec)
    );
}

#[test]
fn roboqc_spec_env_var_is_used() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("env.toml");
    std::fs::write(&spec, "[checks]\nignore = [\"gripper_never_actuated\"]\n").unwrap();
    let output = crate::roboqc_cmd()
        .env("ROBOQC_SPEC", &spec)
        .arg("check")
        .arg(sample())
        .args(["--episodes", "3", "--format", "json"])
        .output()
        .unwrap();
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(
        report["spec_path"].as_str().map(std::path::PathBuf::from),
        Some(spec)
    );
}

#[test]
fn dataset_format_forced_to_the_wrong_one_exits_2() {
    let path = sample();
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--dataset-format"),
        OsStr::new("hdf5"),
    ])
    .expect_code(2);
    assert!(run.stderr.contains("hint:"), "{}", run.stderr);
    check_json(
        &path,
        &["--dataset-format", "lerobot", "--episodes", "0"],
        0,
    );
}
