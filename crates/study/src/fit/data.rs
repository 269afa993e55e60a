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

use uee_embodiment::{Calibration, Given, LiveConfig, LogRecord, Object, Reading, Scalar, Setting};
use uee_embodiment::{BINS, MODALITY_NAMES};

use super::{PilotSession, PilotStep};
use crate::lines::{reader_lines, text_lines, LinesRead, SourceLine};
pub use crate::lines::{DataError, MAX_LINE_BYTES};
use uee_embodiment::signals::features::EXTRA_COLUMNS;

/// What a file held: its sessions, and what was skipped (a torn last record of a log).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Loaded {
    pub sessions: Vec<PilotSession>,
    pub notes: Vec<String>,
}

/// One row, its fields read through the observation schema ([`Given`]) as a live line's are.
#[derive(Debug, Clone, PartialEq)]
struct Row {
    operator: String,
    t: Option<f64>,
    setting: Setting,
    given: Given,
}

impl Row {
    /// The row of a record's fields (a CSV row's cells, a JSON line's members), in order.
    fn of_fields(fields: impl IntoIterator<Item = (String, Option<Scalar>)>) -> Result<Self, String> {
        let (mut operator, mut t, mut setting, mut given) = (None, None, None, Given::default());
        for (key, value) in fields {
            match key.as_str() {
                "operator" => {
                    operator = value
                        .map(|v| match v {
                            Scalar::Text(text) if !text.is_empty() => Ok(text),
                            Scalar::Number(n) if n.as_u64().is_some() => Ok(n.to_string()),
                            other => Err(format!("operator must be text or a non-negative integer, got {other}")),
                        })
                        .transpose()?
                }
                "t" => t = value.as_ref().map(uee_embodiment::observation_time).transpose()?,
                "setting" => {
                    setting = value
                        .map(|v| {
                            let n =
                                v.count().ok_or_else(|| format!("setting must be a non-negative integer, got {v}"))?;
                            Setting::try_from(usize::try_from(n).unwrap_or(usize::MAX))
                                .map_err(|e| format!("setting: {e}"))
                        })
                        .transpose()?
                }
                name if Given::is_field(name) => {
                    given.take(name, value);
                }
                // What `uee features` writes beside the signals: bounds, bins, quality.
                name if EXTRA_COLUMNS.contains(&name) => {}
                other => return Err(format!("unknown field {other:?}; allowed: {}", columns().join(", "))),
            }
        }
        Ok(Self {
            operator: operator.ok_or("missing field \"operator\"")?,
            t,
            setting: setting.ok_or("missing field \"setting\"")?,
            given,
        })
    }

    fn bins(&self, calibration: Option<&Calibration>) -> Result<Reading, String> {
        self.given.reading(calibration)
    }
}

/// Every field a row may have, in the order the docs give them.
fn columns() -> Vec<&'static str> {
    ["operator", "t", "setting"].into_iter().chain(Given::fields()).chain(EXTRA_COLUMNS).collect()
}

/// Groups checked rows into sessions, in order of first appearance.
#[derive(Default)]
struct Sessions {
    order: Vec<String>,
    by: HashMap<String, (Vec<PilotStep>, Option<f64>)>,
}

impl Sessions {
    fn push(&mut self, row: &Row, calibration: Option<&Calibration>) -> Result<(), String> {
        let (setting, bins) = (row.setting, row.bins(calibration)?);
        if !self.by.contains_key(&row.operator) {
            self.order.push(row.operator.clone());
        }
        let (steps, last_t) = self.by.entry(row.operator.clone()).or_default();
        if let (Some(last), Some(t)) = (*last_t, row.t) {
            if t <= last {
                return Err(format!("t = {t} does not advance operator {}'s clock (last t = {last})", row.operator));
            }
        }
        if row.t.is_some() != last_t.is_some() && !steps.is_empty() {
            return Err(format!("operator {}'s rows must all have t or all have none", row.operator));
        }
        *last_t = row.t;
        steps.push(PilotStep { setting, bins });
        Ok(())
    }

    fn finish(mut self) -> Vec<PilotSession> {
        self.order
            .iter()
            .map(|id| PilotSession { operator: id.clone(), steps: self.by.remove(id).map(|v| v.0).unwrap_or_default() })
            .collect()
    }
}

/// Reads CSV rows (a header line naming the columns, in any order).
pub fn read_csv(text: &str, origin: &str, calibration: Option<&Calibration>) -> Result<Loaded, DataError> {
    csv_of_lines(text_lines(text), origin, calibration)
}

