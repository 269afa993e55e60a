//! Whatever arrives on the wire, the live controller keeps the feedback floor and the dwell, its
//! clock never goes backwards, and a rejected line changes nothing. Tens of thousands of
//! generated lines: valid observations, near misses, JSON of every shape, and raw bytes.

use proptest::prelude::*;
use uee_embodiment::{Line, LiveConfig, LiveController, Setting, UeeConfig, MAX_LINE_BYTES};

const KEYS: [&str; 13] = [
    "pupil",
    "gte",
    "ghlt",
    "lat",
    "task",
    "t",
    "pupil_diameter",
    "gaze_entropy",
    "gaze_hand_lead",
    "look_ahead_ratio",
    "task_success",
    "mood",
    "",
];

fn json_value() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => (0u8..4).prop_map(|v| v.to_string()),
        1 => (-3i64..10).prop_map(|v| v.to_string()),
        1 => any::<f64>().prop_map(|v| if v.is_finite() { format!("{v:?}") } else { "1e999".into() }),
        1 => Just("null".to_string()),
        1 => Just("true".to_string()),
        1 => Just("\"1\"".to_string()),
        1 => Just("[1, 2]".to_string()),
        1 => Just("{\"a\": 1}".to_string()),
        1 => Just("18446744073709551616".to_string()),
    ]
}

/// One line, as bytes, with the `t` it carries (if it is a timed valid-looking line).
fn line() -> impl Strategy<Value = Vec<u8>> {
    let bins = (0u8..3, 0u8..3, 0u8..3, 0u8..3, 0u8..2);
    prop_oneof![
        // Valid bins, without t.
        6 => bins.clone().prop_map(|(p, g, h, l, t)| format!(
            "{{\"pupil\": {p}, \"gte\": {g}, \"ghlt\": {h}, \"lat\": {l}, \"task\": {t}}}"
        ).into_bytes()),
        // Valid bins with a t that usually advances (by a millisecond to a few seconds).
        6 => (bins, 0.0f64..3.0).prop_map(|((p, g, h, l, t), dt)| format!(
            "{{\"t\": {dt}, \"pupil\": {p}, \"gte\": {g}, \"ghlt\": {h}, \"lat\": {l}, \"task\": {t}}}"
        ).into_bytes()),
        // Objects of random keys and values, duplicates included.
        3 => prop::collection::vec((prop::sample::select(&KEYS[..]), json_value()), 0..8).prop_map(|kv| {
            let body: Vec<String> = kv.iter().map(|(k, v)| format!("\"{k}\": {v}")).collect();
            format!("{{{}}}", body.join(", ")).into_bytes()
        }),
        // Arbitrary bytes, invalid UTF-8 included.
        2 => prop::collection::vec(any::<u8>(), 0..60),
        1 => "[ -~]{0,40}".prop_map(String::into_bytes),
        1 => Just(b"null".to_vec()),
    ]
}

/// Lines with `t` are made relative to the running clock, so that most advance.
fn timed(bytes: Vec<u8>, clock: &mut f64) -> Vec<u8> {
    let text = String::from_utf8_lossy(&bytes).into_owned();
    match text.strip_prefix("{\"t\": ").and_then(|r| r.split_once(',')) {
        Some((dt, rest)) if bytes.is_ascii() => {
            let dt: f64 = dt.parse().unwrap_or(1.0);
            *clock += dt - 0.2;
            format!("{{\"t\": {clock:?},{rest}").into_bytes()
        }
        _ => bytes,
    }
}

