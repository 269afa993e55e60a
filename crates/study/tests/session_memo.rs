//! Scenarios that repeat sessions share them through a `SessionMemo` (as `uee reproduce`'s
//! analyses do), with the results of running every session.

use std::sync::Arc;

use uee_study::{paper, run_scenario, RunOptions, Scenario, SessionMemo};

fn scenarios(operators: usize) -> (Scenario, Scenario) {
    let (mut main, mut ablation) = (paper::main_scenario(), paper::ablation_scenario());
    main.operators = operators;
    ablation.operators = operators;
    (main, ablation)
}

fn with_memo(memo: &Arc<SessionMemo>) -> RunOptions {
    RunOptions { memo: Some(memo.clone()), ..RunOptions::default() }
}

#[test]
fn the_ablation_takes_the_main_experiments_three_shared_rows_with_the_same_results() {
    let (main, ablation) = scenarios(16);
    let memo = Arc::new(SessionMemo::new());
    let main_shared = run_scenario(&main, &with_memo(&memo)).unwrap();
    assert_eq!(memo.reused(), 0, "the main experiment repeats none of its sessions");
    let ablation_shared = run_scenario(&ablation, &with_memo(&memo)).unwrap();
    // The UEE, the UEE without information gain and the naive objective without floor: the other
    // six rows differ from every main condition in preferences or floor.
    assert_eq!(memo.reused(), 3 * 16);
    assert_eq!(main_shared, run_scenario(&main, &RunOptions::default()).unwrap());
    assert_eq!(ablation_shared, run_scenario(&ablation, &RunOptions::default()).unwrap());
}

#[test]
fn a_session_differing_in_any_input_is_run_again() {
    let (main, mut ablation) = scenarios(8);
    let memo = Arc::new(SessionMemo::new());
    run_scenario(&main, &with_memo(&memo)).unwrap();
    // The operators differ: no session is the same.
    ablation.operator.fixed_noise = Some(0.3);
    run_scenario(&ablation, &with_memo(&memo)).unwrap();
    assert_eq!(memo.reused(), 0);
    // Shorter sessions, then other streams: none either.
    let (_, mut shorter) = scenarios(8);
    shorter.steps = 60;
    run_scenario(&shorter, &with_memo(&memo)).unwrap();
    let (_, mut reseeded) = scenarios(8);
    reseeded.seed += 1;
    run_scenario(&reseeded, &with_memo(&memo)).unwrap();
    assert_eq!(memo.reused(), 0);
    // The ablation as it is shares the main experiment's three rows.
    let (_, same) = scenarios(8);
    run_scenario(&same, &with_memo(&memo)).unwrap();
    assert_eq!(memo.reused(), 3 * 8);
}

#[test]
fn kept_records_are_not_taken_from_the_memo() {
    // The main experiment keeps each session's record (trajectories, beliefs, schedules): run
    // twice with one memo, it runs every session again and gives the same records.
    let (main, _) = scenarios(6);
    let memo = Arc::new(SessionMemo::new());
    let first = run_scenario(&main, &with_memo(&memo)).unwrap();
    let second = run_scenario(&main, &with_memo(&memo)).unwrap();
    assert_eq!(memo.reused(), 0);
    assert_eq!(first, second);
    assert!(second.conditions.iter().all(|c| c.records.len() == 6 || c.records.is_empty()));
}
