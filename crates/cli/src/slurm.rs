//! `uee slurm`: an experiment as a SLURM job array of shards and a merge job that runs once every
//! shard has succeeded (`--dependency=afterok`), written as sbatch scripts and, with `--submit`,
//! submitted. Shards that already exist and verify (same experiment, same version, checksum) are
//! not run again, so submitting again after a failed or interrupted task reruns only what is
//! missing; a half-written shard never exists (shards are written as a whole, see `OutputDir`).

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{anyhow, Context, Result};
use uee_study::experiment::Experiment;
use uee_study::shards;
use uee_study::work::Work;

use crate::experiments::load_file;
use crate::usage;

pub struct SlurmArgs {
    pub file: PathBuf,
    pub tasks: usize,
    pub out: PathBuf,
    pub partition: Option<String>,
    pub time: Option<String>,
    /// Memory per task in MiB.
    pub mem_mib: Option<u64>,
    pub cpus: u16,
    pub submit: bool,
}

/// Memory a task is given when `--mem` is not: twice the estimate, plus room for the program.
fn default_mem_mib(per_task_bytes: u128) -> u64 {
    (((per_task_bytes * 2) >> 20) as u64 + 256).max(512)
}

/// Parses `--mem` as SLURM writes it: a number of MiB, or with a K, M, G or T suffix.
pub fn parse_mem(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (digits, unit) = match t.char_indices().find(|(_, c)| !c.is_ascii_digit()) {
        Some((k, _)) => (&t[..k], t[k..].to_ascii_uppercase()),
        None => (t, String::new()),
    };
    let n: u64 = digits.parse().map_err(|_| format!("{s:?}: expected e.g. 4000, 500M or 4G"))?;
    let mib = match unit.as_str() {
        "" | "M" | "MB" => n,
        "K" | "KB" => n.div_ceil(1024),
        "G" | "GB" => n * 1024,
        "T" | "TB" => n * 1024 * 1024,
        _ => return Err(format!("{s:?}: the unit must be K, M, G or T")),
    };
    if mib == 0 {
        return Err(format!("{s:?}: must be more than 0"));
    }
    Ok(mib)
}

/// A value for an `#SBATCH` line: no newlines or shell-breaking characters.
fn sbatch_value(name: &str, v: &str) -> Result<String> {
    if v.is_empty() || !v.chars().all(|c| c.is_ascii_alphanumeric() || "-_:.,[]".contains(c)) {
        return Err(usage(format!("--{name} {v:?}: letters, digits and - _ : . , [ ] only")));
    }
    Ok(v.to_string())
}

