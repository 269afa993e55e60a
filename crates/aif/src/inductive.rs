//! Inductive inference (pymdp's `H`, `ii_depth`, `ii_threshold`; `control.backwards_induction`
//! and `calc_inductive_cost`): from goal states `H`, backwards induction marks, for every depth
//! `d`, the states from which the goal can be reached in `d` steps by some action whose
//! transition probability exceeds the threshold. A policy is charged `ln(1e-3)` for the expected
//! probability of states off the paths that lead, one step sooner, to the goal.

use crate::beliefs::Beliefs;
use crate::model::{Model, ModelError};
use crate::numeric::first_max;

/// pymdp's `epsilon` of `calc_inductive_cost`.
const EPSILON: f64 = 1e-3;

/// The goal states and the search limits (pymdp's defaults: depth 10, threshold 1/16).
#[derive(Debug, Clone, PartialEq)]
pub struct InductiveOptions {
    /// H: for every factor, 1 at its goal states and 0 elsewhere.
    pub h: Vec<Vec<f64>>,
    pub depth: usize,
    pub threshold: f64,
}

impl InductiveOptions {
    pub fn new(h: Vec<Vec<f64>>) -> Self {
        Self { h, depth: 10, threshold: 1.0 / 16.0 }
    }
}

/// pymdp's `I`: for every factor, `depth` rows over its states, 1 where the goal is reachable
/// within that many steps.
#[derive(Debug, Clone, PartialEq)]
pub struct Inductive {
    /// `reach[f][d][s]`.
    pub reach: Vec<Vec<Vec<f64>>>,
}

impl Inductive {
    /// Backwards induction from `options.h` over the model's transitions. Every factor's B must
    /// depend on that factor alone (pymdp refuses interactions here too).
    pub fn new(model: &Model, options: &InductiveOptions) -> Result<Self, ModelError> {
        let invalid = |why: String| ModelError::Invalid { what: "H".into(), why };
        if options.h.len() != model.factors.len() {
            return Err(invalid(format!(
                "needs one vector per factor ({}), got {}",
                model.factors.len(),
                options.h.len()
            )));
        }
        if options.depth == 0 {
            return Err(invalid("ii_depth must be at least 1".into()));
        }
        if !options.threshold.is_finite() {
            return Err(invalid(format!("ii_threshold must be finite, got {}", options.threshold)));
        }
        let mut reach = Vec::with_capacity(model.factors.len());
        for (f, (h, factor)) in options.h.iter().zip(&model.factors).enumerate() {
            let n = factor.num_states;
            if h.len() != n || h.iter().any(|x| !x.is_finite()) {
                return Err(invalid(format!("H[{f}] needs {n} finite entries (one per state of {:?})", factor.name)));
            }
            let t = &model.transitions[f];
            if t.factors != [f] {
                return Err(invalid(format!(
                    "the transition of factor {:?} depends on other factors; backwards induction needs B[f] over f alone",
                    factor.name
                )));
            }
            let controls = factor.num_controls;
            // b[next][state] = 1 if some action moves state to next with probability > threshold.
            let b: Vec<Vec<bool>> = (0..n)
                .map(|next| {
                    (0..n)
                        .map(|state| {
                            (0..controls).any(|u| t.tensor[(next * n + state) * controls + u] > options.threshold)
                        })
                        .collect()
                })
                .collect();
            let mut rows = vec![h.clone()];
            for d in 1..options.depth {
                let prev = &rows[d - 1];
                let row = (0..n)
                    .map(|next| {
                        let v: f64 = (0..n).filter(|&s| b[next][s]).map(|s| prev[s]).sum();
                        if v > 0.1 {
                            1.0
                        } else {
                            0.0
                        }
                    })
                    .collect();
                rows.push(row);
            }
            reach.push(rows);
        }
        Ok(Self { reach })
    }

    /// pymdp's `calc_inductive_cost(qs, qs_pi, I)`: over the steps of `predicted` and every
    /// factor, with the most probable current state (the first of equals) `x`: the first depth
    /// `d` at which `x` reaches the goal, and the cost `ln(eps) * sum_s (1 - I[d - 1][s]) q(s)`.
    pub fn cost(&self, current: &Beliefs, predicted: &[Beliefs]) -> f64 {
        let ln_eps = EPSILON.ln();
        let mut cost = 0.0;
        for step in predicted {
            for (f, rows) in self.reach.iter().enumerate() {
                let x = first_max(&current.factors[f]);
                if let Some(d) = rows.iter().position(|row| row[x] == 1.0) {
                    let row = &rows[d.saturating_sub(1)];
                    cost += row.iter().zip(&step.factors[f]).map(|(&i, &q)| (1.0 - i) * ln_eps * q).sum::<f64>();
                }
            }
        }
        cost
    }
}
