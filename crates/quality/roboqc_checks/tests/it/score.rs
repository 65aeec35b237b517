//! The composite score: components that cannot be computed are left out, weights renormalised.

use roboqc_checks::score::{Component, Weights, composite};
use roboqc_checks::{EpisodeSummary, Runner, Selection, Settings};
use roboqc_testkit::EpisodeBuilder;

use crate::{clean, settings};

fn run_all(settings: Settings, builders: Vec<EpisodeBuilder>) -> Vec<roboqc_checks::CheckOutput> {
    let runner = Runner::new(settings, Selection::new(&[], &[]).unwrap());
    let mut outputs = Vec::new();
    let mut summaries: Vec<Option<EpisodeSummary>> = Vec::new();
    for builder in builders {
        let (out, summary) = runner.check_episode(&mut builder.build());
        outputs.push(out);
        summaries.push(Some(summary));
    }
    runner.finish(&summaries, &mut outputs);
    outputs
}

fn labelled(success: bool) -> EpisodeBuilder {
    let mut builder = clean();
    builder.meta.success = Some(success);
    builder
}

#[test]
fn clean_dataset_scores_one_over_the_available_components() {
    let outputs = run_all(
        Settings::defaults(),
        (0..4).map(|_| labelled(true)).collect(),
    );
    for out in &outputs {
        assert_eq!(
            out.unavailable.keys().copied().collect::<Vec<_>>(),
            vec![Component::Image]
        );
        for component in [
            Component::Sync,
            Component::Smoothness,
            Component::Success,
            Component::Duration,
            Component::ActionNormality,
        ] {
            assert_eq!(out.components[&component], 1.0, "{component:?}");
        }
        assert_eq!(composite(&out.components, &Weights::default()), Some(1.0));
    }
}

#[test]
fn failed_success_label_is_renormalised_over_the_rest() {
    let outputs = run_all(
        Settings::defaults(),
        vec![labelled(false), labelled(true), labelled(true)],
    );
    let out = &outputs[0];
    assert_eq!(out.components[&Component::Success], 0.0);
    // sync .25 + smoothness .20 + success .20·0 + duration .10 + normality .10, over 0.85.
    let score = composite(&out.components, &Weights::default()).unwrap();
    assert!((score - 0.65 / 0.85).abs() < 1e-12, "{score}");
}

#[test]
fn nominal_timestamps_and_missing_labels_are_left_out_not_zero() {
    // Two episodes: no duration median, and sync unverifiable; no success label.
    let outputs = run_all(
        Settings::defaults(),
        vec![clean().nominal_timestamps(), clean().nominal_timestamps()],
    );
    let out = &outputs[0];
    for component in [
        Component::Sync,
        Component::Success,
        Component::Image,
        Component::Duration,
    ] {
        assert!(
            out.unavailable.contains_key(&component),
            "{component:?}: {:?}",
            out.unavailable
        );
        assert!(!out.components.contains_key(&component));
    }
    assert_eq!(
        out.components.keys().copied().collect::<Vec<_>>(),
        vec![Component::Smoothness, Component::ActionNormality]
    );
    assert_eq!(composite(&out.components, &Weights::default()), Some(1.0));
}

#[test]
fn desync_lowers_the_score_by_its_weight() {
    let mut desynced = labelled(true).camera_offsets(|_| 5_000_000);
    desynced.meta.success = Some(true);
    let outputs = run_all(
        Settings::defaults(),
        vec![desynced, labelled(true), labelled(true)],
    );
    let out = &outputs[0];
    // 30 Hz: warn 3.33 ms, fail 6.67 ms: 5 ms is half way, a sync score of 0.75.
    let sync = out.components[&Component::Sync];
    assert!((sync - 0.75).abs() < 1e-6, "{sync}");
    let weights = Weights::default();
    let total = weights.sync
        + weights.smoothness
        + weights.success
        + weights.duration
        + weights.action_normality;
    let score = composite(&out.components, &weights).unwrap();
    assert!(
        (score - (total - weights.sync * 0.25) / total).abs() < 1e-6,
        "{score}"
    );
}

#[test]
fn action_outliers_lower_action_normality() {
    let outputs = run_all(
        Settings::defaults(),
        vec![
            labelled(true),
            labelled(true),
            labelled(true),
            labelled(true).action_values(0, 100..101, 50.0),
        ],
    );
    assert!(outputs[3].components[&Component::ActionNormality] < 1.0);
    assert!(outputs[3].metrics["action_outlier_columns"] >= 1.0);
    assert_eq!(outputs[0].components[&Component::ActionNormality], 1.0);
}

#[test]
fn spec_weights_are_used() {
    let settings = settings(
        "[score.weights]\nsync = 0.0\nsmoothness = 0.0\nsuccess = 1.0\nimage = 0.0\nduration = 0.0\naction_normality = 0.0\n",
    );
    let weights = settings.spec.score.weights.clone();
    let outputs = run_all(
        settings,
        vec![labelled(false), labelled(true), labelled(true)],
    );
    assert_eq!(composite(&outputs[0].components, &weights), Some(0.0));
    assert_eq!(composite(&outputs[1].components, &weights), Some(1.0));
}
