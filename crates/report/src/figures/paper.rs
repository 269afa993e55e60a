//! The paper's figures (1a to 4b) from the analyses' results.

use plotters::coord::Shift;
use plotters::prelude::*;
use uee_embodiment::{long_run_embodiment, oracle_setting, PopulationModel, Setting, TYPE_POSITIONS};
use uee_study::condition::PaperCondition::*;
use uee_study::condition::ReportKind;
use uee_study::paper::embodiment_trajectory;
use uee_study::stats::Paired;
use uee_study::{ConditionResult, ScenarioResult};

use super::data::*;
use super::plots::*;
use super::style::*;
use super::style::{BLACK_, GREEN, VERMILLION};
use super::{e, render, Figure, FigureError, Plot, R};
use crate::analyses::Results;

pub(super) struct ModelDiagram;

impl Plot for ModelDiagram {
    fn height(&self) -> u32 {
        440
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, "a", "One step of the controller's generative model")?;
        let r = 40;
        let nodes = [
            ("Eₜ", (130, 230), "hidden"),
            ("Eₜ₊₁", (430, 230), "hidden"),
            ("W", (280, 370), "hidden"),
            ("uₜ", (280, 95), "action"),
            ("Sₜ₊₁", (580, 95), "known"),
            ("oₜ₊₁", (730, 230), "observed"),
        ];
        let at = |name: &str| nodes.iter().find(|n| n.0 == name).map(|n| n.1).expect("node");
        let arrows = [
            ("Eₜ", "Eₜ₊₁"),
            ("W", "Eₜ₊₁"),
            ("uₜ", "Eₜ₊₁"),
            ("uₜ", "Sₜ₊₁"),
            ("Eₜ₊₁", "oₜ₊₁"),
            ("W", "oₜ₊₁"),
            ("Sₜ₊₁", "oₜ₊₁"),
        ];
        let ink = BLACK_.stroke_width(2);
        for (a, b) in arrows {
            let (p, q) = (at(a), at(b));
            let (dx, dy) = (f64::from(q.0 - p.0), f64::from(q.1 - p.1));
            let len = (dx * dx + dy * dy).sqrt();
            let (ux, uy) = (dx / len, dy / len);
            let off = f64::from(r) + 2.0;
            let start = ((f64::from(p.0) + ux * off) as i32, (f64::from(p.1) + uy * off) as i32);
            let tip = (f64::from(q.0) - ux * off, f64::from(q.1) - uy * off);
            let base = (tip.0 - ux * 14.0, tip.1 - uy * 14.0);
            let wing = |s: f64| ((base.0 - uy * 6.0 * s) as i32, (base.1 + ux * 6.0 * s) as i32);
            root.draw(&PathElement::new(vec![start, (base.0 as i32, base.1 as i32)], ink)).map_err(e)?;
            root.draw(&Polygon::new(vec![(tip.0 as i32, tip.1 as i32), wing(1.0), wing(-1.0)], BLACK_.filled()))
                .map_err(e)?;
        }
        for (name, (x, y), kind) in nodes {
            match kind {
                "action" => {
                    root.draw(&Rectangle::new([(x - r + 6, y - r + 6), (x + r - 6, y + r - 6)], WHITE.filled()))
                        .map_err(e)?;
                    root.draw(&Rectangle::new([(x - r + 6, y - r + 6), (x + r - 6, y + r - 6)], ink)).map_err(e)?;
                }
                _ => {
                    let fill = if kind == "observed" { RGBColor(200, 200, 200) } else { WHITE };
                    root.draw(&Circle::new((x, y), r, fill.filled())).map_err(e)?;
                    let s = if kind == "known" {
                        ShapeStyle { color: BLACK_.to_rgba(), filled: false, stroke_width: 4 }
                    } else {
                        ink
                    };
                    root.draw(&Circle::new((x, y), r, s)).map_err(e)?;
                }
            }
            let w = 11 * name.chars().count() as i32;
            root.draw(&Text::new(name, (x - w / 2, y - 12), caption_font(24))).map_err(e)?;
        }
        let notes = [
            "open circles: hidden (embodiment E, cue weighting W)",
            "grey: observed (pupil, GTE, GHLT, LAT, task outcome)",
            "square: the controller's action; Sₜ₊₁ = uₜ (known)",
        ];
        for (k, n) in notes.iter().enumerate() {
            root.draw(&Text::new(*n, (470, 330 + 26 * k as i32), caption_font(16))).map_err(e)?;
        }
        Ok(())
    }
}

