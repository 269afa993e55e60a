//! # Many agents at once: pymdp's current (JAX) `Agent`, batched
//!
//! pymdp 1.0's `pymdp.agent.Agent` takes a leading batch axis on every array and returns beliefs
//! rather than storing them; [`BatchAgent`] does the same for N agents of one model shape, in Rust,
//! across cores, with the numbers of that agent run in float64 (`jax_enable_x64`):
//!
//! - [`BatchAgent::infer_states`]: pymdp's `fpi` (`algos.run_factorized_fpi`): a single-factor
//!   model in one exact pass, `softmax(ln A[o] + ln D)`; otherwise exactly `num_iter` (16) Jacobi
//!   sweeps from a flat posterior, every factor updated from the previous sweep's marginals, the
//!   log-likelihood of each modality taken with `ln(max(A, eps))` (`eps` = 2.22e-16, float64's);
//! - [`BatchAgent::infer_policies`]: for every policy, beliefs propagated through B step by step;
//!   each step adds the expected utility `sum_m q(o_m) . C_m` (C used as given, not normalised, as
//!   pymdp 1.0 does) and the state information gain `sum_m H[q(o_m)] - E_q(s)[H[A_m]]`, summed
//!   per modality (not over the joint outcome, as the legacy agent does); then
//!   `q_pi = softmax(gamma G + ln max(E, eps))`;
//! - [`BatchAgent::sample_action`]: the first step of the most probable policy, or of the
//!   policy-marginal action per factor (`sampling_mode = "marginal"`); stochastic selection draws
//!   from `softmax(alpha ln max(p, eps))` by NumPy's `Generator.choice` rule on given uniforms;
//! - [`BatchAgent::update_empirical_prior`], [`BatchAgent::infer_parameters`] (Dirichlet
//!   learning of A and B from belief and observation histories) and [`rollout`] against a
//!   [`BatchEnv`], pymdp's `PymdpEnv`.
//!
//! Every parameter is [`Batched`]: one array shared by all agents (pymdp's broadcast, held once
//! here) or one per agent. Results never depend on the thread count: each agent is computed alone.
//! Not covered: MMP/VMP/OVF inference, parameter information gain, inductive planning, multi-action
//! dependencies (`docs/pymdp.md` maps the whole API).

mod infer;
mod learn;
mod plan;
mod rollout;
mod tables;

pub use learn::LearningData;
pub use plan::PolicyPosterior;
pub use rollout::{rollout, BatchEnv, Rollout};

use crate::model::Policy;
use tables::Tables;

/// pymdp's `MINVAL`: `jnp.finfo(float).eps`, the floor of every logarithm it takes.
pub const MINVAL: f64 = f64::EPSILON;

/// The most agents a batch may hold (2^24; its beliefs alone take 8 bytes per state per agent).
pub const MOST_AGENTS: usize = 1 << 24;

/// What is wrong with an argument of the batched agent, naming it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what}: {why}")]
pub struct BatchError {
    pub what: String,
    pub why: String,
}

pub(crate) fn bad(what: impl Into<String>, why: impl Into<String>) -> BatchError {
    BatchError { what: what.into(), why: why.into() }
}

/// One array for every agent of a batch: shared (pymdp's broadcast) or one per agent, agent-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Batched {
    data: Vec<f64>,
    len: usize,
    per_agent: bool,
}

impl Batched {
    /// The same array for every agent.
    pub fn shared(data: Vec<f64>) -> Self {
        Self { len: data.len(), data, per_agent: false }
    }

    /// One array of `len` values per agent, agent after agent.
    pub fn per_agent(data: Vec<f64>, len: usize) -> Self {
        Self { data, len, per_agent: true }
    }

    /// A scalar for every agent.
    pub fn scalar(x: f64) -> Self {
        Self::shared(vec![x])
    }

    /// Agent `i`'s array.
    #[inline]
    pub fn get(&self, i: usize) -> &[f64] {
        if self.per_agent {
            &self.data[i * self.len..(i + 1) * self.len]
        } else {
            &self.data
        }
    }

