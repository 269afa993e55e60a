//! `uee features`: recordings of raw samples (gaze, hand, task events) put through the signals
//! pipeline (`uee_embodiment::signals`), one row per step and recording: the raw signals, their
//! bins under the config's `[calibration]`, the setting in force and the data quality, as CSV or
//! JSON lines. `uee fit` reads what this writes.

use std::path::{Path, PathBuf};

use uee_embodiment::signals::features::{Extracted, Features};
use uee_embodiment::signals::FeatureOptions;
use uee_embodiment::{Calibration, Modality};

use crate::config::{self, ConfigSource};
use crate::{Error, Result};

/// One recording: a file holding its streams, or a folder whose `.csv` and `.jsonl` files are its
/// streams (read in name order); named after the file's stem or the folder.
#[derive(Clone, Debug)]
pub struct FeaturesJob {
    pub config: ConfigSource,
    pub recordings: Vec<PathBuf>,
    pub threads: Option<u16>,
}

/// How a features file is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeaturesFormat {
    Csv,
    JsonLines,
}

impl FeaturesFormat {
    /// The format a file name asks for: `.csv`, or `.jsonl` / `.ndjson` / `.json`.
    pub fn of(path: &Path) -> Result<Self> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("csv") => Ok(Self::Csv),
            Some("jsonl" | "ndjson" | "json") => Ok(Self::JsonLines),
            _ => Err(Error::argument("out", format!("{}: give a .csv or .jsonl file", path.display()))),
        }
    }
}

/// What the pipeline found in each recording.
#[derive(Clone, Debug)]
pub struct FeatureSet {
    pub names: Vec<String>,
    pub extracted: Vec<Extracted>,
    pub calibration: Option<Calibration>,
    pub options: FeatureOptions,
}

/// The files of one recording argument, and its name.
fn recording_files(path: &Path) -> Result<(String, Vec<PathBuf>)> {
    let name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "recording".into());
    if !path.is_dir() {
        if !path.is_file() {
            return Err(Error::NotFound(format!("{}: no such file or folder", path.display())));
        }
        return Ok((name, vec![path.to_path_buf()]));
    }
    let discovery = crate::inputs::Discovery {
        takes: |n| [".csv", ".jsonl", ".ndjson", ".json"].iter().any(|e| n.ends_with(e)),
        own: &[],
        none_found: "no .csv or .jsonl files in this folder",
    };
    let found = crate::inputs::discover(&[path.to_path_buf()], &discovery)?;
    Ok((name, found.files))
}

/// Reads and processes every recording (in parallel; the result in the order given).
pub fn features(job: &FeaturesJob) -> Result<FeatureSet> {
    let live = config::live_config(&job.config)?;
    let options = live.signals.as_deref().cloned().ok_or_else(|| {
        Error::usage(
            "config: give a [signals] table with the display at least (signals.display: width_px, height_px, \
             width_cm, height_cm, distance_cm); see docs/signals.md",
        )
    })?;
    if job.recordings.is_empty() {
        return Err(Error::argument("recordings", "give at least one recording (a file or a folder)"));
    }
    let mut names = Vec::new();
    let mut files = Vec::new();
    for path in &job.recordings {
        let (name, f) = recording_files(path)?;
        names.push(name);
        files.push(f);
    }
    let pool = crate::pool(job.threads)?;
    let extracted = pool
        .install(|| uee_study::recordings::extract_all(&files, &options))
        .map_err(|e| Error::usage(e.to_string()))?;
    Ok(FeatureSet { names, extracted, calibration: live.calibration, options })
}

/// `uee features`: [`features`] written as `out` (its format from its name); a bad name or an
/// existing file (unless `overwrite`) is refused before any work.
pub fn features_to(job: &FeaturesJob, out: &Path, overwrite: bool) -> Result<(FeatureSet, PathBuf)> {
    FeaturesFormat::of(out)?;
    crate::fit::refuse_existing(out, overwrite)?;
    let set = features(job)?;
    let written = set.write(out, overwrite)?;
    Ok((set, written))
}

