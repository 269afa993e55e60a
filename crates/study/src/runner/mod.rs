//! One runner for every scenario: draw each operator, run every condition on a fresh copy of its
//! stream (the paired design), in parallel over operators with results in operator order, so that
//! they are identical whatever the thread count.

use std::sync::Arc;

use rayon::prelude::*;
use uee_embodiment::{
    run_raw_session, run_session, Bandit, BanditRule, Controller, CueWeighting, FixedSetting, OperatorError,
    SessionError, SessionOptions, SessionOutcome, SessionRecord, Setting, SyntheticOperator, TypeSwitch, UeeConfig,
    UeeController, UeeDesign, Yoked,
};
use uee_rng::{Generator, RandomError};

use crate::fit;
mod merge;
mod options;
mod pilots;

pub use merge::{merge_shards, MergeError, MergeProblem};
pub use options::{thread_pool, RunOptions, Workers};
use pilots::fit_pilots;

use crate::memo::{ControllerKey, SessionKey, SessionMemo};
use crate::scenario::{ChangeSpec, ControllerSpec, PilotSpec, PopulationDraw, Scenario, StreamKey};

#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("scenario {scenario:?}: {why}")]
    Config { scenario: String, why: String },
    #[error("scenario {scenario:?}, condition {condition:?}: {source}")]
    Controller { scenario: String, condition: String, source: Box<uee_embodiment::ControllerError> },
    #[error("scenario {scenario:?}, operator {operator}: {source}")]
    Operator { scenario: String, operator: usize, source: Box<OperatorError> },
    #[error("scenario {scenario:?}, operator {operator}, condition {condition:?}: {source}")]
    Session { scenario: String, operator: usize, condition: String, source: Box<SessionError> },
    #[error("scenario {scenario:?}, operator {operator}: population draw: {source}")]
    Random { scenario: String, operator: usize, source: Box<RandomError> },
    #[error("thread pool: {0}")]
    Threads(String),
    #[error("scenario {0:?}: cancelled")]
    Cancelled(String),
    #[error("scenario {scenario:?}, the pilot of condition {condition:?}: {why}")]
    Pilot { scenario: String, condition: String, why: String },
}

/// Who an operator is: drawn from the population stream before any session.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OperatorDraw {
    pub index: usize,
    pub position: CueWeighting,
    pub switch: Option<TypeSwitch>,
}

impl OperatorDraw {
    /// The type used for beliefs at the start.
    pub fn initial_type(&self) -> usize {
        self.position.nearest_type()
    }

    /// The type at the end of the session.
    pub fn final_type(&self) -> usize {
        self.switch.map_or(self.position, |s| s.to).nearest_type()
    }
}

/// The sessions of one condition, in operator order.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ConditionResult {
    pub name: String,
    pub outcomes: Vec<SessionOutcome>,
    /// Step-by-step records (empty unless the scenario records something).
    pub records: Vec<SessionRecord>,
}

impl ConditionResult {
    /// One outcome metric over operators.
    pub fn metric(&self, f: impl Fn(&SessionOutcome) -> f64) -> Vec<f64> {
        self.outcomes.iter().map(f).collect()
    }

    /// Embodiment in the last 60 s over operators (the primary outcome).
    pub fn e_last60(&self) -> Vec<f64> {
        self.metric(|o| o.e_last60)
    }
}

/// Everything a scenario produced.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScenarioResult {
    /// The scenario's id (what code and merges refer to).
    pub id: String,
    /// The scenario's display label.
    pub label: String,
    /// The point of the experiment's sweep (empty outside a sweep).
    #[serde(default)]
    pub sweep: Vec<crate::scenario::SweptValue>,
    /// The scenario's group within its experiment (e.g. `sweep`), if any.
    pub group: Option<String>,
    pub population: PopulationDraw,
    pub mechanical_transparency: usize,
    pub draws: Vec<OperatorDraw>,
    pub conditions: Vec<ConditionResult>,
    /// The fits of the scenario's fitted conditions to its pilot sessions.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pilot_fits: Vec<PilotFit>,
}

