//! State inference (pymdp's `fpi`) and the empirical prior, agent by agent across cores.

use std::ops::Range;

use rayon::prelude::*;

use super::{bad, width, BatchAgent, BatchError, BatchObs, Marginals, MINVAL};
use crate::numeric::softmax;

/// Agents per parallel task: enough to outweigh the scheduling, few enough to balance two cores.
pub(crate) const CHUNK: usize = 16;

/// Per-thread buffers, reused agent after agent.
#[derive(Default)]
pub(crate) struct Scratch {
    pub pre: Vec<f64>,
    pub spare: Vec<(usize, f64)>,
    pub nonzero: Vec<(usize, f64)>,
    pub ll: Vec<f64>,
    pub log_prior: Vec<f64>,
    pub log_q: Vec<f64>,
    pub q: Vec<f64>,
    pub ql: Vec<f64>,
    pub acc: Vec<f64>,
    pub cur: Vec<f64>,
    pub next: Vec<f64>,
}

/// The outer product of `vectors` (the first slowest), C order, into `out`, built in place from
/// the last vector back (nothing allocated once `out` has grown).
pub(crate) fn outer<'a>(vectors: impl DoubleEndedIterator<Item = &'a [f64]> + Clone, out: &mut Vec<f64>) {
    let len: usize = vectors.clone().map(<[f64]>::len).product();
    out.clear();
    out.resize(len, 0.0);
    if len == 0 {
        return;
    }
    out[0] = 1.0;
    let mut filled = 1;
    for v in vectors.rev() {
        // out[k * filled + r] for k over v: v[k] times the product so far.
        for k in (0..v.len()).rev() {
            for r in (0..filled).rev() {
                out[k * filled + r] = v[k] * out[r];
            }
        }
        filled *= v.len();
    }
}

/// The non-zero entries of the outer product of `vectors` with their C-order positions, built
/// from the non-zero entries alone (a one-hot factor costs nothing); `spare` is a buffer.
pub(crate) fn outer_nonzero<'a>(
    vectors: impl Iterator<Item = &'a [f64]>,
    spare: &mut Vec<(usize, f64)>,
    out: &mut Vec<(usize, f64)>,
) {
    out.clear();
    out.push((0, 1.0));
    for v in vectors {
        // The vector's own non-zero entries first: one test per entry, not per product.
        let start = out.len();
        out.extend(v.iter().enumerate().filter(|(_, &x)| x != 0.0).map(|(k, &x)| (k, x)));
        spare.clear();
        for &(j, w) in &out[..start] {
            spare.extend(out[start..].iter().map(|&(k, x)| (j * v.len() + k, w * x)));
        }
        std::mem::swap(out, spare);
    }
}

/// The observation of one agent.
#[derive(Clone, Copy)]
pub(crate) enum ObsView<'a> {
    Indices(&'a [usize]),
    Distributions(&'a [f64], &'a [Range<usize>]),
}

impl BatchAgent {
    /// pymdp's `infer_states(observations, empirical_prior)` for the `fpi` method: the posterior
    /// marginals of every agent.
    pub fn infer_states(&self, obs: &BatchObs, prior: &Marginals) -> Result<Marginals, BatchError> {
        self.check_beliefs("empirical_prior", prior)?;
        self.check_obs(obs)?;
        let mut out = Marginals::zeros(&self.spec.num_states, self.batch);
        let ranges = out.ranges();
        let obs_ranges = match obs {
            BatchObs::Distributions(d) => d.ranges(),
            BatchObs::Indices(_) => vec![],
        };
        let stride = out.stride;
        let m = self.spec.num_obs.len();
        out.data.par_chunks_mut(stride).with_min_len(CHUNK).enumerate().for_each_init(Scratch::default, |s, (i, q)| {
            let view = match obs {
                BatchObs::Indices(o) => ObsView::Indices(&o[i * m..(i + 1) * m]),
                BatchObs::Distributions(d) => ObsView::Distributions(d.agent(i), &obs_ranges),
            };
            self.infer_one(i, view, prior.agent(i), &ranges, q, s);
        });
        Ok(out)
    }

