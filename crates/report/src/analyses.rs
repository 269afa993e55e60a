//! The paper's analyses, each a list of scenarios and a report of their results: the tables it
//! prints and the files it writes.

use serde_json::Value;
use uee_study::{paper, Scenario, ScenarioResult};

use crate::{tables, Table};

/// What an analysis produced.
#[derive(Debug, Clone, Default)]
pub struct AnalysisOutput {
    pub tables: Vec<Table>,
    /// JSON files to write, by relative path.
    pub files: Vec<(String, Value)>,
}

/// One of the paper's analyses.
#[derive(Clone, Copy)]
pub struct Analysis {
    pub name: &'static str,
    pub description: &'static str,
    pub scenarios: fn() -> Vec<Scenario>,
    pub report: fn(&[ScenarioResult]) -> AnalysisOutput,
}

impl std::fmt::Debug for Analysis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Analysis").field("name", &self.name).finish_non_exhaustive()
    }
}

fn main_report(results: &[ScenarioResult]) -> AnalysisOutput {
    let r = &results[0];
    AnalysisOutput {
        tables: vec![tables::table1(r)],
        files: vec![
            ("per_operator.json".into(), paper::per_operator_json(r)),
            ("summary.json".into(), paper::main_summary_json(r)),
            ("trajectories.json".into(), paper::main_trajectories_json(r)),
        ],
    }
}

/// Every analysis `uee reproduce` knows, in the order it runs them.
pub fn all() -> Vec<Analysis> {
    vec![Analysis {
        name: "main",
        description: "main experiment: 300 operators x 9 conditions (Table 1, Figure 2)",
        scenarios: || vec![paper::main_scenario()],
        report: main_report,
    }]
}

/// Looks analyses up by name, in the order given; an unknown name is an error listing the known ones.
pub fn select(names: &[String]) -> Result<Vec<Analysis>, String> {
    let known = all();
    names
        .iter()
        .map(|n| {
            known.iter().find(|a| a.name == n.as_str()).copied().ok_or_else(|| {
                format!(
                    "unknown analysis {n:?} in --only; allowed: {}",
                    known.iter().map(|a| a.name).collect::<Vec<_>>().join(", ")
                )
            })
        })
        .collect()
}
