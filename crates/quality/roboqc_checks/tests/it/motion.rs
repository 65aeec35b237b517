//! M001 excessive_jerk, M002 gripper_never_actuated, M003 idle_segments,
//! M004 episode_duration_out_of_range.

use roboqc_checks::score::Component;
use roboqc_checks::{CheckOutput, Settings, Severity};
use roboqc_testkit::EpisodeBuilder;

use crate::{
    assert_clean, assert_finding, clean, findings, run, run_dataset, run_with, settings, single,
};

// ---- M001 excessive_jerk ----------------------------------------------------------------

const EE: &str = "observation.eef_pos";

fn jerk_settings(warn: f64, fail: f64) -> Settings {
    settings(&format!(
        "[checks.excessive_jerk]\nwarn_m_per_s3 = {warn}\nfail_m_per_s3 = {fail}\n"
    ))
}

#[test]
fn m001_smooth_end_effector_passes() {
    let out = run("M001", clean().with_end_effector().build());
    assert!(findings(&out, "M001").is_empty(), "{:#?}", out.findings);
    let max = out.metrics["max_jerk_m_per_s3"];
    assert!(max > 0.0 && max < 1.0, "{max}");
    assert!(out.metrics.contains_key("normalised_jerk"));
    assert_eq!(out.components[&Component::Smoothness], 1.0);
}

#[test]
fn m001_end_effector_glitch_fails() {
    // A 2 cm jump of the end effector for one sample.
    let out = run(
        "M001",
        clean()
            .with_end_effector()
            .ee_glitch(150..151, 0.02)
            .build(),
    );
    let finding = single(&out, "M001");
    assert_eq!(finding.severity, Severity::Fail, "{finding:#?}");
    assert_eq!(finding.stream.as_deref(), Some(EE));
    assert_eq!(finding.unit.as_deref(), Some("m/s^3"));
    assert_eq!(finding.value, Some(out.metrics["max_jerk_m_per_s3"]));
    assert!(finding.value.unwrap() > 10.0);
    let row = finding.range.unwrap().start_frame;
    assert!((145..=155).contains(&row), "{row}");
    assert!(out.components[&Component::Smoothness] < 0.5);
}

#[test]
fn m001_end_effector_boundaries() {
    let episode = || {
        clean()
            .with_end_effector()
            .ee_glitch(150..151, 0.02)
            .build()
    };
    let max = run("M001", episode()).metrics["max_jerk_m_per_s3"];
    assert!(
        findings(
            &run_with(jerk_settings(max * 1.001, max * 2.0), "M001", episode()),
            "M001"
        )
        .is_empty()
    );
    let warn = run_with(jerk_settings(max * 0.999, max * 2.0), "M001", episode());
    assert_finding(single(&warn, "M001"), Severity::Warn, Some(EE), max, 1e-9);
    let still_warn = run_with(jerk_settings(max * 0.5, max * 1.001), "M001", episode());
    assert_eq!(single(&still_warn, "M001").severity, Severity::Warn);
    let fail = run_with(jerk_settings(max * 0.5, max * 0.999), "M001", episode());
    assert_finding(single(&fail, "M001"), Severity::Fail, Some(EE), max, 1e-9);
}

#[test]
fn m001_end_effector_in_millimetres_is_converted() {
    let mut episode = clean().with_end_effector().build();
    let metres = run("M001", episode.clone()).metrics["max_jerk_m_per_s3"];
    for stream in &mut episode.streams {
        if stream.name == EE {
            stream.unit = Some("mm".to_owned());
            if let roboqc_model::StreamData::Numeric(data) = &mut stream.data {
                let values: Vec<f64> = data.values().iter().map(|v| v * 1000.0).collect();
                *data = roboqc_model::NumericData::new(3, values, data.names().to_vec()).unwrap();
            }
        }
    }
    let millimetres = run("M001", episode).metrics["max_jerk_m_per_s3"];
    assert!(
        (metres - millimetres).abs() < 1e-6 * metres,
        "{metres} vs {millimetres}"
    );
}

#[test]
fn m001_smooth_joints_have_no_spikes() {
    for (secs, fps) in [(10.0, 30.0), (5.0, 30.0), (3.0, 30.0), (10.0, 10.0)] {
        let out = run("M001", EpisodeBuilder::clean(secs, fps).build());
        assert!(
            findings(&out, "M001").is_empty(),
            "{secs} s at {fps} Hz: {:#?}",
            out.findings
        );
        assert_eq!(out.metrics["jerk_spike_windows"], 0.0);
        assert_eq!(out.components[&Component::Smoothness], 1.0);
    }
}

