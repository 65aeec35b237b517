//! Prints what roboqc reads from a bag: `cargo run -p roboqc_rosbag --example rosbag_info -- PATH`.

use std::path::PathBuf;

use roboqc_model::{ReadOptions, StreamData};
use roboqc_rosbag::RosbagDataset;

fn main() {
    let Some(path) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: rosbag_info PATH [key=value …]");
        std::process::exit(2);
    };
    let mut options = ReadOptions::default();
    for pair in std::env::args().skip(2) {
        if let Some((key, value)) = pair.split_once('=') {
            options.streams.insert(key.to_owned(), value.to_owned());
        }
    }
    let dataset = match RosbagDataset::open(&path, &options) {
        Ok(dataset) => dataset,
        Err(error) => {
            eprintln!("error: {error}");
            std::process::exit(2);
        }
    };
    println!(
        "format: {:?}, {} episode(s)",
        dataset.format(),
        dataset.entries().len()
    );
    for entry in dataset.entries() {
        println!(
            "== episode {} `{}` ({})",
            entry.index,
            entry.id,
            entry.file.display()
        );
        match dataset.read_episode(entry) {
            Ok(episode) => {
                for stream in &episode.streams {
                    let shape = match &stream.data {
                        StreamData::Numeric(data) => format!(
                            "{} x {} [{}]",
                            data.rows(),
                            data.dims(),
                            data.names()
                                .iter()
                                .zip(data.kinds())
                                .map(|(name, kind)| format!("{name}: {kind}"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                        StreamData::Frames(frames) => format!(
                            "{} frames {:?} {:?}",
                            frames.count, frames.size, frames.encoding
                        ),
                    };
                    println!(
                        "  {} ({}, receipt {}): {shape}",
                        stream.name,
                        stream.timestamps.provenance.as_str(),
                        stream.timestamps.receipt.is_some()
                    );
                }
                println!("  roles: {:?}", episode.roles);
                for (key, value) in &episode.meta.extra {
                    println!("  meta {key} = {value}");
                }
                for issue in &episode.read_issues {
                    println!(
                        "  issue [{}] {:?}: {}",
                        issue.kind.as_str(),
                        issue.stream,
                        issue.message
                    );
                }
            }
            Err(error) => println!("  error: {error}"),
        }
    }
}
