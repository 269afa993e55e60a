//! A live session on the Lab Streaming Layer (`uee control --lsl`): the gaze, hand and task
//! streams resolved and pulled in chunks, merged in time order into the session's sample lines
//! (so its log holds them and `uee replay` re-runs it), each decision published on an outlet of
//! its own and the session's events on a marker stream, for the device and LabRecorder.
//!
//! A numeric stream's channels are fields by their labels (`desc/channels/channel/label`,
//! through `[signals.input.columns]` as a CSV header is; a non-finite value is a missing one),
//! a marker stream's samples are JSON objects (`{"kind": "target", "id": 3, ...}`), as in an XDF
//! recording. Samples are taken in time order across the streams: a regular stream's samples
//! come in order, so every sample up to the time that each regular stream has reached is taken
//! at once; a marker stream (irregular) is waited for `latency` seconds after a sample's time.
//! A sample later still than that is refused as time going back (a held decision, in the log).
//!
//! The session's log goes out as it is written, record for record, on a string stream of its
//! own (`uee-log`) and into the XDF recording: a recording of the session (ours, or
//! LabRecorder's from its start) replays as its log does (`uee replay`) and is fitted as one
//! (`uee fit`).

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::Deserialize;
use uee_embodiment::signals::xdf::{xml_escape, StreamHeader, XdfWriter};
use uee_embodiment::{Ending, Line, LiveOutput, LiveSession, SessionEvent};
use uee_lsl::{Format, Inlet, Lsl, Outlet, Processing, StreamInfo};

use crate::dashboard::{self, Controls, Dashboard};
use crate::live::{end, lock, LinesEnded};
use crate::recording::{decision_channels, decision_values, sample_line};
use crate::{inputs, Error, Result};

/// How a stream is found: by one of its properties.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Find {
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default, rename = "type")]
    pub kind: Option<String>,
    #[serde(default)]
    pub source_id: Option<String>,
}

impl Find {
    fn by_type(kind: &str) -> Self {
        Self { name: None, kind: Some(kind.into()), source_id: None }
    }

    /// The property and its value (the first given of name, type, source id).
    fn property(&self) -> Option<(&'static str, &str)> {
        [("name", &self.name), ("type", &self.kind), ("source_id", &self.source_id)]
            .into_iter()
            .find_map(|(p, v)| v.as_deref().map(|v| (p, v)))
    }
}

/// The `--lsl-config` file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LslConfig {
    /// The gaze stream (required), by default the stream of type `Gaze`.
    pub gaze: Find,
    /// The hand's stream (type `MoCap`) and the task's markers (type `Markers`); with
    /// `optional`, a session starts without the ones not found.
    pub hand: Find,
    pub task: Find,
    pub optional: Vec<String>,
    /// How long to look for each stream (s).
    pub resolve_timeout: f64,
    /// Put the senders' time stamps on this machine's clock (LSL's clock offset, measured at
    /// the start and every `offset_every` s, recorded in the XDF file as LabRecorder does), and
    /// smooth the time stamps of regular streams.
    pub clock_sync: bool,
    pub dejitter: bool,
    /// How late after its time stamp a marker (a sample of an irregular stream) may come and
    /// still be taken in time order (s): samples of every stream are held that long when a
    /// marker stream is open. Regular streams are waited for only until their samples reach.
    pub latency: f64,
    /// A regular stream with no sample for this long (s) since its last is stale (a tracker
    /// unplugged, a sender stopped): flagged on the markers and in the log, and again when it
    /// resumes. A stream that has sent nothing yet is waited for.
    pub stale_after: f64,
    /// A stream whose time stamps move more than this (s) beyond the time between their
    /// arrivals has had its clock jump: flagged likewise.
    pub jump_after: f64,
    /// How often each input stream's clock offset is measured (s).
    pub offset_every: f64,
    /// The names of the outlets uee publishes.
    pub decisions: String,
    pub markers: String,
    pub log: String,
}

