//! Reading LeRobot parquet tables into `f64` columns, and Arrow cells into text.

use std::io::Read as _;
use std::path::Path;
use std::sync::Arc;

use arrow_array::cast::AsArray;
use arrow_array::types::{
    Float16Type, Float32Type, Float64Type, Int8Type, Int16Type, Int32Type, Int64Type, UInt8Type,
    UInt16Type, UInt32Type, UInt64Type,
};
use arrow_array::{Array, RecordBatch};
use arrow_schema::DataType;
use bytes::{Buf as _, Bytes};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::{
    ArrowReaderMetadata, ArrowReaderOptions, ParquetRecordBatchReaderBuilder,
};
use parquet::errors::ParquetError;
use parquet::file::reader::{ChunkReader, Length};
use parquet::file::statistics::Statistics;

/// A column read as `[rows, dims]` row-major `f64`.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Column {
    pub dims: usize,
    pub values: Vec<f64>,
}

/// What came out of reading some columns of a table.
#[derive(Debug, Default)]
pub(crate) struct Table {
    pub rows: usize,
    /// Column name → values, or why the column could not be used.
    pub columns: Vec<(String, Result<Column, String>)>,
    /// Columns of the file, all of them (also those not read).
    pub present: Vec<String>,
}

impl Table {
    pub fn column(&self, name: &str) -> Option<&Result<Column, String>> {
        self.columns
            .iter()
            .find(|(column, _)| column == name)
            .map(|(_, result)| result)
    }

    /// Moves a column's values out of the table (they become the stream's values without a
    /// copy); the column stays listed, empty.
    pub fn take_column(&mut self, name: &str) -> Option<Result<Column, String>> {
        self.columns
            .iter_mut()
            .find(|(column, _)| column == name)
            .map(|(_, result)| match result {
                Ok(column) => Ok(std::mem::take(column)),
                Err(error) => Err(error.clone()),
            })
    }
}

/// A column to read and how many values each row must hold (`None`: take what is there).
pub(crate) struct Request<'a> {
    pub name: &'a str,
    pub dims: Option<usize>,
}

/// Which rows of a shared v3 file belong to the episode.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Selection {
    /// Rows whose `episode_index` equals this.
    pub episode: i64,
    /// `[dataset_from_index, dataset_to_index)` of the global `index` column, used when a file
    /// has no `episode_index` column.
    pub index_range: Option<(u64, u64)>,
}

