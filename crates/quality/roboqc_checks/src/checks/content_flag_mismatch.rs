use roboqc_model::{FrameSource, Stream, StreamData};

use crate::check::{Check, EpisodeContext, declare_check};
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** What the source declares about whether a stream holds real content
    /// (`Declared::content`; RLDS `episode_metadata/has_image_0`, `has_language`, …) against the
    /// stream: declared present but absent, empty, or a single repeated value or frame (a
    /// placeholder); declared absent but holding more than `placeholder_max_distinct` distinct
    /// frames or values (real data behind a "dummy" flag). Camera frames are compared by the
    /// digests readers record without decoding (RLDS: a CRC-32C per encoded image); the
    /// language instruction by whether the episode has one. It is its own check rather than a
    /// part of `metadata_mismatch` because the flags are claims about meaning, judged by a
    /// placeholder heuristic with its own threshold, and some datasets use them loosely: they
    /// can be ignored without losing the count and shape comparisons.
    ///
    /// **Why it matters.** Mixture loaders (Octo, `OpenVLA`) use the `has_*` flags to decide which
    /// cameras and instructions to train on: a false flag on a real camera throws that view
    /// away, a true flag on a placeholder feeds the policy black frames as observations.
    ///
    /// **Thresholds.** `[checks.content_flag_mismatch]` `placeholder_max_distinct` (1): a stream
    /// declared absent may hold at most this many distinct frames or values. A stream declared
    /// present but missing fails; the other mismatches warn.
    ///
    /// **How to fix.** Regenerate the flags from the content (`has_image_N` true exactly when
    /// camera N recorded real frames), or fix the converter that wrote placeholders for a
    /// camera that was recording.
    pub struct ContentFlagMismatch {
        code: "I005",
        name: "content_flag_mismatch",
        category: Integrity,
        summary: "has_* flags (declared content) vs what the stream holds",
        judges: [],
        scope: Episode,
        settings: ContentFlagMismatchSettings,
    }
}

check_settings! {
    /// `[checks.content_flag_mismatch]`.
    pub struct ContentFlagMismatchSettings {
        /// A stream declared absent (`has_image_1 = false`) may hold at most this many distinct
        /// frames or values (a placeholder).
        placeholder_max_distinct: usize = 1,
    }
}

/// How many distinct frames or values a stream holds, when it can be told without decoding.
fn distinct(stream: &Stream) -> Option<usize> {
    match &stream.data {
        StreamData::Frames(frames) => match &frames.source {
            FrameSource::Record {
                frame_sizes,
                frame_crc32c,
                ..
            } => {
                let mut keys: Vec<(u64, u32)> = frame_sizes
                    .iter()
                    .copied()
                    .zip(frame_crc32c.iter().copied())
                    .filter(|(size, _)| *size > 0)
                    .collect();
                keys.sort_unstable();
                keys.dedup();
                Some(keys.len())
            }
            _ => None,
        },
        StreamData::Numeric(data) => {
            let mut rows: Vec<Vec<u64>> = (0..data.rows())
                .filter_map(|t| data.row(t))
                .map(|row| row.iter().map(|v| v.to_bits()).collect())
                .collect();
            rows.sort_unstable();
            rows.dedup();
            Some(rows.len())
        }
    }
}

impl Check for ContentFlagMismatch {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let episode = cx.episode;
        let max_distinct = cx
            .settings
            .spec
            .checks
            .content_flag_mismatch
            .placeholder_max_distinct;
        for (name, (present, source)) in &episode.declared.content {
            if name == "language_instruction" && episode.stream(name).is_none() {
                let has = episode
                    .meta
                    .language_instruction
                    .as_deref()
                    .is_some_and(|text| !text.trim().is_empty());
                if has != *present {
                    out.push(
                        Finding::new(
                            &Self::INFO,
                            Severity::Warn,
                            if *present {
                                format!("{source}, but the episode has no language instruction")
                            } else {
                                format!("{source}, but the episode has a language instruction")
                            },
                        )
                        .stream(name)
                        .hint("regenerate the flag from the content, or fill in the missing instruction"),
                    );
                }
                continue;
            }
            let Some(stream) = episode.stream(name) else {
                if *present {
                    out.push(
                        Finding::new(
                            &Self::INFO,
                            Severity::Fail,
                            format!("{source}, but the episode has no stream {name}"),
                        )
                        .stream(name)
                        .hint("the flag promises content the episode lacks: regenerate the flag or restore the stream"),
                    );
                }
                continue;
            };
            let Some(count) = distinct(stream) else {
                continue;
            };
            let samples = stream.len();
            let unit = if matches!(stream.data, StreamData::Frames(_)) {
                "frames"
            } else {
                "values"
            };
            if *present && samples > 1 && count <= 1 {
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Warn,
                        format!(
                            "{source}, but {name} holds {} ({samples} samples): it looks like a placeholder",
                            if count == 0 { format!("no non-empty {unit}") } else { format!("one {unit} repeated") }
                        ),
                    )
                    .stream(name)
                    .measured(count as f64, Some(2.0), "count")
                    .hint("a loader that trusts the flag trains on the placeholder: set the flag to false, or recover the real content"),
                );
            } else if !*present && count > max_distinct {
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Warn,
                        format!(
                            "{source}, but {name} holds {count} distinct {unit} of {samples} (a placeholder holds at most {max_distinct}): real content behind a \"missing\" flag"
                        ),
                    )
                    .stream(name)
                    .measured(count as f64, Some(max_distinct as f64), "count")
                    .hint("a loader that trusts the flag drops this stream: set the flag to true if the content is real, or write a true placeholder"),
                );
            }
        }
    }
}
