//! V001 non_finite_values, V002 value_out_of_range, V003 saturated_signal.

use std::path::{Path, PathBuf};

use roboqc_checks::{CheckOutput, Settings, Severity, Spec};
use roboqc_model::{NumericData, Stream, StreamData, Timestamps};

use crate::{assert_clean, assert_finding, clean, findings, run, run_with, settings, single};

// ---- V001 non_finite_values -------------------------------------------------------------

#[test]
fn v001_clean_values_are_finite() {
    assert!(findings(&run("V001", clean().build()), "V001").is_empty());
}

#[test]
fn v001_one_nan_fails_with_its_column_and_rows() {
    let out = run("V001", clean().action_values(2, 40..41, f64::NAN).build());
    let finding = single(&out, "V001");
    assert_finding(finding, Severity::Fail, Some("action[2]"), 1.0, 0.0);
    let range = finding.range.unwrap();
    assert_eq!((range.start_frame, range.end_frame), (40, 40));
    assert!(finding.message.contains("NaN"), "{}", finding.message);
}

#[test]
fn v001_inf_and_mixed_are_named() {
    let out = run(
        "V001",
        clean()
            .state_values(0, 10..13, f64::INFINITY)
            .state_values(0, 20..21, f64::NAN)
            .build(),
    );
    let finding = single(&out, "V001");
    assert_finding(
        finding,
        Severity::Fail,
        Some("observation.state[0]"),
        4.0,
        0.0,
    );
    assert!(
        finding.message.contains("NaN (1) / Inf (3)"),
        "{}",
        finding.message
    );
    let range = finding.range.unwrap();
    assert_eq!((range.start_frame, range.end_frame), (10, 20));
}

// ---- V002 value_out_of_range ------------------------------------------------------------

fn limits(text: &str) -> Settings {
    settings(&format!("[limits]\n{text}\n"))
}

fn state_peak(value: f64) -> roboqc_model::Episode {
    clean().state_values(0, 100..110, value).build()
}

#[test]
fn v002_clean_within_limits() {
    let out = run_with(
        limits("joint_1 = [-3.0, 3.0]\ngripper = [0.0, 0.1]"),
        "V002",
        clean().build(),
    );
    assert!(findings(&out, "V002").is_empty(), "{:#?}", out.findings);
    // No limits at all: nothing to compare with.
    assert!(findings(&run("V002", state_peak(100.0)), "V002").is_empty());
}

#[test]
fn v002_warn_margin_boundary() {
    // Span 6: up to 2% of it (0.12) beyond the limit warns, further fails.
    let settings = limits("joint_1 = [-3.0, 3.0]");
    let at = run_with(settings.clone(), "V002", state_peak(3.0));
    assert!(findings(&at, "V002").is_empty());
    let warn = run_with(settings.clone(), "V002", state_peak(3.11));
    let finding = single(&warn, "V002");
    assert_finding(
        finding,
        Severity::Warn,
        Some("observation.state[0]"),
        0.11,
        1e-9,
    );
    assert!((finding.threshold.unwrap() - 0.12).abs() < 1e-12);
    let range = finding.range.unwrap();
    assert_eq!((range.start_frame, range.end_frame), (100, 109));
    let fail = run_with(settings.clone(), "V002", state_peak(3.13));
    assert_finding(
        single(&fail, "V002"),
        Severity::Fail,
        Some("observation.state[0]"),
        0.13,
        1e-9,
    );
    let low = run_with(settings, "V002", state_peak(-3.5));
    assert_finding(
        single(&low, "V002"),
        Severity::Fail,
        Some("observation.state[0]"),
        0.5,
        1e-9,
    );
}

#[test]
fn v002_reference_limits_apply_to_one_stream() {
    let out = run_with(
        limits("\"action[0]\" = [-1.0, 0.2]"),
        "V002",
        clean().build(),
    );
    // Only the action's column 0 has that limit, and joint_1 reaches 0.3.
    let finding = single(&out, "V002");
    assert_eq!(finding.stream.as_deref(), Some("action[0]"));
    assert_eq!(finding.severity, Severity::Fail);
}

