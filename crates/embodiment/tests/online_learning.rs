//! Online learning of the likelihood: the counts grow by the learning rate per step and learned
//! modality, A is their expected value, a very strong prior changes nothing, and bad settings
//! are refused naming the key.

use uee_embodiment::{
    run_session, Controller, CueWeighting, LikelihoodLearning, OnlineLearning, OperatorSpec, SyntheticOperator,
    UeeConfig, UeeController,
};
use uee_rng::Generator;

fn learning(lr: f64, prior_strength: f64, modalities: &[&str]) -> UeeConfig {
    UeeConfig {
        learning: Some(OnlineLearning {
            a: Some(LikelihoodLearning {
                lr,
                prior_strength,
                modalities: modalities.iter().map(|m| m.to_string()).collect(),
            }),
        }),
        ..UeeConfig::default()
    }
}

fn operator(seed: u64) -> SyntheticOperator {
    let spec = OperatorSpec { ghlt_slope: 0.0, ..OperatorSpec::default() };
    SyntheticOperator::draw(&spec, Some(CueWeighting::Type(4)), Generator::from_entropy(&[seed, 1])).unwrap()
}

#[test]
fn the_counts_grow_by_the_learning_rate_and_a_is_their_expected_value() {
    let design = learning(0.5, 20.0, &["ghlt", "task"]).build().unwrap();
    let mut uee = UeeController::new(&design);
    let start: Vec<f64> = uee.likelihood_counts().unwrap().iter().map(|m| m.iter().sum()).collect();
    let mut op = operator(3);
    for t in 0..30 {
        let obs = op.step(uee.setting()).unwrap();
        uee.observe(t, &obs).unwrap();
    }
    let counts = uee.likelihood_counts().unwrap();
    for (m, c) in counts.iter().enumerate() {
        let grown = c.iter().sum::<f64>() - start[m];
        let want = if m == 2 || m == 4 { 0.5 * 30.0 } else { 0.0 };
        assert!((grown - want).abs() < 1e-9, "modality {m}: grew by {grown}, want {want}");
    }
    // The prior is 20 pseudo-observations per column of the model's A.
    let columns = 3 * 5 * 9;
    assert!((start[0] - 20.0 * columns as f64).abs() < 1e-6);
    // GHLT's learned A is no longer the model's.
    let fresh = UeeController::new(&design);
    assert_ne!(counts[2], fresh.likelihood_counts().unwrap()[2]);
    assert_eq!(counts[0], fresh.likelihood_counts().unwrap()[0]);
}

#[test]
fn a_very_strong_prior_learns_nothing_that_changes_a_decision() {
    let fixed = UeeConfig::default().build().unwrap();
    let held = learning(1.0, 1e9, &["pupil", "gte", "ghlt", "lat", "task"]).build().unwrap();
    for seed in 0..5 {
        let a = run_session(&mut operator(seed), &mut UeeController::new(&fixed), 120, &Default::default()).unwrap();
        let b = run_session(&mut operator(seed), &mut UeeController::new(&held), 120, &Default::default()).unwrap();
        assert_eq!(a.settings, b.settings, "seed {seed}");
    }
    // A weak prior does change them: learning takes effect.
    let weak = learning(1.0, 2.0, &["pupil", "gte", "ghlt", "lat", "task"]).build().unwrap();
    let differs = (0..5).any(|seed| {
        let a = run_session(&mut operator(seed), &mut UeeController::new(&fixed), 120, &Default::default()).unwrap();
        let b = run_session(&mut operator(seed), &mut UeeController::new(&weak), 120, &Default::default()).unwrap();
        a.settings != b.settings
    });
    assert!(differs);
}

#[test]
fn bad_learning_settings_are_refused_naming_the_key() {
    for (config, key, words) in [
        (learning(0.0, 20.0, &["ghlt"]), "learning.A.lr", "above 0"),
        (learning(f64::NAN, 20.0, &["ghlt"]), "learning.A.lr", "above 0"),
        (learning(1.0, -1.0, &["ghlt"]), "learning.A.prior_strength", "above 0"),
        (learning(1.0, f64::INFINITY, &["ghlt"]), "learning.A.prior_strength", "at most"),
        (learning(1.0, 20.0, &[]), "learning.A.modalities", "at least one of pupil, gte, ghlt, lat, task"),
        (learning(1.0, 20.0, &["gaze"]), "learning.A.modalities", "unknown modality \"gaze\""),
        (learning(1.0, 20.0, &["ghlt", "ghlt"]), "learning.A.modalities", "named twice"),
    ] {
        let e = config.build().unwrap_err().to_string();
        assert!(e.contains(key) && e.contains(words), "{e}");
    }
    let e = toml::from_str::<UeeConfig>("learning = { A = { rate = 1 } }").unwrap_err().to_string();
    assert!(e.contains("unknown field `rate`"), "{e}");
    let e = toml::from_str::<UeeConfig>("learning = { B = {} }").unwrap_err().to_string();
    assert!(e.contains("unknown field `B`"), "{e}");
}
