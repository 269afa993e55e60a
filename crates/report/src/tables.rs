//! The paper's tables, computed from results.

use uee_study::condition::PaperCondition;
use uee_study::paper::{Ablation, EpistemicRow, Generalization, GeneralizationEntry, Robustness, METRICS};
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
    for row in PaperCondition::TABLE1 {
        let Some(c) = row.find(result) else { continue };
        let s = |i: usize| Summary::of(&c.metric(METRICS[i].1));
        let switches = s(3);
        let changes = if switches.mean == 0.0 && switches.sd == 0.0 { "0".to_string() } else { pm(switches, 1) };
        t.row(vec![row.table_label().to_string(), pm(s(0), 2), pm(s(1), 2), pm(s(2), 2), changes]);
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

/// Table 2: the ablation.
pub fn table2(ablation: &Ablation) -> Table {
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
    for row in &ablation.rows {
        t.row(vec![
            row.label.clone(),
            format!("{:.2}", row.e),
            format!("{:.2}", row.succ),
            pct(row.lowgain),
            pct(row.midgain_last60),
            pct(row.matched_last60),
        ]);
    }
    t
}

/// Table 3: robustness.
pub fn table3(robustness: &Robustness) -> Table {
    let mut t = Table::new(
        "Table 3. Robustness (200 synthetic operators per scenario): UEE minus Mechanical Transparency, embodiment over the last 60 s",
        &["Scenario", "UEE", "MT", "Difference [95% CI]", "dz", "Belief"],
    );
    for e in &robustness.scenarios {
        t.row(vec![
            e.label.clone(),
            format!("{:.2}", e.uee),
            format!("{:.2}", e.mt),
            diff_ci(e.diff, e.ci95, 2),
            e.dz.map_or("-".into(), |d| format!("{d:.2}")),
            format!("{:.2}", e.belief_true_w_end),
        ]);
    }
    t
}

fn generalization_table(title: &str, first: &str, entries: &[GeneralizationEntry]) -> Table {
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
    for e in entries {
        let setting = e.mt_setting;
        t.row(vec![
            e.label.clone(),
            format!("{}/{}", setting.gain_name(), setting.mapping_name()),
            format!("{:.2}", e.uee),
            format!("{:.2}", e.mt),
            format!("{:.2}", e.oracle),
            diff_ci(e.uee_minus_mt, e.uee_minus_mt_ci, 2),
            diff_ci(e.oracle_minus_mt, e.oracle_minus_mt_ci, 2),
            diff_ci(e.uee_minus_oracle, e.uee_minus_oracle_ci, 3),
            e.share_of_oracle_gain.map_or("-".into(), pct),
        ]);
    }
    t
}

/// The out-of-family table (Figure 4B).
pub fn out_of_family_table(generalization: &Generalization) -> Table {
    generalization_table(
        "Operators outside the model family (200 operators each; embodiment over the last 60 s)",
        "Population",
        &generalization.out_of_family,
    )
}

/// The population sweep table (Figure 4A).
pub fn sweep_table(generalization: &Generalization) -> Table {
    generalization_table(
        "Population variety: fraction of balanced operators (200 operators each)",
        "Population",
        &generalization.sweep,
    )
}

/// The information-gain table.
pub fn epistemic_table(epistemic: &[EpistemicRow]) -> Table {
    let mut t = Table::new(
        "Information gain: UEE minus the expected-utility controller (embodiment over the last 60 s)",
        &["Scenario", "UEE", "Utility only", "Difference [95% CI]", "Operators differing"],
    );
    for e in epistemic {
        t.row(vec![
            e.label.clone(),
            format!("{:.3}", e.uee),
            format!("{:.3}", e.utility_only),
            diff_ci(e.diff, e.ci95, 3),
            e.n_differing.to_string(),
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