#[test]
fn v002_lerobot_pos_suffix_matches_the_joint_name() {
    let episode = clean()
        .lerobot_names()
        .state_values(0, 100..110, 3.5)
        .build();
    let out = run_with(limits("joint_1 = [-3.0, 3.0]"), "V002", episode);
    let finding = single(&out, "V002");
    assert_finding(
        finding,
        Severity::Fail,
        Some("observation.state[0]"),
        0.5,
        1e-9,
    );
    assert!(
        finding.message.contains("joint_1.pos"),
        "{}",
        finding.message
    );
}

/// A URDF with joint_1 limited to ±1 rad and a continuous joint_2, in a fresh directory.
fn urdf_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("roboqc_checks_it_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("arm.urdf"),
        r#"<robot name="arm">
  <joint name="joint_1" type="revolute"><limit lower="-1.0" upper="1.0" effort="1" velocity="1"/></joint>
  <joint name="joint_2" type="continuous"><limit effort="1" velocity="1"/></joint>
</robot>"#,
    )
    .unwrap();
    dir
}

#[test]
fn v002_urdf_limits_from_the_spec_and_from_the_command_line() {
    let dir = urdf_dir("v002");
    let spec =
        Spec::from_toml("[dataset]\nurdf = \"arm.urdf\"\n", Path::new("roboqc.toml")).unwrap();
    let from_spec = Settings::resolve(spec, &dir, None, None).unwrap();
    assert_eq!(from_spec.limits.position.get("joint_1"), Some(&(-1.0, 1.0)));
    assert!(!from_spec.limits.position.contains_key("joint_2"));
    let from_flag = Settings::resolve(
        Spec::default(),
        Path::new("."),
        Some(&dir.join("arm.urdf")),
        None,
    )
    .unwrap();
    for settings in [from_spec, from_flag] {
        let clean_out = run_with(settings.clone(), "V002", clean().build());
        assert!(findings(&clean_out, "V002").is_empty());
        let out = run_with(
            settings.clone(),
            "V002",
            clean().lerobot_names().state_values(0, 5..6, 1.5).build(),
        );
        assert_finding(
            single(&out, "V002"),
            Severity::Fail,
            Some("observation.state[0]"),
            0.5,
            1e-9,
        );
    }
    // [limits] wins over the URDF for the same name.
    let spec = Spec::from_toml(
        "[dataset]\nurdf = \"arm.urdf\"\n[limits]\njoint_1 = [-2.0, 2.0]\n",
        Path::new("roboqc.toml"),
    )
    .unwrap();
    let both = Settings::resolve(spec, &dir, None, None).unwrap();
    assert_eq!(both.limits.position.get("joint_1"), Some(&(-2.0, 2.0)));
    let missing = Settings::resolve(
        Spec::default(),
        Path::new("."),
        Some(&dir.join("nope.urdf")),
        None,
    );
    assert!(missing.unwrap_err().to_string().contains("nope.urdf"));
    std::fs::remove_dir_all(&dir).ok();
}

// ---- V003 saturated_signal --------------------------------------------------------------

/// joint_1 limited to [-1, 0.5], and the state held at 0.5 on `rows`.
fn clipped(rows: std::ops::Range<usize>) -> CheckOutput {
    run_with(
        limits("joint_1 = [-1.0, 0.5]"),
        "V003",
        clean().state_values(0, rows, 0.5).build(),
    )
}

#[test]
fn v003_clean_is_not_saturated() {
    let out = run_with(
        limits("joint_1 = [-1.0, 0.5]\ngripper = [0.0, 0.1]"),
        "V003",
        clean().build(),
    );
    assert!(findings(&out, "V003").is_empty(), "{:#?}", out.findings);
    // Without limits, a joint at rest at its own extreme is not clipping.
    assert!(
        findings(
            &run("V003", clean().state_values(0, 0..200, 0.3).build()),
            "V003"
        )
        .is_empty()
    );
}

