//! The live session, for `uee control` (stdin/stdout), `uee.LiveController` and every front end
//! to come (LSL, the dashboard): the controller from its configuration, the session log opened
//! and held, each line's record written before its decision is handed out, the closing summary,
//! and `replay`, which re-runs a log. See docs/live.md.
//!
//! A session log is held by its session: an advisory lock (`flock`) on the open file, taken
//! before the file is touched and held until the session's file is closed, so that a second
//! session (another `uee control --log --overwrite`, or another `uee.LiveController`) is
//! refused instead of truncating a log that is being written.

use std::fs::{File, OpenOptions, TryLockError};
use std::os::fd::AsFd;
use std::os::unix::fs::MetadataExt;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

use uee_embodiment::{verify_log, Ending, LiveSession, ReplayError, Summary, Verified};

use crate::config::{self, ConfigSource};
use crate::{Error, Result};

/// The session log to write.
#[derive(Clone, Debug)]
pub struct LogTarget {
    pub path: PathBuf,
    /// Replace an existing file (never one that a running session holds, nor this process's own
    /// input or output).
    pub overwrite: bool,
}

/// Opens a session: the controller of `config`, logging to `log` (its header written now).
pub fn open(config: &ConfigSource, log: Option<&LogTarget>) -> Result<LiveSession> {
    let controller = config::live_controller(config)?;
    if controller.takes_samples() && controller.config().calibration.is_none() {
        return Err(Error::usage(format!(
            "{}: calibration: a session of raw samples ([signals]) needs a [calibration] to bin the signals they give",
            config.origin()
        )));
    }
    let file = log.map(|l| open_log(&l.path, l.overwrite)).transpose()?;
    let log = file.zip(log.map(|l| l.path.as_path()));
    LiveSession::new(controller, log).map_err(|e| Error::failed(e.to_string()))
}

/// The (device, inode) of an open file.
fn identity(file: &impl AsFd) -> Option<(u64, u64)> {
    let file = File::from(file.as_fd().try_clone_to_owned().ok()?);
    file.metadata().ok().map(|m| (m.dev(), m.ino()))
}

/// Takes the log's lock, or says which session holds it.
fn hold(file: &File, shown: &str) -> Result<()> {
    match file.try_lock() {
        Ok(()) => Ok(()),
        Err(TryLockError::WouldBlock) => Err(Error::argument(
            "log",
            format!("{shown} is the log of a session that is still running; choose another file"),
        )),
        Err(TryLockError::Error(e)) => Err(Error::argument("log", format!("{shown}: cannot lock it: {e}"))),
    }
}

/// Opens the session log, locked: a new file, or with `overwrite` an existing regular file that
/// no running session holds and that is neither this process's input nor its output.
pub fn open_log(path: &Path, overwrite: bool) -> Result<File> {
    let shown = path.display().to_string();
    let bad = |why: String| Error::argument("log", why);
    if path.is_dir() {
        return Err(bad(format!("{shown} is a folder; give a file")));
    }
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => {
            return Err(bad(format!("{shown} is a symbolic link; give the file itself")));
        }
        // Refused before it is opened: opening a pipe to write waits for a reader.
        Ok(m) if !m.is_file() => {
            return Err(bad(format!("{shown} is not a regular file (a pipe or a device cannot hold a log)")));
        }
        _ => {}
    }
    if !overwrite {
        let file = OpenOptions::new().write(true).create_new(true).open(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                bad(format!(
                    "{shown} exists; replace it with overwrite (--overwrite, overwrite=True), or choose another file"
                ))
            } else {
                bad(format!("{shown}: {e}"))
            }
        })?;
        hold(&file, &shown)?;
        return Ok(file);
    }
    let file = OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        // Never waits, should a pipe take the file's place after the check.
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| bad(format!("{shown}: {e}")))?;
    if !file.metadata().is_ok_and(|m| m.is_file()) {
        return Err(bad(format!("{shown} is not a regular file (a pipe or a device cannot hold a log)")));
    }
    hold(&file, &shown)?;
    let me = identity(&file);
    for (name, other) in [("input", identity(&std::io::stdin())), ("output", identity(&std::io::stdout()))] {
        if me.is_some() && me == other {
            return Err(bad(format!("{shown} is this session's own {name}; choose another file")));
        }
    }
    // Truncated only now, under the lock.
    file.set_len(0).map_err(|e| bad(format!("{shown}: {e}")))?;
    Ok(file)
}

/// The name of an ending as the log writes it (`end_of_input`, `interrupted`, ...).
pub fn ending_name(ended: Ending) -> String {
    serde_json::to_value(ended).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default()
}

/// A summary in one line, as `uee control` reports it on stderr.
pub fn summary_line(summary: &Summary) -> String {
    format!(
        "session ended ({}): {}: {} lines, {} accepted, {} rejected, {} setting changes, {} decisions delivered, final setting {}",
        ending_name(summary.ended),
        summary.detail,
        summary.lines,
        summary.accepted,
        summary.rejected,
        summary.changes,
        summary.delivered,
        summary.final_setting
    )
}

/// Re-runs a session log and checks everything it holds: a difference is `Failed`, a log that
/// verifies but is incomplete (no summary, or a torn last record) `Incomplete`.
pub fn replay(path: &Path) -> Result<Verified> {
    let shown = path.display();
    let file = File::open(path).map_err(|e| Error::usage(format!("{shown}: {e}")))?;
    verify_log(std::io::BufReader::new(file)).map_err(|e| match e {
        e @ ReplayError::Incomplete { .. } => Error::Incomplete(format!("{shown}: {e}")),
        e @ ReplayError::Read(_) => Error::usage(format!("{shown}: {e}")),
        e => Error::failed(format!("{shown}: {e}")),
    })
}
