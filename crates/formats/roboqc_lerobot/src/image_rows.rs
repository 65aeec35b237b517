//! Reading some PNG cells of an `image` feature back out of a LeRobot data table, for the pixel
//! checks.
//!
//! LeRobot stores `image` features (as opposed to `video` ones) inside the parquet table, one
//! `struct {bytes, path}` cell per frame. Reading the episode leaves that column alone (it is
//! most of the file); the pixel checks need a few frames of it. So the `episode_index` column is
//! read first to find the episode's rows (a v3.0 file holds many episodes), then only the wanted
//! rows of the image column, through a parquet row selection: the pages are still decompressed,
//! but no other cell becomes an Arrow value.

use std::path::Path;

use arrow_array::cast::AsArray;
use arrow_array::{Array, ArrayRef};
use arrow_schema::DataType;
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::{ParquetRecordBatchReaderBuilder, RowSelection, RowSelector};

use crate::table::primitive_f64;

/// What [`read_image_cells`] hands over per wanted frame: its index and its bytes, or why none.
pub type CellVisit<'v> = dyn FnMut(usize, Result<&[u8], String>) + 'v;

/// Reads the image cells `wanted` (sorted frame indices within the episode, in the table's row
/// order) of the `image` feature `column` in the data file `path`, giving each to `visit` with
/// its frame index: the PNG (or JPEG) bytes, or why the cell has none. `episode_index` selects
/// the episode's rows in a file holding several (v3.0); a file without an `episode_index` column
/// is taken as one episode. Returns the episode's row count; errors when the file or column
/// cannot be read.
pub fn read_image_cells(
    path: &Path,
    column: &str,
    episode_index: Option<u64>,
    wanted: &[usize],
    visit: &mut CellVisit<'_>,
) -> Result<usize, String> {
    let open = || {
        let file =
            crate::files::open_regular(path).map_err(|error| format!("cannot open: {error}"))?;
        ParquetRecordBatchReaderBuilder::try_new(file)
            .map_err(|error| format!("not a readable parquet file: {error}"))
    };
    let builder = open()?;
    let schema = builder.schema().clone();
    let image = schema
        .index_of(column)
        .map_err(|_| format!("the table has no column `{column}`"))?;
    let total = usize::try_from(builder.metadata().file_metadata().num_rows()).unwrap_or(0);
    // The episode's rows, in file order; `None`: every row of the file. Not a `Vec` of every
    // row then: the count is the footer's claim (a damaged one said 2^31 rows).
    let rows: Option<Vec<usize>> = match (schema.index_of("episode_index").ok(), episode_index) {
        (Some(index), Some(episode)) => {
            let mask = ProjectionMask::roots(builder.parquet_schema(), [index]);
            let reader = builder
                .with_projection(mask)
                .build()
                .map_err(|error| format!("not a readable parquet file: {error}"))?;
            let mut rows = Vec::new();
            let mut offset = 0;
            for batch in reader {
                let batch = batch.map_err(|error| format!("corrupt data: {error}"))?;
                let values = batch
                    .columns()
                    .first()
                    .and_then(|array| primitive_f64(array.as_ref()))
                    .ok_or("the `episode_index` column is not an integer column")?;
                rows.extend(
                    values
                        .iter()
                        .enumerate()
                        .filter(|(_, value)| (**value - episode as f64).abs() < 0.5)
                        .map(|(row, _)| offset + row),
                );
                offset += batch.num_rows();
            }
            Some(rows)
        }
        _ => None,
    };
    let row_count = rows.as_ref().map_or(total, Vec::len);
    let targets: Vec<(usize, usize)> = wanted
        .iter()
        .filter_map(|&frame| match &rows {
            Some(rows) => rows.get(frame).map(|&row| (frame, row)),
            None => (frame < total).then_some((frame, frame)),
        })
        .collect();
    if targets.is_empty() {
        return Ok(row_count);
    }
    let mut selectors = Vec::new();
    let mut next = 0;
    for &(_, row) in &targets {
        if row > next {
            selectors.push(RowSelector::skip(row - next));
        }
        selectors.push(RowSelector::select(1));
        next = row + 1;
    }
    let builder = open()?;
    let mask = ProjectionMask::roots(builder.parquet_schema(), [image]);
    let reader = builder
        .with_projection(mask)
        .with_row_selection(RowSelection::from(selectors))
        .build()
        .map_err(|error| format!("not a readable parquet file: {error}"))?;
    let mut frames = targets.iter().map(|&(frame, _)| frame);
    for batch in reader {
        let batch = batch.map_err(|error| format!("corrupt data: {error}"))?;
        let Some(array) = batch.columns().first() else {
            continue;
        };
        for row in 0..batch.num_rows() {
            let Some(frame) = frames.next() else {
                return Ok(row_count);
            };
            match cell_bytes(array, row) {
                Ok(bytes) => visit(frame, Ok(bytes)),
                Err(message) => visit(frame, Err(message)),
            }
        }
    }
    Ok(row_count)
}

