//! Small numeric building blocks the checks share: robust statistics, the Savitzky–Golay jerk
//! estimate, runs of samples, nearest-timestamp matching. Written here because they are a few
//! lines each on plain slices and no crate offers them without an ndarray/polars detour.

use roboqc_model::NANOS_PER_SEC;

use roboqc_findings::FrameRange;

/// The finite values, copied into one allocation of the right size (collecting a filter grows
/// the vector step by step, which cost more than the selection that follows).
fn finite_copy(values: &[f64]) -> Vec<f64> {
    let mut finite = Vec::with_capacity(values.len());
    finite.extend(values.iter().copied().filter(|v| v.is_finite()));
    finite
}

/// Median of finite values (`None` when there are none).
pub fn median(values: &[f64]) -> Option<f64> {
    percentile(values, 0.5)
}

/// The `q`-quantile (0..=1) of finite values, by linear interpolation between the two ranks
/// around `q × (count − 1)` (NumPy's default). One copy and `select_nth_unstable_by` (O(n)),
/// not a sort: medians and percentiles run per column per episode.
pub fn percentile(values: &[f64], q: f64) -> Option<f64> {
    let mut finite = finite_copy(values);
    let (rank, fraction) = rank_of(finite.len(), q)?;
    let (_, a, above) = finite.select_nth_unstable_by(rank, f64::total_cmp);
    Some(toward_next(*a, above, fraction))
}

/// The rank and the fraction towards the next rank of the `q`-quantile of `count` values.
fn rank_of(count: usize, q: f64) -> Option<(usize, f64)> {
    let last = count.checked_sub(1)?;
    let position = q.clamp(0.0, 1.0) * last as f64;
    let rank = (position.floor() as usize).min(last);
    Some((rank, position - rank as f64))
}

/// `a`, the value at some rank, moved `fraction` (0..1) of the way to the next rank's value:
/// the smallest of `above`, the values ranked after it (as a selection leaves them).
fn toward_next(a: f64, above: &[f64], fraction: f64) -> f64 {
    let b = if fraction > 0.0 {
        above.iter().copied().fold(f64::INFINITY, f64::min)
    } else {
        a
    };
    a + (b - a) * fraction
}

/// The `q_low`- and `q_high`-quantiles of finite values, each exactly as [`percentile`]
/// computes it, from one copy: the high quantile is selected among the values the first
/// selection left above the low one.
pub fn percentile_pair(values: &[f64], q_low: f64, q_high: f64) -> Option<(f64, f64)> {
    let mut finite = finite_copy(values);
    let (low, fraction_low) = rank_of(finite.len(), q_low)?;
    let (high, fraction_high) = rank_of(finite.len(), q_high)?;
    if high < low {
        return Some((percentile(values, q_low)?, percentile(values, q_high)?));
    }
    let (_, a, above) = finite.select_nth_unstable_by(low, f64::total_cmp);
    let a = *a;
    let first = toward_next(a, above, fraction_low);
    let second = if high == low {
        toward_next(a, above, fraction_high)
    } else {
        let (_, b, above_b) = above.select_nth_unstable_by(high - low - 1, f64::total_cmp);
        toward_next(*b, above_b, fraction_high)
    };
    Some((first, second))
}

/// The finite values of one column: how many, their sum (in row order), minimum and maximum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiniteColumn {
    /// Number of finite values.
    pub count: u64,
    /// Their sum, added in row order.
    pub sum: f64,
    /// The smallest (+inf when there is none).
    pub min: f64,
    /// The largest (-inf when there is none).
    pub max: f64,
}