    /// The length of one agent's array.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn is_per_agent(&self) -> bool {
        self.per_agent
    }

    /// Every value held: one array if shared, N one after another if not.
    pub fn data(&self) -> &[f64] {
        &self.data
    }

    /// The array of every agent, agent-major (a shared one repeated).
    pub fn expanded(&self, batch: usize) -> Vec<f64> {
        if self.per_agent {
            self.data.clone()
        } else {
            self.data.repeat(batch)
        }
    }

    /// `f` applied to each distinct array (once if shared).
    pub(crate) fn map(&self, f: impl Fn(&[f64]) -> Vec<f64>) -> Batched {
        if !self.per_agent {
            return Batched::shared(f(&self.data));
        }
        let mut data = Vec::new();
        let mut len = 0;
        for chunk in self.data.chunks(self.len.max(1)) {
            let out = f(chunk);
            len = out.len();
            data.extend(out);
        }
        Batched::per_agent(data, len)
    }

    fn check(&self, what: &str, len: usize, batch: usize) -> Result<(), BatchError> {
        if self.len != len {
            return Err(bad(what, format!("has {} values per agent; its shape needs {len}", self.len)));
        }
        if self.per_agent && self.data.len() != len * batch {
            return Err(bad(
                what,
                format!("holds {} values; {batch} agents of {len} need {}", self.data.len(), len * batch),
            ));
        }
        if let Some(x) = self.data.iter().find(|x| !x.is_finite()) {
            return Err(bad(what, format!("holds {x}; every value must be finite")));
        }
        Ok(())
    }
}

/// Deterministic or stochastic action selection (pymdp's `action_selection`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    Deterministic,
    Stochastic,
}

/// Select a whole policy or one action per factor from the policy marginals (pymdp's
/// `sampling_mode`: "full" or "marginal").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    Full,
    Marginal,
}

/// The model's shape and the agents' options, the same for the whole batch.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchSpec {
    pub num_obs: Vec<usize>,
    pub num_states: Vec<usize>,
    pub num_controls: Vec<usize>,
    /// For every modality, the factors its A depends on (pymdp's `A_dependencies`).
    pub a_dependencies: Vec<Vec<usize>>,
    /// For every factor, the factors its B depends on (pymdp's `B_dependencies`).
    pub b_dependencies: Vec<Vec<usize>>,
    pub policies: Vec<Policy>,
    pub num_iter: usize,
    pub use_utility: bool,
    pub use_states_info_gain: bool,
    pub selection: Selection,
    pub sampling: Sampling,
}

/// The agents' parameters: A, B per modality and factor, C (per modality, `num_obs` values or
/// `policy_len x num_obs` for preferences over time), D, E, the precisions and the Dirichlet
/// parameters of the tensors that learn.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchParameters {
    pub a: Vec<Batched>,
    pub b: Vec<Batched>,
    pub c: Vec<Batched>,
    pub d: Vec<Batched>,
    pub e: Batched,
    pub gamma: Batched,
    pub alpha: Batched,
    /// One entry per modality; `None` for a modality that does not learn.
    pub pa: Option<Vec<Option<Batched>>>,
    pub pb: Option<Vec<Batched>>,
}

/// Marginal beliefs of every agent over every factor (or any set of distributions, such as
/// distributional observations): agent-major, each agent's factors one after another.
#[derive(Debug, Clone, PartialEq)]
pub struct Marginals {
    sizes: Vec<usize>,
    offsets: Vec<usize>,
    stride: usize,
    data: Vec<f64>,
}