/// A fitted condition's model: its fit to the scenario's pilot sessions (with `compare`, the
/// model of lowest BIC, and every compared model's standing).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PilotFit {
    pub condition: String,
    pub fit: crate::fit::Fit,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub compared: Vec<ComparedModel>,
}

/// One model family fitted to a pilot.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ComparedModel {
    pub label: String,
    pub log_likelihood: f64,
    pub parameters: usize,
    pub bic: f64,
}

impl ScenarioResult {
    pub fn condition(&self, name: &str) -> Option<&ConditionResult> {
        self.conditions.iter().find(|c| c.name == name)
    }
}

/// A condition ready to run: UEE agents built once, Yoked sources resolved.
enum Prepared {
    Fixed(Setting),
    Oracle,
    Uee { design: UeeDesign, config: Arc<UeeConfig> },
    Yoked(usize),
    Bandit(BanditRule),
}

fn entropy(keys: &[StreamKey], seed: u64, hash: u64, operator: usize) -> Vec<u64> {
    keys.iter()
        .map(|k| match *k {
            StreamKey::Seed => seed,
            StreamKey::LabelHash => hash,
            StreamKey::Operator => operator as u64,
            StreamKey::Const(c) => c,
        })
        .collect()
}

/// Draws operator `i`'s position and scheduled change from its population stream (SPEC section 6).
pub fn draw_operator(scenario: &Scenario, i: usize) -> Result<OperatorDraw, RandomError> {
    let mut r =
        Generator::from_entropy(&entropy(&scenario.streams.population, scenario.seed, scenario.label_hash(), i));
    let position = scenario.population.draw(&mut r)?;
    let switch = match scenario.change {
        None => None,
        Some(ChangeSpec::Mirror { at }) => {
            let to = match position {
                CueWeighting::Type(2) => CueWeighting::Type(*r.choice(&[0usize, 4])?),
                CueWeighting::Type(w) => CueWeighting::Type(4 - w),
                CueWeighting::Continuous(p) => CueWeighting::Continuous(-p),
            };
            Some(TypeSwitch { at, to })
        }
    };
    Ok(OperatorDraw { index: i, position, switch })
}

fn prepare(scenario: &Scenario, fitted: &[Option<(UeeConfig, PilotFit)>]) -> Result<Vec<Prepared>, StudyError> {
    let config_error = |why: String| StudyError::Config { scenario: scenario.label.clone(), why };
    scenario.check().map_err(|problem| config_error(problem.to_string()))?;
    let mt = scenario.mechanical_transparency();
    scenario
        .conditions
        .iter()
        .enumerate()
        .map(|(k, c)| {
            Ok(match &c.controller {
                ControllerSpec::MechanicalTransparency => Prepared::Fixed(mt),
                ControllerSpec::Oracle => Prepared::Oracle,
                ControllerSpec::Fixed { setting } => Prepared::Fixed(*setting),
                ControllerSpec::Uee(_) | ControllerSpec::FittedUee(_) => {
                    let config = match (&c.controller, fitted.get(k).and_then(Option::as_ref)) {
                        (ControllerSpec::FittedUee(_), Some((config, _))) => config,
                        (ControllerSpec::FittedUee(_), None) => {
                            return Err(config_error(format!("condition {:?}: its model was not fitted", c.name)))
                        }
                        (spec, _) => spec.uee_config().expect("a UEE condition"),
                    };
                    let design = config.build().map_err(|source| StudyError::Controller {
                        scenario: scenario.label.clone(),
                        condition: c.name.clone(),
                        source: Box::new(source),
                    })?;
                    Prepared::Uee { design, config: Arc::new(config.clone()) }
                }
                ControllerSpec::Yoked { source } => {
                    let j = scenario.condition_index(source).ok_or_else(|| {
                        config_error(format!("condition {:?} replays {source:?}, which is not a condition", c.name))
                    })?;
                    if matches!(scenario.conditions[j].controller, ControllerSpec::Yoked { .. }) {
                        return Err(config_error(format!("condition {:?} replays another yoked condition", c.name)));
                    }
                    Prepared::Yoked(j)
                }
                ControllerSpec::Thompson => Prepared::Bandit(BanditRule::Thompson),
                ControllerSpec::Ucb { c } => Prepared::Bandit(BanditRule::Ucb { c: *c }),
            })
        })
        .collect()
}

