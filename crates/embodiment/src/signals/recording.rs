//! A recording's samples as a lab's files and live lines give them: each record a set of named
//! fields (a JSON line's members, a CSV row's cells) of one stream,
//!
//! | stream | fields |
//! | --- | --- |
//! | `gaze` | `t`, `x`, `y` (null or empty: no gaze), `pupil` or `pupil_left` / `pupil_right` (mm), `valid` (true/false, 1/0) or `confidence` (0-1) |
//! | `hand` | `t`, `x`, `y` |
//! | `task` | `t`, `kind` (`target` with `id`, `x`, `y`, `radius`; `reached` with `id`; `success`; `error`; `setting` with `setting`) |
//!
//! read through an [`Input`] layout (the file's own column names for these, the time's unit,
//! normalized or pixel coordinates, the confidence below which a sample is invalid), and gathered
//! by a [`Builder`] that refuses time going back on a stream. A gaze sample the tracker marks
//! invalid, or whose coordinates are not finite or lie outside [-1, 2] (more than a display away),
//! is kept as an invalid sample (NaN), counted in the quality.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::task::TaskEvent;
use crate::observation::{Object, Scalar, MAX_T};

/// A recording: gaze samples (time, normalized x and y, pupil size in mm; NaN where invalid),
/// hand samples (time, x, y) and task events (time, event), each in time order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    pub gaze: Vec<GazeSample>,
    pub hand: Vec<(f64, f64, f64)>,
    pub events: Vec<(f64, TaskEvent)>,
}

impl Recording {
    /// Adds a sample to its stream.
    pub fn push(&mut self, sample: Sample) {
        match sample {
            Sample::Gaze(g) => self.gaze.push(g),
            Sample::Hand(t, x, y) => self.hand.push((t, x, y)),
            Sample::Task(t, e) => self.events.push((t, e)),
        }
    }

    /// The recording as the CSV files of a recording folder, as read back (`gaze.csv`,
    /// `hand.csv`, `task.csv`): numbers in Rust's shortest round-trip form, a lost gaze sample's
    /// coordinates empty, a lost pupil `nan`.
    pub fn to_csv(&self) -> [(&'static str, String); 3] {
        use std::fmt::Write;
        let cell = |v: f64| if v.is_nan() { String::new() } else { format!("{v:?}") };
        let mut gaze = String::from("t,x,y,pupil\n");
        for g in &self.gaze {
            let pupil = if g.pupil.is_nan() { "nan".to_string() } else { format!("{:?}", g.pupil) };
            let _ = writeln!(gaze, "{:?},{},{},{pupil}", g.t, cell(g.x), cell(g.y));
        }
        let mut hand = String::from("t,x,y\n");
        for (t, x, y) in &self.hand {
            let _ = writeln!(hand, "{t:?},{x:?},{y:?}");
        }
        let mut task = String::from("t,kind,id,x,y,radius,setting\n");
        for (t, e) in &self.events {
            let _ = match *e {
                TaskEvent::Target { id, x, y, radius } => writeln!(task, "{t:?},target,{id},{x:?},{y:?},{radius:?},"),
                TaskEvent::Reached { id } => writeln!(task, "{t:?},reached,{id},,,,"),
                TaskEvent::Success => writeln!(task, "{t:?},success,,,,,"),
                TaskEvent::Error => writeln!(task, "{t:?},error,,,,,"),
                TaskEvent::Setting { setting } => writeln!(task, "{t:?},setting,,,,,{setting}"),
            };
        }
        [("gaze.csv", gaze), ("hand.csv", hand), ("task.csv", task)]
    }
}

/// One gaze sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GazeSample {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub pupil: f64,
}

