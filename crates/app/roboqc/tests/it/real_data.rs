//! Opt-in tests on real datasets: set `ROBOQC_REAL_DATA_DIR` to a folder laid out like
//! `shared/data/real` (its README lists the facts asserted here).

use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::{Run, episode, pixel_findings, roboqc};

/// The folder of real datasets. These tests are `#[ignore]`d unless it is set (`scripts/test.sh`
/// runs them with `--include-ignored` when it is), so reaching here without it is a mistake.
fn real_dir() -> PathBuf {
    match std::env::var_os("ROBOQC_REAL_DATA_DIR").filter(|v| !v.is_empty()) {
        Some(dir) => PathBuf::from(dir),
        None => panic!("set ROBOQC_REAL_DATA_DIR to a folder of real datasets to run this test"),
    }
}

/// Every dataset under `dir`: LeRobot roots (a `meta/info.json`, or the legacy
/// `meta_data/info.json`) and HDF5 files, sorted.
fn datasets(dir: &Path, found: &mut Vec<PathBuf>) {
    if dir.join("meta/info.json").is_file() || dir.join("meta_data/info.json").is_file() {
        found.push(dir.to_path_buf());
        return;
    }
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            datasets(&path, found);
        } else if path.extension().is_some_and(|e| e == "hdf5" || e == "h5") {
            found.push(path);
        }
    }
}

