//! The sweep report: one row per point of an experiment's `[sweep]`, the paired comparisons the
//! file asks for and each condition's share of the Oracle's gain; the same rows feed the table,
//! `sweep.json` and the figures.

use serde::Serialize;
use uee_study::experiment::{Experiment, SweptValue};
use uee_study::paper::{share_of_oracle_gain, METRICS};
use uee_study::stats::Paired;
use uee_study::ScenarioResult;

use crate::{tables, Table};

/// One compared pair at one point.
#[derive(Debug, Clone, Serialize)]
pub struct SweepDiff {
    pub x: String,
    pub y: String,
    /// `x - y`, embodiment in the last 60 s, with its 95% CI and dz.
    pub diff: Paired,
}

/// One condition's share of the Oracle's gain over the baseline at one point.
#[derive(Debug, Clone, Serialize)]
pub struct SweepShare {
    pub condition: String,
    pub share: Option<f64>,
}

/// One point of the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    pub label: String,
    /// The `[[scenario]]` the point belongs to (its label before the point).
    pub scenario: String,
    pub point: Vec<SweptValue>,
    pub n_operators: usize,
    pub comparisons: Vec<SweepDiff>,
    pub share_of_oracle_gain: Vec<SweepShare>,
}

/// The pairs a sweep reports: the file's `compare`, else every condition against the baseline.
fn pairs(exp: &Experiment, r: &ScenarioResult) -> Vec<(String, String)> {
    if !exp.compare.is_empty() {
        return exp.compare.clone();
    }
    match &exp.baseline {
        Some(b) => r.conditions.iter().filter(|c| &c.name != b).map(|c| (c.name.clone(), b.clone())).collect(),
        None => Vec::new(),
    }
}

/// The rows of a sweep; empty when the experiment sweeps nothing.
pub fn rows(exp: &Experiment, results: &[ScenarioResult]) -> Vec<SweepRow> {
    let e60 = METRICS[0].1;
    results
        .iter()
        .filter(|r| !r.sweep.is_empty())
        .map(|r| {
            let comparisons = pairs(exp, r)
                .into_iter()
                .filter_map(|(x, y)| {
                    let (cx, cy) = (r.condition(&x)?, r.condition(&y)?);
                    Some(SweepDiff { diff: Paired::of(&cx.metric(e60), &cy.metric(e60)), x, y })
                })
                .collect();
            let share_of_oracle_gain = match (&exp.baseline, &exp.oracle) {
                (Some(b), Some(o)) => match (r.condition(b), r.condition(o)) {
                    (Some(cb), Some(co)) => {
                        let base = cb.metric(e60);
                        let ceiling = Paired::of(&co.metric(e60), &base).diff;
                        r.conditions
                            .iter()
                            .filter(|c| &c.name != b && &c.name != o)
                            .map(|c| SweepShare {
                                condition: c.name.clone(),
                                share: share_of_oracle_gain(Paired::of(&c.metric(e60), &base).diff, ceiling),
                            })
                            .collect()
                    }
                    _ => Vec::new(),
                },
                _ => Vec::new(),
            };
            SweepRow {
                scenario: r.label.rsplit_once(" [").map_or(r.label.as_str(), |(base, _)| base).to_string(),
                label: r.label.clone(),
                point: r.sweep.clone(),
                n_operators: r.draws.len(),
                comparisons,
                share_of_oracle_gain,
            }
        })
        .collect()
}

/// Every combination in one table.
pub fn table(exp: &Experiment, rows: &[SweepRow]) -> Option<Table> {
    let first = rows.first()?;
    let mut header: Vec<String> = vec!["scenario".into()];
    header.extend(first.point.iter().map(|v| v.key.clone()));
    header.extend(first.comparisons.iter().map(|c| format!("{} - {}, last 60 s [95% CI]", c.x, c.y)));
    header.extend(first.share_of_oracle_gain.iter().map(|s| format!("{}: share of Oracle gain", s.condition)));
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut t = Table::new(&format!("{}: the sweep ({} points)", exp.name, rows.len()), &header);
    for row in rows {
        let mut cells: Vec<String> = vec![row.scenario.clone()];
        cells.extend(row.point.iter().map(|v| v.value.clone()));
        cells.extend(row.comparisons.iter().map(|c| tables::diff_ci(c.diff.diff, c.diff.ci95, 3)));
        cells.extend(
            row.share_of_oracle_gain.iter().map(|s| s.share.map_or("-".into(), |x| format!("{:.0}%", 100.0 * x))),
        );
        t.row(cells);
    }
    Some(t)
}

