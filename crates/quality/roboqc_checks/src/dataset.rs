//! What the checks need to know about the whole dataset, gathered from compact per-episode
//! summaries so the episodes themselves never have to be held in memory together.

use roboqc_model::Episode;

use crate::settings::check_settings;
use serde::Serialize;

use crate::measures::NumericMeasures;
use crate::series::{FiniteColumn, column_blocks, finite_columns};
use crate::spec::Settings;
use roboqc_findings::CheckOutput;
use roboqc_findings::score::Component;

/// Running moments of one column (mergeable, Chan et al.'s parallel variance).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ColumnMoments {
    /// Number of finite values.
    pub count: u64,
    /// Their mean.
    pub mean: f64,
    /// Sum of squared deviations from the mean.
    pub m2: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Default for ColumnMoments {
    fn default() -> Self {
        Self {
            count: 0,
            mean: 0.0,
            m2: 0.0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        }
    }
}

impl ColumnMoments {
    /// Moments of the finite values of a column, in two passes (the mean, then the squared
    /// deviations from it): as accurate as Welford's update and without its division per
    /// value, which made this the costliest part of summarising an episode.
    pub fn of<I>(values: I) -> Self
    where
        I: IntoIterator<Item = f64>,
        I::IntoIter: Clone,
    {
        let values = values.into_iter().filter(|v| v.is_finite());
        let mut moments = Self::default();
        let mut sum = 0.0;
        for value in values.clone() {
            moments.count += 1;
            sum += value;
            moments.min = moments.min.min(value);
            moments.max = moments.max.max(value);
        }
        if moments.count == 0 {
            return moments;
        }
        moments.mean = sum / moments.count as f64;
        moments.m2 = values.map(|value| (value - moments.mean).powi(2)).sum();
        moments
    }

    /// Moments of the finite values of the columns `columns` of row-major `[rows, dims]`
    /// values, each exactly as [`ColumnMoments::of`] computes it from that column in row order,
    /// in two row-major passes (walking each column with a stride cost more than the sums).
    pub fn of_columns(values: &[f64], dims: usize, columns: &[usize]) -> Vec<Self> {
        Self::of_measured_columns(values, dims, columns, |columns| {
            finite_columns(values, dims, columns)
        })
    }

    /// [`ColumnMoments::of_columns`] given the columns' [`FiniteColumn`]s (`finite(columns)`
    /// returns them for `columns`, which are then all below `dims`), as measured once per
    /// episode for several users.
    fn of_measured_columns(
        values: &[f64],
        dims: usize,
        columns: &[usize],
        finite: impl FnOnce(&[usize]) -> Vec<FiniteColumn>,
    ) -> Vec<Self> {
        let mut moments = vec![Self::default(); columns.len()];
        if dims == 0 || columns.iter().any(|&column| column >= dims) {
            return columns
                .iter()
                .map(|&column| Self::of(values.iter().skip(column).step_by(dims.max(1)).copied()))
                .collect();
        }
        for (moment, column) in moments.iter_mut().zip(finite(columns)) {
            moment.count = column.count;
            moment.min = column.min;
            moment.max = column.max;
            if column.count > 0 {
                moment.mean = column.sum / column.count as f64;
            }
        }
        if let Some(blocks) = column_blocks(dims, columns) {
            let dense = moments
                .iter()
                .all(|moment| moment.count as usize == values.len() / dims);
            let mut moments_left = moments.as_mut_slice();
            for (first, width) in blocks {
                let (block, rest) = moments_left.split_at_mut(width);
                match (width, dense) {
                    (4, true) => add_m2::<4, true>(values, dims, first, block),
                    (4, false) => add_m2::<4, false>(values, dims, first, block),
                    (2, true) => add_m2::<2, true>(values, dims, first, block),
                    (2, false) => add_m2::<2, false>(values, dims, first, block),
                    (_, true) => add_m2::<1, true>(values, dims, first, block),
                    (_, false) => add_m2::<1, false>(values, dims, first, block),
                }
                moments_left = rest;
            }
            return moments;
        }
        for row in values.chunks_exact(dims) {
            for (moment, &column) in moments.iter_mut().zip(columns) {
                let value = row[column];
                if value.is_finite() {
                    moment.m2 += (value - moment.mean).powi(2);
                }
            }
        }
        moments
    }

