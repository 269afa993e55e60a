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
    /// Whether the folder holds one result set: committing replaces the files of the set
    /// committed before (named in its manifest), leaving files that are not uee's alone.
    set: bool,
}

/// The manifest of a folder's result set: the files of the last set committed, one per line.
pub const SET_MANIFEST: &str = ".uee-result-set";

/// This host's name, so that staging folders on a shared file system are told apart.
fn host() -> String {
    let name = fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    let name: String = name.trim().chars().filter(|c| c.is_ascii_alphanumeric() || *c == '-').collect();
    if name.is_empty() {
        "host".into()
    } else {
        name
    }
}

/// A relative path that stays inside the folder: no absolute path, no `..`, nothing empty.
fn inside(relative: &str) -> bool {
    !relative.is_empty() && Path::new(relative).components().all(|c| matches!(c, std::path::Component::Normal(_)))
}

/// Removes staging folders of this host's runs that are no longer running (another host's, on
/// a shared file system, are that host's to remove).
fn remove_stale_staging(root: &Path) {
    let Ok(entries) = fs::read_dir(root) else { return };
    let ours = format!("{STAGING_PREFIX}{}-", host());
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if let Some(pid) = name.strip_prefix(&ours).and_then(|p| p.parse::<u32>().ok()) {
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
        let staging = root.join(format!("{STAGING_PREFIX}{}-{}", host(), std::process::id()));
        let dir = Self { root, staging, made_root, files: Vec::new(), committed: false, set: false };
        let _ = fs::remove_dir_all(&dir.staging);
        let probe = dir.staging.join(".probe");
        fs::create_dir_all(&dir.staging)
            .and_then(|()| fs::write(&probe, b""))
            .and_then(|()| fs::remove_file(&probe))
            .map_err(|why| OutputError::NotWritable { path: dir.root.clone(), why })?;
        Ok(dir)
    }

    /// [`OutputDir::create`] for a folder that holds one result set (a run's, a reproduction's,
    /// a merge's, a fit's): its commit also removes the files of the set committed there before
    /// that this set does not write (an old `sweep.json`, old figures), so that the folder never
    /// holds two experiments; files that no set of uee wrote stay.
    pub fn create_set(root: impl AsRef<Path>) -> Result<Self, OutputError> {
        let mut dir = Self::create(root)?;
        dir.set = true;
        Ok(dir)
    }

    pub fn path(&self) -> &Path {
        &self.root
    }

    /// Writes `bytes` to `relative` (sub-folders are created) in the staging folder; the path
    /// returned is where the file appears on [`OutputDir::commit`].
    pub fn write(&mut self, relative: &str, bytes: &[u8]) -> Result<PathBuf, OutputError> {
        let target = self.root.join(relative);
        if !inside(relative) || relative == SET_MANIFEST {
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
        if self.set {
            self.replace_set()?;
        }
        if let Ok(dir) = fs::File::open(&self.root) {
            let _ = dir.sync_all();
        }
        self.committed = true;
        let _ = fs::remove_dir_all(&self.staging);
        Ok(placed)
    }
}

impl OutputDir {
    /// Removes the files of the previous set that this one did not write (and the folders that
    /// leaves empty), then records this set's files in the manifest.
    fn replace_set(&self) -> Result<(), OutputError> {
        let manifest = self.root.join(SET_MANIFEST);
        let old = fs::read_to_string(&manifest).unwrap_or_default();
        for relative in old.lines().filter(|l| inside(l) && !self.files.iter().any(|f| f == l)) {
            let path = self.root.join(relative);
            if fs::symlink_metadata(&path).is_ok_and(|m| m.is_file()) {
                let _ = fs::remove_file(&path);
                let mut parent = path.parent();
                while let Some(p) = parent.filter(|p| *p != self.root) {
                    if fs::remove_dir(p).is_err() {
                        break;
                    }
                    parent = p.parent();
                }
            }
        }
        let text: String = self.files.iter().map(|f| format!("{f}\n")).collect();
        let staged = self.staging.join(SET_MANIFEST);
        let io = |why| OutputError::Write { path: manifest.clone(), why };
        fs::write(&staged, text).map_err(io)?;
        fs::rename(&staged, &manifest).map_err(io)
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
    fn a_result_set_replaces_the_last_one_and_leaves_other_files_alone() {
        let dir = std::env::temp_dir().join(format!("uee-output-set-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let mut first = OutputDir::create_set(&dir).unwrap();
        first.write("sweep.json", b"a sweep").unwrap();
        first.write("figures/old.svg", b"<svg/>").unwrap();
        first.write("results.json", b"first").unwrap();
        first.commit().unwrap();
        fs::write(dir.join("notes.txt"), b"the experimenter's").unwrap();
        let mut second = OutputDir::create_set(&dir).unwrap();
        second.write("results.json", b"second").unwrap();
        assert!(second.write(SET_MANIFEST, b"x").is_err(), "the manifest is the folder's own");
        second.commit().unwrap();
        assert!(!dir.join("sweep.json").exists() && !dir.join("figures").exists());
        assert_eq!(fs::read_to_string(dir.join("results.json")).unwrap(), "second");
        assert_eq!(fs::read_to_string(dir.join("notes.txt")).unwrap(), "the experimenter's");
        assert_eq!(fs::read_to_string(dir.join(SET_MANIFEST)).unwrap(), "results.json\n");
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
        let stale = format!(".uee-partial-{}-4000000000", host());
        fs::create_dir_all(dir.join(&stale).join("figures")).unwrap();
        // Another node's staging on a shared file system is not this host's to remove.
        fs::create_dir_all(dir.join(".uee-partial-othernode-4000000000")).unwrap();
        let third = OutputDir::create(&dir).unwrap();
        assert!(!dir.join(&stale).exists());
        assert!(dir.join(".uee-partial-othernode-4000000000").exists());
        fs::remove_dir_all(dir.join(".uee-partial-othernode-4000000000")).unwrap();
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
