//! Experiment files are checked before anything runs; each error names the line, the key and
//! what is allowed.

use uee_study::experiment::load;

const BASE: &str = r#"[experiment]
name = "t"

[defaults]
seed = 1
operators = 10
conditions = ["UEE", "MT"]

[controllers.UEE]
kind = "uee"

[controllers.MT]
kind = "mechanical_transparency"

[[scenario]]
label = "a"
"#;

/// The error for BASE with `extra` appended to the scenario (or replacing lines, via `edit`).
fn error(text: &str) -> String {
    match load(text, "t.toml") {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).expect("needle in text") + 1
}

fn expect(text: &str, needle: &str, words: &[&str]) {
    let e = error(text);
    let line = line_of(text, needle);
    assert!(e.starts_with(&format!("t.toml:{line}: ")), "expected line {line}: {e}");
    for w in words {
        assert!(e.contains(w), "{e:?} lacks {w:?}");
    }
}

#[test]
fn the_base_file_loads() {
    let exp = load(BASE, "t.toml").unwrap();
    assert_eq!(exp.scenarios.len(), 1);
    assert_eq!(exp.scenarios[0].operators, 10);
    assert_eq!(exp.report, uee_study::experiment::ReportKind::Comparison);
}

#[test]
fn unknown_keys_are_named() {
    expect(&format!("{BASE}operatros = 5\n"), "operatros", &["operatros", "operators"]);
    expect(&format!("{BASE}operator = {{ rate_scal = 0.5 }}\n"), "rate_scal", &["rate_scal", "rate_scale"]);
    let text = BASE.replace("kind = \"uee\"", "kind = \"uee\"\nfeedback_flor = false");
    expect(&text, "feedback_flor", &["feedback_flor", "feedback_floor"]);
    expect(&format!("{BASE}\n[bogus]\nx = 1\n"), "[bogus]", &["bogus", "allowed at the top"]);
}

#[test]
fn wrong_types_are_named() {
    expect(&format!("{BASE}operators = \"many\"\n"), "\"many\"", &["operators", "integer"]);
    let text = BASE.replace("kind = \"uee\"", "kind = \"uee\"\ndwell = 2.5");
    expect(&text, "dwell = 2.5", &["integer"]);
}

#[test]
fn out_of_range_values_are_rejected_with_what_is_allowed() {
    expect(&format!("{BASE}operator = {{ fixed_noise = 1.5 }}\n"), "fixed_noise", &["fixed_noise", "[0, 1]", "1.5"]);
    expect(&format!("{BASE}operator = {{ rate_scale = -1.0 }}\n"), "rate_scale", &["rate_scale", "non-negative"]);
    expect(&format!("{BASE}operators = 0\n"), "operators = 0", &["operators", "empty population"]);
    expect(
        &format!("{BASE}population = {{ kind = \"weighted_types\", weights = [0.5, 0.5, 0.5, 0.0, 0.0] }}\n"),
        "weighted_types",
        &["weights", "sum to 1"],
    );
    expect(
        &format!("{BASE}population = {{ kind = \"balanced_fraction\", p = 1.2 }}\n"),
        "balanced_fraction",
        &["p", "[0, 1]"],
    );
    let text = BASE.replace("kind = \"uee\"", "kind = \"uee\"\ndwell = 0");
    expect(&text, "dwell = 0", &["dwell", "at least 1"]);
    let text = BASE.replace("kind = \"uee\"", "kind = \"uee\"\ndrift = 2.0");
    expect(&text, "drift = 2.0", &["drift", "[0, 1]"]);
    expect(&format!("{BASE}change = {{ kind = \"mirror\", at = 500 }}\n"), "mirror", &["change.at", "before the end"]);
}

#[test]
fn references_between_tables_are_checked() {
    let text = BASE.replace("conditions = [\"UEE\", \"MT\"]", "conditions = [\"UEE\", \"MTT\"]");
    expect(&text, "conditions =", &["MTT", "defined: UEE, MT"]);
    let text =
        format!("{BASE}conditions = [\"UEE\", \"Y\"]\ncontrollers.Y = {{ kind = \"yoked\", source = \"Oracle\" }}\n");
    expect(&text, "controllers.Y", &["Oracle", "not another condition"]);
    let text = BASE.replace("kind = \"mechanical_transparency\"", "kind = \"mechanical_transparencyy\"");
    expect(&text, "mechanical_transparencyy", &["unknown kind", "uee, mechanical_transparency"]);
}

#[test]
fn syntax_errors_have_lines() {
    let text = format!("{BASE}seed = \n");
    let e = error(&text);
    let last = text.lines().count();
    assert!(e.starts_with(&format!("t.toml:{last}: syntax")), "{e}");
}

