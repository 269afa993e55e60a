//! Whatever arrives on the wire, the live controller keeps the feedback floor and the dwell, and a
//! rejected line changes nothing.

use proptest::prelude::*;
use uee_embodiment::{LiveConfig, LiveController, UeeConfig, FEEDBACK_FLOOR};

/// A line: a valid observation, or one of many kinds of garbage.
fn line() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (0u8..3, 0u8..3, 0u8..3, 0u8..3, 0u8..2).prop_map(|(p, g, h, l, t)| format!(
            "{{\"pupil\": {p}, \"gte\": {g}, \"ghlt\": {h}, \"lat\": {l}, \"task\": {t}}}"
        )),
        1 => (0u8..10, -5i32..5).prop_map(|(p, t)| format!("{{\"pupil\": {p}, \"gte\": 1, \"ghlt\": 1, \"lat\": 1, \"task\": {t}}}")),
        1 => "[ -~]{0,40}",
        1 => Just("{\"pupil\": 1.5, \"gte\": 1, \"ghlt\": 1, \"lat\": 1, \"task\": 0}".to_string()),
        1 => Just("{\"pupil_diameter\": 3.0}".to_string()),
        1 => Just("null".to_string()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn floor_and_dwell_hold_for_any_input(lines in prop::collection::vec(line(), 1..80), dwell in 1usize..7) {
        let config = LiveConfig { controller: UeeConfig { dwell, ..UeeConfig::default() }, calibration: None };
        let mut live = LiveController::new(config).unwrap();
        let mut accepted = 0usize;
        let mut setting = live.setting();
        for l in &lines {
            let (steps_before, belief_before) = (live.steps(), live.belief());
            let step = live.handle_line(l);
            prop_assert!(FEEDBACK_FLOOR.contains(&step.output.setting), "setting {} below the floor", step.output.setting);
            match &step.rejected {
                Some(_) => {
                    prop_assert_eq!(step.output.setting, setting);
                    prop_assert!(!step.output.changed && !step.output.choice_step);
                    prop_assert_eq!(live.steps(), steps_before);
                    prop_assert_eq!(&step.output.belief, &belief_before);
                    prop_assert_eq!(live.belief(), belief_before);
                }
                None => {
                    let choice = accepted % dwell == dwell - 1;
                    prop_assert_eq!(step.output.choice_step, choice);
                    if step.output.setting != setting {
                        prop_assert!(choice, "the setting changed off a dwell boundary");
                    }
                    accepted += 1;
                }
            }
            setting = step.output.setting;
        }
        prop_assert_eq!(live.steps(), accepted);
    }
}
