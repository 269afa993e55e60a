//! The paper's figures, drawn from computed results with plotters, as SVG and PNG.
//!
//! Every figure is 900 px wide (the SVG is sized to the paper's 15.5 cm text width), uses the
//! Okabe-Ito colour-blind-safe palette, and tells conditions apart by line style and marker as
//! well as by colour. Text is set in DejaVu Sans, embedded, so PNGs render the same everywhere.

use std::borrow::Cow;

use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use uee_embodiment::{long_run_embodiment, oracle_setting, PopulationModel, SessionRecord, Setting, TYPE_POSITIONS};
use uee_study::paper::mean_trajectory;
use uee_study::stats::{mean_ci95, Paired};
use uee_study::{ConditionResult, ScenarioResult};

use crate::analyses::Results;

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

const WIDTH: u32 = 900;
/// The paper's text width.
const TEXT_WIDTH_MM: f64 = 155.0;
const FONT: &str = "sans-serif";

// Okabe-Ito.
const BLACK_: RGBColor = RGBColor(0, 0, 0);
const ORANGE: RGBColor = RGBColor(230, 159, 0);
const SKY: RGBColor = RGBColor(86, 180, 233);
const GREEN: RGBColor = RGBColor(0, 158, 115);
const YELLOW: RGBColor = RGBColor(240, 228, 66);
const BLUE: RGBColor = RGBColor(0, 114, 178);
const VERMILLION: RGBColor = RGBColor(213, 94, 0);
const PURPLE: RGBColor = RGBColor(204, 121, 167);
const GREY: RGBColor = RGBColor(120, 120, 120);

#[derive(Clone, Copy, PartialEq)]
enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    Cross,
}

/// How a condition looks in every figure.
#[derive(Clone)]
struct Look {
    color: RGBColor,
    dashed: bool,
    marker: Marker,
    label: Cow<'static, str>,
}

/// Looks for conditions the paper does not name: the palette in turn, alternating line styles.
fn generic_look(k: usize, label: String) -> Look {
    const COLORS: [RGBColor; 7] = [BLUE, ORANGE, GREEN, VERMILLION, PURPLE, SKY, BLACK_];
    const MARKERS: [Marker; 5] = [Marker::Circle, Marker::Square, Marker::Triangle, Marker::Diamond, Marker::Cross];
    Look {
        color: COLORS[k % COLORS.len()],
        dashed: k % 2 == 1,
        marker: MARKERS[k % MARKERS.len()],
        label: label.into(),
    }
}

fn look(name: &str) -> Look {
    let l = |color, dashed, marker, label: &'static str| Look { color, dashed, marker, label: label.into() };
    match name {
        "MT" => l(GREY, true, Marker::Square, "Mechanical Transparency"),
        "Yoked" => l(PURPLE, true, Marker::Diamond, "Yoked"),
        "NaivePE" => l(VERMILLION, true, Marker::Triangle, "Naive PE"),
        "UEE" => l(BLUE, false, Marker::Circle, "UEE"),
        "UEE_nodwell" => l(SKY, false, Marker::Circle, "UEE without dwell"),
        "UEE_utility" => l(SKY, true, Marker::Diamond, "Expected utility"),
        "Oracle" => l(BLACK_, false, Marker::Cross, "Oracle"),
        "TS" => l(ORANGE, false, Marker::Triangle, "Thompson sampling"),
        "UCB" => l(GREEN, false, Marker::Square, "UCB"),
        _ => l(YELLOW, false, Marker::Circle, "other"),
    }
}

fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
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
        let mut w = enc.write_header().map_err(e)?;
        w.write_image_data(&buf).map_err(e)?;
    }
    Ok(Figure { name: name.into(), title: title.into(), caption: caption.into(), svg, png })
}

fn style(l: &Look, width: u32) -> ShapeStyle {
    ShapeStyle { color: l.color.to_rgba(), filled: false, stroke_width: width }
}

/// A marker element at a point (data coordinates; the shape in pixels).
fn mark<'a, DB: DrawingBackend + 'a, C: Clone + 'a>(
    m: Marker,
    at: C,
    size: i32,
    color: RGBColor,
    filled: bool,
) -> DynElement<'a, DB, C> {
    let s = if filled { color.filled() } else { ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: 2 } };
    let line = ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: 2 };
    match m {
        Marker::Circle => (EmptyElement::at(at) + Circle::new((0, 0), size, s)).into_dyn(),
        Marker::Square => (EmptyElement::at(at) + Rectangle::new([(-size, -size), (size, size)], s)).into_dyn(),
        Marker::Triangle => (EmptyElement::at(at) + TriangleMarker::new((0, 0), size + 1, s)).into_dyn(),
        Marker::Diamond => (EmptyElement::at(at)
            + Polygon::new(vec![(0, -size - 1), (size + 1, 0), (0, size + 1), (-size - 1, 0)], s))
        .into_dyn(),
        Marker::Cross => (EmptyElement::at(at) + Cross::new((0, 0), size, line)).into_dyn(),
    }
}

/// Draws a legend box in pixel coordinates: one row per look, line sample, marker, label.
fn draw_legend<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, corner: (i32, i32), items: &[Look]) -> R {
    if items.is_empty() {
        return Ok(());
    }
    let row = 24;
    let width = 48 + 10 * items.iter().map(|l| l.label.chars().count()).max().unwrap_or(0) as i32;
    // Keep the box inside the figure.
    let (w, _) = root.dim_in_pixel();
    let (x0, y0) = (corner.0.min(w as i32 - width - 6).max(4), corner.1);
    let h = row * items.len() as i32 + 10;
    root.draw(&Rectangle::new([(x0, y0), (x0 + width, y0 + h)], WHITE.mix(0.92).filled())).map_err(e)?;
    root.draw(&Rectangle::new([(x0, y0), (x0 + width, y0 + h)], BLACK_.stroke_width(1))).map_err(e)?;
    for (k, l) in items.iter().enumerate() {
        let y = y0 + 15 + row * k as i32;
        let s = style(l, 2);
        let segs: &[(i32, i32)] = if l.dashed { &[(0, 6), (10, 16), (20, 26)] } else { &[(0, 26)] };
        for &(a, b) in segs {
            root.draw(&PathElement::new(vec![(x0 + 8 + a, y), (x0 + 8 + b, y)], s)).map_err(e)?;
        }
        root.draw(&mark(l.marker, (x0 + 21, y), 4, l.color, true)).map_err(e)?;
        root.draw(&Text::new(l.label.as_ref(), (x0 + 40, y - 8), caption_font(14))).map_err(e)?;
    }
    Ok(())
}

