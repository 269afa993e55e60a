//! Synthetic operators (SPEC section 3): heterogeneous people drawn from their own random stream,
//! whose embodiment moves with the setting and who emit the five binned signals.

use uee_rng::{Cdf, Generator, RandomError};

use crate::observation::Observation;
use crate::population::{oracle_setting, MatchFunction, PopulationModel, Rates, SignalModel, TYPE_POSITIONS};
use crate::setting::{Setting, NUM_SETTINGS};

/// An operator's visuo-proprioceptive cue weighting: where it sits on the axis from
/// vision-dominant (-1) to proprioception-dominant (+1).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CueWeighting {
    /// One of the five types.
    Type(usize),
    /// Anywhere on [-1, 1].
    Continuous(f64),
}

impl CueWeighting {
    pub fn value(self) -> f64 {
        match self {
            Self::Type(w) => TYPE_POSITIONS[w],
            Self::Continuous(p) => p,
        }
    }

    /// The type reported for beliefs: the type itself, or the nearest of the five (first on ties).
    pub fn nearest_type(self) -> usize {
        match self {
            Self::Type(w) => w,
            Self::Continuous(p) => {
                let mut best = 0;
                for w in 1..TYPE_POSITIONS.len() {
                    if (p - TYPE_POSITIONS[w]).abs() < (p - TYPE_POSITIONS[best]).abs() {
                        best = w;
                    }
                }
                best
            }
        }
    }
}

/// A scheduled change of cue weighting: at step `at` the operator becomes `to`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TypeSwitch {
    pub at: usize,
    pub to: CueWeighting,
}

/// What is fixed about a population of operators; the rest is drawn per operator.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OperatorSpec {
    /// Population rates before the per-operator factors.
    pub rates: Rates,
    /// Multiplies the up and down rates.
    pub rate_scale: f64,
    /// Multiplies the lapse rate.
    pub lapse_scale: f64,
    /// Signal noise fixed for every operator; `None` draws it from U(0.05, 0.25).
    pub fixed_noise: Option<f64>,
    pub pupil_slope: f64,
    pub ghlt_slope: f64,
    pub match_fn: MatchFunction,
}

