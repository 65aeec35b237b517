//! I003 episode_step_flags, I004 reward_discount_inconsistent, I005 content_flag_mismatch: the
//! RLDS step semantics, on episodes carrying RLDS-named streams.

use roboqc_checks::Severity;
use roboqc_model::DeclaredShape;
use roboqc_testkit::EpisodeBuilder;

use crate::{assert_clean, assert_finding, clean, findings, run, run_with, settings, single};

const CAMERA: &str = "observation.images.wrist";

/// A clean 301-row episode with the RLDS step streams.
fn demo() -> EpisodeBuilder {
    clean().rlds_steps()
}

/// `n` values, `on` at `rows`, `off` elsewhere.
fn flags(n: usize, rows: &[usize], on: f64, off: f64) -> Vec<f64> {
    (0..n)
        .map(|i| if rows.contains(&i) { on } else { off })
        .collect()
}

fn declare(builder: &mut EpisodeBuilder, stream: &str, dtype: &str) {
    builder.declared.shapes.push(DeclaredShape {
        stream: stream.to_owned(),
        shape: Vec::new(),
        dtype: dtype.to_owned(),
        source: "features.json".to_owned(),
    });
}

// ---- I003 episode_step_flags -------------------------------------------------------------

#[test]
fn i003_clean_flags_and_episodes_without_flags_pass() {
    assert!(findings(&run("I003", demo().build()), "I003").is_empty());
    assert!(findings(&run("I003", clean().build()), "I003").is_empty());
    // A truncated (not terminated) episode: is_terminal never set is fine.
    let truncated = demo().table_series("is_terminal", vec![0.0; 301]).build();
    assert!(findings(&run("I003", truncated), "I003").is_empty());
}

#[test]
fn i003_missing_is_last_fails() {
    let out = run(
        "I003",
        demo().table_series("is_last", vec![0.0; 301]).build(),
    );
    let finding = single(&out, "I003");
    assert_finding(finding, Severity::Fail, Some("is_last"), 0.0, 0.0);
    assert!(
        finding.message.contains("is_last is never set"),
        "{}",
        finding.message
    );
    assert_eq!(finding.range.unwrap().start_frame, 300);
}

#[test]
fn i003_misplaced_is_first_reports_both_sides() {
    let out = run(
        "I003",
        demo()
            .table_series("is_first", flags(301, &[2], 1.0, 0.0))
            .build(),
    );
    let found = findings(&out, "I003");
    assert_eq!(found.len(), 2, "{found:#?}");
    assert!(
        found[0].message.contains("not set on step 0"),
        "{}",
        found[0].message
    );
    assert!(
        found[1].message.contains("set on step 2 of 301"),
        "{}",
        found[1].message
    );
    assert!(found.iter().all(|f| f.severity == Severity::Fail));
}

#[test]
fn i003_boundary_is_terminal_on_the_last_step_only() {
    // On the final step: fine; one step earlier: fails.
    let last = demo().table_series("is_terminal", flags(301, &[300], 1.0, 0.0));
    assert!(findings(&run("I003", last.build()), "I003").is_empty());
    let early = demo().table_series("is_terminal", flags(301, &[299], 1.0, 0.0));
    let out = run("I003", early.build());
    let finding = single(&out, "I003");
    assert_finding(finding, Severity::Fail, Some("is_terminal"), 1.0, 0.0);
    assert!(finding.message.contains("step 299"), "{}", finding.message);
}

// ---- I004 reward_discount_inconsistent ---------------------------------------------------

#[test]
fn i004_clean_demo_passes() {
    let mut builder = demo();
    declare(&mut builder, "reward", "float32");
    declare(&mut builder, "discount", "float32");
    assert!(findings(&run("I004", builder.build()), "I004").is_empty());
}

#[test]
fn i004_reward_that_does_not_fit_its_declared_dtype_fails() {
    let mut builder = demo().table_series("reward", flags(301, &[150], 0.5, 0.0));
    declare(&mut builder, "reward", "int32");
    let out = run("I004", builder.build());
    let finding = single(&out, "I004");
    assert_finding(finding, Severity::Fail, Some("reward"), 1.0, 0.0);
    assert!(
        finding.message.contains("declares reward as int32")
            && finding.message.contains("0.5 on step 150"),
        "{}",
        finding.message
    );
    // Integral rewards fit int32; 1.0 fits bool, 2.0 does not.
    let mut ok = demo();
    declare(&mut ok, "reward", "int32");
    assert!(findings(&run("I004", ok.build()), "I004").is_empty());
    let mut two = demo().table_series("reward", flags(301, &[300], 2.0, 0.0));
    declare(&mut two, "reward", "bool");
    assert_eq!(
        single(&run("I004", two.build()), "I004").severity,
        Severity::Fail
    );
}

