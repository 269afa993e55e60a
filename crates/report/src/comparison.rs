//! The report of any experiment (`report = "comparison"`): per scenario, every condition's
//! outcomes, the paired comparisons the file asks for, the gains over a baseline as shares of the
//! Oracle's, the pilot fits, every operator's outcomes. Typed results, serialized as
//! `results.json`, `pilot_fits.json` and `per_operator.json`, read by the tables.

use serde::Serialize;
use uee_study::experiment::Experiment;
use uee_study::paper::{self, METRICS};
use uee_study::stats::{Paired, Summary};
use uee_study::{ConditionResult, ScenarioResult};

use crate::analysis::{json_file, AnalysisOutput};
use crate::{tables, Table};

/// One condition of a scenario: its gain over the baseline (with a baseline and an Oracle), every
/// outcome metric's mean and SD, and the belief in the true type at the end (where recorded).
#[derive(Debug, Clone, PartialEq)]
pub struct ConditionSummary {
    pub name: String,
    pub gain: Option<Gain>,
    /// In the order of [`METRICS`].
    pub metrics: Vec<(&'static str, Summary)>,
    pub belief_true_w_end: Option<f64>,
}

/// A condition's gain over the baseline in the last 60 s, and its share of the Oracle's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gain {
    pub over_baseline: Paired,
    pub share_of_oracle_gain: Option<f64>,
}

impl Serialize for ConditionSummary {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(None)?;
        if let Some(g) = &self.gain {
            m.serialize_entry("gain_over_baseline", &g.over_baseline)?;
            m.serialize_entry("share_of_oracle_gain", &g.share_of_oracle_gain)?;
        }
        for (key, summary) in &self.metrics {
            m.serialize_entry(key, summary)?;
        }
        m.serialize_entry("belief_true_w_end", &self.belief_true_w_end)?;
        m.end()
    }
}

/// One paired comparison the file asks for, on one metric.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComparisonEntry {
    pub x: String,
    pub y: String,
    pub metric: &'static str,
    pub diff: f64,
    pub ci95: [f64; 2],
    pub dz: Option<f64>,
    pub n_differing: usize,
}

/// One scenario of `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioSummary {
    pub label: String,
    pub group: Option<String>,
    pub mechanical_transparency: usize,
    pub n_operators: usize,
    #[serde(serialize_with = "by_name")]
    pub conditions: Vec<ConditionSummary>,
    pub comparisons: Vec<ComparisonEntry>,
}

fn by_name<S: serde::Serializer>(conditions: &[ConditionSummary], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(conditions.iter().map(|c| (&c.name, c)))
}

/// `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComparisonResults {
    pub experiment: String,
    pub description: String,
    pub scenarios: Vec<ScenarioSummary>,
}

/// The baseline's last-60-s embodiment and the Oracle's gain over it, when the file names both.
fn baseline(experiment: &Experiment, r: &ScenarioResult) -> Option<(Vec<f64>, f64)> {
    let (b, o) = (experiment.baseline.as_ref()?, experiment.oracle.as_ref()?);
    let (cb, co) = (r.condition(b)?, r.condition(o)?);
    let base = cb.metric(METRICS[0].1);
    let ceiling = Paired::of(&co.metric(METRICS[0].1), &base).diff;
    Some((base, ceiling))
}

fn condition_summary(c: &ConditionResult, baseline: Option<&(Vec<f64>, f64)>) -> ConditionSummary {
    let gain = baseline.map(|(base, ceiling)| {
        let over_baseline = Paired::of(&c.metric(METRICS[0].1), base);
        Gain { over_baseline, share_of_oracle_gain: paper::share_of_oracle_gain(over_baseline.diff, *ceiling) }
    });
    ConditionSummary {
        name: c.name.clone(),
        gain,
        metrics: METRICS.iter().map(|(key, f)| (*key, Summary::of(&c.metric(*f)))).collect(),
        belief_true_w_end: c.records.iter().any(|rec| !rec.belief_true.is_empty()).then(|| paper::final_belief(c)),
    }
}

/// The typed summary of one scenario.
pub fn scenario_summary(experiment: &Experiment, r: &ScenarioResult) -> ScenarioSummary {
    let base = baseline(experiment, r);
    let conditions = r.conditions.iter().map(|c| condition_summary(c, base.as_ref())).collect();
    let mut comparisons = Vec::new();
    for (x, y) in &experiment.compare {
        let (Some(cx), Some(cy)) = (r.condition(x), r.condition(y)) else { continue };
        for (key, f) in [METRICS[0], METRICS[1], METRICS[2]] {
            let p = Paired::of(&cx.metric(f), &cy.metric(f));
            comparisons.push(ComparisonEntry {
                x: x.clone(),
                y: y.clone(),
                metric: key,
                diff: p.diff,
                ci95: p.ci95,
                dz: p.dz,
                n_differing: p.n_differing,
            });
        }
    }
    ScenarioSummary {
        label: r.label.clone(),
        group: r.group.clone(),
        mechanical_transparency: r.mechanical_transparency,
        n_operators: r.draws.len(),
        conditions,
        comparisons,
    }
}