/// The operators a shard runs.
pub fn shard_operators(total: usize, shard: Option<(usize, usize)>) -> Vec<usize> {
    match shard {
        None => (0..total).collect(),
        Some((k, n)) => (k..total).step_by(n.max(1)).collect(),
    }
}

/// A scenario ready to run: its conditions prepared, its streams keyed.
struct Runner<'a> {
    scenario: &'a Scenario,
    prepared: Vec<Prepared>,
    hash: u64,
    session_options: SessionOptions,
}

impl<'a> Runner<'a> {
    fn new(
        scenario: &'a Scenario,
        fitted: &[Option<(UeeConfig, PilotFit)>],
        session_options: SessionOptions,
    ) -> Result<Self, StudyError> {
        Ok(Self { prepared: prepare(scenario, fitted)?, hash: scenario.label_hash(), scenario, session_options })
    }

    fn draw(&self, i: usize) -> Result<OperatorDraw, StudyError> {
        draw_operator(self.scenario, i).map_err(|source| StudyError::Random {
            scenario: self.scenario.label.clone(),
            operator: i,
            source: Box::new(source),
        })
    }

    fn controller_error(&self, k: usize, source: uee_embodiment::ControllerError) -> StudyError {
        StudyError::Controller {
            scenario: self.scenario.label.clone(),
            condition: self.scenario.conditions[k].name.clone(),
            source: Box::new(source),
        }
    }

    /// The oracle's setting for an operator.
    fn oracle(&self, draw: &OperatorDraw) -> Setting {
        uee_embodiment::oracle_setting(&self.scenario.reference_model(), draw.position.value())
    }

    fn stream(&self, keys: &[StreamKey], i: usize) -> Vec<u64> {
        entropy(keys, self.scenario.seed, self.hash, i)
    }

    /// Every input of condition `k`'s session for an operator but its stream (None for a yoked
    /// condition, whose schedule is another session's).
    fn key(&self, k: usize, draw: &OperatorDraw) -> Option<SessionKey> {
        let controller = match &self.prepared[k] {
            Prepared::Fixed(s) => ControllerKey::Fixed(*s),
            Prepared::Oracle => ControllerKey::Fixed(self.oracle(draw)),
            Prepared::Uee { config, .. } => ControllerKey::Uee(config.clone()),
            Prepared::Bandit(rule) => {
                ControllerKey::Bandit(*rule, self.stream(&self.scenario.streams.bandit, draw.index))
            }
            Prepared::Yoked(_) => return None,
        };
        let (operator, steps) = (self.scenario.operator, self.scenario.steps);
        let signals = self.scenario.signals;
        Some(SessionKey { controller, operator, position: draw.position, switch: draw.switch, steps, signals })
    }

    /// The synthetic operator of `draw`, on a fresh copy of its stream: the same for every
    /// condition (the paired design), so drawn once per operator and cloned for each.
    fn operator(&self, draw: &OperatorDraw) -> Result<SyntheticOperator, StudyError> {
        let (scenario, i) = (self.scenario, draw.index);
        let stream = Generator::from_entropy(&self.stream(&scenario.streams.operator, i));
        let op_error =
            |source| StudyError::Operator { scenario: scenario.label.clone(), operator: i, source: Box::new(source) };
        let op = SyntheticOperator::draw(&scenario.operator, Some(draw.position), stream).map_err(op_error)?;
        match draw.switch {
            Some(switch) => op.with_switch(switch).map_err(op_error),
            None => Ok(op),
        }
    }

