//! Recorded sessions from files: `uee control` session logs, and rows in CSV or JSON lines.
//!
//! A row (one step of one operator): `operator` (text or integer), optional `t` (seconds,
//! increasing within an operator), `setting` (0..9: the setting in force while the row's signals
//! were recorded), and either the five bins `pupil`, `gte`, `ghlt`, `lat` (0..=2) and `task`
//! (0 success, 1 error), or the raw signals `pupil_diameter`, `gaze_entropy`, `gaze_hand_lead`,
//! `look_ahead_ratio` (numbers, mapped to bins by a `[calibration]`) and `task_success`
//! (true/false or 1/0). Rows of several operators may interleave; each operator's rows are its
//! steps in file order. In a session log the setting of a step is the one in force when its line
//! came in: the config's `start_setting` for the first, then the decision of the line before.

use std::collections::HashMap;
use std::path::Path;

use serde::Deserialize;
use uee_embodiment::{Calibration, LiveConfig, LogRecord, Observation, Setting};

use super::{PilotSession, PilotStep};

/// What a file held: its sessions, and what was skipped (a torn last record of a log).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Loaded {
    pub sessions: Vec<PilotSession>,
    pub notes: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {why}", if *line == 0 { origin.clone() } else { format!("{origin}:{line}") })]
pub struct DataError {
    pub origin: String,
    /// 1-based; 0 for the file as a whole.
    pub line: usize,
    pub why: String,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash, Deserialize)]
#[serde(untagged)]
enum OperatorId {
    Number(u64),
    Text(String),
}