/// A scenario's table: every condition's outcomes, its gain and share, the comparisons' notes.
pub fn scenario_table(experiment: &Experiment, s: &ScenarioSummary) -> Table {
    let mut header = vec![
        "Condition",
        "Embodiment, last 60 s",
        "Embodiment, session",
        "Task success",
        "Setting changes",
        "Belief in true type, end",
    ];
    let gains = s.conditions.first().is_some_and(|c| c.gain.is_some());
    if gains {
        header.extend(["Gain over baseline [95% CI]", "Share of Oracle gain"]);
    }
    let mut t = Table::new(&format!("{}: {} ({} operators)", experiment.name, s.label, s.n_operators), &header);
    for c in &s.conditions {
        let m = |i: usize| c.metrics[i].1;
        let mut row = vec![
            c.name.clone(),
            tables::pm(m(0), 2),
            tables::pm(m(1), 2),
            tables::pm(m(2), 2),
            tables::pm(m(3), 1),
            c.belief_true_w_end.map_or("-".into(), |b| format!("{b:.2}")),
        ];
        if let Some(g) = &c.gain {
            row.push(tables::diff_ci(g.over_baseline.diff, g.over_baseline.ci95, 3));
            row.push(g.share_of_oracle_gain.map_or("-".into(), |x| format!("{:.0}%", 100.0 * x)));
        }
        t.row(row);
    }
    let notes: Vec<String> = s
        .comparisons
        .iter()
        .filter(|e| e.metric == METRICS[0].0)
        .map(|e| {
            format!(
                "{} minus {}, embodiment last 60 s: {} (dz {}, {} of {} operators differ)",
                e.x,
                e.y,
                tables::diff_ci(e.diff, e.ci95, 3),
                e.dz.map_or("-".into(), |d| format!("{d:.2}")),
                e.n_differing,
                s.n_operators
            )
        })
        .collect();
    if !notes.is_empty() {
        t.note = Some(notes.join("\n"));
    }
    t
}

/// Any experiment: per scenario, every condition's outcomes (mean and SD), the paired comparisons
/// the file asks for, and every operator's outcomes.
pub fn comparison_report(experiment: &Experiment, results: &[ScenarioResult]) -> AnalysisOutput {
    let mut out = AnalysisOutput::default();
    let scenarios: Vec<ScenarioSummary> = results.iter().map(|r| scenario_summary(experiment, r)).collect();
    out.tables = scenarios.iter().map(|s| scenario_table(experiment, s)).collect();
    let file = ComparisonResults {
        experiment: experiment.name.clone(),
        description: experiment.description.clone(),
        scenarios,
    };
    out.files.push(json_file("results.json", &file));
    let rows = crate::sweep::rows(experiment, results);
    if let Some(t) = crate::sweep::table(experiment, &rows) {
        out.tables.push(t);
        out.texts.push(json_file("sweep.json", &rows));
    }
    out.sweep = rows;
    if let Some((table, text)) = pilot_fits(results) {
        out.tables.push(table);
        out.texts.push(("pilot_fits.json".into(), text));
    }
    // Every operator's outcomes, serialized straight from the results: no JSON tree in memory,
    // which matters for large populations.
    out.texts.push(json_file("per_operator.json", &PerOperator(results)));
    out
}

/// The fits of the fitted conditions to their scenario's pilot: a table of the scalar estimates
/// with their 95 % intervals, and `pilot_fits.json` (every fit whole), if there are any.
fn pilot_fits(results: &[ScenarioResult]) -> Option<(Table, String)> {
    #[derive(serde::Serialize)]
    struct Scenario<'a> {
        label: &'a str,
        fits: &'a [uee_study::PilotFit],
    }
    let with: Vec<&ScenarioResult> = results.iter().filter(|r| !r.pilot_fits.is_empty()).collect();
    let first = with.first()?.pilot_fits.first()?;
    let keys: Vec<&str> = first
        .fit
        .estimates
        .iter()
        .filter(|e| e.parameter != uee_study::fit::Parameter::TypePrior)
        .map(|e| e.key.as_str())
        .collect();
    let mut header = vec!["Scenario, condition", "model (lowest BIC of)", "sessions"];
    header.extend(keys.iter().map(|k| k.rsplit('.').next().unwrap_or(k)));
    let mut t = Table::new("Pilot fits: estimate [95% CI]", &header);
    for r in &with {
        for f in &r.pilot_fits {
            let model = if f.compared.is_empty() {
                f.fit.label.clone()
            } else {
                format!("{} (of {})", f.fit.label, f.compared.len())
            };
            let mut row = vec![format!("{}, {}", r.label, f.condition), model, f.fit.sessions.to_string()];
            for key in &keys {
                row.push(f.fit.estimates.iter().find(|e| e.key == *key).map_or("-".into(), |e| match e.ci95 {
                    Some([lo, hi]) => format!("{:.3} [{lo:.3}, {hi:.3}]", e.value),
                    None => format!("{:.3}", e.value),
                }));
            }
            t.row(row);
        }
    }
    t.note = Some("Each fitted condition's model, fitted to its scenario's pilot sessions (pilot_fits.json holds every estimate, the type prior included).".into());
    let all: Vec<Scenario> = with.iter().map(|r| Scenario { label: &r.label, fits: &r.pilot_fits }).collect();
    let text = serde_json::to_string_pretty(&all).ok()? + "\n";
    Some((t, text))
}

/// `per_operator.json` of the comparison report: `{label: {w, position, condition: {metric: [...]}}}`.
struct PerOperator<'a>(&'a [ScenarioResult]);

struct ScenarioOperators<'a>(&'a ScenarioResult);

impl serde::Serialize for PerOperator<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(self.0.iter().map(|r| (&r.label, ScenarioOperators(r))))
    }
}

impl serde::Serialize for ScenarioOperators<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let r = self.0;
        let mut m = s.serialize_map(Some(2 + r.conditions.len()))?;
        m.serialize_entry("w", &r.draws.iter().map(|d| d.initial_type()).collect::<Vec<_>>())?;
        m.serialize_entry("position", &r.draws.iter().map(|d| d.position.value()).collect::<Vec<_>>())?;
        for c in &r.conditions {
            m.serialize_entry(&c.name, &paper::condition_metrics(c))?;
        }
        m.end()
    }
}
