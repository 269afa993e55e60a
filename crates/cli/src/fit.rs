//! `uee fit` (calibrate the controller's operator model from recorded sessions) and `uee pilot`
//! (simulate pilot sessions as a CSV that `uee fit` reads). See docs/fit.md.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use uee_embodiment::{Calibration, LiveConfig, OperatorSpec};
use uee_report::{files, fit as report, OutputDir};
use uee_study::fit::{
    self, data, FitOptions, FitRequest, MatchFamily, OperatorModel, Parameter, PilotData, PilotPlan, PilotPopulation,
    PilotSchedule,
};

use crate::{read_text, usage};

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MatchKind {
    /// exp(-0.5 ((pos - mpos) / sigma)^2), starting at sigma 0.5.
    Gaussian,
    /// max(0, 1 - |pos - mpos| / width), starting at width 1.
    Triangular,
}

#[derive(clap::Args)]
pub struct FitArgs {
    /// Session logs of `uee control --log`, CSV or JSON-lines files of rows, or folders of them.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// The controller to calibrate (TOML, as `uee control --config`): its model is where the
    /// fit starts and what it holds fixed; its [calibration] maps raw signals to bins.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Parameters to estimate, comma-separated (up, down, low_gain_penalty, lapse, noise,
    /// pupil_slope, ghlt_slope, match_width, drift, type_prior; all; none). Default: all but drift.
    #[arg(long, value_delimiter = ',')]
    pub free: Option<Vec<String>>,
    /// The match function to fit (default: the config's).
    #[arg(long = "match", value_enum)]
    pub match_kind: Option<MatchKind>,
    /// Equally spaced cue-weighting types, 2 to 41 (default: the config's types).
    #[arg(long, value_parser = clap::value_parser!(u32).range(2..=41))]
    pub types: Option<u32>,
    /// Also fit the other match functions and type grids (5, 9) and compare them (AIC, BIC).
    #[arg(long)]
    pub compare: bool,
    /// Also fit each operator's own noise and up/down rates (its session alone, the rest
    /// held at the pooled fit).
    #[arg(long)]
    pub per_operator: bool,
    /// Embodiment before the first step: three probabilities (low, mid, high).
    #[arg(long, default_value = "1,0,0")]
    pub start_embodiment: String,
    /// Optimizer starts: the config's values, then random points in the bounds.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub starts: u32,
    /// Seed of the random starts.
    #[arg(long, default_value_t = 2026)]
    pub seed: u64,
    /// Output folder: fit.json, fitted.toml, fit.html, figures/.
    #[arg(long, default_value = "fit")]
    pub out: PathBuf,
    /// Worker threads, 1 to 256 (default: one per core); results do not depend on it.
    #[arg(long, allow_hyphen_values = true, value_parser = clap::value_parser!(u16).range(1..=256))]
    pub threads: Option<u16>,
}

/// A `uee control` configuration file (the default UEE without one).
fn live_config(path: Option<&Path>) -> Result<LiveConfig> {
    let Some(path) = path else { return Ok(LiveConfig::default()) };
    let text = read_text(path)?;
    let config: LiveConfig = toml::from_str(&text).map_err(|e| usage(format!("{}: {e}", path.display())))?;
    // The same checks as `uee control`, so that what is fitted can be driven live.
    crate::live::load_config(Some(path))?;
    Ok(config)
}

/// The files named, folders expanded to their .csv / .jsonl / .ndjson / .json / .log files in
/// name order.
fn input_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(input)
                .with_context(|| format!("{}: cannot list the folder", input.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.is_file()
                        && p.extension()
                            .and_then(|e| e.to_str())
                            .is_some_and(|e| matches!(e, "csv" | "jsonl" | "ndjson" | "json" | "log"))
                })
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(usage(format!("{}: no .csv, .jsonl, .ndjson, .json or .log files in it", input.display())));
            }
            files.extend(found);
        } else {
            files.push(input.clone());
        }
    }
    Ok(files)
}

/// Every session of every file.
fn read_sessions(files: &[PathBuf], calibration: Option<&Calibration>) -> Result<PilotData> {
    let mut loaded = Vec::new();
    for path in files {
        let l = data::read_file(path, calibration).map_err(|e| usage(e.to_string()))?;
        for note in &l.notes {
            eprintln!("note: {note}");
        }
        loaded.push((path.display().to_string(), l));
    }
    data::combine(loaded).map_err(|e| usage(e.to_string()))
}