impl GazeSample {
    /// Whether the gaze is there (finite coordinates).
    pub fn valid(&self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

/// The fields a record may have, by stream.
pub const GAZE_FIELDS: [&str; 9] =
    ["stream", "t", "x", "y", "pupil", "pupil_left", "pupil_right", "valid", "confidence"];
pub const HAND_FIELDS: [&str; 4] = ["stream", "t", "x", "y"];
pub const TASK_FIELDS: [&str; 8] = ["stream", "t", "kind", "id", "x", "y", "radius", "setting"];

/// Every field name any stream takes.
pub fn known_fields() -> Vec<&'static str> {
    let mut all: Vec<&str> = GAZE_FIELDS.iter().chain(&HAND_FIELDS).chain(&TASK_FIELDS).copied().collect();
    all.sort_unstable();
    all.dedup();
    all
}

/// The most samples of a recording (an hour at 2,000 Hz is 7.2 million).
pub const MAX_SAMPLES: usize = 50_000_000;

/// How coordinates are given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coordinates {
    /// 0 to 1 from the display's upper-left corner.
    #[default]
    Normalized,
    /// Pixels from the upper-left corner (divided by the display's size).
    Pixels,
}

/// A file's layout (the config's `[signals.input]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Input {
    /// The files' names for fields they name differently (`t = "timestamp"`); the fields' own
    /// names work as well. One layout holds for every file of a recording but those `files`
    /// lays out otherwise.
    pub columns: BTreeMap<String, String>,
    /// Seconds per unit of the file's times (0.001 for milliseconds).
    pub time_scale: f64,
    pub coordinates: Coordinates,
    /// A gaze sample whose `confidence` is below this is invalid.
    pub min_confidence: f64,
    /// Whether a CSV column that is no field is skipped (else refused).
    pub ignore_other_columns: bool,
    /// An XDF recording's streams: which is the gaze, the hand, the task.
    pub streams: super::xdf::StreamNames,
    /// Files laid out otherwise, by file name (`"hand.csv"`): each key given replaces the
    /// layout's for that file (`[signals.input.files."hand.csv"]`).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub files: BTreeMap<String, FileLayout>,
}

/// A file's own layout over `[signals.input]`: the keys given replace the input's.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FileLayout {
    pub columns: Option<BTreeMap<String, String>>,
    pub time_scale: Option<f64>,
    pub coordinates: Option<Coordinates>,
    pub min_confidence: Option<f64>,
    pub ignore_other_columns: Option<bool>,
}

impl Default for Input {
    fn default() -> Self {
        Self {
            columns: BTreeMap::new(),
            time_scale: 1.0,
            coordinates: Coordinates::Normalized,
            min_confidence: 0.6,
            ignore_other_columns: false,
            streams: Default::default(),
            files: BTreeMap::new(),
        }
    }
}

impl Input {
    /// The layout of the file named `name` (its file name): the input's, with the file's own
    /// keys over it if `[signals.input.files]` names it.
    pub fn for_file(&self, name: &str) -> std::borrow::Cow<'_, Input> {
        let Some(own) = self.files.get(name) else { return std::borrow::Cow::Borrowed(self) };
        let mut input = Input { files: BTreeMap::new(), ..self.clone() };
        if let Some(columns) = &own.columns {
            input.columns = columns.clone();
        }
        input.time_scale = own.time_scale.unwrap_or(input.time_scale);
        input.coordinates = own.coordinates.unwrap_or(input.coordinates);
        input.min_confidence = own.min_confidence.unwrap_or(input.min_confidence);
        input.ignore_other_columns = own.ignore_other_columns.unwrap_or(input.ignore_other_columns);
        std::borrow::Cow::Owned(input)
    }

    /// The layout's own checks, and each file's: the key at fault and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        self.check_one()?;
        for name in self.files.keys() {
            if let Err((key, why)) = self.for_file(name).check_one() {
                let sub = key.trim_start_matches("signals.input.");
                return Err(("signals.input.files", format!("{name:?}: {sub}: {why}")));
            }
        }
        Ok(())
    }

    fn check_one(&self) -> Result<(), (&'static str, String)> {
        let known = known_fields();
        for (field, column) in &self.columns {
            if !known.contains(&field.as_str()) {
                return Err(("signals.input.columns", format!("{field:?} is no field; fields: {}", known.join(", "))));
            }
            if column.is_empty() {
                return Err(("signals.input.columns", format!("{field} must name a column")));
            }
        }
        if !(self.time_scale.is_finite() && self.time_scale > 0.0) {
            return Err(("signals.input.time_scale", "must be a number above 0 (seconds per unit)".into()));
        }
        if !(self.min_confidence.is_finite() && (0.0..=1.0).contains(&self.min_confidence)) {
            return Err(("signals.input.min_confidence", "must be from 0 to 1".into()));
        }
        Ok(())
    }

    /// The field a file's column (or key) gives, if any: the one it is mapped to, else the field
    /// of its name (a field's own name always works; a file that gives a field twice is refused
    /// where it is read).
    pub fn field_of(&self, column: &str) -> Option<&'static str> {
        let name = self.columns.iter().find(|(_, c)| c.as_str() == column).map_or(column, |(field, _)| field.as_str());
        known_fields().into_iter().find(|f| *f == name)
    }

    /// A file's column (or a line's key) as the field it gives: `Ok(None)` for one skipped, an
    /// error for one that is no field.
    pub fn field(&self, column: &str) -> Result<Option<&'static str>, String> {
        match self.field_of(column) {
            Some(f) => Ok(Some(f)),
            None if self.ignore_other_columns => Ok(None),
            None => Err(format!(
                "unknown column {column:?}: fields are {} (name the file's own under [signals.input.columns], or set \
                 signals.input.ignore_other_columns = true)",
                known_fields().join(", ")
            )),
        }
    }
}

