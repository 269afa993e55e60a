//! The signals pipeline's figure: one minute of a recording's raw traces with what the pipeline
//! found in them (fixations, blinks) and the per-second signals it computed.

use plotters::coord::Shift;
use plotters::prelude::*;
use uee_embodiment::signals::features::Extracted;
use uee_embodiment::signals::Recording;
use uee_embodiment::{Calibration, Modality};

use super::style::*;
use super::{e, render, Figure, FigureError, Plot, R};

struct MinutePlot {
    from: f64,
    to: f64,
    x: Vec<(f64, f64)>,
    y: Vec<(f64, f64)>,
    pupil: Vec<(f64, f64)>,
    fixations: Vec<(f64, f64)>,
    blinks: Vec<(f64, f64)>,
    /// Per signal: its look and the per-second points (on [0, 1] under the calibration, else raw).
    signals: Vec<(Look, Vec<(f64, f64)>)>,
    calibrated: bool,
}

/// Shades each interval of `spans` over the chart's height `(lo, hi)`.
fn shade<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    spans: &[(f64, f64)],
    (lo, hi): (f64, f64),
    color: RGBColor,
) -> R {
    chart
        .draw_series(spans.iter().map(|&(a, b)| Rectangle::new([(a, lo), (b, hi)], color.mix(0.18).filled())))
        .map(|_| ())
        .map_err(e)
}

fn range(points: &[(f64, f64)]) -> (f64, f64) {
    let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
    if lo.is_finite() && hi > lo {
        let pad = (hi - lo) * 0.08;
        (lo - pad, hi + pad)
    } else if lo.is_finite() {
        (lo - 0.5, lo + 0.5)
    } else {
        (0.0, 1.0)
    }
}

impl Plot for MinutePlot {
    fn height(&self) -> u32 {
        780
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        let panels = root.split_evenly((3, 1));
        let x_desc = "time in the recording (s)";
        // A: gaze, fixations shaded.
        panel_title(&panels[0], "A", "Gaze (normalized), fixations shaded")?;
        let area = panels[0].margin(34, 6, 10, 20);
        let mut chart = cartesian(&area, (40, 60), self.from..self.to, -0.05f64..1.05f64)?;
        house_style(chart.configure_mesh().x_desc(x_desc).y_desc("position")).draw().map_err(e)?;
        shade(&mut chart, &self.fixations, (-0.05, 1.05), GREY)?;
        let mut legend = Legend::default();
        for (points, k, label) in [(&self.x, 0, "x"), (&self.y, 1, "y")] {
            let l = generic_look(k, label.into());
            legend.entry(chart.draw_series(LineSeries::new(points.iter().copied(), style(&l, 1))).map_err(e)?, &l);
            legend.covers(points);
        }
        legend.draw(&mut chart)?;
        // B: the corrected pupil, blinks shaded.
        panel_title(&panels[1], "B", "Pupil, cleaned and baseline-corrected (mm), blinks shaded")?;
        let area = panels[1].margin(34, 6, 10, 20);
        let (lo, hi) = range(&self.pupil);
        let mut chart = cartesian(&area, (40, 60), self.from..self.to, lo..hi)?;
        house_style(chart.configure_mesh().x_desc(x_desc).y_desc("pupil - baseline (mm)")).draw().map_err(e)?;
        shade(&mut chart, &self.blinks, (lo, hi), VERMILLION)?;
        let l = generic_look(2, "pupil".into());
        chart.draw_series(LineSeries::new(self.pupil.iter().copied(), style(&l, 1))).map_err(e)?;
        // C: the per-second signals.
        let title = if self.calibrated {
            "Per-second signals, on [0, 1] under the calibration"
        } else {
            "Per-second signals (raw)"
        };
        panel_title(&panels[2], "C", title)?;
        let area = panels[2].margin(34, 6, 10, 20);
        let all: Vec<(f64, f64)> = self.signals.iter().flat_map(|s| s.1.iter().copied()).collect();
        let (lo, hi) = if self.calibrated { (-0.05, 1.05) } else { range(&all) };
        let mut chart = cartesian(&area, (40, 60), self.from..self.to, lo..hi)?;
        house_style(chart.configure_mesh().x_desc(x_desc).y_desc("signal")).draw().map_err(e)?;
        let mut legend = Legend::default();
        for (l, points) in &self.signals {
            let series = chart.draw_series(LineSeries::new(points.iter().copied(), style(l, 2))).map_err(e)?;
            legend.entry(series, l);
            for p in points {
                root.draw(&mark(l.marker, chart.backend_coord(p), 3, l.color, true)).map_err(e)?;
            }
            legend.covers(points);
        }
        legend.draw(&mut chart)
    }
}

