//! Small numeric building blocks the checks share: robust statistics, the Savitzky–Golay jerk
//! estimate, runs of samples, nearest-timestamp matching. Written here because they are a few
//! lines each on plain slices and no crate offers them without an ndarray/polars detour.

use roboqc_model::NANOS_PER_SEC;

use crate::finding::FrameRange;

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

/// The `q`-quantile (0..=1) of finite values, by linear interpolation.
pub fn percentile(values: &[f64], q: f64) -> Option<f64> {
    let finite = finite_count(values);
    if finite == 0 {
        return None;
    }
    let position = q.clamp(0.0, 1.0) * (finite - 1) as f64;
    let low = position.floor() as usize;
    if let Some((a, next)) = near_end_ranks(values, finite, low) {
        let b = if position > low as f64 { next } else { a };
        return Some(a + (b - a) * (position - low as f64));
    }
    let mut finite = finite_copy(values);
    // Two selections (O(n)) instead of a sort: medians run per column per episode.
    let (_, a, upper) = finite.select_nth_unstable_by(low, f64::total_cmp);
    Some(toward_next(*a, upper, position - low as f64))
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

/// The `q_low`- and `q_high`-quantiles (`q_low <= q_high`) of finite values, each exactly as
/// [`percentile`] computes it, from one copy of the values and two selections.
pub fn percentile_pair(values: &[f64], q_low: f64, q_high: f64) -> Option<(f64, f64)> {
    let count = finite_count(values);
    if count == 0 {
        return None;
    }
    let last = (count - 1) as f64;
    let position_low = q_low.clamp(0.0, 1.0) * last;
    let position_high = q_high.clamp(0.0, 1.0) * last;
    let low = position_low.floor() as usize;
    let high = position_high.floor() as usize;
    if high < low {
        return Some((percentile(values, q_low)?, percentile(values, q_high)?));
    }
    let interpolate =
        |a: f64, b: f64, position: f64, index: usize| a + (b - a) * (position - index as f64);
    // The 1st and 99th percentiles (a joint's range of motion) are a few ranks from either end:
    // keeping the few smallest and largest values in one pass costs a tenth of two selections.
    if low + 2 <= NEAR_END_RANKS && count - high <= NEAR_END_RANKS {
        let (bottom, top) = near_ends(values, low + 2, count - high);
        let (a, next) = bottom.rank_pair(low);
        let b = if position_low > low as f64 { next } else { a };
        let first = interpolate(a, b, position_low, low);
        let (a, next) = top.rank_pair_from_top(count - 1 - high);
        let b = if position_high > high as f64 { next } else { a };
        return Some((first, interpolate(a, b, position_high, high)));
    }
    let mut finite = finite_copy(values);
    let (_, a, upper) = finite.select_nth_unstable_by(low, f64::total_cmp);
    let a = *a;
    let first = toward_next(a, upper, position_low - low as f64);
    // Every value after position `low` is at or above `a`: the high quantile is among them
    // (or is `a` itself).
    let second = if high == low {
        toward_next(a, upper, position_high - high as f64)
    } else {
        let (_, a, rest) = upper.select_nth_unstable_by(high - low - 1, f64::total_cmp);
        toward_next(*a, rest, position_high - high as f64)
    };
    Some((first, second))
}

/// Number of finite values (a branch-free count the compiler vectorises).
fn finite_count(values: &[f64]) -> usize {
    values.iter().map(|v| usize::from(v.is_finite())).sum()
}

/// How many ranks from either end [`NearEnd`] keeps at most.
const NEAR_END_RANKS: usize = 24;

/// The finite values at ranks `rank` and `rank + 1` (by `total_cmp`; the second is `NaN` when
/// there is none) of `values`, which hold `count` finite values, when `rank` lies within
/// [`NEAR_END_RANKS`] of either end; `None` otherwise.
///
/// One buffer offered every finite key in row order: for a single rank (the 95th percentile of
/// a speed) this measured cheaper than [`near_ends`]' bounds and seeding.
fn near_end_ranks(values: &[f64], count: usize, rank: usize) -> Option<(f64, f64)> {
    let keys = values
        .iter()
        .filter(|v| v.is_finite())
        .map(|&value| order_key(value));
    if rank + 2 <= NEAR_END_RANKS {
        let mut bottom = NearEnd::new(rank + 2);
        keys.for_each(|key| bottom.offer(key));
        Some(bottom.rank_pair(rank))
    } else if count - rank <= NEAR_END_RANKS {
        let mut top = NearEnd::new(count - rank);
        keys.for_each(|key| top.offer(!key));
        Some(top.rank_pair_from_top(count - 1 - rank))
    } else {
        None
    }
}

/// Every [`SEED_STRIDE`]-th value is offered to [`near_ends`]' buffers first.
const SEED_STRIDE: usize = 8;

/// The keys of the `keep_bottom` smallest and of the `keep_top` largest finite values (as
/// [`NearEnd`]s: `order_key`s and `!order_key`s), which do not depend on the order the values
/// are offered in (equal keys are the same value).
///
/// So the order is chosen to keep insertions rare. Joint trajectories move steadily for long
/// stretches, and offered in row order a quarter of the values were a new extreme, each an
/// insertion; a sample spread over the whole column (every [`SEED_STRIDE`]-th value) first
/// fills the buffers with values close to the final ones. Then each of the remaining values
/// needs only two float comparisons against the buffers' current bounds ([`NearEnds::offer`]).
fn near_ends(values: &[f64], keep_bottom: usize, keep_top: usize) -> (NearEnd, NearEnd) {
    let mut ends = NearEnds::new(keep_bottom, keep_top);
    for &value in values.iter().step_by(SEED_STRIDE) {
        ends.offer(value);
    }
    for chunk in values.chunks(SEED_STRIDE) {
        for &value in &chunk[1..] {
            ends.offer(value);
        }
    }
    (ends.bottom, ends.top)
}

/// A bottom and a top [`NearEnd`], with the float bounds a finite value must reach to enter
/// either (so that most values are turned away by two comparisons, without their key).
struct NearEnds {
    bottom: NearEnd,
    top: NearEnd,
    /// Only a value `<=` this can enter `bottom` ([`NearEnd::bottom_bound`]).
    low_bound: f64,
    /// Only a value `>=` this can enter `top` ([`NearEnd::top_bound`]).
    high_bound: f64,
}

impl NearEnds {
    fn new(keep_bottom: usize, keep_top: usize) -> Self {
        let bottom = NearEnd::new(keep_bottom);
        let top = NearEnd::new(keep_top);
        Self {
            low_bound: bottom.bottom_bound(),
            high_bound: top.top_bound(),
            bottom,
            top,
        }
    }

    /// Offers a value to both buffers if it may belong to either: two comparisons, inlined
    /// into the loops; the rare value that passes them goes to [`NearEnds::take`]. A NaN fails
    /// both.
    #[inline]
    fn offer(&mut self, value: f64) {
        if value <= self.low_bound || value >= self.high_bound {
            self.take(value);
        }
    }

    /// Offers a finite value's key to each buffer whose bound it reaches (the other would turn
    /// it away: its bound admits every key it takes), and updates that bound. An infinity may
    /// pass [`NearEnds::offer`]'s comparisons and is turned away here. Kept out of line so
    /// that the comparisons in front of it stay small enough to inline.
    #[inline(never)]
    fn take(&mut self, value: f64) {
        if !value.is_finite() {
            return;
        }
        let key = order_key(value);
        if value <= self.low_bound {
            self.bottom.offer(key);
            self.low_bound = self.bottom.bottom_bound();
        }
        if value >= self.high_bound {
            self.top.offer(!key);
            self.high_bound = self.top.top_bound();
        }
    }
}

/// An integer whose order is `f64::total_cmp`'s order (the same key for the same bits).
fn order_key(value: f64) -> i64 {
    let bits = value.to_bits().cast_signed();
    bits ^ ((bits >> 63).cast_unsigned() >> 1).cast_signed()
}

/// The value whose [`order_key`] is `key`.
fn from_order_key(key: i64) -> f64 {
    f64::from_bits((key ^ ((key >> 63).cast_unsigned() >> 1).cast_signed()).cast_unsigned())
}

/// The `keep` smallest [`order_key`]s offered, sorted ascending: once full, one integer
/// comparison per value, and an insertion only for a value that belongs. Offering `!key`
/// (which reverses the order of every `i64`) keeps the largest values instead.
///
/// Selected this way, a rank's value is the one `select_nth_unstable_by(.., f64::total_cmp)`
/// puts there, and the next rank's value is the minimum of the rest: `f64::min` over the rest
/// may pick `0.0` where this picks `-0.0`, but the interpolation `a + (b - a) * t` comes out
/// the same for either (`b - a` is the same number whatever the sign of a zero `b`).
struct NearEnd {
    keep: usize,
    /// The largest key kept once full (`i64::MAX` before: every key is taken).
    limit: i64,
    /// Ascending; slots not filled yet hold `i64::MAX`.
    keys: [i64; NEAR_END_RANKS],
}

impl NearEnd {
    fn new(keep: usize) -> Self {
        let keep = keep.min(NEAR_END_RANKS);
        Self {
            keep,
            limit: if keep == 0 { i64::MIN } else { i64::MAX },
            keys: [i64::MAX; NEAR_END_RANKS],
        }
    }

    #[inline]
    fn offer(&mut self, key: i64) {
        if key < self.limit {
            self.insert(key);
        }
    }

    /// For `order_key`s: a float that every finite value [`NearEnd::offer`] would take is at
    /// most (`key < limit` implies `value <= the limit's value`: the two orders differ only in
    /// that `-0.0 < 0.0` by key but not as floats). Infinite while not full, so all are taken;
    /// minus infinity when nothing is kept.
    fn bottom_bound(&self) -> f64 {
        match self.limit {
            i64::MAX => f64::INFINITY,
            i64::MIN => f64::NEG_INFINITY,
            limit => from_order_key(limit),
        }
    }

    /// For `!order_key`s: a float that every finite value [`NearEnd::offer`] would take
    /// (offered as `!key`) is at least; the mirror of [`NearEnd::bottom_bound`].
    fn top_bound(&self) -> f64 {
        match self.limit {
            i64::MAX => f64::NEG_INFINITY,
            i64::MIN => f64::INFINITY,
            limit => from_order_key(!limit),
        }
    }

    /// Inserts in order, dropping the largest key kept.
    fn insert(&mut self, key: i64) {
        let kept = &mut self.keys[..self.keep];
        let Some(mut at) = kept.len().checked_sub(1) else {
            return;
        };
        while at > 0 && key < kept[at - 1] {
            kept[at] = kept[at - 1];
            at -= 1;
        }
        kept[at] = key;
        if let Some(&largest) = kept.last() {
            self.limit = largest;
        }
    }

    /// The values at ranks `rank` and `rank + 1` from the bottom (`NaN` for a rank not kept).
    fn rank_pair(&self, rank: usize) -> (f64, f64) {
        let kept = &self.keys[..self.keep];
        let at = |rank: usize| kept.get(rank).map_or(f64::NAN, |&key| from_order_key(key));
        (at(rank), at(rank + 1))
    }

    /// For `!key`s: the values `from_top` ranks below the largest and one rank above that
    /// (`NaN` for a rank not kept).
    fn rank_pair_from_top(&self, from_top: usize) -> (f64, f64) {
        let kept = &self.keys[..self.keep];
        let at = |index: Option<usize>| {
            index
                .and_then(|i| kept.get(i))
                .map_or(f64::NAN, |&key| from_order_key(!key))
        };
        (at(Some(from_top)), at(from_top.checked_sub(1)))
    }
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
pub fn runs(len: usize, mut predicate: impl FnMut(usize) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for i in 0..len {
        match (predicate(i), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push((s, i - 1));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, len - 1));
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

    /// `percentile` as it was before the near-end path: one copy, one selection.
    fn percentile_by_selection(values: &[f64], q: f64) -> Option<f64> {
        let mut finite = finite_copy(values);
        if finite.is_empty() {
            return None;
        }
        let position = q.clamp(0.0, 1.0) * (finite.len() - 1) as f64;
        let low = position.floor() as usize;
        let (_, a, upper) = finite.select_nth_unstable_by(low, f64::total_cmp);
        Some(super::toward_next(*a, upper, position - low as f64))
    }

    fn awkward_values(len: usize, seed: u64) -> Vec<f64> {
        let mut next = super::uniform_sequence(seed);
        let mut values: Vec<f64> = (0..len).map(|_| (next() * 6.0).round() - 3.0).collect();
        for (i, special) in [
            f64::NAN,
            -0.0,
            0.0,
            f64::INFINITY,
            -0.0,
            f64::NEG_INFINITY,
            -f64::NAN,
        ]
        .into_iter()
        .enumerate()
        {
            if let Some(value) = values.get_mut(i * 5 + 1) {
                *value = special;
            }
        }
        values
    }

    #[test]
    fn near_end_percentiles_equal_selection() {
        let qs = [0.0, 0.01, 0.02, 0.05, 0.5, 0.9, 0.95, 0.99, 1.0, 0.3];
        for seed in [3_u64, 11, 12_345] {
            for len in [0_usize, 1, 2, 3, 5, 23, 24, 25, 26, 50, 100, 321, 400, 2000] {
                let mut values = awkward_values(len, seed);
                for order in 0..3 {
                    // Random, ascending and descending: the near-end buffers see every
                    // insertion pattern.
                    if order == 1 {
                        values.sort_by(f64::total_cmp);
                    } else if order == 2 {
                        values.reverse();
                    }
                    for q in qs {
                        let bits = |v: Option<f64>| v.map(f64::to_bits);
                        assert_eq!(
                            bits(percentile(&values, q)),
                            bits(percentile_by_selection(&values, q)),
                            "{seed} {len} {order} {q}"
                        );
                        for q_high in qs {
                            let pair = percentile_pair(&values, q, q_high);
                            let apart = percentile_by_selection(&values, q)
                                .zip(percentile_by_selection(&values, q_high));
                            assert_eq!(
                                pair.map(|(a, b)| (a.to_bits(), b.to_bits())),
                                apart.map(|(a, b)| (a.to_bits(), b.to_bits())),
                                "{seed} {len} {order} {q} {q_high}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn near_ends_keep_the_extreme_keys_whatever_the_order() {
        // Ties at the bounds (many zeros of both signs, a repeated extreme), NaN and infinities,
        // every keep from nothing to full, lengths around the seed stride.
        let mut specials = awkward_values(90, 17);
        specials.extend([0.0, -0.0, 0.0, -0.0, 3.0, 3.0, 3.0, -3.0, -3.0, f64::NAN]);
        for len in [0, 1, 2, 7, 8, 9, 16, 17, 40, 100] {
            let values = &specials[..len];
            let mut keys: Vec<i64> = values
                .iter()
                .filter(|v| v.is_finite())
                .map(|&v| order_key(v))
                .collect();
            keys.sort_unstable();
            for keep in [0, 1, 2, 5, 23, NEAR_END_RANKS] {
                let (bottom, top) = near_ends(values, keep, keep);
                let kept = keep.min(keys.len());
                assert_eq!(bottom.keys[..kept], keys[..kept], "{len} {keep}");
                let largest: Vec<i64> = keys.iter().rev().take(kept).map(|&key| !key).collect();
                assert_eq!(top.keys[..kept], largest[..], "{len} {keep}");
                assert!(bottom.keys[kept..keep].iter().all(|&key| key == i64::MAX));
            }
        }
    }

    #[test]
    fn near_end_bounds_admit_every_key_taken() {
        let mut end = NearEnd::new(2);
        assert_eq!(end.bottom_bound().to_bits(), f64::INFINITY.to_bits());
        end.offer(order_key(0.0));
        end.offer(order_key(5.0));
        assert_eq!(end.bottom_bound().to_bits(), 5.0_f64.to_bits());
        end.offer(order_key(-0.0));
        // Kept: -0.0 and 0.0; the bound is +0.0, and -0.0 <= 0.0 as floats.
        assert_eq!(end.bottom_bound().to_bits(), 0.0_f64.to_bits());
        let mut top = NearEnd::new(1);
        assert_eq!(top.top_bound().to_bits(), f64::NEG_INFINITY.to_bits());
        top.offer(!order_key(-0.0));
        assert_eq!(top.top_bound().to_bits(), (-0.0_f64).to_bits());
        top.offer(!order_key(0.0));
        assert_eq!(top.top_bound().to_bits(), 0.0_f64.to_bits());
        assert_eq!(
            NearEnd::new(0).bottom_bound().to_bits(),
            f64::NEG_INFINITY.to_bits()
        );
        assert_eq!(
            NearEnd::new(0).top_bound().to_bits(),
            f64::INFINITY.to_bits()
        );
    }

    #[test]
    fn column_blocks_equal_the_general_loop() {
        let values = awkward_values(11 * 50, 5);
        let bits = |columns: Vec<FiniteColumn>| {
            columns
                .iter()
                .map(|c| (c.count, c.sum.to_bits(), c.min.to_bits(), c.max.to_bits()))
                .collect::<Vec<_>>()
        };
        for dims in [1, 2, 3, 5, 7, 8, 9, 11] {
            for first in 0..dims {
                for end in first + 1..=dims {
                    let columns: Vec<usize> = (first..end).collect();
                    assert_eq!(
                        bits(finite_columns(&values, dims, &columns)),
                        bits(finite_columns_any(&values, dims, &columns)),
                        "{dims} {columns:?}"
                    );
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
