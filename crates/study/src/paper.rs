//! The paper's analyses as scenario tables (SPEC section 6) and the summaries each reports.

use serde_json::{json, Map, Value};
use uee_embodiment::{SessionOutcome, TYPE_POSITIONS};

use crate::experiment::Experiment;
use crate::runner::{ConditionResult, ScenarioResult};
use crate::scenario::Scenario;
use crate::stats::{mean, Paired, Summary};

/// Reads one outcome metric of a session.
pub type Metric = fn(&SessionOutcome) -> f64;

/// The per-operator metrics of the reference's results, by their keys.
pub const METRICS: [(&str, Metric); 7] = [
    ("E", |o| o.e_last60),
    ("E_all", |o| o.e_all),
    ("succ", |o| o.success),
    ("switches", |o| o.switches),
    ("lowgain", |o| o.low_gain),
    ("matched", |o| o.matched_last60),
    ("t_matched", |o| o.t_matched),
];

/// The paper's analyses as shipped experiment files (`experiments/*.toml`), in the order
/// `uee reproduce` runs them.
pub const EXPERIMENT_FILES: [(&str, &str); 5] = [
    ("main", include_str!("../../../experiments/main.toml")),
    ("ablation", include_str!("../../../experiments/ablation.toml")),
    ("robustness", include_str!("../../../experiments/robustness.toml")),
    ("generalization", include_str!("../../../experiments/generalization.toml")),
    ("epistemic", include_str!("../../../experiments/epistemic.toml")),
];

