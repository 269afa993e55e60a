//! Learning the model from experience: Dirichlet pseudo-counts over A, B and D (pymdp's `pA`,
//! `pB`, `pD`) and their updates, with pymdp's semantics and arithmetic order:
//!
//! - [`update_likelihood`] (`update_A`): `pA[m] += lr * onehot(o_m) x q[deps of m]` where `A[m] > 0`;
//! - [`update_transitions`] (`update_B`): `pB[f][..., a_f] += lr * q[f] x q_prev[deps of f]` where
//!   `B[f][..., a_f] > 0`;
//! - [`update_initial`] (`update_D`): `pD[f] += lr * q[f]` where `pD[f] > 0`;
//! - [`expected`]: the expected value of a Dirichlet, each column divided by its sum, which
//!   becomes the agent's new A, B or D ([`Model::with_parameters`]).
//!
//! Counts are laid out as the model's tensors (A: `[outcome, deps...]`, B: `[next, deps...,
//! control]`). `modalities` and `factors` restrict learning to some of them (pymdp's
//! `modalities_to_learn`, `factors_to_learn`; `None` is `"all"`).

use crate::beliefs::{
    check_actions, check_beliefs, check_distributions, check_outcomes, joint_weights, Beliefs, InputError, Scratch,
};
use crate::model::{Model, ModelError};
use crate::numeric::is_finite_non_negative;

/// The non-zero entries of `prod_k q[deps[k]][index_k]` over the columns of the dependencies
/// (the engine's joint weights, multiplied left to right as pymdp's `spm_cross`); the entries left
/// out would add `lr * 0` to a count, which changes nothing.
fn joint<'s>(model: &Model, deps: &[usize], q: &Beliefs, scratch: &'s mut Scratch) -> (usize, &'s [(usize, f64)]) {
    let dims = model.dims_of(deps);
    let columns = dims.iter().product();
    // Room for every column at once, rather than grown weight by weight.
    scratch.weights.reserve(columns);
    joint_weights(&dims, deps, &q.factors, scratch);
    (columns, &scratch.weights)
}

/// The joint weights' lists of a learning step, kept per thread so that each keeps its room
/// from one step to the next.
#[derive(Default)]
struct JointLists {
    scratch: Scratch,
    lists: Vec<Vec<(usize, f64)>>,
    used: usize,
}

impl JointLists {
    /// Adds the joint weights of `deps` under `q` as the next list; returns its index.
    fn push(&mut self, model: &Model, deps: &[usize], q: &Beliefs) -> usize {
        joint(model, deps, q, &mut self.scratch);
        if self.used == self.lists.len() {
            self.lists.push(Vec::new());
        }
        // The list takes the weights; the scratch takes the list's old room for the next ones.
        std::mem::swap(&mut self.scratch.weights, &mut self.lists[self.used]);
        self.used += 1;
        self.used - 1
    }

    fn lists(&self) -> &[Vec<(usize, f64)>] {
        &self.lists[..self.used]
    }
}

thread_local! {
    static JOINT_LISTS: std::cell::RefCell<JointLists> = std::cell::RefCell::default();
}

/// Calls `f` with this thread's joint lists, emptied.
fn with_joint_lists<T>(f: impl FnOnce(&mut JointLists) -> T) -> T {
    JOINT_LISTS.with(|lists| {
        let lists = &mut *lists.borrow_mut();
        lists.used = 0;
        f(lists)
    })
}

/// Checks Dirichlet counts: one array per tensor, each of the tensor's size, finite and non-negative.
pub(crate) fn check_counts(what: &str, counts: &[Vec<f64>], sizes: &[usize]) -> Result<(), ModelError> {
    if counts.len() != sizes.len() {
        return Err(ModelError::Invalid {
            what: what.into(),
            why: format!("{} arrays for {} tensors", counts.len(), sizes.len()),
        });
    }
    for (k, (c, &n)) in counts.iter().zip(sizes).enumerate() {
        if c.len() != n {
            return Err(ModelError::Shape {
                tensor: format!("{what}[{k}]"),
                shape: vec![n],
                expected: n,
                got: c.len(),
            });
        }
        if let Some(i) = c.iter().position(|&x| !is_finite_non_negative(x)) {
            return Err(ModelError::Negative { tensor: format!("{what}[{k}]"), index: vec![i], value: c[i] });
        }
    }
    Ok(())
}

