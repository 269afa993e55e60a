//! The main experiment, every operator in every condition, against the reference
//! (`tests/golden/main_per_operator.json`): values within 1e-12, schedules equal.

use serde_json::Value;
use uee_study::paper::{main_scenario, per_operator};
use uee_study::{run_scenario, RunOptions};

#[test]
fn every_operator_in_every_condition_equals_the_reference() {
    let golden: Value = serde_json::from_str(include_str!("../../../tests/golden/main_per_operator.json")).unwrap();
    let result = run_scenario(&main_scenario(), &RunOptions::default()).unwrap();
    // per_operator.json as it is written.
    let ours = serde_json::to_value(per_operator(&result)).unwrap();
    assert_eq!(ours["w"], golden["w"], "types");
    assert_eq!(ours["uee_schedules"], golden["uee_schedules"], "UEE schedules");
    let mut compared = 0;
    for (condition, metrics) in golden.as_object().unwrap() {
        if condition == "w" || condition == "uee_schedules" {
            continue;
        }
        for (metric, values) in metrics.as_object().unwrap() {
            let want = values.as_array().unwrap();
            let got = ours[condition][metric].as_array().unwrap_or_else(|| panic!("{condition}.{metric} missing"));
            assert_eq!(got.len(), want.len());
            for (i, (g, w)) in got.iter().zip(want).enumerate() {
                let (g, w) = (g.as_f64().unwrap(), w.as_f64().unwrap());
                assert!((g - w).abs() <= 1e-12, "{condition}.{metric}[operator {i}]: {g} vs {w}");
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 9 * 7 * 300);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let mut scenario = main_scenario();
    scenario.operators = 40;
    let one = run_scenario(&scenario, &RunOptions { threads: Some(1), ..Default::default() }).unwrap();
    let two = run_scenario(&scenario, &RunOptions { threads: Some(2), ..Default::default() }).unwrap();
    assert_eq!(one, two);
}
