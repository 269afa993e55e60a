//! The batched agent against pymdp 1.0.4's JAX `Agent` in float64 (`tests/golden/pymdp_batch.json`,
//! written by `tests/pymdp/generate_batch.py`): 30 random models with per-agent and shared
//! parameters, multi-factor A and B dependencies, C over time, E, gamma, either G term off,
//! `num_iter` 0-16, both sampling modes, one-hot and distributional observations, and pymdp's
//! T-maze, simplified T-maze and grid world; 4-6 steps each: the empirical prior, the posterior,
//! q_pi and the negative expected free energies within 1e-9, every action equal; then A and B
//! learning (pA, A, pB, B within 1e-9).

use serde_json::Value;
use uee_aif::batch::{
    BatchAgent, BatchObs, BatchParameters, BatchSpec, Batched, LearningData, Marginals, Sampling, Selection,
};
use uee_aif::Policy;

#[path = "../../../tests/support/golden.rs"]
mod golden;
#[allow(dead_code)]
mod support;
use golden::{floats, load};
use support::{close, ints};

const TOL: f64 = 1e-9;

/// A given array's per-agent length: its data over the batch when batched.
fn per_agent(v: &Value, batch: usize) -> Batched {
    let data = floats(&v["data"]);
    if v["batched"].as_bool().unwrap() {
        let len = data.len() / batch;
        Batched::per_agent(data, len)
    } else {
        Batched::shared(data)
    }
}

fn spec(case: &Value) -> BatchSpec {
    let policies = case["policies"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| Policy { steps: p.as_array().unwrap().iter().map(ints).collect() })
        .collect();
    BatchSpec {
        num_obs: ints(&case["num_obs"]),
        num_states: ints(&case["num_states"]),
        num_controls: ints(&case["num_controls"]),
        a_dependencies: case["a_dependencies"].as_array().unwrap().iter().map(ints).collect(),
        b_dependencies: case["b_dependencies"].as_array().unwrap().iter().map(ints).collect(),
        policies,
        num_iter: case["num_iter"].as_u64().unwrap() as usize,
        use_utility: case["use_utility"].as_bool().unwrap(),
        use_states_info_gain: case["use_states_info_gain"].as_bool().unwrap(),
        selection: Selection::Deterministic,
        sampling: if case["sampling_mode"] == "marginal" { Sampling::Marginal } else { Sampling::Full },
    }
}

fn list(case: &Value, key: &str, n: usize) -> Vec<Batched> {
    case[key].as_array().unwrap().iter().map(|v| per_agent(v, n)).collect()
}

fn agent(case: &Value) -> BatchAgent {
    let n = case["batch"].as_u64().unwrap() as usize;
    let learning = &case["learning"];
    let pa = learning.get("pA_given").map(|l| l.as_array().unwrap().iter().map(|v| Some(per_agent(v, n))).collect());
    let pb = learning.get("pB_given").map(|l| l.as_array().unwrap().iter().map(|v| per_agent(v, n)).collect());
    let params = BatchParameters {
        a: list(case, "A", n),
        b: list(case, "B", n),
        c: list(case, "C", n),
        d: list(case, "D", n),
        e: per_agent(&case["E"], n),
        gamma: per_agent(&case["gamma"], n),
        alpha: per_agent(&case["alpha"], n),
        pa,
        pb,
    };
    BatchAgent::new(n, spec(case), params).unwrap()
}

fn factors(v: &Value, sizes: &[usize], n: usize) -> Marginals {
    let arrays: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(floats).collect();
    let slices: Vec<&[f64]> = arrays.iter().map(|a| a.as_slice()).collect();
    Marginals::from_factors(sizes, &slices, n).unwrap()
}

