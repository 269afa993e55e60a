//! `uee control` and `uee replay`: the live session of the application layer (`uee_app::live`)
//! over stdin/stdout.
//!
//! Every way a session ends writes a closing summary (to the log where it can still be written,
//! and to stderr): end of input, SIGINT, SIGTERM, SIGHUP, stdout closed, a log write failure,
//! a bad line in stop mode, an input read error. Signals are handled on a thread of their own
//! that never waits on stdout: each line's record is written (under the session's lock) before
//! its decision is written to stdout (outside it). See docs/live.md.

use std::fs::File;
use std::os::fd::AsFd;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use anyhow::{Context, Result};
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use uee_app::config::ConfigSource;
use uee_app::live::{self, LogTarget};
use uee_embodiment::{Ending, LiveSession, Summary};

use crate::{fail, Exit};

/// What to do with a line that cannot be used.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OnBadInput {
    /// Keep the setting, do not update beliefs, log it, go on.
    Hold,
    /// Log it, write the summary and stop with exit code 1.
    Stop,
}

fn report(summary: &Summary) {
    eprintln!("uee control: {}", live::summary_line(summary));
}

/// Ends the session with a summary in the log (where it can be written) and on stderr.
fn end(session: &mut LiveSession, ended: Ending, detail: String) {
    report_end(live::end(session, ended, detail));
}

fn report_end((summary, unlogged): (Summary, Option<String>)) {
    if let Some(e) = unlogged {
        eprintln!("uee control: the closing summary is not in the log: {e}");
    }
    report(&summary);
}

/// What a signal does: end the session and exit at once (stdin sessions: the main thread may be
/// blocked on a read or a write), or tell the LSL loop to end it (it never blocks).
enum OnSignal {
    Exit,
    Tell(uee_app::lsl::Stop),
}

/// Ends the session on SIGINT, SIGTERM or SIGHUP, whatever the main thread is blocked on.
fn handle_signals(session: Arc<Mutex<LiveSession>>, on: OnSignal) -> Result<()> {
    let mut signals =
        signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]).context("installing the signal handlers")?;
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let (ended, name) = match signal {
                SIGINT => (Ending::Interrupted, "SIGINT"),
                SIGTERM => (Ending::Terminated, "SIGTERM"),
                _ => (Ending::Hangup, "SIGHUP"),
            };
            match on {
                OnSignal::Tell(stop) => stop.stop(ended, format!("{name} received")),
                OnSignal::Exit => {
                    // The lock is held to the exit: no record can follow the summary.
                    let mut s = live::lock(&session);
                    end(&mut s, ended, format!("{name} received"));
                    std::process::exit(128 + signal);
                }
            }
        }
    });
    Ok(())
}

pub struct ControlArgs {
    pub config: Option<PathBuf>,
    pub log: Option<PathBuf>,
    pub overwrite: bool,
    pub on_bad_input: OnBadInput,
    /// A session on LSL, with its `--lsl-config`.
    pub lsl: Option<Option<PathBuf>>,
    /// With LSL: record the session as XDF here.
    pub xdf: Option<PathBuf>,
    /// Serve the session's dashboard there.
    pub dashboard: Option<String>,
}

/// Whether this process was started with its standard output closed (`uee control >&-`): the
/// standard library then puts `/dev/null` there, opened for reading and writing, where a shell's
/// `>/dev/null` opens it for writing only. Decisions written there would reach no one.
fn stdout_was_closed() -> bool {
    use std::os::unix::fs::{FileTypeExt, MetadataExt};
    let is_null =
        std::fs::metadata("/proc/self/fd/1").is_ok_and(|m| m.file_type().is_char_device() && m.rdev() == 0x103);
    let flags = std::fs::read_to_string("/proc/self/fdinfo/1").ok().and_then(|info| {
        info.lines().find_map(|l| l.strip_prefix("flags:")).and_then(|f| u32::from_str_radix(f.trim(), 8).ok())
    });
    is_null && flags.is_some_and(|f| f & 0o3 == 0o2)
}

/// The session of `--config`, logging to `--log`.
fn open_session(args: &ControlArgs) -> Result<Arc<Mutex<LiveSession>>> {
    let config = ConfigSource::file_or_default(args.config.as_deref());
    let log = args.log.clone().map(|path| LogTarget { path, overwrite: args.overwrite });
    Ok(Arc::new(Mutex::new(live::open(&config, log.as_ref()).map_err(fail)?)))
}

/// Reports how the session ended; exit 1 when it stopped before its input's end.
fn finish(ended: live::LinesEnded) -> Result<()> {
    let stopped = ended.stopped.clone();
    report_end((ended.summary, ended.unlogged));
    match stopped {
        Some(why) => Err(Exit::new(1, why).into()),
        None => Ok(()),
    }
}

