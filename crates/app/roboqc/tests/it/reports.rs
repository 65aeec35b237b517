//! What a new user sees: every output format as a snapshot with its exit code, `-o` taking the
//! format from the extension, findings most episodes share listed once, `--no-media`, Hugging
//! Face ids resolved from a cache layout built here (no network), and the HTML report opened in
//! headless Chromium without console errors.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command as Process;

use serde_json::Value;

use crate::{Run, copy_dir, roboqc, roboqc_cmd, sample};

/// `check` on the sample's episodes 0–4 in one format: stdout and the exit code. Run from the
/// workspace with the sample's relative path, 100 columns wide, so that neither the checkout's
/// location nor the terminal moves the snapshot.
fn snapshot_of(format: &str) -> String {
    let output = roboqc_cmd()
        .current_dir(crate::workspace())
        .env("COLUMNS", "100")
        .args([
            "check",
            "examples/sample_lerobot",
            "--episodes",
            "0-4",
            "--no-progress",
            "--format",
            format,
            "--no-db",
        ])
        .output()
        .unwrap();
    format!(
        "exit code: {:?}\n{}",
        output.status.code(),
        String::from_utf8(output.stdout).unwrap()
    )
}

/// The parts of a report that change from run to run or machine to machine.
fn filters() -> Vec<(&'static str, &'static str)> {
    vec![
        (r"— \d+\.\d+ s", "— [time] s"),
        (r"· \d+\.\d+ s</p>", "· [time] s</p>"),
        (
            r#""elapsed_secs": [0-9.e-]+"#,
            r#""elapsed_secs": "[time]""#,
        ),
        (
            r"data:image/png;base64,[A-Za-z0-9+/=]+",
            "data:image/png;base64,[png]",
        ),
        (r"roboqc \d+\.\d+\.\d+[^<\n·]*", "roboqc [version]"),
        (
            r#""roboqc_version": "[^"]+""#,
            r#""roboqc_version": "[version]""#,
        ),
    ]
}

#[test]
fn every_format_with_its_exit_code() {
    insta::with_settings!({filters => filters()}, {
        insta::assert_snapshot!("table", snapshot_of("table"));
        insta::assert_snapshot!("markdown", snapshot_of("markdown"));
        insta::assert_snapshot!("json", snapshot_of("json"));
        insta::assert_snapshot!("html", snapshot_of("html"));
    });
}

#[test]
fn output_takes_the_format_from_the_extension() {
    let dir = tempfile::tempdir().unwrap();
    let path = sample();
    let check = |file: &Path| {
        let run = roboqc([
            OsStr::new("check"),
            path.as_os_str(),
            OsStr::new("--episodes"),
            OsStr::new("0-2"),
            OsStr::new("--no-progress"),
            OsStr::new("--no-db"),
            OsStr::new("-o"),
            file.as_os_str(),
        ])
        .expect_code(1);
        assert!(run.stdout.is_empty(), "{}", run.stdout);
        assert!(!run.stderr.contains("warning"), "{}", run.stderr);
        std::fs::read_to_string(file).unwrap()
    };
    let json = check(&dir.path().join("a/qc.json"));
    assert!(serde_json::from_str::<Value>(&json).is_ok());
    assert!(check(&dir.path().join("b/report.md")).starts_with("## roboqc: `"));
    let html = check(&dir.path().join("c/report.html"));
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(
        html.contains("data:image/png;base64,"),
        "thumbnails embedded"
    );
    // No thumbnails folder unless asked for, neither beside the report nor in the cwd.
    for folder in ["a", "b", "c"] {
        let entries: Vec<_> = std::fs::read_dir(dir.path().join(folder))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(entries.len(), 1, "{folder}: {entries:?}");
    }
    // `-o -` is stdout.
    let run = roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--episodes"),
        OsStr::new("0"),
        OsStr::new("--no-db"),
        OsStr::new("--format"),
        OsStr::new("json"),
        OsStr::new("-o"),
        OsStr::new("-"),
    ])
    .expect_code(0);
    assert_eq!(run.json()["summary"]["checked"], 1);
}

/// The sample, copied without its videos: every episode has the same missing-video failure.
fn sample_without_videos() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().join("ds");
    copy_dir(&sample(), &root);
    std::fs::remove_dir_all(root.join("videos")).unwrap();
    dir
}