/// A mean with its 95% CI: (mean, low, high).
type Ci = (f64, f64, f64);

/// One interval of a forest plot: its look, mean, low, high.
type Interval = (Look, f64, f64, f64);

/// Mean and normal-approximation 95% CI.
fn ci(x: &[f64]) -> Ci {
    mean_ci95(x)
}

/// Trailing 5-s moving average.
fn moving_average(x: &[f64]) -> Vec<f64> {
    uee_study::stats::moving_average(x, 5)
}

fn embodiment_trajectory(c: &ConditionResult) -> Vec<f64> {
    mean_trajectory(c, |r: &SessionRecord, t| f64::from(r.embodiment[t]))
}

/// Text at a nominal size, scaled so that at the 15.5 cm print width a nominal 14 is about 8 pt.
fn caption_font<'a>(size: i32) -> TextStyle<'a> {
    (FONT, f64::from(size) * 1.15).into_font().into()
}

fn panel_title<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, letter: &str, title: &str) -> R {
    root.draw(&Text::new(format!("{letter}  {title}"), (12, 8), (FONT, 20).into_font().style(FontStyle::Bold)))
        .map_err(e)
}

/// The label of the category whose unit cell is centred at `v` (ticks sit at every half unit);
/// `reversed` counts categories from the top of a vertical axis.
fn centre_label(labels: &[String], v: f64, reversed: bool) -> String {
    if (v - v.floor() - 0.5).abs() > 1e-9 {
        return String::new();
    }
    let k = v.floor() as usize;
    let k = if reversed { labels.len().checked_sub(k + 1) } else { Some(k) };
    k.and_then(|k| labels.get(k).cloned()).unwrap_or_default()
}

/// The house style of every chart's mesh: label and axis fonts, faint minor lines.
fn house_style<'a, 'b, 'c, X, Y, XT, YT, DB>(
    m: &'c mut MeshStyle<'a, 'b, X, Y, DB>,
) -> &'c mut MeshStyle<'a, 'b, X, Y, DB>
where
    X: Ranged<ValueType = XT> + ValueFormatter<XT>,
    Y: Ranged<ValueType = YT> + ValueFormatter<YT>,
    DB: DrawingBackend,
{
    m.label_style(caption_font(14)).axis_desc_style(caption_font(16)).light_line_style(RGBColor(235, 235, 235))
}

/// Viridis, interpolated between anchors: colour-blind safe and readable in grey.
fn viridis(t: f64) -> RGBColor {
    const A: [(f64, (u8, u8, u8)); 5] = [
        (0.0, (68, 1, 84)),
        (0.25, (59, 82, 139)),
        (0.5, (33, 145, 140)),
        (0.75, (94, 201, 98)),
        (1.0, (253, 231, 37)),
    ];
    let t = t.clamp(0.0, 1.0);
    let k = A.iter().rposition(|(x, _)| *x <= t).unwrap_or(0).min(A.len() - 2);
    let (x0, c0) = A[k];
    let (x1, c1) = A[k + 1];
    let f = (t - x0) / (x1 - x0);
    let lerp = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    RGBColor(lerp(c0.0, c1.0), lerp(c0.1, c1.1), lerp(c0.2, c1.2))
}

// ----------------------------------------------------------------------------------------------
// Figure 1

struct ModelDiagram;

impl Plot for ModelDiagram {
    fn height(&self) -> u32 {
        440
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, "a", "One step of the controller's generative model")?;
        let r = 40;
        let nodes = [
            ("Eₜ", (130, 230), "hidden"),
            ("Eₜ₊₁", (430, 230), "hidden"),
            ("W", (280, 370), "hidden"),
            ("uₜ", (280, 95), "action"),
            ("Sₜ₊₁", (580, 95), "known"),
            ("oₜ₊₁", (730, 230), "observed"),
        ];
        let at = |name: &str| nodes.iter().find(|n| n.0 == name).map(|n| n.1).expect("node");
        let arrows = [
            ("Eₜ", "Eₜ₊₁"),
            ("W", "Eₜ₊₁"),
            ("uₜ", "Eₜ₊₁"),
            ("uₜ", "Sₜ₊₁"),
            ("Eₜ₊₁", "oₜ₊₁"),
            ("W", "oₜ₊₁"),
            ("Sₜ₊₁", "oₜ₊₁"),
        ];
        let ink = BLACK_.stroke_width(2);
        for (a, b) in arrows {
            let (p, q) = (at(a), at(b));
            let (dx, dy) = (f64::from(q.0 - p.0), f64::from(q.1 - p.1));
            let len = (dx * dx + dy * dy).sqrt();
            let (ux, uy) = (dx / len, dy / len);
            let off = f64::from(r) + 2.0;
            let start = ((f64::from(p.0) + ux * off) as i32, (f64::from(p.1) + uy * off) as i32);
            let tip = (f64::from(q.0) - ux * off, f64::from(q.1) - uy * off);
            let base = (tip.0 - ux * 14.0, tip.1 - uy * 14.0);
            let wing = |s: f64| ((base.0 - uy * 6.0 * s) as i32, (base.1 + ux * 6.0 * s) as i32);
            root.draw(&PathElement::new(vec![start, (base.0 as i32, base.1 as i32)], ink)).map_err(e)?;
            root.draw(&Polygon::new(vec![(tip.0 as i32, tip.1 as i32), wing(1.0), wing(-1.0)], BLACK_.filled()))
                .map_err(e)?;
        }
        for (name, (x, y), kind) in nodes {
            match kind {
                "action" => {
                    root.draw(&Rectangle::new([(x - r + 6, y - r + 6), (x + r - 6, y + r - 6)], WHITE.filled()))
                        .map_err(e)?;
                    root.draw(&Rectangle::new([(x - r + 6, y - r + 6), (x + r - 6, y + r - 6)], ink)).map_err(e)?;
                }
                _ => {
                    let fill = if kind == "observed" { RGBColor(200, 200, 200) } else { WHITE };
                    root.draw(&Circle::new((x, y), r, fill.filled())).map_err(e)?;
                    let s = if kind == "known" {
                        ShapeStyle { color: BLACK_.to_rgba(), filled: false, stroke_width: 4 }
                    } else {
                        ink
                    };
                    root.draw(&Circle::new((x, y), r, s)).map_err(e)?;
                }
            }
            let w = 11 * name.chars().count() as i32;
            root.draw(&Text::new(name, (x - w / 2, y - 12), caption_font(24))).map_err(e)?;
        }
        let notes = [
            "open circles: hidden (embodiment E, cue weighting W)",
            "grey: observed (pupil, GTE, GHLT, LAT, task outcome)",
            "square: the controller's action; Sₜ₊₁ = uₜ (known)",
        ];
        for (k, n) in notes.iter().enumerate() {
            root.draw(&Text::new(*n, (470, 330 + 26 * k as i32), caption_font(16))).map_err(e)?;
        }
        Ok(())
    }
}