/// `uee control --lsl`: the session on LSL streams until a signal.
fn control_lsl(args: ControlArgs, lsl_config: Option<PathBuf>) -> Result<()> {
    let lsl = uee_app::lsl::LslConfig::load(lsl_config.as_deref()).map_err(fail)?;
    let xdf =
        match &args.xdf {
            Some(path) => Some(std::fs::OpenOptions::new().write(true).create_new(true).open(path).map_err(|e| {
                Exit::new(2, format!("--xdf {}: {e} (give a file that does not exist)", path.display()))
            })?),
            None => None,
        };
    let addr = args.dashboard.as_deref().map(|a| uee_app::dashboard::parse_addr(Some(a))).transpose().map_err(fail)?;
    let session = open_session(&args)?;
    let stop = uee_app::lsl::Stop::default();
    handle_signals(Arc::clone(&session), OnSignal::Tell(stop.clone()))?;
    let mut told = |url: &str| eprintln!("uee control: dashboard at {url}");
    let dashboard = addr.map(|a| (a, &mut told as &mut dyn FnMut(&str)));
    let ended =
        uee_app::lsl::run(&session, &lsl, xdf, &stop, dashboard, |n, bad| eprintln!("uee control: input {n}: {bad}"));
    finish(ended.map_err(fail)?)
}

pub fn control(args: ControlArgs) -> Result<()> {
    if let Some(lsl_config) = args.lsl.clone() {
        return control_lsl(args, lsl_config);
    }
    if stdout_was_closed() {
        return Err(Exit::new(
            2,
            "standard output is closed: uee control writes its decisions there (redirect it to /dev/null to \
             discard them)"
                .to_string(),
        )
        .into());
    }
    let addr = args.dashboard.as_deref().map(|a| uee_app::dashboard::parse_addr(Some(a))).transpose().map_err(fail)?;
    let session = open_session(&args)?;
    handle_signals(Arc::clone(&session), OnSignal::Exit)?;
    // The dashboard's end closes the session and exits, as a signal does.
    let view = match addr {
        Some(addr) => {
            let closing = Arc::clone(&session);
            let (view, _) = uee_app::dashboard::attach(
                &session,
                addr,
                Box::new(uee_app::dashboard::wall_clock),
                Box::new(move || {
                    let mut s = live::lock(&closing);
                    end(&mut s, Ending::Ended, "ended from the dashboard".into());
                    std::process::exit(0);
                }),
            )
            .map_err(fail)?;
            eprintln!("uee control: dashboard at {}", view.url());
            Some(view)
        }
        None => None,
    };
    // Decisions go to fd 1 unbuffered, one write per line, outside the session's lock.
    let mut stdout = File::from(std::io::stdout().as_fd().try_clone_to_owned().context("opening stdout")?);
    let on_bad_input = match args.on_bad_input {
        OnBadInput::Hold => live::OnBadInput::Hold,
        OnBadInput::Stop => live::OnBadInput::Stop,
    };
    let ended = live::run_lines(&session, &mut std::io::stdin().lock(), &mut stdout, on_bad_input, |n, bad| {
        eprintln!("uee control: input line {n}: {bad}")
    });
    if let Some(view) = view {
        view.linger();
    }
    finish(ended)
}

/// Re-runs a session log and checks everything it holds. Exit 1 on the first difference, 3 when
/// the log verifies but is incomplete (no summary, or a torn last record).
pub fn replay(path: &Path) -> Result<()> {
    let v = live::replay(path).map_err(fail)?;
    if v.uee_version != env!("CARGO_PKG_VERSION") {
        eprintln!(
            "uee replay: note: the log was written by uee {}, this is uee {}",
            v.uee_version,
            env!("CARGO_PKG_VERSION")
        );
    }
    println!(
        "{}: {} inputs replayed, every decision and the summary reproduced; the session ended: {}",
        path.display(),
        v.replayed,
        v.summary.detail
    );
    Ok(())
}

/// `uee dashboard FILE`: a finished session's view, until SIGINT or SIGTERM.
pub fn dashboard(file: &Path, addr: Option<&str>) -> Result<()> {
    let addr = uee_app::dashboard::parse_addr(addr).map_err(fail)?;
    let view = uee_app::dashboard::finished(file, addr).map_err(fail)?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM, SIGHUP] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).context("installing the signal handlers")?;
    }
    eprintln!("uee dashboard: {} at {} (Ctrl-C to stop)", file.display(), view.url());
    view.wait(&stop);
    view.stop();
    Ok(())
}