#[test]
fn m001_gripper_actuation_is_not_a_joint_spike() {
    // Regression: the gripper is flat most of the episode, so its median jerk is rounding noise
    // and every close/open was a "spike" (a 3 s episode failed). Grippers are M002's business.
    let out = run("M001", EpisodeBuilder::clean(3.0, 30.0).build());
    assert_clean(&out, "M001");
    // A joint that rests for most of a 10 s episode and moves like the gripper is not flagged.
    let mut builder = clean();
    for row in builder.state.iter_mut().chain(builder.action.iter_mut()) {
        row[5] = row[6];
    }
    let mut episode = builder.build();
    episode.roles.grippers.clear();
    assert_clean(&run("M001", episode), "M001");
}

#[test]
fn m001_one_joint_glitch_warns_and_many_fail() {
    // One glitch in a 30 s episode: a spike window of ~2% (warn); in 10 s several glitches
    // cover more than 5% (fail).
    let long = run(
        "M001",
        EpisodeBuilder::clean(30.0, 30.0)
            .glitch(1, 450..452, 0.08)
            .build(),
    );
    let finding = single(&long, "M001");
    assert_eq!(finding.severity, Severity::Warn, "{finding:#?}");
    assert_eq!(finding.stream.as_deref(), Some("observation.state[1]"));
    assert_eq!(finding.unit.as_deref(), Some("ratio"));
    let fraction = finding.value.unwrap();
    assert!(fraction > 0.0 && fraction <= 0.05, "{fraction}");
    let range = finding.range.unwrap();
    assert!(
        range.start_frame <= 450 && range.end_frame >= 451,
        "{range:?}"
    );
    assert_eq!(long.metrics["jerk_spike_windows"], 1.0);

    let many = run(
        "M001",
        clean()
            // 0.08 rad is over 10% of each joint's range of motion (0.4–0.6 rad).
            .glitch(1, 60..62, 0.08)
            .glitch(2, 150..152, 0.08)
            .glitch(3, 240..242, 0.08)
            .build(),
    );
    let finding = single(&many, "M001");
    assert_eq!(finding.severity, Severity::Fail, "{finding:#?}");
    assert!(finding.value.unwrap() > 0.05);
    assert_eq!(many.metrics["jerk_spike_windows"], 3.0);
}

#[test]
fn m001_glitch_below_its_share_of_the_range_is_not_flagged() {
    // joint_4 moves 0.7 rad: a 0.05 rad jump is 7% of that, under the default 10%.
    // (Glitches are judged against at least the median range of the stream, ~0.55 rad here.)
    let small = run(
        "M001",
        EpisodeBuilder::clean(30.0, 30.0)
            .glitch(4, 450..452, 0.05)
            .build(),
    );
    assert_clean(&small, "M001");
    let stricter = run_with(
        settings("[checks.excessive_jerk]\nglitch_fraction = 0.05\n"),
        "M001",
        EpisodeBuilder::clean(30.0, 30.0)
            .glitch(4, 450..452, 0.05)
            .build(),
    );
    assert_eq!(
        single(&stricter, "M001").stream.as_deref(),
        Some("observation.state[4]")
    );
}

#[test]
fn m001_spike_fraction_boundary() {
    let episode = || {
        EpisodeBuilder::clean(30.0, 30.0)
            .glitch(1, 450..452, 0.08)
            .build()
    };
    let fraction = single(&run("M001", episode()), "M001").value.unwrap();
    let at = |limit: f64| {
        run_with(
            settings(&format!(
                "[checks.excessive_jerk]\nspike_fail_fraction = {limit}\n"
            )),
            "M001",
            episode(),
        )
    };
    assert_eq!(
        single(&at(fraction * 1.001), "M001").severity,
        Severity::Warn
    );
    assert_eq!(
        single(&at(fraction * 0.999), "M001").severity,
        Severity::Fail
    );
}

// ---- M002 gripper_never_actuated --------------------------------------------------------

const GRIPPER: &str = "observation.state[6]";

#[test]
fn m002_clean_gripper_closes_and_opens() {
    let out = run("M002", clean().build());
    assert!(findings(&out, "M002").is_empty());
    assert!((out.metrics["gripper_travel.observation.state[6]"] - 0.07).abs() < 1e-9);
}

#[test]
fn m002_constant_gripper_fails() {
    let out = run("M002", clean().gripper_constant(0.05).build());
    let finding = single(&out, "M002");
    assert_finding(finding, Severity::Fail, Some(GRIPPER), 0.0, 0.0);
    assert_eq!(finding.threshold, Some(0.005));
}

#[test]
fn m002_minimum_travel_boundary() {
    let travel = |t: f64| {
        run(
            "M002",
            clean()
                .gripper_constant(0.05)
                .state_values(6, 100..150, 0.05 + t)
                .build(),
        )
    };
    assert!(findings(&travel(0.0051), "M002").is_empty());
    assert_finding(
        single(&travel(0.0049), "M002"),
        Severity::Fail,
        Some(GRIPPER),
        0.0049,
        1e-9,
    );
}

