//! Dirichlet learning of A and B from histories (pymdp 1.0's `Agent.infer_parameters` for the
//! one-step inference methods): `pA += lr sum_t o_t (x) q(s_t)`, `pB += lr sum_t q(s_t+1) (x)
//! q(s_t) (x) u_t`, then `A, B = E[Dir]`, every agent alone.

use rayon::prelude::*;

use super::infer::{outer, CHUNK};
use super::tables::Tables;
use super::{bad, ranges, width, BatchAgent, BatchError, BatchObs, Batched, Marginals, MINVAL};

/// What `infer_parameters` learns from: per time step, the beliefs and the observations; per
/// transition, the actions (`batch x factors`, a negative entry marking a step with none).
#[derive(Debug, Clone, Copy)]
pub struct LearningData<'a> {
    pub beliefs: &'a [Marginals],
    /// The beliefs B learns from, if not `beliefs` (pymdp's `beliefs_B`).
    pub beliefs_b: Option<&'a [Marginals]>,
    pub observations: &'a [BatchObs],
    pub actions: Option<&'a [Vec<i64>]>,
    pub lr_pa: &'a Batched,
    pub lr_pb: &'a Batched,
    pub learn_a: bool,
    pub learn_b: bool,
}

impl BatchAgent {
    /// The agents after learning: A from every modality with a `pA`, B from every factor when
    /// `learn_b` and at least one transition of the batch has all its actions.
    pub fn infer_parameters(&self, data: &LearningData<'_>) -> Result<BatchAgent, BatchError> {
        self.check_learning(data)?;
        let mut next = self.clone();
        if data.learn_a {
            let pa = self.params.pa.as_ref().ok_or_else(|| bad("pA", "is required to learn A"))?;
            let mut new_pa = pa.clone();
            for (m, pa_m) in pa.iter().enumerate() {
                if let Some(pa_m) = pa_m {
                    let learned = self.learn_a(m, pa_m, data);
                    next.params.a[m] = expected_value(&learned, self.spec.num_obs[m]);
                    new_pa[m] = Some(learned);
                }
            }
            next.params.pa = Some(new_pa);
        }
        let seq = data.beliefs_b.unwrap_or(data.beliefs);
        if data.learn_b && self.can_learn_b(seq, data.actions) {
            let pb = self.params.pb.as_ref().ok_or_else(|| bad("pB", "is required to learn B"))?;
            let actions = data.actions.unwrap_or(&[]);
            let mut new_pb = Vec::with_capacity(pb.len());
            for (f, pb_f) in pb.iter().enumerate() {
                let learned = self.learn_b(f, pb_f, seq, actions, data.lr_pb);
                next.params.b[f] = expected_value(&learned, self.spec.num_states[f]);
                new_pb.push(learned);
            }
            next.params.pb = Some(new_pb);
        }
        next.tables = Tables::new(&next.spec, &next.params);
        Ok(next)
    }

    fn learn_a(&self, m: usize, pa_m: &Batched, data: &LearningData<'_>) -> Batched {
        let (no, deps) = (self.spec.num_obs[m], &self.spec.a_dependencies[m]);
        let w = width(&self.spec.num_states, deps);
        let nm = self.spec.num_obs.len();
        let (ranges, obs_ranges) = (ranges(&self.spec.num_states), ranges(&self.spec.num_obs));
        let mut out = vec![0.0; self.batch * no * w];
        out.par_chunks_mut(no * w).with_min_len(CHUNK).enumerate().for_each_init(
            || (Vec::new(), Vec::new()),
            |(weights, o_vec), (i, dst)| {
                let mut dfda = vec![0.0; no * w];
                for (qs, obs) in data.beliefs.iter().zip(data.observations) {
                    let q = qs.agent(i);
                    outer(deps.iter().map(|&h| &q[ranges[h].clone()]), weights);
                    o_vec.clear();
                    match obs {
                        BatchObs::Indices(o) => {
                            o_vec.resize(no, 0.0);
                            o_vec[o[i * nm + m]] = 1.0;
                        }
                        BatchObs::Distributions(d) => o_vec.extend_from_slice(&d.agent(i)[obs_ranges[m].clone()]),
                    }
                    for (o, &p) in o_vec.iter().enumerate() {
                        for (x, &wj) in dfda[o * w..(o + 1) * w].iter_mut().zip(weights.iter()) {
                            *x += p * wj;
                        }
                    }
                }
                let lr = data.lr_pa.get(i)[0];
                for ((x, &p), &d) in dst.iter_mut().zip(pa_m.get(i)).zip(&dfda) {
                    *x = p + lr * d;
                }
            },
        );
        Batched::per_agent(out, no * w)
    }