proptest! {
    // 2,000 sessions of up to 120 lines: about 120,000 lines, in about a second.
    #![proptest_config(ProptestConfig::with_cases(2_000))]

    #[test]
    fn floor_dwell_and_clock_hold_for_any_input(raw in prop::collection::vec(line(), 1..120), dwell in 1usize..7) {
        let config = LiveConfig { controller: UeeConfig { dwell, ..UeeConfig::default() }, calibration: None, signals: None };
        let mut live = LiveController::new(config).unwrap();
        let mut clock = 0.0;
        let mut accepted = 0usize;
        let mut setting = live.setting().index();
        let mut last_t = f64::NEG_INFINITY;
        let mut timed_session: Option<bool> = None;
        let mut last_change_t: Option<f64> = None;
        let mut first_t: Option<f64> = None;
        for bytes in raw {
            let line = Line::Bytes(timed(bytes, &mut clock));
            let (steps_before, belief_before) = (live.steps(), live.belief());
            let step = live.handle(&line);
            let out = &step.outputs[0];
            prop_assert!(Setting::from_index(out.setting).is_some_and(Setting::admitted_by_floor), "setting {} below the floor", out.setting);
            prop_assert!(out.t >= last_t || last_t == f64::NEG_INFINITY, "the clock went back: {} after {}", out.t, last_t);
            prop_assert!(out.t.is_finite());
            last_t = last_t.max(out.t);
            match &step.rejected {
                Some(_) => {
                    prop_assert_eq!(out.setting, setting);
                    prop_assert!(!out.changed && !out.choice_step);
                    prop_assert_eq!(live.steps(), steps_before);
                    prop_assert_eq!(&out.belief, &belief_before);
                    prop_assert_eq!(live.belief(), belief_before);
                }
                None => {
                    let has_t = String::from_utf8_lossy(match &line { Line::Bytes(b) => b, _ => unreachable!() }).contains("\"t\"");
                    let is_timed = *timed_session.get_or_insert(has_t);
                    if is_timed {
                        let first = *first_t.get_or_insert(out.t);
                        if out.choice_step {
                            // The first choice once dwell - 1 seconds have passed, then every dwell seconds.
                            let since = last_change_t.map_or(out.t - first + 1.0, |c| out.t - c);
                            // (Up to the rounding of t itself: a few units in its last place.)
                            let slack = 1e-6 + out.t * 1e-14;
                            prop_assert!(since >= dwell as f64 - slack, "a choice {since} s after the last");
                            last_change_t = Some(out.t);
                        }
                    } else {
                        prop_assert_eq!(out.choice_step, accepted % dwell == dwell - 1);
                    }
                    if out.setting != setting {
                        prop_assert!(out.choice_step, "the setting changed off a choice step");
                    }
                    accepted += 1;
                }
            }
            setting = out.setting;
        }
        prop_assert_eq!(live.steps(), accepted);
    }
}

#[test]
fn an_over_long_line_changes_nothing() {
    let mut live = LiveController::new(LiveConfig::default()).unwrap();
    let step = live.handle(&Line::TooLong { bytes: MAX_LINE_BYTES + 1 });
    assert!(step.rejected.unwrap().0.contains("at most"));
    assert_eq!(live.steps(), 0);
}

/// A value for a controller key: numbers of every size, wrong types, arrays and tables.
fn toml_value() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => (0u8..10).prop_map(|v| v.to_string()),
        1 => any::<f64>().prop_map(|v| if v.is_finite() { format!("{v:e}") } else { "inf".into() }),
        1 => Just("-1".to_string()),
        1 => Just("1e-320".to_string()),
        1 => Just("nan".to_string()),
        1 => Just("true".to_string()),
        1 => Just("\"balanced\"".to_string()),
        1 => Just("[0.5, 0.35, 0.15]".to_string()),
        1 => Just("[1e308, 1e308, 1e308, 1e308, 1e308]".to_string()),
        1 => Just("[]".to_string()),
        1 => Just("{ up = 2, down = 0.2, low_gain_penalty = 0.1, lapse = 0.03 }".to_string()),
        1 => Just("{ low = 1, high = 1 }".to_string()),
        1 => Just("{ low = 0, high = 1, thresholds = [0.9, 0.1] }".to_string()),
        1 => Just("{ A = { lr = 1e300, modalities = [\"pupil\", \"pupil\"] } }".to_string()),
    ]
}