/// [`FiniteColumn`] of each of `columns` (each below `dims`) of row-major `[rows, dims]`
/// values, in one row-major pass. Each statistic sits in its own array and there is no branch
/// per value (a non-finite value adds 0 and counts as ±inf for the extremes), so the loop
/// vectorises across the columns: walking each column with a stride cost more than the sums.
/// Columns at or above `dims` come back empty.
pub fn finite_columns(values: &[f64], dims: usize, columns: &[usize]) -> Vec<FiniteColumn> {
    if let Some(blocks) = column_blocks(dims, columns) {
        let mut out = Vec::with_capacity(columns.len());
        for (first, width) in blocks {
            match width {
                4 => out.extend(block_columns::<4>(values, dims, first)),
                2 => out.extend(block_columns::<2>(values, dims, first)),
                _ => out.extend(block_columns::<1>(values, dims, first)),
            }
        }
        return out;
    }
    finite_columns_any(values, dims, columns)
}

/// [`finite_block`] of columns `first..first + W`, by [`dense_block`] when that is exact.
///
/// Nearly always every value is finite, and then the statistics need no per-value masking.
/// Rather than count the finite values first (a pass over the values that cost as much as the
/// statistics), the unmasked pass itself tells: a sum in which a NaN or an infinity took part
/// is NaN or infinite and stays so, so a finite sum means every value of its column was
/// finite. A column whose sum is not finite (a non-finite value, or finite values whose sum
/// overflows) is measured again with the masks.
fn block_columns<const W: usize>(values: &[f64], dims: usize, first: usize) -> [FiniteColumn; W] {
    let dense = dense_block::<W>(values, dims, first);
    if dense.iter().all(|column| column.sum.is_finite()) {
        dense
    } else {
        finite_block::<W>(values, dims, first)
    }
}

/// [`finite_columns`] for any list of columns.
fn finite_columns_any(values: &[f64], dims: usize, columns: &[usize]) -> Vec<FiniteColumn> {
    let mut counts = vec![0_u64; columns.len()];
    let mut sums = vec![0.0; columns.len()];
    let mut lows = vec![f64::INFINITY; columns.len()];
    let mut highs = vec![f64::NEG_INFINITY; columns.len()];
    if dims > 0 && columns.iter().all(|&column| column < dims) {
        for row in values.chunks_exact(dims) {
            for ((((count, sum), low), high), &column) in counts
                .iter_mut()
                .zip(sums.iter_mut())
                .zip(lows.iter_mut())
                .zip(highs.iter_mut())
                .zip(columns)
            {
                let value = row[column];
                let finite = value.is_finite();
                *count += u64::from(finite);
                *sum += if finite { value } else { 0.0 };
                let for_low = if finite { value } else { f64::INFINITY };
                let for_high = if finite { value } else { f64::NEG_INFINITY };
                *low = if for_low < *low { for_low } else { *low };
                *high = if for_high > *high { for_high } else { *high };
            }
        }
    }
    counts
        .into_iter()
        .zip(sums)
        .zip(lows)
        .zip(highs)
        .map(|(((count, sum), min), max)| FiniteColumn {
            count,
            sum,
            min,
            max,
        })
        .collect()
}

/// Consecutive `columns` (`c, c + 1, …`, all below `dims`, the usual case: a whole vector or a
/// slice of it) as blocks of 4, 2 and 1 columns, `(first column, width)`; `None` otherwise.
///
/// A block of a width known at compile time turns the per-row work into fixed-size array
/// operations the compiler unrolls, where a loop over a run-time list of columns loads each
/// value through a bounds-checked index. One pass over the rows per block. (One block as wide
/// as a 7-joint vector, one pass, measured a third slower than 4 + 2 + 1.)
pub(crate) fn column_blocks(dims: usize, columns: &[usize]) -> Option<Vec<(usize, usize)>> {
    let first = *columns.first()?;
    let consecutive = columns
        .iter()
        .enumerate()
        .all(|(i, &column)| column == first + i);
    if !consecutive || first + columns.len() > dims {
        return None;
    }
    let mut blocks = Vec::new();
    let mut column = first;
    let end = first + columns.len();
    while column < end {
        let width = match end - column {
            4.. => 4,
            2..=3 => 2,
            _ => 1,
        };
        blocks.push((column, width));
        column += width;
    }
    Some(blocks)
}

