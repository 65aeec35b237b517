//! `--format json`: the versioned report's keys, and what it says about known datasets.

use std::path::Path;

use serde_json::Value;

use crate::{
    check_json, copy_dir, episode, episode_indices, findings_at, flagged_checks, hdf5_fixture,
    lerobot_fixture, sample,
};

/// Asserts `value` is an object holding exactly `keys` (no more, no fewer).
#[track_caller]
fn assert_keys(value: &Value, keys: &[&str], what: &str) {
    let object = value
        .as_object()
        .unwrap_or_else(|| panic!("{what} is not an object: {value}"));
    let mut have: Vec<&str> = object.keys().map(String::as_str).collect();
    have.sort_unstable();
    let mut want = keys.to_vec();
    want.sort_unstable();
    assert_eq!(have, want, "keys of {what}");
}

const FINDING_KEYS: &[&str] = &[
    "code",
    "check",
    "severity",
    "stream",
    "value",
    "threshold",
    "unit",
    "range",
    "message",
    "hint",
];

/// Asserts one episode entry has every key and sane values; returns its number of findings.
#[track_caller]
fn assert_episode_entry(e: &Value) -> usize {
    assert_keys(
        e,
        &[
            "episode",
            "id",
            "source",
            "task",
            "verdict",
            "score",
            "score_capped",
            "components",
            "components_left_out",
            "metrics",
            "findings",
        ],
        "an episode",
    );
    let verdict = e["verdict"].as_str().unwrap();
    assert!(
        ["pass", "warn", "fail"].contains(&verdict),
        "verdict {verdict}"
    );
    if let Some(score) = e["score"].as_f64() {
        assert!((0.0..=1.0).contains(&score), "score {score}");
        if verdict == "fail" {
            assert!(
                score <= 0.5,
                "a failing episode scores at most 0.5: {score}"
            );
        }
    }
    assert!(e["score_capped"].is_boolean());
    assert!(
        e["components"].is_object()
            && e["components_left_out"].is_object()
            && e["metrics"].is_object()
    );
    assert!(
        Path::new(e["source"].as_str().unwrap()).exists(),
        "source {}",
        e["source"]
    );
    for f in e["findings"].as_array().unwrap() {
        assert_keys(f, FINDING_KEYS, "a finding");
        let code = f["code"].as_str().unwrap();
        assert!(
            code.len() == 4 && code[1..].chars().all(|c| c.is_ascii_digit()),
            "code {code}"
        );
        assert!(!f["message"].as_str().unwrap().is_empty());
        if let Some(range) = f["range"].as_object() {
            assert!(
                range["start_frame"].as_u64().unwrap() <= range["end_frame"].as_u64().unwrap(),
                "{f}"
            );
        }
    }
    e["findings"].as_array().unwrap().len()
}

