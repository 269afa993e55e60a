//! The observation schema (SPEC section 2), owned here once: the five modalities the controller
//! observes each second, how many bins each has, the raw signal each is binned from, the
//! calibration that bins a raw signal, and the one conversion from what a record gives (a live
//! line of `uee control`, a row that `uee fit` reads) to an observation. A leaf module: the
//! operator, the controllers, the session, the live controller and the study's fitting all use it
//! without importing one another.
//!
//! A record gives each modality either as its bin (`pupil`, `gte`, `ghlt`, `lat`: 0..=2; `task`:
//! 0 success, 1 error) or as its raw signal (`pupil_diameter`, `gaze_entropy`, `gaze_hand_lead`,
//! `look_ahead_ratio`: numbers, binned by a [`Calibration`]; `task_success`: true/false or 1/0),
//! all bins or all raw signals, each given (a value, or `null` for no valid data that second). A
//! modality given as `null` is missing in its [`Reading`]: the controller updates its beliefs on the modalities present,
//! and the fit's likelihood sums a missing one out.

use serde::{Deserialize, Serialize};

/// One of the five modalities, in the model's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Modality {
    Pupil,
    Gte,
    Ghlt,
    Lat,
    Task,
}

impl Modality {
    /// Every modality, in the model's order (the order of an [`Observation`]).
    pub const ALL: [Self; 5] = [Self::Pupil, Self::Gte, Self::Ghlt, Self::Lat, Self::Task];

    /// Its index in an [`Observation`] and in the model's modalities.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Its name: the field that gives its bin.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Pupil => "pupil",
            Self::Gte => "gte",
            Self::Ghlt => "ghlt",
            Self::Lat => "lat",
            Self::Task => "task",
        }
    }

    /// The number of its bins (outcomes).
    pub const fn bins(self) -> usize {
        match self {
            Self::Task => 2,
            _ => 3,
        }
    }

    /// The field that gives its raw signal.
    pub const fn signal(self) -> &'static str {
        match self {
            Self::Pupil => "pupil_diameter",
            Self::Gte => "gaze_entropy",
            Self::Ghlt => "gaze_hand_lead",
            Self::Lat => "look_ahead_ratio",
            Self::Task => "task_success",
        }
    }

    /// The modality named `name` (its bin field).
    pub fn named(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// The number of modalities.
pub const N_MODALITIES: usize = Modality::ALL.len();

/// The five binned observations of one second: pupil, GTE, GHLT, LAT (0-2), task (0 success, 1 error).
pub type Observation = [usize; N_MODALITIES];

/// One second's bins, each modality's `None` when the record did not give it.
pub type Reading = [Option<usize>; N_MODALITIES];

/// Modality indices in an [`Observation`].
pub const PUPIL: usize = Modality::Pupil.index();
pub const GTE: usize = Modality::Gte.index();
pub const GHLT: usize = Modality::Ghlt.index();
pub const LAT: usize = Modality::Lat.index();
pub const TASK: usize = Modality::Task.index();

/// The modalities' names (their bin fields), in the model's order.
pub const MODALITY_NAMES: [&str; N_MODALITIES] = {
    let mut names = [""; N_MODALITIES];
    let mut k = 0;
    while k < N_MODALITIES {
        names[k] = Modality::ALL[k].name();
        k += 1;
    }
    names
};

/// The number of bins of each modality, in the model's order.
pub const BINS: [usize; N_MODALITIES] = {
    let mut bins = [0; N_MODALITIES];
    let mut k = 0;
    while k < N_MODALITIES {
        bins[k] = Modality::ALL[k].bins();
        k += 1;
    }
    bins
};

/// The raw signals' fields, in the model's order.
pub const SIGNAL_NAMES: [&str; N_MODALITIES] = {
    let mut names = [""; N_MODALITIES];
    let mut k = 0;
    while k < N_MODALITIES {
        names[k] = Modality::ALL[k].signal();
        k += 1;
    }
    names
};

/// The largest `t` taken (seconds): Unix time fits; beyond it a second is lost to rounding.
pub const MAX_T: f64 = 1e12;

/// How a raw signal maps to [0, 1] and to its bin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalCalibration {
    /// The raw value that maps to 0.
    pub low: f64,
    /// The raw value that maps to 1 (may be below `low` for a signal that falls as its latent rises).
    pub high: f64,
    /// Bin edges on [0, 1]: below the first is bin 0, below the second bin 1, else bin 2.
    #[serde(default = "default_thresholds")]
    pub thresholds: [f64; 2],
}