fn csv_of_lines(
    lines: impl Iterator<Item = Result<SourceLine, DataError>>,
    origin: &str,
    calibration: Option<&Calibration>,
) -> Result<Loaded, DataError> {
    let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
    let failed = std::rc::Rc::new(std::cell::RefCell::new(None));
    let source = LinesRead { lines, pending: Vec::new(), at: 0, failed: failed.clone() };
    let lines_error = |e: DataError| -> DataError { failed.borrow_mut().take().unwrap_or(e) };
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(source);
    let headers = reader.headers().map_err(|e| lines_error(err(1, format!("not CSV: {e}"))))?.clone();
    let known = columns();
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
                _ => lines_error(err(line, format!("not CSV: {e}"))),
            }
        })?;
        let line = record.position().map_or(0, |p| p.line() as usize);
        // Empty cells are absent fields, `null` a modality with no valid data; the operator is
        // text whatever it looks like.
        let fields = headers.iter().zip(record.iter()).filter(|(_, c)| !c.is_empty()).map(|(h, c)| {
            let value = match (h, c) {
                ("operator", _) => Some(Scalar::Text(c.to_string())),
                (_, "null") => None,
                _ => Some(Scalar::from_cell(c)),
            };
            (h.to_string(), value)
        });
        let row = Row::of_fields(fields).map_err(|why| err(line, why))?;
        sessions.push(&row, calibration).map_err(|why| err(line, why))?;
    }
    Ok(Loaded { sessions: sessions.finish(), notes: Vec::new() })
}

/// Reads JSON lines: rows, or a `uee control` session log (its first record is a header).
pub fn read_json_lines(text: &str, origin: &str, calibration: Option<&Calibration>) -> Result<Loaded, DataError> {
    json_of_lines(text_lines(text), origin, calibration)
}

fn json_of_lines(
    mut lines: impl Iterator<Item = Result<SourceLine, DataError>>,
    origin: &str,
    calibration: Option<&Calibration>,
) -> Result<Loaded, DataError> {
    let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
    // The blank lines before the first record, and the first record.
    let mut first = None;
    for line in lines.by_ref() {
        let mut line = line?;
        if line.number == 1 {
            // A byte-order mark (as some Windows tools write) is not part of the first line.
            if let Some(rest) = line.text.strip_prefix('\u{feff}') {
                line.text = rest.to_string();
            }
        }
        if !line.text.trim().is_empty() {
            first = Some(line);
            break;
        }
    }
    let Some(first) = first else { return Ok(Loaded::default()) };
    if first.text.trim_start().starts_with('[') {
        return Err(err(
            first.number,
            "a JSON array: give JSON lines, one object per line (a row or a session-log record)".into(),
        ));
    }
    let is_log = matches!(serde_json::from_str::<LogRecord>(&first.text), Ok(LogRecord::Header(_)));
    let lines = std::iter::once(Ok(first)).chain(lines);
    if is_log {
        return log_of_lines(lines, origin);
    }
    let mut sessions = Sessions::default();
    for line in lines {
        let line = line?;
        if line.text.trim().is_empty() {
            continue;
        }
        let row = Object::parse(&line.text).and_then(|o| Row::of_fields(o.0)).map_err(|why| err(line.number, why))?;
        sessions.push(&row, calibration).map_err(|why| err(line.number, why))?;
    }
    Ok(Loaded { sessions: sessions.finish(), notes: Vec::new() })
}

/// Reads a session log of `uee control --log`: one operator, named after the file.
pub fn read_log(text: &str, origin: &str) -> Result<Loaded, DataError> {
    log_of_lines(text_lines(text), origin)
}

