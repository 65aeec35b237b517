//! The episode model: what every reader produces and every check consumes.
//!
//! An [`Episode`] is metadata plus [`Stream`]s. A stream is either numeric (`[T, D]` values with
//! per-dimension names) or a reference to camera frames (pixels stay on disk until a pixel check
//! asks for them). Every stream carries its timestamps in integer nanoseconds together with their
//! [`TimeProvenance`], because a sync check on nominal timestamps proves nothing and must say so.
//!
//! This crate does no I/O and knows no file format: readers convert units and conventions at the
//! boundary, once, and checks never look at files. It also holds the small vocabulary shared by
//! readers and checks: what each column measures ([`ColumnKind`]) and which stream plays which
//! role ([`StreamRoles`], [`ChannelRef`]), what the
//! source declared about itself ([`Declared`]) and what went wrong while reading ([`ReadIssue`]).

mod channel;
mod frames;
mod kind;
mod metadata;
mod pixels;
mod source;
mod stream;
mod urdf;

pub use channel::{ChannelRef, ChannelRefError};
pub use frames::{EncodedFrame, FrameReadError, FrameReader, FrameVisit, NoFrameReader};
pub use kind::{ColumnKind, JointLimits, Quantity};
pub use metadata::{
    Declared, DeclaredShape, EpisodeMetadata, ReadIssue, ReadIssueKind, parse_bool,
};
pub use pixels::{
    CameraPixels, DecodedFrame, DepthImage, EpisodePixels, FrameFailure, FrameImage, LumaImage,
};
pub use source::{EpisodeEntry, EpisodeReadError, FormatInfo, ReadOptions};
pub use stream::{
    FrameData, FrameSource, NumericData, NumericDataError, Stream, StreamData, TimeProvenance,
    Timestamps,
};
pub use urdf::parse_urdf_limits;

/// Nanoseconds in one second, for the conversions readers do at the boundary.
pub const NANOS_PER_SEC: f64 = 1e9;

/// One recorded episode, as read from any format.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Episode {
    /// Who, what, where: everything that is not a time series.
    pub meta: EpisodeMetadata,
    /// The time series and camera streams, in the order the source lists them.
    pub streams: Vec<Stream>,
    /// Which stream is the action, the gripper, the end effector, the cameras.
    pub roles: StreamRoles,
    /// What the source declares about this episode (counts, shapes, fps, ranges), to be compared
    /// with what the data holds.
    pub declared: Declared,
    /// Problems met while reading that did not stop the episode from being read (a missing video,
    /// a stream of the wrong type). Each becomes an `unreadable_episode` finding.
    pub read_issues: Vec<ReadIssue>,
}

impl Episode {
    /// The stream called `name`, if the episode has one.
    pub fn stream(&self, name: &str) -> Option<&Stream> {
        self.streams.iter().find(|stream| stream.name == name)
    }

    /// All camera streams.
    pub fn cameras(&self) -> impl Iterator<Item = &Stream> {
        self.streams
            .iter()
            .filter(|stream| matches!(stream.data, StreamData::Frames(_)))
    }

    /// All numeric streams.
    pub fn numeric_streams(&self) -> impl Iterator<Item = (&Stream, &NumericData)> {
        self.streams.iter().filter_map(|stream| match &stream.data {
            StreamData::Numeric(numeric) => Some((stream, numeric)),
            StreamData::Frames(_) => None,
        })
    }

    /// The episode's duration in seconds: the longest span of any stream's timestamps.
    pub fn duration_secs(&self) -> Option<f64> {
        self.streams
            .iter()
            .filter_map(|stream| stream.timestamps.span_secs())
            .reduce(f64::max)
    }

    /// Every numeric column, stream by stream.
    pub fn columns(&self) -> impl Iterator<Item = Column<'_>> {
        self.numeric_streams().flat_map(|(stream, data)| {
            data.names()
                .iter()
                .enumerate()
                .map(move |(dim, name)| Column {
                    stream,
                    data,
                    dim,
                    name,
                    kind: data.kind(dim),
                })
        })
    }

    /// The numeric columns a [`ChannelRef`] points at, as `(stream, data, dims)`.
    pub fn resolve(&self, channel: &ChannelRef) -> Option<(&Stream, &NumericData, Vec<usize>)> {
        let stream = self.stream(&channel.stream)?;
        let StreamData::Numeric(numeric) = &stream.data else {
            return None;
        };
        let dims = match &channel.dims {
            Some(dims) => {
                if dims.iter().any(|&dim| dim >= numeric.dims()) {
                    return None;
                }
                dims.clone()
            }
            None => (0..numeric.dims()).collect(),
        };
        Some((stream, numeric, dims))
    }
}

/// One numeric column of an episode, with what it measures.
#[derive(Debug, Clone, Copy)]
pub struct Column<'a> {
    /// The stream it belongs to.
    pub stream: &'a Stream,
    /// The stream's values.
    pub data: &'a NumericData,
    /// Its index in the stream.
    pub dim: usize,
    /// Its name (`shoulder_pan.pos`, `"3"` when the source names none).
    pub name: &'a str,
    /// What it measures.
    pub kind: ColumnKind,
}

impl Column<'_> {
    /// `stream[dim]`, the reference users write in `roboqc.toml`.
    pub fn reference(&self) -> String {
        format!("{}[{}]", self.stream.name, self.dim)
    }

    /// Its values, copied out.
    pub fn values(&self) -> Vec<f64> {
        self.data.column(self.dim)
    }
}

/// Which streams play which role in the checks. Readers fill this in from each format's
/// conventions; `roboqc.toml` can override every entry.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct StreamRoles {
    /// The commanded action.
    pub action: Option<ChannelRef>,
    /// Gripper opening or command channels (one per gripper).
    pub grippers: Vec<ChannelRef>,
    /// End-effector position in metres (three columns: x, y, z).
    pub ee_position: Option<ChannelRef>,
    /// Joint positions (the state a jerk check falls back to when no end effector is known).
    pub joint_positions: Option<ChannelRef>,
}
