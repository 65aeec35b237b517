//! Hugging Face dataset ids (`lerobot/pusht`) as `check`'s path: resolved to a copy already in
//! the local cache, never downloaded. LeRobot keeps its datasets under `HF_LEROBOT_HOME`
//! (default `$HF_HOME/lerobot`, `~/.cache/huggingface/lerobot`) as `ORG/NAME/`;
//! `huggingface_hub` keeps snapshots under `HF_HUB_CACHE` (default `$HF_HOME/hub`) as
//! `datasets--ORG--NAME/snapshots/<revision>/`, the revision `refs/main` names first.
//!
//! An existing path always wins: a folder called `lerobot/pusht` beside you is that folder.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

/// `path` itself when it exists or is not a repo id; else the cached copy of the dataset.
pub fn resolve(path: &Path) -> Result<PathBuf> {
    if path.exists() {
        return Ok(path.to_owned());
    }
    let Some((org, name)) = repo_id(path) else {
        return Ok(path.to_owned());
    };
    let places = candidates(org, name);
    if let Some(found) = places.iter().find(|place| place.is_dir()) {
        eprintln!(
            "{}: the Hugging Face dataset in the local cache, {}",
            path.display(),
            found.display()
        );
        return Ok(found.clone());
    }
    let looked: Vec<String> = places.iter().map(|p| p.display().to_string()).collect();
    bail!(
        "`{org}/{name}` is neither a path nor a Hugging Face dataset in the local cache (looked in {})\nhint: download it first (`huggingface-cli download --repo-type dataset {org}/{name}`, or load it once with LeRobot), set HF_LEROBOT_HOME or HF_HUB_CACHE to where it is, or give the dataset's folder",
        looked.join(", ")
    );
}

/// `ORG/NAME` when the path is one, as the Hub spells ids.
fn repo_id(path: &Path) -> Option<(&str, &str)> {
    let text = path.to_str()?;
    let (org, name) = text.split_once('/')?;
    let valid = |part: &str| {
        !part.is_empty()
            && !part.starts_with('.')
            && part
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
    };
    (valid(org) && valid(name)).then_some((org, name))
}

/// Where a cached copy may be, in the order they are tried.
fn candidates(org: &str, name: &str) -> Vec<PathBuf> {
    let env = |key: &str| {
        std::env::var_os(key)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    let hf_home = env("HF_HOME").or_else(|| {
        env("XDG_CACHE_HOME")
            .or_else(|| env("HOME").map(|home| home.join(".cache")))
            .map(|cache| cache.join("huggingface"))
    });
    let lerobot = env("HF_LEROBOT_HOME").or_else(|| hf_home.as_ref().map(|h| h.join("lerobot")));
    let hub = env("HF_HUB_CACHE").or_else(|| hf_home.as_ref().map(|h| h.join("hub")));
    let mut places = Vec::new();
    if let Some(lerobot) = lerobot {
        places.push(lerobot.join(org).join(name));
    }
    if let Some(hub) = hub {
        let repo = hub.join(format!("datasets--{org}--{name}"));
        places.push(snapshot(&repo).unwrap_or_else(|| repo.join("snapshots")));
    }
    places
}

/// The snapshot `refs/main` names, else the most recently written one.
fn snapshot(repo: &Path) -> Option<PathBuf> {
    let snapshots = repo.join("snapshots");
    if let Ok(revision) = std::fs::read_to_string(repo.join("refs").join("main")) {
        let named = snapshots.join(revision.trim());
        if named.is_dir() {
            return Some(named);
        }
    }
    std::fs::read_dir(&snapshots)
        .ok()?
        .filter_map(Result::ok)
        .filter(|entry| entry.path().is_dir())
        .max_by_key(|entry| entry.metadata().and_then(|m| m.modified()).ok())
        .map(|entry| entry.path())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repo_ids_are_org_slash_name() {
        assert_eq!(
            repo_id(Path::new("lerobot/pusht")),
            Some(("lerobot", "pusht"))
        );
        assert_eq!(repo_id(Path::new("./pusht")), None);
        assert_eq!(repo_id(Path::new("a/b/c")), None);
        assert_eq!(repo_id(Path::new("/abs")), None);
    }
}
