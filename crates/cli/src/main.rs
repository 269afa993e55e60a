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
use uee_app::config::ConfigSource;
use uee_app::simulate::SimulateJob;
use uee_app::slurm::SlurmJob;
use uee_embodiment::signals::RawSignals;
use uee_embodiment::CueWeighting;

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
        #[arg(long, value_parser = uee_app::slurm::parse_mem)]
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
    Simulate(SimulateArgs),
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
        /// Take the samples from Lab Streaming Layer streams and publish the decisions and
        /// markers on LSL outlets (liblsl: UEE_LIBLSL), until SIGINT or SIGTERM.
        #[arg(long)]
        lsl: bool,
        /// With --lsl: which streams, the clock, the outlets' names (TOML); default: gaze of
        /// type Gaze, hand of type MoCap and task of type Markers.
        #[arg(long, requires = "lsl")]
        lsl_config: Option<PathBuf>,
        /// With --lsl: record the session as XDF (every input stream, the decisions, the
        /// markers, the configuration), readable by pyxdf and `uee features`.
        #[arg(long, requires = "lsl")]
        xdf: Option<PathBuf>,
        /// Serve a live dashboard of the session (its URL, with its token, on stderr): at
        /// ADDR:PORT, by default on loopback at a free port. See docs/dashboard.md.
        #[arg(long, value_name = "ADDR:PORT", num_args = 0..=1, default_missing_value = "127.0.0.1:0")]
        dashboard: Option<String>,
    },
    /// Open a finished session (a log of `uee control --log`, or an XDF recording) in the
    /// dashboard's page, with a time slider; until Ctrl-C. See docs/dashboard.md.
    Dashboard {
        /// The session log, or XDF recording.
        file: PathBuf,
        /// Where to listen (default: loopback, a free port).
        #[arg(long, value_name = "ADDR:PORT")]
        addr: Option<String>,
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
        /// The CSV file to write; must not exist yet.
        #[arg(long, default_value = "pilot.csv")]
        out: PathBuf,
        /// Replace an existing --out file.
        #[arg(long)]
        overwrite: bool,
    },
    /// Turn raw recordings (gaze, hand, task events) into the per-second signals, their bins and
    /// data quality (CSV or JSON lines, read by `uee fit`). See docs/signals.md.
    Features {
        /// Recordings: each a file holding its streams, or a folder of its stream files.
        #[arg(required = true)]
        recordings: Vec<PathBuf>,
        /// The config with its [signals] table (display, layout, pipeline settings) and, for
        /// bins, its [calibration].
        #[arg(long)]
        config: PathBuf,
        /// The file to write (.csv or .jsonl); must not exist yet.
        #[arg(long, default_value = "features.csv")]
        out: PathBuf,
        /// Replace an existing --out file.
        #[arg(long)]
        overwrite: bool,
        /// Worker threads (default: one per core); the output does not depend on it.
        #[arg(long)]
        threads: Option<u16>,
        /// Also draw this minute (from 0) of the first recording: raw traces, fixations, blinks and
        /// the per-second signals, as OUT-STEM_minute_M.svg and .png beside --out.
        #[arg(long, value_name = "MINUTE")]
        figure: Option<usize>,
    },
    /// Re-run a `uee control` session log and check every decision is reproduced.
    Replay {
        /// The log written by `uee control --log`, or the XDF recording of `uee control --lsl --xdf`
        /// (its log stream, checked against the samples and decisions beside it).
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

/// An application-layer error as the binary reports it: its message (arguments spelled as
/// options) and its exit code; a broken pipe stays an I/O error (the reader's choice).
fn fail(e: uee_app::Error) -> anyhow::Error {
    match e {
        uee_app::Error::Output(io) => io.into(),
        other => Exit::new(other.exit_code(), other.cli_message()).into(),
    }
}

/// `uee simulate`'s arguments.
#[derive(clap::Args)]
struct SimulateArgs {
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
    /// Run the session from raw samples (the raw-signal operator through the signals
    /// pipeline) and write them into this folder as a recording with its config.toml.
    #[arg(long, value_name = "DIR")]
    raw: Option<PathBuf>,
    /// With --raw: the eye tracker's rate (Hz), default 250.
    #[arg(long, requires = "raw")]
    rate: Option<f64>,
    /// With --raw: the tracker's noise (degrees), default 0.03.
    #[arg(long, requires = "raw")]
    noise: Option<f64>,
    /// With --raw: blinks a minute, default 15.
    #[arg(long, requires = "raw")]
    blinks: Option<f64>,
    /// With --raw: dropouts a minute, default 6.
    #[arg(long, requires = "raw")]
    dropouts: Option<f64>,
    /// With --raw: the entropy's and look-ahead ratio's window (s), default 3.
    #[arg(long, requires = "raw")]
    window: Option<f64>,
    /// With --raw: replace the folder's recording files if they exist.
    #[arg(long, requires = "raw")]
    overwrite: bool,
}

impl SimulateArgs {
    /// The job, with the raw knobs given over their defaults when `--raw` is.
    fn job(&self) -> SimulateJob {
        let position = match (self.r#type, self.position) {
            (Some(w), _) => Some(CueWeighting::Type(usize::from(w))),
            (None, p) => p.map(CueWeighting::Continuous),
        };
        let d = RawSignals::default();
        let signals = self.raw.as_ref().map(|_| RawSignals {
            rate: self.rate.unwrap_or(d.rate),
            noise: self.noise.unwrap_or(d.noise),
            blinks: self.blinks.unwrap_or(d.blinks),
            dropouts: self.dropouts.unwrap_or(d.dropouts),
            window: self.window.unwrap_or(d.window),
        });
        let (condition, seed, operator, steps) =
            (self.condition.clone(), self.seed, self.operator, self.steps as usize);
        SimulateJob { condition, position, seed, operator, steps, signals }
    }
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
        Command::Slurm { file, tasks, out, partition, time, mem, cpus, submit } => {
            slurm::slurm(&SlurmJob { file, tasks: tasks as usize, out, partition, time, mem_mib: mem, cpus, submit })
        }
        Command::Merge { inputs, out } => experiments::merge(inputs, out),
        Command::Simulate(args) => simulate(&args.job(), args.format, args.raw.as_deref(), args.overwrite),
        Command::Control { config, log, overwrite, on_bad_input, lsl, lsl_config, xdf, dashboard } => {
            let lsl = lsl.then_some(lsl_config);
            live::control(live::ControlArgs { config, log, overwrite, on_bad_input, lsl, xdf, dashboard })
        }
        Command::Dashboard { file, addr } => live::dashboard(&file, addr.as_deref()),
        Command::Fit(args) => fit::fit(args),
        Command::Pilot { config, operators, steps, schedule, dwell, homogeneous, seed, out, overwrite } => {
            let schedule = match schedule {
                PilotScheduleArg::Uee => uee_study::fit::PilotSchedule::Uee,
                PilotScheduleArg::Balanced => uee_study::fit::PilotSchedule::Balanced,
                PilotScheduleArg::Random => uee_study::fit::PilotSchedule::Random,
            };
            let job = uee_app::fit::PilotJob {
                config: ConfigSource::file_or_default(config.as_deref()),
                operators: operators as usize,
                steps: steps as usize,
                schedule,
                dwell: dwell as usize,
                homogeneous,
                seed,
            };
            fit::pilot(&job, &out, overwrite)
        }
        Command::Features { recordings, config, out, overwrite, threads, figure } => {
            let job = uee_app::features::FeaturesJob {
                config: ConfigSource::File(config),
                recordings,
                threads,
                figure_minute: figure,
            };
            fit::features(&job, &out, overwrite)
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

fn simulate(job: &SimulateJob, format: Format, raw: Option<&std::path::Path>, overwrite: bool) -> Result<()> {
    let trace = match raw {
        Some(dir) => {
            let (trace, written) = uee_app::simulate::simulate_recording(job, dir, overwrite).map_err(fail)?;
            for path in written {
                eprintln!("wrote {}", path.display());
            }
            trace
        }
        None => uee_app::simulate::simulate(job).map_err(fail)?,
    };
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let widths = trace.belief_widths();
    if let Format::Csv = format {
        writeln!(out, "{}", trace.csv_header())?;
    }
    for t in 0..trace.len() {
        let row = trace.step(t).map_err(fail)?;
        match format {
            Format::Csv => writeln!(out, "{}", row.csv(widths))?,
            Format::Jsonl => writeln!(out, "{}", serde_json::to_string(&row)?)?,
        }
    }
    out.flush()?;
    let outcome = trace.record.outcome();
    eprintln!(
        "operator {} ({:?}), {}: E last 60 s {:.3}, session {:.3}, success {:.3}, {} changes",
        trace.draw.index,
        trace.draw.position,
        trace.condition,
        outcome.e_last60,
        outcome.e_all,
        outcome.success,
        outcome.switches
    );
    Ok(())
}