pub(super) struct LongRunHeatmap {
    pub(super) values: Vec<Vec<f64>>, // [s][w]
    pub(super) oracle: Vec<usize>,
    pub(super) mt: usize,
}

impl LongRunHeatmap {
    pub(super) fn new() -> Self {
        let model = PopulationModel::default();
        Self {
            values: Setting::ALL
                .into_iter()
                .map(|s| TYPE_POSITIONS.iter().map(|&p| long_run_embodiment(&model, p, s)).collect())
                .collect(),
            oracle: TYPE_POSITIONS.iter().map(|&p| oracle_setting(&model, p).index()).collect(),
            mt: uee_embodiment::mechanical_transparency(
                &model,
                &TYPE_POSITIONS.iter().map(|&p| (p, 0.2)).collect::<Vec<_>>(),
            )
            .index(),
        }
    }
}

impl Plot for LongRunHeatmap {
    fn height(&self) -> u32 {
        640
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, "b", "Long-run embodiment by setting and type (population model)")?;
        let area = root.margin(40, 60, 20, 20);
        let mut chart = cartesian(&area, (50, 200), 0f64..5f64, 0f64..9f64)?;
        chart.configure_mesh().disable_mesh().x_labels(0).y_labels(0).draw().map_err(e)?;
        // Row s is drawn at y = 8 - s: the low-gain settings on top.
        for s in 0..9 {
            let y = (8 - s) as f64;
            for w in 0..5 {
                let v = self.values[s][w];
                let x = w as f64;
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x, y), (x + 1.0, y + 1.0)],
                        viridis(v / 2.0).filled(),
                    )))
                    .map_err(e)?;
                let color = if v < 1.1 { WHITE } else { BLACK_ };
                let (px, py) = chart.backend_coord(&(x + 0.5, y + 0.5));
                root.draw(&Text::new(format!("{v:.2}"), (px - 18, py - 9), caption_font(16).color(&color)))
                    .map_err(e)?;
            }
            let st = Setting::from_index(s).expect("setting");
            let (px, py) = chart.backend_coord(&(0.0, y + 0.5));
            let label = format!("{} gain, {}", st.gain_name(), st.mapping_name());
            root.draw(&Text::new(label.clone(), (px - 8 - 8 * label.chars().count() as i32, py - 9), caption_font(15)))
                .map_err(e)?;
        }
        for (w, name) in TYPE_SHORT.iter().enumerate() {
            let (px, py) = chart.backend_coord(&(w as f64 + 0.5, 0.0));
            root.draw(&Text::new(*name, (px - 4 * name.chars().count() as i32, py + 8), caption_font(15)))
                .map_err(e)?;
        }
        let (px, py) = chart.backend_coord(&(2.5, 0.0));
        root.draw(&Text::new("cue-weighting type", (px - 70, py + 32), caption_font(16))).map_err(e)?;
        for (w, &s) in self.oracle.iter().enumerate() {
            let (x, y) = (w as f64 + 0.06, (8 - s) as f64 + 0.06);
            let pts = vec![(x, y), (x + 0.88, y), (x + 0.88, y + 0.88), (x, y + 0.88), (x, y)];
            chart
                .draw_series(DashedLineSeries::new(
                    pts,
                    8,
                    5,
                    ShapeStyle { color: VERMILLION.to_rgba(), filled: false, stroke_width: 3 },
                ))
                .map_err(e)?;
        }
        let y = (8 - self.mt) as f64;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, y), (5.0, y + 1.0)],
                ShapeStyle { color: BLACK_.to_rgba(), filled: false, stroke_width: 4 },
            )))
            .map_err(e)?;
        // The floor: the three low-gain rows above this line are not admissible.
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(-0.02, 6.0), (5.02, 6.0)], BLACK_.stroke_width(5))))
            .map_err(e)?;
        let note = "dashed: the Oracle setting for each type; outlined row: Mechanical Transparency;";
        root.draw(&Text::new(note, (20, 590), caption_font(15))).map_err(e)?;
        let note = "thick line: the feedback-gain floor (the low-gain rows above it are excluded)";
        root.draw(&Text::new(note, (20, 612), caption_font(15))).map_err(e)?;
        Ok(())
    }
}