impl Default for LslConfig {
    fn default() -> Self {
        Self {
            gaze: Find::by_type("Gaze"),
            hand: Find::by_type("MoCap"),
            task: Find::by_type("Markers"),
            optional: vec!["hand".into(), "task".into()],
            resolve_timeout: 10.0,
            clock_sync: true,
            dejitter: false,
            latency: 0.005,
            stale_after: 2.0,
            jump_after: 1.0,
            offset_every: 5.0,
            decisions: "uee-decisions".into(),
            markers: "uee-markers".into(),
            log: "uee-log".into(),
        }
    }
}

impl LslConfig {
    /// The file's configuration (defaults without one), checked.
    pub fn load(path: Option<&std::path::Path>) -> Result<Self> {
        let Some(path) = path else { return Ok(Self::default()) };
        let text = inputs::read_text(path)?;
        let c: Self = toml::from_str(&text).map_err(|e| Error::usage(format!("{}: {e}", path.display())))?;
        let bad = |key: &str, why: &str| Err(Error::usage(format!("{}: {key}: {why}", path.display())));
        for (key, find) in [("gaze", &c.gaze), ("hand", &c.hand), ("task", &c.task)] {
            if find.property().is_none() {
                return bad(key, "give name, type or source_id");
            }
        }
        if let Some(o) = c.optional.iter().find(|o| !["hand", "task"].contains(&o.as_str())) {
            return bad("optional", &format!("{o:?}: only hand and task may be optional"));
        }
        if !(c.resolve_timeout.is_finite() && (0.0..=3600.0).contains(&c.resolve_timeout)) {
            return bad("resolve_timeout", "must be from 0 to 3600 s");
        }
        if !(c.latency.is_finite() && (0.0..=10.0).contains(&c.latency)) {
            return bad("latency", "must be from 0 to 10 s");
        }
        for (key, v) in [("stale_after", c.stale_after), ("jump_after", c.jump_after), ("offset_every", c.offset_every)]
        {
            if !(v.is_finite() && (0.01..=3600.0).contains(&v)) {
                return bad(key, "must be from 0.01 to 3600 s");
            }
        }
        let names = [&c.decisions, &c.markers, &c.log];
        if names.iter().any(|n| n.is_empty()) || c.decisions == c.markers || c.log == c.decisions || c.log == c.markers
        {
            return bad("decisions", "the outlets (decisions, markers, log) need three different, non-empty names");
        }
        Ok(c)
    }
}

/// One input stream: its inlet, its fields by channel, its place among samples of one time.
struct Input {
    stream: &'static str,
    inlet: Inlet,
    labels: Vec<String>,
    order: u8,
    name: String,
    kind: String,
    rate: f64,
    /// The last sample's time (on this machine's clock) and when it came, and whether the
    /// stream is stale now.
    last: Option<(f64, f64)>,
    stale: bool,
    /// The clock offset added to the sender's time stamps, and when it was measured.
    offset: f64,
    offset_at: f64,
    /// Samples pulled, and as many at the last health report.
    count: u64,
    count_before: u64,
    /// The first sample's time.
    first: Option<f64>,
}

/// What happened to an input stream: (event, stream, detail).
type StreamEvent = (&'static str, &'static str, String);

impl Input {
    /// Of a regular stream, how many samples its nominal rate says should have come between its
    /// first and its last and did not (a tracker's dropped samples, an unplugged one's).
    fn dropped(&self) -> u64 {
        match (self.first, self.last) {
            (Some(first), Some((last, _))) if self.rate > 0.0 => {
                let due = (self.rate * (last - first)).round() + 1.0;
                (due - self.count as f64).max(0.0) as u64
            }
            _ => 0,
        }
    }

    /// What the chunk just pulled (the first and last of its time stamps; none: nothing came),
    /// at `now`, says of the stream's health.
    fn health(&mut self, chunk: Option<(f64, f64)>, now: f64, c: &LslConfig, events: &mut Vec<StreamEvent>) {
        let Some((first, last)) = chunk else {
            // A stream that has sent nothing yet is waited for.
            let Some((_, at)) = self.last else { return };
            let quiet = now - at;
            if self.rate > 0.0 && !self.stale && quiet > c.stale_after {
                self.stale = true;
                events.push(("stale", self.stream, format!("no sample for {quiet:.3} s")));
            }
            return;
        };
        if self.stale {
            self.stale = false;
            events.push(("resumed", self.stream, format!("samples again from t = {first}")));
        }
        if let Some((t, at)) = self.last {
            let moved = (first - t) - (now - at);
            if moved.abs() > c.jump_after {
                events.push((
                    "clock_jump",
                    self.stream,
                    format!("its time stamps moved {moved:+.3} s beyond their arrival"),
                ));
            }
        }
        self.last = Some((last, now));
    }
}

