//! The session log of a live session, and its verification by replay.
//!
//! A log is JSON lines: a [`LogRecord::Header`] (version and configuration), one
//! [`LogRecord::Step`] per input line (the input, whether it was accepted, the decisions), and a
//! closing [`LogRecord::Summary`] that says how the session ended. Records are written whole: a
//! write that fails half-way is cut back to the last whole record, so a log never ends in a torn
//! line. [`verify_log`] re-runs a log and checks every record, the summary's counts included.

use std::fs::File;
use std::io::{BufRead, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::input::{from_hex, to_hex, Line};
use super::{LiveConfig, LiveController, LiveOutput, LiveStep};

/// The first record: what the session ran with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    pub uee_version: String,
    pub config: LiveConfig,
}

/// One input line and the decision it produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRecord {
    /// The line's number in the input (blank lines count, and are not logged).
    pub line: usize,
    /// The line as text, when it is UTF-8 ...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input: Option<String>,
    /// ... its bytes in hexadecimal when it is not ...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_hex: Option<String>,
    /// ... or only its length, for a line over the limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub too_long: Option<usize>,
    pub accepted: bool,
    /// The decisions the line gave (one for a per-second line or a rejected one; one for each
    /// step a raw sample closed).
    pub outputs: Vec<LiveOutput>,
}

impl StepRecord {
    fn new(line: usize, input: &Line, step: &LiveStep) -> Self {
        let (text, hex, too_long) = match input {
            Line::Bytes(b) => match std::str::from_utf8(b) {
                Ok(t) => (Some(t.to_string()), None, None),
                Err(_) => (None, Some(to_hex(b)), None),
            },
            Line::TooLong { bytes } => (None, None, Some(*bytes)),
        };
        Self {
            line,
            input: text,
            input_hex: hex,
            too_long,
            accepted: step.rejected.is_none(),
            outputs: step.outputs.clone(),
        }
    }

    /// The input line this record holds.
    pub fn input_line(&self) -> Result<Line, String> {
        match (&self.input, &self.input_hex, self.too_long) {
            (Some(t), None, None) => Ok(Line::Bytes(t.as_bytes().to_vec())),
            (None, Some(h), None) => from_hex(h).map(Line::Bytes).ok_or_else(|| "input_hex is not hexadecimal".into()),
            (None, None, Some(bytes)) => Ok(Line::TooLong { bytes }),
            _ => Err("a step holds exactly one of input, input_hex and too_long".into()),
        }
    }
}

/// How a session ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ending {
    /// The input ended.
    EndOfInput,
    /// SIGINT (Ctrl-C).
    Interrupted,
    /// SIGTERM.
    Terminated,
    /// SIGHUP (the terminal went away).
    Hangup,
    /// The reader of the decisions closed its end (the last decision was not delivered).
    OutputClosed,
    /// A rejected line with `--on-bad-input stop`.
    StoppedOnBadInput,
    /// Reading the input failed.
    InputFailed,
    /// Writing the session log failed (this summary is written only if the log recovers).
    LogFailed,
    /// Ended by the experimenter (the dashboard's end control).
    Ended,
}

/// The last record: how the session ended and its counts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    pub ended: Ending,
    /// What happened, in words.
    pub detail: String,
    /// Input lines taken (blank lines are not counted).
    pub lines: usize,
    pub accepted: usize,
    pub rejected: usize,
    pub changes: usize,
    pub final_setting: usize,
    /// Decisions made (one a line, or one for each step raw samples closed).
    pub decisions: usize,
    /// Decisions written to the reader; `decisions - delivered` were made but not delivered.
    pub delivered: usize,
}

/// Something that happened to a session beside its inputs (a stream that went stale or came
/// back, a clock that jumped, an experimenter's note). Its `hold` is the controller's from it on:
/// while held, the beliefs move on what comes but no setting is chosen; replay applies it where
/// the log has it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionEvent {
    /// When, on the session's clock (LSL's for an LSL session).
    pub at: f64,
    /// What (`stale`, `resumed`, `clock_jump`, ...).
    pub event: String,
    /// Of what (`gaze`, ...), and the rest in words.
    pub about: String,
    pub detail: String,
    /// Whether the controller holds its setting from this event on.
    pub hold: bool,
}

/// A record of a session log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LogRecord {
    Header(Box<Header>),
    Step(StepRecord),
    Event(SessionEvent),
    Summary(Summary),
}

#[derive(Debug, thiserror::Error)]
pub enum LogError {
    #[error("writing the session log {path}: {why}")]
    Write { path: PathBuf, why: std::io::Error },
    #[error("the session has ended")]
    Closed,
    /// A record could not be written earlier: no step is taken after it, so that no decision is
    /// ever made that the log does not hold; the session can only be closed.
    #[error("the session log failed at input line {line} ({why}); the session can only be closed")]
    Failed { line: usize, why: String },
}

