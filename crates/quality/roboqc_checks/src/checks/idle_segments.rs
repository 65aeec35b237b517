use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{FiniteColumn, frame_range, percentile, row_blocks, runs};
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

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
        judges: [],
        scope: Episode,
        settings: IdleSegmentsSettings,
    }
}

check_settings! {
    /// `[checks.idle_segments]`.
    pub struct IdleSegmentsSettings {
        /// Below this fraction of the episode's 95th-percentile speed counts as idle.
        speed_fraction: f64 = 0.05,
        /// Idle at the start or end longer than this warns, seconds.
        edge_warn_secs: f64 = 1.0,
        /// A pause in the middle longer than this warns, seconds.
        pause_warn_secs: f64 = 3.0,
        /// Fail when idle time exceeds this fraction of the episode.
        fail_fraction: f64 = 0.6,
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
            let finite_squares = squares_are_finite(&cx.numeric.finite_columns(data), &range, rows);
            let values = data.values();
            match (range.len(), finite_squares) {
                (6, true) => fixed_width_speeds::<6, true>(values, width, range.start, rate),
                (6, false) => fixed_width_speeds::<6, false>(values, width, range.start, rate),
                (7, true) => fixed_width_speeds::<7, true>(values, width, range.start, rate),
                (7, false) => fixed_width_speeds::<7, false>(values, width, range.start, rate),
                _ => consecutive_speeds(values, width, range, rate),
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

/// Whether every squared step of the columns `range` is finite, from the episode's shared
/// column measurements: every one of the `rows` values is finite and each column's span
/// (largest minus smallest, rounded up or down like any step, which is at most the span) is
/// at most `1e154`, whose square is finite. Then [`fixed_width_speeds`] needs no test per
/// square.
fn squares_are_finite(
    columns: &[FiniteColumn],
    range: &std::ops::Range<usize>,
    rows: usize,
) -> bool {
    columns.get(range.clone()).is_some_and(|columns| {
        columns
            .iter()
            .all(|column| column.count == rows as u64 && column.max - column.min <= 1e154)
    })
}

/// [`consecutive_speeds`] for the `N` columns from `first`, with the same operations in the
/// same order (each sum starts from `-0.0` as `Iterator::sum` does): with `N` known at
/// compile time the per-row loop unrolls, where the run-time range cost a loop set-up and
/// three bounds checks per row. (Replacing a non-finite square by `-0.0` instead of skipping
/// it, to compute the squares side by side, compiled to the same instructions.)
/// `FINITE_SQUARES`: every square is known to be finite ([`squares_are_finite`]), so none is
/// tested (the test was a third of the instructions per column).
fn fixed_width_speeds<const N: usize, const FINITE_SQUARES: bool>(
    values: &[f64],
    dims: usize,
    first: usize,
    rate: f64,
) -> Vec<f64> {
    let speed = |previous: &[f64; N], row: &[f64; N]| {
        let mut norm = -0.0;
        for j in 0..N {
            let square = (row[j] - previous[j]).powi(2);
            if FINITE_SQUARES || square.is_finite() {
                norm += square;
            }
        }
        norm.sqrt() * rate
    };
    if dims == N && first == 0 {
        // Rows exactly `N` wide (the whole joint vector): consecutive rows straight from
        // `as_chunks`, collected into an allocation of the exact size, without a slice and a
        // length check per row or a capacity check per push.
        let (rows, _) = values.as_chunks::<N>();
        return rows
            .iter()
            .zip(rows.iter().skip(1))
            .map(|(previous, row)| speed(previous, row))
            .collect();
    }
    let mut rows = row_blocks::<N>(values, dims, first);
    let Some(mut previous) = rows.next() else {
        return Vec::new();
    };
    let mut speeds = Vec::with_capacity(values.len() / dims.max(1));
    for row in rows {
        speeds.push(speed(previous, row));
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
    // The interior windows' sums side by side: each is still `-0.0 + v[i] + v[i + 1] + …` in
    // that order, as `Iterator::sum` adds a window, but one offset at a time over all windows,
    // a loop without a dependency from one window to the next that the compiler vectorises.
    let windows = len - width + 1;
    means.resize(half + windows, -0.0);
    let sums = &mut means[half..];
    for offset in 0..width {
        for (sum, value) in sums.iter_mut().zip(&values[offset..]) {
            *sum += value;
        }
    }
    for sum in sums {
        *sum /= width as f64;
    }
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
                    bits(fixed_width_speeds::<6, false>(values, dims, first, 30.0)),
                    bits(consecutive_speeds(values, dims, first..first + 6, 30.0)),
                    "6 columns from {first}, {rows} rows"
                );
                assert_eq!(
                    bits(fixed_width_speeds::<7, false>(values, dims, first, 30.0)),
                    bits(consecutive_speeds(values, dims, first..first + 7, 30.0)),
                    "7 columns from {first}, {rows} rows"
                );
            }
        }
        // Rows exactly as wide as the block (the `as_chunks` path), with the same values.
        for width in [6, 7] {
            let rows: Vec<f64> = values
                .chunks_exact(dims)
                .flat_map(|row| row[1..=width].iter().copied())
                .collect();
            for rows_taken in [0, 1, 2, 30] {
                let rows = &rows[..width * rows_taken];
                let (fixed, general) = if width == 6 {
                    (
                        fixed_width_speeds::<6, false>(rows, 6, 0, 30.0),
                        consecutive_speeds(rows, 6, 0..6, 30.0),
                    )
                } else {
                    (
                        fixed_width_speeds::<7, false>(rows, 7, 0, 30.0),
                        consecutive_speeds(rows, 7, 0..7, 30.0),
                    )
                };
                assert_eq!(
                    bits(fixed),
                    bits(general),
                    "{width} wide, {rows_taken} rows"
                );
            }
        }
        // All of a row's steps non-finite: the empty sum is -0.0, and so is its root.
        let nan_rows = [f64::NAN; 12];
        assert_eq!(
            bits(fixed_width_speeds::<6, false>(&nan_rows, 6, 0, 30.0)),
            vec![(-0.0_f64).to_bits()]
        );
    }

    #[test]
    fn speeds_without_the_finite_test_when_the_measures_allow_it() {
        let mut next = crate::series::uniform_sequence(8_u64);
        let dims = 8;
        let mut values: Vec<f64> = (0..dims * 40).map(|_| next() * 4.0 - 2.0).collect();
        // Zeros of both signs, and a row equal to the one before (every square +0.0).
        values[dims * 2 + 1] = -0.0;
        values[dims * 3 + 1] = 0.0;
        let (before, after) = values.split_at_mut(dims * 10);
        after[..dims].copy_from_slice(&before[dims * 9..]);
        let bits = |speeds: Vec<f64>| speeds.into_iter().map(f64::to_bits).collect::<Vec<_>>();
        let all: Vec<usize> = (0..dims).collect();
        for rows in [0, 1, 2, 40] {
            let values = &values[..dims * rows];
            let columns = crate::series::finite_columns(values, dims, &all);
            for first in [0, 1] {
                assert!(squares_are_finite(&columns, &(first..first + 7), rows));
                if first == 0 {
                    // Whole rows (the `as_chunks` path).
                    let whole: Vec<f64> = values
                        .chunks_exact(dims)
                        .flat_map(|row| row[..7].iter().copied())
                        .collect();
                    assert_eq!(
                        bits(fixed_width_speeds::<7, true>(&whole, 7, 0, 30.0)),
                        bits(consecutive_speeds(&whole, 7, 0..7, 30.0)),
                    );
                }
                assert_eq!(
                    bits(fixed_width_speeds::<6, true>(values, dims, first, 30.0)),
                    bits(consecutive_speeds(values, dims, first..first + 6, 30.0)),
                );
                assert_eq!(
                    bits(fixed_width_speeds::<7, true>(values, dims, first, 30.0)),
                    bits(consecutive_speeds(values, dims, first..first + 7, 30.0)),
                );
            }
        }
        // A non-finite value, or a span whose squared steps could overflow: the test stays.
        let measure = |values: &[f64]| crate::series::finite_columns(values, 2, &[0, 1]);
        let rows_of = |values: &[f64]| values.len() / 2;
        for values in [
            [1.0, 2.0, f64::NAN, 3.0],
            [1.0, 2.0, f64::INFINITY, 3.0],
            [1.0, 2.0, -2e154, 2e154],
            [1.0, f64::MAX, 1.0, -f64::MAX],
        ] {
            assert!(!squares_are_finite(
                &measure(&values),
                &(0..2),
                rows_of(&values)
            ));
        }
        let fine = [1.0, 2.0, -5e153, 5e153];
        assert!(squares_are_finite(&measure(&fine), &(0..2), 2));
        // Columns beyond the measured ones: not known.
        assert!(!squares_are_finite(&measure(&fine), &(1..3), 2));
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
