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
