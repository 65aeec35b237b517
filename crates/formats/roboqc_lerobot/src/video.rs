//! Frame counts and presentation times from an MP4's sample table, without decoding.

use std::fs::File;
use std::io::BufReader;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

/// LeRobot's own tolerance when it matches timestamps to video frames (`tolerance_s`).
pub(crate) const TOLERANCE_SECS: f64 = 1e-4;

/// The presentation times (seconds, sorted) of the first video track's samples whose time lies
/// in `[from_secs, to_secs)`, made relative to `from_secs`.
///
/// Only the `moov` box is parsed; `mdat` is skipped with a seek, so this costs a few kilobytes
/// of I/O whatever the video's size.
pub(crate) fn frame_times(
    path: &Path,
    from_secs: f64,
    to_secs: Option<f64>,
) -> Result<Vec<f64>, String> {
    let file = File::open(path).map_err(|error| format!("cannot open: {error}"))?;
    let size = file
        .metadata()
        .map_err(|error| format!("cannot stat: {error}"))?
        .len();
    // re_mp4 indexes into box contents and has `unreachable!`s; a crafted or truncated file
    // must become a read issue for this camera, not take the whole run down.
    let parsed = catch_unwind(AssertUnwindSafe(|| {
        re_mp4::Mp4::read(BufReader::new(file), size).map(|mp4| {
            mp4.tracks()
                .values()
                // `kind` comes from the sample description, which re_mp4 leaves unknown for
                // codecs it does not decode (MPEG-4 Part 2 `mp4v`); the handler says `vide`.
                .find(|track| {
                    track.kind == Some(re_mp4::TrackKind::Video)
                        || mp4.moov.traks.iter().any(|trak| {
                            trak.tkhd.track_id == track.track_id
                                && trak.mdia.hdlr.handler_type.value == *b"vide"
                        })
                })
                .map(|track| {
                    track
                        .samples
                        .iter()
                        .map(|sample| {
                            let timescale = sample.timescale.max(1) as f64;
                            sample.composition_timestamp as f64 / timescale
                        })
                        .collect::<Vec<f64>>()
                })
        })
    }));
    let times = match parsed {
        Ok(Ok(Some(times))) => times,
        Ok(Ok(None)) => return Err("the file has no video track".to_owned()),
        Ok(Err(error)) => return Err(format!("the MP4 index cannot be parsed: {error}")),
        Err(_) => return Err("the MP4 index cannot be parsed (the parser gave up)".to_owned()),
    };
    Ok(select_span(times, from_secs, to_secs))
}

/// Sorts presentation times (samples are stored in decode order, which differs with B-frames)
/// and keeps the half-open span, with LeRobot's tolerance on both ends.
pub(crate) fn select_span(mut times: Vec<f64>, from_secs: f64, to_secs: Option<f64>) -> Vec<f64> {
    times.sort_by(f64::total_cmp);
    times
        .into_iter()
        .filter(|&t| {
            t >= from_secs - TOLERANCE_SECS && to_secs.is_none_or(|to| t < to - TOLERANCE_SECS)
        })
        .map(|t| (t - from_secs).max(0.0))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn span_is_half_open_and_relative() {
        let times: Vec<f64> = [3, 0, 1, 2, 5, 4]
            .iter()
            .map(|&i| f64::from(i) / 10.0)
            .collect();
        let span = select_span(times.clone(), 0.2, Some(0.4));
        assert_eq!(span.len(), 2);
        assert!((span[0] - 0.0).abs() < 1e-12 && (span[1] - 0.1).abs() < 1e-12);
        assert_eq!(select_span(times, 0.0, None).len(), 6);
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        let dir = std::env::temp_dir().join(format!("roboqc_lerobot_mp4_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("garbage.mp4");
        std::fs::write(
            &path,
            b"\x00\x00\x00\x10ftypisom\x00\x00\x02\x00junkjunkjunk",
        )
        .unwrap();
        assert!(frame_times(&path, 0.0, None).is_err());
        assert!(frame_times(&dir.join("absent.mp4"), 0.0, None).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
