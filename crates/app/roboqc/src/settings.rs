//! Finding and resolving the quality spec, the same way for every command.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use roboqc_checks::{Settings, Spec};

use crate::cli::SpecArgs;
use crate::env;

/// The spec file to use: `--spec`, `$ROBOQC_SPEC`, `roboqc.toml` in the dataset folder (or beside
/// a dataset file), `roboqc.toml` in the current folder, or none (built-in defaults).
pub fn find_spec(args: &SpecArgs, dataset: Option<&Path>) -> Option<PathBuf> {
    if let Some(path) = &args.spec {
        return Some(path.clone());
    }
    if let Some(path) = std::env::var_os(env::ROBOQC_SPEC).filter(|v| !v.is_empty()) {
        return Some(PathBuf::from(path));
    }
    let dataset_dir = dataset.map(|path| {
        if path.is_dir() {
            path.to_path_buf()
        } else {
            path.parent().map(Path::to_path_buf).unwrap_or_default()
        }
    });
    dataset_dir
        .into_iter()
        .chain(std::iter::once(PathBuf::from(".")))
        .map(|dir| dir.join("roboqc.toml"))
        .find(|candidate| candidate.is_file())
}

/// Loads and resolves the spec for a dataset.
pub fn load(args: &SpecArgs, dataset: Option<&Path>) -> Result<Settings> {
    let Some(path) = find_spec(args, dataset) else {
        if let Some(urdf) = &args.urdf {
            return Settings::resolve(Spec::default(), Path::new("."), Some(urdf), None)
                .context("cannot use the URDF given with --urdf");
        }
        return Ok(Settings::defaults());
    };
    let spec = Spec::load(&path)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Ok(Settings::resolve(
        spec,
        &base,
        args.urdf.as_deref(),
        Some(path),
    )?)
}