const CONTROLLER_KEYS: [&str; 22] = [
    "dwell",
    "horizon",
    "gamma",
    "feedback_floor",
    "start_setting",
    "types",
    "start_prior",
    "calibration_prior",
    "embodiment_prior",
    "drift",
    "learning",
    "preferences",
    "model",
    "admissible",
    "policy",
    "mood",
    "preferences.task",
    "model.rates",
    "model.signals",
    "model.match_fn",
    "rates",
    "signals",
];
const CALIBRATION_KEYS: [&str; 5] = ["pupil_diameter", "gaze_entropy", "gaze_hand_lead", "look_ahead_ratio", "task"];

proptest! {
    // 4,000 configuration files: [controller] and [calibration] keys with values of every kind.
    #![proptest_config(ProptestConfig::with_cases(4_000))]

    #[test]
    fn any_config_builds_a_controller_that_keeps_the_floor_or_is_refused(
        controller in prop::collection::vec((prop::sample::select(CONTROLLER_KEYS.to_vec()), toml_value()), 0..6),
        calibration in prop::collection::vec((prop::sample::select(CALIBRATION_KEYS.to_vec()), toml_value()), 0..5),
    ) {
        let mut text = "[controller]\n".to_string();
        for (k, v) in &controller {
            text += &format!("{k} = {v}\n");
        }
        if !calibration.is_empty() {
            text += "\n[calibration]\n";
            for (k, v) in &calibration {
                text += &format!("{k} = {v}\n");
            }
        }
        let Ok(config) = toml::from_str::<LiveConfig>(&text) else { return Ok(()) };
        let floor = config.controller.feedback_floor;
        let Ok(mut live) = LiveController::new(config) else { return Ok(()) };
        for k in 0..12 {
            let step = live.handle(&Line::Bytes(format!("{{\"pupil\": {}, \"gte\": 1, \"ghlt\": 2, \"lat\": 0, \"task\": {}}}", k % 3, k % 2).into_bytes()));
            let s = Setting::from_index(step.outputs[0].setting);
            prop_assert!(s.is_some());
            if floor {
                prop_assert!(s.is_some_and(Setting::admitted_by_floor), "{text}: setting {}", step.outputs[0].setting);
            }
        }
    }
}

/// A record that cannot be written (here: the log's file opened read-only, as a full disk or a
/// lost mount would refuse it) hands out no decision, and the session takes no step after it; it
/// can still be closed.
#[test]
fn after_a_failed_log_write_the_session_takes_no_more_steps() {
    use uee_embodiment::{Ending, LiveSession, LogError};
    let dir = std::env::temp_dir().join(format!("uee-failed-log-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("log.jsonl");
    std::fs::write(&path, "").unwrap();
    let read_only = std::fs::File::open(&path).unwrap();
    let live = LiveController::new(LiveConfig::default()).unwrap();
    // The header cannot be written either: a session on such a log does not start.
    assert!(matches!(LiveSession::new(live.clone(), Some((read_only, &path))), Err(LogError::Write { .. })));
    // Writable for the header, then made read-only underneath the session.
    use std::os::fd::AsRawFd;
    let file = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
    let fd = file.as_raw_fd();
    let mut session = LiveSession::new(live, Some((file, &path))).unwrap();
    let line = |t: usize| {
        Line::Bytes(format!(r#"{{"t": {t}, "pupil": 1, "gte": 1, "ghlt": 1, "lat": 1, "task": 1}}"#).into_bytes())
    };
    assert_eq!(session.step(1, &line(0)).unwrap().outputs.len(), 1);
    // The session's file now writes to /dev/full (no space left on the device).
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    // SAFETY: both descriptors are open; the session's now names /dev/full.
    assert!(unsafe { libc_dup2(full.as_raw_fd(), fd) } >= 0);
    assert!(matches!(session.step(2, &line(1)), Err(LogError::Write { .. })));
    match session.step(3, &line(2)) {
        Err(LogError::Failed { line, .. }) => assert_eq!(line, 2),
        other => panic!("{other:?}"),
    }
    let (summary, _) = session.close(Ending::LogFailed, "the log failed");
    assert_eq!((summary.lines, summary.accepted), (1, 1));
    std::fs::remove_dir_all(&dir).unwrap();
}

extern "C" {
    #[link_name = "dup2"]
    fn libc_dup2(old: i32, new: i32) -> i32;
}