struct LongRunHeatmap {
    values: Vec<Vec<f64>>, // [s][w]
    oracle: Vec<usize>,
    mt: usize,
}

impl LongRunHeatmap {
    fn new() -> Self {
        let model = PopulationModel::default();
        Self {
            values: Setting::ALL
                .into_iter()
                .map(|s| TYPE_POSITIONS.iter().map(|&p| long_run_embodiment(&model, p, s)).collect())
                .collect(),
            oracle: TYPE_POSITIONS.iter().map(|&p| oracle_setting(&model, p).index()).collect(),
            mt: uee_embodiment::mechanical_transparency(
                &model,
                &TYPE_POSITIONS.iter().map(|&p| (p, 0.2)).collect::<Vec<_>>(),
            )
            .index(),
        }
    }
}

const TYPE_SHORT: [&str; 5] = ["vision-dom.", "mild vision", "balanced", "mild propr.", "propr.-dom."];

impl Plot for LongRunHeatmap {
    fn height(&self) -> u32 {
        640
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, "b", "Long-run embodiment by setting and type (population model)")?;
        let area = root.margin(40, 60, 20, 20);
        let mut chart = ChartBuilder::on(&area)
            .x_label_area_size(50)
            .y_label_area_size(200)
            .build_cartesian_2d(0f64..5f64, 0f64..9f64)
            .map_err(e)?;
        chart.configure_mesh().disable_mesh().x_labels(0).y_labels(0).draw().map_err(e)?;
        // Row s is drawn at y = 8 - s: the low-gain settings on top.
        for s in 0..9 {
            let y = (8 - s) as f64;
            for w in 0..5 {
                let v = self.values[s][w];
                let x = w as f64;
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x, y), (x + 1.0, y + 1.0)],
                        viridis(v / 2.0).filled(),
                    )))
                    .map_err(e)?;
                let color = if v < 1.1 { WHITE } else { BLACK_ };
                let (px, py) = chart.backend_coord(&(x + 0.5, y + 0.5));
                root.draw(&Text::new(format!("{v:.2}"), (px - 18, py - 9), caption_font(16).color(&color)))
                    .map_err(e)?;
            }
            let st = Setting::from_index(s).expect("setting");
            let (px, py) = chart.backend_coord(&(0.0, y + 0.5));
            let label = format!("{} gain, {}", st.gain_name(), st.mapping_name());
            root.draw(&Text::new(label.clone(), (px - 8 - 8 * label.chars().count() as i32, py - 9), caption_font(15)))
                .map_err(e)?;
        }
        for (w, name) in TYPE_SHORT.iter().enumerate() {
            let (px, py) = chart.backend_coord(&(w as f64 + 0.5, 0.0));
            root.draw(&Text::new(*name, (px - 4 * name.chars().count() as i32, py + 8), caption_font(15)))
                .map_err(e)?;
        }
        let (px, py) = chart.backend_coord(&(2.5, 0.0));
        root.draw(&Text::new("cue-weighting type", (px - 70, py + 32), caption_font(16))).map_err(e)?;
        for (w, &s) in self.oracle.iter().enumerate() {
            let (x, y) = (w as f64 + 0.06, (8 - s) as f64 + 0.06);
            let pts = vec![(x, y), (x + 0.88, y), (x + 0.88, y + 0.88), (x, y + 0.88), (x, y)];
            chart
                .draw_series(DashedLineSeries::new(
                    pts,
                    8,
                    5,
                    ShapeStyle { color: VERMILLION.to_rgba(), filled: false, stroke_width: 3 },
                ))
                .map_err(e)?;
        }
        let y = (8 - self.mt) as f64;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, y), (5.0, y + 1.0)],
                ShapeStyle { color: BLACK_.to_rgba(), filled: false, stroke_width: 4 },
            )))
            .map_err(e)?;
        // The floor: the three low-gain rows above this line are not admissible.
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(-0.02, 6.0), (5.02, 6.0)], BLACK_.stroke_width(5))))
            .map_err(e)?;
        let note = "dashed: the Oracle setting for each type; outlined row: Mechanical Transparency;";
        root.draw(&Text::new(note, (20, 590), caption_font(15))).map_err(e)?;
        let note = "thick line: the feedback-gain floor (the low-gain rows above it are excluded)";
        root.draw(&Text::new(note, (20, 612), caption_font(15))).map_err(e)?;
        Ok(())
    }
}

// ----------------------------------------------------------------------------------------------
// Figure 2

struct Band {
    mean: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl Plot for Band {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, "A", "Belief in the operator's true type (UEE, mean and 95% CI)")?;
        let area = root.margin(40, 10, 10, 20);
        let n = self.mean.len() as f64;
        let mut chart = ChartBuilder::on(&area)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..n, 0f64..1f64)
            .map_err(e)?;
        house_style(
            chart
                .configure_mesh()
                .x_desc("time (s)")
                .x_label_formatter(&|x| format!("{x:.0}"))
                .y_desc("posterior probability of the true type"),
        )
        .draw()
        .map_err(e)?;
        let upper = self.hi.iter().enumerate().map(|(t, &v)| (t as f64 + 1.0, v));
        let lower = self.lo.iter().enumerate().rev().map(|(t, &v)| (t as f64 + 1.0, v));
        chart
            .draw_series(std::iter::once(Polygon::new(upper.chain(lower).collect::<Vec<_>>(), BLUE.mix(0.25).filled())))
            .map_err(e)?;
        let l = look("UEE");
        chart
            .draw_series(LineSeries::new(self.mean.iter().enumerate().map(|(t, &v)| (t as f64 + 1.0, v)), style(&l, 3)))
            .map_err(e)?;
        let chance = Look { color: GREY, dashed: true, marker: Marker::Cross, label: "chance (1/5)".into() };
        chart.draw_series(DashedLineSeries::new(vec![(0.0, 0.2), (n, 0.2)], 8, 6, style(&chance, 2))).map_err(e)?;
        let uee = Look { label: "UEE: belief in the true type".into(), ..l };
        draw_legend(root, (560, 430), &[uee, chance])?;
        Ok(())
    }
}

