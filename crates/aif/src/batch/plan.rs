//! Policy inference (pymdp 1.0's `update_posterior_policies_inductive` without its inductive and
//! parameter terms) and action selection, agent by agent across cores.

use std::ops::Range;

use rayon::prelude::*;

use super::infer::{outer_nonzero, Scratch, CHUNK};
use super::tables::entropy;
use super::{bad, BatchAgent, BatchError, Marginals, Sampling, Selection, MINVAL};
use crate::numeric::{first_max, softmax};

/// Every agent's posterior over policies and the policies' negative expected free energies,
/// `batch x policies` each.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyPosterior {
    pub q_pi: Vec<f64>,
    pub neg_efe: Vec<f64>,
}

impl BatchAgent {
    /// pymdp's `infer_policies(qs)`: `q_pi = softmax(gamma G + ln E)` with `G` the negative
    /// expected free energy of each policy from the beliefs `qs`.
    pub fn infer_policies(&self, qs: &Marginals) -> Result<PolicyPosterior, BatchError> {
        self.check_beliefs("qs", qs)?;
        let np = self.spec.policies.len();
        let ranges = qs.ranges();
        let mut q_pi = vec![0.0; self.batch * np];
        let mut neg_efe = vec![0.0; self.batch * np];
        q_pi.par_chunks_mut(np).zip(neg_efe.par_chunks_mut(np)).with_min_len(CHUNK).enumerate().for_each_init(
            Scratch::default,
            |s, (i, (q, g))| {
                for (p, gp) in g.iter_mut().enumerate() {
                    *gp = self.neg_efe(i, p, qs.agent(i), &ranges, s);
                }
                let (gamma, ln_e) = (self.params.gamma.get(i)[0], self.tables.ln_e.get(i));
                for ((x, &gp), &le) in q.iter_mut().zip(g.iter()).zip(ln_e) {
                    *x = gamma * gp + le;
                }
                softmax(q);
            },
        );
        Ok(PolicyPosterior { q_pi, neg_efe })
    }

    /// One policy's negative expected free energy for agent `i`.
    fn neg_efe(&self, i: usize, policy: usize, qs: &[f64], ranges: &[Range<usize>], s: &mut Scratch) -> f64 {
        let mut total = 0.0;
        s.cur.clear();
        s.cur.extend_from_slice(qs);
        s.next.resize(qs.len(), 0.0);
        for (t, actions) in self.spec.policies[policy].steps.iter().enumerate() {
            let mut next = std::mem::take(&mut s.next);
            let cur = std::mem::take(&mut s.cur);
            self.propagate(i, &cur, ranges, actions, &mut next, s);
            total += self.step_value(i, t, &next, ranges, s);
            s.cur = next;
            s.next = cur;
        }
        total
    }

    /// The state information gain plus the expected utility of predicted states `qs` at policy
    /// step `t`.
    fn step_value(&self, i: usize, t: usize, qs: &[f64], ranges: &[Range<usize>], s: &mut Scratch) -> f64 {
        let (mut info_gain, mut utility) = (0.0, 0.0);
        for g in &self.tables.groups {
            outer_nonzero(g.deps.iter().map(|&h| &qs[ranges[h].clone()]), &mut s.spare, &mut s.nonzero);
            let columns = g.columns.get(i);
            s.acc.clear();
            s.acc.resize(g.row, 0.0);
            for &(j, wj) in &s.nonzero {
                for (x, a) in s.acc.iter_mut().zip(&columns[j * g.row..(j + 1) * g.row]) {
                    *x += wj * a;
                }
            }
            for (&m, &o) in g.modalities.iter().zip(&g.offsets) {
                let qo = &s.acc[o..o + self.spec.num_obs[m]];
                if self.spec.use_states_info_gain {
                    info_gain += entropy(qo);
                }
                if self.spec.use_utility {
                    let c = self.params.c[m].get(i);
                    let row = if c.len() == qo.len() { c } else { &c[t * qo.len()..(t + 1) * qo.len()] };
                    utility += qo.iter().zip(row).map(|(a, b)| a * b).sum::<f64>();
                }
            }
            if self.spec.use_states_info_gain {
                info_gain -= s.acc[g.row - 1];
            }
        }
        info_gain + utility
    }

    /// pymdp's `sample_action(q_pi)`: the first-step action of every factor for every agent
    /// (`batch x factors`). Stochastic selection takes [`BatchAgent::uniforms_per_agent`] uniforms
    /// in [0, 1) per agent, agent-major, and draws as NumPy's `Generator.choice(p=...)` does.
    pub fn sample_action(&self, q_pi: &[f64], uniforms: Option<&[f64]>) -> Result<Vec<usize>, BatchError> {
        let (np, nf) = (self.spec.policies.len(), self.spec.num_controls.len());
        if q_pi.len() != self.batch * np {
            return Err(bad(
                "q_pi",
                format!("has {} values; {} agents of {np} policies need {}", q_pi.len(), self.batch, self.batch * np),
            ));
        }
        if let Some(x) = q_pi.iter().find(|x| !x.is_finite() || **x < 0.0) {
            return Err(bad("q_pi", format!("holds {x}; probabilities must be finite and non-negative")));
        }
        let k = self.uniforms_per_agent();
        let uniforms = match (self.spec.selection, uniforms) {
            (Selection::Deterministic, _) => None,
            (Selection::Stochastic, None) => {
                return Err(bad("rng", "stochastic action selection needs a random generator or seed"))
            }
            (Selection::Stochastic, Some(u)) if u.len() != self.batch * k => {
                return Err(bad("uniforms", format!("has {} values; {} agents need {k} each", u.len(), self.batch)))
            }
            (Selection::Stochastic, Some(u)) => Some(u),
        };
        let mut actions = vec![0; self.batch * nf];
        actions.par_chunks_mut(nf).with_min_len(CHUNK).enumerate().for_each(|(i, a)| {
            let u = uniforms.map(|u| &u[i * k..(i + 1) * k]);
            self.select(i, &q_pi[i * np..(i + 1) * np], u, a);
        });
        Ok(actions)
    }

    fn select(&self, i: usize, q_pi: &[f64], uniforms: Option<&[f64]>, out: &mut [usize]) {
        let alpha = self.params.alpha.get(i)[0];
        match self.spec.sampling {
            Sampling::Full => {
                let k = choose(q_pi, alpha, uniforms.map(|u| u[0]));
                out.copy_from_slice(&self.spec.policies[k].steps[0]);
            }
            Sampling::Marginal => {
                for (f, a) in out.iter_mut().enumerate() {
                    let mut marginal = vec![0.0; self.spec.num_controls[f]];
                    for (p, &q) in self.spec.policies.iter().zip(q_pi) {
                        marginal[p.steps[0][f]] += q;
                    }
                    *a = choose(&marginal, alpha, uniforms.map(|u| u[f]));
                }
            }
        }
    }
}

/// The first largest `p`, or a draw from `softmax(alpha ln max(p, eps))` by the uniform `u`: the
/// first index whose normalised cumulative sum exceeds `u` (NumPy's `searchsorted(cdf, u, 'right')`).
fn choose(p: &[f64], alpha: f64, u: Option<f64>) -> usize {
    let Some(u) = u else { return first_max(p) };
    let mut w: Vec<f64> = p.iter().map(|&x| alpha * x.max(MINVAL).ln()).collect();
    softmax(&mut w);
    let mut cdf = 0.0;
    for x in w.iter_mut() {
        cdf += *x;
        *x = cdf;
    }
    let total = cdf;
    w.iter().position(|&c| c / total > u).unwrap_or(w.len() - 1)
}
