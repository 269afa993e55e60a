//! The house style: sizes, the Okabe-Ito palette, each paper condition's look, markers, legends,
//! fonts and the mesh every chart shares.

use std::borrow::Cow;

use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use uee_study::condition::PaperCondition;

use super::{e, R};

pub(super) const WIDTH: u32 = 900;
/// The paper's text width.
pub(super) const TEXT_WIDTH_MM: f64 = 155.0;
pub(super) const FONT: &str = "sans-serif";

// Okabe-Ito.
pub(super) const BLACK_: RGBColor = RGBColor(0, 0, 0);
pub(super) const ORANGE: RGBColor = RGBColor(230, 159, 0);
pub(super) const SKY: RGBColor = RGBColor(86, 180, 233);
pub(super) const GREEN: RGBColor = RGBColor(0, 158, 115);
pub(super) const YELLOW: RGBColor = RGBColor(240, 228, 66);
pub(super) const BLUE: RGBColor = RGBColor(0, 114, 178);
pub(super) const VERMILLION: RGBColor = RGBColor(213, 94, 0);
pub(super) const PURPLE: RGBColor = RGBColor(204, 121, 167);
pub(super) const GREY: RGBColor = RGBColor(120, 120, 120);

#[derive(Clone, Copy, PartialEq)]
pub(super) enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    Cross,
}

/// How a condition looks in every figure.
#[derive(Clone)]
pub(super) struct Look {
    pub(super) color: RGBColor,
    pub(super) dashed: bool,
    pub(super) marker: Marker,
    pub(super) label: Cow<'static, str>,
}

/// Looks for conditions the paper does not name: the palette in turn, alternating line styles.
pub(super) fn generic_look(k: usize, label: String) -> Look {
    const COLORS: [RGBColor; 7] = [BLUE, ORANGE, GREEN, VERMILLION, PURPLE, SKY, BLACK_];
    const MARKERS: [Marker; 5] = [Marker::Circle, Marker::Square, Marker::Triangle, Marker::Diamond, Marker::Cross];
    Look {
        color: COLORS[k % COLORS.len()],
        dashed: k % 2 == 1,
        marker: MARKERS[k % MARKERS.len()],
        label: label.into(),
    }
}

/// The look of each of the paper's conditions in every figure.
pub(super) fn look(condition: PaperCondition) -> Look {
    let l = |color, dashed, marker, label: &'static str| Look { color, dashed, marker, label: label.into() };
    match condition {
        PaperCondition::Mt => l(GREY, true, Marker::Square, "Mechanical Transparency"),
        PaperCondition::Yoked => l(PURPLE, true, Marker::Diamond, "Yoked"),
        PaperCondition::NaivePe => l(VERMILLION, true, Marker::Triangle, "Naive PE"),
        PaperCondition::Uee => l(BLUE, false, Marker::Circle, "UEE"),
        PaperCondition::UeeNoDwell => l(SKY, false, Marker::Circle, "UEE without dwell"),
        PaperCondition::UeeUtility => l(SKY, true, Marker::Diamond, "Expected utility"),
        PaperCondition::Oracle => l(BLACK_, false, Marker::Cross, "Oracle"),
        PaperCondition::Ts => l(ORANGE, false, Marker::Triangle, "Thompson sampling"),
        PaperCondition::Ucb => l(GREEN, false, Marker::Square, "UCB"),
        other => l(YELLOW, false, Marker::Circle, other.name()),
    }
}

pub(super) fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

pub(super) fn style(l: &Look, width: u32) -> ShapeStyle {
    ShapeStyle { color: l.color.to_rgba(), filled: false, stroke_width: width }
}

/// A marker element at a point (data coordinates; the shape in pixels).
pub(super) fn mark<'a, DB: DrawingBackend + 'a, C: Clone + 'a>(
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
pub(super) fn draw_legend<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, corner: (i32, i32), items: &[Look]) -> R {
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

/// Text at a nominal size, scaled so that at the 15.5 cm print width a nominal 14 is about 8 pt.
pub(super) fn caption_font<'a>(size: i32) -> TextStyle<'a> {
    (FONT, f64::from(size) * 1.15).into_font().into()
}

pub(super) fn panel_title<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, letter: &str, title: &str) -> R {
    root.draw(&Text::new(format!("{letter}  {title}"), (12, 8), (FONT, 20).into_font().style(FontStyle::Bold)))
        .map_err(e)
}

/// The label of the category whose unit cell is centred at `v` (ticks sit at every half unit);
/// `reversed` counts categories from the top of a vertical axis.
pub(super) fn centre_label(labels: &[String], v: f64, reversed: bool) -> String {
    if (v - v.floor() - 0.5).abs() > 1e-9 {
        return String::new();
    }
    let k = v.floor() as usize;
    let k = if reversed { labels.len().checked_sub(k + 1) } else { Some(k) };
    k.and_then(|k| labels.get(k).cloned()).unwrap_or_default()
}

/// The house style of every chart's mesh: label and axis fonts, faint minor lines.
pub(super) fn house_style<'a, 'b, 'c, X, Y, XT, YT, DB>(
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
pub(super) fn viridis(t: f64) -> RGBColor {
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
