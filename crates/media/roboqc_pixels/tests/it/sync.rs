//! Content-based sync on generated episodes: the same 2-joint trajectory rendered with the
//! camera late by 0, 15, 45 and 100 ms, encoded with libx264, decoded, and aligned.

use roboqc_checks::content_sync::{VALIDATED_ACCURACY_MS, estimate, motion_window};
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
        motion_energy_window: None,
    };
    let decoded = decode_episode(&episode, &request);
    (episode, decoded.pixels)
}

/// The episode late by `offset_ms` with motion energy on every frame, or only on the
/// `window_secs` that `motion_window` picks (the rest set to NaN, as decoding only the window
/// leaves it: these fixtures have one keyframe, so decoding the window would decode from frame 0
/// and measure nearly everything).
fn synced_over(
    offset_ms: u32,
    window_secs: Option<f64>,
) -> (roboqc_model::Episode, roboqc_model::EpisodePixels) {
    let (episode, mut pixels) = synced(offset_ms);
    if let Some(secs) = window_secs {
        let (first, end) = motion_window(&episode, "observation.images.top", secs).unwrap();
        let energy = pixels.cameras[0].motion_energy.as_mut().unwrap();
        for (index, value) in energy.iter_mut().enumerate() {
            if !(first..end).contains(&index) {
                *value = f32::NAN;
            }
        }
    }
    (episode, pixels)
}

#[test]
fn injected_offsets_are_recovered() {
    recovers_injected_offsets(None);
}

/// The same from 6 s of the 10 s episodes: the window where the speed varies most (what
/// `roboqc check` decodes by default, `[pixels] content_sync_window_secs`).
#[test]
fn injected_offsets_are_recovered_from_a_window() {
    recovers_injected_offsets(Some(6.0));
}

fn recovers_injected_offsets(window_secs: Option<f64>) {
    let mut errors = Vec::new();
    for offset in [0_u32, 15, 45, 100] {
        let (episode, pixels) = synced_over(offset, window_secs);
        let energy = pixels.cameras[0].motion_energy.as_ref().unwrap();
        let measured = energy.iter().filter(|e| e.is_finite()).count();
        let expected = match window_secs {
            Some(secs) => (secs * 30.0) as usize,
            None => energy.len() - 1,
        };
        assert!(
            measured.abs_diff(expected) <= 1,
            "{measured} frames measured"
        );
        let lag = estimate(&episode, &pixels.cameras[0]).unwrap();
        let error = lag.lag_ms - f64::from(offset);
        eprintln!(
            "window {window_secs:?}, offset {offset:>3} ms: estimated {:+.1} ms (error {error:+.1}), correlation {:.2}, confidence {:.2}",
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

#[test]
fn the_window_is_where_the_robot_starts_and_stops() {
    // 30 s: still, a reach from 12 to 14 s and back from 15 to 17 s, still again.
    let rows: Vec<Vec<f64>> = (0..900)
        .map(|i| {
            let t = f64::from(i) / 30.0;
            let ramp = |from: f64| ((t - from) / 2.0).clamp(0.0, 1.0);
            vec![ramp(12.0) - ramp(15.0), 0.5 * (ramp(12.0) - ramp(15.0))]
        })
        .collect();
    let top = "observation.images.top";
    let episode = episode(vec![camera(top, fixture("absent.mp4"), 900)], Some(rows));
    let (first, end) = motion_window(&episode, top, 6.0).unwrap();
    assert_eq!(end - first, 180, "{first}..{end}");
    // Both movements (frames 360-420 and 450-510) inside.
    assert!(first <= 360 && end >= 510, "{first}..{end}");
    // No window: 0 seconds, or a window as long as the episode.
    assert_eq!(motion_window(&episode, top, 0.0), None);
    assert_eq!(motion_window(&episode, top, 30.0), None);
    assert_eq!(motion_window(&episode, "no such camera", 6.0), None);
}