/// One record, parsed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sample {
    Gaze(GazeSample),
    Hand(f64, f64, f64),
    Task(f64, TaskEvent),
}

impl Sample {
    pub fn t(&self) -> f64 {
        match self {
            Self::Gaze(g) => g.t,
            Self::Hand(t, ..) => *t,
            Self::Task(t, _) => *t,
        }
    }

    pub fn stream(&self) -> &'static str {
        match self {
            Self::Gaze(_) => "gaze",
            Self::Hand(..) => "hand",
            Self::Task(..) => "task",
        }
    }
}

/// The display's size in pixels, for pixel coordinates.
pub type Pixels = Option<(f64, f64)>;

/// A record (fields by their own names, `None` for null or an empty cell) as a sample of
/// `stream` (the record's own `stream` field wins); the message names the field at fault.
pub fn parse(
    fields: &[(&'static str, Option<Scalar>)],
    stream: Option<&str>,
    input: &Input,
    pixels: Pixels,
) -> Result<Sample, String> {
    let record = Fields::new(fields);
    let get = |name: &str| record.get(name);
    let stream = match get("stream") {
        Some(Scalar::Text(s)) => s.as_str(),
        Some(other) => return Err(format!("stream must be gaze, hand or task, got {other}")),
        None => stream.ok_or("a record needs its stream (gaze, hand or task)")?,
    };
    let allowed: &[&str] = match stream {
        "gaze" => &GAZE_FIELDS,
        "hand" => &HAND_FIELDS,
        "task" => &TASK_FIELDS,
        other => return Err(format!("unknown stream {}: allowed gaze, hand, task", Scalar::Text(other.into()))),
    };
    let other = |f: &&'static str| !allowed.contains(f);
    if let Some((f, _)) = fields.iter().filter(|(_, v)| v.is_some()).find(|(f, _)| other(f)) {
        return Err(format!("{f} is not a field of the {stream} stream (its fields: {})", allowed.join(", ")));
    }
    let t = get("t").ok_or("missing field \"t\"")?;
    let t = t.finite().map(|t| t * input.time_scale).filter(|t| (0.0..=MAX_T).contains(t)).ok_or_else(|| {
        format!("t must be a time from 0 to {MAX_T:e} seconds (times time_scale {}), got {t}", input.time_scale)
    })?;
    let number = |name: &str| record.number(name);
    let point = |x: Option<f64>, y: Option<f64>| match (x, y, input.coordinates, pixels) {
        (Some(x), Some(y), Coordinates::Pixels, Some((w, h))) => Some((x / w, y / h)),
        (Some(x), Some(y), _, _) => Some((x, y)),
        _ => None,
    };
    match stream {
        "gaze" => {
            let valid = match (get("valid"), number("confidence")?) {
                (Some(v), _) => v.flag().ok_or_else(|| format!("valid must be true/false or 1/0, got {v}"))?,
                (None, Some(c)) => c >= input.min_confidence,
                (None, None) => true,
            };
            let pupil = match (number("pupil")?, number("pupil_left")?, number("pupil_right")?) {
                (Some(p), _, _) => p,
                (None, l, r) => super::pupil::both_eyes(l.unwrap_or(f64::NAN), r.unwrap_or(f64::NAN)),
            };
            let at = point(number("x")?, number("y")?)
                .filter(|&(x, y)| (-1.0..=2.0).contains(&x) && (-1.0..=2.0).contains(&y));
            Ok(Sample::Gaze(match (valid, at) {
                (true, Some((x, y))) => GazeSample { t, x, y, pupil },
                (true, None) => GazeSample { t, x: f64::NAN, y: f64::NAN, pupil },
                (false, _) => GazeSample { t, x: f64::NAN, y: f64::NAN, pupil: f64::NAN },
            }))
        }
        "hand" => {
            let (x, y) = (number("x")?.ok_or("missing field \"x\"")?, number("y")?.ok_or("missing field \"y\"")?);
            let (x, y) = point(Some(x), Some(y)).unwrap_or((x, y));
            Ok(Sample::Hand(t, x, y))
        }
        _ => task_event(&record, &point).map(|e| Sample::Task(t, e)),
    }
}

/// A JSON line's object (its members by the line's own names) as a sample, through `input`.
pub fn sample_of(object: Object, input: &Input, pixels: Pixels) -> Result<Sample, String> {
    let mut fields = Vec::with_capacity(object.0.len());
    for (key, value) in object.0 {
        if let Some(f) = input.field(&key)? {
            if fields.iter().any(|(g, _)| *g == f) {
                return Err(format!("{key:?} gives the field {f} twice"));
            }
            fields.push((f, value));
        }
    }
    parse(&fields, None, input, pixels)
}

/// Every field, in the order of [`Fields`]' slots.
const FIELDS: [&str; 13] = [
    "stream",
    "t",
    "x",
    "y",
    "pupil",
    "pupil_left",
    "pupil_right",
    "valid",
    "confidence",
    "kind",
    "id",
    "radius",
    "setting",
];

/// A field's slot (a `match`, not a search: millions of records go through it).
fn slot(name: &str) -> Option<usize> {
    Some(match name {
        "stream" => 0,
        "t" => 1,
        "x" => 2,
        "y" => 3,
        "pupil" => 4,
        "pupil_left" => 5,
        "pupil_right" => 6,
        "valid" => 7,
        "confidence" => 8,
        "kind" => 9,
        "id" => 10,
        "radius" => 11,
        "setting" => 12,
        _ => return None,
    })
}

/// A record's values by field.
struct Fields<'a>([Option<&'a Scalar>; FIELDS.len()]);