impl Default for OperatorSpec {
    fn default() -> Self {
        let signals = SignalModel::default();
        Self {
            rates: Rates::default(),
            rate_scale: 1.0,
            lapse_scale: 1.0,
            fixed_noise: None,
            pupil_slope: signals.pupil_slope,
            ghlt_slope: signals.ghlt_slope,
            match_fn: MatchFunction::PAPER,
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OperatorError {
    #[error("operator draw: {0}")]
    Random(#[from] RandomError),
    #[error("type {0} is not one of the five types 0..5")]
    BadType(usize),
    #[error("position {0} is outside [-1, 1]")]
    BadPosition(f64),
    #[error("operator parameter {name} = {value}: {why}")]
    BadParameter { name: &'static str, value: f64, why: &'static str },
}

/// Everything an operator does at one position, tabulated once.
#[derive(Debug, Clone)]
struct PositionTables {
    position: CueWeighting,
    /// `[s][e]` -> next-level distribution (as the cumulative distribution its draws search).
    transition: [[Cdf<3>; 3]; NUM_SETTINGS],
    /// `[s][e][modality]` -> bin distribution, for pupil, GTE, GHLT, LAT.
    signals: [[[Cdf<3>; 4]; 3]; NUM_SETTINGS],
    /// `[s][e]` -> task outcome distribution.
    task: [[Cdf<2>; 3]; NUM_SETTINGS],
    oracle: Setting,
}

impl PositionTables {
    fn new(own: &PopulationModel, position: CueWeighting) -> Result<Self, OperatorError> {
        let pos = position.value();
        // Every distribution is checked once here and kept as the cumulative distribution its
        // draws search, so that steps draw without checking. (The arrays' first values are
        // each replaced.)
        let first = Cdf::new(&[1.0, 0.0, 0.0])?;
        let mut transition = [[first; 3]; NUM_SETTINGS];
        let mut signals = [[[first; 4]; 3]; NUM_SETTINGS];
        let mut task = [[Cdf::new(&[1.0, 0.0])?; 3]; NUM_SETTINGS];
        for setting in Setting::ALL {
            let s = setting.index();
            for e in 0..3 {
                transition[s][e] = Cdf::new(&own.embodiment_transition(pos, setting, e))?;
                for (slot, p) in signals[s][e].iter_mut().zip(own.signal_likelihoods(pos, setting, e)) {
                    *slot = Cdf::new(&p)?;
                }
                task[s][e] = Cdf::new(&PopulationModel::task_likelihood(setting, e))?;
            }
        }
        // The Oracle knows the operator's match, with the population's rates.
        let population = PopulationModel { rates: Rates::default(), ..*own };
        let oracle = oracle_setting(&population, pos);
        Ok(Self { position, transition, signals, task, oracle })
    }
}

/// A synthetic operator with its own random stream.
#[derive(Debug, Clone)]
pub struct SyntheticOperator {
    rng: Generator,
    model: PopulationModel,
    tables: Vec<PositionTables>,
    current: usize,
    switch_at: Option<usize>,
    embodiment: usize,
    t: usize,
}

fn check_position(p: CueWeighting) -> Result<CueWeighting, OperatorError> {
    match p {
        CueWeighting::Type(w) if w >= TYPE_POSITIONS.len() => Err(OperatorError::BadType(w)),
        CueWeighting::Continuous(x) if !(-1.0..=1.0).contains(&x) => Err(OperatorError::BadPosition(x)),
        p => Ok(p),
    }
}

impl SyntheticOperator {
    /// Draws an operator from `rng` (SPEC section 3): the type if not `given`, then
    /// `f_up, f_down ~ U(0.7, 1.3)`, `f_lapse ~ U(0.5, 1.5)`, and the noise `~ U(0.05, 0.25)`
    /// unless the spec fixes it. The operator keeps the stream for its steps.
    pub fn draw(spec: &OperatorSpec, given: Option<CueWeighting>, mut rng: Generator) -> Result<Self, OperatorError> {
        for (name, value) in [("rate_scale", spec.rate_scale), ("lapse_scale", spec.lapse_scale)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(OperatorError::BadParameter { name, value, why: "must be finite and non-negative" });
            }
        }
        let position = match given {
            Some(CueWeighting::Type(w)) => check_position(CueWeighting::Type(w))?,
            // A continuous operator is given a position but no type, so the reference draws a
            // type from the operator's stream as for any operator without one, and ignores it.
            // Matching its streams means drawing it too (checked against the golden streams).
            Some(CueWeighting::Continuous(p)) => {
                rng.integers(TYPE_POSITIONS.len() as i64)?;
                check_position(CueWeighting::Continuous(p))?
            }
            None => CueWeighting::Type(rng.integers(TYPE_POSITIONS.len() as i64)? as usize),
        };
        let f_up = rng.uniform(0.7, 1.3);
        let f_down = rng.uniform(0.7, 1.3);
        let f_lapse = rng.uniform(0.5, 1.5);
        let noise = match spec.fixed_noise {
            Some(eps) => eps,
            None => rng.uniform(0.05, 0.25),
        };
        if !(0.0..=1.0).contains(&noise) {
            return Err(OperatorError::BadParameter { name: "noise", value: noise, why: "must lie in [0, 1]" });
        }
        let r = spec.rates;
        let model = PopulationModel {
            rates: Rates {
                up: r.up * f_up * spec.rate_scale,
                down: r.down * f_down * spec.rate_scale,
                low_gain_penalty: r.low_gain_penalty,
                lapse: r.lapse * f_lapse * spec.lapse_scale,
            },
            signals: SignalModel { noise, pupil_slope: spec.pupil_slope, ghlt_slope: spec.ghlt_slope },
            match_fn: spec.match_fn,
        };
        let tables = vec![PositionTables::new(&model, position)?];
        Ok(Self { rng, model, tables, current: 0, switch_at: None, embodiment: 0, t: 0 })
    }

    /// An operator with exactly `model` (no per-operator draws) at `position`: a homogeneous
    /// population of known parameters, as parameter-recovery studies need. Its stream is used
    /// for its steps only.
    pub fn with_model(model: PopulationModel, position: CueWeighting, rng: Generator) -> Result<Self, OperatorError> {
        let position = check_position(position)?;
        let r = model.rates;
        let s = model.signals;
        for (name, value) in [
            ("rates.up", r.up),
            ("rates.down", r.down),
            ("rates.low_gain_penalty", r.low_gain_penalty),
            ("rates.lapse", r.lapse),
            ("signals.noise", s.noise),
        ] {
            if !(value.is_finite() && (0.0..=1.0).contains(&value)) {
                return Err(OperatorError::BadParameter { name, value, why: "must lie in [0, 1]" });
            }
        }
        let tables = vec![PositionTables::new(&model, position)?];
        Ok(Self { rng, model, tables, current: 0, switch_at: None, embodiment: 0, t: 0 })
    }

    /// Schedules a change of cue weighting.
    pub fn with_switch(mut self, switch: TypeSwitch) -> Result<Self, OperatorError> {
        let to = check_position(switch.to)?;
        self.tables.truncate(1);
        self.tables.push(PositionTables::new(&self.model, to)?);
        self.switch_at = Some(switch.at);
        Ok(self)
    }

    /// The operator's own drawn model (rates after its factors, its noise).
    pub fn model(&self) -> &PopulationModel {
        &self.model
    }

    /// The current position.
    pub fn position(&self) -> CueWeighting {
        self.tables[self.current].position
    }

    /// The type used for beliefs at the step just taken.
    pub fn true_type(&self) -> usize {
        self.position().nearest_type()
    }

    /// The Oracle setting for the current position.
    pub fn oracle(&self) -> Setting {
        self.tables[self.current].oracle
    }

    pub fn embodiment(&self) -> usize {
        self.embodiment
    }

    /// One second under setting `s`: apply a scheduled switch, move embodiment, emit the bins.
    pub fn step(&mut self, setting: Setting) -> Result<Observation, OperatorError> {
        let s = setting.index();
        if self.switch_at == Some(self.t) && self.tables.len() > 1 {
            self.current = 1;
        }
        self.t += 1;
        let tables = &self.tables[self.current];
        self.embodiment = self.rng.choice_cdf(&tables.transition[s][self.embodiment]);
        let e = self.embodiment;
        let mut bins = [0usize; 5];
        for (m, slot) in bins.iter_mut().take(4).enumerate() {
            *slot = self.rng.choice_cdf(&tables.signals[s][e][m]);
        }
        bins[4] = self.rng.choice_cdf(&tables.task[s][e]);
        Ok(bins)
    }
}
