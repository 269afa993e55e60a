//! The files of a run, as `uee run` and `uee reproduce` write them (and the Python package's
//! `Results.write`): each analysis's JSON and text files, its figures (SVG and PNG under
//! `figures/`) and the self-contained `report.html`, all through one [`OutputDir`].

use std::io::Write;
use std::path::PathBuf;

use uee_study::experiment::Experiment;
use uee_study::ScenarioResult;

use crate::analyses::{self, AnalysisOutput, Results};
use crate::figures::Figure;
use crate::{OutputDir, OutputError, Table};

#[derive(Debug, thiserror::Error)]
pub enum FilesError {
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("printing the tables: {0}")]
    Print(#[from] std::io::Error),
    #[error("drawing the figures: {0}")]
    Figures(#[from] crate::figures::FigureError),
    #[error("thread pool for the figures: {0}")]
    Threads(String),
}

/// The date and time now, UTC, as `YYYY-MM-DD HH:MM:SS UTC`.
pub fn now_utc() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil from days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC", rem / 3600, rem % 3600 / 60, rem % 60)
}

/// The run's parameters shown at the top of `report.html`.
pub fn run_params(command: String, threads: Option<u16>, seconds: f64) -> Vec<(String, String)> {
    vec![
        ("command".into(), command),
        ("uee version".into(), env!("CARGO_PKG_VERSION").into()),
        ("generated".into(), now_utc()),
        ("threads".into(), threads.map_or("one per core".into(), |t| t.to_string())),
        ("wall time".into(), format!("{seconds:.2} s")),
    ]
}

/// Writes the figures and `report.html`; says what it wrote on `log`.
pub fn write_report(
    dir: &mut OutputDir,
    title: &str,
    params: Vec<(String, String)>,
    tables: &[Table],
    figures: &[Figure],
    log: &mut dyn Write,
) -> Result<(), FilesError> {
    let mut written = 0;
    for f in figures {
        dir.write(&format!("figures/{}.svg", f.name), f.svg.as_bytes())?;
        dir.write(&format!("figures/{}.png", f.name), &f.png)?;
        written += 2;
    }
    let page = crate::html::report(title, &params, tables, figures);
    let path = dir.write("report.html", page.as_bytes())?;
    writeln!(
        log,
        "[report] {} figures ({written} files) under {}; wrote {}",
        figures.len(),
        dir.path().join("figures").display(),
        path.display()
    )?;
    Ok(())
}

/// Prints an analysis's tables on `log` and writes its files.
pub fn emit(
    dir: &mut OutputDir,
    name: &str,
    output: &AnalysisOutput,
    seconds: f64,
    operators: usize,
    log: &mut dyn Write,
) -> Result<Vec<PathBuf>, FilesError> {
    for table in &output.tables {
        writeln!(log, "{}", table.to_text())?;
    }
    let mut written = Vec::new();
    for (file, text) in &output.files {
        written.push(dir.write(file, text.as_bytes())?);
    }
    for (file, text) in &output.texts {
        written.push(dir.write(file, text.as_bytes())?);
    }
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    writeln!(log, "[{name}] {operators} operators in {seconds:.2} s; wrote {}", names.join(", "))?;
    log.flush()?;
    Ok(written)
}

/// The operators a run simulated.
pub fn operators(results: &[ScenarioResult]) -> usize {
    results.iter().map(|r| r.draws.len()).sum()
}

/// The figures of an experiment's results: the comparison and sweep figures of a comparison
/// report, else those of the paper's figures its report feeds.
pub fn experiment_figures(
    exp: &Experiment,
    results: &[ScenarioResult],
    output: &AnalysisOutput,
) -> Result<Vec<Figure>, FilesError> {
    if exp.report == "comparison" {
        crate::figures::draw_comparison(&exp.name, results)
            .and_then(|mut f| {
                f.extend(crate::figures::draw_sweep(&exp.name, &output.sweep)?);
                Ok(f)
            })
            .map_err(FilesError::Figures)
    } else {
        let mut by_report = Results::new();
        by_report.insert(exp.report.clone(), results.to_vec());
        let keep: &[&str] = match exp.report.as_str() {
            "main" => &["fig2"],
            "robustness" => &["fig3"],
            "generalization" => &["fig4"],
            _ => &[],
        };
        crate::figures::draw_all(&by_report)
            .map(|f| f.into_iter().filter(|fig| keep.iter().any(|k| fig.name.starts_with(k))).collect())
            .map_err(FilesError::Figures)
    }
}

