//! Opening what a dataset names: only regular files, and only inside the dataset's root.
//!
//! A dataset is untrusted input. Opening a FIFO where a parquet file should be blocks forever
//! (`open(2)` waits for a writer), a device can be read without end, and a path template, a
//! `..` component or a symlink can point anywhere on the machine. So every file a dataset names
//! is `stat`ed before it is opened (a FIFO, socket, device or folder is refused without an
//! `open`) and resolved (`canonicalize`) and compared with the dataset's canonical root: a path
//! that leads outside is refused with a message saying where it pointed. A spec or URDF the user
//! names on the command line is not a path the dataset names and is not confined.
//!
//! Folders are walked once each by canonical path ([`Visited`]), so a symlink loop does not
//! list the same files again under every name it can be reached by.
//!
//! Its own crate because every format reader needs it and the model does no I/O; it depends on
//! nothing.

use std::collections::HashSet;
use std::fs::File;
use std::io::{self, Read as _};
use std::path::{Component, Path, PathBuf};

/// Opens `path` for reading if it is a regular file (after following symlinks); anything else
/// is an `InvalidInput` error and is never opened.
pub fn open_regular(path: &Path) -> io::Result<File> {
    let metadata = std::fs::metadata(path)?;
    if !metadata.file_type().is_file() {
        return Err(not_regular(&metadata));
    }
    File::open(path)
}

/// Reads a whole regular file of at most `max_bytes` (meta files: a bigger one is not what the
/// format writes and would only cost memory).
pub fn read_regular(path: &Path, max_bytes: u64) -> io::Result<Vec<u8>> {
    let file = open_regular(path)?;
    let length = file.metadata()?.len();
    if length > max_bytes {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("the file is {length} bytes, more than the {max_bytes} roboqc reads"),
        ));
    }
    let mut bytes = Vec::with_capacity(length as usize);
    file.take(max_bytes).read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// [`read_regular`] as UTF-8 text.
pub fn read_regular_text(path: &Path, max_bytes: u64) -> io::Result<String> {
    String::from_utf8(read_regular(path, max_bytes)?)
        .map_err(|error| io::Error::new(io::ErrorKind::InvalidData, error))
}

fn not_regular(metadata: &std::fs::Metadata) -> io::Error {
    let kind = metadata.file_type();
    let what = if kind.is_dir() {
        "a folder"
    } else {
        "not a regular file (a FIFO, socket or device)"
    };
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("{what}; refused without opening it"),
    )
}

/// Checks that a relative path the dataset's metadata gives (a filled path template, a
/// `relative_file_paths` entry) stays inside the folder it is relative to, without touching the
/// disk: no root, no drive prefix, no `..`.
pub fn check_relative(relative: &Path) -> Result<(), String> {
    for component in relative.components() {
        match component {
            Component::Normal(_) | Component::CurDir => {}
            Component::ParentDir => {
                return Err(format!(
                    "`{}` leads out of the dataset with `..`; refused",
                    relative.display()
                ));
            }
            Component::RootDir | Component::Prefix(_) => {
                return Err(format!(
                    "`{}` is an absolute path, outside the dataset; refused",
                    relative.display()
                ));
            }
        }
    }
    Ok(())
}

/// The dataset's root, resolved once, that every path it names must resolve inside.
#[derive(Debug, Clone)]
pub struct Confinement {
    canonical_root: PathBuf,
}

impl Confinement {
    /// `root` resolved; a root that cannot be resolved confines to itself as given.
    pub fn new(root: &Path) -> Self {
        Self {
            canonical_root: root.canonicalize().unwrap_or_else(|_| root.to_path_buf()),
        }
    }

    /// `Ok` when `path` resolves inside the root, or does not exist (opening it will fail and
    /// say so); `Err` says where it leads.
    pub fn check(&self, path: &Path) -> Result<(), String> {
        match path.canonicalize() {
            Ok(resolved) if resolved.starts_with(&self.canonical_root) => Ok(()),
            Ok(resolved) => Err(format!(
                "{} resolves to {}, outside the dataset ({}); refused without reading it",
                path.display(),
                resolved.display(),
                self.canonical_root.display()
            )),
            Err(_) => Ok(()),
        }
    }

    /// [`Self::check`], then [`read_regular_text`].
    pub fn read_text(&self, path: &Path, max_bytes: u64) -> io::Result<String> {
        self.check(path)
            .map_err(|message| io::Error::new(io::ErrorKind::PermissionDenied, message))?;
        read_regular_text(path, max_bytes)
    }
}

/// Folders already walked, by canonical path, so that a symlink loop is walked once.
#[derive(Debug, Default)]
pub struct Visited(HashSet<PathBuf>);

impl Visited {
    /// Whether `dir` has not been walked yet; marks it walked.
    pub fn enter(&mut self, dir: &Path) -> bool {
        dir.canonicalize()
            .is_ok_and(|resolved| self.0.insert(resolved))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_stay_inside() {
        assert!(check_relative(Path::new("data/chunk-000/episode_000000.parquet")).is_ok());
        assert!(check_relative(Path::new("./data/x.parquet")).is_ok());
        assert!(check_relative(Path::new("../outside.parquet")).is_err());
        assert!(check_relative(Path::new("data/../../outside.parquet")).is_err());
        assert!(check_relative(Path::new("/etc/passwd")).is_err());
    }
}