impl OperatorId {
    fn text(&self) -> String {
        match self {
            Self::Number(n) => n.to_string(),
            Self::Text(t) => t.clone(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(untagged)]
enum Success {
    Flag(bool),
    Number(u8),
    Text(TextFlag),
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum TextFlag {
    True,
    False,
}

/// One row as written, before it is checked.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct Row {
    operator: OperatorId,
    #[serde(default)]
    t: Option<f64>,
    setting: usize,
    #[serde(default)]
    pupil: Option<usize>,
    #[serde(default)]
    gte: Option<usize>,
    #[serde(default)]
    ghlt: Option<usize>,
    #[serde(default)]
    lat: Option<usize>,
    #[serde(default)]
    task: Option<usize>,
    #[serde(default)]
    pupil_diameter: Option<f64>,
    #[serde(default)]
    gaze_entropy: Option<f64>,
    #[serde(default)]
    gaze_hand_lead: Option<f64>,
    #[serde(default)]
    look_ahead_ratio: Option<f64>,
    #[serde(default)]
    task_success: Option<Success>,
}

const BIN_FIELDS: [&str; 5] = ["pupil", "gte", "ghlt", "lat", "task"];
const RAW_FIELDS: [&str; 5] = ["pupil_diameter", "gaze_entropy", "gaze_hand_lead", "look_ahead_ratio", "task_success"];

impl Row {
    fn bins(&self, calibration: Option<&Calibration>) -> Result<(Setting, Observation), String> {
        let setting = Setting::try_from(self.setting).map_err(|e| format!("setting: {e}"))?;
        if let Some(t) = self.t {
            if !t.is_finite() {
                return Err(format!("t must be a finite number of seconds, got {t}"));
            }
        }
        let bins = [self.pupil, self.gte, self.ghlt, self.lat, self.task];
        let raw = [self.pupil_diameter, self.gaze_entropy, self.gaze_hand_lead, self.look_ahead_ratio];
        let any_bins = bins.iter().any(Option::is_some);
        let any_raw = raw.iter().any(Option::is_some) || self.task_success.is_some();
        match (any_bins, any_raw) {
            (true, true) => Err("give either the five bins or the raw signals, not both".into()),
            (false, false) => Err(format!(
                "no observation: give the bins ({}) or the raw signals ({})",
                BIN_FIELDS.join(", "),
                RAW_FIELDS.join(", ")
            )),
            (true, false) => {
                let mut out = [0; 5];
                for (k, (b, name)) in bins.iter().zip(BIN_FIELDS).enumerate() {
                    let top = if k == 4 { 1 } else { 2 };
                    out[k] = b
                        .filter(|&b| b <= top)
                        .ok_or_else(|| format!("{name} must be an integer 0..={top}, got {}", shown(*b)))?;
                }
                Ok((setting, out))
            }
            (false, true) => {
                let cal = calibration.ok_or("raw signals need a [calibration] of the signals; or give the bins")?;
                let cals = [cal.pupil_diameter, cal.gaze_entropy, cal.gaze_hand_lead, cal.look_ahead_ratio];
                let mut out = [0; 5];
                for (k, (v, name)) in raw.iter().zip(RAW_FIELDS).enumerate() {
                    let v = v.filter(|x| x.is_finite()).ok_or_else(|| format!("{name} must be a finite number"))?;
                    out[k] = cals[k].bin(v).1;
                }
                out[4] = match self.task_success {
                    Some(Success::Flag(b)) => usize::from(!b),
                    Some(Success::Number(1)) | Some(Success::Text(TextFlag::True)) => 0,
                    Some(Success::Number(0)) | Some(Success::Text(TextFlag::False)) => 1,
                    _ => return Err("task_success must be true/false or 1/0".into()),
                };
                Ok((setting, out))
            }
        }
    }
}

fn shown(b: Option<usize>) -> String {
    b.map_or("nothing".into(), |b| b.to_string())
}

/// Groups checked rows into sessions, in order of first appearance.
#[derive(Default)]
struct Sessions {
    order: Vec<OperatorId>,
    by: HashMap<OperatorId, (Vec<PilotStep>, Option<f64>)>,
}

impl Sessions {
    fn push(&mut self, row: &Row, calibration: Option<&Calibration>) -> Result<(), String> {
        let (setting, bins) = row.bins(calibration)?;
        if !self.by.contains_key(&row.operator) {
            self.order.push(row.operator.clone());
        }
        let (steps, last_t) = self.by.entry(row.operator.clone()).or_default();
        if let (Some(last), Some(t)) = (*last_t, row.t) {
            if t <= last {
                return Err(format!(
                    "t = {t} does not advance operator {}'s clock (last t = {last})",
                    row.operator.text()
                ));
            }
        }
        if row.t.is_some() != last_t.is_some() && !steps.is_empty() {
            return Err(format!("operator {}'s rows must all have t or all have none", row.operator.text()));
        }
        *last_t = row.t;
        steps.push(PilotStep { setting, bins });
        Ok(())
    }

    fn finish(mut self) -> Vec<PilotSession> {
        self.order
            .iter()
            .map(|id| PilotSession { operator: id.text(), steps: self.by.remove(id).map(|v| v.0).unwrap_or_default() })
            .collect()
    }
}

/// Reads CSV rows (a header line naming the columns, in any order).
pub fn read_csv(text: &str, origin: &str, calibration: Option<&Calibration>) -> Result<Loaded, DataError> {
    let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(text.as_bytes());
    let headers = reader.headers().map_err(|e| err(1, format!("not CSV: {e}")))?.clone();
    let known = ["operator", "t", "setting"].iter().chain(&BIN_FIELDS).chain(&RAW_FIELDS).copied().collect::<Vec<_>>();
    for (k, h) in headers.iter().enumerate() {
        if !known.contains(&h) {
            return Err(err(1, format!("unknown column {h:?}; allowed: {}", known.join(", "))));
        }
        if headers.iter().take(k).any(|earlier| earlier == h) {
            return Err(err(1, format!("column {h:?} appears twice; name each column once")));
        }
    }
    for required in ["operator", "setting"] {
        if !headers.iter().any(|h| h == required) {
            return Err(err(1, format!("missing column {required:?}")));
        }
    }
    let mut sessions = Sessions::default();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line() as usize);
            match e.kind() {
                csv::ErrorKind::UnequalLengths { len, .. } => {
                    err(line, format!("a row of {len} cells; the header has {} columns", headers.len()))
                }
                _ => err(line, format!("not CSV: {e}")),
            }
        })?;
        let line = record.position().map_or(0, |p| p.line() as usize);
        // Empty cells are absent fields.
        let cells: Vec<Option<&str>> = record.iter().map(|c| (!c.is_empty()).then_some(c)).collect();
        let row = row_of_cells(&headers, &cells).map_err(|why| err(line, why))?;
        sessions.push(&row, calibration).map_err(|why| err(line, why))?;
    }
    Ok(Loaded { sessions: sessions.finish(), notes: Vec::new() })
}

