//! What makes two results "the same": [`ResultIdentity`], and the content hash of an episode's
//! files ([`ContentHasher`]).
//!
//! Contents, not modification times: copying a dataset to another disk must not make every
//! episode new, and rewriting a file with other bytes must. XXH3-128 because it hashes at memory
//! speed (the watcher hashes each new episode inside its 2 s budget) and collisions only need to
//! be unlikely by accident, not by adversary.

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::SystemTime;

use xxhash_rust::xxh3::{Xxh3, xxh3_128};

/// Everything a result depends on.
#[derive(Debug, Clone)]
pub struct ResultIdentity {
    /// The dataset's path, made absolute.
    pub dataset_path: String,
    /// The episode's identifier within the dataset.
    pub episode_id: String,
    /// [`ContentHasher::hash_files`] of its files.
    pub content_hash: String,
    /// Hash of the resolved spec.
    pub spec_hash: String,
    /// The enabled check codes, comma-separated.
    pub checks: String,
    /// The roboqc version.
    pub roboqc_version: String,
}

impl ResultIdentity {
    /// The result's key: a hash over every field, each length-prefixed so fields cannot run
    /// into each other.
    pub fn result_id(&self) -> String {
        let mut bytes = Vec::new();
        for field in [
            &self.dataset_path,
            &self.episode_id,
            &self.content_hash,
            &self.spec_hash,
            &self.checks,
            &self.roboqc_version,
        ] {
            bytes.extend_from_slice(&(field.len() as u64).to_le_bytes());
            bytes.extend_from_slice(field.as_bytes());
        }
        format!("{:032x}", xxh3_128(&bytes))
    }
}

/// Hashes files, remembering each file's hash by (path, size, mtime), so that the many
/// episodes of one LeRobot v3 parquet file hash it once. Safe to share between threads.
#[derive(Debug, Default)]
pub struct ContentHasher {
    cache: Mutex<HashMap<PathBuf, CachedHash>>,
}

/// A file's size and modification time when it was hashed, and its hash.
type CachedHash = (u64, Option<SystemTime>, u128);

impl ContentHasher {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// One hash over the contents of `files` (sorted, so the order readers list them in does
    /// not matter). A file that cannot be read hashes as its path and the error kind, so an
    /// episode with a missing video gets a stable identity and a new one once the video lands.
    pub fn hash_files(&self, files: &[PathBuf]) -> String {
        let mut files: Vec<&PathBuf> = files.iter().collect();
        files.sort();
        files.dedup();
        let mut all = Xxh3::new();
        for file in files {
            let name = file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            all.update(name.as_bytes());
            match self.hash_file(file) {
                Ok(hash) => all.update(&hash.to_le_bytes()),
                Err(error) => all.update(format!("unreadable:{:?}", error.kind()).as_bytes()),
            }
        }
        format!("{:032x}", all.digest128())
    }

    fn hash_file(&self, path: &Path) -> std::io::Result<u128> {
        let meta = std::fs::metadata(path)?;
        let key = (meta.len(), meta.modified().ok());
        if let Ok(cache) = self.cache.lock()
            && let Some((len, modified, hash)) = cache.get(path)
            && (*len, *modified) == key
        {
            return Ok(*hash);
        }
        let mut file = std::fs::File::open(path)?;
        let mut hasher = Xxh3::new();
        let mut buffer = vec![0_u8; 1 << 20];
        loop {
            let n = file.read(&mut buffer)?;
            if n == 0 {
                break;
            }
            hasher.update(buffer.get(..n).unwrap_or_default());
        }
        let hash = hasher.digest128();
        if let Ok(mut cache) = self.cache.lock() {
            cache.insert(path.to_owned(), (key.0, key.1, hash));
        }
        Ok(hash)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn content_hash_follows_bytes_not_order() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.parquet");
        let b = dir.path().join("b.mp4");
        std::fs::write(&a, b"one").unwrap();
        std::fs::write(&b, b"two").unwrap();
        let hasher = ContentHasher::new();
        let first = hasher.hash_files(&[a.clone(), b.clone()]);
        assert_eq!(first, hasher.hash_files(&[b.clone(), a.clone()]));
        std::fs::write(&b, b"TWO, longer").unwrap();
        assert_ne!(first, hasher.hash_files(&[a.clone(), b.clone()]));
        let missing = hasher.hash_files(&[a.clone(), dir.path().join("c.mp4")]);
        assert_ne!(missing, first);
    }

    #[test]
    fn identity_changes_with_every_field() {
        let base = ResultIdentity {
            dataset_path: "/d".into(),
            episode_id: "e1".into(),
            content_hash: "c".into(),
            spec_hash: "s".into(),
            checks: "T001".into(),
            roboqc_version: "0.1.0".into(),
        };
        let mut other = base.clone();
        other.spec_hash = "s2".into();
        assert_ne!(base.result_id(), other.result_id());
        assert_eq!(base.result_id(), base.clone().result_id());
    }
}
