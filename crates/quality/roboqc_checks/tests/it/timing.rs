//! T001 dropped_frames … T006 camera_action_desync.

use roboqc_checks::score::Component;
use roboqc_checks::{CheckOutput, Severity};
use roboqc_model::StreamData;
use roboqc_testkit::{EpisodeBuilder, noise};

use crate::{assert_clean, assert_finding, clean, findings, run, run_with, settings, single};

const CAMERA: &str = "observation.images.wrist";
const MS: i64 = 1_000_000;

// ---- T001 dropped_frames ----------------------------------------------------------------

/// Drops `n` camera frames spread over the clean 301-frame episode.
fn drop_frames(n: usize) -> CheckOutput {
    let dropped: Vec<usize> = (0..n).map(|k| 20 + 30 * k).collect();
    run(
        "T001",
        clean().camera_keep(|i| !dropped.contains(&i)).build(),
    )
}

#[test]
fn t001_clean_camera_has_every_frame() {
    let out = drop_frames(0);
    assert!(findings(&out, "T001").is_empty());
    assert_eq!(out.metrics[&format!("dropped_frames.{CAMERA}")], 0.0);
}

#[test]
fn t001_boundaries_at_one_and_two_percent() {
    // 301 frames expected: 3 missing is 0.997%, 4 is 1.33%, 6 is 1.99%, 7 is 2.33%.
    assert!(findings(&drop_frames(3), "T001").is_empty());
    let warn = drop_frames(4);
    let finding = single(&warn, "T001");
    assert_finding(finding, Severity::Warn, Some(CAMERA), 4.0 / 301.0, 1e-12);
    assert_eq!(finding.threshold, Some(0.01));
    assert_finding(
        single(&drop_frames(6), "T001"),
        Severity::Warn,
        Some(CAMERA),
        6.0 / 301.0,
        1e-12,
    );
    let fail = drop_frames(7);
    let finding = single(&fail, "T001");
    assert_finding(finding, Severity::Fail, Some(CAMERA), 7.0 / 301.0, 1e-12);
    assert_eq!(finding.threshold, Some(0.02));
}

#[test]
fn t001_more_frames_than_expected_is_info() {
    let mut episode = clean().build();
    for stream in &mut episode.streams {
        if let StreamData::Frames(frames) = &mut stream.data {
            frames.count += 5;
        }
    }
    let out = run("T001", episode);
    let finding = single(&out, "T001");
    assert_finding(finding, Severity::Info, Some(CAMERA), 306.0, 0.0);
}

// ---- T002 duplicate_frame_index ---------------------------------------------------------

#[test]
fn t002_clean_has_no_duplicates() {
    assert!(findings(&run("T002", clean().build()), "T002").is_empty());
}

#[test]
fn t002_one_repeated_index_fails() {
    let out = run("T002", clean().frame_index_values(10..11, 9).build());
    // state and action share their timeline: one finding for both.
    let finding = single(&out, "T002");
    assert_finding(finding, Severity::Fail, Some("observation.state"), 1.0, 0.0);
    assert!(finding.message.contains("9 ×2"), "{}", finding.message);
    assert!(
        finding.message.contains("+1 streams"),
        "{}",
        finding.message
    );
    assert_eq!(finding.range.unwrap().start_frame, 10);
}

// ---- T003 missing_frame_index -----------------------------------------------------------

#[test]
fn t003_clean_has_no_holes() {
    assert!(findings(&run("T003", clean().build()), "T003").is_empty());
}

#[test]
fn t003_lost_rows_fail_with_the_count() {
    let out = run("T003", clean().lose_rows(100..103).build());
    let finding = single(&out, "T003");
    assert_finding(finding, Severity::Fail, Some("observation.state"), 3.0, 0.0);
    assert!(finding.message.contains("100–102"), "{}", finding.message);
    let one = run("T003", clean().lose_rows(100..101).build());
    assert_finding(
        single(&one, "T003"),
        Severity::Fail,
        Some("observation.state"),
        1.0,
        0.0,
    );
}

#[test]
fn t003_not_starting_at_zero_is_info_only() {
    let out = run("T003", clean().lose_rows(0..2).build());
    let finding = single(&out, "T003");
    assert_finding(finding, Severity::Info, Some("observation.state"), 2.0, 0.0);
}

// ---- T004 non_monotonic_timestamps ------------------------------------------------------

