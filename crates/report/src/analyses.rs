//! The paper's analyses, each a list of scenarios and a report of their results: the tables it
//! prints and the files it writes.

use std::collections::BTreeMap;

use serde_json::Value;
use uee_study::{claims, paper, Scenario, ScenarioResult};

use crate::{tables, Table};

/// What an analysis produced.
#[derive(Debug, Clone, Default)]
pub struct AnalysisOutput {
    pub tables: Vec<Table>,
    /// JSON files to write, by relative path.
    pub files: Vec<(String, Value)>,
    /// Text files to write (markdown), by relative path.
    pub texts: Vec<(String, String)>,
}

/// The results of the analyses run so far, by analysis name.
pub type Results = BTreeMap<&'static str, Vec<ScenarioResult>>;

/// One of the paper's analyses.
#[derive(Clone, Copy)]
pub struct Analysis {
    pub name: &'static str,
    pub description: &'static str,
    pub scenarios: fn() -> Vec<Scenario>,
    /// Analyses whose results this one reads (they run first).
    pub requires: &'static [&'static str],
    /// Builds the output from this analysis' results and those of the analyses it requires.
    pub report: fn(&[ScenarioResult], &Results) -> AnalysisOutput,
}

impl std::fmt::Debug for Analysis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Analysis").field("name", &self.name).finish_non_exhaustive()
    }
}

fn main_report(results: &[ScenarioResult], _: &Results) -> AnalysisOutput {
    let r = &results[0];
    AnalysisOutput {
        tables: vec![tables::table1(r)],
        files: vec![
            ("per_operator.json".into(), paper::per_operator_json(r)),
            ("summary.json".into(), paper::main_summary_json(r)),
            ("trajectories.json".into(), paper::main_trajectories_json(r)),
        ],
        ..Default::default()
    }
}

fn ablation_report(results: &[ScenarioResult], _: &Results) -> AnalysisOutput {
    let json = paper::ablation_json(&results[0]);
    AnalysisOutput {
        tables: vec![tables::table2(&json)],
        files: vec![("ablation.json".into(), json)],
        ..Default::default()
    }
}

fn robustness_report(results: &[ScenarioResult], _: &Results) -> AnalysisOutput {
    let json = paper::robustness_json(results);
    AnalysisOutput {
        tables: vec![tables::table3(&json)],
        files: vec![("robustness.json".into(), json)],
        ..Default::default()
    }
}

fn generalization_scenarios() -> Vec<Scenario> {
    paper::out_of_family_scenarios().into_iter().chain(paper::sweep_scenarios()).collect()
}

fn generalization_report(results: &[ScenarioResult], _: &Results) -> AnalysisOutput {
    let n = paper::out_of_family_scenarios().len();
    let json = paper::generalization_json(&results[..n], &results[n..]);
    AnalysisOutput {
        tables: vec![tables::out_of_family_table(&json), tables::sweep_table(&json)],
        files: vec![("generalization.json".into(), json)],
        ..Default::default()
    }
}

fn epistemic_report(results: &[ScenarioResult], _: &Results) -> AnalysisOutput {
    let json = paper::epistemic_json(results);
    AnalysisOutput {
        tables: vec![tables::epistemic_table(&json)],
        files: vec![("epistemic.json".into(), json)],
        ..Default::default()
    }
}

fn claims_report(_: &[ScenarioResult], results: &Results) -> AnalysisOutput {
    let n = paper::out_of_family_scenarios().len();
    let generalization = &results["generalization"];
    let input = claims::PaperResults {
        main: &results["main"][0],
        ablation: &results["ablation"][0],
        robustness: &results["robustness"],
        out_of_family: &generalization[..n],
        sweep: &generalization[n..],
        epistemic: &results["epistemic"],
    };
    let list = claims::compute(&input);
    let table = tables::claims_table(&list);
    AnalysisOutput {
        texts: vec![("claims.md".into(), table.to_markdown())],
        tables: vec![table],
        files: vec![("claims.json".into(), claims::claims_json(&list))],
    }
}

/// Every analysis `uee reproduce` knows, in the order it runs them.
pub fn all() -> Vec<Analysis> {
    vec![
        Analysis {
            name: "main",
            description: "main experiment: 300 operators x 9 conditions (Table 1, Figure 2)",
            scenarios: || vec![paper::main_scenario()],
            requires: &[],
            report: main_report,
        },
        Analysis {
            name: "ablation",
            description: "ablation of preferences, floor and information gain: 300 operators x 9 rows (Table 2)",
            scenarios: || vec![paper::ablation_scenario()],
            requires: &[],
            report: ablation_report,
        },
        Analysis {
            name: "robustness",
            description: "22 robustness scenarios, 200 operators each, UEE against MT (Table 3, Figure 3)",
            scenarios: paper::robustness_scenarios,
            requires: &[],
            report: robustness_report,
        },
        Analysis {
            name: "generalization",
            description: "out-of-family populations and the balanced-fraction sweep, 200 operators each (Figure 4)",
            scenarios: generalization_scenarios,
            requires: &[],
            report: generalization_report,
        },
        Analysis {
            name: "epistemic",
            description: "UEE against the expected-utility controller where information gain might matter",
            scenarios: paper::epistemic_scenarios,
            requires: &[],
            report: epistemic_report,
        },
        Analysis {
            name: "claims",
            description: "every number of the Results and Robustness text, the paper's value beside ours",
            scenarios: Vec::new,
            requires: &["main", "ablation", "robustness", "generalization", "epistemic"],
            report: claims_report,
        },
    ]
}

/// The analyses to run for the names asked for, with the analyses they require, in the order of
/// [`all`]; an unknown name is an error listing the known ones.
pub fn select(names: &[String]) -> Result<Vec<Analysis>, String> {
    let known = all();
    let mut wanted: Vec<&str> = Vec::new();
    for n in names {
        let a = known.iter().find(|a| a.name == n.as_str()).ok_or_else(|| {
            format!(
                "unknown analysis {n:?} in --only; allowed: {}",
                known.iter().map(|a| a.name).collect::<Vec<_>>().join(", ")
            )
        })?;
        wanted.extend(a.requires);
        wanted.push(a.name);
    }
    Ok(known.into_iter().filter(|a| wanted.contains(&a.name)).collect())
}