/// The indices `which` names (all `n` when `None`), each checked to be one of the `n`.
pub(crate) fn selected(which: Option<&[usize]>, n: usize, what: &str) -> Result<Vec<usize>, ModelError> {
    match which {
        None => Ok((0..n).collect()),
        Some(list) => {
            if let Some(&k) = list.iter().find(|&&k| k >= n) {
                return Err(ModelError::Invalid { what: what.into(), why: format!("index {k}; there are {n}") });
            }
            Ok(list.to_vec())
        }
    }
}

/// Errors of a learning step: the counts or the inputs do not fit the model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LearningError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Input(#[from] InputError),
}

/// pymdp's `update_A` (`update_obs_likelihood_dirichlet_factorized`): the counts after observing
/// `observation` with posterior `q`.
pub fn update_likelihood(
    model: &Model,
    pa: &[Vec<f64>],
    observation: &[usize],
    q: &Beliefs,
    lr: f64,
    modalities: Option<&[usize]>,
) -> Result<Vec<Vec<f64>>, LearningError> {
    updated_likelihood(model, pa, Observed::Outcomes(observation), q, lr, modalities)
}

/// What a likelihood update learns from: one outcome per modality, or a distribution over each
/// modality's outcomes. An outcome is its one-hot distribution: pymdp adds `lr * (1 * w)` at the
/// outcome and `lr * 0` elsewhere, which changes nothing.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Observed<'a> {
    Outcomes(&'a [usize]),
    Distributions(&'a [Vec<f64>]),
}

impl Observed<'_> {
    fn check(self, model: &Model) -> Result<(), InputError> {
        match self {
            Observed::Outcomes(o) => check_outcomes(model, o),
            Observed::Distributions(d) => check_distributions(model, d),
        }
    }

    /// Calls `each(outcome, probability)` for modality `m`'s outcomes of non-zero probability.
    fn each_outcome(self, m: usize, mut each: impl FnMut(usize, f64)) {
        match self {
            Observed::Outcomes(o) => each(o[m], 1.0),
            Observed::Distributions(d) => {
                d[m].iter().enumerate().filter(|(_, &p)| p != 0.0).for_each(|(o, &p)| each(o, p))
            }
        }
    }
}

/// The counts after an update of `pa` (checked against the model) by `observation`.
fn updated_likelihood(
    model: &Model,
    pa: &[Vec<f64>],
    observation: Observed<'_>,
    q: &Beliefs,
    lr: f64,
    modalities: Option<&[usize]>,
) -> Result<Vec<Vec<f64>>, LearningError> {
    let sizes: Vec<usize> = model.modalities.iter().map(|m| m.likelihood.len()).collect();
    check_counts("pA", pa, &sizes)?;
    let mut qa = pa.to_vec();
    add_likelihood_counts(model, &mut qa, observation, q, lr, modalities)?;
    Ok(qa)
}

/// [`update_likelihood`] for a distribution over each modality's outcomes (pymdp's `update_A`
/// with the distributional observation of `infer_states(obs, distr_obs=True)`).
pub fn update_likelihood_distributional(
    model: &Model,
    pa: &[Vec<f64>],
    observation: &[Vec<f64>],
    q: &Beliefs,
    lr: f64,
    modalities: Option<&[usize]>,
) -> Result<Vec<Vec<f64>>, LearningError> {
    updated_likelihood(model, pa, Observed::Distributions(observation), q, lr, modalities)
}

