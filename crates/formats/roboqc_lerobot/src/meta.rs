//! Per-episode metadata: `meta/episodes.jsonl` (+ `tasks.jsonl`, `episodes_stats.jsonl`) in v2,
//! `meta/episodes/chunk-*/file-*.parquet` (+ `tasks.parquet`) in v3.

use std::collections::BTreeMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rayon::prelude::*;
use serde_json::Value;

use crate::files::Confinement;
use crate::table::{cell_numbers, cell_strings, cell_text, primitive_f64, read_batches};

/// Feature → per-dimension (min, max), as declared by the stats.
pub(crate) type Ranges = BTreeMap<String, (Vec<f64>, Vec<f64>)>;

/// Everything the meta files say about one episode.
#[derive(Debug, Clone, Default)]
pub(crate) struct EpisodeRecord {
    pub index: u64,
    pub task: Option<String>,
    pub length: Option<u64>,
    /// Scalar keys that are not LeRobot bookkeeping (operator, success, …), as text.
    pub extra: Vec<(String, String)>,
    /// Feature → per-dimension (min, max).
    pub ranges: Ranges,
    /// The file the row came from, relative to the root (`meta/episodes.jsonl`): one text
    /// shared by all the records of a file (a million-episode dataset kept a million copies).
    pub meta_source: Arc<str>,
    /// The file the ranges came from (shared likewise; empty without ranges).
    pub ranges_source: Arc<str>,
    /// v3 only: where the episode's rows and videos are (boxed: a v2 record does not pay for
    /// it).
    pub v3: Option<Box<V3Location>>,
}

/// Where a v3 episode lives inside the shared files.
#[derive(Debug, Clone, Default)]
pub(crate) struct V3Location {
    pub data_chunk: u64,
    pub data_file: u64,
    pub from_index: Option<u64>,
    pub to_index: Option<u64>,
    /// Video key → its span.
    pub videos: BTreeMap<String, VideoSpan>,
}

/// A v3 episode's span inside a concatenated video file.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct VideoSpan {
    pub chunk: u64,
    pub file: u64,
    pub from_secs: f64,
    pub to_secs: Option<f64>,
}

/// Keys of an episode row that are LeRobot bookkeeping, not user metadata.
pub(crate) fn is_bookkeeping_key(key: &str) -> bool {
    matches!(
        key,
        "dataset_from_index" | "dataset_to_index" | "length" | "tasks" | "episode_index"
    ) || ["stats/", "data/", "videos/", "meta/"]
        .iter()
        .any(|prefix| key.starts_with(prefix))
}

/// A meta file that could not be read: `(path, message)`.
pub(crate) type MetaProblem = (PathBuf, String);

/// Reads `meta/episodes.jsonl` (a row's `task_index` looked up in `tasks`, from
/// [`read_v2_tasks`]) and, when present, `meta/episodes_stats.jsonl` (v2.1; v2.0 has only
/// dataset-wide `stats.json`), keeping the ranges of the `wanted` features only.
pub(crate) fn read_v2(
    root: &Path,
    confinement: &Confinement,
    wanted: &[&str],
    tasks: &BTreeMap<u64, String>,
) -> Result<Vec<EpisodeRecord>, MetaProblem> {
    let episodes_path = root.join("meta/episodes.jsonl");
    // Each line becomes its record on the worker that parsed it: the `Value` trees are built
    // and dropped there, not one after the other on the opening thread.
    let source: Arc<str> = Arc::from("meta/episodes.jsonl");
    let mut records = read_jsonl_with(confinement, &episodes_path, |row| {
        record_of_v2_row(&row, tasks, &source)
            .ok_or_else(|| format!("a line has no integer `episode_index`: {row}"))
    })?;
    let stats_path = root.join("meta/episodes_stats.jsonl");
    if stats_path.is_file() {
        // Stats are declarations to compare with, not needed to read: a broken stats file
        // leaves the ranges empty instead of failing the dataset.
        let mut by_episode = read_v2_stats(confinement, &stats_path, wanted).unwrap_or_default();
        let source: Arc<str> = Arc::from("meta/episodes_stats.jsonl");
        for record in &mut records {
            if let Some(ranges) = by_episode.remove(&record.index) {
                record.ranges = ranges;
                record.ranges_source = Arc::clone(&source);
            }
        }
    }
    Ok(records)
}

