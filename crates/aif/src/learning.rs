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

/// The non-zero entries of `prod_k q[deps[k]][index_k]` over the columns of the dependencies
/// (the engine's joint weights, multiplied left to right as pymdp's `spm_cross`); the entries left
/// out would add `lr * 0` to a count, which changes nothing.
fn joint<'s>(model: &Model, deps: &[usize], q: &Beliefs, scratch: &'s mut Scratch) -> (usize, &'s [(usize, f64)]) {
    let dims: Vec<usize> = deps.iter().map(|&f| model.factors[f].num_states).collect();
    joint_weights(&dims, deps, &q.factors, scratch);
    (dims.iter().product(), &scratch.weights)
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
        if let Some(i) = c.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(ModelError::Negative { tensor: format!("{what}[{k}]"), index: vec![i], value: c[i] });
        }
    }
    Ok(())
}

fn selected(which: Option<&[usize]>, n: usize, what: &str) -> Result<Vec<usize>, ModelError> {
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
    check_outcomes(model, observation)?;
    // A one-hot distribution: pymdp adds lr * (1 * w) at the outcome and lr * 0 elsewhere.
    let onehot: Vec<Vec<f64>> = observation
        .iter()
        .zip(&model.modalities)
        .map(|(&o, m)| (0..m.num_outcomes).map(|k| if k == o { 1.0 } else { 0.0 }).collect())
        .collect();
    update_likelihood_distributional(model, pa, &onehot, q, lr, modalities)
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
    let sizes: Vec<usize> = model.modalities.iter().map(|m| m.likelihood.len()).collect();
    check_counts("pA", pa, &sizes)?;
    check_beliefs(model, q)?;
    check_distributions(model, observation)?;
    let mut qa = pa.to_vec();
    let mut scratch = Scratch::default();
    for m in selected(modalities, model.modalities.len(), "modalities to learn")? {
        let modality = &model.modalities[m];
        let (columns, w) = joint(model, &modality.factors, q, &mut scratch);
        for (o, &p) in observation[m].iter().enumerate() {
            let base = o * columns;
            for &(c, wc) in w {
                if modality.likelihood[base + c] > 0.0 {
                    qa[m][base + c] += lr * (p * wc);
                }
            }
        }
    }
    Ok(qa)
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
    let mut scratch = Scratch::default();
    // (factor, index, new count) of every entry the move changes, each once; written only once
    // every one is checked.
    let mut changed = Vec::new();
    for f in selected(factors, model.factors.len(), "factors to learn")? {
        let (t, factor) = (&model.transitions[f], &model.factors[f]);
        let a = actions[f];
        let (columns, prev) = joint(model, &t.factors, q_prev, &mut scratch);
        let controls = factor.num_controls;
        changed.reserve(factor.num_states * prev.len());
        for (s, &qs) in q.factors[f].iter().enumerate() {
            for &(c, w) in prev {
                let at = (s * columns + c) * controls + a;
                if t.tensor[at] > 0.0 {
                    let value = pb[f][at] + lr * (qs * w);
                    if !(value.is_finite() && value >= 0.0) {
                        return Err(ModelError::Negative { tensor: format!("pB[{f}]"), index: vec![at], value }.into());
                    }
                    changed.push((f, at, value));
                }
            }
        }
    }
    for (f, at, value) in changed {
        pb[f][at] = value;
    }
    Ok(())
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
    if leading == 0 || !counts.len().is_multiple_of(leading) {
        return Err(ModelError::Invalid {
            what: "counts".into(),
            why: format!("{} entries do not make columns of {leading}", counts.len()),
        });
    }
    let columns = counts.len() / leading;
    let mut out = counts.to_vec();
    for c in 0..columns {
        let total = column_total(counts, leading, c, |o| o * columns + c)?;
        for o in 0..leading {
            out[o * columns + c] = counts[o * columns + c] / total;
        }
    }
    Ok(out)
}

/// The sum of column `column` of counts (its entries `at(0..leading)`, added in that order), the
/// divisor of its expected value: an error where it is not positive.
pub(crate) fn column_total(
    counts: &[f64],
    leading: usize,
    column: usize,
    at: impl Fn(usize) -> usize,
) -> Result<f64, ModelError> {
    let mut total = 0.0;
    for o in 0..leading {
        total += counts[at(o)];
    }
    if total.is_nan() || total <= 0.0 {
        return Err(ModelError::Invalid {
            what: "counts".into(),
            why: format!("column {column} has no counts; its distribution is undefined"),
        });
    }
    Ok(total)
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

    #[test]
    fn expected_values_divide_each_column_by_its_sum() {
        assert_eq!(expected(&[1.0, 3.0, 3.0, 1.0], 2).unwrap(), vec![0.25, 0.75, 0.75, 0.25]);
        assert!(expected(&[0.0, 1.0, 0.0, 1.0], 2).is_err());
    }
}