#[test]
fn m002_travel_relative_to_limits() {
    // Limits [0, 1]: 5% is 0.05, so 0.07 of travel passes and 0.04 fails.
    let settings = settings("[limits]\ngripper = [0.0, 1.0]\n");
    assert!(findings(&run_with(settings.clone(), "M002", clean().build()), "M002").is_empty());
    let out = run_with(
        settings,
        "M002",
        clean()
            .gripper_constant(0.05)
            .state_values(6, 100..150, 0.09)
            .build(),
    );
    let finding = single(&out, "M002");
    assert_finding(finding, Severity::Fail, Some(GRIPPER), 0.04, 1e-9);
    assert!((finding.threshold.unwrap() - 0.05).abs() < 1e-12);
}

#[test]
fn m002_no_gripper_is_info() {
    let mut episode = clean().build();
    episode.roles.grippers.clear();
    let out = run("M002", episode);
    let finding = single(&out, "M002");
    assert_eq!(finding.severity, Severity::Info);
    // The spec can name one.
    let mut episode = clean().gripper_constant(0.05).build();
    episode.roles.grippers.clear();
    let out = run_with(
        settings("[streams]\ngripper = [\"action[6]\"]\n"),
        "M002",
        episode,
    );
    assert_finding(
        single(&out, "M002"),
        Severity::Fail,
        Some("action[6]"),
        0.0,
        0.0,
    );
}

// ---- M003 idle_segments -----------------------------------------------------------------

fn idle_out(builder: EpisodeBuilder) -> CheckOutput {
    run("M003", builder.build())
}

#[test]
fn m003_clean_has_no_long_idle() {
    let out = idle_out(clean());
    assert!(findings(&out, "M003").is_empty(), "{:#?}", out.findings);
    assert!(out.metrics["idle_fraction"] < 0.2);
}

#[test]
fn m003_idle_start_warns_with_a_trim_range() {
    let out = idle_out(clean().idle_start(2.0));
    let finding = single(&out, "M003");
    assert_eq!(finding.severity, Severity::Warn);
    assert_eq!(finding.stream.as_deref(), Some("observation.state"));
    assert_eq!(finding.threshold, Some(1.0));
    // 2 s frozen plus the slow start of the first stroke.
    let secs = finding.value.unwrap();
    assert!((2.0..2.5).contains(&secs), "{secs}");
    let range = finding.range.unwrap();
    assert_eq!(range.start_frame, 0);
    assert!(range.end_frame >= 60, "{range:?}");
    assert!(
        finding.message.contains("at the start"),
        "{}",
        finding.message
    );
    assert!(
        finding
            .hint
            .starts_with(&format!("trim rows 0–{}", range.end_frame)),
        "{}",
        finding.hint
    );
}

#[test]
fn m003_idle_edge_boundary() {
    let secs = single(&idle_out(clean().idle_start(2.0)), "M003")
        .value
        .unwrap();
    let at = |limit: f64| {
        run_with(
            settings(&format!(
                "[checks.idle_segments]\nedge_warn_secs = {limit}\n"
            )),
            "M003",
            clean().idle_start(2.0).build(),
        )
    };
    assert!(findings(&at(secs + 0.01), "M003").is_empty());
    assert_finding(
        single(&at(secs - 0.01), "M003"),
        Severity::Warn,
        Some("observation.state"),
        secs,
        1e-9,
    );
}

#[test]
fn m003_idle_end_and_pause() {
    // Frozen from 8 s to the end.
    let mut builder = clean();
    let last = builder.state[240].clone();
    for row in 240..301 {
        builder.state[row].clone_from(&last);
    }
    let out = idle_out(builder);
    let finding = single(&out, "M003");
    assert!(
        finding.message.contains("at the end"),
        "{}",
        finding.message
    );
    assert!(
        finding.hint.contains("– 300") || finding.hint.contains("–300"),
        "{}",
        finding.hint
    );
    assert_eq!(finding.range.unwrap().end_frame, 300);

    // Frozen for 4 s in the middle.
    let mut builder = EpisodeBuilder::clean(20.0, 30.0);
    let hold = builder.state[200].clone();
    for row in 200..320 {
        builder.state[row].clone_from(&hold);
    }
    let out = idle_out(builder);
    let finding = single(&out, "M003");
    assert!(
        finding.message.contains("in the middle"),
        "{}",
        finding.message
    );
    assert_eq!(finding.threshold, Some(3.0));
    // 4 s frozen; the 0.2 s speed smoothing takes a little off each edge.
    assert!(finding.value.unwrap() > 3.5, "{finding:#?}");
}

