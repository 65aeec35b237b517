//! Plain numeric parquet columns read straight into `f64` rows with the parquet crate's own
//! column readers, without building Arrow arrays first.
//!
//! Why: a LeRobot episode file is ~30 kB of float32 scalars and `list<float32>` vectors, and
//! decoding it into Arrow record batches (a `FixedSizeListArray` built from levels, validity
//! bitmaps, then our copy into `f64`) cost more than the page decoding itself. Here the values,
//! definition levels and repetition levels that `ColumnReaderImpl::read_records` decodes go
//! straight into the column's `f64` values. Decoding pages (encodings, compression, page
//! headers) stays the crate's: this module only puts decoded levels and values into rows.
//!
//! What it does not do: anything whose Arrow reading is not the same value for value. Only
//! whole files (no row selection), and only columns whose Arrow type (from the same metadata,
//! so the file's Arrow schema hints count) is `Float32`, `Float64`, `Int32` or `Int64` on the
//! same physical type, or a three-level list of one of them in which every row holds exactly
//! the requested number of values. Nulls are kept as NaN, as the Arrow path keeps them (a null
//! row as a row of NaN). For anything else (strings, nested structs, images, ragged or empty
//! lists, legacy two-level lists, zero rows, a decoding error) [`read`] answers `None` and the
//! caller reads the whole table through Arrow, so every message and edge case stays that path's.

use std::sync::Arc;

use arrow_schema::{DataType, Schema};
use parquet::basic::{LogicalType, Repetition, Type as PhysicalType};
use parquet::column::reader::{ColumnReader, ColumnReaderImpl};
use parquet::data_type::DataType as ParquetType;
use parquet::file::metadata::ParquetMetaData;
use parquet::file::properties::ReaderProperties;
use parquet::file::reader::{ChunkReader, RowGroupReader as _};
use parquet::file::serialized_reader::SerializedRowGroupReader;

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
        present: i16,
    },
}

/// Where one requested column is and how to read it.
#[derive(Debug, Clone, Copy)]
struct Plan {
    /// Index of its leaf among the file's leaf columns.
    leaf: usize,
    shape: Shape,
    max_def: i16,
    max_rep: i16,
}

/// One column chunk's levels, as the column reader decodes them (empty where the column's
/// maximum level is 0).
#[derive(Debug, Default)]
struct Levels {
    def: Vec<i16>,
    rep: Vec<i16>,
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
    // Row counts come from the footer, which a damaged file may inflate (2^31 rows in a 30 kB
    // file): summed without overflow, and never trusted for an allocation beyond the file's size.
    let rows: usize = file.row_groups().iter().try_fold(0_usize, |sum, group| {
        sum.checked_add(usize::try_from(group.num_rows()).ok()?)
    })?;
    let capacity_cap = usize::try_from(reader.len()).unwrap_or(usize::MAX);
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
                    values: Vec::with_capacity(
                        rows.saturating_mul(request.dims.unwrap_or(1))
                            .min(capacity_cap),
                    ),
                }),
                None => Err("absent".to_owned()),
            };
            (request.name.to_owned(), column)
        })
        .collect();

    let properties = Arc::new(ReaderProperties::builder().build());
    let mut levels = Levels::default();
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
            read_chunk(&group_reader, *plan, group_rows, &mut levels, values)?;
            assemble(*plan, group_rows, &levels, values, kept)?;
        }
    }
    Some(Table {
        rows,
        columns,
        present,
    })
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
            max_def,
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
    let present = i16::from(root_repetition == Repetition::OPTIONAL);
    let element_def = i16::from(element.get_basic_info().repetition() == Repetition::OPTIONAL);
    let items = request.dims?;
    (standard && same_type(child_type) && items > 0 && max_def == present + 1 + element_def)
        .then_some(Plan {
            leaf,
            shape: Shape::List { items, present },
            max_def,
            max_rep: 1,
        })
}

/// Reads one column chunk of `rows` records with the parquet crate's column reader: its
/// levels into `levels`, its non-null values appended to `values`.
fn read_chunk(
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

/// At most this many records a `read_records` call: the parquet reader sizes its buffers by the
/// request, and a chunk's row count is the footer's claim, not what the pages hold.
const RECORDS_PER_CALL: usize = 64 << 10;

/// [`read_chunk`] for one physical type.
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
    levels.def.clear();
    levels.rep.clear();
    let mut def = (plan.max_def > 0).then_some(&mut levels.def);
    let mut rep = (plan.max_rep > 0).then_some(&mut levels.rep);
    let mut read = 0;
    while read < rows {
        let (records, _, _) = reader
            .read_records(
                (rows - read).min(RECORDS_PER_CALL),
                def.as_deref_mut(),
                rep.as_deref_mut(),
                &mut values,
            )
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
    let Levels { def, rep } = levels;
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
                && whole_rows(rep, items);
            if dense {
                return Some(()); // no nulls and `items` values in every row
            }
            let values = out.split_off(start);
            append_lists(&values, levels, plan.max_def, items, present, out)
        }
    }
}

/// Whether repetition levels `rep` (0 or 1: a list's maximum is 1) are rows of exactly `items`
/// entries each: 0, 1, 1, ... over and over. That is: a 0 at every `items`-th entry, and no
/// other 0.
fn whole_rows(rep: &[i16], items: usize) -> bool {
    let rows = rep.len() / items;
    rows * items == rep.len()
        && rep.iter().filter(|&&level| level == 0).count() == rows
        && rep.iter().step_by(items).all(|&level| level == 0)
}

