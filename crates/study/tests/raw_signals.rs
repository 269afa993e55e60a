//! Scenarios from raw samples (`signals = { ... }`): the runner acts each operator's bins out as
//! samples and the controllers observe the signals pipeline's features.

use std::sync::Arc;

use uee_embodiment::signals::RawSignals;
use uee_study::{paper, run_scenario, RunOptions, Scenario, SessionMemo};

fn raw(operators: usize) -> Scenario {
    let mut s = paper::main_scenario();
    s.operators = operators;
    s.conditions.retain(|c| ["UEE", "MT", "Oracle", "Yoked", "Thompson"].contains(&c.name.as_str()));
    s.signals = Some(RawSignals { rate: 120.0, ..RawSignals::default() });
    s.recording = Default::default();
    s
}

#[test]
fn raw_results_are_the_same_whatever_the_thread_count() {
    let s = raw(6);
    let one = run_scenario(&s, &RunOptions { threads: Some(1), ..RunOptions::default() }).unwrap();
    let two = run_scenario(&s, &RunOptions { threads: Some(2), ..RunOptions::default() }).unwrap();
    assert_eq!(one, two);
}

#[test]
fn fixed_control_is_blind_to_the_signals_and_the_uee_is_not() {
    let raw_run = run_scenario(&raw(6), &RunOptions::default()).unwrap();
    let mut bins = raw(6);
    bins.signals = None;
    let bins_run = run_scenario(&bins, &RunOptions::default()).unwrap();
    let outcomes = |r: &uee_study::ScenarioResult, name: &str| {
        let c = r.conditions.iter().find(|c| c.name == name).unwrap();
        format!("{:?}", c.outcomes)
    };
    // The operators meet the same settings under fixed control: the same outcomes.
    assert_eq!(outcomes(&raw_run, "MT"), outcomes(&bins_run, "MT"));
    assert_eq!(outcomes(&raw_run, "Oracle"), outcomes(&bins_run, "Oracle"));
    // The UEE decides from other observations, a second later.
    assert_ne!(outcomes(&raw_run, "UEE"), outcomes(&bins_run, "UEE"));
}

#[test]
fn the_memo_tells_raw_sessions_from_per_second_ones() {
    // Within one scenario, MT and the Oracle share the sessions of operators whose oracle
    // setting is MT's: the reuse of each scenario run alone.
    let alone = |s: &Scenario| {
        let memo = Arc::new(SessionMemo::new());
        run_scenario(s, &RunOptions { memo: Some(memo.clone()), ..RunOptions::default() }).unwrap();
        memo.reused()
    };
    let mut bins = raw(4);
    bins.signals = None;
    let mut other = raw(4);
    other.signals = Some(RawSignals { rate: 250.0, ..RawSignals::default() });
    let memo = Arc::new(SessionMemo::new());
    let with = RunOptions { memo: Some(memo.clone()), ..RunOptions::default() };
    let mut expected = 0;
    for s in [&bins, &raw(4), &other] {
        run_scenario(s, &with).unwrap();
        expected += alone(s);
        assert_eq!(memo.reused(), expected, "no session is another scenario's");
    }
    // The same raw scenario again: its fixed-control sessions come from the memo (the UEE's
    // runs again, its schedule is the Yoked condition's), with the same results.
    let first = run_scenario(&raw(4), &RunOptions::default()).unwrap();
    assert_eq!(run_scenario(&raw(4), &with).unwrap(), first);
    assert!(memo.reused() >= expected + 2 * 4, "{} after {expected}", memo.reused());
}
