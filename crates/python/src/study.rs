//! `uee.run`: an experiment (the TOML of `uee run`) run in the engine with the GIL released, its
//! per-operator outcomes as NumPy arrays, its analysis files and tables, and `write(dir)`, which
//! writes exactly the files `uee run` writes.

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use uee_app::experiments::{self as jobs, Loaded, Quiet, Ran, RunJob, Watch};
use uee_app::simulate::SimulateJob;
use uee_embodiment::factor;
use uee_report::analyses::{self, AnalysisOutput};
use uee_report::{files, OutputDir};
use uee_study::ScenarioResult;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::{app_error, value_error};

/// Runs `work` on another thread with the GIL released, checking for Ctrl-C (and any other
/// pending signal) every 50 ms; on one, sets `cancel`, waits for the work to stop and raises
/// the signal's exception (KeyboardInterrupt).
pub(crate) fn interruptible<T: Send>(
    py: Python<'_>,
    cancel: &AtomicBool,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    std::thread::scope(|scope| {
        let handle = scope.spawn(work);
        loop {
            let finished = py.detach(|| {
                let t0 = std::time::Instant::now();
                while !handle.is_finished() && t0.elapsed() < std::time::Duration::from_millis(50) {
                    std::thread::sleep(std::time::Duration::from_millis(2));
                }
                handle.is_finished()
            });
            if finished {
                break;
            }
            if let Err(e) = py.check_signals() {
                cancel.store(true, Ordering::Relaxed);
                let _ = py.detach(|| handle.join());
                return Err(e);
            }
        }
        handle.join().map_err(|_| PyValueError::new_err("the run stopped on an internal error"))
    })
}

/// The outcome metrics of every session, in the order `outcomes` returns them.
const METRICS: [&str; 8] =
    ["e_last60", "e_all", "success", "switches", "low_gain", "mid_gain_last60", "matched_last60", "t_matched"];

/// Each metric's name and its values over operators.
type Metrics<'py> = Vec<(&'static str, Bound<'py, PyArray1<f64>>)>;

/// A finished run.
#[pyclass(module = "uee._uee", frozen)]
pub struct Run {
    ran: Ran,
    output: AnalysisOutput,
}

/// Runs the experiment in `text` (its origin names it in messages).
#[pyfunction]
#[pyo3(signature = (text, origin, threads=None, shard=None, allow_large=false))]
pub fn run(
    py: Python<'_>,
    text: &str,
    origin: &str,
    threads: Option<u16>,
    shard: Option<(usize, usize)>,
    allow_large: bool,
) -> PyResult<Run> {
    let loaded = jobs::load_text(text.into(), origin.into()).map_err(app_error)?;
    let job = RunJob { threads, shard, allow_large };
    jobs::plan(&loaded, &job, "shard=(K, N), or pass allow_large=True").map_err(app_error)?;
    let cancel = Arc::new(AtomicBool::new(false));
    let watch = Watch { progress: &Quiet, cancel: Some(&cancel) };
    let ran = interruptible(py, &cancel, || jobs::run(loaded, &job, watch))?.map_err(app_error)?;
    let output = ran.report();
    Ok(Run { ran, output })
}

#[pymethods]
impl Run {
    #[getter]
    fn name(&self) -> &str {
        &self.ran.loaded.exp.name
    }

