//! Reads HDF5 robot-learning datasets into the roboqc episode model.
//!
//! What it does:
//! - lists the episodes of one `.hdf5`/`.h5`/`.he5` file, or of a directory of them (files
//!   directly inside it or one folder down), reading only names, shapes and attributes;
//! - recognises four layouts per file: robomimic (`data/demo_N` with `obs/`), robosuite's raw
//!   demos (`data/demo_N/{states, actions}`), ALOHA/ACT (`/observations/qpos` + `/action`,
//!   one episode per file) and generic (anything else: the file is one episode and every
//!   dataset with the most common first dimension is a stream);
//! - reads one episode on demand: numeric datasets of any integer, float or bool type as `f64`
//!   (`[T, a, b]` flattened to `[T, a*b]`), image datasets as references (count and size from
//!   the shape), timestamps (recorded when the file has them, otherwise nominal from the
//!   control rate, with what was assumed written into the metadata), stream roles and metadata.
//!
//! Where a worker command is configured ([`init_from_args`], [`set_worker_command`],
//! [`Hdf5Dataset::open_with`]), files are listed and episodes read in worker processes: the
//! embedding binary re-executed with [`WORKER_ARG`], one per job. libhdf5 serialises every call
//! under one global lock, so threads of one process cannot read HDF5 on two cores, and a hostile
//! file that makes the library segfault or abort must not end the run: a worker that dies costs
//! only its episode (an [`EpisodeReadError`] naming the file), a request over its budget is
//! stopped the same way, and the pool starts a new worker. Without a configured command,
//! everything is read in-process.
//!
//! What it does not do: it never decodes pixels or JPEG rows, never writes, and does not judge
//! the data. Problems it meets (a missing `actions`, a string dataset, an empty demo, a file it
//! cannot open) become [`roboqc_model::ReadIssue`]s or [`roboqc_model::EpisodeReadError`]s for
//! the checks to report; it returns [`Hdf5Error`] only when there is nothing to read at all.

mod episode;
mod h5;
mod layout;
mod worker;

use std::panic::catch_unwind;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use roboqc_model::{Episode, EpisodeEntry, EpisodeReadError, FormatInfo, ReadOptions};

use crate::episode::{Context, Plan};
pub use crate::layout::Layout;
use crate::worker::Pool;
pub use crate::worker::{
    DEFAULT_BUDGET, WORKER_ARG, Workers, configured_workers, init_from_args, run_worker,
    set_worker_command, set_workers,
};

/// Whether the build linked HDF5 from Debian's static `libhdf5.a` (see `build.rs`: it spares
/// every start the ~6 ms of loading the shared library's 38 dependencies). Tests use it to
/// check that the binary really does not need `libhdf5` then.
pub const LINKED_STATICALLY: bool = cfg!(hdf5_linked_statically);

/// File name endings this reader accepts.
const EXTENSIONS: [&str; 3] = ["hdf5", "h5", "he5"];

/// Why a dataset could not be opened at all.
#[derive(Debug, thiserror::Error)]
pub enum Hdf5Error {
    /// The path does not exist or cannot be listed.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The underlying error.
        source: std::io::Error,
        /// The path.
        path: PathBuf,
    },
    /// A directory holds no HDF5 files (directly or up to four folders down).
    #[error(
        "no .hdf5/.h5/.he5 files in {path}\nhint: point roboqc at an HDF5 file or a folder holding them"
    )]
    NoFiles {
        /// The directory.
        path: PathBuf,
    },
    /// A single file that the HDF5 library cannot open.
    #[error(
        "cannot open HDF5 file: {message}: {path}\nhint: the file may be truncated, corrupt or not HDF5"
    )]
    Open {
        /// What the library said.
        message: String,
        /// The file.
        path: PathBuf,
    },
}

/// An HDF5 dataset: one file or a directory of files, listed up front, read one episode at a
/// time. `Send + Sync`: episodes may be read from several threads (in-process, `hdf5-metno`
/// serialises the library calls itself; with workers, each thread's episode goes to its own
/// process). Clones share the worker processes; the last one dropped ends them.
#[derive(Debug, Clone)]
pub struct Hdf5Dataset {
    root: PathBuf,
    name: String,
    options: ReadOptions,
    entries: Vec<EpisodeEntry>,
    plans: Vec<Plan>,
    pool: Option<Arc<Pool>>,
}

impl Hdf5Dataset {
    /// Whether `path` is a file ending `.hdf5`/`.h5`/`.he5` or a directory holding such files
    /// (directly or up to four folders down). Only names are looked at.
    pub fn looks_like(path: &Path) -> bool {
        if path.is_file() {
            return has_hdf5_extension(path);
        }
        path.is_dir() && list_files(path).is_ok_and(|files| !files.is_empty())
    }

    /// Lists the episodes of a file or directory. A file of a directory that cannot be opened
    /// becomes one entry whose [`Hdf5Dataset::read_episode`] returns the error. Reads through
    /// worker processes when a worker command is configured ([`configured_workers`]).
    pub fn open(path: &Path, options: &ReadOptions) -> Result<Self, Hdf5Error> {
        Self::open_with(path, options, configured_workers())
    }

