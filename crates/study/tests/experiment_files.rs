//! The paper's analyses as files (`experiments/*.toml`): they load, and they define exactly the
//! scenarios of the analyses.

use uee_study::experiment::load;
use uee_study::paper;

fn file(name: &str) -> uee_study::experiment::Experiment {
    let path = format!("{}/../../experiments/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    load(&text, &path).unwrap_or_else(|e| panic!("{e}"))
}

/// The files on disk are the ones compiled into the binary, and they load.
#[test]
fn the_shipped_files_load_and_are_the_embedded_ones() {
    for (name, embedded) in paper::EXPERIMENT_FILES {
        let path = format!("{}/../../experiments/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), embedded, "{name}");
        assert_eq!(file(name).name, name);
    }
    assert_eq!(paper::robustness_scenarios().len(), 22);
    assert_eq!(paper::out_of_family_scenarios().len(), 5);
    assert_eq!(paper::sweep_scenarios().len(), 6);
    assert_eq!(paper::epistemic_scenarios().len(), 4);
    assert_eq!(paper::main_scenario().conditions.len(), 9);
}