/// The session's XDF recording: the writer, and per stream (inputs, then the decisions and the
/// markers) its first and last time stamps and count, for its footer.
struct Recorder {
    xdf: XdfWriter<std::fs::File>,
    seen: Vec<(f64, f64, u64)>,
}

impl Recorder {
    fn saw(&mut self, id: u32, times: impl Iterator<Item = f64>) {
        let s = &mut self.seen[id as usize - 1];
        for t in times {
            if s.2 == 0 {
                s.0 = t;
            }
            s.1 = t;
            s.2 += 1;
        }
    }

    fn numbers(&mut self, id: u32, samples: &[(f64, Vec<f64>)]) -> std::io::Result<()> {
        self.saw(id, samples.iter().map(|s| s.0));
        self.xdf.numbers(id, samples)
    }

    fn strings(&mut self, id: u32, samples: &[(f64, String)]) -> std::io::Result<()> {
        self.saw(id, samples.iter().map(|s| s.0));
        self.xdf.strings(id, samples)
    }

    fn footers(&mut self) -> std::io::Result<()> {
        for (k, (first, last, count)) in self.seen.clone().into_iter().enumerate() {
            self.xdf.footer(k as u32 + 1, first, last, count)?;
        }
        Ok(())
    }
}

/// The channel labels of a stream's description (`desc/channels/channel/label`), else `ch1..`.
fn labels(info: &StreamInfo) -> Vec<String> {
    let xml = info.xml();
    let found: Vec<String> = roxmltree::Document::parse(&xml)
        .ok()
        .map(|doc| {
            doc.descendants()
                .filter(|n| n.has_tag_name("channel"))
                .map(|c| {
                    c.children().find(|n| n.has_tag_name("label")).and_then(|l| l.text()).unwrap_or("").to_string()
                })
                .collect()
        })
        .unwrap_or_default();
    if found.len() == info.channel_count() {
        found
    } else {
        (1..=info.channel_count()).map(|k| format!("ch{k}")).collect()
    }
}

/// The one stream that `find` names: none (waited for up to the timeout), or an error when two
/// answer it (a second is looked for a second longer, so that the session never reads the
/// wrong one of two trackers).
fn resolve_one(lsl: &Lsl, stream: &str, find: &Find, c: &LslConfig) -> Result<Option<StreamInfo>> {
    let (prop, value) = find.property().expect("checked when loaded");
    let failed = |e: uee_lsl::LslError| Error::failed(e.to_string());
    if lsl.resolve(prop, value, 1, c.resolve_timeout).map_err(failed)?.is_empty() {
        return Ok(None);
    }
    let mut found = lsl.resolve(prop, value, 2, 1.0).map_err(failed)?;
    if found.len() > 1 {
        let ids: Vec<String> =
            found.iter().map(|i| format!("{:?} (source id {:?})", i.name(), i.source_id())).collect();
        return Err(Error::failed(format!(
            "two {stream} streams have {prop} {value:?}: {}; name one by its source_id in --lsl-config",
            ids.join(" and ")
        )));
    }
    Ok(found.pop())
}

/// A numeric stream's labels, each a field of its stream (through `[signals.input]`), and the
/// fields it must give (the gaze's and the hand's x and y).
fn check_fields(
    stream: &str,
    name: &str,
    labels: &[String],
    input: &uee_embodiment::signals::recording::Input,
) -> Result<()> {
    let fields: Vec<Option<&str>> = labels.iter().map(|l| input.field_of(l)).collect();
    if let Some(k) = fields.iter().position(Option::is_none).filter(|_| !input.ignore_other_columns) {
        return Err(Error::failed(format!(
            "the {stream} stream {name:?}: channel {:?} is no field (label its channels x, y, pupil, ..., map them \
             under [signals.input.columns], or set signals.input.ignore_other_columns = true)",
            labels[k]
        )));
    }
    for need in ["x", "y"] {
        if !fields.contains(&Some(need)) {
            return Err(Error::failed(format!(
                "the {stream} stream {name:?} has no channel for {need} (its channels: {})",
                labels.join(", ")
            )));
        }
    }
    Ok(())
}

