//! `uee`: the thin binary over the study and report crates.

mod experiments;
mod fit;
mod live;
mod slurm;

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::Result;
use clap::{Parser, Subcommand, ValueEnum};
use uee_embodiment::{factor, CueWeighting, SessionRecord, Setting};
use uee_study::{paper, simulate_operator};

#[derive(Parser)]
#[command(
    name = "uee",
    version,
    about = "The Universal Embodiment Engine: an embodiment-aware active-inference controller and its simulation study"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Reproduce the paper's analyses: print the tables, write results under --out.
    Reproduce {
        /// Comma-separated analyses to run (default: all). See `uee reproduce --list`.
        #[arg(long, value_delimiter = ',')]
        only: Option<Vec<String>>,
        /// Output folder.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Worker threads, 1 to 256 (default: one per core); results do not depend on it.
        #[arg(long, allow_hyphen_values = true, value_parser = clap::value_parser!(u16).range(1..=256))]
        threads: Option<u16>,
        /// List the analyses and exit.
        #[arg(long)]
        list: bool,
    },
    /// Run an experiment file (TOML; schema in docs/experiments.md): tables printed, results written.
    Run {
        /// The experiment file, e.g. experiments/robustness.toml.
        file: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Worker threads, 1 to 256 (default: one per core); results do not depend on it.
        #[arg(long, allow_hyphen_values = true, value_parser = clap::value_parser!(u16).range(1..=256))]
        threads: Option<u16>,
        /// Run only the K-th of N deterministic slices of the operators (0-based), writing
        /// shard-K-of-N.json for `uee merge`; e.g. SLURM: --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT.
        #[arg(long, value_parser = experiments::parse_shard)]
        shard: Option<experiments::Shard>,
        /// Run even when the estimated work (operator-steps, memory) is over the documented bounds.
        #[arg(long)]
        allow_large: bool,
        /// List the scenarios (a sweep expanded) and the work they ask for; run nothing.
        #[arg(long)]
        dry_run: bool,
    },
    /// Write (and with --submit, submit) a SLURM job array of shards and a merge job after it.
    Slurm {
        /// The experiment file.
        file: PathBuf,
        /// Array tasks (shards); raised when one task's results would not fit --mem.
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        tasks: u32,
        /// Folder for the job scripts (slurm/), the shards (shards/) and the merged results (results/).
        #[arg(long, default_value = "uee-slurm")]
        out: PathBuf,
        /// SLURM partition.
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per task, as SLURM writes it (e.g. 2:00:00).
        #[arg(long)]
        time: Option<String>,
        /// Memory per task, e.g. 4G (default: twice the estimate, at least 512M).
        #[arg(long, value_parser = slurm::parse_mem)]
        mem: Option<u64>,
        /// CPUs (threads) per task.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=256))]
        cpus: u16,
        /// Submit the array and the merge job with sbatch and print their ids.
        #[arg(long)]
        submit: bool,
    },
    /// Combine the shard files of one experiment into results identical to an unsharded run.
    Merge {
        /// Shard files, or folders holding shard-*.json files.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Run one session of the main experiment and print its per-step trace.
    Simulate {
        /// Condition: MT, Yoked, UEE, Oracle, NaivePE, UEE_nodwell, UEE_utility, TS, UCB.
        #[arg(long, default_value = "UEE")]
        condition: String,
        /// The operator's cue-weighting type, 0 (vision-dominant) to 4 (proprioception-dominant);
        /// default: drawn as in the main experiment.
        #[arg(long, value_parser = clap::value_parser!(u8).range(0..5), conflicts_with = "position")]
        r#type: Option<u8>,
        /// A continuous cue-weighting position in [-1, 1] instead of a type.
        #[arg(long, allow_hyphen_values = true)]
        position: Option<f64>,
        /// The main experiment's seed.
        #[arg(long, default_value_t = 2026)]
        seed: u64,
        /// The operator index (its streams are rng(seed, i), rng(seed, i, 0), rng(seed, i, 7)).
        #[arg(long, default_value_t = 0)]
        operator: usize,
        /// Session length in steps.
        #[arg(long, default_value_t = 120, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        steps: u32,
        #[arg(long, value_enum, default_value_t = Format::Csv)]
        format: Format,
    },
    /// The live controller: one JSON observation per line on stdin, one decision per line on stdout.
    Control {
        /// Controller and calibration (TOML); default: the paper's UEE, bins as input.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Session log (JSON lines, written per line), for `uee replay`; must not exist yet.
        #[arg(long)]
        log: Option<PathBuf>,
        /// Replace an existing --log file.
        #[arg(long, requires = "log")]
        overwrite: bool,
        /// What to do with a line that cannot be used.
        #[arg(long, value_enum, default_value_t = live::OnBadInput::Hold)]
        on_bad_input: live::OnBadInput,
    },
    /// Fit the controller's operator model to recorded sessions (maximum likelihood): estimates
    /// with 95% CIs, AIC/BIC, a fitted [controller] section and a report. See docs/fit.md.
    Fit(fit::FitArgs),
    /// Simulate pilot sessions (CSV rows for `uee fit`): synthetic operators under a pilot schedule.
    Pilot {
        /// The controller (TOML, as `uee control --config`): the UEE schedule's controller, the
        /// admissible settings, and with --homogeneous the operators' model.
        #[arg(long)]
        config: Option<PathBuf>,
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
        operators: u32,
        #[arg(long, default_value_t = 120, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        steps: u32,
        /// How settings are chosen: the UEE itself, a balanced sweep, or random.
        #[arg(long, value_enum, default_value_t = PilotScheduleArg::Balanced)]
        schedule: PilotScheduleArg,
        /// Steps each setting is held (balanced and random schedules).
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        dwell: u32,
        /// Every operator has exactly the config's model (default: drawn as in the study).
        #[arg(long)]
        homogeneous: bool,
        #[arg(long, default_value_t = 2026)]
        seed: u64,
        /// The CSV file to write.
        #[arg(long, default_value = "pilot.csv")]
        out: PathBuf,
    },
    /// Re-run a `uee control` session log and check every decision is reproduced.
    Replay {
        /// The log written by `uee control --log`.
        log: PathBuf,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum PilotScheduleArg {
    Uee,
    Balanced,
    Random,
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    Csv,
    Jsonl,
}

/// An error in what the user asked for: reported with exit code 2.
fn usage(msg: impl Into<String>) -> anyhow::Error {
    Exit::new(2, msg).into()
}

/// An error reported with its own exit code (2 for usage, `uee replay`'s 3 for an incomplete log).
#[derive(Debug)]
struct Exit {
    code: u8,
    message: String,
}

impl Exit {
    fn new(code: u8, message: impl Into<String>) -> Self {
        Self { code, message: message.into() }
    }
}

impl std::fmt::Display for Exit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Exit {}

/// A text file given by the user; an error names the file and, for bytes that are not UTF-8,
/// the line.
fn read_text(path: &std::path::Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| usage(format!("{}: {e}", path.display())))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        usage(format!("{}:{line}: not UTF-8 text (byte 0x{:02X} at offset {at})", path.display(), bytes[at]))
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // A write past the file-size limit must fail as an error (EFBIG) that names its file, not
    // kill the process half-way through a result set or a session log.
    let _ = signal_hook::flag::register(signal_hook::consts::SIGXFSZ, Arc::new(AtomicBool::new(false)));
    let result = match cli.command {
        Command::Reproduce { only, out, threads, list } => experiments::reproduce(only, out, threads, list),
        Command::Run { file, out, threads, shard, allow_large, dry_run } => {
            experiments::run(experiments::RunArgs { file, out, threads, shard, allow_large, dry_run })
        }
        Command::Slurm { file, tasks, out, partition, time, mem, cpus, submit } => slurm::slurm(slurm::SlurmArgs {
            file,
            tasks: tasks as usize,
            out,
            partition,
            time,
            mem_mib: mem,
            cpus,
            submit,
        }),
        Command::Merge { inputs, out } => experiments::merge(inputs, out),
        Command::Simulate { condition, r#type, position, seed, operator, steps, format } => {
            simulate(&condition, r#type, position, seed, operator, steps as usize, format)
        }
        Command::Control { config, log, overwrite, on_bad_input } => {
            live::control(live::ControlArgs { config, log, overwrite, on_bad_input })
        }
        Command::Fit(args) => fit::fit(args),
        Command::Pilot { config, operators, steps, schedule, dwell, homogeneous, seed, out } => {
            let schedule = match schedule {
                PilotScheduleArg::Uee => uee_study::fit::PilotSchedule::Uee,
                PilotScheduleArg::Balanced => uee_study::fit::PilotSchedule::Balanced,
                PilotScheduleArg::Random => uee_study::fit::PilotSchedule::Random,
            };
            fit::pilot(fit::PilotArgs { config, operators, steps, schedule, dwell, homogeneous, seed, out })
        }
        Command::Replay { log } => live::replay(&log),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // A closed pipe (`uee simulate | head`) is the reader's choice, not an error.
        Err(e)
            if e.chain().any(|c| {
                c.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
            }) =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            let _ = std::io::stdout().flush();
            eprintln!("error: {e:#}");
            ExitCode::from(e.downcast_ref::<Exit>().map_or(1, |exit| exit.code))
        }
    }
}

fn simulate(
    condition: &str,
    ty: Option<u8>,
    position: Option<f64>,
    seed: u64,
    operator: usize,
    steps: usize,
    format: Format,
) -> Result<()> {
    let mut scenario = paper::main_scenario();
    scenario.seed = seed;
    scenario.steps = steps;
    scenario.operators = scenario.operators.max(operator + 1);
    if scenario.condition_index(condition).is_none() {
        return Err(usage(format!(
            "unknown --condition {condition:?}; allowed: {}",
            scenario.conditions.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
        )));
    }
    let position = match (ty, position) {
        (Some(w), _) => Some(CueWeighting::Type(usize::from(w))),
        (None, Some(p)) if (-1.0..=1.0).contains(&p) => Some(CueWeighting::Continuous(p)),
        (None, Some(p)) => return Err(usage(format!("--position {p} is outside [-1, 1]"))),
        (None, None) => None,
    };
    let (draw, rec) = simulate_operator(&scenario, condition, operator, position)?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    if let Format::Csv = format {
        writeln!(
            out,
            "t,setting,gain,mapping,E,pupil,gte,ghlt,lat,task,success,true_type,choice_step,q_E_low,q_E_mid,q_E_high{}",
            (0..5).map(|w| format!(",q_W{w}")).collect::<String>()
        )?;
    }
    for t in 0..rec.settings.len() {
        let row = SimulatedStep::of(&rec, t)?;
        match format {
            Format::Csv => writeln!(out, "{}", row.csv())?,
            Format::Jsonl => writeln!(out, "{}", serde_json::to_string(&row)?)?,
        }
    }
    out.flush()?;
    let outcome = rec.outcome();
    eprintln!(
        "operator {} ({:?}), {condition}: E last 60 s {:.3}, session {:.3}, success {:.3}, {} changes",
        draw.index, draw.position, outcome.e_last60, outcome.e_all, outcome.success, outcome.switches
    );
    Ok(())
}

/// One step of `uee simulate`'s output (a CSV row or a JSON line).
#[derive(serde::Serialize)]
struct SimulatedStep<'a> {
    t: usize,
    setting: usize,
    gain: &'static str,
    mapping: &'static str,
    #[serde(rename = "E")]
    embodiment: u8,
    bins: Bins,
    success: bool,
    true_type: u8,
    choice_step: bool,
    belief: Option<StepBelief<'a>>,
}

