//! Plain numeric parquet columns read straight into `f64` rows with the parquet crate's own
//! column readers, without building Arrow arrays first.
//!
//! Why: a LeRobot episode file is ~30 kB of float32 scalars and `list<float32>` vectors, and
//! decoding it into Arrow record batches (a `FixedSizeListArray` built from levels, validity
//! bitmaps, then our copy into `f64`) cost more than the page decoding itself. Here the decoded
//! values, definition levels and repetition levels go straight into the column's `f64` values.
//!
//! What it does not do: anything whose Arrow reading is not the same value for value. Only
//! whole files (no row selection), and only columns whose Arrow type (from the same metadata,
//! so the file's Arrow schema hints count) is `Float32`, `Float64`, `Int32` or `Int64` on the
//! same physical type, or a three-level list of one of them in which every row holds exactly
//! the requested number of values. Nulls are kept as NaN, as the Arrow path keeps them (a null
//! row as a row of NaN). For anything else (strings, nested structs, images, ragged or empty
//! lists, legacy two-level lists, zero rows, a decoding error) [`read`] answers `None` and the
//! caller reads the whole table through Arrow, so every message and edge case stays that path's.

use std::cell::Cell;
use std::sync::Arc;

use arrow_schema::{DataType, Schema};
use bytes::Bytes;
use parquet::basic::{LogicalType, Repetition, Type as PhysicalType};
use parquet::column::reader::{ColumnReader, ColumnReaderImpl};
use parquet::data_type::DataType as ParquetType;
use parquet::file::metadata::{ParquetMetaData, RowGroupMetaData};
use parquet::file::properties::ReaderProperties;
use parquet::file::reader::{ChunkReader, RowGroupReader as _};
use parquet::file::serialized_reader::SerializedRowGroupReader;

use crate::pages::{Compression, Layout, Levels};
use crate::table::{Column, Request, Table};

/// How a column's values sit in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shape {
    /// One value per row.
    Scalar,
    /// A `<list> / list / element` column; every non-null row holds `items` values.
    List {
        items: usize,
        /// Definition level of a present but empty list: lower is a null row.
        present: u8,
    },
}

/// Where one requested column is and how to read it.
#[derive(Debug, Clone, Copy)]
struct Plan {
    /// Index of its leaf among the file's leaf columns.
    leaf: usize,
    shape: Shape,
    physical: PhysicalType,
    /// Levels are at most 3 in the shapes read here: a byte holds them.
    max_def: u8,
    max_rep: u8,
}

impl Plan {
    /// How [`crate::pages`] decodes the column's chunk of `rows` rows (`None`: a chunk too
    /// large to count its entries).
    fn layout(self, rows: usize) -> Option<Layout> {
        let items = match self.shape {
            Shape::Scalar => 1,
            Shape::List { items, .. } => items,
        };
        Some(Layout {
            physical: self.physical,
            max_def: self.max_def,
            max_rep: self.max_rep,
            max_entries: rows.checked_mul(items)?,
        })
    }
}

/// Reads every request from a whole file, or `None` when some requested column is not a
/// shape this module reads exactly as the Arrow path does (see the module docs).
///
/// `schema` is the file's Arrow schema, as
/// [`ArrowReaderMetadata`](parquet::arrow::arrow_reader::ArrowReaderMetadata) has it.
pub(crate) fn read<R: ChunkReader + 'static>(
    reader: &Arc<R>,
    file: &ParquetMetaData,
    schema: &Schema,
    requests: &[Request<'_>],
) -> Option<Table> {
    let rows: usize = file
        .row_groups()
        .iter()
        .map(|group| usize::try_from(group.num_rows()).ok())
        .sum::<Option<usize>>()?;
    if rows == 0 {
        return None;
    }
    let present: Vec<String> = schema.fields().iter().map(|f| f.name().clone()).collect();
    let mut plans = Vec::with_capacity(requests.len());
    for request in requests {
        match schema.index_of(request.name) {
            Ok(root) => plans.push(Some(plan(
                file,
                root,
                schema.field(root).data_type(),
                request,
            )?)),
            Err(_) => plans.push(None),
        }
    }

    let mut columns: Vec<(String, Result<Column, String>)> = requests
        .iter()
        .zip(&plans)
        .map(|(request, plan)| {
            let column = match plan {
                Some(plan) => Ok(Column {
                    dims: match plan.shape {
                        Shape::Scalar => 1,
                        Shape::List { items, .. } => items,
                    },
                    values: Vec::with_capacity(rows * request.dims.unwrap_or(1)),
                }),
                None => Err("absent".to_owned()),
            };
            (request.name.to_owned(), column)
        })
        .collect();

    // The level buffers of the last file read on this thread, grown to a LeRobot chunk's
    // size once instead of from empty for every file.
    crate::spare::with(&SPARE_LEVELS, |levels| {
        read_groups(reader, file, &plans, &mut columns, levels)
    })?;
    Some(Table {
        rows,
        columns,
        present,
    })
}

