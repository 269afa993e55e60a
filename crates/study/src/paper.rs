//! The paper's analyses as scenario tables (SPEC section 6) and the summaries each reports.

use serde_json::{json, Map, Value};
use uee_embodiment::{Preferences, SessionOutcome, UeeConfig, SESSION_STEPS, TYPE_POSITIONS};

use crate::runner::{ConditionResult, ScenarioResult};
use crate::scenario::{Condition, ControllerSpec, PopulationDraw, Recording, Scenario, StreamLayout};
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

/// The nine conditions of the main experiment, in the reference's order.
pub fn main_conditions() -> Vec<Condition> {
    vec![
        Condition::new("MT", ControllerSpec::MechanicalTransparency),
        Condition::new("Yoked", ControllerSpec::Yoked { source: "UEE".into() }),
        Condition::uee("UEE", UeeConfig::default()),
        Condition::new("Oracle", ControllerSpec::Oracle),
        Condition::uee("NaivePE", UeeConfig::naive_prediction_error()),
        Condition::uee("UEE_nodwell", UeeConfig { dwell: 1, ..UeeConfig::default() }),
        Condition::uee("UEE_utility", UeeConfig { info_gain: false, ..UeeConfig::default() }),
        Condition::new("TS", ControllerSpec::Thompson),
        Condition::new("UCB", ControllerSpec::Ucb { c: 0.1 }),
    ]
}

/// The main experiment: 300 operators, seed 2026, nine conditions.
pub fn main_scenario() -> Scenario {
    Scenario {
        label: "main".into(),
        seed: 2026,
        operators: 300,
        steps: SESSION_STEPS,
        streams: StreamLayout::main(),
        population: PopulationDraw::UniformTypes,
        operator: Default::default(),
        change: None,
        conditions: main_conditions(),
        recording: Recording { mean_trajectories: true, beliefs: true, schedules: true },
    }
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
pub fn belief_at(records: &[uee_embodiment::SessionRecord], seconds: usize) -> (f64, f64) {
    let t = seconds.min(SESSION_STEPS) - 1;
    let belief: Vec<f64> = records.iter().map(|r| r.belief_true[t]).collect();
    let correct: Vec<f64> = records.iter().map(|r| f64::from(u8::from(r.map_type[t] == r.true_type[t]))).collect();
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
        "uee_map_correct": uee.records.iter().map(|r| r.map_type.iter().zip(&r.true_type).map(|(a, b)| a == b).collect::<Vec<_>>()).collect::<Vec<_>>(),
    })
}

/// Ablation preferences (used by later analyses too).
pub fn no_preferences() -> Preferences {
    Preferences { task: 0.0, embodiment: 0.0, pupil: 0.0 }
}
