//! The paper's tables, computed from results.

use uee_study::paper::{METRICS, TABLE1_ROWS};
use uee_study::stats::Summary;
use uee_study::ScenarioResult;

use crate::Table;

/// `mean ± sd` with the given decimals.
pub fn pm(s: Summary, decimals: usize) -> String {
    format!("{:.*} ± {:.*}", decimals, s.mean, decimals, s.sd)
}

/// Table 1: outcomes by condition (mean ± SD).
pub fn table1(result: &ScenarioResult) -> Table {
    let mut t = Table::new(
        &format!(
            "Table 1. Outcomes by condition ({} synthetic operators, 120-s sessions; mean ± SD)",
            result.draws.len()
        ),
        &["Condition", "Embodiment, last 60 s", "Embodiment, session", "Task success", "Setting changes"],
    );
    for (key, label) in TABLE1_ROWS {
        let Some(c) = result.condition(key) else { continue };
        let s = |i: usize| Summary::of(&c.metric(METRICS[i].1));
        let switches = s(3);
        let changes = if switches.mean == 0.0 && switches.sd == 0.0 { "0".to_string() } else { pm(switches, 1) };
        t.row(vec![label.to_string(), pm(s(0), 2), pm(s(1), 2), pm(s(2), 2), changes]);
    }
    t
}

/// `+0.92 [+0.82, +1.03]`.
pub fn diff_ci(diff: f64, ci: [f64; 2], decimals: usize) -> String {
    format!("{diff:+.decimals$} [{:+.decimals$}, {:+.decimals$}]", ci[0], ci[1])
}

fn pct(x: f64) -> String {
    format!("{:.0}%", 100.0 * x)
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn ci(v: &serde_json::Value) -> [f64; 2] {
    [num(&v[0]), num(&v[1])]
}

/// Table 2: the ablation, from `ablation.json`.
pub fn table2(ablation: &serde_json::Value) -> Table {
    let mut t = Table::new(
        "Table 2. Ablation of preferences and safeguards (same 300 operators; means over operators)",
        &[
            "Controller",
            "Embodiment, last 60 s",
            "Task success",
            "Time at lowest gain",
            "Mid gain, last 60 s",
            "Matched mapping",
        ],
    );
    for (label, row) in ablation.as_object().into_iter().flatten() {
        t.row(vec![
            label.clone(),
            format!("{:.2}", num(&row["E"])),
            format!("{:.2}", num(&row["succ"])),
            pct(num(&row["lowgain"])),
            pct(num(&row["midgain_last60"])),
            pct(num(&row["matched_last60"])),
        ]);
    }
    t
}

/// Table 3: robustness, from `robustness.json`.
pub fn table3(robustness: &serde_json::Value) -> Table {
    let mut t = Table::new(
        "Table 3. Robustness (200 synthetic operators per scenario): UEE minus Mechanical Transparency, embodiment over the last 60 s",
        &["Scenario", "UEE", "MT", "Difference [95% CI]", "dz", "Belief"],
    );
    for e in robustness["scenarios"].as_array().into_iter().flatten() {
        t.row(vec![
            e["label"].as_str().unwrap_or("").to_string(),
            format!("{:.2}", num(&e["UEE"])),
            format!("{:.2}", num(&e["MT"])),
            diff_ci(num(&e["diff"]), ci(&e["ci95"]), 2),
            e["dz"].as_f64().map_or("-".into(), |d| format!("{d:.2}")),
            format!("{:.2}", num(&e["belief_true_w_end"])),
        ]);
    }
    t
}

fn generalization_table(title: &str, first: &str, entries: &serde_json::Value) -> Table {
    let mut t = Table::new(
        title,
        &[
            first,
            "MT setting",
            "UEE",
            "MT",
            "Oracle",
            "UEE - MT [95% CI]",
            "Oracle - MT [95% CI]",
            "UEE - Oracle [95% CI]",
            "Share of Oracle gain",
        ],
    );
    for e in entries.as_array().into_iter().flatten() {
        let s = &e["MT_setting"];
        let setting = uee_embodiment::Setting {
            gain: s[0].as_u64().unwrap_or(0) as usize,
            mapping: s[1].as_u64().unwrap_or(0) as usize,
        };
        t.row(vec![
            e["label"].as_str().unwrap_or("").to_string(),
            format!("{}/{}", setting.gain_name(), setting.mapping_name()),
            format!("{:.2}", num(&e["UEE"])),
            format!("{:.2}", num(&e["MT"])),
            format!("{:.2}", num(&e["Oracle"])),
            diff_ci(num(&e["UEE_minus_MT"]), ci(&e["UEE_minus_MT_ci"]), 2),
            diff_ci(num(&e["Oracle_minus_MT"]), ci(&e["Oracle_minus_MT_ci"]), 2),
            diff_ci(num(&e["UEE_minus_Oracle"]), ci(&e["UEE_minus_Oracle_ci"]), 3),
            e["share_of_oracle_gain"].as_f64().map_or("-".into(), pct),
        ]);
    }
    t
}

/// The out-of-family table (Figure 4B), from `generalization.json`.
pub fn out_of_family_table(generalization: &serde_json::Value) -> Table {
    generalization_table(
        "Operators outside the model family (200 operators each; embodiment over the last 60 s)",
        "Population",
        &generalization["out_of_family"],
    )
}

/// The population sweep table (Figure 4A), from `generalization.json`.
pub fn sweep_table(generalization: &serde_json::Value) -> Table {
    generalization_table(
        "Population variety: fraction of balanced operators (200 operators each)",
        "Population",
        &generalization["sweep"],
    )
}

/// The information-gain table, from `epistemic.json`.
pub fn epistemic_table(epistemic: &serde_json::Value) -> Table {
    let mut t = Table::new(
        "Information gain: UEE minus the expected-utility controller (embodiment over the last 60 s)",
        &["Scenario", "UEE", "Utility only", "Difference [95% CI]", "Operators differing"],
    );
    for e in epistemic.as_array().into_iter().flatten() {
        t.row(vec![
            e["label"].as_str().unwrap_or("").to_string(),
            format!("{:.3}", num(&e["UEE"])),
            format!("{:.3}", num(&e["utility_only"])),
            diff_ci(num(&e["diff"]), ci(&e["ci95"]), 3),
            e["n_differing"].to_string(),
        ]);
    }
    t
}

/// The paper-versus-ours table of the numbers in the text.
pub fn claims_table(claims: &[uee_study::claims::Claim]) -> Table {
    let agree = claims.iter().filter(|c| c.agrees).count();
    let compared = claims.iter().filter(|c| c.paper != "-").count();
    let mut t = Table::new(
        &format!("The numbers of the text: paper and ours ({agree} of {compared} agree as printed)"),
        &["Section", "Statement", "Paper", "Ours", ""],
    );
    for c in claims {
        let mark = if c.paper == "-" {
            ""
        } else if c.agrees {
            "="
        } else {
            "DIFFERS"
        };
        t.row(vec![c.section.to_string(), c.statement.clone(), c.paper.clone(), c.ours.clone(), mark.to_string()]);
    }
    let notes: Vec<String> =
        claims.iter().filter_map(|c| c.note.as_ref().map(|n| format!("- {}: {n}", c.statement))).collect();
    if !notes.is_empty() {
        t.note = Some(format!("How ours is computed where the text leaves room:\n{}", notes.join("\n")));
    }
    t
}
