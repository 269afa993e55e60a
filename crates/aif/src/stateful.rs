//! A stateful agent as pymdp's legacy `Agent` keeps it: the current beliefs `qs`, `q_pi`, `G`,
//! the last `action`, the belief history and the time step, with learning of A, B and D from
//! Dirichlet counts. The stateless calls of [`Agent`] stay the engine; this is the bookkeeping
//! around them, in pymdp's order:
//!
//! ```text
//! infer_states(obs)   prior: D at the first step, else B applied to qs under the last action
//! update_a(obs)       pA += ..., A = E[pA]                   (needs pa)
//! update_b(qs_prev)   pB += ... under the last action, B = E[pB]   (needs pb)
//! infer_policies()    G, q_pi (with the parameter information gain if the options ask for it)
//! sample_action()     the action, then step_time()
//! update_d(None)      pD += the first posterior of the history, D = E[pD]   (needs pd)
//! ```
//!
//! With [`StatefulAgent::with_mmp`] states are inferred by marginal message passing over the last
//! `inference_horizon` observations (pymdp's `inference_algo = "MMP"`), and the belief about the
//! step before that window (`latest_belief`) moves with time as pymdp's `step_time` moves it
//! (`use_BMA`: averaged over policies by the current `q_pi`; `policy_sep_prior`: one per policy).
//! With [`StatefulAgent::with_sophisticated`] `infer_policies` is a sophisticated-inference search.
//!
//! As pymdp: when counts pA or pB are given, the agent's A or B are their expected values from the
//! start; `reset` keeps the last action (so the next prior is B applied to uniform beliefs under
//! it), the history and what was learned.
//!
//! Where pymdp 1.0.4 fails, this refuses with a reason: `update_A` and `update_B` under MMP (pymdp
//! broadcasts its per-policy beliefs as one), MMP with neither `use_BMA` nor `policy_sep_prior`
//! (pymdp passes per-policy beliefs where one belief is expected), and the MMP window's actions with
//! `inference_horizon = 1` follow the intended last `horizon - 1` (none) where pymdp's slice
//! `[-0:]` takes every past action; `save_belief_hist` does not change MMP here (pymdp raises an
//! IndexError from its third step with it; without it pymdp averages by the current `q_pi`, as
//! here).

use crate::agent::{Agent, AgentOptions, Beliefs, InputError};
use crate::control::{sample_actions, selection_distributions, ActionSelection, Draws};
use crate::learning::{
    add_likelihood_counts, add_transition_counts, selected, update_initial, LearningError, Observed,
};
use crate::mmp::{average_over_policies, EdgePrior, MmpOptions, MmpPosterior, MmpTrace, Observation};
use crate::model::{Model, ModelError};
use crate::sophisticated::SophisticatedOptions;

/// How the agent learns (pymdp's `lr_pA`, `lr_pB`, `lr_pD`, `modalities_to_learn`,
/// `factors_to_learn`; `None` is `"all"`).
#[derive(Debug, Clone, PartialEq)]
pub struct LearningOptions {
    pub lr_pa: f64,
    pub lr_pb: f64,
    pub lr_pd: f64,
    pub modalities_to_learn: Option<Vec<usize>>,
    pub factors_to_learn: Option<Vec<usize>>,
}

impl Default for LearningOptions {
    fn default() -> Self {
        Self { lr_pa: 1.0, lr_pb: 1.0, lr_pd: 1.0, modalities_to_learn: None, factors_to_learn: None }
    }
}

/// Dirichlet counts the agent learns from (pymdp's `pA`, `pB`, `pD`); `None` is not learned.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Counts {
    pub pa: Option<Vec<Vec<f64>>>,
    pub pb: Option<Vec<Vec<f64>>>,
    pub pd: Option<Vec<Vec<f64>>>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AgentError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Input(#[from] InputError),
    #[error(transparent)]
    Learning(#[from] LearningError),
    #[error("{call} needs {what} first")]
    Order { call: &'static str, what: &'static str },
    #[error("{call} needs {what}: the agent was given no {what} to learn from")]
    NotLearned { call: &'static str, what: &'static str },
    #[error("{what}: {why}")]
    Unsupported { what: &'static str, why: &'static str },
}

/// What the belief about the step before the MMP window is (pymdp's `use_BMA`,
/// `policy_sep_prior`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeHandling {
    /// `use_BMA = True`: the window's first beliefs averaged over policies by `q_pi`.
    BayesianModelAverage,
    /// `policy_sep_prior = True`: each policy keeps its own.
    PolicySeparated,
}

