//! Every figure is drawn from computed results: each PNG decodes and is not blank, each SVG parses.

use uee_report::analyses::Results;
use uee_report::figures::{draw_all, draw_comparison, Figure};
use uee_study::{paper, run_scenario, RunOptions};

fn check(f: &Figure) {
    let doc = roxmltree::Document::parse(&f.svg).unwrap_or_else(|e| panic!("{}: SVG does not parse: {e}", f.name));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg", "{}", f.name);
    assert_eq!(root.attribute("width"), Some("155mm"), "{}: sized for the text width", f.name);
    assert!(doc.descendants().count() > 20, "{}: an empty SVG", f.name);
    let decoder = png::Decoder::new(std::io::Cursor::new(&f.png));
    let mut reader = decoder.read_info().unwrap_or_else(|e| panic!("{}: PNG does not decode: {e}", f.name));
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.width, 900);
    let pixels = &buf[..info.buffer_size()];
    let distinct: std::collections::HashSet<&[u8]> = pixels.chunks(3).collect();
    assert!(distinct.len() > 20, "{}: a blank PNG ({} colours)", f.name, distinct.len());
    let non_white = pixels.chunks(3).filter(|p| p != &[255, 255, 255]).count();
    assert!(non_white > 5000, "{}: almost nothing drawn", f.name);
}

#[test]
fn every_figure_of_the_paper_is_drawn() {
    let mut results = Results::new();
    for name in ["main", "robustness", "generalization"] {
        let exp = paper::experiment(name);
        let r = exp.scenarios.iter().map(|s| run_scenario(s, &RunOptions::default()).unwrap()).collect();
        results.insert(name.to_string(), r);
    }
    let figures = draw_all(&results).unwrap();
    let names: Vec<&str> = figures.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "fig1a_generative_model",
            "fig1b_long_run_embodiment",
            "fig2a_belief_true_type",
            "fig2b_embodiment_over_time",
            "fig2c_embodiment_vs_success",
            "fig2d_embodiment_by_type",
            "fig3a_robustness_forest",
            "fig3b_mirror_at_60s",
            "fig4a_population_sweep",
            "fig4b_out_of_family_gains",
        ]
    );
    figures.iter().for_each(check);
    // Without results only the model figures can be drawn.
    assert_eq!(draw_all(&Results::new()).unwrap().len(), 2);
}

#[test]
fn any_experiment_gets_its_figures() {
    let mut s = paper::experiment("robustness").scenarios.remove(0);
    s.operators = 20;
    let r = vec![run_scenario(&s, &RunOptions::default()).unwrap()];
    let figures = draw_comparison("t", &r).unwrap();
    assert_eq!(figures.len(), 2);
    figures.iter().for_each(check);
}