    /// [`Hdf5Dataset::open`] with explicit workers (`None`: in-process). Paths that are not
    /// UTF-8 are read in-process: the requests to a worker carry paths as text.
    pub fn open_with(
        path: &Path,
        options: &ReadOptions,
        workers: Option<Workers>,
    ) -> Result<Self, Hdf5Error> {
        let pool = workers
            .filter(|_| path.to_str().is_some())
            .map(|workers| Arc::new(Pool::new(workers)));
        let is_dir = std::fs::metadata(path)
            .map_err(|source| Hdf5Error::Io {
                source,
                path: path.to_path_buf(),
            })?
            .is_dir();
        let files = if is_dir {
            let files = list_files(path).map_err(|source| Hdf5Error::Io {
                source,
                path: path.to_path_buf(),
            })?;
            if files.is_empty() {
                return Err(Hdf5Error::NoFiles {
                    path: path.to_path_buf(),
                });
            }
            files
        } else {
            vec![path.to_path_buf()]
        };
        let name = if is_dir {
            path.file_name()
        } else {
            path.file_stem()
        }
        .map_or_else(
            || path.display().to_string(),
            |name| name.to_string_lossy().into_owned(),
        );
        let mut plans = Vec::new();
        for file in &files {
            let label = if is_dir {
                file.strip_prefix(path)
                    .unwrap_or(file)
                    .to_string_lossy()
                    .into_owned()
            } else {
                String::new()
            };
            let listed = pool
                .as_deref()
                .and_then(|pool| worker::list_file(pool, file, &label))
                .unwrap_or_else(|| list_file(file, &label));
            match listed {
                Ok(mut listed) => plans.append(&mut listed),
                // A file that cannot be listed is a finding for its one episode, alone or in
                // a folder: a corrupt recording is data about the dataset, not "roboqc could
                // not run".
                Err(message) => plans.push(Plan {
                    file: file.clone(),
                    layout: Err(message),
                    demo: None,
                    id: label,
                    masks: Vec::new(),
                    declared_length: None,
                }),
            }
        }
        let entries = plans
            .iter()
            .enumerate()
            .map(|(index, plan)| EpisodeEntry {
                index: index as u64,
                id: plan.id.clone(),
                task: None,
                declared_length: plan.declared_length,
                file: plan.file.clone(),
            })
            .collect();
        Ok(Self {
            root: path.to_path_buf(),
            name,
            options: options.clone(),
            entries,
            plans,
            pool,
        })
    }

    /// Whether episodes are read in worker processes.
    pub fn uses_workers(&self) -> bool {
        self.pool.is_some()
    }

    /// `hdf5` and the layout: `robomimic`, `robosuite`, `aloha`, `generic`, or `mixed` when
    /// the files of a directory differ (files that cannot be opened do not count).
    pub fn format(&self) -> FormatInfo {
        let mut layouts: Vec<Layout> = self
            .plans
            .iter()
            .filter_map(|plan| plan.layout.as_ref().ok().copied())
            .collect();
        layouts.sort();
        layouts.dedup();
        let version = match layouts.as_slice() {
            [one] => one.as_str(),
            [] => Layout::Generic.as_str(),
            _ => "mixed",
        };
        FormatInfo {
            format: "hdf5".to_owned(),
            version: version.to_owned(),
        }
    }

    /// The episodes, in file order and then `demo_N` order.
    pub fn entries(&self) -> &[EpisodeEntry] {
        &self.entries
    }

    /// Reads one episode. Never panics: a failure inside the HDF5 binding is reported as an
    /// error for this episode; with workers, so are a crash of the library and a read that
    /// outlives the budget ([`Workers::budget`]).
    pub fn read_episode(&self, entry: &EpisodeEntry) -> Result<Episode, EpisodeReadError> {
        let plan = usize::try_from(entry.index)
            .ok()
            .and_then(|index| self.plans.get(index))
            .filter(|plan| plan.id == entry.id)
            .ok_or_else(|| EpisodeReadError {
                path: entry.file.clone(),
                stream: None,
                message: format!(
                    "episode `{}` (index {}) is not an entry of {}",
                    entry.id,
                    entry.index,
                    self.root.display()
                ),
                hint: "this is a bug in roboqc: entries must come from the same dataset".to_owned(),
            })?;
        let ctx = Context {
            dataset: &self.name,
            options: &self.options,
        };
        self.pool
            .as_deref()
            .and_then(|pool| worker::read_episode(pool, plan, entry.index, &ctx))
            .unwrap_or_else(|| worker::read_in_process(plan, entry.index, &ctx))
    }
}

fn has_hdf5_extension(path: &Path) -> bool {
    path.extension()
        .and_then(|ext| ext.to_str())
        .is_some_and(|ext| EXTENSIONS.iter().any(|e| ext.eq_ignore_ascii_case(e)))
}

/// HDF5 files in `dir` and its subfolders (up to [`MAX_DEPTH`] levels), sorted by path.
fn list_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    collect_files(dir, MAX_DEPTH, &mut files)?;
    files.sort();
    Ok(files)
}

