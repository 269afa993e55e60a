//! `uee._uee`: the native half of the Python package `uee`, a front end of the application layer
//! (`uee_app`: runs, reproductions, fits, simulations and live sessions are its jobs; this crate
//! adapts their arguments and converts their results). It also holds an engine built from NumPy
//! arrays (pymdp's object arrays, one array per modality or factor) and exposes the engine's
//! stateless calls; the pymdp-compatible `uee.Agent` (Python, `python/uee/agent.py`) keeps the
//! Agent's state around them. Every bad argument is a `ValueError` naming it; nothing panics
//! across into Python.

mod fit;
mod study;

use numpy::{PyArray1, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::Mutex;
use uee_aif::{
    Agent, AgentOptions, Beliefs, EdgePrior, InductiveOptions, InferenceOptions, MmpOptions, MmpPosterior, Model,
    ModelBuilder, Observation, Policy, PolicyEvaluation, SophisticatedOptions,
};

use uee_app::config::ConfigSource;
use uee_app::live::{self, LogTarget};
use uee_embodiment::{Ending, LiveSession};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A NumPy array as (shape, values in C order), checked finite.
fn tensor(what: &str, a: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let values: Vec<f64> = a.as_array().iter().copied().collect();
    if values.iter().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("{what} must be finite")));
    }
    Ok((a.shape().to_vec(), values))
}

fn beliefs(what: &str, q: Vec<PyReadonlyArrayDyn<'_, f64>>) -> PyResult<Beliefs> {
    let mut factors = Vec::with_capacity(q.len());
    for (f, x) in q.iter().enumerate() {
        let (shape, values) = tensor(&format!("{what}[{f}]"), x)?;
        if shape.len() != 1 {
            return Err(PyValueError::new_err(format!("{what}[{f}] must be 1-D, got shape {shape:?}")));
        }
        factors.push(values);
    }
    Ok(Beliefs::new(factors))
}

fn arrays<'py>(py: Python<'py>, q: &Beliefs) -> Vec<Bound<'py, PyArray1<f64>>> {
    flat_arrays(py, q.factors.clone())
}