/// [`update_likelihood_distributional`] in place, for counts that fit the model (checked before,
/// or kept by the stateful agent): only the entries the observation changes are touched, and
/// each is checked to stay finite and non-negative; on an error nothing is changed.
pub(crate) fn add_likelihood_counts(
    model: &Model,
    pa: &mut [Vec<f64>],
    observation: Observed<'_>,
    q: &Beliefs,
    lr: f64,
    modalities: Option<&[usize]>,
) -> Result<(), LearningError> {
    check_beliefs(model, q)?;
    observation.check(model)?;
    let which = selected(modalities, model.modalities.len(), "modalities to learn")?;
    with_joint_lists(|lists| {
        let joint_of = LikelihoodIncrements::joints(model, q, &which, lists);
        let mut increments =
            LikelihoodIncrements { model, observation, lr, which: &which, joint_of, joints: lists.lists() };
        Ok(add_checked("pA", pa, &mut increments)?)
    })
}

/// The counts a learning step changes, row by row, each entry once, in the order pymdp adds them.
trait Increments {
    /// Calls `each(tensor, row)` for every row of counts the step changes.
    fn rows(&mut self, each: impl FnMut(usize, Row<'_>));
}

/// One row of a learning step: `lr * (scale * w)` added to the count at `base + c * stride` for
/// each joint weight `(c, w)`, where the model's tensor `mask` is positive there. The row spans
/// `span` columns.
struct Row<'a> {
    base: usize,
    stride: usize,
    span: usize,
    scale: f64,
    lr: f64,
    weights: &'a [(usize, f64)],
    mask: &'a [f64],
}

impl Row<'_> {
    /// Calls `f(index, increment)` for each of the row's entries.
    #[inline]
    fn each(&self, mut f: impl FnMut(usize, f64)) {
        for &(c, w) in self.weights {
            let at = self.base + c * self.stride;
            if self.mask[at] > 0.0 {
                f(at, self.lr * (self.scale * w));
            }
        }
    }

    /// The row's columns, when it is contiguous and has a weight for every column (the
    /// weights' columns rise, so there are `span` of them exactly then).
    fn dense(&self) -> Option<std::ops::Range<usize>> {
        (self.stride == 1 && self.weights.len() == self.span).then(|| self.base..self.base + self.span)
    }

    /// Whether every count of `counts` the row changes stays finite and non-negative.
    fn stays_counts(&self, counts: &[f64]) -> bool {
        let (lr, scale) = (self.lr, self.scale);
        let mut fine = true;
        match self.dense() {
            Some(cols) => {
                for ((&x, &m), &(_, w)) in counts[cols.clone()].iter().zip(&self.mask[cols]).zip(self.weights) {
                    // Both sides evaluated (no branch): a masked entry's sum is not added.
                    fine &= is_finite_non_negative(x + lr * (scale * w)) | (m <= 0.0);
                }
            }
            None => self.each(|at, increment| fine &= is_finite_non_negative(counts[at] + increment)),
        }
        fine
    }

    /// Adds the row's increments to `counts`.
    fn add_to(&self, counts: &mut [f64]) {
        let (lr, scale) = (self.lr, self.scale);
        match self.dense() {
            Some(cols) => {
                for ((x, &m), &(_, w)) in counts[cols.clone()].iter_mut().zip(&self.mask[cols]).zip(self.weights) {
                    *x = if m > 0.0 { *x + lr * (scale * w) } else { *x };
                }
            }
            None => self.each(|at, increment| counts[at] += increment),
        }
    }
}

/// Adds `increments` to `counts` in place, if every count stays finite and non-negative;
/// otherwise changes none and reports the first that would not.
fn add_checked(what: &str, counts: &mut [Vec<f64>], increments: &mut impl Increments) -> Result<(), ModelError> {
    let mut fine = true;
    increments.rows(|k, row| fine &= row.stays_counts(&counts[k]));
    if !fine {
        let mut first = None;
        increments.rows(|k, row| {
            row.each(|at, increment| {
                let value = counts[k][at] + increment;
                if first.is_none() && !is_finite_non_negative(value) {
                    first = Some(ModelError::Negative { tensor: format!("{what}[{k}]"), index: vec![at], value });
                }
            })
        });
        return Err(
            first.unwrap_or_else(|| ModelError::Invalid { what: what.into(), why: "a count is not finite".into() })
        );
    }
    increments.rows(|k, row| row.add_to(&mut counts[k]));
    Ok(())
}