impl Marginals {
    /// From one agent-major array per factor (`batch x sizes[f]`).
    pub fn from_factors(sizes: &[usize], factors: &[&[f64]], batch: usize) -> Result<Self, BatchError> {
        if factors.len() != sizes.len() {
            return Err(bad(
                "beliefs",
                format!("{} arrays given; expected one per factor, {}", factors.len(), sizes.len()),
            ));
        }
        let mut m = Self::zeros(sizes, batch);
        for (f, (&values, &n)) in factors.iter().zip(sizes).enumerate() {
            if values.len() != batch * n {
                return Err(bad(
                    format!("beliefs[{f}]"),
                    format!("has {} values; {batch} agents of {n} need {}", values.len(), batch * n),
                ));
            }
            for i in 0..batch {
                let o = i * m.stride + m.offsets[f];
                m.data[o..o + n].copy_from_slice(&values[i * n..(i + 1) * n]);
            }
        }
        Ok(m)
    }

    pub(crate) fn zeros(sizes: &[usize], batch: usize) -> Self {
        let mut offsets = Vec::with_capacity(sizes.len());
        let mut stride = 0;
        for &n in sizes {
            offsets.push(stride);
            stride += n;
        }
        Self { sizes: sizes.to_vec(), offsets, stride, data: vec![0.0; stride * batch] }
    }

    /// The number of agents.
    pub fn batch(&self) -> usize {
        self.data.len().checked_div(self.stride).unwrap_or(0)
    }

    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// Agent `i`'s distributions, one after another.
    pub fn agent(&self, i: usize) -> &[f64] {
        &self.data[i * self.stride..(i + 1) * self.stride]
    }

    /// Distribution `f` of every agent, agent-major.
    pub fn factor(&self, f: usize) -> Vec<f64> {
        let (o, n) = (self.offsets[f], self.sizes[f]);
        self.data.chunks(self.stride).flat_map(|a| a[o..o + n].iter().copied()).collect()
    }

    /// Where each distribution lies in an agent's slice.
    pub(crate) fn ranges(&self) -> Vec<std::ops::Range<usize>> {
        ranges(&self.sizes)
    }
}

/// Where each of distributions of `sizes`, one after another, lies.
pub(crate) fn ranges(sizes: &[usize]) -> Vec<std::ops::Range<usize>> {
    let mut start = 0;
    sizes
        .iter()
        .map(|&n| {
            start += n;
            start - n..start
        })
        .collect()
}

/// Observations of every agent: outcome indices (`batch x modalities`) or distributions.
#[derive(Debug, Clone, PartialEq)]
pub enum BatchObs {
    Indices(Vec<usize>),
    Distributions(Marginals),
}

/// N agents of one model shape (pymdp's JAX `Agent` with `batch_size = N`).
#[derive(Debug, Clone)]
pub struct BatchAgent {
    batch: usize,
    spec: BatchSpec,
    params: BatchParameters,
    tables: Tables,
}

impl BatchAgent {
    /// Checks every shape, that A and B are normalised and the policies' actions exist.
    pub fn new(batch: usize, spec: BatchSpec, params: BatchParameters) -> Result<Self, BatchError> {
        if batch == 0 || batch > MOST_AGENTS {
            return Err(bad("batch_size", format!("must be from 1 to {MOST_AGENTS}, got {batch}")));
        }
        check_spec(&spec)?;
        check_parameters(batch, &spec, &params)?;
        let tables = Tables::new(&spec, &params);
        Ok(Self { batch, spec, params, tables })
    }

    pub fn batch_size(&self) -> usize {
        self.batch
    }

    pub fn spec(&self) -> &BatchSpec {
        &self.spec
    }

    pub fn parameters(&self) -> &BatchParameters {
        &self.params
    }

    /// D as marginals (the first step's empirical prior).
    pub fn initial_beliefs(&self) -> Marginals {
        let mut m = Marginals::zeros(&self.spec.num_states, self.batch);
        let stride = m.stride;
        for (i, agent) in m.data.chunks_mut(stride.max(1)).enumerate() {
            for (f, d) in self.params.d.iter().enumerate() {
                let o = m.offsets[f];
                agent[o..o + d.len()].copy_from_slice(d.get(i));
            }
        }
        m
    }

