//! Streams: timestamps with provenance, numeric values, camera frame references.

use std::path::PathBuf;

use serde::Serialize;

use crate::NANOS_PER_SEC;
use crate::kind::ColumnKind;

/// Where a stream's timestamps come from. Only measured timestamps can prove synchronisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeProvenance {
    /// Stamped by the sensor or driver at capture (ROS `header.stamp`).
    Capture,
    /// Stamped when the recorder received the sample (ROS bag `log_time`).
    Receipt,
    /// Measured and stored by the recorder, but the source does not say at which point
    /// (e.g. a LeRobot `timestamp` column that departs from the `frame_index / fps` grid).
    Recorded,
    /// Derived from `frame_index / fps` or a sample count: carries no timing information.
    Nominal,
}

impl TimeProvenance {
    /// Whether these timestamps were measured (anything but nominal).
    pub fn is_measured(self) -> bool {
        !matches!(self, Self::Nominal)
    }

    /// The snake-case name used in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Capture => "capture",
            Self::Receipt => "receipt",
            Self::Recorded => "recorded",
            Self::Nominal => "nominal",
        }
    }
}

/// A stream's timestamps in integer nanoseconds, relative to any fixed origin.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct Timestamps {
    /// One timestamp per sample, in the order samples were stored (not necessarily sorted).
    pub nanos: Vec<i64>,
    /// Where they come from.
    pub provenance: TimeProvenance,
    /// When the recorder received each sample (ROS bag `log_time`), kept beside capture stamps
    /// so that latency and clock offsets can be measured. `None` when the source stores one time.
    pub receipt: Option<Vec<i64>>,
}

impl Timestamps {
    /// Measured timestamps given in seconds (converted here, once).
    pub fn from_secs(secs: impl IntoIterator<Item = f64>, provenance: TimeProvenance) -> Self {
        Self {
            nanos: secs.into_iter().map(secs_to_nanos).collect(),
            provenance,
            receipt: None,
        }
    }

    /// Nominal timestamps `i / fps` for `count` samples.
    pub fn nominal(count: usize, fps: f64) -> Self {
        Self {
            nanos: (0..count).map(|i| secs_to_nanos(i as f64 / fps)).collect(),
            provenance: TimeProvenance::Nominal,
            receipt: None,
        }
    }

    /// Measured timestamps already in nanoseconds.
    pub fn measured(nanos: Vec<i64>, provenance: TimeProvenance) -> Self {
        Self {
            nanos,
            provenance,
            receipt: None,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.nanos.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.nanos.is_empty()
    }

    /// Last minus first timestamp, in seconds (`None` with fewer than two samples).
    pub fn span_secs(&self) -> Option<f64> {
        match (self.nanos.first(), self.nanos.last()) {
            (Some(first), Some(last)) if self.nanos.len() >= 2 => {
                Some((last - first) as f64 / NANOS_PER_SEC)
            }
            _ => None,
        }
    }
}

/// Seconds to integer nanoseconds, rounding to the nearest nanosecond (NaN becomes 0).
pub(crate) fn secs_to_nanos(secs: f64) -> i64 {
    round_to_i64(secs * NANOS_PER_SEC)
}

/// `x.round() as i64`, without the call: on baseline x86-64 (no SSE4.1 `roundsd`) `f64::round`
/// is a libm function of ~24 instructions, and this runs once per frame of every stream
/// (300,000 times on a 1000-episode bench). Truncation (`as`) is one instruction, and the
/// fraction it leaves is exact: below 2^53 `x - trunc(x)` has no rounding error, and above it
/// `x` is already a whole number. Halves round away from zero, as `round` does; the casts
/// saturate, as `round() as i64` does (NaN is 0).
#[inline]
fn round_to_i64(x: f64) -> i64 {
    let whole = x as i64;
    let fraction = x - whole as f64;
    if fraction >= 0.5 {
        whole.saturating_add(1)
    } else if fraction <= -0.5 {
        whole.saturating_sub(1)
    } else {
        whole
    }
}

/// A named, timestamped stream.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Stream {
    /// The name the source uses (`observation.state`, `obs/robot0_eef_pos`, `/joint_states`).
    pub name: String,
    /// One timestamp per sample.
    pub timestamps: Timestamps,
    /// The source's own frame index per sample, when it stores one (LeRobot `frame_index`).
    pub frame_index: Option<Vec<i64>>,
    /// Physical unit of the values, when the source says (`m`, `rad`, `deg`, `mm`).
    pub unit: Option<String>,
    /// The values; a numeric stream says what each column measures
    /// ([`NumericData::kinds`]).
    pub data: StreamData,
}