    /// pymdp's `can_update_B`: at least two steps, an action row per transition, and one
    /// transition somewhere in the batch with every action given.
    fn can_learn_b(&self, seq: &[Marginals], actions: Option<&[Vec<i64>]>) -> bool {
        let Some(actions) = actions else { return false };
        let t = seq.len();
        t > 1 && actions.len() >= t - 1 && actions[..t - 1].iter().any(|row| self.valid_rows(row).any(|v| v))
    }

    fn valid_rows<'a>(&self, row: &'a [i64]) -> impl Iterator<Item = bool> + 'a {
        row.chunks(self.spec.num_controls.len()).map(|a| a.iter().all(|&x| x >= 0))
    }

    fn learn_b(&self, f: usize, pb_f: &Batched, seq: &[Marginals], actions: &[Vec<i64>], lr: &Batched) -> Batched {
        let (ns, nu, deps) = (self.spec.num_states[f], self.spec.num_controls[f], &self.spec.b_dependencies[f]);
        let w = width(&self.spec.num_states, deps);
        let nf = self.spec.num_controls.len();
        let ranges = ranges(&self.spec.num_states);
        let mut out = vec![0.0; self.batch * ns * w * nu];
        out.par_chunks_mut(ns * w * nu).with_min_len(CHUNK).enumerate().for_each_init(Vec::new, |weights, (i, dst)| {
            let mut dfdb = vec![0.0; ns * w * nu];
            for t in 0..seq.len() - 1 {
                let a = &actions[t][i * nf..(i + 1) * nf];
                if a.iter().any(|&x| x < 0) {
                    continue;
                }
                let (before, after) = (seq[t].agent(i), seq[t + 1].agent(i));
                outer(deps.iter().map(|&h| &before[ranges[h].clone()]), weights);
                let u = a[f] as usize;
                for (s, &q) in after[ranges[f].clone()].iter().enumerate() {
                    for (j, &wj) in weights.iter().enumerate() {
                        dfdb[(s * w + j) * nu + u] += q * wj;
                    }
                }
            }
            let lr = lr.get(i)[0];
            for ((x, &p), &d) in dst.iter_mut().zip(pb_f.get(i)).zip(&dfdb) {
                *x = p + lr * d;
            }
        });
        Batched::per_agent(out, ns * w * nu)
    }

    fn check_learning(&self, data: &LearningData<'_>) -> Result<(), BatchError> {
        if data.beliefs.len() != data.observations.len() {
            return Err(bad(
                "observations",
                format!("have {} steps; beliefs have {}", data.observations.len(), data.beliefs.len()),
            ));
        }
        for (t, q) in data.beliefs.iter().chain(data.beliefs_b.unwrap_or(&[])).enumerate() {
            self.check_beliefs(&format!("beliefs (step {t})"), q)?;
        }
        for (t, o) in data.observations.iter().enumerate() {
            self.check_obs(o).map_err(|e| bad(format!("{} (step {t})", e.what), e.why))?;
        }
        let nu = &self.spec.num_controls;
        for (t, row) in data.actions.unwrap_or(&[]).iter().enumerate() {
            let what = format!("actions (step {t})");
            self.check_rows(
                (&what, "entries", "factors"),
                row.len(),
                |k| row[k] as i128,
                nu,
                |f, i| {
                    (format!("actions (step {t}, agent {i}, factor {f})"), format!("the factor has {} controls", nu[f]))
                },
            )?;
        }
        for (what, lr) in [("lr_pA", data.lr_pa), ("lr_pB", data.lr_pb)] {
            lr.check(what, 1, self.batch)?;
        }
        Ok(())
    }
}

/// pymdp's `dirichlet_expected_value`: `max(p, eps)` normalised over the first axis.
fn expected_value(p: &Batched, rows: usize) -> Batched {
    p.map(|v| {
        let clipped: Vec<f64> = v.iter().map(|&x| x.max(MINVAL)).collect();
        let cols = clipped.len() / rows;
        let sums: Vec<f64> = (0..cols).map(|c| (0..rows).map(|r| clipped[r * cols + c]).sum()).collect();
        clipped.iter().enumerate().map(|(k, &x)| x / sums[k % cols]).collect()
    })
}