/// `update_A`'s increments: `lr * p(o) * w(column)` where A is positive.
struct LikelihoodIncrements<'a> {
    model: &'a Model,
    observation: Observed<'a>,
    lr: f64,
    which: &'a [usize],
    /// The joint weights of each modality in `which`: an index into `joints`, shared by the
    /// modalities over the same factors.
    joint_of: Vec<usize>,
    joints: &'a [Vec<(usize, f64)>],
}

impl LikelihoodIncrements<'_> {
    /// Each modality's index into the joint weights `lists` are given, one list per set of
    /// factors the modalities in `which` depend on.
    fn joints(model: &Model, q: &Beliefs, which: &[usize], lists: &mut JointLists) -> Vec<usize> {
        let mut deps: Vec<&[usize]> = Vec::new();
        which
            .iter()
            .map(|&m| {
                let factors = &model.modalities[m].factors[..];
                deps.iter().position(|d| *d == factors).unwrap_or_else(|| {
                    deps.push(factors);
                    lists.push(model, factors, q)
                })
            })
            .collect()
    }
}

impl Increments for LikelihoodIncrements<'_> {
    fn rows(&mut self, mut each: impl FnMut(usize, Row<'_>)) {
        for (&m, &k) in self.which.iter().zip(&self.joint_of) {
            let modality = &self.model.modalities[m];
            let columns = modality.likelihood.len() / modality.num_outcomes;
            let (weights, mask, lr) = (&self.joints[k][..], &modality.likelihood[..], self.lr);
            // An outcome of probability 0 adds lr * 0 to its counts, which changes none.
            self.observation.each_outcome(m, |o, p| {
                each(m, Row { base: o * columns, stride: 1, span: columns, scale: p, lr, weights, mask })
            });
        }
    }
}

/// pymdp's `update_B` (`update_state_likelihood_dirichlet_interactions`): the counts after the
/// move from `q_prev` to `q` under `actions`.
pub fn update_transitions(
    model: &Model,
    pb: &[Vec<f64>],
    actions: &[usize],
    q: &Beliefs,
    q_prev: &Beliefs,
    lr: f64,
    factors: Option<&[usize]>,
) -> Result<Vec<Vec<f64>>, LearningError> {
    let sizes: Vec<usize> = model.transitions.iter().map(|t| t.tensor.len()).collect();
    check_counts("pB", pb, &sizes)?;
    let mut qb = pb.to_vec();
    add_transition_counts(model, &mut qb, actions, q, q_prev, lr, factors)?;
    Ok(qb)
}

/// [`update_transitions`] in place, for counts that fit the model (checked before, or kept by the
/// stateful agent): only the entries the move changes are touched, and each is checked to stay
/// finite and non-negative; on an error nothing is changed.
pub(crate) fn add_transition_counts(
    model: &Model,
    pb: &mut [Vec<f64>],
    actions: &[usize],
    q: &Beliefs,
    q_prev: &Beliefs,
    lr: f64,
    factors: Option<&[usize]>,
) -> Result<(), LearningError> {
    check_beliefs(model, q)?;
    check_beliefs(model, q_prev)?;
    check_actions(model, actions)?;
    let which = selected(factors, model.factors.len(), "factors to learn")?;
    with_joint_lists(|lists| {
        for &f in &which {
            lists.push(model, &model.transitions[f].factors, q_prev);
        }
        let mut increments = TransitionIncrements { model, actions, q, lr, which: &which, joints: lists.lists() };
        Ok(add_checked("pB", pb, &mut increments)?)
    })
}

/// `update_B`'s increments for the move from `q_prev` to `q`: `lr * q(next) * w(column)` under
/// the action taken, where B is positive.
struct TransitionIncrements<'a> {
    model: &'a Model,
    actions: &'a [usize],
    q: &'a Beliefs,
    lr: f64,
    which: &'a [usize],
    /// The joint weights of `q_prev` over the factors each factor in `which` depends on.
    joints: &'a [Vec<(usize, f64)>],
}

