//! How much of the UEE's gain over Mechanical Transparency survives raw-signal processing
//! (docs/findings.md): the main experiment's first operators (SPEC section 6 streams) in
//! sessions from raw samples (`signals::synthetic`), one knob moved at a time from the
//! defaults, beside the per-second sessions; and how often each modality's bin is found as
//! acted. `cargo bench -p uee-embodiment --bench raw_signals -- [OPERATORS]` (default 200).

use uee_embodiment::signals::{Agreement, RawSignals};
use uee_embodiment::{
    mechanical_transparency, run_raw_session, run_session, CueWeighting, FixedSetting, OperatorSpec, SessionOptions,
    SyntheticOperator, UeeConfig, UeeController, TYPE_POSITIONS,
};
use uee_rng::Generator;

fn operator(i: u64) -> SyntheticOperator {
    let w = Generator::from_entropy(&[2026, i]).integers(5).expect("five types") as usize;
    let stream = Generator::from_entropy(&[2026, i, 0]);
    SyntheticOperator::draw(&OperatorSpec::default(), Some(CueWeighting::Type(w)), stream).expect("an operator")
}

fn main() {
    let n: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(200);
    let design = UeeConfig::default().build().expect("the paper's controller");
    let positions: Vec<(f64, f64)> = TYPE_POSITIONS.iter().map(|&p| (p, 0.2)).collect();
    let mt = mechanical_transparency(&Default::default(), &positions);
    let o = SessionOptions::default();
    let e60 = |r: uee_embodiment::SessionRecord| r.outcome().e_last60;
    let (mut uee, mut fixed) = (0.0, 0.0);
    for i in 0..n {
        uee += e60(run_session(&mut operator(i), &mut UeeController::new(&design), 120, &o).expect("a session"));
        fixed += e60(run_session(&mut operator(i), &mut FixedSetting(mt), 120, &o).expect("a session"));
    }
    let gain = (uee - fixed) / n as f64;
    println!("{n} operators; per-second sessions: UEE - MT = {gain:.3} (E, last 60 s)\n");
    println!("| knob | UEE - MT | share of the per-second gain | bins found as acted: pupil, GTE, GHLT, LAT, task | missing: pupil, GTE, GHLT, LAT |");
    println!("| --- | --- | --- | --- | --- |");
    let d = RawSignals::default();
    let rows: Vec<(String, RawSignals)> = std::iter::once(("defaults".to_string(), d))
        .chain([60.0, 120.0, 1000.0].map(|rate| (format!("rate {rate} Hz"), RawSignals { rate, ..d })))
        .chain([0.0, 0.1, 0.2, 0.3].map(|noise| (format!("noise {noise} deg"), RawSignals { noise, ..d })))
        .chain([0.0, 40.0].map(|blinks| (format!("blinks {blinks}/min"), RawSignals { blinks, ..d })))
        .chain([0.0, 30.0].map(|dropouts| (format!("dropouts {dropouts}/min"), RawSignals { dropouts, ..d })))
        .chain([1.0, 5.0, 8.0].map(|window| (format!("window {window} s"), RawSignals { window, ..d })))
        .collect();
    let started = std::time::Instant::now();
    for (label, raw) in rows {
        let (mut uee, mut fixed, mut a) = (0.0, 0.0, Agreement::default());
        for i in 0..n {
            let signals = || Generator::from_entropy(&[2026, i, 0, 5]);
            let mut c = UeeController::new(&design);
            let r = run_raw_session(&mut operator(i), &mut c, 120, &raw, signals(), &o).expect("raw");
            a += r.found.expect("a raw session's agreement");
            uee += e60(r);
            fixed +=
                e60(run_raw_session(&mut operator(i), &mut FixedSetting(mt), 120, &raw, signals(), &o).expect("raw"));
        }
        let kept = (uee - fixed) / n as f64;
        let steps = (n * 120) as f64;
        let share = |c: &[usize; 5], m: usize| format!("{:.2}", c[m] as f64 / steps);
        let found: Vec<String> = (0..5).map(|m| share(&a.same, m)).collect();
        let missing: Vec<String> = (0..4).map(|m| share(&a.missing, m)).collect();
        println!("| {label} | {kept:.3} | {:.2} | {} | {} |", kept / gain, found.join(", "), missing.join(", "));
    }
    eprintln!("{:.1} s for the raw sessions", started.elapsed().as_secs_f64());
}