/// Mean curves of several conditions over time, 5-s moving average.
struct Curves {
    letter: &'static str,
    title: String,
    series: Vec<(Look, Vec<f64>)>,
    shade: Option<(f64, f64)>,
    vline: Option<f64>,
    y_desc: &'static str,
    legend_at: Option<(i32, i32)>,
}

impl Plot for Curves {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, self.letter, &self.title)?;
        let area = root.margin(40, 10, 10, 20);
        let n = self.series.first().map_or(1, |s| s.1.len()) as f64;
        let mut chart = ChartBuilder::on(&area)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..n, 0f64..2f64)
            .map_err(e)?;
        house_style(
            chart.configure_mesh().x_desc("time (s)").x_label_formatter(&|x| format!("{x:.0}")).y_desc(self.y_desc),
        )
        .draw()
        .map_err(e)?;
        if let Some((a, b)) = self.shade {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, 0.0), (b, 2.0)],
                    RGBColor(225, 225, 225).mix(0.6).filled(),
                )))
                .map_err(e)?;
        }
        if let Some(x) = self.vline {
            chart
                .draw_series(DashedLineSeries::new(vec![(x, 0.0), (x, 2.0)], 6, 6, BLACK_.stroke_width(1)))
                .map_err(e)?;
        }
        for (l, ys) in &self.series {
            let pts: Vec<(f64, f64)> = ys.iter().enumerate().map(|(t, &v)| (t as f64 + 1.0, v)).collect();
            let ann = if l.dashed {
                chart.draw_series(DashedLineSeries::new(pts.clone(), 10, 6, style(l, 3))).map_err(e)?
            } else {
                chart.draw_series(LineSeries::new(pts.clone(), style(l, 3))).map_err(e)?
            };
            let _ = ann;
            // Markers every 10 s tell the lines apart in grey print too.
            for p in pts.iter().skip(9).step_by(10) {
                root.draw(&mark(l.marker, chart.backend_coord(p), 4, l.color, true)).map_err(e)?;
            }
        }
        let looks: Vec<Look> = self.series.iter().map(|s| s.0.clone()).collect();
        draw_legend(root, self.legend_at.unwrap_or((600, 540 - 22 * looks.len() as i32 - 80)), &looks)?;
        Ok(())
    }
}

/// Points with 95% CIs in both directions, labelled.
struct Scatter {
    points: Vec<(Look, Ci, Ci)>, // x (success) and y (embodiment): mean, lo, hi
}

impl Plot for Scatter {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, "C", "Embodiment (last 60 s) against task success (means and 95% CIs)")?;
        let area = root.margin(40, 10, 10, 20);
        let (x0, x1) = (0.70, 0.95);
        let mut chart = ChartBuilder::on(&area)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0f64..2f64)
            .map_err(e)?;
        house_style(chart.configure_mesh().x_desc("task success rate").y_desc("embodiment, last 60 s"))
            .draw()
            .map_err(e)?;
        for (l, x, y) in &self.points {
            let s = style(l, 2);
            chart.draw_series(std::iter::once(PathElement::new(vec![(x.1, y.0), (x.2, y.0)], s))).map_err(e)?;
            chart.draw_series(std::iter::once(PathElement::new(vec![(x.0, y.1), (x.0, y.2)], s))).map_err(e)?;
            root.draw(&mark(l.marker, chart.backend_coord(&(x.0, y.0)), 6, l.color, true)).map_err(e)?;
        }
        let looks: Vec<Look> = self.points.iter().map(|p| p.0.clone()).collect();
        draw_legend(root, (640, 300), &looks)?;
        Ok(())
    }
}

/// Categories on the x axis, several conditions side by side with 95% CIs.
struct Grouped {
    letter: &'static str,
    title: String,
    categories: Vec<String>,
    series: Vec<(Look, Vec<Ci>)>,
    y_range: (f64, f64),
    y_desc: &'static str,
    zero_line: bool,
    legend_at: (i32, i32),
}

impl Plot for Grouped {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, self.letter, &self.title)?;
        let area = root.margin(40, 10, 10, 20);
        let n = self.categories.len() as f64;
        let mut chart = ChartBuilder::on(&area)
            .x_label_area_size(70)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..n, self.y_range.0..self.y_range.1)
            .map_err(e)?;
        let cats = self.categories.clone();
        house_style(
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(self.categories.len() * 2 + 1)
                .x_label_formatter(&move |x| centre_label(&cats, *x, false))
                .y_desc(self.y_desc),
        )
        .draw()
        .map_err(e)?;
        if self.zero_line {
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), (n, 0.0)], BLACK_.stroke_width(1))))
                .map_err(e)?;
        }
        let m = self.series.len() as f64;
        for (j, (l, values)) in self.series.iter().enumerate() {
            let off = 0.5 + (j as f64 - (m - 1.0) / 2.0) * 0.18;
            for (k, v) in values.iter().enumerate() {
                let x = k as f64 + off;
                chart
                    .draw_series(std::iter::once(PathElement::new(vec![(x, v.1), (x, v.2)], style(l, 2))))
                    .map_err(e)?;
            }
            for (k, v) in values.iter().enumerate() {
                root.draw(&mark(l.marker, chart.backend_coord(&(k as f64 + off, v.0)), 6, l.color, true)).map_err(e)?;
            }
        }
        let looks: Vec<Look> = self.series.iter().map(|s| s.0.clone()).collect();
        draw_legend(root, self.legend_at, &looks)?;
        Ok(())
    }
}

// ----------------------------------------------------------------------------------------------
// Figure 3A and 4: horizontal intervals

struct Forest {
    letter: &'static str,
    title: String,
    rows: Vec<(String, Vec<Interval>)>,
    reference: Option<f64>,
    x_desc: &'static str,
    legend_at: (i32, i32),
}

