//! The files a job reads: text with located errors, and the files named or found in folders,
//! discovered once for every front end.

use std::path::{Path, PathBuf};

use crate::{Error, Result};

/// A text file given by the user; an error names the file and, for bytes that are not UTF-8,
/// the line.
pub fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::usage(format!("{}: {e}", path.display())))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        Error::usage(format!("{}:{line}: not UTF-8 text (byte 0x{:02X} at offset {at})", path.display(), bytes[at]))
    })
}

/// Which files of a folder an input takes, and how to say that none was there.
pub struct Discovery {
    /// Whether a file (by its name) belongs to the input.
    pub takes: fn(&str) -> bool,
    /// Files of a folder it leaves out although `takes` would take them: the program's own
    /// outputs (`fit.json`), named in a note.
    pub own: &'static [&'static str],
    /// What the folder lacked, e.g. "no shard-*.json files in this folder".
    pub none_found: &'static str,
}

/// The files an input names, and what was left out of its folders (each said in a note).
#[derive(Debug, Default)]
pub struct Discovered {
    pub files: Vec<PathBuf>,
    pub notes: Vec<String>,
}

/// The files named, each folder expanded to its files that `discovery` takes, in name order;
/// subfolders are not read, and the notes say so.
pub fn discover(inputs: &[PathBuf], discovery: &Discovery) -> Result<Discovered> {
    let mut out = Discovered::default();
    for input in inputs {
        if input.is_dir() {
            let entries = std::fs::read_dir(input)
                .map_err(|e| Error::usage(format!("{}: cannot list the folder: {e}", input.display())))?;
            let mut found = Vec::new();
            let mut notes = Vec::new();
            let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
            paths.sort();
            for p in paths {
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
                if p.is_dir() {
                    notes.push(format!("{}: a subfolder, not read (give it as an input to read it)", p.display()));
                } else if p.is_file() && discovery.takes(name) {
                    if discovery.own.contains(&name) {
                        notes.push(format!(
                            "{}: the program's own output, not read (give it by name to read it)",
                            p.display()
                        ));
                    } else {
                        found.push(p);
                    }
                }
            }
            if found.is_empty() {
                return Err(Error::usage(format!("{}: {}", input.display(), discovery.none_found)));
            }
            out.files.extend(found);
            out.notes.extend(notes);
        } else if !input.exists() {
            return Err(Error::NotFound(format!("{}: no such file or folder", input.display())));
        } else {
            out.files.push(input.clone());
        }
    }
    Ok(out)
}

impl Discovery {
    fn takes(&self, name: &str) -> bool {
        (self.takes)(name)
    }
}

/// The kinds of recorded-session files `uee fit` reads, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SessionFileKind {
    Csv,
    JsonLines,
    /// A session's XDF recording (its log stream; see [`crate::recording`]).
    Xdf,
}

impl SessionFileKind {
    /// The kind of a file by its extension (`.csv`; `.jsonl`, `.ndjson`, `.json`, `.log`; `.xdf`).
    pub fn of(path: &Path) -> Option<Self> {
        match path.extension()?.to_str()? {
            "csv" => Some(Self::Csv),
            "jsonl" | "ndjson" | "json" | "log" => Some(Self::JsonLines),
            "xdf" => Some(Self::Xdf),
            _ => None,
        }
    }
}

/// Recorded-session files in folders: `.csv`, `.jsonl`, `.ndjson`, `.json`, `.log`, `.xdf`.
pub const SESSION_FILES: Discovery = Discovery {
    takes: |name| SessionFileKind::of(Path::new(name)).is_some(),
    own: &["fit.json"],
    none_found: "no .csv, .jsonl, .ndjson, .json, .log or .xdf files in it",
};

/// Shard files in folders: `shard-*.json`.
pub const SHARD_FILES: Discovery = Discovery {
    takes: |name| name.starts_with("shard-") && name.ends_with(".json"),
    own: &[],
    none_found: "no shard-*.json files in this folder",
};