    #[getter]
    fn report(&self) -> &'static str {
        self.ran.loaded.exp.report.name()
    }

    /// Every scenario's display label, in file order.
    fn labels(&self) -> Vec<String> {
        self.ran.results.iter().map(|r| r.label.clone()).collect()
    }

    /// The conditions of scenario `k`, in order.
    fn conditions(&self, k: usize) -> PyResult<Vec<String>> {
        Ok(self.scenario(k)?.conditions.iter().map(|c| c.name.clone()).collect())
    }

    /// The operators' indices of scenario `k` (all of them, or the shard's).
    fn operators<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyArray1<u64>>> {
        Ok(PyArray1::from_vec(py, self.scenario(k)?.draws.iter().map(|d| d.index as u64).collect()))
    }

    /// Scenario `k`, condition `condition`: `[(metric, values over operators)]`.
    fn outcomes<'py>(&self, py: Python<'py>, k: usize, condition: &str) -> PyResult<Metrics<'py>> {
        let scenario = self.scenario(k)?;
        let c = scenario.condition(condition).ok_or_else(|| {
            let known: Vec<&str> = scenario.conditions.iter().map(|c| c.name.as_str()).collect();
            PyValueError::new_err(format!("scenario {k} has no condition {condition:?} (it has {})", known.join(", ")))
        })?;
        let getters: [fn(&uee_embodiment::SessionOutcome) -> f64; 8] = [
            |o| o.e_last60,
            |o| o.e_all,
            |o| o.success,
            |o| o.switches,
            |o| o.low_gain,
            |o| o.mid_gain_last60,
            |o| o.matched_last60,
            |o| o.t_matched,
        ];
        Ok(METRICS.iter().zip(getters).map(|(&name, f)| (name, PyArray1::from_vec(py, c.metric(f)))).collect())
    }

    /// The analysis's JSON files: `[(file name, JSON text)]` (as `write` writes them).
    fn files(&self) -> PyResult<Vec<(String, String)>> {
        json_files(&self.output)
    }

    /// The analysis's tables as text, as `uee run` prints them.
    fn tables(&self) -> Vec<String> {
        self.output.tables.iter().map(|t| t.to_text()).collect()
    }

    /// The run's wall time in seconds.
    #[getter]
    fn seconds(&self) -> f64 {
        self.ran.seconds
    }

    /// Writes the files `uee run` writes into `dir` (a shard's run: its shard file), whole or not
    /// at all; returns the folder.
    fn write(&self, py: Python<'_>, dir: std::path::PathBuf) -> PyResult<String> {
        // The report computed with the run, not again.
        let command = format!("uee.run({:?})", self.ran.loaded.origin);
        write_whole(py, dir, self.ran.shard.is_none(), |out| {
            self.ran
                .write(out, Some(&self.output), command, &mut std::io::sink())
                .map(|_| ())
                .map_err(|e| e.to_string())
        })
    }
}

impl Run {
    fn scenario(&self, k: usize) -> PyResult<&ScenarioResult> {
        let results = &self.ran.results;
        results.get(k).ok_or_else(|| {
            PyValueError::new_err(format!(
                "scenario {k}: the run has {} scenarios (0 to {})",
                results.len(),
                results.len().saturating_sub(1)
            ))
        })
    }
}

/// The paper's analyses, run (`uee reproduce`).
#[pyclass(module = "uee._uee", frozen)]
pub struct Reproduction {
    analyses: Vec<files::Analysis>,
    results: analyses::Results,
    threads: Option<u16>,
    seconds: f64,
}

/// Runs the paper's analyses `only` (None: all, in the paper's order).
#[pyfunction]
#[pyo3(signature = (only=None, threads=None))]
pub fn reproduce(py: Python<'_>, only: Option<Vec<String>>, threads: Option<u16>) -> PyResult<Reproduction> {
    let selected = jobs::select(only.as_deref()).map_err(app_error)?;
    let cancel = Arc::new(AtomicBool::new(false));
    let watch = Watch { progress: &Quiet, cancel: Some(&cancel) };
    let done = interruptible(py, &cancel, || jobs::reproduce(&selected, threads, watch, None))?.map_err(app_error)?;
    let files::Reproduction { analyses, results, .. } = done.reproduction;
    Ok(Reproduction { analyses, results, threads, seconds: done.seconds })
}

#[pymethods]
impl Reproduction {
    /// The analyses run, in order.
    fn names(&self) -> Vec<String> {
        self.analyses.iter().map(|a| a.name.clone()).collect()
    }

    /// The run of analysis `name` (not `claims`, which runs nothing of its own).
    fn run(&self, name: &str) -> PyResult<Run> {
        let analysis = self.analysis(name)?;
        let results = self.results.get(name).ok_or_else(|| {
            PyValueError::new_err(format!("{name} runs no experiment of its own; see its files and tables"))
        })?;
        let loaded = Loaded {
            exp: uee_study::paper::experiment(name),
            source: String::new(),
            origin: format!("the paper's {name} analysis"),
        };
        let ran =
            Ran { loaded, results: results.clone(), threads: self.threads, shard: None, seconds: analysis.seconds };
        Ok(Run { ran, output: analysis.output.clone() })
    }

    /// Analysis `name`'s JSON files: `[(file name, JSON text)]`.
    fn files(&self, name: &str) -> PyResult<Vec<(String, String)>> {
        json_files(&self.analysis(name)?.output)
    }

    /// Analysis `name`'s tables as text.
    fn tables(&self, name: &str) -> PyResult<Vec<String>> {
        Ok(self.analysis(name)?.output.tables.iter().map(|t| t.to_text()).collect())
    }

    #[getter]
    fn seconds(&self) -> f64 {
        self.seconds
    }

    /// Writes the files `uee reproduce` writes into `dir`, whole or not at all.
    fn write(&self, py: Python<'_>, dir: std::path::PathBuf) -> PyResult<String> {
        write_whole(py, dir, true, |out| {
            let (threads, seconds) = (self.threads, self.seconds);
            files::write_reproduction(out, &self.analyses, &self.results, threads, seconds, &mut std::io::sink())
                .map_err(|e| e.to_string())
        })
    }
}

