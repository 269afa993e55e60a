//! `uee._uee.BatchAgent` and `uee._uee.BatchEnv`: the engine's batched agent
//! ([`uee_aif::batch`]) for `uee.BatchedAgent` (`python/uee/batch.py`), which resolves pymdp's
//! arguments (defaults, batch axes, policies) and hands this class flat arrays, each with whether it
//! holds one array per agent. Calls release the GIL while the engine runs across cores. Every bad
//! argument is a `ValueError` naming it.

use numpy::{IxDyn, PyArray1, PyArrayMethods, PyReadonlyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use uee_aif::batch::{
    self, BatchAgent as Core, BatchEnv as CoreEnv, BatchObs, BatchParameters, BatchSpec, Batched, LearningData,
    Marginals, Sampling, Selection,
};
use uee_aif::Policy;

use crate::value_error;

/// A flat array and whether it holds one array per agent (`per_agent`, of `len` values each).
type Given<'py> = (PyReadonlyArrayDyn<'py, f64>, bool);

fn flat(what: &str, a: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<Vec<f64>> {
    let values: Vec<f64> = a.as_array().iter().copied().collect();
    match values.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(PyValueError::new_err(format!("{what} holds {x}; every value must be finite"))),
        None => Ok(values),
    }
}

fn batched(what: &str, (a, per_agent): &Given<'_>, batch: usize) -> PyResult<Batched> {
    let data = flat(what, a)?;
    if !*per_agent {
        return Ok(Batched::shared(data));
    }
    if data.len() % batch != 0 {
        return Err(PyValueError::new_err(format!(
            "{what} holds {} values, not a whole number per agent of {batch}",
            data.len()
        )));
    }
    let len = data.len() / batch;
    Ok(Batched::per_agent(data, len))
}

fn all(what: &str, given: &[Given<'_>], batch: usize) -> PyResult<Vec<Batched>> {
    given.iter().enumerate().map(|(k, g)| batched(&format!("{what}[{k}]"), g, batch)).collect()
}

fn shaped<'py>(py: Python<'py>, values: &[f64], shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_slice(py, values).reshape(IxDyn(shape))?.into_any())
}

fn indices<'py>(py: Python<'py>, values: &[usize], shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    let v: Vec<i64> = values.iter().map(|&x| x as i64).collect();
    Ok(PyArray1::from_vec(py, v).reshape(IxDyn(shape))?.into_any())
}

/// Beliefs given as one `batch x num_states[f]` array per factor.
fn marginals(what: &str, q: &[PyReadonlyArrayDyn<'_, f64>], sizes: &[usize], batch: usize) -> PyResult<Marginals> {
    let arrays = q.iter().enumerate().map(|(f, a)| flat(&format!("{what}[{f}]"), a)).collect::<PyResult<Vec<_>>>()?;
    let slices: Vec<&[f64]> = arrays.iter().map(Vec::as_slice).collect();
    Marginals::from_factors(sizes, &slices, batch).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

fn marginal_arrays<'py>(py: Python<'py>, q: &Marginals) -> PyResult<Vec<Bound<'py, PyAny>>> {
    (0..q.sizes().len()).map(|f| shaped(py, &q.factor(f), &[q.batch(), q.sizes()[f]])).collect()
}

/// Non-negative integers from an integer array (a negative entry names `what`).
fn index_array(what: &str, a: &PyReadonlyArrayDyn<'_, i64>) -> PyResult<Vec<usize>> {
    a.as_array()
        .iter()
        .map(|&x| {
            usize::try_from(x)
                .map_err(|_| PyValueError::new_err(format!("{what} holds {x}; indices must be non-negative")))
        })
        .collect()
}