/// A CSV row as a [`Row`]: each cell parsed as its column's type, the messages naming the
/// column (the header was checked to hold known columns only).
fn row_of_cells(headers: &csv::StringRecord, cells: &[Option<&str>]) -> Result<Row, String> {
    let number = |h: &str, c: &str| c.parse::<f64>().map_err(|_| format!("{h} must be a number, got {c:?}"));
    let count = |h: &str, c: &str| -> Result<usize, String> {
        let v = number(h, c)?;
        if v.fract() != 0.0 || !(0.0..=1e15).contains(&v) {
            return Err(format!("{h} must be a non-negative integer, got {c:?}"));
        }
        Ok(v as usize)
    };
    let mut row = Row {
        operator: OperatorId::Text(String::new()),
        t: None,
        setting: usize::MAX,
        pupil: None,
        gte: None,
        ghlt: None,
        lat: None,
        task: None,
        pupil_diameter: None,
        gaze_entropy: None,
        gaze_hand_lead: None,
        look_ahead_ratio: None,
        task_success: None,
    };
    let (mut operator, mut setting) = (false, false);
    for (h, c) in headers.iter().zip(cells) {
        let Some(c) = *c else { continue };
        match h {
            "operator" => {
                row.operator = OperatorId::Text(c.to_string());
                operator = true;
            }
            "t" => row.t = Some(number(h, c)?),
            "setting" => {
                row.setting = count(h, c)?;
                setting = true;
            }
            "pupil" => row.pupil = Some(count(h, c)?),
            "gte" => row.gte = Some(count(h, c)?),
            "ghlt" => row.ghlt = Some(count(h, c)?),
            "lat" => row.lat = Some(count(h, c)?),
            "task" => row.task = Some(count(h, c)?),
            "pupil_diameter" => row.pupil_diameter = Some(number(h, c)?),
            "gaze_entropy" => row.gaze_entropy = Some(number(h, c)?),
            "gaze_hand_lead" => row.gaze_hand_lead = Some(number(h, c)?),
            "look_ahead_ratio" => row.look_ahead_ratio = Some(number(h, c)?),
            "task_success" => {
                row.task_success = Some(match c {
                    "true" => Success::Flag(true),
                    "false" => Success::Flag(false),
                    _ => Success::Number(count(h, c)?.min(255) as u8),
                })
            }
            other => return Err(format!("unknown column {other:?}")),
        }
    }
    match (operator, setting) {
        (false, _) => Err("missing field `operator`".into()),
        (_, false) => Err("missing field `setting`".into()),
        _ => Ok(row),
    }
}

/// Reads JSON lines: rows, or a `uee control` session log (its first record is a header).
pub fn read_json_lines(text: &str, origin: &str, calibration: Option<&Calibration>) -> Result<Loaded, DataError> {
    let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
    let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    if matches!(serde_json::from_str::<LogRecord>(first), Ok(LogRecord::Header(_))) {
        return read_log(text, origin);
    }
    let mut sessions = Sessions::default();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let row: Row = serde_json::from_str(line).map_err(|e| err(i + 1, e.to_string()))?;
        sessions.push(&row, calibration).map_err(|why| err(i + 1, why))?;
    }
    Ok(Loaded { sessions: sessions.finish(), notes: Vec::new() })
}