thread_local! {
    /// The [`Levels`] the last [`read`] on this thread decoded into, kept for the next file.
    static SPARE_LEVELS: Cell<Levels> = Cell::new(Levels::default());
}

/// The planned columns of every row group, appended to `columns`.
fn read_groups<R: ChunkReader + 'static>(
    reader: &Arc<R>,
    file: &ParquetMetaData,
    plans: &[Option<Plan>],
    columns: &mut [(String, Result<Column, String>)],
    levels: &mut Levels,
) -> Option<()> {
    let properties = Arc::new(ReaderProperties::builder().build());
    for group in 0..file.num_row_groups() {
        let group_rows = usize::try_from(file.row_group(group).num_rows()).ok()?;
        let group_reader = SerializedRowGroupReader::new(
            Arc::clone(reader),
            file.row_group(group),
            file.page_index_for_row_group(group),
            Arc::clone(&properties),
        )
        .ok()?;
        for (plan, (_, column)) in plans.iter().zip(columns.iter_mut()) {
            let (Some(plan), Ok(column)) = (plan, column) else {
                continue;
            };
            let values = &mut column.values;
            let kept = values.len();
            // The chunk's bytes decoded here first, straight into the column; then the crate's
            // pages decoded here, for a compression not undone here; the crate's column reader
            // for what the pages decline.
            let layout = plan.layout(group_rows);
            let decoded = layout
                .zip(chunk_bytes(&**reader, file.row_group(group), plan.leaf))
                .and_then(|(layout, (bytes, compression))| {
                    crate::pages::decode_chunk_bytes(
                        &bytes,
                        compression,
                        layout,
                        &mut *levels,
                        values,
                    )
                })
                .and_then(|()| assemble(*plan, group_rows, levels, values, kept))
                .or_else(|| {
                    values.truncate(kept);
                    let pages = group_reader.get_column_page_reader(plan.leaf).ok()?;
                    crate::pages::decode_chunk(pages, layout?, &mut *levels, values)?;
                    assemble(*plan, group_rows, levels, values, kept)
                });
            if decoded.is_some() {
                continue;
            }
            values.truncate(kept);
            read_with_column_reader(&group_reader, *plan, group_rows, levels, values)?;
            assemble(*plan, group_rows, levels, values, kept)?;
        }
    }
    Some(())
}

/// One column chunk's bytes (page headers and pages, the footer's byte range as the crate's
/// page reader takes it) and their compression, when [`crate::pages::decode_chunk_bytes`]
/// undoes it.
fn chunk_bytes(
    reader: &impl ChunkReader,
    group: &RowGroupMetaData,
    leaf: usize,
) -> Option<(Bytes, Compression)> {
    let column = group.columns().get(leaf)?;
    let compression = match column.compression() {
        parquet::basic::Compression::UNCOMPRESSED => Compression::Uncompressed,
        parquet::basic::Compression::SNAPPY => Compression::Snappy,
        _ => return None,
    };
    let start = column
        .dictionary_page_offset()
        .unwrap_or(column.data_page_offset());
    let length = usize::try_from(column.compressed_size()).ok()?;
    let bytes = reader.get_bytes(u64::try_from(start).ok()?, length).ok()?;
    Some((bytes, compression))
}