impl Plot for Forest {
    fn height(&self) -> u32 {
        (90 + 30 * self.rows.len() as u32).max(360)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, self.letter, &self.title)?;
        let area = root.margin(40, 10, 20, 10);
        let lo = self.rows.iter().flat_map(|r| r.1.iter().map(|v| v.2)).fold(0.0f64, f64::min) - 0.05;
        let hi = self.rows.iter().flat_map(|r| r.1.iter().map(|v| v.3)).fold(0.0f64, f64::max) + 0.05;
        let n = self.rows.len() as f64;
        let labels: Vec<String> = self.rows.iter().map(|r| r.0.trim().to_string()).collect();
        let mut chart = ChartBuilder::on(&area)
            .x_label_area_size(45)
            .y_label_area_size(420)
            .build_cartesian_2d(lo..hi, 0f64..n)
            .map_err(e)?;
        house_style(
            chart
                .configure_mesh()
                .disable_y_mesh()
                .y_labels(self.rows.len() * 2 + 1)
                .y_label_formatter(&move |y| centre_label(&labels, *y, true))
                .x_desc(self.x_desc),
        )
        .draw()
        .map_err(e)?;
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), (0.0, n)], BLACK_.stroke_width(1))))
            .map_err(e)?;
        if let Some(r) = self.reference {
            chart.draw_series(DashedLineSeries::new(vec![(r, 0.0), (r, n)], 3, 5, GREY.stroke_width(2))).map_err(e)?;
        }
        let mut labelled = std::collections::HashSet::new();
        let mut legend = Vec::new();
        for (k, (_, values)) in self.rows.iter().enumerate() {
            let y0 = n - k as f64 - 0.5;
            let m = values.len() as f64;
            for (j, (l, mean, a, b)) in values.iter().enumerate() {
                let (mean, a, b) = (*mean, *a, *b);
                let y = y0 + (j as f64 - (m - 1.0) / 2.0) * 0.3;
                chart.draw_series(std::iter::once(PathElement::new(vec![(a, y), (b, y)], style(l, 2)))).map_err(e)?;
                // Filled where the CI excludes zero, open where it does not.
                let excludes = a > 0.0 || b < 0.0;
                root.draw(&mark(l.marker, chart.backend_coord(&(mean, y)), 6, l.color, excludes)).map_err(e)?;
                if m > 1.0 && labelled.insert(l.label.clone()) {
                    legend.push(l.clone());
                }
            }
        }
        draw_legend(root, self.legend_at, &legend)?;
        Ok(())
    }
}

/// Lines over a numeric x with 95% CIs (the population sweep, any experiment's sweep).
struct Sweep {
    letter: &'static str,
    title: String,
    x_desc: String,
    y_desc: String,
    x: Vec<f64>,
    series: Vec<(Look, Vec<Ci>)>,
    x_range: (f64, f64),
    y_range: (f64, f64),
    legend_at: (i32, i32),
    /// How far apart on x the series' points are drawn, so that their CIs do not overlap.
    jitter: f64,
}

impl Sweep {
    /// The paper's Figure 4A axes: fraction in [0, 1], embodiment in [0, 2].
    fn population(x: Vec<f64>, series: Vec<(Look, Vec<Ci>)>) -> Self {
        Self {
            letter: "A",
            title: "Embodiment (last 60 s) as the fraction of balanced operators varies".into(),
            x_desc: "fraction of balanced operators".into(),
            y_desc: "embodiment, last 60 s".into(),
            x,
            series,
            x_range: (-0.05, 1.05),
            y_range: (0.0, 2.0),
            legend_at: (100, 420),
            jitter: 0.008,
        }
    }
}

/// A range around the finite values, padded by a twentieth (and 0.5 when they are all equal).
fn padded(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo { (hi - lo) / 20.0 } else { 0.5 };
    (lo - pad, hi + pad)
}

impl Plot for Sweep {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, self.letter, &self.title)?;
        let area = root.margin(40, 10, 10, 20);
        let mut chart = ChartBuilder::on(&area)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(self.x_range.0..self.x_range.1, self.y_range.0..self.y_range.1)
            .map_err(e)?;
        house_style(chart.configure_mesh().x_desc(self.x_desc.as_str()).y_desc(self.y_desc.as_str()))
            .draw()
            .map_err(e)?;
        for (j, (l, values)) in self.series.iter().enumerate() {
            let dx = (j as f64 - (self.series.len() as f64 - 1.0) / 2.0) * self.jitter;
            let pts: Vec<(f64, f64)> =
                self.x.iter().zip(values).filter(|(_, v)| v.0.is_finite()).map(|(&x, v)| (x + dx, v.0)).collect();
            for (&x, v) in self.x.iter().zip(values).filter(|(_, v)| v.0.is_finite()) {
                chart
                    .draw_series(std::iter::once(PathElement::new(vec![(x + dx, v.1), (x + dx, v.2)], style(l, 2))))
                    .map_err(e)?;
            }
            if l.dashed {
                chart.draw_series(DashedLineSeries::new(pts.clone(), 10, 6, style(l, 2))).map_err(e)?;
            } else {
                chart.draw_series(LineSeries::new(pts.clone(), style(l, 2))).map_err(e)?;
            }
            for p in &pts {
                root.draw(&mark(l.marker, chart.backend_coord(p), 6, l.color, true)).map_err(e)?;
            }
        }
        let looks: Vec<Look> = self.series.iter().map(|s| s.0.clone()).collect();
        draw_legend(root, self.legend_at, &looks)?;
        Ok(())
    }
}

// ----------------------------------------------------------------------------------------------
// Assembly

fn condition<'a>(r: &'a ScenarioResult, name: &str) -> Option<&'a ConditionResult> {
    r.condition(name)
}

fn e60(c: &ConditionResult) -> Vec<f64> {
    c.metric(|o| o.e_last60)
}

/// Every figure the available results allow, in the paper's order.
pub fn draw_all(results: &Results) -> Result<Vec<Figure>, FigureError> {
    let mut out = vec![
        render("fig1a_generative_model", "Figure 1a. The controller's generative model", "One step: embodiment E and cue weighting W are hidden; the five observation modalities o are observed; the action u sets the device, S(t+1) = u(t), and changes the embodiment dynamics.", &ModelDiagram)?,
        render("fig1b_long_run_embodiment", "Figure 1b. Long-run embodiment by setting and type", "Mean stationary embodiment level of an operator held at each setting (rows) for each cue-weighting type (columns), under the population model. Dashed: the Oracle setting for each type; outlined: Mechanical Transparency; below the thick line: the low-gain settings the feedback floor excludes.", &LongRunHeatmap::new())?,
    ];
    if let Some(main) = results.get("main").and_then(|r| r.first()) {
        if let Some(uee) = condition(main, "UEE").filter(|c| !c.records.is_empty()) {
            out.push(figure_2a(uee)?);
            out.push(figure_2b(main)?);
            out.push(figure_2c(main)?);
            out.push(figure_2d(main)?);
        }
    }
    if let Some(rob) = results.get("robustness") {
        out.extend(figures_3(rob)?);
    }
    if let Some(gen) = results.get("generalization") {
        out.extend(figures_4(gen)?);
    }
    Ok(out)
}