fn check(path: &Path) -> Run {
    roboqc([
        OsStr::new("check"),
        path.as_os_str(),
        OsStr::new("--format"),
        OsStr::new("json"),
        OsStr::new("--no-progress"),
    ])
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs these when it is set)"]
fn every_real_dataset_runs_with_exit_0_or_1() {
    let dir = real_dir();
    let mut found = Vec::new();
    datasets(&dir, &mut found);
    let lerobot = found.iter().filter(|p| p.is_dir()).count();
    let hdf5 = found.len() - lerobot;
    assert!(
        lerobot >= 6 && hdf5 >= 9,
        "{lerobot} LeRobot and {hdf5} HDF5 datasets found in {}",
        dir.display()
    );
    for path in &found {
        let run = check(path);
        assert!(
            !run.stderr.contains("panicked"),
            "{}: {}",
            path.display(),
            run.stderr
        );
        if path.join("meta_data/info.json").is_file() {
            // LeRobot before v2 (pusht, umi_cup_in_the_wild): refused with a conversion hint.
            let run = run.expect_code(2);
            assert!(
                run.stderr.contains("unsupported LeRobot dataset version"),
                "{}: {}",
                path.display(),
                run.stderr
            );
            assert!(run.stderr.contains("hint:"), "{}", run.stderr);
            continue;
        }
        assert!(
            matches!(run.code, Some(0 | 1)),
            "{}: exit {:?}\n{}",
            path.display(),
            run.code,
            run.stderr
        );
        let report = run.json();
        assert_eq!(report["schema_version"], 1);
        let episodes = report["episodes"].as_array().unwrap();
        assert!(!episodes.is_empty(), "{}", path.display());
        assert_eq!(
            report["dataset"]["episodes"].as_u64(),
            Some(episodes.len() as u64),
            "{}",
            path.display()
        );
        let bugs: Vec<&Value> = episodes
            .iter()
            .flat_map(|e| e["findings"].as_array().unwrap())
            .filter(|f| {
                f["message"]
                    .as_str()
                    .unwrap()
                    .contains("this is a bug in roboqc")
            })
            .collect();
        assert!(bugs.is_empty(), "{}: {bugs:#?}", path.display());
    }
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs these when it is set)"]
fn legacy_pusht_is_refused() {
    let dir = real_dir();
    let run = check(&dir.join("lerobot_legacy_v1/pusht")).expect_code(2);
    assert!(run.stdout.is_empty());
    assert!(
        run.stderr.contains("unsupported LeRobot dataset version"),
        "{}",
        run.stderr
    );
    assert!(
        run.stderr.contains("pusht"),
        "names the path: {}",
        run.stderr
    );
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs these when it is set)"]
fn g1_has_100_episodes_and_97_missing_videos() {
    let dir = real_dir();
    let report = check(&dir.join("g1_lerobot_v21")).expect_code(1).json();
    assert_eq!(report["dataset"]["format_version"], "v2.1");
    assert_eq!(report["dataset"]["episodes"], 100);
    assert_eq!(report["summary"]["checked"], 100);
    let mut missing = 0;
    for index in 0..100_u64 {
        let e = episode(&report, index);
        let mp4 = format!("episode_{index:06}.mp4");
        let names_mp4 = e["findings"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["check"] == "unreadable_episode" && f["severity"] == "fail")
            .any(|f| f["message"].as_str().unwrap().contains(&mp4));
        let has_video = [1, 2, 4].contains(&index);
        assert_eq!(
            names_mp4, !has_video,
            "episode {index}: {:#}",
            e["findings"]
        );
        missing += usize::from(names_mp4);
    }
    assert_eq!(missing, 97);
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs these when it is set)"]
fn so101_has_4_episodes_and_handover_7() {
    let dir = real_dir();
    let report = check(&dir.join("so101_record_test_v30"))
        .expect_code(1)
        .json();
    assert_eq!(report["dataset"]["format_version"], "v3.0");
    assert_eq!(report["dataset"]["episodes"], 4);
    assert_eq!(report["summary"]["checked"], 4);

    let run = check(&dir.join("robosuite_demos/v1.4.1/handover/panda_panda/demo.hdf5"));
    assert!(matches!(run.code, Some(0 | 1)), "{}", run.stderr);
    let report = run.json();
    assert_eq!(report["dataset"]["format"], "hdf5");
    assert_eq!(report["dataset"]["format_version"], "robosuite");
    assert_eq!(report["dataset"]["episodes"], 7);
    assert_eq!(report["summary"]["checked"], 7);
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs these when it is set)"]
fn realsense_bag_depth_and_colour_reach_the_pixel_checks() {
    let dir = real_dir();
    let report = check(&dir.join("lerobot_realsense_bag")).json();
    let bag = episode(&report, 0);
    // README §10: mono16 depth (millimetres) and a dark rgb8 colour stream, 640×480. The depth
    // is judged as depth (a quarter of its pixels have no return), the colour as colour.
    assert_eq!(
        pixel_findings(bag),
        vec![
            (
                "fail".to_owned(),
                "bad_exposure".to_owned(),
                "/device_0/sensor_1/Color_0/image/data".to_owned()
            ),
            (
                "warn".to_owned(),
                "depth_holes".to_owned(),
                "/device_0/sensor_0/Depth_0/image/data".to_owned()
            ),
        ],
        "{bag}"
    );
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs these when it is set)"]
fn rerun_mcap_images_and_compressed_images_decode() {
    let dir = real_dir();
    let report = check(&dir.join("rerun_rosbag2_mcap")).json();
    let bag = episode(&report, 0);
    // README §12: /image (rgb8 640×480) and /compressed_image (JPEG) of a scripted publisher:
    // noise, which decodes and is neither black, frozen, blurry nor badly exposed.
    assert!(pixel_findings(bag).is_empty(), "{bag}");
    assert!(bag["components"].get("image").is_some(), "{bag}");
}

#[test]
#[ignore = "real data: set ROBOQC_REAL_DATA_DIR (scripts/test.sh runs these when it is set)"]
fn octo_bridge_cameras_decode_and_the_padding_camera_is_not_judged() {
    let dir = real_dir();
    let report = check(&dir.join("octo_bridge_debug")).json();
    let episodes = report["episodes"].as_array().unwrap();
    assert_eq!(episodes.len(), 50);
    for episode in episodes {
        // Three real 64×64 JPEG cameras, judged and clean; image_3 is Bridge's black padding
        // view (declared absent, one repeated JPEG): not a dead camera.
        assert!(pixel_findings(episode).is_empty(), "{episode}");
        assert!(episode["components"].get("image").is_some(), "{episode}");
        let not_judged: Vec<&str> = episode["findings"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|f| f["code"] == "P001" && f["severity"] == "info")
            .filter_map(|f| f["stream"].as_str())
            .collect();
        assert_eq!(not_judged, vec!["observation/image_3"], "{episode}");
    }
}