/// Resolves and opens the input streams, each checked: one stream for each, numbers for the
/// gaze and the hand (with their x and y), strings for the task.
fn open_inputs(lsl: &Lsl, c: &LslConfig, input: &uee_embodiment::signals::recording::Input) -> Result<Vec<Input>> {
    // The clock offset is added here, not by liblsl, so that the recording holds the senders'
    // own time stamps and the offsets apart.
    let processing = Processing { clocksync: false, dejitter: c.dejitter, monotonize: false };
    let mut out = Vec::new();
    for (stream, find, order) in [("task", &c.task, 0u8), ("hand", &c.hand, 1), ("gaze", &c.gaze, 2)] {
        let Some(info) = resolve_one(lsl, stream, find, c)? else {
            if c.optional.iter().any(|o| o == stream) {
                continue;
            }
            let (prop, value) = find.property().expect("checked when loaded");
            return Err(Error::failed(format!(
                "no {stream} stream with {prop} {value:?} on the network within {} s",
                c.resolve_timeout
            )));
        };
        let numeric = info.format().is_numeric();
        if (stream == "task") == numeric {
            let want = if stream == "task" { "strings (JSON objects)" } else { "numbers" };
            return Err(Error::failed(format!(
                "the {stream} stream {:?} has {:?} samples; it needs {want}",
                info.name(),
                info.format()
            )));
        }
        let mut inlet =
            Inlet::open(&info, 30, processing, c.resolve_timeout).map_err(|e| Error::failed(e.to_string()))?;
        // A resolved stream's info has no description; the inlet's has (the channel labels).
        let full = inlet.full_info(c.resolve_timeout).map_err(|e| Error::failed(format!("{stream} stream: {e}")))?;
        let (name, kind, rate) = (info.name(), info.kind(), info.nominal_rate());
        let labels = labels(&full);
        if numeric {
            check_fields(stream, &name, &labels, input)?;
        }
        let offset = if c.clock_sync {
            let measured = inlet.time_correction(c.resolve_timeout.max(1.0));
            measured.map_err(|e| Error::failed(format!("{stream} stream {name:?}: its clock offset: {e}")))?
        } else {
            0.0
        };
        let offset_at = lsl.local_clock();
        out.push(Input {
            stream,
            labels,
            inlet,
            order,
            name,
            kind,
            rate,
            last: None,
            stale: false,
            offset,
            offset_at,
            count: 0,
            count_before: 0,
            first: None,
        });
    }
    Ok(out)
}

/// The samples that have come on every inlet, as lines with their time and order.
fn pull(
    inputs: &mut [Input],
    held: &mut Vec<(f64, u8, Line)>,
    mut recorder: Option<&mut Recorder>,
    health: (f64, &LslConfig, &mut Vec<StreamEvent>),
) -> std::result::Result<(), (Ending, String)> {
    let (now, config, events) = health;
    let lost = |stream: &str, e: uee_lsl::LslError| (Ending::InputFailed, format!("{stream} stream: {e}"));
    let unrecorded = |e: std::io::Error| (Ending::LogFailed, format!("writing the XDF recording: {e}"));
    for (k, input) in inputs.iter_mut().enumerate() {
        let id = k as u32 + 1;
        if config.clock_sync && now - input.offset_at >= config.offset_every {
            // A measurement not ready yet keeps the last one.
            if let Ok(offset) = input.inlet.time_correction(0.0) {
                (input.offset, input.offset_at) = (offset, now);
                if let Some(r) = recorder.as_deref_mut() {
                    r.xdf.clock_offset(id, now, offset).map_err(unrecorded)?;
                }
            }
        }
        let offset = input.offset;
        // Each sample's time stamp and fields, recorded as pulled; the session's time is the
        // stamp on this machine's clock.
        let (stream, labels) = (input.stream, &input.labels);
        let samples: Vec<(f64, Vec<u8>)> = if input.inlet.is_numeric() {
            let mut chunk = Vec::new();
            input.inlet.pull_numbers(4096, &mut chunk).map_err(|e| lost(stream, e))?;
            if let Some(r) = recorder.as_deref_mut() {
                r.numbers(id, &chunk).map_err(unrecorded)?;
            }
            let at = |t: f64| t + offset;
            chunk.iter().map(|(t, v)| (at(*t), sample_line(stream, at(*t), labels, Ok(v)))).collect()
        } else {
            // In chunks of 64: liblsl makes a string for each place of a chunk, used or not.
            let mut chunk = Vec::new();
            loop {
                let before = chunk.len();
                input.inlet.pull_strings(64, &mut chunk).map_err(|e| lost(stream, e))?;
                if chunk.len() - before < 64 {
                    break;
                }
            }
            if let Some(r) = recorder.as_deref_mut() {
                r.strings(id, &chunk).map_err(unrecorded)?;
            }
            let at = |t: f64| t + offset;
            chunk.iter().map(|(t, text)| (at(*t), sample_line(stream, at(*t), labels, Err(text)))).collect()
        };
        input.health(samples.first().zip(samples.last()).map(|(a, b)| (a.0, b.0)), now, config, events);
        input.count += samples.len() as u64;
        input.first = input.first.or(samples.first().map(|s| s.0));
        held.extend(samples.into_iter().map(|(t, bytes)| (t, input.order, Line::Bytes(bytes))));
    }
    Ok(())
}

