//! # uee-report: tables, figures and files
//!
//! Turns the study's results into what people read: the paper's tables as text, markdown and
//! HTML ([`Table`], [`tables`]), and files written atomically ([`OutputDir`]) so that an
//! interrupted run never leaves a half-written result.

pub mod analyses;
mod analysis;
pub mod comparison;
pub mod figures;
pub mod files;
pub mod fit;
pub mod html;
mod output;
pub mod sweep;
mod table;
pub mod tables;

pub use output::{OutputDir, OutputError};
pub use table::Table;

/// Text made safe inside HTML elements and attribute values.
pub(crate) fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}
