//! An output folder whose files appear as one set: every file of a run is written into a
//! private staging folder inside the target (`.uee-partial-PID`), flushed and synced, and only
//! [`OutputDir::commit`] moves them into place, each by an atomic rename. A run that fails, or is
//! dropped before committing, leaves the target as it was; the staging folder of a run that was
//! killed is removed by the next run in the same folder.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    // The causes are part of the message (not `source`s), so that a report of the error chain
    // does not say them twice.
    #[error("output folder {path}: cannot create it: {why}")]
    Create { path: PathBuf, why: std::io::Error },
    #[error("output folder {path}: not writable: {why}")]
    NotWritable { path: PathBuf, why: std::io::Error },
    #[error("writing {path}: {why}")]
    Write { path: PathBuf, why: std::io::Error },
    #[error("encoding {path}: {why}")]
    Json { path: PathBuf, why: serde_json::Error },
}

const STAGING_PREFIX: &str = ".uee-partial-";

/// A folder for results, written as one set.
#[derive(Debug)]
pub struct OutputDir {
    root: PathBuf,
    staging: PathBuf,
    /// Whether `create` made the root (removed again, if still empty, when nothing is committed).
    made_root: bool,
    /// Files written so far, relative to the root, in order.
    files: Vec<String>,
    committed: bool,
}

/// Removes staging folders of runs that are no longer running.
fn remove_stale_staging(root: &Path) {
    let Ok(entries) = fs::read_dir(root) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(pid) = name.strip_prefix(STAGING_PREFIX).and_then(|p| p.parse::<u32>().ok()) {
            if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
                let _ = fs::remove_dir_all(entry.path());
            }
        }
    }
}

impl OutputDir {
    /// Creates the folder (and parents) and its staging folder, checking that files can be
    /// written there, before any work is done.
    pub fn create(root: impl AsRef<Path>) -> Result<Self, OutputError> {
        let root = root.as_ref().to_path_buf();
        let made_root = !root.exists();
        fs::create_dir_all(&root).map_err(|why| OutputError::Create { path: root.clone(), why })?;
        remove_stale_staging(&root);
        let staging = root.join(format!("{STAGING_PREFIX}{}", std::process::id()));
        let dir = Self { root, staging, made_root, files: Vec::new(), committed: false };
        let _ = fs::remove_dir_all(&dir.staging);
        let probe = dir.staging.join(".probe");
        fs::create_dir_all(&dir.staging)
            .and_then(|()| fs::write(&probe, b""))
            .and_then(|()| fs::remove_file(&probe))
            .map_err(|why| OutputError::NotWritable { path: dir.root.clone(), why })?;
        Ok(dir)
    }

    pub fn path(&self) -> &Path {
        &self.root
    }

    /// Writes `bytes` to `relative` (sub-folders are created) in the staging folder; the path
    /// returned is where the file appears on [`OutputDir::commit`].
    pub fn write(&mut self, relative: &str, bytes: &[u8]) -> Result<PathBuf, OutputError> {
        let target = self.root.join(relative);
        // Only inside the folder: no absolute path, no `..`, nothing empty.
        let inside = !relative.is_empty()
            && Path::new(relative).components().all(|c| matches!(c, std::path::Component::Normal(_)));
        if !inside {
            let why = std::io::Error::new(std::io::ErrorKind::InvalidInput, "a file outside the output folder");
            return Err(OutputError::Write { path: target, why });
        }
        let staged = self.staging.join(relative);
        let result = (|| {
            if let Some(parent) = staged.parent() {
                fs::create_dir_all(parent)?;
            }
            let mut f = fs::File::create(&staged)?;
            f.write_all(bytes)?;
            f.sync_all()
        })();
        if let Err(why) = result {
            let _ = fs::remove_file(&staged);
            return Err(OutputError::Write { path: target, why });
        }
        if !self.files.iter().any(|f| f == relative) {
            self.files.push(relative.to_string());
        }
        Ok(target)
    }