    /// Bytes held by the parameters and the tables derived from them (a shared array once).
    pub fn bytes(&self) -> usize {
        let p = &self.params;
        let t = &self.tables;
        let dirichlet = p.pa.iter().flatten().flatten().chain(p.pb.iter().flatten());
        let arrays = p.a.iter().chain(&p.b).chain(&p.c).chain(&p.d).chain([&p.e, &p.gamma, &p.alpha]).chain(dirichlet);
        let tables = t.ln_a.iter().chain(&t.b_rows).chain([&t.ln_e]).chain(t.groups.iter().map(|g| &g.columns));
        arrays.chain(tables).map(|b| std::mem::size_of_val(b.data())).sum()
    }

    /// How many uniforms [`BatchAgent::sample_action`] takes per agent when stochastic.
    pub fn uniforms_per_agent(&self) -> usize {
        match self.spec.sampling {
            Sampling::Full => 1,
            Sampling::Marginal => self.spec.num_controls.len(),
        }
    }
}

/// The product of the sizes of `factors`.
pub(crate) fn width(num_states: &[usize], factors: &[usize]) -> usize {
    factors.iter().map(|&f| num_states[f]).product()
}

fn check_dependencies(what: &str, deps: &[Vec<usize>], factors: usize) -> Result<(), BatchError> {
    for (k, list) in deps.iter().enumerate() {
        if list.is_empty() {
            return Err(bad(format!("{what}[{k}]"), "names no factor"));
        }
        if let Some(&f) = list.iter().find(|&&f| f >= factors) {
            return Err(bad(format!("{what}[{k}]"), format!("names factor {f}; the model has {factors}")));
        }
        let mut sorted = list.clone();
        sorted.sort_unstable();
        sorted.dedup();
        if sorted.len() != list.len() {
            return Err(bad(format!("{what}[{k}]"), "names a factor twice"));
        }
    }
    Ok(())
}

fn check_spec(spec: &BatchSpec) -> Result<(), BatchError> {
    let factors = spec.num_states.len();
    if factors == 0 || spec.num_obs.is_empty() {
        return Err(bad("model", "needs at least one factor and one modality"));
    }
    for (what, sizes) in
        [("num_states", &spec.num_states), ("num_obs", &spec.num_obs), ("num_controls", &spec.num_controls)]
    {
        if let Some(k) = sizes.iter().position(|&n| n == 0) {
            return Err(bad(format!("{what}[{k}]"), "must be at least 1"));
        }
    }
    if spec.num_controls.len() != factors || spec.b_dependencies.len() != factors {
        return Err(bad("B", format!("needs one tensor per factor, {factors}")));
    }
    if spec.a_dependencies.len() != spec.num_obs.len() {
        return Err(bad(
            "A_dependencies",
            format!("has {} lists; A has {} modalities", spec.a_dependencies.len(), spec.num_obs.len()),
        ));
    }
    check_dependencies("A_dependencies", &spec.a_dependencies, factors)?;
    check_dependencies("B_dependencies", &spec.b_dependencies, factors)?;
    for (f, deps) in spec.b_dependencies.iter().enumerate() {
        if !deps.contains(&f) {
            return Err(bad(format!("B_dependencies[{f}]"), "must include the factor itself"));
        }
    }
    check_policies(spec)
}

fn check_policies(spec: &BatchSpec) -> Result<(), BatchError> {
    let len = spec.policies.first().map_or(0, |p| p.steps.len());
    if spec.policies.is_empty() || len == 0 {
        return Err(bad("policies", "must hold at least one policy of at least one step"));
    }
    for (k, p) in spec.policies.iter().enumerate() {
        if p.steps.len() != len {
            return Err(bad(format!("policies[{k}]"), format!("has {} steps; policy 0 has {len}", p.steps.len())));
        }
        for (t, step) in p.steps.iter().enumerate() {
            if step.len() != spec.num_states.len() {
                return Err(bad(
                    format!("policies[{k}][{t}]"),
                    format!("has {} actions; the model has {} factors", step.len(), spec.num_states.len()),
                ));
            }
            if let Some(f) = (0..step.len()).find(|&f| step[f] >= spec.num_controls[f]) {
                return Err(bad(
                    format!("policies[{k}][{t}][{f}]"),
                    format!("is {}; factor {f} has {} controls", step[f], spec.num_controls[f]),
                ));
            }
        }
    }
    Ok(())
}

