//! An output folder whose files are written atomically: to a temporary file in the same folder,
//! flushed and synced, then renamed over the target.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("--out {path}: cannot create the folder: {source}")]
    Create { path: PathBuf, source: std::io::Error },
    #[error("--out {path}: the folder is not writable: {source}")]
    NotWritable { path: PathBuf, source: std::io::Error },
    #[error("writing {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("encoding {path}: {source}")]
    Json { path: PathBuf, source: serde_json::Error },
}

/// A folder for results.
#[derive(Debug, Clone)]
pub struct OutputDir {
    root: PathBuf,
}

impl OutputDir {
    /// Creates the folder (and parents) and checks that files can be written in it, before any
    /// work is done.
    pub fn create(root: impl AsRef<Path>) -> Result<Self, OutputError> {
        let root = root.as_ref().to_path_buf();
        fs::create_dir_all(&root).map_err(|source| OutputError::Create { path: root.clone(), source })?;
        let probe = root.join(format!(".uee-write-probe-{}", std::process::id()));
        fs::write(&probe, b"").map_err(|source| OutputError::NotWritable { path: root.clone(), source })?;
        let _ = fs::remove_file(&probe);
        Ok(Self { root })
    }

    pub fn path(&self) -> &Path {
        &self.root
    }

    /// Writes `bytes` to `relative` (sub-folders are created) atomically.
    pub fn write(&self, relative: &str, bytes: &[u8]) -> Result<PathBuf, OutputError> {
        let target = self.root.join(relative);
        let io = |source| OutputError::Write { path: target.clone(), source };
        if let Some(parent) = target.parent() {
            fs::create_dir_all(parent).map_err(io)?;
        }
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let tmp = target.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
        let result = (|| {
            let mut f = fs::File::create(&tmp)?;
            f.write_all(bytes)?;
            f.sync_all()?;
            fs::rename(&tmp, &target)
        })();
        if let Err(e) = result {
            let _ = fs::remove_file(&tmp);
            return Err(io(e));
        }
        Ok(target)
    }

    /// Writes a JSON value, pretty-printed.
    pub fn write_json(&self, relative: &str, value: &serde_json::Value) -> Result<PathBuf, OutputError> {
        let mut text = serde_json::to_string_pretty(value)
            .map_err(|source| OutputError::Json { path: self.root.join(relative), source })?;
        text.push('\n');
        self.write(relative, text.as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_atomically_and_leaves_no_temporary_files() {
        let dir = std::env::temp_dir().join(format!("uee-output-test-{}", std::process::id()));
        let out = OutputDir::create(&dir).unwrap();
        out.write("a/b.txt", b"one").unwrap();
        out.write("a/b.txt", b"two").unwrap();
        assert_eq!(fs::read_to_string(dir.join("a/b.txt")).unwrap(), "two");
        let names: Vec<_> = fs::read_dir(dir.join("a")).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names.len(), 1);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_unwritable_folder_is_reported_before_work() {
        let file = std::env::temp_dir().join(format!("uee-output-file-{}", std::process::id()));
        fs::write(&file, b"x").unwrap();
        let err = OutputDir::create(file.join("sub")).unwrap_err().to_string();
        assert!(err.starts_with("--out "), "{err}");
        fs::remove_file(&file).unwrap();
    }
}
