//! The rest of the study against the paper's printed tables and text: Table 2, Table 3, the
//! out-of-family and sweep results, and every number of the text (claims), rounded as printed.

use uee_study::claims::{compute, PaperResults};
use uee_study::paper::{
    ablation, ablation_scenario, epistemic_scenarios, main_scenario, out_of_family_scenarios, robustness,
    robustness_scenarios, sweep_scenarios,
};
use uee_study::{run_scenario, RunOptions, ScenarioResult};

fn run_all(scenarios: Vec<uee_study::Scenario>) -> Vec<ScenarioResult> {
    scenarios.iter().map(|s| run_scenario(s, &RunOptions::default()).unwrap()).collect()
}

fn pct(x: f64) -> String {
    format!("{:.0}%", 100.0 * x)
}

#[test]
fn table2_ablation_as_printed() {
    let table = ablation(&run_scenario(&ablation_scenario(), &RunOptions::default()).unwrap());
    // (row, embodiment, success, lowest gain, mid gain last 60 s, matched mapping), Table 2.
    let want = [
        ("UEE (preferences + floor)", "1.68", "0.90", "0%", "0%", "99%"),
        ("UEE preferences, no floor", "1.68", "0.90", "0%", "0%", "99%"),
        ("UEE without information gain", "1.68", "0.90", "0%", "0%", "99%"),
        ("UEE without embodiment preference", "1.68", "0.90", "0%", "0%", "99%"),
        ("UEE without task preference", "1.68", "0.90", "0%", "0%", "99%"),
        ("No preferences (epistemic only), floor", "0.93", "0.84", "0%", "0%", "55%"),
        ("No preferences, no floor", "0.78", "0.72", "26%", "0%", "64%"),
        ("Naive objective + floor", "1.60", "0.81", "0%", "53%", "98%"),
        ("Naive objective, no floor", "1.35", "0.74", "19%", "34%", "98%"),
    ];
    for (row, e, s, low, mid, matched) in want {
        let r = table.rows.iter().find(|r| r.label == row).unwrap();
        let got = (
            format!("{:.2}", r.e),
            format!("{:.2}", r.succ),
            pct(r.lowgain),
            pct(r.midgain_last60),
            pct(r.matched_last60),
        );
        assert_eq!(got, (e.into(), s.into(), low.into(), mid.into(), matched.into()), "{row}");
    }
    assert_eq!(table.rows[0].e_minus_full, None);
    assert!(table.rows[8].e_minus_full.and_then(|p| p.dz).is_some_and(f64::is_finite));
    // ablation.json: an object keyed by the labels, in row order, without a difference for the first.
    let json: serde_json::Value = serde_json::to_value(&table).unwrap();
    let keys: Vec<&String> = json.as_object().unwrap().keys().collect();
    assert_eq!(keys.len(), 9);
    assert_eq!(keys[0], "UEE (preferences + floor)");
    assert!(json["UEE (preferences + floor)"].get("E_minus_full").is_none());
    assert!(json["Naive objective, no floor"]["E_minus_full"]["dz"].is_number());
}

#[test]
fn table3_robustness_as_printed() {
    let entries = robustness(&run_all(robustness_scenarios())).scenarios;
    // (difference, CI low, CI high, belief) of Table 3 in SPEC order; None where the table prints no CI.
    type Row = (&'static str, Option<(&'static str, &'static str)>, &'static str);
    let want: [Row; 22] = [
        ("+0.92", Some(("+0.82", "+1.03")), "0.93"),
        ("+0.93", Some(("+0.82", "+1.03")), "0.95"),
        ("+0.92", Some(("+0.81", "+1.02")), "0.94"),
        ("+0.89", Some(("+0.78", "+1.00")), "0.78"),
        ("+0.85", Some(("+0.74", "+0.96")), "0.60"),
        ("+0.06", Some(("+0.01", "+0.10")), "0.27"),
        ("+0.64", Some(("+0.53", "+0.76")), "0.59"),
        ("+0.85", Some(("+0.74", "+0.96")), "0.85"),
        ("+0.89", Some(("+0.78", "+1.00")), "0.93"),
        ("+0.92", None, "0.90"),
        ("+0.92", None, "0.94"),
        ("+0.88", None, "0.92"),
        ("+0.91", None, "0.93"),
        ("+0.87", None, "0.92"),
        ("+0.95", None, "0.93"),
        ("+0.06", Some(("-0.00", "+0.12")), "0.15"),
        ("+0.91", Some(("+0.82", "+1.00")), "0.71"),
        ("+0.90", Some(("+0.79", "+1.01")), "0.83"),
        ("+0.93", Some(("+0.84", "+1.02")), "0.68"),
        ("+0.89", Some(("+0.79", "+1.00")), "0.79"),
        ("+0.96", Some(("+0.88", "+1.05")), "0.65"),
        ("+0.86", Some(("+0.75", "+0.97")), "0.72"),
    ];
    assert_eq!(entries.len(), 22);
    for (e, (diff, ci, belief)) in entries.iter().zip(want) {
        let label = &e.label;
        assert_eq!(format!("{:+.2}", e.diff), diff, "{label}");
        if let Some((lo, hi)) = ci {
            assert_eq!(format!("{:+.2}", e.ci95[0]), lo, "{label}");
            assert_eq!(format!("{:+.2}", e.ci95[1]), hi, "{label}");
        }
        assert_eq!(format!("{:.2}", e.belief_true_w_end), belief, "{label}");
    }
}

/// Every number of the text: all agree as printed except the four listed, which the claims table
/// marks (the bandits' CIs are narrower in the paper; the Oracle-choice count and the recovery
/// time depend on definitions the text does not give).
#[test]
fn the_numbers_of_the_text() {
    let main = run_scenario(&main_scenario(), &RunOptions::default()).unwrap();
    let ablation = run_scenario(&ablation_scenario(), &RunOptions::default()).unwrap();
    let robustness = run_all(robustness_scenarios());
    let out_of_family = run_all(out_of_family_scenarios());
    let sweep = run_all(sweep_scenarios());
    let epistemic = run_all(epistemic_scenarios());
    let claims = compute(&PaperResults {
        main: &main,
        ablation: &ablation,
        robustness: &robustness,
        out_of_family: &out_of_family,
        sweep: &sweep,
        epistemic: &epistemic,
    });
    let differing: Vec<&str> =
        claims.iter().filter(|c| !c.agrees && c.paper != "-").map(|c| c.statement.as_str()).collect();
    assert_eq!(
        differing,
        [
            "operators whose UEE choices differ from the Oracle's in the last 60 s",
            "UEE minus UCB [95% CI], dz",
            "UEE minus Thompson [95% CI], dz",
            "mirrored with drift: seconds after the change to regain 90% of the pre-change level",
        ]
    );
    assert!(claims.iter().filter(|c| c.agrees).count() >= 90);
}
