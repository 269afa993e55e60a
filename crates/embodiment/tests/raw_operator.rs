//! The raw-signal operator in the closed loop: the features the pipeline finds in its samples
//! follow the bins it acts out, and the UEE still gains over fixed control from them.

use uee_embodiment::signals::{Agreement, RawSignals};
use uee_embodiment::{
    mechanical_transparency, run_raw_session, run_session, CueWeighting, FixedSetting, OperatorSpec, SessionOptions,
    SyntheticOperator, UeeConfig, UeeController,
};
use uee_rng::Generator;

fn operator(i: u64) -> SyntheticOperator {
    let mut r = Generator::from_entropy(&[2026, i]);
    let w = r.integers(5).unwrap() as usize;
    SyntheticOperator::draw(
        &OperatorSpec::default(),
        Some(CueWeighting::Type(w)),
        Generator::from_entropy(&[2026, i, 0]),
    )
    .unwrap()
}

/// Mean embodiment over the last 60 s of UEE and MT sessions, per-second and raw.
fn benefit(n: u64, raw: &RawSignals) -> ([f64; 2], [f64; 2], Agreement) {
    let design = UeeConfig::default().build().unwrap();
    let positions: Vec<(f64, f64)> = uee_embodiment::TYPE_POSITIONS.iter().map(|&p| (p, 0.2)).collect();
    let mt = mechanical_transparency(&Default::default(), &positions);
    let (mut per_second, mut from_raw, mut total) = ([0.0; 2], [0.0; 2], Agreement::default());
    for i in 0..n {
        let o = SessionOptions::default();
        per_second[0] +=
            run_session(&mut operator(i), &mut UeeController::new(&design), 120, &o).unwrap().outcome().e_last60;
        per_second[1] += run_session(&mut operator(i), &mut FixedSetting(mt), 120, &o).unwrap().outcome().e_last60;
        let signals = || Generator::from_entropy(&[2026, i, 0, 5]);
        let mut uee = UeeController::new(&design);
        let r = run_raw_session(&mut operator(i), &mut uee, 120, raw, signals(), &o).unwrap();
        total += r.found.unwrap();
        from_raw[0] += r.outcome().e_last60;
        from_raw[1] += run_raw_session(&mut operator(i), &mut FixedSetting(mt), 120, raw, signals(), &o)
            .unwrap()
            .outcome()
            .e_last60;
    }
    let n = n as f64;
    (per_second.map(|x| x / n), from_raw.map(|x| x / n), total)
}

/// The paper's main comparison (UEE against Mechanical Transparency, the last 60 s' mean
/// embodiment) from raw samples at the default knobs: the features are found with their losses
/// (the entropy agrees with the acted bin on about a third of the steps, the look-ahead ratio on
/// about half), a decision lands a second late, and still nearly all the gain remains.
#[test]
fn the_uee_keeps_its_gain_over_fixed_control_from_raw_samples() {
    let (per_second, raw, a) = benefit(40, &RawSignals::default());
    let (gain, kept) = (per_second[0] - per_second[1], raw[0] - raw[1]);
    assert_eq!(per_second[1], raw[1], "fixed control sees nothing, so its outcomes are the same");
    assert!(gain > 0.5, "{per_second:?}");
    assert!(kept > 0.8 * gain, "per-second {per_second:?}, raw {raw:?}");
    // Every step observed, and the pupil, lead and outcome mostly as acted.
    let n = 40 * 120;
    assert!((0..5).all(|m| a.same[m] + a.other[m] + a.missing[m] == n), "{a:?}");
    for m in [0, 2, 4] {
        assert!(a.same[m] as f64 > 0.9 * n as f64, "{a:?}");
    }
}
