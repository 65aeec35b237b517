use roboqc_model::{Episode, StreamData};

use crate::check::{Check, EpisodeContext, declare_check};
use crate::checks::episode_step_flags::flag;
use crate::series::frame_range;
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** The numeric streams named `reward` and `discount` (the RLDS step
    /// fields; any reader may use the names) against what the dataset declares for them
    /// (`features.json` for RLDS, as `Declared` shapes): an integer or `bool` dtype holding
    /// non-integral values or values other than 0/1, an unsigned dtype holding negative values;
    /// every discount inside `[discount_min, discount_max]`; and a terminal step
    /// (`is_terminal` true) whose discount is not 0. Shape mismatches are `metadata_mismatch`'s
    /// and non-finite values `non_finite_values`'.
    ///
    /// **Why it matters.** Offline RL computes returns from these two columns: a reward that
    /// does not fit its declared dtype is cast (0.5 becomes 0) by every loader that trusts the
    /// declaration, a discount above 1 makes returns diverge, and a terminal step with a
    /// non-zero discount bootstraps value past the end of the task (`dm_env` / RLDS convention:
    /// the discount is 0 on termination, 1 on truncation).
    ///
    /// **Thresholds.** `[checks.reward_discount_inconsistent]` `discount_min` 0, `discount_max`
    /// 1; dtype violations and discounts outside the range fail; a terminal step's non-zero
    /// discount is reported at `terminal_discount` (`warn` by default, because many converted
    /// demonstration datasets keep discount 1 throughout; `off` to skip it).
    ///
    /// **How to fix.** Regenerate the columns from the source, or correct the declaration
    /// (`features.json` dtype) to what the data really is; set the discount to 0 on terminal
    /// steps, or leave `is_terminal` false when the episode was only cut off.
    pub struct RewardDiscountInconsistent {
        code: "I004",
        name: "reward_discount_inconsistent",
        category: Integrity,
        summary: "reward / discount vs their declared dtype, discount range, terminal discount",
        judges: [],
        scope: Episode,
        settings: RewardDiscountInconsistentSettings,
    }
}

check_settings! {
    /// `[checks.reward_discount_inconsistent]`.
    pub struct RewardDiscountInconsistentSettings {
        /// Smallest valid discount.
        discount_min: f64 = 0.0,
        /// Largest valid discount.
        discount_max: f64 = 1.0,
        /// Severity of a terminal step whose discount is not 0: `info`, `warn`, `fail` or `off`.
        terminal_discount: String = "warn".to_owned(),
    }
}

fn column(episode: &Episode, name: &str) -> Option<(Vec<f64>, Vec<i64>)> {
    let stream = episode.stream(name)?;
    let StreamData::Numeric(data) = &stream.data else {
        return None;
    };
    Some((data.values().to_vec(), stream.timestamps.nanos.clone()))
}

impl Check for RewardDiscountInconsistent {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let episode = cx.episode;
        let thresholds = &cx.settings.spec.checks.reward_discount_inconsistent;
        for name in ["reward", "discount"] {
            let Some((values, nanos)) = column(episode, name) else {
                continue;
            };
            if let Some(declared) = episode.declared.shapes.iter().find(|s| s.stream == name) {
                let dtype = declared.dtype.to_ascii_lowercase();
                let integral = dtype.starts_with("int") || dtype.starts_with("uint");
                let bad: Vec<usize> = values
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.is_finite())
                    .filter(|(_, v)| {
                        (dtype == "bool" && **v != 0.0 && (**v - 1.0).abs() > f64::EPSILON)
                            || (integral && v.fract() != 0.0)
                            || (dtype.starts_with("uint") && **v < 0.0)
                    })
                    .map(|(i, _)| i)
                    .collect();
                if let (Some(&first), Some(&last)) = (bad.first(), bad.last()) {
                    let example = values.get(first).copied().unwrap_or(f64::NAN);
                    out.push(
                        Finding::new(
                            &Self::INFO,
                            Severity::Fail,
                            format!(
                                "{} declares {name} as {dtype}, but {} of {} values do not fit (e.g. {example} on step {first})",
                                declared.source,
                                bad.len(),
                                values.len()
                            ),
                        )
                        .stream(name)
                        .measured(bad.len() as f64, Some(0.0), "count")
                        .range(frame_range(&nanos, first, last))
                        .hint(format!("loaders that trust the declaration cast these values; correct the dtype in {} or regenerate {name}", declared.source)),
                    );
                }
            }
            if name != "discount" {
                continue;
            }
            let (low, high) = (thresholds.discount_min, thresholds.discount_max);
            let outside: Vec<usize> = values
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite() && (**v < low || **v > high))
                .map(|(i, _)| i)
                .collect();
            if let (Some(&first), Some(&last)) = (outside.first(), outside.last()) {
                let worst = values.get(first).copied().unwrap_or(f64::NAN);
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Fail,
                        format!(
                            "{} of {} discounts lie outside [{low}, {high}] (e.g. {worst} on step {first})",
                            outside.len(),
                            values.len()
                        ),
                    )
                    .stream(name)
                    .measured(worst, Some(if worst > high { high } else { low }), "unitless")
                    .range(frame_range(&nanos, first, last))
                    .hint("a discount is a factor in [0, 1]: regenerate the column from the environment's discount"),
                );
            }
            let Some(severity) = Severity::parse(&thresholds.terminal_discount) else {
                continue; // `off`
            };
            let Some(terminal) = flag(episode, "is_terminal") else {
                continue;
            };
            let nonzero: Vec<usize> = terminal
                .iter()
                .zip(&values)
                .enumerate()
                .filter(|(_, (t, d))| **t && **d != 0.0)
                .map(|(i, _)| i)
                .collect();
            if let (Some(&first), Some(&last)) = (nonzero.first(), nonzero.last()) {
                let discount = values.get(first).copied().unwrap_or(f64::NAN);
                out.push(
                    Finding::new(
                        &Self::INFO,
                        severity,
                        format!(
                            "step {first} is terminal (is_terminal) but its discount is {discount}, not 0"
                        ),
                    )
                    .stream(name)
                    .measured(discount, Some(0.0), "unitless")
                    .range(frame_range(&nanos, first, last))
                    .hint("on termination the discount is 0 (on truncation is_terminal stays false): set the terminal discount to 0, or clear is_terminal if the episode was only cut off"),
                );
            }
        }
    }
}
