//! `uee._uee`: the native half of the Python package `uee`, a front end of the application layer
//! (`uee_app`: runs, reproductions, fits, simulations and live sessions are its jobs; this crate
//! adapts their arguments and converts their results). It also holds pymdp's legacy Agent state
//! machine, the engine's `StatefulAgent` built from NumPy arrays (`agent`), which the
//! pymdp-compatible `uee.Agent` (`python/uee/agent.py`) wraps. Every bad argument is a `ValueError` naming it; nothing panics
//! across into Python.

mod agent;
mod batch;
mod fit;
mod signals;
mod snapshot;
mod study;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use uee_app::config::ConfigSource;
use uee_app::live::{self, LogTarget};
use uee_embodiment::{Ending, LiveSession};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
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

/// What pymdp's legacy `Agent` constructor makes of what a script leaves out
/// (`uee_aif::defaults`), as the attributes `uee.Agent` keeps.
#[pyclass(module = "uee._uee", frozen)]
pub struct AgentDefaults {
    #[pyo3(get)]
    num_controls: Vec<usize>,
    #[pyo3(get)]
    control_fac_idx: Vec<usize>,
    #[pyo3(get, name = "A_factor_list")]
    a_factor_list: Vec<Vec<usize>>,
    #[pyo3(get, name = "B_factor_list")]
    b_factor_list: Vec<Vec<usize>>,
    #[pyo3(get, name = "A_modality_list")]
    a_modality_list: Vec<Vec<usize>>,
    #[pyo3(get)]
    factorized: bool,
    #[pyo3(get)]
    policies: Option<Vec<Vec<Vec<usize>>>>,
    #[pyo3(get, name = "C")]
    c: Vec<Vec<f64>>,
    #[pyo3(get, name = "D")]
    d: Vec<Vec<f64>>,
    #[pyo3(get, name = "E")]
    e: Vec<f64>,
    #[pyo3(get, name = "use_BMA")]
    use_bma: bool,
    #[pyo3(get)]
    policy_sep_prior: bool,
    #[pyo3(get)]
    inference_horizon: usize,
    inference_params: uee_aif::defaults::InferenceParams,
}

#[pymethods]
impl AgentDefaults {
    /// pymdp's `inference_params` for the algorithm, as its constructor sets them.
    #[getter]
    fn inference_params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        use uee_aif::defaults::InferenceParams;
        let out = pyo3::types::PyDict::new(py);
        match self.inference_params {
            InferenceParams::Vanilla { num_iter, df, df_tol, compute_vfe } => {
                out.set_item("num_iter", num_iter)?;
                out.set_item("dF", df)?;
                out.set_item("dF_tol", df_tol)?;
                out.set_item("compute_vfe", compute_vfe)?;
            }
            InferenceParams::Mmp { num_iter, grad_descent, tau } => {
                out.set_item("num_iter", num_iter)?;
                out.set_item("grad_descent", grad_descent)?;
                out.set_item("tau", tau)?;
            }
        }
        Ok(out)
    }
}

/// `agent_defaults(num_obs, num_states, b_actions, ...)`: the constructor's defaults, each
/// argument as the script gave it (`None`: left out); a `ValueError` names the one that cannot be.
#[pyfunction]
#[pyo3(signature = (num_obs, num_states, b_actions, num_controls=None, control_fac_idx=None, policies=None,
    policy_len=1, a_factor_list=None, b_factor_list=None, pd=None, inference_algo="VANILLA", inference_horizon=1,
    use_bma=true, policy_sep_prior=false))]
