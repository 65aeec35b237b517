//! A bare HDF5 worker process: what `roboqc __hdf5-worker` runs, without the rest of roboqc.
//! The integration tests and `examples/read_all.rs` start it; a real run starts the `roboqc`
//! binary itself.

fn main() -> std::process::ExitCode {
    roboqc_hdf5::run_worker()
}
