//! `uee control` and `uee replay`: the live controller over stdin/stdout with a session log.
//!
//! Every way a session ends writes a closing summary (to the log where it can still be written,
//! and to stderr): end of input, SIGINT, SIGTERM, SIGHUP, stdout closed, a log write failure,
//! a bad line in stop mode, an input read error. Signals are handled on a thread of their own
//! that never waits on stdout: each line's record is written (under the session's lock) before
//! its decision is written to stdout (outside it). See docs/live.md.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::os::fd::AsFd;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use anyhow::{anyhow, Context, Result};
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use uee_embodiment::{
    read_line, verify_log, ControllerError, Ending, LiveConfig, LiveController, LiveSession, ReplayError, Summary,
};

use crate::{read_text, usage, Exit};

/// What to do with a line that cannot be used.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OnBadInput {
    /// Keep the setting, do not update beliefs, log it, go on.
    Hold,
    /// Log it, write the summary and stop with exit code 1.
    Stop,
}

/// Reads a live configuration file (TOML) and builds its controller; errors name the file, the
/// line and the key.
pub fn load_config(path: Option<&Path>) -> Result<LiveController> {
    let Some(path) = path else {
        return LiveController::new(LiveConfig::default()).map_err(|e| anyhow!("the default configuration: {e}"));
    };
    let shown = path.display();
    let text = read_text(path)?;
    let config: LiveConfig = toml::from_str(&text).map_err(|e| usage(format!("{shown}: {e}")))?;
    LiveController::new(config).map_err(|e| match &e {
        ControllerError::Config { field, why } => {
            let mut key: Vec<&str> = if *field == "calibration" { vec![] } else { vec!["controller"] };
            key.extend(field.split('.'));
            let line = uee_study::experiment::line_of_key(&text, &key).map(|l| format!(":{l}")).unwrap_or_default();
            usage(format!("{shown}{line}: {}: {why}", key.join(".")))
        }
        other => usage(format!("{shown}: {other}")),
    })
}

/// The (device, inode) of an open file.
fn identity(file: &impl AsFd) -> Option<(u64, u64)> {
    let file = File::from(file.as_fd().try_clone_to_owned().ok()?);
    file.metadata().ok().map(|m| (m.dev(), m.ino()))
}

/// Opens the session log: a new file, or with `overwrite` an existing one that is neither this
/// session's input nor its output.
fn open_log(path: &Path, overwrite: bool) -> Result<File> {
    let shown = path.display();
    if !overwrite {
        return OpenOptions::new().write(true).create_new(true).open(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                usage(format!("--log {shown} exists; pass --overwrite to replace it, or choose another file"))
            } else {
                usage(format!("--log {shown}: {e}"))
            }
        });
    }
    let file = OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(|e| usage(format!("--log {shown}: {e}")))?;
    let me = identity(&file);
    for (name, other) in [("input", identity(&std::io::stdin())), ("output", identity(&std::io::stdout()))] {
        if me.is_some() && me == other {
            return Err(usage(format!("--log {shown} is this session's own {name}; choose another file")));
        }
    }
    file.set_len(0).map_err(|e| usage(format!("--log {shown}: {e}")))?;
    Ok(file)
}

fn lock(session: &Mutex<LiveSession>) -> MutexGuard<'_, LiveSession> {
    session.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn report(summary: &Summary) {
    eprintln!(
        "uee control: session ended ({}): {}: {} lines, {} accepted, {} rejected, {} setting changes, {} decisions delivered, final setting {}",
        serde_json::to_value(summary.ended).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default(),
        summary.detail,
        summary.lines,
        summary.accepted,
        summary.rejected,
        summary.changes,
        summary.delivered,
        summary.final_setting
    );
}

/// Ends the session with a summary in the log (where it can be written) and on stderr.
fn end(session: &mut LiveSession, ended: Ending, detail: String) {
    let (summary, written) = session.close(ended, detail);
    if let Err(e) = written {
        eprintln!("uee control: the closing summary is not in the log: {e}");
    }
    report(&summary);
}