impl<'a> Fields<'a> {
    fn new(fields: &'a [(&'static str, Option<Scalar>)]) -> Self {
        let mut out = [None; FIELDS.len()];
        for (name, value) in fields {
            if let Some(k) = slot(name) {
                out[k] = value.as_ref();
            }
        }
        Self(out)
    }

    fn get(&self, name: &str) -> Option<&'a Scalar> {
        slot(name).and_then(|k| self.0[k])
    }

    fn number(&self, name: &str) -> Result<Option<f64>, String> {
        match self.get(name) {
            None => Ok(None),
            Some(v) => v.finite().map(Some).ok_or_else(|| format!("{name} must be a number, got {v}")),
        }
    }
}

fn task_event(
    record: &Fields<'_>,
    point: &dyn Fn(Option<f64>, Option<f64>) -> Option<(f64, f64)>,
) -> Result<TaskEvent, String> {
    let get = |name: &str| record.get(name);
    let number = |name: &str| record.number(name);
    let kinds = "target, reached, success, error, setting";
    let id = || -> Result<u64, String> {
        let v = get("id").ok_or("missing field \"id\"")?;
        v.count().ok_or_else(|| format!("id must be a non-negative integer, got {v}"))
    };
    match get("kind") {
        Some(Scalar::Text(k)) => match k.as_str() {
            "target" => {
                let (x, y) = point(number("x")?, number("y")?).ok_or("a target needs x and y")?;
                let radius = number("radius")?.ok_or("missing field \"radius\"")?;
                if !(radius > 0.0 && radius <= 2.0) {
                    return Err(format!("radius must be above 0 and at most 2 (normalized), got {radius}"));
                }
                Ok(TaskEvent::Target { id: id()?, x, y, radius })
            }
            "reached" => Ok(TaskEvent::Reached { id: id()? }),
            "success" => Ok(TaskEvent::Success),
            "error" => Ok(TaskEvent::Error),
            "setting" => {
                let v = get("setting").ok_or("missing field \"setting\"")?;
                match v.count() {
                    Some(s) if s < 9 => Ok(TaskEvent::Setting { setting: s as usize }),
                    _ => Err(format!("setting must be an integer from 0 to 8, got {v}")),
                }
            }
            _ => Err(format!("kind must be one of {kinds}, got {}", Scalar::Text(k.clone()))),
        },
        Some(other) => Err(format!("kind must be one of {kinds}, got {other}")),
        None => Err(format!("missing field \"kind\" ({kinds})")),
    }
}