/// Observations: one `batch` array of indices per modality, or with `categorical` one
/// `batch x num_obs[m]` array of distributions.
fn observations(obs: &Bound<'_, PyAny>, categorical: bool, sizes: &[usize], batch: usize) -> PyResult<BatchObs> {
    if categorical {
        let d: Vec<PyReadonlyArrayDyn<'_, f64>> = obs.extract()?;
        return Ok(BatchObs::Distributions(marginals("observations", &d, sizes, batch)?));
    }
    let per_modality: Vec<PyReadonlyArrayDyn<'_, i64>> = obs.extract()?;
    if per_modality.len() != sizes.len() {
        return Err(PyValueError::new_err(format!(
            "observations has {} arrays; the model has {} modalities",
            per_modality.len(),
            sizes.len()
        )));
    }
    let columns = per_modality
        .iter()
        .enumerate()
        .map(|(m, a)| index_array(&format!("observations[{m}]"), a))
        .collect::<PyResult<Vec<_>>>()?;
    if let Some(m) = columns.iter().position(|c| c.len() != batch) {
        return Err(PyValueError::new_err(format!(
            "observations[{m}] has {} entries; the batch has {batch}",
            columns[m].len()
        )));
    }
    Ok(BatchObs::Indices((0..batch).flat_map(|i| columns.iter().map(move |c| c[i])).collect()))
}

/// The batched agent (see the module's doc).
#[pyclass(module = "uee._uee", frozen)]
pub struct BatchAgent {
    core: Core,
}