impl Increments for TransitionIncrements<'_> {
    fn rows(&mut self, mut each: impl FnMut(usize, Row<'_>)) {
        let (model, lr) = (self.model, self.lr);
        for (&f, weights) in self.which.iter().zip(self.joints) {
            let (t, controls, a) = (&model.transitions[f], model.factors[f].num_controls, self.actions[f]);
            let columns = t.tensor.len() / (model.factors[f].num_states * controls);
            for (s, &qs) in self.q.factors[f].iter().enumerate() {
                let base = s * columns * controls + a;
                each(f, Row { base, stride: controls, span: columns, scale: qs, lr, weights, mask: &t.tensor });
            }
        }
    }
}

/// pymdp's `update_D` (`update_state_prior_dirichlet`): the counts after the posterior `q` at the
/// start of the inference window; a state with no prior count is not learned.
pub fn update_initial(
    pd: &[Vec<f64>],
    q: &Beliefs,
    lr: f64,
    factors: Option<&[usize]>,
) -> Result<Vec<Vec<f64>>, LearningError> {
    let sizes: Vec<usize> = q.factors.iter().map(Vec::len).collect();
    check_counts("pD", pd, &sizes)?;
    let mut qd = pd.to_vec();
    for f in selected(factors, pd.len(), "factors to learn")? {
        for (s, &x) in q.factors[f].iter().enumerate() {
            if pd[f][s] > 0.0 {
                qd[f][s] += lr * x;
            }
        }
    }
    Ok(qd)
}

/// The expected value of Dirichlet counts whose first axis has `leading` entries: every column
/// divided by its sum (summed in order, as numpy does along the first axis).
pub fn expected(counts: &[f64], leading: usize) -> Result<Vec<f64>, ModelError> {
    let mut out = vec![0.0; counts.len()];
    expected_into(counts, leading, &mut out, &mut Vec::new())?;
    Ok(out)
}

/// [`expected`] written into `out` (of the counts' size), which is left as it was on an error;
/// `totals` is a buffer for the column sums.
pub(crate) fn expected_into(
    counts: &[f64],
    leading: usize,
    out: &mut [f64],
    totals: &mut Vec<f64>,
) -> Result<(), ModelError> {
    if leading == 0 || !counts.len().is_multiple_of(leading) || out.len() != counts.len() {
        return Err(ModelError::Invalid {
            what: "counts".into(),
            why: format!("{} entries do not make columns of {leading}", counts.len()),
        });
    }
    let columns = counts.len() / leading;
    if columns == 0 {
        return Ok(());
    }
    // Row by row, so that each column's sum runs over its entries in order.
    totals.clear();
    totals.resize(columns, 0.0);
    for row in counts.chunks_exact(columns) {
        for (t, &x) in totals.iter_mut().zip(row) {
            *t += x;
        }
    }
    if let Some(c) = first_empty_column(totals) {
        return Err(no_counts(c));
    }
    for (row, out) in counts.chunks_exact(columns).zip(out.chunks_exact_mut(columns)) {
        for ((o, &x), &t) in out.iter_mut().zip(row).zip(totals.iter()) {
            *o = x / t;
        }
    }
    Ok(())
}

/// The first column whose total is not positive (or NaN), checked without a branch per column
/// (a NaN is not above 0 either); the column is looked for only when there is one.
pub(crate) fn first_empty_column(totals: &[f64]) -> Option<usize> {
    if totals.iter().fold(true, |fine, &t| fine & (t > 0.0)) {
        return None;
    }
    totals.iter().position(|t| t.is_nan() || *t <= 0.0)
}

pub(crate) fn no_counts(column: usize) -> ModelError {
    ModelError::Invalid {
        what: "counts".into(),
        why: format!("column {column} has no counts; its distribution is undefined"),
    }
}

