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

fn ablation_report(results: &[ScenarioResult]) -> AnalysisOutput {
    let json = paper::ablation_json(&results[0]);
    AnalysisOutput { tables: vec![tables::table2(&json)], files: vec![("ablation.json".into(), json)] }
}

fn robustness_report(results: &[ScenarioResult]) -> AnalysisOutput {
    let json = paper::robustness_json(results);
    AnalysisOutput { tables: vec![tables::table3(&json)], files: vec![("robustness.json".into(), json)] }
}

fn generalization_scenarios() -> Vec<Scenario> {
    paper::out_of_family_scenarios().into_iter().chain(paper::sweep_scenarios()).collect()
}

fn generalization_report(results: &[ScenarioResult]) -> AnalysisOutput {
    let n = paper::out_of_family_scenarios().len();
    let json = paper::generalization_json(&results[..n], &results[n..]);
    AnalysisOutput {
        tables: vec![tables::out_of_family_table(&json), tables::sweep_table(&json)],
        files: vec![("generalization.json".into(), json)],
    }
}

fn epistemic_report(results: &[ScenarioResult]) -> AnalysisOutput {
    let json = paper::epistemic_json(results);
    AnalysisOutput { tables: vec![tables::epistemic_table(&json)], files: vec![("epistemic.json".into(), json)] }
}

/// Every analysis `uee reproduce` knows, in the order it runs them.
pub fn all() -> Vec<Analysis> {
    vec![
        Analysis {
            name: "main",
            description: "main experiment: 300 operators x 9 conditions (Table 1, Figure 2)",
            scenarios: || vec![paper::main_scenario()],
            report: main_report,
        },
        Analysis {
            name: "ablation",
            description: "ablation of preferences, floor and information gain: 300 operators x 9 rows (Table 2)",
            scenarios: || vec![paper::ablation_scenario()],
            report: ablation_report,
        },
        Analysis {
            name: "robustness",
            description: "22 robustness scenarios, 200 operators each, UEE against MT (Table 3, Figure 3)",
            scenarios: paper::robustness_scenarios,
            report: robustness_report,
        },
        Analysis {
            name: "generalization",
            description: "out-of-family populations and the balanced-fraction sweep, 200 operators each (Figure 4)",
            scenarios: generalization_scenarios,
            report: generalization_report,
        },
        Analysis {
            name: "epistemic",
            description: "UEE against the expected-utility controller where information gain might matter",
            scenarios: paper::epistemic_scenarios,
            report: epistemic_report,
        },
    ]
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
