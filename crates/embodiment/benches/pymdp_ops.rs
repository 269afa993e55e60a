//! Every operation of pymdp's legacy `Agent` that uee-aif implements, on the UEE model and on a
//! larger random model, for the side-by-side table in BENCHMARKS.md (pymdp's own times come from
//! `bench/pymdp_engine.py`, which builds the same two models and times the same calls).
//! Run: `cargo bench -p uee-embodiment --bench pymdp_ops`. `learning step` is one step of a
//! learning agent: `infer_states`, `infer_policies`, `sample_action`, `update_A`, `update_B`.
//!
//! The random model: 3 factors of 10 states with 4 controls each (64 one-step policies), factor
//! 1's transition also depending on factor 0; 4 modalities of 6 outcomes over `[0]`, `[1]`, `[2]`
//! and `[0, 1, 2]`. Its entries are `0.05 + frac((k + 1) * 2654435761 / 2^32)` over each tensor's
//! C-order index `k` offset by `1000003 * tensor`, columns normalized (the script computes the
//! same numbers).

use criterion::{black_box, criterion_group, criterion_main, BatchSize, Criterion};
use uee_aif::{
    construct_policies, Agent, AgentOptions, Beliefs, Counts, EdgePrior, LearningOptions, MmpOptions, Model,
    ModelBuilder, Observation, SophisticatedOptions, StatefulAgent,
};
use uee_embodiment::UeeConfig;

fn pseudo(k: usize, tensor: usize) -> f64 {
    let x = ((k + tensor * 1_000_003) as u64 + 1).wrapping_mul(2_654_435_761) % (1u64 << 32);
    0.05 + x as f64 / (1u64 << 32) as f64
}

/// `values` normalized over the leading axis of `leading` entries.
fn normalized(n: usize, leading: usize, tensor: usize) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n).map(|k| pseudo(k, tensor)).collect();
    let columns = n / leading;
    for c in 0..columns {
        let total: f64 = (0..leading).map(|o| v[o * columns + c]).sum();
        for o in 0..leading {
            v[o * columns + c] /= total;
        }
    }
    v
}

fn random_model() -> Model {
    let deps: [&[&str]; 4] = [&["f0"], &["f1"], &["f2"], &["f0", "f1", "f2"]];
    let mut b = ModelBuilder::new().factor("f0", 10, 4).factor("f1", 10, 4).factor("f2", 10, 4);
    for (m, d) in deps.iter().enumerate() {
        let n = 6 * 10usize.pow(d.len() as u32);
        b = b.likelihood(&format!("m{m}"), 6, d, normalized(n, 6, m));
        b = b.preference(&format!("m{m}"), (0..6).map(|o| o as f64 / 5.0 - 0.5).collect());
    }
    b = b.transition("f0", &["f0"], normalized(10 * 10 * 4, 10, 4));
    b = b.transition("f1", &["f0", "f1"], normalized(10 * 100 * 4, 10, 5));
    b = b.transition("f2", &["f2"], normalized(10 * 10 * 4, 10, 6));
    b.build().unwrap()
}

/// pA and pB: the model's A and B as counts of strength 4.
fn counts(model: &Model) -> Counts {
    Counts {
        pa: Some(model.modalities.iter().map(|m| m.likelihood.iter().map(|x| 4.0 * x).collect()).collect()),
        pb: Some(model.transitions.iter().map(|t| t.tensor.iter().map(|x| 4.0 * x).collect()).collect()),
        pd: None,
    }
}

fn ops(c: &mut Criterion, label: &str, model: Model, options: AgentOptions, si: SophisticatedOptions) {
    let agent = Agent::new(model.clone(), options.clone()).unwrap();
    let obs: Vec<usize> = model.modalities.iter().enumerate().map(|(m, x)| (m + 1) % x.num_outcomes).collect();
    let prior = agent.initial_beliefs();
    let q = agent.infer_states(&obs, &prior).unwrap();
    let counts = counts(&model);
    let with_novelty = Agent::new(
        model.clone(),
        AgentOptions { use_param_info_gain: true, pa: counts.pa.clone(), pb: counts.pb.clone(), ..options.clone() },
    )
    .unwrap();
    // An MMP window of three observations under the first policy's actions.
    let window: Vec<Observation> = (0..3).map(|_| Observation::Outcomes(obs.clone())).collect();
    let actions = vec![agent.policies()[0].steps[0].clone(); 2];
    let edge = EdgePrior::Shared(prior.clone());
    let mmp = MmpOptions::default();
    let mut stateful = StatefulAgent::new(model.clone(), options.clone(), counts, LearningOptions::default()).unwrap();
    stateful.infer_states(&obs).unwrap();
    stateful.infer_policies().unwrap();
    stateful.sample_action(None).unwrap();
    let qs_prev: Beliefs = stateful.qs().unwrap().clone();
    stateful.infer_states(&obs).unwrap();

    let mut group = c.benchmark_group(label);
    group.bench_function("infer_states (VANILLA)", |b| b.iter(|| agent.infer_states(black_box(&obs), &prior).unwrap()));
    group.bench_function("infer_states (MMP, horizon 3)", |b| {
        b.iter(|| agent.infer_states_mmp(black_box(&window), &actions, &edge, &mmp).unwrap())
    });
    group.bench_function("infer_policies", |b| b.iter(|| agent.infer_policies(black_box(&q)).unwrap()));
    group.bench_function("infer_policies (parameter information gain)", |b| {
        b.iter(|| with_novelty.infer_policies(black_box(&q)).unwrap())
    });
    group.bench_function("update_A", |b| b.iter(|| stateful.update_a(black_box(&obs)).unwrap().len()));
    group.bench_function("update_B", |b| b.iter(|| stateful.update_b(black_box(&qs_prev)).unwrap().len()));
    // A whole step of a learning agent, each from the same state: the tables update_A leaves to
    // be remade are paid for here, by the inferences after it.
    group.bench_function("learning step", |b| {
        b.iter_batched_ref(
            || stateful.clone(),
            |s| {
                let prev = s.qs().unwrap().clone();
                s.infer_states(black_box(&obs)).unwrap();
                s.infer_policies().unwrap();
                s.sample_action(None).unwrap();
                s.update_a(&obs).unwrap();
                s.update_b(&prev).unwrap().len()
            },
            BatchSize::SmallInput,
        )
    });
    group.sample_size(10);
    group.bench_function("sophisticated decision", |b| {
        b.iter(|| agent.infer_policies_sophisticated(black_box(&q), &si).unwrap())
    });
    group.finish();
}

fn all(c: &mut Criterion) {
    let design = UeeConfig::default().build().unwrap();
    let uee = design.agent();
    let si = SophisticatedOptions::default();
    ops(c, "UEE model", uee.model().clone(), uee.options().clone(), si);
    let model = random_model();
    let policies = construct_policies(&model.num_states(), Some(&[4, 4, 4]), 1, None).unwrap();
    ops(c, "random model", model, AgentOptions::new(policies), SophisticatedOptions { horizon: 2, ..si });
}

criterion_group!(benches, all);
criterion_main!(benches);