#[allow(clippy::too_many_arguments)]
fn agent_defaults(
    num_obs: Vec<usize>,
    num_states: Vec<usize>,
    b_actions: Vec<usize>,
    num_controls: Option<Vec<usize>>,
    control_fac_idx: Option<Vec<usize>>,
    policies: Option<Vec<Vec<Vec<usize>>>>,
    policy_len: usize,
    a_factor_list: Option<Vec<Vec<usize>>>,
    b_factor_list: Option<Vec<Vec<usize>>>,
    pd: Option<Vec<Vec<f64>>>,
    inference_algo: Option<&str>,
    inference_horizon: usize,
    use_bma: bool,
    policy_sep_prior: bool,
) -> PyResult<AgentDefaults> {
    use uee_aif::defaults::{Algorithm, Given};
    let algorithm = match inference_algo.unwrap_or("VANILLA") {
        "VANILLA" => Algorithm::Vanilla,
        "MMP" => Algorithm::Mmp { horizon: inference_horizon },
        other => return Err(value_error(format!("inference_algo must be 'VANILLA' or 'MMP', got {other:?}"))),
    };
    let given = Given {
        num_obs: &num_obs,
        num_states: &num_states,
        b_actions: &b_actions,
        num_controls: num_controls.as_deref(),
        control_fac_idx: control_fac_idx.as_deref(),
        policies: policies.as_deref(),
        policy_len,
        a_factor_list: a_factor_list.as_deref(),
        b_factor_list: b_factor_list.as_deref(),
        pd: pd.as_deref(),
        algorithm,
        use_bma,
        policy_sep_prior,
    };
    let d = uee_aif::Defaults::resolve(&given).map_err(value_error)?;
    Ok(AgentDefaults {
        num_controls: d.num_controls,
        control_fac_idx: d.control_fac_idx,
        a_factor_list: d.a_factor_list,
        b_factor_list: d.b_factor_list,
        a_modality_list: d.a_modality_list,
        factorized: d.factorized,
        policies: d.policies,
        c: d.c,
        d: d.d,
        e: d.e,
        use_bma: d.use_bma,
        policy_sep_prior: d.policy_sep_prior,
        inference_horizon: d.inference_horizon,
        inference_params: d.inference_params,
    })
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
    session: Arc<Mutex<LiveSession>>,
    /// Input lines so far (counted under the session's lock).
    lines: AtomicUsize,
    /// The session's dashboard, served until the object goes away.
    view: Option<uee_app::dashboard::Dashboard>,
}

impl Live {
    fn session(&self) -> std::sync::MutexGuard<'_, LiveSession> {
        live::lock(&self.session)
    }
}

#[pymethods]
impl Live {
    /// `config`: a `uee control --config` file's path (`config_is_path`) or TOML text (None: the
    /// paper's UEE); `log`: the session log to write, refused if it exists unless `overwrite`,
    /// and always while another session holds it; `dashboard`: serve the session's dashboard
    /// at this address and port (`127.0.0.1:0`: loopback, a free port).
    #[new]
    #[pyo3(signature = (config=None, log=None, overwrite=false, config_is_path=false, dashboard=None))]
    fn new(
        config: Option<String>,
        log: Option<std::path::PathBuf>,
        overwrite: bool,
        config_is_path: bool,
        dashboard: Option<String>,
    ) -> PyResult<Self> {
        let log = log.map(|path| LogTarget { path, overwrite });
        let addr =
            dashboard.as_deref().map(|a| uee_app::dashboard::parse_addr(Some(a))).transpose().map_err(app_error)?;
        let session = live::open(&config_source(config, config_is_path), log.as_ref()).map_err(app_error)?;
        let session = Arc::new(Mutex::new(session));
        let view = match addr {
            Some(addr) => {
                let closing = Arc::clone(&session);
                let (view, _) = uee_app::dashboard::attach(
                    &session,
                    addr,
                    Box::new(uee_app::dashboard::wall_clock),
                    // The page's end closes the session: the next line is refused.
                    Box::new(move || {
                        let _ = live::end(&mut live::lock(&closing), Ending::Ended, "ended from the dashboard".into());
                    }),
                )
                .map_err(app_error)?;
                Some(view)
            }
            None => None,
        };
        Ok(Self { session, lines: AtomicUsize::new(0), view })
    }