/// Reads `requests` from the parquet file at `path`. With a selection, only the episode's rows
/// are kept (v3 files hold many episodes).
///
/// Row groups whose `episode_index` statistics exclude the episode are never decoded: LeRobot v3
/// writes episodes in order, so the min/max per row group prune well. Inside the remaining row
/// groups rows are filtered after decoding, which costs at most one row group per file side.
/// Columns not requested (PNG image columns above all) are not decoded either.
///
/// A whole-episode file (v2) of up to [`IN_MEMORY_MAX_BYTES`] is read with one `read` call and
/// decoded from memory: reading it through `File` costs a `dup`, a seek, a read and a `close`
/// per column chunk, which for LeRobot's small per-episode files took longer than the decoding.
/// Its plain numeric columns are read by [`crate::leaf_columns`]; anything else about it (or a
/// file of many episodes) goes through Arrow.
pub(crate) fn read_table(
    path: &Path,
    requests: &[Request<'_>],
    selection: Option<Selection>,
) -> Result<Table, String> {
    let mut file =
        crate::files::open_regular(path).map_err(|error| format!("cannot open: {error}"))?;
    let length = file.metadata().map_or(u64::MAX, |metadata| metadata.len());
    if selection.is_none() && length <= IN_MEMORY_MAX_BYTES {
        // Exactly the length just read, in one `read`: `read_to_end` would ask the size again
        // and read in growing pieces (three reads for a 37 kB file). A file that changed
        // meanwhile fails to read or to decode.
        let mut bytes = vec![0; usize::try_from(length).unwrap_or(0)];
        file.read_exact(&mut bytes)
            .map_err(|error| format!("not a readable parquet file: {error}"))?;
        let memory = InMemory(Bytes::from(bytes));
        let metadata = load_metadata(&memory)?;
        if let Some(table) = crate::leaf_columns::read(
            &Arc::new(memory.clone()),
            metadata.metadata(),
            metadata.schema(),
            requests,
        ) {
            return Ok(table);
        }
        read_table_with(memory, metadata, requests, selection)
    } else {
        let metadata = load_metadata(&file)?;
        read_table_with(file, metadata, requests, selection)
    }
}

/// The file's footer and Arrow schema, as [`ParquetRecordBatchReaderBuilder::try_new`] reads
/// them.
fn load_metadata<R: ChunkReader>(reader: &R) -> Result<ArrowReaderMetadata, String> {
    ArrowReaderMetadata::load(reader, ArrowReaderOptions::default())
        .map_err(|error| format!("not a readable parquet file: {error}"))
}

/// A file's bytes read through [`crate::leaf_columns`] only (`None`: it declines), for tests
/// that compare it with [`arrow_table`].
#[cfg(test)]
pub(crate) fn leaf_table(bytes: Bytes, requests: &[Request<'_>]) -> Option<Table> {
    let memory = InMemory(bytes);
    let metadata = load_metadata(&memory).ok()?;
    crate::leaf_columns::read(
        &Arc::new(memory),
        metadata.metadata(),
        metadata.schema(),
        requests,
    )
}

/// A file's bytes read through Arrow only.
#[cfg(test)]
pub(crate) fn arrow_table(bytes: Bytes, requests: &[Request<'_>]) -> Result<Table, String> {
    let memory = InMemory(bytes);
    let metadata = load_metadata(&memory)?;
    read_table_with(memory, metadata, requests, None)
}

/// Files up to this size are read into memory whole (a v2 episode without images is ~30 kB).
const IN_MEMORY_MAX_BYTES: u64 = 16 << 20;

/// A file's bytes, read as [`File`] reads them: same lengths, same end-of-file errors.
#[derive(Clone)]
struct InMemory(Bytes);

impl Length for InMemory {
    fn len(&self) -> u64 {
        self.0.len() as u64
    }
}

impl ChunkReader for InMemory {
    type T = bytes::buf::Reader<Bytes>;

    fn get_read(&self, start: u64) -> parquet::errors::Result<Self::T> {
        // Like a seek past the end: reads then return nothing.
        let start = usize::try_from(start).map_or(self.0.len(), |s| s.min(self.0.len()));
        Ok(self.0.slice(start..).reader())
    }

    fn get_bytes(&self, start: u64, length: usize) -> parquet::errors::Result<Bytes> {
        let start = usize::try_from(start).map_or(self.0.len(), |s| s.min(self.0.len()));
        let read = (self.0.len() - start).min(length);
        if read != length {
            return Err(ParquetError::EOF(format!(
                "Expected to read {length} bytes, read only {read}"
            )));
        }
        Ok(self.0.slice(start..start + length))
    }
}

fn read_table_with<R: ChunkReader + 'static>(
    reader: R,
    metadata: ArrowReaderMetadata,
    requests: &[Request<'_>],
    selection: Option<Selection>,
) -> Result<Table, String> {
    let builder = ParquetRecordBatchReaderBuilder::new_with_metadata(reader, metadata);
    let schema = builder.schema().clone();
    let present: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();

    let mut wanted: Vec<usize> = requests
        .iter()
        .filter_map(|request| schema.index_of(request.name).ok())
        .collect();
    if selection.is_some() {
        wanted.extend(schema.index_of("episode_index").ok());
        wanted.extend(schema.index_of("index").ok());
    }
    wanted.sort_unstable();
    wanted.dedup();
    // Arrow fields of a parquet-written schema are the parquet root columns, in order.
    let mask = ProjectionMask::roots(builder.parquet_schema(), wanted.iter().copied());

    let mut builder = builder.with_projection(mask);
    if let Some(selection) = selection {
        let groups = row_groups_for(builder.metadata(), selection.episode);
        builder = builder.with_row_groups(groups);
    }
    let reader = builder
        .build()
        .map_err(|error| format!("not a readable parquet file: {error}"))?;

    let mut accumulators: Vec<(String, Result<Column, String>)> = requests
        .iter()
        .map(|request| {
            let start = if present.iter().any(|name| name == request.name) {
                Ok(Column {
                    dims: request.dims.unwrap_or(0),
                    values: Vec::new(),
                })
            } else {
                Err("absent".to_owned())
            };
            (request.name.to_owned(), start)
        })
        .collect();
    let mut rows = 0;
    for batch in reader {
        let batch = batch.map_err(|error| format!("corrupt data: {error}"))?;
        let selected = selected_rows(&batch, selection)?;
        rows += selected.len();
        for (name, accumulator) in &mut accumulators {
            let Ok(column) = accumulator else { continue };
            let Some(array) = batch.column_by_name(name) else {
                continue;
            };
            if let Err(error) = append_rows(array.as_ref(), &selected, column) {
                *accumulator = Err(error);
            }
        }
    }
    Ok(Table {
        rows,
        columns: accumulators,
        present,
    })
}

/// Row groups that may hold `episode` according to their `episode_index` min/max.
fn row_groups_for(metadata: &parquet::file::metadata::ParquetMetaData, episode: i64) -> Vec<usize> {
    let column = metadata
        .file_metadata()
        .schema_descr()
        .columns()
        .iter()
        .position(|column| column.path().string() == "episode_index");
    (0..metadata.num_row_groups())
        .filter(|&group| {
            let Some(column) = column else { return true };
            let stats = metadata
                .row_groups()
                .get(group)
                .and_then(|group| group.columns().get(column))
                .and_then(|chunk| chunk.statistics());
            match stats {
                Some(Statistics::Int64(stats)) => match (stats.min_opt(), stats.max_opt()) {
                    (Some(&min), Some(&max)) => min <= episode && episode <= max,
                    _ => true,
                },
                Some(Statistics::Int32(stats)) => match (stats.min_opt(), stats.max_opt()) {
                    (Some(&min), Some(&max)) => {
                        i64::from(min) <= episode && episode <= i64::from(max)
                    }
                    _ => true,
                },
                // No usable statistics: read the group and filter its rows.
                _ => true,
            }
        })
        .collect()
}

fn selected_rows(batch: &RecordBatch, selection: Option<Selection>) -> Result<Vec<usize>, String> {
    let Some(selection) = selection else {
        return Ok((0..batch.num_rows()).collect());
    };
    let rows_where =
        |name: &str, keep: &dyn Fn(f64) -> bool| -> Option<Result<Vec<usize>, String>> {
            let column = batch.column_by_name(name)?;
            Some(
                primitive_f64(column.as_ref())
                    .map(|values| {
                        values
                            .iter()
                            .enumerate()
                            .filter(|(_, value)| keep(**value))
                            .map(|(row, _)| row)
                            .collect()
                    })
                    .ok_or_else(|| format!("the `{name}` column is not an integer column")),
            )
        };
    let episode = selection.episode as f64;
    if let Some(rows) = rows_where("episode_index", &|value| (value - episode).abs() < 0.5) {
        return rows;
    }
    if let Some((from, to)) = selection.index_range
        && let Some(rows) = rows_where("index", &|value| (from as f64..to as f64).contains(&value))
    {
        return rows;
    }
    Err(
        "the table has neither an `episode_index` nor an `index` column to select the episode by"
            .to_owned(),
    )
}

/// Appends the selected rows of `array` to `column`, checking that every row holds
/// `column.dims` values (0 means "not known yet": the first row decides).
///
/// Values go straight from the Arrow buffers into `column.values`, a run of consecutive rows at a
/// time (a whole v2 table is one run): no per-value null test where the array has no nulls and
/// no intermediate `Vec<f64>` of the child array.
fn append_rows(array: &dyn Array, rows: &[usize], column: &mut Column) -> Result<(), String> {
    if is_numeric(array.data_type()) {
        check_dims(column, 1)?;
        for run in row_runs(rows) {
            extend_f64(array, run, &mut column.values)?;
        }
        return Ok(());
    }
    let (child, spans): (&dyn Array, Spans<'_>) = match array.data_type() {
        DataType::List(_) => {
            let list = array.as_list::<i32>();
            (list.values().as_ref(), Spans::I32(list.value_offsets()))
        }
        DataType::LargeList(_) => {
            let list = array.as_list::<i64>();
            (list.values().as_ref(), Spans::I64(list.value_offsets()))
        }
        DataType::FixedSizeList(_, _) => {
            let list = array.as_fixed_size_list();
            (
                list.values().as_ref(),
                Spans::Fixed {
                    offset: list.value_offset_at(0),
                    length: list.value_length() as usize,
                    rows: list.len(),
                },
            )
        }
        other => return Err(format!("column type {other} is not numeric")),
    };
    if !is_numeric(child.data_type()) {
        return Err(format!(
            "list items of type {} are not numeric",
            child.data_type()
        ));
    }
    if let Spans::Fixed { offset, length, .. } = spans
        && array.null_count() == 0
    {
        // Every row holds `length` values, back to back: one copy per run of rows.
        check_dims(column, length)?;
        for run in row_runs(rows) {
            if run.end > array.len() {
                return Err("list offsets point outside the values".to_owned());
            }
            let values = offset + run.start * length..offset + run.end * length;
            extend_f64(child, values, &mut column.values)?;
        }
        return Ok(());
    }
    for &row in rows {
        let Some((start, end)) = spans.get(row) else {
            continue;
        };
        if array.is_null(row) {
            // A null row keeps its place as NaNs so rows stay aligned with the timestamps.
            let dims = if column.dims == 0 { 1 } else { column.dims };
            column.dims = dims;
            column.values.extend(std::iter::repeat_n(f64::NAN, dims));
            continue;
        }
        check_dims(column, end.saturating_sub(start))?;
        extend_f64(child, start..end, &mut column.values)?;
    }
    Ok(())
}

/// Where each row of a list column starts and ends in its child array.
#[derive(Clone, Copy)]
enum Spans<'a> {
    I32(&'a [i32]),
    I64(&'a [i64]),
    Fixed {
        offset: usize,
        length: usize,
        rows: usize,
    },
}

impl Spans<'_> {
    fn get(self, row: usize) -> Option<(usize, usize)> {
        let pair = |a: usize, b: usize| (a <= b).then_some((a, b));
        match self {
            Self::I32(offsets) => {
                let start = usize::try_from(*offsets.get(row)?).ok()?;
                let end = usize::try_from(*offsets.get(row + 1)?).ok()?;
                pair(start, end)
            }
            Self::I64(offsets) => {
                let start = usize::try_from(*offsets.get(row)?).ok()?;
                let end = usize::try_from(*offsets.get(row + 1)?).ok()?;
                pair(start, end)
            }
            Self::Fixed {
                offset,
                length,
                rows,
            } => (row < rows).then(|| (offset + row * length, offset + (row + 1) * length)),
        }
    }
}

/// Consecutive selected rows as ranges (`rows` is ascending).
fn row_runs(rows: &[usize]) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
    let mut next = 0;
    std::iter::from_fn(move || {
        let start = *rows.get(next)?;
        let mut end = start + 1;
        next += 1;
        while rows.get(next) == Some(&end) {
            end += 1;
            next += 1;
        }
        Some(start..end)
    })
}

/// The types [`extend_f64`] converts.
fn is_numeric(data_type: &DataType) -> bool {
    matches!(
        data_type,
        DataType::Float16
            | DataType::Float32
            | DataType::Float64
            | DataType::Int8
            | DataType::Int16
            | DataType::Int32
            | DataType::Int64
            | DataType::UInt8
            | DataType::UInt16
            | DataType::UInt32
            | DataType::UInt64
            | DataType::Boolean
    )
}

/// Appends `array[range]` as `f64` to `out`, nulls as NaN. An error for a non-numeric array or a
/// range outside it.
fn extend_f64(
    array: &dyn Array,
    range: std::ops::Range<usize>,
    out: &mut Vec<f64>,
) -> Result<(), String> {
    fn extend<T, F>(
        array: &arrow_array::PrimitiveArray<T>,
        range: std::ops::Range<usize>,
        out: &mut Vec<f64>,
        convert: F,
    ) -> Result<(), String>
    where
        T: arrow_array::ArrowPrimitiveType,
        F: Fn(T::Native) -> f64,
    {
        let Some(values) = array.values().get(range.clone()) else {
            return Err("list offsets point outside the values".to_owned());
        };
        if array.null_count() == 0 {
            out.extend(values.iter().map(|value| convert(*value)));
        } else {
            out.extend(values.iter().zip(range).map(|(value, row)| {
                if array.is_null(row) {
                    f64::NAN
                } else {
                    convert(*value)
                }
            }));
        }
        Ok(())
    }
    match array.data_type() {
        DataType::Float16 => extend(array.as_primitive::<Float16Type>(), range, out, f64::from),
        DataType::Float32 => extend(array.as_primitive::<Float32Type>(), range, out, f64::from),
        DataType::Float64 => extend(array.as_primitive::<Float64Type>(), range, out, |v| v),
        DataType::Int8 => extend(array.as_primitive::<Int8Type>(), range, out, f64::from),
        DataType::Int16 => extend(array.as_primitive::<Int16Type>(), range, out, f64::from),
        DataType::Int32 => extend(array.as_primitive::<Int32Type>(), range, out, f64::from),
        DataType::Int64 => extend(array.as_primitive::<Int64Type>(), range, out, |v| v as f64),
        DataType::UInt8 => extend(array.as_primitive::<UInt8Type>(), range, out, f64::from),
        DataType::UInt16 => extend(array.as_primitive::<UInt16Type>(), range, out, f64::from),
        DataType::UInt32 => extend(array.as_primitive::<UInt32Type>(), range, out, f64::from),
        DataType::UInt64 => extend(array.as_primitive::<UInt64Type>(), range, out, |v| v as f64),
        DataType::Boolean => {
            let array = array.as_boolean();
            if range.end > array.len() {
                return Err("list offsets point outside the values".to_owned());
            }
            out.extend(range.map(|row| {
                if array.is_null(row) {
                    f64::NAN
                } else {
                    f64::from(u8::from(array.value(row)))
                }
            }));
            Ok(())
        }
        other => Err(format!("column type {other} is not numeric")),
    }
}

fn check_dims(column: &mut Column, found: usize) -> Result<(), String> {
    if column.dims == 0 {
        column.dims = found;
        return Ok(());
    }
    if column.dims == found {
        Ok(())
    } else {
        Err(format!(
            "rows hold {found} values where {} are declared",
            column.dims
        ))
    }
}

/// A primitive numeric or boolean array as `f64`, nulls as NaN; `None` for other types.
pub(crate) fn primitive_f64(array: &dyn Array) -> Option<Vec<f64>> {
    let mut values = Vec::with_capacity(array.len());
    extend_f64(array, 0..array.len(), &mut values).ok()?;
    Some(values)
}

/// One value of a primitive numeric or boolean array as `f64` (null as NaN).
fn value_f64(array: &dyn Array, row: usize) -> Option<f64> {
    let mut value = Vec::with_capacity(1);
    extend_f64(array, row..row + 1, &mut value).ok()?;
    value.first().copied()
}

/// One cell of a scalar column as text (strings unquoted), `None` for nulls and non-scalars.
pub(crate) fn cell_text(array: &dyn Array, row: usize) -> Option<String> {
    if row >= array.len() || array.is_null(row) {
        return None;
    }
    match array.data_type() {
        DataType::Utf8 => Some(array.as_string::<i32>().value(row).to_owned()),
        DataType::LargeUtf8 => Some(array.as_string::<i64>().value(row).to_owned()),
        DataType::Utf8View => Some(array.as_string_view().value(row).to_owned()),
        DataType::Boolean => Some(array.as_boolean().value(row).to_string()),
        // Integers print without a fraction (`7`), as `f64`'s Display prints whole numbers.
        data_type if is_numeric(data_type) => Some(value_f64(array, row)?.to_string()),
        _ => None,
    }
}

/// One cell of a list-of-strings column (v3 `tasks`), or of a plain string column.
pub(crate) fn cell_strings(array: &dyn Array, row: usize) -> Vec<String> {
    if row >= array.len() || array.is_null(row) {
        return Vec::new();
    }
    match array.data_type() {
        DataType::List(_) => {
            let item = array.as_list::<i32>().value(row);
            (0..item.len())
                .filter_map(|i| cell_text(item.as_ref(), i))
                .collect()
        }
        DataType::LargeList(_) => {
            let item = array.as_list::<i64>().value(row);
            (0..item.len())
                .filter_map(|i| cell_text(item.as_ref(), i))
                .collect()
        }
        _ => cell_text(array, row).into_iter().collect(),
    }
}

/// One cell of a flat numeric list column (v3 `stats/<feature>/min`), `None` for anything
/// nested deeper (image stats are `[[[..]]]`).
pub(crate) fn cell_numbers(array: &dyn Array, row: usize) -> Option<Vec<f64>> {
    let mut column = Column::default();
    append_rows(array, &[row], &mut column).ok()?;
    (!column.values.is_empty()).then_some(column.values)
}

/// Reads a whole (small) metadata parquet file into record batches.
pub(crate) fn read_batches(path: &Path) -> Result<Vec<RecordBatch>, String> {
    let file = crate::files::open_regular(path).map_err(|error| format!("cannot open: {error}"))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(ParquetRecordBatchReaderBuilder::build)
        .map_err(|error| format!("not a readable parquet file: {error}"))?;
    reader
        .collect::<Result<Vec<_>, _>>()
        .map_err(|error| format!("corrupt data: {error}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::builder::{FixedSizeListBuilder, Float32Builder, ListBuilder};
    use arrow_array::{Float32Array, Int64Array};

    #[test]
    fn primitive_and_list_columns_become_rows() {
        let plain = Int64Array::from(vec![Some(3), None, Some(5)]);
        let mut column = Column::default();
        append_rows(&plain, &[0, 2], &mut column).unwrap();
        assert_eq!(
            column,
            Column {
                dims: 1,
                values: vec![3.0, 5.0]
            }
        );

        let mut fixed = FixedSizeListBuilder::new(Float32Builder::new(), 2);
        for row in [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]] {
            fixed.values().append_slice(&row);
            fixed.append(true);
        }
        let fixed = fixed.finish();
        let mut column = Column {
            dims: 2,
            values: vec![],
        };
        append_rows(&fixed, &[1, 2], &mut column).unwrap();
        assert_eq!(column.values, vec![3.0, 4.0, 5.0, 6.0]);

        let mut ragged = ListBuilder::new(Float32Builder::new());
        ragged.values().append_slice(&[1.0, 2.0]);
        ragged.append(true);
        ragged.values().append_slice(&[3.0]);
        ragged.append(true);
        let ragged = ragged.finish();
        let mut column = Column {
            dims: 2,
            values: vec![],
        };
        let error = append_rows(&ragged, &[0, 1], &mut column).unwrap_err();
        assert!(error.contains("1 values where 2"), "{error}");
    }

    #[test]
    fn non_numeric_is_refused() {
        let strings = arrow_array::StringArray::from(vec!["a"]);
        let mut column = Column::default();
        assert!(append_rows(&strings, &[0], &mut column).is_err());
        assert_eq!(cell_text(&strings, 0).as_deref(), Some("a"));
        assert_eq!(
            cell_text(&Float32Array::from(vec![0.5]), 0).as_deref(),
            Some("0.5")
        );
        assert_eq!(
            cell_text(&Int64Array::from(vec![7]), 0).as_deref(),
            Some("7")
        );
    }
}
