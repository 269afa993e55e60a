//! `uee reproduce`, `uee run` and `uee merge`: experiments from files, run whole or in shards.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context, Result};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use uee_report::analyses;
use uee_report::files;
use uee_report::OutputDir;
use uee_study::experiment::{self, Experiment};
use uee_study::shards::{self, ShardHeader};
use uee_study::work::Work;
use uee_study::{RunOptions, ScenarioResult, SessionMemo};

use crate::{read_text, usage};

/// `K/N`: the K-th (0-based) of N slices of the operators.
#[derive(Clone, Copy, Debug)]
pub struct Shard {
    pub k: usize,
    pub n: usize,
}

pub fn parse_shard(s: &str) -> Result<Shard, String> {
    let (k, n) = s.split_once('/').ok_or_else(|| format!("{s:?}: expected K/N, e.g. 0/4 (K from 0 to N-1)"))?;
    let k: usize = k.trim().parse().map_err(|_| format!("{s:?}: K must be a whole number"))?;
    let n: usize = n.trim().parse().map_err(|_| format!("{s:?}: N must be a whole number"))?;
    if n == 0 || k >= n {
        return Err(format!("{s:?}: needs 0 <= K < N"));
    }
    Ok(Shard { k, n })
}

/// A progress bar on stderr when it is a terminal (in `bars` when given, which then print
/// between their redraws), hidden otherwise.
fn progress_bar(name: &str, total: usize, bars: Option<&MultiProgress>) -> ProgressBar {
    let bar = if std::io::stderr().is_terminal() { ProgressBar::new(total as u64) } else { ProgressBar::hidden() };
    let bar = match bars {
        Some(bars) => bars.add(bar),
        None => bar,
    };
    bar.set_style(
        ProgressStyle::with_template("{prefix:>14} [{bar:40}] {pos}/{len} operators ({elapsed})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(name.to_string());
    bar
}

/// Runs every scenario of an experiment (or one shard of each).
fn run_experiment(
    exp: &Experiment,
    threads: Option<u16>,
    shard: Option<Shard>,
    memo: Option<Arc<SessionMemo>>,
    bars: Option<&MultiProgress>,
) -> Result<Vec<ScenarioResult>> {
    let total: usize =
        exp.scenarios.iter().map(|s| uee_study::shard_operators(s.operators, shard.map(|sh| (sh.k, sh.n))).len()).sum();
    let bar = progress_bar(&exp.name, total, bars);
    let tick = bar.clone();
    let options = RunOptions {
        threads: threads.map(usize::from),
        shard: shard.map(|s| (s.k, s.n)),
        progress: Some(Arc::new(move || tick.inc(1))),
        cancel: None,
        memo,
    };
    let results = exp
        .scenarios
        .iter()
        .map(|s| uee_study::run_scenario(s, &options))
        .collect::<Result<Vec<_>, _>>()
        .with_context(|| format!("experiment {}", exp.name))?;
    bar.finish_and_clear();
    Ok(results)
}

pub fn reproduce(only: Option<Vec<String>>, out: PathBuf, threads: Option<u16>, list: bool) -> Result<()> {
    if list {
        for (name, description) in analyses::descriptions() {
            println!("{name:<16} {description}");
        }
        return Ok(());
    }
    let selected = match only {
        None => analyses::analysis_names(),
        Some(names) => analyses::select(&names).map_err(|e| usage(format!("--only: {e}")))?,
    };
    let mut dir = output_dir(&out)?;
    let started = Instant::now();
    // The analyses share the sessions they repeat: the ablation three of the main experiment's
    // conditions, the epistemic analysis the robustness and generalization scenarios' UEE.
    let memo = Arc::new(SessionMemo::new());
    // Each analysis is reported (its tables printed between the next one's progress redraws, its
    // files written, its figures drawn) while the next runs.
    let bars = MultiProgress::new();
    let pool = uee_study::thread_pool(threads.map(usize::from)).context("thread pool")?;
    let reproduction = files::reproduce(
        &selected,
        Some(&pool),
        |exp| run_experiment(exp, threads, None, Some(memo.clone()), Some(&bars)),
        |a| {
            bars.suspend(|| {
                files::emit(&mut dir, &a.name, &a.output, a.seconds, a.operators, &mut std::io::stdout().lock())
            })?;
            Ok(())
        },
    )?;
    let seconds = started.elapsed().as_secs_f64();
    let mut stdout = std::io::stdout().lock();
    files::write_reproduction_report(
        &mut dir,
        &reproduction.analyses,
        &reproduction.figures,
        threads,
        seconds,
        &mut stdout,
    )?;
    dir.commit()?;
    eprintln!("done in {:.2} s ({} sessions shared between analyses)", started.elapsed().as_secs_f64(), memo.reused());
    Ok(())
}

pub(crate) fn load_file(path: &Path) -> Result<(Experiment, String)> {
    let text = read_text(path)?;
    let exp = experiment::load(&text, &path.display().to_string()).map_err(|e| usage(e.to_string()))?;
    Ok((exp, text))
}

/// The output folder, checked before any work; its files appear together on commit.
fn output_dir(out: &Path) -> Result<OutputDir> {
    OutputDir::create(out).map_err(|e| usage(format!("--out: {e}")))
}

pub struct RunArgs {
    pub file: PathBuf,
    pub out: PathBuf,
    pub threads: Option<u16>,
    pub shard: Option<Shard>,
    pub allow_large: bool,
    pub dry_run: bool,
}

/// `--dry-run`: the expanded scenarios and the work they ask for, nothing run or written.
fn dry_run(exp: &Experiment, work: &Work) -> Result<()> {
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "experiment {:?}: {} scenarios", exp.name, exp.scenarios.len())?;
    for (k, s) in exp.scenarios.iter().enumerate() {
        let conditions: Vec<&str> = s.conditions.iter().map(|c| c.name.as_str()).collect();
        writeln!(
            stdout,
            "{k:>6}  {}  ({} operators x {} steps; {})",
            s.label,
            s.operators,
            s.steps,
            conditions.join(", ")
        )?;
    }
    writeln!(
        stdout,
        "total: {} sessions, {} operator-steps, about {} MiB of results in memory{}",
        work.sessions,
        work.operator_steps,
        work.memory_bytes >> 20,
        work.over_bounds().map_or(String::new(), |why| format!("; over the bounds: {why}"))
    )?;
    Ok(())
}

pub fn run(args: RunArgs) -> Result<()> {
    let RunArgs { file, out, threads, shard, allow_large, dry_run: dry } = args;
    let (exp, text) = load_file(&file)?;
    let work = Work::of(&exp, shard.map(|s| (s.k, s.n)));
    if dry {
        return dry_run(&exp, &work);
    }
    if let (Some(why), false) = (work.over_bounds(), allow_large) {
        return Err(usage(format!(
            "{}: {} scenarios, {} sessions: {why}; split it with --shard K/N, or pass --allow-large",
            file.display(),
            work.scenarios,
            work.sessions
        )));
    }
    let mut dir = output_dir(&out)?;
    eprintln!(
        "[{}] {} scenarios, {} sessions, {} operator-steps",
        exp.name, work.scenarios, work.sessions, work.operator_steps
    );
    let t0 = Instant::now();
    let results = run_experiment(&exp, threads, shard, None, None)?;
    match shard {
        Some(s) => {
            let name = format!("shard-{}-of-{}.json", s.k, s.n);
            let header = ShardHeader {
                uee_version: env!("CARGO_PKG_VERSION").into(),
                experiment_file: file.display().to_string(),
                experiment_source: text,
                shard: (s.k, s.n),
            };
            let path = dir.write(&name, shards::write_shard(&header, &results)?.as_bytes())?;
            dir.commit()?;
            println!(
                "[{}] shard {}/{}: {} operators in {:.2} s; wrote {}",
                exp.name,
                s.k,
                s.n,
                files::operators(&results),
                t0.elapsed().as_secs_f64(),
                path.display()
            );
        }
        None => {
            finish(&mut dir, &exp, &results, format!("uee run {}", file.display()), threads, t0)?;
            dir.commit()?;
        }
    }
    Ok(())
}

/// Shard files given directly or found in folders.
fn shard_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.is_file()
                        && f.file_name().is_some_and(|n| {
                            n.to_string_lossy().starts_with("shard-") && n.to_string_lossy().ends_with(".json")
                        })
                })
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(usage(format!("{}: no shard-*.json files in this folder", p.display())));
            }
            files.extend(found);
        } else if p.is_file() {
            files.push(p.clone());
        } else {
            return Err(usage(format!("{}: no such file or folder", p.display())));
        }
    }
    Ok(files)
}

