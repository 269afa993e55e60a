//! # uee-aif: a general discrete active-inference engine
//!
//! A small Rust counterpart of `pymdp` (its classic `legacy` agent, version 1.0.4) with the same
//! vocabulary and the same numbers:
//!
//! - a [`Model`]: hidden-state factors with their controls, observation modalities with their
//!   likelihoods **A** (each over the factors it depends on, pymdp's `A_factor_list`), transitions
//!   **B** (each over the factors it depends on, `B_factor_list`), preferences **C** and initial
//!   beliefs **D**, built by a [`ModelBuilder`] that names factors and modalities and rejects a
//!   malformed tensor naming the tensor, the axis and the column at fault;
//! - [`Agent::infer_states`]: pymdp's vanilla mean-field fixed-point iteration (SPEC section 2);
//! - [`Agent::infer_policies`]: the expected free energy of every policy (expected utility plus
//!   state information gain, each switchable; multi-step policies propagate beliefs step by step and
//!   sum over steps) and `q_pi = softmax(gamma * G + ln E)`.
//!
//! - [`learning`]: Dirichlet learning of A, B and D (pymdp's `update_A`, `update_B`, `update_D`
//!   with `pA`, `pB`, `pD`, learning rates and the modalities or factors to learn), and
//!   [`Model::with_parameters`] for the agent's new model;
//! - [`control`]: pymdp's `construct_policies` and its action selection (marginal or full,
//!   deterministic or stochastic);
//! - [`mmp`]: marginal message passing over a window of observations (pymdp's
//!   `inference_algo = "MMP"`), with policy posteriors that include each policy's free energy;
//! - [`sophisticated`]: sophisticated inference, a pruned tree search over one-step policies;
//! - [`inductive`]: inductive inference, backwards induction from goal states `H` and its cost;
//! - [`StatefulAgent`]: pymdp's legacy `Agent` with its state (`qs`, `q_pi`, `G`, `action`, the
//!   belief history, the time step, the MMP window and its edge belief) and learning, over the
//!   stateless engine.
//!
//! It knows nothing about embodiment: the UEE model is built from it one layer up.
//!
//! Checked against pymdp itself: `tests/pymdp/generate_learning.py` runs 40 random models (1-3
//! factors, `A_factor_list` and `B_factor_list`, uncontrolled factors, policies of 1-2 steps, E,
//! gamma, either G term off, `num_iter` 0-12 and `dF_tol` up to 2, learning with the parameter
//! information gain on or off) through pymdp 1.0.4's legacy `Agent`, and
//! `crates/aif/tests/pymdp_learning.rs` replays them: every value within 1e-9, every action equal;
//! `tests/pymdp/generate_planning.py` does the same for MMP, sophisticated and inductive
//! inference and pymdp's own demos (`crates/aif/tests/pymdp_planning.rs`). Every legacy `Agent`
//! argument and method, and where pymdp 1.0.4 itself fails: `docs/pymdp.md`.
//! One of pymdp's behaviours is an accident to know: its legacy `Agent` ignores the
//! `inference_params` argument (it always takes `num_iter = 10`, `dF_tol = 0.001`); only setting
//! the attribute afterwards changes them. [`InferenceOptions`] are always honoured here.
//! As in pymdp, `G` here is the *negative* expected free energy (higher is better).
//!
//! ```
//! use uee_aif::{Agent, AgentOptions, ModelBuilder, Policy};
//! // One factor (a light, off or on) that an action can switch; one modality that reports it with 90 %.
//! let model = ModelBuilder::new()
//!     .factor("light", 2, 2)
//!     .likelihood("seen", 2, &["light"], vec![0.9, 0.1, 0.1, 0.9])
//!     // B[next, light, control]: control 0 keeps the light, control 1 turns it on.
//!     .transition("light", &["light"], vec![1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0])
//!     .preference("seen", vec![0.0, 2.0])
//!     .build()
//!     .unwrap();
//! let policies = vec![Policy::one_step(vec![0]), Policy::one_step(vec![1])];
//! let agent = Agent::new(model, AgentOptions::new(policies)).unwrap();
//! let q = agent.infer_states(&[0], &agent.initial_beliefs()).unwrap();
//! assert!(q[0][0] > 0.85); // it saw the light off
//! let eval = agent.infer_policies(&q).unwrap();
//! assert!(eval.q_pi[1] > eval.q_pi[0]); // and prefers to turn it on
//! ```

mod agent;
pub mod batch;
mod beliefs;
pub mod control;
pub mod defaults;
mod exact_math;
mod expectations;
pub mod inductive;
mod kernels;
pub mod learning;
pub mod mmp;
mod model;
mod numeric;
pub mod sophisticated;
pub mod stateful;

pub use agent::{Agent, AgentOptions, Beliefs, InferenceOptions, InputError, PolicyEvaluation};
pub use control::{
    action_marginals, construct_policies, sample_actions, selection_distributions, selection_probabilities,
    ActionSelection, Draws,
};
pub use defaults::Defaults;
pub use inductive::{Inductive, InductiveOptions};
pub use learning::{
    expected, update_initial, update_likelihood, update_likelihood_distributional, update_transitions, LearningError,
};
pub use mmp::{average_over_policies, EdgePrior, MmpOptions, MmpPosterior, MmpTrace, Observation};
pub use model::{
    short_number, Factor, Modality, Model, ModelBuilder, ModelError, Policy, Transition, NORMALIZATION_TOLERANCE,
};
pub use numeric::{first_max, ln_plus, softmax, LOG_EPS, SPM_EPS};
pub use sophisticated::SophisticatedOptions;
pub use stateful::{AgentError, AgentState, Counts, EdgeHandling, History, LearningOptions, StatefulAgent};
