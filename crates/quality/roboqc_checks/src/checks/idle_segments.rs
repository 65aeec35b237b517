use crate::check::{Check, CheckInfo, CheckOutput, EpisodeContext, declare_check};
use crate::finding::{Finding, Severity};
use crate::series::{frame_range, percentile, row_blocks, runs};

declare_check! {
    /// **What it checks.** Stretches where the robot does not move: dead time at the start and
    /// end (with a suggested trim range) and long pauses in the middle. Speed is the norm of the
    /// joint-position (else action) change per second, smoothed over 0.2 s; a row is idle when
    /// its speed is below `speed_fraction` of the episode's 95th-percentile speed, which makes
    /// the check independent of units (rad, deg, %).
    ///
    /// **Why it matters.** Idle frames teach the policy to stand still; long pauses mid-task are
    /// hesitation the guides count as low demonstration quality.
    ///
    /// **Thresholds.** `[checks.idle_segments]`: idle at the start or end longer than
    /// `edge_warn_secs` (1 s) warns, a pause longer than `pause_warn_secs` (3 s) warns, idle time
    /// above `fail_fraction` (60%) of the episode fails. An episode with no motion at all fails.
    ///
    /// **How to fix.** Trim the reported ranges before training (start recording when the
    /// operator is ready, stop when the task is done); review episodes with long pauses.
    pub struct IdleSegments {
        code: "M003",
        name: "idle_segments",
        category: Motion,
        summary: "dead time at start/end and long pauses, with a trim range",
    }
}

impl Check for IdleSegments {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    #[expect(
        clippy::too_many_lines,
        reason = "one pass that reports three kinds of idle time"
    )]
    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let thresholds = &cx.settings.spec.checks.idle_segments;
        let episode = cx.episode;
        let Some((stream, data, dims)) = episode
            .roles
            .joint_positions
            .as_ref()
            .or(episode.roles.action.as_ref())
            .and_then(|r| episode.resolve(r))
        else {
            return;
        };
        let Some(rate) = cx.rate_hz(stream) else {
            return;
        };
        let rows = data.rows();
        if rows < 3 {
            return;
        }
        // Consecutive rows as pairs of slices (no per-row `Option` or offset arithmetic); the
        // sum is the same expression, in the same order, on the same values.
        let width = data.dims();
        let pairs = data
            .values()
            .chunks_exact(width)
            .zip(data.values().chunks_exact(width).skip(1));
        let consecutive = dims.first().and_then(|&first| {
            let end = first + dims.len();
            let all = dims.iter().enumerate().all(|(i, &d)| d == first + i);
            (all && end <= width).then_some(first..end)
        });
        let raw: Vec<f64> = if let Some(range) = consecutive {
            // The usual case (a whole vector or a slice of it): sub-slices, no index per value;
            // for the joint vectors of common arms (6 or 7 columns) a width known at compile time.
            match range.len() {
                6 => fixed_width_speeds::<6>(data.values(), width, range.start, rate),
                7 => fixed_width_speeds::<7>(data.values(), width, range.start, rate),
                _ => consecutive_speeds(data.values(), width, range, rate),
            }
        } else {
            pairs
                .map(|(a, b)| {
                    let norm: f64 = dims
                        .iter()
                        .map(|d| (b[*d] - a[*d]).powi(2))
                        .filter(|v| v.is_finite())
                        .sum();
                    norm.sqrt() * rate
                })
                .collect()
        };
        let half = ((0.1 * rate).round() as usize).max(1);
        let speed = centred_means(&raw, half);
        let nanos = &stream.timestamps.nanos;
        let p95 = percentile(&speed, 0.95).unwrap_or(0.0);
        if p95 <= 0.0 {
            out.push(
                Finding::new(&Self::INFO, Severity::Fail, format!("{} does not move at all over {rows} rows", stream.name))
                    .stream(&stream.name)
                    .measured(1.0, Some(thresholds.fail_fraction), "ratio")
                    .range(frame_range(nanos, 0, rows - 1))
                    .hint("nothing was demonstrated: check that the robot state was recorded, and discard the episode"),
            );
            return;
        }
        let threshold = thresholds.speed_fraction * p95;
        // speed[i] is the motion from row i to row i + 1.
        let idle = runs(speed.len(), |i| speed[i] < threshold);
        let secs = |(start, end): (usize, usize)| (end + 1 - start) as f64 / rate;
        let idle_secs: f64 = idle.iter().map(|r| secs(*r)).sum();
        let fraction = idle_secs / (speed.len() as f64 / rate);
        out.metric("idle_fraction", fraction);
        let last = speed.len() - 1;
        for &(start, end) in &idle {
            let length = secs((start, end));
            let (label, limit, trim) = if start == 0 && end == last {
                continue; // the whole episode: the fail below says it
            } else if start == 0 {
                (
                    "at the start",
                    thresholds.edge_warn_secs,
                    format!("trim rows 0–{end}"),
                )
            } else if end == last {
                (
                    "at the end",
                    thresholds.edge_warn_secs,
                    format!("trim rows {}–{}", start + 1, rows - 1),
                )
            } else {
                (
                    "in the middle",
                    thresholds.pause_warn_secs,
                    "review whether the pause is hesitation; cut it if so".to_owned(),
                )
            };
            if length <= limit {
                continue;
            }
            let (first_row, last_row) = if end == last {
                (start + 1, rows - 1)
            } else {
                (start, end)
            };
            out.push(
                Finding::new(
                    &Self::INFO,
                    Severity::Warn,
                    format!(
                        "{} is idle for {length:.1} s {label} (rows {first_row}–{last_row}; speed below {:.0}% of its 95th percentile)",
                        stream.name,
                        thresholds.speed_fraction * 100.0
                    ),
                )
                .stream(&stream.name)
                .measured(length, Some(limit), "s")
                .range(frame_range(nanos, first_row, last_row))
                .hint(format!("{trim} before training; start recording when the operator is ready and stop when the task is done")),
            );
        }
        if fraction > thresholds.fail_fraction {
            out.push(
                Finding::new(
                    &Self::INFO,
                    Severity::Fail,
                    format!("{} is idle for {:.0}% of the episode ({idle_secs:.1} s)", stream.name, fraction * 100.0),
                )
                .stream(&stream.name)
                .measured(fraction, Some(thresholds.fail_fraction), "ratio")
                .hint("mostly idle: discard the episode or trim it to the part where the task happens"),
            );
        }
    }
}

