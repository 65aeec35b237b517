//! Frame counts and presentation times from an MP4's sample table, without decoding.
//!
//! The box tree is walked here first ([`check_boxes`]) and only a file whose boxes nest
//! properly reaches `re_mp4`. `re_mp4` 0.5 trusts box sizes: a box of size 0, 1 (without a valid
//! 64-bit `largesize`) or under 8 inside `moov` makes its box loop seek back to where it
//! started and spin forever at 100% CPU (found by fuzzing: `udta`, `mvhd`, `mdhd`), and a child
//! reaching past its parent makes it read the next box's bytes as this one's. A `catch_unwind`
//! cannot stop a loop, so such files are refused before parsing, with the box named. A few
//! sample-table values `re_mp4` indexes with unchecked (an `stss` entry of 0, a `ctts` shorter
//! than the sample count) are refused here too, so that it does not panic.

use std::io::{BufReader, Read, Seek, SeekFrom};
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
    let file = crate::files::open_regular(path).map_err(|error| format!("cannot open: {error}"))?;
    let size = file
        .metadata()
        .map_err(|error| format!("cannot stat: {error}"))?
        .len();
    let times = index_times(BufReader::new(file), size)?;
    Ok(select_span(times, from_secs, to_secs))
}

/// The presentation times of the first video track of the MP4 `input` of `size` bytes, in
/// sample order; what [`frame_times`] reads, on any reader (the `mp4_index` fuzz target calls it
/// on bytes in memory).
pub(crate) fn index_times<R: Read + Seek>(mut input: R, size: u64) -> Result<Vec<f64>, String> {
    check_boxes(&mut input, size)
        .map_err(|problem| format!("the MP4 index is damaged: {problem}"))?;
    input
        .seek(SeekFrom::Start(0))
        .map_err(|error| format!("cannot read: {error}"))?;
    // re_mp4 indexes into box contents and has `unreachable!`s; a crafted or truncated file
    // must become a read issue for this camera, not take the whole run down.
    let parsed = catch_unwind(AssertUnwindSafe(|| {
        re_mp4::Mp4::read(input, size).map(|mp4| {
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
    match parsed {
        Ok(Ok(Some(times))) => Ok(times),
        Ok(Ok(None)) => Err("the file has no video track".to_owned()),
        Ok(Err(error)) => Err(format!("the MP4 index cannot be parsed: {error}")),
        Err(_) => Err("the MP4 index cannot be parsed (the parser gave up)".to_owned()),
    }
}

/// The largest `moov` (or `moof`) box read into memory to be checked: a one-hour 30 fps video's
/// sample tables take a few megabytes.
const MAX_INDEX_BOX_BYTES: u64 = 256 << 20;

/// Boxes whose content is a sequence of boxes (ISO/IEC 14496-12), walked recursively.
const CONTAINERS: [&[u8; 4]; 11] = [
    b"moov", b"trak", b"mdia", b"minf", b"stbl", b"edts", b"dinf", b"mvex", b"moof", b"traf",
    b"udta",
];

/// Walks the top-level boxes of the file (headers only: `mdat` is skipped by seeking) and the
/// whole tree under `moov` and `moof`, refusing any box `re_mp4` would loop on or misread. The
/// error names the box, its path from the top and its offset.
pub(crate) fn check_boxes<R: Read + Seek>(file: &mut R, file_size: u64) -> Result<(), String> {
    let mut at = 0_u64;
    while at < file_size {
        file.seek(SeekFrom::Start(at))
            .map_err(|error| format!("cannot read: {error}"))?;
        let mut header = [0_u8; 16];
        let available = (file_size - at).min(16) as usize;
        let Some(header) = header.get_mut(..available) else {
            break;
        };
        file.read_exact(header)
            .map_err(|error| format!("cannot read: {error}"))?;
        let parsed = parse_header(header, at, file_size - at, true)?;
        let Some(BoxHeader {
            kind,
            size,
            header_len,
        }) = parsed
        else {
            // Size 0 at the top level: the box runs to the end of the file (re_mp4 stops there).
            break;
        };
        if CONTAINERS.contains(&&kind) {
            let content_len = size - header_len;
            if content_len > MAX_INDEX_BOX_BYTES {
                return Err(format!(
                    "box `{}` at offset {at} is {size} bytes, more than the {} MiB roboqc reads as an index",
                    display_kind(kind),
                    MAX_INDEX_BOX_BYTES >> 20
                ));
            }
            file.seek(SeekFrom::Start(at + header_len))
                .map_err(|error| format!("cannot read: {error}"))?;
            let mut content = vec![0_u8; content_len as usize];
            file.read_exact(&mut content)
                .map_err(|error| format!("cannot read box `{}`: {error}", display_kind(kind)))?;
            check_children(&content, at + header_len, &display_kind(kind), 1)?;
        }
        at += size;
    }
    Ok(())
}

/// A box header: its type, whole size (header included) and header length (8, or 16 with a
/// 64-bit `largesize`).
struct BoxHeader {
    kind: [u8; 4],
    size: u64,
    header_len: u64,
}

/// Parses the header at the start of `bytes` (a box at file offset `at`, with `room` bytes left
/// in its parent). `Ok(None)`: size 0 at the top level, "to the end of the file".
fn parse_header(bytes: &[u8], at: u64, room: u64, top: bool) -> Result<Option<BoxHeader>, String> {
    let (Some(size), Some(kind)) = (bytes.get(0..4), bytes.get(4..8)) else {
        return Err(format!(
            "{} stray byte(s) at offset {at} where a box header (8 bytes) should be",
            bytes.len().min(8)
        ));
    };
    let mut kind_bytes = [0_u8; 4];
    kind_bytes.copy_from_slice(kind);
    let kind = kind_bytes;
    let mut size_bytes = [0_u8; 4];
    size_bytes.copy_from_slice(size);
    let name = display_kind(kind);
    let (size, header_len) = match u32::from_be_bytes(size_bytes) {
        0 if top => return Ok(None),
        0 => {
            return Err(format!(
                "box `{name}` at offset {at} has size 0, which only a top-level box may have"
            ));
        }
        1 => {
            let Some(large) = bytes.get(8..16) else {
                return Err(format!(
                    "box `{name}` at offset {at} has size 1 but no 64-bit largesize after it"
                ));
            };
            let mut large_bytes = [0_u8; 8];
            large_bytes.copy_from_slice(large);
            let large = u64::from_be_bytes(large_bytes);
            if large < 16 {
                return Err(format!(
                    "box `{name}` at offset {at} has a 64-bit size of {large}, less than its 16-byte header"
                ));
            }
            (large, 16)
        }
        small @ 2..8 => {
            return Err(format!(
                "box `{name}` at offset {at} has size {small}, less than its 8-byte header"
            ));
        }
        size => (u64::from(size), 8),
    };
    if size > room {
        return Err(format!(
            "box `{name}` at offset {at} is {size} bytes but only {room} remain in {}",
            if top { "the file" } else { "its parent box" }
        ));
    }
    Ok(Some(BoxHeader {
        kind,
        size,
        header_len,
    }))
}

/// Checks the boxes inside a container's `content` (which starts at file offset `offset`),
/// recursively; `path` names the container (`moov/trak`).
fn check_children(content: &[u8], offset: u64, path: &str, depth: usize) -> Result<(), String> {
    // Real files nest six deep (moov/trak/mdia/minf/stbl/stsd); a hostile one could nest
    // thousands deep and overflow re_mp4's stack.
    const MAX_DEPTH: usize = 16;
    if depth > MAX_DEPTH {
        return Err(format!(
            "boxes nest more than {MAX_DEPTH} deep under `{path}` at offset {offset}"
        ));
    }
    let mut rest = content;
    let mut at = offset;
    while !rest.is_empty() {
        let header = parse_header(rest, at, rest.len() as u64, false)?;
        let Some(BoxHeader {
            kind,
            size,
            header_len,
        }) = header
        else {
            return Err(format!("a box of size 0 under `{path}` at offset {at}"));
        };
        let (this, after) = rest.split_at(size as usize);
        let body = this.get(header_len as usize..).unwrap_or_default();
        let name = format!("{path}/{}", display_kind(kind));
        if CONTAINERS.contains(&&kind) {
            check_children(body, at + header_len, &name, depth + 1)?;
        } else if &kind == b"stss" {
            check_stss(body, at, &name)?;
        }
        rest = after;
        at += size;
    }
    if path.ends_with("/stbl") {
        let place = format!("{path} at offset {offset}");
        check_ctts(content, &place)?;
        check_chunks(content, &place)?;
    }
    Ok(())
}

/// `re_mp4` subtracts 1 from every sync-sample number: one of 0 panics it.
fn check_stss(body: &[u8], at: u64, name: &str) -> Result<(), String> {
    let count = read_u32(body, 4).unwrap_or(0) as usize;
    for index in 0..count {
        match read_u32(body, 8 + 4 * index) {
            Some(0) => {
                return Err(format!(
                    "`{name}` at offset {at} lists sample 0 as a sync sample (numbers start at 1)"
                ));
            }
            Some(_) => {}
            None => {
                return Err(format!(
                    "`{name}` at offset {at} declares {count} entries but holds {}",
                    body.len().saturating_sub(8) / 4
                ));
            }
        }
    }
    Ok(())
}

/// `re_mp4` walks `ctts` runs by sample without a bound: runs covering fewer samples than
/// `stsz` declares make it index past the table and panic.
fn check_ctts(stbl: &[u8], path: &str) -> Result<(), String> {
    let (Some(ctts), Some(stsz)) = (find_child(stbl, *b"ctts"), find_child(stbl, *b"stsz")) else {
        return Ok(());
    };
    let samples = u64::from(read_u32(stsz, 8).unwrap_or(0));
    let runs = read_u32(ctts, 4).unwrap_or(0) as usize;
    let mut covered = 0_u64;
    for run in 0..runs {
        let Some(count) = read_u32(ctts, 8 + 8 * run) else {
            return Err(format!(
                "`ctts` in {path} declares {runs} runs but holds {}",
                ctts.len().saturating_sub(8) / 8
            ));
        };
        covered += u64::from(count);
    }
    if covered < samples {
        return Err(format!(
            "`ctts` in {path} covers {covered} samples but `stsz` declares {samples}"
        ));
    }
    Ok(())
}

/// `re_mp4` walks samples through `stsc` runs into `stco`/`co64` chunk offsets and through
/// `stts` runs, indexing all three without a bound: an empty `stsc`, a run of 0 samples per
/// chunk, fewer chunk offsets than the runs need or `stts` runs covering fewer samples than
/// `stsz` declares make it index past a table and panic. Checked here, in one pass over the runs.
fn check_chunks(stbl: &[u8], path: &str) -> Result<(), String> {
    let Some(stsz) = find_child(stbl, *b"stsz") else {
        return Ok(());
    };
    let samples = u64::from(read_u32(stsz, 8).unwrap_or(0));
    if samples == 0 {
        return Ok(());
    }
    let refuse = |what: String| Err(format!("{what} in {path}"));
    if let Some(stts) = find_child(stbl, *b"stts") {
        // The declared run count is bounded by the runs the box holds (a flipped count of 2^32
        // spun here: found by the mp4_index fuzz target).
        let runs = (read_u32(stts, 4).unwrap_or(0) as usize).min(stts.len().saturating_sub(8) / 8);
        let covered: u64 = (0..runs)
            .filter_map(|run| read_u32(stts, 8 + 8 * run))
            .map(u64::from)
            .sum();
        if covered < samples {
            return refuse(format!(
                "`stts` covers {covered} samples but `stsz` declares {samples}"
            ));
        }
    }
    let chunks = find_child(stbl, *b"stco")
        .or_else(|| find_child(stbl, *b"co64"))
        .map_or(0, |table| u64::from(read_u32(table, 4).unwrap_or(0)));
    let Some(stsc) = find_child(stbl, *b"stsc") else {
        return refuse("no `stsc` sample-to-chunk table".to_owned());
    };
    let runs: Vec<(u64, u64)> = (0..read_u32(stsc, 4).unwrap_or(0) as usize)
        .map_while(|run| {
            Some((
                u64::from(read_u32(stsc, 8 + 12 * run)?),
                u64::from(read_u32(stsc, 12 + 12 * run)?),
            ))
        })
        .collect();
    // The chunk (1-based) holding the last sample, run by run.
    let mut remaining = samples;
    let mut needed = 0_u64;
    for (position, &(first_chunk, per_chunk)) in runs.iter().enumerate() {
        if first_chunk == 0 {
            return refuse("an `stsc` run starts at chunk 0 (chunks count from 1)".to_owned());
        }
        let next = runs.get(position + 1).map(|&(next, _)| next);
        let run_chunks = match next {
            Some(next) if next <= first_chunk => {
                return refuse(format!(
                    "`stsc` runs are not in chunk order ({first_chunk} then {next})"
                ));
            }
            Some(next) => next - first_chunk,
            None => u64::MAX,
        };
        if per_chunk == 0 {
            if next.is_none() {
                return refuse("the last `stsc` run has 0 samples per chunk".to_owned());
            }
            // re_mp4 moves on a chunk per sample here: count it as one sample a chunk.
            let taken = remaining.min(run_chunks);
            remaining -= taken;
            needed = first_chunk - 1 + taken;
        } else {
            let capacity = run_chunks.saturating_mul(per_chunk);
            if remaining <= capacity {
                needed = first_chunk - 1 + remaining.div_ceil(per_chunk);
                remaining = 0;
            } else {
                remaining -= capacity;
                needed = first_chunk - 1 + run_chunks;
            }
        }
        if remaining == 0 {
            break;
        }
    }
    if remaining > 0 || runs.is_empty() {
        return refuse(format!(
            "`stsc` places {} of the {samples} samples `stsz` declares",
            samples - remaining
        ));
    }
    if needed > chunks {
        return refuse(format!(
            "the samples need {needed} chunks but the chunk offset table holds {chunks}"
        ));
    }
    Ok(())
}

/// The body of the first direct child of type `kind` in a container's (already checked) content.
fn find_child(mut content: &[u8], kind: [u8; 4]) -> Option<&[u8]> {
    while content.len() >= 8 {
        let size = read_u32(content, 0)? as usize;
        let (size, header_len) = if size == 1 {
            (usize::try_from(read_u64(content, 8)?).ok()?, 16)
        } else {
            (size, 8)
        };
        let this = content.get(..size)?;
        if this.get(4..8)? == kind.as_slice() {
            return this.get(header_len..);
        }
        content = content.get(size.max(8)..)?;
    }
    None
}

fn read_u32(bytes: &[u8], at: usize) -> Option<u32> {
    let mut out = [0_u8; 4];
    out.copy_from_slice(bytes.get(at..at.checked_add(4)?)?);
    Some(u32::from_be_bytes(out))
}

fn read_u64(bytes: &[u8], at: usize) -> Option<u64> {
    let mut out = [0_u8; 8];
    out.copy_from_slice(bytes.get(at..at.checked_add(8)?)?);
    Some(u64::from_be_bytes(out))
}

/// A box type for messages: its four characters, non-printable bytes escaped.
fn display_kind(kind: [u8; 4]) -> String {
    kind.iter()
        .flat_map(|&byte| std::ascii::escape_default(byte))
        .map(char::from)
        .collect()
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

    /// A box of `kind` around `body` (32-bit size).
    fn boxed(kind: [u8; 4], body: &[u8]) -> Vec<u8> {
        let mut out = ((body.len() + 8) as u32).to_be_bytes().to_vec();
        out.extend(kind);
        out.extend(body);
        out
    }

    fn check(bytes: &[u8]) -> Result<(), String> {
        check_boxes(&mut std::io::Cursor::new(bytes), bytes.len() as u64)
    }

    #[test]
    fn box_sizes_are_checked_before_re_mp4_sees_them() {
        let ftyp = boxed(*b"ftyp", b"isom\0\0\x02\0");
        let udta = boxed(*b"udta", &boxed(*b"free", b"1234"));
        let moov = boxed(
            *b"moov",
            &[boxed(*b"mvhd", &[0; 100]), udta.clone()].concat(),
        );
        assert_eq!(check(&[ftyp.clone(), moov.clone()].concat()), Ok(()));

        // A 64-bit largesize is read: a valid one passes, one under 16 does not.
        let mut large = 1_u32.to_be_bytes().to_vec();
        large.extend(b"mdat");
        large.extend(24_u64.to_be_bytes());
        large.extend([0; 8]);
        assert_eq!(
            check(&[ftyp.clone(), large.clone(), moov.clone()].concat()),
            Ok(())
        );
        large[8..16].copy_from_slice(&8_u64.to_be_bytes());
        assert!(
            check(&[ftyp.clone(), large].concat())
                .unwrap_err()
                .contains("64-bit size of 8")
        );

        // Size 0, 1 without room for a largesize, and 7, inside moov; a child past its parent.
        for size in [0_u32, 7] {
            let mut bad = moov.clone();
            bad[8..12].copy_from_slice(&size.to_be_bytes());
            let error = check(&[ftyp.clone(), bad].concat()).unwrap_err();
            assert!(
                error.contains("`moov/mvhd`") || error.contains("mvhd"),
                "{error}"
            );
        }
        let mut past = moov.clone();
        past[8..12].copy_from_slice(&200_u32.to_be_bytes());
        assert!(check(&past).unwrap_err().contains("only"));

        // Nesting a thousand deep is refused before re_mp4 recurses into it.
        let mut deep = boxed(*b"free", b"");
        for _ in 0..1000 {
            deep = boxed(*b"trak", &deep);
        }
        assert!(check(&boxed(*b"moov", &deep)).unwrap_err().contains("nest"));

        // Sample tables re_mp4 would panic on.
        let stss = boxed(*b"stss", &[0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0]);
        let stbl = boxed(*b"stbl", &stss);
        let nested = boxed(
            *b"moov",
            &boxed(*b"trak", &boxed(*b"mdia", &boxed(*b"minf", &stbl))),
        );
        assert!(check(&nested).unwrap_err().contains("sync sample"));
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