/// The analyses whose results the paper's figures are drawn from, in the figures' order.
pub const FIGURED_ANALYSES: [ReportKind; 3] = [ReportKind::Main, ReportKind::Robustness, ReportKind::Generalization];

/// The model's figures (1a and 1b), which need no results.
pub fn draw_model() -> Result<Vec<Figure>, FigureError> {
    Ok(vec![
        render("fig1a_generative_model", "Figure 1a. The controller's generative model", "One step: embodiment E and cue weighting W are hidden; the five observation modalities o are observed; the action u sets the device, S(t+1) = u(t), and changes the embodiment dynamics.", &ModelDiagram)?,
        render("fig1b_long_run_embodiment", "Figure 1b. Long-run embodiment by setting and type", "Mean stationary embodiment level of an operator held at each setting (rows) for each cue-weighting type (columns), under the population model. Dashed: the Oracle setting for each type; outlined: Mechanical Transparency; below the thick line: the low-gain settings the feedback floor excludes.", &LongRunHeatmap::new())?,
    ])
}

/// The figures drawn from analysis `name`'s results, in the paper's order: figure 2 from
/// `main`, 3 from `robustness`, 4 from `generalization`; none from the other analyses (or from
/// a main experiment whose UEE kept no records).
pub fn draw_analysis(report: ReportKind, results: &[ScenarioResult]) -> Result<Vec<Figure>, FigureError> {
    match report {
        ReportKind::Main => {
            let Some(main) = results.first() else { return Ok(Vec::new()) };
            let Some(uee) = Uee.find(main).filter(|c| !c.records.is_empty()) else { return Ok(Vec::new()) };
            Ok(vec![figure_2a(uee)?, figure_2b(main)?, figure_2c(main)?, figure_2d(main)?])
        }
        ReportKind::Robustness => figures_3(results),
        ReportKind::Generalization => figures_4(results),
        ReportKind::Ablation | ReportKind::Epistemic | ReportKind::Comparison => Ok(Vec::new()),
    }
}

/// Every figure the available results allow, in the paper's order ([`draw_model`], then
/// [`draw_analysis`] of each of [`FIGURED_ANALYSES`] present), the groups drawn side by side in
/// the current rayon pool.
pub fn draw_all(results: &Results) -> Result<Vec<Figure>, FigureError> {
    let analysis = |kind: ReportKind| results.get(kind.name()).map_or(Ok(Vec::new()), |r| draw_analysis(kind, r));
    let [main, robustness, generalization] = FIGURED_ANALYSES;
    let ((model, main), (robustness, generalization)) = rayon::join(
        || rayon::join(draw_model, || analysis(main)),
        || rayon::join(|| analysis(robustness), || analysis(generalization)),
    );
    let mut out = model?;
    out.extend(main?);
    out.extend(robustness?);
    out.extend(generalization?);
    Ok(out)
}

/// Figure 2A: the UEE's belief in the true type over the session.
pub(super) fn figure_2a(uee: &ConditionResult) -> Result<Figure, FigureError> {
    let band = belief_band(uee);
    render("fig2a_belief_true_type", "Figure 2A. Belief in the true type", "Posterior probability of the operator's true cue-weighting type under the UEE (mean over 300 operators and 95% CI); chance is 1/5.", &band)
}