/// The plan for the parquet root column `root` (the Arrow field of the same index), if its
/// shape is one this module reads.
fn plan(
    file: &ParquetMetaData,
    root: usize,
    arrow_type: &DataType,
    request: &Request<'_>,
) -> Option<Plan> {
    let schema = file.file_metadata().schema_descr();
    let mut leaves =
        (0..schema.num_columns()).filter(|&leaf| schema.get_column_root_idx(leaf) == root);
    let leaf = leaves.next()?;
    if leaves.next().is_some() {
        return None;
    }
    let descriptor = schema.column(leaf);
    let physical = descriptor.physical_type();
    let max_def = descriptor.max_def_level();
    // The Arrow type read from the same physical type with no narrowing logical type: the
    // Arrow array then holds the stored values themselves.
    let plain = match descriptor.logical_type_ref() {
        None => true,
        Some(LogicalType::Integer(int)) => {
            int.is_signed
                && ((int.bit_width == 32 && physical == PhysicalType::INT32)
                    || (int.bit_width == 64 && physical == PhysicalType::INT64))
        }
        Some(_) => false,
    };
    let same_type = |arrow_type: &DataType| {
        plain
            && matches!(
                (arrow_type, physical),
                (DataType::Float32, PhysicalType::FLOAT)
                    | (DataType::Float64, PhysicalType::DOUBLE)
                    | (DataType::Int32, PhysicalType::INT32)
                    | (DataType::Int64, PhysicalType::INT64)
            )
    };
    let root_type = schema.get_column_root(leaf);
    let root_repetition = root_type.get_basic_info().repetition();
    if root_type.is_primitive() {
        // A scalar column: its Arrow reading checks one value per row.
        let scalar = same_type(arrow_type)
            && matches!(request.dims, None | Some(1))
            && descriptor.max_rep_level() == 0
            && root_repetition != Repetition::REPEATED;
        return scalar.then_some(Plan {
            leaf,
            shape: Shape::Scalar,
            physical,
            max_def: u8::try_from(max_def).ok()?,
            max_rep: 0,
        });
    }
    let child_type = match arrow_type {
        DataType::FixedSizeList(child, _) | DataType::List(child) | DataType::LargeList(child) => {
            child.data_type()
        }
        _ => return None,
    };
    // The standard three levels: optional/required group, repeated group, element.
    let [repeated] = root_type.get_fields() else {
        return None;
    };
    let [element] = repeated.get_fields() else {
        return None;
    };
    let standard = !repeated.is_primitive()
        && repeated.get_basic_info().repetition() == Repetition::REPEATED
        && element.is_primitive()
        && element.get_basic_info().repetition() != Repetition::REPEATED
        && root_repetition != Repetition::REPEATED
        && descriptor.path().parts().len() == 3
        && descriptor.max_rep_level() == 1;
    let present = u8::from(root_repetition == Repetition::OPTIONAL);
    let element_def = u8::from(element.get_basic_info().repetition() == Repetition::OPTIONAL);
    let max_def = u8::try_from(max_def).ok()?;
    let items = request.dims?;
    (standard && same_type(child_type) && items > 0 && max_def == present + 1 + element_def)
        .then_some(Plan {
            leaf,
            shape: Shape::List { items, present },
            physical,
            max_def,
            max_rep: 1,
        })
}

/// Reads one column chunk of `rows` records with the parquet crate's column reader: its
/// levels into `levels`, its values appended to `values`. The path for pages that
/// [`crate::pages`] declines.
fn read_with_column_reader(
    group: &SerializedRowGroupReader<'_, impl ChunkReader + 'static>,
    plan: Plan,
    rows: usize,
    levels: &mut Levels,
    values: &mut Vec<f64>,
) -> Option<()> {
    let out = (levels, values);
    match group.get_column_reader(plan.leaf).ok()? {
        ColumnReader::FloatColumnReader(reader) => read_records(reader, plan, rows, out, f64::from),
        ColumnReader::DoubleColumnReader(reader) => read_records(reader, plan, rows, out, |v| v),
        ColumnReader::Int32ColumnReader(reader) => read_records(reader, plan, rows, out, f64::from),
        ColumnReader::Int64ColumnReader(reader) => {
            read_records(reader, plan, rows, out, |v| v as f64)
        }
        _ => None,
    }
}

/// [`read_with_column_reader`] for one physical type.
fn read_records<T: ParquetType>(
    mut reader: ColumnReaderImpl<T>,
    plan: Plan,
    rows: usize,
    (levels, out): (&mut Levels, &mut Vec<f64>),
    convert: impl Fn(T::T) -> f64,
) -> Option<()>
where
    T::T: Copy,
{
    let mut values: Vec<T::T> = Vec::new();
    let mut def: Option<Vec<i16>> = (plan.max_def > 0).then(Vec::new);
    let mut rep: Option<Vec<i16>> = (plan.max_rep > 0).then(Vec::new);
    let mut read = 0;
    while read < rows {
        let (records, _, _) = reader
            .read_records(rows - read, def.as_mut(), rep.as_mut(), &mut values)
            .ok()?;
        if records == 0 {
            break;
        }
        read += records;
    }
    if read != rows {
        return None;
    }
    out.extend(values.iter().map(|&value| convert(value)));
    let bytes = |levels: Option<Vec<i16>>| -> Option<Vec<u8>> {
        levels
            .unwrap_or_default()
            .into_iter()
            .map(|level| u8::try_from(level).ok())
            .collect()
    };
    levels.def = bytes(def)?;
    levels.rep = bytes(rep)?;
    levels.row_starts = levels
        .rep
        .iter()
        .map(|&level| usize::from(level == 0))
        .sum();
    Some(())
}

