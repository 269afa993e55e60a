//! # Fitting the operator model to recorded sessions (`uee fit`)
//!
//! The controller's parameters were chosen by hand in the paper; a lab calibrates them from
//! pilot sessions. [`fit`] finds the maximum-likelihood operator model ([`OperatorModel`]: rates,
//! signal noise and slopes, match width, type prior, drift; any subset free) for a set of
//! recorded sessions ([`PilotData`]): the exact likelihood by the forward algorithm over hidden
//! embodiment and type ([`likelihood`]), bounded L-BFGS (argmin) from several starts, standard
//! errors and 95 % intervals from the observed information, AIC and BIC, each operator's
//! posterior over its type, and observed against predicted bin frequencies per setting.
//! [`compare`] fits several model families (match functions, type grids) side by side.
//!
//! Reading sessions from files is [`data`].

pub mod data;
mod estimate;
mod likelihood;
mod model;
pub mod pilot;

pub use estimate::{
    compare, default_candidates, fit, log_likelihood_of, BinCheck, Candidate, Estimate, Fit, FitOptions, OperatorFit,
    StartOutcome,
};
pub use model::{Coordinates, OperatorModel, Parameter};
pub use pilot::{simulate_pilot, PilotPlan, PilotPopulation, PilotSchedule};

use serde::{Deserialize, Serialize};
use uee_embodiment::{Observation, NUM_SETTINGS};

/// One step of a recorded session: the setting in force and the bins observed under it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PilotStep {
    pub setting: usize,
    pub bins: Observation,
}

/// One operator's recorded session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PilotSession {
    pub operator: String,
    pub steps: Vec<PilotStep>,
}

/// Sessions checked once: settings 0..9, bins in range, no empty session, operators distinct.
#[derive(Debug, Clone, PartialEq)]
pub struct PilotData {
    sessions: Vec<PilotSession>,
}

/// The number of bins of each modality: pupil, GTE, GHLT, LAT (3), task (2).
pub const BINS: [usize; 5] = [3, 3, 3, 3, 2];
/// The modalities' names, in the order of [`Observation`].
pub const MODALITIES: [&str; 5] = ["pupil", "gte", "ghlt", "lat", "task"];

impl PilotData {
    pub fn new(sessions: Vec<PilotSession>) -> Result<Self, FitError> {
        if sessions.is_empty() {
            return Err(FitError::Data("no sessions to fit".into()));
        }
        let mut seen = std::collections::HashSet::new();
        for s in &sessions {
            if !seen.insert(s.operator.as_str()) {
                return Err(FitError::Data(format!("operator {:?} has two sessions", s.operator)));
            }
            if s.steps.is_empty() {
                return Err(FitError::Data(format!("operator {:?} has no steps", s.operator)));
            }
            for (i, step) in s.steps.iter().enumerate() {
                let at = || format!("operator {:?} step {i}", s.operator);
                if step.setting >= NUM_SETTINGS {
                    return Err(FitError::Data(format!("{}: setting {} is not 0..9", at(), step.setting)));
                }
                for (m, (&b, &n)) in step.bins.iter().zip(&BINS).enumerate() {
                    if b >= n {
                        return Err(FitError::Data(format!("{}: {} bin {b} is not 0..{n}", at(), MODALITIES[m])));
                    }
                }
            }
        }
        Ok(Self { sessions })
    }

    pub fn sessions(&self) -> &[PilotSession] {
        &self.sessions
    }

    /// The number of observed steps over all sessions.
    pub fn steps(&self) -> usize {
        self.sessions.iter().map(|s| s.steps.len()).sum()
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("{0}")]
    Data(String),
    #[error("{0}")]
    Parameter(String),
    #[error("model: {0}")]
    Model(String),
    #[error("the optimizer failed from every start: {0}")]
    Optimizer(String),
}
