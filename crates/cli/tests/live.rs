//! `uee control` and `uee replay` as a study would use them.

use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Command, Stdio};

use serde_json::Value;

fn uee() -> Command {
    Command::new(env!("CARGO_BIN_EXE_uee"))
}

fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("uee-live-{name}-{}", std::process::id()))
}

/// Runs `uee control` with the given input lines; returns (exit code, output lines, stderr).
fn control(args: &[&str], input: &str) -> (Option<i32>, Vec<Value>, String) {
    let mut child = uee()
        .arg("control")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    let lines = String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    (out.status.code(), lines, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn feeding_the_reference_bins_reproduces_the_reference_settings() {
    let traces: Value = serde_json::from_str(include_str!("../../../tests/golden/main_traces.json")).unwrap();
    for trace in traces["traces"].as_array().unwrap().iter().filter(|t| t["condition"] == "UEE") {
        let steps = trace["steps"].as_array().unwrap();
        let input: String = steps
            .iter()
            .map(|s| {
                let o = &s["obs"];
                format!(
                    "{{\"t\": {}, \"pupil\": {}, \"gte\": {}, \"ghlt\": {}, \"lat\": {}, \"task\": {}}}\n",
                    s["t"], o[0], o[1], o[2], o[3], o[4]
                )
            })
            .collect();
        let (code, out, err) = control(&[], &input);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(out.len(), steps.len());
        for (k, step) in steps.iter().enumerate() {
            // The decision after step t is the setting in force at step t + 1.
            let next = steps.get(k + 1).map(|s| &s["s"]).unwrap_or(&out[k]["setting"]);
            assert_eq!(&out[k]["setting"], next, "operator {} t={k}", trace["operator"]);
            if let Some(g) = step.get("G") {
                let got: Vec<f64> = (3..9).map(|s| out[k]["G"][s.to_string()].as_f64().unwrap()).collect();
                for (a, b) in got.iter().zip(g.as_array().unwrap()) {
                    assert!((a - b.as_f64().unwrap()).abs() < 1e-9);
                }
            }
            let q = step["qs"][1].as_array().unwrap();
            for (a, b) in out[k]["belief"]["W"].as_array().unwrap().iter().zip(q) {
                assert!((a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-10);
            }
        }
    }
}

#[test]
fn bad_lines_are_held_named_and_logged_and_the_log_replays() {
    let log = temp("hold.log");
    let input = "{\"t\": 0, \"pupil\": 2, \"gte\": 2, \"ghlt\": 1, \"lat\": 1, \"task\": 0}\n\
                 {\"t\": 1, \"pupil\": 2, \"gte\": 2, \"ghlt\": 1, \"lat\": 1}\n\
                 {\"t\": 2, \"pupil\": 3, \"gte\": 2, \"ghlt\": 1, \"lat\": 1, \"task\": 0}\n\
                 {\"t\": 3, \"pupil\": NaN, \"gte\": 2, \"ghlt\": 1, \"lat\": 1, \"task\": 0}\n\
                 {\"t\": -1, \"pupil\": 1, \"gte\": 2, \"ghlt\": 1, \"lat\": 1, \"task\": 0}\n\
                 {\"t\": 4, \"pupil\": 1, \"gte\": 2, \"ghlt\": 1, \"lat\": 1, \"task\": 0, \"mood\": 3}\n\
                 {\"t\": 5, \"pupil\": 1, \"gte\": 2, \"ghlt\": 1, \"lat\": 1, \"task\": 0}\n";
    let (code, out, err) = control(&["--log", log.to_str().unwrap()], input);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(out.len(), 7);
    for (line, needle) in [
        (2, "\"task\""),
        (3, "pupil must be an integer 0..=2"),
        (4, "not valid JSON"),
        (5, "does not advance"),
        (6, "unknown field \"mood\""),
    ] {
        assert!(err.contains(&format!("input line {line}: ")), "{err}");
        assert!(out[line - 1]["error"].as_str().unwrap().contains(needle), "line {line}: {}", out[line - 1]);
        // Held: the beliefs are those after the last good line.
        assert_eq!(out[line - 1]["belief"], out[0]["belief"]);
    }
    assert!(out[6]["error"].is_null());
    let text = std::fs::read_to_string(&log).unwrap();
    let records: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(records[0]["kind"], "header");
    assert_eq!(records.len(), 1 + 7 + 1);
    let summary = records.last().unwrap();
    assert_eq!(
        (summary["kind"].as_str(), summary["accepted"].as_u64(), summary["rejected"].as_u64()),
        (Some("summary"), Some(2), Some(5))
    );
    let replay = uee().args(["replay", log.to_str().unwrap()]).output().unwrap();
    assert!(replay.status.success(), "{}", String::from_utf8_lossy(&replay.stderr));
    // A tampered decision is caught.
    let tampered = text.replacen("\"setting\":7", "\"setting\":6", 1);
    std::fs::write(&log, tampered).unwrap();
    let replay = uee().args(["replay", log.to_str().unwrap()]).output().unwrap();
    assert_eq!(replay.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&replay.stderr).contains("not reproduced"));
    let _ = std::fs::remove_file(&log);
}

#[test]
fn stop_on_bad_input_exits_non_zero_after_the_summary() {
    let log = temp("stop.log");
    let input = "{\"pupil\": 2, \"gte\": 2, \"ghlt\": 1, \"lat\": 1, \"task\": 0}\n{\"pupil\": 5}\n{\"pupil\": 2, \"gte\": 2, \"ghlt\": 1, \"lat\": 1, \"task\": 0}\n";
    let (code, out, err) = control(&["--on-bad-input", "stop", "--log", log.to_str().unwrap()], input);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(out.len(), 2);
    assert!(err.contains("line 2"), "{err}");
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.lines().last().unwrap().contains("stopped on bad input at line 2"));
    let _ = std::fs::remove_file(&log);
}

#[test]
fn raw_signals_with_a_calibration() {
    let cfg = temp("raw.toml");
    std::fs::write(
        &cfg,
        "[controller]\ndwell = 3\n\n[calibration]\n\
         pupil_diameter = { low = 2.0, high = 6.0 }\n\
         gaze_entropy = { low = 0.0, high = 3.0 }\n\
         gaze_hand_lead = { low = -0.5, high = 0.5 }\n\
         look_ahead_ratio = { low = 0.0, high = 1.0, thresholds = [0.25, 0.75] }\n",
    )
    .unwrap();
    let input = "{\"t\": 0, \"pupil_diameter\": 5.9, \"gaze_entropy\": 2.5, \"gaze_hand_lead\": 0.0, \"look_ahead_ratio\": 0.8, \"task_success\": true}\n\
                 {\"t\": 1, \"pupil_diameter\": 3.0, \"gaze_entropy\": 0.1, \"gaze_hand_lead\": 0.4, \"look_ahead_ratio\": 0.1, \"task_success\": 0}\n\
                 {\"t\": 2, \"pupil_diameter\": 3.0, \"gaze_entropy\": 0.1, \"gaze_hand_lead\": 0.4, \"look_ahead_ratio\": 0.1, \"task_success\": false}\n";
    let (code, out, err) = control(&["--config", cfg.to_str().unwrap()], input);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(out[0]["bins"], serde_json::json!([2, 2, 1, 2, 0]));
    assert_eq!(out[1]["bins"], serde_json::json!([0, 0, 2, 0, 1]));
    assert_eq!(out[2]["choice_step"], true, "dwell 3 from the config");
    // Raw signals without a calibration are rejected, bins are not.
    let (_, out, _) = control(&[], "{\"pupil_diameter\": 3.0, \"gaze_entropy\": 1, \"gaze_hand_lead\": 0, \"look_ahead_ratio\": 0.5, \"task_success\": true}\n");
    assert!(out[0]["error"].as_str().unwrap().contains("calibration"));
    let _ = std::fs::remove_file(&cfg);
}

#[test]
fn a_bad_config_names_the_key_and_line() {
    let cfg = temp("bad.toml");
    std::fs::write(&cfg, "[controller]\ndwell = 5\nfeedback_flor = true\n").unwrap();
    let (code, _, err) = control(&["--config", cfg.to_str().unwrap()], "");
    assert_eq!(code, Some(2));
    assert!(err.contains("feedback_flor") && err.contains("line 3"), "{err}");
    std::fs::write(&cfg, "[controller]\ndwell = 0\n").unwrap();
    let (code, _, err) = control(&["--config", cfg.to_str().unwrap()], "");
    assert_eq!(code, Some(2));
    assert!(err.contains("dwell"), "{err}");
    let _ = std::fs::remove_file(&cfg);
}

#[test]
fn interrupt_writes_the_closing_summary() {
    let log = temp("int.log");
    let mut child = uee()
        .args(["control", "--log", log.to_str().unwrap()])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    writeln!(stdin, "{{\"pupil\": 2, \"gte\": 2, \"ghlt\": 1, \"lat\": 1, \"task\": 0}}").unwrap();
    stdin.flush().unwrap();
    let mut reader = BufReader::new(child.stdout.take().unwrap());
    let mut first = String::new();
    reader.read_line(&mut first).unwrap();
    assert!(first.contains("\"setting\":7"));
    let status = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    let code = child.wait().unwrap().code();
    assert_eq!(code, Some(130));
    let text = std::fs::read_to_string(&log).unwrap();
    let last: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(last["kind"], "summary");
    assert_eq!(last["ended"], "interrupted");
    assert_eq!(last["accepted"], 1);
    drop(stdin);
    let _ = std::fs::remove_file(&log);
}