#[test]
fn scenario_overrides_merge_over_defaults_and_controllers() {
    let text = format!(
        "{BASE}operator = {{ ghlt_slope = 0.0 }}\ncontrollers.UEE.model.signals.ghlt_slope = 0.0\n\n[[scenario]]\nlabel = \"b\"\noperators = 3\n"
    );
    let exp = load(&text, "t.toml").unwrap();
    let (a, b) = (&exp.scenarios[0], &exp.scenarios[1]);
    assert_eq!(a.operator.ghlt_slope, 0.0);
    assert_eq!(a.operator.pupil_slope, 0.4, "the rest of the operator keeps its defaults");
    assert_eq!(b.operator.ghlt_slope, 0.35, "overrides belong to their scenario only");
    assert_eq!((a.operators, b.operators), (10, 3));
    let uee = |s: &uee_study::Scenario| match &s.conditions[0].controller {
        uee_study::ControllerSpec::Uee(c) => c.model.signals.ghlt_slope,
        _ => unreachable!(),
    };
    assert_eq!((uee(a), uee(b)), (0.0, 0.35));
}

#[test]
fn the_paper_reports_name_the_conditions_they_need() {
    let text = BASE.replace("name = \"t\"", "name = \"t\"\nreport = \"generalization\"");
    expect(&text, "report = ", &["generalization", "Oracle", "comparison"]);
    let text = BASE.replace("name = \"t\"", "name = \"t\"\nreport = \"robustness\"");
    assert!(load(&text, "t.toml").is_ok(), "UEE and MT are enough for the robustness report");
}

#[test]
fn absurd_sizes_are_refused_before_allocating() {
    expect(&format!("{BASE}operators = 1000000000000\n"), "operators = 1000000000000", &["at most", "into shards"]);
    expect(&format!("{BASE}steps = 0\n"), "steps = 0", &["steps", "1 to"]);
}

mod never_panics {
    use proptest::prelude::*;
    use uee_study::experiment::load;

    /// Lines a user might write, valid or not.
    fn line() -> impl Strategy<Value = String> {
        let key = prop_oneof![
            Just("seed"),
            Just("operators"),
            Just("steps"),
            Just("streams"),
            Just("population"),
            Just("operator"),
            Just("change"),
            Just("conditions"),
            Just("label"),
            Just("kind"),
            Just("dwell"),
            Just("types"),
            Just("horizon"),
            Just("controllers.UEE.drift"),
            Just("controllers.UEE.start_setting"),
            Just("controllers.UEE.gamma"),
            Just("controllers.UEE.feedback_floor"),
            Just("controllers.UEE.preferences.task"),
            Just("start_setting"),
            Just("gamma"),
            Just("c"),
            Just("operator.fixed_noise"),
            Just("bogus"),
        ];
        let value = prop_oneof![
            Just("1".to_string()),
            Just("-1".to_string()),
            Just("0".to_string()),
            Just("1e400".to_string()),
            Just("nan".to_string()),
            Just("\"main\"".to_string()),
            Just("\"x\"".to_string()),
            Just("[]".to_string()),
            Just("[\"UEE\", \"UEE\"]".to_string()),
            Just("{ kind = \"mirror\", at = 3 }".to_string()),
            Just("{ kind = \"weighted_types\", weights = [1.0] }".to_string()),
            Just("{}".to_string()),
            Just("true".to_string()),
            Just("false".to_string()),
            Just("\"ucb\"".to_string()),
            Just("1e308".to_string()),
            Just("inf".to_string()),
            (0u8..12).prop_map(|s| s.to_string()),
            Just("99999999999999999999".to_string()),
            "[ -~]{0,12}",
        ];
        prop_oneof![
            4 => (key, value).prop_map(|(k, v)| format!("{k} = {v}")),
            1 => Just("[[scenario]]".to_string()),
            1 => Just("[defaults]".to_string()),
            1 => Just("[controllers.UEE]".to_string()),
            1 => "[ -~]{0,30}",
        ]
    }

    proptest! {
        // Tens of thousands of generated files, in a few seconds.
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn any_file_loads_or_is_refused_with_a_message(lines in prop::collection::vec(line(), 0..25)) {
            let text = format!("[experiment]\nname = \"p\"\n[[scenario]]\nlabel = \"a\"\nseed = 1\noperators = 2\nconditions = [\"UEE\"]\n[controllers.UEE]\nkind = \"uee\"\n{}\n", lines.join("\n"));
            match load(&text, "p.toml") {
                Err(e) => prop_assert!(e.to_string().starts_with("p.toml"), "{}", e),
                // What loads is safe: a floored UEE starts at and may choose only floored settings.
                Ok(exp) => for s in &exp.scenarios {
                    for c in &s.conditions {
                        if let uee_study::ControllerSpec::Uee(config) = &c.controller {
                            let design = config.build();
                            prop_assert!(design.is_ok());
                            if config.feedback_floor {
                                prop_assert!(config.start_setting.admitted_by_floor());
                                prop_assert!(design.unwrap().admissible().iter().all(|&a| uee_embodiment::Setting::from_index(a).is_some_and(uee_embodiment::Setting::admitted_by_floor)));
                            }
                            prop_assert!(config.gamma.is_finite());
                        }
                    }
                },
            }
        }
    }
}

mod sweeps {
    use uee_study::experiment::load;
    use uee_study::ControllerSpec;