impl Model {
    /// The model with A, B and D replaced by the expected values of the given counts (each
    /// `None` keeps the model's own), as pymdp's agent does after each update.
    pub fn with_parameters(
        &self,
        pa: Option<&[Vec<f64>]>,
        pb: Option<&[Vec<f64>]>,
        pd: Option<&[Vec<f64>]>,
    ) -> Result<Model, ModelError> {
        let mut model = self.clone();
        if let Some(pa) = pa {
            check_counts("pA", pa, &self.modalities.iter().map(|m| m.likelihood.len()).collect::<Vec<_>>())?;
            for (m, counts) in model.modalities.iter_mut().zip(pa) {
                m.likelihood = expected(counts, m.num_outcomes)?;
            }
        }
        if let Some(pb) = pb {
            check_counts("pB", pb, &self.transitions.iter().map(|t| t.tensor.len()).collect::<Vec<_>>())?;
            for (f, counts) in pb.iter().enumerate() {
                model.transitions[f].tensor = expected(counts, self.factors[f].num_states)?;
            }
        }
        if let Some(pd) = pd {
            check_counts("pD", pd, &self.factors.iter().map(|f| f.num_states).collect::<Vec<_>>())?;
            for (f, counts) in pd.iter().enumerate() {
                model.initial[f] = expected(counts, self.factors[f].num_states)?;
            }
        }
        Ok(model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row's entries one by one (`each`), the plain loop its fast paths stand for.
    fn one_by_one(row: &Row<'_>, counts: &[f64]) -> (bool, Vec<f64>) {
        let mut fine = true;
        row.each(|at, increment| fine &= is_finite_non_negative(counts[at] + increment));
        let mut added = counts.to_vec();
        row.each(|at, increment| added[at] += increment);
        (fine, added)
    }

    #[test]
    fn rows_add_as_entry_by_entry_contiguous_or_strided() {
        let mask: Vec<f64> = (0..24).map(|k| if k % 5 == 2 { 0.0 } else { 0.1 + k as f64 / 7.0 }).collect();
        let counts: Vec<f64> = (0..24).map(|k| 0.3 + (k * 7 % 11) as f64 / 3.0).collect();
        let weights: Vec<(usize, f64)> = (0..6).map(|c| (c, 0.05 + c as f64 / 9.0)).collect();
        for (base, stride, lr) in [(0, 1, 1.0), (7, 1, 0.5), (1, 4, 1.0), (3, 3, 2.0), (2, 4, -0.9), (0, 4, -40.0)] {
            let row = Row { base, stride, span: 6, scale: 0.7, lr, weights: &weights, mask: &mask };
            let (fine, added) = one_by_one(&row, &counts);
            assert_eq!(row.stays_counts(&counts), fine, "base {base}, stride {stride}, lr {lr}");
            let mut fast = counts.clone();
            row.add_to(&mut fast);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fast), bits(&added), "base {base}, stride {stride}, lr {lr}");
        }
    }

    #[test]
    fn outer_products_are_in_c_order() {
        let q = vec![vec![0.25, 0.75], vec![0.5, 0.3, 0.2]];
        let mut scratch = Scratch::default();
        joint_weights(&[2, 3], &[0, 1], &q, &mut scratch);
        let want: Vec<(usize, f64)> =
            [0.25, 0.75].iter().flat_map(|a| [0.5, 0.3, 0.2].map(|b| a * b)).enumerate().collect();
        assert_eq!(scratch.weights, want);
        joint_weights(&[3, 2], &[1, 0], &q, &mut scratch);
        assert_eq!(scratch.weights[1], (1, 0.5 * 0.75));
        joint_weights(&[3], &[1], &q, &mut scratch);
        assert_eq!(scratch.weights, vec![(0, 0.5), (1, 0.3), (2, 0.2)]);
    }

