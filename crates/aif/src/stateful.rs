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
use crate::control::{sample_actions, ActionSelection, Draw};
use crate::learning::{
    add_likelihood_counts, add_transition_counts, selected, update_initial, LearningError, Observed,
};
use crate::mmp::{average_over_policies, EdgePrior, MmpOptions, MmpPosterior, Observation};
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
    #[error("{0} is not learned: the agent was given no {0}")]
    NotLearned(&'static str),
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
    /// The last `horizon` observations and the `horizon - 1` actions between them.
    observations: Vec<Observation>,
    actions: Vec<Vec<usize>>,
    latest: EdgePrior,
    posterior: Option<MmpPosterior>,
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
    qs_hist: Vec<Beliefs>,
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
            qs_hist: Vec::new(),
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
        self.mmp = Some(MmpState {
            horizon,
            options,
            edge,
            observations: Vec::new(),
            actions: Vec::new(),
            latest,
            posterior: None,
        });
        Ok(self)
    }

    /// `infer_policies` as a sophisticated-inference search (pymdp's `sophisticated=True`, `si_*`).
    pub fn with_sophisticated(mut self, options: SophisticatedOptions) -> Result<Self, AgentError> {
        if self.mmp.is_some() {
            return Err(AgentError::Unsupported {
                what: "sophisticated inference under MMP",
                why: "the search starts from VANILLA beliefs (pymdp ignores `sophisticated` under MMP)",
            });
        }
        if self.agent.policies().iter().any(|p| p.steps.len() != 1) {
            return Err(AgentError::Unsupported {
                what: "sophisticated inference",
                why: "works with one-step policies only (policy_len = 1), as in pymdp",
            });
        }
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

    /// The engine as it stands (its model holds the learned A, B, D).
    pub fn agent(&self) -> &Agent {
        &self.agent
    }

    pub fn counts(&self) -> &Counts {
        &self.counts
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

    /// Under MMP: the beliefs under every policy over the window, and each policy's F.
    pub fn mmp_posterior(&self) -> Option<&MmpPosterior> {
        self.mmp.as_ref().and_then(|m| m.posterior.as_ref())
    }

    /// Under MMP: pymdp's `latest_belief`, about the step before the window.
    pub fn latest_belief(&self) -> Option<&EdgePrior> {
        self.mmp.as_ref().map(|m| &m.latest)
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

    /// Every posterior since the last reset (pymdp's `qs_hist`).
    pub fn qs_hist(&self) -> &[Beliefs] {
        &self.qs_hist
    }

    pub fn curr_timestep(&self) -> usize {
        self.curr_timestep
    }

    /// pymdp's `reset`: uniform beliefs (under MMP, the window's edge back to D) and time 0. As
    /// pymdp, the last action, the history and what was learned stay.
    pub fn reset(&mut self) {
        self.qs = uniform(&self.agent);
        self.curr_timestep = 0;
        if let Some(edge) = self.mmp.as_ref().map(|m| m.edge) {
            let latest = self.initial_edge(edge);
            if let Some(m) = self.mmp.as_mut() {
                m.latest = latest;
                m.posterior = None;
            }
        }
    }

    /// pymdp's `step_time`: time advances; under MMP, once the window is full, the belief about
    /// the step before it moves to the window's first step.
    pub fn step_time(&mut self) -> Result<usize, AgentError> {
        self.curr_timestep += 1;
        if let Some(m) = &mut self.mmp {
            if self.curr_timestep >= m.horizon {
                let posterior =
                    m.posterior.as_ref().ok_or(AgentError::Order { call: "step_time", what: "infer_states" })?;
                let firsts: Vec<&Beliefs> = posterior.qs.iter().map(|seq| &seq[0]).collect();
                m.latest = match m.edge {
                    EdgeHandling::BayesianModelAverage => {
                        let q_pi = self.q_pi.as_ref().ok_or(AgentError::Order {
                            call: "step_time",
                            what: "infer_policies (use_BMA averages by q_pi)",
                        })?;
                        EdgePrior::Shared(average_over_policies(&firsts, q_pi))
                    }
                    EdgeHandling::PolicySeparated => EdgePrior::PerPolicy(firsts.into_iter().cloned().collect()),
                };
            }
        }
        Ok(self.curr_timestep)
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
        self.infer(Observation::Outcomes(observation.to_vec()))
    }

    /// [`StatefulAgent::infer_states`] for a distribution over each modality's outcomes (pymdp's
    /// `distr_obs=True`).
    pub fn infer_states_distributional(&mut self, observation: &[Vec<f64>]) -> Result<&Beliefs, AgentError> {
        self.infer(Observation::Distributions(observation.to_vec()))
    }

    fn infer(&mut self, observation: Observation) -> Result<&Beliefs, AgentError> {
        let q = match &mut self.mmp {
            None => {
                let q = match &observation {
                    Observation::Outcomes(o) => self.agent.infer_states(o, &self.prior()?)?,
                    Observation::Distributions(p) => self.agent.infer_states_distributional(p, &self.prior()?)?,
                };
                self.qs_hist.push(q.clone());
                q
            }
            Some(m) => {
                let mut observations = m.observations.clone();
                observations.push(observation);
                if observations.len() > m.horizon {
                    observations.remove(0);
                }
                let posterior = self.agent.infer_states_mmp(&observations, &m.actions, &m.latest, &m.options)?;
                let n = posterior.qs.len();
                let current: Vec<&Beliefs> = posterior.qs.iter().map(|seq| &seq[observations.len() - 1]).collect();
                let weights = self.q_pi.clone().unwrap_or_else(|| vec![1.0 / n as f64; n]);
                let q = average_over_policies(&current, &weights);
                m.observations = observations;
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
        let eval = match (&self.mmp, &self.sophisticated) {
            (Some(m), _) => {
                let posterior =
                    m.posterior.as_ref().ok_or(AgentError::Order { call: "infer_policies", what: "infer_states" })?;
                self.agent.infer_policies_mmp(posterior)?
            }
            (None, Some(si)) => self.agent.infer_policies_sophisticated(&self.qs, si)?,
            (None, None) => self.agent.infer_policies(&self.qs)?,
        };
        self.g = Some(eval.g);
        self.q_pi = Some(eval.q_pi);
        Ok((self.q_pi.as_deref().unwrap_or_default(), self.g.as_deref().unwrap_or_default()))
    }

    /// The action under the agent's selection rule, then `step_time`. `draw(p)` returns an index
    /// drawn from `p` (needed by the stochastic rules; it also breaks near-ties, which otherwise
    /// take the first).
    pub fn sample_action(&mut self, draw: Option<Draw<'_>>) -> Result<&[usize], AgentError> {
        let q_pi = self.q_pi.as_ref().ok_or(AgentError::Order { call: "sample_action", what: "infer_policies" })?;
        let controls: Vec<usize> = self.agent.model().factors.iter().map(|f| f.num_controls).collect();
        let action = sample_actions(q_pi, self.agent.policies(), &controls, self.selection, draw)?;
        self.action = Some(action.clone());
        if let Some(m) = &mut self.mmp {
            m.actions.push(action);
            if m.actions.len() >= m.horizon {
                m.actions.remove(0);
            }
        }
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
        let pa = self.counts.pa.as_mut().ok_or(AgentError::NotLearned("pA"))?;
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
        let pb = self.counts.pb.as_mut().ok_or(AgentError::NotLearned("pB"))?;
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
            (None, None) => self.qs_hist.first().ok_or(AgentError::Order { call: "update_d", what: "infer_states" })?,
        };
        let pd = self.counts.pd.as_ref().ok_or(AgentError::NotLearned("pD"))?;
        let pd = update_initial(pd, q, self.learning.lr_pd, self.learning.factors_to_learn.as_deref())?;
        let model = self.agent.model().with_parameters(None, None, Some(&pd))?;
        self.counts.pd = Some(pd);
        self.rebuild(model)?;
        Ok(self.counts.pd.as_deref().unwrap_or_default())
    }
}

fn uniform(agent: &Agent) -> Beliefs {
    Beliefs::new(agent.model().factors.iter().map(|f| vec![1.0 / f.num_states as f64; f.num_states]).collect())
}
