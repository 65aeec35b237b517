//! I001 unreadable_episode, I002 metadata_mismatch.

use std::path::PathBuf;

use roboqc_checks::score::Component;
use roboqc_checks::{Runner, Selection, Settings, Severity};
use roboqc_model::{DeclaredShape, EpisodeReadError, ReadIssue, ReadIssueKind};

use crate::{assert_clean, clean, findings, run, single};

fn issue(kind: ReadIssueKind) -> ReadIssue {
    ReadIssue {
        kind,
        stream: Some("observation.images.wrist".to_owned()),
        path: Some(PathBuf::from("videos/wrist.mp4")),
        message: "moov atom not found".to_owned(),
        hint: "re-copy the video".to_owned(),
    }
}

#[test]
fn i001_clean_episode_has_no_finding() {
    let out = run("I001", clean().build());
    assert!(findings(&out, "I001").is_empty());
}

#[test]
fn i001_each_read_issue_fails() {
    let mut episode = clean().build();
    episode.read_issues.push(issue(ReadIssueKind::Corrupt));
    episode.read_issues.push(issue(ReadIssueKind::MissingFile));
    let out = run("I001", episode);
    let found = findings(&out, "I001");
    assert_eq!(found.len(), 2);
    for finding in found {
        assert_eq!(finding.severity, Severity::Fail);
        assert_eq!(finding.check, "unreadable_episode");
        assert_eq!(finding.stream.as_deref(), Some("observation.images.wrist"));
        assert_eq!(finding.hint, "re-copy the video");
    }
    assert!(
        out.findings[0].message.starts_with("corrupt: moov atom"),
        "{}",
        out.findings[0].message
    );
    assert!(
        out.findings[1].message.starts_with("missing file"),
        "{}",
        out.findings[1].message
    );
}

#[test]
fn i001_unreadable_episode_fails_and_leaves_every_component_out() {
    let error = EpisodeReadError {
        path: PathBuf::from("data/episode_000003.parquet"),
        stream: None,
        message: "truncated footer".to_owned(),
        hint: "re-copy the file".to_owned(),
    };
    let runner = Runner::new(Settings::defaults(), Selection::new(&[], &[]).unwrap());
    let out = runner.unreadable(&error);
    let finding = single(&out, "I001");
    assert_eq!(finding.severity, Severity::Fail);
    assert!(
        finding.message.contains("episode_000003.parquet"),
        "{}",
        finding.message
    );
    assert!(finding.message.contains("truncated footer"));
    assert!(out.components.is_empty());
    assert_eq!(out.unavailable.len(), Component::ALL.len());

    let ignoring = Runner::new(
        Settings::defaults(),
        Selection::new(&[], &["unreadable_episode".to_owned()]).unwrap(),
    );
    // An episode no check could read must never pass, whatever the selection.
    assert_eq!(
        single(&ignoring.unreadable(&error), "I001").severity,
        Severity::Fail
    );
}

#[test]
fn i002_clean_episode_with_true_declarations_has_no_finding() {
    let mut builder = clean();
    builder.declared.length = Some((301, "meta/episodes.jsonl".to_owned()));
    builder.declared.shapes.push(DeclaredShape {
        stream: "action".to_owned(),
        shape: vec![7],
        dtype: "float32".to_owned(),
        source: "meta/info.json".to_owned(),
    });
    let (mins, maxs) = column_extremes(&builder.state);
    builder.declared.ranges.insert(
        "observation.state".to_owned(),
        (mins, maxs, "meta/episodes_stats.jsonl".to_owned()),
    );
    builder
        .declared
        .video_fps
        .insert("observation.images.wrist".to_owned(), 30.0);
    let out = run("I002", builder.build());
    assert!(findings(&out, "I002").is_empty(), "{:#?}", out.findings);
}

