//! The paper's figures, drawn from computed results with plotters, as SVG and PNG.
//!
//! Every figure is 900 px wide (the SVG is sized to the paper's 15.5 cm text width), uses the
//! Okabe-Ito colour-blind-safe palette, and tells conditions apart by line style and marker as
//! well as by colour. Text is set in DejaVu Sans, embedded, so PNGs render the same everywhere.

use plotters::coord::Shift;
use plotters::prelude::*;

mod data;
mod experiments;
mod layout;
mod paper;
mod plots;
mod signals;
mod style;

pub use experiments::{draw_comparison, draw_fit_check, draw_sweep};
pub use paper::{draw_all, draw_analysis, draw_model, FIGURED_ANALYSES};
pub use signals::draw_signal_minute;
use style::{register_fonts, TEXT_WIDTH_MM, WIDTH};

/// A drawn figure.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File stem, e.g. `fig2b_embodiment_over_time`.
    pub name: String,
    pub title: String,
    pub caption: String,
    pub svg: String,
    pub png: Vec<u8>,
}

type R = Result<(), String>;

fn e<E: std::fmt::Debug>(err: E) -> String {
    format!("{err:?}")
}

/// Something that can draw itself on any backend.
trait Plot {
    fn height(&self) -> u32 {
        560
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R;
}

/// A figure that could not be drawn or encoded: which one, and the drawing library's reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("figure {figure}: {why}")]
pub struct FigureError {
    pub figure: String,
    pub why: String,
}

fn render<P: Plot>(name: &str, title: &str, caption: &str, plot: &P) -> Result<Figure, FigureError> {
    draw_figure(name, title, caption, plot).map_err(|why| FigureError { figure: name.to_string(), why })
}

fn draw_figure<P: Plot>(name: &str, title: &str, caption: &str, plot: &P) -> Result<Figure, String> {
    register_fonts();
    let h = plot.height();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, h)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        plot.draw(&root)?;
        root.present().map_err(e)?;
    }
    // Size the SVG for the text width; the viewBox keeps the drawing's coordinates.
    let height_mm = TEXT_WIDTH_MM * f64::from(h) / f64::from(WIDTH);
    svg = svg.replacen(
        &format!("width=\"{WIDTH}\" height=\"{h}\""),
        &format!("width=\"{TEXT_WIDTH_MM}mm\" height=\"{height_mm:.1}mm\""),
        1,
    );
    let mut buf = vec![0u8; (WIDTH * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (WIDTH, h)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        plot.draw(&root)?;
        root.present().map_err(e)?;
    }
    let mut png = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png, WIDTH, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // DEFLATE level 2 (png's default is 6): the ten figures of a reproduction in 55 ms
        // instead of 83 on one core, in 495 KB instead of 450; the same pixels.
        enc.set_deflate_compression(png::DeflateCompression::Level(2));
        let mut w = enc.write_header().map_err(e)?;
        w.write_image_data(&buf).map_err(e)?;
    }
    Ok(Figure { name: name.into(), title: title.into(), caption: caption.into(), svg, png })
}