/// MMP's bookkeeping across steps.
#[derive(Debug, Clone)]
struct MmpState {
    horizon: usize,
    options: MmpOptions,
    edge: EdgeHandling,
    /// Every observation since the agent was made (pymdp's `prev_obs`); the window is the last
    /// `horizon` of them, with the actions between them.
    observations: Vec<Observation>,
    latest: EdgePrior,
    posterior: Option<MmpPosterior>,
}

/// The beliefs kept across steps (pymdp's `qs_hist` and `q_pi_hist`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct History {
    pub qs: Vec<Beliefs>,
    /// Under MMP, the full window's beliefs of every step (pymdp keeps what `infer_states`
    /// returned).
    pub mmp: Vec<Vec<Vec<Beliefs>>>,
    pub q_pi: Vec<Vec<f64>>,
}

/// Everything a [`StatefulAgent`] holds beyond its model and options, as plain data: what a copy
/// of the agent carries to another process (`StatefulAgent::state`, `StatefulAgent::restore`).
#[derive(Debug, Clone, PartialEq)]
pub struct AgentState {
    pub qs: Beliefs,
    pub q_pi: Option<Vec<f64>>,
    pub g: Option<Vec<f64>>,
    pub action: Option<Vec<usize>>,
    pub prev_actions: Vec<Vec<usize>>,
    pub curr_timestep: usize,
    /// Kept with a belief history.
    pub history: Option<History>,
    /// Under MMP: every observation, the edge belief and the last window's posterior.
    pub mmp: Option<(Vec<Observation>, EdgePrior, Option<MmpPosterior>)>,
}

/// pymdp's legacy `Agent`, with its state.
#[derive(Debug, Clone)]
pub struct StatefulAgent {
    agent: Agent,
    counts: Counts,
    learning: LearningOptions,
    qs: Beliefs,
    q_pi: Option<Vec<f64>>,
    g: Option<Vec<f64>>,
    action: Option<Vec<usize>>,
    /// Every action taken (pymdp's `prev_actions`).
    prev_actions: Vec<Vec<usize>>,
    /// Kept only with [`StatefulAgent::with_belief_history`] (pymdp's `save_belief_hist`).
    history: Option<History>,
    curr_timestep: usize,
    selection: ActionSelection,
    mmp: Option<MmpState>,
    sophisticated: Option<SophisticatedOptions>,
}

/// The agent's options with the counts its parameter information gain needs (when it is on:
/// the agent has no other use for them, and the stateful agent keeps its own).
fn with_counts(options: AgentOptions, counts: &Counts) -> AgentOptions {
    match options.use_param_info_gain {
        true => AgentOptions { pa: counts.pa.clone(), pb: counts.pb.clone(), ..options },
        false => AgentOptions { pa: None, pb: None, ..options },
    }
}

/// The counts as they are, when `lr` is negative: only then can adding to them empty a column,
/// which their normalization refuses after they changed; the update then puts them back.
fn kept_for_a_negative_rate(lr: f64, counts: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    (lr < 0.0).then(|| counts.to_vec())
}

impl StatefulAgent {
    /// An agent over `model`, learning from `counts`. As pymdp, given pA or pB the agent's A or B
    /// are their expected values from the start; D stays the model's until `update_d`.
    pub fn new(
        model: Model,
        options: AgentOptions,
        counts: Counts,
        learning: LearningOptions,
    ) -> Result<Self, AgentError> {
        let options = with_counts(options, &counts);
        let model = model.with_parameters(counts.pa.as_deref(), counts.pb.as_deref(), None)?;
        let agent = Agent::new(model, options)?;
        Ok(Self {
            qs: uniform(&agent),
            agent,
            counts,
            learning,
            q_pi: None,
            g: None,
            action: None,
            prev_actions: Vec::new(),
            history: None,
            curr_timestep: 0,
            selection: ActionSelection::MarginalDeterministic,
            mmp: None,
            sophisticated: None,
        })
    }

    /// States by marginal message passing over the last `horizon` observations (pymdp's
    /// `inference_algo = "MMP"`, `inference_horizon`, `inference_params`, `use_BMA` /
    /// `policy_sep_prior`).
    pub fn with_mmp(mut self, horizon: usize, options: MmpOptions, edge: EdgeHandling) -> Result<Self, AgentError> {
        if horizon == 0 {
            return Err(AgentError::Unsupported { what: "inference_horizon", why: "must be at least 1" });
        }
        if options.num_iter == 0 || !options.tau.is_finite() {
            return Err(AgentError::Unsupported {
                what: "MMP inference_params",
                why: "num_iter must be at least 1 and tau finite",
            });
        }
        if self.agent.novelty_b.is_some() {
            return Err(AgentError::Unsupported {
                what: "use_param_info_gain with pB under MMP",
                why: "pymdp 1.0.4 fails on it and gives it no meaning",
            });
        }
        if self.sophisticated.is_some() {
            return Err(AgentError::Unsupported {
                what: "sophisticated inference under MMP",
                why: "the search starts from VANILLA beliefs (pymdp ignores `sophisticated` under MMP)",
            });
        }
        let latest = self.initial_edge(edge);
        self.mmp = Some(MmpState { horizon, options, edge, observations: Vec::new(), latest, posterior: None });
        Ok(self)
    }

