//! N agents against N environments for T steps in one call (pymdp 1.0's `envs.rollout` with its
//! `PymdpEnv`): the environment samples states from D and B and outcomes from A; each step the
//! agents infer states from the empirical prior (D at the first step, then B under the last
//! action), infer policies and select an action.

use rayon::prelude::*;

use super::infer::CHUNK;
use super::{bad, check_normalised, width, BatchAgent, BatchError, BatchObs, Batched, Marginals};

/// A generative process for every agent: its A, B and D (shared or per agent) and dependencies.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchEnv {
    pub num_obs: Vec<usize>,
    pub num_states: Vec<usize>,
    pub num_controls: Vec<usize>,
    pub a_dependencies: Vec<Vec<usize>>,
    pub b_dependencies: Vec<Vec<usize>>,
    pub a: Vec<Batched>,
    pub b: Vec<Batched>,
    pub d: Vec<Batched>,
}

/// What happened at every step: the states and observations, the empirical prior the step began
/// from, the beliefs, the policy posterior and its negative expected free energies, the action.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    pub states: Vec<Vec<usize>>,
    pub observations: Vec<Vec<usize>>,
    pub empirical_priors: Vec<Marginals>,
    pub beliefs: Vec<Marginals>,
    pub q_pi: Vec<Vec<f64>>,
    pub neg_efe: Vec<Vec<f64>>,
    pub actions: Vec<Vec<usize>>,
}

/// Runs `agent` against `env` for `steps` steps. `uniforms` fills a slice with uniforms in [0, 1)
/// (a NumPy generator's `random`), called in a fixed order: at the start, the states then the
/// observations of every agent; each step, the action uniforms (if stochastic), then the next
/// states and observations (but after the last step).
pub fn rollout(
    agent: &BatchAgent,
    env: &BatchEnv,
    steps: usize,
    uniforms: &mut dyn FnMut(&mut [f64]),
) -> Result<Rollout, BatchError> {
    env.check(agent)?;
    let n = agent.batch_size();
    let mut out = Rollout {
        states: vec![],
        observations: vec![],
        empirical_priors: vec![],
        beliefs: vec![],
        q_pi: vec![],
        neg_efe: vec![],
        actions: vec![],
    };
    let (mut state, mut obs) = env.reset(n, uniforms);
    for t in 0..steps {
        let prior = match out.actions.last() {
            None => agent.initial_beliefs(),
            Some(a) => agent.update_empirical_prior(a, out.beliefs.last().expect("beliefs of the last step"))?,
        };
        let qs = agent.infer_states(&BatchObs::Indices(obs.clone()), &prior)?;
        let posterior = agent.infer_policies(&qs)?;
        let u = match agent.spec().selection {
            super::Selection::Deterministic => None,
            super::Selection::Stochastic => {
                let mut u = vec![0.0; n * agent.uniforms_per_agent()];
                uniforms(&mut u);
                Some(u)
            }
        };
        let action = agent.sample_action(&posterior.q_pi, u.as_deref())?;
        out.states.push(state.clone());
        out.observations.push(obs.clone());
        out.empirical_priors.push(prior);
        out.beliefs.push(qs);
        out.q_pi.push(posterior.q_pi);
        out.neg_efe.push(posterior.neg_efe);
        if t + 1 < steps {
            (state, obs) = env.step(&state, &action, uniforms);
        }
        out.actions.push(action);
    }
    Ok(out)
}

/// The first index whose normalised cumulative sum exceeds `u` (NumPy's `Generator.choice`).
fn draw(p: impl Iterator<Item = f64> + Clone, u: f64) -> usize {
    let total: f64 = p.clone().sum();
    let mut cdf = 0.0;
    let mut last = 0;
    for (k, x) in p.enumerate() {
        cdf += x;
        last = k;
        if cdf / total > u {
            return k;
        }
    }
    last
}