    #[test]
    fn counts_added_in_place_are_checked_before_any_is_written() {
        // One factor of two states and two controls.
        let b = vec![1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0];
        // [next, prev, control]: control 0 moves to state 0, control 1 to state 1.
        let model = crate::model::ModelBuilder::new()
            .factor("x", 2, 2)
            .likelihood("o", 2, &["x"], vec![1.0, 0.0, 0.0, 1.0])
            .transition("x", &["x"], b)
            .build()
            .unwrap();
        let (q, q_prev) = (Beliefs::new(vec![vec![0.9, 0.1]]), Beliefs::new(vec![vec![0.5, 0.5]]));
        let pb = vec![vec![1.0; 8]];
        let added = update_transitions(&model, &pb, &[1], &q, &q_prev, 1.0, None).unwrap();
        // Only where B is positive under control 1, [next, prev, control] = (1, 0, 1) and
        // (1, 1, 1): lr * q[1] * q_prev[prev] = 0.1 * 0.5 each.
        assert_eq!(added[0], [1.0, 1.0, 1.0, 1.0, 1.0, 1.05, 1.0, 1.05]);
        let mut in_place = pb.clone();
        add_transition_counts(&model, &mut in_place, &[1], &q, &q_prev, 1.0, None).unwrap();
        assert_eq!(in_place, added);
        // A rate that would make a count negative is refused and changes nothing.
        let mut kept = pb.clone();
        let err = add_transition_counts(&model, &mut kept, &[1], &q, &q_prev, -30.0, None).unwrap_err();
        assert!(err.to_string().contains("pB[0]"), "{err}");
        assert_eq!(kept, pb);
    }

    /// One factor of two states, one modality of two outcomes with likelihood `a`.
    fn two_by_two(a: Vec<f64>) -> Model {
        crate::model::ModelBuilder::new()
            .factor("x", 2, 1)
            .likelihood("o", 2, &["x"], a)
            .transition("x", &["x"], vec![1.0, 0.0, 0.0, 1.0])
            .build()
            .unwrap()
    }

    #[test]
    fn a_count_that_would_turn_negative_changes_none() {
        let model = two_by_two(vec![0.5, 0.5, 0.5, 0.5]);
        let q = Beliefs::new(vec![vec![0.5, 0.5]]);
        // Outcome 1 observed: its row [at 2, at 3] gains lr * q = -0.5 each; 10 stays positive, 0.1 not.
        let pa = vec![vec![1.0, 1.0, 10.0, 0.1]];
        let mut kept = pa.clone();
        let err = add_likelihood_counts(&model, &mut kept, Observed::Outcomes(&[1]), &q, -1.0, None).unwrap_err();
        assert_eq!(
            err,
            LearningError::Model(ModelError::Negative { tensor: "pA[0]".into(), index: vec![3], value: 0.1 - 0.5 })
        );
        assert_eq!(kept, pa);
        add_likelihood_counts(&model, &mut kept, Observed::Outcomes(&[1]), &q, 0.5, None).unwrap();
        assert_eq!(kept, [[1.0, 1.0, 10.25, 0.35]]);
        // Where A is 0 nothing is learned (pymdp's `dfda * (A > 0)`), in a row weighing every
        // column and in one that does not.
        let masked = two_by_two(vec![1.0, 0.5, 0.0, 0.5]);
        for (q, expected) in [([0.5, 0.5], [1.0, 1.0, 1.0, 1.25]), ([0.0, 1.0], [1.0, 1.0, 1.0, 1.5])] {
            let mut pa = vec![vec![1.0; 4]];
            add_likelihood_counts(
                &masked,
                &mut pa,
                Observed::Distributions(&[vec![0.0, 1.0]]),
                &Beliefs::new(vec![q.to_vec()]),
                0.5,
                None,
            )
            .unwrap();
            assert_eq!(pa, [expected], "q = {q:?}");
        }
    }

    #[test]
    fn expected_values_divide_each_column_by_its_sum() {
        assert_eq!(expected(&[1.0, 3.0, 3.0, 1.0], 2).unwrap(), vec![0.25, 0.75, 0.75, 0.25]);
        assert!(expected(&[0.0, 1.0, 0.0, 1.0], 2).is_err());
    }
}