/// Columns `first..first + W` of each row of row-major `[rows, dims]` values, as an array (so
/// that loops over `W` unroll and vectorise); rows too short to hold them are skipped.
pub(crate) fn row_blocks<const W: usize>(
    values: &[f64],
    dims: usize,
    first: usize,
) -> impl Iterator<Item = &[f64; W]> {
    values.chunks_exact(dims).filter_map(move |row| {
        row.get(first..first + W)
            .and_then(|block| <&[f64; W]>::try_from(block).ok())
    })
}

/// [`FiniteColumn`] of columns `first..first + W` of row-major `[rows, dims]` values, with the
/// same operations in the same order as the general loop of [`finite_columns`].
fn finite_block<const W: usize>(values: &[f64], dims: usize, first: usize) -> [FiniteColumn; W] {
    let mut counts = [0_u64; W];
    let mut sums = [0.0; W];
    let mut lows = [f64::INFINITY; W];
    let mut highs = [f64::NEG_INFINITY; W];
    for block in row_blocks::<W>(values, dims, first) {
        for j in 0..W {
            let value = block[j];
            let finite = value.is_finite();
            counts[j] += u64::from(finite);
            sums[j] += if finite { value } else { 0.0 };
            let for_low = if finite { value } else { f64::INFINITY };
            let for_high = if finite { value } else { f64::NEG_INFINITY };
            lows[j] = if for_low < lows[j] { for_low } else { lows[j] };
            highs[j] = if for_high > highs[j] {
                for_high
            } else {
                highs[j]
            };
        }
    }
    std::array::from_fn(|j| FiniteColumn {
        count: counts[j],
        sum: sums[j],
        min: lows[j],
        max: highs[j],
    })
}

/// [`finite_block`] when every value is finite: the same sums, minima and maxima (each value
/// is what the masks would have let through), and every row counted.
fn dense_block<const W: usize>(values: &[f64], dims: usize, first: usize) -> [FiniteColumn; W] {
    let mut rows = 0_u64;
    let mut sums = [0.0; W];
    let mut lows = [f64::INFINITY; W];
    let mut highs = [f64::NEG_INFINITY; W];
    for block in row_blocks::<W>(values, dims, first) {
        rows += 1;
        for j in 0..W {
            let value = block[j];
            sums[j] += value;
            lows[j] = if value < lows[j] { value } else { lows[j] };
            highs[j] = if value > highs[j] { value } else { highs[j] };
        }
    }
    std::array::from_fn(|j| FiniteColumn {
        count: rows,
        sum: sums[j],
        min: lows[j],
        max: highs[j],
    })
}

/// Consecutive differences of integer nanosecond timestamps.
pub fn steps(nanos: &[i64]) -> Vec<i64> {
    nanos.windows(2).map(|pair| pair[1] - pair[0]).collect()
}

/// Third derivative (jerk) of a uniformly sampled signal by a cubic Savitzky–Golay filter over
/// `2 * half + 1` samples, at interior samples only (`result[i]` belongs to sample `i + half`).
/// Differentiating raw samples three times amplifies sensor noise by ~fps³; the local cubic fit
/// is the standard way to get a usable jerk from 10–50 Hz teleop data.
pub fn savgol_jerk(values: &[f64], half: usize, period_secs: f64) -> Vec<f64> {
    if half < 2 || values.len() < 2 * half + 1 || period_secs <= 0.0 {
        return Vec::new();
    }
    // Least-squares cubic over k = -half..=half; the odd part decouples, giving
    // c3 = Σ w_k y_k with w_k = (S2 k³ - S4 k) / (S2 S6 - S4²), and jerk = 6 c3 / h³.
    let ks: Vec<f64> = (-(half as i64)..=half as i64).map(|k| k as f64).collect();
    let s2: f64 = ks.iter().map(|k| k.powi(2)).sum();
    let s4: f64 = ks.iter().map(|k| k.powi(4)).sum();
    let s6: f64 = ks.iter().map(|k| k.powi(6)).sum();
    let denominator = s2 * s6 - s4 * s4;
    let scale = 6.0 / period_secs.powi(3) / denominator;
    let weights: Vec<f64> = ks
        .iter()
        .map(|k| (s2 * k.powi(3) - s4 * k) * scale)
        .collect();
    values
        .windows(weights.len())
        .map(|window| window.iter().zip(&weights).map(|(y, w)| y * w).sum())
        .collect()
}

