//! `files::reproduce` reports each analysis on a second thread while the next runs: the same
//! outputs and figures as reporting after the runs, and the earliest analysis's error.

use std::sync::atomic::{AtomicUsize, Ordering};

use uee_report::analyses;
use uee_report::figures::draw_all;
use uee_report::files::{self, FilesError};
use uee_study::experiment::Experiment;
use uee_study::{run_scenario, RunOptions, ScenarioResult};

#[derive(Debug, PartialEq)]
enum Failure {
    Run(String),
    Done(String),
    Files(String),
}

impl From<FilesError> for Failure {
    fn from(e: FilesError) -> Self {
        Failure::Files(e.to_string())
    }
}

/// The paper's experiment with a few operators per scenario.
fn small_run(exp: &Experiment) -> Result<Vec<ScenarioResult>, Failure> {
    exp.scenarios
        .iter()
        .map(|s| {
            let mut s = s.clone();
            s.operators = 6;
            run_scenario(&s, &RunOptions { threads: Some(2), ..RunOptions::default() })
                .map_err(|e| Failure::Run(e.to_string()))
        })
        .collect()
}

#[test]
fn reporting_beside_the_runs_gives_what_reporting_after_them_gives() {
    let pool = uee_study::thread_pool(Some(2)).unwrap();
    let selected = analyses::analysis_names();
    let done_names = std::sync::Mutex::new(Vec::new());
    let r = files::reproduce(&selected, Some(&pool), small_run, |a| {
        done_names.lock().unwrap().push(a.name.clone());
        Ok(())
    })
    .unwrap();
    assert_eq!(*done_names.lock().unwrap(), selected);
    let names: Vec<&str> = r.analyses.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, selected);
    for a in &r.analyses {
        let expected = match a.name.as_str() {
            "claims" => analyses::claims_report(&r.results),
            name => analyses::report(&uee_study::paper::experiment(name), &r.results[name]),
        };
        assert_eq!(format!("{:?}", a.output), format!("{expected:?}"), "{}", a.name);
    }
    let after = pool.install(|| draw_all(&r.results)).unwrap();
    let drawn: Vec<(&str, &str)> = r.figures.iter().map(|f| (f.name.as_str(), f.svg.as_str())).collect();
    let expected: Vec<(&str, &str)> = after.iter().map(|f| (f.name.as_str(), f.svg.as_str())).collect();
    assert_eq!(drawn.len(), 10);
    assert!(drawn == expected, "the figures differ from draw_all's");
    // Without a pool no figures are drawn.
    let r = files::reproduce(&["ablation"], None, small_run, |_| Ok(())).unwrap();
    assert!(r.figures.is_empty());
}

#[test]
fn the_earliest_analysis_s_error_is_returned() {
    let fail_second = |exp: &Experiment| match exp.name.as_str() {
        "main" => small_run(exp),
        other => Err(Failure::Run(format!("{other} failed"))),
    };
    // The report of the first analysis fails, then the run of the second: the report's error.
    let calls = AtomicUsize::new(0);
    let e = files::reproduce(&["main", "ablation"], None, fail_second, |a| {
        calls.fetch_add(1, Ordering::Relaxed);
        Err(Failure::Done(format!("writing {}", a.name)))
    })
    .unwrap_err();
    assert_eq!(e, Failure::Done("writing main".into()));
    assert_eq!(calls.load(Ordering::Relaxed), 1);
    // The second run fails: the first analysis is still reported whole, and nothing after.
    let calls = AtomicUsize::new(0);
    let e = files::reproduce(&["main", "ablation", "epistemic"], None, fail_second, |_| {
        calls.fetch_add(1, Ordering::Relaxed);
        Ok(())
    })
    .unwrap_err();
    assert_eq!(e, Failure::Run("ablation failed".into()));
    assert_eq!(calls.load(Ordering::Relaxed), 1);
    // The first run fails: nothing is reported.
    let e = files::reproduce(&["ablation", "main"], None, fail_second, |_| -> Result<(), Failure> {
        panic!("nothing ran to report")
    })
    .unwrap_err();
    assert_eq!(e, Failure::Run("ablation failed".into()));
}
