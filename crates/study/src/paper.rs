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
        group: None,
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

// ---------------------------------------------------------------------------------------------
// Ablation (Table 2)

/// The ablation's rows: (label, the UEE configuration).
pub fn ablation_rows() -> Vec<(&'static str, UeeConfig)> {
    let uee = UeeConfig::default;
    let prefs = |task: f64, embodiment: f64, pupil: f64| Preferences { task, embodiment, pupil };
    vec![
        ("UEE (preferences + floor)", uee()),
        ("UEE preferences, no floor", UeeConfig { feedback_floor: false, ..uee() }),
        ("UEE without information gain", UeeConfig { info_gain: false, ..uee() }),
        ("UEE without embodiment preference", UeeConfig { preferences: prefs(2.0, 0.0, 0.0), ..uee() }),
        ("UEE without task preference", UeeConfig { preferences: prefs(0.0, 1.0, 0.0), ..uee() }),
        ("No preferences (epistemic only), floor", UeeConfig { preferences: no_preferences(), ..uee() }),
        ("No preferences, no floor", UeeConfig { preferences: no_preferences(), feedback_floor: false, ..uee() }),
        ("Naive objective + floor", UeeConfig { feedback_floor: true, ..UeeConfig::naive_prediction_error() }),
        ("Naive objective, no floor", UeeConfig::naive_prediction_error()),
    ]
}

/// The ablation: the main experiment's 300 operators and streams, one condition per row.
pub fn ablation_scenario() -> Scenario {
    Scenario {
        label: "ablation".into(),
        conditions: ablation_rows().into_iter().map(|(label, c)| Condition::uee(label, c)).collect(),
        recording: Recording::default(),
        ..main_scenario()
    }
}

fn paired_json(p: &Paired) -> Value {
    json!({"diff": p.diff, "ci95": p.ci95, "dz": p.dz})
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
            row["E_minus_full"] = paired_json(&Paired::of(&e, &full.metric(|o| o.e_last60)));
            row["succ_minus_full"] = paired_json(&Paired::of(&succ, &full.metric(|o| o.success)));
        }
        out.insert(c.name.clone(), row);
    }
    Value::Object(out)
}

// ---------------------------------------------------------------------------------------------
// Robustness (Table 3, Figure 3)

/// The two conditions every robustness scenario compares.
fn uee_against_mt(uee: UeeConfig) -> Vec<Condition> {
    vec![Condition::uee("UEE", uee), Condition::new("MT", ControllerSpec::MechanicalTransparency)]
}

fn robustness_base(label: &str) -> Scenario {
    Scenario {
        label: label.into(),
        group: None,
        seed: 7,
        operators: 200,
        steps: SESSION_STEPS,
        streams: StreamLayout::robustness(),
        population: PopulationDraw::UniformTypes,
        operator: Default::default(),
        change: None,
        conditions: uee_against_mt(UeeConfig::default()),
        recording: Recording { mean_trajectories: true, beliefs: false, schedules: false },
    }
}

/// The controller calibrated to an uninformative gaze-hand lead time.
fn ghlt_calibrated() -> UeeConfig {
    let mut c = UeeConfig::default();
    c.model.signals.ghlt_slope = 0.0;
    c
}

/// The 22 robustness scenarios of SPEC section 6, in order.
pub fn robustness_scenarios() -> Vec<Scenario> {
    let mut out = vec![robustness_base("matched model (reference)")];
    for noise in ["0.05", "0.15", "0.30", "0.45"] {
        let mut s = robustness_base(&format!("signal noise {noise} (model assumes 0.10)"));
        s.operator.fixed_noise = Some(noise.parse().expect("a number"));
        out.push(s);
    }
    let uninformative = |label: &str, controller: UeeConfig| {
        let mut s = robustness_base(label);
        s.operator.ghlt_slope = 0.0;
        s.conditions = uee_against_mt(controller);
        s
    };
    out.push(uninformative("gaze lead uninformative, controller unaware", UeeConfig::default()));
    out.push(uninformative("gaze lead uninformative, controller calibrated", ghlt_calibrated()));
    for p in [0.6, 0.8] {
        let config = UeeConfig { calibration_prior: Some(p), ..ghlt_calibrated() };
        out.push(uninformative(&format!("  + session-start calibration prior {p}"), config));
    }
    let knob = |label: &str, set: &dyn Fn(&mut uee_embodiment::OperatorSpec)| {
        let mut s = robustness_base(label);
        set(&mut s.operator);
        s
    };
    out.push(knob("pupil ignores sensory conflict", &|o| o.pupil_slope = 0.0));
    out.push(knob("pupil overreacts to conflict (x2)", &|o| o.pupil_slope = 0.8));
    out.push(knob("operators adapt 2x slower", &|o| o.rate_scale = 0.5));
    out.push(knob("operators adapt 1.6x faster", &|o| o.rate_scale = 1.6));
    out.push(knob("operators lapse 2x as often", &|o| o.lapse_scale = 2.0));
    out.push(knob("operators lapse half as often", &|o| o.lapse_scale = 0.5));
    let mirrored = |label: &str, drift: f64| {
        let mut s = robustness_base(label);
        s.change = Some(crate::scenario::ChangeSpec::Mirror { at: 60 });
        s.conditions = uee_against_mt(UeeConfig { drift, ..UeeConfig::default() });
        s
    };
    out.push(mirrored("weighting flips at 60 s, no drift", 0.0));
    for d in [0.005, 0.010, 0.020] {
        out.push(mirrored(&format!("weighting flips at 60 s, drift {d:.3}"), d));
        let mut s = robustness_base(&format!("matched model, drift {d:.3} (cost check)"));
        s.conditions = uee_against_mt(UeeConfig { drift: d, ..UeeConfig::default() });
        out.push(s);
    }
    out
}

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