/// How deep below the dataset folder HDF5 files are looked for: recorders nest them by task and
/// robot (`lift/panda/demo.hdf5`), but an unbounded walk of a home folder helps nobody.
const MAX_DEPTH: usize = 4;

fn collect_files(dir: &Path, depth: usize, files: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_dir() {
            if depth > 0 {
                // An unreadable subfolder is skipped, not fatal: the rest is still a dataset.
                let _ = collect_files(&path, depth - 1, files);
            }
        } else if path.is_file() && has_hdf5_extension(&path) {
            files.push(path);
        }
    }
    Ok(())
}

/// Lists the episodes of one file. `label` is the file's name inside a directory dataset
/// (empty for a single file), used to make ids unique (`file.hdf5:demo_3`).
fn list_file(path: &Path, label: &str) -> Result<Vec<Plan>, String> {
    catch_unwind(|| list_file_unguarded(path, label))
        .unwrap_or_else(|_| Err("the HDF5 reader panicked while listing the file".to_owned()))
}

fn list_file_unguarded(path: &Path, label: &str) -> Result<Vec<Plan>, String> {
    let file = catch_unwind(|| hdf5::File::open(path))
        .map_err(|_| "the HDF5 library panicked while opening the file".to_owned())?
        .map_err(|error| error.to_string())?;
    let root = file.group("/").map_err(|error| error.to_string())?;
    let mut names = Vec::new();
    let (datasets, groups) = h5::members(&root);
    names.extend(datasets);
    let mut demos = Vec::new();
    for group_name in groups {
        if let Ok(group) = root.group(&group_name) {
            let (inner_datasets, inner_groups) = h5::members(&group);
            for child in inner_datasets.iter().chain(&inner_groups) {
                names.push(format!("{group_name}/{child}"));
            }
            if group_name == "data" {
                for demo in inner_groups
                    .iter()
                    .filter(|name| layout::is_demo_name(name))
                {
                    if let Ok(demo_group) = group.group(demo) {
                        let (a, b) = h5::members(&demo_group);
                        names.extend(a.iter().chain(&b).map(|c| format!("data/{demo}/{c}")));
                    }
                    demos.push(demo.clone());
                }
            }
        }
        names.push(group_name);
    }
    let layout = layout::detect_layout(&names);
    let file_id = path
        .file_name()
        .map(|name| name.to_string_lossy().into_owned())
        .unwrap_or_default();
    if !layout.has_demos() {
        let id = if label.is_empty() {
            file_id
        } else {
            label.to_owned()
        };
        return Ok(vec![Plan {
            file: path.to_path_buf(),
            layout: Ok(layout),
            demo: None,
            id,
            masks: Vec::new(),
            declared_length: declared_length(&root, layout),
        }]);
    }
    demos.sort_by_key(|name| (layout::demo_number(name), name.clone()));
    let mut masks = if layout == Layout::Robomimic {
        episode::mask_index(&file)
    } else {
        std::collections::BTreeMap::new()
    };
    let data = file.group("data").ok();
    Ok(demos
        .into_iter()
        .map(|demo| Plan {
            file: path.to_path_buf(),
            layout: Ok(layout),
            id: if label.is_empty() {
                demo.clone()
            } else {
                format!("{label}:{demo}")
            },
            masks: masks.remove(&demo).unwrap_or_default(),
            declared_length: data
                .as_ref()
                .and_then(|data| data.group(&demo).ok())
                .and_then(|group| declared_length(&group, layout)),
            demo: Some(format!("data/{demo}")),
        })
        .collect())
}

/// The declared length of an episode (its group) without reading bulk data: `num_samples`,
/// else the first dimension of the main dataset.
fn declared_length(group: &hdf5::Group, layout: Layout) -> Option<u64> {
    if let Some(samples) = h5::attr_text(group, "num_samples").and_then(|t| t.parse().ok()) {
        return Some(samples);
    }
    let main = match layout {
        Layout::Robomimic | Layout::Robosuite => "actions",
        Layout::Aloha => "action",
        Layout::Generic => {
            // Shapes only: the most common first dimension is the episode's step count.
            let lengths: Vec<usize> = h5::datasets_recursive(group, &[])
                .iter()
                .filter_map(|path| h5::dataset(group, path))
                .filter_map(|ds| h5::shape(&ds).first().copied())
                .collect();
            return layout::most_common_length(&lengths).map(|n| n as u64);
        }
    };
    h5::dataset(group, main).and_then(|ds| h5::shape(&ds).first().map(|&n| n as u64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recognises_extensions() {
        assert!(has_hdf5_extension(Path::new("a/demo.hdf5")));
        assert!(has_hdf5_extension(Path::new("x.H5")));
        assert!(has_hdf5_extension(Path::new("x.he5")));
        assert!(!has_hdf5_extension(Path::new("x.hdf")));
        assert!(!has_hdf5_extension(Path::new("hdf5")));
    }

    #[test]
    fn dataset_is_send_and_sync() {
        fn assert_send_sync<T: Send + Sync>() {}
        assert_send_sync::<Hdf5Dataset>();
    }
}