/// The image bytes of one cell: a `struct {bytes, path}` (what LeRobot writes) or plain binary.
fn cell_bytes(array: &ArrayRef, row: usize) -> Result<&[u8], String> {
    fn binary(array: &dyn Array, row: usize) -> Option<Result<&[u8], String>> {
        if array.is_null(row) {
            return Some(Err("the cell holds no image bytes".to_owned()));
        }
        match array.data_type() {
            DataType::Binary => Some(Ok(array.as_binary::<i32>().value(row))),
            DataType::LargeBinary => Some(Ok(array.as_binary::<i64>().value(row))),
            _ => None,
        }
    }
    if let Some(result) = binary(array.as_ref(), row) {
        return result;
    }
    let Some(cells) = array.as_struct_opt() else {
        return Err(format!(
            "the column holds {} values, not images",
            array.data_type()
        ));
    };
    let path = cells
        .column_by_name("path")
        .filter(|paths| !paths.is_null(row))
        .and_then(|paths| {
            paths
                .as_string_opt::<i32>()
                .map(|s| s.value(row).to_owned())
        });
    match cells
        .column_by_name("bytes")
        .and_then(|bytes| binary(bytes.as_ref(), row))
    {
        Some(Ok(bytes)) if !bytes.is_empty() => Ok(bytes),
        _ => Err(match path {
            Some(path) if !path.is_empty() => format!(
                "the cell holds no image bytes, only a path ({path}), which roboqc does not follow"
            ),
            _ => "the cell holds no image bytes".to_owned(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The v3.0 fixture's data file: episode 0 (4 rows) then episode 1 (5 rows), each wrist cell
    /// a 2×2 grey PNG of shade `40 × frame`.
    fn v30() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/v30/data/chunk-000/file-000.parquet")
    }

    #[test]
    fn only_the_wanted_cells_of_the_episode_are_given() {
        let mut got = Vec::new();
        let rows = read_image_cells(
            &v30(),
            "observation.images.wrist",
            Some(1),
            &[0, 3, 4, 9],
            &mut |frame, bytes| got.push((frame, bytes.map(<[u8]>::to_vec))),
        )
        .unwrap();
        assert_eq!(rows, 5);
        // Frame 9 is past the episode's 5 rows: not given.
        let frames: Vec<usize> = got.iter().map(|(frame, _)| *frame).collect();
        assert_eq!(frames, vec![0, 3, 4]);
        assert!(
            got.iter()
                .all(|(_, bytes)| bytes.as_ref().is_ok_and(|b| b.starts_with(b"\x89PNG")))
        );
        // Episode 0 has 4 rows of its own: its frame 4 does not exist (it would be episode 1's
        // frame 0 if rows were counted over the file).
        let mut frames = Vec::new();
        let rows = read_image_cells(
            &v30(),
            "observation.images.wrist",
            Some(0),
            &[3, 4],
            &mut |frame, _| frames.push(frame),
        )
        .unwrap();
        assert_eq!((rows, frames), (4, vec![3]));
        assert!(
            read_image_cells(&v30(), "no.such.column", Some(0), &[0], &mut |_, _| {})
                .unwrap_err()
                .contains("no column")
        );
    }
}