impl Reproduction {
    fn analysis(&self, name: &str) -> PyResult<&files::Analysis> {
        self.analyses
            .iter()
            .find(|a| a.name == name)
            .ok_or_else(|| PyValueError::new_err(format!("{name:?} was not run (run: {})", self.names().join(", "))))
    }
}

/// Writes into `dir` through an [`OutputDir`] with the GIL released: every file, or none.
pub(crate) fn write_whole(
    py: Python<'_>,
    dir: std::path::PathBuf,
    set: bool,
    fill: impl FnOnce(&mut OutputDir) -> Result<(), String> + Send,
) -> PyResult<String> {
    // A result set replaces the set there before; a shard joins the other shards.
    let out = if set { OutputDir::create_set(&dir) } else { OutputDir::create(&dir) };
    let mut out = out.map_err(value_error)?;
    py.detach(|| -> Result<(), String> {
        fill(&mut out)?;
        out.commit().map(|_| ()).map_err(|e| e.to_string())
    })
    .map_err(PyValueError::new_err)?;
    Ok(dir.display().to_string())
}

fn json_files(output: &AnalysisOutput) -> PyResult<Vec<(String, String)>> {
    Ok(output.files.clone())
}

/// One operator of the main experiment in one condition, step by step (`uee simulate`): each
/// column of its trace as `(name, NumPy array)`; `q_E` and `q_W` are NaN where the condition
/// holds no beliefs.
#[pyfunction]
#[pyo3(signature = (condition="UEE", cue_type=None, position=None, seed=2026, operator=0, steps=120))]
pub fn simulate<'py>(
    py: Python<'py>,
    condition: &str,
    cue_type: Option<usize>,
    position: Option<f64>,
    seed: u64,
    operator: usize,
    steps: usize,
) -> PyResult<Vec<(&'static str, Bound<'py, PyAny>)>> {
    use numpy::PyArray2;
    use uee_embodiment::{CueWeighting, Setting};
    let position = match (cue_type, position) {
        (Some(_), Some(_)) => return Err(PyValueError::new_err("give cue_type or position, not both")),
        (Some(w), None) => Some(CueWeighting::Type(w)),
        (None, p) => p.map(CueWeighting::Continuous),
    };
    let job = SimulateJob { condition: condition.into(), position, seed, operator, steps, signals: None };
    let trace = py.detach(|| uee_app::simulate::simulate(&job)).map_err(app_error)?;
    let (widths, rec) = (trace.belief_widths(), &trace.record);
    let n = rec.settings.len();
    let ints = |v: Vec<i64>| PyArray1::from_vec(py, v).into_any();
    let settings: Vec<i64> = rec.settings.iter().map(|&s| i64::from(s)).collect();
    let named = |f: fn(Setting) -> &'static str| -> PyResult<Bound<'py, PyAny>> {
        let names: Vec<&str> =
            rec.settings.iter().map(|&s| Setting::from_index(usize::from(s)).map_or("?", f)).collect();
        Ok(pyo3::types::PyList::new(py, names)?.into_any())
    };
    let obs = |m: usize| ints(rec.observations.iter().map(|o| o[m] as i64).collect());
    let belief = |f: usize, width: usize| -> PyResult<Bound<'py, PyAny>> {
        let rows: Vec<Vec<f64>> =
            (0..n).map(|t| rec.posteriors.get(t).map_or(vec![f64::NAN; width], |q| q[f].clone())).collect();
        Ok(PyArray2::from_vec2(py, &rows).map_err(value_error)?.into_any())
    };
    Ok(vec![
        ("t", ints((0..n as i64).collect())),
        ("setting", ints(settings)),
        ("gain", named(Setting::gain_name)?),
        ("mapping", named(Setting::mapping_name)?),
        ("E", ints(rec.embodiment.iter().map(|&e| i64::from(e)).collect())),
        ("pupil", obs(0)),
        ("gte", obs(1)),
        ("ghlt", obs(2)),
        ("lat", obs(3)),
        ("task", obs(4)),
        ("success", PyArray1::from_vec(py, rec.success.clone()).into_any()),
        ("true_type", ints(rec.true_type.iter().map(|&w| i64::from(w)).collect())),
        ("choice_step", PyArray1::from_vec(py, rec.choice_steps.clone()).into_any()),
        ("q_E", belief(factor::E, widths.0)?),
        ("q_W", belief(factor::W, widths.1)?),
    ])
}
