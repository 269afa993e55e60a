//! Reading the golden JSON in tests (shared by the crates' test suites via `#[path]`).

use serde_json::Value;

/// Parses golden JSON text (include it with `include_str!`).
pub fn load(text: &str) -> Value {
    serde_json::from_str(text).expect("golden JSON parses")
}

fn flat(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Array(items) => items.iter().for_each(|x| flat(x, out)),
        x => out.push(x.as_f64().expect("a number")),
    }
}

/// Every number of a nested array, in C order.
pub fn floats(v: &Value) -> Vec<f64> {
    let mut out = Vec::new();
    flat(v, &mut out);
    out
}
