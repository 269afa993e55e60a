//! The conditions the paper's analyses read, as a typed handle: the analyses, claims, tables and
//! figures name a condition by a variant, never by its name string, and the experiment loader
//! checks that every scenario of a paper report has the conditions that report reads.

use crate::runner::{ConditionResult, ScenarioResult};

/// A condition of the paper's experiments (SPEC section 6), known by the name the experiment files
/// give it (`[controllers]` keys and `conditions = [...]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PaperCondition {
    /// Mechanical Transparency: the fixed setting of the scenario.
    Mt,
    /// Replays the UEE's schedule of the previous operator.
    Yoked,
    NaivePe,
    Uee,
    UeeNoDwell,
    /// The UEE with utility only and no dwell (the expected-utility controller).
    UeeUtility,
    Ts,
    Ucb,
    Oracle,
    /// The UEE without the state information gain (the epistemic analysis).
    UtilityOnly,
    /// The ablation's arms the claims read: the full UEE, epistemic only (with and without the
    /// floor), and the naive objective with the floor.
    AblationFull,
    AblationEpistemicFloor,
    AblationEpistemicNoFloor,
    AblationNaiveFloor,
}

impl PaperCondition {
    /// Table 1's rows, in the paper's order.
    pub const TABLE1: [PaperCondition; 9] = [
        Self::Mt,
        Self::Yoked,
        Self::NaivePe,
        Self::Uee,
        Self::UeeNoDwell,
        Self::UeeUtility,
        Self::Ts,
        Self::Ucb,
        Self::Oracle,
    ];

    /// The name in experiment files and results (`per_operator.json` keys).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Mt => "MT",
            Self::Yoked => "Yoked",
            Self::NaivePe => "NaivePE",
            Self::Uee => "UEE",
            Self::UeeNoDwell => "UEE_nodwell",
            Self::UeeUtility => "UEE_utility",
            Self::Ts => "TS",
            Self::Ucb => "UCB",
            Self::Oracle => "Oracle",
            Self::UtilityOnly => "utility_only",
            Self::AblationFull => "UEE (preferences + floor)",
            Self::AblationEpistemicFloor => "No preferences (epistemic only), floor",
            Self::AblationEpistemicNoFloor => "No preferences, no floor",
            Self::AblationNaiveFloor => "Naive objective + floor",
        }
    }

    /// The row label of Table 1.
    pub const fn table_label(self) -> &'static str {
        match self {
            Self::Mt => "Mechanical Transparency",
            Self::Yoked => "Yoked schedule",
            Self::NaivePe => "Naive PE minimizer",
            Self::Uee => "UEE",
            Self::UeeNoDwell => "UEE without dwell",
            Self::UeeUtility => "Expected-utility controller",
            Self::Ts => "Thompson sampling",
            Self::Ucb => "UCB",
            Self::Oracle => "Oracle",
            Self::UtilityOnly => "Utility only",
            other => other.name(),
        }
    }

    /// This condition's results in a scenario's, if it ran there.
    pub fn find(self, result: &ScenarioResult) -> Option<&ConditionResult> {
        result.condition(self.name())
    }

    /// This condition's results in a scenario of a paper report, which the experiment loader
    /// checked has it ([`report_needs`]).
    ///
    /// # Panics
    /// If the scenario does not have it: a result not made from a checked experiment.
    pub fn of(self, result: &ScenarioResult) -> &ConditionResult {
        self.find(result).unwrap_or_else(|| panic!("scenario {:?} has no condition {:?}", result.id, self.name()))
    }
}

/// The conditions each of the paper's reports reads: every scenario of an experiment with that
/// `report` must have them.
pub fn report_needs(report: &str) -> Option<&'static [PaperCondition]> {
    use PaperCondition::*;
    Some(match report {
        "main" => &[Mt, Yoked, Uee, Oracle, NaivePe, UeeNoDwell, UeeUtility, Ts, Ucb],
        "ablation" => &[AblationFull, AblationEpistemicFloor, AblationEpistemicNoFloor, AblationNaiveFloor],
        "robustness" => &[Uee, Mt],
        "generalization" => &[Uee, Mt, Oracle],
        "epistemic" => &[Uee, UtilityOnly],
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_distinct_and_table1_has_nine_rows() {
        let all = ["main", "ablation", "epistemic"].iter().flat_map(|r| report_needs(r).unwrap()).map(|c| c.name());
        let mut names: Vec<&str> = all.collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), 14);
        assert_eq!(report_needs("main").map(<[_]>::len), Some(9));
        assert_eq!(report_needs("comparison"), None);
    }
}