/// One `meta/episodes.jsonl` row as a record (`None`: it has no integer `episode_index`).
fn record_of_v2_row(
    row: &Value,
    tasks: &BTreeMap<u64, String>,
    source: &Arc<str>,
) -> Option<EpisodeRecord> {
    let index = row.get("episode_index").and_then(Value::as_u64)?;
    let task = match row.get("tasks") {
        Some(Value::Array(items)) => items.first().and_then(Value::as_str).map(str::to_owned),
        Some(Value::String(task)) => Some(task.clone()),
        _ => None,
    }
    .or_else(|| {
        row.get("task_index")
            .and_then(Value::as_u64)
            .and_then(|task| tasks.get(&task).cloned())
    });
    let extra = match row {
        Value::Object(map) => map
            .iter()
            .filter(|(key, _)| !is_bookkeeping_key(key))
            .filter_map(|(key, value)| Some((key.clone(), scalar_text(value)?)))
            .collect(),
        _ => Vec::new(),
    };
    Some(EpisodeRecord {
        index,
        task,
        length: row.get("length").and_then(Value::as_u64),
        extra,
        meta_source: Arc::clone(source),
        ..EpisodeRecord::default()
    })
}

/// Reads every `meta/episodes/chunk-*/file-*.parquet` in order.
pub(crate) fn read_v3(
    root: &Path,
    confinement: &Confinement,
) -> Result<Vec<EpisodeRecord>, MetaProblem> {
    let files = episodes_files(root);
    if files.is_empty() {
        return Err((
            root.join("meta/episodes"),
            "no `chunk-*/file-*.parquet` episode metadata files".to_owned(),
        ));
    }
    let mut records = Vec::new();
    for path in files {
        let relative: Arc<str> = Arc::from(relative_text(root, &path));
        confinement
            .check(&path)
            .map_err(|message| (path.clone(), message))?;
        let batches = read_batches(&path).map_err(|message| (path.clone(), message))?;
        for batch in batches {
            let schema = batch.schema();
            let column = |name: &str| batch.column_by_name(name).map(AsRef::as_ref);
            let number = |name: &str, row: usize| {
                column(name)
                    .and_then(primitive_f64)
                    .and_then(|values| values.get(row).copied())
                    .filter(|value| value.is_finite())
            };
            let video_keys: Vec<String> = schema
                .fields()
                .iter()
                .filter_map(|field| {
                    field
                        .name()
                        .strip_prefix("videos/")?
                        .strip_suffix("/file_index")
                        .map(str::to_owned)
                })
                .collect();
            for row in 0..batch.num_rows() {
                let Some(index) = number("episode_index", row) else {
                    return Err((path, format!("row {row} has no `episode_index`")));
                };
                let mut record = EpisodeRecord {
                    index: index as u64,
                    task: column("tasks")
                        .and_then(|tasks| cell_strings(tasks, row).into_iter().next()),
                    length: number("length", row).map(|length| length as u64),
                    meta_source: Arc::clone(&relative),
                    ..EpisodeRecord::default()
                };
                let mut location = V3Location {
                    data_chunk: number("data/chunk_index", row).unwrap_or(0.0) as u64,
                    data_file: number("data/file_index", row).unwrap_or(0.0) as u64,
                    from_index: number("dataset_from_index", row).map(|v| v as u64),
                    to_index: number("dataset_to_index", row).map(|v| v as u64),
                    videos: BTreeMap::new(),
                };
                for key in &video_keys {
                    let field = |name: &str| number(&format!("videos/{key}/{name}"), row);
                    location.videos.insert(
                        key.clone(),
                        VideoSpan {
                            chunk: field("chunk_index").unwrap_or(0.0) as u64,
                            file: field("file_index").unwrap_or(0.0) as u64,
                            from_secs: field("from_timestamp").unwrap_or(0.0),
                            to_secs: field("to_timestamp"),
                        },
                    );
                }
                record.v3 = Some(Box::new(location));
                for (field, array) in schema.fields().iter().zip(batch.columns()) {
                    let name = field.name();
                    if let Some(stat) = name.strip_prefix("stats/") {
                        let Some((feature, "min")) = stat.rsplit_once('/') else {
                            continue;
                        };
                        let max = column(&format!("stats/{feature}/max"))
                            .and_then(|max| cell_numbers(max, row));
                        if let (Some(min), Some(max)) = (cell_numbers(array.as_ref(), row), max) {
                            record.ranges.insert(feature.to_owned(), (min, max));
                            record.ranges_source = Arc::clone(&relative);
                        }
                    } else if !is_bookkeeping_key(name)
                        && let Some(text) = cell_text(array.as_ref(), row)
                    {
                        record.extra.push((name.clone(), text));
                    }
                }
                records.push(record);
            }
        }
    }
    Ok(records)
}

