//! `uee control` and `uee replay`: the live controller over stdin/stdout with a session log.

use std::fs::File;
use std::io::{BufRead, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::{anyhow, bail, Context, Result};
use serde_json::{json, Value};
use uee_embodiment::{LiveConfig, LiveController};

use crate::usage;

/// What to do with a line that cannot be used.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OnBadInput {
    /// Keep the setting, do not update beliefs, log it, go on.
    Hold,
    /// Log it, write the summary and stop with exit code 1.
    Stop,
}

/// Reads a live configuration file (TOML); errors name the line and the key.
pub fn load_config(path: Option<&Path>) -> Result<LiveConfig> {
    let Some(path) = path else { return Ok(LiveConfig::default()) };
    let text = std::fs::read_to_string(path).map_err(|e| usage(format!("--config {}: {e}", path.display())))?;
    let config: LiveConfig = toml::from_str(&text).map_err(|e| usage(format!("--config {}: {e}", path.display())))?;
    config.check().map_err(|e| usage(format!("--config {}: {e}", path.display())))?;
    Ok(config)
}

/// The session log: JSON lines, flushed per line, and the counts for its closing summary.
struct SessionLog {
    out: Option<BufWriter<File>>,
    lines: usize,
    accepted: usize,
    rejected: usize,
    changes: usize,
    setting: usize,
    closed: bool,
}

impl SessionLog {
    fn record(&mut self, value: &Value) -> Result<()> {
        if let Some(out) = self.out.as_mut() {
            writeln!(out, "{value}")?;
            out.flush()?;
        }
        Ok(())
    }

    fn close(&mut self, ended: &str) -> Result<()> {
        if self.closed {
            return Ok(());
        }
        self.closed = true;
        let summary = json!({
            "kind": "summary",
            "ended": ended,
            "lines": self.lines,
            "accepted": self.accepted,
            "rejected": self.rejected,
            "changes": self.changes,
            "final_setting": self.setting,
        });
        self.record(&summary)?;
        eprintln!(
            "uee control: {ended}: {} lines, {} accepted, {} rejected, {} setting changes, final setting {}",
            self.lines, self.accepted, self.rejected, self.changes, self.setting
        );
        Ok(())
    }
}

pub fn control(config: Option<PathBuf>, log: Option<PathBuf>, on_bad_input: OnBadInput) -> Result<()> {
    let config = load_config(config.as_deref())?;
    let mut controller = LiveController::new(config.clone()).map_err(|e| usage(e.to_string()))?;
    let out = match &log {
        Some(path) => {
            Some(BufWriter::new(File::create(path).map_err(|e| usage(format!("--log {}: {e}", path.display())))?))
        }
        None => None,
    };
    let state = Arc::new(Mutex::new(SessionLog {
        out,
        lines: 0,
        accepted: 0,
        rejected: 0,
        changes: 0,
        setting: controller.setting(),
        closed: false,
    }));
    state.lock().expect("log lock").record(&json!({
        "kind": "header",
        "uee_version": env!("CARGO_PKG_VERSION"),
        "config": config,
    }))?;
    {
        let state = Arc::clone(&state);
        ctrlc::set_handler(move || {
            if let Ok(mut s) = state.lock() {
                let _ = s.close("interrupted");
            }
            std::process::exit(130);
        })
        .context("installing the Ctrl-C handler")?;
    }

    let stdin = std::io::stdin();
    let mut stdout = std::io::stdout().lock();
    for (k, line) in stdin.lock().lines().enumerate() {
        let n = k + 1;
        let line = line.with_context(|| format!("reading input line {n}"))?;
        if line.trim().is_empty() {
            continue;
        }
        let step = controller.handle_line(&line);
        let mut s = state.lock().expect("log lock");
        s.lines += 1;
        let (output, error) = (step.output, step.rejected.map(|bad| bad.0));
        if error.is_none() {
            s.accepted += 1;
            s.changes += usize::from(output.changed);
        } else {
            s.rejected += 1;
        }
        s.setting = output.setting;
        let out_value = serde_json::to_value(&output)?;
        s.record(&json!({"kind": "step", "line": n, "input": line, "accepted": error.is_none(), "output": out_value}))?;
        writeln!(stdout, "{out_value}")?;
        stdout.flush()?;
        if let Some(why) = error {
            eprintln!("uee control: input line {n}: {why}");
            if on_bad_input == OnBadInput::Stop {
                s.close(&format!("stopped on bad input at line {n}"))?;
                bail!("stopped on bad input at line {n}: {why}");
            }
        }
    }
    state.lock().expect("log lock").close("end of input")?;
    Ok(())
}

/// Re-runs a session log and checks every decision; the first difference is an error.
pub fn replay(path: &Path) -> Result<()> {
    let file = File::open(path).map_err(|e| usage(format!("{}: {e}", path.display())))?;
    let mut controller: Option<LiveController> = None;
    let mut replayed = 0usize;
    for (k, line) in std::io::BufReader::new(file).lines().enumerate() {
        let n = k + 1;
        let line = line.with_context(|| format!("{} line {n}", path.display()))?;
        let record: Value =
            serde_json::from_str(&line).map_err(|e| anyhow!("{} line {n}: not a log record: {e}", path.display()))?;
        match record["kind"].as_str() {
            Some("header") => {
                let config: LiveConfig = serde_json::from_value(record["config"].clone())
                    .map_err(|e| anyhow!("{} line {n}: bad config in the header: {e}", path.display()))?;
                controller =
                    Some(LiveController::new(config).map_err(|e| anyhow!("{} line {n}: {e}", path.display()))?);
            }
            Some("step") => {
                let c = controller
                    .as_mut()
                    .ok_or_else(|| anyhow!("{} line {n}: a step before the header", path.display()))?;
                let input = record["input"]
                    .as_str()
                    .ok_or_else(|| anyhow!("{} line {n}: step without input", path.display()))?;
                let output = c.handle_line(input).output;
                let got = serde_json::to_value(&output)?;
                if got != record["output"] {
                    bail!(
                        "{} line {n} (input line {}): the logged decision is not reproduced\n  logged:   {}\n  replayed: {got}",
                        path.display(),
                        record["line"],
                        record["output"]
                    );
                }
                replayed += 1;
            }
            Some("summary") => {}
            _ => bail!("{} line {n}: unknown record kind {}", path.display(), record["kind"]),
        }
    }
    if controller.is_none() {
        bail!("{}: no header record; is this a `uee control --log` file?", path.display());
    }
    println!("{}: {replayed} inputs replayed, every decision reproduced", path.display());
    Ok(())
}
