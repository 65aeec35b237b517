//! Snapshot tests of the report's three renderings (terminal table, Markdown, JSON) for one small
//! report built here: a passing, a warned, a failing and an unreadable episode, with hints,
//! frame ranges, measured values against thresholds, metrics and score components, and a fixed
//! run time so that the snapshots do not move. Review changes with `cargo insta review`.

#![expect(
    clippy::float_cmp,
    reason = "the report rounds its numbers, and the tests compare them exactly"
)]

use std::collections::BTreeMap;
use std::path::PathBuf;

use roboqc_findings::score::{Component, Weights};
use roboqc_findings::{CheckOutput, Finding, FrameRange, Severity, Verdict};
use roboqc_model::EpisodeEntry;
use roboqc_report::{
    DatasetInfo, EpisodeReport, Report, SCHEMA_VERSION, Summary, render_markdown, render_terminal,
};

/// A finding as a check writes it; the rest is filled in per case.
fn finding(code: &'static str, check: &'static str, severity: Severity, message: &str) -> Finding {
    Finding {
        code,
        check,
        severity,
        stream: None,
        value: None,
        threshold: None,
        unit: None,
        range: None,
        message: message.to_owned(),
        hint: String::new(),
        excerpt: None,
    }
}

/// Colour is one switch for the whole process: tests that render for a terminal hold this
/// lock while they set it and render.
fn colour(on: bool) -> std::sync::MutexGuard<'static, ()> {
    static COLOUR: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let guard = COLOUR
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    console::set_colors_enabled(on);
    guard
}

fn entry(index: u64) -> EpisodeEntry {
    EpisodeEntry {
        index,
        id: format!("episode_{index:06}"),
        task: None,
        declared_length: Some(300),
        file: PathBuf::from(format!("data/chunk-000/episode_{index:06}.parquet")),
    }
}

fn components(values: &[(Component, f64)]) -> BTreeMap<Component, f64> {
    values.iter().copied().collect()
}

fn metrics(values: &[(&str, f64)]) -> BTreeMap<String, f64> {
    values.iter().map(|(k, v)| ((*k).to_owned(), *v)).collect()
}

/// Scored by what every episode of this dataset lacks: no pixels decoded, no success labels.
fn left_out() -> BTreeMap<Component, String> {
    BTreeMap::from([
        (
            Component::Image,
            "no frames were decoded (--no-pixels)".to_owned(),
        ),
        (
            Component::Success,
            "the dataset stores no success label".to_owned(),
        ),
    ])
}

fn passing() -> CheckOutput {
    let nominal = Finding {
        stream: Some("observation.images.front".to_owned()),
        ..finding(
            "T006",
            "camera_action_desync",
            Severity::Info,
            "timestamps are nominal (frame_index / fps): synchronisation cannot be verified",
        )
    };
    CheckOutput {
        findings: vec![nominal],
        components: components(&[
            (Component::Sync, 1.0),
            (Component::Smoothness, 0.962),
            (Component::Duration, 1.0),
            (Component::ActionNormality, 0.9),
        ]),
        unavailable: left_out(),
        metrics: metrics(&[("idle_fraction", 0.04), ("max_jerk_m_per_s3", 3.25)]),
    }
}

fn warned() -> CheckOutput {
    let dropped = Finding {
        stream: Some("observation.images.wrist".to_owned()),
        value: Some(0.01),
        threshold: Some(0.005),
        unit: Some("ratio".to_owned()),
        range: Some(FrameRange {
            start_frame: 72,
            end_frame: 75,
            start_secs: 2.4,
            end_secs: 2.5,
        }),
        hint: "check the camera's USB bandwidth and the recorder's frame queue; re-record if the gap covers a grasp".to_owned(),
        ..finding(
            "T001",
            "dropped_frames",
            Severity::Warn,
            "3 of 300 frames missing (1.0%): the largest gap is 0.133 s at 2.40 s",
        )
    };
    let idle = Finding {
        stream: Some("action".to_owned()),
        value: Some(0.18),
        threshold: Some(0.3),
        unit: Some("ratio".to_owned()),
        ..finding(
            "M003",
            "idle_segments",
            Severity::Info,
            "the arm is idle for 18% of the episode (longest: 1.2 s at the start)",
        )
    };
    CheckOutput {
        findings: vec![dropped, idle],
        components: components(&[
            (Component::Sync, 0.81),
            (Component::Smoothness, 0.9),
            (Component::Duration, 0.75),
            (Component::ActionNormality, 1.0),
        ]),
        unavailable: left_out(),
        metrics: metrics(&[
            ("desync_ms_max.observation.images.wrist", 41.5),
            ("idle_fraction", 0.18),
        ]),
    }
}

