//! One entry point for every dataset format: [`open`] detects what a path holds and returns a
//! [`Dataset`], a closed enum over the format readers, so the pipeline never needs to know
//! which format it is checking.
//!
//! Detection is cheap and looks only at names: a folder with `meta/info.json` (or the legacy
//! `meta_data/info.json`) is LeRobot; a folder holding (up to three levels down) TFRecord shards
//! (`*.tfrecord-NNNNN-of-NNNNN`, with TFDS's `dataset_info.json`) is RLDS; a `.hdf5`/`.h5`
//! file, or a folder of them, is HDF5; an `.mcap`/`.bag`/`.db3` file, a folder with a rosbag2
//! `metadata.yaml`, or a folder of those is a ROS bag (the magic bytes are checked). An
//! explicit [`FormatChoice`] skips detection. [`StoredFrames`] reads frames kept inside bags,
//! `TFRecord` files and tables back for the pixel decoder. What this crate does not do: parse anything
//! itself; each reader owns its format.

mod frames;

use std::path::{Path, PathBuf};

use roboqc_lerobot::{LeRobotDataset, LeRobotError};
use roboqc_model::{Episode, EpisodeEntry, EpisodeReadError, FormatInfo, ReadOptions};
use roboqc_rlds::{RldsDataset, RldsError};
use roboqc_rosbag::{RosbagDataset, RosbagError};

pub use crate::frames::StoredFrames;
/// Whether HDF5 was linked statically (`roboqc_hdf5::LINKED_STATICALLY`).
#[cfg(feature = "hdf5")]
pub use roboqc_hdf5::LINKED_STATICALLY as HDF5_LINKED_STATICALLY;

/// Which format to read a path as.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FormatChoice {
    /// Detect from the path.
    #[default]
    Auto,
    /// LeRobot (v2.0, v2.1, v3.0).
    LeRobot,
    /// HDF5 (robomimic, robosuite, ALOHA/ACT, generic).
    Hdf5,
    /// RLDS / TFDS (TFRecord shards of `tf.train.Example` episodes).
    Rlds,
    /// ROS bags: rosbag2 (MCAP or SQLite storage), bare MCAP, ROS 1 `.bag`.
    Rosbag,
}

impl FormatChoice {
    /// Parses `auto`, `lerobot`, `hdf5` or `rlds` (also `tfds`, `tfrecord`).
    pub fn parse(text: &str) -> Option<Self> {
        match text.to_ascii_lowercase().as_str() {
            "auto" => Some(Self::Auto),
            "lerobot" => Some(Self::LeRobot),
            "hdf5" | "h5" => Some(Self::Hdf5),
            "rlds" | "tfds" | "tfrecord" => Some(Self::Rlds),
            "rosbag" | "ros2" | "ros1" | "mcap" | "bag" => Some(Self::Rosbag),
            _ => None,
        }
    }
}

