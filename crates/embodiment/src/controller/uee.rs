//! The built UEE (its design: agent, admissible settings, dwell) and the controller that runs
//! it, one observation at a time.

use super::*;

/// Likelihood learning, checked: the modalities by index.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Learning {
    pub(super) lr: f64,
    pub(super) prior_strength: f64,
    pub(super) modalities: Vec<usize>,
}

/// A built UEE: the agent and its policies, shared by every controller of one condition.
#[derive(Debug, Clone)]
pub struct UeeDesign {
    pub(super) agent: Arc<Agent>,
    /// The settings it may apply (the feedback floor, when on); checked at every change.
    pub(super) admissible: Vec<usize>,
    pub(super) types: Vec<f64>,
    pub(super) first_actions: Vec<usize>,
    pub(super) dwell: usize,
    pub(super) start_setting: Setting,
    pub(super) calibration_prior: Option<f64>,
    pub(super) learning: Option<Learning>,
}

impl UeeDesign {
    pub fn agent(&self) -> &Agent {
        &self.agent
    }

    /// The setting each policy applies first.
    pub fn first_actions(&self) -> &[usize] {
        &self.first_actions
    }

    pub fn dwell(&self) -> usize {
        self.dwell
    }

    /// The settings this controller may apply.
    pub fn admissible(&self) -> &[usize] {
        &self.admissible
    }

    /// Whether controllers need to be told their operator's type (a calibration prior).
    pub fn needs_true_type(&self) -> bool {
        self.calibration_prior.is_some()
    }
}

/// The candidates are the policies within 1e-8 of the best `q_pi`; keep the current setting if a
/// candidate starts with it, else the first candidate's first setting (SPEC section 2).
pub(crate) fn choose(q_pi: &[f64], first_actions: &[usize], current: usize) -> usize {
    let best = q_pi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut first = None;
    for (k, &q) in q_pi.iter().enumerate() {
        if (q - best).abs() <= 1e-8 {
            if first_actions[k] == current {
                return current;
            }
            first.get_or_insert(first_actions[k]);
        }
    }
    first.unwrap_or(current)
}

/// The UEE during one session.
#[derive(Debug, Clone)]
pub struct UeeController {
    pub(super) design: UeeDesign,
    pub(super) setting: Setting,
    pub(super) initial: Beliefs,
    pub(super) posterior: Option<Beliefs>,
    /// Buffers for the next prior and posterior (the last posterior's, once replaced), so that
    /// a step allocates no beliefs.
    pub(super) spare_prior: Beliefs,
    pub(super) spare_posterior: Beliefs,
    /// The last choice step's policy evaluation, and a buffer for the next.
    pub(super) evaluation: Option<PolicyEvaluation>,
    pub(super) spare_evaluation: PolicyEvaluation,
    /// Each policy's beliefs after its first step, from the last evaluation; `next_prior` is the
    /// one the setting chosen then leads to (the next step's prior, already predicted).
    pub(super) first_steps: Vec<Beliefs>,
    pub(super) next_prior: Option<usize>,
    /// With online learning: this session's own agent and its counts.
    pub(super) learner: Option<Learner>,
}

#[derive(Debug, Clone)]
pub(super) struct Learner {
    pub(super) agent: Agent,
    pub(super) pa: Vec<Vec<f64>>,
}

impl UeeController {
    pub fn new(design: &UeeDesign) -> Self {
        let initial = design.agent.initial_beliefs();
        let learner = design.learning.as_ref().map(|l| Learner {
            agent: (*design.agent).clone(),
            pa: design
                .agent
                .model()
                .modalities
                .iter()
                .map(|m| m.likelihood.iter().map(|a| a * l.prior_strength).collect())
                .collect(),
        });
        Self {
            design: design.clone(),
            setting: design.start_setting,
            initial,
            posterior: None,
            spare_prior: Beliefs::default(),
            spare_posterior: Beliefs::default(),
            evaluation: None,
            spare_evaluation: PolicyEvaluation::default(),
            first_steps: Vec::new(),
            next_prior: None,
            learner,
        }
    }

    /// The policy evaluation of the last choice step (None before the first).
    pub fn evaluation(&self) -> Option<&PolicyEvaluation> {
        self.evaluation.as_ref()
    }

    /// The likelihood counts learned so far (with online learning).
    pub fn likelihood_counts(&self) -> Option<&[Vec<f64>]> {
        self.learner.as_ref().map(|l| l.pa.as_slice())
    }

    /// A controller whose session-start calibration prior (if the design has one) is centred on
    /// the operator's true type `w`: `p` on `w`, the rest split evenly, normalized.
    pub fn for_operator(design: &UeeDesign, w: usize) -> Self {
        let mut c = Self::new(design);
        if let Some(p) = design.calibration_prior {
            let n = c.initial.factors[factor::W].len();
            if n > 1 && w < n {
                let rest = (1.0 - p) / (n - 1) as f64;
                let mut prior: Vec<f64> = (0..n).map(|k| if k == w { p } else { rest }).collect();
                let total: f64 = prior.iter().sum();
                prior.iter_mut().for_each(|x| *x /= total);
                c.initial.factors[factor::W] = prior;
            }
        }
        c
    }
}

impl UeeController {
    /// Takes the bins observed at step `t` and, when `choice_step`, chooses the next setting. The
    /// live controller decides the choice steps from its clock; sessions every `dwell` steps.
    /// Nothing changes when it fails: a non-finite posterior or evaluation is an error, never a
    /// silently frozen choice, and a setting outside the admissible ones is never applied.
    pub fn observe_choosing(
        &mut self,
        t: usize,
        obs: &Observation,
        choice_step: bool,
    ) -> Result<Decision, ControllerError> {
        self.observe_reading(t, &obs.map(Some), choice_step)
    }

