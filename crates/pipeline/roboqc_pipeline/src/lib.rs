//! roboqc's pipeline: the read → check → store loop that every command which checks episodes
//! calls — `roboqc check` over a dataset, `roboqc watch` one episode at a time as a recorder
//! writes them, and the session, release and review commands to come.
//!
//! - [`prepare`] / [`plan`] resolve the quality spec, the check selection and the reader, and
//!   give the identity a run's results are stored under;
//! - [`check_one`] / [`check_read`] take one episode through reading, pixel decoding
//!   ([`PixelOptions`]: what is decoded is chosen from the selected checks) and the checks,
//!   behind the panic boundary: a bug in a reader or a check becomes a finding for that
//!   episode, and the run goes on;
//! - [`check_entries`] runs that over a dataset's episodes on the current rayon pool, then the
//!   dataset-level checks, storing each result through a [`Recorder`] as it is checked;
//! - [`Recorder`] owns the database connection on its own thread, so workers never wait on
//!   the database.
//!
//! What this crate does not do: parse command lines, render reports for people, or choose exit
//! codes (the `roboqc` binary does); it prints nothing but a warning when a thumbnail cannot
//! be written.

pub mod env;
mod episode;
mod error;
mod excerpt;
mod pixels;
mod plan;
mod recorder;
mod run;
mod spec;

pub use episode::{Checked, check_one, check_read};
pub use error::PipelineError;
pub use pixels::{PixelOptions, check_episode};
pub use plan::{CheckOptions, Plan, Prepared, plan, prepare, read_options, select_entries};
pub use recorder::{
    DbChoice, EpisodeFacts, RecordError, Recorder, RunIdentity, dataset_key, episode_files,
};
pub use run::{CheckedRun, assemble_report, check_entries};
pub use spec::{SpecChoice, find_spec, load_settings};