impl Stream {
    /// Number of samples (rows or frames).
    pub fn len(&self) -> usize {
        match &self.data {
            StreamData::Numeric(numeric) => numeric.rows(),
            StreamData::Frames(frames) => frames.count,
        }
    }

    /// Whether the stream holds no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A stream's values.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub enum StreamData {
    /// `[T, D]` numbers.
    Numeric(NumericData),
    /// Camera frames, referenced, not loaded.
    Frames(FrameData),
}

/// `[T, D]` numbers stored row-major, with a name and a [`ColumnKind`] per column.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct NumericData {
    dims: usize,
    values: Vec<f64>,
    names: Vec<String>,
    kinds: Vec<ColumnKind>,
}

/// Numeric data whose parts do not fit together.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum NumericDataError {
    /// The value count is not a multiple of the column count.
    #[error("{values} values do not fill whole rows of {dims} columns")]
    RaggedRows {
        /// Number of values.
        values: usize,
        /// Number of columns.
        dims: usize,
    },
    /// A stream with no columns.
    #[error("a numeric stream needs at least one column")]
    NoColumns,
}

impl NumericData {
    /// Builds `[T, D]` data from row-major values. Missing column names become `"0"`, `"1"`, …;
    /// every column's kind is [`ColumnKind::Other`] until the reader says otherwise
    /// ([`NumericData::with_kind`], [`NumericData::set_kind`]).
    pub fn new(
        dims: usize,
        values: Vec<f64>,
        names: Vec<String>,
    ) -> Result<Self, NumericDataError> {
        if dims == 0 {
            return Err(NumericDataError::NoColumns);
        }
        if !values.len().is_multiple_of(dims) {
            return Err(NumericDataError::RaggedRows {
                values: values.len(),
                dims,
            });
        }
        let names = if names.len() == dims {
            names
        } else {
            (0..dims).map(|dim| dim.to_string()).collect()
        };
        Ok(Self {
            dims,
            values,
            names,
            kinds: vec![ColumnKind::Other; dims],
        })
    }

    /// The same data with every column of `kind`.
    #[must_use]
    pub fn with_kind(mut self, kind: ColumnKind) -> Self {
        self.kinds.fill(kind);
        self
    }

    /// The same data with one kind per column; a list of the wrong length is ignored.
    #[must_use]
    pub fn with_kinds(mut self, kinds: Vec<ColumnKind>) -> Self {
        if kinds.len() == self.dims {
            self.kinds = kinds;
        }
        self
    }

    /// Sets the kind of column `dim` (ignored beyond the last column).
    pub fn set_kind(&mut self, dim: usize, kind: ColumnKind) {
        if let Some(slot) = self.kinds.get_mut(dim) {
            *slot = kind;
        }
    }

    /// Every column's kind, one per dimension.
    pub fn kinds(&self) -> &[ColumnKind] {
        &self.kinds
    }

    /// The kind of column `dim` ([`ColumnKind::Other`] beyond the last column).
    pub fn kind(&self, dim: usize) -> ColumnKind {
        self.kinds.get(dim).copied().unwrap_or_default()
    }

    /// Number of columns `D`.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Number of rows `T`.
    pub fn rows(&self) -> usize {
        self.values.len() / self.dims
    }

    /// Column names, one per dimension.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// All values, row-major.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Row `t`.
    pub fn row(&self, t: usize) -> Option<&[f64]> {
        self.values.get(t * self.dims..(t + 1) * self.dims)
    }

    /// Column `dim`, copied out (columns are not contiguous).
    pub fn column(&self, dim: usize) -> Vec<f64> {
        if dim >= self.dims {
            return Vec::new();
        }
        // Whole rows (`values` always holds whole rows): the copy is one allocation of the
        // exact size and one load per row; `skip` + `step_by` cost three times as much.
        self.values
            .chunks_exact(self.dims)
            .map(|row| row[dim])
            .collect()
    }
}

/// Camera frames, referenced by where they live.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct FrameData {
    /// Where the pixels are.
    pub source: FrameSource,
    /// Number of frames found (0 when the source is missing).
    pub count: usize,
    /// Frame width and height in pixels, when known.
    pub size: Option<(u32, u32)>,
    /// Codec or pixel encoding (`av1`, `h264`, `jpeg`, `rgb8`), when known.
    pub encoding: Option<String>,
}