/// Reads a session log of `uee control --log`: one operator, named after the file.
pub fn read_log(text: &str, origin: &str) -> Result<Loaded, DataError> {
    let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
    let operator = Path::new(origin).file_stem().map_or(origin.to_string(), |s| s.to_string_lossy().into_owned());
    let mut notes = Vec::new();
    let mut config: Option<LiveConfig> = None;
    let mut setting = uee_embodiment::MECHANICAL_TRANSPARENCY;
    let mut steps = Vec::new();
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    for (i, raw) in lines.iter().enumerate() {
        let line = raw.trim_end_matches(['\n', '\r']);
        if line.trim().is_empty() {
            continue;
        }
        let record = match serde_json::from_str::<LogRecord>(line) {
            Ok(r) => r,
            // A session killed mid-write can leave a torn last record: the rest is whole.
            Err(_) if i + 1 == lines.len() && !raw.ends_with('\n') => {
                notes.push(format!("{origin}:{}: a torn last record, skipped", i + 1));
                break;
            }
            Err(e) => return Err(err(i + 1, format!("not a session log record: {e}"))),
        };
        match (record, &config) {
            (LogRecord::Header(h), None) => {
                setting = h.config.controller.start_setting;
                config = Some(h.config);
            }
            (LogRecord::Header(_), Some(_)) => return Err(err(i + 1, "a second session header".into())),
            (_, None) => return Err(err(i + 1, "a session log starts with its header".into())),
            (LogRecord::Step(step), Some(_)) => {
                if step.accepted {
                    let bins = step.output.bins.ok_or_else(|| err(i + 1, "an accepted step without bins".into()))?;
                    steps.push(PilotStep { setting, bins });
                }
                setting = Setting::try_from(step.output.setting).map_err(|e| err(i + 1, format!("setting: {e}")))?;
            }
            (LogRecord::Summary(_), Some(_)) => {}
        }
    }
    if config.is_none() {
        return Err(err(0, "no session header".into()));
    }
    Ok(Loaded { sessions: vec![PilotSession { operator, steps }], notes })
}

/// The sessions of several files as one data set; an operator named in two files is an error
/// naming both.
pub fn combine(files: Vec<(String, Loaded)>) -> Result<super::PilotData, DataError> {
    let mut sessions = Vec::new();
    let mut origin: HashMap<String, String> = HashMap::new();
    for (path, loaded) in files {
        for s in loaded.sessions {
            if let Some(first) = origin.insert(s.operator.clone(), path.clone()) {
                return Err(DataError {
                    origin: path,
                    line: 0,
                    why: format!("operator {:?} is also in {first}: name each operator once", s.operator),
                });
            }
            sessions.push(s);
        }
    }
    super::PilotData::new(sessions).map_err(|e| DataError { origin: "the data".into(), line: 0, why: e.to_string() })
}

/// The longest line of a recorded-session file (a CSV row, a JSON line, a session-log record).
pub const MAX_LINE_BYTES: usize = uee_embodiment::MAX_RECORD_BYTES;

