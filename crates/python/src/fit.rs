//! `uee.fit`: the application layer's fit job (`uee_app::fit`) from Python. Inputs come as
//! paths (files and folders, discovered by the job as `uee fit` discovers them) or as text (a
//! DataFrame as CSV); the fit runs with the GIL released, and the result is the typed fit,
//! handed over as the JSON of `fit.json`.

use pyo3::prelude::*;
use uee_app::fit::{self as jobs, FitInput, FitJob, Fitted};
use uee_app::inputs::SessionFileKind;
use uee_study::fit::{MatchFamily, Parameter};

use crate::study::{interruptible, write_whole};
use crate::{app_error, value_error};

/// A finished fit.
#[pyclass(module = "uee._uee", frozen)]
pub struct FitRun {
    fitted: Fitted,
}

/// One input: `("path", path)`, or `(origin, kind, text)` with kind `csv` or `jsonl`.
fn input(item: &Bound<'_, PyAny>) -> PyResult<FitInput> {
    if let Ok((tag, path)) = item.extract::<(String, std::path::PathBuf)>() {
        if tag == "path" {
            return Ok(FitInput::Path(path));
        }
    }
    let (origin, kind, text): (String, String, String) = item.extract()?;
    let kind = match kind.as_str() {
        "csv" => SessionFileKind::Csv,
        "jsonl" => SessionFileKind::JsonLines,
        other => return Err(value_error(format!("{origin}: unknown kind {other:?}; allowed: csv, jsonl"))),
    };
    Ok(FitInput::Text { origin, kind, text })
}

/// Fits `inputs`; `config` is a TOML file's path or text (`config_is_path`).
#[pyfunction]
#[pyo3(signature = (inputs, config=None, config_is_path=false, free=None, match_family=None, types=None,
                    compare=false, per_operator=false, start_embodiment=(1.0, 0.0, 0.0), starts=3, seed=2026,
                    threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn fit(
    py: Python<'_>,
    inputs: Vec<Bound<'_, PyAny>>,
    config: Option<String>,
    config_is_path: bool,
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
    let inputs = inputs.iter().map(input).collect::<PyResult<Vec<_>>>()?;
    let free =
        free.map(|names| Parameter::parse_list(&names)).transpose().map_err(|e| value_error(format!("free: {e}")))?;
    let match_family =
        match_family.map(MatchFamily::parse).transpose().map_err(|e| value_error(format!("match: {e}")))?;
    let (a, b, c) = start_embodiment;
    let job = FitJob {
        config: crate::config_source(config, config_is_path),
        free,
        match_family,
        types,
        compare,
        per_operator,
        start_embodiment: [a, b, c],
        starts,
        seed,
        threads,
        ..FitJob::new(inputs)
    };
    let cancel = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let job = FitJob { cancel: Some(cancel.clone()), ..job };
    let fitted = interruptible(py, &cancel, || jobs::fit(&job, |_| Ok(())))?.map_err(app_error)?;
    Ok(FitRun { fitted })
}

#[pymethods]
impl FitRun {
    /// The text of `fit.json`: the fit, its options and the comparison.
    fn json(&self) -> PyResult<String> {
        self.fitted.json().map_err(app_error)
    }

    /// The text of `fitted.toml`.
    fn fitted_toml(&self) -> String {
        self.fitted.fitted_toml()
    }

    /// The tables `uee fit` prints (estimates, comparison, starts, bins, operators).
    fn tables(&self) -> Vec<String> {
        self.fitted.tables().iter().map(|t| t.to_text()).collect()
    }

    /// What reading the inputs noticed (a torn last record skipped).
    fn notes(&self) -> Vec<String> {
        self.fitted.notes.clone()
    }

    #[getter]
    fn seconds(&self) -> f64 {
        self.fitted.seconds
    }

    /// Writes the files `uee fit` writes into `dir`, whole or not at all; returns the folder.
    fn write(&self, py: Python<'_>, dir: std::path::PathBuf) -> PyResult<String> {
        let command = format!("uee.fit({} inputs)", self.fitted.inputs.len());
        write_whole(py, dir, true, |out| {
            self.fitted.write(out, command, &mut std::io::sink()).map(|_| ()).map_err(|e| e.to_string())
        })
    }
}

/// `uee features`'s rows as CSV text for `recordings` (files or folders); `config` a TOML file's
/// path or text (`config_is_path`) with its `[signals]` table. Runs with the GIL released.
#[pyfunction]
#[pyo3(signature = (recordings, config, config_is_path=false, threads=None))]
pub fn features(
    py: Python<'_>,
    recordings: Vec<std::path::PathBuf>,
    config: String,
    config_is_path: bool,
    threads: Option<u16>,
) -> PyResult<String> {
    let job = uee_app::features::FeaturesJob {
        config: crate::config_source(Some(config), config_is_path),
        recordings,
        threads,
        figure_minute: None,
    };
    let set = py.detach(|| uee_app::features::features(&job)).map_err(app_error)?;
    Ok(set.csv())
}
