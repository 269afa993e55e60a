//! A session's XDF recording (`uee control --lsl --xdf`, or LabRecorder's of the session's
//! streams from its start) as a session log: its `Log` stream holds the log's records, one a
//! sample, so `uee replay` re-runs it and `uee fit` reads it as it does the log. Replaying a
//! recording also checks it against itself: the input samples it holds are those the log
//! took, line for line, and the decisions it holds those the log's steps made.

use std::path::Path;

use uee_embodiment::signals::xdf::{self, XdfStream, XdfValues};
use uee_embodiment::{verify_log, LogRecord, ReplayError, Verified};

use crate::{Error, Result};
use uee_embodiment::LiveOutput;

/// Whether the file begins as an XDF file does.
pub fn is_xdf(path: &Path) -> bool {
    use std::io::Read;
    let mut magic = [0u8; 4];
    std::fs::File::open(path).and_then(|mut f| f.read_exact(&mut magic)).is_ok() && &magic == b"XDF:"
}

/// The streams of an XDF file.
pub fn streams(path: &Path) -> Result<Vec<XdfStream>> {
    let shown = path.display();
    let bytes = std::fs::read(path).map_err(|e| Error::usage(format!("{shown}: {e}")))?;
    xdf::read(&bytes).map_err(|e| Error::usage(format!("{shown}: {e}")))
}

/// The session log a recording holds: its one stream of type `Log`, a record a sample.
pub fn log_text(streams: &[XdfStream], shown: &str) -> Result<String> {
    let logs: Vec<&XdfStream> = streams.iter().filter(|s| s.kind == "Log").collect();
    let log = match logs.as_slice() {
        [one] => *one,
        [] => {
            return Err(Error::usage(format!(
                "{shown}: no stream of type Log: the recording does not hold a session's log (record uee's uee-log stream with the others)"
            )))
        }
        _ => return Err(Error::usage(format!("{shown}: {} streams of type Log; a recording holds one session", logs.len()))),
    };
    let XdfValues::Strings(records) = &log.values else {
        return Err(Error::usage(format!("{shown}: stream {:?} (type Log) holds numbers, not records", log.name)));
    };
    let mut text = String::with_capacity(records.iter().map(|r| r.len() + 1).sum());
    for r in records {
        text.push_str(r);
        text.push('\n');
    }
    Ok(text)
}

/// Re-runs the session a recording holds and checks the recording against it.
pub fn replay(path: &Path) -> Result<Verified> {
    let shown = path.display().to_string();
    let streams = streams(path)?;
    let text = log_text(&streams, &shown)?;
    let verified = verify_log(text.as_bytes()).map_err(|e| match e {
        e @ ReplayError::Incomplete { .. } => Error::Incomplete(format!("{shown}: {e}")),
        e @ ReplayError::Read(_) => Error::usage(format!("{shown}: {e}")),
        e => Error::failed(format!("{shown}: {e}")),
    });
    // A log that verifies, whole or not, is checked against the streams beside it.
    if matches!(verified, Ok(_) | Err(Error::Incomplete(_))) {
        agrees(&streams, &text).map_err(|why| Error::failed(format!("{shown}: {why}")))?;
    }
    verified
}

/// What the log's steps took and gave: each input stream's lines (time, bytes), and every
/// decision's channel values.
struct Logged {
    lines: Vec<(String, f64, Vec<u8>)>,
    decisions: Vec<Vec<f64>>,
    types: usize,
}

fn logged(text: &str) -> std::result::Result<Logged, String> {
    let mut out = Logged { lines: Vec::new(), decisions: Vec::new(), types: 0 };
    for (n, line) in text.lines().enumerate() {
        let Ok(record) = serde_json::from_str::<LogRecord>(line) else { continue };
        match record {
            LogRecord::Header(h) => out.types = h.config.controller.types.len(),
            LogRecord::Step(step) => {
                let Ok(uee_embodiment::Line::Bytes(bytes)) = step.input_line() else { continue };
                #[derive(serde::Deserialize)]
                struct Stamped {
                    stream: String,
                    t: f64,
                }
                let s: Stamped = serde_json::from_slice(&bytes)
                    .map_err(|e| format!("the log's record {}: its input is no sample of a stream: {e}", n + 1))?;
                out.lines.push((s.stream, s.t, bytes));
                out.decisions.extend(step.outputs.iter().map(|d| decision_values(d, out.types)));
            }
            _ => {}
        }
    }
    Ok(out)
}

/// Both NaN, or equal.
fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x == y || (x.is_nan() && y.is_nan()))
}

