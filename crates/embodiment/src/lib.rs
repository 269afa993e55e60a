//! # uee-embodiment: the Universal Embodiment Engine's model, operators and controllers
//!
//! The paper's pieces, in its terms (SPEC sections 1 to 5):
//!
//! - [`Setting`] (feedback gain x visuo-motor mapping), the [`FEEDBACK_FLOOR`], [`MECHANICAL_TRANSPARENCY`];
//! - the population model ([`PopulationModel`]): cue weighting positions, [`MatchFunction`]s, the
//!   embodiment transition, the signal likelihoods, long-run embodiment, the [`oracle_setting`] and the
//!   Mechanical Transparency choice for a population ([`mechanical_transparency`]);
//! - [`SyntheticOperator`]s drawn from their own NumPy stream, with every knob the analyses use;
//! - controllers behind one trait ([`Controller`]): the UEE as a discrete active-inference agent
//!   ([`UeeController`], built on `uee-aif`), fixed settings, a replayed schedule (Yoked), Thompson
//!   sampling and UCB bandits;
//! - the session runner ([`run_session`]) and the per-session outcomes ([`SessionOutcome`]).
//!
//! It does not know about experiments, populations of operators or statistics: that is `uee-study`.
//!
//! ```
//! use uee_embodiment::{run_session, OperatorSpec, CueWeighting, SyntheticOperator, UeeConfig, UeeController};
//! use uee_rng::Generator;
//! let spec = OperatorSpec::default();
//! let mut op = SyntheticOperator::draw(&spec, Some(CueWeighting::Type(4)), Generator::from_entropy(&[2026, 0, 0])).unwrap();
//! let design = UeeConfig::default().build().unwrap();
//! let mut uee = UeeController::new(&design);
//! let record = run_session(&mut op, &mut uee, 120, &Default::default()).unwrap();
//! assert_eq!(record.settings.len(), 120);
//! ```

mod controller;
mod live;
mod observation;
mod operator;
mod population;
mod session;
mod setting;
pub mod signals;

pub use controller::{
    factor, type_grid, Bandit, BanditRule, Controller, ControllerError, Decision, FixedSetting, LikelihoodLearning,
    OnlineLearning, Preferences, UeeConfig, UeeController, UeeDesign, Yoked, MAX_GAMMA, MAX_LEARNING_RATE,
    MAX_PREFERENCE, MAX_PRIOR_STRENGTH,
};
pub use live::{
    from_hex, read_line, to_hex, verify_log, BadInput, Calibration, Ending, Line, LiveConfig, LiveController,
    LiveOutput, LiveSession, LiveStep, LogError, LogRecord, RecordSink, ReplayError, SessionEvent, SignalCalibration,
    StepRecord, Summary, Verified, MAX_LINE_BYTES, MAX_RECORD_BYTES,
};
pub use observation::{
    time as observation_time, Given, Modality, Object, Observation, Reading, Scalar, BINS, GHLT, GTE, LAT, MAX_T,
    MODALITY_NAMES, N_MODALITIES, PUPIL, SIGNAL_NAMES, TASK,
};
pub use operator::{CueWeighting, OperatorError, OperatorSpec, SyntheticOperator, TypeSwitch};
pub use population::{
    long_run_embodiment, mechanical_transparency, oracle_setting, MatchFunction, PopulationModel, Rates, SignalModel,
    TYPE_NAMES, TYPE_POSITIONS,
};
pub use session::{
    outcome_window, run_raw_session, run_session, SessionError, SessionOptions, SessionOutcome, SessionRecord,
    SESSION_STEPS,
};
pub use setting::{Gain, Mapping, NotASetting, Setting, FEEDBACK_FLOOR, MECHANICAL_TRANSPARENCY, NUM_SETTINGS};
