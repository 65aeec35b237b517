//! The containers: what a bag on disk is, opened cheaply (headers, summaries, indexes), then
//! read message by message.

pub mod mcap_file;
pub mod metadata;
pub mod ros1;
pub mod sqlite;

use std::path::{Path, PathBuf};

use crate::bag::{Connection, Integrity, Visit, Window};

/// One storage file of a bag with what opening it found.
#[derive(Debug, Clone)]
pub enum StorageFile {
    /// An MCAP file.
    Mcap {
        /// The file.
        path: PathBuf,
        /// Its header and summary.
        summary: mcap_file::McapSummary,
    },
    /// A rosbag2 SQLite file.
    Db3 {
        /// The file.
        path: PathBuf,
        /// Its topics.
        topics: sqlite::Db3Topics,
    },
    /// A ROS 1 bag.
    Ros1 {
        /// The file.
        path: PathBuf,
        /// Its header and index section.
        index: ros1::Ros1Index,
    },
}

impl StorageFile {
    /// Opens `path` by its content (magic bytes) or, for SQLite, its extension.
    pub fn open(path: &Path) -> Result<Self, String> {
        // A FIFO, socket or device is never opened: `open(2)` on a FIFO blocks until a writer
        // comes, and SQLite and the magic-byte sniffing would open it.
        crate::files::open_regular(path).map_err(|error| error.to_string())?;
        if mcap_file::has_magic(path) {
            return mcap_file::read_summary(path).map(|summary| Self::Mcap {
                path: path.to_path_buf(),
                summary,
            });
        }
        if ros1::has_magic(path) {
            return ros1::read_index(path).map(|index| Self::Ros1 {
                path: path.to_path_buf(),
                index,
            });
        }
        if has_extension(path, "db3") {
            return sqlite::read_topics(path).map(|topics| Self::Db3 {
                path: path.to_path_buf(),
                topics,
            });
        }
        if has_extension(path, "zstd") {
            return Err(
                "the file is zstd-compressed as a whole (rosbag2 compression mode FILE); decompress it with `ros2 bag decompress` or `zstd -d` first"
                    .to_owned(),
            );
        }
        Err("the file is neither MCAP, ROS 1 bag 2.0, nor rosbag2 SQLite".to_owned())
    }

    /// The file.
    pub fn path(&self) -> &Path {
        match self {
            Self::Mcap { path, .. } | Self::Db3 { path, .. } | Self::Ros1 { path, .. } => path,
        }
    }

    /// The topics the file declares up front.
    pub fn connections(&self) -> Vec<Connection> {
        match self {
            Self::Mcap { summary, .. } => summary.channels.values().cloned().collect(),
            Self::Db3 { topics, .. } => topics.topics.values().cloned().collect(),
            Self::Ros1 { index, .. } => index.connections.values().cloned().collect(),
        }
    }

    /// Reads the file's messages into `visit`.
    pub fn read(&self, window: Option<Window>, visit: &mut Visit<'_>) -> Integrity {
        self.read_some(window, None, visit)
    }

    /// [`Self::read`], for a caller that wants only the messages logged at `times` (sorted): MCAP
    /// and ROS 1 chunks holding none of them (by the summary's or the index's chunk time ranges)
    /// are skipped undecompressed. Other messages may still be delivered; the caller filters.
    pub fn read_some(
        &self,
        window: Option<Window>,
        times: Option<&[i64]>,
        visit: &mut Visit<'_>,
    ) -> Integrity {
        match self {
            Self::Mcap { path, summary } => {
                mcap_file::read_some(path, Some(summary), window, times, visit)
            }
            Self::Db3 { path, topics } => sqlite::read(path, topics, window, visit),
            Self::Ros1 { path, index } => ros1::read_some(path, Some(index), window, times, visit),
        }
    }
}

/// Whether `path` ends with `.extension` (any case).
pub fn has_extension(path: &Path, extension: &str) -> bool {
    path.extension()
        .and_then(|found| found.to_str())
        .is_some_and(|found| found.eq_ignore_ascii_case(extension))
}
