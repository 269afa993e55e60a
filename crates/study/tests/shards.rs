//! Merging shards matches scenarios by label and conditions by name, and refuses inconsistent
//! shards with a message instead of panicking.

use uee_study::{merge_shards, paper, run_scenario, MergeError, MergeProblem, RunOptions, ScenarioResult};

fn parts(n: usize) -> (uee_study::Scenario, ScenarioResult, Vec<ScenarioResult>) {
    let mut scenario = paper::main_scenario();
    scenario.operators = 12;
    let whole = run_scenario(&scenario, &RunOptions::default()).unwrap();
    let parts = (0..n)
        .map(|k| run_scenario(&scenario, &RunOptions { shard: Some((k, n)), ..RunOptions::default() }).unwrap())
        .collect();
    (scenario, whole, parts)
}

#[test]
fn conditions_are_matched_by_name_not_position() {
    let (scenario, whole, mut parts) = parts(3);
    parts[1].conditions.reverse();
    assert_eq!(merge_shards(&scenario, &parts).unwrap(), whole);
    parts[1].conditions[0].name = "UEE2".into();
    let e = merge_shards(&scenario, &parts).unwrap_err();
    assert!(matches!(&e, MergeError::Scenario { why: MergeProblem::NoCondition(c), .. } if c == "UCB"), "{e}");
    assert!(e.to_string().contains("has no condition"), "{e}");
}

#[test]
fn short_outcomes_and_doubled_operators_are_errors() {
    let (scenario, _, parts) = parts(2);
    let mut short = parts.clone();
    short[0].conditions[2].outcomes.pop();
    let e = merge_shards(&scenario, &short).unwrap_err();
    assert!(matches!(&e, MergeError::Scenario { why: MergeProblem::Ragged { .. }, .. }), "{e}");
    assert!(e.to_string().contains("outcomes"), "{e}");
    let doubled = vec![parts[0].clone(), parts[0].clone()];
    let e = merge_shards(&scenario, &doubled).unwrap_err();
    assert!(matches!(&e, MergeError::Scenario { why: MergeProblem::Twice(0), .. }), "{e}");
}