    /// Condition `k` for one operator; a yoked condition replays `schedule`.
    fn run(&self, k: usize, draw: &OperatorDraw, schedule: Option<&[u8]>) -> Result<SessionRecord, StudyError> {
        self.run_with(k, draw, self.operator(draw)?, schedule)
    }

    /// [`Runner::run`] with the operator `op` (drawn by [`Runner::operator`]).
    fn run_with(
        &self,
        k: usize,
        draw: &OperatorDraw,
        mut op: SyntheticOperator,
        schedule: Option<&[u8]>,
    ) -> Result<SessionRecord, StudyError> {
        let scenario = self.scenario;
        let i = draw.index;
        let mut controller: Box<dyn Controller> = match &self.prepared[k] {
            Prepared::Fixed(s) => Box::new(FixedSetting(*s)),
            Prepared::Oracle => Box::new(FixedSetting(self.oracle(draw))),
            Prepared::Uee { design, .. } => Box::new(UeeController::for_operator(design, draw.initial_type())),
            Prepared::Bandit(rule) => {
                let rng = Generator::from_entropy(&self.stream(&scenario.streams.bandit, i));
                Box::new(Bandit::paper(*rule, rng).map_err(|e| self.controller_error(k, e))?)
            }
            Prepared::Yoked(_) => {
                let schedule = schedule.unwrap_or_default().iter().map(|&s| usize::from(s)).collect();
                Box::new(Yoked::new(schedule).map_err(|e| self.controller_error(k, e))?)
            }
        };
        let session = match &scenario.signals {
            None => run_session(&mut op, controller.as_mut(), scenario.steps, &self.session_options),
            Some(raw) => {
                // The samples' randomness: the operator's stream's entropy and 5, so that every
                // condition meets the same samples for the same bins.
                let mut keys = self.stream(&scenario.streams.operator, i);
                keys.push(5);
                let signals = Generator::from_entropy(&keys);
                run_raw_session(&mut op, controller.as_mut(), scenario.steps, raw, signals, &self.session_options)
            }
        };
        session.map_err(|source| StudyError::Session {
            scenario: scenario.label.clone(),
            operator: i,
            condition: scenario.conditions[k].name.clone(),
            source: Box::new(source),
        })
    }