impl BatchEnv {
    fn check(&self, agent: &BatchAgent) -> Result<(), BatchError> {
        let spec = agent.spec();
        if self.num_obs != spec.num_obs {
            return Err(bad(
                "env",
                format!("emits outcomes of sizes {:?}; the agent expects {:?}", self.num_obs, spec.num_obs),
            ));
        }
        if self.num_controls != spec.num_controls {
            return Err(bad(
                "env",
                format!("takes controls of sizes {:?}; the agent has {:?}", self.num_controls, spec.num_controls),
            ));
        }
        let nf = self.num_states.len();
        if self.a.len() != self.num_obs.len() || self.a_dependencies.len() != self.num_obs.len() {
            return Err(bad("env A", "needs one tensor and one dependency list per modality"));
        }
        if self.b.len() != nf || self.d.len() != nf || self.b_dependencies.len() != nf {
            return Err(bad("env B, D", "need one tensor and one dependency list per factor"));
        }
        let n = agent.batch_size();
        for (m, a) in self.a.iter().enumerate() {
            a.check(&format!("env A[{m}]"), self.num_obs[m] * self.width(&self.a_dependencies[m])?, n)?;
            check_normalised(&format!("env A[{m}]"), self.num_obs[m], a)?;
        }
        for f in 0..nf {
            let len = self.num_states[f] * self.width(&self.b_dependencies[f])? * self.num_controls[f];
            self.b[f].check(&format!("env B[{f}]"), len, n)?;
            check_normalised(&format!("env B[{f}]"), self.num_states[f], &self.b[f])?;
            self.d[f].check(&format!("env D[{f}]"), self.num_states[f], n)?;
            check_normalised(&format!("env D[{f}]"), self.num_states[f], &self.d[f])?;
        }
        Ok(())
    }

    fn width(&self, deps: &[usize]) -> Result<usize, BatchError> {
        match deps.iter().find(|&&f| f >= self.num_states.len()) {
            Some(f) => {
                Err(bad("env dependencies", format!("name factor {f}; the environment has {}", self.num_states.len())))
            }
            None => Ok(width(&self.num_states, deps)),
        }
    }

    fn joint(&self, state: &[usize], deps: &[usize]) -> usize {
        deps.iter().fold(0, |j, &h| j * self.num_states[h] + state[h])
    }

    fn reset(&self, n: usize, uniforms: &mut dyn FnMut(&mut [f64])) -> (Vec<usize>, Vec<usize>) {
        let nf = self.num_states.len();
        let mut u = vec![0.0; n * nf];
        uniforms(&mut u);
        let mut state = vec![0; n * nf];
        state.par_chunks_mut(nf).with_min_len(CHUNK).enumerate().for_each(|(i, s)| {
            for (f, x) in s.iter_mut().enumerate() {
                *x = draw(self.d[f].get(i).iter().copied(), u[i * nf + f]);
            }
        });
        let obs = self.observe(&state, uniforms);
        (state, obs)
    }

    fn step(
        &self,
        state: &[usize],
        action: &[usize],
        uniforms: &mut dyn FnMut(&mut [f64]),
    ) -> (Vec<usize>, Vec<usize>) {
        let nf = self.num_states.len();
        let mut u = vec![0.0; state.len()];
        uniforms(&mut u);
        let mut next = vec![0; state.len()];
        next.par_chunks_mut(nf).with_min_len(CHUNK).enumerate().for_each(|(i, s)| {
            let (old, a) = (&state[i * nf..(i + 1) * nf], &action[i * nf..(i + 1) * nf]);
            for (f, x) in s.iter_mut().enumerate() {
                let deps = &self.b_dependencies[f];
                let (w, nu, j) = (width(&self.num_states, deps), self.num_controls[f], self.joint(old, deps));
                let b = self.b[f].get(i);
                *x = draw((0..self.num_states[f]).map(|s| b[(s * w + j) * nu + a[f]]), u[i * nf + f]);
            }
        });
        let obs = self.observe(&next, uniforms);
        (next, obs)
    }

    fn observe(&self, state: &[usize], uniforms: &mut dyn FnMut(&mut [f64])) -> Vec<usize> {
        let (nf, nm) = (self.num_states.len(), self.num_obs.len());
        let n = state.len() / nf;
        let mut u = vec![0.0; n * nm];
        uniforms(&mut u);
        let mut obs = vec![0; n * nm];
        obs.par_chunks_mut(nm).with_min_len(CHUNK).enumerate().for_each(|(i, o)| {
            let s = &state[i * nf..(i + 1) * nf];
            for (m, x) in o.iter_mut().enumerate() {
                let deps = &self.a_dependencies[m];
                let (w, j) = (width(&self.num_states, deps), self.joint(s, deps));
                let a = self.a[m].get(i);
                *x = draw((0..self.num_obs[m]).map(|o| a[o * w + j]), u[i * nm + m]);
            }
        });
        obs
    }
}