/// Turns the values of one decoded column chunk, `out[start..]` (non-null values only), into
/// its `rows` rows: nothing to do without nulls, else null rows and items become NaN. `None`
/// when a row does not hold the planned number of values or levels and values disagree.
fn assemble(
    plan: Plan,
    rows: usize,
    levels: &Levels,
    out: &mut Vec<f64>,
    start: usize,
) -> Option<()> {
    let Levels {
        def,
        rep,
        row_starts,
        ..
    } = levels;
    let values = out.len() - start;
    match plan.shape {
        Shape::Scalar => {
            if values == rows && (def.is_empty() || def.len() == rows) {
                return Some(()); // no nulls: every level is a value
            }
            if def.len() != rows {
                return None;
            }
            let present = out.split_off(start);
            let mut next = present.iter();
            for &level in def {
                if level == plan.max_def {
                    out.push(*next.next()?);
                } else {
                    out.push(f64::NAN);
                }
            }
            next.next().is_none().then_some(())
        }
        Shape::List { items, present } => {
            let entries = rep.len();
            let dense = entries == rows * items
                && (def.len() == entries || plan.max_def == 0)
                && values == entries
                && whole_rows(rep, items, *row_starts);
            if dense {
                return Some(()); // no nulls and `items` values in every row
            }
            let values = out.split_off(start);
            append_lists(&values, levels, plan.max_def, items, present, out)
        }
    }
}

/// Whether repetition levels `rep` (0 or 1: a list's maximum is 1), of which `row_starts` are
/// 0, are rows of exactly `items` entries each: 0, 1, 1, ... over and over. That is: a 0 at
/// every `items`-th entry, and no other 0. The zeros are counted where the levels are decoded
/// ([`Levels::row_starts`]): counting them again here was most of this module's time.
fn whole_rows(rep: &[u8], items: usize, row_starts: usize) -> bool {
    let rows = rep.len() / items;
    rows * items == rep.len()
        && row_starts == rows
        && rep.iter().step_by(items).all(|&level| level == 0)
}