    pub(crate) fn infer_one(
        &self,
        i: usize,
        obs: ObsView<'_>,
        prior: &[f64],
        ranges: &[Range<usize>],
        out: &mut [f64],
        s: &mut Scratch,
    ) {
        self.group_log_likelihoods(i, obs, &mut s.ll);
        s.log_prior.clear();
        s.log_prior.extend(prior.iter().map(|&x| x.max(MINVAL).ln()));
        if ranges.len() == 1 {
            // pymdp's exact one-pass update for a single factor: every modality depends on it.
            out.copy_from_slice(&s.log_prior);
            let w = out.len();
            for g in 0..self.tables.groups.len() {
                for (x, l) in out.iter_mut().zip(&s.ll[g * w..(g + 1) * w]) {
                    *x += l;
                }
            }
            softmax(out);
            return;
        }
        s.log_q.clear();
        s.log_q.resize(out.len(), 0.0);
        for _ in 0..self.spec.num_iter {
            s.q.clone_from(&s.log_q);
            for r in ranges {
                softmax(&mut s.q[r.clone()]);
            }
            s.ql.clear();
            s.ql.resize(out.len(), 0.0);
            self.add_marginal_log_likelihoods(ranges, s);
            let mut changed = false;
            for ((lq, ql), lp) in s.log_q.iter_mut().zip(&s.ql).zip(&s.log_prior) {
                let x = ql + lp;
                changed |= x.to_bits() != lq.to_bits();
                *lq = x;
            }
            if !changed {
                // A fixed point to the bit: every further sweep would give it again.
                break;
            }
        }
        out.copy_from_slice(&s.log_q);
        for r in ranges {
            softmax(&mut out[r.clone()]);
        }
    }