/// Figure 2B: embodiment over the session, by condition.
pub(super) fn figure_2b(main: &ScenarioResult) -> Result<Figure, FigureError> {
    let names = [Mt, Yoked, NaivePe, Oracle, Uee];
    let series = names
        .iter()
        .filter_map(|n| {
            n.find(main)
                .filter(|c| !c.records.is_empty())
                .map(|c| (look(*n), moving_average(&embodiment_trajectory(c))))
        })
        .collect();
    render(
            "fig2b_embodiment_over_time",
            "Figure 2B. Embodiment over the session",
            "Mean embodiment level across operators, 5-s moving average; the shaded region is the window of the primary outcome (last 60 s).",
            &Curves { letter: "B", title: "Embodiment over the session (5-s moving average)".into(), series, shade: Some((60.0, 120.0)), vline: None, y_desc: "embodiment level (0-2)" },
        )
}

/// Figure 2C: embodiment against task success, by condition.
pub(super) fn figure_2c(main: &ScenarioResult) -> Result<Figure, FigureError> {
    let names = [Mt, Yoked, NaivePe, Uee, UeeNoDwell, Ts, Ucb, Oracle];
    let points = names
        .iter()
        .filter_map(|n| n.find(main).map(|c| (look(*n), ci(&c.metric(|o| o.success)), ci(&c.e_last60()))))
        .collect();
    render("fig2c_embodiment_vs_success", "Figure 2C. Embodiment against task success", "Embodiment in the last 60 s and task-success rate (means and 95% CIs), bandits included; the expected-utility controller coincides with the UEE and is not shown.", &Scatter { points })
}

/// Figure 2D: embodiment by type, by condition.
pub(super) fn figure_2d(main: &ScenarioResult) -> Result<Figure, FigureError> {
    let types: Vec<usize> = main.draws.iter().map(|d| d.initial_type()).collect();
    let names = [Mt, NaivePe, Uee, Oracle];
    let categories =
        (0..5).map(|w| format!("{} ({})", TYPE_SHORT[w], types.iter().filter(|&&t| t == w).count())).collect();
    let series =
        names.iter().filter_map(|n| n.find(main).map(|c| (look(*n), cis_by_type(&c.e_last60(), &types)))).collect();
    render(
        "fig2d_embodiment_by_type",
        "Figure 2D. Embodiment by type",
        "Embodiment in the last 60 s by the operator's type (number of operators in brackets), means and 95% CIs.",
        &Grouped {
            letter: "D",
            title: "Embodiment (last 60 s) by cue-weighting type".into(),
            categories,
            series,
            y_range: (0.0, 2.0),
            y_desc: "embodiment, last 60 s",
            zero_line: false,
        },
    )
}