/// Maximal runs of consecutive indices where `predicate` holds, as inclusive `(start, end)`.
/// Two plain loops (skip to a run's start, then to its end) rather than one loop carrying an
/// `Option` start through a match per index, which cost three times the instructions; the
/// predicate is still asked once per index, in order.
pub fn runs(len: usize, mut predicate: impl FnMut(usize) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < len {
        if !predicate(i) {
            i += 1;
            continue;
        }
        let start = i;
        i += 1;
        while i < len && predicate(i) {
            i += 1;
        }
        out.push((start, i - 1));
        // `predicate(i)` was false (or `i == len`): the next run cannot start at `i`.
        i += 1;
    }
    out
}

/// A frame range for rows `start..=end` of a stream with these timestamps (times relative to the
/// stream's first timestamp).
pub fn frame_range(nanos: &[i64], start: usize, end: usize) -> FrameRange {
    let origin = nanos.first().copied().unwrap_or(0);
    let secs = |i: usize| {
        nanos
            .get(i)
            .map_or(0.0, |t| (t - origin) as f64 / NANOS_PER_SEC)
    };
    FrameRange {
        start_frame: start,
        end_frame: end,
        start_secs: secs(start),
        end_secs: secs(end),
    }
}

/// For each query timestamp, the signed distance to the nearest reference timestamp
/// (`query - reference`), in nanoseconds. `reference` must be sorted; queries may be in any order.
pub fn nearest_offsets(query: &[i64], reference: &[i64]) -> Vec<i64> {
    if reference.is_empty() {
        return Vec::new();
    }
    query
        .iter()
        .map(|&t| {
            let i = reference.partition_point(|&r| r < t);
            let after = reference.get(i).map(|&r| t - r);
            let before = i
                .checked_sub(1)
                .and_then(|j| reference.get(j))
                .map(|&r| t - r);
            match (before, after) {
                (Some(b), Some(a)) => {
                    if b.abs() <= a.abs() {
                        b
                    } else {
                        a
                    }
                }
                (Some(d), None) | (None, Some(d)) => d,
                (None, None) => 0,
            }
        })
        .collect()
}

/// Whether the values are sorted ascending.
pub fn is_sorted(nanos: &[i64]) -> bool {
    nanos.windows(2).all(|pair| pair[0] <= pair[1])
}