    /// Pass 1 for operator `i`: its draw and every condition but the yoked ones (None), each
    /// through [`Runner::run_kept`].
    fn run_unyoked(
        &self,
        i: usize,
        memo: Option<&SessionMemo>,
        outcome_only: impl Fn(usize) -> bool,
        keep: impl Fn(usize, SessionRecord) -> Kept + Copy,
    ) -> Result<OperatorRuns, StudyError> {
        let draw = self.draw(i)?;
        let mut operator = None;
        let runs = (0..self.prepared.len())
            .map(|k| match self.prepared[k] {
                Prepared::Yoked(_) => Ok(None),
                _ => self.run_kept(k, &draw, &mut operator, memo, outcome_only(k), keep).map(Some),
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok((draw, runs))
    }

    /// Condition `k` (not yoked) for one operator, reduced by `keep`; when only its outcome is
    /// kept (`outcome_only`), taken from `memo` if the session ran before. Every session run is
    /// added to `memo`. `operator` keeps the operator's first draw for the other conditions.
    fn run_kept(
        &self,
        k: usize,
        draw: &OperatorDraw,
        operator: &mut Option<SyntheticOperator>,
        memo: Option<&SessionMemo>,
        outcome_only: bool,
        keep: impl Fn(usize, SessionRecord) -> Kept,
    ) -> Result<Kept, StudyError> {
        // The operator drawn by the first condition that runs, a copy for each.
        let mut run = || -> Result<SessionRecord, StudyError> {
            let op = match operator {
                Some(op) => op.clone(),
                None => operator.insert(self.operator(draw)?).clone(),
            };
            self.run_with(k, draw, op, None)
        };
        let Some((memo, key)) = memo.and_then(|memo| Some((memo, self.key(k, draw)?))) else {
            return run().map(|rec| keep(k, rec));
        };
        let stream = self.stream(&self.scenario.streams.operator, draw.index);
        if outcome_only {
            if let Some(outcome) = memo.get(&stream, &key) {
                return Ok(Kept { outcome, record: None, schedule: None });
            }
        }
        let rec = run()?;
        memo.insert(stream, key, rec.outcome());
        Ok(keep(k, rec))
    }
}

/// One operator in one condition, traced step by step (the `simulate` microscope). `position`
/// overrides the drawn one; a yoked condition replays its source's schedule of operator `i - 1`.
pub fn simulate_operator(
    scenario: &Scenario,
    condition: &str,
    operator: usize,
    position: Option<CueWeighting>,
) -> Result<(OperatorDraw, SessionRecord), StudyError> {
    let k = scenario.condition_index(condition).ok_or_else(|| StudyError::Config {
        scenario: scenario.label.clone(),
        why: format!(
            "no condition {condition:?}; the conditions are {}",
            scenario.conditions.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
        ),
    })?;
    let fitted = fit_pilots(scenario)?;
    let runner = Runner::new(scenario, &fitted, SessionOptions { record_beliefs: true, record_trace: true })?;
    let mut draw = runner.draw(operator)?;
    if let Some(p) = position {
        draw.position = p;
    }
    let schedule = match runner.prepared[k] {
        Prepared::Yoked(source) => {
            let prev = (operator + scenario.operators - 1) % scenario.operators;
            Some(runner.run(source, &runner.draw(prev)?, None)?.settings)
        }
        _ => None,
    };
    let record = runner.run(k, &draw, schedule.as_deref())?;
    Ok((draw, record))
}

/// One condition's session for one operator, reduced to what the scenario keeps.
struct Kept {
    outcome: SessionOutcome,
    record: Option<Box<SessionRecord>>,
    /// The settings, kept for conditions that a yoked condition replays.
    schedule: Option<Vec<u8>>,
}

/// One operator's draw and, per condition, what its session kept (None for yoked conditions until
/// the second pass).
type OperatorRuns = (OperatorDraw, Vec<Option<Kept>>);

/// The schedule a yoked condition replays: its source's settings for the previous operator, as
/// kept by the first pass, or run again when that operator is in another shard.
fn source_schedule(
    runner: &Runner<'_>,
    source: usize,
    prev: usize,
    kept: Option<&Kept>,
) -> Result<Vec<u8>, StudyError> {
    Ok(match kept {
        Some(kept) => {
            kept.record.as_ref().map(|r| r.settings.clone()).or_else(|| kept.schedule.clone()).unwrap_or_default()
        }
        None => runner.run(source, &runner.draw(prev)?, None)?.settings,
    })
}

/// The draws and the conditions' outcomes (and records) in operator order, from both passes.
fn assemble(
    scenario: &Scenario,
    first: Vec<OperatorRuns>,
    second: Vec<Vec<(usize, Kept)>>,
) -> (Vec<OperatorDraw>, Vec<ConditionResult>) {
    let n = first.len();
    let mut conditions: Vec<ConditionResult> = scenario
        .conditions
        .iter()
        .map(|c| ConditionResult { name: c.name.clone(), outcomes: Vec::with_capacity(n), records: Vec::new() })
        .collect();
    let mut draws = Vec::with_capacity(n);
    for ((draw, mut runs), yoked_runs) in first.into_iter().zip(second) {
        draws.push(draw);
        for (k, kept) in yoked_runs {
            runs[k] = Some(kept);
        }
        for (k, run) in runs.into_iter().enumerate() {
            let kept = run.expect("every condition ran");
            conditions[k].outcomes.push(kept.outcome);
            if let Some(rec) = kept.record {
                conditions[k].records.push(*rec);
            }
        }
    }
    (draws, conditions)
}

/// Runs a scenario. Per-step records are kept only when the scenario records something, so memory
/// grows with the number of operators only by their outcomes (64 bytes per operator and condition).
/// With a shard, a yoked condition still replays the schedule of operator `i - 1` of the whole
/// population, running its source for that operator when it belongs to another shard.
pub fn run_scenario(scenario: &Scenario, options: &RunOptions) -> Result<ScenarioResult, StudyError> {
    let recording = scenario.recording;
    let keep_records = recording.mean_trajectories || recording.beliefs || recording.schedules;
    let session_options =
        SessionOptions { record_beliefs: recording.mean_trajectories || recording.beliefs, record_trace: false };
    let mt = scenario.mechanical_transparency().index();
    let operators = shard_operators(scenario.operators, options.shard);
    let pool = thread_pool(options.threads)?;
    let fitted = pool.install(|| fit_pilots(scenario))?;
    let runner = Runner::new(scenario, &fitted, session_options)?;
    let is_source: Vec<bool> = (0..runner.prepared.len())
        .map(|j| runner.prepared.iter().any(|p| matches!(p, Prepared::Yoked(s) if *s == j)))
        .collect();
    let cancelled = || options.check_cancel(&scenario.label);
    let keep = |k: usize, rec: SessionRecord| Kept {
        outcome: rec.outcome(),
        schedule: (is_source[k] && !keep_records).then(|| rec.settings.clone()),
        record: keep_records.then(|| Box::new(rec)),
    };

    // Pass 1: every condition but the yoked ones. One operator per task (`with_max_len(1)`):
    // rayon otherwise runs chunks of up to a quarter of the operators without a split another
    // worker could steal, and the last chunk of a scenario kept one worker busy for up to 90 ms
    // while the other waited.
    let first: Vec<OperatorRuns> = pool.install(|| {
        operators
            .par_iter()
            .with_max_len(1)
            .map(|&i| -> Result<OperatorRuns, StudyError> {
                cancelled()?;
                let outcome_only = |k: usize| !keep_records && !is_source[k];
                runner.run_unyoked(i, options.memo.as_deref(), outcome_only, keep)
            })
            .collect::<Result<Vec<_>, _>>()
    })?;

    // Pass 2: yoked conditions replay their source's schedule of the previous operator.
    let position: std::collections::HashMap<usize, usize> =
        operators.iter().enumerate().map(|(pos, &i)| (i, pos)).collect();
    let total = scenario.operators;
    let second: Vec<Vec<(usize, Kept)>> = pool.install(|| {
        (0..first.len())
            .into_par_iter()
            .with_max_len(1)
            .map(|pos| -> Result<Vec<(usize, Kept)>, StudyError> {
                cancelled()?;
                let draw = &first[pos].0;
                let prev = (draw.index + total - 1) % total;
                let runs = (0..runner.prepared.len())
                    .filter_map(|k| match runner.prepared[k] {
                        Prepared::Yoked(source) => Some((|| {
                            let kept = position.get(&prev).and_then(|&p| first[p].1[source].as_ref());
                            let schedule = source_schedule(&runner, source, prev, kept)?;
                            runner.run(k, draw, Some(&schedule)).map(|rec| (k, keep(k, rec)))
                        })()),
                        _ => None,
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                if let Some(progress) = &options.progress {
                    progress();
                }
                Ok(runs)
            })
            .collect::<Result<Vec<_>, _>>()
    })?;

    let (draws, conditions) = assemble(scenario, first, second);
    Ok(ScenarioResult {
        id: scenario.id.clone(),
        label: scenario.label.clone(),
        sweep: scenario.sweep.clone(),
        group: scenario.group.clone(),
        population: scenario.population.clone(),
        mechanical_transparency: mt,
        draws,
        conditions,
        pilot_fits: fitted.into_iter().flatten().map(|(_, f)| f).collect(),
    })
}