fn default_thresholds() -> [f64; 2] {
    [1.0 / 3.0, 2.0 / 3.0]
}

impl SignalCalibration {
    /// Low and high finite and apart, the thresholds ordered on [0, 1]: the key at fault (under
    /// `key`, the signal's table) and why.
    fn check(&self, key: &'static str, thresholds_key: &'static str) -> Result<(), (&'static str, String)> {
        if !(self.low.is_finite() && self.high.is_finite()) || self.low == self.high {
            return Err((key, "low and high must be finite and differ".into()));
        }
        let [a, b] = self.thresholds;
        if !(0.0 <= a && a <= b && b <= 1.0) {
            return Err((thresholds_key, format!("must satisfy 0 <= a <= b <= 1, got [{a}, {b}]")));
        }
        Ok(())
    }

    /// The value on [0, 1] (clamped) and its bin.
    pub fn bin(&self, raw: f64) -> (f64, usize) {
        let x = ((raw - self.low) / (self.high - self.low)).clamp(0.0, 1.0);
        let [a, b] = self.thresholds;
        (
            x,
            if x < a {
                0
            } else if x < b {
                1
            } else {
                2
            },
        )
    }
}

/// The per-operator calibration of the four raw signals that are binned (task success is not).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    pub pupil_diameter: SignalCalibration,
    pub gaze_entropy: SignalCalibration,
    pub gaze_hand_lead: SignalCalibration,
    pub look_ahead_ratio: SignalCalibration,
}

impl Calibration {
    /// The calibration of a modality's raw signal (none for the task).
    pub fn of(&self, m: Modality) -> Option<&SignalCalibration> {
        match m {
            Modality::Pupil => Some(&self.pupil_diameter),
            Modality::Gte => Some(&self.gaze_entropy),
            Modality::Ghlt => Some(&self.gaze_hand_lead),
            Modality::Lat => Some(&self.look_ahead_ratio),
            Modality::Task => None,
        }
    }

    /// Each signal's low and high finite and apart, its thresholds ordered on [0, 1]: the key at
    /// fault (`calibration.gaze_entropy`, say) and why.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for m in Modality::ALL {
            let (key, thresholds) = match m {
                Modality::Pupil => ("calibration.pupil_diameter", "calibration.pupil_diameter.thresholds"),
                Modality::Gte => ("calibration.gaze_entropy", "calibration.gaze_entropy.thresholds"),
                Modality::Ghlt => ("calibration.gaze_hand_lead", "calibration.gaze_hand_lead.thresholds"),
                Modality::Lat => ("calibration.look_ahead_ratio", "calibration.look_ahead_ratio.thresholds"),
                Modality::Task => continue,
            };
            if let Some(c) = self.of(m) {
                c.check(key, thresholds)?;
            }
        }
        Ok(())
    }
}

/// A field's value as written: a JSON scalar, or a CSV cell read as one (`true`, `2`, `0.5`;
/// anything else is text). Lines and rows read their values through this one type, so that a
/// value means the same in `uee control` and in `uee fit`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Scalar {
    Bool(bool),
    Number(serde_json::Number),
    Text(String),
}