/// The time up to which every sample has come, at `now`: a regular stream's samples come in
/// order, so it has given all of its samples up to its last one's time; a marker stream may
/// still give samples up to `latency` ago. A stale regular stream, or one that has sent
/// nothing yet, is not waited for (its samples, when they come, are taken if they are not late).
fn settled(inputs: &[Input], now: f64, config: &LslConfig) -> f64 {
    let reached = |i: &Input| match i.last {
        Some((t, _)) if i.rate > 0.0 && !i.stale => Some(t),
        _ if i.rate > 0.0 => None,
        _ => Some(now - config.latency),
    };
    inputs.iter().filter_map(reached).reduce(f64::min).unwrap_or(now - config.latency)
}

/// Runs the session on LSL until `stop` is set (the caller's signal handler) or a stream
/// fails; then closes it with `stopped_as` (or the failure's ending) and its summary. A
/// session that cannot start (a stream refused, none found) is closed as `input_failed`, and
/// the error returned.
/// With `xdf`, the session is recorded there as XDF: every input stream as pulled, the
/// decisions and the markers as pushed, the configuration in the file header; a footer for each
/// stream when it ends.
pub fn run(
    session: &Arc<Mutex<LiveSession>>,
    config: &LslConfig,
    xdf: Option<std::fs::File>,
    stop: &Stop,
    dashboard: Option<(SocketAddr, UrlTold<'_>)>,
    mut rejected: impl FnMut(usize, &str),
) -> Result<LinesEnded> {
    let started = start(session, config, xdf).and_then(|(lsl, inputs, out)| {
        let view = dashboard.map(|(addr, told)| view(session, &lsl, stop, addr, told)).transpose()?;
        Ok((lsl, inputs, out, view))
    });
    let (lsl, mut inputs, mut out, view) = match started {
        Ok(started) => started,
        Err(e) => {
            // The session ends before its first sample, its summary saying why.
            end(&mut lock(session), Ending::InputFailed, e.to_string());
            return Err(e);
        }
    };
    let mut held: Vec<(f64, u8, Line)> = Vec::new();
    let (mut n, mut health_at) = (0usize, lsl.local_clock());
    let failure = 'session: loop {
        if stop.flag.load(Ordering::SeqCst) {
            break None;
        }
        let mut events = Vec::new();
        if let Err(failed) =
            pull(&mut inputs, &mut held, out.recorder.as_mut(), (lsl.local_clock(), config, &mut events))
        {
            break Some(failed);
        }
        let hold = tell_view(view.as_ref(), &mut inputs, &mut out, &lsl, &mut health_at);
        for (event, about, detail) in events {
            out.mark(&format!("{event} {about}"), &lsl);
            let (event, about) = (event.into(), about.into());
            let note = SessionEvent { at: lsl.local_clock(), event, about, detail, hold };
            if let Err(e) = lock(session).note(note) {
                break 'session Some((Ending::LogFailed, e.to_string()));
            }
        }
        let due = settled(&inputs, lsl.local_clock(), config);
        held.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let ready = held.partition_point(|s| s.0 <= due);
        for (_, _, line) in held.drain(..ready).collect::<Vec<_>>() {
            if n == 0 {
                // With the first sample (a recorder connects once the streams are up).
                out.mark("start", &lsl);
            }
            n += 1;
            let stepped = lock(session).step(n, &line);
            let step = match stepped {
                Ok(step) => step,
                Err(e) => break 'session Some((Ending::LogFailed, format!("{e}; the session stopped at input {n}"))),
            };
            for d in &step.outputs {
                match out.decision(d, &lsl) {
                    Ok(true) => lock(session).delivered(),
                    Ok(false) => {}
                    Err(why) => break 'session Some((Ending::LogFailed, why)),
                }
            }
            if let Some(bad) = step.rejected {
                rejected(n, &bad.to_string());
            }
        }
        if let Err(why) = out.records(&lsl) {
            break Some((Ending::LogFailed, why));
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let (ended, why) = failure
        .or_else(|| stop.how.lock().unwrap_or_else(|p| p.into_inner()).take())
        .unwrap_or((Ending::Interrupted, "stopped".into()));
    let closed = out.close(session, ended, why, &lsl);
    if let Some((dashboard, _)) = view {
        dashboard.linger();
    }
    Ok(closed)
}

/// Told the dashboard's URL once it serves.
pub type UrlTold<'a> = &'a mut dyn FnMut(&str);

/// How a session on LSL is stopped from outside (a signal handler, the dashboard): the flag,
/// and the ending to write.
#[derive(Clone, Default)]
pub struct Stop {
    pub flag: Arc<AtomicBool>,
    pub how: Arc<Mutex<Option<(Ending, String)>>>,
}

impl Stop {
    /// Stops the session, ending it as `ended`.
    pub fn stop(&self, ended: Ending, why: String) {
        *self.how.lock().unwrap_or_else(|p| p.into_inner()) = Some((ended, why));
        self.flag.store(true, Ordering::SeqCst);
    }
}

/// The session's dashboard, its controls ending the session through `stop`; its URL told.
fn view(
    session: &Arc<Mutex<LiveSession>>,
    lsl: &Lsl,
    stop: &Stop,
    addr: SocketAddr,
    told: &mut dyn FnMut(&str),
) -> Result<(Dashboard, Arc<Controls>)> {
    let (clock, ender) = (lsl.clone(), stop.clone());
    let viewed = dashboard::attach(
        session,
        addr,
        Box::new(move || clock.local_clock()),
        Box::new(move || ender.stop(Ending::Ended, "ended from the dashboard".into())),
    )?;
    told(viewed.0.url());
    Ok(viewed)
}

/// One stream's health on the dashboard.
#[derive(serde::Serialize)]
struct StreamHealth<'a> {
    stream: &'a str,
    name: &'a str,
    rate: f64,
    samples: u64,
    /// Of a regular stream, the samples its nominal rate says should have come and did not.
    dropped: u64,
    offset_ms: f64,
    stale: bool,
}

#[derive(serde::Serialize)]
struct Health<'a> {
    streams: Vec<StreamHealth<'a>>,
}

