use roboqc_model::{NANOS_PER_SEC, Stream};

use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{FiniteColumn, frame_range, median, percentile_pair, runs, savgol_jerk};
use crate::settings::check_settings;
use roboqc_findings::score::{Component, zone_score};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** The jerk (third derivative of position) of the end-effector
    /// trajectory, estimated with a cubic Savitzky–Golay filter over `window_secs` (raw third
    /// differences amplify sensor noise by fps³ and would flag every episode). With an
    /// end-effector position in metres: the maximum jerk magnitude in m/s³, plus the normalised
    /// jerk (dimensionless, duration- and distance-independent) as a metric. Without one, it
    /// falls back to the joint positions, whose units vary (rad, deg, %), and looks for
    /// **teleop glitches**: a sample that jumps away from its neighbours (its distance to the
    /// rolling median over `glitch_window_secs`) by more than `glitch_fraction` of the joint's
    /// range of motion in the episode (at least the stream's median range) (and well above its sensor noise), grouped into windows —
    /// the signature of tracking loss or a hand-controller jump. Gripper columns are left to
    /// `gripper_never_actuated`. Without joint positions (only actions, which may be deltas)
    /// smoothness is reported as not computable.
    ///
    /// **Why it matters.** Jerky teleoperation teaches jerky, hesitant policies; spikes are
    /// usually tracking glitches that no robot should imitate.
    ///
    /// **Thresholds.** `[checks.excessive_jerk]`: end effector warns above `warn_m_per_s3` (5)
    /// and fails above `fail_m_per_s3` (10, the pipeline guide's threshold). Joint glitches
    /// warn; glitch windows covering more than `spike_fail_fraction` (5%) of the episode fail.
    ///
    /// **How to fix.** Trim or discard the glitch windows reported; check the teleop device's
    /// tracking (line of sight, battery, latency) and the operator's technique. Keep episodes with
    /// isolated spikes only if the windows are trimmed.
    pub struct ExcessiveJerk {
        code: "M001",
        name: "excessive_jerk",
        category: Motion,
        summary: "end-effector jerk (m/s³) or joint-trajectory teleop glitches",
        judges: [],
        scope: Episode,
        settings: ExcessiveJerkSettings,
    }
}

check_settings! {
    /// `[checks.excessive_jerk]`.
    pub struct ExcessiveJerkSettings {
        /// End-effector jerk that warns, m/s³.
        warn_m_per_s3: f64 = 5.0,
        /// End-effector jerk that fails, m/s³ (the pipeline guide: < 10 m/s³).
        fail_m_per_s3: f64 = 10.0,
        /// Smoothing window of the Savitzky–Golay jerk estimate, seconds.
        window_secs: f64 = 0.3,
        /// A joint sample this far from its rolling median, as a share of the joint's range of
        /// motion in the episode, is a teleop glitch.
        glitch_fraction: f64 = 0.1,
        /// Width of the rolling median for glitches, seconds.
        glitch_window_secs: f64 = 0.2,
        /// Fail when spikes cover more than this fraction of the episode.
        spike_fail_fraction: f64 = 0.05,
    }
}

impl Check for ExcessiveJerk {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let episode = cx.episode;
        if let Some((stream, data, dims)) = episode
            .roles
            .ee_position
            .as_ref()
            .and_then(|r| episode.resolve(r))
            && dims.len() == 3
        {
            let columns: Vec<Vec<f64>> = dims.iter().map(|d| data.column(*d)).collect();
            Self::end_effector(cx, stream, &columns, out);
            return;
        }
        let source = episode
            .roles
            .joint_positions
            .as_ref()
            .and_then(|r| episode.resolve(r));
        let Some((stream, data, dims)) = source else {
            out.unavailable(
                Component::Smoothness,
                "no end-effector or joint-position stream identified (set [streams] joint_positions)",
            );
            return;
        };
        // Gripper channels open and close in steps: against a mostly flat channel's median jerk
        // every actuation is a "spike". gripper_never_actuated covers them.
        let gripper_dims: Vec<usize> = episode
            .roles
            .grippers
            .iter()
            .filter(|g| g.stream == stream.name)
            .filter_map(|g| episode.resolve(g))
            .flat_map(|(_, _, dims)| dims)
            .collect();
        let columns: Vec<(usize, Vec<f64>)> = dims
            .iter()
            .filter(|d| !gripper_dims.contains(d))
            .map(|d| (*d, data.column(*d)))
            .collect();
        let finite = cx.numeric.finite_columns(data);
        Self::joints(cx, stream, data.names(), &columns, &finite, out);
    }
}