/// Told each record of a session as written: its JSON (one log line, without the newline) and,
/// for a step, how long it took (deciding and logging).
pub type RecordSink = Box<dyn FnMut(&str, Option<std::time::Duration>) + Send>;

struct Sinks(Vec<RecordSink>);

impl std::fmt::Debug for Sinks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} sinks", self.0.len())
    }
}

/// A log file written in whole records.
#[derive(Debug)]
struct LogFile {
    file: File,
    path: PathBuf,
    /// Bytes of whole records written.
    len: u64,
}

impl LogFile {
    /// Appends one record's line (its JSON and a newline).
    fn append(&mut self, bytes: &[u8]) -> Result<(), LogError> {
        if let Err(e) = self.file.write_all(bytes) {
            // Cut a half-written record back off, so that the log holds whole records only.
            let _ = self.file.set_len(self.len);
            let _ = self.file.seek(SeekFrom::Start(self.len));
            return Err(self.error(e));
        }
        self.len += bytes.len() as u64;
        Ok(())
    }

    fn error(&self, why: std::io::Error) -> LogError {
        LogError::Write { path: self.path.clone(), why }
    }
}

/// A live session: the controller, its log and its counts. Every input line is logged before its
/// decision is handed out, and the counts of the summary are those of the logged records.
#[derive(Debug)]
pub struct LiveSession {
    controller: LiveController,
    log: Option<LogFile>,
    /// Told each record written ([`LiveSession::on_record`]).
    sinks: Sinks,
    lines: usize,
    accepted: usize,
    rejected: usize,
    changes: usize,
    decisions: usize,
    delivered: usize,
    summary: Option<Summary>,
    /// The input line whose record could not be written, and why.
    failed: Option<(usize, String)>,
}

impl LiveSession {
    /// A session logging to `log` (an empty file opened for writing; the header is written now).
    pub fn new(controller: LiveController, log: Option<(File, &Path)>) -> Result<Self, LogError> {
        let mut session = Self {
            log: log.map(|(file, path)| LogFile { file, path: path.to_path_buf(), len: 0 }),
            controller,
            sinks: Sinks(Vec::new()),
            lines: 0,
            accepted: 0,
            rejected: 0,
            changes: 0,
            decisions: 0,
            delivered: 0,
            summary: None,
            failed: None,
        };
        session.record(&session.header(), None)?;
        Ok(session)
    }

    fn header(&self) -> LogRecord {
        LogRecord::Header(Box::new(Header {
            uee_version: env!("CARGO_PKG_VERSION").to_string(),
            config: self.controller.config().clone(),
        }))
    }

    /// From now on, `sink` is told each record written, once the log has it (the header at
    /// once): the log of a session that also goes elsewhere (an XDF recording, an LSL stream,
    /// a dashboard), record for record the file's. A sink must not block: it runs under the
    /// session's lock.
    pub fn on_record(&mut self, mut sink: RecordSink) {
        sink(&serde_json::to_string(&self.header()).unwrap_or_default(), None);
        self.sinks.0.push(sink);
    }

    pub fn controller(&self) -> &LiveController {
        &self.controller
    }

    /// Writes a record: to the log, then to the sinks (with how long the step took, for one).
    fn record(&mut self, record: &LogRecord, took: Option<Instant>) -> Result<(), LogError> {
        if self.log.is_none() && self.sinks.0.is_empty() {
            return Ok(());
        }
        let text = serde_json::to_string(record).map_err(|e| LogError::Write {
            path: self.log.as_ref().map(|l| l.path.clone()).unwrap_or_default(),
            why: e.into(),
        })?;
        if let Some(log) = self.log.as_mut() {
            let mut line = Vec::with_capacity(text.len() + 1);
            line.extend_from_slice(text.as_bytes());
            line.push(b'\n');
            log.append(&line)?;
        }
        let took = took.map(|t| t.elapsed());
        for sink in &mut self.sinks.0 {
            sink(&text, took);
        }
        Ok(())
    }

    /// Takes input line number `n`: decides, logs, counts. On a log failure the decision must
    /// not be delivered (it is in no record), and the session takes no more steps: it can only
    /// be closed (its summary then written if the log has recovered).
    pub fn step(&mut self, n: usize, line: &Line) -> Result<LiveStep, LogError> {
        self.usable()?;
        let began = Instant::now();
        let step = self.controller.handle(line);
        if let Err(e) = self.record(&LogRecord::Step(StepRecord::new(n, line, &step)), Some(began)) {
            // The decision is not handed out, and the session takes no more steps.
            self.failed = Some((n, e.to_string()));
            return Err(e);
        }
        self.lines += 1;
        self.decisions += step.outputs.len();
        if step.rejected.is_none() {
            self.accepted += 1;
            self.changes += step.outputs.iter().filter(|o| o.changed).count();
        } else {
            self.rejected += 1;
        }
        Ok(step)
    }