fn column_extremes(rows: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let dims = rows[0].len();
    let mins = (0..dims)
        .map(|d| rows.iter().map(|r| r[d]).fold(f64::INFINITY, f64::min))
        .collect();
    let maxs = (0..dims)
        .map(|d| rows.iter().map(|r| r[d]).fold(f64::NEG_INFINITY, f64::max))
        .collect();
    (mins, maxs)
}

#[test]
fn i002_declared_length_mismatch_fails() {
    let mut builder = clean();
    builder.declared.length = Some((300, "meta/episodes.jsonl".to_owned()));
    let out = run("I002", builder.build());
    let finding = single(&out, "I002");
    crate::assert_finding(finding, Severity::Fail, Some("action"), 301.0, 0.0);
    assert_eq!(finding.threshold, Some(300.0));
    assert!(
        finding.message.contains("meta/episodes.jsonl"),
        "{}",
        finding.message
    );
}

#[test]
fn i002_declared_shape_mismatch_fails() {
    let mut builder = clean();
    builder.declared.shapes.push(DeclaredShape {
        stream: "action".to_owned(),
        shape: vec![8],
        dtype: "float32".to_owned(),
        source: "meta/info.json".to_owned(),
    });
    let out = run("I002", builder.build());
    let finding = single(&out, "I002");
    crate::assert_finding(finding, Severity::Fail, Some("action"), 7.0, 0.0);
    assert_eq!(finding.threshold, Some(8.0));
}

#[test]
fn i002_stale_ranges_warn_only_beyond_the_tolerance() {
    // range_tolerance is relative to the declared span (or |value|): 0.1%.
    let builder = clean();
    let (mins, maxs) = column_extremes(&builder.state);
    let stated = maxs[0];
    let span = maxs[0] - mins[0];
    let declare = |max0: f64| {
        let mut b = builder.clone();
        let mut maxs = maxs.clone();
        maxs[0] = max0;
        b.declared.ranges.insert(
            "observation.state".to_owned(),
            (mins.clone(), maxs, "meta/episodes_stats.jsonl".to_owned()),
        );
        run("I002", b.build())
    };
    let tolerance = 1e-3 * span.max(stated.abs());
    assert_clean(&declare(stated + 0.9 * tolerance), "I002");
    let out = declare(stated + 1.1 * tolerance);
    let finding = single(&out, "I002");
    crate::assert_finding(
        finding,
        Severity::Warn,
        Some("observation.state"),
        stated,
        1e-12,
    );
    assert!((finding.threshold.unwrap() - (stated + 1.1 * tolerance)).abs() < 1e-12);
    assert!(finding.message.contains("column 0"), "{}", finding.message);
}

#[test]
fn i002_video_fps_against_dataset_fps_and_frame_spacing() {
    // Declared 25 fps for a camera whose frames are 33.3 ms apart in a 30 fps dataset: two warnings.
    let mut builder = clean();
    builder
        .declared
        .video_fps
        .insert("observation.images.wrist".to_owned(), 25.0);
    let out = run("I002", builder.build());
    let found = findings(&out, "I002");
    assert_eq!(found.len(), 2, "{found:#?}");
    crate::assert_finding(
        found[0],
        Severity::Warn,
        Some("observation.images.wrist"),
        25.0,
        0.0,
    );
    assert_eq!(found[0].threshold, Some(30.0));
    crate::assert_finding(
        found[1],
        Severity::Warn,
        Some("observation.images.wrist"),
        30.0,
        1e-3,
    );
    assert_eq!(found[1].threshold, Some(25.0));

    // Within the 2% fps tolerance: nothing; just beyond it: both warn.
    let declare = |fps: f64| {
        let mut b = clean();
        b.declared
            .video_fps
            .insert("observation.images.wrist".to_owned(), fps);
        run("I002", b.build())
    };
    assert!(findings(&declare(30.0 * 1.019), "I002").is_empty());
    assert_eq!(findings(&declare(30.0 * 1.021), "I002").len(), 2);
}
