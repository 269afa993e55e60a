//! `uee.signals`' native half: the display's geometry, gaze velocity and fixation detection of
//! `uee_embodiment::signals` on NumPy arrays. Every bad argument is a `ValueError` naming it.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use uee_embodiment::signals::{self, BlinkOptions, Display, Event, VelocityMethod};

type Pair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

fn same_length(names: &[&str], lengths: &[usize]) -> PyResult<()> {
    if lengths.iter().any(|&n| n != lengths[0]) {
        let shown: Vec<String> = names.iter().zip(lengths).map(|(n, l)| format!("{n} {l}")).collect();
        return Err(PyValueError::new_err(format!("the arrays differ in length: {}", shown.join(", "))));
    }
    Ok(())
}

fn positive(name: &str, x: f64) -> PyResult<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(PyValueError::new_err(format!("{name} must be a finite number above 0, got {x}")))
    }
}

fn pair<'py>(py: Python<'py>, values: Vec<(f64, f64)>) -> Pair<'py> {
    let (a, b): (Vec<f64>, Vec<f64>) = values.into_iter().unzip();
    (PyArray1::from_vec(py, a), PyArray1::from_vec(py, b))
}

fn zipped(x: &PyReadonlyArray1<'_, f64>, y: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<(f64, f64)>> {
    let (x, y) = (x.as_slice()?, y.as_slice()?);
    Ok(x.iter().copied().zip(y.iter().copied()).collect())
}

/// Normalized gaze (0 to 1 from the upper-left corner) in degrees of visual angle from the
/// display's centre.
#[pyfunction]
#[pyo3(signature = (x, y, width_px, height_px, width_cm, height_cm, distance_cm))]
#[allow(clippy::too_many_arguments)]
pub fn degrees<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    width_px: f64,
    height_px: f64,
    width_cm: f64,
    height_cm: f64,
    distance_cm: f64,
) -> PyResult<Pair<'py>> {
    let display = Display { width_px, height_px, width_cm, height_cm, distance_cm };
    display.check().map_err(|e| PyValueError::new_err(e.to_string()))?;
    same_length(&["x", "y"], &[x.len()?, y.len()?])?;
    let points = zipped(&x, &y)?;
    Ok(pair(
        py,
        points
            .into_iter()
            .map(|(x, y)| {
                let (px, py_) = display.pixels(x, y);
                display.degrees(px, py_)
            })
            .collect(),
    ))
}

/// Velocity (degrees per second) of positions in degrees sampled at `rate` Hz.
#[pyfunction]
pub fn velocities<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    y: PyReadonlyArray1<'py, f64>,
    rate: f64,
    method: &str,
) -> PyResult<Pair<'py>> {
    let method = match method {
        "preceding" => VelocityMethod::Preceding,
        "neighbors" => VelocityMethod::Neighbors,
        "smooth" => VelocityMethod::Smooth,
        other => {
            return Err(PyValueError::new_err(format!(
                "method: unknown velocity method {other:?}; allowed: preceding, neighbors, smooth"
            )))
        }
    };
    positive("rate", rate)?;
    same_length(&["x", "y"], &[x.len()?, y.len()?])?;
    let v = signals::velocities(&zipped(&x, &y)?, rate, method).ok_or_else(|| {
        PyValueError::new_err(format!("method {method:?} needs at least {} samples", method.min_samples()))
    })?;
    Ok(pair(py, v))
}

/// Events as Python takes them: first and last samples, onsets, offsets.
type Events = (Vec<usize>, Vec<usize>, Vec<f64>, Vec<f64>);

/// A duration bound: finite, from 0.
fn check_min_duration(min_duration: f64) -> PyResult<()> {
    if min_duration.is_finite() && min_duration >= 0.0 {
        return Ok(());
    }
    Err(PyValueError::new_err(format!("min_duration must be a finite number from 0, got {min_duration}")))
}

fn events(events: Vec<Event>) -> Events {
    let mut out = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for e in events {
        out.0.push(e.first);
        out.1.push(e.last);
        out.2.push(e.onset);
        out.3.push(e.offset);
    }
    out
}

fn times(t: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    let t = t.as_slice()?.to_vec();
    if let Some(i) = t.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("t must be finite: t[{i}] = {}", t[i])));
    }
    if let Some(i) = (1..t.len()).find(|&i| t[i] < t[i - 1]) {
        return Err(PyValueError::new_err(format!(
            "t must not decrease: t[{i}] = {} after t[{}] = {}",
            t[i],
            i - 1,
            t[i - 1]
        )));
    }
    Ok(t)
}

/// I-VT fixations: `(first, last, onset, offset)` of each.
#[pyfunction]
#[pyo3(signature = (t, vx, vy, threshold, min_duration, include_nan=false))]
pub fn ivt(
    t: PyReadonlyArray1<'_, f64>,
    vx: PyReadonlyArray1<'_, f64>,
    vy: PyReadonlyArray1<'_, f64>,
    threshold: f64,
    min_duration: f64,
    include_nan: bool,
) -> PyResult<Events> {
    positive("threshold", threshold)?;
    check_min_duration(min_duration)?;
    same_length(&["t", "vx", "vy"], &[t.len()?, vx.len()?, vy.len()?])?;
    Ok(events(signals::ivt(&times(&t)?, &zipped(&vx, &vy)?, threshold, min_duration, include_nan)))
}

/// I-DT fixations: `(first, last, onset, offset)` of each.
#[pyfunction]
#[pyo3(signature = (t, x, y, threshold, min_samples, include_nan=false))]
pub fn idt(
    t: PyReadonlyArray1<'_, f64>,
    x: PyReadonlyArray1<'_, f64>,
    y: PyReadonlyArray1<'_, f64>,
    threshold: f64,
    min_samples: usize,
    include_nan: bool,
) -> PyResult<Events> {
    positive("threshold", threshold)?;
    if min_samples < 2 {
        return Err(PyValueError::new_err(format!("min_samples must be at least 2, got {min_samples}")));
    }
    same_length(&["t", "x", "y"], &[t.len()?, x.len()?, y.len()?])?;
    Ok(events(signals::idt(&times(&t)?, &zipped(&x, &y)?, threshold, min_samples, include_nan)))
}

/// Blinks from the pupil signal: `(first, last, onset, offset)` of each.
#[pyfunction]
#[pyo3(signature = (t, pupil, delta=None, min_duration=0.05, max_duration=Some(0.5), min_gap=5, around_gap=(2, 2)))]
pub fn blinks(
    t: PyReadonlyArray1<'_, f64>,
    pupil: PyReadonlyArray1<'_, f64>,
    delta: Option<f64>,
    min_duration: f64,
    max_duration: Option<f64>,
    min_gap: usize,
    around_gap: (usize, usize),
) -> PyResult<Events> {
    if let Some(d) = delta {
        positive("delta", d)?;
    }
    check_min_duration(min_duration)?;
    if let Some(m) = max_duration {
        if !(m.is_finite() && m >= min_duration) {
            return Err(PyValueError::new_err(format!(
                "max_duration must be a finite number at least min_duration ({min_duration}), got {m}"
            )));
        }
    }
    same_length(&["t", "pupil"], &[t.len()?, pupil.len()?])?;
    let options = BlinkOptions { delta, min_duration, max_duration, min_gap, around_gap };
    Ok(events(signals::blinks(&times(&t)?, pupil.as_slice()?, &options)))
}
