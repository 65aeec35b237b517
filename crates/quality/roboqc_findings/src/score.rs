//! The composite quality score per episode, in [0, 1].
//!
//! A weighted mean of components, with the evaluation guide's weights by default (sync 0.25,
//! smoothness 0.20, success 0.20, image 0.15, duration 0.10, action normality 0.10). A component
//! that cannot be computed for an episode (nominal timestamps, no success label, no pixels) is
//! left out and the others are renormalised; the report names what was left out, so a score of
//! 0.9 from two components is never mistaken for one from six.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// A score component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Component {
    /// Camera/action synchronisation.
    Sync,
    /// Trajectory smoothness (jerk).
    Smoothness,
    /// Task success label.
    Success,
    /// Image quality (needs decoded pixels).
    Image,
    /// Duration relative to the task's expectation.
    Duration,
    /// Action values within the dataset's distribution.
    ActionNormality,
}

impl Component {
    /// Every component, in report order.
    pub const ALL: [Self; 6] = [
        Self::Sync,
        Self::Smoothness,
        Self::Success,
        Self::Image,
        Self::Duration,
        Self::ActionNormality,
    ];

    /// The snake-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Sync => "sync",
            Self::Smoothness => "smoothness",
            Self::Success => "success",
            Self::Image => "image",
            Self::Duration => "duration",
            Self::ActionNormality => "action_normality",
        }
    }
}

/// `[score.weights]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Weights {
    /// Weight of [`Component::Sync`].
    pub sync: f64,
    /// Weight of [`Component::Smoothness`].
    pub smoothness: f64,
    /// Weight of [`Component::Success`].
    pub success: f64,
    /// Weight of [`Component::Image`].
    pub image: f64,
    /// Weight of [`Component::Duration`].
    pub duration: f64,
    /// Weight of [`Component::ActionNormality`].
    pub action_normality: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            sync: 0.25,
            smoothness: 0.20,
            success: 0.20,
            image: 0.15,
            duration: 0.10,
            action_normality: 0.10,
        }
    }
}

impl Weights {
    /// The weight of one component.
    pub fn of(&self, component: Component) -> f64 {
        match component {
            Component::Sync => self.sync,
            Component::Smoothness => self.smoothness,
            Component::Success => self.success,
            Component::Image => self.image,
            Component::Duration => self.duration,
            Component::ActionNormality => self.action_normality,
        }
    }

    /// Why these weights cannot be used, if they cannot.
    pub fn validate(&self) -> Result<(), WeightsError> {
        let all: Vec<f64> = Component::ALL.iter().map(|c| self.of(*c)).collect();
        if all.iter().any(|w| !w.is_finite() || *w < 0.0) {
            return Err(WeightsError::Negative);
        }
        if all.iter().sum::<f64>() <= 0.0 {
            return Err(WeightsError::AllZero);
        }
        Ok(())
    }
}

/// Score weights that cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum WeightsError {
    /// A weight is negative, infinite or NaN.
    #[error("weights must be finite and not negative")]
    Negative,
    /// Every weight is zero.
    #[error("at least one weight must be positive")]
    AllZero,
}

/// The composite: weighted mean over the available components, or `None` when none is.
pub fn composite(components: &BTreeMap<Component, f64>, weights: &Weights) -> Option<f64> {
    let (sum, total) = components
        .iter()
        .map(|(component, score)| (weights.of(*component) * score, weights.of(*component)))
        .fold((0.0, 0.0), |(s, t), (ws, w)| (s + ws, t + w));
    (total > 0.0).then(|| sum / total)
}

/// Maps a "lower is better" measurement onto [0, 1]: 1 up to `warn`, 0.5 at `fail`, linear in
/// between, then falling linearly to 0 at twice `fail`.
pub fn zone_score(value: f64, warn: f64, fail: f64) -> f64 {
    if !value.is_finite() {
        return 0.0;
    }
    if value <= warn {
        1.0
    } else if value <= fail {
        1.0 - 0.5 * (value - warn) / (fail - warn).max(f64::EPSILON)
    } else {
        (0.5 * (1.0 - (value - fail) / fail.max(f64::EPSILON))).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zone_score_shape() {
        assert!((zone_score(5.0, 10.0, 20.0) - 1.0).abs() < 1e-12);
        assert!((zone_score(15.0, 10.0, 20.0) - 0.75).abs() < 1e-12);
        assert!((zone_score(20.0, 10.0, 20.0) - 0.5).abs() < 1e-12);
        assert!((zone_score(30.0, 10.0, 20.0) - 0.25).abs() < 1e-12);
        assert!(zone_score(50.0, 10.0, 20.0).abs() < 1e-12);
        assert!(zone_score(f64::NAN, 10.0, 20.0).abs() < 1e-12);
    }

    #[test]
    fn composite_renormalises_over_available_components() {
        let weights = Weights::default();
        let mut components = BTreeMap::new();
        assert_eq!(composite(&components, &weights), None);
        components.insert(Component::Smoothness, 1.0);
        components.insert(Component::Duration, 0.0);
        // 0.2 * 1 + 0.1 * 0 over 0.3.
        assert!((composite(&components, &weights).unwrap() - 2.0 / 3.0).abs() < 1e-12);
    }
}