#[test]
fn t004_clean_is_monotonic() {
    assert!(findings(&run("T004", clean().build()), "T004").is_empty());
}

#[test]
fn t004_a_step_back_fails() {
    // Row 50 moved 40 ms earlier: before row 49 (33.3 ms earlier).
    let out = run("T004", clean().shift_table_time(50..51, -40 * MS).build());
    let finding = single(&out, "T004");
    assert_finding(finding, Severity::Fail, Some("observation.state"), 1.0, 0.0);
    assert_eq!(finding.range.unwrap().start_frame, 50);
    assert!(finding.message.contains("6.7 ms"), "{}", finding.message);
}

#[test]
fn t004_boundary_repeated_timestamp_warns_one_ns_later_nothing() {
    let base = clean();
    let step = base.table_nanos[50] - base.table_nanos[49];
    let repeated = run("T004", base.clone().shift_table_time(50..51, -step).build());
    assert_finding(
        single(&repeated, "T004"),
        Severity::Warn,
        Some("observation.state"),
        1.0,
        0.0,
    );
    let after = run(
        "T004",
        base.clone().shift_table_time(50..51, 1 - step).build(),
    );
    assert!(findings(&after, "T004").is_empty());
    let before = run("T004", base.shift_table_time(50..51, -step - 1).build());
    assert_eq!(single(&before, "T004").severity, Severity::Fail);
}

// ---- T005 irregular_timestamps ----------------------------------------------------------

fn t005(builder: EpisodeBuilder) -> CheckOutput {
    run("T005", builder.build())
}

/// The clean episode with table row 150 displaced by `fraction` of a period.
fn displaced(fraction: f64) -> CheckOutput {
    let period = 1e9 / 30.0;
    t005(clean().shift_table_time(150..151, (fraction * period).round() as i64))
}

#[test]
fn t005_clean_has_no_jitter() {
    let out = t005(clean());
    assert!(findings(&out, "T005").is_empty());
    assert!(out.metrics["jitter_ms_p95.observation.state"] < 1e-3);
}

#[test]
fn t005_jitter_boundaries() {
    assert!(findings(&displaced(0.24), "T005").is_empty());
    let warn = displaced(0.26);
    let finding = single(&warn, "T005");
    assert_finding(
        finding,
        Severity::Warn,
        Some("observation.state"),
        0.26,
        1e-6,
    );
    assert_eq!(finding.threshold, Some(0.25));
    assert_eq!(finding.range.unwrap().start_frame, 150);
    assert_finding(
        single(&displaced(-0.45), "T005"),
        Severity::Warn,
        Some("observation.state"),
        0.45,
        1e-6,
    );
}

#[test]
fn t005_jitter_beyond_half_a_period_fails() {
    // Regression: residuals wrapped into ±½ period could never exceed jitter_fail (0.5).
    for fraction in [0.6, -0.6] {
        let out = displaced(fraction);
        let jitter: Vec<_> = findings(&out, "T005")
            .into_iter()
            .filter(|f| f.unit.as_deref() == Some("period fraction"))
            .collect();
        assert_eq!(jitter.len(), 1, "{fraction}: {:#?}", out.findings);
        assert_finding(
            jitter[0],
            Severity::Fail,
            Some("observation.state"),
            0.6,
            1e-6,
        );
    }
}

#[test]
fn t005_random_jitter_warns() {
    let period = 1e9 / 30.0;
    let mut builder = clean();
    for (i, t) in builder.table_nanos.iter_mut().enumerate() {
        *t += (0.3 * period * noise(i, 7)).round() as i64;
    }
    let out = t005(builder);
    // Opposite extremes on consecutive rows also make steps of 1.6 periods: gaps. The jitter:
    let jitter: Vec<_> = findings(&out, "T005")
        .into_iter()
        .filter(|f| f.unit.as_deref() == Some("period fraction"))
        .collect();
    assert_eq!(jitter.len(), 1, "{:#?}", out.findings);
    let finding = jitter[0];
    assert_eq!(finding.severity, Severity::Warn);
    assert!(
        finding.value.unwrap() > 0.25 && finding.value.unwrap() <= 0.5,
        "{finding:#?}"
    );
}

#[test]
fn t005_constant_offset_is_not_jitter() {
    // Every table timestamp 12 ms late (0.36 of a period): an offset, not jitter.
    let out = t005(clean().shift_table_time(0..301, 12 * MS));
    assert!(findings(&out, "T005").is_empty(), "{:#?}", out.findings);
    let out = t005(clean().camera_offsets(|_| 15 * MS));
    assert!(findings(&out, "T005").is_empty(), "{:#?}", out.findings);
}