pub fn merge(inputs: Vec<PathBuf>, out: PathBuf) -> Result<()> {
    let files = shard_files(&inputs)?;
    let t0 = Instant::now();
    let mut read = Vec::with_capacity(files.len());
    for f in &files {
        let text = read_text(f)?;
        read.push(shards::read_shard(&text, &f.display().to_string()).map_err(|e| usage(e.to_string()))?);
    }
    let (exp, merged) = shards::merge(read, env!("CARGO_PKG_VERSION"))
        .map_err(|e| usage(format!("merging {} shard files: {e}", files.len())))?;
    // Every check has passed: only now is anything created.
    let mut dir = output_dir(&out)?;
    finish(&mut dir, &exp, &merged, format!("uee merge ({} shard files)", files.len()), None, t0)?;
    dir.commit()?;
    Ok(())
}

/// The report of a whole experiment: tables, files, figures and the HTML page.
fn finish(
    dir: &mut OutputDir,
    exp: &Experiment,
    results: &[ScenarioResult],
    command: String,
    threads: Option<u16>,
    t0: Instant,
) -> Result<()> {
    let seconds = t0.elapsed().as_secs_f64();
    let output = analyses::report(exp, results);
    let params = files::run_params(command, threads, seconds);
    let mut stdout = std::io::stdout().lock();
    files::write_experiment(dir, exp, results, &output, params, seconds, &mut stdout)?;
    Ok(())
}
