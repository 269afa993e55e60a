//! The fixed-point iteration's conditional expectations of the log-likelihood (SPEC section 2,
//! `q_l[f] = sum_g E_q[L_g | f]` and the accuracy `sum_g E_q[L_g]`), in two phases:
//! [`Expectations::row_sums`] sums each group's log-likelihood over its last factor and gives the
//! accuracy, [`Expectations::given_each_factor`] the expectations from those sums. The
//! iteration needs the accuracy of every sweep but the expectations only of the sweeps it goes on
//! from, and the last factor's sums, done for sizes up to 16 in registers, are most of the work.
//!
//! Every sum runs over the same products in the same order as the one loop over the joint states
//! it replaces (each row's sum from -0.0 over the last factor's states, as `Iterator::sum`; each
//! expectation over the rows in C order): the posteriors are the same to the bit.

use crate::kernels::{add_column_sums, sum_rows};

/// One group of modalities: the factors it depends on, their sizes, and its log-likelihood over
/// their joint states (C order: the last factor's states are the rows' entries).
pub(crate) struct GroupTerms<'a> {
    pub(crate) factors: &'a [usize],
    pub(crate) dims: &'a [usize],
    pub(crate) l: &'a [f64],
}

/// The buffers between the two phases, kept across calls.
#[derive(Default)]
pub(crate) struct Expectations {
    /// Per group: `sum_x L[r, x] q_last(x)` for each row `r` of the outer factors' states.
    sums: Vec<Vec<f64>>,
    /// Per group: the product of the outer factors' beliefs at each row.
    products: Vec<Vec<f64>>,
    index: Vec<usize>,
    excl: Vec<f64>,
}

impl Expectations {
    /// Phase 1 under beliefs `q`: each group's row sums and products; returns the accuracy.
    pub(crate) fn row_sums<'a>(
        &mut self,
        groups: impl ExactSizeIterator<Item = GroupTerms<'a>>,
        q: &[Vec<f64>],
    ) -> f64 {
        self.sums.resize_with(groups.len(), Vec::new);
        self.products.resize_with(groups.len(), Vec::new);
        let mut accuracy = 0.0;
        for ((g, sums), products) in groups.zip(self.sums.iter_mut()).zip(self.products.iter_mut()) {
            let k = g.factors.len();
            sum_rows(g.l, &q[g.factors[k - 1]], sums);
            outer_products(&g, q, products, &mut self.index);
            for (&all, &s) in products.iter().zip(sums.iter()) {
                accuracy += all * s;
            }
        }
        accuracy
    }

    /// Phase 2: `q_l[f]`, from the sums of the last [`Expectations::row_sums`] (under the same
    /// beliefs `q` and groups).
    pub(crate) fn given_each_factor<'a>(
        &mut self,
        groups: impl Iterator<Item = GroupTerms<'a>>,
        q: &[Vec<f64>],
        q_l: &mut [Vec<f64>],
    ) {
        for v in q_l.iter_mut() {
            v.iter_mut().for_each(|x| *x = 0.0);
        }
        let Self { sums, products, index, excl } = self;
        for ((g, sums), products) in groups.zip(sums.iter()).zip(products.iter()) {
            let k = g.factors.len();
            add_column_sums(g.l, products, &mut q_l[g.factors[k - 1]]);
            match k {
                1 => {}
                3 => {
                    // excl = (1 * q1, 1 * q0), as the general loop's products.
                    // A group's factors are distinct (the model checks its dependency lists).
                    let Ok([ql0, ql1]) = q_l.get_disjoint_mut([g.factors[0], g.factors[1]]) else {
                        continue;
                    };
                    let mut rows = sums.iter();
                    for (&q0, ql0) in q[g.factors[0]].iter().zip(ql0.iter_mut()) {
                        let mut acc = *ql0;
                        for ((&q1, ql1), &s) in q[g.factors[1]].iter().zip(ql1.iter_mut()).zip(rows.by_ref()) {
                            acc += s * q1;
                            *ql1 += s * q0;
                        }
                        *ql0 = acc;
                    }
                }
                _ => outer_expectations(&g, q, sums, q_l, (index, excl)),
            }
        }
    }
}

/// `q_l[f_j][i_j] += s_r * prod_{i != j} q[f_i][i_i]` over the rows `r` of a group's outer
/// factors in C order.
fn outer_expectations(
    g: &GroupTerms<'_>,
    q: &[Vec<f64>],
    sums: &[f64],
    q_l: &mut [Vec<f64>],
    (index, excl): (&mut Vec<usize>, &mut Vec<f64>),
) {
    let outer = g.factors.len() - 1;
    index.clear();
    index.resize(outer, 0);
    excl.clear();
    excl.resize(outer, 0.0);
    for &s in sums {
        for j in 0..outer {
            let mut p = 1.0;
            for (i, &x) in index.iter().enumerate() {
                if i != j {
                    p *= q[g.factors[i]][x];
                }
            }
            excl[j] = p;
        }
        for j in 0..outer {
            q_l[g.factors[j]][index[j]] += s * excl[j];
        }
        advance(index, &g.dims[..outer]);
    }
}

/// The product of the outer factors' beliefs at each row (`1 * q0 * q1 ...` in order).
fn outer_products(g: &GroupTerms<'_>, q: &[Vec<f64>], out: &mut Vec<f64>, index: &mut Vec<usize>) {
    let outer = g.factors.len() - 1;
    out.clear();
    match outer {
        0 => out.push(1.0),
        // 1 * q0 is q0.
        1 => out.extend_from_slice(&q[g.factors[0]]),
        2 => {
            for &q0 in &q[g.factors[0]] {
                out.extend(q[g.factors[1]].iter().map(|&q1| q0 * q1));
            }
        }
        _ => {
            index.clear();
            index.resize(outer, 0);
            let rows: usize = g.dims[..outer].iter().product();
            for _ in 0..rows {
                let mut all = 1.0;
                for (j, &x) in index.iter().enumerate() {
                    all *= q[g.factors[j]][x];
                }
                out.push(all);
                advance(index, &g.dims[..outer]);
            }
        }
    }
}

/// The next index of an odometer over `dims` (C order).
fn advance(index: &mut [usize], dims: &[usize]) {
    for j in (0..index.len()).rev() {
        index[j] += 1;
        if index[j] < dims[j] {
            break;
        }
        index[j] = 0;
    }
}
