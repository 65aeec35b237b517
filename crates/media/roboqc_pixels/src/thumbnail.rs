//! The episode thumbnail: first, middle and last frame of every camera, one row per camera.

use std::path::{Path, PathBuf};

pub use image::RgbImage;
use image::imageops::{self, FilterType};

/// Height of one tile in the thumbnail, pixels.
const TILE_HEIGHT: u32 = 160;
/// Gap between tiles, pixels.
const GAP: u32 = 4;

/// The thumbnail could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ThumbnailError {
    /// No camera had a frame to show.
    #[error("no camera frame could be decoded for the thumbnail")]
    Empty,
    /// The PNG could not be written.
    #[error("cannot write the thumbnail {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: image::ImageError,
    },
}

/// Tiles rows of frames (one row per camera, left to right in time) into one image: each tile
/// scaled to 160 (`TILE_HEIGHT`) pixels high, dark grey between tiles and where a frame is missing.
pub fn tile_thumbnails(rows: &[Vec<Option<RgbImage>>]) -> Result<RgbImage, ThumbnailError> {
    let scaled: Vec<Vec<Option<RgbImage>>> = rows
        .iter()
        .map(|row| {
            row.iter()
                .map(|frame| {
                    frame.as_ref().map(|image| {
                        let width = (u64::from(image.width()) * u64::from(TILE_HEIGHT)
                            / u64::from(image.height().max(1)))
                        .max(1) as u32;
                        imageops::resize(image, width, TILE_HEIGHT, FilterType::Triangle)
                    })
                })
                .collect()
        })
        .collect();
    let tile_width = scaled
        .iter()
        .flatten()
        .flatten()
        .map(RgbImage::width)
        .max()
        .ok_or(ThumbnailError::Empty)?;
    let columns = scaled.iter().map(Vec::len).max().unwrap_or(0) as u32;
    let width = columns * tile_width + (columns + 1) * GAP;
    let height = scaled.len() as u32 * TILE_HEIGHT + (scaled.len() as u32 + 1) * GAP;
    let mut canvas = RgbImage::from_pixel(width, height, image::Rgb([32, 32, 32]));
    for (row, tiles) in scaled.iter().enumerate() {
        for (column, tile) in tiles.iter().enumerate() {
            let x = GAP + column as u32 * (tile_width + GAP);
            let y = GAP + row as u32 * (TILE_HEIGHT + GAP);
            if let Some(tile) = tile {
                imageops::replace(&mut canvas, tile, i64::from(x), i64::from(y));
            }
        }
    }
    Ok(canvas)
}

/// Writes an image as PNG.
pub fn write_png(image: &RgbImage, path: &Path) -> Result<(), ThumbnailError> {
    image
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|source| ThumbnailError::Write {
            path: path.to_owned(),
            source,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_rows_and_leaves_gaps_for_missing_frames() {
        let red = RgbImage::from_pixel(64, 48, image::Rgb([255, 0, 0]));
        let rows = vec![
            vec![Some(red.clone()), None, Some(red.clone())],
            vec![Some(red)],
        ];
        let tiled = tile_thumbnails(&rows).unwrap();
        let tile_width = 64 * TILE_HEIGHT / 48;
        assert_eq!(tiled.width(), 3 * tile_width + 4 * GAP);
        assert_eq!(tiled.height(), 2 * TILE_HEIGHT + 3 * GAP);
        assert_eq!(tiled.get_pixel(GAP + 1, GAP + 1).0, [255, 0, 0]);
        assert_eq!(
            tiled.get_pixel(2 * GAP + tile_width + 1, GAP + 1).0,
            [32, 32, 32]
        );
        assert!(matches!(
            tile_thumbnails(&[vec![None]]),
            Err(ThumbnailError::Empty)
        ));
    }
}
