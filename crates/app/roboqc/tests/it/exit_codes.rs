//! Exit codes: 0 = nothing at or above `--fail-on`, 1 = something is, 2 = could not run (with
//! an error on stderr that names what is wrong and a hint).

use std::ffi::OsStr;

use crate::{Run, check_json, hdf5_fixture, lerobot_fixture, roboqc, roboqc_cmd, sample};

/// Asserts a run could not run: exit 2, nothing on stdout, an `error:` and a `hint:` on
/// stderr that mention every one of `names`.
#[track_caller]
fn assert_usage_error(run: Run, names: &[&str]) {
    let run = run.expect_code(2);
    assert!(
        run.stdout.is_empty(),
        "exit 2 must print no report; stdout:\n{}",
        run.stdout
    );
    assert!(run.stderr.starts_with("error: "), "stderr: {}", run.stderr);
    assert!(
        run.stderr.contains("hint: "),
        "no hint on stderr: {}",
        run.stderr
    );
    for name in names {
        assert!(
            run.stderr.contains(name),
            "stderr does not name `{name}`: {}",
            run.stderr
        );
    }
    assert!(!run.stderr.contains("panicked"), "stderr: {}", run.stderr);
}

#[test]
fn clean_dataset_exits_0() {
    let report = check_json(&lerobot_fixture("v30"), &[], 0);
    assert_eq!(report["summary"]["fail"], 0);
    assert_eq!(report["summary"]["warn"], 0);
}

#[test]
fn clean_selection_of_the_sample_exits_0() {
    let report = check_json(&sample(), &["--episodes", "0,11"], 0);
    assert_eq!(report["summary"]["pass"], 2, "{:#}", report["summary"]);
}

#[test]
fn dataset_with_fail_findings_exits_1() {
    let report = check_json(&sample(), &[], 1);
    assert!(report["summary"]["fail"].as_u64().unwrap() > 0);
    let report = check_json(&lerobot_fixture("v21"), &[], 1);
    assert!(report["summary"]["fail"].as_u64().unwrap() > 0);
}

#[test]
fn fail_on_warn_turns_a_warn_only_run_into_1() {
    // Episodes 5 (idle start) and 6 ("TODO" task) only warn.
    let report = check_json(&sample(), &["--episodes", "5,6"], 0);
    assert_eq!(report["summary"]["warn"], 2, "{:#}", report["summary"]);
    assert_eq!(report["summary"]["fail"], 0);
    check_json(&sample(), &["--episodes", "5,6", "--fail-on", "warn"], 1);
    check_json(&sample(), &["--episodes", "5,6", "--fail-on", "fail"], 0);

    // An HDF5 file whose only finding above info is a missing task (its h5py images are
    // constant, which the pixel checks rightly flag: they are left out here).
    let aloha = hdf5_fixture("aloha_raw.hdf5");
    let report = check_json(&aloha, &["--ignore", "P"], 0);
    assert_eq!(report["summary"]["warn"], 1, "{:#}", report["summary"]);
    check_json(&aloha, &["--ignore", "P", "--fail-on", "warn"], 1);
}

#[test]
fn fail_on_info_counts_info_findings() {
    // v30 passes but carries "sync cannot be verified" info findings.
    let report = check_json(&lerobot_fixture("v30"), &[], 0);
    assert!(report["summary"]["findings"]["info"].as_u64().unwrap() > 0);
    check_json(&lerobot_fixture("v30"), &["--fail-on", "info"], 1);
}

#[test]
fn fail_on_from_the_spec_file() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("warn.toml");
    std::fs::write(&spec, "[checks]\nfail_on = \"warn\"\n").unwrap();
    let spec = spec.to_str().unwrap();
    check_json(&sample(), &["--episodes", "5,6", "--spec", spec], 1);
    // The command line wins over the spec.
    check_json(
        &sample(),
        &["--episodes", "5,6", "--spec", spec, "--fail-on", "fail"],
        0,
    );
}

#[test]
fn nonexistent_path_exits_2_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no_such_dataset");
    let run = roboqc([OsStr::new("check"), missing.as_os_str()]);
    assert_usage_error(run, &[missing.to_str().unwrap(), "does not exist"]);
}

#[test]
fn folder_that_is_no_dataset_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let run = roboqc([OsStr::new("check"), dir.path().as_os_str()]);
    assert_usage_error(run, &[dir.path().to_str().unwrap()]);
}