/// Gathers samples into a [`Recording`], each stream's time never going back.
#[derive(Debug, Default)]
pub struct Builder {
    recording: Recording,
    samples: usize,
}

impl Builder {
    /// Adds a sample; an error says which stream's time went back, or that there are too many.
    pub fn push(&mut self, sample: Sample) -> Result<(), String> {
        let last = match sample {
            Sample::Gaze(_) => self.recording.gaze.last().map(|g| g.t),
            Sample::Hand(..) => self.recording.hand.last().map(|h| h.0),
            Sample::Task(..) => self.recording.events.last().map(|e| e.0),
        };
        if let Some(last) = last.filter(|&l| sample.t() < l) {
            return Err(format!(
                "t = {} goes back from {} on the {} stream (each stream's times must not decrease)",
                sample.t(),
                last,
                sample.stream()
            ));
        }
        if self.samples >= MAX_SAMPLES {
            return Err(format!("more than {MAX_SAMPLES} samples"));
        }
        self.samples += 1;
        match sample {
            Sample::Gaze(g) => self.recording.gaze.push(g),
            Sample::Hand(t, x, y) => self.recording.hand.push((t, x, y)),
            Sample::Task(t, e) => self.recording.events.push((t, e)),
        }
        Ok(())
    }

    /// Adds every sample of `later` (gathered apart, from the rest of a file) after these; an
    /// error names the stream whose time would go back at the join.
    pub fn append(&mut self, later: Builder) -> Result<(), String> {
        let r = &self.recording;
        let joins = [
            ("gaze", r.gaze.last().map(|g| g.t), later.recording.gaze.first().map(|g| g.t)),
            ("hand", r.hand.last().map(|h| h.0), later.recording.hand.first().map(|h| h.0)),
            ("task", r.events.last().map(|e| e.0), later.recording.events.first().map(|e| e.0)),
        ];
        if let Some((stream, Some(last), Some(first))) =
            joins.into_iter().find(|(_, l, f)| matches!((l, f), (Some(l), Some(f)) if f < l))
        {
            return Err(format!("t = {first} goes back from {last} on the {stream} stream"));
        }
        if self.samples + later.samples > MAX_SAMPLES {
            return Err(format!("more than {MAX_SAMPLES} samples"));
        }
        self.samples += later.samples;
        let later = later.recording;
        self.recording.gaze.extend(later.gaze);
        self.recording.hand.extend(later.hand);
        self.recording.events.extend(later.events);
        Ok(())
    }

