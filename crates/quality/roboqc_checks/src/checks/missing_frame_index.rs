use std::borrow::Cow;

use crate::check::{Check, EpisodeContext, declare_check};
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** That a stream's `frame_index` runs 0, 1, 2, … without holes.
    ///
    /// **Why it matters.** A missing index is a step the recorder lost: the action sequence jumps,
    /// and frame-indexed loaders fetch the wrong video frame for every later step.
    ///
    /// **Thresholds.** Any missing index fails; an index sequence not starting at 0 is info.
    ///
    /// **How to fix.** Find why the recorder skipped steps (a stalled callback, a full queue);
    /// re-record, or re-number only if the rows really are consecutive in time.
    pub struct MissingFrameIndex {
        code: "T003",
        name: "missing_frame_index",
        category: Timing,
        summary: "holes in the frame_index sequence",
        judges: [],
        scope: Episode,
        settings: crate::settings::NoSettings,
    }
}

impl Check for MissingFrameIndex {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        for timeline in cx.timelines() {
            let Some(indices) = &timeline.stream.frame_index else {
                continue;
            };
            // The distinct indices, ascending. A recorder writes them ascending already
            // (checked in one pass); only otherwise are they sorted. A sorted `Vec` instead of
            // a `BTreeSet`: one allocation instead of a node per few indices.
            let unique: Cow<'_, [i64]> = if indices.windows(2).all(|pair| pair[0] < pair[1]) {
                Cow::Borrowed(indices.as_slice())
            } else {
                let mut sorted = indices.clone();
                sorted.sort_unstable();
                sorted.dedup();
                Cow::Owned(sorted)
            };
            let (Some(&first), Some(&last)) = (unique.first(), unique.last()) else {
                continue;
            };
            if first != 0 {
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Info,
                        format!("{} starts at frame_index {first}, not 0", timeline.label()),
                    )
                    .stream(&timeline.stream.name)
                    .measured(first as f64, Some(0.0), "frames")
                    .hint("LeRobot expects each episode's frame_index to start at 0; re-number if this is not intended"),
                );
            }
            let span = (last - first + 1) as usize;
            let missing = span.saturating_sub(unique.len());
            if missing == 0 {
                continue;
            }
            let holes: Vec<String> = unique
                .iter()
                .zip(unique.iter().skip(1))
                .filter(|(a, b)| **b - **a > 1)
                .take(5)
                .map(|(a, b)| {
                    if *b - *a == 2 {
                        format!("{}", a + 1)
                    } else {
                        format!("{}–{}", a + 1, b - 1)
                    }
                })
                .collect();
            out.push(
                Finding::new(
                    &Self::INFO,
                    Severity::Fail,
                    format!(
                        "{} is missing {missing} of {span} frame indices between {first} and {last} (missing: {})",
                        timeline.label(),
                        holes.join(", ")
                    ),
                )
                .stream(&timeline.stream.name)
                .measured(missing as f64, Some(0.0), "count")
                .hint("the recorder lost steps: find the stall (callback, queue, disk) and re-record this episode"),
            );
        }
    }
}