    /// Whether `infer_policies` is a sophisticated-inference search (one call can run for minutes).
    pub fn is_sophisticated(&self) -> bool {
        self.sophisticated.is_some()
    }

    /// `infer_policies` as a sophisticated-inference search (pymdp's `sophisticated=True`, `si_*`).
    pub fn with_sophisticated(mut self, options: SophisticatedOptions) -> Result<Self, AgentError> {
        if self.mmp.is_some() {
            return Err(AgentError::Unsupported {
                what: "sophisticated inference under MMP",
                why: "the search starts from VANILLA beliefs (pymdp ignores `sophisticated` under MMP)",
            });
        }
        crate::sophisticated::one_step_policies(self.agent.policies())?;
        self.sophisticated = Some(options);
        Ok(self)
    }

    fn initial_edge(&self, edge: EdgeHandling) -> EdgePrior {
        let d = self.agent.initial_beliefs();
        match edge {
            EdgeHandling::BayesianModelAverage => EdgePrior::Shared(d),
            EdgeHandling::PolicySeparated => EdgePrior::PerPolicy(vec![d; self.agent.policies().len()]),
        }
    }

    /// How `sample_action` chooses (pymdp's `sampling_mode`, `action_selection`, `alpha`); the
    /// default is pymdp's, deterministic over the action marginals.
    pub fn with_selection(mut self, selection: ActionSelection) -> Self {
        self.selection = selection;
        self
    }

    /// Keeps every posterior and `q_pi` (pymdp's `save_belief_hist`): then `update_d` learns from
    /// the first posterior when given none.
    pub fn with_belief_history(mut self) -> Self {
        self.history = Some(History::default());
        self
    }

    /// Changes how `sample_action` chooses from now on.
    pub fn set_selection(&mut self, selection: ActionSelection) {
        self.selection = selection;
    }

    /// The same state over another model, agent options or counts (a script changed a model
    /// array, as pymdp's demos do between steps): the beliefs, time, actions, history and MMP
    /// window stay. Unlike [`StatefulAgent::new`], `model`'s A and B are taken as they are, not
    /// recomputed from the counts (pymdp does that at `reset`). Refused when the current beliefs
    /// do not fit the new model.
    pub fn replace_model(
        &mut self,
        model: Model,
        options: AgentOptions,
        counts: Counts,
        learning: LearningOptions,
    ) -> Result<(), AgentError> {
        let agent = Agent::new(model, with_counts(options, &counts))?;
        crate::beliefs::check_beliefs(agent.model(), &self.qs)?;
        if let Some(m) = &self.mmp {
            let misfit = AgentError::Unsupported {
                what: "a new set of policies under MMP with policy_sep_prior",
                why: "each policy's belief about the window's edge would be lost; reset the agent",
            };
            check_edge(&agent, &m.latest, misfit)?;
        }
        if self.sophisticated.is_some() {
            crate::sophisticated::one_step_policies(agent.policies())?;
        }
        self.agent = agent;
        self.counts = counts;
        self.learning = learning;
        Ok(())
    }

    /// Sets the current beliefs (pymdp's `reset(init_qs)`, or a script assigning `qs`); not under
    /// MMP, where the beliefs are the window's.
    pub fn set_qs(&mut self, qs: Beliefs) -> Result<(), AgentError> {
        self.not_under_mmp("setting qs")?;
        crate::beliefs::check_beliefs(self.agent.model(), &qs)?;
        self.qs = qs;
        Ok(())
    }

    /// The agent's state, to [`StatefulAgent::restore`] into an agent built as this one.
    pub fn state(&self) -> AgentState {
        AgentState {
            qs: self.qs.clone(),
            q_pi: self.q_pi.clone(),
            g: self.g.clone(),
            action: self.action.clone(),
            prev_actions: self.prev_actions.clone(),
            curr_timestep: self.curr_timestep,
            history: self.history.clone(),
            mmp: self.mmp.as_ref().map(|m| (m.observations.clone(), m.latest.clone(), m.posterior.clone())),
        }
    }