/// Every `step`-th point of `points` (a trace of a minute at 1,000 Hz is 60,000 points; a
/// thousand or so draw the same picture).
fn thin(points: Vec<(f64, f64)>, most: usize) -> Vec<(f64, f64)> {
    let step = points.len().div_ceil(most.max(1)).max(1);
    points.into_iter().step_by(step).collect()
}

/// The figure of minute `minute` (from 0) of `recording` as the pipeline saw it.
pub fn draw_signal_minute(
    name: &str,
    recording: &Recording,
    extracted: &Extracted,
    calibration: Option<&Calibration>,
    minute: usize,
) -> Result<Figure, FigureError> {
    let start = recording.gaze.first().map_or(0.0, |g| g.t);
    let (from, to) = (start + 60.0 * minute as f64, start + 60.0 * (minute + 1) as f64);
    let inside = |t: f64| from <= t && t < to;
    let gaze: Vec<_> = recording.gaze.iter().enumerate().filter(|(_, g)| inside(g.t)).collect();
    let trace = |f: &dyn Fn(usize) -> f64| {
        thin(gaze.iter().map(|(i, g)| (g.t, f(*i))).filter(|p| p.1.is_finite()).collect(), 3000)
    };
    let x = trace(&|i| recording.gaze[i].x);
    let y = trace(&|i| recording.gaze[i].y);
    let pupil = trace(&|i| extracted.pupil[i]);
    let overlaps = |a: f64, b: f64| b >= from && a < to;
    let fixations = extracted
        .fixations
        .iter()
        .filter(|f| overlaps(f.onset, f.offset))
        .map(|f| (f.onset.max(from), f.offset.min(to)))
        .collect();
    let blinks = extracted
        .blinks
        .iter()
        .filter(|b| overlaps(b.onset, b.offset))
        .map(|b| (b.onset.max(from), b.offset.min(to)))
        .collect();
    let steps: Vec<_> = extracted.steps.iter().filter(|s| inside(s.end - 1e-9)).collect();
    let signals = [Modality::Pupil, Modality::Gte, Modality::Ghlt, Modality::Lat]
        .into_iter()
        .enumerate()
        .map(|(k, m)| {
            let points = steps
                .iter()
                .filter_map(|s| {
                    let raw = s.signal(m)?;
                    let v = calibration.and_then(|c| c.of(m)).map_or(raw, |c| c.bin(raw).0);
                    Some((s.end, v))
                })
                .collect();
            (generic_look(k + 3, m.signal().replace('_', " ")), points)
        })
        .collect();
    let plot = MinutePlot { from, to, x, y, pupil, fixations, blinks, signals, calibrated: calibration.is_some() };
    render(
        &format!("signals_{name}_minute_{minute}"),
        &format!("{name}, minute {minute}: raw traces and per-second signals"),
        "A: the gaze as recorded, each fixation the pipeline found shaded. B: the pupil after blinks and invalid \
         samples were removed, short gaps filled and the baseline subtracted, each blink shaded. C: the signals of \
         each second (a missing one leaves a gap in its line's points).",
        &plot,
    )
}