    /// Writes a JSON value, pretty-printed.
    pub fn write_json<T: serde::Serialize + ?Sized>(
        &mut self,
        relative: &str,
        value: &T,
    ) -> Result<PathBuf, OutputError> {
        let mut text = serde_json::to_string_pretty(value)
            .map_err(|why| OutputError::Json { path: self.root.join(relative), why })?;
        text.push('\n');
        self.write(relative, text.as_bytes())
    }

    /// Moves every written file into place (each an atomic rename within the folder).
    pub fn commit(mut self) -> Result<Vec<PathBuf>, OutputError> {
        let mut placed = Vec::with_capacity(self.files.len());
        for relative in &self.files {
            let target = self.root.join(relative);
            let io = |why| OutputError::Write { path: target.clone(), why };
            if let Some(parent) = target.parent() {
                fs::create_dir_all(parent).map_err(io)?;
            }
            fs::rename(self.staging.join(relative), &target).map_err(io)?;
            placed.push(target);
        }
        if let Ok(dir) = fs::File::open(&self.root) {
            let _ = dir.sync_all();
        }
        self.committed = true;
        let _ = fs::remove_dir_all(&self.staging);
        Ok(placed)
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.staging);
        if !self.committed && self.made_root {
            let _ = fs::remove_dir(&self.root);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_atomically_and_leaves_no_temporary_files() {
        let dir = std::env::temp_dir().join(format!("uee-output-test-{}", std::process::id()));
        let mut out = OutputDir::create(&dir).unwrap();
        out.write("a/b.txt", b"one").unwrap();
        out.write("a/b.txt", b"two").unwrap();
        assert!(!dir.join("a/b.txt").exists(), "nothing appears before the commit");
        out.commit().unwrap();
        assert_eq!(fs::read_to_string(dir.join("a/b.txt")).unwrap(), "two");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 1, "no staging folder left");
        let names: Vec<_> = fs::read_dir(dir.join("a")).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_outside_the_folder_is_refused() {
        let dir = std::env::temp_dir().join(format!("uee-output-escape-{}", std::process::id()));
        let mut out = OutputDir::create(&dir).unwrap();
        for bad in ["../escaped.txt", "figures/../../escaped.txt", "/tmp/escaped.txt", ""] {
            let err = out.write(bad, b"x").unwrap_err().to_string();
            assert!(err.contains("outside the output folder"), "{bad}: {err}");
        }
        assert!(!dir.parent().unwrap().join("escaped.txt").exists());
        drop(out);
    }

    #[test]
    fn an_unwritable_folder_is_reported_before_work() {
        let file = std::env::temp_dir().join(format!("uee-output-file-{}", std::process::id()));
        fs::write(&file, b"x").unwrap();
        let err = OutputDir::create(file.join("sub")).unwrap_err().to_string();
        assert!(err.starts_with("output folder "), "{err}");
        fs::remove_file(&file).unwrap();
    }
}

#[cfg(test)]
mod set_tests {
    use super::*;

    #[test]
    fn a_run_that_fails_leaves_the_folder_as_it_was() {
        let dir = std::env::temp_dir().join(format!("uee-output-fail-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let mut first = OutputDir::create(&dir).unwrap();
        first.write("results.json", b"old results").unwrap();
        first.write("per_operator.json", b"old per operator").unwrap();
        first.commit().unwrap();
        let mut second = OutputDir::create(&dir).unwrap();
        second.write("results.json", b"new results").unwrap();
        drop(second); // e.g. the disk filled up writing per_operator.json
        assert_eq!(fs::read_to_string(dir.join("results.json")).unwrap(), "old results");
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 2);
        // A killed run's staging folder is removed by the next run.
        fs::create_dir_all(dir.join(".uee-partial-4000000000/figures")).unwrap();
        let third = OutputDir::create(&dir).unwrap();
        assert!(!dir.join(".uee-partial-4000000000").exists());
        drop(third);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_folder_made_for_a_run_that_fails_is_removed() {
        let dir = std::env::temp_dir().join(format!("uee-output-new-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let mut out = OutputDir::create(&dir).unwrap();
        out.write("x.json", b"{}").unwrap();
        drop(out);
        assert!(!dir.exists());
    }
}
