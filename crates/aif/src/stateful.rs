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

use crate::agent::{Agent, AgentOptions, Beliefs, InputError};
use crate::control::{sample_actions, ActionSelection, Draw};
use crate::learning::{
    update_initial, update_likelihood, update_likelihood_distributional, update_transitions, LearningError,
};
use crate::model::{Model, ModelError};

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
}

/// pymdp's legacy `Agent`, with its state.
#[derive(Debug, Clone)]
pub struct StatefulAgent {
    agent: Agent,
    counts: Counts,
    learning: LearningOptions,
    qs: Option<Beliefs>,
    q_pi: Option<Vec<f64>>,
    g: Option<Vec<f64>>,
    action: Option<Vec<usize>>,
    qs_hist: Vec<Beliefs>,
    curr_timestep: usize,
    selection: ActionSelection,
}

impl StatefulAgent {
    /// An agent over `model`, learning from `counts` (as pymdp, A, B and D stay the model's
    /// until the first update replaces them by the counts' expected values).
    pub fn new(
        model: Model,
        options: AgentOptions,
        counts: Counts,
        learning: LearningOptions,
    ) -> Result<Self, AgentError> {
        let options = AgentOptions { pa: counts.pa.clone(), pb: counts.pb.clone(), ..options };
        let agent = Agent::new(model, options)?;
        Ok(Self {
            agent,
            counts,
            learning,
            qs: None,
            q_pi: None,
            g: None,
            action: None,
            qs_hist: Vec::new(),
            curr_timestep: 0,
            selection: ActionSelection::MarginalDeterministic,
        })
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

    pub fn qs(&self) -> Option<&Beliefs> {
        self.qs.as_ref()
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

    /// Back to the start: no beliefs, no action, time 0 (the learned parameters stay).
    pub fn reset(&mut self) {
        self.qs = None;
        self.q_pi = None;
        self.g = None;
        self.action = None;
        self.qs_hist.clear();
        self.curr_timestep = 0;
    }

    /// Advances time by one step.
    pub fn step_time(&mut self) -> usize {
        self.curr_timestep += 1;
        self.curr_timestep
    }

    /// D at the first step, else the last posterior moved by B under the last action.
    fn prior(&self) -> Result<Beliefs, AgentError> {
        Ok(match (&self.qs, &self.action) {
            (Some(q), Some(a)) => self.agent.predict(q, a)?,
            _ => self.agent.initial_beliefs(),
        })
    }

    /// The posterior after `observation`: the prior is D at the first step, else the last
    /// posterior moved by B under the last action.
    pub fn infer_states(&mut self, observation: &[usize]) -> Result<&Beliefs, AgentError> {
        let q = self.agent.infer_states(observation, &self.prior()?)?;
        self.qs_hist.push(q.clone());
        Ok(self.qs.insert(q))
    }

    /// [`StatefulAgent::infer_states`] for a distribution over each modality's outcomes (pymdp's
    /// `distr_obs=True`).
    pub fn infer_states_distributional(&mut self, observation: &[Vec<f64>]) -> Result<&Beliefs, AgentError> {
        let q = self.agent.infer_states_distributional(observation, &self.prior()?)?;
        self.qs_hist.push(q.clone());
        Ok(self.qs.insert(q))
    }

    /// `G` and `q_pi` from the current beliefs.
    pub fn infer_policies(&mut self) -> Result<(&[f64], &[f64]), AgentError> {
        let q = self.qs.as_ref().ok_or(AgentError::Order { call: "infer_policies", what: "infer_states" })?;
        let eval = self.agent.infer_policies(q)?;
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
        self.step_time();
        Ok(self.action.insert(action))
    }

    fn rebuild(&mut self, model: Model) -> Result<(), AgentError> {
        let options =
            AgentOptions { pa: self.counts.pa.clone(), pb: self.counts.pb.clone(), ..self.agent.options().clone() };
        self.agent = Agent::new(model, options)?;
        Ok(())
    }

    /// pymdp's `update_A`: learns from `observation` and the current beliefs.
    pub fn update_a(&mut self, observation: &[usize]) -> Result<&[Vec<f64>], AgentError> {
        let q = self.qs.as_ref().ok_or(AgentError::Order { call: "update_a", what: "infer_states" })?;
        let pa = self.counts.pa.as_ref().ok_or(AgentError::NotLearned("pA"))?;
        let (lr, which) = (self.learning.lr_pa, self.learning.modalities_to_learn.as_deref());
        let pa = update_likelihood(self.agent.model(), pa, observation, q, lr, which)?;
        self.learned_a(pa)
    }

    /// pymdp's `update_A` with a distributional observation.
    pub fn update_a_distributional(&mut self, observation: &[Vec<f64>]) -> Result<&[Vec<f64>], AgentError> {
        let q = self.qs.as_ref().ok_or(AgentError::Order { call: "update_a", what: "infer_states" })?;
        let pa = self.counts.pa.as_ref().ok_or(AgentError::NotLearned("pA"))?;
        let (lr, which) = (self.learning.lr_pa, self.learning.modalities_to_learn.as_deref());
        let pa = update_likelihood_distributional(self.agent.model(), pa, observation, q, lr, which)?;
        self.learned_a(pa)
    }

    /// Keeps the new pA and makes its expected value the agent's A.
    fn learned_a(&mut self, pa: Vec<Vec<f64>>) -> Result<&[Vec<f64>], AgentError> {
        let model = self.agent.model().with_parameters(Some(&pa), None, None)?;
        self.counts.pa = Some(pa);
        self.rebuild(model)?;
        Ok(self.counts.pa.as_deref().unwrap_or_default())
    }

    /// pymdp's `update_B`: learns from the move from `qs_prev` to the current beliefs under the
    /// last action.
    pub fn update_b(&mut self, qs_prev: &Beliefs) -> Result<&[Vec<f64>], AgentError> {
        let q = self.qs.as_ref().ok_or(AgentError::Order { call: "update_b", what: "infer_states" })?;
        let action = self.action.as_ref().ok_or(AgentError::Order { call: "update_b", what: "an action" })?;
        let pb = self.counts.pb.as_ref().ok_or(AgentError::NotLearned("pB"))?;
        let model = self.agent.model();
        let pb = update_transitions(
            model,
            pb,
            action,
            q,
            qs_prev,
            self.learning.lr_pb,
            self.learning.factors_to_learn.as_deref(),
        )?;
        let model = model.with_parameters(None, Some(&pb), None)?;
        self.counts.pb = Some(pb);
        self.rebuild(model)?;
        Ok(self.counts.pb.as_deref().unwrap_or_default())
    }

    /// pymdp's `update_D`: learns from `qs_t0`, or the first posterior of the history.
    pub fn update_d(&mut self, qs_t0: Option<&Beliefs>) -> Result<&[Vec<f64>], AgentError> {
        let q = match qs_t0 {
            Some(q) => q,
            None => self.qs_hist.first().ok_or(AgentError::Order { call: "update_d", what: "infer_states" })?,
        };
        let pd = self.counts.pd.as_ref().ok_or(AgentError::NotLearned("pD"))?;
        let pd = update_initial(pd, q, self.learning.lr_pd, self.learning.factors_to_learn.as_deref())?;
        let model = self.agent.model().with_parameters(None, None, Some(&pd))?;
        self.counts.pd = Some(pd);
        self.rebuild(model)?;
        Ok(self.counts.pd.as_deref().unwrap_or_default())
    }
}