/// Non-negative, and every column over the first axis sums to one within 1e-6.
pub(crate) fn check_normalised(what: &str, rows: usize, batched: &Batched) -> Result<(), BatchError> {
    for (i, values) in batched.data.chunks(batched.len.max(1)).enumerate() {
        let agent = if batched.per_agent { format!(" (agent {i})") } else { String::new() };
        if let Some(x) = values.iter().find(|&&x| x < 0.0) {
            return Err(bad(format!("{what}{agent}"), format!("holds {x}; entries must be non-negative")));
        }
        let columns = values.len() / rows;
        for col in 0..columns {
            let sum: f64 = (0..rows).map(|o| values[o * columns + col]).sum();
            if (sum - 1.0).abs() > 1e-6 {
                return Err(bad(
                    format!("{what}{agent}"),
                    format!("column {col} sums to {sum}, not 1, over its first axis"),
                ));
            }
        }
    }
    Ok(())
}

fn check_parameters(batch: usize, spec: &BatchSpec, p: &BatchParameters) -> Result<(), BatchError> {
    let (ns, len) = (&spec.num_states, spec.policies[0].steps.len());
    if p.a.len() != spec.num_obs.len() || p.c.len() != spec.num_obs.len() {
        return Err(bad("A, C", format!("need one array per modality, {}", spec.num_obs.len())));
    }
    if p.b.len() != ns.len() || p.d.len() != ns.len() {
        return Err(bad("B, D", format!("need one array per factor, {}", ns.len())));
    }
    for (m, a) in p.a.iter().enumerate() {
        a.check(&format!("A[{m}]"), spec.num_obs[m] * width(ns, &spec.a_dependencies[m]), batch)?;
        check_normalised(&format!("A[{m}]"), spec.num_obs[m], a)?;
        let (c, no) = (&p.c[m], spec.num_obs[m]);
        let rows = c.len() / no;
        if c.len() % no != 0 || (rows != 1 && rows < len) {
            return Err(bad(
                format!("C[{m}]"),
                format!(
                    "has {} values per agent; it needs num_obs ({no}) or at least policy_len ({len}) rows of them",
                    c.len()
                ),
            ));
        }
        c.check(&format!("C[{m}]"), c.len(), batch)?;
    }
    for (f, b) in p.b.iter().enumerate() {
        b.check(&format!("B[{f}]"), ns[f] * width(ns, &spec.b_dependencies[f]) * spec.num_controls[f], batch)?;
        check_normalised(&format!("B[{f}]"), ns[f], b)?;
        p.d[f].check(&format!("D[{f}]"), ns[f], batch)?;
    }
    p.e.check("E", spec.policies.len(), batch)?;
    p.gamma.check("gamma", 1, batch)?;
    p.alpha.check("alpha", 1, batch)?;
    check_dirichlet(batch, spec, p)
}

fn check_dirichlet(batch: usize, spec: &BatchSpec, p: &BatchParameters) -> Result<(), BatchError> {
    let ns = &spec.num_states;
    if let Some(pa) = &p.pa {
        if pa.len() != spec.num_obs.len() {
            return Err(bad("pA", format!("needs one entry per modality, {}", spec.num_obs.len())));
        }
        for (m, pa_m) in pa.iter().enumerate() {
            if let Some(pa_m) = pa_m {
                pa_m.check(&format!("pA[{m}]"), p.a[m].len(), batch)?;
            }
        }
    }
    if let Some(pb) = &p.pb {
        if pb.len() != ns.len() {
            return Err(bad("pB", format!("needs one array per factor, {}", ns.len())));
        }
        for (f, pb_f) in pb.iter().enumerate() {
            pb_f.check(&format!("pB[{f}]"), p.b[f].len(), batch)?;
        }
    }
    Ok(())
}