/// The rows of a list column from its levels and its non-null `values`, appended to `out`: a
/// row starts at repetition level 0; a definition level below `present` is a null row
/// (`items` NaN), `present` an empty list, and every other level one item: a value at
/// `max_def`, else a null item (NaN).
fn append_lists(
    values: &[f64],
    levels: &Levels,
    max_def: u8,
    items: usize,
    present: u8,
    out: &mut Vec<f64>,
) -> Option<()> {
    let Levels { def, rep, .. } = levels;
    if def.len() != rep.len() {
        return None;
    }
    let mut next = values.iter();
    let mut in_row: Option<usize> = None;
    for (&repetition, &definition) in rep.iter().zip(def) {
        if repetition == 0 {
            if in_row.is_some_and(|count| count != items) {
                return None;
            }
            in_row = None;
            if definition < present {
                out.extend(std::iter::repeat_n(f64::NAN, items));
                continue;
            }
            if definition == present {
                return None; // an empty list: the Arrow path reports it
            }
            in_row = Some(0);
        } else if in_row.is_none() {
            return None; // an item continuing a null or missing row
        }
        in_row = in_row.map(|count| count + 1);
        if definition == max_def {
            out.push(*next.next()?);
        } else {
            out.push(f64::NAN);
        }
    }
    if in_row.is_some_and(|count| count != items) {
        return None;
    }
    next.next().is_none().then_some(())
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use arrow_array::builder::{FixedSizeListBuilder, Float32Builder, Float64Builder, ListBuilder};
    use arrow_array::{ArrayRef, Float32Array, Int32Array, Int64Array, RecordBatch, StringArray};
    use arrow_schema::{DataType, Field, Schema};
    use bytes::Bytes;
    use parquet::arrow::ArrowWriter;
    use parquet::file::properties::{WriterProperties, WriterVersion};

    use crate::table::{Request, Table, arrow_table, leaf_table};

    /// A column's width and values as comparable bits (NaN payloads included), or its error.
    type Bits = Result<(usize, Vec<u64>), String>;

    /// Columns as comparable bits, errors as text.
    fn bits(table: &Table) -> Vec<(String, Bits)> {
        table
            .columns
            .iter()
            .map(|(name, column)| {
                let column = column.as_ref().map(|column| {
                    (
                        column.dims,
                        column.values.iter().map(|v| v.to_bits()).collect(),
                    )
                });
                (name.clone(), column.map_err(Clone::clone))
            })
            .collect()
    }

    fn assert_same(bytes: &Bytes, requests: &[Request<'_>]) -> Table {
        let leaves = leaf_table(bytes.clone(), requests).expect("read through the column readers");
        let arrow = arrow_table(bytes.clone(), requests).unwrap();
        assert_eq!(leaves.rows, arrow.rows);
        assert_eq!(leaves.present, arrow.present);
        assert_eq!(bits(&leaves), bits(&arrow));
        leaves
    }

    fn write(batch: &RecordBatch, properties: WriterProperties) -> Bytes {
        let mut out = Vec::new();
        let mut writer = ArrowWriter::try_new(&mut out, batch.schema(), Some(properties)).unwrap();
        writer.write(batch).unwrap();
        writer.close().unwrap();
        Bytes::from(out)
    }

    /// 23 rows: a nullable fixed-size list with null rows and null items, a list of float64, a
    /// non-nullable fixed-size list, scalars with nulls and NaN, and a string column.
    fn batch() -> RecordBatch {
        let rows = 23;
        let item = |row: usize, i: usize| (row * 10 + i) as f32 * 0.25 - 3.0;
        let mut state = FixedSizeListBuilder::new(Float32Builder::new(), 3);
        let mut action = ListBuilder::new(Float64Builder::new());
        let mut dense = FixedSizeListBuilder::new(Float32Builder::new(), 2)
            .with_field(Arc::new(Field::new("element", DataType::Float32, false)));
        for row in 0..rows {
            if row % 7 == 3 {
                state.values().append_nulls(3);
                state.append(false);
            } else {
                for i in 0..3 {
                    match (row, i) {
                        (5, 1) => state.values().append_null(),
                        (6, 2) => state.values().append_value(f32::NAN),
                        (8, 0) => state.values().append_value(f32::INFINITY),
                        _ => state.values().append_value(item(row, i)),
                    }
                }
                state.append(true);
            }
            if row == 11 {
                action.append(false);
            } else {
                action
                    .values()
                    .append_slice(&[f64::from(item(row, 0)), -0.0]);
                action.append(true);
            }
            dense.values().append_slice(&[item(row, 4), item(row, 5)]);
            dense.append(true);
        }
        let timestamp: Float32Array = (0..rows)
            .map(|row| match row {
                4 => None,
                9 => Some(f32::NAN),
                _ => Some(row as f32 / 30.0),
            })
            .collect();
        let frame_index: Int64Array = (0..rows as i64).map(|row| Some(row * 3 - 5)).collect();
        let task_index: Int32Array = (0..rows as i32)
            .map(|row| (row != 2).then_some(row))
            .collect();
        let label: StringArray = (0..rows).map(|row| Some(format!("row {row}"))).collect();
        let columns: Vec<(&str, ArrayRef)> = vec![
            ("observation.state", Arc::new(state.finish())),
            ("action", Arc::new(action.finish())),
            ("dense", Arc::new(dense.finish())),
            ("timestamp", Arc::new(timestamp)),
            ("frame_index", Arc::new(frame_index)),
            ("task_index", Arc::new(task_index)),
            ("label", Arc::new(label)),
        ];
        RecordBatch::try_from_iter(columns).unwrap()
    }

    const REQUESTS: [Request<'static>; 7] = [
        Request {
            name: "observation.state",
            dims: Some(3),
        },
        Request {
            name: "action",
            dims: Some(2),
        },
        Request {
            name: "dense",
            dims: Some(2),
        },
        Request {
            name: "timestamp",
            dims: Some(1),
        },
        Request {
            name: "frame_index",
            dims: None,
        },
        Request {
            name: "task_index",
            dims: Some(1),
        },
        Request {
            name: "observation.effort",
            dims: Some(2),
        },
    ];

    /// Every planned column chunk of `bytes` decoded both ways: by [`crate::pages`] and by the
    /// parquet crate's column reader. Asserts that they agree (values bit for bit, levels)
    /// wherever the pages decode, and answers how many chunks decoded and how many declined.
    fn chunks_both_ways(bytes: &Bytes, requests: &[Request<'_>]) -> (usize, usize) {
        use parquet::arrow::arrow_reader::{ArrowReaderMetadata, ArrowReaderOptions};
        use parquet::file::properties::ReaderProperties;
        use parquet::file::reader::RowGroupReader as _;
        use parquet::file::serialized_reader::SerializedRowGroupReader;

        use super::{Levels, chunk_bytes, plan, read_with_column_reader};

        let reader = Arc::new(bytes.clone());
        let metadata = ArrowReaderMetadata::load(&*reader, ArrowReaderOptions::default()).unwrap();
        let file = metadata.metadata();
        let schema = metadata.schema();
        let properties = Arc::new(ReaderProperties::builder().build());
        let (mut decoded, mut declined) = (0, 0);
        for request in requests {
            let Ok(root) = schema.index_of(request.name) else {
                continue;
            };
            let Some(plan) = plan(file, root, schema.field(root).data_type(), request) else {
                continue;
            };
            for group in 0..file.num_row_groups() {
                let rows = file.row_group(group).num_rows() as usize;
                let group_reader = SerializedRowGroupReader::new(
                    Arc::clone(&reader),
                    file.row_group(group),
                    file.page_index_for_row_group(group),
                    Arc::clone(&properties),
                )
                .unwrap();
                let layout = plan.layout(rows).unwrap();
                // The chunk's bytes read here, where the compression is one undone here.
                let own = chunk_bytes(&*reader, file.row_group(group), plan.leaf).map(
                    |(bytes, compression)| {
                        let (mut levels, mut values) = (Levels::default(), Vec::new());
                        let ok = crate::pages::decode_chunk_bytes(
                            &bytes,
                            compression,
                            layout,
                            &mut levels,
                            &mut values,
                        );
                        ok.map(|()| (levels, values))
                    },
                );
                let (mut pages, mut pages_values) = (Levels::default(), Vec::new());
                let ok = crate::pages::decode_chunk(
                    group_reader.get_column_page_reader(plan.leaf).unwrap(),
                    layout,
                    &mut pages,
                    &mut pages_values,
                );
                let (mut crate_reader, mut crate_values) = (Levels::default(), Vec::new());
                read_with_column_reader(
                    &group_reader,
                    plan,
                    rows,
                    &mut crate_reader,
                    &mut crate_values,
                )
                .unwrap();
                let bits = |v: &[f64]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                let at = format!("{} row group {group}", request.name);
                if let Some(own) = own {
                    // Declined exactly where the crate's pages are.
                    assert_eq!(own.is_some(), ok.is_some(), "own page reader on {at}");
                    if let Some((levels, values)) = own {
                        assert_eq!(bits(&values), bits(&crate_values), "own values of {at}");
                        assert_eq!(levels.def, crate_reader.def, "own def levels of {at}");
                        assert_eq!(levels.rep, crate_reader.rep, "own rep levels of {at}");
                        assert_eq!(levels.row_starts, crate_reader.row_starts, "{at}");
                    }
                }
                if ok.is_none() {
                    declined += 1;
                    continue;
                }
                decoded += 1;
                assert_eq!(bits(&pages_values), bits(&crate_values), "values of {at}");
                assert_eq!(pages.def, crate_reader.def, "definition levels of {at}");
                assert_eq!(pages.rep, crate_reader.rep, "repetition levels of {at}");
                assert_eq!(
                    pages.row_starts, crate_reader.row_starts,
                    "rows begun in {at}"
                );
            }
        }
        (decoded, declined)
    }

    #[test]
    fn whole_rows_are_exactly_items_entries_each() {
        // With the zeros counted as the decoder counts them.
        let whole_rows = |rep: &[u8], items| {
            let row_starts = rep.iter().map(|&level| usize::from(level == 0)).sum();
            super::whole_rows(rep, items, row_starts)
        };
        assert!(whole_rows(&[0, 1, 1, 0, 1, 1], 3));
        assert!(whole_rows(&[0, 0, 0], 1));
        assert!(whole_rows(&[], 3));
        assert!(!whole_rows(&[0, 1, 0, 1, 1, 1], 3), "rows of 2 and 4");
        assert!(!whole_rows(&[0, 1, 1, 0, 1], 3), "a short last row");
        assert!(
            !whole_rows(&[1, 1, 0, 1, 1, 0], 3),
            "a row continuing nothing"
        );
        assert!(!whole_rows(&[0, 1, 1, 1], 1));
        assert!(!whole_rows(&[0, 1, 1, 0, 0, 1], 3), "a row of 1 then 2");
    }

    #[test]
    fn column_readers_equal_arrow_with_nulls_nan_lists_and_row_groups() {
        let batch = batch();
        for row_group in [100, 5, 1] {
            for dictionary in [true, false] {
                for version in [WriterVersion::PARQUET_1_0, WriterVersion::PARQUET_2_0] {
                    let properties = WriterProperties::builder()
                        .set_max_row_group_row_count(Some(row_group))
                        .set_dictionary_enabled(dictionary)
                        .set_writer_version(version)
                        .set_data_page_row_count_limit(4)
                        .set_write_batch_size(4)
                        .build();
                    let bytes = write(&batch, properties);
                    let table = assert_same(&bytes, &REQUESTS);
                    let (decoded, declined) = chunks_both_ways(&bytes, &REQUESTS);
                    // arrow-rs writes DELTA_BINARY_PACKED integers in v2 files without a
                    // dictionary: those chunks go to the crate's reader.
                    let expected_declined = if !dictionary && version == WriterVersion::PARQUET_2_0
                    {
                        2 * 23_usize.div_ceil(row_group)
                    } else {
                        0
                    };
                    assert_eq!(
                        declined, expected_declined,
                        "{row_group} {dictionary} {version:?}"
                    );
                    assert_eq!(decoded + declined, 6 * 23_usize.div_ceil(row_group));
                    assert_eq!(table.rows, 23);
                    let state = table.column("observation.state").unwrap().as_ref().unwrap();
                    assert_eq!(state.values.len(), 23 * 3);
                    assert!(
                        state.values[3 * 3..4 * 3].iter().all(|v| v.is_nan()),
                        "null row"
                    );
                    assert!(state.values[5 * 3 + 1].is_nan(), "null item");
                    assert_eq!(
                        table
                            .column("observation.effort")
                            .unwrap()
                            .as_ref()
                            .unwrap_err(),
                        "absent"
                    );
                }
            }
        }
    }

    #[test]
    fn unusual_shapes_are_left_to_arrow() {
        let batch = batch();
        let bytes = write(&batch, WriterProperties::builder().build());
        let declined = |requests: &[Request<'_>]| leaf_table(bytes.clone(), requests).is_none();
        // Strings, a list read with the wrong width, a scalar asked for two values.
        assert!(declined(&[Request {
            name: "label",
            dims: Some(1)
        }]));
        assert!(declined(&[Request {
            name: "action",
            dims: Some(3)
        }]));
        assert!(declined(&[Request {
            name: "timestamp",
            dims: Some(2)
        }]));
        // Ragged lists: the Arrow path reports them.
        let mut ragged = ListBuilder::new(Float32Builder::new());
        ragged.values().append_slice(&[1.0, 2.0]);
        ragged.append(true);
        ragged.values().append_slice(&[3.0]);
        ragged.append(true);
        ragged.append(true); // empty
        let ragged =
            RecordBatch::try_from_iter([("action", Arc::new(ragged.finish()) as ArrayRef)])
                .unwrap();
        let bytes = write(&ragged, WriterProperties::builder().build());
        let requests = [Request {
            name: "action",
            dims: Some(2),
        }];
        assert!(leaf_table(bytes.clone(), &requests).is_none());
        assert!(arrow_table(bytes, &requests).unwrap().columns[0].1.is_err());
        // No rows at all.
        let empty = RecordBatch::new_empty(Arc::new(Schema::new(vec![Field::new(
            "timestamp",
            DataType::Float32,
            true,
        )])));
        let bytes = write(&empty, WriterProperties::builder().build());
        assert!(leaf_table(bytes, &REQUESTS[3..4]).is_none());
    }

    #[test]
    fn pyarrow_fixtures_read_the_same_both_ways() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures");
        let requests = [
            Request {
                name: "observation.state",
                dims: Some(6),
            },
            Request {
                name: "action",
                dims: Some(6),
            },
            Request {
                name: "timestamp",
                dims: Some(1),
            },
            Request {
                name: "frame_index",
                dims: Some(1),
            },
            Request {
                name: "task_index",
                dims: Some(1),
            },
            Request {
                name: "episode_index",
                dims: Some(1),
            },
            Request {
                name: "index",
                dims: Some(1),
            },
        ];
        let mut read = 0;
        for file in [
            "v21/data/chunk-000/episode_000000.parquet",
            "v21/data/chunk-000/episode_000001.parquet",
            "v21/data/chunk-000/episode_000002.parquet",
            "v30/data/chunk-000/file-000.parquet",
        ] {
            let bytes = Bytes::from(std::fs::read(root.join(file)).unwrap());
            let dims = |name: &str| {
                let table = arrow_table(bytes.clone(), &[Request { name, dims: None }]).ok()?;
                let column = table.columns.first()?.1.as_ref().ok()?;
                Some(column.dims)
            };
            // Ask for each vector at the width the file holds.
            let widths: Vec<Option<usize>> =
                requests.iter().map(|r| r.dims.and(dims(r.name))).collect();
            let requests: Vec<Request<'_>> = requests
                .iter()
                .zip(&widths)
                .map(|(r, w)| Request {
                    name: r.name,
                    dims: w.or(r.dims),
                })
                .collect();
            if leaf_table(bytes.clone(), &requests).is_some() {
                assert_same(&bytes, &requests);
                let (_, declined) = chunks_both_ways(&bytes, &requests);
                assert_eq!(declined, 0, "{file}: pyarrow's pages decode here");
                read += 1;
            }
        }
        assert!(
            read >= 3,
            "the fixtures' numeric columns are plain: {read} read"
        );
    }

    #[test]
    fn pyarrow_page_layouts_decode_as_the_crate_reads_them() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/pages");
        // The fixtures have no `dense` or `observation.effort` column: both read as absent.
        let requests = &REQUESTS;
        // Row groups of 17 rows: 3 row groups × 5 columns.
        for (file, declined) in [
            ("v1_dictionary_snappy", 0),
            ("v2_dictionary_zstd", 0),
            ("v2_plain_uncompressed", 0),
            ("v1_dictionary_overflow", 0),
            // Byte-stream-split floats (state, timestamp) are the crate reader's.
            ("v1_byte_stream_split", 6),
        ] {
            let bytes = Bytes::from(std::fs::read(root.join(format!("{file}.parquet"))).unwrap());
            let table = assert_same(&bytes, requests);
            assert_eq!(table.rows, 41, "{file}");
            assert_eq!(
                chunks_both_ways(&bytes, requests),
                (15 - declined, declined),
                "{file}"
            );
            let state = table.column("observation.state").unwrap().as_ref().unwrap();
            assert!(
                state.values[4 * 3..5 * 3].iter().all(|v| v.is_nan()),
                "{file}: null row"
            );
            assert!(state.values[7 * 3 + 1].is_nan(), "{file}: null item");
            assert_eq!(
                state.values[8 * 3 + 2].to_bits(),
                3.5f64.to_bits(),
                "{file}"
            );
            let timestamp = table.column("timestamp").unwrap().as_ref().unwrap();
            assert!(timestamp.values[11].is_nan(), "{file}");
            let expected = f64::from(12.0f32 / 30.0);
            assert_eq!(timestamp.values[12].to_bits(), expected.to_bits(), "{file}");
        }
    }

    /// The data files of the real LeRobot datasets (`ROBOQC_REAL_DATA_DIR`, see
    /// `shared/data/real/README.md`): every numeric chunk decodes through the page decoder,
    /// and as the crate's column reader reads it.
    #[test]
    fn real_lerobot_files_decode_here_as_the_crate_reads_them() {
        let Some(real) = std::env::var_os("ROBOQC_REAL_DATA_DIR") else {
            eprintln!("skipped: set ROBOQC_REAL_DATA_DIR to run the real-data tests");
            return;
        };
        let real = std::path::PathBuf::from(real);
        for dataset in [
            "g1_lerobot_v21",
            "open50_lerobot_v30",
            "rerun_lerobot_v30_apple_storage",
        ] {
            let mut files = Vec::new();
            let mut folders = vec![real.join(dataset).join("data")];
            while let Some(folder) = folders.pop() {
                for entry in std::fs::read_dir(&folder).unwrap() {
                    let path = entry.unwrap().path();
                    if path.is_dir() {
                        folders.push(path);
                    } else if path.extension().is_some_and(|ext| ext == "parquet") {
                        files.push(path);
                    }
                }
            }
            let (mut decoded, mut declined) = (0, 0);
            for file in &files {
                let bytes = Bytes::from(std::fs::read(file).unwrap());
                // Every column, at the width its Arrow reading gives.
                let names: Vec<String> = {
                    let all = arrow_table(bytes.clone(), &[]).unwrap();
                    all.present
                };
                let widths: Vec<Option<usize>> = names
                    .iter()
                    .map(|name| {
                        let table = arrow_table(bytes.clone(), &[Request { name, dims: None }]);
                        Some(table.ok()?.columns.first()?.1.as_ref().ok()?.dims)
                    })
                    .collect();
                let requests: Vec<Request<'_>> = names
                    .iter()
                    .zip(&widths)
                    .filter_map(|(name, width)| {
                        Some(Request {
                            name,
                            dims: Some((*width)?),
                        })
                    })
                    .collect();
                let (yes, no) = chunks_both_ways(&bytes, &requests);
                decoded += yes;
                declined += no;
            }
            eprintln!(
                "{dataset}: {} files, {decoded} chunks decoded, {declined} declined",
                files.len()
            );
            assert!(!files.is_empty() && decoded >= files.len(), "{dataset}");
            assert_eq!(declined, 0, "{dataset}: pyarrow's pages decode here");
        }
    }
}
