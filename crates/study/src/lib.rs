//! # uee-study: the simulation study as data
//!
//! An experiment is a [`Scenario`]: a population (how each operator's cue weighting is drawn and
//! which knobs its operators have), a stream layout (SPEC section 6), and a list of conditions,
//! each a controller given as data. [`run_scenario`] runs any scenario; the paper's analyses are
//! tables of scenarios in [`paper`], summarized by [`stats`].
//!
//! It does not print or draw: tables, figures and reports are `uee-report`.

pub mod claims;
pub mod condition;
pub mod experiment;
pub mod fit;
mod lines;
mod memo;
pub mod paper;
pub mod recordings;
mod runner;
mod scenario;
pub mod shards;
pub mod stats;
pub mod work;

pub use memo::SessionMemo;
pub use runner::{
    draw_operator, merge_shards, run_scenario, shard_operators, simulate_operator, thread_pool, ConditionResult,
    MergeError, MergeProblem, OperatorDraw, PilotFit, RunOptions, ScenarioResult, StudyError, Workers,
};
pub use scenario::{
    label_hash, ChangeSpec, Condition, ControllerSpec, PopulationDraw, Recording, Scenario, StreamKey, StreamLayout,
};
