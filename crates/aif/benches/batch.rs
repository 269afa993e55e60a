//! The batched agent on a model of the UEE controller's shape (factors of 3, 5 and 9 states, five
//! modalities over all three, B over [[0, 1], [1], [2]], six one-step policies), random tensors,
//! N = 1,000 agents: one step of each call. Run: `cargo bench -p uee-aif --bench batch`.
//! The side-by-side with pymdp's JAX Agent is `bench/batch_agent.py`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use uee_aif::batch::{BatchAgent, BatchObs, BatchParameters, BatchSpec, Batched, Sampling, Selection};
use uee_aif::Policy;

/// Columns over the first axis (`rows` of them) from a small linear congruential stream.
fn columns(rows: usize, cols: usize, seed: &mut u64) -> Vec<f64> {
    let mut x: Vec<f64> = (0..rows * cols)
        .map(|_| {
            *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((*seed >> 11) as f64 / (1u64 << 53) as f64) + 0.01
        })
        .collect();
    for c in 0..cols {
        let s: f64 = (0..rows).map(|r| x[r * cols + c]).sum();
        (0..rows).for_each(|r| x[r * cols + c] /= s);
    }
    x
}

fn uee_shaped(n: usize) -> BatchAgent {
    let mut seed = 7;
    let num_obs = vec![3, 3, 3, 3, 2];
    let spec = BatchSpec {
        num_obs: num_obs.clone(),
        num_states: vec![3, 5, 9],
        num_controls: vec![9, 1, 9],
        a_dependencies: vec![vec![0, 1, 2]; 5],
        b_dependencies: vec![vec![0, 1], vec![1], vec![2]],
        policies: (3..9).map(|u| Policy::one_step(vec![u, 0, u])).collect(),
        num_iter: 16,
        use_utility: true,
        use_states_info_gain: true,
        selection: Selection::Deterministic,
        sampling: Sampling::Full,
    };
    let mut b2 = vec![0.0; 9 * 9 * 9];
    for s in 0..9 {
        for u in 0..9 {
            b2[(u * 9 + s) * 9 + u] = 1.0;
        }
    }
    let mut b1 = vec![0.0; 25];
    (0..5).for_each(|s| b1[s * 5 + s] = 1.0);
    let params = BatchParameters {
        a: num_obs.iter().map(|&o| Batched::shared(columns(o, 135, &mut seed))).collect(),
        b: vec![Batched::shared(columns(3, 3 * 5 * 9, &mut seed)), Batched::shared(b1), Batched::shared(b2)],
        c: num_obs.iter().map(|&o| Batched::shared((0..o).map(|k| k as f64 - 1.0).collect())).collect(),
        d: vec![
            Batched::shared(vec![0.5, 0.35, 0.15]),
            Batched::shared(vec![0.2; 5]),
            Batched::shared(columns(9, 1, &mut seed)),
        ],
        e: Batched::shared(vec![1.0 / 6.0; 6]),
        gamma: Batched::scalar(16.0),
        alpha: Batched::scalar(16.0),
        pa: None,
        pb: None,
    };
    BatchAgent::new(n, spec, params).unwrap()
}

fn batch(c: &mut Criterion) {
    let n = 1000;
    let agent = uee_shaped(n);
    let obs = BatchObs::Indices((0..n * 5).map(|k| (k * 7 + k / 5) % if k % 5 == 4 { 2 } else { 3 }).collect());
    let prior = agent.initial_beliefs();
    let qs = agent.infer_states(&obs, &prior).unwrap();
    let posterior = agent.infer_policies(&qs).unwrap();
    let actions = agent.sample_action(&posterior.q_pi, None).unwrap();
    c.bench_function("batch infer_states (UEE shape, 1,000 agents)", |b| {
        b.iter(|| agent.infer_states(black_box(&obs), black_box(&prior)).unwrap())
    });
    c.bench_function("batch infer_policies (UEE shape, 1,000 agents)", |b| {
        b.iter(|| agent.infer_policies(black_box(&qs)).unwrap())
    });
    c.bench_function("batch update_empirical_prior (UEE shape, 1,000 agents)", |b| {
        b.iter(|| agent.update_empirical_prior(black_box(&actions), black_box(&qs)).unwrap())
    });
}

criterion_group!(benches, batch);
criterion_main!(benches);
