use std::collections::BTreeMap;

use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::frame_range;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** That no `frame_index` value appears twice in a stream's table.
    ///
    /// **Why it matters.** Loaders index frames by `frame_index`; a repeated index silently pairs
    /// an observation with another step's action, or makes LeRobot's delta-timestamp queries fail.
    ///
    /// **Thresholds.** Any duplicate fails.
    ///
    /// **How to fix.** Usually a recorder that wrote a step twice after a stall: drop the repeated
    /// rows (keep the first of each index) and re-number, or re-record the episode.
    pub struct DuplicateFrameIndex {
        code: "T002",
        name: "duplicate_frame_index",
        category: Timing,
        summary: "frame_index values that appear more than once",
        judges: [],
        scope: Episode,
        settings: crate::settings::NoSettings,
    }
}

impl Check for DuplicateFrameIndex {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        for timeline in cx.timelines() {
            let Some(indices) = &timeline.stream.frame_index else {
                continue;
            };
            if indices.windows(2).all(|pair| pair[0] < pair[1]) {
                continue; // strictly increasing: nothing repeats (the usual case, no map needed)
            }
            let mut seen: BTreeMap<i64, usize> = BTreeMap::new();
            let mut duplicates = 0usize;
            let mut first_row = None;
            let mut last_row = 0;
            for (row, index) in indices.iter().enumerate() {
                let count = seen.entry(*index).or_insert(0);
                *count += 1;
                if *count > 1 {
                    duplicates += 1;
                    first_row.get_or_insert(row);
                    last_row = row;
                }
            }
            let Some(first_row) = first_row else {
                continue;
            };
            let values: Vec<String> = seen
                .iter()
                .filter(|(_, count)| **count > 1)
                .take(5)
                .map(|(index, count)| format!("{index} ×{count}"))
                .collect();
            out.push(
                Finding::new(
                    &Self::INFO,
                    Severity::Fail,
                    format!(
                        "{} has {duplicates} rows with a repeated frame_index (first at row {first_row}; {})",
                        timeline.label(),
                        values.join(", ")
                    ),
                )
                .stream(&timeline.stream.name)
                .measured(duplicates as f64, Some(0.0), "count")
                .range(frame_range(&timeline.stream.timestamps.nanos, first_row, last_row))
                .hint("drop the repeated rows (keep the first of each frame_index) and re-number, or re-record the episode"),
            );
        }
    }
}