    /// Takes `state` (from [`StatefulAgent::state`] of an agent built with the same model and
    /// options), checked against this agent's model; refused whole when it does not fit.
    pub fn restore(&mut self, state: AgentState) -> Result<(), AgentError> {
        let model = self.agent.model();
        crate::beliefs::check_beliefs(model, &state.qs)?;
        let n = self.agent.policies().len();
        let fits = |v: &Option<Vec<f64>>| v.as_ref().is_none_or(|v| v.len() == n);
        if !fits(&state.q_pi) || !fits(&state.g) || state.history.is_some() != self.history.is_some() {
            return Err(AgentError::Unsupported {
                what: "a saved state",
                why: "it is of an agent with other policies or options",
            });
        }
        for a in state.action.iter().chain(&state.prev_actions) {
            crate::beliefs::check_actions(model, a)?;
        }
        match (&mut self.mmp, state.mmp) {
            (None, None) => {}
            (Some(m), Some((observations, latest, posterior))) => {
                for o in &observations {
                    match o {
                        Observation::Outcomes(o) => crate::beliefs::check_outcomes(model, o)?,
                        Observation::Distributions(p) => crate::beliefs::check_distributions(model, p)?,
                    }
                }
                let bad_posterior = posterior.as_ref().is_some_and(|p| {
                    p.qs.len() != n || p.f.len() != n || p.qs.iter().any(|w| w.len() != p.qs[0].len() || w.is_empty())
                });
                let misfit = || AgentError::Unsupported {
                    what: "a saved state",
                    why: "its MMP window does not fit the policies",
                };
                if bad_posterior {
                    return Err(misfit());
                }
                check_edge(&self.agent, &latest, misfit())?;
                for b in posterior.iter().flat_map(|p| p.qs.iter().flatten()) {
                    crate::beliefs::check_beliefs(model, b)?;
                }
                m.observations = observations;
                m.latest = latest;
                m.posterior = posterior;
            }
            _ => {
                return Err(AgentError::Unsupported {
                    what: "a saved state",
                    why: "one agent infers by MMP, the other not",
                })
            }
        }
        self.qs = state.qs;
        self.q_pi = state.q_pi;
        self.g = state.g;
        self.action = state.action;
        self.prev_actions = state.prev_actions;
        self.curr_timestep = state.curr_timestep;
        self.history = state.history;
        Ok(())
    }

    /// Sets the posterior over policies `sample_action` chooses from (a script assigning
    /// `q_pi`); one value per policy.
    pub fn set_q_pi(&mut self, q_pi: Vec<f64>) -> Result<(), AgentError> {
        if q_pi.len() != self.agent.policies().len() {
            return Err(AgentError::Unsupported { what: "q_pi", why: "needs one value per policy" });
        }
        self.q_pi = Some(q_pi);
        Ok(())
    }

    /// The engine as it stands (its model holds the learned A, B, D).
    pub fn agent(&self) -> &Agent {
        &self.agent
    }

    pub fn counts(&self) -> &Counts {
        &self.counts
    }

    pub fn selection(&self) -> ActionSelection {
        self.selection
    }

    /// The current beliefs (VANILLA; uniform until the first `infer_states`, as pymdp's). Under
    /// MMP see [`StatefulAgent::mmp_posterior`].
    pub fn qs(&self) -> Option<&Beliefs> {
        if self.mmp.is_some() {
            None
        } else {
            Some(&self.qs)
        }
    }

    /// Whether states are inferred by marginal message passing, and its window length.
    pub fn inference_horizon(&self) -> Option<usize> {
        self.mmp.as_ref().map(|m| m.horizon)
    }

    /// Under MMP: the beliefs under every policy over the window, and each policy's F.
    pub fn mmp_posterior(&self) -> Option<&MmpPosterior> {
        self.mmp.as_ref().and_then(|m| m.posterior.as_ref())
    }

    /// Under MMP: pymdp's `latest_belief`, about the step before the window.
    pub fn latest_belief(&self) -> Option<&EdgePrior> {
        self.mmp.as_ref().map(|m| &m.latest)
    }

    /// Under MMP: every observation so far (pymdp's `prev_obs`).
    pub fn prev_obs(&self) -> &[Observation] {
        self.mmp.as_ref().map_or(&[], |m| &m.observations)
    }

    pub fn q_pi(&self) -> Option<&[f64]> {
        self.q_pi.as_deref()
    }

    /// The negative expected free energy of each policy at the last `infer_policies`.
    pub fn g(&self) -> Option<&[f64]> {
        self.g.as_deref()
    }

    pub fn action(&self) -> Option<&[usize]> {
        self.action.as_deref()
    }

    /// Every action taken (pymdp's `prev_actions`).
    pub fn prev_actions(&self) -> &[Vec<usize>] {
        &self.prev_actions
    }

    /// With [`StatefulAgent::with_belief_history`]: every posterior (pymdp's `qs_hist`; under MMP
    /// see [`StatefulAgent::mmp_hist`]).
    pub fn qs_hist(&self) -> Option<&[Beliefs]> {
        self.history.as_ref().map(|h| &h.qs[..])
    }