/// Reads one file by its kind: `.csv`, or JSON lines (`.jsonl`, `.ndjson`, `.json`, `.log`). The
/// file is read line by line, each line bounded by [`MAX_LINE_BYTES`]: a longer one (a file of
/// one 1 GB line, `/dev/zero`) is an error naming the line, read no further.
pub fn read_file(path: &Path, calibration: Option<&Calibration>) -> Result<Loaded, DataError> {
    use std::io::{BufRead, Read};
    let origin = path.display().to_string();
    let err = |line: usize, why: String| DataError { origin: origin.clone(), line, why };
    let kind = path.extension().and_then(|e| e.to_str());
    if !matches!(kind, Some("csv" | "jsonl" | "ndjson" | "json" | "log")) {
        return Err(err(0, "unknown kind of file: give .csv, or JSON lines as .jsonl / .ndjson / .json / .log".into()));
    }
    let file = std::fs::File::open(path).map_err(|e| err(0, format!("cannot read: {e}")))?;
    let mut reader = std::io::BufReader::new(file);
    let (mut text, mut line, mut n) = (String::new(), Vec::new(), 0usize);
    loop {
        line.clear();
        let read = (&mut reader).take(MAX_LINE_BYTES as u64 + 1).read_until(b'\n', &mut line);
        if read.map_err(|e| err(0, format!("cannot read: {e}")))? == 0 {
            break;
        }
        n += 1;
        if line.len() > MAX_LINE_BYTES {
            return Err(err(n, format!("a line longer than {MAX_LINE_BYTES} bytes; not a session file")));
        }
        text.push_str(std::str::from_utf8(&line).map_err(|_| err(n, "not UTF-8 text".into()))?);
    }
    match kind {
        Some("csv") => read_csv(&text, &origin, calibration),
        _ => read_json_lines(&text, &origin, calibration),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use uee_embodiment::SignalCalibration;

    #[test]
    fn csv_rows_become_sessions_in_order_of_appearance() {
        let text = "operator,t,setting,pupil,gte,ghlt,lat,task\np2,0,7,0,1,2,1,0\np1,0,3,2,2,2,2,1\np2,1,8,1,1,1,1,1\n";
        let loaded = read_csv(text, "x.csv", None).unwrap();
        assert_eq!(loaded.sessions.len(), 2);
        assert_eq!(loaded.sessions[0].operator, "p2");
        assert_eq!(loaded.sessions[0].steps.len(), 2);
        assert_eq!(loaded.sessions[0].steps[1], PilotStep { setting: Setting::ALL[8], bins: [1, 1, 1, 1, 1] });
        assert_eq!(loaded.sessions[1].steps[0], PilotStep { setting: Setting::ALL[3], bins: [2, 2, 2, 2, 1] });
    }

    #[test]
    fn bad_rows_are_refused_with_file_line_and_field() {
        let cases = [
            ("operator,setting,pupil,gte,ghlt,lat,task\na,9,0,0,0,0,0\n", "x.csv:2: setting: 9 is not a setting: allowed 0..9"),
            ("operator,setting,pupil,gte,ghlt,lat,task\na,1,0,0,3,0,0\n", "x.csv:2: ghlt must be an integer 0..=2"),
            ("operator,setting,pupil,gte,ghlt,lat,task\na,1,0,0,0,0,2\n", "x.csv:2: task must be an integer 0..=1"),
            ("operator,setting,pupil,gte,ghlt,lat\na,1,0,0,0,0\n", "x.csv:2: task must be an integer 0..=1, got nothing"),
            ("operator,setting,pupil,gte,ghlt,lat,task,mood\na,1,0,0,0,0,0,3\n", "x.csv:1: unknown column \"mood\""),
            ("setting,pupil,gte,ghlt,lat,task\n1,0,0,0,0,0\n", "x.csv:1: missing column \"operator\""),
            ("operator,setting,pupil,gte,ghlt,lat,task\na,x,0,0,0,0,0\n", "x.csv:2: setting must be a number"),
            ("operator,setting,pupil,gte,ghlt,lat,task\na,1.5,0,0,0,0,0\n", "x.csv:2: setting must be a non-negative integer"),
            (
                "operator,t,setting,pupil,gte,ghlt,lat,task\na,1,1,0,0,0,0,0\na,1,1,0,0,0,0,0\n",
                "x.csv:3: t = 1 does not advance operator a's clock",
            ),
            (
                "operator,setting,pupil,gte,ghlt,lat,task,pupil_diameter\na,1,0,0,0,0,0,3.2\n",
                "x.csv:2: give either the five bins or the raw signals",
            ),
            (
                "operator,setting,pupil_diameter,gaze_entropy,gaze_hand_lead,look_ahead_ratio,task_success\na,1,3,1,0.1,0.5,true\n",
                "x.csv:2: raw signals need a [calibration]",
            ),
            ("operator,setting,pupil,gte,ghlt,lat,task\na,1,0,0,0\n", "x.csv:2: a row of 5 cells; the header has 7 columns"),
            ("operator,setting,pupil,pupil,gte,ghlt,lat,task\na,1,0,0,0,0,0,0\n", "x.csv:1: column \"pupil\" appears twice"),
        ];
        for (text, want) in cases {
            let e = read_csv(text, "x.csv", None).unwrap_err().to_string();
            assert!(e.starts_with(want), "{want:?}\n got {e:?}");
        }
        let json = [
            ("{\"operator\": 1, \"setting\": 3, \"pupil\": 0, \"gte\": 0, \"ghlt\": 0, \"lat\": 0, \"task\": 0}\nnope\n", "x.jsonl:2:"),
            ("{\"operator\": 1, \"setting\": 3, \"pupil\": 0, \"pupil\": 1}\n", "x.jsonl:1: duplicate field `pupil`"),
            ("{\"operator\": 1, \"setting\": 3, \"mood\": 1}\n", "x.jsonl:1: unknown field `mood`"),
            ("{\"operator\": 1, \"setting\": -3}\n", "x.jsonl:1: invalid value"),
        ];
        for (text, want) in json {
            let e = read_json_lines(text, "x.jsonl", None).unwrap_err().to_string();
            assert!(e.starts_with(want), "{want:?}\n got {e:?}");
        }
    }

    #[test]
    fn raw_signals_are_binned_by_the_calibration() {
        let c = SignalCalibration { low: 0.0, high: 3.0, thresholds: [1.0 / 3.0, 2.0 / 3.0] };
        let cal = Calibration { pupil_diameter: c, gaze_entropy: c, gaze_hand_lead: c, look_ahead_ratio: c };
        let text = "operator,setting,pupil_diameter,gaze_entropy,gaze_hand_lead,look_ahead_ratio,task_success\n\
                    a,4,0.5,1.5,2.5,9,true\na,4,0.5,1.5,2.5,-1,0\n";
        let s = &read_csv(text, "x.csv", Some(&cal)).unwrap().sessions[0];
        assert_eq!(s.steps[0].bins, [0, 1, 2, 2, 0]);
        assert_eq!(s.steps[1].bins, [0, 1, 2, 0, 1]);
        let line = "{\"operator\": \"a\", \"setting\": 4, \"pupil_diameter\": 0.5, \"gaze_entropy\": 1.5, \
                    \"gaze_hand_lead\": 2.5, \"look_ahead_ratio\": 9, \"task_success\": false}\n";
        assert_eq!(read_json_lines(line, "x.jsonl", Some(&cal)).unwrap().sessions[0].steps[0].bins, [0, 1, 2, 2, 1]);
    }

    #[test]
    fn a_session_log_gives_each_accepted_line_the_setting_in_force() {
        use uee_embodiment::{Line, LiveConfig, LiveController, LiveSession};
        let dir = std::env::temp_dir().join(format!("uee-fit-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p07.log");
        let file = std::fs::File::create(&path).unwrap();
        let mut session =
            LiveSession::new(LiveController::new(LiveConfig::default()).unwrap(), Some((file, &path))).unwrap();
        let mut lines = Vec::new();
        let mut decisions = Vec::new();
        for k in 0..23 {
            let text = if k == 6 {
                "not json".to_string()
            } else {
                format!(
                    "{{\"pupil\": {}, \"gte\": {}, \"ghlt\": 2, \"lat\": {}, \"task\": {}}}",
                    k % 3,
                    (k / 2) % 3,
                    (k + 1) % 3,
                    k % 2
                )
            };
            let step = session.step(k + 1, &Line::Bytes(text.clone().into_bytes())).unwrap();
            lines.push((text, step.rejected.is_none()));
            decisions.push(step.output.setting);
        }
        let _ = session.close(uee_embodiment::Ending::EndOfInput, "end");
        let text = std::fs::read_to_string(&path).unwrap();
        let loaded = read_json_lines(&text, &path.display().to_string(), None).unwrap();
        assert_eq!(loaded.sessions.len(), 1);
        let s = &loaded.sessions[0];
        assert_eq!(s.operator, "p07");
        assert_eq!(s.steps.len(), 22);
        // The first line came in under the start setting; each later one under the decision before it.
        let mut in_force = 7;
        let mut k = 0;
        for ((_, accepted), decision) in lines.iter().zip(&decisions) {
            if *accepted {
                assert_eq!(s.steps[k].setting.index(), in_force, "step {k}");
                k += 1;
            }
            in_force = *decision;
        }
        assert!(decisions.iter().any(|&d| d != 7), "the controller changed setting at least once");
        // A torn last record is skipped with a note; a torn record inside is an error.
        let torn = format!("{}{{\"kind\": \"step\", \"line\"", text);
        let loaded = read_json_lines(&torn, "p07.log", None).unwrap();
        assert_eq!(loaded.sessions[0].steps.len(), 22);
        assert_eq!(loaded.notes.len(), 1);
        let inside = torn.replacen("{\"kind\":\"step\"", "{\"kind\":\"stop\"", 1);
        assert!(read_json_lines(&inside, "p07.log", None).unwrap_err().to_string().starts_with("p07.log:2:"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
