use roboqc_model::{NANOS_PER_SEC, StreamData};

use crate::check::{Check, EpisodeContext, declare_check};
use crate::series::{median, steps};
use crate::settings::check_settings;
use roboqc_findings::{CheckInfo, CheckOutput};
use roboqc_findings::{Finding, Severity};

declare_check! {
    /// **What it checks.** What the dataset's metadata declares against what the episode holds:
    /// the declared length (LeRobot `episodes.jsonl` / episodes parquet `length`, robomimic
    /// `num_samples`) against the rows; declared feature shapes (`meta/info.json`) against the
    /// columns; declared per-episode min/max (`episodes_stats`) against the data; declared video
    /// fps against the camera's frame spacing and against the dataset fps.
    ///
    /// **Why it matters.** Loaders trust the metadata: a wrong length makes LeRobot index past the
    /// episode, a wrong shape breaks batching, stale stats break normalisation.
    ///
    /// **Thresholds.** A length or shape mismatch fails; range and fps mismatches warn
    /// (`[checks.metadata_mismatch]` `range_tolerance` 0.1%, `fps_tolerance` 2%).
    ///
    /// **How to fix.** Regenerate the metadata from the data (LeRobot: recompute
    /// `episodes.jsonl` lengths and `episodes_stats.jsonl`), or find why the data is shorter than
    /// what was declared (an interrupted write).
    pub struct MetadataMismatch {
        code: "I002",
        name: "metadata_mismatch",
        category: Integrity,
        summary: "declared counts, shapes, ranges and fps vs the data",
        judges: [],
        scope: Episode,
        settings: MetadataMismatchSettings,
    }
}

check_settings! {
    /// `[checks.metadata_mismatch]`.
    pub struct MetadataMismatchSettings {
        /// Relative tolerance when comparing declared and actual min/max.
        range_tolerance: f64 = 1e-3,
        /// Relative tolerance when comparing declared and measured rates.
        fps_tolerance: f64 = 0.02,
    }
}

impl Check for MetadataMismatch {
    fn info(&self) -> &'static CheckInfo {
        &Self::INFO
    }

    #[expect(
        clippy::too_many_lines,
        reason = "four declarations compared in one pass"
    )]
    fn run(&self, cx: &EpisodeContext<'_>, out: &mut CheckOutput) {
        let episode = cx.episode;
        let declared = &episode.declared;
        let thresholds = &cx.settings.spec.checks.metadata_mismatch;
        let table = episode
            .roles
            .action
            .as_ref()
            .and_then(|a| episode.stream(&a.stream))
            .or_else(|| episode.numeric_streams().map(|(s, _)| s).next());
        if let (Some((length, source)), Some(table)) = (&declared.length, table) {
            let rows = table.len() as u64;
            if rows != *length {
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Fail,
                        format!("{source} declares {length} frames, but {} holds {rows}", table.name),
                    )
                    .stream(&table.name)
                    .measured(rows as f64, Some(*length as f64), "count")
                    .hint("regenerate the episode metadata from the data, or find why the data is shorter than declared (an interrupted write)"),
                );
            }
        }
        for shape in &declared.shapes {
            let Some(stream) = episode.stream(&shape.stream) else {
                continue;
            };
            let StreamData::Numeric(data) = &stream.data else {
                continue;
            };
            let expected: usize = shape.shape.iter().product::<usize>().max(1);
            if data.dims() != expected {
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Fail,
                        format!(
                            "{} declares shape {:?} for {}, but the data has {} columns",
                            shape.source, shape.shape, shape.stream, data.dims()
                        ),
                    )
                    .stream(&shape.stream)
                    .measured(data.dims() as f64, Some(expected as f64), "count")
                    .hint("fix the feature's shape in the metadata or the writer that produced the columns"),
                );
            }
        }
        for (name, (mins, maxs, source)) in &declared.ranges {
            let Some(stream) = episode.stream(name) else {
                continue;
            };
            let StreamData::Numeric(data) = &stream.data else {
                continue;
            };
            let unit = stream.unit.as_deref().unwrap_or("unitless");
            let mut worst: Option<(usize, &str, f64, f64)> = None;
            let mut count = 0;
            let used = data.dims().min(mins.len()).min(maxs.len());
            for (dim, column) in cx.numeric.finite_columns(data)[..used].iter().enumerate() {
                if column.count == 0 {
                    continue;
                }
                let (low, high) = (column.min, column.max);
                let span = (maxs[dim] - mins[dim]).abs().max(1e-9);
                for (which, actual, stated) in [("min", low, mins[dim]), ("max", high, maxs[dim])] {
                    if (actual - stated).abs() > thresholds.range_tolerance * span.max(stated.abs())
                    {
                        count += 1;
                        worst.get_or_insert((dim, which, stated, actual));
                    }
                }
            }
            if let Some((dim, which, stated, actual)) = worst {
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Warn,
                        format!(
                            "{source} is stale for {name}: {count} min/max values disagree with the data (e.g. column {dim}: declared {which} {stated:.6}, data {actual:.6})"
                        ),
                    )
                    .stream(name)
                    .measured(actual, Some(stated), unit)
                    .hint("recompute the per-episode statistics (LeRobot episodes_stats) from the data"),
                );
            }
        }
        for camera in episode.cameras() {
            let Some(declared_fps) = declared.video_fps.get(&camera.name).copied() else {
                continue;
            };
            if let Some(dataset_fps) = episode.meta.fps
                && (declared_fps - dataset_fps).abs() > thresholds.fps_tolerance * dataset_fps
            {
                out.push(
                    Finding::new(
                        &Self::INFO,
                        Severity::Warn,
                        format!("camera {} declares {declared_fps} fps but the dataset runs at {dataset_fps} fps", camera.name),
                    )
                    .stream(&camera.name)
                    .measured(declared_fps, Some(dataset_fps), "Hz")
                    .hint("LeRobot expects every video at the dataset fps: re-encode the video or correct the metadata"),
                );
            }
            let steps: Vec<f64> = steps(&camera.timestamps.nanos)
                .into_iter()
                .filter(|s| *s > 0)
                .map(|s| s as f64)
                .collect();
            if let Some(step) = median(&steps) {
                let measured = NANOS_PER_SEC / step;
                if (measured - declared_fps).abs() > thresholds.fps_tolerance * declared_fps {
                    out.push(
                        Finding::new(
                            &Self::INFO,
                            Severity::Warn,
                            format!("camera {} frames are {:.1} ms apart ({measured:.2} fps), but {declared_fps} fps is declared", camera.name, step / 1e6),
                        )
                        .stream(&camera.name)
                        .measured(measured, Some(declared_fps), "Hz")
                        .hint("re-encode the video at the declared fps or correct the metadata"),
                    );
                }
            }
        }
    }
}
