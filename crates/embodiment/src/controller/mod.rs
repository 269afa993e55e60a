//! Controllers behind one trait (SPEC sections 2 and 4): the UEE as a discrete active-inference
//! agent, fixed settings (Mechanical Transparency, Oracle), a replayed schedule (Yoked), and the
//! Thompson-sampling and UCB bandits.
//!
//! [`config`] is the UEE's configuration and its checks, [`model`] the generative model it
//! builds (the tensors' layout), [`uee`] the built design and the controller that runs it,
//! [`baselines`] the fixed, yoked and bandit controllers.

mod baselines;
mod config;
mod model;
mod uee;

pub use baselines::{Bandit, BanditRule, FixedSetting, Yoked};
pub use config::{
    type_grid, LikelihoodLearning, OnlineLearning, Preferences, UeeConfig, MAX_GAMMA, MAX_LEARNING_RATE,
    MAX_PREFERENCE, MAX_PRIOR_STRENGTH,
};
use uee::Learning;
pub use uee::{UeeController, UeeDesign};

use std::sync::Arc;

use uee_aif::{
    short_number, Agent, AgentOptions, Beliefs, InputError, ModelBuilder, ModelError, Policy, PolicyEvaluation,
};
use uee_rng::{Generator, RandomError};

use crate::observation::{Observation, Reading, GTE, LAT, MODALITY_NAMES, TASK};
use crate::population::{MatchFunction, PopulationModel, TYPE_POSITIONS};
use crate::setting::{Setting, MECHANICAL_TRANSPARENCY, NUM_SETTINGS};

/// The hidden-state factors of the UEE's generative model, in the model's order.
pub mod factor {
    /// Embodiment: low, mid, high.
    pub const E: usize = 0;
    /// Cue weighting: one state per type of the controller's grid.
    pub const W: usize = 1;
    /// The device setting in force.
    pub const S: usize = 2;
    /// The factors' names in the model (`E`, `W`, `S`).
    pub const NAMES: [&str; 3] = ["E", "W", "S"];
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControllerError {
    #[error("controller setting {field}: {why}")]
    Config { field: &'static str, why: String },
    #[error("controller model: {0}")]
    Model(#[from] ModelError),
    #[error("controller input: {0}")]
    Input(#[from] InputError),
    #[error("controller draw: {0}")]
    Random(#[from] RandomError),
    #[error("the replayed schedule has {len} steps; step {t} was asked for")]
    ScheduleTooShort { len: usize, t: usize },
    /// The engine produced a non-finite posterior or policy evaluation; the setting was held.
    #[error("step {t}: the {what} is not finite (the setting was held); check the controller's parameters")]
    NonFinite { t: usize, what: &'static str },
    /// A setting outside the admissible ones was about to be applied (never expected: the floor
    /// is checked at construction; this is the last line of defence).
    #[error("step {t}: setting {setting} is not admissible (the setting was held)")]
    Inadmissible { t: usize, setting: usize },
}

/// What a controller did after an observation.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// The setting in force for the next step.
    pub setting: Setting,
    /// Whether it differs from the setting of the step just observed.
    pub changed: bool,
    /// Whether this was a choice step (the UEE's evaluation of it: [`UeeController::evaluation`]).
    pub choice_step: bool,
}

/// A device controller: it names the setting for the next step and learns from each observation.
pub trait Controller {
    /// The setting in force for the next step.
    fn setting(&self) -> Setting;
    /// Takes the bins observed at step `t` (0-based) under [`Controller::setting`].
    fn observe(&mut self, t: usize, obs: &Observation) -> Result<Decision, ControllerError>;
    /// Takes a step whose modalities may be missing (`None`: no valid data for it, as the
    /// signals pipeline reports raw samples). A complete reading is [`Controller::observe`].
    fn observe_partial(&mut self, t: usize, reading: &Reading) -> Result<Decision, ControllerError>;
    /// The posterior over the cue-weighting types after the last observation, if it has one.
    fn type_belief(&self) -> Option<&[f64]> {
        None
    }
    /// The full posterior (embodiment, cue weighting, setting), if it has one.
    fn beliefs(&self) -> Option<&Beliefs> {
        None
    }
    /// The cue-weighting positions its type belief is over (the five types unless it models others).
    fn type_positions(&self) -> &[f64] {
        &TYPE_POSITIONS
    }
}

/// A configuration error naming its field.
fn config_error(field: &'static str, why: impl Into<String>) -> ControllerError {
    ControllerError::Config { field, why: why.into() }
}