#[test]
fn unknown_select_or_ignore_code_exits_2_naming_it() {
    let path = sample();
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--select"),
        OsStr::new("T,X999"),
    ]);
    assert_usage_error(run, &["`X999`", "roboqc checks"]);
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--ignore"),
        OsStr::new("dropped_framez"),
    ]);
    assert_usage_error(run, &["`dropped_framez`"]);
}

#[test]
fn malformed_spec_exits_2_naming_the_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = sample();

    let syntax = dir.path().join("syntax.toml");
    std::fs::write(&syntax, "[checks]\nfail_on = \n").unwrap();
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--spec"),
        syntax.as_os_str(),
    ]);
    assert_usage_error(
        run,
        &[syntax.to_str().unwrap(), "line 2", "roboqc spec init"],
    );

    let typo = dir.path().join("typo.toml");
    std::fs::write(&typo, "[checks.dropped_frames]\nwarnn = 0.5\n").unwrap();
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--spec"),
        typo.as_os_str(),
    ]);
    assert_usage_error(run, &[typo.to_str().unwrap(), "warnn"]);

    let value = dir.path().join("value.toml");
    std::fs::write(&value, "[checks]\nfail_on = \"sometimes\"\n").unwrap();
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--spec"),
        value.as_os_str(),
    ]);
    let run = run.expect_code(2);
    assert!(
        run.stderr.contains("fail_on") && run.stderr.contains("sometimes"),
        "{}",
        run.stderr
    );
}

#[test]
fn malformed_roboqc_toml_in_the_current_folder_is_found_and_rejected() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("roboqc.toml"),
        "[checks]\nselect = [\"T\"\n",
    )
    .unwrap();
    let output = roboqc_cmd()
        .current_dir(dir.path())
        .arg("check")
        .arg(lerobot_fixture("v30"))
        .output()
        .unwrap();
    let run = Run {
        code: output.status.code(),
        stdout: String::from_utf8(output.stdout).unwrap(),
        stderr: String::from_utf8(output.stderr).unwrap(),
    };
    assert_usage_error(run, &["roboqc.toml", "not valid"]);
}

#[test]
fn episode_not_in_the_dataset_exits_2() {
    let path = sample();
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--episodes"),
        OsStr::new("999"),
    ]);
    assert_usage_error(run, &["--episodes", "999", "0–11"]);
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--episodes"),
        OsStr::new("3,x"),
    ]);
    assert_usage_error(run, &["--episodes", "`x`"]);
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--episodes"),
        OsStr::new("9-3"),
    ]);
    assert_usage_error(run, &["--episodes", "`9-3`"]);
}

#[test]
fn unsupported_lerobot_version_exits_2() {
    let path = lerobot_fixture("legacy_v1");
    let run = roboqc([OsStr::new("check"), path.as_os_str()]);
    assert_usage_error(run, &["unsupported LeRobot dataset version", "convert"]);
}

#[test]
fn a_corrupt_hdf5_file_alone_is_a_finding_and_exits_1() {
    // The same rule as for the file inside a folder: a corrupt recording is a finding (exit 1),
    // exit 2 is for "roboqc could not run".
    let path = hdf5_fixture("truncated.hdf5");
    let report = check_json(&path, &["--no-db"], 1);
    let episodes = report["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 1, "{report:#}");
    let finding = &episodes[0]["findings"][0];
    assert_eq!(finding["code"], "I001", "{report:#}");
    assert!(
        finding["message"]
            .as_str()
            .unwrap()
            .contains("truncated.hdf5"),
        "{finding:#}"
    );
}

#[test]
fn bad_command_line_exits_2() {
    let path = sample();
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--format"),
        OsStr::new("xml"),
    ]);
    let run = run.expect_code(2);
    assert!(run.stderr.contains("xml"), "{}", run.stderr);
    roboqc(["frobnicate"]).expect_code(2);
}

#[test]
fn a_part_of_a_dataset_suggests_its_root() {
    let root = sample();
    for part in [
        root.join("meta"),
        root.join("data/chunk-000/episode_000000.parquet"),
    ] {
        let run = roboqc([OsStr::new("check"), part.as_os_str()]);
        assert_usage_error(
            run,
            &[
                "inside a dataset",
                "did you mean the dataset root?",
                "sample_lerobot`",
            ],
        );
    }
}

#[test]
fn an_empty_bag_says_it_is_empty() {
    // Not under /tmp: what other programs leave there would make /tmp itself look like a
    // folder of datasets.
    let dir = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap();
    let bag = dir.path().join("empty.bag");
    std::fs::write(&bag, b"").unwrap();
    let run = roboqc([OsStr::new("check"), bag.as_os_str()]);
    assert_usage_error(run, &["empty.bag", "empty file (0 bytes)"]);
}