/// Figure 3: the robustness forest plot and, where its scenarios ran, the mirror at 60 s.
pub(super) fn figures_3(rob: &[ScenarioResult]) -> Result<Vec<Figure>, FigureError> {
    let mut out = Vec::new();
    let uee = look(Uee);
    let rows: Vec<(String, Vec<Interval>)> = rob
        .iter()
        .filter_map(|r| {
            let (u, m) = (Uee.find(r)?, Mt.find(r)?);
            let p = Paired::of(&u.e_last60(), &m.e_last60());
            Some((r.label.clone(), vec![(uee.clone(), p.diff, p.ci95[0], p.ci95[1])]))
        })
        .collect();
    let reference = rows.first().map(|r| r.1[0].1);
    out.push(render(
            "fig3a_robustness_forest",
            "Figure 3A. Where the controller fails",
            "Paired difference in embodiment (last 60 s) between the UEE and Mechanical Transparency, with 95% CI, for every robustness scenario (200 operators each). Filled: the CI excludes zero; open: it does not. Dotted: the reference scenario.",
            &Forest { letter: "A", title: "UEE minus Mechanical Transparency, embodiment in the last 60 s".into(), rows, reference, x_desc: "difference in embodiment (95% CI)" },
        )?);
    let flip = rob.iter().find(|r| r.id == uee_study::paper::ids::FLIP_NO_DRIFT);
    let drift = rob.iter().find(|r| r.id == uee_study::paper::ids::FLIP_DRIFT_010);
    if let (Some(flip), Some(drift)) = (flip, drift) {
        if let (Some(mt), Some(u0), Some(u1)) = (Mt.find(flip), Uee.find(flip), Uee.find(drift)) {
            if !u0.records.is_empty() && !u1.records.is_empty() && !mt.records.is_empty() {
                let series = vec![
                    (look(Mt), moving_average(&embodiment_trajectory(mt))),
                    (
                        Look { label: "UEE, no drift in the model".into(), ..look(Uee) },
                        moving_average(&embodiment_trajectory(u0)),
                    ),
                    (
                        Look {
                            color: GREEN,
                            dashed: true,
                            marker: Marker::Triangle,
                            label: "UEE, drift 0.010 in the model".into(),
                        },
                        moving_average(&embodiment_trajectory(u1)),
                    ),
                ];
                out.push(render(
                        "fig3b_mirror_at_60s",
                        "Figure 3B. Cue weighting mirrored at 60 s",
                        "Mean embodiment across operators (5-s moving average) when each operator's cue weighting is mirrored at 60 s (dashed line), for Mechanical Transparency and the UEE without and with drift in its model.",
                        &Curves { letter: "B", title: "Embodiment when cue weighting is mirrored at 60 s".into(), series, shade: None, vline: Some(60.0), y_desc: "embodiment level (0-2)" },
                    )?);
            }
        }
    }
    Ok(out)
}

/// Figure 4: the population sweep and the out-of-family gains, where they ran.
pub(super) fn figures_4(gen: &[ScenarioResult]) -> Result<Vec<Figure>, FigureError> {
    let mut out = Vec::new();
    let sweep: Vec<&ScenarioResult> = gen.iter().filter(|r| r.group.as_deref() == Some("sweep")).collect();
    if !sweep.is_empty() {
        let x = sweep.iter().map(|r| r.population.type_weights().map_or(f64::NAN, |w| w[2])).collect();
        let series = [Uee, Mt, Oracle]
            .iter()
            .map(|n| {
                (
                    look(*n),
                    sweep
                        .iter()
                        .map(|r| n.find(r).map_or((f64::NAN, f64::NAN, f64::NAN), |c| ci(&c.e_last60())))
                        .collect(),
                )
            })
            .collect();
        out.push(render(
                "fig4a_population_sweep",
                "Figure 4A. Population variety",
                "Embodiment in the last 60 s (mean and 95% CI, 200 operators per point) as the fraction of balanced operators varies, the rest split evenly over the other four types; Mechanical Transparency is recomputed for each population.",
                &Sweep::population(x, series),
            )?);
    }
    let oof: Vec<&ScenarioResult> = gen.iter().filter(|r| r.group.as_deref() == Some("out_of_family")).collect();
    if !oof.is_empty() {
        let rows = oof
            .iter()
            .filter_map(|r| {
                let (u, m, o) = (Uee.find(r)?, Mt.find(r)?, Oracle.find(r)?);
                let (pu, po) = (Paired::of(&u.e_last60(), &m.e_last60()), Paired::of(&o.e_last60(), &m.e_last60()));
                Some((
                    r.label.clone(),
                    vec![(look(Uee), pu.diff, pu.ci95[0], pu.ci95[1]), (look(Oracle), po.diff, po.ci95[0], po.ci95[1])],
                ))
            })
            .collect();
        out.push(render(
                "fig4b_out_of_family_gains",
                "Figure 4B. Operators outside the model family",
                "Gain over Mechanical Transparency (mean and 95% CI, 200 operators each) of the UEE and of the Oracle for operators whose cue weighting is continuous or whose match function differs from the one the controller assumes. The controller is unchanged throughout.",
                &Forest { letter: "B", title: "Gain over Mechanical Transparency, embodiment in the last 60 s".into(), rows, reference: None, x_desc: "gain in embodiment (95% CI)" },
            )?);
    }
    Ok(out)
}
