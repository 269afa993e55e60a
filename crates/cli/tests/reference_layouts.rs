//! Every results file `uee reproduce` writes against the reference's own (`tests/golden/reference/`):
//! `summary.json` with exactly the reference's keys, list lengths and kinds of value; ablation,
//! robustness, generalization and epistemic with at least the reference's keys, the same list
//! lengths and a number wherever the reference has one (null only where JSON cannot say the
//! reference's value: an infinite share of a zero Oracle gain, a NaN).

use serde_json::Value;
use std::path::Path;
use std::process::Command;

/// The reference's layout of a value: each number the word "number", a list of numbers "list of
/// N numbers" (the layout files' own convention).
fn layout(v: &Value) -> Value {
    match v {
        Value::Number(_) => Value::from("number"),
        Value::Array(a) if !a.is_empty() && a.iter().all(Value::is_number) => {
            Value::from(format!("list of {} numbers", a.len()))
        }
        Value::Array(a) => Value::Array(a.iter().map(layout).collect()),
        Value::Object(o) => Value::Object(o.iter().map(|(k, v)| (k.clone(), layout(v))).collect()),
        other => other.clone(),
    }
}

/// Where `ours` lacks something of the reference's layout `theirs`: missing keys, other list
/// lengths, other kinds of value. `exact` also refuses keys the reference does not have.
fn differences(ours: &Value, theirs: &Value, at: &str, exact: bool, out: &mut Vec<String>) {
    match (ours, theirs) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, v) in b {
                match a.get(k) {
                    Some(mine) => differences(mine, v, &format!("{at}.{k}"), exact, out),
                    None => out.push(format!("{at}: no key {k:?}")),
                }
            }
            if exact {
                let keys = |o: &serde_json::Map<String, Value>| o.keys().cloned().collect::<Vec<_>>();
                if keys(a) != keys(b) {
                    out.push(format!("{at}: keys {:?}, the reference's {:?}", keys(a), keys(b)));
                }
            }
        }
        (Value::Array(a), Value::Array(b)) if a.len() == b.len() => {
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                differences(x, y, &format!("{at}[{i}]"), exact, out);
            }
        }
        (Value::Null, Value::String(s)) if s == "number" && at.ends_with("share_of_oracle_gain") => {}
        (a, b) if a == b => {}
        (a, b) => out.push(format!("{at}: {a}, the reference's {b}")),
    }
}

fn read(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text.replace("NaN", "null")).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn every_results_file_has_the_references_layout() {
    let golden = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/golden/reference");
    let out = std::env::temp_dir().join(format!("uee-layouts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = Command::new(env!("CARGO_BIN_EXE_uee"))
        .args(["reproduce", "--only", "main,ablation,robustness,generalization,epistemic", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let mut found = Vec::new();
    // summary.json: the reference's file itself, laid out, with exactly its keys.
    differences(
        &layout(&read(&out.join("summary.json"))),
        &layout(&read(&golden.join("summary.json"))),
        "summary.json",
        true,
        &mut found,
    );
    for name in ["ablation", "robustness", "generalization", "epistemic"] {
        let ours = layout(&read(&out.join(format!("{name}.json"))));
        differences(
            &ours,
            &read(&golden.join(format!("{name}.layout.json"))),
            &format!("{name}.json"),
            false,
            &mut found,
        );
    }
    let _ = std::fs::remove_dir_all(&out);
    assert!(found.is_empty(), "{} differences from the reference's layouts:\n{}", found.len(), found.join("\n"));
}