    /// With [`StatefulAgent::with_belief_history`] under MMP: every window's beliefs under every
    /// policy (what pymdp's `qs_hist` holds there).
    pub fn mmp_hist(&self) -> Option<&[Vec<Vec<Beliefs>>]> {
        self.history.as_ref().map(|h| &h.mmp[..])
    }

    /// With [`StatefulAgent::with_belief_history`]: the `q_pi` kept (pymdp's `q_pi_hist`, which
    /// pymdp cuts to its last `inference_horizon - 1` when it grows past `inference_horizon`, and
    /// so never cuts under VANILLA).
    pub fn q_pi_hist(&self) -> Option<&[Vec<f64>]> {
        self.history.as_ref().map(|h| &h.q_pi[..])
    }

    pub fn curr_timestep(&self) -> usize {
        self.curr_timestep
    }

    /// pymdp's `reset`: uniform beliefs (under MMP, the window's edge back to D), time 0, and A
    /// and B the expected values of their counts (where the agent has them). As pymdp, the last
    /// action, the past observations and actions and the history stay.
    pub fn reset(&mut self) -> Result<(), AgentError> {
        if self.counts.pa.is_some() || self.counts.pb.is_some() {
            let model =
                self.agent.model().with_parameters(self.counts.pa.as_deref(), self.counts.pb.as_deref(), None)?;
            self.rebuild(model)?;
        }
        self.qs = uniform(&self.agent);
        self.curr_timestep = 0;
        if let Some(edge) = self.mmp.as_ref().map(|m| m.edge) {
            let latest = self.initial_edge(edge);
            if let Some(m) = self.mmp.as_mut() {
                m.latest = latest;
                m.posterior = None;
            }
        }
        Ok(())
    }

    /// pymdp's `step_time`: time advances and the action taken joins `prev_actions`; under MMP,
    /// once the window is full, the belief about the step before it moves to the window's first
    /// step.
    pub fn step_time(&mut self) -> Result<usize, AgentError> {
        if let Some(a) = &self.action {
            self.prev_actions.push(a.clone());
        }
        self.curr_timestep += 1;
        if self.mmp.as_ref().is_some_and(|m| self.curr_timestep >= m.horizon) {
            self.set_latest_beliefs(None)?;
        }
        Ok(self.curr_timestep)
    }

    /// pymdp's `set_latest_beliefs` under MMP: the belief about the step before the window from
    /// `firsts` (one per policy; default the window's first step under each policy), averaged by
    /// the current `q_pi` under `use_BMA` once the window has moved, else kept per policy.
    pub fn set_latest_beliefs(&mut self, firsts: Option<Vec<Beliefs>>) -> Result<&EdgePrior, AgentError> {
        let (curr, q_pi) = (self.curr_timestep, self.q_pi.as_deref());
        let m = self.mmp.as_mut().ok_or(AgentError::Unsupported {
            what: "set_latest_beliefs",
            why: "only under MMP, which keeps a belief about the step before its window",
        })?;
        let firsts = match firsts {
            Some(v) => {
                let n = self.agent.policies().len();
                if v.len() != n {
                    return Err(AgentError::Unsupported {
                        what: "set_latest_beliefs",
                        why: "needs one belief per policy",
                    });
                }
                for b in &v {
                    crate::beliefs::check_beliefs(self.agent.model(), b)?;
                }
                v
            }
            None => {
                let posterior = m
                    .posterior
                    .as_ref()
                    .ok_or(AgentError::Order { call: "set_latest_beliefs", what: "infer_states" })?;
                posterior.qs.iter().map(|seq| seq[0].clone()).collect()
            }
        };
        m.latest = match m.edge {
            EdgeHandling::BayesianModelAverage if curr >= m.horizon => {
                let q_pi = q_pi.ok_or(AgentError::Order {
                    call: "step_time",
                    what: "infer_policies (use_BMA averages by q_pi)",
                })?;
                EdgePrior::Shared(average_over_policies(&firsts.iter().collect::<Vec<_>>(), q_pi))
            }
            _ => EdgePrior::PerPolicy(firsts),
        };
        Ok(&m.latest)
    }

    /// Under MMP, pymdp's `get_future_qs`: each policy's beliefs about the current step and its
    /// future steps.
    pub fn future_qs(&self) -> Result<Vec<&[Beliefs]>, AgentError> {
        let posterior = self
            .mmp_posterior()
            .ok_or(AgentError::Order { call: "get_future_qs", what: "infer_states (under MMP)" })?;
        let steps = self.agent.policies().first().map_or(0, |p| p.steps.len());
        Ok((0..posterior.qs.len()).map(|p| posterior.future(p, steps)).collect())
    }