#[test]
fn i004_boundary_discount_range() {
    let at = |value: f64| {
        run(
            "I004",
            demo()
                .table_series("discount", flags(301, &[300], 0.0, value))
                .build(),
        )
    };
    assert!(
        findings(&at(1.0), "I004").is_empty(),
        "1.0 is inside [0, 1]"
    );
    let above = at(1.01);
    let finding = single(&above, "I004");
    assert_finding(finding, Severity::Fail, Some("discount"), 1.01, 1e-12);
    assert_eq!(finding.threshold, Some(1.0));
    assert_eq!(single(&at(-0.1), "I004").threshold, Some(0.0));
}

#[test]
fn i004_terminal_step_with_discount_warns_and_is_configurable() {
    let builder = || demo().table_series("discount", vec![1.0; 301]);
    let out = run("I004", builder().build());
    let finding = single(&out, "I004");
    assert_finding(finding, Severity::Warn, Some("discount"), 1.0, 0.0);
    assert!(
        finding.message.contains("step 300 is terminal"),
        "{}",
        finding.message
    );
    let strict = settings("[checks.reward_discount_inconsistent]\nterminal_discount = \"fail\"\n");
    assert_eq!(
        single(&run_with(strict, "I004", builder().build()), "I004").severity,
        Severity::Fail
    );
    let off = settings("[checks.reward_discount_inconsistent]\nterminal_discount = \"off\"\n");
    assert!(findings(&run_with(off, "I004", builder().build()), "I004").is_empty());
    // Not terminal (truncated): a discount of 1 is right.
    let truncated = builder().table_series("is_terminal", vec![0.0; 301]);
    assert!(findings(&run("I004", truncated.build()), "I004").is_empty());
}

// ---- I005 content_flag_mismatch ----------------------------------------------------------

fn flagged(present: bool) -> EpisodeBuilder {
    let mut builder = clean();
    builder.declared.content.insert(
        CAMERA.to_owned(),
        (present, format!("episode_metadata/has_image_0 = {present}")),
    );
    builder
}

#[test]
fn i005_flags_that_match_the_content_pass() {
    // Real frames flagged present; a repeated placeholder flagged absent.
    let real = flagged(true).camera_frame_digests(|i| i as u32);
    assert!(findings(&run("I005", real.build()), "I005").is_empty());
    let placeholder = flagged(false).camera_frame_digests(|_| 7);
    assert!(findings(&run("I005", placeholder.build()), "I005").is_empty());
    // Video-backed frames cannot be compared without decoding: not judged.
    assert!(findings(&run("I005", flagged(false).build()), "I005").is_empty());
}

#[test]
fn i005_real_frames_behind_a_false_flag_warn() {
    let out = run(
        "I005",
        flagged(false).camera_frame_digests(|i| i as u32).build(),
    );
    let finding = single(&out, "I005");
    assert_finding(finding, Severity::Warn, Some(CAMERA), 301.0, 0.0);
    assert!(
        finding.message.contains("has_image_0 = false"),
        "{}",
        finding.message
    );
}

#[test]
fn i005_boundary_placeholder_distinct_frames() {
    // Two distinct frames: over the default of 1, within a configured 2.
    let two = || flagged(false).camera_frame_digests(|i| u32::from(i > 100));
    assert_eq!(single(&run("I005", two().build()), "I005").value, Some(2.0));
    let loose = settings("[checks.content_flag_mismatch]\nplaceholder_max_distinct = 2\n");
    assert!(findings(&run_with(loose, "I005", two().build()), "I005").is_empty());
}

#[test]
fn i005_placeholder_or_missing_content_behind_a_true_flag() {
    let out = run("I005", flagged(true).camera_frame_digests(|_| 7).build());
    let finding = single(&out, "I005");
    assert_eq!(finding.severity, Severity::Warn);
    assert!(
        finding.message.contains("looks like a placeholder"),
        "{}",
        finding.message
    );
    let mut missing = clean();
    missing.declared.content.insert(
        "observation/image_3".to_owned(),
        (true, "episode_metadata/has_image_3 = true".to_owned()),
    );
    let out = run("I005", missing.build());
    let finding = single(&out, "I005");
    assert_eq!(finding.severity, Severity::Fail);
    assert_eq!(finding.stream.as_deref(), Some("observation/image_3"));
}

#[test]
fn i005_language_flag() {
    let mut builder = clean();
    builder.meta.language_instruction = None;
    builder.declared.content.insert(
        "language_instruction".to_owned(),
        (true, "episode_metadata/has_language = true".to_owned()),
    );
    let out = run("I005", builder.clone().build());
    assert!(
        single(&out, "I005")
            .message
            .contains("no language instruction")
    );
    builder.meta.language_instruction = Some("pick the cube".to_owned());
    assert_clean(&run("I005", builder.build()), "I005");
}