    /// [`UeeController::observe_choosing`] for a second whose modalities may be missing (`None`:
    /// no valid data for it). A missing modality carries no evidence: the beliefs are updated on
    /// the modalities present, as pymdp's `infer_states` does when fed a uniform distributional
    /// observation for it (`A^T u` is the same for every state), and online learning leaves its
    /// counts alone. A complete reading takes the one-hot path, bit for bit as before.
    pub fn observe_reading(
        &mut self,
        t: usize,
        reading: &Reading,
        choice_step: bool,
    ) -> Result<Decision, ControllerError> {
        let complete: Option<Observation> =
            reading.iter().all(Option::is_some).then(|| reading.map(|b| b.unwrap_or_default()));
        let agent = self.learner.as_ref().map_or(&*self.design.agent, |l| &l.agent);
        let mut prior = std::mem::take(&mut self.spare_prior);
        match (&self.posterior, self.next_prior.take()) {
            (None, _) => prior.clone_from(&self.initial),
            // The policy evaluation of the last step predicted this prior already (the same
            // prediction from the same posterior and setting).
            (Some(_), Some(k)) => std::mem::swap(&mut prior, &mut self.first_steps[k]),
            (Some(q), None) => agent.predict_into(q, &[self.setting.index(), 0, self.setting.index()], &mut prior)?,
        }
        let mut q = std::mem::take(&mut self.spare_posterior);
        match &complete {
            Some(obs) => agent.infer_states_into(obs, &prior, &mut q)?,
            None => q = agent.infer_states_distributional(&distributions(agent, reading), &prior)?,
        }
        self.spare_prior = prior;
        if q.factors.iter().flatten().any(|p| !p.is_finite()) {
            return Err(ControllerError::NonFinite { t, what: "posterior over states" });
        }
        let before = self.setting;
        let mut next = self.setting.index();
        let evaluation = if choice_step {
            let mut eval = std::mem::take(&mut self.spare_evaluation);
            agent.infer_policies_with_first_steps(&q, &mut eval, &mut self.first_steps)?;
            if eval.g.iter().chain(&eval.q_pi).any(|x| !x.is_finite()) {
                return Err(ControllerError::NonFinite { t, what: "expected free energy or policy posterior" });
            }
            next = choose(&eval.q_pi, &self.design.first_actions, self.setting.index());
            Some(eval)
        } else {
            None
        };
        let next = Setting::from_index(next)
            .filter(|_| self.design.admissible.contains(&next))
            .ok_or(ControllerError::Inadmissible { t, setting: next })?;
        // Learning from this step's bins and posterior, for the steps after it.
        let learned = match (&self.learner, &self.design.learning) {
            (Some(l), Some(how)) => {
                // Only the modalities observed this second are learned from.
                let present: Vec<usize> = how.modalities.iter().copied().filter(|&m| reading[m].is_some()).collect();
                let obs = reading.map(|b| b.unwrap_or_default());
                let pa = uee_aif::update_likelihood(agent.model(), &l.pa, &obs, &q, how.lr, Some(&present)).map_err(
                    |e| ControllerError::Model(ModelError::Invalid { what: "learning".into(), why: e.to_string() }),
                )?;
                if pa.iter().flatten().any(|x| !x.is_finite()) {
                    return Err(ControllerError::NonFinite { t, what: "learned likelihood" });
                }
                Some(pa)
            }
            _ => None,
        };
        if let (Some(pa), Some(l), Some(how)) = (learned, self.learner.as_mut(), &self.design.learning) {
            l.agent.set_likelihood_from_counts(&pa, &how.modalities)?;
            l.pa = pa;
        }
        // After a choice, the next prior is the first step of a policy that starts with it
        // (each policy's first step is `[u, 0, u]`, as the prediction of the next step).
        self.next_prior = match evaluation {
            Some(_) => self.design.first_actions.iter().position(|&u| u == next.index()),
            None => None,
        };
        self.setting = next;
        if let Some(last) = self.posterior.replace(q) {
            self.spare_posterior = last;
        }
        if let Some(last) = evaluation.and_then(|eval| self.evaluation.replace(eval)) {
            self.spare_evaluation = last;
        }
        Ok(Decision { setting: self.setting, changed: self.setting != before, choice_step })
    }
}

impl Controller for UeeController {
    fn setting(&self) -> Setting {
        self.setting
    }

    fn observe(&mut self, t: usize, obs: &Observation) -> Result<Decision, ControllerError> {
        let choice_step = t % self.design.dwell == self.design.dwell - 1;
        self.observe_choosing(t, obs, choice_step)
    }

    fn observe_partial(&mut self, t: usize, reading: &Reading) -> Result<Decision, ControllerError> {
        let choice_step = t % self.design.dwell == self.design.dwell - 1;
        self.observe_reading(t, reading, choice_step)
    }

    fn type_belief(&self) -> Option<&[f64]> {
        self.posterior.as_ref().map(|q| &q[factor::W])
    }

    fn beliefs(&self) -> Option<&Beliefs> {
        self.posterior.as_ref()
    }

    fn type_positions(&self) -> &[f64] {
        &self.design.types
    }
}

/// A reading as distributions over each modality's outcomes: one-hot where observed, uniform
/// where missing (pymdp's distributional observation that carries no evidence).
fn distributions(agent: &Agent, reading: &Reading) -> Vec<Vec<f64>> {
    agent
        .model()
        .modalities
        .iter()
        .zip(reading)
        .map(|(m, b)| match b {
            Some(b) => (0..m.num_outcomes).map(|o| if o == *b { 1.0 } else { 0.0 }).collect(),
            None => vec![1.0 / m.num_outcomes as f64; m.num_outcomes],
        })
        .collect()
}
