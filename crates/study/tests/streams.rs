//! The first operators of selected robustness, out-of-family and sweep scenarios against the
//! reference (`tests/golden/streams.json`): drawn types, mirrored types, positions, label hashes,
//! and the UEE's settings, embodiment and final belief.

use serde_json::Value;
use uee_embodiment::CueWeighting;
use uee_study::paper::{out_of_family_scenarios, robustness_scenarios, sweep_scenarios};
use uee_study::{draw_operator, label_hash, simulate_operator};

#[test]
fn first_operators_of_selected_scenarios() {
    let golden: Value = serde_json::from_str(include_str!("../../../tests/golden/streams.json")).unwrap();
    let scenarios: Vec<_> =
        robustness_scenarios().into_iter().chain(out_of_family_scenarios()).chain(sweep_scenarios()).collect();
    let cases = golden["cases"].as_array().unwrap();
    for case in cases {
        let label = case["scenario"].as_str().unwrap();
        let scenario = scenarios.iter().find(|s| s.label == label).unwrap_or_else(|| panic!("no scenario {label:?}"));
        let i = case["operator"].as_u64().unwrap() as usize;
        let draw = draw_operator(scenario, i).unwrap();
        if let Some(h) = case.get("label_hash") {
            assert_eq!(label_hash(label), h.as_u64().unwrap(), "{label}");
        }
        match draw.position {
            CueWeighting::Type(w) => assert_eq!(w as u64, case["w"].as_u64().unwrap(), "{label} op {i} type"),
            CueWeighting::Continuous(p) => assert_eq!(p, case["w_pos"].as_f64().unwrap(), "{label} op {i} position"),
        }
        if let Some(new_w) = case.get("new_w") {
            assert_eq!(draw.final_type() as u64, new_w.as_u64().unwrap(), "{label} op {i} mirrored type");
        }
        let (_, rec) = simulate_operator(scenario, "UEE", i, None).unwrap();
        let settings: Vec<u64> = rec.settings.iter().map(|&s| u64::from(s)).collect();
        let want: Vec<u64> = case["uee_settings"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        assert_eq!(settings, want, "{label} op {i} settings");
        let e: Vec<u64> = rec.embodiment.iter().map(|&e| u64::from(e)).collect();
        let want: Vec<u64> = case["uee_E"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        assert_eq!(e, want, "{label} op {i} embodiment");
        let belief = *rec.belief_true.last().unwrap();
        let want = case["belief_true_end"].as_f64().unwrap();
        assert!((belief - want).abs() <= 1e-10, "{label} op {i} final belief {belief} vs {want}");
    }
    assert_eq!(cases.len(), 21);
}

#[test]
fn crc32_label_hashes() {
    let golden: Value = serde_json::from_str(include_str!("../../../tests/golden/numpy_rng.json")).unwrap();
    let mut n = 0;
    for case in golden["cases"].as_array().unwrap().iter().filter(|c| c["kind"] == "crc32_mod_1e6") {
        assert_eq!(label_hash(case["label"].as_str().unwrap()), case["value"].as_u64().unwrap());
        n += 1;
    }
    assert_eq!(n, 3);
}

#[test]
fn there_are_22_robustness_scenarios_with_the_paper_labels() {
    let labels: Vec<String> = robustness_scenarios().into_iter().map(|s| s.label).collect();
    assert_eq!(labels.len(), 22);
    assert_eq!(labels[0], "matched model (reference)");
    assert_eq!(labels[7], "  + session-start calibration prior 0.6");
    assert_eq!(labels[21], "matched model, drift 0.020 (cost check)");
}
