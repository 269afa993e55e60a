//! Marginal message passing, sophisticated and inductive inference, and pymdp's own legacy demos
//! against pymdp 1.0.4's legacy Agent (`tests/golden/pymdp_planning.json`, written by
//! `tests/pymdp/generate_planning.py`): every step's beliefs (under MMP: under every policy over
//! the whole window, and F), G, q_pi, the belief about the step before the window, learned pA,
//! pD and D within 1e-9, every action equal.

use std::collections::VecDeque;

use serde_json::Value;
use uee_aif::{
    Agent, AgentOptions, Counts, EdgeHandling, EdgePrior, Inductive, InductiveOptions, LearningOptions, MmpOptions,
    Policy, SophisticatedOptions, StatefulAgent,
};

#[path = "../../../tests/support/golden.rs"]
mod golden;
mod support;
use golden::{floats, load};
use support::{close, close_all, ints, lists, model};

const TOL: f64 = 1e-9;

fn policies(case: &Value) -> Vec<Policy> {
    case["policies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Policy { steps: p.as_array().unwrap().iter().map(ints).collect() })
        .collect()
}

fn inductive(case: &Value) -> Option<InductiveOptions> {
    (!case["H"].is_null()).then(|| InductiveOptions {
        h: lists(&case["H"]),
        depth: case["ii_depth"].as_u64().unwrap() as usize,
        threshold: case["ii_threshold"].as_f64().unwrap(),
    })
}

fn options(case: &Value) -> AgentOptions {
    AgentOptions {
        gamma: case["gamma"].as_f64().unwrap(),
        policy_prior: (!case["E"].is_null()).then(|| floats(&case["E"])),
        use_utility: case["use_utility"].as_bool().unwrap(),
        use_states_info_gain: case["use_states_info_gain"].as_bool().unwrap(),
        use_param_info_gain: case["learn_A"].as_bool().unwrap_or(false),
        inductive: inductive(case),
        ..AgentOptions::new(policies(case))
    }
}

fn agent(case: &Value) -> StatefulAgent {
    let name = case["name"].as_str().unwrap();
    let mut counts = Counts::default();
    let mut learning = LearningOptions::default();
    if case["learn_A"].as_bool().unwrap_or(false) {
        counts.pa = Some(lists(&case["pA"]));
        learning.lr_pa = case["lr_pA"].as_f64().unwrap();
        learning.modalities_to_learn = Some(ints(&case["modalities_to_learn"]));
    }
    if !case["pD"].is_null() {
        counts.pd = Some(lists(&case["pD"]));
    }
    let agent =
        StatefulAgent::new(model(case), options(case), counts, learning).unwrap_or_else(|e| panic!("{name}: {e}"));
    match case["kind"].as_str().unwrap() {
        "mmp" => {
            let p = &case["mmp"];
            let mmp = MmpOptions {
                num_iter: p["num_iter"].as_u64().unwrap() as usize,
                grad_descent: p["grad_descent"].as_bool().unwrap(),
                tau: p["tau"].as_f64().unwrap(),
            };
            let edge = match case["edge"].as_str().unwrap() {
                "sep" => EdgeHandling::PolicySeparated,
                _ => EdgeHandling::BayesianModelAverage,
            };
            agent.with_mmp(case["horizon"].as_u64().unwrap() as usize, mmp, edge).unwrap()
        }
        "si" => {
            let p = &case["si"];
            agent
                .with_sophisticated(SophisticatedOptions {
                    horizon: p["si_horizon"].as_u64().unwrap() as usize,
                    policy_prune_threshold: p["si_policy_prune_threshold"].as_f64().unwrap(),
                    state_prune_threshold: p["si_state_prune_threshold"].as_f64().unwrap(),
                    prune_penalty: p["si_prune_penalty"].as_f64().unwrap(),
                })
                .unwrap()
        }
        _ => agent,
    }
}

fn check_latest(at: &str, agent: &StatefulAgent, want: &Value) {
    match agent.latest_belief().unwrap() {
        EdgePrior::Shared(b) => close_all(&format!("{at}: latest_belief"), &b.factors, &lists(want), TOL),
        EdgePrior::PerPolicy(v) => {
            let want = want.as_array().unwrap();
            assert_eq!(v.len(), want.len(), "{at}: latest_belief per policy");
            for (p, (b, w)) in v.iter().zip(want).enumerate() {
                close_all(&format!("{at}: latest_belief[{p}]"), &b.factors, &lists(w), TOL);
            }
        }
    }
}

/// One case through the Agent loop; returns how many of its actions pymdp drew among near-ties.
fn replay(case: &Value) -> usize {
    let name = case["name"].as_str().unwrap();
    let mut agent = agent(case);
    let distributional = case["distr_obs"].as_bool().unwrap_or(false);
    let mmp = case["kind"] == "mmp";
    let mut tie_draws = 0;
    if let Some(i) = case.get("I") {
        let reach = Inductive::new(agent.agent().model(), &inductive(case).unwrap()).unwrap();
        let ours: Vec<Vec<f64>> = reach.reach.iter().map(|rows| rows.concat()).collect();
        close_all(&format!("{name}: I"), &ours, &lists(i), 0.0);
    }
    for (t, step) in case["steps"].as_array().unwrap().iter().enumerate() {
        let at = format!("{name} step {t}");
        if distributional {
            agent.infer_states_distributional(&lists(&step["obs"])).unwrap();
        } else {
            agent.infer_states(&ints(&step["obs"])).unwrap();
        }
        if mmp {
            let posterior = agent.mmp_posterior().unwrap();
            let want = step["qs"].as_array().unwrap();
            assert_eq!(posterior.qs.len(), want.len(), "{at}: policies");
            for (p, (seq, w)) in posterior.qs.iter().zip(want).enumerate() {
                let w = w.as_array().unwrap();
                assert_eq!(seq.len(), w.len(), "{at}: window length under policy {p}");
                for (k, (q, wq)) in seq.iter().zip(w).enumerate() {
                    close_all(&format!("{at}: qs[{p}][{k}]"), &q.factors, &lists(wq), TOL);
                }
            }
            close(&format!("{at}: F"), &posterior.f, &floats(&step["F"]), TOL);
            // The novelty of A under MMP, against pymdp's calc_pA_info_gain_factorized.
            if let Some(pa) = case.get("pA_probe") {
                let probe = AgentOptions { use_param_info_gain: true, pa: Some(lists(pa)), ..options(case) };
                let with_novelty = Agent::new(agent.agent().model().clone(), probe).unwrap();
                let eval = with_novelty.infer_policies_mmp(posterior).unwrap();
                close(&format!("{at}: pA novelty"), &eval.param_info_gain, &floats(&step["pA_novelty"]), TOL);
            }
        } else {
            close_all(&format!("{at}: qs"), &agent.qs().unwrap().factors, &lists(&step["qs"]), TOL);
        }
        if case["learn_A"].as_bool().unwrap_or(false) {
            agent.update_a(&ints(&step["obs"])).unwrap();
            close_all(&format!("{at}: pA"), agent.counts().pa.as_ref().unwrap(), &lists(&step["pA"]), TOL);
        }
        let (q_pi, g) = agent.infer_policies().unwrap();
        close(&format!("{at}: G"), g, &floats(&step["G"]), TOL);
        close(&format!("{at}: q_pi"), q_pi, &floats(&step["q_pi"]), TOL);
        // Near-ties take the action pymdp drew among them.
        let mut ties: VecDeque<usize> =
            step["ties"].as_array().unwrap().iter().filter_map(|x| x.as_u64().map(|v| v as usize)).collect();
        tie_draws += ties.len();
        let mut draw = |_: &[f64]| ties.pop_front().expect("a near-tie pymdp did not see");
        let action = agent.sample_action(Some(&mut draw)).unwrap().to_vec();
        assert_eq!(action, ints(&step["action"]), "{at}: action");
        if mmp {
            check_latest(&at, &agent, &step["latest"]);
        }
    }
    if !case["pD_end"].is_null() {
        let pd = agent.update_d(None).unwrap().to_vec();
        close_all(&format!("{name}: pD"), &pd, &lists(&case["pD_end"]), TOL);
        close_all(&format!("{name}: D"), &agent.agent().model().initial, &lists(&case["D_end"]), TOL);
    }
    tie_draws
}

#[test]
fn mmp_sophisticated_inductive_and_the_demos_equal_pymdp() {
    let golden = load(include_str!("../../../tests/golden/pymdp_planning.json"));
    let cases = golden["cases"].as_array().unwrap();
    let count = |prefix: &str| cases.iter().filter(|c| c["name"].as_str().unwrap().starts_with(prefix)).count();
    assert_eq!((count("mmp-"), count("si-"), count("ii-"), count("demo-")), (30, 16, 10, 4));
    let mut tie_draws = 0;
    for case in cases {
        tie_draws += replay(case);
    }
    // The grid world and the learning T-maze meet near-ties; the replay took pymdp's draws.
    assert!(tie_draws > 0);
}

#[test]
fn the_cases_cover_what_they_claim() {
    let golden = load(include_str!("../../../tests/golden/pymdp_planning.json"));
    let cases = golden["cases"].as_array().unwrap();
    let mmp: Vec<&Value> = cases.iter().filter(|c| c["kind"] == "mmp").collect();
    let any = |f: &dyn Fn(&Value) -> bool| mmp.iter().any(|c| f(c));
    assert!(any(&|c| c["edge"] == "sep") && any(&|c| c["edge"] == "bma"));
    assert!(any(&|c| c["mmp"]["grad_descent"] == false) && any(&|c| c["distr_obs"] == true));
    assert!(any(&|c| !c["H"].is_null()) && any(&|c| !c["E"].is_null()));
    assert!(any(&|c| ints(&c["C_steps"]).iter().any(|&s| s > 1)));
    assert!(any(&|c| c["horizon"] == 4) && any(&|c| c["policies"][0].as_array().unwrap().len() == 2));
    let si: Vec<&Value> = cases.iter().filter(|c| c["kind"] == "si").collect();
    for h in 1..=3 {
        assert!(si.iter().any(|c| c["si"]["si_horizon"] == h), "si_horizon {h}");
    }
    assert!(si.iter().any(|c| !c["H"].is_null()));
}