#[test]
fn a_finding_every_episode_shares_is_one_line_and_no_media_drops_it() {
    let copy = sample_without_videos();
    let root = copy.path().join("ds");
    let run = roboqc([
        OsStr::new("check"),
        root.as_os_str(),
        OsStr::new("--no-db"),
        OsStr::new("--no-progress"),
    ])
    .expect_code(1);
    let text = &run.stdout;
    assert!(text.contains("ON MOST EPISODES"), "{text}");
    let lead = text
        .lines()
        .find(|l| l.contains("of 12 episodes: I001 unreadable_episode"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(lead.contains("FAIL"), "{lead}");
    // The sample's own defects are still listed, each with its hint.
    for id in ["episode_000001", "episode_000004", "episode_000009"] {
        assert!(text.contains(id), "{id}: {text}");
    }
    assert!(text.contains("→ "), "{text}");
    assert!(text.lines().all(|l| !l.ends_with(' ')), "trailing spaces");

    let json = crate::check_json(&root, &["--no-db"], 1);
    let groups = json["summary"]["shared_findings"].as_array().unwrap();
    let missing = groups.iter().find(|g| g["code"] == "I001").unwrap();
    assert_eq!(missing["episodes"], 12);
    assert_eq!(missing["episode_ids"].as_array().unwrap().len(), 12);
    // Every finding is still on its episode.
    assert!(json["episodes"].as_array().unwrap().iter().all(|e| {
        e["findings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|f| f["code"] == "I001")
    }));

    // --no-media: no video finding at all, every numeric defect still found.
    let json = crate::check_json(&root, &["--no-db", "--no-media"], 1);
    let findings: Vec<&Value> = json["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|e| e["findings"].as_array().unwrap())
        .collect();
    assert!(
        findings.iter().all(|f| f["code"] != "I001"
            && !f["stream"]
                .as_str()
                .is_some_and(|s| s.starts_with("observation.images"))),
        "{findings:?}"
    );
    for (episode, code) in [(1, "V001"), (4, "M001"), (7, "M004"), (9, "V002")] {
        let codes: Vec<&str> = json["episodes"][episode]["findings"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|f| f["code"].as_str())
            .collect();
        assert!(codes.contains(&code), "episode {episode}: {codes:?}");
    }
}

/// A Hugging Face cache folder under `home` holding a link to the sample as `acme/tiny`.
fn hub_layout(home: &Path, lerobot: bool) -> PathBuf {
    if lerobot {
        let dir = home.join("lerobot/acme");
        std::fs::create_dir_all(&dir).unwrap();
        std::os::unix::fs::symlink(sample(), dir.join("tiny")).unwrap();
        return home.join("lerobot/acme/tiny");
    }
    let repo = home.join("hub/datasets--acme--tiny");
    std::fs::create_dir_all(repo.join("snapshots")).unwrap();
    std::fs::create_dir_all(repo.join("refs")).unwrap();
    std::fs::write(repo.join("refs/main"), "0123abcd\n").unwrap();
    std::os::unix::fs::symlink(sample(), repo.join("snapshots/0123abcd")).unwrap();
    repo.join("snapshots/0123abcd")
}

fn check_id(hf_home: &Path) -> Run {
    let output = roboqc_cmd()
        .env("HF_HOME", hf_home)
        .env_remove("HF_LEROBOT_HOME")
        .env_remove("HF_HUB_CACHE")
        .args([
            "check",
            "acme/tiny",
            "--episodes",
            "0",
            "--no-db",
            "--no-progress",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    Run {
        code: output.status.code(),
        stdout: String::from_utf8(output.stdout).unwrap(),
        stderr: String::from_utf8(output.stderr).unwrap(),
    }
}

#[test]
fn a_hugging_face_id_is_found_in_either_cache() {
    for lerobot in [true, false] {
        let home = tempfile::tempdir().unwrap();
        let place = hub_layout(home.path(), lerobot);
        let run = check_id(home.path()).expect_code(0);
        assert!(
            run.stderr.contains(&place.display().to_string()),
            "says where it found it: {}",
            run.stderr
        );
        assert_eq!(run.json()["summary"]["checked"], 1);
    }
    let empty = tempfile::tempdir().unwrap();
    let run = check_id(empty.path()).expect_code(2);
    assert!(run.stderr.contains("looked in"), "{}", run.stderr);
    assert!(
        run.stderr
            .contains(&empty.path().join("lerobot/acme/tiny").display().to_string()),
        "{}",
        run.stderr
    );
    assert!(run.stderr.contains("hint: "), "{}", run.stderr);
}

/// Opens `file` in headless Chromium; returns the rendered DOM and the console lines.
fn open_in_chromium(file: &Path) -> (String, Vec<String>) {
    let profile = tempfile::tempdir().unwrap();
    let output = Process::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--enable-logging=stderr",
            "--v=0",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("file://{}", file.display()))
        .output()
        .unwrap_or_else(|error| {
            panic!("cannot run chromium ({error}): install it with scripts/install-deps.sh --tests")
        });
    assert!(output.status.success(), "chromium failed: {output:?}");
    let log = String::from_utf8_lossy(&output.stderr);
    let console = log
        .lines()
        .filter(|l| l.contains("CONSOLE"))
        .map(str::to_owned)
        .collect();
    (
        String::from_utf8_lossy(&output.stdout).into_owned(),
        console,
    )
}

/// The HTML report of `path` opens in headless Chromium with no console message and shows
/// every finding of the JSON report of the same run options.
pub fn assert_html_report_renders(path: &Path, extra: &[&str]) -> usize {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("report.html");
    let mut run_args: Vec<&OsStr> = vec![
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--no-db"),
        OsStr::new("--no-progress"),
        OsStr::new("-o"),
        file.as_os_str(),
    ];
    run_args.extend(extra.iter().map(OsStr::new));
    let run = roboqc(run_args);
    assert!(matches!(run.code, Some(0 | 1)), "{run:?}");
    let (dom, console) = open_in_chromium(&file);
    assert!(console.is_empty(), "console messages: {console:#?}");
    assert!(dom.contains("<table class=\"sortable\">"), "{dom:.2000}");
    let mut json_args = vec!["--no-db"];
    json_args.extend(extra);
    let report = crate::check_json(path, &json_args, run.code.unwrap());
    let mut shown = 0;
    for episode in report["episodes"].as_array().unwrap() {
        for finding in episode["findings"].as_array().unwrap() {
            let message = finding["message"].as_str().unwrap();
            // As Chromium serialises a text node.
            let escaped = message
                .replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;");
            assert!(
                dom.contains(&escaped),
                "{} {}: {message}",
                episode["id"],
                finding["code"]
            );
            shown += 1;
        }
    }
    assert!(shown > 0, "no findings to look for");
    std::fs::metadata(&file).unwrap().len() as usize
}

#[test]
fn the_html_report_opens_in_chromium_with_every_finding() {
    let size = assert_html_report_renders(&sample(), &[]);
    assert!(size > 10_000, "{size}");
}

/// The score cells' sort keys of the episode table, in the order the DOM has them.
fn score_keys(dom: &str) -> Vec<f64> {
    dom.split("<tr>")
        .skip(2)
        .filter_map(|row| {
            let cell = row.split("<td class=\"num\" data-v=\"").nth(1)?;
            cell.split('"').next()?.parse().ok()
        })
        .collect()
}

#[test]
fn clicking_a_column_sorts_the_episode_table() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("report.html");
    let path = sample();
    roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--no-db"),
        OsStr::new("--no-media"),
        OsStr::new("-o"),
        file.as_os_str(),
    ])
    .expect_code(1);
    let html = std::fs::read_to_string(&file).unwrap();
    let (dom, _) = open_in_chromium(&file);
    let before = score_keys(&dom);
    assert_eq!(before.len(), 12, "{dom:.3000}");
    // The page's own script, then one click on the score column, as a reader would.
    let clicked = html.replace(
        "</body>",
        "<script>document.querySelectorAll('table.sortable th')[2].click();</script>\n</body>",
    );
    std::fs::write(&file, clicked).unwrap();
    let (dom, console) = open_in_chromium(&file);
    assert!(console.is_empty(), "{console:#?}");
    let after = score_keys(&dom);
    let mut sorted = before.clone();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(after, sorted);
    assert_ne!(
        after, before,
        "the sample's scores are not already in order"
    );
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs it then)"]
fn g1_leads_with_one_line_for_the_missing_videos() {
    let Some(root) = std::env::var_os("ROBOQC_REAL_DATA_DIR") else {
        panic!("set ROBOQC_REAL_DATA_DIR to the folder holding g1_lerobot_v21");
    };
    let g1 = Path::new(&root).join("g1_lerobot_v21");
    let output = roboqc_cmd()
        .env("COLUMNS", "100")
        .args([OsStr::new("check"), g1.as_os_str(), OsStr::new("--no-db")])
        .args(["--no-progress"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(1));
    let text = String::from_utf8(output.stdout).unwrap();
    let first_screen: Vec<&str> = text.lines().take(50).collect();
    let screen = first_screen.join("\n");
    assert!(
        screen.contains("97 of 100 episodes: I001 unreadable_episode"),
        "{screen}"
    );
    assert_eq!(screen.matches("video for camera").count(), 1, "{screen}");
    // The 7 warnings: 6 teleop glitches and one short episode.
    for id in [
        "episode_000015",
        "episode_000016",
        "episode_000029",
        "episode_000036",
        "episode_000081",
        "episode_000082",
        "episode_000089",
    ] {
        assert!(
            screen.contains(id),
            "{id} not on the first screen:\n{screen}"
        );
    }
    let json = crate::check_json(&g1, &["--no-db", "--no-media"], 0);
    assert_eq!(json["summary"]["warn"], 7, "{}", json["summary"]);
    assert_eq!(json["summary"]["fail"], 0, "{}", json["summary"]);
    let size = assert_html_report_renders(&g1, &[]);
    eprintln!("g1 HTML report: {} KB", size / 1024);
}