#[test]
fn v003_boundaries_half_a_second_and_two_seconds() {
    // At 30 Hz, rows 30..=45 span exactly 0.5 s; one more row is above it.
    assert!(findings(&clipped(30..46), "V003").is_empty());
    let warn = clipped(30..47);
    let finding = single(&warn, "V003");
    assert_finding(
        finding,
        Severity::Warn,
        Some("observation.state[0]"),
        16.0 / 30.0,
        1e-6,
    );
    assert_eq!(finding.threshold, Some(0.5));
    assert!(
        finding.message.contains("upper limit"),
        "{}",
        finding.message
    );
    assert_eq!(single(&clipped(30..91), "V003").severity, Severity::Warn);
    let fail = clipped(30..92);
    assert_finding(
        single(&fail, "V003"),
        Severity::Fail,
        Some("observation.state[0]"),
        61.0 / 30.0,
        1e-6,
    );
    // Within the tolerance (0.1% of the 1.5 span) of the edge still counts.
    let near = run_with(
        limits("joint_1 = [-1.0, 0.5]"),
        "V003",
        clean().state_values(0, 30..47, 0.5 - 0.001).build(),
    );
    assert_eq!(single(&near, "V003").severity, Severity::Warn);
    let off = run_with(
        limits("joint_1 = [-1.0, 0.5]"),
        "V003",
        clean().state_values(0, 30..47, 0.5 - 0.002).build(),
    );
    assert_clean(&off, "V003");
}

#[test]
fn v003_force_sensor_repeating_its_maximum_is_saturated() {
    let mut episode = clean().build();
    let rows = 301;
    let values: Vec<f64> = (0..rows)
        .map(|i| {
            if (100..200).contains(&i) {
                40.0
            } else {
                40.0 * (i as f64 / 50.0).sin().abs() * 0.9
            }
        })
        .collect();
    episode.streams.push(Stream {
        name: "observation.wrench".to_owned(),
        timestamps: Timestamps::nominal(rows, 30.0),
        frame_index: None,
        unit: Some("N".to_owned()),
        data: StreamData::Numeric(
            NumericData::new(1, values, vec!["fz".to_owned()])
                .unwrap()
                .with_kind(roboqc_model::ColumnKind::ForceTorque),
        ),
    });
    let out = run("V003", episode);
    let finding = single(&out, "V003");
    assert_finding(
        finding,
        Severity::Fail,
        Some("observation.wrench[0]"),
        99.0 / 30.0,
        1e-6,
    );
    assert!(
        finding.message.contains("observed extreme"),
        "{}",
        finding.message
    );
}

#[test]
fn v002_limits_the_dataset_declares_apply_when_the_spec_has_none() {
    let mut episode = clean().state_values(0, 100..110, 3.5).build();
    episode.declared.joint_limits = roboqc_model::parse_urdf_limits(
        r#"<robot name="arm"><joint name="joint_1" type="revolute"><limit lower="-3.0" upper="3.0" effort="1" velocity="1"/></joint></robot>"#,
    )
    .unwrap();
    episode.declared.joint_limits_source = Some("/robot_description in the bag".to_owned());
    let declared = episode.clone();
    let out = run("V002", episode);
    let finding = single(&out, "V002");
    assert_finding(
        finding,
        Severity::Fail,
        Some("observation.state[0]"),
        0.5,
        1e-9,
    );
    assert!(
        finding
            .message
            .contains("declared by the dataset: /robot_description in the bag"),
        "{}",
        finding.message
    );
    // roboqc.toml wins over what the dataset declares.
    let out = run_with(limits("joint_1 = [-4.0, 4.0]"), "V002", declared);
    assert_clean(&out, "V002");
}

/// A stream of `kind` on the table's timeline, with `joint_1` moving at `values`.
fn joint_stream(name: &str, kind: roboqc_model::ColumnKind, values: Vec<f64>) -> Stream {
    let rows = values.len();
    Stream {
        name: name.to_owned(),
        timestamps: Timestamps::nominal(rows, 30.0),
        frame_index: None,
        unit: None,
        data: StreamData::Numeric(
            NumericData::new(1, values, vec!["joint_1".to_owned()])
                .unwrap()
                .with_kind(kind),
        ),
    }
}

/// A clean episode with extra one-joint streams `(name, kind, values)`.
fn with_streams(extra: Vec<(&str, roboqc_model::ColumnKind, Vec<f64>)>) -> roboqc_model::Episode {
    let mut episode = clean().build();
    for (name, kind, values) in extra {
        episode.streams.push(joint_stream(name, kind, values));
    }
    episode
}

/// Settings whose joint limits come from the test URDF, as `--urdf` gives them.
fn urdf_settings(tag: &str) -> Settings {
    let dir = urdf_dir(tag);
    Settings::resolve(
        Spec::default(),
        Path::new("."),
        Some(&dir.join("arm.urdf")),
        None,
    )
    .unwrap()
}

