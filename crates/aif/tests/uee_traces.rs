//! The reference's UEE, expected-utility and naive-PE controllers step by step
//! (`tests/golden/main_traces.json`), rebuilt from the tensors in `tests/golden/model.json` with
//! nothing but this engine: posteriors within 1e-10, G and q_pi within 1e-9, the same choices.

use serde_json::Value;
use uee_aif::{Agent, AgentOptions, Beliefs, ModelBuilder, Policy};

#[path = "../../../tests/support/golden.rs"]
mod golden;
use golden::{floats, load};

/// The agent of one trace: `allowed` settings, preferences (c_t, c_e, c_p), information gain.
fn agent(model: &Value, allowed: &[usize], c: (f64, f64, f64), info_gain: bool) -> Agent {
    let a = model["A_controller"].as_array().unwrap();
    // B_E is stored [E', E, W, S]; the setting S is also the control, as the engine wants it.
    let b_e = floats(&model["B_embodiment"]);
    let b_w: Vec<f64> = (0..25).map(|k| if k / 5 == k % 5 { 1.0 } else { 0.0 }).collect();
    let mut b_s = vec![0.0; 9 * 9 * 9];
    for s in 0..9 {
        for u in 0..9 {
            b_s[(u * 9 + s) * 9 + u] = 1.0;
        }
    }
    let (c_t, c_e, c_p) = c;
    let names = ["pupil", "gte", "ghlt", "lat", "task"];
    let prefs =
        [vec![c_p, 0.0, -c_p], vec![c_e, 0.0, -c_e], vec![0.0, 0.0, 0.0], vec![-c_e, 0.0, c_e], vec![c_t, -c_t]];
    let mut builder = ModelBuilder::new().factor("E", 3, 9).factor("W", 5, 1).factor("S", 9, 9);
    for (m, name) in names.iter().enumerate() {
        let am = floats(&a[m]);
        builder = builder.likelihood(name, am.len() / 135, &["E", "W", "S"], am).preference(name, prefs[m].clone());
    }
    let mut d_s = vec![0.0; 9];
    d_s[7] = 1.0;
    let model = builder
        .transition("E", &["E", "W"], b_e)
        .transition("W", &["W"], b_w)
        .transition("S", &["S"], b_s)
        .initial("E", vec![0.5, 0.35, 0.15])
        .initial("S", d_s)
        .build()
        .unwrap();
    let policies = allowed.iter().map(|&u| Policy::one_step(vec![u, 0, u])).collect();
    let mut options = AgentOptions::new(policies);
    options.use_states_info_gain = info_gain;
    Agent::new(model, options).unwrap()
}

fn close(got: &[f64], want: &[f64], tol: f64, what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol, "{what}[{i}]: {g} vs {w} (diff {:e})", (g - w).abs());
    }
}

#[test]
fn every_step_of_the_reference_traces() {
    let model = load(include_str!("../../../tests/golden/model.json"));
    let traces = load(include_str!("../../../tests/golden/main_traces.json"));
    let mut checked_steps = 0;
    let mut checked_choices = 0;
    for trace in traces["traces"].as_array().unwrap() {
        let cfg = &trace["agent"];
        let allowed: Vec<usize> = match cfg["allowed_settings"].as_array() {
            Some(list) => list.iter().map(|v| v.as_u64().unwrap() as usize).collect(),
            None => (0..9).collect(),
        };
        let c = (
            cfg["C_task"].as_f64().unwrap_or(2.0),
            cfg["C_embodiment"].as_f64().unwrap_or(1.0),
            cfg["C_pupil"].as_f64().unwrap_or(0.0),
        );
        let info_gain = cfg["info_gain"].as_bool().unwrap_or(true);
        let agent = agent(&model, &allowed, c, info_gain);
        let label = format!("{} operator {}", trace["condition"], trace["operator"]);
        let mut posterior: Option<Beliefs> = None;
        for step in trace["steps"].as_array().unwrap() {
            let t = step["t"].as_u64().unwrap();
            let s = step["s"].as_u64().unwrap() as usize;
            let obs: Vec<usize> =
                step["obs"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect();
            let prior = match &posterior {
                None => agent.initial_beliefs(),
                Some(q) => agent.predict(q, &[s, 0, s]).unwrap(),
            };
            let q = agent.infer_states(&obs, &prior).unwrap();
            for (f, want) in step["qs"].as_array().unwrap().iter().enumerate() {
                close(&q[f], &floats(want), 1e-10, &format!("{label} t={t} qs[{f}]"));
            }
            checked_steps += 1;
            if let Some(g_want) = step.get("G") {
                let eval = agent.infer_policies(&q).unwrap();
                close(&eval.g, &floats(g_want), 1e-9, &format!("{label} t={t} G"));
                close(&eval.q_pi, &floats(&step["q_pi"]), 1e-9, &format!("{label} t={t} q_pi"));
                // The reference's choice rule (SPEC section 2): keep the current setting if it is
                // within 1e-8 of the best, else the first candidate.
                let best = eval.q_pi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let candidates: Vec<usize> =
                    (0..allowed.len()).filter(|&k| (eval.q_pi[k] - best).abs() <= 1e-8).map(|k| allowed[k]).collect();
                let chosen = if candidates.contains(&s) { s } else { candidates[0] };
                assert_eq!(chosen as u64, step["chosen"].as_u64().unwrap(), "{label} t={t} choice");
                checked_choices += 1;
            }
            posterior = Some(q);
        }
    }
    assert_eq!(checked_steps, 9 * 120);
    assert!(checked_choices >= 9 * 24);
}