#[test]
fn t005_nominal_timestamps_are_skipped() {
    let out = t005(clean().nominal_timestamps().lose_rows(100..140));
    assert!(findings(&out, "T005").is_empty(), "{:#?}", out.findings);
    assert!(!out.metrics.contains_key("jitter_ms_p95.observation.state"));
}

#[test]
fn t005_gaps_warn_then_fail_beyond_two_percent() {
    // Losing k consecutive rows leaves one step of k + 1 periods: k periods of 10 s lost.
    // 5 rows: 1.67% (warn); 7 rows: 2.33% (fail). The camera keeps its frames.
    let gap = |k: usize| {
        let out = t005(clean().lose_rows(100..100 + k));
        findings(&out, "T005")
            .into_iter()
            .filter(|f| f.stream.as_deref() == Some("observation.state"))
            .cloned()
            .collect::<Vec<_>>()
    };
    let found = gap(5);
    assert_eq!(found.len(), 1, "{found:#?}");
    assert_finding(
        &found[0],
        Severity::Warn,
        Some("observation.state"),
        5.0 / 30.0 / 10.0,
        1e-6,
    );
    assert_eq!(found[0].threshold, Some(0.02));
    let found = gap(7);
    assert_eq!(found.len(), 1, "{found:#?}");
    assert_finding(
        &found[0],
        Severity::Fail,
        Some("observation.state"),
        7.0 / 30.0 / 10.0,
        1e-6,
    );
    // One period and a half is not yet a gap; just above it is.
    assert!(
        displaced(0.49)
            .findings
            .iter()
            .all(|f| f.unit.as_deref() != Some("ratio"))
    );
    let period = 1e9 / 30.0;
    let long_step = t005(clean().shift_table_time(150..301, (0.51 * period) as i64));
    let gaps: Vec<_> = findings(&long_step, "T005")
        .into_iter()
        .filter(|f| {
            f.unit.as_deref() == Some("ratio") && f.stream.as_deref() == Some("observation.state")
        })
        .collect();
    assert_eq!(gaps.len(), 1, "{:#?}", long_step.findings);
    assert_eq!(gaps[0].severity, Severity::Warn);
}

// ---- T006 camera_action_desync ----------------------------------------------------------

fn desync(fps: f64, offset: impl Fn(usize) -> i64) -> CheckOutput {
    run(
        "T006",
        EpisodeBuilder::clean(10.0, fps)
            .camera_offsets(offset)
            .build(),
    )
}

#[test]
fn t006_two_ms_passes_with_a_full_sync_score() {
    for fps in [10.0, 20.0, 30.0] {
        let out = run("T006", EpisodeBuilder::clean(10.0, fps).build());
        assert!(
            findings(&out, "T006").is_empty(),
            "{fps}: {:#?}",
            out.findings
        );
        assert_eq!(out.components[&Component::Sync], 1.0);
        assert!((out.metrics[&format!("desync_ms_max.{CAMERA}")] - 2.0).abs() < 1e-9);
    }
}

#[test]
fn t006_constant_15_ms_offset_warns_and_is_fixable() {
    let out = desync(10.0, |_| 15 * MS);
    let finding = single(&out, "T006");
    assert_finding(finding, Severity::Warn, Some(CAMERA), 15.0, 1e-9);
    assert_eq!(finding.threshold, Some(10.0));
    assert!(
        finding.message.contains("constant offset of +15.0 ms"),
        "{}",
        finding.message
    );
    assert!(finding.message.contains("fixable"), "{}", finding.message);
    assert!(
        !finding.message.contains("not fixable"),
        "{}",
        finding.message
    );
    assert!(
        finding
            .hint
            .contains("shift the action timestamps by +15.0 ms"),
        "{}",
        finding.hint
    );
    let score = out.components[&Component::Sync];
    assert!(score > 0.5 && score < 1.0, "{score}");
    // Camera before the action: a negative constant.
    let early = desync(10.0, |_| -15 * MS);
    assert!(single(&early, "T006").message.contains("-15.0 ms"));
}