    /// D at the first step, else the last posterior moved by B under the last action.
    fn prior(&self) -> Result<Beliefs, AgentError> {
        Ok(match &self.action {
            Some(a) => self.agent.predict(&self.qs, a)?,
            None => self.agent.initial_beliefs(),
        })
    }

    /// The posterior after `observation`: the prior is D at the first step, else the last
    /// posterior moved by B under the last action. Under MMP the beliefs of the new window are in
    /// [`StatefulAgent::mmp_posterior`] and this returns the average of the current step's over
    /// policies by the last `q_pi` (uniform before the first).
    pub fn infer_states(&mut self, observation: &[usize]) -> Result<&Beliefs, AgentError> {
        self.infer(Observation::Outcomes(observation.to_vec()), None)
    }

    /// [`StatefulAgent::infer_states`] for a distribution over each modality's outcomes (pymdp's
    /// `distr_obs=True`).
    pub fn infer_states_distributional(&mut self, observation: &[Vec<f64>]) -> Result<&Beliefs, AgentError> {
        self.infer(Observation::Distributions(observation.to_vec()), None)
    }

    /// [`StatefulAgent::infer_states`] for either kind of observation.
    pub fn infer_observation(&mut self, observation: Observation) -> Result<&Beliefs, AgentError> {
        self.infer(observation, None)
    }

    /// [`StatefulAgent::infer_states`] (outcomes or distributions) that under MMP runs SPM's
    /// scheme as pymdp's `_infer_states_test` does ([`Agent::infer_states_mmp_traced`]) and also
    /// returns
    /// every iteration's beliefs and prediction errors (pymdp's `_infer_states_test`); `None`
    /// under VANILLA, which has no such record.
    pub fn infer_states_traced(&mut self, observation: Observation) -> Result<Option<MmpTrace>, AgentError> {
        let mut trace = self.mmp.is_some().then(MmpTrace::default);
        self.infer(observation, trace.as_mut())?;
        Ok(trace)
    }

    fn infer(&mut self, observation: Observation, trace: Option<&mut MmpTrace>) -> Result<&Beliefs, AgentError> {
        let q = match &mut self.mmp {
            None => {
                let q = match &observation {
                    Observation::Outcomes(o) => self.agent.infer_states(o, &self.prior()?)?,
                    Observation::Distributions(p) => self.agent.infer_states_distributional(p, &self.prior()?)?,
                };
                if let Some(h) = &mut self.history {
                    h.qs.push(q.clone());
                }
                q
            }
            Some(m) => {
                // The window: the last `horizon` observations (this one among them) and the
                // actions between them.
                let seen = m.observations.len() + 1;
                let len = seen.min(m.horizon);
                let first = seen - len;
                let observations: Vec<Observation> =
                    m.observations[first..].iter().cloned().chain(std::iter::once(observation.clone())).collect();
                let actions = self.prev_actions.len().checked_sub(len - 1).map(|from| &self.prev_actions[from..]);
                let actions = actions.ok_or(AgentError::Order {
                    call: "infer_states under MMP",
                    what: "an action between each two observations of the window (sample_action)",
                })?;
                let posterior = match trace {
                    Some(t) => {
                        let (posterior, record) =
                            self.agent.infer_states_mmp_traced(&observations, actions, &m.latest, &m.options)?;
                        *t = record;
                        posterior
                    }
                    None => self.agent.infer_states_mmp(&observations, actions, &m.latest, &m.options)?,
                };
                let n = posterior.qs.len();
                let current: Vec<&Beliefs> = posterior.qs.iter().map(|seq| &seq[len - 1]).collect();
                let weights = self.q_pi.clone().unwrap_or_else(|| vec![1.0 / n as f64; n]);
                let q = average_over_policies(&current, &weights);
                if let Some(h) = &mut self.history {
                    h.mmp.push(posterior.qs.clone());
                }
                m.observations.push(observation);
                m.posterior = Some(posterior);
                q
            }
        };
        self.qs = q;
        Ok(&self.qs)
    }

    /// `G` and `q_pi` from the current beliefs (under MMP from the window's beliefs and F; with
    /// sophisticated inference, the search's).
    pub fn infer_policies(&mut self) -> Result<(&[f64], &[f64]), AgentError> {
        self.infer_policies_until(&std::sync::atomic::AtomicBool::new(false))
    }