/// A dataset that cannot be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The path does not exist.
    #[error("{} does not exist\nhint: give the dataset's root folder (LeRobot: the one holding meta/), an HDF5 file, or a folder of HDF5 files", path.display())]
    NotFound {
        /// The path.
        path: PathBuf,
    },
    /// The path is an empty file: nothing was ever written to it.
    #[error("{} is an empty file (0 bytes): nothing was recorded into it\nhint: the recorder stopped before writing (a crash, a full disk, a killed process): record the episode again, or delete the file", path.display())]
    EmptyFile {
        /// The path.
        path: PathBuf,
    },
    /// No reader recognises the path.
    #[error("{} is not a dataset roboqc recognises (no meta/info.json, no .tfrecord shards, no .hdf5/.h5 files, no ROS bag)\nhint: roboqc reads LeRobot folders, RLDS/TFDS folders, HDF5 (robomimic, robosuite, ALOHA) and ROS bags (rosbag2, MCAP, ROS 1); pass --dataset-format to force one", path.display())]
    Unrecognised {
        /// The path.
        path: PathBuf,
    },
    /// The path is a part of a dataset (its `meta/` folder, one parquet file), not its root.
    #[error("{} is inside a dataset, not its root: roboqc checks a whole dataset\nhint: did you mean the dataset root? `roboqc check {}` (add `--episodes N` for one episode)", path.display(), root.display())]
    InsideDataset {
        /// The path given.
        path: PathBuf,
        /// The dataset root found among its parents.
        root: PathBuf,
    },
    /// HDF5 support was left out of this build.
    #[error("{} looks like HDF5, but this roboqc was built without HDF5 support\nhint: rebuild with the `hdf5` feature (needs libhdf5-dev)", path.display())]
    Hdf5Disabled {
        /// The path.
        path: PathBuf,
    },
    /// The LeRobot reader refused it.
    #[error(transparent)]
    LeRobot(#[from] LeRobotError),
    /// The RLDS reader refused it.
    #[error(transparent)]
    Rlds(#[from] RldsError),
    /// The ROS bag reader refused it.
    #[error(transparent)]
    Rosbag(#[from] RosbagError),
    /// The HDF5 reader refused it.
    #[cfg(feature = "hdf5")]
    #[error(transparent)]
    Hdf5(#[from] roboqc_hdf5::Hdf5Error),
}

/// An opened dataset of any supported format.
#[derive(Debug)]
pub enum Dataset {
    /// A LeRobot dataset.
    LeRobot(LeRobotDataset),
    /// One HDF5 file or a folder of them.
    #[cfg(feature = "hdf5")]
    Hdf5(roboqc_hdf5::Hdf5Dataset),
    /// An RLDS / TFDS dataset.
    Rlds(RldsDataset),
    /// A ROS bag or a folder of bags.
    Rosbag(RosbagDataset),
}

/// Opens `path` as `choice` (detecting the format for [`FormatChoice::Auto`]).
pub fn open(
    path: &Path,
    choice: FormatChoice,
    options: &ReadOptions,
) -> Result<Dataset, OpenError> {
    if !path.exists() {
        return Err(OpenError::NotFound {
            path: path.to_owned(),
        });
    }
    if std::fs::metadata(path).is_ok_and(|meta| meta.is_file() && meta.len() == 0) {
        return Err(OpenError::EmptyFile {
            path: path.to_owned(),
        });
    }
    let choice = match choice {
        FormatChoice::Auto if LeRobotDataset::looks_like(path) => FormatChoice::LeRobot,
        FormatChoice::Auto if RldsDataset::looks_like(path) => FormatChoice::Rlds,
        FormatChoice::Auto if RosbagDataset::looks_like(path) => FormatChoice::Rosbag,
        FormatChoice::Auto if looks_like_hdf5(path) => FormatChoice::Hdf5,
        FormatChoice::Auto => {
            return Err(match dataset_root_above(path) {
                Some(root) => OpenError::InsideDataset {
                    path: path.to_owned(),
                    root,
                },
                None => OpenError::Unrecognised {
                    path: path.to_owned(),
                },
            });
        }
        explicit => explicit,
    };
    match choice {
        FormatChoice::LeRobot => Ok(Dataset::LeRobot(LeRobotDataset::open(path, options)?)),
        FormatChoice::Rlds => Ok(Dataset::Rlds(RldsDataset::open(path, options)?)),
        FormatChoice::Rosbag => Ok(Dataset::Rosbag(RosbagDataset::open(path, options)?)),
        #[cfg(feature = "hdf5")]
        FormatChoice::Hdf5 => Ok(Dataset::Hdf5(roboqc_hdf5::Hdf5Dataset::open(
            path, options,
        )?)),
        #[cfg(not(feature = "hdf5"))]
        FormatChoice::Hdf5 => Err(OpenError::Hdf5Disabled {
            path: path.to_owned(),
        }),
        FormatChoice::Auto => Err(OpenError::Unrecognised {
            path: path.to_owned(),
        }),
    }
}

/// The nearest parent of `path` (up to four levels: `data/chunk-000/episode.parquet` is three
/// below its LeRobot root) that is a dataset root by its own marker files: LeRobot's
/// `meta/info.json`, an RLDS `dataset_info.json` beside its shards, a rosbag2 `metadata.yaml`.
/// Folders of HDF5 files or of bags are left out: any folder holding one would be one.
fn dataset_root_above(path: &Path) -> Option<PathBuf> {
    let absolute = std::path::absolute(path).ok()?;
    absolute
        .ancestors()
        .skip(1)
        .take(4)
        .find(|dir| {
            // Markers in the folder itself: RLDS's own detection also searches below it, and
            // any folder holding a copy of an RLDS dataset would be one.
            LeRobotDataset::looks_like(dir)
                || dir.join("dataset_info.json").is_file()
                || dir.join("metadata.yaml").is_file()
        })
        .map(|dir| {
            // Said as the user would type it: relative when the path given was.
            let relative = path.ancestors().find(|p| {
                std::path::absolute(p).is_ok_and(|a| a == dir) && !p.as_os_str().is_empty()
            });
            relative.map_or_else(|| dir.to_owned(), Path::to_owned)
        })
}

#[cfg(feature = "hdf5")]
fn looks_like_hdf5(path: &Path) -> bool {
    roboqc_hdf5::Hdf5Dataset::looks_like(path)
}

#[cfg(not(feature = "hdf5"))]
fn looks_like_hdf5(path: &Path) -> bool {
    let is_h5 = |p: &Path| {
        p.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| matches!(e, "hdf5" | "h5" | "he5"))
    };
    is_h5(path)
        || std::fs::read_dir(path)
            .is_ok_and(|entries| entries.flatten().any(|entry| is_h5(&entry.path())))
}

impl Dataset {
    /// Format family and version or layout.
    pub fn format(&self) -> FormatInfo {
        match self {
            Self::LeRobot(dataset) => dataset.format(),
            Self::Rlds(dataset) => dataset.format(),
            Self::Rosbag(dataset) => dataset.format(),
            #[cfg(feature = "hdf5")]
            Self::Hdf5(dataset) => dataset.format(),
        }
    }

    /// The episodes, listed before any data is read.
    pub fn entries(&self) -> &[EpisodeEntry] {
        match self {
            Self::LeRobot(dataset) => dataset.entries(),
            Self::Rlds(dataset) => dataset.entries(),
            Self::Rosbag(dataset) => dataset.entries(),
            #[cfg(feature = "hdf5")]
            Self::Hdf5(dataset) => dataset.entries(),
        }
    }

    /// Why `entry` cannot be complete yet, as far as its format can tell from its files, for
    /// the watcher: a rosbag2 folder whose `metadata.yaml` the recorder has not written (it
    /// writes it when it closes the bag), a parquet file that does not end in its footer yet.
    /// `None` when the format sees nothing missing; files still being written are the watcher's
    /// business (it waits until they stop changing).
    pub fn incomplete(&self, entry: &EpisodeEntry) -> Option<String> {
        match self {
            Self::Rosbag(_)
                if entry.file.is_dir() && !entry.file.join("metadata.yaml").exists() =>
            {
                Some(format!("{} has no metadata.yaml yet", entry.file.display()))
            }
            Self::LeRobot(_) if !ends_with_parquet_footer(&entry.file) => Some(format!(
                "{} does not end in a parquet footer yet",
                entry.file.display()
            )),
            _ => None,
        }
    }

    /// Reads one episode (safe to call from several threads).
    pub fn read_episode(&self, entry: &EpisodeEntry) -> Result<Episode, EpisodeReadError> {
        match self {
            Self::LeRobot(dataset) => dataset.read_episode(entry),
            Self::Rlds(dataset) => dataset.read_episode(entry),
            Self::Rosbag(dataset) => dataset.read_episode(entry),
            #[cfg(feature = "hdf5")]
            Self::Hdf5(dataset) => dataset.read_episode(entry),
        }
    }
}

/// Whether a file ends in the parquet magic `PAR1` (written last, after the footer). A file
/// that cannot be read counts as complete: reading it reports the real problem.
fn ends_with_parquet_footer(path: &Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    let Ok(mut file) = std::fs::File::open(path) else {
        return true;
    };
    let mut magic = [0u8; 4];
    if file.seek(SeekFrom::End(-4)).is_err() || file.read_exact(&mut magic).is_err() {
        return false;
    }
    &magic == b"PAR1"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn choices_parse() {
        assert_eq!(FormatChoice::parse("LeRobot"), Some(FormatChoice::LeRobot));
        assert_eq!(FormatChoice::parse("h5"), Some(FormatChoice::Hdf5));
        assert_eq!(FormatChoice::parse("TFDS"), Some(FormatChoice::Rlds));
        assert_eq!(FormatChoice::parse("tfrecord"), Some(FormatChoice::Rlds));
        assert_eq!(FormatChoice::parse("rosbag"), Some(FormatChoice::Rosbag));
        assert_eq!(FormatChoice::parse("MCAP"), Some(FormatChoice::Rosbag));
        assert_eq!(FormatChoice::parse("ros1"), Some(FormatChoice::Rosbag));
        assert_eq!(FormatChoice::parse("bagfile"), None);
    }

    #[test]
    fn ros_bags_are_detected() {
        let fixtures =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../roboqc_rosbag/tests/fixtures");
        for name in ["lz4.bag", "lz4.mcap", "ros2_db3", "split_mcap"] {
            let dataset = open(
                &fixtures.join(name),
                FormatChoice::Auto,
                &ReadOptions::default(),
            )
            .unwrap();
            assert!(matches!(dataset, Dataset::Rosbag(_)), "{name}");
            let episode = dataset.read_episode(&dataset.entries()[0]).unwrap();
            assert!(episode.stream("/joint_states/position").is_some(), "{name}");
        }
    }

    #[test]
    fn an_empty_file_is_said_to_be_empty() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["take.bag", "take.mcap", "demo.hdf5"] {
            let path = dir.path().join(name);
            std::fs::write(&path, b"").unwrap();
            let error = open(&path, FormatChoice::Auto, &ReadOptions::default()).unwrap_err();
            assert!(
                matches!(error, OpenError::EmptyFile { .. }),
                "{name}: {error}"
            );
            assert!(
                error.to_string().contains("empty file (0 bytes)"),
                "{error}"
            );
        }
    }

    #[test]
    fn a_parquet_file_without_its_footer_is_incomplete() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episode_000000.parquet");
        std::fs::write(&path, b"PAR1 some pages").unwrap();
        assert!(!ends_with_parquet_footer(&path));
        std::fs::write(&path, b"PAR1 some pages, footer PAR1").unwrap();
        assert!(ends_with_parquet_footer(&path));
        assert!(ends_with_parquet_footer(&dir.path().join("absent.parquet")));
    }

    #[test]
    fn missing_and_unrecognised_paths_are_errors() {
        let missing = open(
            Path::new("/no/such/dataset"),
            FormatChoice::Auto,
            &ReadOptions::default(),
        );
        assert!(matches!(missing, Err(OpenError::NotFound { .. })));
        let dir = std::env::temp_dir().join(format!("roboqc-formats-empty-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let unrecognised = open(&dir, FormatChoice::Auto, &ReadOptions::default());
        assert!(
            matches!(unrecognised, Err(OpenError::Unrecognised { .. })),
            "{unrecognised:?}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
