//! Integration tests of `roboqc_hdf5`: committed h5py fixtures, and opt-in real data.

mod fixtures;
mod real_data;
mod workers;

use std::path::PathBuf;

use roboqc_model::{ColumnKind, Episode, NumericData, StreamData};

/// The committed fixtures (see `tests/fixtures/README.md`).
fn fixtures_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("fixtures")
}

/// The numeric data of a stream, failing the test when it is absent or frames.
fn numeric<'a>(episode: &'a Episode, name: &str) -> &'a NumericData {
    match episode.stream(name).map(|stream| &stream.data) {
        Some(StreamData::Numeric(data)) => data,
        other => panic!(
            "stream `{name}` is not numeric: {other:?}; streams: {:?}",
            episode.streams.iter().map(|s| &s.name).collect::<Vec<_>>()
        ),
    }
}

fn stream_names(episode: &Episode) -> Vec<&str> {
    episode.streams.iter().map(|s| s.name.as_str()).collect()
}

/// The column kinds of a numeric stream.
fn kinds(episode: &Episode, name: &str) -> Vec<ColumnKind> {
    numeric(episode, name).kinds().to_vec()
}