/// Every array of a list (pymdp's object array), flat in C order: `what[k]` in messages.
fn flat_tensors(what: &str, x: &[PyReadonlyArrayDyn<'_, f64>]) -> PyResult<Vec<Vec<f64>>> {
    x.iter().enumerate().map(|(k, t)| Ok(tensor(&format!("{what}[{k}]"), t)?.1)).collect()
}

fn flat_arrays(py: Python<'_>, v: Vec<Vec<f64>>) -> Vec<Bound<'_, PyArray1<f64>>> {
    v.into_iter().map(|x| PyArray1::from_vec(py, x)).collect()
}

type Evaluation<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

fn evaluation(py: Python<'_>, eval: PolicyEvaluation) -> Evaluation<'_> {
    (PyArray1::from_vec(py, eval.q_pi), PyArray1::from_vec(py, eval.g))
}

/// A model and how to evaluate policies, fixed for the engine's life (pymdp's Agent arguments).
#[pyclass(module = "uee._uee", frozen)]
pub struct Engine {
    agent: Agent,
}

#[pymethods]
impl Engine {
    #[new]
    #[pyo3(signature = (a, a_factor_list, b, b_factor_list, c, d, policies, e=None, gamma=16.0,
        use_utility=true, use_states_info_gain=true, use_param_info_gain=false, pa=None, pb=None,
        num_iter=10, df_tol=0.001, h=None, ii_depth=10, ii_threshold=1.0/16.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        a: Vec<PyReadonlyArrayDyn<'_, f64>>,
        a_factor_list: Vec<Vec<usize>>,
        b: Vec<PyReadonlyArrayDyn<'_, f64>>,
        b_factor_list: Vec<Vec<usize>>,
        c: Vec<PyReadonlyArrayDyn<'_, f64>>,
        d: Vec<PyReadonlyArrayDyn<'_, f64>>,
        policies: Vec<Vec<Vec<usize>>>,
        e: Option<PyReadonlyArrayDyn<'_, f64>>,
        gamma: f64,
        use_utility: bool,
        use_states_info_gain: bool,
        use_param_info_gain: bool,
        pa: Option<Vec<PyReadonlyArrayDyn<'_, f64>>>,
        pb: Option<Vec<PyReadonlyArrayDyn<'_, f64>>>,
        num_iter: usize,
        df_tol: f64,
        h: Option<Vec<PyReadonlyArrayDyn<'_, f64>>>,
        ii_depth: usize,
        ii_threshold: f64,
    ) -> PyResult<Self> {
        let model = build_model(&a, &a_factor_list, &b, &b_factor_list, &c, &d)?;
        let counts = |what: &str, x: Option<Vec<PyReadonlyArrayDyn<'_, f64>>>| -> PyResult<Option<Vec<Vec<f64>>>> {
            x.map(|v| flat_tensors(what, &v)).transpose()
        };
        let inductive = match h {
            None => None,
            Some(h) => Some(InductiveOptions { h: flat_tensors("H", &h)?, depth: ii_depth, threshold: ii_threshold }),
        };
        let options = AgentOptions {
            policy_prior: e.map(|e| tensor("E", &e).map(|t| t.1)).transpose()?,
            gamma,
            use_utility,
            use_states_info_gain,
            use_param_info_gain,
            pa: counts("pA", pa)?,
            pb: counts("pB", pb)?,
            inference: InferenceOptions { num_iter, tolerance: df_tol },
            inductive,
            ..AgentOptions::new(policies.into_iter().map(|steps| Policy { steps }).collect())
        };
        let agent = Agent::new(model, options).map_err(value_error)?;
        Ok(Self { agent })
    }

    /// pymdp's `I` (backwards induction from H): per factor, rows of depth over states; `None`
    /// without inductive inference.
    fn inductive_reach(&self) -> Option<Vec<Vec<Vec<f64>>>> {
        self.agent.inductive().map(|i| i.reach.clone())
    }

    /// Posterior beliefs after one outcome per modality, from `prior` (pymdp's vanilla FPI).
    fn infer_states<'py>(
        &self,
        py: Python<'py>,
        obs: Vec<usize>,
        prior: Vec<PyReadonlyArrayDyn<'py, f64>>,
    ) -> PyResult<Vec<Bound<'py, PyArray1<f64>>>> {
        let prior = beliefs("prior", prior)?;
        let q = py.detach(|| self.agent.infer_states(&obs, &prior)).map_err(value_error)?;
        Ok(arrays(py, &q))
    }

    /// The same with a distribution over each modality's outcomes (`distr_obs=True`).
    fn infer_states_distributional<'py>(
        &self,
        py: Python<'py>,
        obs: Vec<PyReadonlyArrayDyn<'py, f64>>,
        prior: Vec<PyReadonlyArrayDyn<'py, f64>>,
    ) -> PyResult<Vec<Bound<'py, PyArray1<f64>>>> {
        let obs = beliefs("observation", obs)?.factors;
        let prior = beliefs("prior", prior)?;
        let q = self.agent.infer_states_distributional(&obs, &prior).map_err(value_error)?;
        Ok(arrays(py, &q))
    }

    /// Beliefs one step ahead under one action per factor.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        qs: Vec<PyReadonlyArrayDyn<'py, f64>>,
        actions: Vec<usize>,
    ) -> PyResult<Vec<Bound<'py, PyArray1<f64>>>> {
        let q = self.agent.predict(&beliefs("qs", qs)?, &actions).map_err(value_error)?;
        Ok(arrays(py, &q))
    }

    /// `(q_pi, G)` from beliefs `qs`.
    fn infer_policies<'py>(&self, py: Python<'py>, qs: Vec<PyReadonlyArrayDyn<'py, f64>>) -> PyResult<Evaluation<'py>> {
        let q = beliefs("qs", qs)?;
        let eval = py.detach(|| self.agent.infer_policies(&q)).map_err(value_error)?;
        Ok(evaluation(py, eval))
    }

    /// `(q_pi, G)` of a sophisticated-inference search from beliefs `qs`.
    fn infer_policies_sophisticated<'py>(
        &self,
        py: Python<'py>,
        qs: Vec<PyReadonlyArrayDyn<'py, f64>>,
        horizon: usize,
        policy_prune_threshold: f64,
        state_prune_threshold: f64,
        prune_penalty: f64,
    ) -> PyResult<Evaluation<'py>> {
        let q = beliefs("qs", qs)?;
        let options = SophisticatedOptions { horizon, policy_prune_threshold, state_prune_threshold, prune_penalty };
        let eval = py.detach(|| self.agent.infer_policies_sophisticated(&q, &options)).map_err(value_error)?;
        Ok(evaluation(py, eval))
    }

    /// MMP over a window: `obs` (outcome lists, or distribution lists when `distributional`),
    /// the actions between them, the edge prior (one belief, or one per policy). Returns
    /// `(qs[policy][t][factor], F)`.
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn infer_states_mmp<'py>(
        &self,
        py: Python<'py>,
        obs: Vec<Bound<'py, PyAny>>,
        distributional: bool,
        actions: Vec<Vec<usize>>,
        prior: Vec<Vec<PyReadonlyArrayDyn<'py, f64>>>,
        per_policy: bool,
        num_iter: usize,
        grad_descent: bool,
        tau: f64,
    ) -> PyResult<(Vec<Vec<Vec<Bound<'py, PyArray1<f64>>>>>, Bound<'py, PyArray1<f64>>)> {
        let observations = obs
            .iter()
            .map(|o| {
                Ok(if distributional {
                    let d: Vec<PyReadonlyArrayDyn<'py, f64>> = o.extract()?;
                    Observation::Distributions(beliefs("observation", d)?.factors)
                } else {
                    Observation::Outcomes(o.extract()?)
                })
            })
            .collect::<PyResult<Vec<_>>>()?;
        let mut priors = prior.into_iter().map(|p| beliefs("latest_belief", p)).collect::<PyResult<Vec<_>>>()?;
        let edge = if per_policy {
            EdgePrior::PerPolicy(priors)
        } else {
            EdgePrior::Shared(priors.pop().ok_or_else(|| PyValueError::new_err("latest_belief is empty"))?)
        };
        let options = MmpOptions { num_iter, grad_descent, tau };
        let posterior =
            py.detach(|| self.agent.infer_states_mmp(&observations, &actions, &edge, &options)).map_err(value_error)?;
        let qs = posterior.qs.iter().map(|seq| seq.iter().map(|q| arrays(py, q)).collect()).collect();
        Ok((qs, PyArray1::from_vec(py, posterior.f)))
    }

    /// MMP policy evaluation from `qs[policy][t][factor]` and `F`: `(q_pi, G)`.
    fn infer_policies_mmp<'py>(
        &self,
        py: Python<'py>,
        qs: Vec<Vec<Vec<PyReadonlyArrayDyn<'py, f64>>>>,
        f: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Evaluation<'py>> {
        let qs = qs
            .into_iter()
            .map(|seq| seq.into_iter().map(|q| beliefs("qs", q)).collect::<PyResult<Vec<_>>>())
            .collect::<PyResult<Vec<_>>>()?;
        let posterior = MmpPosterior { qs, f: tensor("F", &f)?.1 };
        let eval = py.detach(|| self.agent.infer_policies_mmp(&posterior)).map_err(value_error)?;
        Ok(evaluation(py, eval))
    }

    /// This engine with the A of the modalities `which` replaced by `a`'s (every modality's array
    /// given, as `Engine(...)` takes them) and, where it keeps pA, its counts by `pa`'s: what
    /// building an engine again from the new arrays gives, without building it.
    #[pyo3(signature = (which, a, pa=None))]
    fn with_likelihoods(
        &self,
        which: Vec<usize>,
        a: Vec<PyReadonlyArrayDyn<'_, f64>>,
        pa: Option<Vec<PyReadonlyArrayDyn<'_, f64>>>,
    ) -> PyResult<Engine> {
        let a = flat_tensors("A", &a)?;
        let pa = pa.map(|pa| flat_tensors("pA", &pa)).transpose()?;
        let mut agent = self.agent.clone();
        agent.set_likelihoods(&which, &a, pa.as_deref()).map_err(value_error)?;
        Ok(Engine { agent })
    }

    /// pymdp's `update_A` counts: pA after `obs` (outcomes) under beliefs `qs`.
    fn update_a<'py>(
        &self,
        py: Python<'py>,
        pa: Vec<PyReadonlyArrayDyn<'py, f64>>,
        obs: Vec<usize>,
        qs: Vec<PyReadonlyArrayDyn<'py, f64>>,
        lr: f64,
        modalities: Option<Vec<usize>>,
    ) -> PyResult<Vec<Bound<'py, PyArray1<f64>>>> {
        let pa = flat_tensors("pA", &pa)?;
        let q = beliefs("qs", qs)?;
        let out = uee_aif::update_likelihood(self.agent.model(), &pa, &obs, &q, lr, modalities.as_deref())
            .map_err(value_error)?;
        Ok(flat_arrays(py, out))
    }

    /// pymdp's `update_A` counts after a distribution over each modality's outcomes.
    fn update_a_distributional<'py>(
        &self,
        py: Python<'py>,
        pa: Vec<PyReadonlyArrayDyn<'py, f64>>,
        obs: Vec<PyReadonlyArrayDyn<'py, f64>>,
        qs: Vec<PyReadonlyArrayDyn<'py, f64>>,
        lr: f64,
        modalities: Option<Vec<usize>>,
    ) -> PyResult<Vec<Bound<'py, PyArray1<f64>>>> {
        let pa = flat_tensors("pA", &pa)?;
        let obs = beliefs("observation", obs)?.factors;
        let q = beliefs("qs", qs)?;
        let out =
            uee_aif::update_likelihood_distributional(self.agent.model(), &pa, &obs, &q, lr, modalities.as_deref())
                .map_err(value_error)?;
        Ok(flat_arrays(py, out))
    }

    /// pymdp's `update_B` counts: pB after moving from `qs_prev` to `qs` under `actions`.
    #[allow(clippy::too_many_arguments)]
    fn update_b<'py>(
        &self,
        py: Python<'py>,
        pb: Vec<PyReadonlyArrayDyn<'py, f64>>,
        actions: Vec<usize>,
        qs: Vec<PyReadonlyArrayDyn<'py, f64>>,
        qs_prev: Vec<PyReadonlyArrayDyn<'py, f64>>,
        lr: f64,
        factors: Option<Vec<usize>>,
    ) -> PyResult<Vec<Bound<'py, PyArray1<f64>>>> {
        let pb = flat_tensors("pB", &pb)?;
        let (q, prev) = (beliefs("qs", qs)?, beliefs("qs_prev", qs_prev)?);
        let out = uee_aif::update_transitions(self.agent.model(), &pb, &actions, &q, &prev, lr, factors.as_deref())
            .map_err(value_error)?;
        Ok(flat_arrays(py, out))
    }
}

