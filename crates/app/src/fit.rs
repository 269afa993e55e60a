//! `fit` (the controller's operator model fitted to recorded sessions) and `pilot` (simulated
//! pilot sessions for it), for `uee fit`, `uee pilot` and `uee.fit`. See docs/fit.md.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use uee_embodiment::{LiveConfig, OperatorSpec};
use uee_report::{files, fit as report, OutputDir};
use uee_study::fit::{
    self, data, Cancel, Fit, FitError, FitOptions, FitRequest, MatchFamily, OperatorModel, Parameter, PilotData,
    PilotPlan, PilotPopulation, PilotSchedule,
};

use crate::config::{self, ConfigSource};
use crate::inputs::{self, SessionFileKind};
use crate::{pool, Error, Result};

/// One input of a fit.
#[derive(Clone, Debug)]
pub enum FitInput {
    /// A session log of `uee control --log`, a CSV or JSON-lines file, or a folder of them.
    Path(PathBuf),
    /// Text read elsewhere (a DataFrame as CSV): its origin names it in messages.
    Text { origin: String, kind: SessionFileKind, text: String },
}

/// What to fit, as `uee fit` and `uee.fit` take it.
#[derive(Clone, Debug)]
pub struct FitJob {
    pub inputs: Vec<FitInput>,
    /// The controller to calibrate: where the fit starts, what it holds fixed, its calibration.
    pub config: ConfigSource,
    /// The parameters to estimate (None: all but drift; `Parameter::parse_list` reads names).
    pub free: Option<Vec<Parameter>>,
    /// The match function to fit (None: the config's).
    pub match_family: Option<MatchFamily>,
    pub types: Option<usize>,
    pub compare: bool,
    pub per_operator: bool,
    pub start_embodiment: [f64; 3],
    pub starts: usize,
    pub seed: u64,
    pub threads: Option<u16>,
    /// Set by the caller to stop the fit (Ctrl-C in Python): it then ends within moments with
    /// [`Error::Interrupted`].
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Told, as each input file is read, its name, the bytes read so far and its size (a front
    /// end shows progress for big files).
    pub reading: Option<fn(&str, u64, u64)>,
}

impl FitJob {
    /// The fit of `inputs` with the defaults of `uee fit`.
    pub fn new(inputs: Vec<FitInput>) -> Self {
        Self {
            inputs,
            config: ConfigSource::Default,
            free: None,
            match_family: None,
            types: None,
            compare: false,
            per_operator: false,
            start_embodiment: [1.0, 0.0, 0.0],
            starts: 3,
            seed: 2026,
            threads: None,
            cancel: None,
            reading: None,
        }
    }
}

/// A finished fit: what `uee fit` prints and writes.
pub struct Fitted {
    /// `fits[0]` is the fit reported; the others are compared with it.
    pub fits: Vec<Fit>,
    pub options: FitOptions,
    pub config: LiveConfig,
    /// Each input file (or text) by its origin.
    pub inputs: Vec<String>,
    pub sessions: usize,
    pub steps: usize,
    /// What reading the inputs noticed (a torn last record skipped).
    pub notes: Vec<String>,
    pub threads: Option<u16>,
    pub seconds: f64,
}

/// A checked fit with its data read, nothing fitted yet.
struct Prepared {
    request: FitRequest,
    config: LiveConfig,
    data: PilotData,
    inputs: Vec<String>,
    notes: Vec<String>,
}

/// Checks `job` and reads its inputs.
fn prepare(job: &FitJob) -> Result<Prepared> {
    crate::check_threads(job.threads)?;
    if !(1..=100).contains(&job.starts) {
        return Err(Error::argument("starts", format!("{}; allowed: 1 to 100", job.starts)));
    }
    let live = config::live_config(&job.config)?;
    let free = job.free.clone().unwrap_or_else(Parameter::default_free);
    let request = FitRequest {
        controller: live.controller.clone(),
        match_family: job.match_family,
        types: job.types,
        compare: job.compare,
        per_operator: job.per_operator,
        options: FitOptions {
            free,
            start_embodiment: job.start_embodiment,
            starts: job.starts,
            seed: job.seed,
            cancel: Cancel(job.cancel.clone()),
            ..FitOptions::default()
        },
    };
    request.base().map_err(|e| Error::usage(format!("config: {e}")))?;
    let (data, inputs, notes) = read_inputs(&job.inputs, &live, job.reading)?;
    Ok(Prepared { request, config: live, data, inputs, notes })
}

/// The sessions of one file's text, read as its kind.
fn read_kind(
    kind: SessionFileKind,
    text: &str,
    origin: &str,
    calibration: Option<&uee_embodiment::Calibration>,
) -> Result<data::Loaded> {
    match kind {
        SessionFileKind::Csv => data::read_csv(text, origin, calibration),
        SessionFileKind::JsonLines => data::read_json_lines(text, origin, calibration),
        SessionFileKind::Xdf => Err(uee_study::fit::data::DataError {
            origin: origin.to_string(),
            line: 0,
            why: "an XDF recording is read from its file".into(),
        }),
    }
    .map_err(|e| Error::usage(e.to_string()))
}

/// Every session of every input, folders expanded once here for every front end.
fn read_inputs(
    inputs: &[FitInput],
    live: &LiveConfig,
    reading: Option<fn(&str, u64, u64)>,
) -> Result<(PilotData, Vec<String>, Vec<String>)> {
    let calibration = live.calibration.as_ref();
    let mut loaded = Vec::new();
    let mut notes = Vec::new();
    for input in inputs {
        match input {
            FitInput::Path(path) => {
                let found = inputs::discover(std::slice::from_ref(path), &inputs::SESSION_FILES)?;
                notes.extend(found.notes);
                for file in found.files {
                    let name = file.display().to_string();
                    if SessionFileKind::of(&file) == Some(SessionFileKind::Xdf) {
                        let text = crate::recording::log_text(&crate::recording::streams(&file)?, &name)?;
                        loaded.push((name.clone(), read_kind(SessionFileKind::JsonLines, &text, &name, calibration)?));
                        continue;
                    }
                    let l = data::read_file_with(&file, calibration, |read, size| {
                        if let Some(tell) = reading {
                            tell(&name, read, size)
                        }
                    })
                    .map_err(|e| Error::usage(e.to_string()))?;
                    loaded.push((file.display().to_string(), l));
                }
            }
            FitInput::Text { origin, kind, text } => {
                loaded.push((origin.clone(), read_kind(*kind, text, origin, calibration)?));
            }
        }
    }
    if loaded.is_empty() {
        return Err(Error::usage("no inputs"));
    }
    let origins: Vec<String> = loaded.iter().map(|(o, _)| o.clone()).collect();
    notes.extend(loaded.iter().flat_map(|(_, l)| l.notes.clone()));
    let data = data::combine(loaded).map_err(|e| Error::usage(e.to_string()))?;
    Ok((data, origins, notes))
}

/// Fits the operator model; `before_work` runs once everything is checked and read, before the
/// fit (the CLI creates its output folder there, so that a bad `--out` costs no fit).
pub fn fit(job: &FitJob, before_work: impl FnOnce(&[String]) -> Result<()>) -> Result<Fitted> {
    let t0 = Instant::now();
    let Prepared { request, config, data, inputs, notes } = prepare(job)?;
    before_work(&notes)?;
    let pool = pool(job.threads)?;
    let fits = pool.install(|| request.run(&data)).map_err(|e| match e {
        FitError::Interrupted => Error::Interrupted(e.to_string()),
        other => Error::usage(other.to_string()),
    })?;
    Ok(Fitted {
        fits,
        options: request.options,
        config,
        inputs,
        sessions: data.sessions().len(),
        steps: data.steps(),
        notes,
        threads: job.threads,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

impl Fitted {
    /// The text of `fit.json`: the fit, its options and the comparison.
    pub fn json(&self) -> Result<String> {
        let file = report::FitFile {
            uee_version: env!("CARGO_PKG_VERSION"),
            inputs: &self.inputs,
            options: &self.options,
            fit: &self.fits[0],
            comparison: report::comparison(&self.fits),
        };
        serde_json::to_string(&file).map_err(|e| Error::failed(e.to_string()))
    }

    /// The text of `fitted.toml`.
    pub fn fitted_toml(&self) -> String {
        report::fitted_toml(&self.fits[0], &self.config, &self.inputs)
    }

    /// The tables `uee fit` prints (estimates, comparison, starts, bins, operators).
    pub fn tables(&self) -> Vec<uee_report::Table> {
        report::tables(&self.fits)
    }

    /// Writes fit.json, fitted.toml, fit.html and the figures into `dir` (not committed),
    /// printing the tables to `out`; `command` is shown in the report. Returns the files.
    pub fn write(&self, dir: &mut OutputDir, command: String, out: &mut dyn Write) -> Result<Vec<PathBuf>> {
        let mut params = files::run_params(command, self.threads, self.seconds);
        params.push(("sessions".into(), format!("{} ({} steps)", self.sessions, self.steps)));
        params.push(("free".into(), self.options.free.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")));
        let run = report::FitRun {
            fits: &self.fits,
            options: &self.options,
            base: &self.config,
            inputs: &self.inputs,
            params,
        };
        let mut out = out;
        Ok(report::write_fit(dir, &run, &mut out)?)
    }
}

/// Simulated pilot sessions, as `uee pilot` writes them.
#[derive(Clone, Debug)]
pub struct PilotJob {
    pub config: ConfigSource,
    pub operators: usize,
    pub steps: usize,
    pub schedule: PilotSchedule,
    pub dwell: usize,
    /// Every operator has exactly the config's model (else drawn as in the study).
    pub homogeneous: bool,
    pub seed: u64,
}

/// The most rows (operators x steps) one pilot file holds: about 2.5 GB of CSV, built in memory.
pub const MAX_PILOT_ROWS: u128 = 100_000_000;

/// The CSV text of simulated pilot sessions (`operator,t,setting,pupil,gte,ghlt,lat,task`).
pub fn pilot_csv(job: &PilotJob) -> Result<String> {
    let rows = job.operators as u128 * job.steps as u128;
    if rows > MAX_PILOT_ROWS {
        return Err(Error::argument(
            "operators",
            format!(
                "{} operators x {} steps = {rows} rows; one pilot file holds at most {MAX_PILOT_ROWS}: write several with different seeds",
                job.operators, job.steps
            ),
        ));
    }
    let live = config::live_config(&job.config)?;
    let population = if job.homogeneous {
        let m = OperatorModel::of_controller(&live.controller).map_err(|e| Error::usage(format!("config: {e}")))?;
        PilotPopulation::Homogeneous(m)
    } else {
        PilotPopulation::Drawn { spec: OperatorSpec::default(), positions: None }
    };
    let plan = PilotPlan { operators: job.operators, steps: job.steps, schedule: job.schedule, dwell: job.dwell };
    let sessions =
        fit::simulate_pilot(&population, &plan, &live.controller, job.seed).map_err(|e| Error::usage(e.to_string()))?;
    let mut text = String::from("operator,t,setting,pupil,gte,ghlt,lat,task\n");
    for s in &sessions {
        for (t, step) in s.steps.iter().enumerate() {
            let b = step.bins.map(|b| b.map_or("null".to_string(), |b| b.to_string()));
            let setting = step.setting.index();
            text.push_str(&format!("{},{t},{setting},{}\n", s.operator, b.join(",")));
        }
    }
    Ok(text)
}

pub(crate) fn refuse_existing(path: &Path, overwrite: bool) -> Result<()> {
    if !overwrite && std::fs::symlink_metadata(path).is_ok() {
        return Err(Error::argument(
            "out",
            format!("{} exists; replace it with overwrite (--overwrite), or choose another file", path.display()),
        ));
    }
    Ok(())
}

/// `uee pilot`: simulated pilot sessions written as the CSV file `out` (an existing one
/// refused before any work unless `overwrite`).
pub fn pilot(job: &PilotJob, out: &Path, overwrite: bool) -> Result<PathBuf> {
    refuse_existing(out, overwrite)?;
    let text = pilot_csv(job)?;
    write_file_whole(out, &text, overwrite)
}

/// Writes `text` as the file `path`, whole or not at all; an existing file is replaced only with
/// `overwrite` (a pilot file may be a lab's real recordings).
pub fn write_file_whole(path: &Path, text: &str, overwrite: bool) -> Result<PathBuf> {
    refuse_existing(path, overwrite)?;
    let file = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .ok_or_else(|| Error::usage(format!("{}: give a file name", path.display())))?;
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut dir = OutputDir::create(parent)?;
    let written = dir.write(&file, text.as_bytes())?;
    dir.commit()?;
    Ok(written)
}