    /// Merges another set of moments into this one.
    pub fn merge(&mut self, other: &Self) {
        if other.count == 0 {
            return;
        }
        if self.count == 0 {
            *self = *other;
            return;
        }
        let count = self.count + other.count;
        let delta = other.mean - self.mean;
        self.mean += delta * other.count as f64 / count as f64;
        self.m2 +=
            other.m2 + delta * delta * (self.count as f64 * other.count as f64) / count as f64;
        self.count = count;
        self.min = self.min.min(other.min);
        self.max = self.max.max(other.max);
    }

    /// Population standard deviation.
    pub fn std(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            (self.m2 / self.count as f64).sqrt()
        }
    }
}

/// Adds each finite value's squared distance to its column's mean to `m2`, for columns
/// `first..first + W`, in row order like the general loop of [`ColumnMoments::of_columns`]
/// (adding `0.0` for a non-finite value leaves `m2`, a sum of squares from `0.0`, unchanged).
/// `DENSE`: every value of these columns is finite (each column counted all its rows), so no
/// value needs the test.
fn add_m2<const W: usize, const DENSE: bool>(
    values: &[f64],
    dims: usize,
    first: usize,
    moments: &mut [ColumnMoments],
) {
    let mut means = [0.0; W];
    let mut m2 = [0.0; W];
    for ((mean, m2), moment) in means.iter_mut().zip(&mut m2).zip(moments.iter()) {
        *mean = moment.mean;
        *m2 = moment.m2;
    }
    for block in crate::series::row_blocks::<W>(values, dims, first) {
        for j in 0..W {
            let value = block[j];
            let square = (value - means[j]).powi(2);
            m2[j] += if DENSE || value.is_finite() {
                square
            } else {
                0.0
            };
        }
    }
    for (moment, m2) in moments.iter_mut().zip(m2) {
        moment.m2 = m2;
    }
}

/// What the dataset-level checks keep of one episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeSummary {
    /// The episode's task.
    pub task: Option<String>,
    /// Its duration.
    pub duration_secs: Option<f64>,
    /// Moments of each action column.
    pub action: Vec<ColumnMoments>,
}

impl EpisodeSummary {
    /// Summarises an episode.
    pub fn of(episode: &Episode) -> Self {
        Self::measured(episode, &NumericMeasures::new(episode))
    }

    /// [`EpisodeSummary::of`], with the column measurements the checks already made.
    pub fn measured(episode: &Episode, numeric: &NumericMeasures<'_>) -> Self {
        let action = episode
            .roles
            .action
            .as_ref()
            .and_then(|a| episode.resolve(a))
            .map(|(_, data, dims)| {
                ColumnMoments::of_measured_columns(data.values(), data.dims(), &dims, |columns| {
                    let measured = numeric.finite_columns(data);
                    columns.iter().map(|&column| measured[column]).collect()
                })
            })
            .unwrap_or_default();
        let duration_secs = episode
            .roles
            .action
            .as_ref()
            .and_then(|a| episode.stream(&a.stream))
            .and_then(|s| s.timestamps.span_secs())
            .or_else(|| episode.duration_secs());
        Self {
            task: episode.meta.task.clone(),
            duration_secs,
            action,
        }
    }
}

check_settings! {
    /// `[checks.action_normality]`: the score component for action outliers.
    pub struct ActionNormalitySettings {
        /// Values beyond this many dataset standard deviations from the dataset mean are outliers.
        sigma: f64 = 3.0,
    }
}

