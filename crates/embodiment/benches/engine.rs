//! The active-inference engine on the UEE-sized model (3 x 5 x 9 joint states, five modalities,
//! six policies), and one whole session. Run: `cargo bench -p uee-embodiment --bench engine`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use uee_embodiment::{
    run_session, Controller, CueWeighting, OperatorSpec, SessionOptions, SyntheticOperator, UeeConfig, UeeController,
};
use uee_rng::Generator;

fn engine(c: &mut Criterion) {
    let design = UeeConfig::default().build().unwrap();
    let agent = design.agent();
    // A realistic belief: operator 0 of the main experiment after 30 steps.
    let mut op = SyntheticOperator::draw(
        &OperatorSpec::default(),
        Some(CueWeighting::Type(4)),
        Generator::from_entropy(&[2026, 0, 0]),
    )
    .unwrap();
    let mut uee = UeeController::new(&design);
    let mut obs = [0; 5];
    for t in 0..30 {
        obs = op.step(uee.setting()).unwrap();
        uee.observe(t, &obs).unwrap();
    }
    let q = uee.beliefs().unwrap().clone();
    let prior = agent.predict(&q, &[uee.setting().index(), 0, uee.setting().index()]).unwrap();

    c.bench_function("infer_states (UEE model)", |b| {
        b.iter(|| agent.infer_states(black_box(&obs), black_box(&prior)).unwrap())
    });
    c.bench_function("infer_policies (6 policies)", |b| b.iter(|| agent.infer_policies(black_box(&q)).unwrap()));
    // The forms a session calls: into the controller's buffers, nothing allocated.
    let mut posterior = uee_aif::Beliefs::default();
    c.bench_function("infer_states_into (UEE model)", |b| {
        b.iter(|| agent.infer_states_into(black_box(&obs), black_box(&prior), &mut posterior).unwrap())
    });
    let mut evaluation = uee_aif::PolicyEvaluation::default();
    c.bench_function("infer_policies_into (6 policies)", |b| {
        b.iter(|| agent.infer_policies_into(black_box(&q), &mut evaluation).unwrap())
    });
    c.bench_function("predict (prior for the next step)", |b| {
        b.iter(|| agent.predict(black_box(&q), &[8, 0, 8]).unwrap())
    });
    c.bench_function("live handle_line, 5 lines (one choice step)", |b| {
        let lines: Vec<String> = (0..5)
            .map(|t| format!("{{\"t\": {t}, \"pupil\": 1, \"gte\": 1, \"ghlt\": 2, \"lat\": 1, \"task\": 0}}"))
            .collect();
        b.iter(|| {
            let mut live = uee_embodiment::LiveController::new(Default::default()).unwrap();
            for line in &lines {
                black_box(live.handle_line(line));
            }
        })
    });
    c.bench_function("UEE session (120 steps)", |b| {
        b.iter(|| {
            let mut op = SyntheticOperator::draw(
                &OperatorSpec::default(),
                Some(CueWeighting::Type(4)),
                Generator::from_entropy(&[2026, 0, 0]),
            )
            .unwrap();
            run_session(&mut op, &mut UeeController::new(&design), 120, &SessionOptions::default()).unwrap()
        })
    });
}

criterion_group!(benches, engine);
criterion_main!(benches);