/// A mean with its 95% CI: (mean, low, high).
pub type Interval = (f64, f64, f64);

/// A figure's data: an outcome over the first numeric swept key, one line per combination of
/// the other keys, each point a mean with its 95% CI.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepLines {
    pub x_key: String,
    pub x: Vec<f64>,
    /// (label of the other keys' values, one (mean, low, high) per x).
    pub lines: Vec<(String, Vec<Interval>)>,
}

/// The lines of `outcome` (None where a point lacks it) over the first numeric key.
pub fn lines(rows: &[SweepRow], outcome: impl Fn(&SweepRow) -> Option<Interval>) -> Option<SweepLines> {
    let first = rows.first()?;
    let xi = first.point.iter().position(|v| v.number.is_some())?;
    let mut x: Vec<f64> = rows.iter().filter_map(|r| r.point.get(xi)?.number).collect();
    x.sort_by(f64::total_cmp);
    x.dedup();
    let mut lines: Vec<(String, Vec<Interval>)> = Vec::new();
    for row in rows {
        let others: Vec<String> = row
            .point
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != xi)
            .map(|(_, v)| format!("{}={}", v.key, v.value))
            .collect();
        let label = others.join(", ");
        let Some(at) = row.point.get(xi).and_then(|v| v.number).and_then(|n| x.iter().position(|&v| v == n)) else {
            continue;
        };
        let slot = match lines.iter().position(|(l, _)| *l == label) {
            Some(k) => k,
            None => {
                lines.push((label, vec![(f64::NAN, f64::NAN, f64::NAN); x.len()]));
                lines.len() - 1
            }
        };
        if let Some(v) = outcome(row) {
            lines[slot].1[at] = v;
        }
    }
    Some(SweepLines { x_key: first.point[xi].key.clone(), x, lines })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(noise: f64, drift: f64, diff: f64) -> SweepRow {
        let v = |key: &str, x: f64| SweptValue { key: key.into(), value: x.to_string(), number: Some(x) };
        SweepRow {
            label: format!("s [{noise}, {drift}]"),
            scenario: "s".into(),
            point: vec![v("noise", noise), v("drift", drift)],
            n_operators: 10,
            comparisons: vec![SweepDiff {
                x: "UEE".into(),
                y: "MT".into(),
                diff: Paired { diff, ci95: [diff - 0.1, diff + 0.1], dz: None, n_differing: 0 },
            }],
            share_of_oracle_gain: vec![],
        }
    }

    #[test]
    fn lines_run_over_the_first_key_one_per_value_of_the_others() {
        let rows = vec![row(0.3, 0.0, 3.0), row(0.1, 0.0, 1.0), row(0.1, 0.02, 2.0), row(0.3, 0.02, 4.0)];
        let l = lines(&rows, |r| r.comparisons.first().map(|c| (c.diff.diff, c.diff.ci95[0], c.diff.ci95[1]))).unwrap();
        assert_eq!(l.x_key, "noise");
        assert_eq!(l.x, vec![0.1, 0.3]);
        assert_eq!(l.lines.len(), 2);
        assert_eq!(l.lines[0].0, "drift=0");
        assert_eq!(l.lines[0].1.iter().map(|p| p.0).collect::<Vec<_>>(), vec![1.0, 3.0]);
        assert_eq!(l.lines[1].1.iter().map(|p| p.0).collect::<Vec<_>>(), vec![2.0, 4.0]);
        let t = table(&uee_study::paper::experiment("main"), &rows).unwrap();
        assert_eq!(t.rows.len(), 4);
    }
}
