//! `simulate`: one operator of the main experiment in one condition, traced step by step, for
//! `uee simulate` (CSV or JSON lines) and `uee.simulate` (NumPy arrays).

use std::path::{Path, PathBuf};

use uee_embodiment::signals::RawSignals;
use uee_embodiment::{factor, CueWeighting, SessionRecord, Setting, MODALITY_NAMES};
use uee_study::{paper, OperatorDraw};

use crate::{Error, Result};

/// The longest session `simulate` traces.
pub const MAX_STEPS: usize = 100_000;

/// One session to trace.
#[derive(Clone, Debug)]
pub struct SimulateJob {
    /// A condition of the main experiment (MT, Yoked, UEE, ...).
    pub condition: String,
    /// The operator's cue weighting (None: drawn as in the main experiment).
    pub position: Option<CueWeighting>,
    /// The main experiment's seed.
    pub seed: u64,
    /// The operator index (its streams are rng(seed, i), rng(seed, i, 0), rng(seed, i, 7)).
    pub operator: usize,
    pub steps: usize,
    /// Raw samples with these knobs through the signals pipeline (None: the bins).
    pub signals: Option<RawSignals>,
}

/// A traced session.
pub struct Trace {
    pub condition: String,
    pub draw: OperatorDraw,
    pub record: SessionRecord,
}

/// Runs the session of `job`.
pub fn simulate(job: &SimulateJob) -> Result<Trace> {
    if !(1..=MAX_STEPS).contains(&job.steps) {
        return Err(Error::argument("steps", format!("{}; allowed: 1 to {MAX_STEPS}", job.steps)));
    }
    match job.position {
        Some(CueWeighting::Type(w)) if w >= uee_embodiment::TYPE_NAMES.len() => {
            return Err(Error::argument(
                "cue_type",
                format!("{w}; allowed: 0 to {}", uee_embodiment::TYPE_NAMES.len() - 1),
            ))
        }
        Some(CueWeighting::Continuous(p)) if !(-1.0..=1.0).contains(&p) => {
            return Err(Error::argument("position", format!("{p}; allowed: -1 to 1")))
        }
        _ => {}
    }
    if let Some(Err(e)) = job.signals.map(|k| k.check()) {
        return Err(Error::argument(e.key, format!("{}; allowed: {}", e.value, e.allowed)));
    }
    let mut scenario = paper::main_scenario();
    scenario.signals = job.signals;
    scenario.seed = job.seed;
    scenario.steps = job.steps;
    scenario.operators = scenario.operators.max(job.operator.saturating_add(1));
    if scenario.condition_index(&job.condition).is_none() {
        let known: Vec<&str> = scenario.conditions.iter().map(|c| c.name.as_str()).collect();
        return Err(Error::argument("condition", format!("{:?}; allowed: {}", job.condition, known.join(", "))));
    }
    let (draw, record) = uee_study::simulate_operator(&scenario, &job.condition, job.operator, job.position)
        .map_err(|e| Error::failed(e.to_string()))?;
    Ok(Trace { condition: job.condition.clone(), draw, record })
}

/// The files a raw recording folder of `uee simulate --raw` holds.
pub const RECORDING_FILES: [&str; 4] = ["gaze.csv", "hand.csv", "task.csv", "config.toml"];

/// Runs the session of `job` from raw samples and writes them into the folder `dir` as a
/// recording that `uee features` reads (`gaze.csv`, `hand.csv`, `task.csv`) with the
/// `config.toml` it reads them with (the `[signals]` and `[calibration]` the session's pipeline
/// ran), all whole or none. Existing files are refused before any work unless `overwrite`.
pub fn simulate_recording(job: &SimulateJob, dir: &Path, overwrite: bool) -> Result<(Trace, Vec<PathBuf>)> {
    let knobs = job.signals.ok_or_else(|| Error::argument("signals", "a recording needs raw samples"))?;
    for name in RECORDING_FILES {
        crate::fit::refuse_existing(&dir.join(name), overwrite)?;
    }
    let trace = simulate(job)?;
    let samples = trace.record.samples.as_ref().ok_or_else(|| Error::failed("the session kept no raw samples"))?;
    #[derive(serde::Serialize)]
    struct Calibrated {
        calibration: uee_embodiment::Calibration,
    }
    let calibration = toml::to_string(&Calibrated { calibration: RawSignals::calibration() })
        .map_err(|e| Error::failed(format!("calibration: {e}")))?;
    let config = format!(
        "# The pipeline of `uee simulate --raw` (operator {}, {}): `uee features DIR --config DIR/config.toml`.\n[signals]\n{}\n{calibration}",
        trace.draw.index,
        trace.condition,
        knobs.options_toml(),
    );
    std::fs::create_dir_all(dir).map_err(|e| Error::failed(format!("{}: {e}", dir.display())))?;
    let mut out = uee_report::OutputDir::create(dir)?;
    for (name, text) in samples.to_csv() {
        out.write(name, text.as_bytes())?;
    }
    out.write("config.toml", config.as_bytes())?;
    let written = out.commit()?;
    Ok((trace, written))
}