impl ExcessiveJerk {
    fn window(cx: &EpisodeContext<'_>, stream: &Stream) -> Option<(usize, f64)> {
        let rate = cx.rate_hz(stream)?;
        let thresholds = &cx.settings.spec.checks.excessive_jerk;
        let half = ((thresholds.window_secs * rate / 2.0).round() as usize).max(2);
        Some((half, 1.0 / rate))
    }

    fn end_effector(
        cx: &EpisodeContext<'_>,
        stream: &Stream,
        columns: &[Vec<f64>],
        out: &mut CheckOutput,
    ) {
        let thresholds = &cx.settings.spec.checks.excessive_jerk;
        let Some((half, period)) = Self::window(cx, stream) else {
            return;
        };
        let to_metres = match stream.unit.as_deref() {
            Some("mm") => 1e-3,
            Some("cm") => 1e-2,
            _ => 1.0,
        };
        let jerks: Vec<Vec<f64>> = columns
            .iter()
            .map(|c| {
                savgol_jerk(
                    &c.iter().map(|v| v * to_metres).collect::<Vec<_>>(),
                    half,
                    period,
                )
            })
            .collect();
        let len = jerks.iter().map(Vec::len).min().unwrap_or(0);
        if len == 0 {
            out.unavailable(
                Component::Smoothness,
                "episode too short for a jerk estimate",
            );
            return;
        }
        let magnitude: Vec<f64> = (0..len)
            .map(|i| jerks.iter().map(|j| j[i] * j[i]).sum::<f64>().sqrt())
            .collect();
        let (worst, max) = magnitude
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .fold((0, 0.0), |acc, (i, v)| if v > acc.1 { (i, v) } else { acc });
        // Normalised jerk: sqrt(½ ∫ j² dt · T⁵ / L²), unitless (Hogan & Flash).
        let duration = len as f64 * period;
        let path: f64 = (1..columns[0].len())
            .map(|i| {
                columns
                    .iter()
                    .map(|c| ((c[i] - c[i - 1]) * to_metres).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .filter(|d| d.is_finite())
            .sum();
        if path > 0.0 {
            let integral: f64 = magnitude
                .iter()
                .filter(|v| v.is_finite())
                .map(|v| v * v * period)
                .sum();
            out.metric(
                "normalised_jerk",
                (0.5 * integral * duration.powi(5) / path.powi(2)).sqrt(),
            );
        }
        out.metric("max_jerk_m_per_s3", max);
        out.component(
            Component::Smoothness,
            zone_score(max, thresholds.warn_m_per_s3, thresholds.fail_m_per_s3),
        );
        let Some((severity, limit)) =
            Severity::zone(max, thresholds.warn_m_per_s3, thresholds.fail_m_per_s3)
        else {
            return;
        };
        let row = worst + half;
        out.push(
            Finding::new(
                &Self::INFO,
                severity,
                format!(
                    "end effector {} reaches a jerk of {max:.1} m/s³ (limit {limit} m/s³) at row {row} ({:.2} s)",
                    stream.name,
                    row as f64 * period
                ),
            )
            .stream(&stream.name)
            .measured(max, Some(limit), "m/s^3")
            .range(frame_range(&stream.timestamps.nanos, row, row))
            .hint("jerky teleoperation: check the teleop device's tracking and latency, coach the operator, or trim the jerky segment"),
        );
    }

    #[expect(
        clippy::too_many_lines,
        reason = "one pass: per-joint glitch test, window merging, the finding"
    )]
    fn joints(
        cx: &EpisodeContext<'_>,
        stream: &Stream,
        names: &[String],
        columns: &[(usize, Vec<f64>)],
        finite: &[FiniteColumn],
        out: &mut CheckOutput,
    ) {
        let thresholds = &cx.settings.spec.checks.excessive_jerk;
        let Some(rate) = cx.rate_hz(stream) else {
            return;
        };
        // Joint units differ (rad, deg, %), and a joint's jerk against its own median flags every
        // movement of a joint that mostly rests. A teleop glitch is a jump away from the
        // neighbouring samples and back: a Hampel test on position (distance to the rolling
        // median) against a share of the joint's own range of motion finds exactly that, and a
        // fast but continuous movement stays close to its rolling median.
        let half = ((thresholds.glitch_window_secs * rate / 2.0).round() as usize).max(2);
        let rows = columns.first().map_or(0, |(_, c)| c.len());
        let mut spike = vec![false; rows];
        let mut any_spike = false;
        let mut worst: Option<(f64, usize, usize)> = None; // (share of range, row, dim)
        let mut estimated = false;
        let range_of = |column: &[f64]| match percentile_pair(column, 0.01, 0.99) {
            Some((low, high)) => high - low,
            None => 0.0,
        };
        // A joint that barely moves in this episode has a tiny range, and a sensor wiggle would
        // be a large share of it: judge each joint against at least the stream's median range.
        let ranges: Vec<f64> = columns.iter().map(|(_, c)| range_of(c)).collect();
        let stream_range = median(&ranges).unwrap_or(0.0);
        for ((dim, column), own_range) in columns.iter().zip(&ranges) {
            if column.len() < 2 * half + 1 || *own_range <= 0.0 {
                continue; // a joint that does not move has no glitch to find
            }
            let range = own_range.max(stream_range);
            estimated = true;
            // Interior samples only: at the edges the window is one-sided and a movement that
            // starts or ends the episode would look like a jump.
            // A sample's rolling median is one of the `half` samples either side, each at most
            // `half` steps away: no sample can deviate from it by more than `half` times the
            // largest step. When that bound is under `glitch_fraction * range` (a smooth joint,
            // the common case) no glitch is possible and the rolling median is not needed. The
            // margin covers rounding (the bound is a sum of rounded steps).
            // All finite first (the episode's shared column measurements count every row as
            // finite): then no step is NaN, and a plain comparison finds the same largest step
            // as `f64::max` (steps are `abs()`, so no signed zeros either), without `max`'s NaN
            // handling per step.
            let all_finite = finite
                .get(*dim)
                .is_some_and(|measured| measured.count == column.len() as u64);
            if all_finite {
                let largest_step = largest_step(column);
                if largest_step.is_finite()
                    && half as f64 * largest_step * (1.0 + 1e-9)
                        < thresholds.glitch_fraction * range
                {
                    continue;
                }
            }
            let deviations = rolling_median_deviation(column, half);
            // The floors below only raise the limit above `glitch_fraction * range`: when no
            // deviation exceeds that (a clean joint, the common case) there is nothing to find
            // and their two medians are not needed.
            let largest = deviations
                .iter()
                .copied()
                .filter(|deviation| deviation.is_finite())
                .fold(0.0, f64::max);
            if largest <= thresholds.glitch_fraction * range {
                continue;
            }
            // Two floors keep noise from "glitching": sensor noise (robust spread of the
            // deviations) and the column's typical non-zero step, which for a quantised joint
            // that flickers between two encoder counts is the whole of its range.
            let noise = median(&deviations[half..column.len() - half]).unwrap_or(0.0) * 1.4826;
            let mut steps: Vec<f64> = Vec::with_capacity(column.len());
            steps.extend(
                column
                    .windows(2)
                    .map(|pair| (pair[1] - pair[0]).abs())
                    .filter(|step| *step > 0.0),
            );
            let typical_step = median(&steps).unwrap_or(0.0);
            let limit = (thresholds.glitch_fraction * range)
                .max(8.0 * noise)
                .max(3.0 * typical_step);
            for (i, deviation) in deviations.iter().enumerate() {
                if deviation.is_finite() && *deviation > limit {
                    spike[i] = true;
                    any_spike = true;
                    let share = deviation / range;
                    if worst.is_none_or(|(r, _, _)| share > r) {
                        worst = Some((share, i, *dim));
                    }
                }
            }
        }
        if !estimated {
            out.unavailable(
                Component::Smoothness,
                "too few samples or no motion for a jerk estimate",
            );
            return;
        }
        // Spikes closer than one window belong to one glitch.
        let mut windows: Vec<(usize, usize)> = Vec::new();
        // Most episodes have no spike: then no run bookkeeping (nor a scan of the flags).
        let spikes = if any_spike {
            runs(rows, |i| spike[i])
        } else {
            Vec::new()
        };
        for (start, end) in spikes {
            match windows.last_mut() {
                Some(last) if start <= last.1 + 2 * half => last.1 = end,
                _ => windows.push((start, end)),
            }
        }
        let covered: usize = windows
            .iter()
            .map(|(s, e)| e - s + 1 + 2 * half)
            .sum::<usize>()
            .min(rows);
        let fraction = covered as f64 / rows.max(1) as f64;
        out.metric("jerk_spike_windows", windows.len() as f64);
        out.component(
            Component::Smoothness,
            zone_score(fraction, 0.0, thresholds.spike_fail_fraction),
        );
        let Some((share, row, dim)) = worst else {
            return;
        };
        let severity = if fraction > thresholds.spike_fail_fraction {
            Severity::Fail
        } else {
            Severity::Warn
        };
        let nanos = &stream.timestamps.nanos;
        let at = |i: usize| {
            nanos
                .get(i)
                .zip(nanos.first())
                .map_or(0.0, |(t, t0)| (t - t0) as f64 / NANOS_PER_SEC)
        };
        let listed: Vec<String> = windows
            .iter()
            .take(5)
            .map(|(s, e)| {
                format!(
                    "{:.2}–{:.2} s",
                    at(s.saturating_sub(half)),
                    at((e + half).min(rows - 1))
                )
            })
            .collect();
        let name = names.get(dim).map_or("?", String::as_str);
        let (first, last) = (
            windows.first().map_or(row, |w| w.0),
            windows.last().map_or(row, |w| w.1),
        );
        out.push(
            Finding::new(
                &Self::INFO,
                severity,
                format!(
                    "{} has {} teleop glitch window(s) covering {:.1}% of the episode ({}); the worst, {}[{dim}] ({name}) at row {row}, jumps {:.0}% of its range of motion away from its neighbours",
                    stream.name,
                    windows.len(),
                    fraction * 100.0,
                    listed.join(", "),
                    stream.name,
                    share * 100.0
                ),
            )
            .stream(format!("{}[{dim}]", stream.name))
            .measured(fraction, Some(thresholds.spike_fail_fraction), "ratio")
            .range(frame_range(nanos, first.saturating_sub(half), (last + half).min(rows.saturating_sub(1))))
            .hint("teleop glitches (tracking loss, controller jumps): trim these windows or discard the episode, and check the teleop device's tracking"),
        );
    }
}

/// The largest `|x[i + 1] - x[i]|` of a column of finite values (0 for fewer than two), as
/// `fold(0.0, |largest, step| if step > largest { step } else { largest })` over the steps in
/// order finds it. Steps of finite values are never NaN and, being `abs()`, never `-0.0`, so
/// the largest is one number whatever the order the steps are compared in: four lanes side
/// by side (which the compiler vectorises; the fold in order was a chain of dependent
/// `maxsd`, the costliest loop of the check), then the lanes and the few steps left over.
fn largest_step(column: &[f64]) -> f64 {
    let larger = |largest: f64, step: f64| if step > largest { step } else { largest };
    let (Some(earlier), Some(later)) = (
        column.get(..column.len().saturating_sub(1)),
        column.get(1..),
    ) else {
        return 0.0;
    };
    let (earlier_blocks, earlier_rest) = earlier.as_chunks::<4>();
    let (later_blocks, later_rest) = later.as_chunks::<4>();
    let mut lanes = [0.0_f64; 4];
    for (a, b) in earlier_blocks.iter().zip(later_blocks) {
        for j in 0..4 {
            lanes[j] = larger(lanes[j], (b[j] - a[j]).abs());
        }
    }
    let rest = earlier_rest
        .iter()
        .zip(later_rest)
        .map(|(a, b)| (b - a).abs())
        .fold(0.0, larger);
    lanes.into_iter().fold(rest, larger)
}

/// `|x[i] - median(x[i-half..=i+half])|` for interior samples, 0 at the edges. The window is
/// kept sorted as it slides instead of selecting the median afresh: this is the hot loop of the
/// check. Values are kept as their `f64::total_cmp` keys (integers in the same order), so the
/// slide is integer compares and swaps: the outgoing value is overwritten by the incoming one,
/// which then bubbles to its place (a window is 7 samples at 30 Hz; the cost is linear in it,
/// as a shifting insert would be, without the binary searches and `memmove` calls). The median
/// is the same value as a selection's: the `half`-th of the window in `total_cmp` order.
fn rolling_median_deviation(column: &[f64], half: usize) -> Vec<f64> {
    let mut out = vec![0.0; column.len()];
    let width = 2 * half + 1;
    if column.len() < width {
        return out;
    }
    let mut window: Vec<i64> = column[..width].iter().map(|v| order_key(*v)).collect();
    window.sort_unstable();
    for i in half..column.len() - half {
        if i > half
            && !slide(
                &mut window,
                order_key(column[i - half - 1]),
                order_key(column[i + half]),
            )
        {
            window.clear();
            window.extend(column[i - half..=i + half].iter().map(|v| order_key(*v)));
            window.sort_unstable();
        }
        let deviation = (column[i] - from_order_key(window[half])).abs();
        out[i] = if deviation.is_finite() {
            deviation
        } else {
            0.0
        };
    }
    out
}

/// An integer whose order is `f64::total_cmp`'s (the transform `total_cmp` itself uses):
/// negative values have their magnitude bits flipped.
fn order_key(value: f64) -> i64 {
    flip_negative_magnitude(value.to_bits().cast_signed())
}

/// The value of an [`order_key`] (the transform is its own inverse: the sign bit is kept).
fn from_order_key(key: i64) -> f64 {
    f64::from_bits(flip_negative_magnitude(key).cast_unsigned())
}

fn flip_negative_magnitude(bits: i64) -> i64 {
    bits ^ ((bits >> 63).cast_unsigned() >> 1).cast_signed()
}

/// Replaces one `outgoing` key of the sorted `window` by `incoming`, keeping it sorted;
/// `false` (window unchanged) if `outgoing` is not in it. Keys compare equal only when the
/// values are identical bit for bit, so the outgoing sample is found exactly.
fn slide(window: &mut [i64], outgoing: i64, incoming: i64) -> bool {
    let Some(mut at) = window.iter().position(|&key| key == outgoing) else {
        return false;
    };
    window[at] = incoming;
    while at > 0 && window[at - 1] > window[at] {
        window.swap(at - 1, at);
        at -= 1;
    }
    while at + 1 < window.len() && window[at + 1] < window[at] {
        window.swap(at, at + 1);
        at += 1;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn largest_step_equals_the_fold_in_order() {
        let in_order = |column: &[f64]| {
            column
                .windows(2)
                .map(|pair| (pair[1] - pair[0]).abs())
                .fold(
                    0.0,
                    |largest, step| if step > largest { step } else { largest },
                )
        };
        let mut next = crate::series::uniform_sequence(13_u64);
        let mut column: Vec<f64> = (0..40)
            .map(|_| (next() * 8.0).round() / 4.0 - 1.0)
            .collect();
        column[7] = -0.0;
        column[8] = 0.0;
        column[20] = f64::MAX;
        column[21] = -f64::MAX; // a step that overflows to +inf
        for len in 0..column.len() {
            let slice = &column[..len];
            assert_eq!(
                largest_step(slice).to_bits(),
                in_order(slice).to_bits(),
                "{len}"
            );
        }
        let flat = [-0.0, 0.0, -0.0, 0.0, 0.0, -0.0];
        assert_eq!(largest_step(&flat).to_bits(), 0.0_f64.to_bits());
        assert_eq!(largest_step(&[5.0]).to_bits(), 0.0_f64.to_bits());
    }

    /// The selection per sample that the sliding window replaces.
    fn by_selection(column: &[f64], half: usize) -> Vec<f64> {
        let mut out = vec![0.0; column.len()];
        for i in half..column.len().saturating_sub(half) {
            let mut window = column[i - half..=i + half].to_vec();
            let (_, middle, _) = window.select_nth_unstable_by(half, f64::total_cmp);
            let deviation = (column[i] - *middle).abs();
            out[i] = if deviation.is_finite() {
                deviation
            } else {
                0.0
            };
        }
        out
    }

    #[test]
    fn sliding_median_equals_selection() {
        let mut next = crate::series::uniform_sequence(7_u64);
        let mut column: Vec<f64> = (0..400).map(|_| (next() * 8.0).round() / 4.0).collect();
        column[10] = f64::NAN;
        column[11] = -0.0;
        column[12] = 0.0;
        column[200] = f64::INFINITY;
        column[201] = f64::NEG_INFINITY;
        column[300] = -f64::NAN;
        for half in [1, 2, 3, 5, 10] {
            for len in [0, 2 * half, 2 * half + 1, 2 * half + 2, 57, 400] {
                let slice = &column[..len];
                let (a, b) = (
                    rolling_median_deviation(slice, half),
                    by_selection(slice, half),
                );
                assert!(
                    a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()) && a.len() == b.len(),
                    "half {half}, len {len}"
                );
            }
        }
    }
}