/// The mean belief in the true type over operators at each step, with its 95% interval.
fn belief_band(uee: &ConditionResult) -> Band {
    let steps = uee.records.first().map_or(0, |r| r.belief_true.len());
    let cis: Vec<Ci> =
        (0..steps).map(|t| ci(&uee.records.iter().map(|r| r.belief_true[t]).collect::<Vec<_>>())).collect();
    Band {
        mean: cis.iter().map(|c| c.0).collect(),
        lo: cis.iter().map(|c| c.1).collect(),
        hi: cis.iter().map(|c| c.2).collect(),
    }
}

/// Figure 2A: the UEE's belief in the true type over the session.
fn figure_2a(uee: &ConditionResult) -> Result<Figure, FigureError> {
    let band = belief_band(uee);
    render("fig2a_belief_true_type", "Figure 2A. Belief in the true type", "Posterior probability of the operator's true cue-weighting type under the UEE (mean over 300 operators and 95% CI); chance is 1/5.", &band)
}

/// Figure 2B: embodiment over the session, by condition.
fn figure_2b(main: &ScenarioResult) -> Result<Figure, FigureError> {
    let names = ["MT", "Yoked", "NaivePE", "Oracle", "UEE"];
    let series = names
        .iter()
        .filter_map(|n| {
            condition(main, n)
                .filter(|c| !c.records.is_empty())
                .map(|c| (look(n), moving_average(&embodiment_trajectory(c))))
        })
        .collect();
    render(
            "fig2b_embodiment_over_time",
            "Figure 2B. Embodiment over the session",
            "Mean embodiment level across operators, 5-s moving average; the shaded region is the window of the primary outcome (last 60 s).",
            &Curves { letter: "B", title: "Embodiment over the session (5-s moving average)".into(), series, shade: Some((60.0, 120.0)), vline: None, y_desc: "embodiment level (0-2)", legend_at: None },
        )
}

/// Figure 2C: embodiment against task success, by condition.
fn figure_2c(main: &ScenarioResult) -> Result<Figure, FigureError> {
    let names = ["MT", "Yoked", "NaivePE", "UEE", "UEE_nodwell", "TS", "UCB", "Oracle"];
    let points = names
        .iter()
        .filter_map(|n| condition(main, n).map(|c| (look(n), ci(&c.metric(|o| o.success)), ci(&e60(c)))))
        .collect();
    render("fig2c_embodiment_vs_success", "Figure 2C. Embodiment against task success", "Embodiment in the last 60 s and task-success rate (means and 95% CIs), bandits included; the expected-utility controller coincides with the UEE and is not shown.", &Scatter { points })
}

/// Each type's values (the operators of that type, by their initial type) and 95% interval.
fn cis_by_type(values: &[f64], types: &[usize]) -> Vec<Ci> {
    (0..TYPE_SHORT.len())
        .map(|w| ci(&values.iter().zip(types).filter(|(_, &t)| t == w).map(|(&x, _)| x).collect::<Vec<_>>()))
        .collect()
}

/// Figure 2D: embodiment by type, by condition.
fn figure_2d(main: &ScenarioResult) -> Result<Figure, FigureError> {
    let types: Vec<usize> = main.draws.iter().map(|d| d.initial_type()).collect();
    let names = ["MT", "NaivePE", "UEE", "Oracle"];
    let categories =
        (0..5).map(|w| format!("{} ({})", TYPE_SHORT[w], types.iter().filter(|&&t| t == w).count())).collect();
    let series =
        names.iter().filter_map(|n| condition(main, n).map(|c| (look(n), cis_by_type(&e60(c), &types)))).collect();
    render(
        "fig2d_embodiment_by_type",
        "Figure 2D. Embodiment by type",
        "Embodiment in the last 60 s by the operator's type (number of operators in brackets), means and 95% CIs.",
        &Grouped {
            letter: "D",
            title: "Embodiment (last 60 s) by cue-weighting type".into(),
            categories,
            series,
            y_range: (0.0, 2.0),
            y_desc: "embodiment, last 60 s",
            zero_line: false,
            legend_at: (640, 200),
        },
    )
}

/// Figure 3: the robustness forest plot and, where its scenarios ran, the mirror at 60 s.
fn figures_3(rob: &[ScenarioResult]) -> Result<Vec<Figure>, FigureError> {
    let mut out = Vec::new();
    let uee = look("UEE");
    let rows: Vec<(String, Vec<Interval>)> = rob
        .iter()
        .filter_map(|r| {
            let (u, m) = (condition(r, "UEE")?, condition(r, "MT")?);
            let p = Paired::of(&e60(u), &e60(m));
            Some((r.label.clone(), vec![(uee.clone(), p.diff, p.ci95[0], p.ci95[1])]))
        })
        .collect();
    let reference = rows.first().map(|r| r.1[0].1);
    out.push(render(
            "fig3a_robustness_forest",
            "Figure 3A. Where the controller fails",
            "Paired difference in embodiment (last 60 s) between the UEE and Mechanical Transparency, with 95% CI, for every robustness scenario (200 operators each). Filled: the CI excludes zero; open: it does not. Dotted: the reference scenario.",
            &Forest { letter: "A", title: "UEE minus Mechanical Transparency, embodiment in the last 60 s".into(), rows, reference, x_desc: "difference in embodiment (95% CI)", legend_at: (600, 600) },
        )?);
    let flip = rob.iter().find(|r| r.id == uee_study::paper::ids::FLIP_NO_DRIFT);
    let drift = rob.iter().find(|r| r.id == uee_study::paper::ids::FLIP_DRIFT_010);
    if let (Some(flip), Some(drift)) = (flip, drift) {
        if let (Some(mt), Some(u0), Some(u1)) = (condition(flip, "MT"), condition(flip, "UEE"), condition(drift, "UEE"))
        {
            if !u0.records.is_empty() && !u1.records.is_empty() && !mt.records.is_empty() {
                let series = vec![
                    (look("MT"), moving_average(&embodiment_trajectory(mt))),
                    (
                        Look { label: "UEE, no drift in the model".into(), ..look("UEE") },
                        moving_average(&embodiment_trajectory(u0)),
                    ),
                    (
                        Look {
                            color: GREEN,
                            dashed: true,
                            marker: Marker::Triangle,
                            label: "UEE, drift 0.010 in the model".into(),
                        },
                        moving_average(&embodiment_trajectory(u1)),
                    ),
                ];
                out.push(render(
                        "fig3b_mirror_at_60s",
                        "Figure 3B. Cue weighting mirrored at 60 s",
                        "Mean embodiment across operators (5-s moving average) when each operator's cue weighting is mirrored at 60 s (dashed line), for Mechanical Transparency and the UEE without and with drift in its model.",
                        &Curves { letter: "B", title: "Embodiment when cue weighting is mirrored at 60 s".into(), series, shade: None, vline: Some(60.0), y_desc: "embodiment level (0-2)", legend_at: Some((100, 395)) },
                    )?);
            }
        }
    }
    Ok(out)
}