/// One step of a trace (a CSV row or a JSON line of `uee simulate`).
#[derive(serde::Serialize)]
pub struct SimulatedStep<'a> {
    pub t: usize,
    pub setting: usize,
    pub gain: &'static str,
    pub mapping: &'static str,
    #[serde(rename = "E")]
    pub embodiment: u8,
    pub bins: Bins,
    pub success: bool,
    pub true_type: u8,
    pub choice_step: bool,
    pub belief: Option<StepBelief<'a>>,
    /// From raw samples: the bins the pipeline found (`null`: missing); `bins` are acted out.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub found: Option<Found>,
}

/// The bins found in a raw session's samples, by modality.
#[derive(serde::Serialize)]
pub struct Found {
    pub pupil: Option<usize>,
    pub gte: Option<usize>,
    pub ghlt: Option<usize>,
    pub lat: Option<usize>,
    pub task: Option<usize>,
}

/// The observed bins, by modality.
#[derive(serde::Serialize)]
pub struct Bins {
    pub pupil: usize,
    pub gte: usize,
    pub ghlt: usize,
    pub lat: usize,
    pub task: usize,
}

/// The controller's posterior after a step, over embodiment and over cue-weighting types.
#[derive(serde::Serialize)]
pub struct StepBelief<'a> {
    #[serde(rename = "E")]
    pub embodiment: &'a [f64],
    #[serde(rename = "W")]
    pub weighting: &'a [f64],
}

impl Trace {
    pub fn len(&self) -> usize {
        self.record.settings.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Step `t`.
    pub fn step(&self, t: usize) -> Result<SimulatedStep<'_>> {
        let rec = &self.record;
        let s = Setting::from_index(usize::from(rec.settings[t]))
            .ok_or_else(|| Error::failed(format!("step {t}: recorded setting {} is not a setting", rec.settings[t])))?;
        let [pupil, gte, ghlt, lat, task] = rec.observations[t];
        Ok(SimulatedStep {
            t,
            setting: s.index(),
            gain: s.gain_name(),
            mapping: s.mapping_name(),
            embodiment: rec.embodiment[t],
            bins: Bins { pupil, gte, ghlt, lat, task },
            success: rec.success[t],
            true_type: rec.true_type[t],
            choice_step: rec.choice_steps[t],
            belief: rec.posteriors.get(t).map(|q| StepBelief { embodiment: &q[factor::E], weighting: &q[factor::W] }),
            found: rec.readings.get(t).map(|&[pupil, gte, ghlt, lat, task]| Found { pupil, gte, ghlt, lat, task }),
        })
    }

    /// How many states the posterior has over embodiment and over types: the controller's own,
    /// or for a condition that holds no beliefs, the main experiment's (3 levels, 5 types).
    pub fn belief_widths(&self) -> (usize, usize) {
        match self.record.posteriors.first() {
            Some(q) => (q[factor::E].len(), q[factor::W].len()),
            None => (3, uee_embodiment::TYPE_NAMES.len()),
        }
    }

    /// The CSV header of `uee simulate`.
    pub fn csv_header(&self) -> String {
        let (e, w) = self.belief_widths();
        let q_e: String = ["low", "mid", "high"].iter().take(e).map(|l| format!(",q_E_{l}")).collect();
        let q_w: String = (0..w).map(|k| format!(",q_W{k}")).collect();
        let found: String = match self.record.readings.is_empty() {
            true => String::new(),
            false => MODALITY_NAMES.iter().map(|m| format!(",{m}_found")).collect(),
        };
        format!("t,setting,gain,mapping,E,{},success,true_type,choice_step{q_e}{q_w}{found}", MODALITY_NAMES.join(","))
    }
}

impl SimulatedStep<'_> {
    /// The step as a CSV row under [`Trace::csv_header`] (`widths` from [`Trace::belief_widths`]).
    pub fn csv(&self, widths: (usize, usize)) -> String {
        let cells = |v: Option<&[f64]>, n: usize| match v {
            Some(v) => v.iter().map(|x| format!(",{x}")).collect::<String>(),
            None => ",".repeat(n),
        };
        let b = &self.bins;
        let bin = |v: Option<usize>| v.map_or(String::from(","), |b| format!(",{b}"));
        let found = self.found.as_ref().map_or(String::new(), |f| {
            [f.pupil, f.gte, f.ghlt, f.lat, f.task].into_iter().map(bin).collect::<String>()
        });
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}{}{}{found}",
            self.t,
            self.setting,
            self.gain,
            self.mapping,
            self.embodiment,
            b.pupil,
            b.gte,
            b.ghlt,
            b.lat,
            b.task,
            u8::from(self.success),
            self.true_type,
            u8::from(self.choice_step),
            cells(self.belief.as_ref().map(|q| q.embodiment), widths.0),
            cells(self.belief.as_ref().map(|q| q.weighting), widths.1),
        )
    }
}
