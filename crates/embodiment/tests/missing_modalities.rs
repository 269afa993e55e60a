//! Missing data is data (issue 36): a modality given as `null` (no valid data this second) is
//! left out of the belief update, as pymdp does when fed a uniform distributional observation for
//! it, and a complete line takes the one-hot path as before. pymdp's own numbers for such
//! sessions are checked in python/tests/test_live.py.

use uee_aif::Beliefs;
use uee_embodiment::{Line, LiveConfig, LiveController, UeeConfig};

fn line(text: &str) -> Line {
    Line::Bytes(text.as_bytes().to_vec())
}

#[test]
fn a_null_modality_carries_no_evidence_and_an_absent_one_is_refused() {
    let mut live = LiveController::new(LiveConfig::default()).unwrap();
    let first = live.handle(&line(r#"{"pupil": 2, "gte": 0, "ghlt": 1, "lat": 2, "task": 0}"#));
    assert!(first.rejected.is_none());
    // The same second, the pupil missing: accepted, its bin reported as null.
    let step = live.handle(&line(r#"{"pupil": null, "gte": 0, "ghlt": 1, "lat": 2, "task": 0}"#));
    assert!(step.rejected.is_none(), "{:?}", step.rejected);
    assert_eq!(step.outputs[0].bins, Some([None, Some(0), Some(1), Some(2), Some(0)]));
    // Absent is not null: refused, naming the field and how to say it has no data.
    let refused = live.handle(&line(r#"{"gte": 0, "ghlt": 1, "lat": 2, "task": 0}"#));
    let why = refused.rejected.unwrap().0;
    assert!(why.contains("missing field \"pupil\"") && why.contains("give null"), "{why}");
    assert_eq!(live.steps(), 2);
}

#[test]
fn the_update_on_a_partial_second_is_the_distributional_update_with_a_uniform_modality() {
    let config = UeeConfig::default();
    let design = config.build().unwrap();
    let agent = design.agent();
    let mut live = LiveController::new(LiveConfig::default()).unwrap();
    let step = live.handle(&line(r#"{"pupil": 1, "gte": null, "ghlt": 2, "lat": null, "task": 1}"#));
    assert!(step.rejected.is_none());
    let obs: Vec<Vec<f64>> = [Some(1), None, Some(2), None, Some(1)]
        .iter()
        .zip(&agent.model().modalities)
        .map(|(b, m)| match b {
            Some(b) => (0..m.num_outcomes).map(|o| if o == *b { 1.0 } else { 0.0 }).collect(),
            None => vec![1.0 / m.num_outcomes as f64; m.num_outcomes],
        })
        .collect();
    let q: Beliefs = agent.infer_states_distributional(&obs, &agent.initial_beliefs()).unwrap();
    let belief = step.outputs[0].belief.clone().unwrap();
    assert_eq!(belief["E"], q.factors[0]);
    assert_eq!(belief["W"], q.factors[1]);
    // A second with no data at all: the prior alone.
    let none = live.handle(&line(r#"{"pupil": null, "gte": null, "ghlt": null, "lat": null, "task": null}"#));
    assert!(none.rejected.is_none());
    assert_eq!(none.outputs[0].bins, Some([None; 5]));
}