    pub fn finish(self) -> Recording {
        self.recording
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fields(pairs: &[(&'static str, &str)]) -> Vec<(&'static str, Option<Scalar>)> {
        pairs.iter().map(|(k, v)| (*k, if v.is_empty() { None } else { Some(Scalar::from_cell(v)) })).collect()
    }

    #[test]
    fn records_of_each_stream() {
        let input = Input::default();
        let g = parse(
            &fields(&[
                ("stream", "gaze"),
                ("t", "1.5"),
                ("x", "0.5"),
                ("y", "0.25"),
                ("pupil_left", "3"),
                ("pupil_right", "4"),
            ]),
            None,
            &input,
            None,
        );
        assert_eq!(g, Ok(Sample::Gaze(GazeSample { t: 1.5, x: 0.5, y: 0.25, pupil: 3.5 })));
        let Ok(Sample::Gaze(lost)) = parse(
            &fields(&[("t", "2"), ("x", "0.5"), ("y", "0.5"), ("confidence", "0.3"), ("pupil", "3")]),
            Some("gaze"),
            &input,
            None,
        ) else {
            panic!()
        };
        assert!(lost.x.is_nan() && lost.pupil.is_nan());
        let Ok(Sample::Gaze(far)) =
            parse(&fields(&[("t", "2"), ("x", "5"), ("y", "0.5"), ("pupil", "3")]), Some("gaze"), &input, None)
        else {
            panic!()
        };
        assert!(far.x.is_nan() && far.pupil == 3.0);
        let pixels = Input { coordinates: Coordinates::Pixels, time_scale: 0.001, ..Input::default() };
        assert_eq!(
            parse(&fields(&[("t", "1500"), ("x", "960"), ("y", "270")]), Some("hand"), &pixels, Some((1920.0, 1080.0))),
            Ok(Sample::Hand(1.5, 0.5, 0.25))
        );
        assert_eq!(
            parse(
                &fields(&[
                    ("stream", "task"),
                    ("t", "3"),
                    ("kind", "target"),
                    ("id", "4"),
                    ("x", "0.1"),
                    ("y", "0.2"),
                    ("radius", "0.05")
                ]),
                None,
                &input,
                None
            ),
            Ok(Sample::Task(3.0, TaskEvent::Target { id: 4, x: 0.1, y: 0.2, radius: 0.05 }))
        );
    }

    #[test]
    fn bad_records_say_what_is_wrong() {
        let input = Input::default();
        for (pairs, stream, message) in [
            (vec![("stream", "eeg"), ("t", "1")], None, "unknown stream \"eeg\""),
            (vec![("t", "1")], None, "needs its stream"),
            (vec![("t", "x")], Some("hand"), "t must be a time"),
            (vec![("t", "-1"), ("x", "0"), ("y", "0")], Some("hand"), "t must be a time"),
            (vec![("t", "1"), ("x", "0")], Some("hand"), "missing field \"y\""),
            (
                vec![("t", "1"), ("x", "0"), ("y", "0"), ("pupil", "3")],
                Some("hand"),
                "pupil is not a field of the hand stream",
            ),
            (vec![("t", "1"), ("x", "left")], Some("gaze"), "x must be a number, got \"left\""),
            (vec![("t", "1"), ("valid", "2")], Some("gaze"), "valid must be true/false or 1/0"),
            (vec![("t", "1"), ("kind", "jump")], Some("task"), "kind must be one of"),
            (
                vec![("t", "1"), ("kind", "target"), ("x", "0"), ("y", "0"), ("radius", "0"), ("id", "1")],
                Some("task"),
                "radius must be above 0",
            ),
            (vec![("t", "1"), ("kind", "reached"), ("id", "-1")], Some("task"), "id must be a non-negative integer"),
            (
                vec![("t", "1"), ("kind", "setting"), ("setting", "9")],
                Some("task"),
                "setting must be an integer from 0 to 8",
            ),
        ] {
            let e = parse(&fields(&pairs), stream, &input, None).unwrap_err();
            assert!(e.contains(message), "{pairs:?}: {e}");
        }
        let mut b = Builder::default();
        b.push(Sample::Hand(2.0, 0.0, 0.0)).unwrap();
        b.push(Sample::Gaze(GazeSample { t: 1.0, x: 0.0, y: 0.0, pupil: 3.0 })).unwrap();
        let e = b.push(Sample::Hand(1.0, 0.0, 0.0)).unwrap_err();
        assert!(e.contains("t = 1 goes back from 2 on the hand stream"), "{e}");
    }

    #[test]
    fn renamed_columns() {
        let input = Input { columns: [("t".to_string(), "timestamp".to_string())].into(), ..Input::default() };
        assert_eq!(input.field_of("timestamp"), Some("t"));
        assert_eq!(input.field_of("t"), Some("t"));
        assert_eq!(input.field_of("x"), Some("x"));
        assert_eq!(input.field_of("norm_pos_x"), None);
        let bad = Input { columns: [("when".to_string(), "timestamp".to_string())].into(), ..Input::default() };
        assert!(bad.check().unwrap_err().1.contains("\"when\" is no field"));
    }
}