    /// [`StatefulAgent::infer_policies`], a sophisticated search stopped (nothing changed) once
    /// `cancel` is set.
    pub fn infer_policies_until(
        &mut self,
        cancel: &std::sync::atomic::AtomicBool,
    ) -> Result<(&[f64], &[f64]), AgentError> {
        let eval = match (&self.mmp, &self.sophisticated) {
            (Some(m), _) => {
                let posterior =
                    m.posterior.as_ref().ok_or(AgentError::Order { call: "infer_policies", what: "infer_states" })?;
                self.agent.infer_policies_mmp(posterior)?
            }
            (None, Some(si)) => self.agent.infer_policies_sophisticated_until(&self.qs, si, cancel)?,
            (None, None) => self.agent.infer_policies(&self.qs)?,
        };
        if let Some(h) = &mut self.history {
            h.q_pi.push(eval.q_pi.clone());
            let horizon = self.mmp.as_ref().map_or(1, |m| m.horizon);
            // pymdp's cut, `q_pi_hist[-(horizon - 1):]`, which keeps everything when horizon is 1.
            if h.q_pi.len() > horizon && horizon > 1 {
                let keep = horizon - 1;
                h.q_pi.drain(..h.q_pi.len() - keep);
            }
        }
        self.g = Some(eval.g);
        self.q_pi = Some(eval.q_pi);
        Ok((self.q_pi.as_deref().unwrap_or_default(), self.g.as_deref().unwrap_or_default()))
    }

    /// The distributions `sample_action` would choose from now (pymdp's `_sample_action_test`
    /// returns them): per factor under `sampling_mode = "marginal"`, one over policies under
    /// `"full"`.
    pub fn selection_distributions(&self) -> Result<Vec<Vec<f64>>, AgentError> {
        let q_pi = self.q_pi.as_ref().ok_or(AgentError::Order { call: "sample_action", what: "infer_policies" })?;
        Ok(selection_distributions(q_pi, self.agent.policies(), &self.num_controls(), self.selection))
    }

    fn num_controls(&self) -> Vec<usize> {
        self.agent.model().factors.iter().map(|f| f.num_controls).collect()
    }

    /// The action under the agent's selection rule, then `step_time`. `draws` is the caller's
    /// random stream (needed by the stochastic rules; it also breaks near-ties, which otherwise
    /// take the first).
    pub fn sample_action(&mut self, draws: Option<&mut dyn Draws>) -> Result<&[usize], AgentError> {
        let action = self.choose_action(draws)?;
        self.take_action(action)
    }

    /// The first half of [`StatefulAgent::sample_action`]: the action the rule chooses, the
    /// agent unchanged (a caller whose stream can fail checks it before taking the action).
    pub fn choose_action(&self, draws: Option<&mut dyn Draws>) -> Result<Vec<usize>, AgentError> {
        let q_pi = self.q_pi.as_ref().ok_or(AgentError::Order { call: "sample_action", what: "infer_policies" })?;
        Ok(sample_actions(q_pi, self.agent.policies(), &self.num_controls(), self.selection, draws)?)
    }

    /// The second half: `action` becomes the agent's, then `step_time`.
    pub fn take_action(&mut self, action: Vec<usize>) -> Result<&[usize], AgentError> {
        crate::beliefs::check_actions(self.agent.model(), &action)?;
        self.action = Some(action);
        self.step_time()?;
        Ok(self.action.as_deref().unwrap_or_default())
    }

    fn rebuild(&mut self, model: Model) -> Result<(), AgentError> {
        let options = with_counts(self.agent.options().clone(), &self.counts);
        self.agent = Agent::new(model, options)?;
        Ok(())
    }

    /// pymdp's `update_A`: learns from `observation` and the current beliefs.
    pub fn update_a(&mut self, observation: &[usize]) -> Result<&[Vec<f64>], AgentError> {
        self.update_a_with(Observed::Outcomes(observation))
    }

    /// pymdp's `update_A` with a distributional observation.
    pub fn update_a_distributional(&mut self, observation: &[Vec<f64>]) -> Result<&[Vec<f64>], AgentError> {
        self.update_a_with(Observed::Distributions(observation))
    }

    fn update_a_with(&mut self, observation: Observed<'_>) -> Result<&[Vec<f64>], AgentError> {
        self.not_under_mmp("update_A")?;
        let pa = self.counts.pa.as_mut().ok_or(AgentError::NotLearned { call: "update_A", what: "pA" })?;
        let (lr, which) = (self.learning.lr_pa, self.learning.modalities_to_learn.as_deref());
        let before = kept_for_a_negative_rate(lr, pa);
        // The agent's own counts fit its model: only the entries the observation changes are updated.
        add_likelihood_counts(self.agent.model(), pa, observation, &self.qs, lr, which)?;
        // The learned modalities only: the others' counts did not change, and their A is already
        // their expected value.
        let learned = selected(which, pa.len(), "modalities to learn")?;
        if let Err(e) = self.agent.likelihood_from_counts(pa, &learned) {
            if let Some(before) = before {
                *pa = before;
                self.agent.likelihood_from_counts(pa, &learned)?;
            }
            return Err(e.into());
        }
        Ok(self.counts.pa.as_deref().unwrap_or_default())
    }