/// Figure 4: the population sweep and the out-of-family gains, where they ran.
fn figures_4(gen: &[ScenarioResult]) -> Result<Vec<Figure>, FigureError> {
    let mut out = Vec::new();
    let sweep: Vec<&ScenarioResult> = gen.iter().filter(|r| r.group.as_deref() == Some("sweep")).collect();
    if !sweep.is_empty() {
        let x = sweep.iter().map(|r| r.population.type_weights().map_or(f64::NAN, |w| w[2])).collect();
        let series = ["UEE", "MT", "Oracle"]
            .iter()
            .map(|n| {
                (
                    look(n),
                    sweep
                        .iter()
                        .map(|r| condition(r, n).map_or((f64::NAN, f64::NAN, f64::NAN), |c| ci(&e60(c))))
                        .collect(),
                )
            })
            .collect();
        out.push(render(
                "fig4a_population_sweep",
                "Figure 4A. Population variety",
                "Embodiment in the last 60 s (mean and 95% CI, 200 operators per point) as the fraction of balanced operators varies, the rest split evenly over the other four types; Mechanical Transparency is recomputed for each population.",
                &Sweep::population(x, series),
            )?);
    }
    let oof: Vec<&ScenarioResult> = gen.iter().filter(|r| r.group.as_deref() == Some("out_of_family")).collect();
    if !oof.is_empty() {
        let rows = oof
            .iter()
            .filter_map(|r| {
                let (u, m, o) = (condition(r, "UEE")?, condition(r, "MT")?, condition(r, "Oracle")?);
                let (pu, po) = (Paired::of(&e60(u), &e60(m)), Paired::of(&e60(o), &e60(m)));
                Some((
                    r.label.clone(),
                    vec![
                        (look("UEE"), pu.diff, pu.ci95[0], pu.ci95[1]),
                        (look("Oracle"), po.diff, po.ci95[0], po.ci95[1]),
                    ],
                ))
            })
            .collect();
        out.push(render(
                "fig4b_out_of_family_gains",
                "Figure 4B. Operators outside the model family",
                "Gain over Mechanical Transparency (mean and 95% CI, 200 operators each) of the UEE and of the Oracle for operators whose cue weighting is continuous or whose match function differs from the one the controller assumes. The controller is unchanged throughout.",
                &Forest { letter: "B", title: "Gain over Mechanical Transparency, embodiment in the last 60 s".into(), rows, reference: None, x_desc: "gain in embodiment (95% CI)", legend_at: (440, 50) },
            )?);
    }
    Ok(out)
}

/// Figures for any experiment (the comparison report): embodiment in the last 60 s by condition
/// for every scenario, and embodiment over time where trajectories were recorded.
pub fn draw_comparison(name: &str, results: &[ScenarioResult]) -> Result<Vec<Figure>, FigureError> {
    let Some(first) = results.first() else { return Ok(Vec::new()) };
    let looks: Vec<Look> = first.conditions.iter().enumerate().map(|(k, c)| generic_look(k, c.name.clone())).collect();
    let series = looks
        .iter()
        .enumerate()
        .map(|(k, l)| {
            (
                l.clone(),
                results
                    .iter()
                    .map(|r| r.conditions.get(k).map_or((f64::NAN, f64::NAN, f64::NAN), |c| ci(&e60(c))))
                    .collect(),
            )
        })
        .collect();
    let categories = results.iter().map(|r| r.label.chars().take(28).collect()).collect();
    let mut out = vec![render(
        &format!("{name}_embodiment_by_condition"),
        &format!("{name}: embodiment by condition"),
        "Embodiment in the last 60 s by condition and scenario (means and 95% CIs).",
        &Grouped {
            letter: "",
            title: format!("{name}: embodiment in the last 60 s"),
            categories,
            series,
            y_range: (0.0, 2.0),
            y_desc: "embodiment, last 60 s",
            zero_line: false,
            legend_at: (660, 330),
        },
    )?];
    for (i, r) in results.iter().enumerate() {
        if r.conditions.iter().any(|c| c.records.is_empty()) {
            continue;
        }
        let series = r
            .conditions
            .iter()
            .zip(&looks)
            .map(|(c, l)| (l.clone(), moving_average(&embodiment_trajectory(c))))
            .collect();
        out.push(render(
            &format!("{name}_scenario{i}_embodiment_over_time"),
            &format!("{name}: {}", r.label),
            "Mean embodiment across operators over the session (5-s moving average).",
            &Curves {
                letter: "",
                title: format!("{}: embodiment over the session", r.label),
                series,
                shade: Some((60.0, 120.0)),
                vline: None,
                y_desc: "embodiment level (0-2)",
                legend_at: None,
            },
        )?);
    }
    Ok(out)
}