#[test]
fn report_has_schema_version_1_and_every_key() {
    let report = check_json(&sample(), &[], 1);
    assert_keys(
        &report,
        &[
            "schema_version",
            "roboqc_version",
            "spec_hash",
            "spec_path",
            "dataset",
            "episodes",
            "summary",
        ],
        "the report",
    );
    assert_eq!(report["schema_version"], 1);
    assert_eq!(report["roboqc_version"], env!("CARGO_PKG_VERSION"));
    let hash = report["spec_hash"].as_str().unwrap();
    assert!(
        hash.len() >= 8 && hash.chars().all(|c| c.is_ascii_hexdigit()),
        "spec_hash {hash}"
    );
    // The sample's own roboqc.toml is found beside it.
    assert!(
        report["spec_path"]
            .as_str()
            .unwrap()
            .ends_with("sample_lerobot/roboqc.toml"),
        "{}",
        report["spec_path"]
    );

    assert_keys(
        &report["dataset"],
        &["path", "format", "format_version", "episodes"],
        "dataset",
    );
    assert_eq!(
        Path::new(report["dataset"]["path"].as_str().unwrap()),
        sample()
    );
    assert_eq!(report["dataset"]["format"], "lerobot");
    assert_eq!(report["dataset"]["format_version"], "v2.1");
    assert_eq!(report["dataset"]["episodes"], 12);

    let episodes = report["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 12);
    let findings: usize = episodes.iter().map(assert_episode_entry).sum();
    assert!(findings > 0);
    assert_eq!(episode(&report, 3)["id"], "episode_000003");

    let summary = &report["summary"];
    assert_keys(
        summary,
        &[
            "checked",
            "pass",
            "warn",
            "fail",
            "unreadable",
            "mean_score",
            "by_check",
            "findings",
            "top_action",
            "elapsed_secs",
            // The sample's nominal timestamps: one T006 info on all 12 episodes, one cause.
            "shared_findings",
        ],
        "summary",
    );
    assert_eq!(summary["checked"], 12);
    let shared = summary["shared_findings"].as_array().unwrap();
    assert!(
        shared
            .iter()
            .all(|g| g["severity"] == "info" && g["episodes"].as_u64() > Some(6)),
        "{shared:?}"
    );
    let total: u64 = ["pass", "warn", "fail"]
        .iter()
        .map(|k| summary[k].as_u64().unwrap())
        .sum();
    assert_eq!(total, 12);
    assert_keys(
        &summary["top_action"],
        &["code", "check", "severity", "episodes", "message"],
        "top_action",
    );
    assert_eq!(summary["top_action"]["severity"], "fail");
    let counted: u64 = summary["findings"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(counted, findings as u64);
}

#[test]
fn findings_carry_check_names_and_codes() {
    let report = check_json(&sample(), &[], 1);
    let all: Vec<(String, String)> = report["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|e| e["findings"].as_array().unwrap())
        .map(|f| {
            (
                f["code"].as_str().unwrap().to_owned(),
                f["check"].as_str().unwrap().to_owned(),
            )
        })
        .collect();
    for pair in [
        ("T001", "dropped_frames"),
        ("V001", "non_finite_values"),
        ("T002", "duplicate_frame_index"),
    ] {
        assert!(
            all.iter().any(|(c, n)| (c.as_str(), n.as_str()) == pair),
            "no {pair:?} finding"
        );
    }
    // `summary.by_check` is keyed by the same names.
    let by_check = report["summary"]["by_check"].as_object().unwrap();
    for (_, name) in &all {
        assert!(by_check.contains_key(name), "{name} missing from by_check");
    }
    assert_eq!(report["summary"]["by_check"]["dropped_frames"]["fail"], 1);
}

/// DEFECTS.md of the sample: per defective episode, exactly the checks that flag it (warn or
/// fail), and the verdicts accepted (`|`-separated). A 2-frame teleop glitch (episode 4) is
/// flagged; whether it warns or fails is the jerk thresholds' call.
const SAMPLE_DEFECTS: &[(u64, &[&str], &str)] = &[
    (1, &["non_finite_values"], "fail"),
    (2, &["dropped_frames"], "fail"),
    (3, &["gripper_never_actuated"], "fail"),
    (4, &["excessive_jerk"], "warn|fail"),
    (5, &["idle_segments"], "warn"),
    (6, &["missing_annotation"], "warn"),
    (7, &["episode_duration_out_of_range"], "fail"),
    (8, &["metadata_mismatch"], "fail"),
    (9, &["saturated_signal", "value_out_of_range"], "fail"),
    (
        10,
        &[
            "duplicate_frame_index",
            "missing_frame_index",
            "non_monotonic_timestamps",
        ],
        "fail",
    ),
];

#[test]
fn sample_each_injected_defect_is_found_in_its_episode() {
    let report = check_json(&sample(), &[], 1);
    for &(index, checks, verdicts) in SAMPLE_DEFECTS {
        let e = episode(&report, index);
        assert_eq!(
            flagged_checks(e),
            checks,
            "episode {index}: {:#}",
            e["findings"]
        );
        let verdict = e["verdict"].as_str().unwrap();
        assert!(
            verdicts.split('|').any(|v| v == verdict),
            "episode {index}: {verdict}, expected {verdicts}"
        );
    }
    for index in [0, 11] {
        let e = episode(&report, index);
        assert_eq!(
            e["verdict"], "pass",
            "clean episode {index}: {:#}",
            e["findings"]
        );
        assert!(flagged_checks(e).is_empty());
        assert_eq!(e["score"], 1.0, "clean episode {index}");
    }
    let summary = &report["summary"];
    assert_eq!(summary["pass"], 2);
    let (warn, fail) = (
        summary["warn"].as_u64().unwrap(),
        summary["fail"].as_u64().unwrap(),
    );
    assert!(warn + fail == 10 && (2..=3).contains(&warn), "{summary:#}");
    assert_eq!(summary["unreadable"], 0);
}

/// The details DEFECTS.md gives: which column, which rows, which numbers.
#[test]
fn sample_defects_point_at_the_right_stream_and_rows() {
    let report = check_json(&sample(), &[], 1);
    let finding = |index: u64, check: &str| -> Value {
        episode(&report, index)["findings"]
            .as_array()
            .unwrap()
            .iter()
            .find(|f| f["check"] == check && f["severity"] != "info")
            .unwrap_or_else(|| panic!("episode {index} has no {check} finding"))
            .clone()
    };

    let nan = finding(1, "non_finite_values");
    assert_eq!(nan["stream"], "action[2]");
    assert_eq!(nan["value"], 5.0);
    assert_eq!(
        (&nan["range"]["start_frame"], &nan["range"]["end_frame"]),
        (&Value::from(40), &Value::from(44))
    );
    assert!(
        nan["message"].as_str().unwrap().contains("joint_3"),
        "{nan}"
    );

    let dropped = finding(2, "dropped_frames");
    assert_eq!(dropped["stream"], "observation.images.wrist");
    assert!(
        dropped["message"].as_str().unwrap().contains("157 present"),
        "{dropped}"
    );
    assert!(
        (dropped["value"].as_f64().unwrap() - 28.0 / 185.0).abs() < 1e-6,
        "{dropped}"
    );

    assert_eq!(
        finding(3, "gripper_never_actuated")["stream"],
        "observation.state[6]"
    );

    let jerk = finding(4, "excessive_jerk");
    assert!(
        jerk["stream"].as_str().unwrap().ends_with("[2]"),
        "joint_3 is column 2: {jerk}"
    );
    let (start, end) = (
        jerk["range"]["start_frame"].as_u64().unwrap(),
        jerk["range"]["end_frame"].as_u64().unwrap(),
    );
    assert!(
        start <= 139 && end >= 140,
        "rows 139-140 in {start}..={end}"
    );

    let idle = finding(5, "idle_segments");
    assert!(
        idle["message"].as_str().unwrap().contains("at the start"),
        "{idle}"
    );

    assert!(
        finding(6, "missing_annotation")["message"]
            .as_str()
            .unwrap()
            .contains("TODO")
    );

    let short = finding(7, "episode_duration_out_of_range");
    assert!(
        short["message"].as_str().unwrap().contains("too short"),
        "{short}"
    );

    let declared = finding(8, "metadata_mismatch");
    assert_eq!(
        (declared["value"].as_f64(), declared["threshold"].as_f64()),
        (Some(245.0), Some(255.0)),
        "{declared}"
    );

    for check in ["value_out_of_range", "saturated_signal"] {
        let streams: Vec<_> = findings_at(episode(&report, 9), "fail")
            .into_iter()
            .filter(|(c, _)| *c == check)
            .map(|(_, s)| s.unwrap())
            .collect();
        assert!(
            !streams.is_empty() && streams.iter().all(|s| s.ends_with("[0]")),
            "{check}: joint_1 is column 0: {streams:?}"
        );
    }

    let duplicate = finding(10, "duplicate_frame_index");
    assert_eq!(duplicate["range"]["start_frame"], 100);
    assert_eq!(duplicate["value"], 5.0);
    assert!(
        finding(10, "missing_frame_index")["message"]
            .as_str()
            .unwrap()
            .contains("100–104")
    );
}

#[test]
fn corrupt_episode_is_unreadable_and_the_others_are_still_checked() {
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("sample");
    copy_dir(&sample(), &copy);
    let parquet = copy.join("data/chunk-000/episode_000004.parquet");
    let bytes = std::fs::read(&parquet).unwrap();
    std::fs::write(&parquet, &bytes[..bytes.len() / 2]).unwrap();

    let report = check_json(&copy, &[], 1);
    assert_eq!(episode_indices(&report), (0..12).collect::<Vec<_>>());
    let broken = episode(&report, 4);
    assert_eq!(
        flagged_checks(broken),
        ["unreadable_episode"],
        "{:#}",
        broken["findings"]
    );
    assert_eq!(broken["verdict"], "fail");
    let message = broken["findings"][0]["message"].as_str().unwrap();
    assert!(message.contains("episode_000004.parquet"), "{message}");
    assert!(!broken["findings"][0]["hint"].as_str().unwrap().is_empty());
    assert_eq!(report["summary"]["unreadable"], 1);
    // The rest read as before.
    for &(index, checks, _) in SAMPLE_DEFECTS.iter().filter(|d| d.0 != 4) {
        assert_eq!(
            flagged_checks(episode(&report, index)),
            checks,
            "episode {index}"
        );
    }
    for index in [0, 11] {
        assert_eq!(episode(&report, index)["verdict"], "pass");
    }
}

#[test]
fn lerobot_broken_fixture_reports_unreadable_episodes_not_an_error() {
    let report = check_json(&lerobot_fixture("v21_broken"), &[], 1);
    assert_eq!(episode_indices(&report), [0, 1]);
    for index in [0, 1] {
        assert!(
            flagged_checks(episode(&report, index)).contains(&"unreadable_episode"),
            "episode {index}"
        );
    }
    let truncated = &episode(&report, 0)["findings"][0];
    assert!(
        truncated["message"]
            .as_str()
            .unwrap()
            .contains("episode_000000.parquet"),
        "{truncated}"
    );
}

#[test]
fn hdf5_folder_with_a_truncated_file_checks_the_others() {
    // The h5py fixtures store all-zero images, which black_frames (P002) rightly fails.
    let report = check_json(&hdf5_fixture(""), &["--ignore", "black_frames"], 1);
    assert_eq!(report["dataset"]["format"], "hdf5");
    let episodes = report["episodes"].as_array().unwrap();
    let truncated: Vec<_> = episodes
        .iter()
        .filter(|e| e["id"] == "truncated.hdf5")
        .collect();
    assert_eq!(truncated.len(), 1);
    assert_eq!(flagged_checks(truncated[0]), ["unreadable_episode"]);
    let demo0 = episodes
        .iter()
        .find(|e| e["id"] == "robomimic_lift.hdf5:demo_0")
        .unwrap();
    assert_eq!(demo0["verdict"], "pass", "{:#}", demo0["findings"]);
}

#[test]
fn lerobot_v21_fixture_facts() {
    let report = check_json(&lerobot_fixture("v21"), &[], 1);
    // Episode 1's video is missing; episode 2 is 5 rows where 6 are declared.
    let missing: Vec<_> = episode(&report, 1)["findings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["check"] == "unreadable_episode")
        .filter_map(|f| f["message"].as_str())
        .filter(|m| m.contains("episode_000001.mp4"))
        .collect();
    assert_eq!(missing.len(), 1, "{:#}", episode(&report, 1)["findings"]);
    assert!(flagged_checks(episode(&report, 2)).contains(&"metadata_mismatch"));
}
