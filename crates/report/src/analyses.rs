//! Reports of experiments: the paper's analyses (each an experiment file with its own report) and
//! a generic comparison report for any experiment.

use std::collections::BTreeMap;

use uee_study::experiment::{Experiment, ReportKind};
use uee_study::paper;
use uee_study::{claims, ScenarioResult};

use crate::analysis::json_file;
pub use crate::analysis::AnalysisOutput;
use crate::tables;

/// The results of the experiments run so far, by experiment name.
pub type Results = BTreeMap<String, Vec<ScenarioResult>>;

/// The names `uee reproduce --only` accepts, in the order it runs them.
pub fn analysis_names() -> Vec<&'static str> {
    paper::EXPERIMENT_FILES.iter().map(|(n, _)| *n).chain(["claims"]).collect()
}

/// What `--list` prints: name and description.
pub fn descriptions() -> Vec<(&'static str, String)> {
    let mut out: Vec<(&'static str, String)> =
        paper::EXPERIMENT_FILES.iter().map(|(n, _)| (*n, paper::experiment(n).description)).collect();
    out.push(("claims", "every number of the Results and Robustness text, the paper's value beside ours".into()));
    out
}

/// A name that is not one of the paper's analyses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unknown analysis {name:?}; allowed: {allowed}")]
pub struct UnknownAnalysis {
    pub name: String,
    pub allowed: String,
}

/// The analyses to run for the names asked for (claims needs all the others), in order; an
/// unknown name is an error listing the known ones.
pub fn select(names: &[String]) -> Result<Vec<&'static str>, UnknownAnalysis> {
    let known = analysis_names();
    let mut wanted: Vec<&str> = Vec::new();
    for n in names {
        if !known.contains(&n.as_str()) {
            return Err(UnknownAnalysis { name: n.clone(), allowed: known.join(", ") });
        }
        if n == "claims" {
            wanted.extend(known.iter().copied());
        } else {
            wanted.push(n);
        }
    }
    Ok(known.into_iter().filter(|a| wanted.contains(a)).collect())
}

/// The report an experiment asks for.
pub fn report(experiment: &Experiment, results: &[ScenarioResult]) -> AnalysisOutput {
    match experiment.report {
        ReportKind::Main => {
            let r = &results[0];
            AnalysisOutput {
                tables: vec![tables::table1(r)],
                files: vec![
                    json_file("per_operator.json", &paper::per_operator(r)),
                    json_file("summary.json", &paper::main_summary(&experiment.scenarios[0], r)),
                    json_file("trajectories.json", &paper::main_trajectories(r)),
                ],
                ..Default::default()
            }
        }
        ReportKind::Ablation => {
            let ablation = paper::ablation(&results[0]);
            AnalysisOutput {
                tables: vec![tables::table2(&ablation)],
                files: vec![json_file("ablation.json", &ablation)],
                ..Default::default()
            }
        }
        ReportKind::Robustness => {
            let robustness = paper::robustness(results);
            AnalysisOutput {
                tables: vec![tables::table3(&robustness)],
                files: vec![
                    json_file("robustness.json", &robustness.scenarios),
                    json_file("robustness_trajectories.json", &robustness.trajectories),
                ],
                ..Default::default()
            }
        }
        ReportKind::Generalization => {
            let generalization = paper::generalization(results);
            AnalysisOutput {
                tables: vec![tables::out_of_family_table(&generalization), tables::sweep_table(&generalization)],
                files: vec![json_file("generalization.json", &generalization)],
                ..Default::default()
            }
        }
        ReportKind::Epistemic => {
            let epistemic = paper::epistemic(results);
            AnalysisOutput {
                tables: vec![tables::epistemic_table(&epistemic)],
                files: vec![json_file("epistemic.json", &epistemic)],
                ..Default::default()
            }
        }
        ReportKind::Comparison => crate::comparison::comparison_report(experiment, results),
    }
}

/// The claims, from the results of the five paper experiments.
pub fn claims_report(results: &Results) -> AnalysisOutput {
    let generalization = &results["generalization"];
    let group = |g: &str| generalization.iter().filter(|r| r.group.as_deref() == Some(g)).cloned().collect::<Vec<_>>();
    let (out_of_family, sweep) = (group("out_of_family"), group("sweep"));
    let input = claims::PaperResults {
        main: &results["main"][0],
        ablation: &results["ablation"][0],
        robustness: &results["robustness"],
        out_of_family: &out_of_family,
        sweep: &sweep,
        epistemic: &results["epistemic"],
    };
    let list = claims::compute(&input);
    let table = tables::claims_table(&list);
    AnalysisOutput {
        texts: vec![("claims.md".into(), table.to_markdown())],
        tables: vec![table],
        files: vec![json_file("claims.json", &claims::claims_file(&list))],
        ..Default::default()
    }
}
