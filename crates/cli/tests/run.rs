//! `uee run`, `--shard` and `uee merge`: experiment files give the numbers of `uee reproduce`,
//! and shards merge into results identical to an unsharded run.

use std::path::Path;
use std::process::Output;

mod common;
use common::{temp, uee};

fn experiment(name: &str) -> String {
    format!("{}/../../experiments/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn same(a: &Path, b: &Path, file: &str) {
    let (x, y) = (std::fs::read(a.join(file)).unwrap(), std::fs::read(b.join(file)).unwrap());
    assert!(!x.is_empty());
    assert!(x == y, "{file} differs between {} and {}", a.display(), b.display());
}

#[test]
fn run_gives_the_numbers_of_reproduce() {
    let (a, b) = (temp("reproduce"), temp("run"));
    ok(&uee(&["reproduce", "--only", "ablation,epistemic", "--out", a.to_str().unwrap()]));
    ok(&uee(&["run", &experiment("ablation"), "--out", b.to_str().unwrap()]));
    ok(&uee(&["run", &experiment("epistemic"), "--out", b.to_str().unwrap()]));
    same(&a, &b, "ablation.json");
    same(&a, &b, "epistemic.json");
}

#[test]
fn shards_merge_into_the_unsharded_results() {
    let (whole, shards, merged) = (temp("whole"), temp("shards"), temp("merged"));
    ok(&uee(&["run", &experiment("main"), "--out", whole.to_str().unwrap()]));
    for k in 0..3 {
        ok(&uee(&["run", &experiment("main"), "--shard", &format!("{k}/3"), "--out", shards.to_str().unwrap()]));
    }
    ok(&uee(&["merge", shards.to_str().unwrap(), "--out", merged.to_str().unwrap()]));
    for f in ["per_operator.json", "summary.json", "trajectories.json"] {
        same(&whole, &merged, f);
    }
    // A missing shard is named, not merged.
    std::fs::remove_file(shards.join("shard-1-of-3.json")).unwrap();
    let o = uee(&["merge", shards.to_str().unwrap(), "--out", merged.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("operator 1 is in no shard"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn bad_files_and_shards_are_usage_errors() {
    let dir = temp("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("x.toml");
    std::fs::write(&file, "[experiment]\nname = \"x\"\n\n[defaults]\nseed = 1\noperators = -3\nconditions = []\n\n[[scenario]]\nlabel = \"a\"\n").unwrap();
    let o = uee(&["run", file.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("x.toml:6") && e.contains("operators"), "{e}");
    for bad in ["3/3", "1", "a/2", "0/0"] {
        let o = uee(&["run", &experiment("main"), "--shard", bad]);
        assert_eq!(o.status.code(), Some(2), "--shard {bad}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("--shard"));
    }
}