fn observations(step: &Value, case: &Value, n: usize) -> BatchObs {
    let num_obs = ints(&case["num_obs"]);
    if case["categorical"].as_bool().unwrap() {
        return BatchObs::Distributions(factors(&step["observations"], &num_obs, n));
    }
    let per_modality: Vec<Vec<usize>> = step["observations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| floats(o).iter().map(|&x| x as usize).collect())
        .collect();
    BatchObs::Indices((0..n).flat_map(|i| per_modality.iter().map(move |o| o[i])).collect())
}

fn check_all(what: &str, got: &Marginals, want: &Value) {
    for (f, w) in want.as_array().unwrap().iter().enumerate() {
        close(&format!("{what}[{f}]"), &got.factor(f), &floats(w), TOL);
    }
}

#[test]
fn the_batched_agent_equals_pymdps_jax_agent() {
    let golden = load(include_str!("../../../tests/golden/pymdp_batch.json"));
    let cases = golden["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 33);
    let (mut learned, mut marginal, mut categorical, mut shared_and_not) = (0, 0, 0, 0);
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let agent = agent(case);
        let n = agent.batch_size();
        marginal += usize::from(agent.spec().sampling == Sampling::Marginal);
        categorical += usize::from(case["categorical"].as_bool().unwrap());
        let a = &agent.parameters().a;
        shared_and_not += usize::from(a.iter().any(|x| x.is_per_agent()) && a.iter().any(|x| !x.is_per_agent()));
        let mut prior = agent.initial_beliefs();
        let mut history = (vec![], vec![], vec![]);
        for (t, step) in case["steps"].as_array().unwrap().iter().enumerate() {
            let what = format!("{name}, step {t}");
            check_all(&format!("{what}: empirical prior"), &prior, &step["prior"]);
            let obs = observations(step, case, n);
            let qs = agent.infer_states(&obs, &prior).unwrap();
            check_all(&format!("{what}: qs"), &qs, &step["qs"]);
            let posterior = agent.infer_policies(&qs).unwrap();
            close(&format!("{what}: neg_efe"), &posterior.neg_efe, &floats(&step["neg_efe"]), TOL);
            close(&format!("{what}: q_pi"), &posterior.q_pi, &floats(&step["q_pi"]), TOL);
            let action = agent.sample_action(&posterior.q_pi, None).unwrap();
            assert_eq!(action, ints(&step["action"]), "{what}: action");
            prior = agent.update_empirical_prior(&action, &qs).unwrap();
            history.0.push(qs);
            history.1.push(obs);
            history.2.push(action.iter().map(|&a| a as i64).collect::<Vec<i64>>());
        }
        if let Some(l) = case.get("learning") {
            learned += 1;
            let (lr_pa, lr_pb) =
                (Batched::scalar(l["lr_pA"].as_f64().unwrap()), Batched::scalar(l["lr_pB"].as_f64().unwrap()));
            let actions = &history.2[..history.2.len() - 1];
            let data = LearningData {
                beliefs: &history.0,
                beliefs_b: None,
                observations: &history.1,
                actions: Some(actions),
                lr_pa: &lr_pa,
                lr_pb: &lr_pb,
                learn_a: l["learn_A"].as_bool().unwrap(),
                learn_b: l["learn_B"].as_bool().unwrap(),
            };
            let after = agent.infer_parameters(&data).unwrap();
            let p = after.parameters();
            for (key, got) in [
                ("pA", p.pa.as_ref().map(|v| v.iter().map(|x| x.clone().unwrap()).collect::<Vec<_>>())),
                ("A", Some(p.a.clone())),
                ("pB", p.pb.clone()),
                ("B", Some(p.b.clone())),
            ] {
                let Some(want) = l.get(key) else { continue };
                for (k, w) in want.as_array().unwrap().iter().enumerate() {
                    close(
                        &format!("{name}: learned {key}[{k}]"),
                        &got.as_ref().unwrap()[k].expanded(n),
                        &floats(w),
                        TOL,
                    );
                }
            }
        }
    }
    assert!(learned >= 5 && marginal >= 5 && categorical >= 3 && shared_and_not >= 3, "the cases cover learning ({learned}), marginal sampling ({marginal}), distributions ({categorical}), mixed batching ({shared_and_not})");
}