/// `meta/tasks.parquet`: task index → task. LeRobot writes it from a pandas frame indexed by
/// the task text, so the text is in `__index_level_0__` (or `task` in other writers).
pub(crate) fn read_v3_tasks(root: &Path, confinement: &Confinement) -> BTreeMap<u64, String> {
    let path = root.join("meta/tasks.parquet");
    let Ok(batches) = confinement.check(&path).and_then(|()| read_batches(&path)) else {
        return BTreeMap::new();
    };
    let mut tasks = BTreeMap::new();
    for batch in batches {
        let text = batch
            .column_by_name("task")
            .or_else(|| batch.column_by_name("__index_level_0__"));
        let (Some(text), Some(index)) = (
            text,
            batch
                .column_by_name("task_index")
                .and_then(|column| primitive_f64(column.as_ref())),
        ) else {
            continue;
        };
        for (row, value) in index.iter().enumerate() {
            if let Some(task) = cell_text(text.as_ref(), row) {
                tasks.insert(*value as u64, task);
            }
        }
    }
    tasks
}

/// `meta/tasks.jsonl`: task index → task (v2).
pub(crate) fn read_v2_tasks(root: &Path, confinement: &Confinement) -> BTreeMap<u64, String> {
    read_jsonl(confinement, &root.join("meta/tasks.jsonl"))
        .unwrap_or_default()
        .into_iter()
        .filter_map(|task| {
            Some((
                task.get("task_index")?.as_u64()?,
                task.get("task")?.as_str()?.to_owned(),
            ))
        })
        .collect()
}

fn episodes_files(root: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for chunk in sorted_dir(&root.join("meta/episodes")) {
        if chunk.is_dir() {
            files.extend(
                sorted_dir(&chunk)
                    .into_iter()
                    .filter(|file| file.extension().is_some_and(|ext| ext == "parquet")),
            );
        }
    }
    files
}

fn sorted_dir(path: &Path) -> Vec<PathBuf> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(path)
        .map(|entries| entries.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    entries.sort();
    entries
}

pub(crate) fn relative_text(root: &Path, path: &Path) -> String {
    path.strip_prefix(root)
        .unwrap_or(path)
        .to_string_lossy()
        .into_owned()
}

/// Lines are parsed in parallel (a 1000-episode dataset's meta files are megabytes of JSON
/// read before any episode can be checked), and kept in file order.
fn read_jsonl(confinement: &Confinement, path: &Path) -> Result<Vec<Value>, MetaProblem> {
    read_jsonl_with(confinement, path, Ok)
}

/// Each line parsed and turned into a `T` by `convert` in parallel, kept in file order. The
/// error is the first bad line's, in file order.
fn read_jsonl_with<T: Send>(
    confinement: &Confinement,
    path: &Path,
    convert: impl Fn(Value) -> Result<T, String> + Sync,
) -> Result<Vec<T>, MetaProblem> {
    // The file is read in blocks of JSONL_BLOCK_BYTES cut at a line end, each block's lines
    // converted in parallel and appended: one block of text and its lines are held at a time,
    // never the whole file (a million-episode `episodes.jsonl` is over 100 MB).
    let problem = |message: String| (path.to_path_buf(), message);
    confinement.check(path).map_err(problem)?;
    let file = crate::files::open_regular(path)
        .map_err(|error| problem(format!("cannot read: {error}")))?;
    let mut input = file.take(crate::META_MAX_BYTES);
    let mut out = Vec::new();
    let mut block: Vec<u8> = Vec::new();
    let mut first_line = 0_usize;
    loop {
        let kept = block.len();
        block.resize(kept + JSONL_BLOCK_BYTES, 0);
        let read = read_full(&mut input, block.get_mut(kept..).unwrap_or_default())
            .map_err(|error| problem(format!("cannot read: {error}")))?;
        block.truncate(kept + read);
        let at_end = read == 0;
        // Whole lines only; a partial last line waits for the next block.
        let cut = if at_end {
            block.len()
        } else {
            match block.iter().rposition(|&byte| byte == b'\n') {
                Some(newline) => newline + 1,
                None => continue,
            }
        };
        let text = std::str::from_utf8(block.get(..cut).unwrap_or_default())
            .map_err(|error| problem(format!("not UTF-8 text: {error}")))?;
        let lines: Vec<(usize, &str)> = text
            .lines()
            .enumerate()
            .filter(|(_, line)| !line.trim().is_empty())
            .collect();
        let line_count = text.lines().count();
        let converted: Vec<Result<T, String>> = lines
            .par_iter()
            .map(|&(number, line)| {
                let value = serde_json::from_str(line).map_err(|error| {
                    format!("line {} is not JSON: {error}", first_line + number + 1)
                })?;
                convert(value)
            })
            .collect();
        for item in converted {
            out.push(item.map_err(problem)?);
        }
        first_line += line_count;
        block.drain(..cut);
        if at_end {
            return Ok(out);
        }
    }
}

