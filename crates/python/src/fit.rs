//! `uee.fit`: `uee fit` from Python. Sessions come in as text (files read by the Python side, a
//! DataFrame as CSV), the fit runs with the GIL released, and the result is the typed fit of the
//! study crate, handed over as the JSON of `fit.json`.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use uee_embodiment::{LiveConfig, LiveController};
use uee_report::files;
use uee_report::fit as report;
use uee_study::fit::{data, Fit, FitOptions, FitRequest, MatchFamily, Parameter};

use crate::study::{check_threads, write_whole};

/// A finished fit.
#[pyclass(module = "uee._uee", frozen)]
pub struct FitRun {
    fits: Vec<Fit>,
    options: FitOptions,
    config: LiveConfig,
    inputs: Vec<String>,
    threads: Option<u16>,
    seconds: f64,
}

/// Fits `inputs` (`(origin, kind, text)`: kind `csv` or `jsonl`, a session log being JSON lines).
#[pyfunction]
#[pyo3(signature = (inputs, config=None, free=None, match_family=None, types=None, compare=false,
                    per_operator=false, start_embodiment=(1.0, 0.0, 0.0), starts=3, seed=2026, threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn fit(
    py: Python<'_>,
    inputs: Vec<(String, String, String)>,
    config: Option<&str>,
    free: Option<Vec<String>>,
    match_family: Option<&str>,
    types: Option<usize>,
    compare: bool,
    per_operator: bool,
    start_embodiment: (f64, f64, f64),
    starts: usize,
    seed: u64,
    threads: Option<u16>,
) -> PyResult<FitRun> {
    check_threads(threads)?;
    let config: LiveConfig = match config {
        None => LiveConfig::default(),
        Some(text) => toml::from_str(text).map_err(|e| PyValueError::new_err(format!("config: {e}")))?,
    };
    // The checks of `uee control`, so that what is fitted can be driven live.
    LiveController::new(config.clone()).map_err(|e| PyValueError::new_err(format!("config: {e}")))?;
    let free = match free {
        Some(names) => Parameter::parse_list(&names).map_err(|e| PyValueError::new_err(format!("free: {e}")))?,
        None => Parameter::default_free(),
    };
    let match_family =
        match_family.map(MatchFamily::parse).transpose().map_err(|e| PyValueError::new_err(format!("match: {e}")))?;
    if starts == 0 || starts > 100 {
        return Err(PyValueError::new_err(format!("starts: {starts}; allowed: 1 to 100")));
    }
    let (a, b, c) = start_embodiment;
    let request = FitRequest {
        controller: config.controller.clone(),
        match_family,
        types,
        compare,
        per_operator,
        options: FitOptions { free, start_embodiment: [a, b, c], starts, seed, ..FitOptions::default() },
    };
    request.base().map_err(|e| PyValueError::new_err(format!("config: {e}")))?;
    let calibration = config.calibration;
    let origins: Vec<String> = inputs.iter().map(|(origin, _, _)| origin.clone()).collect();
    let t0 = std::time::Instant::now();
    let fits = py
        .detach(|| -> Result<Vec<Fit>, String> {
            let mut loaded = Vec::new();
            for (origin, kind, text) in &inputs {
                let l = match kind.as_str() {
                    "csv" => data::read_csv(text, origin, calibration.as_ref()),
                    "jsonl" => data::read_json_lines(text, origin, calibration.as_ref()),
                    other => return Err(format!("{origin}: unknown kind {other:?}; allowed: csv, jsonl")),
                }
                .map_err(|e| e.to_string())?;
                loaded.push((origin.clone(), l));
            }
            let data = data::combine(loaded).map_err(|e| e.to_string())?;
            let pool = pool(threads)?;
            pool.install(|| request.run(&data)).map_err(|e| e.to_string())
        })
        .map_err(PyValueError::new_err)?;
    Ok(FitRun { fits, options: request.options, config, inputs: origins, threads, seconds: t0.elapsed().as_secs_f64() })
}

fn pool(threads: Option<u16>) -> Result<std::sync::Arc<uee_study::ThreadPool>, String> {
    uee_study::thread_pool(threads.map(usize::from)).map_err(|e| e.to_string())
}

#[pymethods]
impl FitRun {
    /// The text of `fit.json`: the fit, its options and the comparison.
    fn json(&self) -> PyResult<String> {
        let file = report::FitFile {
            uee_version: env!("CARGO_PKG_VERSION"),
            inputs: &self.inputs,
            options: &self.options,
            fit: &self.fits[0],
            comparison: report::comparison(&self.fits),
        };
        serde_json::to_string(&file).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The text of `fitted.toml`.
    fn fitted_toml(&self) -> String {
        report::fitted_toml(&self.fits[0], &self.config.controller, self.config.calibration, &self.inputs)
    }

    /// The tables `uee fit` prints (estimates, comparison, starts, bins, operators).
    fn tables(&self) -> Vec<String> {
        report::tables(&self.fits).iter().map(|t| t.to_text()).collect()
    }

    #[getter]
    fn seconds(&self) -> f64 {
        self.seconds
    }

    /// Writes the files `uee fit` writes into `dir`, whole or not at all; returns the folder.
    fn write(&self, py: Python<'_>, dir: std::path::PathBuf) -> PyResult<String> {
        let params = files::run_params(format!("uee.fit({} inputs)", self.inputs.len()), self.threads, self.seconds);
        let run = report::FitRun {
            fits: &self.fits,
            options: &self.options,
            base: &self.config.controller,
            calibration: self.config.calibration,
            inputs: &self.inputs,
            params,
        };
        write_whole(py, dir, |out| {
            report::write_fit(out, &run, &mut std::io::sink()).map(|_| ()).map_err(|e| e.to_string())
        })
    }
}