/// For each pair of consecutive rows of row-major `[rows, dims]` values: the norm of the step
/// over the columns `range`, times `rate`. The finite squared steps are summed in column order
/// (`Iterator::sum`, which starts from `-0.0`).
fn consecutive_speeds(
    values: &[f64],
    dims: usize,
    range: std::ops::Range<usize>,
    rate: f64,
) -> Vec<f64> {
    values
        .chunks_exact(dims)
        .zip(values.chunks_exact(dims).skip(1))
        .map(|(a, b)| {
            let norm: f64 = b[range.clone()]
                .iter()
                .zip(&a[range.clone()])
                .map(|(b, a)| (b - a).powi(2))
                .filter(|v| v.is_finite())
                .sum();
            norm.sqrt() * rate
        })
        .collect()
}

/// [`consecutive_speeds`] for the `N` columns from `first`, with the same operations in the
/// same order (each sum starts from `-0.0` as `Iterator::sum` does): with `N` known at
/// compile time the per-row loop unrolls, where the run-time range cost a loop set-up and
/// three bounds checks per row. (Replacing a non-finite square by `-0.0` instead of skipping
/// it, to compute the squares side by side, compiled to the same instructions.)
fn fixed_width_speeds<const N: usize>(
    values: &[f64],
    dims: usize,
    first: usize,
    rate: f64,
) -> Vec<f64> {
    let mut rows = row_blocks::<N>(values, dims, first);
    let Some(mut previous) = rows.next() else {
        return Vec::new();
    };
    let mut speeds = Vec::with_capacity(values.len() / dims.max(1));
    for row in rows {
        let mut norm = -0.0;
        for j in 0..N {
            let square = (row[j] - previous[j]).powi(2);
            if square.is_finite() {
                norm += square;
            }
        }
        speeds.push(norm.sqrt() * rate);
        previous = row;
    }
    speeds
}

