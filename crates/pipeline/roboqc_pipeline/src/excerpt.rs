//! Excerpts: a small downsampled piece of the flagged numeric stream around each finding, cut
//! from the checked episode right after its checks ran, so that a report can draw the glitch,
//! the idle stretch or the out-of-range segment without reading the dataset again. Only asked
//! for by reports that draw them (`--format html`): they are the one part of a finding that
//! grows with the data, so they are kept small (at most [`MAX_POINTS`] per column and
//! [`MAX_COLUMNS`] columns per finding, [`MAX_EXCERPTS`] findings per episode).
//!
//! What this module does not do: judge anything, or touch files.

use roboqc_checks::{Finding, FrameRange, Severity};
use roboqc_model::{ChannelRef, Episode, NumericData};
use roboqc_report::{Excerpt, ExcerptColumn};

/// Points per column: two per bucket (its lowest and highest value), so a one-frame spike
/// survives the downsampling.
const MAX_POINTS: usize = 240;
/// Columns drawn for a finding on a whole stream: the ones that move most in the window.
const MAX_COLUMNS: usize = 4;
/// Findings per episode that get an excerpt (worst first).
const MAX_EXCERPTS: usize = 8;

/// Adds an excerpt to each warning or failure of `findings` whose stream is numeric.
pub fn add_excerpts(episode: &Episode, findings: &mut [Finding]) {
    let mut order: Vec<usize> = (0..findings.len())
        .filter(|&i| findings[i].severity >= Severity::Warn)
        .collect();
    order.sort_by_key(|&i| std::cmp::Reverse(findings[i].severity));
    for i in order.into_iter().take(MAX_EXCERPTS) {
        let Some(finding) = findings.get_mut(i) else {
            continue;
        };
        finding.excerpt = finding
            .stream
            .as_deref()
            .and_then(|stream| excerpt(episode, stream, finding.range.as_ref()));
    }
}

/// The excerpt of `stream` (`name` or `name[i]`) around `range`.
fn excerpt(episode: &Episode, stream: &str, range: Option<&FrameRange>) -> Option<Excerpt> {
    let reference = ChannelRef::parse(stream).ok()?;
    let (source, data) = episode
        .numeric_streams()
        .find(|(s, _)| s.name == reference.stream)?;
    let rows = data.rows().min(source.timestamps.len());
    if rows == 0 {
        return None;
    }
    // The flagged window and as much again on each side (at least a second's worth of rows).
    let (first, last) = range.map_or((0, rows - 1), |r| {
        let span = r.end_frame.saturating_sub(r.start_frame).max(1);
        let rate = rows as f64 / source.timestamps.span_secs().unwrap_or(1.0).max(1e-9);
        let margin = span.max(rate.ceil() as usize);
        (
            r.start_frame.saturating_sub(margin).min(rows - 1),
            (r.end_frame + margin).min(rows - 1),
        )
    });
    let dims: Vec<usize> = match &reference.dims {
        Some(dims) => dims
            .iter()
            .copied()
            .filter(|&d| d < data.dims())
            .take(MAX_COLUMNS)
            .collect(),
        None => most_moving(data, first, last),
    };
    if dims.is_empty() {
        return None;
    }
    let nanos = &source.timestamps.nanos;
    let start = nanos.first().copied().unwrap_or(0);
    let picked = buckets(data, dims[0], first, last);
    let times_secs = picked
        .iter()
        .map(|&row| {
            nanos
                .get(row)
                .map_or(f64::NAN, |t| round((t - start) as f64 / 1e9))
        })
        .collect();
    let columns = dims
        .iter()
        .map(|&dim| ExcerptColumn {
            name: column_name(&reference.stream, data, dim),
            values: picked
                .iter()
                .map(|&row| {
                    data.row(row)
                        .and_then(|r| r.get(dim))
                        .map_or(f64::NAN, |v| round(*v))
                })
                .collect(),
        })
        .collect();
    Some(Excerpt {
        stream: reference.stream,
        times_secs,
        columns,
    })
}

/// Six significant digits are plenty for a plot and keep the JSON short.
fn round(value: f64) -> f64 {
    if value == 0.0 || !value.is_finite() {
        return value;
    }
    let scale = 10f64.powi(5 - value.abs().log10().floor() as i32);
    (value * scale).round() / scale
}

/// `stream[i] (name)`, or `stream[i]` when the column has no name of its own.
fn column_name(stream: &str, data: &NumericData, dim: usize) -> String {
    match data.names().get(dim) {
        Some(name) if *name != dim.to_string() => format!("{stream}[{dim}] ({name})"),
        _ => format!("{stream}[{dim}]"),
    }
}

/// The rows to draw: every row when they fit, else each bucket's lowest and highest row of
/// column `dim`, in time order.
fn buckets(data: &NumericData, dim: usize, first: usize, last: usize) -> Vec<usize> {
    let count = last + 1 - first;
    if count <= MAX_POINTS {
        return (first..=last).collect();
    }
    let per_bucket = count.div_ceil(MAX_POINTS / 2);
    let value = |row: usize| {
        data.row(row)
            .and_then(|r| r.get(dim))
            .copied()
            .unwrap_or(f64::NAN)
    };
    let mut rows = Vec::with_capacity(MAX_POINTS);
    let mut start = first;
    while start <= last {
        let end = (start + per_bucket - 1).min(last);
        let (mut low, mut high) = (start, start);
        for row in start..=end {
            if value(row) < value(low) {
                low = row;
            }
            if value(row) > value(high) {
                high = row;
            }
        }
        rows.push(low.min(high));
        if low != high {
            rows.push(low.max(high));
        }
        start = end + 1;
    }
    rows
}

/// The columns whose values span the widest range within `first..=last`, relative to their
/// range over the whole episode (so a glitch in a small joint is not hidden by a big one).
fn most_moving(data: &NumericData, first: usize, last: usize) -> Vec<usize> {
    let spread = |dim: usize, from: usize, to: usize| {
        let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
        for row in from..=to {
            if let Some(v) = data
                .row(row)
                .and_then(|r| r.get(dim))
                .filter(|v| v.is_finite())
            {
                low = low.min(*v);
                high = high.max(*v);
            }
        }
        if high >= low { high - low } else { 0.0 }
    };
    let rows = data.rows().saturating_sub(1);
    let mut scored: Vec<(f64, usize)> = (0..data.dims())
        .map(|dim| {
            let whole = spread(dim, 0, rows);
            let local = spread(dim, first, last);
            (if whole > 0.0 { local / whole } else { 0.0 }, dim)
        })
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut dims: Vec<usize> = scored
        .into_iter()
        .take(MAX_COLUMNS)
        .map(|(_, dim)| dim)
        .collect();
    dims.sort_unstable();
    dims
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spike_survives_the_downsampling() {
        let mut values = vec![0.0; 10_000];
        values[5_001] = 9.0;
        let data = NumericData::new(1, values, Vec::new()).unwrap_or_else(|e| panic!("{e}"));
        let rows = buckets(&data, 0, 0, 9_999);
        assert!(rows.len() <= MAX_POINTS);
        assert!(rows.contains(&5_001));
        assert!(rows.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn rounding_keeps_six_digits() {
        assert!((round(0.123_456_789) - 0.123_457).abs() < 1e-12);
        assert!((round(12_345.678_9) - 12_345.7).abs() < 1e-9);
        assert!(round(f64::NAN).is_nan());
    }
}