    /// For each group of modalities, the sum of their `ln A[o]` over the group's joint states,
    /// the groups one after another.
    fn group_log_likelihoods(&self, i: usize, obs: ObsView<'_>, ll: &mut Vec<f64>) {
        ll.clear();
        for g in &self.tables.groups {
            let w = width(&self.spec.num_states, &g.deps);
            let start = ll.len();
            ll.resize(start + w, 0.0);
            let dst = &mut ll[start..];
            for &m in &g.modalities {
                let ln_a = self.tables.ln_a[m].get(i);
                match obs {
                    ObsView::Indices(o) => {
                        for (x, l) in dst.iter_mut().zip(&ln_a[o[m] * w..(o[m] + 1) * w]) {
                            *x += l;
                        }
                    }
                    ObsView::Distributions(d, r) => {
                        for (k, &p) in d[r[m].clone()].iter().enumerate() {
                            if p != 0.0 {
                                for (x, l) in dst.iter_mut().zip(&ln_a[k * w..(k + 1) * w]) {
                                    *x += p * l;
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    /// Adds to `s.ql` each group's log-likelihood marginalised, for each of its factors, over the
    /// others' current beliefs `s.q` (pymdp's `all_marginal_log_likelihood`): from the last
    /// factor back, its marginal weighs the rows of the tensor by the factors before it, then the
    /// tensor is contracted over it.
    fn add_marginal_log_likelihoods(&self, ranges: &[Range<usize>], s: &mut Scratch) {
        let ns = &self.spec.num_states;
        let mut start = 0;
        for g in &self.tables.groups {
            let (w, k) = (width(ns, &g.deps), g.deps.len());
            for a in (0..k).rev() {
                let src: &[f64] = if a + 1 == k { &s.ll[start..start + w] } else { &s.cur };
                let (f, d) = (g.deps[a], ns[g.deps[a]]);
                let dst = &mut s.ql[ranges[f].clone()];
                if a == 0 {
                    dst.iter_mut().zip(src).for_each(|(x, &c)| *x += c);
                    break;
                }
                outer(g.deps[..a].iter().map(|&h| &s.q[ranges[h].clone()]), &mut s.pre);
                let q = &s.q[ranges[f].clone()];
                for (row, &wp) in src.chunks_exact(d).zip(&s.pre) {
                    dst.iter_mut().zip(row).for_each(|(x, &c)| *x += wp * c);
                }
                s.next.clear();
                s.next.extend(src.chunks_exact(d).map(|row| row.iter().zip(q).map(|(c, p)| c * p).sum::<f64>()));
                std::mem::swap(&mut s.cur, &mut s.next);
            }
            start += w;
        }
    }

    /// pymdp's `update_empirical_prior(action, qs)`: each agent's beliefs propagated through B
    /// under its action (`batch x factors`).
    pub fn update_empirical_prior(&self, actions: &[usize], qs: &Marginals) -> Result<Marginals, BatchError> {
        self.check_beliefs("qs", qs)?;
        self.check_actions(actions)?;
        let mut out = Marginals::zeros(&self.spec.num_states, self.batch);
        let ranges = out.ranges();
        let (stride, nf) = (out.stride, self.spec.num_states.len());
        out.data.par_chunks_mut(stride).with_min_len(CHUNK).enumerate().for_each_init(
            Scratch::default,
            |s, (i, next)| {
                self.propagate(i, qs.agent(i), &ranges, &actions[i * nf..(i + 1) * nf], next, s);
            },
        );
        Ok(out)
    }

    /// `next_f = sum_j B_f[:, j, u_f] prod q(deps_f)_j` for every factor.
    pub(crate) fn propagate(
        &self,
        i: usize,
        q: &[f64],
        ranges: &[Range<usize>],
        actions: &[usize],
        next: &mut [f64],
        s: &mut Scratch,
    ) {
        for (f, deps) in self.spec.b_dependencies.iter().enumerate() {
            let ns = self.spec.num_states[f];
            let w = width(&self.spec.num_states, deps);
            outer_nonzero(deps.iter().map(|&h| &q[ranges[h].clone()]), &mut s.spare, &mut s.nonzero);
            let rows = &self.tables.b_rows[f].get(i)[actions[f] * w * ns..(actions[f] + 1) * w * ns];
            let dst = &mut next[ranges[f].clone()];
            dst.fill(0.0);
            for &(j, wj) in &s.nonzero {
                for (x, b) in dst.iter_mut().zip(&rows[j * ns..(j + 1) * ns]) {
                    *x += wj * b;
                }
            }
        }
    }

    pub(crate) fn check_beliefs(&self, what: &str, m: &Marginals) -> Result<(), BatchError> {
        if m.sizes != self.spec.num_states {
            return Err(bad(
                what,
                format!("has factors of sizes {:?}; the model's are {:?}", m.sizes, self.spec.num_states),
            ));
        }
        if m.batch() != self.batch {
            return Err(bad(what, format!("holds {} agents; the batch has {}", m.batch(), self.batch)));
        }
        if let Some(x) = m.data.iter().find(|x| !x.is_finite() || **x < 0.0) {
            return Err(bad(what, format!("holds {x}; beliefs must be finite and non-negative")));
        }
        Ok(())
    }

    pub(crate) fn check_obs(&self, obs: &BatchObs) -> Result<(), BatchError> {
        let no = &self.spec.num_obs;
        match obs {
            BatchObs::Indices(o) => self.check_rows(
                ("observations", "indices", "modalities"),
                o.len(),
                |k| o[k] as i128,
                no,
                |m, i| (format!("observations[{m}] (agent {i})"), format!("modality {m} has {} outcomes", no[m])),
            ),
            BatchObs::Distributions(d) => {
                if d.sizes != *no || d.batch() != self.batch {
                    return Err(bad(
                        "observations",
                        format!("are {} agents of sizes {:?}; expected {} of {:?}", d.batch(), d.sizes, self.batch, no),
                    ));
                }
                if let Some(x) = d.data.iter().find(|x| !x.is_finite() || **x < 0.0) {
                    return Err(bad(
                        "observations",
                        format!("hold {x}; distributions must be finite and non-negative"),
                    ));
                }
                Ok(())
            }
        }
    }

    pub(crate) fn check_actions(&self, actions: &[usize]) -> Result<(), BatchError> {
        let nu = &self.spec.num_controls;
        self.check_rows(
            ("action", "entries", "factors"),
            actions.len(),
            |k| actions[k] as i128,
            nu,
            |f, i| (format!("action[{f}] (agent {i})"), format!("factor {f} has {} controls", nu[f])),
        )
    }

    /// A table of indices, one row per agent of `limits.len()` columns, each entry below its
    /// column's limit (a negative one, where it means "none", passes). `whole` is (what the table
    /// is, what its entries are, what its columns are); `bad_entry(column, agent)` names an entry
    /// and says what its limit is.
    pub(crate) fn check_rows(
        &self,
        whole: (&str, &str, &str),
        len: usize,
        value: impl Fn(usize) -> i128,
        limits: &[usize],
        bad_entry: impl Fn(usize, usize) -> (String, String),
    ) -> Result<(), BatchError> {
        let (what, entries, columns) = whole;
        let need = self.batch * limits.len();
        if len != need {
            let why = format!("has {len} {entries}; {} agents of {} {columns} need {need}", self.batch, limits.len());
            return Err(bad(what, why));
        }
        match (0..len).find(|&k| value(k) >= limits[k % limits.len()] as i128) {
            Some(k) => {
                let (name, limit) = bad_entry(k % limits.len(), k / limits.len());
                Err(bad(name, format!("is {}; {limit}", value(k))))
            }
            None => Ok(()),
        }
    }
}