#[derive(serde::Serialize)]
struct HealthFrame<'a> {
    health: Health<'a>,
}

/// Tells the dashboard, if any, what the streams hold and (every second) their health, and
/// sends its markers; whether the session holds now (a stale stream, or paused).
fn tell_view(
    view: Option<&(Dashboard, Arc<Controls>)>,
    inputs: &mut [Input],
    out: &mut Outputs,
    lsl: &Lsl,
    health_at: &mut f64,
) -> bool {
    let streams_hold = inputs.iter().any(|i| i.stale);
    let Some((dashboard, controls)) = view else { return streams_hold };
    controls.set_held_by_streams(streams_hold);
    for m in controls.take_marks() {
        out.mark(&m, lsl);
    }
    let now = lsl.local_clock();
    if now - *health_at >= 1.0 {
        let dt = now - *health_at;
        let streams = inputs
            .iter()
            .map(|i| StreamHealth {
                stream: i.stream,
                name: &i.name,
                rate: (i.count - i.count_before) as f64 / dt,
                samples: i.count,
                dropped: i.dropped(),
                offset_ms: i.offset * 1000.0,
                stale: i.stale,
            })
            .collect();
        dashboard.publish(serde_json::to_string(&HealthFrame { health: Health { streams } }).unwrap_or_default());
        inputs.iter_mut().for_each(|i| i.count_before = i.count);
        *health_at = now;
    }
    streams_hold || controls.paused()
}