/// Single-quoted for the shell.
fn quoted(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

/// The shards already there and whole: same experiment source, this version, checksum.
fn done_shards(shard_dir: &Path, source: &str, n: usize) -> Vec<bool> {
    (0..n)
        .map(|k| {
            let path = shard_dir.join(format!("shard-{k}-of-{n}.json"));
            let Ok(text) = std::fs::read_to_string(&path) else { return false };
            shards::read_shard(&text, &path.display().to_string()).is_ok_and(|s| {
                s.header.experiment_source == source
                    && s.header.uee_version == env!("CARGO_PKG_VERSION")
                    && s.header.shard == (k, n)
            })
        })
        .collect()
}

/// `0-3,5,7-9` for SLURM's `--array`.
fn array_spec(ks: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut k = 0;
    while k < ks.len() {
        let start = ks[k];
        while k + 1 < ks.len() && ks[k + 1] == ks[k] + 1 {
            k += 1;
        }
        parts.push(if ks[k] == start { start.to_string() } else { format!("{start}-{}", ks[k]) });
        k += 1;
    }
    parts.join(",")
}

fn sbatch(script: &Path, extra: &[String]) -> Result<String> {
    let out = Command::new("sbatch").arg("--parsable").args(extra).arg(script).output().map_err(|e| {
        anyhow!("running sbatch: {e} (is this a SLURM login node? without --submit, uee slurm only writes the scripts)")
    })?;
    if !out.status.success() {
        return Err(anyhow!("sbatch {}: {}", script.display(), String::from_utf8_lossy(&out.stderr).trim()));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(anyhow!("sbatch {}: unexpected answer {text:?}", script.display()));
    }
    Ok(id)
}

pub fn slurm(args: SlurmArgs) -> Result<()> {
    let (exp, source) = load_file(&args.file)?;
    if args.tasks == 0 {
        return Err(usage("--tasks must be at least 1"));
    }
    let (tasks, mem, task) = task_count_and_memory(&args, &exp)?;
    let common = sbatch_common(&args, mem)?;
    std::fs::create_dir_all(&args.out).map_err(|e| usage(format!("--out {}: {e}", args.out.display())))?;
    let out = args.out.canonicalize().with_context(|| format!("--out {}", args.out.display()))?;
    let job = Job { dir: out.join("slurm"), shards: out.join("shards"), results: out.join("results") };
    for d in [&job.dir, &job.logs(), &job.shards] {
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    // The tasks run a copy, so that editing the file later cannot mix two experiments.
    let experiment = job.experiment();
    std::fs::write(&experiment, &source).with_context(|| format!("writing {}", experiment.display()))?;
    let (array_path, merge_path) = job.write_scripts(&common, args.cpus, &exp.name, tasks)?;
    println!(
        "[{}] {} scenarios, {} operator-steps in {tasks} tasks of about {} MiB (given {mem} MiB each); wrote {} and {}",
        exp.name,
        exp.scenarios.len(),
        Work::of(&exp, None).operator_steps,
        (task.memory_bytes >> 20).max(1),
        array_path.display(),
        merge_path.display()
    );
    let done = done_shards(&job.shards, &source, tasks);
    let missing: Vec<usize> = (0..tasks).filter(|&k| !done[k]).collect();
    if !args.submit {
        println!(
            "submit with: JOB=$(sbatch --parsable --array={} {}) && sbatch --dependency=afterok:$JOB {}",
            array_spec(&missing),
            array_path.display(),
            merge_path.display()
        );
        return Ok(());
    }
    if missing.is_empty() {
        let id = sbatch(&merge_path, &[])?;
        println!("every shard is done; merge job {id}");
        return Ok(());
    }
    if missing.len() < tasks {
        println!(
            "{} of {tasks} shards are already done and verified; running the other {}",
            tasks - missing.len(),
            missing.len()
        );
    }
    let array_id = sbatch(&array_path, &[format!("--array={}", array_spec(&missing))])?;
    let merge_id = sbatch(&merge_path, &[format!("--dependency=afterok:{array_id}")])?;
    println!(
        "array job {array_id} ({} tasks), merge job {merge_id}; results in {}",
        missing.len(),
        job.results.display()
    );
    Ok(())
}

/// As many tasks as asked, or more where one task's results would not fit its memory; the memory
/// each is given (MiB); and one task's work.
fn task_count_and_memory(args: &SlurmArgs, exp: &Experiment) -> Result<(usize, u64, Work)> {
    let mut tasks = args.tasks;
    let per_task = |n: usize| Work::of(exp, Some((0, n))).memory_bytes;
    if let Some(mem) = args.mem_mib {
        let budget = u128::from(mem.saturating_sub(256)) << 20;
        while per_task(tasks) * 2 > budget && tasks < 1 << 20 {
            tasks *= 2;
        }
        if tasks != args.tasks {
            eprintln!("uee slurm: {} tasks would need more than --mem {mem}M each; using {tasks} tasks", args.tasks);
        }
    }
    let task = Work::of(exp, Some((0, tasks)));
    let mem = args.mem_mib.unwrap_or_else(|| default_mem_mib(task.memory_bytes));
    if let Some(why) = task.over_bounds() {
        return Err(usage(format!("{}: one of {tasks} tasks: {why}; use more --tasks", args.file.display())));
    }
    Ok((tasks, mem, task))
}

/// The `#SBATCH` lines of both scripts: memory, and the partition and time limit if given.
fn sbatch_common(args: &SlurmArgs, mem: u64) -> Result<String> {
    let mut common = format!("#SBATCH --mem={mem}M\n");
    if let Some(p) = &args.partition {
        common += &format!("#SBATCH --partition={}\n", sbatch_value("partition", p)?);
    }
    if let Some(t) = &args.time {
        common += &format!("#SBATCH --time={}\n", sbatch_value("time", t)?);
    }
    Ok(common)
}

/// Where a job's files go: the scripts (with the logs and the copy of the experiment file the
/// tasks run), the shards, the merged results.
struct Job {
    dir: PathBuf,
    shards: PathBuf,
    results: PathBuf,
}

impl Job {
    fn logs(&self) -> PathBuf {
        self.dir.join("logs")
    }

    fn experiment(&self) -> PathBuf {
        self.dir.join("experiment.toml")
    }

    /// Writes `array.sh` (one shard per array task) and `merge.sh`; returns their paths.
    /// `common`: the `#SBATCH` lines both scripts share.
    fn write_scripts(&self, common: &str, cpus: u16, name: &str, tasks: usize) -> Result<(PathBuf, PathBuf)> {
        let uee = std::env::current_exe().context("locating the uee binary")?;
        let name = sbatch_value(
            "name",
            &name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '-' }).collect::<String>(),
        )
        .unwrap_or_else(|_| "experiment".into());
        let logs = self.logs();
        let array = format!(
            "#!/bin/bash\n#SBATCH --job-name=uee-{name}\n#SBATCH --cpus-per-task={cpus}\n{common}#SBATCH --output={logs}/shard-%a-of-{tasks}.out\n\
             # One shard per array task: operators K, K+{tasks}, K+2*{tasks}, ... of every scenario.\n\
             set -euo pipefail\n\
             exec {uee} run {experiment} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" --shard \"$SLURM_ARRAY_TASK_ID/{tasks}\" --out {shards}\n",
            logs = logs.display(),
            uee = quoted(&uee),
            experiment = quoted(&self.experiment()),
            shards = quoted(&self.shards),
        );
        let merge = format!(
            "#!/bin/bash\n#SBATCH --job-name=uee-{name}-merge\n{common}#SBATCH --output={logs}/merge.out\n\
             # Runs once every shard task has succeeded (submitted with --dependency=afterok).\n\
             set -euo pipefail\n\
             exec {uee} merge {shards} --out {results}\n",
            logs = logs.display(),
            uee = quoted(&uee),
            shards = quoted(&self.shards),
            results = quoted(&self.results),
        );
        let (array_path, merge_path) = (self.dir.join("array.sh"), self.dir.join("merge.sh"));
        std::fs::write(&array_path, array).with_context(|| format!("writing {}", array_path.display()))?;
        std::fs::write(&merge_path, merge).with_context(|| format!("writing {}", merge_path.display()))?;
        Ok((array_path, merge_path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_and_memory_are_written_as_slurm_reads_them() {
        assert_eq!(array_spec(&[0, 1, 2, 3, 5, 7, 8, 9]), "0-3,5,7-9");
        assert_eq!(array_spec(&[4]), "4");
        assert_eq!(parse_mem("4G"), Ok(4096));
        assert_eq!(parse_mem("500m"), Ok(500));
        assert_eq!(parse_mem("2048"), Ok(2048));
        assert!(parse_mem("lots").is_err() && parse_mem("0").is_err() && parse_mem("3X").is_err());
        assert!(sbatch_value("time", "1-00:00:00").is_ok());
        assert!(sbatch_value("partition", "a\n#SBATCH --x").is_err());
    }
}