#[test]
fn t006_45_ms_fails() {
    let out = desync(10.0, |_| 45 * MS);
    let finding = single(&out, "T006");
    assert_finding(finding, Severity::Fail, Some(CAMERA), 45.0, 1e-9);
    assert_eq!(finding.threshold, Some(20.0));
    assert!(
        finding.hint.contains("too large to trust a shift"),
        "{}",
        finding.hint
    );
    assert!(out.components[&Component::Sync] < 0.5);
}

#[test]
fn t006_random_jitter_is_not_fixable() {
    let out = desync(10.0, |i| (15.0 * MS as f64 * noise(i, 3)).round() as i64);
    let finding = single(&out, "T006");
    assert_eq!(finding.severity, Severity::Warn, "{finding:#?}");
    assert!(finding.value.unwrap() > 10.0 && finding.value.unwrap() <= 15.0);
    assert!(
        finding.message.contains("random jitter"),
        "{}",
        finding.message
    );
    assert!(
        finding.message.contains("not fixable"),
        "{}",
        finding.message
    );
    assert!(!finding.message.contains("constant"), "{}", finding.message);
}

#[test]
fn t006_nominal_timestamps_cannot_be_verified_and_never_pass() {
    let out = run("T006", clean().nominal_timestamps().build());
    let finding = single(&out, "T006");
    assert_eq!(finding.severity, Severity::Info);
    assert_eq!(finding.stream.as_deref(), Some(CAMERA));
    assert!(
        finding.message.contains("cannot be verified"),
        "{}",
        finding.message
    );
    assert!(!out.components.contains_key(&Component::Sync));
    assert!(out.unavailable.contains_key(&Component::Sync));
}

#[test]
fn t006_default_thresholds_follow_the_control_rate() {
    // 10 Hz: warn above 10 ms, fail above 20 ms. 20 Hz: warn above 5 ms, fail above 10 ms.
    for (fps, warn) in [(10.0, 10.0), (20.0, 5.0)] {
        let below = desync(fps, |_| ((warn - 0.1) * MS as f64) as i64);
        assert!(
            findings(&below, "T006").is_empty(),
            "{fps}: {:#?}",
            below.findings
        );
        let above = desync(fps, |_| ((warn + 0.1) * MS as f64) as i64);
        let finding = single(&above, "T006");
        assert_eq!(finding.severity, Severity::Warn, "{fps}");
        assert_eq!(finding.threshold, Some(warn));
        let fail = desync(fps, |_| ((2.0 * warn + 0.1) * MS as f64) as i64);
        let finding = single(&fail, "T006");
        assert_eq!(finding.severity, Severity::Fail, "{fps}");
        assert_eq!(finding.threshold, Some(2.0 * warn));
        let at_fail = desync(fps, |_| ((2.0 * warn - 0.1) * MS as f64) as i64);
        assert_eq!(single(&at_fail, "T006").severity, Severity::Warn, "{fps}");
    }
}

#[test]
fn t006_spec_thresholds_win() {
    let settings = settings("[checks.camera_action_desync]\nwarn_ms = 1.0\nfail_ms = 1.5\n");
    let out = run_with(settings, "T006", clean().build());
    assert_finding(
        single(&out, "T006"),
        Severity::Fail,
        Some(CAMERA),
        2.0,
        1e-9,
    );
}

#[test]
fn t006_warn_boundary_just_below_and_above_passes_then_warns() {
    let below = desync(10.0, |_| 10 * MS);
    assert!(findings(&below, "T006").is_empty());
    assert_clean(&below, "T006");
    let above = desync(10.0, |_| 10 * MS + 1);
    assert_eq!(single(&above, "T006").severity, Severity::Warn);
}

#[test]
fn t001_a_measured_camera_that_starts_late_is_not_dropping_frames() {
    // The camera's first 30% of frames never arrived (its driver started late); the rest are
    // all there. Judged over its own span it drops nothing, and the late start is info.
    let late = clean().camera_keep(|i| i >= 90).build();
    let out = run("T001", late);
    let all = findings(&out, "T001");
    assert_eq!(all.len(), 1, "{all:#?}");
    assert_eq!(all[0].severity, Severity::Info);
    assert!(
        all[0].message.contains("started late"),
        "{}",
        all[0].message
    );
    // With nominal timestamps the same camera is missing 30% of the episode's frames.
    let nominal = clean()
        .camera_keep(|i| i >= 90)
        .nominal_timestamps()
        .build();
    let out = run("T001", nominal);
    assert_eq!(single(&out, "T001").severity, Severity::Fail);
}
