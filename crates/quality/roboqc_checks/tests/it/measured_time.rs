//! T007 topic_rate, T008 frozen_timestamps, T009 out_of_order_receipt, T010 stamp_latency, and
//! T006 camera_action_desync telling a clock offset from desync: checks on measured (ROS-style)
//! timestamps with receipt times.

use roboqc_checks::Severity;
use roboqc_checks::score::Component;
use roboqc_testkit::{EpisodeBuilder, noise};

use crate::{assert_clean, assert_finding, clean, findings, run, run_with, settings, single};

const CAMERA: &str = "observation.images.wrist";
const MS: i64 = 1_000_000;
const SEC: i64 = 1_000_000_000;

/// The clean episode, received 2 ms after capture.
fn received() -> EpisodeBuilder {
    clean().receipt_latency(|_| 2 * MS)
}

// ---- T007 topic_rate ---------------------------------------------------------------------

#[test]
fn t007_clean_and_nominal_streams_pass() {
    let out = run("T007", clean().build());
    assert!(findings(&out, "T007").is_empty(), "{:#?}", out.findings);
    assert!((out.metrics["rate_hz.observation.state"] - 30.0).abs() < 1e-6);
    assert!(findings(&run("T007", clean().nominal_timestamps().build()), "T007").is_empty());
}

#[test]
fn t007_gaps_are_listed_with_their_times() {
    let out = run("T007", clean().lose_rows(100..106).build());
    let finding = single(&out, "T007");
    assert_eq!(finding.severity, Severity::Warn);
    assert_eq!(finding.stream.as_deref(), Some("observation.state"));
    assert!(
        finding
            .message
            .contains("1 gap longer than 1.5 periods, at 3.30 s (+233 ms)"),
        "{}",
        finding.message
    );
    assert_eq!(finding.range.unwrap().start_frame, 99);
}

#[test]
fn t007_boundary_against_the_configured_rate() {
    let at = |hz: f64| {
        run_with(
            settings(&format!("[rates]\naction = {hz:?}\n")),
            "T007",
            clean().build(),
        )
    };
    // 30 Hz measured: 31.5 expected is 4.8% off (pass), 31.6 is 5.1% (warn), 40 is 25% (fail).
    assert!(findings(&at(31.5), "T007").is_empty());
    let warn = at(31.6);
    let finding = single(&warn, "T007");
    assert_finding(
        finding,
        Severity::Warn,
        Some("observation.state"),
        30.0,
        1e-6,
    );
    assert_eq!(finding.threshold, Some(31.6));
    assert!(
        finding.message.contains("[rates] in roboqc.toml"),
        "{}",
        finding.message
    );
    assert_eq!(single(&at(40.0), "T007").severity, Severity::Fail);
    // Against its own median a stream warns at most, however far off (event-driven topics).
    let stalled = run("T007", clean().lose_rows(50..200).build());
    let finding = single(&stalled, "T007");
    assert_eq!(finding.severity, Severity::Warn);
    assert!(finding.value.unwrap() < 20.0, "{finding:#?}");
    let error = roboqc_checks::Settings::resolve(
        roboqc_checks::Spec::from_toml("[rates]\naction = 0.0\n", std::path::Path::new("x"))
            .unwrap(),
        std::path::Path::new("."),
        None,
        None,
    );
    assert!(error.is_err());
}

// ---- T008 frozen_timestamps --------------------------------------------------------------

#[test]
fn t008_advancing_stamps_pass_and_streams_without_receipt_are_left_to_t004() {
    assert!(findings(&run("T008", received().build()), "T008").is_empty());
    let no_receipt = clean().freeze_table_time(100..110).build();
    assert!(findings(&run("T008", no_receipt), "T008").is_empty());
}

#[test]
fn t008_frozen_header_stamps_while_receipt_advances_fail() {
    let out = run("T008", received().freeze_table_time(100..110).build());
    // State and action share one timeline: reported once.
    let finding = single(&out, "T008");
    assert_finding(
        finding,
        Severity::Fail,
        Some("observation.state"),
        10.0,
        0.0,
    );
    assert!(
        finding
            .message
            .contains("10 samples stamped 3.333 s while their receipt time advanced 300.0 ms"),
        "{}",
        finding.message
    );
}

#[test]
fn t008_boundary_duplicate_warns_three_fail() {
    let frozen = |rows: std::ops::Range<usize>| {
        let out = run("T008", received().freeze_table_time(rows).build());
        findings(&out, "T008")[0].severity
    };
    assert_eq!(frozen(100..102), Severity::Warn);
    assert_eq!(frozen(100..103), Severity::Fail);
}

// ---- T009 out_of_order_receipt -----------------------------------------------------------

fn swapped(pairs: usize) -> roboqc_checks::CheckOutput {
    let mut builder = received();
    if let Some(receipt) = &mut builder.table_receipt {
        for k in 0..pairs {
            receipt.swap(10 + 20 * k, 11 + 20 * k);
        }
    }
    run("T009", builder.build())
}

#[test]
fn t009_ordered_receipt_passes() {
    assert!(findings(&swapped(0), "T009").is_empty());
    assert!(findings(&run("T009", clean().build()), "T009").is_empty());
}

#[test]
fn t009_boundary_one_percent_of_samples() {
    // 301 samples: 3 backward steps are 0.997% (warn), 4 are 1.33% (fail).
    let three = swapped(3);
    let finding = findings(&three, "T009")[0];
    assert_finding(
        finding,
        Severity::Warn,
        Some("observation.state"),
        3.0 / 301.0,
        1e-12,
    );
    assert!(
        finding.message.contains("go backwards 3 times"),
        "{}",
        finding.message
    );
    assert_eq!(findings(&swapped(4), "T009")[0].severity, Severity::Fail);
}