/// The observed bins, by modality.
#[derive(serde::Serialize)]
struct Bins {
    pupil: usize,
    gte: usize,
    ghlt: usize,
    lat: usize,
    task: usize,
}

#[derive(serde::Serialize)]
struct StepBelief<'a> {
    #[serde(rename = "E")]
    embodiment: &'a [f64],
    #[serde(rename = "W")]
    weighting: &'a [f64],
}

impl<'a> SimulatedStep<'a> {
    fn of(rec: &'a SessionRecord, t: usize) -> Result<Self> {
        let s = Setting::from_index(usize::from(rec.settings[t]))
            .ok_or_else(|| anyhow::anyhow!("step {t}: recorded setting {} is not a setting", rec.settings[t]))?;
        let [pupil, gte, ghlt, lat, task] = rec.observations[t];
        Ok(Self {
            t,
            setting: s.index(),
            gain: s.gain_name(),
            mapping: s.mapping_name(),
            embodiment: rec.embodiment[t],
            bins: Bins { pupil, gte, ghlt, lat, task },
            success: rec.success[t],
            true_type: rec.true_type[t],
            choice_step: rec.choice_steps[t],
            belief: rec.posteriors.get(t).map(|q| StepBelief { embodiment: &q[factor::E], weighting: &q[factor::W] }),
        })
    }

    fn csv(&self) -> String {
        let cells = |v: Option<&[f64]>, n: usize| match v {
            Some(v) => v.iter().map(|x| format!(",{x}")).collect::<String>(),
            None => ",".repeat(n),
        };
        let b = &self.bins;
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}{}{}",
            self.t,
            self.setting,
            self.gain,
            self.mapping,
            self.embodiment,
            b.pupil,
            b.gte,
            b.ghlt,
            b.lat,
            b.task,
            u8::from(self.success),
            self.true_type,
            u8::from(self.choice_step),
            cells(self.belief.as_ref().map(|q| q.embodiment), 3),
            cells(self.belief.as_ref().map(|q| q.weighting), 5),
        )
    }
}
