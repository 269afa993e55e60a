//! A live session on the Lab Streaming Layer (`uee control --lsl`): the gaze, hand and task
//! streams resolved and pulled in chunks, merged in time order into the session's sample lines
//! (so its log holds them and `uee replay` re-runs it), each decision published on an outlet of
//! its own and the session's events on a marker stream, for the device and LabRecorder.
//!
//! A numeric stream's channels are fields by their labels (`desc/channels/channel/label`,
//! through `[signals.input.columns]` as a CSV header is; a non-finite value is a missing one),
//! a marker stream's samples are JSON objects (`{"kind": "target", "id": 3, ...}`), as in an XDF
//! recording. Samples are held `latency` seconds after their time stamps, so that those of the
//! three streams are taken in time order; one later still than that is refused as time going
//! back (a held decision, in the log).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Duration;

use serde::Deserialize;
use uee_embodiment::{Ending, Line, LiveOutput, LiveSession};
use uee_lsl::{Format, Inlet, Lsl, Outlet, Processing, StreamInfo};

use crate::live::{end, lock, LinesEnded};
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
    /// Put the senders' time stamps on this machine's clock (LSL's clock offset), and smooth
    /// the time stamps of regular streams.
    pub clock_sync: bool,
    pub dejitter: bool,
    /// How long a sample is held for the other streams' samples of its time (s).
    pub latency: f64,
    /// The names of the outlets uee publishes.
    pub decisions: String,
    pub markers: String,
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
            latency: 0.1,
            decisions: "uee-decisions".into(),
            markers: "uee-markers".into(),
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
        if c.decisions.is_empty() || c.markers.is_empty() || c.decisions == c.markers {
            return bad("decisions", "the outlets need two different, non-empty names");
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

/// Resolves and opens the input streams.
fn open_inputs(lsl: &Lsl, c: &LslConfig) -> Result<Vec<Input>> {
    let processing = Processing { clocksync: c.clock_sync, dejitter: c.dejitter, monotonize: false };
    let mut out = Vec::new();
    for (stream, find, order) in [("task", &c.task, 0u8), ("hand", &c.hand, 1), ("gaze", &c.gaze, 2)] {
        let (prop, value) = find.property().expect("checked when loaded");
        let found = lsl.resolve(prop, value, 1, c.resolve_timeout).map_err(|e| Error::failed(e.to_string()))?;
        let Some(info) = found.into_iter().next() else {
            if c.optional.iter().any(|o| o == stream) {
                continue;
            }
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
        out.push(Input { stream, labels: labels(&full), inlet, order });
    }
    Ok(out)
}

/// A pulled sample as the session's input line.
fn line(stream: &str, t: f64, fields: serde_json::Map<String, serde_json::Value>) -> Line {
    let mut object = serde_json::Map::new();
    object.insert("stream".into(), stream.into());
    object.insert("t".into(), t.into());
    object.extend(fields);
    Line::Bytes(serde_json::to_vec(&object).unwrap_or_default())
}

/// The samples that have come on every inlet, as lines with their time and order.
fn pull(inputs: &mut [Input], held: &mut Vec<(f64, u8, Line)>) -> std::result::Result<(), String> {
    for input in inputs {
        if input.inlet.is_numeric() {
            let mut chunk = Vec::new();
            input.inlet.pull_numbers(4096, &mut chunk).map_err(|e| format!("{} stream: {e}", input.stream))?;
            for (t, values) in chunk {
                let fields = input
                    .labels
                    .iter()
                    .zip(values)
                    .map(|(l, v)| {
                        (l.clone(), serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, Into::into))
                    })
                    .collect();
                held.push((t, input.order, line(input.stream, t, fields)));
            }
        } else {
            let mut chunk = Vec::new();
            input.inlet.pull_strings(4096, &mut chunk).map_err(|e| format!("{} stream: {e}", input.stream))?;
            for (t, text) in chunk {
                let fields = match serde_json::from_str::<serde_json::Value>(&text) {
                    Ok(serde_json::Value::Object(m)) => m,
                    _ => [("marker".to_string(), serde_json::Value::String(text))].into_iter().collect(),
                };
                held.push((t, input.order, line(input.stream, t, fields)));
            }
        }
    }
    Ok(())
}

/// The decisions' channels: the step's time, the setting, its gain and mapping (0-2), whether
/// it changed, whether it was a choice step, whether it was held on bad input, the posterior
/// over embodiment (3) and over the types, and G of each of the 9 settings at choice steps
/// (NaN elsewhere, and for settings not admissible).
fn decision_channels(types: usize) -> Vec<String> {
    let mut c: Vec<String> =
        ["t", "setting", "gain", "mapping", "changed", "choice_step", "held", "q_E_low", "q_E_mid", "q_E_high"]
            .map(String::from)
            .to_vec();
    c.extend((0..types).map(|k| format!("q_W{k}")));
    c.extend((0..9).map(|s| format!("G{s}")));
    c
}

fn decision_values(d: &LiveOutput, types: usize) -> Vec<f64> {
    let flag = |b: bool| f64::from(u8::from(b));
    let mut v = vec![d.t, d.setting as f64, (d.setting / 3) as f64, (d.setting % 3) as f64];
    v.extend([flag(d.changed), flag(d.choice_step), flag(d.error.is_some())]);
    let belief =
        |k: &str, n: usize| d.belief.as_ref().and_then(|b| b.get(k)).cloned().unwrap_or_else(|| vec![f64::NAN; n]);
    v.extend(belief("E", 3).into_iter().chain(std::iter::repeat(f64::NAN)).take(3));
    v.extend(belief("W", types).into_iter().chain(std::iter::repeat(f64::NAN)).take(types));
    v.extend((0..9).map(|s| d.g.as_ref().and_then(|g| g.get(&s.to_string())).copied().unwrap_or(f64::NAN)));
    v
}

/// Runs the session on LSL until `stop` is set (the caller's signal handler) or a stream
/// fails; then closes it with `stopped_as` (or the failure's ending) and its summary.
pub fn run(
    session: &Mutex<LiveSession>,
    config: &LslConfig,
    stop: &AtomicBool,
    stopped_as: &Mutex<Option<(Ending, String)>>,
    mut rejected: impl FnMut(usize, &str),
) -> Result<LinesEnded> {
    let lsl = Lsl::load().map_err(|e| Error::failed(e.to_string()))?;
    let mut inputs = open_inputs(&lsl, config)?;
    let types = lock(session).controller().config().controller.types.len();
    let channels = decision_channels(types);
    let labels: Vec<&str> = channels.iter().map(String::as_str).collect();
    let fail = |e: uee_lsl::LslError| Error::failed(e.to_string());
    let info =
        lsl.stream_info(&config.decisions, "Control", &labels, 0.0, Format::Double64, "uee-decisions").map_err(fail)?;
    let mut decisions = Outlet::new(&info).map_err(fail)?;
    let info =
        lsl.stream_info(&config.markers, "Markers", &["marker"], 0.0, Format::String, "uee-markers").map_err(fail)?;
    let mut markers = Outlet::new(&info).map_err(fail)?;
    let mut held: Vec<(f64, u8, Line)> = Vec::new();
    let mut n = 0usize;
    let failure = loop {
        if stop.load(Ordering::SeqCst) {
            break None;
        }
        if let Err(why) = pull(&mut inputs, &mut held) {
            break Some((Ending::InputFailed, why));
        }
        let due = lsl.local_clock() - config.latency;
        held.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let ready = held.partition_point(|s| s.0 <= due);
        for (_, _, line) in held.drain(..ready).collect::<Vec<_>>() {
            if n == 0 {
                // With the first sample (a recorder connects once the streams are up).
                let _ = markers.push_string("start", lsl.local_clock());
            }
            n += 1;
            let stepped = lock(session).step(n, &line);
            let step = match stepped {
                Ok(step) => step,
                Err(e) => {
                    return Ok(close(
                        session,
                        Ending::LogFailed,
                        format!("{e}; the session stopped at input {n}"),
                        &mut markers,
                        &lsl,
                    ))
                }
            };
            for d in &step.outputs {
                if decisions.push_numbers(&decision_values(d, types), lsl.local_clock()).is_ok() {
                    lock(session).delivered();
                }
                let marker = if d.error.is_some() {
                    Some("hold")
                } else if d.choice_step {
                    Some("choice")
                } else {
                    None
                };
                if let Some(m) = marker {
                    let _ = markers.push_string(m, lsl.local_clock());
                }
            }
            if let Some(bad) = step.rejected {
                rejected(n, &bad.to_string());
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    };
    let (ended, why) = failure
        .or_else(|| stopped_as.lock().unwrap_or_else(|p| p.into_inner()).take())
        .unwrap_or((Ending::Interrupted, "stopped".into()));
    Ok(close(session, ended, why, &mut markers, &lsl))
}

/// Ends the session: the `end` marker, the summary.
fn close(session: &Mutex<LiveSession>, ended: Ending, why: String, markers: &mut Outlet, lsl: &Lsl) -> LinesEnded {
    let _ = markers.push_string("end", lsl.local_clock());
    let stopped =
        (ended != Ending::Interrupted && ended != Ending::Terminated && ended != Ending::Hangup).then(|| why.clone());
    let (summary, unlogged) = end(&mut lock(session), ended, why);
    LinesEnded { summary, unlogged, stopped }
}