#[test]
fn v002_velocity_and_effort_columns_never_meet_position_limits() {
    use roboqc_model::ColumnKind;
    // joint_1: position within [-1, 1] (URDF), velocity within ±1 rad/s, effort within ±1 N·m.
    let urdf = urdf_settings("v002_kinds");
    assert_eq!(urdf.limits.velocity.get("joint_1"), Some(&(-1.0, 1.0)));
    // A velocity of 0.8 rad/s and an effort of 0.9 N·m are inside their own limits: nothing
    // to report.
    let episode = with_streams(vec![
        ("velocity", ColumnKind::JointVelocity, vec![0.8; 301]),
        ("effort", ColumnKind::JointEffort, vec![0.9; 301]),
    ]);
    assert_clean(&run_with(urdf.clone(), "V002", episode), "V002");
    // Position limits of [-0.5, 0.5] in roboqc.toml: a velocity of 0.8 is not a position.
    let tight = settings("[limits]\njoint_1 = [-0.5, 0.5]\n");
    let episode = with_streams(vec![
        ("velocity", ColumnKind::JointVelocity, vec![0.8; 301]),
        ("effort", ColumnKind::JointEffort, vec![0.9; 301]),
    ]);
    let out = run_with(tight, "V002", episode);
    assert!(
        findings(&out, "V002")
            .iter()
            .all(|f| !matches!(f.stream.as_deref(), Some("velocity[0]" | "effort[0]"))),
        "{:#?}",
        out.findings
    );
}

#[test]
fn v002_velocity_limits_apply_to_velocities() {
    use roboqc_model::ColumnKind;
    let urdf = urdf_settings("v002_velocity");
    // 1.5 rad/s for rows 100–109 on a joint limited to 1 rad/s by the URDF's velocity="1".
    let mut values = vec![0.2; 301];
    values[100..110].fill(1.5);
    let episode = with_streams(vec![(
        "velocity",
        ColumnKind::JointVelocity,
        values.clone(),
    )]);
    let out = run_with(urdf, "V002", episode);
    let finding = single(&out, "V002");
    assert_finding(finding, Severity::Fail, Some("velocity[0]"), 0.5, 1e-9);
    assert!(
        finding.message.contains("velocity limits"),
        "{}",
        finding.message
    );
    // The spec's [limits.velocity] wins over the URDF.
    let loose = settings("[limits.velocity]\njoint_1 = [-2.0, 2.0]\n");
    let episode = with_streams(vec![(
        "velocity",
        ColumnKind::JointVelocity,
        values.clone(),
    )]);
    assert_clean(&run_with(loose, "V002", episode), "V002");
    // [limits.effort] bounds efforts only.
    let effort = settings("[limits.effort]\njoint_1 = [-1.0, 1.0]\n");
    let episode = with_streams(vec![
        ("velocity", ColumnKind::JointVelocity, values.clone()),
        ("effort", ColumnKind::JointEffort, values),
    ]);
    let out = run_with(effort, "V002", episode);
    assert_eq!(single(&out, "V002").stream.as_deref(), Some("effort[0]"));
}

#[test]
fn kinds_in_the_spec_override_the_readers() {
    // The reader took the column for a position; the spec says it is a velocity.
    let episode = with_streams(vec![(
        "joint_rates",
        roboqc_model::ColumnKind::JointPosition,
        vec![0.8; 301],
    )]);
    let spec = "[limits]\njoint_1 = [-0.5, 0.5]\n[kinds]\n\"joint_rates\" = \"joint_velocity\"\n";
    let out = run_with(settings(spec), "V002", episode.clone());
    assert!(
        findings(&out, "V002")
            .iter()
            .all(|f| f.stream.as_deref() != Some("joint_rates[0]")),
        "{:#?}",
        out.findings
    );
    let out = run_with(
        settings("[limits]\njoint_1 = [-0.5, 0.5]\n"),
        "V002",
        episode,
    );
    assert!(
        findings(&out, "V002")
            .iter()
            .any(|f| f.stream.as_deref() == Some("joint_rates[0]"))
    );
}

#[test]
fn v003_a_gripper_resting_at_its_limit_is_not_saturated() {
    // The gripper column (index 6) rests fully closed at its limit for most of the episode.
    let episode = clean().state_values(6, 0..301, 0.0).build();
    let out = run_with(
        settings("[limits]\ngripper = [0.0, 0.04]\n"),
        "V003",
        episode,
    );
    assert_clean(&out, "V003");
}
