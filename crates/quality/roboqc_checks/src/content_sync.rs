//! Content-based sync: the camera-to-motion lag estimated from the data itself, for episodes
//! whose timestamps cannot show it (nominal, as in LeRobot; absent, as in ALOHA or robomimic).
//!
//! Each frame's motion energy (mean absolute luma difference to the previous frame) rises and
//! falls with how fast the robot moves in view. The lag is the shift that best aligns it with
//! the robot's speed: the peak of their Pearson correlation over shifts of ±`MAX_LAG_SECS`,
//! searched on a 1 ms grid with the speed interpolated linearly (so lags shorter than a frame
//! period are resolved). A positive lag means the images show the robot `lag` after the
//! timestamps of its rows say: the frames are late.

use roboqc_model::{CameraPixels, Episode, NANOS_PER_SEC, StreamData};

use crate::series::{median, percentile};

/// Shifts searched, seconds either side.
pub const MAX_LAG_SECS: f64 = 0.25;
/// Motion needed for an estimate: the episode must move for at least this many seconds.
const MIN_MOVING_SECS: f64 = 2.0;

/// A content-based lag estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct ContentLag {
    /// The camera measured.
    pub camera: String,
    /// The stream whose speed it was aligned with.
    pub motion_stream: String,
    /// The lag, ms: positive when the images are late relative to the rows' timestamps.
    pub lag_ms: f64,
    /// Peak correlation of motion energy with speed, 0–1 (what `confidence` is built from).
    pub correlation: f64,
    /// 0–1: the peak correlation, discounted when the peak is flat or at the search edge.
    pub confidence: f64,
}

/// The robot's speed per row (at the midpoint times of consecutive rows) of the stream that best shows motion (end effector, else joint
/// positions, else the action), each column scaled by its own spread so that no unit dominates.
pub(crate) fn robot_speed(episode: &Episode) -> Option<(String, Vec<f64>, Vec<f64>)> {
    let roles = &episode.roles;
    let channel = roles
        .ee_position
        .as_ref()
        .or(roles.joint_positions.as_ref())
        .or(roles.action.as_ref())?;
    let (stream, data, dims) = episode.resolve(channel)?;
    let nanos = &stream.timestamps.nanos;
    let rows = data.rows().min(nanos.len());
    if rows < 10 {
        return None;
    }
    let columns: Vec<Vec<f64>> = dims.iter().map(|&d| data.column(d)).collect();
    let scales: Vec<f64> = columns
        .iter()
        .map(|column| {
            let finite: Vec<f64> = column.iter().copied().filter(|v| v.is_finite()).collect();
            let mean = finite.iter().sum::<f64>() / finite.len().max(1) as f64;
            let var =
                finite.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / finite.len().max(1) as f64;
            var.sqrt()
        })
        .collect();
    let mut times = Vec::with_capacity(rows);
    let mut speed = Vec::with_capacity(rows);
    for row in 1..rows {
        let (Some(&t0), Some(&t1)) = (nanos.get(row - 1), nanos.get(row)) else {
            continue;
        };
        let dt = (t1 - t0) as f64 / NANOS_PER_SEC;
        if dt <= 0.0 {
            continue;
        }
        let mut sum = 0.0;
        for (column, scale) in columns.iter().zip(&scales) {
            if *scale <= 1e-12 {
                continue;
            }
            let (Some(a), Some(b)) = (column.get(row - 1), column.get(row)) else {
                continue;
            };
            let step = (b - a) / scale;
            if step.is_finite() {
                sum += step * step;
            }
        }
        times.push((t0 + t1) as f64 / 2.0 / NANOS_PER_SEC);
        speed.push(sum.sqrt() / dt);
    }
    Some((stream.name.clone(), times, speed))
}

/// The median gap between consecutive times (seconds); `None` for fewer than two.
fn median_step(times: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut times = times.into_iter();
    let mut previous = times.next()?;
    let steps: Vec<f64> = times
        .map(|t| {
            let step = t - previous;
            previous = t;
            step
        })
        .collect();
    median(&steps)
}

fn interpolate(times: &[f64], values: &[f64], at: f64) -> Option<f64> {
    let after = times.partition_point(|&t| t < at);
    let (i0, i1) = (after.checked_sub(1)?, after);
    let (&t0, &t1, &v0, &v1) = (
        times.get(i0)?,
        times.get(i1)?,
        values.get(i0)?,
        values.get(i1)?,
    );
    if t1 <= t0 {
        return Some(v0);
    }
    Some(v0 + (v1 - v0) * (at - t0) / (t1 - t0))
}

fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len().min(b.len());
    if n < 10 {
        return None;
    }
    let (ma, mb) = (
        a.iter().take(n).sum::<f64>() / n as f64,
        b.iter().take(n).sum::<f64>() / n as f64,
    );
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b).take(n) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

/// Estimates the lag of `camera` (which must carry motion energy) against the robot's speed.
/// `None` when the camera has no motion energy, the episode has no motion stream, or the robot
/// moves too little for an estimate.
#[expect(
    clippy::too_many_lines,
    reason = "one pipeline: series, motion gate, correlation curve, peak refinement, confidence"
)]
pub fn estimate(episode: &Episode, camera: &CameraPixels) -> Option<ContentLag> {
    let energy = camera.motion_energy.as_ref()?;
    let stream = episode.stream(&camera.stream)?;
    if !matches!(stream.data, StreamData::Frames(_)) {
        return None;
    }
    let frame_times: Vec<f64> = stream
        .timestamps
        .nanos
        .iter()
        .map(|&n| n as f64 / NANOS_PER_SEC)
        .collect();
    let (motion_stream, speed_times, speed) = robot_speed(episode)?;
    // Motion energy of frame i describes the interval (t[i-1], t[i]).
    let samples: Vec<(f64, f64)> = (1..energy.len().min(frame_times.len()))
        .filter_map(|i| {
            let (Some(&e), Some(&t0), Some(&t1)) =
                (energy.get(i), frame_times.get(i - 1), frame_times.get(i))
            else {
                return None;
            };
            e.is_finite().then(|| (f64::midpoint(t0, t1), f64::from(e)))
        })
        .collect();
    // The robot's motion while the camera was measured (all of the episode, or the window).
    let (&(first, _), &(last, _)) = (samples.first()?, samples.last()?);
    let measured: Vec<f64> = speed_times
        .iter()
        .zip(&speed)
        .filter(|&(&t, _)| (first..=last).contains(&t))
        .map(|(_, &s)| s)
        .collect();
    let typical = median(&measured)?;
    // The 95th percentile, not the maximum: one glitch (a joint jumping for a row) must not
    // make the rest of the motion look like standing still.
    let peak = percentile(&measured, 0.95)?;
    let period = median_step(samples.iter().map(|&(t, _)| t)).unwrap_or(1.0 / 30.0);
    let moving_secs = measured
        .iter()
        .filter(|&&s| s > 0.2 * peak.max(typical))
        .count() as f64
        * median_step(speed_times.iter().copied()).unwrap_or(period);
    if peak <= 0.0 || moving_secs < MIN_MOVING_SECS {
        return None;
    }
    let correlation_at = |lag: f64| -> Option<f64> {
        let (mut e, mut s) = (
            Vec::with_capacity(samples.len()),
            Vec::with_capacity(samples.len()),
        );
        for &(t, energy) in &samples {
            if let Some(v) = interpolate(&speed_times, &speed, t - lag) {
                e.push(energy);
                s.push(v);
            }
        }
        pearson(&e, &s)
    };
    let steps = (MAX_LAG_SECS * 1000.0).round() as i64;
    let curve: Vec<(f64, f64)> = (-steps..=steps)
        .filter_map(|ms| {
            let lag = ms as f64 / 1000.0;
            correlation_at(lag).map(|r| (lag, r))
        })
        .collect();
    let (best, &(lag, r)) = curve
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.1.total_cmp(&b.1.1))?;
    // Sub-millisecond refinement by a parabola through the peak and its neighbours.
    let refined = match (
        best.checked_sub(1).and_then(|i| curve.get(i)),
        curve.get(best + 1),
    ) {
        (Some(&(_, left)), Some(&(_, right))) => {
            let denominator = left - 2.0 * r + right;
            if denominator.abs() > 1e-12 {
                lag + 0.001 * (0.5 * (left - right) / denominator).clamp(-0.5, 0.5)
            } else {
                lag
            }
        }
        _ => lag,
    };
    let at_edge = best == 0 || best + 1 == curve.len();
    // A flat peak (the correlation barely changes over ±1 frame period) says little.
    let sharpness = {
        let away: Vec<f64> = curve
            .iter()
            .filter(|(l, _)| (l - lag).abs() >= period)
            .map(|(_, r)| *r)
            .collect();
        let best_away = away.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if best_away.is_finite() {
            ((r - best_away) / 0.05).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    let confidence = if at_edge {
        0.0
    } else {
        r.clamp(0.0, 1.0) * (0.5 + 0.5 * sharpness)
    };
    Some(ContentLag {
        camera: camera.stream.clone(),
        motion_stream,
        lag_ms: 1000.0 * refined,
        correlation: r,
        confidence,
    })
}

/// Speed is smoothed over this long before [`motion_window`] measures how much it changes, so
/// that sensor noise, amplified by differencing positions, does not count as change.
const WINDOW_SMOOTHING_SECS: f64 = 0.2;

/// The frames of `camera` content-based sync should decode when it may decode only
/// `window_secs` of it, as `first..end` frame indices: the stretch where the robot's speed
/// changes most (the largest total variation of its smoothed speed). The lag is read off the
/// rises and falls of the speed; a robot standing still or sweeping steadily shows none, so
/// decoding those stretches costs time and tells nothing. `None` (decode every frame) when
/// `window_secs` is 0, the episode is not longer than the window, or there is no speed to
/// choose by.
pub fn motion_window(episode: &Episode, camera: &str, window_secs: f64) -> Option<(usize, usize)> {
    if window_secs.is_nan() || window_secs <= 0.0 {
        return None;
    }
    let nanos = &episode.stream(camera)?.timestamps.nanos;
    let frame_secs: Vec<f64> = nanos.iter().map(|&n| n as f64 / NANOS_PER_SEC).collect();
    let (&start, &end) = (frame_secs.first()?, frame_secs.last()?);
    if end - start <= window_secs {
        return None;
    }
    let (_, times, mut speed) = robot_speed(episode)?;
    // Capped at the 95th percentile: a glitch's spike is a large change of speed that says
    // nothing about the lag, and must not draw the window to itself.
    let cap = percentile(&speed, 0.95)?;
    for v in &mut speed {
        *v = v.min(cap);
    }
    let step = median_step(times.iter().copied())?;
    let half = if step > 0.0 {
        ((WINDOW_SMOOTHING_SECS / step / 2.0).round() as usize).max(1)
    } else {
        1
    };
    // Moving average over 2 * half + 1 samples (fewer at the ends), by prefix sums.
    let mut prefix = Vec::with_capacity(speed.len() + 1);
    prefix.push(0.0);
    for &v in &speed {
        prefix.push(prefix.last().copied().unwrap_or(0.0) + v);
    }
    let smoothed: Vec<f64> = (0..speed.len())
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(half), (i + half + 1).min(speed.len()));
            let sum =
                prefix.get(hi).copied().unwrap_or(0.0) - prefix.get(lo).copied().unwrap_or(0.0);
            sum / (hi - lo).max(1) as f64
        })
        .collect();
    // change[i]: total variation from sample 0 to sample i.
    let mut change = Vec::with_capacity(smoothed.len());
    let mut total = 0.0;
    change.push(total);
    for pair in smoothed.windows(2) {
        if let [a, b] = pair {
            total += (b - a).abs();
        }
        change.push(total);
    }
    let mut best: Option<(f64, f64)> = None; // (change within the window, its start in seconds)
    let mut stop = 0;
    for (i, &t) in times.iter().enumerate() {
        if times.last().is_some_and(|&last| last < t + window_secs) {
            break;
        }
        while times.get(stop + 1).is_some_and(|&u| u <= t + window_secs) {
            stop += 1;
        }
        let (Some(&from), Some(&to)) = (change.get(i), change.get(stop)) else {
            continue;
        };
        if best.is_none_or(|(most, _)| to - from > most) {
            best = Some((to - from, t));
        }
    }
    let (_, from) = best?;
    let first = frame_secs.partition_point(|&t| t < from);
    let end = frame_secs.partition_point(|&t| t <= from + window_secs);
    (end > first + 1).then_some((first, end))
}

/// The accuracy measured on generated episodes (offsets 0, 15, 45 and 100 ms; see
/// `docs/pixels.md`), quoted in findings that report an estimate.
pub const VALIDATED_ACCURACY_MS: f64 = 5.0;
