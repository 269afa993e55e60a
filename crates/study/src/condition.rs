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

/// How an experiment's results are reported: one of the paper's analyses, or the comparison
/// report of any experiment. A new kind is added here, and the compiler then lists every place
/// that must say what it needs, writes and draws (`needs` below, the report crate's `analyses::
/// report` and `files::experiment_figures`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ReportKind {
    Main,
    Ablation,
    Robustness,
    Generalization,
    Epistemic,
    Comparison,
}

impl ReportKind {
    pub const ALL: [Self; 6] =
        [Self::Main, Self::Ablation, Self::Robustness, Self::Generalization, Self::Epistemic, Self::Comparison];

    /// Its name in experiment files (`report = "main"`), and of the paper's analysis it is.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Main => "main",
            Self::Ablation => "ablation",
            Self::Robustness => "robustness",
            Self::Generalization => "generalization",
            Self::Epistemic => "epistemic",
            Self::Comparison => "comparison",
        }
    }

    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The conditions the report reads: every scenario of an experiment with this report must
    /// have them (none for the comparison report, which reads what the experiment compares).
    pub fn needs(self) -> Option<&'static [PaperCondition]> {
        use PaperCondition::*;
        Some(match self {
            Self::Main => &[Mt, Yoked, Uee, Oracle, NaivePe, UeeNoDwell, UeeUtility, Ts, Ucb],
            Self::Ablation => &[AblationFull, AblationEpistemicFloor, AblationEpistemicNoFloor, AblationNaiveFloor],
            Self::Robustness => &[Uee, Mt],
            Self::Generalization => &[Uee, Mt, Oracle],
            Self::Epistemic => &[Uee, UtilityOnly],
            Self::Comparison => return None,
        })
    }
}

impl std::fmt::Display for ReportKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_distinct_and_table1_has_nine_rows() {
        use ReportKind::*;
        let all = [Main, Ablation, Epistemic].iter().flat_map(|r| r.needs().unwrap()).map(|c| c.name());
        let mut names: Vec<&str> = all.collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), 14);
        assert_eq!(Main.needs().map(<[_]>::len), Some(9));
        assert_eq!(Comparison.needs(), None);
        assert!(ReportKind::ALL.iter().all(|k| ReportKind::parse(k.name()) == Some(*k)));
    }
}
