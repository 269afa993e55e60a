//! `uee fit` and `uee pilot`: arguments to the application layer's jobs (`uee_app::fit`), their
//! tables printed. See docs/fit.md.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Result;
use uee_app::config::ConfigSource;
use uee_app::fit::{self as jobs, FitInput, FitJob, PilotJob};
use uee_app::Error;
use uee_report::OutputDir;
use uee_study::fit::{MatchFamily, Parameter};

use crate::{fail, usage};

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MatchKind {
    /// exp(-0.5 ((pos - mpos) / sigma)^2), starting at sigma 0.5.
    Gaussian,
    /// max(0, 1 - |pos - mpos| / width), starting at width 1.
    Triangular,
}

#[derive(clap::Args)]
pub struct FitArgs {
    /// Session logs of `uee control --log` or XDF recordings of `uee control --lsl --xdf`, CSV or
    /// JSON-lines files of rows, or folders of them.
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

fn parse_start(text: &str) -> Result<[f64; 3]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = || usage(format!("--start-embodiment {text:?}: give three probabilities summing to 1, e.g. 1,0,0"));
    let [a, b, c] = parts.as_slice() else { return Err(bad()) };
    match [a, b, c].map(|x| x.parse::<f64>().ok()) {
        [Some(a), Some(b), Some(c)] if [a, b, c].iter().all(|x| *x >= 0.0) && (a + b + c - 1.0).abs() < 1e-9 => {
            Ok([a, b, c])
        }
        _ => Err(bad()),
    }
}

pub fn fit(args: FitArgs) -> Result<()> {
    let free = match &args.free {
        Some(names) => Some(Parameter::parse_list(names).map_err(|e| usage(format!("--free: {e}")))?),
        None => None,
    };
    let job = FitJob {
        config: ConfigSource::file_or_default(args.config.as_deref()),
        free,
        match_family: args.match_kind.map(|m| match m {
            MatchKind::Gaussian => MatchFamily::Gaussian,
            MatchKind::Triangular => MatchFamily::Triangular,
        }),
        types: args.types.map(|n| n as usize),
        compare: args.compare,
        per_operator: args.per_operator,
        start_embodiment: parse_start(&args.start_embodiment)?,
        starts: args.starts as usize,
        seed: args.seed,
        threads: args.threads,
        reading: Some(show_reading),
        ..FitJob::new(args.inputs.iter().cloned().map(FitInput::Path).collect())
    };
    // The output folder is checked once the inputs are read, before the fit.
    let mut dir = None;
    let fitted = jobs::fit(&job, |notes| {
        for note in notes {
            eprintln!("note: {note}");
        }
        dir = Some(OutputDir::create_set(&args.out).map_err(|e| Error::argument("out", e.to_string()))?);
        Ok(())
    })
    .map_err(fail)?;
    let mut dir = dir.ok_or_else(|| anyhow::anyhow!("the fit ran before its output folder was made"))?;
    let mut out = std::io::stdout().lock();
    let command = format!("uee fit ({} files)", fitted.inputs.len());
    let written = fitted.write(&mut dir, command, &mut out).map_err(fail)?;
    dir.commit()?;
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    let seconds = fitted.seconds;
    writeln!(out, "[fit] {} sessions in {seconds:.2} s; wrote {}", fitted.sessions, names.join(", "))?;
    Ok(())
}

/// Simulated pilot sessions as CSV rows (`operator,t,setting,pupil,gte,ghlt,lat,task`),
/// written whole.
pub fn pilot(job: &PilotJob, out: &Path, overwrite: bool) -> Result<()> {
    jobs::pilot(job, out, overwrite).map_err(fail)?;
    eprintln!(
        "[pilot] {} operators x {} steps ({} schedule) -> {}",
        job.operators,
        job.steps,
        job.schedule.name(),
        out.display()
    );
    Ok(())
}

/// `uee features`: the recordings' per-step signals written as `out`.
pub fn features(job: &uee_app::features::FeaturesJob, out: &Path, overwrite: bool) -> Result<()> {
    let (set, _) = uee_app::features::features_to(job, out, overwrite).map_err(fail)?;
    let steps: usize = set.extracted.iter().map(|e| e.steps.len()).sum();
    eprintln!("[features] {} recording(s), {steps} steps -> {}", set.names.len(), out.display());
    Ok(())
}

/// Files from this size on show their reading on stderr, every tenth of the file.
const SHOWN_FROM_BYTES: u64 = 64 << 20;

/// Shows how far the reading of a big input file is (`[fit] reading big.csv: 40% of 226 MB`).
fn show_reading(file: &str, read: u64, size: u64) {
    use std::sync::atomic::{AtomicU64, Ordering};
    static SHOWN: AtomicU64 = AtomicU64::new(0);
    if size < SHOWN_FROM_BYTES {
        return;
    }
    let tenth = read.saturating_mul(10) / size.max(1);
    // Each file starts at its first tenth.
    if tenth == 0 {
        SHOWN.store(0, Ordering::Relaxed);
    } else if tenth > SHOWN.load(Ordering::Relaxed) {
        SHOWN.store(tenth, Ordering::Relaxed);
        eprintln!("[fit] reading {file}: {}% of {} MB", (tenth * 10).min(100), size >> 20);
    }
}
