//! The population model, operators and controllers against the reference
//! (`tests/golden/model.json`, `tests/golden/main_traces.json`).

use serde_json::Value;
use uee_embodiment::{
    long_run_embodiment, mechanical_transparency, oracle_setting, run_session, Controller, CueWeighting, MatchFunction,
    OperatorSpec, PopulationModel, SessionOptions, Setting, SyntheticOperator, UeeConfig, UeeController,
    TYPE_POSITIONS,
};
use uee_rng::Generator;

#[path = "../../../tests/support/golden.rs"]
mod golden;
use golden::{floats, load};

fn model_json() -> Value {
    load(include_str!("../../../tests/golden/model.json"))
}

fn match_named(name: &str) -> MatchFunction {
    match name {
        "match_gauss" => MatchFunction::Gaussian { sigma: 0.5 },
        "match_wide" => MatchFunction::Gaussian { sigma: 0.8 },
        "match_triangular" => MatchFunction::Triangular { width: 1.0 },
        other => panic!("unknown match {other}"),
    }
}

#[test]
fn controller_tensors_equal_the_reference() {
    let golden = model_json();
    let model = UeeConfig::default().generative_model().unwrap();
    for (m, want) in golden["A_controller"].as_array().unwrap().iter().enumerate() {
        let want = floats(want);
        let got = &model.modalities[m].likelihood;
        assert_eq!(got.len(), want.len());
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!((g - w).abs() <= 1e-15, "A[{m}] entry {i}: {g} vs {w}");
        }
    }
    let want = floats(&golden["B_embodiment"]);
    for (i, (g, w)) in model.transitions[0].tensor.iter().zip(&want).enumerate() {
        assert!((g - w).abs() <= 1e-15, "B_E entry {i}: {g} vs {w}");
    }
}

