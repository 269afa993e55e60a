//! What the pymdp parity tests share: reading a case and building its model, comparing values.

use serde_json::Value;
use uee_aif::{Model, ModelBuilder};

use crate::golden::floats;

pub fn ints(v: &Value) -> Vec<usize> {
    v.as_array().unwrap().iter().map(|x| x.as_u64().unwrap() as usize).collect()
}

pub fn lists(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(floats).collect()
}

pub fn close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (k, (a, b)) in got.iter().zip(want).enumerate() {
        assert!((a - b).abs() <= tol, "{what}[{k}]: {a} against pymdp's {b}");
    }
}

pub fn close_all(what: &str, got: &[Vec<f64>], want: &[Vec<f64>], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: count");
    for (k, (a, b)) in got.iter().zip(want).enumerate() {
        close(&format!("{what}[{k}]"), a, b, tol);
    }
}

/// The case's model: factors `f0..`, modalities `m0..`, A, B (over their factor lists), C, D.
pub fn model(case: &Value) -> Model {
    let num_states = ints(&case["num_states"]);
    let num_controls = ints(&case["num_controls"]);
    let names: Vec<String> = (0..num_states.len()).map(|f| format!("f{f}")).collect();
    let mut b = ModelBuilder::new();
    for f in 0..num_states.len() {
        b = b.factor(&names[f], num_states[f], num_controls[f]);
    }
    for (m, a) in lists(&case["A"]).into_iter().enumerate() {
        let deps: Vec<&str> = ints(&case["A_factor_list"][m]).iter().map(|&f| names[f].as_str()).collect();
        let outcomes = ints(&case["num_obs"])[m];
        let steps = ints(&case["C_steps"])[m];
        b = b.likelihood(&format!("m{m}"), outcomes, &deps, a);
        b = match steps {
            1 => b.preference(&format!("m{m}"), floats(&case["C"][m])),
            _ => b.preference_over_time(&format!("m{m}"), steps, floats(&case["C"][m])),
        };
    }
    for (f, t) in lists(&case["B"]).into_iter().enumerate() {
        let deps: Vec<&str> = ints(&case["B_factor_list"][f]).iter().map(|&g| names[g].as_str()).collect();
        b = b.transition(&names[f], &deps, t);
    }
    for (f, d) in lists(&case["D"]).into_iter().enumerate() {
        b = b.initial(&names[f], d);
    }
    b.build().unwrap_or_else(|e| panic!("{}: {e}", case["name"]))
}