fn failing() -> CheckOutput {
    let jerk = Finding {
        stream: Some("observation.state[3]".to_owned()),
        value: Some(812.4),
        threshold: Some(500.0),
        unit: Some("m/s^3".to_owned()),
        range: Some(FrameRange {
            start_frame: 140,
            end_frame: 152,
            start_secs: 4.667,
            end_secs: 5.067,
        }),
        hint: "a teleoperation glitch or a tracking loss: drop the episode or cut frames 140–152"
            .to_owned(),
        ..finding(
            "M001",
            "excessive_jerk",
            Severity::Fail,
            "jerk peaks at 812 m/s³ in frames 140–152 (fail above 500 m/s³)",
        )
    };
    // A `|` in a message: Markdown must escape it inside a table cell.
    let range = Finding {
        stream: Some("observation.state[4]".to_owned()),
        value: Some(1.92),
        threshold: Some(1.75),
        unit: Some("rad".to_owned()),
        range: Some(FrameRange {
            start_frame: 141,
            end_frame: 144,
            start_secs: 4.7,
            end_secs: 4.8,
        }),
        hint: "check the joint calibration".to_owned(),
        ..finding(
            "V002",
            "value_out_of_range",
            Severity::Warn,
            "wrist_roll.pos | elbow_flex.pos leave their URDF limits on 4 frames",
        )
    };
    CheckOutput {
        findings: vec![jerk, range],
        components: components(&[
            (Component::Sync, 1.0),
            (Component::Smoothness, 0.4),
            (Component::Duration, 1.0),
            (Component::ActionNormality, 0.95),
        ]),
        unavailable: left_out(),
        metrics: metrics(&[("max_jerk_m_per_s3", 812.4)]),
    }
}

/// What the runner reports for an episode that does not read.
fn unreadable() -> CheckOutput {
    let broken = Finding {
        hint: "the file is truncated or damaged; download or export it again".to_owned(),
        ..finding(
            "I001",
            "unreadable_episode",
            Severity::Fail,
            "cannot read the episode: data/chunk-000/episode_000003.parquet is not a parquet file (no PAR1 footer)",
        )
    };
    CheckOutput {
        findings: vec![broken],
        components: BTreeMap::new(),
        unavailable: Component::ALL
            .into_iter()
            .map(|c| (c, "the episode could not be read".to_owned()))
            .collect(),
        metrics: BTreeMap::new(),
    }
}

fn report() -> Report {
    let weights = Weights::default();
    let task = Some("pick the cube and place it in the bowl".to_owned());
    let outputs = [passing(), warned(), failing(), unreadable()];
    let mut episodes: Vec<EpisodeReport> = outputs
        .into_iter()
        .enumerate()
        .map(|(i, output)| EpisodeReport::new(&entry(i as u64), task.clone(), output, &weights))
        .collect();
    episodes[1].thumbnail = Some(PathBuf::from("thumbnails/episode_000001.png"));
    let summary = Summary::of(&episodes, 1, 1.2345);
    Report {
        schema_version: SCHEMA_VERSION,
        roboqc_version: "0.0.0-test".to_owned(),
        spec_hash: "3f9a1c2e".to_owned(),
        spec_path: Some(PathBuf::from("roboqc.toml")),
        dataset: DatasetInfo {
            path: PathBuf::from("/data/so101_pick_place"),
            format: "lerobot".to_owned(),
            format_version: "v2.1".to_owned(),
            episodes: 5,
        },
        episodes,
        summary,
    }
}

#[test]
fn the_report_is_what_the_snapshots_show() {
    // What the snapshots rely on, stated here so that a change to the scoring shows up as a
    // failed assertion rather than only as a different snapshot.
    let report = report();
    let verdicts: Vec<Verdict> = report.episodes.iter().map(|e| e.verdict).collect();
    assert_eq!(
        verdicts,
        [Verdict::Pass, Verdict::Warn, Verdict::Fail, Verdict::Fail]
    );
    assert!(report.episodes[2].score_capped);
    assert_eq!(report.episodes[2].score, Some(0.5));
    assert_eq!(report.episodes[3].score, None);
    assert_eq!(report.summary.unreadable, 1);
    assert_eq!(report.summary.elapsed_secs, 1.235);
    assert_eq!(report.worst_severity(), Some(Severity::Fail));
}

#[test]
fn terminal() {
    // Plain text whatever the terminal the tests run in: as with NO_COLOR or a pipe.
    let _colour = colour(false);
    insta::assert_snapshot!(render_terminal(&report(), 100));
}

#[test]
fn terminal_narrow() {
    let _colour = colour(false);
    insta::assert_snapshot!(render_terminal(&report(), 60));
}

#[test]
fn markdown() {
    insta::assert_snapshot!(render_markdown(&report()));
}

#[test]
fn json() {
    let text = report().to_json();
    // Valid JSON, and the report's own value.
    let parsed: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(parsed, serde_json::to_value(report()).unwrap());
    insta::assert_snapshot!(text);
}