#[test]
fn m003_no_motion_at_all_fails() {
    let out = idle_out(clean().frozen());
    let finding = single(&out, "M003");
    assert_finding(finding, Severity::Fail, Some("observation.state"), 1.0, 0.0);
    assert!(
        finding.message.contains("does not move at all"),
        "{}",
        finding.message
    );
}

#[test]
fn m003_mostly_idle_fails() {
    let out = idle_out(clean().idle_start(7.0));
    let fail: Vec<_> = findings(&out, "M003")
        .into_iter()
        .filter(|f| f.severity == Severity::Fail)
        .collect();
    assert_eq!(fail.len(), 1, "{:#?}", out.findings);
    assert!(fail[0].value.unwrap() > 0.6);
}

// ---- M004 episode_duration_out_of_range -------------------------------------------------

fn durations(secs: &[f64]) -> Vec<roboqc_model::Episode> {
    secs.iter()
        .map(|s| EpisodeBuilder::clean(*s, 30.0).build())
        .collect()
}

fn m004(settings: Settings, secs: &[f64]) -> Vec<CheckOutput> {
    run_dataset(settings, "M004", durations(secs))
}

#[test]
fn m004_similar_durations_pass() {
    let outputs = m004(Settings::defaults(), &[10.0, 11.0, 9.0, 10.0]);
    for out in &outputs {
        assert!(findings(out, "M004").is_empty(), "{:#?}", out.findings);
        assert!(out.components.contains_key(&Component::Duration));
    }
    assert!((outputs[1].metrics["duration_ratio"] - 1.1).abs() < 1e-9);
}

#[test]
fn m004_quarter_length_episode_fails_against_the_task_median() {
    let outputs = m004(Settings::defaults(), &[10.0, 10.0, 10.0, 2.5]);
    for out in &outputs[..3] {
        assert!(findings(out, "M004").is_empty());
    }
    let finding = single(&outputs[3], "M004");
    assert_finding(finding, Severity::Fail, None, 0.25, 1e-9);
    assert_eq!(finding.threshold, Some(0.5));
    assert!(finding.message.contains("too short"), "{}", finding.message);
    assert!(
        finding.message.contains("median of this task's 4 episodes"),
        "{}",
        finding.message
    );
}

#[test]
fn m004_two_and_a_half_times_warns() {
    let outputs = m004(Settings::defaults(), &[10.0, 10.0, 10.0, 25.0]);
    let finding = single(&outputs[3], "M004");
    assert_finding(finding, Severity::Warn, None, 2.5, 1e-9);
    assert_eq!(finding.threshold, Some(2.0));
    assert!(finding.message.contains("too long"), "{}", finding.message);
}

#[test]
fn m004_needs_three_episodes_for_a_median() {
    for out in m004(Settings::defaults(), &[10.0, 2.5]) {
        assert!(findings(&out, "M004").is_empty());
        assert!(out.unavailable.contains_key(&Component::Duration));
    }
}

#[test]
fn m004_expected_duration_from_the_spec_and_boundaries() {
    let spec = settings("[tasks.\"pick the cube\"]\nexpected_duration_secs = 10.0\n");
    // One episode is enough with an expectation; the boundaries 0.5×, 0.67×, 2×, 3×.
    let cases = [
        (4.9, Some(Severity::Fail), 0.5),
        (5.1, Some(Severity::Warn), 0.67),
        (6.6, Some(Severity::Warn), 0.67),
        (6.8, None, 0.0),
        (19.9, None, 0.0),
        (20.1, Some(Severity::Warn), 2.0),
        (29.9, Some(Severity::Warn), 2.0),
        (30.1, Some(Severity::Fail), 3.0),
    ];
    for (secs, severity, bound) in cases {
        let outputs = m004(spec.clone(), &[secs]);
        match severity {
            None => assert!(
                findings(&outputs[0], "M004").is_empty(),
                "{secs}: {:#?}",
                outputs[0].findings
            ),
            Some(severity) => {
                let finding = single(&outputs[0], "M004");
                assert_finding(finding, severity, None, secs / 10.0, 1e-6);
                assert_eq!(finding.threshold, Some(bound), "{secs}");
                assert!(
                    finding.message.contains("roboqc.toml"),
                    "{}",
                    finding.message
                );
            }
        }
    }
}

#[test]
fn m004_not_selected_leaves_duration_out() {
    let outputs = run_dataset(
        Settings::defaults(),
        "T001",
        durations(&[10.0, 10.0, 10.0, 2.5]),
    );
    for out in &outputs {
        assert!(findings(out, "M004").is_empty());
        assert!(out.unavailable.contains_key(&Component::Duration));
    }
}
