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

use std::io::{BufRead, Write};
use std::sync::{Mutex, MutexGuard};

use uee_embodiment::{read_line, verify_log, Ending, LiveSession, ReplayError, Summary, Verified};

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

/// What to do with a line that cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnBadInput {
    /// Keep the setting, do not update beliefs, log it, go on.
    Hold,
    /// Log it, write the summary and stop.
    Stop,
}

/// The session behind its lock (a poisoned lock still holds a session that can be closed).
pub fn lock(session: &Mutex<LiveSession>) -> MutexGuard<'_, LiveSession> {
    session.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Ends the session: the summary in the log (where it can still be written) and returned, with
/// why it is not in the log if it is not.
pub fn end(session: &mut LiveSession, ended: Ending, detail: String) -> (Summary, Option<String>) {
    let (summary, written) = session.close(ended, detail);
    (summary, written.err().map(|e| e.to_string()))
}

/// How a session over lines ended: its summary, why it is not in the log if it is not, and
/// why the session stopped when it did before its input's end (the front end's failure).
#[derive(Debug)]
pub struct LinesEnded {
    pub summary: Summary,
    pub unlogged: Option<String>,
    pub stopped: Option<String>,
}

/// A session over lines: each line of `input` stepped (its record written under the session's
/// lock), each decision written to `output` outside the lock, one write a line, and counted as
/// delivered once written; a rejected line is told to `rejected` (and with `Stop` ends the
/// session). Every ending but a signal (the caller's, through [`end`]) closes the session with
/// its summary: end of input, an input read error, a log write failure, `output` closed.
pub fn run_lines(
    session: &Mutex<LiveSession>,
    input: &mut impl BufRead,
    output: &mut impl Write,
    on_bad_input: OnBadInput,
    mut rejected: impl FnMut(usize, &str),
) -> LinesEnded {
    let stop = |ended: Ending, why: String| {
        let (summary, unlogged) = end(&mut lock(session), ended, why.clone());
        LinesEnded { summary, unlogged, stopped: Some(why) }
    };
    let mut n = 0usize;
    loop {
        let line = match read_line(input) {
            Ok(Some(line)) => line,
            Ok(None) => break,
            Err(e) => return stop(Ending::InputFailed, format!("reading input line {}: {e}", n + 1)),
        };
        n += 1;
        if line.is_blank() {
            continue;
        }
        // The guard ends with this statement: the match below may need the lock again.
        let stepped = lock(session).step(n, &line);
        let step = match stepped {
            Ok(step) => step,
            Err(e) => {
                let why = format!("{e}; the session stopped at input line {n}, whose decision was not delivered");
                return stop(Ending::LogFailed, why);
            }
        };
        for decision in &step.outputs {
            let mut text = serde_json::to_vec(decision).unwrap_or_default();
            text.push(b'\n');
            if let Err(e) = output.write_all(&text) {
                let why = format!("writing a decision for input line {n} to the output: {e}; it was not delivered");
                return stop(Ending::OutputClosed, why);
            }
            lock(session).delivered();
        }
        if let Some(bad) = step.rejected {
            let bad = bad.to_string();
            rejected(n, &bad);
            if on_bad_input == OnBadInput::Stop {
                return stop(Ending::StoppedOnBadInput, format!("stopped on bad input at line {n}: {bad}"));
            }
        }
    }
    let (summary, unlogged) = end(&mut lock(session), Ending::EndOfInput, "end of input".into());
    LinesEnded { summary, unlogged, stopped: None }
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

/// Re-runs a session log, or the log in a session's XDF recording ([`crate::recording`]), and
/// checks everything it holds: a difference is `Failed`, a log that verifies but is incomplete
/// (no summary, or a torn last record) `Incomplete`.
pub fn replay(path: &Path) -> Result<Verified> {
    if crate::recording::is_xdf(path) {
        return crate::recording::replay(path);
    }
    let shown = path.display();
    let file = File::open(path).map_err(|e| Error::usage(format!("{shown}: {e}")))?;
    verify_log(std::io::BufReader::new(file)).map_err(|e| match e {
        e @ ReplayError::Incomplete { .. } => Error::Incomplete(format!("{shown}: {e}")),
        e @ ReplayError::Read(_) => Error::usage(format!("{shown}: {e}")),
        e => Error::failed(format!("{shown}: {e}")),
    })
}