#[pymethods]
impl BatchAgent {
    #[new]
    #[pyo3(signature = (batch, num_obs, num_states, num_controls, a_dependencies, b_dependencies, policies, a, b, c, d, e,
        gamma, alpha, *, pa=None, pb=None, num_iter=16, use_utility=true, use_states_info_gain=true,
        action_selection="deterministic", sampling_mode="full"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        batch: usize,
        num_obs: Vec<usize>,
        num_states: Vec<usize>,
        num_controls: Vec<usize>,
        a_dependencies: Vec<Vec<usize>>,
        b_dependencies: Vec<Vec<usize>>,
        policies: Vec<Vec<Vec<usize>>>,
        a: Vec<Given<'_>>,
        b: Vec<Given<'_>>,
        c: Vec<Given<'_>>,
        d: Vec<Given<'_>>,
        e: Given<'_>,
        gamma: Given<'_>,
        alpha: Given<'_>,
        pa: Option<Vec<Option<Given<'_>>>>,
        pb: Option<Vec<Given<'_>>>,
        num_iter: usize,
        use_utility: bool,
        use_states_info_gain: bool,
        action_selection: &str,
        sampling_mode: &str,
    ) -> PyResult<Self> {
        let selection = match action_selection {
            "deterministic" => Selection::Deterministic,
            "stochastic" => Selection::Stochastic,
            other => {
                return Err(PyValueError::new_err(format!(
                    "action_selection must be 'deterministic' or 'stochastic', got {other:?}"
                )))
            }
        };
        let sampling = match sampling_mode {
            "full" => Sampling::Full,
            "marginal" => Sampling::Marginal,
            other => {
                return Err(PyValueError::new_err(format!("sampling_mode must be 'full' or 'marginal', got {other:?}")))
            }
        };
        let policies = policies.into_iter().map(|steps| Policy { steps }).collect();
        let spec = BatchSpec {
            num_obs,
            num_states,
            num_controls,
            a_dependencies,
            b_dependencies,
            policies,
            num_iter,
            use_utility,
            use_states_info_gain,
            selection,
            sampling,
        };
        let pa = match pa {
            None => None,
            Some(list) => Some(
                list.iter()
                    .enumerate()
                    .map(|(m, g)| g.as_ref().map(|g| batched(&format!("pA[{m}]"), g, batch)).transpose())
                    .collect::<PyResult<Vec<_>>>()?,
            ),
        };
        let params = BatchParameters {
            a: all("A", &a, batch)?,
            b: all("B", &b, batch)?,
            c: all("C", &c, batch)?,
            d: all("D", &d, batch)?,
            e: batched("E", &e, batch)?,
            gamma: batched("gamma", &gamma, batch)?,
            alpha: batched("alpha", &alpha, batch)?,
            pa,
            pb: pb.map(|list| all("pB", &list, batch)).transpose()?,
        };
        Ok(Self { core: Core::new(batch, spec, params).map_err(value_error)? })
    }

    /// The posterior of every agent: one `batch x num_states[f]` array per factor.
    #[pyo3(signature = (observations, empirical_prior, categorical=false))]
    fn infer_states<'py>(
        &self,
        py: Python<'py>,
        observations: &Bound<'py, PyAny>,
        empirical_prior: Vec<PyReadonlyArrayDyn<'py, f64>>,
        categorical: bool,
    ) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let spec = self.core.spec();
        let obs = self::observations(observations, categorical, &spec.num_obs, self.core.batch_size())?;
        let prior = marginals("empirical_prior", &empirical_prior, &spec.num_states, self.core.batch_size())?;
        let qs = py.detach(|| self.core.infer_states(&obs, &prior)).map_err(value_error)?;
        marginal_arrays(py, &qs)
    }

    /// `(q_pi, neg_efe)`, each `batch x policies`.
    fn infer_policies<'py>(
        &self,
        py: Python<'py>,
        qs: Vec<PyReadonlyArrayDyn<'py, f64>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let q = marginals("qs", &qs, &self.core.spec().num_states, self.core.batch_size())?;
        let posterior = py.detach(|| self.core.infer_policies(&q)).map_err(value_error)?;
        let shape = [self.core.batch_size(), self.core.spec().policies.len()];
        Ok((shaped(py, &posterior.q_pi, &shape)?, shaped(py, &posterior.neg_efe, &shape)?))
    }

    /// The actions, `batch x factors`; `uniforms` (`batch x uniforms_per_agent`) when stochastic.
    #[pyo3(signature = (q_pi, uniforms=None))]
    fn sample_action<'py>(
        &self,
        py: Python<'py>,
        q_pi: PyReadonlyArrayDyn<'py, f64>,
        uniforms: Option<PyReadonlyArrayDyn<'py, f64>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let q = flat("q_pi", &q_pi)?;
        let u = uniforms.map(|u| flat("uniforms", &u)).transpose()?;
        let actions = py.detach(|| self.core.sample_action(&q, u.as_deref())).map_err(value_error)?;
        indices(py, &actions, &[self.core.batch_size(), self.core.spec().num_controls.len()])
    }

    fn update_empirical_prior<'py>(
        &self,
        py: Python<'py>,
        action: PyReadonlyArrayDyn<'py, i64>,
        qs: Vec<PyReadonlyArrayDyn<'py, f64>>,
    ) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let a = index_array("action", &action)?;
        let q = marginals("qs", &qs, &self.core.spec().num_states, self.core.batch_size())?;
        let prior = py.detach(|| self.core.update_empirical_prior(&a, &q)).map_err(value_error)?;
        marginal_arrays(py, &prior)
    }

    /// The agents after A and B learning from per-step beliefs (`[step][factor]` arrays),
    /// observations (`[step][modality]`) and actions (`[transition]`, `batch x factors`, negative
    /// for none).
    #[pyo3(signature = (beliefs, observations, actions, beliefs_b, lr_pa, lr_pb, learn_a, learn_b, categorical))]
    #[allow(clippy::too_many_arguments)]
    fn infer_parameters(
        &self,
        py: Python<'_>,
        beliefs: Vec<Vec<PyReadonlyArrayDyn<'_, f64>>>,
        observations: Vec<Bound<'_, PyAny>>,
        actions: Option<Vec<PyReadonlyArrayDyn<'_, i64>>>,
        beliefs_b: Option<Vec<Vec<PyReadonlyArrayDyn<'_, f64>>>>,
        lr_pa: Given<'_>,
        lr_pb: Given<'_>,
        learn_a: bool,
        learn_b: bool,
        categorical: bool,
    ) -> PyResult<Self> {
        let (spec, n) = (self.core.spec(), self.core.batch_size());
        let steps = |what: &str, list: &[Vec<PyReadonlyArrayDyn<'_, f64>>]| -> PyResult<Vec<Marginals>> {
            list.iter()
                .enumerate()
                .map(|(t, q)| marginals(&format!("{what} (step {t})"), q, &spec.num_states, n))
                .collect()
        };
        let beliefs = steps("beliefs_A", &beliefs)?;
        let beliefs_b = beliefs_b.map(|b| steps("beliefs_B", &b)).transpose()?;
        let obs = observations
            .iter()
            .map(|o| self::observations(o, categorical, &spec.num_obs, n))
            .collect::<PyResult<Vec<_>>>()?;
        let actions = actions
            .map(|rows| {
                rows.iter()
                    .map(|r| Ok(r.as_array().iter().copied().collect::<Vec<i64>>()))
                    .collect::<PyResult<Vec<_>>>()
            })
            .transpose()?;
        let (lr_pa, lr_pb) = (batched("lr_pA", &lr_pa, n)?, batched("lr_pB", &lr_pb, n)?);
        let data = LearningData {
            beliefs: &beliefs,
            beliefs_b: beliefs_b.as_deref(),
            observations: &obs,
            actions: actions.as_deref(),
            lr_pa: &lr_pa,
            lr_pb: &lr_pb,
            learn_a,
            learn_b,
        };
        let core = py.detach(|| self.core.infer_parameters(&data)).map_err(value_error)?;
        Ok(Self { core })
    }

    /// A parameter of every agent (`A`, `B`, `C`, `D`, `pA`, `pB`: a list; `E`, `gamma`,
    /// `alpha`: one array), each flat with the batch first; `None` for a missing `pA`/`pB`.
    fn parameter<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        let (p, n) = (self.core.parameters(), self.core.batch_size());
        let expand = |x: &Batched| -> Bound<'py, PyAny> { PyArray1::from_vec(py, x.expanded(n)).into_any() };
        let list = |xs: &[Batched]| -> PyResult<Bound<'py, PyAny>> {
            Ok(pyo3::types::PyList::new(py, xs.iter().map(&expand))?.into_any())
        };
        Ok(Some(match name {
            "A" => list(&p.a)?,
            "B" => list(&p.b)?,
            "C" => list(&p.c)?,
            "D" => list(&p.d)?,
            "E" => expand(&p.e),
            "gamma" => expand(&p.gamma),
            "alpha" => expand(&p.alpha),
            "pA" => match &p.pa {
                None => return Ok(None),
                Some(pa) => pyo3::types::PyList::new(py, pa.iter().map(|x| x.as_ref().map(&expand)))?.into_any(),
            },
            "pB" => match &p.pb {
                None => return Ok(None),
                Some(pb) => list(pb)?,
            },
            other => return Err(PyValueError::new_err(format!("no parameter {other:?}"))),
        }))
    }

    /// How many uniforms `sample_action` takes per agent when stochastic.
    #[getter]
    fn uniforms_per_agent(&self) -> usize {
        self.core.uniforms_per_agent()
    }

    /// Bytes the parameters and the tables derived from them hold (a shared array once).
    #[getter]
    fn nbytes(&self) -> usize {
        self.core.bytes()
    }

    /// `batch` agents against `env` for `steps` steps; `uniforms(n)` returns `n` uniforms in [0, 1)
    /// (a NumPy generator's `random`). A dict of arrays, every one with the batch first and the
    /// step second.
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        env: &BatchEnv,
        steps: usize,
        uniforms: Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut error = None;
        let mut fill = |out: &mut [f64]| match uniforms.call1((out.len(),)).and_then(|r| {
            let a: PyReadonlyArrayDyn<'_, f64> = r.extract()?;
            flat("uniforms", &a)
        }) {
            Ok(v) if v.len() == out.len() => out.copy_from_slice(&v),
            Ok(v) => {
                error.get_or_insert(PyValueError::new_err(format!(
                    "the generator gave {} uniforms for {}",
                    v.len(),
                    out.len()
                )));
            }
            Err(e) => {
                error.get_or_insert(e);
            }
        };
        let result = batch::rollout(&self.core, &env.core, steps, &mut fill);
        if let Some(e) = error {
            return Err(e);
        }
        rollout_dict(py, &self.core, &result.map_err(value_error)?)
    }
}