/// Ends the session on SIGINT, SIGTERM or SIGHUP, whatever the main thread is blocked on.
fn handle_signals(session: Arc<Mutex<LiveSession>>) -> Result<()> {
    let mut signals =
        signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]).context("installing the signal handlers")?;
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let (ended, name) = match signal {
                SIGINT => (Ending::Interrupted, "SIGINT"),
                SIGTERM => (Ending::Terminated, "SIGTERM"),
                _ => (Ending::Hangup, "SIGHUP"),
            };
            // The lock is held to the exit: no record can follow the summary.
            let mut s = lock(&session);
            end(&mut s, ended, format!("{name} received"));
            std::process::exit(128 + signal);
        }
    });
    Ok(())
}

pub struct ControlArgs {
    pub config: Option<PathBuf>,
    pub log: Option<PathBuf>,
    pub overwrite: bool,
    pub on_bad_input: OnBadInput,
}

pub fn control(args: ControlArgs) -> Result<()> {
    let controller = load_config(args.config.as_deref())?;
    let log = match &args.log {
        Some(path) => Some((open_log(path, args.overwrite)?, path.as_path())),
        None => None,
    };
    let session = Arc::new(Mutex::new(LiveSession::new(controller, log)?));
    handle_signals(Arc::clone(&session))?;
    // Decisions go to fd 1 unbuffered, one write per line, outside the session's lock.
    let mut stdout = File::from(std::io::stdout().as_fd().try_clone_to_owned().context("opening stdout")?);
    let mut stdin = std::io::stdin().lock();
    let mut n = 0usize;
    loop {
        let line = match read_line(&mut stdin) {
            Ok(Some(line)) => line,
            Ok(None) => break,
            Err(e) => {
                let why = format!("reading input line {}: {e}", n + 1);
                end(&mut lock(&session), Ending::InputFailed, why.clone());
                return Err(Exit::new(1, why).into());
            }
        };
        n += 1;
        if line.is_blank() {
            continue;
        }
        let step = {
            let mut s = lock(&session);
            match s.step(n, &line) {
                Ok(step) => step,
                Err(e) => {
                    let why = format!("{e}; the session stopped at input line {n}, whose decision was not delivered");
                    end(&mut s, Ending::LogFailed, why.clone());
                    return Err(Exit::new(1, why).into());
                }
            }
        };
        let mut text = serde_json::to_vec(&step.output)?;
        text.push(b'\n');
        if let Err(e) = stdout.write_all(&text) {
            let why = format!("writing the decision for input line {n} to stdout: {e}; it was not delivered");
            end(&mut lock(&session), Ending::OutputClosed, why.clone());
            return Err(Exit::new(1, why).into());
        }
        lock(&session).delivered();
        if let Some(bad) = step.rejected {
            eprintln!("uee control: input line {n}: {bad}");
            if args.on_bad_input == OnBadInput::Stop {
                let why = format!("stopped on bad input at line {n}: {bad}");
                end(&mut lock(&session), Ending::StoppedOnBadInput, why.clone());
                return Err(Exit::new(1, why).into());
            }
        }
    }
    end(&mut lock(&session), Ending::EndOfInput, "end of input".into());
    Ok(())
}

/// Re-runs a session log and checks everything it holds. Exit 1 on the first difference, 3 when
/// the log verifies but is incomplete (no summary, or a torn last record).
pub fn replay(path: &Path) -> Result<()> {
    let shown = path.display();
    let file = File::open(path).map_err(|e| usage(format!("{shown}: {e}")))?;
    match verify_log(std::io::BufReader::new(file)) {
        Ok(v) => {
            if v.uee_version != env!("CARGO_PKG_VERSION") {
                eprintln!(
                    "uee replay: note: the log was written by uee {}, this is uee {}",
                    v.uee_version,
                    env!("CARGO_PKG_VERSION")
                );
            }
            println!(
                "{shown}: {} inputs replayed, every decision and the summary reproduced; the session ended: {}",
                v.replayed, v.summary.detail
            );
            Ok(())
        }
        Err(e @ ReplayError::Incomplete { .. }) => Err(Exit::new(3, format!("{shown}: {e}")).into()),
        Err(e @ ReplayError::Read(_)) => Err(usage(format!("{shown}: {e}"))),
        Err(e) => Err(Exit::new(1, format!("{shown}: {e}")).into()),
    }
}
