//! `simulate`: one operator of the main experiment in one condition, traced step by step, for
//! `uee simulate` (CSV or JSON lines) and `uee.simulate` (NumPy arrays).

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
    let mut scenario = paper::main_scenario();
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
        format!("t,setting,gain,mapping,E,{},success,true_type,choice_step{q_e}{q_w}", MODALITY_NAMES.join(","))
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
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}{}{}",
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