/// The session's streams found and opened, its outlets and recording made.
fn start(
    session: &Mutex<LiveSession>,
    config: &LslConfig,
    xdf: Option<std::fs::File>,
) -> Result<(Lsl, Vec<Input>, Outputs)> {
    if !lock(session).controller().takes_samples() {
        return Err(Error::usage(
            "uee control --lsl takes raw samples: its --config needs [signals] (and [calibration])".to_string(),
        ));
    }
    let lsl = Lsl::load().map_err(|e| Error::failed(e.to_string()))?;
    let input = lock(session).controller().config().signals.as_ref().map(|o| o.input.clone()).unwrap_or_default();
    let inputs = open_inputs(&lsl, config, &input)?;
    let out = Outputs::open(&lsl, config, session, &inputs, xdf)?;
    Ok((lsl, inputs, out))
}

/// What the session publishes and records.
struct Outputs {
    decisions: Outlet,
    markers: Outlet,
    log: Outlet,
    /// The session's records since they were last published.
    records: std::sync::Arc<Mutex<Vec<String>>>,
    recorder: Option<Recorder>,
    /// The recording's stream ids of the decisions, the markers and the log.
    ids: (u32, u32, u32),
    types: usize,
}

impl Outputs {
    fn open(
        lsl: &Lsl,
        config: &LslConfig,
        session: &Mutex<LiveSession>,
        inputs: &[Input],
        xdf: Option<std::fs::File>,
    ) -> Result<Self> {
        let types = lock(session).controller().config().controller.types.len();
        let channels = decision_channels(types);
        let labels: Vec<&str> = channels.iter().map(String::as_str).collect();
        let fail = |e: uee_lsl::LslError| Error::failed(e.to_string());
        let info = lsl
            .stream_info(&config.decisions, "Control", &labels, 0.0, Format::Double64, "uee-decisions")
            .map_err(fail)?;
        let decisions = Outlet::new(&info).map_err(fail)?;
        let info = lsl
            .stream_info(&config.markers, "Markers", &["marker"], 0.0, Format::String, "uee-markers")
            .map_err(fail)?;
        let markers = Outlet::new(&info).map_err(fail)?;
        let info = lsl.stream_info(&config.log, "Log", &["record"], 0.0, Format::String, "uee-log").map_err(fail)?;
        let log = Outlet::new(&info).map_err(fail)?;
        let records = std::sync::Arc::new(Mutex::new(Vec::new()));
        let queue = std::sync::Arc::clone(&records);
        lock(session).on_record(Box::new(move |r, _| queue.lock().unwrap_or_else(|p| p.into_inner()).push(r.into())));
        let recorder = match xdf {
            Some(file) => Some(
                recorder(file, session, inputs, (config, &labels))
                    .map_err(|e| Error::failed(format!("the XDF recording: {e}")))?,
            ),
            None => None,
        };
        let n = inputs.len() as u32;
        Ok(Self { decisions, markers, log, records, recorder, ids: (n + 1, n + 2, n + 3), types })
    }

    /// Publishes and records a decision: whether it was delivered, or why the recording failed.
    fn decision(&mut self, d: &LiveOutput, lsl: &Lsl) -> std::result::Result<bool, String> {
        let (values, at) = (decision_values(d, self.types), lsl.local_clock());
        let delivered = self.decisions.push_numbers(&values, at).is_ok();
        if let Some(r) = self.recorder.as_mut() {
            r.numbers(self.ids.0, &[(at, values)]).map_err(|e| format!("writing the XDF recording: {e}"))?;
        }
        let marker = if d.error.is_some() {
            Some("hold")
        } else if d.choice_step {
            Some("choice")
        } else {
            None
        };
        if let Some(m) = marker {
            self.mark(m, lsl);
        }
        Ok(delivered)
    }