    /// Logs an event of the session (after the records so far, before the next).
    pub fn note(&mut self, event: SessionEvent) -> Result<(), LogError> {
        self.usable()?;
        if let Err(e) = self.record(&LogRecord::Event(event.clone()), None) {
            self.failed = Some((self.lines, e.to_string()));
            return Err(e);
        }
        self.controller.set_hold(event.hold);
        Ok(())
    }

    /// Whether the session can take a step: not closed, its log not failed.
    fn usable(&self) -> Result<(), LogError> {
        if self.summary.is_some() {
            return Err(LogError::Closed);
        }
        match &self.failed {
            Some((line, why)) => Err(LogError::Failed { line: *line, why: why.clone() }),
            None => Ok(()),
        }
    }

    /// Notes that a decision reached its reader.
    pub fn delivered(&mut self) {
        self.delivered += 1;
    }

    /// Whether the session has ended.
    pub fn is_closed(&self) -> bool {
        self.summary.is_some()
    }

    /// Ends the session: writes the summary where the log can still be written, then closes the
    /// log (releasing whatever lock its file held). Ending twice keeps the first summary.
    pub fn close(&mut self, ended: Ending, detail: impl Into<String>) -> (Summary, Result<(), LogError>) {
        if let Some(s) = &self.summary {
            return (s.clone(), Ok(()));
        }
        let summary = Summary {
            ended,
            detail: detail.into(),
            lines: self.lines,
            accepted: self.accepted,
            rejected: self.rejected,
            changes: self.changes,
            final_setting: self.controller.setting().index(),
            decisions: self.decisions,
            delivered: self.delivered,
        };
        self.summary = Some(summary.clone());
        let written = self.record(&LogRecord::Summary(summary.clone()), None);
        self.log = None;
        (summary, written)
    }
}

/// The longest record a session log holds: a header's configuration, or a step with its input
/// line (at most [`super::MAX_LINE_BYTES`], written as hex when it is not UTF-8) and its decision.
pub const MAX_RECORD_BYTES: usize = 1 << 20;

/// What a verified log held.
#[derive(Debug, Clone, PartialEq)]
pub struct Verified {
    pub uee_version: String,
    /// Step records replayed, every decision reproduced.
    pub replayed: usize,
    pub summary: Summary,
}

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("reading the log: {0}")]
    Read(#[from] std::io::Error),
    #[error("line {line}: not a session log record: {why}")]
    NotARecord { line: usize, why: String },
    #[error("line {line}: {why}")]
    Inconsistent { line: usize, why: String },
    #[error(
        "line {line} (input line {input_line}): the logged {what} is not reproduced\n  logged:   {logged}\n  replayed: {replayed}"
    )]
    NotReproduced { line: usize, input_line: usize, what: &'static str, logged: String, replayed: String },
    #[error("line {line}: a second header: the log holds more than one session (split it at this line)")]
    MoreThanOneSession { line: usize },
    /// Every record there is verifies, but the session did not end cleanly.
    #[error("incomplete log: {why}; the {replayed} steps it holds were replayed and every decision reproduced")]
    Incomplete { replayed: usize, why: String },
}

/// Re-runs a session log and checks everything it holds: the header builds the controller, each
/// step's acceptance and decision are reproduced, line numbers increase, and the summary's counts
/// are those of the steps. A log that verifies but has no summary is [`ReplayError::Incomplete`].
pub fn verify_log(mut reader: impl BufRead) -> Result<Verified, ReplayError> {
    let mut replay = Replay::default();
    let mut buf = Vec::new();
    let mut n = 0usize;
    loop {
        buf.clear();
        // Read at most one record's bound (and a byte to tell a longer line): a line of 1 GB, or
        // /dev/zero, is not a record and costs no more than the bound.
        let limit = MAX_RECORD_BYTES as u64 + 1;
        if (&mut reader).take(limit).read_until(b'\n', &mut buf)? == 0 {
            break;
        }
        n += 1;
        if buf.len() > MAX_RECORD_BYTES {
            let why = format!("longer than {MAX_RECORD_BYTES} bytes, which no record of uee control is");
            return Err(ReplayError::NotARecord { line: n, why });
        }
        let whole = buf.last() == Some(&b'\n');
        let record: LogRecord = match serde_json::from_slice(&buf) {
            Ok(r) => r,
            Err(_) if !whole && replay.controller.is_some() => {
                return Err(ReplayError::Incomplete {
                    replayed: replay.replayed,
                    why: format!("line {n}, the last, is cut off (a torn record)"),
                })
            }
            Err(e) => return Err(ReplayError::NotARecord { line: n, why: e.to_string() }),
        };
        if replay.summary.is_some() {
            return Err(match record {
                LogRecord::Header(_) => ReplayError::MoreThanOneSession { line: n },
                _ => ReplayError::Inconsistent { line: n, why: "a record after the closing summary".into() },
            });
        }
        match record {
            LogRecord::Header(h) => replay.header(n, *h)?,
            LogRecord::Step(step) => replay.step(n, step)?,
            LogRecord::Event(e) if replay.controller.is_some() => {
                if let Some((c, _)) = replay.controller.as_mut() {
                    c.set_hold(e.hold);
                }
            }
            LogRecord::Event(_) => {
                return Err(ReplayError::NotARecord { line: n, why: "an event before the header".into() })
            }
            LogRecord::Summary(s) => replay.summary(n, s)?,
        }
    }
    let Some((_, uee_version)) = replay.controller else {
        return Err(ReplayError::NotARecord {
            line: n.max(1),
            why: "no header record: not a `uee control` log".into(),
        });
    };
    match replay.summary {
        Some(summary) => Ok(Verified { uee_version, replayed: replay.replayed, summary }),
        None => Err(ReplayError::Incomplete {
            replayed: replay.replayed,
            why: "no closing summary (the session was killed, or the log was cut)".into(),
        }),
    }
}

