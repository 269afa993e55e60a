//! `uee features`: recordings of raw samples (gaze, hand, task events) put through the signals
//! pipeline (`uee_embodiment::signals`), one row per step and recording: the raw signals, their
//! bins under the config's `[calibration]`, the setting in force and the data quality, as CSV or
//! JSON lines. `uee fit` reads what this writes.

use std::path::{Path, PathBuf};

use uee_embodiment::signals::features::{Extracted, Features};
use uee_embodiment::signals::FeatureOptions;
use uee_embodiment::{Calibration, Modality};
use uee_study::recordings::FileKind;

use crate::config::{self, ConfigSource};
use crate::{Error, Result};

/// One recording: a file holding its streams, or a folder whose `.csv` and `.jsonl` files are its
/// streams (read in name order); named after the file's stem or the folder.
#[derive(Clone, Debug)]
pub struct FeaturesJob {
    pub config: ConfigSource,
    pub recordings: Vec<PathBuf>,
    pub threads: Option<u16>,
    /// Draw this minute (from 0) of the first recording: its raw traces, fixations, blinks and
    /// per-second signals (`features_to` writes it beside the rows).
    pub figure_minute: Option<usize>,
}

/// How a features file is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeaturesFormat {
    Csv,
    JsonLines,
}

/// The format `--out`'s name asks for (by the extensions a recording's files have).
fn format_of(path: &Path) -> Result<FeaturesFormat> {
    match FileKind::of(path) {
        Some(FileKind::Csv) => Ok(FeaturesFormat::Csv),
        Some(FileKind::JsonLines) => Ok(FeaturesFormat::JsonLines),
        _ => Err(Error::argument("out", format!("{}: give a .csv or .jsonl file", path.display()))),
    }
}

/// What the pipeline found in each recording.
#[derive(Clone, Debug)]
pub struct FeatureSet {
    pub names: Vec<String>,
    pub extracted: Vec<Extracted>,
    pub calibration: Option<Calibration>,
    pub options: FeatureOptions,
    /// The figure asked for.
    pub figure: Option<uee_report::figures::Figure>,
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
        takes: |n| FileKind::of(Path::new(n)).is_some(),
        own: &[],
        none_found: "no .csv, .jsonl or .xdf files in this folder",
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
    let figure = match job.figure_minute {
        None => None,
        Some(minute) => Some(minute_figure(&names[0], &files[0], &extracted[0], &live, &options, minute)?),
    };
    Ok(FeatureSet { names, extracted, calibration: live.calibration, options, figure })
}

/// The figure of one minute of a recording (read again: the rows keep no samples).
fn minute_figure(
    name: &str,
    files: &[PathBuf],
    extracted: &Extracted,
    live: &uee_embodiment::LiveConfig,
    options: &FeatureOptions,
    minute: usize,
) -> Result<uee_report::figures::Figure> {
    let minutes = extracted.steps.len().div_ceil(60).max(1);
    if minute >= minutes {
        return Err(Error::argument("figure", format!("{minute}: {name} has {minutes} minute(s), from 0")));
    }
    let paths: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
    let pixels = Some((options.display.width_px, options.display.height_px));
    let recording = uee_study::recordings::read_recording(&paths, &options.input, pixels)
        .map_err(|e| Error::usage(e.to_string()))?;
    uee_report::figures::draw_signal_minute(name, &recording, extracted, live.calibration.as_ref(), minute)
        .map_err(|e| Error::failed(e.to_string()))
}

/// `uee features`: [`features`] written as `out` (its format from its name), the figure (if
/// asked for) beside it as `STEM_minute_M.svg` and `.png`, all whole or none; a bad name or an
/// existing file (unless `overwrite`) is refused before any work.
pub fn features_to(job: &FeaturesJob, out: &Path, overwrite: bool) -> Result<(FeatureSet, Vec<PathBuf>)> {
    let format = format_of(out)?;
    let figure_paths = figure_paths(out, job.figure_minute);
    for p in std::iter::once(out.to_path_buf()).chain(figure_paths.iter().cloned()) {
        crate::fit::refuse_existing(&p, overwrite)?;
    }
    let set = features(job)?;
    let text = set.text(format);
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = |p: &Path| p.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    let mut dir = uee_report::OutputDir::create(parent)?;
    dir.write(&name(out), text.as_bytes())?;
    if let (Some(figure), [svg, png]) = (&set.figure, figure_paths.as_slice()) {
        dir.write(&name(svg), figure.svg.as_bytes())?;
        dir.write(&name(png), &figure.png)?;
    }
    let written = dir.commit()?;
    Ok((set, written))
}

/// Where the figure of `minute` goes beside `out`.
fn figure_paths(out: &Path, minute: Option<usize>) -> Vec<PathBuf> {
    let Some(minute) = minute else { return Vec::new() };
    let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "features".into());
    ["svg", "png"].iter().map(|ext| out.with_file_name(format!("{stem}_minute_{minute}.{ext}"))).collect()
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
    let bins = calibration.map(|c| f.reading(Some(c)));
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

    /// The rows as text in `format`.
    pub fn text(&self, format: FeaturesFormat) -> String {
        match format {
            FeaturesFormat::Csv => self.csv(),
            FeaturesFormat::JsonLines => self.json_lines(),
        }
    }
}