/// A repeatable sequence of numbers in [0, 1) from `seed` (a 64-bit LCG), for tests that
/// compare a kernel with its reference on many inputs.
#[cfg(test)]
pub(crate) fn uniform_sequence(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 33) as f64 / f64::from(1_u32 << 31)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[1.0, 2.0, 3.0, 4.0]), Some(2.5));
        assert_eq!(median(&[f64::NAN]), None);
        assert_eq!(percentile(&[0.0, 10.0], 0.9), Some(9.0));
    }

    #[test]
    fn percentile_pairs_equal_two_percentiles() {
        let mut next = super::uniform_sequence(11_u64);
        for len in [0_usize, 1, 2, 3, 7, 100, 321] {
            let mut values: Vec<f64> = (0..len).map(|_| (next() * 6.0).round() - 3.0).collect();
            if len > 3 {
                values[1] = f64::NAN;
                values[2] = -0.0;
            }
            for (q_low, q_high) in [
                (0.01, 0.99),
                (0.0, 1.0),
                (0.5, 0.5),
                (0.25, 0.26),
                (0.9, 0.1),
            ] {
                let pair = percentile_pair(&values, q_low, q_high);
                let apart = percentile(&values, q_low).zip(percentile(&values, q_high));
                assert_eq!(
                    pair.map(|(a, b)| (a.to_bits(), b.to_bits())),
                    apart.map(|(a, b)| (a.to_bits(), b.to_bits())),
                    "{len} {q_low} {q_high}"
                );
            }
        }
    }

    /// The `q`-quantile by a full sort, the reference.
    fn percentile_by_sort(values: &[f64], q: f64) -> Option<f64> {
        let mut finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        finite.sort_by(f64::total_cmp);
        let last = finite.len().checked_sub(1)?;
        let position = q.clamp(0.0, 1.0) * last as f64;
        let rank = position.floor() as usize;
        let fraction = position - rank as f64;
        let a = finite[rank];
        let b = finite.get(rank + 1).copied().unwrap_or(a);
        Some(if fraction > 0.0 {
            a + (b - a) * fraction
        } else {
            a
        })
    }

    #[test]
    fn percentiles_equal_a_sort() {
        let mut next = super::uniform_sequence(7_u64);
        for len in [0_usize, 1, 2, 3, 24, 25, 129, 1000] {
            let mut values: Vec<f64> = (0..len).map(|_| (next() * 6.0).round() - 3.0).collect();
            if len > 3 {
                values[0] = f64::NAN;
                values[1] = f64::INFINITY;
                values[2] = -0.0;
            }
            for q in [0.0, 0.01, 0.05, 0.5, 0.95, 0.99, 1.0] {
                let got = percentile(&values, q);
                let want = percentile_by_sort(&values, q);
                assert_eq!(got.map(|g| g + 0.0), want.map(|w| w + 0.0), "{len} {q}");
            }
        }
    }

    fn awkward_values(len: usize, seed: u64) -> Vec<f64> {
        let mut values = spread_values(len, seed);
        for value in &mut values {
            *value = value.round();
        }
        values
    }

    /// Values in -3..3 (continuous, so ties are rare) with NaN, zeros of both signs and
    /// infinities near the start and again spread through the column (so that some groups of
    /// [`GroupExtremes`] have an infinite extreme).
    fn spread_values(len: usize, seed: u64) -> Vec<f64> {
        let mut next = super::uniform_sequence(seed);
        let mut values: Vec<f64> = (0..len).map(|_| next() * 6.0 - 3.0).collect();
        let specials = [
            f64::NAN,
            -0.0,
            0.0,
            f64::INFINITY,
            -0.0,
            f64::NEG_INFINITY,
            -f64::NAN,
        ];
        for (i, special) in specials.into_iter().enumerate() {
            if let Some(value) = values.get_mut(i * 5 + 1) {
                *value = special;
            }
        }
        for (i, special) in specials.into_iter().cycle().take(21).enumerate() {
            if let Some(value) = values.get_mut(i * 47 + 13) {
                *value = special;
            }
        }
        values
    }

    #[test]
    fn column_blocks_equal_the_general_loop() {
        let awkward = awkward_values(11 * 50, 5);
        // Every value finite (zeros of both signs among them): the unmasked passes.
        let finite: Vec<f64> = awkward
            .iter()
            .map(|&v| if v.is_finite() { v } else { 0.5 })
            .collect();
        let bits = |columns: Vec<FiniteColumn>| {
            columns
                .iter()
                .map(|c| (c.count, c.sum.to_bits(), c.min.to_bits(), c.max.to_bits()))
                .collect::<Vec<_>>()
        };
        for values in [&awkward, &finite] {
            for dims in [1, 2, 3, 5, 6, 7, 8, 9, 11] {
                for first in 0..dims {
                    for end in first + 1..=dims {
                        let columns: Vec<usize> = (first..end).collect();
                        assert_eq!(
                            bits(finite_columns(values, dims, &columns)),
                            bits(finite_columns_any(values, dims, &columns)),
                            "{dims} {columns:?}"
                        );
                    }
                }
            }
        }
        // A non-finite value in only some columns, and finite values whose sum overflows:
        // those columns take the masked path, the others keep the unmasked one.
        let mut values: Vec<f64> = (0..7 * 40).map(|i| f64::from(i % 13) - 6.0).collect();
        values[7 * 3 + 2] = f64::NAN;
        values[7 * 9 + 5] = f64::NEG_INFINITY;
        values[7 * 4 + 6] = f64::MAX;
        values[7 * 5 + 6] = f64::MAX;
        let columns: Vec<usize> = (0..7).collect();
        let measured = finite_columns(&values, 7, &columns);
        assert_eq!(
            bits(measured.clone()),
            bits(finite_columns_any(&values, 7, &columns))
        );
        assert_eq!(measured[2].count, 39);
        assert_eq!(measured[5].min.to_bits(), (-6.0_f64).to_bits());
        assert_eq!(measured[6].sum.to_bits(), f64::INFINITY.to_bits());
        assert_eq!(measured[6].count, 40);
        assert!(
            finite_columns(&[], 7, &columns)
                .iter()
                .all(|c| c.count == 0)
        );
        assert_eq!(column_blocks(7, &[0, 2]), None);
        assert_eq!(column_blocks(7, &[5, 6, 7]), None);
        assert_eq!(
            column_blocks(12, &[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]),
            Some(vec![(1, 4), (5, 4), (9, 2), (11, 1)])
        );
    }

    #[test]
    fn savgol_jerk_is_exact_on_cubics_and_zero_on_quadratics() {
        let h = 0.05;
        let cubic: Vec<f64> = (0..40).map(|i| 2.0 * (f64::from(i) * h).powi(3)).collect();
        let jerk = savgol_jerk(&cubic, 4, h);
        assert_eq!(jerk.len(), 40 - 8);
        assert!(jerk.iter().all(|j| (j - 12.0).abs() < 1e-6), "{jerk:?}");
        let quadratic: Vec<f64> = (0..40).map(|i| (f64::from(i) * h).powi(2) + 1.0).collect();
        assert!(savgol_jerk(&quadratic, 4, h).iter().all(|j| j.abs() < 1e-6));
        assert!(savgol_jerk(&cubic[..5], 4, h).is_empty());
    }

    #[test]
    fn runs_equal_the_runs_of_a_flag_scan() {
        // Every pattern of 10 flags, against the runs read off the flags one by one.
        for bits in 0_u32..1024 {
            let flags: Vec<bool> = (0..10).map(|i| bits >> i & 1 == 1).collect();
            let mut expected = Vec::new();
            for (i, &flag) in flags.iter().enumerate() {
                let extends = i > 0 && flags[i - 1];
                match (flag, extends) {
                    (true, false) => expected.push((i, i)),
                    (true, true) => {
                        if let Some(last) = expected.last_mut() {
                            last.1 = i;
                        }
                    }
                    _ => {}
                }
            }
            let mut asked = Vec::new();
            let found = runs(flags.len(), |i| {
                asked.push(i);
                flags[i]
            });
            assert_eq!(found, expected, "{flags:?}");
            assert!(asked.windows(2).all(|pair| pair[0] < pair[1]), "{flags:?}");
        }
        assert!(runs(0, |_| true).is_empty());
        assert_eq!(runs(1, |_| true), vec![(0, 0)]);
    }

    #[test]
    fn runs_and_nearest() {
        let flags = [false, true, true, false, true];
        assert_eq!(runs(5, |i| flags[i]), vec![(1, 2), (4, 4)]);
        assert_eq!(
            nearest_offsets(&[0, 14, 26, 100], &[10, 20, 30]),
            vec![-10, 4, -4, 70]
        );
        assert!(nearest_offsets(&[1], &[]).is_empty());
    }
}
