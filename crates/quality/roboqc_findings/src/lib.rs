//! What roboqc's checks produce, as the report, the store and the pipeline see it: a
//! [`Finding`] (what was found, how bad, where, what to do), the static description of the check
//! that found it ([`CheckInfo`]), everything one episode's checks produced ([`CheckOutput`]),
//! the episode's [`Verdict`], its result with the composite score ([`EpisodeReport`], [`score`]).
//!
//! Its own crate so that the report and the quality database depend on these types and not on
//! the checks themselves: adding or changing a check never rebuilds them.
//!
//! What this crate does not do: run checks (`roboqc_checks`), read files, or render anything.

mod check_info;
mod episode;
mod finding;
mod output;
pub mod score;

pub use check_info::{Category, CheckInfo, Scope};
pub use episode::{EpisodeReport, FAIL_SCORE_CAP};
pub use finding::{Excerpt, ExcerptColumn, Finding, FrameRange, Severity};
pub use output::{CheckOutput, Verdict};
