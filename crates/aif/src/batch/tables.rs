//! What the batched agent derives once from its parameters: the clipped logarithms of A, and A, its
//! outcome entropies and B laid out state by state, so that every step reads contiguous rows.

use super::{width, BatchParameters, BatchSpec, Batched, MINVAL};

/// Modalities that depend on the same factors in the same order, whose terms are summed together.
#[derive(Debug, Clone)]
pub(crate) struct Group {
    pub deps: Vec<usize>,
    pub modalities: Vec<usize>,
    /// Where each modality's outcomes start in a row of `columns`.
    pub offsets: Vec<usize>,
    /// The row length: every modality's outcomes, then the summed outcome entropy.
    pub row: usize,
    /// For each joint state of `deps` (C order): `A_m[:, j]` for each modality, then
    /// `sum_m H[A_m[:, j]]`.
    pub columns: Batched,
}

#[derive(Debug, Clone)]
pub(crate) struct Tables {
    /// `ln max(A_m, eps)`, laid out as A.
    pub ln_a: Vec<Batched>,
    pub groups: Vec<Group>,
    /// `B_f` as `[u][j][s']`: for each control and joint state of its dependencies, the next state's
    /// distribution.
    pub b_rows: Vec<Batched>,
    /// `ln max(E, eps)`.
    pub ln_e: Batched,
}

impl Tables {
    pub fn new(spec: &BatchSpec, params: &BatchParameters) -> Self {
        let ln_a = params.a.iter().map(|a| a.map(|v| v.iter().map(|&x| x.max(MINVAL).ln()).collect())).collect();
        let b_rows = (0..spec.num_states.len())
            .map(|f| {
                let (ns, nu) = (spec.num_states[f], spec.num_controls[f]);
                let w = width(&spec.num_states, &spec.b_dependencies[f]);
                params.b[f].map(|b| transpose_b(b, ns, w, nu))
            })
            .collect();
        let ln_e = params.e.map(|e| e.iter().map(|&x| x.max(MINVAL).ln()).collect());
        Self { ln_a, groups: groups(spec, params), b_rows, ln_e }
    }
}

/// `B[s', j, u]` (C order) as `[u][j][s']`.
fn transpose_b(b: &[f64], ns: usize, w: usize, nu: usize) -> Vec<f64> {
    let mut out = vec![0.0; b.len()];
    for s in 0..ns {
        for j in 0..w {
            for u in 0..nu {
                out[(u * w + j) * ns + s] = b[(s * w + j) * nu + u];
            }
        }
    }
    out
}

/// `-sum x ln max(x, eps)` (pymdp's `stable_entropy`).
#[inline]
pub(crate) fn entropy(x: &[f64]) -> f64 {
    -x.iter().map(|&p| if p == 0.0 { 0.0 } else { p * p.max(MINVAL).ln() }).sum::<f64>()
}

fn groups(spec: &BatchSpec, params: &BatchParameters) -> Vec<Group> {
    let mut out: Vec<Group> = Vec::new();
    for (m, deps) in spec.a_dependencies.iter().enumerate() {
        match out.iter_mut().find(|g| &g.deps == deps) {
            Some(g) => g.modalities.push(m),
            None => out.push(Group {
                deps: deps.clone(),
                modalities: vec![m],
                offsets: vec![],
                row: 0,
                columns: Batched::shared(vec![]),
            }),
        }
    }
    for g in &mut out {
        let mut row = 0;
        for &m in &g.modalities {
            g.offsets.push(row);
            row += spec.num_obs[m];
        }
        g.row = row + 1;
        g.columns = group_columns(spec, params, g);
    }
    out
}

fn group_columns(spec: &BatchSpec, params: &BatchParameters, g: &Group) -> Batched {
    let w = width(&spec.num_states, &g.deps);
    let shared = g.modalities.iter().all(|&m| !params.a[m].is_per_agent());
    let agents = if shared {
        1
    } else {
        g.modalities.iter().map(|&m| params.a[m].data().len() / params.a[m].len().max(1)).max().unwrap_or(1)
    };
    let mut data = Vec::with_capacity(agents * w * g.row);
    for i in 0..agents {
        for j in 0..w {
            let mut h = 0.0;
            for &m in &g.modalities {
                let (a, no) = (params.a[m].get(i), spec.num_obs[m]);
                let start = data.len();
                data.extend((0..no).map(|o| a[o * w + j]));
                h += entropy(&data[start..]);
            }
            data.push(h);
        }
    }
    if shared {
        Batched::shared(data)
    } else {
        Batched::per_agent(data, w * g.row)
    }
}