// ---- T010 stamp_latency ------------------------------------------------------------------

fn latency(f: impl Fn(usize) -> i64) -> roboqc_checks::CheckOutput {
    run("T010", clean().receipt_latency(f).build())
}

#[test]
fn t010_low_latency_is_reported_as_info() {
    let out = latency(|_| 2 * MS);
    assert_clean(&out, "T010");
    let finding = findings(&out, "T010")[0];
    assert_eq!(finding.severity, Severity::Info);
    assert!(
        finding
            .message
            .contains("latency p50 2.0 ms, p95 2.0 ms, max 2.0 ms"),
        "{}",
        finding.message
    );
    assert!((out.metrics[&format!("latency_ms_p95.{CAMERA}")] - 2.0).abs() < 1e-9);
    assert!(
        findings(&run("T010", clean().build()), "T010").is_empty(),
        "no receipt: nothing to measure"
    );
}

#[test]
fn t010_boundary_on_p95() {
    let severity = |ms: i64| {
        let out = latency(move |_| ms * MS);
        findings(&out, "T010")[0].severity
    };
    assert_eq!(severity(50), Severity::Info);
    assert_eq!(severity(51), Severity::Warn);
    assert_eq!(severity(200), Severity::Warn);
    assert_eq!(severity(201), Severity::Fail);
}

#[test]
fn t010_constant_clock_offset_is_not_latency() {
    // Capture stamps 5 s behind the recorder's clock, within ±1 ms: two clocks.
    let out = latency(|i| 5 * SEC + (noise(i, 3) * MS as f64) as i64);
    let found = findings(&out, "T010");
    assert!(
        found.iter().all(|f| f.severity == Severity::Info),
        "{found:#?}"
    );
    assert!(
        found[0]
            .message
            .contains("receipt times are +5.000 s from the capture stamps")
            && found[0]
                .message
                .contains("latency cannot be judged across clocks"),
        "{}",
        found[0].message
    );
    assert!((out.metrics["clock_offset_secs.observation.state"] - 5.0).abs() < 1e-3);
    // The same size of delay, but varying by ±500 ms: real lag, fails.
    let jittery = latency(|i| 2 * SEC + (noise(i, 3) * 500.0 * MS as f64) as i64);
    assert_eq!(findings(&jittery, "T010")[0].severity, Severity::Fail);
    // Sim time stamped against wall time: an epoch-sized offset drifting by 1 ms per sample
    // (300 ms over the episode, beyond clock_spread_ms but a sliver of the offset).
    let sim = latency(|i| 1_778_233_424 * SEC + i as i64 * MS);
    let finding = findings(&sim, "T010")[0];
    assert_eq!(finding.severity, Severity::Info);
    assert!(
        finding.message.contains("one counts from 1970"),
        "{}",
        finding.message
    );
    let tight = settings("[checks.stamp_latency]\nclock_spread_fraction = 0.0\n");
    let judged = run_with(
        tight,
        "T010",
        clean().receipt_latency(|i| 3 * SEC + i as i64 * MS).build(),
    );
    assert_eq!(findings(&judged, "T010")[0].severity, Severity::Fail);
}

// ---- T006 camera_action_desync: clock offsets --------------------------------------------

#[test]
fn t006_consistent_offset_between_clocks_is_reported_as_such() {
    let out = run("T006", clean().camera_offsets(|_| 5 * SEC).build());
    let finding = single(&out, "T006");
    assert_finding(finding, Severity::Warn, Some(CAMERA), 5.0, 1e-9);
    assert!(
        finding.message.contains("differ by +5.000 s")
            && finding
                .message
                .contains("sync cannot be judged across hosts without clock alignment"),
        "{}",
        finding.message
    );
    assert!(out.unavailable.contains_key(&Component::Sync));
}

#[test]
fn t006_clock_offset_from_receipt_times() {
    // Both streams received 2 ms after capture by one recorder; the camera's host clock is 3 s
    // behind: told from the receipt times, whatever the stamps' overlap.
    let out = run(
        "T006",
        received()
            .camera_offsets(|i| -3 * SEC + 2 * MS + (noise(i, 5) * MS as f64) as i64)
            .build(),
    );
    let finding = single(&out, "T006");
    assert_eq!(finding.severity, Severity::Warn);
    assert!(
        finding.message.contains("differ by -3.00"),
        "{}",
        finding.message
    );
}

#[test]
fn t006_boundary_clock_offset_vs_desync() {
    // 0.9 s apart is below clock_offset_secs: judged (and failed) as desync, as before.
    let near = run("T006", clean().camera_offsets(|_| 900 * MS).build());
    let finding = single(&near, "T006");
    assert_eq!(finding.severity, Severity::Fail);
    assert!(!finding.message.contains("clocks"), "{}", finding.message);
    let far = run("T006", clean().camera_offsets(|_| 1100 * MS).build());
    assert!(single(&far, "T006").message.contains("differ by +1.100 s"));
    let strict = settings("[checks.camera_action_desync]\nclock_offset_secs = 2.0\n");
    let judged = run_with(
        strict,
        "T006",
        clean().camera_offsets(|_| 1100 * MS).build(),
    );
    assert_eq!(single(&judged, "T006").severity, Severity::Fail);
}