/// The recording's input samples are the lines the log took (those still held when the session
/// ended, the latest, excepted), and its decisions the log's.
fn agrees(streams: &[XdfStream], text: &str) -> std::result::Result<(), String> {
    let log = logged(text)?;
    for s in streams.iter().filter(|s| ["gaze", "hand", "task"].contains(&s.source_id.as_str())) {
        let stream = s.source_id.as_str();
        let mut recorded = recorded_lines(s, stream);
        let mut taken: Vec<(f64, &[u8])> =
            log.lines.iter().filter(|l| l.0 == stream).map(|l| (l.1, l.2.as_slice())).collect();
        recorded.sort_by(|a, b| a.0.total_cmp(&b.0));
        taken.sort_by(|a, b| a.0.total_cmp(&b.0));
        if taken.len() > recorded.len() {
            return Err(format!(
                "the log took {} {stream} samples, the recording holds {}",
                taken.len(),
                recorded.len()
            ));
        }
        if let Some(k) = (0..taken.len()).find(|&k| taken[k].1 != recorded[k].1.as_slice()) {
            return Err(format!(
                "{stream} sample {k} by time: the recording's is {}, the log took {}",
                String::from_utf8_lossy(&recorded[k].1),
                String::from_utf8_lossy(taken[k].1)
            ));
        }
    }
    let decisions = streams.iter().find(|s| s.kind == "Control" && s.labels == decision_channels(log.types));
    if let Some(d) = decisions {
        let XdfValues::Numbers(v) = &d.values else { return Ok(()) };
        let rows: Vec<&[f64]> = v.chunks(d.channel_count.max(1)).collect();
        if rows.len() != log.decisions.len() {
            return Err(format!("the recording holds {} decisions, the log {}", rows.len(), log.decisions.len()));
        }
        if let Some(k) = (0..rows.len()).find(|&k| !same(rows[k], &log.decisions[k])) {
            return Err(format!("decision {k}: the recording's is {:?}, the log's {:?}", rows[k], log.decisions[k]));
        }
    }
    Ok(())
}

/// A recorded input stream's samples as the session's lines (time, bytes), as they were taken.
fn recorded_lines(s: &XdfStream, stream: &str) -> Vec<(f64, Vec<u8>)> {
    let times = s.local_times();
    let n = s.channel_count.max(1);
    times
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            let line = match &s.values {
                XdfValues::Numbers(v) => sample_line(stream, t, &s.labels, Ok(&v[k * n..(k + 1) * n])),
                XdfValues::Strings(v) => sample_line(stream, t, &s.labels, Err(&v[k * n])),
            };
            (t, line)
        })
        .collect()
}

/// A pulled sample as the session's input line: a numeric stream's values by their labels (a
/// non-finite one is missing), or a marker's JSON object (any other text is `{"marker": text}`);
/// its `stream` and `t` (the time stamp on this machine's clock) are the sample's own.
pub(crate) fn sample_line(
    stream: &str,
    t: f64,
    labels: &[String],
    sample: std::result::Result<&[f64], &str>,
) -> Vec<u8> {
    let mut object = match sample {
        Ok(values) => {
            let number = |v: f64| serde_json::Number::from_f64(v).map_or(serde_json::Value::Null, Into::into);
            labels.iter().cloned().zip(values.iter().map(|&v| number(v))).collect()
        }
        Err(text) => match serde_json::from_str::<serde_json::Value>(text) {
            Ok(serde_json::Value::Object(m)) => m,
            _ => [("marker".to_string(), serde_json::Value::String(text.to_string()))].into_iter().collect(),
        },
    };
    object.insert("stream".into(), stream.into());
    object.insert("t".into(), t.into());
    serde_json::to_vec(&object).unwrap_or_default()
}

/// The decisions' channels: the step's time, the setting, its gain and mapping (0-2), whether
/// it changed, whether it was a choice step, whether it was held on bad input, the posterior
/// over embodiment (3) and over the types, and G of each of the 9 settings at choice steps
/// (NaN elsewhere, and for settings not admissible).
pub(crate) fn decision_channels(types: usize) -> Vec<String> {
    let mut c: Vec<String> =
        ["t", "setting", "gain", "mapping", "changed", "choice_step", "held", "q_E_low", "q_E_mid", "q_E_high"]
            .map(String::from)
            .to_vec();
    c.extend((0..types).map(|k| format!("q_W{k}")));
    c.extend((0..9).map(|s| format!("G{s}")));
    c
}

pub(crate) fn decision_values(d: &LiveOutput, types: usize) -> Vec<f64> {
    let flag = |b: bool| f64::from(u8::from(b));
    let mut v = vec![d.t, d.setting as f64, (d.setting / 3) as f64, (d.setting % 3) as f64];
    v.extend([flag(d.changed), flag(d.choice_step), flag(d.error.is_some() || d.held)]);
    let belief =
        |k: &str, n: usize| d.belief.as_ref().and_then(|b| b.get(k)).cloned().unwrap_or_else(|| vec![f64::NAN; n]);
    v.extend(belief("E", 3).into_iter().chain(std::iter::repeat(f64::NAN)).take(3));
    v.extend(belief("W", types).into_iter().chain(std::iter::repeat(f64::NAN)).take(types));
    v.extend((0..9).map(|s| d.g.as_ref().and_then(|g| g.get(&s.to_string())).copied().unwrap_or(f64::NAN)));
    v
}
