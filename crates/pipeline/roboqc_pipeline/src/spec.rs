//! Finding and resolving the quality spec, the same way for every command.

use std::path::{Path, PathBuf};

use roboqc_checks::{Settings, Spec};

use crate::PipelineError;
use crate::env;

/// Where the spec and the URDF come from on the command line.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SpecChoice {
    /// `--spec FILE`.
    pub spec: Option<PathBuf>,
    /// `--urdf FILE`: joint limits, over `[dataset] urdf`.
    pub urdf: Option<PathBuf>,
}

/// The spec file to use: `--spec`, `$ROBOQC_SPEC`, `roboqc.toml` in the dataset folder (or beside
/// a dataset file), `roboqc.toml` in the current folder, or none (built-in defaults).
pub fn find_spec(choice: &SpecChoice, dataset: Option<&Path>) -> Option<PathBuf> {
    if let Some(path) = &choice.spec {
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
pub fn load_settings(
    choice: &SpecChoice,
    dataset: Option<&Path>,
) -> Result<Settings, PipelineError> {
    let Some(path) = find_spec(choice, dataset) else {
        if let Some(urdf) = &choice.urdf {
            return Settings::resolve(Spec::default(), Path::new("."), Some(urdf), None)
                .map_err(PipelineError::Urdf);
        }
        return Ok(Settings::defaults());
    };
    let spec = Spec::load(&path)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Ok(Settings::resolve(
        spec,
        &base,
        choice.urdf.as_deref(),
        Some(path),
    )?)
}
