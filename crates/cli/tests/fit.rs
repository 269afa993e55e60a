//! `uee pilot` and `uee fit` end to end: files in, a fitted [controller] out that `uee control`
//! takes; bad input refused before anything is written.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use serde_json::Value;

fn uee(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uee")).args(args).stdin(Stdio::null()).output().unwrap()
}

fn folder(name: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("uee-fit-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    std::fs::create_dir_all(&p).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "stdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

const NO_FLOOR: &str = "[controller]\nfeedback_floor = false\n";

#[test]
fn a_pilot_is_fitted_into_a_controller_that_uee_control_takes() {
    let dir = folder("pilot");
    let config = dir.join("no-floor.toml");
    std::fs::write(&config, NO_FLOOR).unwrap();
    let csv = dir.join("pilot.csv");
    ok(&uee(&["pilot", "--config", s(&config), "--homogeneous", "--operators", "40", "--out", s(&csv)]));
    let mut fits = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.join(format!("fit-{threads}"));
        let run = uee(&["fit", s(&csv), "--config", s(&config), "--out", s(&out), "--threads", threads]);
        ok(&run);
        let stdout = String::from_utf8_lossy(&run.stdout);
        assert!(stdout.contains("model.signals.noise") && stdout.contains("95% CI"), "{stdout}");
        for f in [
            "fit.json",
            "fitted.toml",
            "fit.html",
            "figures/fit_bin_frequencies.svg",
            "figures/fit_bin_frequencies.png",
        ] {
            assert!(out.join(f).is_file(), "{f} missing");
        }
        fits.push((std::fs::read(out.join("fit.json")).unwrap(), std::fs::read(out.join("fitted.toml")).unwrap()));
    }
    assert!(fits[0] == fits[1], "the fit depends on the thread count");
    let fit = json(&dir.join("fit-1/fit.json"));
    let estimates = fit["fit"]["estimates"].as_array().unwrap();
    assert_eq!(estimates.len(), 13);
    for e in estimates {
        assert!(e["se"].as_f64().is_some_and(|se| se > 0.0), "{e}");
    }
    assert_eq!(fit["fit"]["sessions"], 40);
    assert_eq!(fit["fit"]["observations"], 40 * 120);
    // The fitted model drives a live session, and keeps the config's other keys.
    let fitted = std::fs::read_to_string(dir.join("fit-1/fitted.toml")).unwrap();
    assert!(fitted.contains("feedback_floor = false") && fitted.contains("start_prior = ["), "{fitted}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_uee"))
        .args(["control", "--config", s(&dir.join("fit-1/fitted.toml"))])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child.stdin.take().unwrap().write_all(b"{\"pupil\":0,\"gte\":1,\"ghlt\":2,\"lat\":1,\"task\":0}\n").unwrap();
    let out = child.wait_with_output().unwrap();
    ok(&out);
    let decision: Value = serde_json::from_slice(out.stdout.split(|&b| b == b'\n').next().unwrap()).unwrap();
    assert_eq!(decision["setting"], 7);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn session_logs_of_uee_control_are_fitted_one_operator_each() {
    let dir = folder("logs");
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).unwrap();
    let csv = dir.join("pilot.csv");
    ok(&uee(&["pilot", "--operators", "6", "--steps", "60", "--out", s(&csv)]));
    let text = std::fs::read_to_string(&csv).unwrap();
    for k in 0..6 {
        let input: String = text
            .lines()
            .skip(1)
            .filter(|l| l.starts_with(&format!("pilot-{k},")))
            .map(|l| {
                let c: Vec<&str> = l.split(',').collect();
                format!(
                    "{{\"pupil\":{},\"gte\":{},\"ghlt\":{},\"lat\":{},\"task\":{}}}\n",
                    c[3], c[4], c[5], c[6], c[7]
                )
            })
            .collect();
        let log = logs.join(format!("session-{k}.log"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_uee"))
            .args(["control", "--log", s(&log)])
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        use std::io::Write;
        child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
        assert!(child.wait().unwrap().success());
    }
    let out = dir.join("fit");
    ok(&uee(&["fit", s(&logs), "--out", s(&out), "--free", "noise,ghlt_slope,type_prior"]));
    let fit = json(&out.join("fit.json"));
    let names: Vec<&str> =
        fit["fit"]["operators"].as_array().unwrap().iter().map(|o| o["operator"].as_str().unwrap()).collect();
    assert_eq!(names, ["session-0", "session-1", "session-2", "session-3", "session-4", "session-5"]);
    assert_eq!(fit["fit"]["observations"], 6 * 60);
    assert_eq!(fit["fit"]["estimates"].as_array().unwrap().len(), 2 + 5);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_refused_naming_the_file_and_line_and_nothing_is_written() {
    let dir = folder("bad");
    let good = "operator,setting,pupil,gte,ghlt,lat,task\na,7,0,1,2,1,0\n";
    let cases: Vec<(String, Vec<String>, &str)> = vec![
        (
            "operator,setting,pupil,gte,ghlt,lat,task\na,7,0,1,2,1,0\na,7,0,1,5,1,0\n".into(),
            vec![],
            "bad.csv:3: ghlt must be an integer 0..=2, got 5",
        ),
        (good.into(), vec!["--free".into(), "sigma".into()], "--free: unknown parameter \"sigma\"; allowed: up, down"),
        (
            good.into(),
            vec!["--start-embodiment".into(), "1,1".into()],
            "--start-embodiment \"1,1\": give three probabilities",
        ),
        (good.into(), vec!["--starts".into(), "0".into()], "invalid value '0' for '--starts"),
    ];
    for (text, extra, want) in cases {
        let csv = dir.join("bad.csv");
        std::fs::write(&csv, text).unwrap();
        let out_dir = dir.join("out");
        let mut args = vec!["fit".to_string(), s(&csv).to_string(), "--out".into(), s(&out_dir).to_string()];
        args.extend(extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let run = uee(&args);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(want), "want {want:?}\n got {stderr}");
        assert!(!out_dir.exists(), "an output folder was created for a refused fit");
    }
    // An operator in two files.
    std::fs::write(dir.join("one.csv"), good).unwrap();
    std::fs::write(dir.join("two.csv"), good).unwrap();
    let run = uee(&["fit", s(&dir.join("one.csv")), s(&dir.join("two.csv")), "--out", s(&dir.join("out"))]);
    assert_eq!(run.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&run.stderr).contains("two.csv: operator \"a\" is also in"),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_comparison_picks_the_match_function_the_operators_have() {
    let dir = folder("compare");
    let config = dir.join("triangular.toml");
    std::fs::write(&config, format!("{NO_FLOOR}[controller.model.match_fn]\nkind = \"triangular\"\nwidth = 1.0\n"))
        .unwrap();
    let csv = dir.join("pilot.csv");
    ok(&uee(&["pilot", "--config", s(&config), "--homogeneous", "--operators", "60", "--seed", "3", "--out", s(&csv)]));
    let out = dir.join("fit");
    ok(&uee(&["fit", s(&csv), "--match", "gaussian", "--compare", "--starts", "2", "--out", s(&out)]));
    let fit = json(&out.join("fit.json"));
    let rows = fit["comparison"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    let best = rows.iter().find(|r| r["delta_bic"].as_f64() == Some(0.0)).unwrap();
    assert!(best["label"].as_str().unwrap().starts_with("triangular match"), "{rows:#?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
