//! A001 missing_annotation.

use roboqc_checks::Severity;
use roboqc_checks::score::Component;

use crate::{clean, findings, run, run_with, settings, single};

#[test]
fn a001_clean_task_passes() {
    let out = run("A001", clean().build());
    assert!(findings(&out, "A001").is_empty());
    assert!(out.unavailable.contains_key(&Component::Success));
}

#[test]
fn a001_placeholder_task_warns() {
    for text in ["TODO", "  todo ", "", "N/A", "null"] {
        let mut builder = clean();
        builder.meta.task = Some(text.to_owned());
        let out = run("A001", builder.build());
        let finding = single(&out, "A001");
        assert_eq!(finding.severity, Severity::Warn, "{text:?}");
        assert!(
            finding.message.contains("task is a placeholder"),
            "{}",
            finding.message
        );
    }
    // Not a placeholder: a real task that happens to contain the word.
    let mut builder = clean();
    builder.meta.task = Some("todo: pick the cube".to_owned());
    assert!(findings(&run("A001", builder.build()), "A001").is_empty());
}

#[test]
fn a001_placeholder_instruction_warns() {
    let mut builder = clean();
    builder.meta.language_instruction = Some("TBD".to_owned());
    let out = run("A001", builder.build());
    assert!(
        single(&out, "A001")
            .message
            .contains("language instruction is a placeholder")
    );
}

#[test]
fn a001_missing_task_warns_or_fails_when_required() {
    let mut builder = clean();
    builder.meta.task = None;
    let out = run("A001", builder.clone().build());
    let finding = single(&out, "A001");
    assert_eq!(finding.severity, Severity::Warn);
    assert!(finding.message.contains("no task"), "{}", finding.message);
    let required = settings("[checks.missing_annotation]\ntask_required = true\n");
    let out = run_with(required.clone(), "A001", builder.clone().build());
    assert_eq!(single(&out, "A001").severity, Severity::Fail);
    // An instruction alone is enough.
    builder.meta.language_instruction = Some("pick up the red cube".to_owned());
    assert!(findings(&run_with(required, "A001", builder.build()), "A001").is_empty());
}

#[test]
fn a001_require_success() {
    let require = settings("[checks.missing_annotation]\nrequire_success = true\n");
    let out = run_with(require.clone(), "A001", clean().build());
    let finding = single(&out, "A001");
    assert_eq!(finding.severity, Severity::Fail);
    assert!(
        finding.message.contains("success label"),
        "{}",
        finding.message
    );
    for success in [true, false] {
        let mut builder = clean();
        builder.meta.success = Some(success);
        let out = run_with(require.clone(), "A001", builder.build());
        assert!(findings(&out, "A001").is_empty());
        assert_eq!(
            out.components[&Component::Success],
            if success { 1.0 } else { 0.0 }
        );
    }
}

#[test]
fn a001_custom_placeholders() {
    let custom = settings("[checks.missing_annotation]\nplaceholders = [\"pick the cube\"]\n");
    assert_eq!(
        single(&run_with(custom, "A001", clean().build()), "A001").severity,
        Severity::Warn
    );
}