/// Every file of `uee run` for an experiment's results and their report `output`
/// ([`analyses::report`]); `params` head `report.html` ([`run_params`]). Not committed: the caller
/// commits `dir`.
pub fn write_experiment(
    dir: &mut OutputDir,
    exp: &Experiment,
    results: &[ScenarioResult],
    output: &AnalysisOutput,
    params: Vec<(String, String)>,
    seconds: f64,
    log: &mut dyn Write,
) -> Result<(), FilesError> {
    emit(dir, &exp.name, output, seconds, operators(results), log)?;
    let figures = experiment_figures(exp, results, output)?;
    write_report(dir, &format!("UEE experiment: {}", exp.name), params, &output.tables, &figures, log)
}

/// One of the paper's analyses, run and reported.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub name: String,
    pub output: AnalysisOutput,
    pub seconds: f64,
    pub operators: usize,
}

/// Runs the paper's analyses `selected` (names of [`analyses::analysis_names`], `claims` from
/// those before it) with `run`, calling `done` as each finishes; returns them and every
/// experiment's results.
pub fn reproduce<E>(
    selected: &[&str],
    mut run: impl FnMut(&Experiment) -> Result<Vec<ScenarioResult>, E>,
    mut done: impl FnMut(&Analysis) -> Result<(), E>,
) -> Result<(Vec<Analysis>, Results), E> {
    let mut results = Results::new();
    let mut out = Vec::with_capacity(selected.len());
    for &name in selected {
        let t0 = std::time::Instant::now();
        let output = if name == "claims" {
            analyses::claims_report(&results)
        } else {
            let exp = uee_study::paper::experiment(name);
            let own = run(&exp)?;
            let output = analyses::report(&exp, &own);
            results.insert(name.to_string(), own);
            output
        };
        let operators = results.get(name).map_or(0, |r| operators(r));
        let analysis = Analysis { name: name.to_string(), output, seconds: t0.elapsed().as_secs_f64(), operators };
        done(&analysis)?;
        out.push(analysis);
    }
    Ok((out, results))
}

/// The figures of every analysis and the `report.html` of a reproduction (after each analysis's
/// files were emitted).
pub fn write_reproduction_report(
    dir: &mut OutputDir,
    analyses: &[Analysis],
    results: &Results,
    threads: Option<u16>,
    seconds: f64,
    log: &mut dyn Write,
) -> Result<(), FilesError> {
    let names: Vec<&str> = analyses.iter().map(|a| a.name.as_str()).collect();
    let tables: Vec<Table> = analyses.iter().flat_map(|a| a.output.tables.iter().cloned()).collect();
    // The figures side by side on the run's threads.
    let pool = uee_study::thread_pool(threads.map(usize::from)).map_err(|e| FilesError::Threads(e.to_string()))?;
    let figures = pool.install(|| crate::figures::draw_all(results)).map_err(FilesError::Figures)?;
    let params = run_params(format!("uee reproduce --only {}", names.join(",")), threads, seconds);
    write_report(dir, "UEE: reproduction of the paper's analyses", params, &tables, &figures, log)
}

/// Every file of `uee reproduce` (not committed: the caller commits `dir`).
pub fn write_reproduction(
    dir: &mut OutputDir,
    analyses: &[Analysis],
    results: &Results,
    threads: Option<u16>,
    seconds: f64,
    log: &mut dyn Write,
) -> Result<(), FilesError> {
    for a in analyses {
        emit(dir, &a.name, &a.output, a.seconds, a.operators, log)?;
    }
    write_reproduction_report(dir, analyses, results, threads, seconds, log)
}
