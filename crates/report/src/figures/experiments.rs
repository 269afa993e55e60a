//! Figures for any experiment: the comparison report, sweeps and a fit's observed-vs-predicted check.

use uee_study::paper::embodiment_trajectory;
use uee_study::ScenarioResult;

use super::data::*;
use super::plots::*;
use super::style::*;
use super::{render, Figure, FigureError};

/// Figures for any experiment (the comparison report): embodiment in the last 60 s by condition
/// for every scenario, and embodiment over time where trajectories were recorded.
pub fn draw_comparison(name: &str, results: &[ScenarioResult]) -> Result<Vec<Figure>, FigureError> {
    let Some(first) = results.first() else { return Ok(Vec::new()) };
    let looks: Vec<Look> = first.conditions.iter().enumerate().map(|(k, c)| generic_look(k, c.name.clone())).collect();
    let series = looks
        .iter()
        .enumerate()
        .map(|(k, l)| {
            (
                l.clone(),
                results
                    .iter()
                    .map(|r| r.conditions.get(k).map_or((f64::NAN, f64::NAN, f64::NAN), |c| ci(&c.e_last60())))
                    .collect(),
            )
        })
        .collect();
    let labels: Vec<&str> = results.iter().map(|r| r.label.as_str()).collect();
    let (categories, key) = category_labels(&labels, GROUPED_AXIS_PX);
    let caption = match key {
        Some(key) => {
            format!("Embodiment in the last 60 s by condition and scenario (means and 95% CIs). Scenarios: {key}.")
        }
        None => "Embodiment in the last 60 s by condition and scenario (means and 95% CIs).".to_string(),
    };
    let mut out = vec![render(
        &format!("{name}_embodiment_by_condition"),
        &format!("{name}: embodiment by condition"),
        &caption,
        &Grouped {
            letter: "",
            title: format!("{name}: embodiment in the last 60 s"),
            categories,
            series,
            y_range: (0.0, 2.0),
            y_desc: "embodiment, last 60 s",
            zero_line: false,
        },
    )?];
    for (i, r) in results.iter().enumerate() {
        if r.conditions.iter().any(|c| c.records.is_empty()) {
            continue;
        }
        let series = r
            .conditions
            .iter()
            .zip(&looks)
            .map(|(c, l)| (l.clone(), moving_average(&embodiment_trajectory(c))))
            .collect();
        out.push(render(
            &format!("{name}_scenario{i}_embodiment_over_time"),
            &format!("{name}: {}", r.label),
            "Mean embodiment across operators over the session (5-s moving average).",
            &Curves {
                letter: "",
                title: format!("{}: embodiment over the session", r.label),
                series,
                shade: Some((60.0, 120.0)),
                vline: None,
                y_desc: "embodiment level (0-2)",
            },
        )?);
    }
    Ok(out)
}

/// The figures of an experiment's `[sweep]`: the first compared pair's difference and, with a
/// baseline and an Oracle, the first condition's share of the Oracle's gain, over the first
/// numeric swept key, one line per value of the other keys.
pub fn draw_sweep(name: &str, rows: &[crate::sweep::SweepRow]) -> Result<Vec<Figure>, FigureError> {
    let mut out = Vec::new();
    // One set of figures per `[[scenario]]` the sweep was applied to.
    let mut bases: Vec<&str> = Vec::new();
    for r in rows {
        if !bases.contains(&r.scenario.as_str()) {
            bases.push(&r.scenario);
        }
    }
    for (b, base) in bases.iter().enumerate() {
        let rows: Vec<crate::sweep::SweepRow> = rows.iter().filter(|r| r.scenario == *base).cloned().collect();
        let Some(first) = rows.first() else { continue };
        let suffix = if bases.len() > 1 { format!("_scenario{b}") } else { String::new() };
        let about = if bases.len() > 1 { format!(" ({base})") } else { String::new() };
        let mut figure =
            |file: &str, title: String, y_desc: String, lines: crate::sweep::SweepLines| -> Result<(), FigureError> {
                let series: Vec<(Look, Vec<Ci>)> = lines
                    .lines
                    .iter()
                    .enumerate()
                    .map(|(k, (label, v))| (generic_look(k, label.clone()), v.clone()))
                    .collect();
                let y_range = padded(series.iter().flat_map(|(_, v)| v.iter().flat_map(|c| [c.1, c.2])).chain([0.0]));
                let x_range = padded(lines.x.iter().copied());
                out.push(render(
                    &format!("{name}_{file}{suffix}"),
                    &format!("{name}: {title}"),
                    &format!(
                        "{title} (means and 95% CIs) over {}; one line per value of the other swept keys.",
                        lines.x_key
                    ),
                    &Sweep {
                        letter: "",
                        title,
                        x_desc: lines.x_key.clone(),
                        y_desc,
                        x: lines.x,
                        series,
                        jitter: 0.007 * (x_range.1 - x_range.0),
                        x_range,
                        y_range,
                        // Low on the right, above the axis labels, whatever the number of lines.
                    },
                )?);
                Ok(())
            };
        if let Some(c) = first.comparisons.first() {
            let (x, y) = (c.x.clone(), c.y.clone());
            let diff = |r: &crate::sweep::SweepRow| {
                r.comparisons
                    .iter()
                    .find(|d| d.x == x && d.y == y)
                    .map(|d| (d.diff.diff, d.diff.ci95[0], d.diff.ci95[1]))
            };
            if let Some(lines) = crate::sweep::lines(&rows, diff) {
                let title = format!("{x} minus {y}, embodiment in the last 60 s{about}");
                figure("sweep_difference", title, format!("{x} - {y}"), lines)?;
            }
        }
        if let Some(s) = first.share_of_oracle_gain.first() {
            let cond = s.condition.clone();
            let share = |r: &crate::sweep::SweepRow| {
                let v = r.share_of_oracle_gain.iter().find(|s| s.condition == cond)?.share?;
                Some((v, v, v))
            };
            if let Some(lines) = crate::sweep::lines(&rows, share)
                .filter(|l| l.lines.iter().any(|(_, v)| v.iter().any(|p| p.0.is_finite())))
            {
                let title = format!("{cond}: share of the Oracle's gain{about}");
                figure("sweep_share", title, "share of the Oracle's gain".into(), lines)?;
            }
        }
    }
    Ok(out)
}

/// The check of a fit: observed against predicted bin frequencies per setting.
pub fn draw_fit_check(fit: &uee_study::fit::Fit) -> Result<Figure, FigureError> {
    let series = uee_study::fit::MODALITIES
        .iter()
        .enumerate()
        .map(|(m, name)| {
            let points = fit.bins.iter().filter(|b| b.modality == m).map(|b| (b.predicted, b.observed)).collect();
            (generic_look(m, (*name).to_string()), points)
        })
        .collect();
    render(
        "fit_bin_frequencies",
        &format!("{}: observed against predicted bin frequencies", fit.label),
        "Each point is one bin of one modality at one applied setting: the share of steps with that bin, against \
         the mean one-step-ahead prediction of the fitted model given each session's steps before.",
        &BinCheckPlot { title: format!("{}: observed against predicted bins", fit.label), series },
    )
}