/// The balanced fractions of the sweep.
pub const SWEEP_FRACTIONS: [f64; 6] = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0];

fn generalization_base(label: &str, population: PopulationDraw, match_name: &str) -> Scenario {
    let operator = uee_embodiment::OperatorSpec {
        match_fn: crate::scenario::named_match(match_name).expect("a known match"),
        ..Default::default()
    };
    Scenario {
        label: label.into(),
        group: None,
        seed: 11,
        operators: 200,
        steps: SESSION_STEPS,
        streams: StreamLayout::labelled(),
        population,
        operator,
        change: None,
        conditions: vec![
            Condition::uee("UEE", UeeConfig::default()),
            Condition::new("MT", ControllerSpec::MechanicalTransparency),
            Condition::new("Oracle", ControllerSpec::Oracle),
        ],
        recording: Recording::default(),
    }
}

/// The out-of-family populations.
pub fn out_of_family_scenarios() -> Vec<Scenario> {
    vec![
        generalization_base("five types, Gaussian match (in family)", PopulationDraw::UniformTypes, "gaussian"),
        generalization_base("continuous cue weighting", PopulationDraw::Continuous, "gaussian"),
        generalization_base("five types, triangular match", PopulationDraw::UniformTypes, "triangular"),
        generalization_base("five types, match 1.6x wider", PopulationDraw::UniformTypes, "wide"),
        generalization_base("continuous cue weighting, triangular match", PopulationDraw::Continuous, "triangular"),
    ]
}

/// The population sweep over the fraction of balanced operators.
pub fn sweep_scenarios() -> Vec<Scenario> {
    SWEEP_FRACTIONS
        .iter()
        .map(|&p| {
            generalization_base(&format!("fraction balanced {p:.1}"), PopulationDraw::balanced_fraction(p), "gaussian")
        })
        .collect()
}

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

/// `generalization.json`: `{out_of_family: [...], sweep: [...]}`.
pub fn generalization_json(out_of_family: &[ScenarioResult], sweep: &[ScenarioResult]) -> Value {
    let sweep: Vec<Value> = sweep
        .iter()
        .zip(SWEEP_FRACTIONS)
        .map(|(r, p)| {
            let mut v = generalization_entry(r);
            v["p_balanced"] = json!(p);
            v
        })
        .collect();
    json!({"out_of_family": out_of_family.iter().map(generalization_entry).collect::<Vec<_>>(), "sweep": sweep})
}

// ---------------------------------------------------------------------------------------------
// Information gain

/// The UEE against the expected-utility controller where information might matter.
pub fn epistemic_scenarios() -> Vec<Scenario> {
    let pair = |uee: UeeConfig| {
        vec![Condition::uee("UEE", uee.clone()), Condition::uee("utility_only", UeeConfig { info_gain: false, ..uee })]
    };
    let robust = |label: &str, set: &dyn Fn(&mut Scenario), uee: UeeConfig| {
        let mut s = robustness_base(label);
        set(&mut s);
        s.conditions = pair(uee);
        s.recording = Recording::default();
        s
    };
    let mut continuous = generalization_base("continuous cue weighting", PopulationDraw::Continuous, "gaussian");
    continuous.conditions = pair(UeeConfig::default());
    vec![
        robust("GHLT uninformative, controller calibrated", &|s| s.operator.ghlt_slope = 0.0, ghlt_calibrated()),
        robust("GHLT uninformative, controller unaware", &|s| s.operator.ghlt_slope = 0.0, UeeConfig::default()),
        robust("signal noise 0.45", &|s| s.operator.fixed_noise = Some(0.45), UeeConfig::default()),
        continuous,
    ]
}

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
