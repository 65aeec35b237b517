//! Content-based sync on generated episodes: the same 2-joint trajectory rendered with the
//! camera late by 0, 15, 45 and 100 ms, encoded with libx264, decoded, and aligned.

use roboqc_checks::content_sync::{VALIDATED_ACCURACY_MS, estimate};
use roboqc_checks::{Runner, Selection, Settings, Severity};
use roboqc_pixels::{DecodeRequest, EpisodeRequest, decode_episode, motion_energy_camera};

use crate::{camera, episode, fixture};

fn joints() -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(fixture("sync_trajectory.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    json["joint_positions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|row| {
            row.as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect()
        })
        .collect()
}

fn synced(offset_ms: u32) -> (roboqc_model::Episode, roboqc_model::EpisodePixels) {
    let joints = joints();
    let count = joints.len();
    let episode = episode(
        vec![camera(
            "observation.images.top",
            fixture(&format!("sync_{offset_ms}ms.mp4")),
            count,
        )],
        Some(joints),
    );
    let request = EpisodeRequest {
        frames: DecodeRequest {
            budget: 8,
            ..DecodeRequest::default()
        },
        motion_energy_camera: motion_energy_camera(&episode),
    };
    let decoded = decode_episode(&episode, &request);
    (episode, decoded.pixels)
}

#[test]
fn injected_offsets_are_recovered() {
    let mut errors = Vec::new();
    for offset in [0_u32, 15, 45, 100] {
        let (episode, pixels) = synced(offset);
        let lag = estimate(&episode, &pixels.cameras[0]).unwrap();
        let error = lag.lag_ms - f64::from(offset);
        eprintln!(
            "offset {offset:>3} ms: estimated {:+.1} ms (error {error:+.1}), correlation {:.2}, confidence {:.2}",
            lag.lag_ms, lag.correlation, lag.confidence
        );
        assert!(lag.confidence >= 0.5, "offset {offset}: {lag:?}");
        errors.push(error.abs());
    }
    let worst = errors.iter().copied().fold(0.0, f64::max);
    assert!(worst <= VALIDATED_ACCURACY_MS, "worst error {worst:.1} ms");
}

#[test]
fn camera_action_desync_reports_a_confident_content_lag() {
    let runner = Runner::new(
        Settings::defaults(),
        Selection::new(&["T006".to_owned()], &[]).unwrap(),
    );
    let (mut late, pixels) = synced(45);
    let out = runner.check_episode_with_pixels(&mut late, Some(&pixels)).0;
    let finding = out.findings.iter().find(|f| f.code == "T006").unwrap();
    assert_eq!(finding.severity, Severity::Fail, "{finding:#?}");
    assert!(
        finding.message.contains("estimated from the pixels"),
        "{}",
        finding.message
    );
    let (mut in_sync, pixels) = synced(0);
    let out = runner
        .check_episode_with_pixels(&mut in_sync, Some(&pixels))
        .0;
    let finding = out.findings.iter().find(|f| f.code == "T006").unwrap();
    // Never a silent pass: an estimate within limits is still an info finding.
    assert_eq!(finding.severity, Severity::Info, "{finding:#?}");
    // Without pixels the nominal timestamps cannot be verified, as before.
    let (mut plain, _) = synced(0);
    let out = runner.check_episode(&mut plain).0;
    assert!(
        out.findings
            .iter()
            .any(|f| f.code == "T006" && f.message.contains("cannot be verified"))
    );
}
