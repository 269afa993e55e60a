//! The cluster path on a real SLURM cluster: a one-node cluster from Debian's packages (munged,
//! slurmctld, slurmd) in a network namespace of its own, `uee slurm --submit` of a sweep as a
//! job array of 4 shards and a merge job, and the merged results byte for byte equal to an
//! unsharded run, also after a lost and a damaged shard were rerun. `.ci/run` installs SLURM
//! (`tests/slurm/cluster.sh install`) and sets UEE_REQUIRE_SLURM=1; elsewhere the test is
//! skipped, saying why, when SLURM or `unshare` is not there.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{stderr, temp, uee};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(path)
}

fn missing_tools() -> Option<String> {
    for tool in ["munged", "slurmctld", "slurmd", "sbatch", "squeue", "unshare", "ip"] {
        let found =
            Command::new("sh").args(["-c", &format!("command -v {tool}")]).output().is_ok_and(|o| o.status.success());
        if !found {
            return Some(format!("{tool} is not installed (tests/slurm/cluster.sh install)"));
        }
    }
    let ns = Command::new("unshare").args(["-n", "true"]).output();
    if !ns.is_ok_and(|o| o.status.success()) {
        return Some(
            "`unshare -n` is not permitted here (the cluster must run in a network namespace of its own)".into(),
        );
    }
    None
}

#[test]
fn a_sweep_on_a_real_slurm_cluster_merges_to_the_unsharded_results() {
    if let Some(why) = missing_tools() {
        assert!(std::env::var_os("UEE_REQUIRE_SLURM").is_none(), "UEE_REQUIRE_SLURM is set but {why}");
        eprintln!("skipped: {why}");
        return;
    }
    let experiment = repo("tests/slurm/sweep.toml");
    let whole = temp("slurm-whole");
    let o = uee(&["run", experiment.to_str().unwrap(), "--out", whole.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));

    let work = temp("slurm-cluster");
    std::fs::create_dir_all(&work).unwrap();
    let o = Command::new("unshare")
        .args(["-n", repo("tests/slurm/sweep-on-cluster.sh").to_str().unwrap()])
        .args([env!("CARGO_BIN_EXE_uee"), experiment.to_str().unwrap(), work.to_str().unwrap(), "4"])
        .output()
        .unwrap();
    let log = format!("{}\n{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(o.status.success(), "{log}");
    assert!(log.contains("array job") && log.contains("merge job"), "{log}");

    for results in [work.join("first-results"), work.join("run/results")] {
        for f in ["per_operator.json", "results.json", "sweep.json"] {
            let (a, b) = (std::fs::read(whole.join(f)).unwrap(), std::fs::read(results.join(f)).unwrap());
            assert!(a == b, "{f} of {} differs from the unsharded run", results.display());
        }
    }
    let shards = std::fs::read_dir(work.join("run/shards")).unwrap().count();
    assert_eq!(shards, 4);
    // The daemons the test started are gone.
    let pids = std::fs::read_to_string(work.join("cluster/pids")).unwrap();
    assert_eq!(pids.lines().count(), 3, "{pids}");
    for pid in pids.lines() {
        assert!(!Path::new(&format!("/proc/{}", pid.trim())).exists(), "daemon {pid} still runs");
    }
    let _ = std::fs::remove_dir_all(&work);
}