    /// pymdp's `update_B`: learns from the move from `qs_prev` to the current beliefs under the
    /// last action.
    pub fn update_b(&mut self, qs_prev: &Beliefs) -> Result<&[Vec<f64>], AgentError> {
        self.not_under_mmp("update_B")?;
        let q = &self.qs;
        let action = self.action.as_ref().ok_or(AgentError::Order { call: "update_b", what: "an action" })?;
        let pb = self.counts.pb.as_mut().ok_or(AgentError::NotLearned { call: "update_B", what: "pB" })?;
        let (lr, which) = (self.learning.lr_pb, self.learning.factors_to_learn.as_deref());
        let before = kept_for_a_negative_rate(lr, pb);
        // The agent's own counts fit its model: only the entries the move changes are updated.
        add_transition_counts(self.agent.model(), pb, action, q, qs_prev, lr, which)?;
        let learned = selected(which, pb.len(), "factors to learn")?;
        // Only the columns under the action taken changed: the agent's B is already the expected
        // value of the counts elsewhere (it was made so when the agent was built).
        let agent = &mut self.agent;
        let mut renormalize = |pb: &[Vec<f64>]| {
            learned.iter().try_for_each(|&f| agent.set_transition_action_from_counts(f, action[f], &pb[f]))
        };
        if let Err(e) = renormalize(pb) {
            if let Some(before) = before {
                *pb = before;
                renormalize(pb)?;
            }
            return Err(e.into());
        }
        Ok(self.counts.pb.as_deref().unwrap_or_default())
    }

    fn not_under_mmp(&self, call: &'static str) -> Result<(), AgentError> {
        match self.mmp {
            Some(_) => Err(AgentError::Unsupported {
                what: call,
                why: "not under MMP: pymdp 1.0.4 fails there too (it takes the per-policy beliefs for one)",
            }),
            None => Ok(()),
        }
    }

    /// pymdp's `update_D`: learns from `qs_t0`, or the first posterior of the history (under MMP,
    /// the belief about the step before the window, averaged over policies by `q_pi` when each
    /// policy has its own).
    pub fn update_d(&mut self, qs_t0: Option<&Beliefs>) -> Result<&[Vec<f64>], AgentError> {
        let edge = match (&self.mmp, qs_t0) {
            (Some(m), None) => Some(match &m.latest {
                EdgePrior::Shared(b) => b.clone(),
                EdgePrior::PerPolicy(v) => {
                    let q_pi =
                        self.q_pi.as_ref().ok_or(AgentError::Order { call: "update_d", what: "infer_policies" })?;
                    average_over_policies(&v.iter().collect::<Vec<_>>(), q_pi)
                }
            }),
            _ => None,
        };
        let q = match (qs_t0, &edge) {
            (Some(q), _) => q,
            (None, Some(e)) => e,
            (None, None) => match &self.history {
                Some(h) => h.qs.first().ok_or(AgentError::Order { call: "update_d", what: "infer_states" })?,
                None => {
                    return Err(AgentError::Order {
                        call: "update_d",
                        what: "qs_t0, or the belief history (save_belief_hist) to take the first posterior from,",
                    })
                }
            },
        };
        let pd = self.counts.pd.as_ref().ok_or(AgentError::NotLearned { call: "update_D", what: "pD" })?;
        let pd = update_initial(pd, q, self.learning.lr_pd, self.learning.factors_to_learn.as_deref())?;
        let model = self.agent.model().with_parameters(None, None, Some(&pd))?;
        self.counts.pd = Some(pd);
        self.rebuild(model)?;
        Ok(self.counts.pd.as_deref().unwrap_or_default())
    }
}

/// Checks that `edge` fits `agent`'s model; `misfit` when it holds one belief per policy of
/// another set of policies.
fn check_edge(agent: &Agent, edge: &EdgePrior, misfit: AgentError) -> Result<(), AgentError> {
    let check = |b: &Beliefs| crate::beliefs::check_beliefs(agent.model(), b).map_err(AgentError::from);
    match edge {
        EdgePrior::Shared(b) => check(b),
        EdgePrior::PerPolicy(v) if v.len() == agent.policies().len() => v.iter().try_for_each(check),
        EdgePrior::PerPolicy(_) => Err(misfit),
    }
}

fn uniform(agent: &Agent) -> Beliefs {
    Beliefs::new(agent.model().factors.iter().map(|f| vec![1.0 / f.num_states as f64; f.num_states]).collect())
}