/// The columns of a features file, in order.
pub fn columns() -> Vec<&'static str> {
    let signals = Modality::ALL.map(Modality::signal);
    let extra = uee_embodiment::signals::features::EXTRA_COLUMNS;
    ["operator", "t", "setting"].into_iter().chain(signals).chain(extra).collect()
}

/// One value of a row: a number, a flag, text, or missing.
enum Cell {
    Number(f64),
    Count(usize),
    Flag(bool),
    Text(String),
    Missing,
    Empty,
}

impl Cell {
    fn csv(&self) -> String {
        match self {
            Cell::Number(x) => x.to_string(),
            Cell::Count(n) => n.to_string(),
            Cell::Flag(b) => b.to_string(),
            Cell::Text(t) if t.contains([',', '"', '\n', '\r']) => format!("\"{}\"", t.replace('"', "\"\"")),
            Cell::Text(t) => t.clone(),
            Cell::Missing => "null".into(),
            Cell::Empty => String::new(),
        }
    }

    fn json(&self) -> serde_json::Value {
        match self {
            Cell::Number(x) => {
                serde_json::Number::from_f64(*x).map_or(serde_json::Value::Null, serde_json::Value::Number)
            }
            Cell::Count(n) => (*n).into(),
            Cell::Flag(b) => (*b).into(),
            Cell::Text(t) => t.clone().into(),
            Cell::Missing | Cell::Empty => serde_json::Value::Null,
        }
    }
}

fn row(operator: &str, f: &Features, calibration: Option<&Calibration>) -> Vec<Cell> {
    let number = |x: Option<f64>| x.map_or(Cell::Missing, Cell::Number);
    let bins = calibration.map(|c| f.reading(c));
    let mut out = vec![
        Cell::Text(operator.to_string()),
        Cell::Number(f.end),
        f.setting.map_or(Cell::Empty, Cell::Count),
        number(f.pupil_diameter),
        number(f.gaze_entropy),
        number(f.gaze_hand_lead),
        number(f.look_ahead_ratio),
        f.task_success.map_or(Cell::Missing, Cell::Flag),
        Cell::Number(f.start),
        Cell::Number(f.end),
    ];
    for m in Modality::ALL {
        out.push(match bins {
            None => Cell::Empty,
            Some(b) => b[m.index()].map_or(Cell::Missing, Cell::Count),
        });
    }
    let q = &f.quality;
    out.extend([
        Cell::Count(q.samples),
        Cell::Number(q.valid_share),
        Cell::Number(q.effective_rate),
        Cell::Count(q.blinks),
        Cell::Number(q.longest_gap),
    ]);
    out
}

impl FeatureSet {
    fn rows(&self) -> impl Iterator<Item = Vec<Cell>> + '_ {
        self.names
            .iter()
            .zip(&self.extracted)
            .flat_map(move |(name, e)| e.steps.iter().map(move |f| row(name, f, self.calibration.as_ref())))
    }

    /// The rows as CSV text, a header first.
    pub fn csv(&self) -> String {
        let mut text = columns().join(",");
        text.push('\n');
        for r in self.rows() {
            text.push_str(&r.iter().map(Cell::csv).collect::<Vec<_>>().join(","));
            text.push('\n');
        }
        text
    }

    /// The rows as JSON lines.
    pub fn json_lines(&self) -> String {
        let names = columns();
        let mut text = String::new();
        for r in self.rows() {
            let object: serde_json::Map<String, serde_json::Value> =
                names.iter().zip(&r).map(|(k, c)| (k.to_string(), c.json())).collect();
            text.push_str(&serde_json::Value::Object(object).to_string());
            text.push('\n');
        }
        text
    }

    /// Writes the rows as `out` (its format from its name), whole or not at all.
    pub fn write(&self, out: &Path, overwrite: bool) -> Result<PathBuf> {
        let text = match FeaturesFormat::of(out)? {
            FeaturesFormat::Csv => self.csv(),
            FeaturesFormat::JsonLines => self.json_lines(),
        };
        crate::fit::write_file_whole(out, &text, overwrite)
    }
}