/// The rows of a list column from its levels and its non-null `values`, appended to `out`: a
/// row starts at repetition level 0; a definition level below `present` is a null row
/// (`items` NaN), `present` an empty list, and every other level one item: a value at
/// `max_def`, else a null item (NaN).
fn append_lists(
    values: &[f64],
    levels: &Levels,
    max_def: i16,
    items: usize,
    present: i16,
    out: &mut Vec<f64>,
) -> Option<()> {
    let Levels { def, rep } = levels;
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

    #[test]
    fn whole_rows_are_exactly_items_entries_each() {
        use super::whole_rows;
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
                    // (arrow-rs writes DELTA_BINARY_PACKED integers in v2 files without a
                    // dictionary.)
                    let table = assert_same(&bytes, &REQUESTS);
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
                read += 1;
            }
        }
        assert!(
            read >= 3,
            "the fixtures' numeric columns are plain: {read} read"
        );
    }

    /// The values `tests/fixtures/generate.py`'s `pages()` gives pyarrow to write, row by row,
    /// as this crate reads them (a null as NaN): `observation.state` (3 per row), `action` (2),
    /// `timestamp`, `frame_index`, `task_index`. pyarrow turns Python floats into float32 by
    /// rounding to nearest, as `as f32` does.
    fn pyarrow_pages_values(row: usize) -> [Vec<f64>; 5] {
        let state = if row % 9 == 4 {
            vec![f64::NAN; 3]
        } else {
            (0..3)
                .map(|i| {
                    if (row, i) == (7, 1) {
                        f64::NAN
                    } else {
                        f64::from(((row % 5) as f64 * 0.5 + f64::from(i)) as f32)
                    }
                })
                .collect()
        };
        // `-row * 1e-3` negates the integer, so row 0 is +0.0.
        let action = vec![row as f64 * 0.125, -(row as i64) as f64 * 1e-3];
        let timestamp = if row == 11 {
            f64::NAN
        } else {
            f64::from((row as f64 / 30.0) as f32)
        };
        let task_index = if row == 3 { f64::NAN } else { (row % 4) as f64 };
        [
            state,
            action,
            vec![timestamp],
            vec![row as f64],
            vec![task_index],
        ]
    }

    /// The `pages/` fixtures, written by pyarrow in five page layouts (data pages v1 and v2,
    /// dictionary and plain values, a dictionary overflowing into plain pages, byte-stream-split
    /// floats; Snappy, zstd, none), read as `read_table` reads a LeRobot file: every value is
    /// the one pyarrow was given, bit for bit, and the same as the Arrow path's.
    #[test]
    fn pyarrow_page_layouts_read_as_pyarrow_wrote_them() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/pages");
        let requests = [
            Request {
                name: "observation.state",
                dims: Some(3),
            },
            Request {
                name: "action",
                dims: Some(2),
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
        ];
        let rows = 41;
        let expected: Vec<Vec<u64>> = (0..requests.len())
            .map(|column| {
                (0..rows)
                    .flat_map(|row| pyarrow_pages_values(row)[column].clone())
                    .map(f64::to_bits)
                    .collect()
            })
            .collect();
        for file in [
            "v1_dictionary_snappy",
            "v2_dictionary_zstd",
            "v2_plain_uncompressed",
            "v1_dictionary_overflow",
            "v1_byte_stream_split",
        ] {
            let path = root.join(format!("{file}.parquet"));
            let bytes = Bytes::from(std::fs::read(&path).unwrap());
            // Through the column readers, and the same through Arrow.
            assert_same(&bytes, &requests);
            let table = crate::table::read_table(&path, &requests, None).unwrap();
            assert_eq!(table.rows, rows, "{file}");
            for ((request, expected), (name, column)) in
                requests.iter().zip(&expected).zip(&table.columns)
            {
                assert_eq!(request.name, name);
                let column = column.as_ref().unwrap();
                assert_eq!(Some(column.dims), request.dims, "{file} {name}");
                let read: Vec<u64> = column.values.iter().map(|v| v.to_bits()).collect();
                assert_eq!(&read, expected, "{file} {name}");
            }
        }
    }

    /// The data files of the real LeRobot datasets (`ROBOQC_REAL_DATA_DIR`, see
    /// `shared/data/real/README.md`, all written by pyarrow): every file is read through the
    /// column readers, every column at the width its Arrow reading gives, and bit for bit as
    /// the Arrow path reads it.
    #[test]
    fn real_lerobot_files_read_through_the_column_readers_as_through_arrow() {
        let Some(real) = std::env::var_os("ROBOQC_REAL_DATA_DIR") else {
            eprintln!("skipped: set ROBOQC_REAL_DATA_DIR to run the real-data tests");
            return;
        };
        let real = std::path::PathBuf::from(real);
        for dataset in [
            "g1_lerobot_v21",
            "so101_record_test_v30",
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
            let mut values = 0;
            for file in &files {
                let bytes = Bytes::from(std::fs::read(file).unwrap());
                let names = arrow_table(bytes.clone(), &[]).unwrap().present;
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
                let table = assert_same(&bytes, &requests);
                values += table
                    .columns
                    .iter()
                    .filter_map(|(_, column)| Some(column.as_ref().ok()?.values.len()))
                    .sum::<usize>();
            }
            eprintln!("{dataset}: {} files, {values} values", files.len());
            assert!(!files.is_empty() && values > 0, "{dataset}");
        }
    }
}
