//! Reports of experiments: the paper's analyses (each an experiment file with its own report) and
//! a generic comparison report for any experiment.

use std::collections::BTreeMap;

use serde_json::{json, Map, Value};
use uee_study::experiment::Experiment;
use uee_study::paper::{self, METRICS};
use uee_study::stats::{Paired, Summary};
use uee_study::{claims, ScenarioResult};

use crate::{tables, Table};

/// What a report produced.
#[derive(Debug, Clone, Default)]
pub struct AnalysisOutput {
    pub tables: Vec<Table>,
    /// JSON files to write (their text, typed results serialized), by relative path.
    pub files: Vec<(String, String)>,
    /// Text files to write (markdown), by relative path.
    pub texts: Vec<(String, String)>,
    /// The points of the experiment's sweep, for its figures (empty without a sweep).
    pub sweep: Vec<crate::sweep::SweepRow>,
}

/// The results of the experiments run so far, by experiment name.
pub type Results = BTreeMap<String, Vec<ScenarioResult>>;

/// The names `uee reproduce --only` accepts, in the order it runs them.
pub fn analysis_names() -> Vec<&'static str> {
    paper::EXPERIMENT_FILES.iter().map(|(n, _)| *n).chain(["claims"]).collect()
}

/// What `--list` prints: name and description.
pub fn descriptions() -> Vec<(&'static str, String)> {
    let mut out: Vec<(&'static str, String)> =
        paper::EXPERIMENT_FILES.iter().map(|(n, _)| (*n, paper::experiment(n).description)).collect();
    out.push(("claims", "every number of the Results and Robustness text, the paper's value beside ours".into()));
    out
}

/// The analyses to run for the names asked for (claims needs all the others), in order; an
/// unknown name is an error listing the known ones.
pub fn select(names: &[String]) -> Result<Vec<&'static str>, String> {
    let known = analysis_names();
    let mut wanted: Vec<&str> = Vec::new();
    for n in names {
        if !known.contains(&n.as_str()) {
            return Err(format!("unknown analysis {n:?} in --only; allowed: {}", known.join(", ")));
        }
        if n == "claims" {
            wanted.extend(known.iter().copied());
        } else {
            wanted.push(n);
        }
    }
    Ok(known.into_iter().filter(|a| wanted.contains(a)).collect())
}

/// A JSON file's name and text: pretty-printed, with a final newline.
fn json_file(name: &str, value: &impl serde::Serialize) -> (String, String) {
    let text = serde_json::to_string_pretty(value).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    (name.to_string(), text + "\n")
}

/// The report an experiment asks for.
pub fn report(experiment: &Experiment, results: &[ScenarioResult]) -> AnalysisOutput {
    match experiment.report.as_str() {
        "main" => {
            let r = &results[0];
            AnalysisOutput {
                tables: vec![tables::table1(r)],
                files: vec![
                    json_file("per_operator.json", &paper::per_operator_json(r)),
                    json_file("summary.json", &paper::main_summary_json(r)),
                    json_file("trajectories.json", &paper::main_trajectories_json(r)),
                ],
                ..Default::default()
            }
        }
        "ablation" => {
            let ablation = paper::ablation(&results[0]);
            AnalysisOutput {
                tables: vec![tables::table2(&ablation)],
                files: vec![json_file("ablation.json", &ablation)],
                ..Default::default()
            }
        }
        "robustness" => {
            let robustness = paper::robustness(results);
            AnalysisOutput {
                tables: vec![tables::table3(&robustness)],
                files: vec![json_file("robustness.json", &robustness)],
                ..Default::default()
            }
        }
        "generalization" => {
            let generalization = paper::generalization(results);
            AnalysisOutput {
                tables: vec![tables::out_of_family_table(&generalization), tables::sweep_table(&generalization)],
                files: vec![json_file("generalization.json", &generalization)],
                ..Default::default()
            }
        }
        "epistemic" => {
            let epistemic = paper::epistemic(results);
            AnalysisOutput {
                tables: vec![tables::epistemic_table(&epistemic)],
                files: vec![json_file("epistemic.json", &epistemic)],
                ..Default::default()
            }
        }
        _ => comparison_report(experiment, results),
    }
}