/// Six episodes copied without their videos, one of which also has its own glitch: the
/// missing video is one shared line, the glitch stays on its episode.
fn shared_report() -> Report {
    let weights = Weights::default();
    let episodes: Vec<EpisodeReport> = (0..6u64)
        .map(|i| {
            let mut findings = vec![Finding {
                stream: Some("observation.images.cam_high".to_owned()),
                hint: "the dataset was copied without this video: download it again".to_owned(),
                ..finding(
                    "I001",
                    "unreadable_episode",
                    Severity::Fail,
                    &format!(
                        "missing file: video for camera observation.images.cam_high is missing: /data/videos/episode_{i:06}.mp4"
                    ),
                )
            }];
            if i == 4 {
                findings.push(Finding {
                    stream: Some("observation.state[25]".to_owned()),
                    range: Some(FrameRange {
                        start_frame: 124,
                        end_frame: 132,
                        start_secs: 4.133,
                        end_secs: 4.4,
                    }),
                    hint: "trim this window or discard the episode".to_owned(),
                    ..finding(
                        "M001",
                        "excessive_jerk",
                        Severity::Warn,
                        "1 teleop glitch window (4.13–4.40 s)",
                    )
                });
            }
            let output = CheckOutput {
                findings,
                components: components(&[(Component::Smoothness, 0.9)]),
                unavailable: BTreeMap::new(),
                metrics: BTreeMap::new(),
            };
            EpisodeReport::new(&entry(i), None, output, &weights)
        })
        .collect();
    let summary = Summary::of(&episodes, 0, 0.5);
    Report {
        schema_version: SCHEMA_VERSION,
        roboqc_version: "0.0.0-test".to_owned(),
        spec_hash: "3f9a1c2e".to_owned(),
        spec_path: None,
        dataset: DatasetInfo {
            path: PathBuf::from("/data/g1"),
            format: "lerobot".to_owned(),
            format_version: "v2.1".to_owned(),
            episodes: 6,
        },
        episodes,
        summary,
    }
}

#[test]
fn a_finding_most_episodes_share_is_one_line() {
    let report = shared_report();
    let groups = &report.summary.shared_findings;
    assert_eq!(groups.len(), 1);
    assert_eq!(groups[0].episodes, 6);
    assert_eq!(
        groups[0].message,
        "missing file: video for camera observation.images.cam_high is missing"
    );
    // The glitch is the next thing to do, not the shared failure again.
    assert_eq!(
        report.summary.next_action.as_ref().map(|a| a.code.as_str()),
        Some("M001")
    );
    let _colour = colour(false);
    let text = render_terminal(&report, 100);
    assert_eq!(text.matches("video for camera").count(), 1, "{text}");
    assert!(text.lines().all(|line| !line.ends_with(' ')), "{text}");
    insta::assert_snapshot!("terminal_shared", text);
    insta::assert_snapshot!("markdown_shared", render_markdown(&report));
    // JSON keeps every finding and adds the group.
    let json: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
    assert_eq!(
        json["summary"]["shared_findings"][0]["episode_ids"][5],
        "episode_000005"
    );
    assert_eq!(json["episodes"][3]["findings"][0]["code"], "I001");
}

#[test]
fn lines_fit_the_width_with_colour_on() {
    let _colour = colour(true);
    for width in [60u16, 80, 120] {
        let text = render_terminal(&report(), width);
        for line in text.lines() {
            assert!(
                console::measure_text_width(line) <= usize::from(width),
                "{width}: {line}"
            );
            assert!(!line.ends_with(' '), "{line:?}");
        }
    }
}

#[test]
fn html() {
    let mut report = report();
    // The pipeline's excerpt of the jerk finding: a spike inside the flagged window.
    let times: Vec<f64> = (130..165).map(|row| f64::from(row) / 30.0).collect();
    let values: Vec<f64> = (130..165)
        .map(|row| if (140..=152).contains(&row) { 0.9 } else { 0.3 })
        .collect();
    report.episodes[2].findings[0].excerpt = Some(roboqc_report::Excerpt {
        stream: "observation.state".to_owned(),
        times_secs: times,
        columns: vec![roboqc_report::ExcerptColumn {
            name: "observation.state[3] (wrist_flex)".to_owned(),
            values,
        }],
    });
    let thumbnails = BTreeMap::from([("episode_000001".to_owned(), b"\x89PNG fake".to_vec())]);
    let html = roboqc_report::render_html(&report, &thumbnails);
    assert!(html.starts_with("<!DOCTYPE html>") && html.ends_with("</html>\n"));
    assert_eq!(html.matches("<svg").count(), 1);
    assert!(
        html.contains("data:image/png;base64,iVBORyBmYWtl"),
        "the PNG, base64"
    );
    // Every finding, with its hint.
    for episode in &report.episodes {
        for finding in &episode.findings {
            let message = finding.message.replace('"', "&quot;");
            assert!(html.contains(&message), "{message}");
        }
    }
    assert!(
        !html.contains("http://") || html.matches("http://").count() == 1,
        "no fetches"
    );
    insta::assert_snapshot!(html);
}