    /// Publishes and records the log's records written since the last call.
    fn records(&mut self, lsl: &Lsl) -> std::result::Result<(), String> {
        let records = std::mem::take(&mut *self.records.lock().unwrap_or_else(|p| p.into_inner()));
        if records.is_empty() {
            return Ok(());
        }
        let at = lsl.local_clock();
        for r in &records {
            let _ = self.log.push_string(r, at);
        }
        if let Some(rec) = self.recorder.as_mut() {
            let samples: Vec<(f64, String)> = records.into_iter().map(|r| (at, r)).collect();
            rec.strings(self.ids.2, &samples).map_err(|e| format!("writing the XDF recording: {e}"))?;
        }
        Ok(())
    }

    /// Pushes a marker, and records it.
    fn mark(&mut self, marker: &str, lsl: &Lsl) {
        let at = lsl.local_clock();
        let _ = self.markers.push_string(marker, at);
        if let Some(r) = self.recorder.as_mut() {
            // A failed write shows at the next samples' write, which ends the session.
            let _ = r.strings(self.ids.1, &[(at, marker.to_string())]);
        }
    }

    /// Ends the session: the `end` marker, the recording's footers, the summary.
    fn close(mut self, session: &Mutex<LiveSession>, ended: Ending, why: String, lsl: &Lsl) -> LinesEnded {
        self.mark("end", lsl);
        let signalled = matches!(ended, Ending::Interrupted | Ending::Terminated | Ending::Hangup | Ending::Ended);
        let stopped = (!signalled).then(|| why.clone());
        let (summary, mut unlogged) = end(&mut lock(session), ended, why);
        // The summary goes out as the log's last record, and into the recording before its
        // footers.
        let recorded = self.records(lsl);
        let footers = self.recorder.as_mut().map_or(Ok(()), Recorder::footers).map_err(|e| e.to_string());
        if let Err(e) = recorded.and(footers) {
            let note = format!("the XDF recording's end was not written: {e}");
            unlogged = Some(unlogged.map_or(note.clone(), |u| format!("{u}; {note}")));
        }
        LinesEnded { summary, unlogged, stopped }
    }
}

/// The recording's file header (uee's version, the session's configuration as JSON) and its
/// streams' headers: the inputs, the decisions, the markers.
fn recorder(
    file: std::fs::File,
    session: &Mutex<LiveSession>,
    inputs: &[Input],
    (lsl_config, decisions): (&LslConfig, &[&str]),
) -> std::io::Result<Recorder> {
    let config = serde_json::to_string(lock(session).controller().config()).unwrap_or_default();
    let version = env!("CARGO_PKG_VERSION");
    let extra = format!("<uee><version>{version}</version><config>{}</config></uee>", xml_escape(&config));
    let mut xdf = XdfWriter::new(file, &extra)?;
    for (k, input) in inputs.iter().enumerate() {
        let labels: Vec<&str> = input.labels.iter().map(String::as_str).collect();
        let (name, kind, rate, strings) = (&input.name, &input.kind, input.rate, !input.inlet.is_numeric());
        xdf.stream(
            k as u32 + 1,
            &StreamHeader { name, kind, labels: &labels, rate, strings, source_id: input.stream },
        )?;
    }
    let n = inputs.len() as u32;
    let ours = |name, kind, labels, strings| StreamHeader { name, kind, labels, rate: 0.0, strings, source_id: name };
    xdf.stream(n + 1, &ours(&lsl_config.decisions, "Control", decisions, false))?;
    xdf.stream(n + 2, &ours(&lsl_config.markers, "Markers", &["marker"], true))?;
    xdf.stream(n + 3, &ours(&lsl_config.log, "Log", &["record"], true))?;
    // The offsets measured at the start, before any sample.
    if lsl_config.clock_sync {
        for (k, input) in inputs.iter().enumerate() {
            xdf.clock_offset(k as u32 + 1, input.offset_at, input.offset)?;
        }
    }
    Ok(Recorder { xdf, seen: vec![(0.0, 0.0, 0); inputs.len() + 3] })
}
