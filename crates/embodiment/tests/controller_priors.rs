//! The UEE controller's prior at each step is the prediction of its last posterior under its
//! setting, whether it predicts it or takes the one its last policy evaluation already made.

use uee_aif::Beliefs;
use uee_embodiment::{Controller, CueWeighting, OperatorSpec, SyntheticOperator, UeeConfig, UeeController};
use uee_rng::Generator;

fn run(dwell: usize) {
    let design = UeeConfig { dwell, ..UeeConfig::default() }.build().unwrap();
    let agent = design.agent();
    let mut op = SyntheticOperator::draw(
        &OperatorSpec::default(),
        Some(CueWeighting::Type(1)),
        Generator::from_entropy(&[7, 1]),
    )
    .unwrap();
    let mut uee = UeeController::new(&design);
    let mut last: Option<Beliefs> = None;
    let mut changes = 0;
    for t in 0..60 {
        let setting = uee.setting();
        let obs = op.step(setting).unwrap();
        let decision = uee.observe(t, &obs).unwrap();
        changes += usize::from(decision.changed);
        let prior = match &last {
            None => agent.initial_beliefs(),
            Some(q) => agent.predict(q, &[setting.index(), 0, setting.index()]).unwrap(),
        };
        let want = agent.infer_states(&obs, &prior).unwrap();
        assert_eq!(uee.beliefs(), Some(&want), "dwell {dwell}, step {t}");
        last = Some(want);
    }
    assert!(changes > 0, "dwell {dwell}: the setting never changed, so no prediction after a move was checked");
}

#[test]
fn priors_are_the_prediction_of_the_last_posterior_every_step() {
    run(1);
    run(5);
}