/// A log's replay so far: the controller its header built (with the version that wrote it), the
/// counts of the steps replayed, and the summary once read. `n` in each method is the log line.
#[derive(Default)]
struct Replay {
    controller: Option<(LiveController, String)>,
    replayed: usize,
    accepted: usize,
    rejected: usize,
    changes: usize,
    decisions: usize,
    last_line: usize,
    summary: Option<Summary>,
}

impl Replay {
    fn header(&mut self, n: usize, h: Header) -> Result<(), ReplayError> {
        if self.controller.is_some() {
            return Err(ReplayError::MoreThanOneSession { line: n });
        }
        let c = LiveController::new(h.config).map_err(|e| ReplayError::Inconsistent {
            line: n,
            why: format!("the header's configuration does not build: {e}"),
        })?;
        self.controller = Some((c, h.uee_version));
        Ok(())
    }

    fn step(&mut self, n: usize, step: StepRecord) -> Result<(), ReplayError> {
        let (c, _) = self
            .controller
            .as_mut()
            .ok_or_else(|| ReplayError::Inconsistent { line: n, why: "a step before the header".into() })?;
        if step.line <= self.last_line {
            return Err(ReplayError::Inconsistent {
                line: n,
                why: format!("input line {} does not follow input line {}", step.line, self.last_line),
            });
        }
        self.last_line = step.line;
        let input = step.input_line().map_err(|why| ReplayError::Inconsistent { line: n, why })?;
        let got = c.handle(&input);
        if got.rejected.is_none() != step.accepted {
            return Err(ReplayError::NotReproduced {
                line: n,
                input_line: step.line,
                what: "acceptance",
                logged: step.accepted.to_string(),
                replayed: got.rejected.is_none().to_string(),
            });
        }
        if got.outputs != step.outputs {
            let json = |o: &[LiveOutput]| serde_json::to_string(o).unwrap_or_default();
            return Err(ReplayError::NotReproduced {
                line: n,
                input_line: step.line,
                what: "decision",
                logged: json(&step.outputs),
                replayed: json(&got.outputs),
            });
        }
        self.replayed += 1;
        self.decisions += step.outputs.len();
        if step.accepted {
            self.accepted += 1;
            self.changes += step.outputs.iter().filter(|o| o.changed).count();
        } else {
            self.rejected += 1;
        }
        Ok(())
    }

    fn summary(&mut self, n: usize, s: Summary) -> Result<(), ReplayError> {
        let (c, _) = self
            .controller
            .as_ref()
            .ok_or_else(|| ReplayError::Inconsistent { line: n, why: "a summary before the header".into() })?;
        let expected = [self.replayed, self.accepted, self.rejected, self.changes, c.setting().index(), self.decisions];
        let got = [s.lines, s.accepted, s.rejected, s.changes, s.final_setting, s.decisions];
        let names = ["lines", "accepted", "rejected", "changes", "final_setting", "decisions"];
        for k in 0..names.len() {
            if expected[k] != got[k] {
                return Err(ReplayError::NotReproduced {
                    line: n,
                    input_line: self.last_line,
                    what: "summary",
                    logged: format!("{} = {}", names[k], got[k]),
                    replayed: format!("{} = {}", names[k], expected[k]),
                });
            }
        }
        if s.delivered > s.decisions {
            return Err(ReplayError::Inconsistent {
                line: n,
                why: format!("the summary says {} decisions were delivered of {} made", s.delivered, s.decisions),
            });
        }
        self.summary = Some(s);
        Ok(())
    }
}