fn parse_start(text: &str) -> Result<[f64; 3]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = || usage(format!("--start-embodiment {text:?}: give three probabilities summing to 1, e.g. 1,0,0"));
    let [a, b, c] = parts.as_slice() else { return Err(bad()) };
    let p = [a, b, c].map(|x| x.parse::<f64>().ok());
    match p {
        [Some(a), Some(b), Some(c)] if [a, b, c].iter().all(|x| *x >= 0.0) && (a + b + c - 1.0).abs() < 1e-9 => {
            Ok([a, b, c])
        }
        _ => Err(bad()),
    }
}

pub fn fit(args: FitArgs) -> Result<()> {
    let t0 = Instant::now();
    let live = live_config(args.config.as_deref())?;
    let files = input_files(&args.inputs)?;
    let data = read_sessions(&files, live.calibration.as_ref())?;
    let free = match &args.free {
        Some(names) => Parameter::parse_list(names).map_err(|e| usage(format!("--free: {e}")))?,
        None => Parameter::default_free(),
    };
    let request = FitRequest {
        controller: live.controller.clone(),
        match_family: args.match_kind.map(|m| match m {
            MatchKind::Gaussian => MatchFamily::Gaussian,
            MatchKind::Triangular => MatchFamily::Triangular,
        }),
        types: args.types.map(|n| n as usize),
        compare: args.compare,
        per_operator: args.per_operator,
        options: FitOptions {
            free,
            start_embodiment: parse_start(&args.start_embodiment)?,
            starts: args.starts as usize,
            seed: args.seed,
            ..FitOptions::default()
        },
    };
    request.base().map_err(|e| usage(format!("--config: {e}")))?;
    let mut dir = OutputDir::create(&args.out)?;
    let pool = uee_study::thread_pool(args.threads.map(usize::from))?;
    let fits = pool.install(|| request.run(&data)).map_err(|e| usage(e.to_string()))?;
    let options = &request.options;
    let inputs: Vec<String> = files.iter().map(|p| p.display().to_string()).collect();
    let seconds = t0.elapsed().as_secs_f64();
    let mut params = files::run_params(format!("uee fit ({} files)", files.len()), args.threads, seconds);
    params.push(("sessions".into(), format!("{} ({} steps)", data.sessions().len(), data.steps())));
    params.push(("free".into(), options.free.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")));
    let mut out = std::io::stdout().lock();
    let run = report::FitRun {
        fits: &fits,
        options,
        base: &live.controller,
        calibration: live.calibration,
        inputs: &inputs,
        params,
    };
    let written = report::write_fit(&mut dir, &run, &mut out)?;
    dir.commit()?;
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    writeln!(out, "[fit] {} sessions in {seconds:.2} s; wrote {}", data.sessions().len(), names.join(", "))?;
    Ok(())
}

pub struct PilotArgs {
    pub config: Option<PathBuf>,
    pub operators: u32,
    pub steps: u32,
    pub schedule: PilotSchedule,
    pub dwell: u32,
    pub homogeneous: bool,
    pub seed: u64,
    pub out: PathBuf,
}

/// Simulated pilot sessions as CSV rows (`operator,t,setting,pupil,gte,ghlt,lat,task`),
/// written whole.
pub fn pilot(args: PilotArgs) -> Result<()> {
    let live = live_config(args.config.as_deref())?;
    let population = if args.homogeneous {
        let m = OperatorModel::of_controller(&live.controller).map_err(|e| usage(format!("--config: {e}")))?;
        PilotPopulation::Homogeneous(m)
    } else {
        PilotPopulation::Drawn { spec: OperatorSpec::default(), positions: None }
    };
    let plan = PilotPlan {
        operators: args.operators as usize,
        steps: args.steps as usize,
        schedule: args.schedule,
        dwell: args.dwell as usize,
    };
    let sessions =
        fit::simulate_pilot(&population, &plan, &live.controller, args.seed).map_err(|e| usage(e.to_string()))?;
    let mut text = String::from("operator,t,setting,pupil,gte,ghlt,lat,task\n");
    for s in &sessions {
        for (t, step) in s.steps.iter().enumerate() {
            let b = step.bins;
            text.push_str(&format!(
                "{},{t},{},{},{},{},{},{}\n",
                s.operator,
                step.setting.index(),
                b[0],
                b[1],
                b[2],
                b[3],
                b[4]
            ));
        }
    }
    let file = args
        .out
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .ok_or_else(|| usage("--out: give a file name"))?;
    let parent = args.out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut dir = OutputDir::create(parent)?;
    dir.write(&file, text.as_bytes())?;
    dir.commit()?;
    eprintln!(
        "[pilot] {} operators x {} steps ({} schedule) -> {}",
        plan.operators,
        plan.steps,
        plan.schedule.name(),
        args.out.display()
    );
    Ok(())
}