/// The action-normality component: the share of action columns whose values stay within
/// `sigma` dataset standard deviations of the dataset mean (the evaluation guide's "outlier
/// values beyond 3 standard deviations of the dataset mean"). Needs at least two episodes.
pub fn action_normality(
    summaries: &[EpisodeSummary],
    settings: &Settings,
    outputs: &mut [CheckOutput],
) {
    let sigma = settings.spec.checks.action_normality.sigma;
    let dims = summaries.iter().map(|s| s.action.len()).max().unwrap_or(0);
    let mut dataset = vec![ColumnMoments::default(); dims];
    for summary in summaries {
        for (total, column) in dataset.iter_mut().zip(&summary.action) {
            total.merge(column);
        }
    }
    let enough = summaries.iter().filter(|s| !s.action.is_empty()).count() >= 2;
    for (summary, out) in summaries.iter().zip(outputs.iter_mut()) {
        if summary.action.is_empty() || !enough {
            out.unavailable(
                Component::ActionNormality,
                "needs an action stream in at least two episodes",
            );
            continue;
        }
        let mut outliers = 0;
        let mut max_z: f64 = 0.0;
        let mut counted = 0;
        for (column, total) in summary.action.iter().zip(&dataset) {
            let std = total.std();
            if column.count == 0 || std <= 0.0 {
                continue;
            }
            counted += 1;
            let z = ((column.max - total.mean).abs()).max((column.min - total.mean).abs()) / std;
            max_z = max_z.max(z);
            if z > sigma {
                outliers += 1;
            }
        }
        if counted == 0 {
            out.unavailable(
                Component::ActionNormality,
                "the action columns are constant across the dataset",
            );
            continue;
        }
        out.metric("action_max_z", max_z);
        out.metric("action_outlier_columns", f64::from(outliers));
        out.component(
            Component::ActionNormality,
            1.0 - f64::from(outliers) / f64::from(counted),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_moments_equal_one_column_moments() {
        let values: Vec<f64> = (0..60)
            .map(|i| {
                if i == 13 {
                    f64::NAN
                } else {
                    (f64::from(i) * 0.37).sin() * 1e3 + 7.0
                }
            })
            .collect();
        let columns = [2, 1, 3];
        let by_rows = ColumnMoments::of_columns(&values, 4, &columns);
        for (moments, &column) in by_rows.iter().zip(&columns) {
            let alone = ColumnMoments::of(values.iter().skip(column).step_by(4).copied());
            assert_eq!(*moments, alone, "column {column}");
        }
        assert_eq!(by_rows[1].count, 14, "15 rows, one NaN in column 1");
    }

    #[test]
    fn consecutive_column_moments_equal_one_column_moments() {
        let values: Vec<f64> = (0..11 * 40)
            .map(|i| match i {
                13 => f64::NAN,
                40 => f64::INFINITY,
                41 => -0.0,
                _ => (f64::from(i) * 0.37).sin() * 1e3 + 7.0,
            })
            .collect();
        for first in 0..11 {
            for end in first + 1..=11 {
                let columns: Vec<usize> = (first..end).collect();
                let by_rows = ColumnMoments::of_columns(&values, 11, &columns);
                for (moments, &column) in by_rows.iter().zip(&columns) {
                    let alone = ColumnMoments::of(values.iter().skip(column).step_by(11).copied());
                    assert_eq!(*moments, alone, "columns {columns:?}, column {column}");
                }
            }
        }
    }

    #[test]
    fn merged_moments_equal_direct_moments() {
        let a = [1.0, 2.0, 3.0, f64::NAN];
        let b = [10.0, -4.0];
        let mut merged = ColumnMoments::of(a);
        merged.merge(&ColumnMoments::of(b));
        let direct = ColumnMoments::of(a.into_iter().chain(b));
        assert_eq!(merged.count, 5);
        assert!((merged.mean - direct.mean).abs() < 1e-12);
        assert!((merged.std() - direct.std()).abs() < 1e-12);
        assert_eq!((merged.min, merged.max), (-4.0, 10.0));
    }
}
