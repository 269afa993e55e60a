//! The binary as a user meets it: outputs, exit codes, messages.

mod common;
use common::{stderr, temp, uee};

#[test]
fn reproduce_main_prints_table_1_and_writes_identical_files_for_any_thread_count() {
    let (a, b) = (temp("main1"), temp("main2"));
    let one = uee(&["reproduce", "--only", "main", "--out", a.to_str().unwrap(), "--threads", "1"]);
    assert!(one.status.success(), "{}", stderr(&one));
    let text = String::from_utf8_lossy(&one.stdout);
    assert!(text.contains("Table 1"), "{text}");
    assert!(text.contains("UEE                                    1.68 ± 0.34"), "{text}");
    let two = uee(&["reproduce", "--only", "main", "--out", b.to_str().unwrap(), "--threads", "2"]);
    assert!(two.status.success(), "{}", stderr(&two));
    for f in ["per_operator.json", "summary.json", "trajectories.json"] {
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert!(!x.is_empty());
        assert_eq!(x, y, "{f} differs between 1 and 2 threads");
    }
    let names: Vec<String> =
        std::fs::read_dir(&a).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    // The result set's manifest aside (it names the set's files for the next set to replace).
    assert!(names.iter().all(|n| !n.starts_with('.') || n == ".uee-result-set"), "temporary files left: {names:?}");
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn an_unknown_analysis_is_a_usage_error_and_writes_nothing() {
    let dir = temp("unknown");
    let o = uee(&["reproduce", "--only", "main,tabel9", "--out", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let msg = stderr(&o);
    assert!(msg.contains("--only") && msg.contains("tabel9") && msg.contains("main"), "{msg}");
    assert!(!dir.exists(), "the output folder was created");
}

#[test]
fn an_unwritable_output_folder_is_a_usage_error() {
    let file = temp("file");
    std::fs::write(&file, b"not a folder").unwrap();
    let o = uee(&["reproduce", "--only", "main", "--out", file.join("sub").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
    let _ = std::fs::remove_file(&file);
}

#[test]
fn a_bad_thread_count_is_a_usage_error() {
    for bad in ["0", "-1", "two"] {
        let o = uee(&["reproduce", "--threads", bad]);
        assert_eq!(o.status.code(), Some(2), "--threads {bad}");
        assert!(stderr(&o).contains("--threads"), "{}", stderr(&o));
    }
}

#[test]
fn simulate_prints_one_line_per_step() {
    let o = uee(&["simulate", "--condition", "UEE", "--type", "4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 121);
    assert!(lines[0].starts_with("t,setting,gain,mapping,E"));
    // Operator 0 of the main experiment is type 4: the reference's UEE moves to setting 8 at t = 5.
    assert!(lines[6].starts_with("5,8,high,proprioceptive"), "{}", lines[6]);
    let o = uee(&["simulate", "--condition", "Yoked", "--operator", "1", "--format", "jsonl", "--steps", "10"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let first: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().next().unwrap()).unwrap();
    assert_eq!(first["setting"], 7);
}

/// `uee simulate --raw DIR` runs the session from raw samples and writes them as a recording;
/// `uee features` on it, with the config written beside it, finds the bins the controller
/// observed at every step, exactly (one pipeline, offline and in the loop).
#[test]
fn simulate_raw_writes_a_recording_whose_features_are_what_the_controller_saw() {
    let dir = temp("simulate-raw");
    let d = dir.to_str().unwrap();
    let args = ["simulate", "--raw", d, "--steps", "40", "--format", "jsonl", "--rate", "120", "--blinks", "30"];
    let o = uee(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let steps: Vec<serde_json::Value> =
        String::from_utf8_lossy(&o.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(steps.len(), 40);
    let features = dir.join("features.jsonl");
    let config = dir.join("config.toml");
    let f = uee(&["features", d, "--config", config.to_str().unwrap(), "--out", features.to_str().unwrap()]);
    assert!(f.status.success(), "{}", stderr(&f));
    let rows: Vec<serde_json::Value> =
        std::fs::read_to_string(&features).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    // The 5 s rest before the session, then a row per session step.
    assert_eq!(rows.len(), 45);
    let mut missing = 0;
    for (k, step) in steps.iter().enumerate() {
        for m in ["pupil", "gte", "ghlt", "lat", "task"] {
            let found = &step["found"][m];
            assert_eq!(&rows[5 + k][format!("{m}_bin")], found, "step {k}, {m}");
            missing += usize::from(found.is_null());
        }
        // The session's setting, from the task's events.
        assert_eq!(rows[5 + k]["setting"], step["setting"], "step {k}");
    }
    assert!(missing < 40, "{missing} modalities missing");
    // Asked again, the files are refused before any work; --overwrite replaces them.
    let again = uee(&args);
    assert_eq!(again.status.code(), Some(2), "{}", stderr(&again));
    assert!(stderr(&again).contains("exists"), "{}", stderr(&again));
    let o = uee(&[&args[..], &["--overwrite"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    // A knob out of range is named.
    let bad = uee(&["simulate", "--raw", d, "--rate", "5", "--overwrite"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("rate") && stderr(&bad).contains("30 to 2000"), "{}", stderr(&bad));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_rejects_bad_arguments_by_name() {
    let o = uee(&["simulate", "--condition", "Best"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--condition") && stderr(&o).contains("UEE"), "{}", stderr(&o));
    let o = uee(&["simulate", "--type", "7"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--type"));
    let o = uee(&["simulate", "--position", "1.5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--position"));
}

#[test]
fn a_result_set_that_cannot_be_written_whole_leaves_the_last_one_as_it_was() {
    let dir = temp("whole-set");
    let o = uee(&["reproduce", "--only", "main", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before: Vec<(std::path::PathBuf, Vec<u8>)> = ["per_operator.json", "summary.json", "trajectories.json"]
        .iter()
        .map(|f| (dir.join(f), std::fs::read(dir.join(f)).unwrap()))
        .collect();
    // A file-size limit of 512 KiB (sh counts 512-byte blocks) or 1 MiB: per_operator.json
    // (620 kB) or trajectories.json (1.4 MB) cannot be written, as on a full disk.
    let o = std::process::Command::new("sh")
        .args([
            "-c",
            &format!(
                "ulimit -f 1024; exec {} reproduce --only main --threads 1 --out {}",
                env!("CARGO_BIN_EXE_uee"),
                dir.display()
            ),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains(".json: File too large"), "{}", stderr(&o));
    for (path, bytes) in &before {
        assert!(std::fs::read(path).unwrap() == *bytes, "{} changed", path.display());
    }
    let debris: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.') && e.file_name() != ".uee-result-set")
        .collect();
    assert!(debris.is_empty(), "left behind: {:?}", debris.iter().map(|e| e.file_name()).collect::<Vec<_>>());
}
