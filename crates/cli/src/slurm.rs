//! `uee slurm`: the application layer's SLURM job (`uee_app::slurm`), its result printed.

use anyhow::Result;
use uee_app::slurm::{self, SlurmJob};

use crate::fail;

pub fn slurm(job: &SlurmJob) -> Result<()> {
    let written = slurm::slurm(job).map_err(fail)?;
    for note in &written.notes {
        eprintln!("uee slurm: {note}");
    }
    println!(
        "[{}] {} scenarios, {} operator-steps in {} tasks of about {} MiB (given {} MiB each); wrote {} and {}",
        written.name,
        written.scenarios,
        written.operator_steps,
        written.tasks,
        written.task_mib,
        written.mem_mib,
        written.array.display(),
        written.merge.display()
    );
    match &written.submitted {
        None => println!("submit with: {}", written.submit_command()),
        Some((None, merge)) => println!("every shard is done; merge job {merge}"),
        Some((Some(array), merge)) => {
            let (missing, tasks) = (written.missing.len(), written.tasks);
            if missing < tasks {
                println!(
                    "{} of {tasks} shards are already done and verified; running the other {missing}",
                    tasks - missing
                );
            }
            println!(
                "array job {array} ({missing} tasks), merge job {merge}; results in {}",
                written.results.display()
            );
        }
    }
    Ok(())
}
