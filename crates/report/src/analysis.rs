//! What an analysis produces: tables, and files as text (typed results serialized). A leaf below
//! the paper's analyses and the comparison report.

use crate::Table;

/// What a report produced.
#[derive(Debug, Clone, Default)]
pub struct AnalysisOutput {
    pub tables: Vec<Table>,
    /// JSON files to write (their text, typed results serialized), by relative path.
    pub files: Vec<(String, String)>,
    /// Text files to write (markdown), by relative path.
    pub texts: Vec<(String, String)>,
    /// The points of the experiment's sweep, for its figures (empty without a sweep).
    pub sweep: Vec<crate::sweep::SweepRow>,
}

/// A JSON file's name and text: pretty-printed, with a final newline.
pub(crate) fn json_file(name: &str, value: &impl serde::Serialize) -> (String, String) {
    let text = serde_json::to_string_pretty(value).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    (name.to_string(), text + "\n")
}