/// Text read per block by [`read_jsonl_with`].
const JSONL_BLOCK_BYTES: usize = 4 << 20;

/// Fills `buffer` as far as the input allows; fewer bytes only at the end.
fn read_full(input: &mut impl std::io::Read, buffer: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while let Some(rest) = buffer.get_mut(filled..).filter(|rest| !rest.is_empty()) {
        match input.read(rest) {
            Ok(0) => break,
            Ok(read) => filled += read,
            Err(error) if error.kind() == std::io::ErrorKind::Interrupted => {}
            Err(error) => return Err(error),
        }
    }
    Ok(filled)
}

/// `meta/episodes_stats.jsonl`: episode → ranges of the `wanted` features (a later line for the
/// same episode replaces an earlier one). `None` when the file cannot be read or a line is not
/// JSON. Lines are parsed in parallel, then applied in file order.
fn read_v2_stats(
    confinement: &Confinement,
    path: &Path,
    wanted: &[&str],
) -> Option<BTreeMap<u64, Ranges>> {
    let text = confinement.read_text(path, crate::META_MAX_BYTES).ok()?;
    let lines: Vec<&str> = text
        .lines()
        .filter(|line| !line.trim().is_empty())
        .collect();
    let parsed: Vec<crate::stats::StatsLine> = lines
        .par_iter()
        .map(|line| crate::stats::parse_line(line, wanted))
        .collect::<Result<_, _>>()
        .ok()?;
    let mut by_episode = BTreeMap::new();
    for line in parsed {
        if let (Some(index), Some(ranges)) = (line.index, line.ranges) {
            by_episode.insert(index, ranges);
        }
    }
    Some(by_episode)
}

fn scalar_text(value: &Value) -> Option<String> {
    match value {
        Value::String(text) => Some(text.clone()),
        Value::Bool(flag) => Some(flag.to_string()),
        Value::Number(number) => Some(number.to_string()),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jsonl_is_read_in_blocks_with_lines_across_their_ends() {
        // More than one block, so lines straddle the cuts; line numbers count across blocks.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.jsonl");
        let line = |index: usize| {
            format!(
                "{{\"episode_index\": {index}, \"pad\": \"{}\"}}\n",
                "x".repeat(index % 97)
            )
        };
        let count = 3 * JSONL_BLOCK_BYTES / 60;
        let mut text: String = (0..count).map(line).collect();
        std::fs::write(&path, &text).unwrap();
        let confinement = Confinement::new(dir.path());
        let rows = read_jsonl(&confinement, &path).unwrap();
        assert_eq!(rows.len(), count);
        for (index, row) in rows.iter().enumerate() {
            assert_eq!(row["episode_index"].as_u64(), Some(index as u64));
        }
        text.push_str("not json\n");
        std::fs::write(&path, &text).unwrap();
        let (_, message) = read_jsonl(&confinement, &path).unwrap_err();
        assert!(
            message.contains(&format!("line {}", count + 1)),
            "{message}"
        );
    }

    #[test]
    fn bookkeeping_keys_are_not_metadata() {
        for key in [
            "stats/action/min",
            "data/chunk_index",
            "videos/cam/from_timestamp",
            "meta/episodes/file_index",
            "dataset_from_index",
            "length",
            "tasks",
        ] {
            assert!(is_bookkeeping_key(key), "{key}");
        }
        assert!(!is_bookkeeping_key("operator"));
        assert!(!is_bookkeeping_key("success"));
    }
}