/// Where a camera's pixels are.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub enum FrameSource {
    /// A span of a video file (LeRobot v3 concatenates episodes; v2 has one file each).
    Video {
        /// The video file.
        path: PathBuf,
        /// Start of the episode in the file, seconds.
        from_secs: f64,
        /// End of the episode in the file, seconds (exclusive), if bounded.
        to_secs: Option<f64>,
    },
    /// An array of images in an HDF5 dataset (`[T, H, W, C]`, raw or compressed per frame).
    Hdf5 {
        /// The HDF5 file.
        path: PathBuf,
        /// The dataset path inside the file.
        dataset: String,
    },
    /// Images stored inside the data table itself (LeRobot `image` features: PNG bytes per row).
    Table {
        /// The table file.
        path: PathBuf,
        /// The column holding the images.
        column: String,
    },
    /// Encoded images (JPEG, PNG), one per step, inside one record of a container file: an RLDS
    /// TFRecord `tf.train.Example` whose bytes feature `feature` holds the episode's frames.
    /// The per-frame sizes and CRC-32C digests let checks recognise empty or repeated
    /// (placeholder) frames without decoding anything.
    Record {
        /// The container file (a TFRecord shard).
        path: PathBuf,
        /// Byte offset of the record's data in the file.
        offset: u64,
        /// Length of the record's data in bytes.
        len: u64,
        /// The feature holding the images (`steps/observation/image_0`).
        feature: String,
        /// Encoded size of each frame in bytes.
        frame_sizes: Vec<u64>,
        /// CRC-32C of each frame's encoded bytes.
        frame_crc32c: Vec<u32>,
    },
    /// Image messages on one topic of a ROS bag (`sensor_msgs/Image` raw pixels or
    /// `sensor_msgs/CompressedImage` JPEG/PNG), one message per frame, found again by topic and
    /// log time (`roboqc_rosbag` reads them back).
    BagMessages {
        /// The bag: a rosbag2 folder, a bare `.mcap` file or a ROS 1 `.bag` file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The message type as recorded (`sensor_msgs/msg/Image`).
        msg_type: String,
        /// Log time of each frame's message, nanoseconds, as the bag stores it.
        log_times: Vec<i64>,
    },
    /// The source names a file that is not there.
    Missing {
        /// The expected location.
        path: PathBuf,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_to_i64_is_round_then_cast() {
        let mut cases = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            2.5,
            -2.5,
            0.499_999_999_999_999_94,
            -0.499_999_999_999_999_94,
            4_503_599_627_370_495.5,
            4_503_599_627_370_496.5,
            -4_503_599_627_370_495.5,
            9_007_199_254_740_993.0,
            9.223_372_036_854_775e18,
            9.3e18,
            -9.3e18,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            f64::MIN_POSITIVE,
            f64::EPSILON,
        ];
        // Timestamps as the readers meet them: frame times, receipt times since the epoch.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..20_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let unit = (state >> 11) as f64 / (1u64 << 53) as f64;
            cases.push((unit - 0.5) * 2e3);
            cases.push(unit * 1.8e18);
            cases.push((unit * 1e4).floor() + 0.5);
        }
        for x in cases {
            assert_eq!(round_to_i64(x), x.round() as i64, "{x:e}");
        }
    }

    #[test]
    fn numeric_columns_and_rows() {
        let data = NumericData::new(2, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0], vec![]).unwrap();
        assert_eq!(data.rows(), 3);
        assert_eq!(data.column(1), vec![2.0, 4.0, 6.0]);
        assert_eq!(data.row(2), Some(&[5.0, 6.0][..]));
        assert_eq!(data.row(3), None);
        assert_eq!(data.names(), ["0", "1"]);
        assert!(data.column(2).is_empty());
        assert_eq!(data.kinds(), [ColumnKind::Other; 2]);
        let mut data = data.with_kind(ColumnKind::JointPosition);
        data.set_kind(1, ColumnKind::GripperPosition);
        data.set_kind(9, ColumnKind::JointEffort);
        assert_eq!(data.kind(0), ColumnKind::JointPosition);
        assert_eq!(data.kind(1), ColumnKind::GripperPosition);
        assert_eq!(data.kind(2), ColumnKind::Other);
        let data = data.with_kinds(vec![ColumnKind::JointVelocity]);
        assert_eq!(
            data.kind(0),
            ColumnKind::JointPosition,
            "wrong length ignored"
        );
    }

    #[test]
    fn numeric_rejects_ragged() {
        assert_eq!(
            NumericData::new(2, vec![1.0; 3], vec![]),
            Err(NumericDataError::RaggedRows { values: 3, dims: 2 })
        );
        assert_eq!(
            NumericData::new(0, vec![], vec![]),
            Err(NumericDataError::NoColumns)
        );
    }

    #[test]
    fn nominal_timestamps_follow_the_grid() {
        let ts = Timestamps::nominal(4, 30.0);
        assert_eq!(ts.nanos, vec![0, 33_333_333, 66_666_667, 100_000_000]);
        assert_eq!(ts.provenance, TimeProvenance::Nominal);
        assert!((ts.span_secs().unwrap() - 0.1).abs() < 1e-9);
        assert_eq!(Timestamps::nominal(1, 30.0).span_secs(), None);
    }
}