    /// The dashboard's URL (with its token), if it serves one.
    #[getter]
    fn dashboard_url(&self) -> Option<String> {
        self.view.as_ref().map(|v| v.url().to_string())
    }

    /// One input line (a JSON object, as `uee control` reads): the decisions as JSON (one for a
    /// per-second line, one for each step a raw sample closes), and the reason when the line was
    /// rejected (the setting then held, one decision saying so). The whole string is the line
    /// (one trailing newline aside): text that is not one object, or that Python holds but UTF-8
    /// cannot (a lone surrogate), is a rejected line like any other, logged as its bytes.
    fn step(&self, py: Python<'_>, line: &Bound<'_, pyo3::types::PyString>) -> PyResult<(Vec<String>, Option<String>)> {
        let mut bytes: Vec<u8> = match line.to_cow() {
            Ok(text) => text.as_bytes().to_vec(),
            Err(_) => line.call_method1("encode", ("utf-8", "surrogatepass"))?.extract()?,
        };
        if bytes.last() == Some(&b'\n') {
            bytes.pop();
            if bytes.last() == Some(&b'\r') {
                bytes.pop();
            }
        }
        let parsed = if bytes.len() > uee_embodiment::MAX_LINE_BYTES {
            uee_embodiment::Line::TooLong { bytes: bytes.len() }
        } else {
            uee_embodiment::Line::Bytes(bytes)
        };
        py.detach(|| {
            let mut session = self.session();
            if session.is_closed() {
                return Err("the session is closed".to_string());
            }
            if parsed.is_blank() {
                return Err("an empty line".to_string());
            }
            let n = self.lines.fetch_add(1, Ordering::SeqCst) + 1;
            let step = session.step(n, &parsed).map_err(|e| e.to_string())?;
            let mut texts = Vec::with_capacity(step.outputs.len());
            for output in &step.outputs {
                texts.push(serde_json::to_string(output).map_err(|e| e.to_string())?);
                session.delivered();
            }
            Ok((texts, step.rejected.map(|b| b.to_string())))
        })
        .map_err(PyValueError::new_err)
    }

    /// Whether the session takes raw samples (its configuration has `[signals]`).
    #[getter]
    fn takes_samples(&self) -> bool {
        self.session().controller().takes_samples()
    }

    /// Ends the session (the log's summary record); returns the summary as JSON.
    fn close(&self, py: Python<'_>) -> PyResult<String> {
        py.detach(|| {
            let mut session = self.session();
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
        let mut session = live::lock(&self.session);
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
    m.add_class::<agent::StatefulAgent>()?;
    m.add_class::<batch::BatchAgent>()?;
    m.add_class::<batch::BatchEnv>()?;
    m.add_class::<snapshot::Snapshot>()?;
    m.add_class::<Live>()?;
    m.add_class::<study::Run>()?;
    m.add_function(wrap_pyfunction!(study::run, m)?)?;
    m.add_class::<study::Reproduction>()?;
    m.add_function(wrap_pyfunction!(study::reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(study::simulate, m)?)?;
    m.add_class::<fit::FitRun>()?;
    m.add_function(wrap_pyfunction!(fit::fit, m)?)?;
    m.add_function(wrap_pyfunction!(fit::features, m)?)?;
    m.add_function(wrap_pyfunction!(replay, m)?)?;
    m.add_function(wrap_pyfunction!(construct_policies, m)?)?;
    m.add_class::<AgentDefaults>()?;
    m.add_function(wrap_pyfunction!(agent_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(signals::degrees, m)?)?;
    m.add_function(wrap_pyfunction!(signals::velocities, m)?)?;
    m.add_function(wrap_pyfunction!(signals::ivt, m)?)?;
    m.add_function(wrap_pyfunction!(signals::idt, m)?)?;
    m.add_function(wrap_pyfunction!(signals::blinks, m)?)?;
    Ok(())
}
