//! Integration tests of roboqc's checks: for every check a clean episode (no finding at warn or
//! above), the injected defect (the finding, with its code, severity, stream and value), and the
//! threshold boundary. Episodes come from `roboqc_testkit`, one defect each.

#![expect(
    clippy::float_cmp,
    reason = "thresholds and values are copied verbatim, so exact comparison is the point"
)]
#![expect(
    clippy::unwrap_used,
    clippy::missing_panics_doc,
    reason = "tests and their helpers panic on purpose"
)]
#![expect(
    clippy::doc_markdown,
    reason = "comments name checks and fields in prose"
)]

mod annotation;
mod integrity;
mod measured_time;
mod motion;
mod pixels;
mod rlds;
mod score;
mod spec;
mod timing;
mod values;

use std::path::Path;

use roboqc_checks::{
    CheckOutput, EpisodeSummary, Finding, Runner, Selection, Settings, Severity, Spec,
};
use roboqc_model::Episode;
use roboqc_testkit::EpisodeBuilder;

/// A runner with `settings` that runs only `code`.
pub fn runner_with(settings: Settings, code: &str) -> Runner {
    Runner::new(settings, Selection::new(&[code.to_owned()], &[]).unwrap())
}

/// Runs only `code` with the default settings.
pub fn run(code: &str, episode: Episode) -> CheckOutput {
    run_with(Settings::defaults(), code, episode)
}

/// Runs only `code` with `settings`.
pub fn run_with(settings: Settings, code: &str, mut episode: Episode) -> CheckOutput {
    runner_with(settings, code).check_episode(&mut episode).0
}

/// Settings from spec TOML text.
pub fn settings(toml: &str) -> Settings {
    let spec = Spec::from_toml(toml, Path::new("roboqc.toml")).unwrap();
    Settings::resolve(spec, Path::new("."), None, None).unwrap()
}

/// The findings of `code`.
pub fn findings<'a>(out: &'a CheckOutput, code: &str) -> Vec<&'a Finding> {
    out.findings.iter().filter(|f| f.code == code).collect()
}

/// Asserts that `code` reported nothing at warn or above.
#[track_caller]
pub fn assert_clean(out: &CheckOutput, code: &str) {
    let serious: Vec<&Finding> = findings(out, code)
        .into_iter()
        .filter(|f| f.severity >= Severity::Warn)
        .collect();
    assert!(serious.is_empty(), "{code} reported {serious:#?}");
}

/// The single finding of `code` (panics unless there is exactly one).
#[track_caller]
pub fn single<'a>(out: &'a CheckOutput, code: &str) -> &'a Finding {
    let found = findings(out, code);
    assert_eq!(
        found.len(),
        1,
        "expected one {code} finding, got {found:#?}"
    );
    found[0]
}

/// Asserts a finding's severity, stream and value (within `tolerance`).
#[track_caller]
pub fn assert_finding(
    finding: &Finding,
    severity: Severity,
    stream: Option<&str>,
    value: f64,
    tolerance: f64,
) {
    assert_eq!(finding.severity, severity, "{finding:#?}");
    assert_eq!(finding.stream.as_deref(), stream, "{finding:#?}");
    let measured = finding
        .value
        .unwrap_or_else(|| panic!("no value: {finding:#?}"));
    assert!(
        (measured - value).abs() <= tolerance,
        "value {measured}, expected {value} ± {tolerance}: {finding:#?}"
    );
}

/// The clean 10 s, 30 Hz episode every test starts from.
pub fn clean() -> EpisodeBuilder {
    EpisodeBuilder::clean(10.0, 30.0)
}

/// Runs `code` per episode, then the dataset-level checks, returning every output.
pub fn run_dataset(settings: Settings, code: &str, episodes: Vec<Episode>) -> Vec<CheckOutput> {
    let runner = runner_with(settings, code);
    let mut outputs = Vec::new();
    let mut summaries: Vec<Option<EpisodeSummary>> = Vec::new();
    for mut episode in episodes {
        let (out, summary) = runner.check_episode(&mut episode);
        outputs.push(out);
        summaries.push(Some(summary));
    }
    runner.finish(&summaries, &mut outputs);
    outputs
}

/// Every check on clean episodes of several lengths and rates: no finding at warn or above.
#[test]
fn clean_episodes_pass_every_check() {
    for (secs, fps) in [
        (10.0, 30.0),
        (10.0, 10.0),
        (10.0, 20.0),
        (20.0, 50.0),
        (5.0, 30.0),
    ] {
        for builder in [
            EpisodeBuilder::clean(secs, fps),
            EpisodeBuilder::clean(secs, fps).with_end_effector(),
            EpisodeBuilder::clean(secs, fps).lerobot_names(),
        ] {
            let runner = Runner::new(Settings::defaults(), Selection::new(&[], &[]).unwrap());
            let (out, _) = runner.check_episode(&mut builder.build());
            let serious: Vec<&Finding> = out
                .findings
                .iter()
                .filter(|f| f.severity >= Severity::Warn)
                .collect();
            assert!(serious.is_empty(), "{secs} s at {fps} Hz: {serious:#?}");
        }
    }
}