/// One of the paper's analyses, loaded from its shipped file (checked by the tests, so it loads).
pub fn experiment(name: &str) -> Experiment {
    let (_, text) =
        EXPERIMENT_FILES.iter().find(|(n, _)| *n == name).unwrap_or_else(|| panic!("no shipped experiment {name}"));
    crate::experiment::load(text, &format!("experiments/{name}.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// The main experiment: 300 operators, seed 2026, nine conditions.
pub fn main_scenario() -> Scenario {
    experiment("main").scenarios.remove(0)
}

/// The ablation: the main experiment's operators and streams, one UEE variant per row.
pub fn ablation_scenario() -> Scenario {
    experiment("ablation").scenarios.remove(0)
}

/// The 22 robustness scenarios of SPEC section 6, in order.
pub fn robustness_scenarios() -> Vec<Scenario> {
    experiment("robustness").scenarios
}

/// The out-of-family populations.
pub fn out_of_family_scenarios() -> Vec<Scenario> {
    experiment("generalization").scenarios.into_iter().filter(|s| s.group.as_deref() == Some("out_of_family")).collect()
}

/// The population sweep over the fraction of balanced operators.
pub fn sweep_scenarios() -> Vec<Scenario> {
    experiment("generalization").scenarios.into_iter().filter(|s| s.group.as_deref() == Some("sweep")).collect()
}

/// The UEE against the expected-utility controller where information might matter.
pub fn epistemic_scenarios() -> Vec<Scenario> {
    experiment("epistemic").scenarios
}

/// The rows of Table 1, in the paper's order: (condition key, label).
pub const TABLE1_ROWS: [(&str, &str); 9] = [
    ("MT", "Mechanical Transparency"),
    ("Yoked", "Yoked schedule"),
    ("NaivePE", "Naive PE minimizer"),
    ("UEE", "UEE"),
    ("UEE_nodwell", "UEE without dwell"),
    ("UEE_utility", "Expected-utility controller"),
    ("TS", "Thompson sampling"),
    ("UCB", "UCB"),
    ("Oracle", "Oracle"),
];

fn condition<'a>(result: &'a ScenarioResult, name: &str) -> &'a ConditionResult {
    result.condition(name).unwrap_or_else(|| panic!("scenario {:?} has no condition {name:?}", result.label))
}

/// `per_operator.json`: the reference's layout (`w`, `uee_schedules`, then every condition's metrics).
pub fn per_operator_json(result: &ScenarioResult) -> Value {
    let mut out = Map::new();
    out.insert("w".into(), json!(result.draws.iter().map(|d| d.initial_type()).collect::<Vec<_>>()));
    let uee = condition(result, "UEE");
    out.insert("uee_schedules".into(), json!(uee.records.iter().map(|r| r.settings.clone()).collect::<Vec<_>>()));
    for c in &result.conditions {
        let mut m = Map::new();
        for (key, f) in METRICS {
            let values = c.metric(f);
            let v = if key == "switches" {
                json!(values.iter().map(|&x| x as u64).collect::<Vec<_>>())
            } else {
                json!(values)
            };
            m.insert(key.into(), v);
        }
        out.insert(c.name.clone(), Value::Object(m));
    }
    Value::Object(out)
}

/// Belief in the true type and MAP accuracy at given times (seconds, i.e. after that many steps).
/// Sessions shorter than `seconds` count at their last step; without recorded beliefs both are NaN.
pub fn belief_at(records: &[uee_embodiment::SessionRecord], seconds: usize) -> (f64, f64) {
    let at = |r: &uee_embodiment::SessionRecord| seconds.clamp(1, r.belief_true.len().max(1)) - 1;
    let with_beliefs: Vec<&uee_embodiment::SessionRecord> =
        records.iter().filter(|r| !r.belief_true.is_empty()).collect();
    let belief: Vec<f64> = with_beliefs.iter().map(|r| r.belief_true[at(r)]).collect();
    let correct: Vec<f64> =
        with_beliefs.iter().map(|r| f64::from(u8::from(r.map_type[at(r)] == r.belief_type[at(r)]))).collect();
    (mean(&belief), mean(&correct))
}

/// The paired comparisons the paper reports for the main experiment: (name, x, y).
pub const MAIN_TESTS: [(&str, &str); 9] = [
    ("UEE", "MT"),
    ("UEE", "Yoked"),
    ("Yoked", "MT"),
    ("UEE", "Oracle"),
    ("UEE", "UCB"),
    ("UEE", "TS"),
    ("UEE", "NaivePE"),
    ("UEE_nodwell", "UEE"),
    ("UEE_utility", "UEE"),
];

/// `summary.json` of the main experiment.
pub fn main_summary_json(result: &ScenarioResult) -> Value {
    let mut conditions = Map::new();
    for c in &result.conditions {
        let mut m = Map::new();
        for (key, f) in METRICS {
            m.insert(key.into(), json!(Summary::of(&c.metric(f))));
        }
        conditions.insert(c.name.clone(), Value::Object(m));
    }
    let types: Vec<usize> = result.draws.iter().map(|d| d.initial_type()).collect();
    let mut by_type = Map::new();
    for c in &result.conditions {
        let e = c.metric(|o| o.e_last60);
        let mut m = Map::new();
        for w in 0..TYPE_POSITIONS.len() {
            let values: Vec<f64> = e.iter().zip(&types).filter(|(_, &t)| t == w).map(|(&v, _)| v).collect();
            m.insert(w.to_string(), json!({"n": values.len(), "mean": mean(&values)}));
        }
        by_type.insert(c.name.clone(), Value::Object(m));
    }
    let uee = condition(result, "UEE");
    let mut belief = Map::new();
    for t in [10, 30, 60, 120] {
        let (b, c) = belief_at(&uee.records, t);
        belief.insert(format!("t{t}"), json!(b));
        if t < 120 {
            belief.insert(format!("map_correct_t{t}"), json!(c));
        }
    }
    let mut tests = Map::new();
    for (x, y) in MAIN_TESTS {
        for (key, f) in [("E", METRICS[0].1), ("E_all", METRICS[1].1), ("succ", METRICS[2].1)] {
            let p = Paired::of(&condition(result, x).metric(f), &condition(result, y).metric(f));
            tests.insert(format!("{x}_vs_{y}_{key}"), json!(p));
        }
    }
    json!({
        "n_operators": result.draws.len(),
        "mechanical_transparency": result.mechanical_transparency,
        "conditions": conditions,
        "E_by_W": by_type,
        "belief_true_W": belief,
        "tests": tests,
    })
}

/// Per-step means over operators of one condition: embodiment and (if recorded) belief in the true type.
pub fn mean_trajectory(c: &ConditionResult, f: impl Fn(&uee_embodiment::SessionRecord, usize) -> f64) -> Vec<f64> {
    let steps = c.records.first().map_or(0, |r| r.settings.len());
    (0..steps).map(|t| mean(&c.records.iter().map(|r| f(r, t)).collect::<Vec<_>>())).collect()
}

/// `trajectories.json` of the main experiment: per-step mean embodiment per condition, and the
/// UEE's per-step belief in the true type per operator (the data of Figure 2).
pub fn main_trajectories_json(result: &ScenarioResult) -> Value {
    let mut embodiment = Map::new();
    for c in &result.conditions {
        embodiment.insert(c.name.clone(), json!(mean_trajectory(c, |r, t| f64::from(r.embodiment[t]))));
    }
    let uee = condition(result, "UEE");
    json!({
        "mean_embodiment": embodiment,
        "uee_belief_true_W": uee.records.iter().map(|r| r.belief_true.clone()).collect::<Vec<_>>(),
        "uee_map_correct": uee.records.iter().map(|r| r.map_type.iter().zip(&r.belief_type).map(|(a, b)| a == b).collect::<Vec<_>>()).collect::<Vec<_>>(),
    })
}

/// `ablation.json`: an object keyed by the row labels.
pub fn ablation_json(result: &ScenarioResult) -> Value {
    let full = &result.conditions[0];
    let mut out = Map::new();
    for (k, c) in result.conditions.iter().enumerate() {
        let e = c.metric(|o| o.e_last60);
        let succ = c.metric(|o| o.success);
        let mut row = json!({
            "E": mean(&e),
            "E_sd": crate::stats::sd(&e),
            "succ": mean(&succ),
            "succ_sd": crate::stats::sd(&succ),
            "lowgain": mean(&c.metric(|o| o.low_gain)),
            "midgain_last60": mean(&c.metric(|o| o.mid_gain_last60)),
            "matched_last60": mean(&c.metric(|o| o.matched_last60)),
        });
        if k > 0 {
            row["E_minus_full"] = json!(Paired::of(&e, &full.metric(|o| o.e_last60)));
            row["succ_minus_full"] = json!(Paired::of(&succ, &full.metric(|o| o.success)));
        }
        out.insert(c.name.clone(), row);
    }
    Value::Object(out)
}

// ---------------------------------------------------------------------------------------------
// Robustness (Table 3, Figure 3)

/// Mean belief in the true type at the last step (the type after any change).
pub fn final_belief(c: &ConditionResult) -> f64 {
    mean(&c.records.iter().map(|r| r.belief_true.last().copied().unwrap_or(f64::NAN)).collect::<Vec<_>>())
}

/// `robustness.json`: one entry per scenario, and the mean trajectories of Figure 3B.
pub fn robustness_json(results: &[ScenarioResult]) -> Value {
    let entries: Vec<Value> = results
        .iter()
        .map(|r| {
            let (uee, mt) = (condition(r, "UEE"), condition(r, "MT"));
            let (e_uee, e_mt) = (uee.metric(|o| o.e_last60), mt.metric(|o| o.e_last60));
            let p = Paired::of(&e_uee, &e_mt);
            json!({
                "label": r.label,
                "UEE": mean(&e_uee),
                "MT": mean(&e_mt),
                "diff": p.diff,
                "ci95": p.ci95,
                "dz": p.dz,
                "belief_true_w_end": final_belief(uee),
            })
        })
        .collect();
    let trajectories: Vec<Value> = results
        .iter()
        .map(|r| {
            let (uee, mt) = (condition(r, "UEE"), condition(r, "MT"));
            json!({
                "label": r.label,
                "UEE_E": mean_trajectory(uee, |rec, t| f64::from(rec.embodiment[t])),
                "MT_E": mean_trajectory(mt, |rec, t| f64::from(rec.embodiment[t])),
                "UEE_belief_true_W": mean_trajectory(uee, |rec, t| rec.belief_true[t]),
            })
        })
        .collect();
    json!({"scenarios": entries, "trajectories": trajectories})
}

// ---------------------------------------------------------------------------------------------
// Out-of-family and population sweep (Figure 4)

/// The share of the Oracle's gain over MT that the UEE achieves (None when the Oracle gains nothing).
pub fn share_of_oracle_gain(uee_minus_mt: f64, oracle_minus_mt: f64) -> Option<f64> {
    (oracle_minus_mt > 1e-9).then(|| uee_minus_mt / oracle_minus_mt)
}

fn generalization_entry(r: &ScenarioResult) -> Value {
    let e = |name: &str| condition(r, name).metric(|o| o.e_last60);
    let (uee, mt, oracle) = (e("UEE"), e("MT"), e("Oracle"));
    let (u_m, o_m, u_o) = (Paired::of(&uee, &mt), Paired::of(&oracle, &mt), Paired::of(&uee, &oracle));
    let setting = uee_embodiment::Setting::from_index(r.mechanical_transparency).expect("a setting");
    json!({
        "label": r.label,
        "MT_setting": [setting.gain, setting.mapping],
        "UEE": mean(&uee),
        "MT": mean(&mt),
        "Oracle": mean(&oracle),
        "UEE_minus_MT": u_m.diff,
        "UEE_minus_MT_ci": u_m.ci95,
        "dz_MT": u_m.dz,
        "Oracle_minus_MT": o_m.diff,
        "Oracle_minus_MT_ci": o_m.ci95,
        "UEE_minus_Oracle": u_o.diff,
        "UEE_minus_Oracle_ci": u_o.ci95,
        "share_of_oracle_gain": share_of_oracle_gain(u_m.diff, o_m.diff),
    })
}

/// `generalization.json`: `{out_of_family: [...], sweep: [...]}`, by the scenarios' groups.
pub fn generalization_json(results: &[ScenarioResult]) -> Value {
    fn group<'a>(results: &'a [ScenarioResult], g: &'static str) -> impl Iterator<Item = &'a ScenarioResult> {
        results.iter().filter(move |r| r.group.as_deref() == Some(g))
    }
    let sweep: Vec<Value> = group(results, "sweep")
        .map(|r| {
            let mut v = generalization_entry(r);
            v["p_balanced"] = match r.population.type_weights() {
                Some(w) => json!(w[2]),
                None => Value::Null,
            };
            v
        })
        .collect();
    json!({"out_of_family": group(results, "out_of_family").map(generalization_entry).collect::<Vec<_>>(), "sweep": sweep})
}

// ---------------------------------------------------------------------------------------------
// Information gain

/// `epistemic.json`.
pub fn epistemic_json(results: &[ScenarioResult]) -> Value {
    Value::Array(
        results
            .iter()
            .map(|r| {
                let (a, b) = (condition(r, "UEE").metric(|o| o.e_last60), condition(r, "utility_only").metric(|o| o.e_last60));
                let p = Paired::of(&a, &b);
                json!({"label": r.label, "UEE": mean(&a), "utility_only": mean(&b), "diff": p.diff, "ci95": p.ci95, "n_differing": p.n_differing})
            })
            .collect(),
    )
}