/// The claims, from the results of the five paper experiments.
pub fn claims_report(results: &Results) -> AnalysisOutput {
    let generalization = &results["generalization"];
    let group = |g: &str| generalization.iter().filter(|r| r.group.as_deref() == Some(g)).cloned().collect::<Vec<_>>();
    let (out_of_family, sweep) = (group("out_of_family"), group("sweep"));
    let input = claims::PaperResults {
        main: &results["main"][0],
        ablation: &results["ablation"][0],
        robustness: &results["robustness"],
        out_of_family: &out_of_family,
        sweep: &sweep,
        epistemic: &results["epistemic"],
    };
    let list = claims::compute(&input);
    let table = tables::claims_table(&list);
    AnalysisOutput {
        texts: vec![("claims.md".into(), table.to_markdown())],
        tables: vec![table],
        files: vec![json_file("claims.json", &claims::claims_json(&list))],
        ..Default::default()
    }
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

/// Any experiment: per scenario, every condition's outcomes (mean and SD), the paired comparisons
/// the file asks for, and every operator's outcomes.
pub fn comparison_report(experiment: &Experiment, results: &[ScenarioResult]) -> AnalysisOutput {
    let mut out = AnalysisOutput::default();
    let mut scenarios = Vec::new();
    for r in results {
        let mut header = vec![
            "Condition",
            "Embodiment, last 60 s",
            "Embodiment, session",
            "Task success",
            "Setting changes",
            "Belief in true type, end",
        ];
        let gains = match (&experiment.baseline, &experiment.oracle) {
            (Some(b), Some(o)) => match (r.condition(b), r.condition(o)) {
                (Some(cb), Some(co)) => {
                    header.extend(["Gain over baseline [95% CI]", "Share of Oracle gain"]);
                    let base = cb.metric(METRICS[0].1);
                    let ceiling = Paired::of(&co.metric(METRICS[0].1), &base).diff;
                    Some((base, ceiling))
                }
                _ => None,
            },
            _ => None,
        };
        let mut t = Table::new(&format!("{}: {} ({} operators)", experiment.name, r.label, r.draws.len()), &header);
        let mut conditions = Map::new();
        for c in &r.conditions {
            let s = |i: usize| Summary::of(&c.metric(METRICS[i].1));
            let belief = if c.records.iter().any(|rec| !rec.belief_true.is_empty()) {
                Some(paper::final_belief(c))
            } else {
                None
            };
            let mut row = vec![
                c.name.clone(),
                tables::pm(s(0), 2),
                tables::pm(s(1), 2),
                tables::pm(s(2), 2),
                tables::pm(s(3), 1),
                belief.map_or("-".into(), |b| format!("{b:.2}")),
            ];
            let mut m = Map::new();
            if let Some((base, ceiling)) = &gains {
                let p = Paired::of(&c.metric(METRICS[0].1), base);
                let share = uee_study::paper::share_of_oracle_gain(p.diff, *ceiling);
                row.push(tables::diff_ci(p.diff, p.ci95, 3));
                row.push(share.map_or("-".into(), |x| format!("{:.0}%", 100.0 * x)));
                m.insert("gain_over_baseline".into(), json!({"diff": p.diff, "ci95": p.ci95, "dz": p.dz}));
                m.insert("share_of_oracle_gain".into(), json!(share));
            }
            t.row(row);
            for (key, f) in METRICS {
                m.insert(key.into(), json!(Summary::of(&c.metric(f))));
            }
            m.insert("belief_true_w_end".into(), json!(belief));
            conditions.insert(c.name.clone(), Value::Object(m));
        }
        let mut comparisons = Vec::new();
        for (x, y) in &experiment.compare {
            let (Some(cx), Some(cy)) = (r.condition(x), r.condition(y)) else { continue };
            for (key, f) in [METRICS[0], METRICS[1], METRICS[2]] {
                let p = Paired::of(&cx.metric(f), &cy.metric(f));
                comparisons.push(json!({"x": x, "y": y, "metric": key, "diff": p.diff, "ci95": p.ci95, "dz": p.dz, "n_differing": p.n_differing}));
                if key == "E" {
                    t.note.get_or_insert_with(String::new).push_str(&format!(
                        "{x} minus {y}, embodiment last 60 s: {} (dz {}, {} of {} operators differ)\n",
                        tables::diff_ci(p.diff, p.ci95, 3),
                        p.dz.map_or("-".into(), |d| format!("{d:.2}")),
                        p.n_differing,
                        r.draws.len()
                    ));
                }
            }
        }
        if let Some(n) = t.note.as_mut() {
            n.pop();
        }
        out.tables.push(t);
        scenarios.push(json!({
            "label": r.label,
            "group": r.group,
            "mechanical_transparency": r.mechanical_transparency,
            "n_operators": r.draws.len(),
            "conditions": conditions,
            "comparisons": comparisons,
        }));
    }
    out.files.push(json_file(
        "results.json",
        &json!({"experiment": experiment.name, "description": experiment.description, "scenarios": scenarios}),
    ));
    let rows = crate::sweep::rows(experiment, results);
    if let Some(t) = crate::sweep::table(experiment, &rows) {
        out.tables.push(t);
        let text = serde_json::to_string_pretty(&rows).expect("numbers serialize") + "\n";
        out.texts.push(("sweep.json".into(), text));
    }
    out.sweep = rows;
    if let Some((table, text)) = pilot_fits(results) {
        out.tables.push(table);
        out.texts.push(("pilot_fits.json".into(), text));
    }
    // Every operator's outcomes, serialized straight from the results: no JSON tree in memory,
    // which matters for large populations.
    let text = serde_json::to_string_pretty(&PerOperator(results)).expect("numbers serialize") + "\n";
    out.texts.push(("per_operator.json".into(), text));
    out
}

/// `per_operator.json` of the comparison report: `{label: {w, position, condition: {metric: [...]}}}`.
struct PerOperator<'a>(&'a [ScenarioResult]);

struct ScenarioOperators<'a>(&'a ScenarioResult);

struct ConditionOperators<'a>(&'a uee_study::ConditionResult);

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
            m.serialize_entry(&c.name, &ConditionOperators(c))?;
        }
        m.end()
    }
}

impl serde::Serialize for ConditionOperators<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(METRICS.len()))?;
        for (key, f) in METRICS {
            m.serialize_entry(key, &self.0.metric(f))?;
        }
        m.end()
    }
}