/// Stacks per-step agent-major rows of `width` into `batch x steps x width`.
fn by_agent(rows: &[Vec<f64>], batch: usize, width: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(rows.len() * batch * width);
    for i in 0..batch {
        for row in rows {
            out.extend_from_slice(&row[i * width..(i + 1) * width]);
        }
    }
    out
}

fn rollout_dict<'py>(py: Python<'py>, agent: &Core, r: &batch::Rollout) -> PyResult<Bound<'py, PyDict>> {
    let (spec, n, t) = (agent.spec(), agent.batch_size(), r.actions.len());
    let ints =
        |rows: &[Vec<usize>]| -> Vec<Vec<f64>> { rows.iter().map(|v| v.iter().map(|&x| x as f64).collect()).collect() };
    let dict = PyDict::new(py);
    let (nm, nf, np) = (spec.num_obs.len(), spec.num_states.len(), spec.policies.len());
    let column = |rows: &[Vec<f64>], width: usize, k: usize| -> Vec<usize> {
        by_agent(rows, n, width).chunks(width).map(|c| c[k] as usize).collect()
    };
    let obs = ints(&r.observations);
    dict.set_item(
        "observation",
        (0..nm).map(|m| indices(py, &column(&obs, nm, m), &[n, t])).collect::<PyResult<Vec<_>>>()?,
    )?;
    let states = ints(&r.states);
    dict.set_item(
        "env_state",
        (0..nf).map(|f| indices(py, &column(&states, nf, f), &[n, t])).collect::<PyResult<Vec<_>>>()?,
    )?;
    let actions = ints(&r.actions);
    dict.set_item(
        "action",
        indices(py, &by_agent(&actions, n, nf).iter().map(|&x| x as usize).collect::<Vec<_>>(), &[n, t, nf])?,
    )?;
    dict.set_item("qpi", shaped(py, &by_agent(&r.q_pi, n, np), &[n, t, np])?)?;
    dict.set_item("neg_efe", shaped(py, &by_agent(&r.neg_efe, n, np), &[n, t, np])?)?;
    for (key, seq) in [("qs", &r.beliefs), ("empirical_prior", &r.empirical_priors)] {
        let per_factor = (0..nf)
            .map(|f| {
                let rows: Vec<Vec<f64>> = seq.iter().map(|q| q.factor(f)).collect();
                shaped(py, &by_agent(&rows, n, spec.num_states[f]), &[n, t, spec.num_states[f]])
            })
            .collect::<PyResult<Vec<_>>>()?;
        dict.set_item(key, per_factor)?;
    }
    Ok(dict)
}

/// A generative process for every agent of a batch (pymdp's `PymdpEnv`): A, B, D as for the agent.
#[pyclass(module = "uee._uee", frozen)]
pub struct BatchEnv {
    core: CoreEnv,
}

#[pymethods]
impl BatchEnv {
    #[new]
    #[allow(clippy::too_many_arguments)]
    fn new(
        batch: usize,
        num_obs: Vec<usize>,
        num_states: Vec<usize>,
        num_controls: Vec<usize>,
        a_dependencies: Vec<Vec<usize>>,
        b_dependencies: Vec<Vec<usize>>,
        a: Vec<Given<'_>>,
        b: Vec<Given<'_>>,
        d: Vec<Given<'_>>,
    ) -> PyResult<Self> {
        let core = CoreEnv {
            num_obs,
            num_states,
            num_controls,
            a_dependencies,
            b_dependencies,
            a: all("env A", &a, batch)?,
            b: all("env B", &b, batch)?,
            d: all("env D", &d, batch)?,
        };
        Ok(Self { core })
    }
}
