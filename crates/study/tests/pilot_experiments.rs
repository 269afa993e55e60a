//! Experiments with a pilot phase: a `model = "fitted"` UEE is fitted to pilot sessions of fresh
//! operators before the conditions run; the files are checked first, and the results do not
//! depend on threads or shards.

use uee_study::experiment::load;
use uee_study::fit::Parameter;
use uee_study::{merge_shards, run_scenario, ControllerSpec, RunOptions};

/// GHLT uninformative in the operators; the unaware controller's model does not know it.
const FILE: &str = r#"[experiment]
name = "t"

[defaults]
seed = 7
operators = 40
streams = "robustness"
operator = { ghlt_slope = 0.0 }
conditions = ["MT", "UEE unaware", "UEE fitted"]
pilot = { operators = 20, schedule = "balanced", free = ["noise", "pupil_slope", "ghlt_slope", "type_prior"] }

[controllers.MT]
kind = "mechanical_transparency"

[controllers."UEE unaware"]
kind = "uee"

[controllers."UEE fitted"]
kind = "uee"
model = "fitted"

[[scenario]]
label = "a"
"#;

#[test]
fn the_fitted_controller_learns_what_the_pilot_shows() {
    let exp = load(FILE, "t.toml").unwrap();
    let s = &exp.scenarios[0];
    assert!(matches!(s.conditions[2].controller, ControllerSpec::FittedUee(_)));
    assert_eq!(
        s.pilot.as_ref().unwrap().free,
        [Parameter::Noise, Parameter::PupilSlope, Parameter::GhltSlope, Parameter::TypePrior]
    );
    let one = run_scenario(s, &RunOptions { threads: Some(1), ..RunOptions::default() }).unwrap();
    let two = run_scenario(s, &RunOptions { threads: Some(2), ..RunOptions::default() }).unwrap();
    assert_eq!(one, two, "the results depend on the thread count");
    assert_eq!(one.pilot_fits.len(), 1);
    let fit = &one.pilot_fits[0].fit;
    assert_eq!(fit.sessions, 20);
    let ghlt = fit.estimates.iter().find(|e| e.parameter == Parameter::GhltSlope).unwrap();
    assert!(ghlt.value.abs() < 0.1, "the pilot shows an uninformative GHLT: {ghlt:?}");
    let [lo, hi] = ghlt.ci95.unwrap();
    assert!(lo < 0.35 - 0.1 && hi < 0.35, "the paper's 0.35 is outside the interval: [{lo}, {hi}]");
    // The fitted controller does better than the unaware one on these operators.
    let e60 = |k: usize| one.conditions[k].outcomes.iter().map(|o| o.e_last60).sum::<f64>() / 40.0;
    assert!(e60(2) > e60(1) + 0.2, "fitted {} vs unaware {}", e60(2), e60(1));
    // Shards each fit the same pilot; merged, they equal the whole run.
    let parts: Vec<_> = (0..3)
        .map(|k| run_scenario(s, &RunOptions { shard: Some((k, 3)), ..RunOptions::default() }).unwrap())
        .collect();
    assert_eq!(merge_shards(s, &parts).unwrap(), one);
}

fn error(text: &str) -> String {
    match load(text, "t.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn pilot_and_fitted_mistakes_are_refused_naming_the_key() {
    let no_pilot = FILE.replace("pilot = { operators = 20, schedule = \"balanced\", free = [\"noise\", \"pupil_slope\", \"ghlt_slope\", \"type_prior\"] }\n", "");
    let e = error(&no_pilot);
    assert!(e.contains("\"UEE fitted\" has model = \"fitted\" but the scenario has no pilot"), "{e}");
    for (from, to, words) in [
        ("operators = 20, schedule", "operators = 0, schedule", vec!["pilot.operators", "must be 1 to 100000"]),
        (
            "schedule = \"balanced\"",
            "schedule = \"sweep\"",
            vec!["unknown variant `sweep`", "uee", "balanced", "random"],
        ),
        ("schedule = \"balanced\"", "schedule = \"balanced\", dwell = 0", vec!["pilot.dwell", "at least 1"]),
        ("schedule = \"balanced\"", "schedule = \"balanced\", speed = 2", vec!["unknown field `speed`"]),
        ("\"ghlt_slope\", \"type_prior\"", "\"gaze\"", vec!["unknown variant `gaze`", "ghlt_slope"]),
        (
            "model = \"fitted\"",
            "model = \"learned\"",
            vec!["t.toml:20: controllers.UEE fitted.model", "must be \"fitted\""],
        ),
    ] {
        let text = FILE.replacen(from, to, 1);
        let e = error(&text);
        for w in &words {
            assert!(e.contains(w), "{from} -> {to}: {w:?} not in {e}");
        }
        assert!(e.starts_with("t.toml:"), "{e}");
    }
}

/// `config = "fitted.toml"` takes the `[controller]` of a `uee control --config` file (what
/// `uee fit` writes) as it is, from the experiment file's folder.
#[test]
fn a_controller_file_is_taken_as_it_is() {
    let dir = std::env::temp_dir().join(format!("uee-config-file-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fitted = uee_embodiment::LiveConfig {
        controller: uee_embodiment::UeeConfig {
            model: uee_embodiment::PopulationModel {
                signals: uee_embodiment::SignalModel { ghlt_slope: 0.0, ..Default::default() },
                ..Default::default()
            },
            start_prior: Some(vec![0.1, 0.2, 0.3, 0.2, 0.2]),
            ..Default::default()
        },
        calibration: None,
        signals: None,
    };
    std::fs::write(dir.join("fitted.toml"), toml::to_string(&fitted).unwrap()).unwrap();
    let text = FILE.replace("kind = \"uee\"\nmodel = \"fitted\"", "kind = \"uee\"\nconfig = \"fitted.toml\"");
    let path = dir.join("exp.toml");
    std::fs::write(&path, &text).unwrap();
    let exp = load(&text, path.to_str().unwrap()).unwrap();
    let ControllerSpec::Uee(config) = &exp.scenarios[0].conditions[2].controller else { panic!("not a UEE") };
    assert_eq!(**config, fitted.controller);
    let shown = path.display().to_string();
    for (from, to, words) in [
        (
            "config = \"fitted.toml\"",
            "config = \"missing.toml\"",
            vec!["controllers.UEE fitted.config", "cannot read", "missing.toml"],
        ),
        (
            "config = \"fitted.toml\"",
            "config = \"fitted.toml\"\ndwell = 3",
            vec!["controllers.UEE fitted.dwell", "taken as it is"],
        ),
        ("config = \"fitted.toml\"", "config = 3", vec!["must be the path of a controller file"]),
    ] {
        let bad = text.replacen(from, to, 1);
        let e = load(&bad, &shown).unwrap_err().to_string();
        for w in &words {
            assert!(e.contains(w), "{w:?} not in {e}");
        }
    }
    std::fs::write(dir.join("broken.toml"), "[controller]\ndwel = 3\n").unwrap();
    let e = load(&text.replace("fitted.toml", "broken.toml"), &shown).unwrap_err().to_string();
    assert!(e.contains("broken.toml") && e.contains("unknown field `dwel`"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