#[test]
fn stationary_oracle_and_mechanical_transparency() {
    let golden = model_json();
    let pop = PopulationModel::default();
    for (s, row) in golden["stationary_E"].as_array().unwrap().iter().enumerate() {
        for (w, want) in floats(row).iter().enumerate() {
            let got = long_run_embodiment(&pop, TYPE_POSITIONS[w], Setting::ALL[s]);
            assert!((got - want).abs() <= 1e-12, "stationary s={s} w={w}: {got} vs {want}");
        }
    }
    let oracle: Vec<usize> = TYPE_POSITIONS.iter().map(|&p| oracle_setting(&pop, p).index()).collect();
    let want: Vec<usize> =
        golden["oracle_setting"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect();
    assert_eq!(oracle, want);
    for case in golden["oracle_continuous_examples"].as_array().unwrap() {
        let model = PopulationModel { match_fn: match_named(case["match"].as_str().unwrap()), ..pop };
        let pos = case["pos"].as_f64().unwrap();
        assert_eq!(oracle_setting(&model, pos).index() as u64, case["setting"].as_u64().unwrap(), "{case}");
    }
    let uniform: Vec<(f64, f64)> = TYPE_POSITIONS.iter().map(|&p| (p, 0.2)).collect();
    let grid: Vec<(f64, f64)> = (0..41).map(|k| (-1.0 + 0.05 * k as f64, 1.0 / 41.0)).collect();
    for (name, want) in golden["mt_setting_five_types"].as_object().unwrap() {
        let model = PopulationModel { match_fn: match_named(name), ..pop };
        assert_eq!(mechanical_transparency(&model, &uniform).index() as u64, want.as_u64().unwrap(), "{name}");
    }
    for (name, want) in golden["mt_setting_continuous"].as_object().unwrap() {
        let model = PopulationModel { match_fn: match_named(name), ..pop };
        assert_eq!(mechanical_transparency(&model, &grid).index() as u64, want.as_u64().unwrap(), "{name}");
    }
    for (p, want) in golden["mt_setting_sweep"].as_object().unwrap() {
        let p: f64 = p.parse().unwrap();
        let q = (1.0 - p) / 4.0;
        let weights: Vec<(f64, f64)> = TYPE_POSITIONS.iter().zip([q, q, p, q, q]).map(|(&x, w)| (x, w)).collect();
        assert_eq!(mechanical_transparency(&pop, &weights).index() as u64, want.as_u64().unwrap(), "balanced {p}");
    }
}

#[test]
fn operators_draw_the_reference_parameters() {
    for case in model_json()["operators_main"].as_array().unwrap() {
        let i = case["operator"].as_u64().unwrap();
        let w = Generator::from_entropy(&[2026, i]).integers(5).unwrap() as usize;
        assert_eq!(w as u64, case["w"].as_u64().unwrap());
        let op = SyntheticOperator::draw(
            &OperatorSpec::default(),
            Some(CueWeighting::Type(w)),
            Generator::from_entropy(&[2026, i, 0]),
        )
        .unwrap();
        let m = op.model();
        for (got, key) in
            [(m.rates.up, "up_rate"), (m.rates.down, "down_rate"), (m.rates.lapse, "lapse"), (m.signals.noise, "noise")]
        {
            assert_eq!(got, case[key].as_f64().unwrap(), "operator {i} {key}");
        }
    }
}

/// Whole sessions: the operator's draws, the controller's beliefs and choices, step by step.
#[test]
fn sessions_reproduce_the_reference_traces() {
    let traces = load(include_str!("../../../tests/golden/main_traces.json"));
    for trace in traces["traces"].as_array().unwrap() {
        let condition = trace["condition"].as_str().unwrap();
        let config = match condition {
            "UEE" => UeeConfig::default(),
            "UEE_utility" => UeeConfig { info_gain: false, ..UeeConfig::default() },
            "NaivePE" => UeeConfig::naive_prediction_error(),
            other => panic!("unexpected condition {other}"),
        };
        let design = config.build().unwrap();
        let i = trace["operator"].as_u64().unwrap();
        let w = Generator::from_entropy(&[2026, i]).integers(5).unwrap() as usize;
        assert_eq!(w as u64, trace["w"].as_u64().unwrap());
        let mut op = SyntheticOperator::draw(
            &OperatorSpec::default(),
            Some(CueWeighting::Type(w)),
            Generator::from_entropy(&[2026, i, 0]),
        )
        .unwrap();
        let mut uee = UeeController::new(&design);
        for step in trace["steps"].as_array().unwrap() {
            let t = step["t"].as_u64().unwrap() as usize;
            let s = uee.setting();
            assert_eq!(s.index() as u64, step["s"].as_u64().unwrap(), "{condition} op {i} t={t} setting");
            let obs = op.step(s).unwrap();
            let want_obs: Vec<usize> =
                step["obs"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect();
            assert_eq!(obs.to_vec(), want_obs, "{condition} op {i} t={t} bins");
            assert_eq!(op.embodiment() as u64, step["e"].as_u64().unwrap(), "{condition} op {i} t={t} E");
            uee.observe(t, &obs).unwrap();
            let q = uee.beliefs().unwrap();
            for (f, want) in step["qs"].as_array().unwrap().iter().enumerate() {
                for (g, w) in q[f].iter().zip(floats(want)) {
                    assert!((g - w).abs() <= 1e-10, "{condition} op {i} t={t} qs[{f}]: {g} vs {w}");
                }
            }
        }
        // The same session through the runner.
        let mut op = SyntheticOperator::draw(
            &OperatorSpec::default(),
            Some(CueWeighting::Type(w)),
            Generator::from_entropy(&[2026, i, 0]),
        )
        .unwrap();
        let rec = run_session(
            &mut op,
            &mut UeeController::new(&design),
            120,
            &SessionOptions { record_beliefs: true, record_trace: false },
        )
        .unwrap();
        let want: Vec<u8> = trace["steps"].as_array().unwrap().iter().map(|s| s["s"].as_u64().unwrap() as u8).collect();
        assert_eq!(rec.settings, want);
        assert_eq!(rec.belief_true.len(), 120);
    }
}