/// Whether `s` is a number in JSON's grammar: `-? (0 | [1-9][0-9]*) (. [0-9]+)? ([eE] [+-]? [0-9]+)?`.
fn is_json_number(s: &str) -> bool {
    let b = s.as_bytes();
    let mut i = usize::from(b.first() == Some(&b'-'));
    let digits = |i: &mut usize| {
        let from = *i;
        while *i < b.len() && b[*i].is_ascii_digit() {
            *i += 1;
        }
        *i - from
    };
    let whole = i;
    match digits(&mut i) {
        0 => return false,
        n if n > 1 && b[whole] == b'0' => return false,
        _ => {}
    }
    if b.get(i) == Some(&b'.') {
        i += 1;
        if digits(&mut i) == 0 {
            return false;
        }
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        if matches!(b.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        if digits(&mut i) == 0 {
            return false;
        }
    }
    i == b.len()
}

impl Scalar {
    /// A CSV cell: a JSON boolean or number if it is one, else text.
    pub fn from_cell(cell: &str) -> Self {
        let trimmed = cell.trim();
        match trimmed {
            "true" => Scalar::Bool(true),
            "false" => Scalar::Bool(false),
            // A number as JSON writes it, read as serde_json reads one (correctly rounded),
            // without its parser: a recording has millions of cells.
            number if is_json_number(number) => {
                use serde_json::Number;
                // An integer is an integer while it fits (-0 is a float, as serde_json has it).
                let integer = match number.contains(['.', 'e', 'E']) {
                    true => None,
                    false => number
                        .parse::<u64>()
                        .map(Number::from)
                        .ok()
                        .or_else(|| number.parse::<i64>().ok().filter(|&i| i != 0).map(Number::from)),
                };
                let n = integer.or_else(|| number.parse::<f64>().ok().and_then(Number::from_f64));
                n.map_or_else(|| Scalar::Text(cell.to_string()), Scalar::Number)
            }
            _ => Scalar::Text(cell.to_string()),
        }
    }

    /// A JSON value that is a scalar; `None` for null; an array or object is refused, shown.
    pub fn from_json(value: &serde_json::Value) -> Result<Option<Self>, String> {
        use serde_json::Value;
        match value {
            Value::Null => Ok(None),
            Value::Bool(b) => Ok(Some(Scalar::Bool(*b))),
            Value::Number(n) => Ok(Some(Scalar::Number(n.clone()))),
            Value::String(s) => Ok(Some(Scalar::Text(s.clone()))),
            other => Err(shorten(&other.to_string())),
        }
    }

    /// The value as a non-negative integer (an integer written without a fraction or exponent).
    pub fn count(&self) -> Option<u64> {
        match self {
            Scalar::Number(n) => n.as_u64(),
            _ => None,
        }
    }

    /// The value as a finite number.
    pub fn finite(&self) -> Option<f64> {
        match self {
            Scalar::Number(n) => n.as_f64().filter(|x| x.is_finite()),
            _ => None,
        }
    }

    /// The value as a flag: true/false or 1/0.
    pub fn flag(&self) -> Option<bool> {
        match self {
            Scalar::Bool(b) => Some(*b),
            Scalar::Number(n) => match n.as_u64() {
                Some(1) => Some(true),
                Some(0) => Some(false),
                _ => None,
            },
            Scalar::Text(_) => None,
        }
    }
}

impl std::fmt::Display for Scalar {
    /// As written, cut to 40 characters (a 300-digit number is not echoed whole).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let text = match self {
            Scalar::Bool(b) => b.to_string(),
            Scalar::Number(n) => n.to_string(),
            Scalar::Text(t) => serde_json::to_string(t).unwrap_or_default(),
        };
        f.write_str(&shorten(&text))
    }
}

fn shorten(text: &str) -> String {
    const KEEP: usize = 40;
    match text.char_indices().nth(KEEP) {
        Some((cut, _)) => format!("{}... ({} characters)", &text[..cut], text.chars().count()),
        None => text.to_string(),
    }
}