/// The figures of an experiment's `[sweep]`: the first compared pair's difference and, with a
/// baseline and an Oracle, the first condition's share of the Oracle's gain, over the first
/// numeric swept key, one line per value of the other keys.
pub fn draw_sweep(name: &str, rows: &[crate::sweep::SweepRow]) -> Result<Vec<Figure>, FigureError> {
    let mut out = Vec::new();
    // One set of figures per `[[scenario]]` the sweep was applied to.
    let mut bases: Vec<&str> = Vec::new();
    for r in rows {
        if !bases.contains(&r.scenario.as_str()) {
            bases.push(&r.scenario);
        }
    }
    for (b, base) in bases.iter().enumerate() {
        let rows: Vec<crate::sweep::SweepRow> = rows.iter().filter(|r| r.scenario == *base).cloned().collect();
        let Some(first) = rows.first() else { continue };
        let suffix = if bases.len() > 1 { format!("_scenario{b}") } else { String::new() };
        let about = if bases.len() > 1 { format!(" ({base})") } else { String::new() };
        let mut figure =
            |file: &str, title: String, y_desc: String, lines: crate::sweep::SweepLines| -> Result<(), FigureError> {
                let series: Vec<(Look, Vec<Ci>)> = lines
                    .lines
                    .iter()
                    .enumerate()
                    .map(|(k, (label, v))| (generic_look(k, label.clone()), v.clone()))
                    .collect();
                let y_range = padded(series.iter().flat_map(|(_, v)| v.iter().flat_map(|c| [c.1, c.2])).chain([0.0]));
                let x_range = padded(lines.x.iter().copied());
                out.push(render(
                    &format!("{name}_{file}{suffix}"),
                    &format!("{name}: {title}"),
                    &format!(
                        "{title} (means and 95% CIs) over {}; one line per value of the other swept keys.",
                        lines.x_key
                    ),
                    &Sweep {
                        letter: "",
                        title,
                        x_desc: lines.x_key.clone(),
                        y_desc,
                        x: lines.x,
                        series,
                        jitter: 0.007 * (x_range.1 - x_range.0),
                        x_range,
                        y_range,
                        // Low on the right, above the axis labels, whatever the number of lines.
                        legend_at: (520, 470 - 25 * lines.lines.len().min(12) as i32),
                    },
                )?);
                Ok(())
            };
        if let Some(c) = first.comparisons.first() {
            let (x, y) = (c.x.clone(), c.y.clone());
            let diff = |r: &crate::sweep::SweepRow| {
                r.comparisons
                    .iter()
                    .find(|d| d.x == x && d.y == y)
                    .map(|d| (d.diff.diff, d.diff.ci95[0], d.diff.ci95[1]))
            };
            if let Some(lines) = crate::sweep::lines(&rows, diff) {
                let title = format!("{x} minus {y}, embodiment in the last 60 s{about}");
                figure("sweep_difference", title, format!("{x} - {y}"), lines)?;
            }
        }
        if let Some(s) = first.share_of_oracle_gain.first() {
            let cond = s.condition.clone();
            let share = |r: &crate::sweep::SweepRow| {
                let v = r.share_of_oracle_gain.iter().find(|s| s.condition == cond)?.share?;
                Some((v, v, v))
            };
            if let Some(lines) = crate::sweep::lines(&rows, share)
                .filter(|l| l.lines.iter().any(|(_, v)| v.iter().any(|p| p.0.is_finite())))
            {
                let title = format!("{cond}: share of the Oracle's gain{about}");
                figure("sweep_share", title, "share of the Oracle's gain".into(), lines)?;
            }
        }
    }
    Ok(out)
}

/// Observed against predicted bin frequencies, one point per setting and bin, a look per
/// modality; on the diagonal where the model predicts what was seen.
struct BinCheckPlot {
    title: String,
    series: Vec<(Look, Vec<(f64, f64)>)>,
}

impl Plot for BinCheckPlot {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> R {
        panel_title(root, "", &self.title)?;
        let area = root.margin(40, 10, 10, 20);
        let mut chart = ChartBuilder::on(&area)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..1f64, 0f64..1f64)
            .map_err(e)?;
        house_style(chart.configure_mesh().x_desc("predicted frequency").y_desc("observed frequency"))
            .draw()
            .map_err(e)?;
        chart
            .draw_series(DashedLineSeries::new(vec![(0.0, 0.0), (1.0, 1.0)], 6, 6, GREY.stroke_width(1)))
            .map_err(e)?;
        for (l, points) in &self.series {
            for p in points {
                root.draw(&mark(l.marker, chart.backend_coord(p), 4, l.color, true)).map_err(e)?;
            }
        }
        let looks: Vec<Look> = self.series.iter().map(|s| s.0.clone()).collect();
        draw_legend(root, (110, 60), &looks)
    }
}

/// The check of a fit: observed against predicted bin frequencies per setting.
pub fn draw_fit_check(fit: &uee_study::fit::Fit) -> Result<Figure, FigureError> {
    let series = uee_study::fit::MODALITIES
        .iter()
        .enumerate()
        .map(|(m, name)| {
            let points = fit.bins.iter().filter(|b| b.modality == m).map(|b| (b.predicted, b.observed)).collect();
            (generic_look(m, (*name).to_string()), points)
        })
        .collect();
    render(
        "fit_bin_frequencies",
        &format!("{}: observed against predicted bin frequencies", fit.label),
        "Each point is one bin of one modality at one applied setting: the share of steps with that bin, against \
         the mean one-step-ahead prediction of the fitted model given each session's steps before.",
        &BinCheckPlot { title: format!("{}: observed against predicted bins", fit.label), series },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use uee_embodiment::SessionRecord;

    fn with_beliefs(beliefs: &[&[f64]]) -> ConditionResult {
        let records = beliefs.iter().map(|b| SessionRecord { belief_true: b.to_vec(), ..Default::default() }).collect();
        ConditionResult { name: "UEE".into(), outcomes: Vec::new(), records }
    }

    #[test]
    fn the_belief_band_is_the_mean_and_interval_over_operators_at_each_step() {
        let band = belief_band(&with_beliefs(&[&[0.2, 0.4, 1.0], &[0.2, 0.8, 0.6]]));
        assert_eq!(band.mean, [0.2, 0.6000000000000001, 0.8]);
        assert_eq!((band.lo[0], band.hi[0]), (0.2, 0.2));
        let h = 1.96 * (0.08f64).sqrt() / 2f64.sqrt();
        assert!((band.hi[1] - band.mean[1] - h).abs() < 1e-12 && (band.mean[1] - band.lo[1] - h).abs() < 1e-12);
        assert!(belief_band(&with_beliefs(&[])).mean.is_empty());
    }

    #[test]
    fn values_by_type_go_to_their_operators_type() {
        let cis = cis_by_type(&[1.0, 2.0, 3.0, 5.0], &[0, 4, 0, 4]);
        assert_eq!(cis.len(), 5);
        assert_eq!((cis[0].0, cis[4].0), (2.0, 3.5));
        assert!(cis[1].0.is_nan() && cis[2].0.is_nan() && cis[3].0.is_nan(), "types with no operators have no mean");
    }
}
