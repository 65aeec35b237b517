//! Frames per second of the still-image decode that frames stored in bags, RLDS records and
//! LeRobot tables go through (`decode_compressed`: JPEG/PNG to the working luma, plus colour).
//!
//! ```sh
//! cargo run -p roboqc_pixels --example still_bench -- FILE.jpg [FILE.jpg …]
//! ```
//!
//! Every file is decoded in turn until at least 2 s have passed; the result is printed per
//! image size. Files come from the caller (for example JPEGs extracted from a TFRecord or a
//! bag), so nothing here depends on a format crate.
#![expect(clippy::print_stdout, reason = "a benchmark prints its measurements")]

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

fn main() {
    let files: Vec<Vec<u8>> = std::env::args()
        .skip(1)
        .filter_map(|path| std::fs::read(path).ok())
        .collect();
    if files.is_empty() {
        eprintln!("usage: still_bench FILE.jpg [FILE.jpg …]");
        std::process::exit(2);
    }
    // (width, height) → (frames, time)
    let mut by_size: BTreeMap<(u32, u32), (usize, Duration)> = BTreeMap::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(2) {
        for bytes in &files {
            let began = Instant::now();
            let Ok((image, _colour)) = roboqc_pixels::decode_compressed(bytes, false) else {
                continue;
            };
            let took = began.elapsed();
            let size = match image {
                roboqc_model::FrameImage::Luma(luma) => (luma.width, luma.height),
                roboqc_model::FrameImage::Depth(depth) => (depth.width, depth.height),
            };
            let entry = by_size.entry(size).or_default();
            entry.0 += 1;
            entry.1 += took;
        }
    }
    for ((width, height), (frames, time)) in by_size {
        println!(
            "{width}x{height} (working size): {frames} frames in {:.2} s = {:.0} frames/s",
            time.as_secs_f64(),
            frames as f64 / time.as_secs_f64()
        );
    }
}