fn log_of_lines(lines: impl Iterator<Item = Result<SourceLine, DataError>>, origin: &str) -> Result<Loaded, DataError> {
    let err = |line: usize, why: String| DataError { origin: origin.to_string(), line, why };
    let operator = Path::new(origin).file_stem().map_or(origin.to_string(), |s| s.to_string_lossy().into_owned());
    let mut notes = Vec::new();
    let mut config: Option<LiveConfig> = None;
    let mut setting = uee_embodiment::MECHANICAL_TRANSPARENCY;
    let mut steps = Vec::new();
    for line in lines {
        let line = line?;
        let i = line.number - 1;
        if line.text.trim().is_empty() {
            continue;
        }
        let record = match serde_json::from_str::<LogRecord>(&line.text) {
            Ok(r) => r,
            // A session killed mid-write can leave a torn last record (no newline after it: it
            // is the last): the rest is whole.
            Err(_) if !line.ended => {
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
                // Each decision observed the step's bins under the setting in force before it.
                for output in &step.outputs {
                    if step.accepted {
                        let bins = output.bins.ok_or_else(|| err(i + 1, "an accepted step without bins".into()))?;
                        if let Some((m, b)) = bins
                            .iter()
                            .zip(BINS)
                            .enumerate()
                            .find_map(|(m, (b, n))| b.filter(|&b| b >= n).map(|b| (m, b)))
                        {
                            let why = format!("bins: {} = {b} is out of range 0..{}", MODALITY_NAMES[m], BINS[m]);
                            return Err(err(i + 1, why));
                        }
                        steps.push(PilotStep { setting, bins });
                    }
                    setting = Setting::try_from(output.setting).map_err(|e| err(i + 1, format!("setting: {e}")))?;
                }
            }
            (LogRecord::Summary(_) | LogRecord::Event(_), Some(_)) => {}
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

/// Reads one file by its kind: `.csv`, or JSON lines (`.jsonl`, `.ndjson`, `.json`, `.log`). The
/// file is read line by line, each line bounded by [`MAX_LINE_BYTES`]: a longer one (a file of
/// one 1 GB line, `/dev/zero`) is an error naming the line, read no further.
pub fn read_file(path: &Path, calibration: Option<&Calibration>) -> Result<Loaded, DataError> {
    read_file_with(path, calibration, |_, _| {})
}

/// [`read_file`], telling `progress` the bytes read so far and the file's size as it goes (a
/// front end shows it for big files). The file is parsed as it is read, never held whole.
pub fn read_file_with(
    path: &Path,
    calibration: Option<&Calibration>,
    mut progress: impl FnMut(u64, u64),
) -> Result<Loaded, DataError> {
    let origin = path.display().to_string();
    let err = |line: usize, why: String| DataError { origin: origin.clone(), line, why };
    let kind = path.extension().and_then(|e| e.to_str());
    if !matches!(kind, Some("csv" | "jsonl" | "ndjson" | "json" | "log")) {
        return Err(err(0, "unknown kind of file: give .csv, or JSON lines as .jsonl / .ndjson / .json / .log".into()));
    }
    let file = std::fs::File::open(path).map_err(|e| err(0, format!("cannot read: {e}")))?;
    let size = file.metadata().map(|m| m.len()).unwrap_or(0);
    let lines = reader_lines(std::io::BufReader::new(file), &origin, move |read| progress(read, size));
    match kind {
        Some("csv") => csv_of_lines(lines, &origin, calibration),
        _ => json_of_lines(lines, &origin, calibration),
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
        assert_eq!(loaded.sessions[0].steps[1], PilotStep { setting: Setting::ALL[8], bins: [Some(1); 5] });
        assert_eq!(
            loaded.sessions[1].steps[0],
            PilotStep { setting: Setting::ALL[3], bins: [Some(2), Some(2), Some(2), Some(2), Some(1)] }
        );
    }

    #[test]
    fn bad_rows_are_refused_with_file_line_and_field() {
        let cases = [
            ("operator,setting,pupil,gte,ghlt,lat,task\na,9,0,0,0,0,0\n", "x.csv:2: setting: 9 is not a setting: allowed 0 to 8"),
            ("operator,setting,pupil,gte,ghlt,lat,task\na,1,0,0,3,0,0\n", "x.csv:2: ghlt must be an integer 0..=2"),
            ("operator,setting,pupil,gte,ghlt,lat,task\na,1,0,0,0,0,2\n", "x.csv:2: task must be an integer 0..=1"),
            ("operator,setting,pupil,gte,ghlt,lat\na,1,0,0,0,0\n", "x.csv:2: missing field \"task\" (an integer 0..=1)"),
            ("operator,setting,pupil,gte,ghlt,lat,task,mood\na,1,0,0,0,0,0,3\n", "x.csv:1: unknown column \"mood\""),
            ("setting,pupil,gte,ghlt,lat,task\n1,0,0,0,0,0\n", "x.csv:1: missing column \"operator\""),
            ("operator,setting,pupil,gte,ghlt,lat,task\na,x,0,0,0,0,0\n", "x.csv:2: setting must be a non-negative integer, got \"x\""),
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
            ("{\"operator\": 1, \"setting\": 3, \"pupil\": 0, \"pupil\": 1}\n", "x.jsonl:1: bad JSON object: field \"pupil\" is given twice"),
            ("{\"operator\": 1, \"setting\": 3, \"mood\": 1}\n", "x.jsonl:1: unknown field \"mood\""),
            ("{\"operator\": 1, \"setting\": -3}\n", "x.jsonl:1: setting must be a non-negative integer, got -3"),
        ];
        for (text, want) in json {
            let e = read_json_lines(text, "x.jsonl", None).unwrap_err().to_string();
            assert!(e.starts_with(want), "{want:?}\n got {e:?}");
        }
    }

    #[test]
    fn fit_and_control_read_each_field_alike() {
        use uee_embodiment::{LiveConfig, LiveController};
        let c = SignalCalibration { low: 0.0, high: 3.0, thresholds: [1.0 / 3.0, 2.0 / 3.0] };
        let calibration = Calibration { pupil_diameter: c, gaze_entropy: c, gaze_hand_lead: c, look_ahead_ratio: c };
        let raw = r#""pupil_diameter": 0.5, "gaze_entropy": 1.5, "gaze_hand_lead": 2.5, "look_ahead_ratio": 9"#;
        for fields in [
            r#""t": 1, "pupil": 1, "gte": 2, "ghlt": 0, "lat": 1, "task": 1"#,
            r#""t": -1, "pupil": 1, "gte": 2, "ghlt": 0, "lat": 1, "task": 1"#,
            r#""pupil": 1.0, "gte": 2, "ghlt": 0, "lat": 1, "task": 1"#,
            r#""pupil": -0, "gte": 2, "ghlt": 0, "lat": 1, "task": 1"#,
            r#""pupil": null, "gte": 2, "ghlt": 0, "lat": 1, "task": 1"#,
            r#""pupil": "1", "gte": 2, "ghlt": 0, "lat": 1, "task": 1"#,
            r#""pupil": [1], "gte": 2, "ghlt": 0, "lat": 1, "task": 1"#,
            r#""pupil": 1, "pupil": 2, "gte": 2, "ghlt": 0, "lat": 1, "task": 1"#,
            r#""pupil": 1, "gte": 2, "ghlt": 0, "lat": 1, "task": 1, "gaze_entropy": 1"#,
            &format!(r#"{raw}, "task_success": true"#),
            &format!(r#"{raw}, "task_success": "true""#),
            &format!(r#"{raw}, "task_success": 2"#),
            &format!(r#"{raw}, "task_success": 0"#),
            raw,
        ] {
            let mut live =
                LiveController::new(LiveConfig { calibration: Some(calibration), ..LiveConfig::default() }).unwrap();
            let step = live.handle_line(&format!("{{{fields}}}"));
            let row = read_json_lines(
                &format!("{{\"operator\": \"a\", \"setting\": 7, {fields}}}\n"),
                "x",
                Some(&calibration),
            );
            match (&step.rejected, row) {
                (None, Ok(loaded)) => {
                    assert_eq!(step.outputs[0].bins, Some(loaded.sessions[0].steps[0].bins), "{fields}")
                }
                (Some(why), Err(e)) => {
                    // The same message, the position in the line aside.
                    let unplaced = |m: &str| m.split(" at line ").next().unwrap_or_default().to_string();
                    assert!(unplaced(&e.to_string()).ends_with(&unplaced(&why.0)), "{fields}: {why} / {e}")
                }
                (live, fit) => panic!("{fields}: control {live:?}, fit {fit:?}"),
            }
        }
    }

    #[test]
    fn raw_signals_are_binned_by_the_calibration() {
        let c = SignalCalibration { low: 0.0, high: 3.0, thresholds: [1.0 / 3.0, 2.0 / 3.0] };
        let cal = Calibration { pupil_diameter: c, gaze_entropy: c, gaze_hand_lead: c, look_ahead_ratio: c };
        let text = "operator,setting,pupil_diameter,gaze_entropy,gaze_hand_lead,look_ahead_ratio,task_success\n\
                    a,4,0.5,1.5,2.5,9,true\na,4,0.5,1.5,2.5,-1,0\n";
        let s = &read_csv(text, "x.csv", Some(&cal)).unwrap().sessions[0];
        assert_eq!(s.steps[0].bins, [0, 1, 2, 2, 0].map(Some));
        assert_eq!(s.steps[1].bins, [0, 1, 2, 0, 1].map(Some));
        let line = "{\"operator\": \"a\", \"setting\": 4, \"pupil_diameter\": 0.5, \"gaze_entropy\": 1.5, \
                    \"gaze_hand_lead\": 2.5, \"look_ahead_ratio\": 9, \"task_success\": false}\n";
        assert_eq!(
            read_json_lines(line, "x.jsonl", Some(&cal)).unwrap().sessions[0].steps[0].bins,
            [0, 1, 2, 2, 1].map(Some)
        );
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
            decisions.push(step.outputs[0].setting);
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
