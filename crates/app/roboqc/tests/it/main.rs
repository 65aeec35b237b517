//! Integration tests of the `roboqc` binary: exit codes, the JSON / Markdown / table reports,
//! the check options, the describing commands, and opt-in real data.
//!
//! Every dataset used here was written outside roboqc: the LeRobot and HDF5 reader fixtures
//! (pyarrow/ffmpeg and h5py), the committed `examples/sample_lerobot` (its `DEFECTS.md` says
//! what was injected where), and `ROBOQC_REAL_DATA_DIR` when set.
#![expect(
    clippy::unwrap_used,
    reason = "a test should stop at the first surprise, with the value in the message"
)]

mod check_options;
mod database;
mod describe;
mod dynamic_libraries;
mod exit_codes;
mod json_report;
mod read_only;
mod real_data;
mod reports;
mod stored_pixels;
mod watch;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use assert_cmd::Command;
use serde_json::Value;

/// The workspace root.
fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../..")
}

/// A dataset among the LeRobot reader's fixtures (`v21`, `v30`, `v21_broken`, `legacy_v1`).
fn lerobot_fixture(name: &str) -> PathBuf {
    workspace()
        .join("crates/formats/roboqc_lerobot/tests/fixtures")
        .join(name)
}

/// A file among the HDF5 reader's fixtures (or the folder itself for `""`).
fn hdf5_fixture(name: &str) -> PathBuf {
    workspace()
        .join("crates/formats/roboqc_hdf5/tests/fixtures")
        .join(name)
}

/// The bundled 12-episode sample with one injected defect in each of episodes 1–10.
fn sample() -> PathBuf {
    workspace().join("examples/sample_lerobot")
}

/// A working directory with no `roboqc.toml`, so the spec is never picked up from the
/// current folder by accident.
fn empty_cwd() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("roboqc-it-empty-cwd");
    std::fs::create_dir_all(&dir).unwrap();
    assert!(
        !dir.join("roboqc.toml").exists(),
        "{} must not hold a roboqc.toml",
        dir.display()
    );
    dir
}

/// What one run of the binary gave.
#[derive(Debug)]
struct Run {
    /// The exit code (`None` when killed by a signal, e.g. a panic that aborts).
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

impl Run {
    /// Fails the test, with both outputs, unless the exit code is `code`.
    #[track_caller]
    fn expect_code(self, code: i32) -> Self {
        assert_eq!(
            self.code,
            Some(code),
            "expected exit code {code}\n--- stdout:\n{}\n--- stderr:\n{}",
            self.stdout,
            self.stderr
        );
        self
    }

    /// The stdout parsed as JSON.
    #[track_caller]
    fn json(&self) -> Value {
        serde_json::from_str(&self.stdout).unwrap_or_else(|error| {
            panic!(
                "stdout is not JSON ({error}):\n{}\n--- stderr:\n{}",
                self.stdout, self.stderr
            )
        })
    }
}

/// Held by the tests that time the watcher or kill a run midway, so that they do not compete
/// with each other for the two cores (the watcher's latency budget is asserted).
fn exclusive() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Copies a folder tree (the datasets are small).
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// One quality database for this test process, so that tests never write the user's own.
fn test_db() -> PathBuf {
    static DB: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    DB.get_or_init(|| tempfile::tempdir().unwrap())
        .path()
        .join("roboqc.db")
}

/// The binary, run from [`empty_cwd`] with `$ROBOQC_SPEC` unset and colour off.
fn roboqc_cmd() -> Command {
    let mut command = Command::cargo_bin("roboqc").unwrap();
    command
        .current_dir(empty_cwd())
        .env_remove("ROBOQC_SPEC")
        .env("ROBOQC_DB", test_db())
        .env("NO_COLOR", "1")
        .timeout(Duration::from_mins(5));
    command
}

/// Runs the binary with `args`.
fn roboqc<I, S>(args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let output = roboqc_cmd().args(args).output().unwrap();
    Run {
        code: output.status.code(),
        stdout: String::from_utf8(output.stdout).unwrap(),
        stderr: String::from_utf8(output.stderr).unwrap(),
    }
}

/// `roboqc check PATH --format json --no-progress EXTRA…`, expecting exit code `code`; the
/// parsed report.
#[track_caller]
fn check_json(path: &Path, extra: &[&str], code: i32) -> Value {
    let mut args: Vec<&OsStr> = vec![
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--format"),
        OsStr::new("json"),
        OsStr::new("--no-progress"),
    ];
    args.extend(extra.iter().map(OsStr::new));
    roboqc(args).expect_code(code).json()
}

/// The report's episode with index `index`.
#[track_caller]
fn episode(report: &Value, index: u64) -> &Value {
    report["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["episode"] == index)
        .unwrap_or_else(|| panic!("episode {index} is not in the report"))
}

/// An episode's findings at `severity` (`info`, `warn`, `fail`) as `(check, stream)`.
fn findings_at<'a>(episode: &'a Value, severity: &str) -> Vec<(&'a str, Option<&'a str>)> {
    episode["findings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["severity"] == severity)
        .map(|f| (f["check"].as_str().unwrap(), f["stream"].as_str()))
        .collect()
}

/// An episode's findings at warn or fail, as check names.
fn flagged_checks(episode: &Value) -> Vec<&str> {
    let mut names: Vec<&str> = ["warn", "fail"]
        .iter()
        .flat_map(|s| findings_at(episode, s))
        .map(|(check, _)| check)
        .collect();
    names.sort_unstable();
    names.dedup();
    names
}

/// The episode indices in a report, in order.
fn episode_indices(report: &Value) -> Vec<u64> {
    report["episodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["episode"].as_u64().unwrap())
        .collect()
}

/// The `P` findings of a report's episode as `(severity, check, stream)`, sorted.
pub(crate) fn pixel_findings(episode: &Value) -> Vec<(String, String, String)> {
    let text = |finding: &Value, key: &str| finding[key].as_str().unwrap_or_default().to_owned();
    let mut found: Vec<(String, String, String)> = episode["findings"]
        .as_array()
        .unwrap()
        .iter()
        // Info findings (a camera not judged, with the reason) are asserted on their own.
        .filter(|finding| {
            text(finding, "code").starts_with('P') && text(finding, "severity") != "info"
        })
        .map(|finding| {
            (
                text(finding, "severity"),
                text(finding, "check"),
                text(finding, "stream"),
            )
        })
        .collect();
    found.sort();
    found
}