/// A JSON object's members in order, each value a [`Scalar`] or null: a line of `uee control`,
/// a JSON-lines row of `uee fit`. A key given twice is refused (serde_json would keep the last).
#[derive(Debug, Clone, PartialEq)]
pub struct Object(pub Vec<(String, Option<Scalar>)>);

impl Object {
    /// Parses one line; the message says whether it is not JSON, not an object, or which member
    /// is wrong.
    pub fn parse(line: &str) -> Result<Self, String> {
        serde_json::from_str::<Self>(line).map_err(|e| match serde_json::from_str::<serde_json::Value>(line) {
            Ok(v) if !v.is_object() => "expected a JSON object".to_string(),
            Ok(_) => format!("bad JSON object: {e}"),
            Err(e) => format!("not valid JSON: {e}"),
        })
    }
}

impl<'de> Deserialize<'de> for Object {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Object;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a JSON object")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Object, A::Error> {
                let mut out: Vec<(String, Option<Scalar>)> = Vec::new();
                while let Some(key) = map.next_key::<String>()? {
                    if out.iter().any(|(k, _)| *k == key) {
                        return Err(serde::de::Error::custom(format!("field {key:?} is given twice")));
                    }
                    let value = map.next_value::<serde_json::Value>()?;
                    let value = Scalar::from_json(&value).map_err(|v| {
                        serde::de::Error::custom(format!("{key} must be a number, true/false or text, got {v}"))
                    })?;
                    out.push((key, value));
                }
                Ok(Object(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// A record's time `t`: a number of seconds from 0 to [`MAX_T`].
pub fn time(value: &Scalar) -> Result<f64, String> {
    value
        .finite()
        .filter(|t| (0.0..=MAX_T).contains(t))
        .ok_or_else(|| format!("t must be a number of seconds from 0 to {MAX_T:e}, got {value}"))
}

/// What one record gives for one field: nothing, `null` (the modality had no valid data), or a
/// value.
#[derive(Debug, Clone, PartialEq, Default)]
enum Field {
    #[default]
    Absent,
    Null,
    Value(Scalar),
}

/// What one record gives for the observation: per modality its bin field or its raw signal
/// field, each a value or `null` (no valid data for that modality this second). Filled field by
/// field ([`Given::take`]), then converted once ([`Given::reading`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Given {
    bins: [Field; N_MODALITIES],
    signals: [Field; N_MODALITIES],
}

impl Given {
    /// Whether `name` is one of the observation's fields (a bin or a raw signal).
    pub fn is_field(name: &str) -> bool {
        MODALITY_NAMES.contains(&name) || SIGNAL_NAMES.contains(&name)
    }

    /// Every field of the observation, bins first, for messages and headers.
    pub fn fields() -> impl Iterator<Item = &'static str> {
        MODALITY_NAMES.into_iter().chain(SIGNAL_NAMES)
    }

    /// Takes the field `name` with its value (`None`: given as null, the modality missing).
    /// Returns false, taking nothing, when `name` is not an observation field.
    pub fn take(&mut self, name: &str, value: Option<Scalar>) -> bool {
        let field = value.map_or(Field::Null, Field::Value);
        if let Some(k) = MODALITY_NAMES.iter().position(|&n| n == name) {
            self.bins[k] = field;
        } else if let Some(k) = SIGNAL_NAMES.iter().position(|&n| n == name) {
            self.signals[k] = field;
        } else {
            return false;
        }
        true
    }

    /// Whether the record gives its bins (as opposed to raw signals).
    pub fn gives_bins(&self) -> bool {
        self.bins.iter().any(|f| *f != Field::Absent)
    }

    /// The bins: each given bin checked against its modality's range, each raw signal binned by
    /// its calibration, a modality given as `null` missing (`None`). All bins or all raw
    /// signals, every modality given (a value or null).
    pub fn reading(&self, calibration: Option<&Calibration>) -> Result<Reading, String> {
        let any_bins = self.gives_bins();
        let any_raw = self.signals.iter().any(|f| *f != Field::Absent);
        if any_bins && any_raw {
            return Err("give either the five bins or the raw signals, not both".into());
        }
        if !any_bins && !any_raw {
            return Err(format!(
                "no observation: give the bins ({}) or the raw signals ({})",
                MODALITY_NAMES.join(", "),
                SIGNAL_NAMES.join(", ")
            ));
        }
        let mut reading = [None; N_MODALITIES];
        for m in Modality::ALL {
            let k = m.index();
            let field = if any_bins { &self.bins[k] } else { &self.signals[k] };
            reading[k] = match field {
                Field::Null => None,
                Field::Absent => return Err(missing(m, any_bins)),
                Field::Value(v) if any_bins => {
                    let top = m.bins() - 1;
                    let bin = v.count().filter(|&b| b <= top as u64).map(|b| b as usize);
                    Some(bin.ok_or_else(|| format!("{} must be an integer 0..={top}, got {v}", m.name()))?)
                }
                Field::Value(v) => Some(signal_bin(m, v, calibration)?),
            };
        }
        Ok(reading)
    }
}

/// Why a record that does not give modality `m` is refused.
fn missing(m: Modality, bins: bool) -> String {
    let what = if bins {
        format!("missing field {:?} (an integer 0..={})", m.name(), m.bins() - 1)
    } else if m == Modality::Task {
        "missing field \"task_success\" (true/false or 1/0)".to_string()
    } else {
        format!("missing field {:?} (a number)", m.signal())
    };
    format!("{what}; give null when the modality has no valid data")
}

/// A raw signal's bin: a number binned by its calibration, or the task's success flag.
fn signal_bin(m: Modality, v: &Scalar, calibration: Option<&Calibration>) -> Result<usize, String> {
    if m == Modality::Task {
        return v
            .flag()
            .map(|success| usize::from(!success))
            .ok_or_else(|| format!("task_success must be true/false or 1/0, got {v}"));
    }
    let c = calibration
        .and_then(|c| c.of(m))
        .ok_or("raw signals need a [calibration] of the signals in the config; or give the bins")?;
    let x = v.finite().ok_or_else(|| format!("{} must be a finite number, got {v}", m.signal()))?;
    Ok(c.bin(x).1)
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_cell_means_what_the_json_scalar_would() {
        use super::Scalar;
        for cell in [
            "1",
            "-2.5",
            "1e3",
            "0.1",
            "18446744073709551616",
            "-9223372036854775809",
            "true",
            " false",
            "null",
            "abc",
            "\"x\"",
            "01",
            "1.",
            ".5",
            "NaN",
            "-",
            "",
            "+1",
            "1 2",
            "-0",
            "0.000",
            "1E+5",
            "2e-400",
            "1e400",
            " 7 ",
            "3.000000000000000444089209850062616169452667236328125",
            "1e",
            "1e+",
            "--1",
            "0x10",
            "inf",
        ] {
            let json = match serde_json::from_str::<Scalar>(cell) {
                Ok(s @ (Scalar::Bool(_) | Scalar::Number(_))) => s,
                _ => Scalar::Text(cell.to_string()),
            };
            assert_eq!(Scalar::from_cell(cell), json, "{cell:?}");
        }
    }

    use super::*;

    fn given(fields: &[(&str, &str)]) -> Given {
        let mut g = Given::default();
        for (name, cell) in fields {
            assert!(g.take(name, Some(Scalar::from_cell(cell))), "{name}");
        }
        g
    }

    fn calibration() -> Calibration {
        let s = SignalCalibration { low: 0.0, high: 1.0, thresholds: default_thresholds() };
        Calibration { pupil_diameter: s, gaze_entropy: s, gaze_hand_lead: s, look_ahead_ratio: s }
    }

    #[test]
    fn the_table_is_the_models_order() {
        assert_eq!(MODALITY_NAMES, ["pupil", "gte", "ghlt", "lat", "task"]);
        assert_eq!(BINS, [3, 3, 3, 3, 2]);
        assert_eq!(SIGNAL_NAMES[TASK], "task_success");
        assert_eq!(Modality::named("ghlt"), Some(Modality::Ghlt));
        assert_eq!(Modality::named("GHLT"), None);
    }

    #[test]
    fn bins_and_raw_signals_convert_once() {
        let g = given(&[("pupil", "2"), ("gte", "0"), ("ghlt", "1"), ("lat", "2"), ("task", "1")]);
        assert_eq!(g.reading(None).unwrap(), [Some(2), Some(0), Some(1), Some(2), Some(1)]);
        let raw = given(&[
            ("pupil_diameter", "0.9"),
            ("gaze_entropy", "0.1"),
            ("gaze_hand_lead", "0.5"),
            ("look_ahead_ratio", "7"),
            ("task_success", "true"),
        ]);
        assert_eq!(raw.reading(Some(&calibration())).unwrap(), [2, 0, 1, 2, 0].map(Some));
        assert!(raw.reading(None).unwrap_err().contains("[calibration]"));
    }

    #[test]
    fn a_null_modality_is_missing_and_an_absent_one_is_refused() {
        let g = given(&[("pupil", "2"), ("gte", "0"), ("ghlt", "1"), ("lat", "2")]);
        assert_eq!(
            g.reading(None).unwrap_err(),
            "missing field \"task\" (an integer 0..=1); give null when the modality has no valid data"
        );
        let mut g = g;
        assert!(g.take("task", None));
        let reading = g.reading(None).unwrap();
        assert_eq!(reading, [Some(2), Some(0), Some(1), Some(2), None]);
        let mut nothing = Given::default();
        for m in MODALITY_NAMES {
            nothing.take(m, None);
        }
        assert_eq!(nothing.reading(None).unwrap(), [None; N_MODALITIES]);
    }

    #[test]
    fn values_mean_the_same_whoever_reads_them() {
        for (cell, why) in [
            ("3", "pupil must be an integer 0..=2, got 3"),
            ("1.0", "pupil must be an integer 0..=2, got 1.0"),
            ("+1", "pupil must be an integer 0..=2, got \"+1\""),
            ("-0", "pupil must be an integer 0..=2, got -0.0"),
            ("true", "pupil must be an integer 0..=2, got true"),
        ] {
            let g = given(&[("pupil", cell)]);
            assert_eq!(g.reading(None).unwrap_err(), why, "{cell}");
        }
        let e = given(&[("pupil", &"9".repeat(300))]).reading(None).unwrap_err();
        assert_eq!(e, "pupil must be an integer 0..=2, got 1e+300");
        let e = given(&[("pupil", &"x".repeat(300))]).reading(None).unwrap_err();
        assert!(e.len() < 120 && e.contains("(302 characters)"), "{e}");
        let mut text_flag = given(&[("task_success", "\"true\"")]);
        for signal in &SIGNAL_NAMES[..4] {
            text_flag.take(signal, None);
        }
        assert!(text_flag.reading(None).unwrap_err().contains("true/false or 1/0"));
        assert_eq!(time(&Scalar::from_cell("-1")).unwrap_err(), "t must be a number of seconds from 0 to 1e12, got -1");
        assert!(given(&[("pupil", "1"), ("gaze_entropy", "1")]).reading(None).unwrap_err().contains("not both"));
        assert!(Given::default().reading(None).unwrap_err().starts_with("no observation"));
        let e = Object::parse(r#"{"pupil": 1, "pupil": 0}"#).unwrap_err();
        assert!(e.contains("\"pupil\" is given twice"), "{e}");
        assert!(Object::parse(r#"{"pupil": [1]}"#)
            .unwrap_err()
            .contains("pupil must be a number, true/false or text, got [1]"));
        assert_eq!(Object::parse("[1]").unwrap_err(), "expected a JSON object");
    }
}