    const HEAD: &str = "[experiment]\nname = \"s\"\n\n[defaults]\nseed = 1\noperators = 4\nconditions = [\"UEE\", \"MT\"]\n\n[controllers.UEE]\nkind = \"uee\"\n[controllers.MT]\nkind = \"mechanical_transparency\"\n\n[[scenario]]\nlabel = \"a\"\n\n[[scenario]]\nlabel = \"b\"\noperators = 6\n\n";

    #[test]
    fn a_grid_expands_every_scenario_at_every_point() {
        let text = format!(
            "{HEAD}[sweep]\n\"operator.fixed_noise\" = [0.1, 0.3]\ncontrollers.UEE.drift = {{ from = 0.0, to = 0.02, steps = 3 }}\n"
        );
        let exp = load(&text, "s.toml").unwrap();
        assert_eq!(exp.scenarios.len(), 2 * 2 * 3);
        let s = &exp.scenarios[4];
        assert_eq!(s.label, "a [operator.fixed_noise=0.3, controllers.UEE.drift=0.01]");
        assert_eq!(s.operator.fixed_noise, Some(0.3));
        let ControllerSpec::Uee(uee) = &s.conditions[0].controller else { panic!() };
        assert_eq!(uee.drift, 0.01);
        assert_eq!(s.sweep[1].number, Some(0.01));
        // The other keys keep the scenario's own values.
        assert_eq!(exp.scenarios[6].operators, 6);
        assert!(exp.scenarios[6].label.starts_with("b ["));
    }

    #[test]
    fn zip_pairs_the_values_and_needs_equal_lengths() {
        let text = format!("{HEAD}[sweep]\ncombine = \"zip\"\n\"operator.fixed_noise\" = [0.1, 0.3]\n\"controllers.UEE.drift\" = [0.0, 0.01]\n");
        let exp = load(&text, "s.toml").unwrap();
        assert_eq!(exp.scenarios.len(), 4);
        assert_eq!(exp.scenarios[1].label, "a [operator.fixed_noise=0.3, controllers.UEE.drift=0.01]");
        let text = format!("{HEAD}[sweep]\ncombine = \"zip\"\n\"operator.fixed_noise\" = [0.1, 0.3]\n\"controllers.UEE.drift\" = [0.0]\n");
        let e = load(&text, "s.toml").unwrap_err().to_string();
        assert!(e.contains(":24:") && e.contains("same number"), "{e}");
    }

    #[test]
    fn bad_sweeps_name_the_line_and_key() {
        for (sweep, needle) in [
            ("\"operater.fixed_noise\" = [0.1]\n", "s.toml:22: sweep.operater.fixed_noise: unknown key \"operater\""),
            ("\"controllers.UCB.c\" = [0.1]\n", "s.toml:22: sweep.controllers.UCB.c: controllers.NAME.KEY"),
            ("\"operator.fixed_noise\" = 0.1\n", "s.toml:22: sweep.operator.fixed_noise: a swept key takes a list"),
            ("\"operator.fixed_noise\" = { from = 0, to = 1 }\n", "a range needs steps"),
            (
                "\"operator.fixed_noise\" = [0.1, 7.0]\n",
                "s.toml:22: scenario \"a [operator.fixed_noise=7.0]\": operator.fixed_noise",
            ),
            ("\"operator.noize\" = [0.1]\n", "s.toml:22"),
            ("combine = \"cross\"\n\"seed\" = [1]\n", "sweep.combine"),
            ("\"seed\" = { from = 1, to = 2, steps = 100001 }\n", "steps: must be a whole number from 2 to"),
        ] {
            let e = load(&format!("{HEAD}[sweep]\n{sweep}"), "s.toml").unwrap_err().to_string();
            assert!(e.contains(needle), "{sweep}: {e}");
        }
    }

    #[test]
    fn a_sweep_too_large_is_refused_before_it_is_expanded() {
        let values: Vec<String> = (0..400).map(|k| k.to_string()).collect();
        let list = values.join(", ");
        let text = format!("{HEAD}[sweep]\nseed = [{list}]\noperators = [{list}]\n");
        let e = load(&text, "s.toml").unwrap_err().to_string();
        assert!(e.contains("at most 100000"), "{e}");
    }
}

#[test]
fn signals_are_the_bins_raw_samples_or_their_knobs_and_a_bad_knob_is_named() {
    use uee_embodiment::signals::RawSignals;
    let signals = |extra: &str| load(&format!("{BASE}{extra}"), "t.toml").unwrap().scenarios[0].signals;
    assert_eq!(signals(""), None);
    assert_eq!(signals("signals = \"bins\"\n"), None);
    assert_eq!(signals("signals = \"raw\"\n"), Some(RawSignals::default()));
    assert_eq!(signals("signals = { rate = 60.0 }\n"), Some(RawSignals { rate: 60.0, ..RawSignals::default() }));
    expect(&format!("{BASE}signals = {{ rate = 5.0 }}\n"), "rate = 5.0", &["signals.rate", "30 to 2000", "5"]);
    expect(&format!("{BASE}signals = {{ rat = 60.0 }}\n"), "rat = 60.0", &["rat", "rate"]);
    expect(&format!("{BASE}signals = \"cooked\"\n"), "cooked", &["cooked", "\"bins\", \"raw\""]);
}