/// The model from pymdp's arrays, each checked against its full shape.
fn build_model(
    a: &[PyReadonlyArrayDyn<'_, f64>],
    a_factor_list: &[Vec<usize>],
    b: &[PyReadonlyArrayDyn<'_, f64>],
    b_factor_list: &[Vec<usize>],
    c: &[PyReadonlyArrayDyn<'_, f64>],
    d: &[PyReadonlyArrayDyn<'_, f64>],
) -> PyResult<Model> {
    if a_factor_list.len() != a.len() || b_factor_list.len() != b.len() || c.len() != a.len() || d.len() != b.len() {
        return Err(PyValueError::new_err(format!(
            "{} A, {} A_factor_list, {} C; {} B, {} B_factor_list, {} D: A, A_factor_list and C need one entry per modality, B, B_factor_list and D one per factor",
            a.len(), a_factor_list.len(), c.len(), b.len(), b_factor_list.len(), d.len()
        )));
    }
    let mut builder = ModelBuilder::new();
    let mut num_states = Vec::with_capacity(b.len());
    let mut transitions = Vec::with_capacity(b.len());
    for (f, x) in b.iter().enumerate() {
        let (shape, values) = tensor(&format!("B[{f}]"), x)?;
        if shape.len() < 3 {
            return Err(PyValueError::new_err(format!(
                "B[{f}] must have axes [next, dependencies..., control], got shape {shape:?}"
            )));
        }
        builder = builder.factor(&format!("f{f}"), shape[0], shape[shape.len() - 1]);
        num_states.push(shape[0]);
        transitions.push((shape, values));
    }
    let dims = |what: String, deps: &[usize]| -> PyResult<Vec<usize>> {
        deps.iter()
            .map(|&g| {
                num_states.get(g).copied().ok_or_else(|| {
                    PyValueError::new_err(format!("{what}: factor {g} does not exist ({} factors)", num_states.len()))
                })
            })
            .collect()
    };
    for (f, (shape, values)) in transitions.into_iter().enumerate() {
        let want = dims(format!("B_factor_list[{f}]"), &b_factor_list[f])?;
        if shape[1..shape.len() - 1] != want[..] {
            return Err(PyValueError::new_err(format!(
                "B[{f}] has shape {shape:?}; B_factor_list[{f}] = {:?} needs [{}, {want:?}..., controls]",
                b_factor_list[f], shape[0]
            )));
        }
        builder = builder.transition_indexed(f, &b_factor_list[f], values);
    }
    for (m, x) in a.iter().enumerate() {
        let (shape, values) = tensor(&format!("A[{m}]"), x)?;
        let want = dims(format!("A_factor_list[{m}]"), &a_factor_list[m])?;
        if shape.is_empty() || shape[1..] != want[..] {
            return Err(PyValueError::new_err(format!(
                "A[{m}] has shape {shape:?}; A_factor_list[{m}] = {:?} needs [outcomes, {want:?}...]",
                a_factor_list[m]
            )));
        }
        let name = format!("m{m}");
        builder = builder.likelihood_indexed(&name, shape[0], &a_factor_list[m], values);
        let (c_shape, c_values) = tensor(&format!("C[{m}]"), &c[m])?;
        builder = match c_shape.len() {
            1 => builder.preference(&name, c_values),
            2 => builder.preference_over_time(&name, c_shape[1], c_values),
            _ => {
                return Err(PyValueError::new_err(format!(
                    "C[{m}] must be 1-D or [outcomes, time], got shape {c_shape:?}"
                )))
            }
        };
    }
    for (f, x) in d.iter().enumerate() {
        builder = builder.initial(&format!("f{f}"), tensor(&format!("D[{f}]"), x)?.1);
    }
    builder.build().map_err(value_error)
}

/// `construct_policies(num_states, num_controls, policy_len, control_fac_idx)` in pymdp's order.
#[pyfunction]
#[pyo3(signature = (num_states, num_controls, policy_len=1, control_fac_idx=None))]
fn construct_policies(
    num_states: Vec<usize>,
    num_controls: Option<Vec<usize>>,
    policy_len: usize,
    control_fac_idx: Option<Vec<usize>>,
) -> PyResult<Vec<Vec<Vec<usize>>>> {
    let policies =
        uee_aif::construct_policies(&num_states, num_controls.as_deref(), policy_len, control_fac_idx.as_deref())
            .map_err(value_error)?;
    Ok(policies.into_iter().map(|p| p.steps).collect())
}

/// An application-layer error as Python raises it: a `ValueError` naming the argument, file,
/// line or key (a failed write to a stream, an `OSError`).
fn app_error(e: uee_app::Error) -> PyErr {
    match e {
        uee_app::Error::Output(io) => io.into(),
        uee_app::Error::NotFound(m) => pyo3::exceptions::PyFileNotFoundError::new_err(m),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// A configuration given to Python as a TOML file's path or as its text.
fn config_source(config: Option<String>, is_path: bool) -> ConfigSource {
    match config {
        None => ConfigSource::Default,
        Some(path) if is_path => ConfigSource::File(path.into()),
        Some(text) => ConfigSource::Text { text, origin: "config".into() },
    }
}

/// One live session: the application layer's (`uee_app::live`), as `uee control` runs it. It
/// can be driven from any thread (a device SDK's callback, an executor's worker): the session
/// is behind a lock, one line at a time.
#[pyclass(module = "uee._uee", frozen)]
pub struct Live {
    session: Mutex<(LiveSession, usize)>,
}

impl Live {
    fn session(&self) -> std::sync::MutexGuard<'_, (LiveSession, usize)> {
        self.session.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

#[pymethods]
impl Live {
    /// `config`: a `uee control --config` file's path (`config_is_path`) or TOML text (None: the
    /// paper's UEE); `log`: the session log to write, refused if it exists unless `overwrite`,
    /// and always while another session holds it.
    #[new]
    #[pyo3(signature = (config=None, log=None, overwrite=false, config_is_path=false))]
    fn new(
        config: Option<String>,
        log: Option<std::path::PathBuf>,
        overwrite: bool,
        config_is_path: bool,
    ) -> PyResult<Self> {
        let log = log.map(|path| LogTarget { path, overwrite });
        let session = live::open(&config_source(config, config_is_path), log.as_ref()).map_err(app_error)?;
        Ok(Self { session: Mutex::new((session, 0)) })
    }

    /// One input line (a JSON object, as `uee control` reads): the decision as JSON, and the
    /// reason when the line was rejected (the setting then held).
    fn step(&self, py: Python<'_>, line: &str) -> PyResult<(String, Option<String>)> {
        py.detach(|| {
            let mut guard = self.session();
            let (session, lines) = &mut *guard;
            if session.is_closed() {
                return Err("the session is closed".to_string());
            }
            *lines += 1;
            let mut bytes = line.as_bytes();
            let parsed = uee_embodiment::read_line(&mut bytes).map_err(|e| e.to_string())?;
            let parsed = parsed.ok_or_else(|| "an empty line".to_string())?;
            let step = session.step(*lines, &parsed).map_err(|e| e.to_string())?;
            session.delivered();
            let text = serde_json::to_string(&step.output).map_err(|e| e.to_string())?;
            Ok((text, step.rejected.map(|b| b.to_string())))
        })
        .map_err(PyValueError::new_err)
    }

    /// Ends the session (the log's summary record); returns the summary as JSON.
    fn close(&self, py: Python<'_>) -> PyResult<String> {
        py.detach(|| {
            let mut guard = self.session();
            let session = &mut guard.0;
            if session.is_closed() {
                return Err("the session is closed".to_string());
            }
            let (summary, written) = session.close(Ending::EndOfInput, "end of input");
            written.map_err(|e| e.to_string())?;
            serde_json::to_string(&summary).map_err(|e| e.to_string())
        })
        .map_err(PyValueError::new_err)
    }
}

impl Drop for Live {
    /// A session whose object goes away unclosed still ends with its summary record, on
    /// whichever thread drops it.
    fn drop(&mut self) {
        let session = &mut self.session.get_mut().unwrap_or_else(|poisoned| poisoned.into_inner()).0;
        if !session.is_closed() {
            let _ = session.close(Ending::EndOfInput, "the Python object was released without close()");
        }
    }
}

/// Re-runs a session log (as `uee replay`): the summary as JSON, or a `ValueError` naming the
/// first line that differs.
#[pyfunction]
fn replay(path: std::path::PathBuf) -> PyResult<String> {
    let verified = live::replay(&path).map_err(app_error)?;
    serde_json::to_string(&verified.summary).map_err(value_error)
}

#[pymodule]
fn _uee(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Engine>()?;
    m.add_class::<Live>()?;
    m.add_class::<study::Run>()?;
    m.add_function(wrap_pyfunction!(study::run, m)?)?;
    m.add_class::<study::Reproduction>()?;
    m.add_function(wrap_pyfunction!(study::reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(study::simulate, m)?)?;
    m.add_class::<fit::FitRun>()?;
    m.add_function(wrap_pyfunction!(fit::fit, m)?)?;
    m.add_function(wrap_pyfunction!(replay, m)?)?;
    m.add_function(wrap_pyfunction!(construct_policies, m)?)?;
    Ok(())
}
