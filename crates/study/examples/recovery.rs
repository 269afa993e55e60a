//! Parameter recovery of `uee fit` (issue 14, question 1): pilots of 20, 50 and 200 operators of
//! 120 s from a homogeneous population of known parameters (the paper's model with other rates,
//! noise and type prior, without the feedback floor so that every setting is seen), fitted from
//! the paper's values; bias, RMSE and 95 % interval coverage of each parameter over replications.
//! Then the study's heterogeneous operators, pooled: what one fit recovers of their population.
//!
//!     cargo run --release -p uee-study --example recovery [replications]

use uee_embodiment::{OperatorSpec, UeeConfig};
use uee_study::fit::{
    fit, simulate_pilot, Fit, FitOptions, OperatorModel, PilotData, PilotPlan, PilotPopulation, PilotSchedule,
};

fn truth() -> OperatorModel {
    let mut m = OperatorModel::of_controller(&UeeConfig::default()).unwrap();
    m.model.rates.up = 0.3;
    m.model.rates.down = 0.2;
    m.model.signals.noise = 0.15;
    m.type_prior = vec![0.1, 0.3, 0.2, 0.25, 0.15];
    m
}

fn run(population: &PilotPopulation, operators: usize, seed: u64) -> Fit {
    let config = UeeConfig { feedback_floor: false, ..UeeConfig::default() };
    let plan = PilotPlan { operators, steps: 120, schedule: PilotSchedule::Balanced, dwell: 5 };
    let data = PilotData::new(simulate_pilot(population, &plan, &config, seed).unwrap()).unwrap();
    let base = OperatorModel::of_controller(&UeeConfig::default()).unwrap();
    fit(&data, &base, "Gaussian match, 5 types", &FitOptions::default()).unwrap()
}

fn main() {
    let reps: u64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(40);
    let t = truth();
    let population = PilotPopulation::Homogeneous(t.clone());
    println!("Homogeneous population, balanced pilots of 120 s, {reps} replications per size (seeds 1000..)\n");
    println!("| parameter | truth | n | bias | RMSE | 95% CI coverage | no interval |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for n in [20, 50, 200] {
        let fits: Vec<Fit> = (0..reps).map(|r| run(&population, n, 1000 + r)).collect();
        for (k, e) in fits[0].estimates.iter().enumerate() {
            let truth = e.value_in(&t);
            let values: Vec<f64> = fits.iter().map(|f| f.estimates[k].value).collect();
            let bias = values.iter().map(|v| v - truth).sum::<f64>() / reps as f64;
            let rmse = (values.iter().map(|v| (v - truth).powi(2)).sum::<f64>() / reps as f64).sqrt();
            let covered =
                fits.iter().filter(|f| f.estimates[k].ci95.is_some_and(|[lo, hi]| lo <= truth && truth <= hi)).count();
            let missing = fits.iter().filter(|f| f.estimates[k].ci95.is_none()).count();
            println!(
                "| {} | {truth:.3} | {n} | {bias:+.4} | {rmse:.4} | {covered}/{reps} ({:.0}%) | {missing} |",
                e.key,
                100.0 * covered as f64 / reps as f64
            );
        }
    }
    // The study's operators: per-operator rate factors U(0.7, 1.3) (lapse U(0.5, 1.5)) and noise
    // U(0.05, 0.25), types uniform: their population means are the paper's values.
    println!("\nThe study's heterogeneous operators (drawn as in the main experiment), pooled fit, balanced pilots\n");
    println!("| parameter | population mean | n | estimate | 95% CI |");
    println!("| --- | --- | --- | --- | --- |");
    let paper = OperatorModel::of_controller(&UeeConfig::default()).unwrap();
    let mut means = paper.clone();
    means.model.signals.noise = 0.15;
    for n in [50, 200] {
        let f = run(&PilotPopulation::Drawn { spec: OperatorSpec::default(), positions: None }, n, 2026);
        for e in &f.estimates {
            let truth = e.value_in(&means);
            let ci = e.ci95.map_or("-".into(), |[lo, hi]| format!("[{lo:.3}, {hi:.3}]"));
            println!("| {} | {truth:.3} | {n} | {:.3} | {ci} |", e.key, e.value);
        }
    }
}