/// The mean of each value's window `i - half..=i + half` (cut at the ends), each summed in
/// order. The interior windows come from `windows`, without the per-row clamping of the edge
/// windows (which made the smoothing cost as much as the speeds themselves).
fn centred_means(values: &[f64], half: usize) -> Vec<f64> {
    let len = values.len();
    let mean = |window: &[f64]| window.iter().sum::<f64>() / window.len() as f64;
    let clamped = |i: usize| mean(&values[i.saturating_sub(half)..(i + half + 1).min(len)]);
    let width = 2 * half + 1;
    if len < width {
        return (0..len).map(clamped).collect();
    }
    let mut means = Vec::with_capacity(len);
    means.extend((0..half).map(clamped));
    means.extend(values.windows(width).map(mean));
    means.extend((len - half..len).map(clamped));
    means
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each window clamped and averaged on its own, as the speed smoothing was written first.
    fn clamped_means(values: &[f64], half: usize) -> Vec<f64> {
        (0..values.len())
            .map(|i| {
                let window = &values[i.saturating_sub(half)..(i + half + 1).min(values.len())];
                window.iter().sum::<f64>() / window.len() as f64
            })
            .collect()
    }

    #[test]
    fn fixed_width_speeds_equal_the_general_loop() {
        let mut next = crate::series::uniform_sequence(5_u64);
        let dims = 9;
        let mut values: Vec<f64> = (0..dims * 30).map(|_| next() * 4.0 - 2.0).collect();
        values[dims * 3 + 2] = f64::NAN;
        values[dims * 7 + 4] = f64::INFINITY;
        values[dims * 8 + 4] = f64::INFINITY;
        values[dims * 11 + 1] = f64::MAX;
        // A row equal to the one before: every square is +0.0 (the sum from -0.0 is +0.0).
        let (before, after) = values.split_at_mut(dims * 20);
        after[..dims].copy_from_slice(&before[dims * 19..]);
        let bits = |speeds: Vec<f64>| speeds.into_iter().map(f64::to_bits).collect::<Vec<_>>();
        for rows in [0, 1, 2, 3, 30] {
            let values = &values[..dims * rows];
            for first in [0, 1, 2] {
                assert_eq!(
                    bits(fixed_width_speeds::<6>(values, dims, first, 30.0)),
                    bits(consecutive_speeds(values, dims, first..first + 6, 30.0)),
                    "6 columns from {first}, {rows} rows"
                );
                assert_eq!(
                    bits(fixed_width_speeds::<7>(values, dims, first, 30.0)),
                    bits(consecutive_speeds(values, dims, first..first + 7, 30.0)),
                    "7 columns from {first}, {rows} rows"
                );
            }
        }
        // All of a row's steps non-finite: the empty sum is -0.0, and so is its root.
        let nan_rows = [f64::NAN; 12];
        assert_eq!(
            bits(fixed_width_speeds::<6>(&nan_rows, 6, 0, 30.0)),
            vec![(-0.0_f64).to_bits()]
        );
    }

    #[test]
    fn centred_means_equal_clamped_windows() {
        let values: Vec<f64> = (0..40)
            .map(|i| match i {
                5 => f64::NAN,
                9 => -0.0,
                13 => f64::INFINITY,
                _ => f64::from(i * 7 % 11) * 0.1 - 0.3,
            })
            .collect();
        let bits = |means: Vec<f64>| means.into_iter().map(f64::to_bits).collect::<Vec<_>>();
        for half in [1, 2, 3, 5, 19, 20, 40] {
            for len in [0, 1, 2, 3, 2 * half, 2 * half + 1, 2 * half + 2, 40] {
                let slice = &values[..len.min(values.len())];
                assert_eq!(
                    bits(centred_means(slice, half)),
                    bits(clamped_means(slice, half)),
                    "half {half}, len {len}"
                );
            }
        }
        assert_eq!(centred_means(&[-0.0], 1)[0].to_bits(), (-0.0_f64).to_bits());
        assert!(centred_means(&[], 2).is_empty());
    }
}
