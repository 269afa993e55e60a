//! `[sweep]`: values for any scenario or controller key, combined as a grid (every combination)
//! or zipped (the k-th value of every key together), expanded into one scenario per point of
//! every `[[scenario]]`.
//!
//! ```toml
//! [sweep]
//! combine = "grid"                                         # or "zip"; default "grid"
//! "operator.fixed_noise" = [0.05, 0.25, 0.45]              # a list of values
//! "controllers.UEE.drift" = { from = 0.0, to = 0.02, steps = 5 }   # or evenly spaced numbers
//! ```
//!
//! A swept key is a dotted path into a scenario table (`controllers.NAME....` into the scenario's
//! override of that controller), so whatever a scenario can say a sweep can vary. The point is
//! written into the scenario's label (`base [key=value, ...]`), which identifies it.

use std::ops::Range;

use toml::de::{DeTable, DeValue};
use toml::Spanned;

use super::{get, key_str, merge, Ctx, ExperimentError, MAX_SCENARIOS};
pub use crate::scenario::SweptValue;

/// The keys a sweep may start with (besides `controllers`).
const SCENARIO_KEYS: [&str; 11] = [
    "group",
    "seed",
    "operators",
    "steps",
    "streams",
    "population",
    "operator",
    "change",
    "conditions",
    "record",
    "signals",
];

/// The most values one swept key may take.
const MAX_VALUES: usize = 10_000;

/// A key's values before ranges are parsed: from the file, or a range's numbers as TOML text.
enum Values<'i> {
    Listed(Vec<Spanned<DeValue<'i>>>),
    Range { text: String, count: usize },
}

struct RawAxis<'i> {
    path: Vec<String>,
    span: Range<usize>,
    values: Values<'i>,
}

/// A swept key with its values, ready to expand.
pub(super) struct Axis<'a> {
    path: Vec<String>,
    span: Range<usize>,
    values: Vec<(Spanned<DeValue<'a>>, String)>,
}

/// The parsed `[sweep]` table: its axes before ranges are turned into values.
pub(super) struct Sweep<'i> {
    zip: bool,
    raw: Vec<RawAxis<'i>>,
}

/// A range's number as TOML text, rounded to 12 significant digits so that 0.05 + 0.1 is 0.15.
fn number_text(x: f64) -> String {
    let x: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    let s = format!("{x:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

fn range<'i>(
    ctx: &Ctx,
    t: &DeTable<'i>,
    key: &str,
    span: &Range<usize>,
) -> Result<Option<(String, usize)>, ExperimentError> {
    let names: Vec<&str> = t.iter().map(|(k, _)| key_str(k)).collect();
    if !names.contains(&"from") && !names.contains(&"to") && !names.contains(&"steps") {
        return Ok(None);
    }
    if let Some(other) = names.iter().find(|n| !["from", "to", "steps"].contains(n)) {
        return Err(ctx.error(
            Some(span),
            key,
            format!("unknown key {other:?} in a range; a range is {{ from, to, steps }}"),
        ));
    }
    let num = |name: &str| -> Result<f64, ExperimentError> {
        let v = get(t, name)
            .ok_or_else(|| ctx.error(Some(span), key, format!("a range needs {name}: {{ from, to, steps }}")))?;
        let x = match v.get_ref() {
            DeValue::Integer(i) => i.as_str().parse::<f64>().ok(),
            DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
            _ => None,
        };
        x.filter(|x| x.is_finite())
            .ok_or_else(|| ctx.error(Some(&v.span()), &format!("{key}.{name}"), "must be a finite number"))
    };
    let (from, to) = (num("from")?, num("to")?);
    let steps = num("steps")?;
    if steps.fract() != 0.0 || !(2.0..=MAX_VALUES as f64).contains(&steps) {
        return Err(ctx.error(
            Some(span),
            &format!("{key}.steps"),
            format!("must be a whole number from 2 to {MAX_VALUES}"),
        ));
    }
    let n = steps as usize;
    let values: Vec<String> = (0..n)
        .map(|k| number_text(if k == n - 1 { to } else { from + (to - from) * k as f64 / (n - 1) as f64 }))
        .collect();
    Ok(Some((format!("[{}]", values.join(", ")), n)))
}

fn collect<'i>(
    ctx: &Ctx,
    table: &DeTable<'i>,
    prefix: &[String],
    out: &mut Vec<RawAxis<'i>>,
) -> Result<(), ExperimentError> {
    for (k, v) in table.iter() {
        // `"operator.fixed_noise"` (one quoted key) and `operator.fixed_noise` (nested) alike.
        let mut path = prefix.to_vec();
        path.extend(key_str(k).split('.').map(str::to_string));
        let key = format!("sweep.{}", path.join("."));
        match v.get_ref() {
            DeValue::Array(items) => {
                if items.is_empty() || items.len() > MAX_VALUES {
                    return Err(ctx.error(Some(&v.span()), &key, format!("needs 1 to {MAX_VALUES} values")));
                }
                out.push(RawAxis { path, span: v.span(), values: Values::Listed(items.iter().cloned().collect()) });
            }
            DeValue::Table(t) => match range(ctx, t, &key, &v.span())? {
                Some((text, count)) => {
                    out.push(RawAxis { path, span: v.span(), values: Values::Range { text, count } })
                }
                None => collect(ctx, t, &path, out)?,
            },
            _ => {
                return Err(ctx.error(
                    Some(&v.span()),
                    &key,
                    "a swept key takes a list of values, or a range { from, to, steps }",
                ))
            }
        }
    }
    Ok(())
}

/// Reads `[sweep]`, checking every key against what a scenario can say and the controllers the
/// file defines.
pub(super) fn parse<'i>(
    ctx: &Ctx,
    value: &Spanned<DeValue<'i>>,
    controllers: &DeTable<'i>,
) -> Result<Sweep<'i>, ExperimentError> {
    let DeValue::Table(table) = value.get_ref() else {
        return Err(ctx.error(Some(&value.span()), "sweep", "must be a table: [sweep]"));
    };
    let zip = match get(table, "combine").map(|v| (v.span(), v.get_ref())) {
        None => false,
        Some((_, DeValue::String(s))) if s == "grid" => false,
        Some((_, DeValue::String(s))) if s == "zip" => true,
        Some((span, _)) => return Err(ctx.error(Some(&span), "sweep.combine", "must be \"grid\" or \"zip\"")),
    };
    let mut keys = DeTable::new();
    for (k, v) in table.iter().filter(|(k, _)| key_str(k) != "combine") {
        keys.insert(k.clone(), v.clone());
    }
    let mut raw = Vec::new();
    collect(ctx, &keys, &[], &mut raw)?;
    if raw.is_empty() {
        return Err(ctx.error(
            Some(&value.span()),
            "sweep",
            "sweeps no key; give e.g. \"operator.fixed_noise\" = [0.1, 0.3]",
        ));
    }
    for (k, axis) in raw.iter().enumerate() {
        if raw[..k].iter().any(|earlier| earlier.path == axis.path) {
            let key = format!("sweep.{}", axis.path.join("."));
            return Err(ctx.error(
                Some(&axis.span),
                &key,
                "swept twice (as a quoted key and as a dotted one, say); give each key once",
            ));
        }
    }
    for axis in &raw {
        let key = format!("sweep.{}", axis.path.join("."));
        let first = axis.path[0].as_str();
        if first == "controllers" {
            let name = axis.path.get(1).map(String::as_str).unwrap_or("");
            if get(controllers, name).is_none() || axis.path.len() < 3 {
                let known: Vec<&str> = controllers.iter().map(|(k, _)| key_str(k)).collect();
                return Err(ctx.error(
                    Some(&axis.span),
                    &key,
                    format!("controllers.NAME.KEY with NAME a defined controller ({})", known.join(", ")),
                ));
            }
        } else if !SCENARIO_KEYS.contains(&first) {
            return Err(ctx.error(
                Some(&axis.span),
                &key,
                format!(
                    "unknown key {first:?}; a sweep varies controllers.NAME.KEY or a scenario key: {}",
                    SCENARIO_KEYS.join(", ")
                ),
            ));
        }
    }
    if zip {
        let n = raw[0].len();
        if let Some(other) = raw.iter().find(|a| a.len() != n) {
            return Err(ctx.error(
                Some(&other.span),
                &format!("sweep.{}", other.path.join(".")),
                format!("has {} values; with combine = \"zip\" every key needs the same number ({n})", other.len()),
            ));
        }
    }
    Ok(Sweep { zip, raw })
}

impl RawAxis<'_> {
    fn len(&self) -> usize {
        match &self.values {
            Values::Listed(v) => v.len(),
            Values::Range { count, .. } => *count,
        }
    }
}

impl<'i> Sweep<'i> {
    /// The number of points (saturating).
    pub fn points(&self) -> usize {
        if self.zip {
            self.raw[0].len()
        } else {
            self.raw.iter().fold(1usize, |n, a| n.saturating_mul(a.len()))
        }
    }

    /// The texts of the ranges' values, to be kept alive while the axes are used.
    pub fn range_texts(&self) -> Vec<String> {
        self.raw
            .iter()
            .filter_map(|a| match &a.values {
                Values::Range { text, .. } => Some(text.clone()),
                Values::Listed(_) => None,
            })
            .collect()
    }

    /// The axes, ranges parsed from `texts` (as returned by [`Sweep::range_texts`]).
    pub fn axes<'a>(&self, ctx: &Ctx, texts: &'a [String]) -> Vec<Axis<'a>>
    where
        'i: 'a,
    {
        let mut texts = texts.iter();
        self.raw
            .iter()
            .map(|a| {
                let values = match &a.values {
                    Values::Listed(items) => items
                        .iter()
                        .map(|v| (v.clone(), ctx.text[v.span()].trim().trim_matches('"').to_string()))
                        .collect(),
                    Values::Range { .. } => {
                        let text = texts.next().expect("one text per range");
                        let parsed = DeValue::parse(text).expect("a range's numbers parse");
                        let DeValue::Array(items) = parsed.into_inner() else { unreachable!("a range is an array") };
                        items
                            .into_iter()
                            .map(|v| {
                                let shown = text[v.span()].to_string();
                                (Spanned::new(a.span.clone(), v.into_inner()), shown)
                            })
                            .collect()
                    }
                };
                Axis { path: a.path.clone(), span: a.span.clone(), values }
            })
            .collect()
    }

    /// Every point: for each axis, the index of its value.
    pub fn combinations(&self) -> Vec<Vec<usize>> {
        let lens: Vec<usize> = self.raw.iter().map(RawAxis::len).collect();
        if self.zip {
            return (0..lens[0]).map(|k| vec![k; lens.len()]).collect();
        }
        let mut out = vec![Vec::new()];
        for &n in &lens {
            out = out.into_iter().flat_map(|p| (0..n).map(move |k| [p.clone(), vec![k]].concat())).collect();
        }
        out
    }
}

/// A table holding `value` at `path`.
fn nested<'a>(path: &[String], span: &Range<usize>, value: Spanned<DeValue<'a>>) -> DeTable<'a> {
    let mut table = DeTable::new();
    let (first, rest) = path.split_first().expect("a path has a key");
    let key = Spanned::new(span.clone(), std::borrow::Cow::Owned(first.clone()));
    if rest.is_empty() {
        table.insert(key, value);
    } else {
        table.insert(key, Spanned::new(span.clone(), DeValue::Table(nested(rest, span, value))));
    }
    table
}

/// A scenario table at one point of the sweep, and the point.
pub(super) fn apply<'a>(own: &DeTable<'a>, axes: &[Axis<'a>], point: &[usize]) -> (DeTable<'a>, Vec<SweptValue>) {
    let mut table = own.clone();
    let mut swept = Vec::with_capacity(axes.len());
    for (axis, &k) in axes.iter().zip(point) {
        let (value, shown) = &axis.values[k];
        table = merge(&table, &nested(&axis.path, &axis.span, value.clone()));
        swept.push(SweptValue { key: axis.path.join("."), value: shown.clone(), number: shown.parse().ok() });
    }
    (table, swept)
}

/// Refuses a sweep that would make more scenarios than an experiment may have.
pub(super) fn check_size(ctx: &Ctx, span: Range<usize>, bases: usize, points: usize) -> Result<(), ExperimentError> {
    let total = bases.saturating_mul(points);
    if total > MAX_SCENARIOS {
        return Err(ctx.error(
            Some(&span),
            "sweep",
            format!("{bases} scenarios x {points} points = {total} scenarios; an experiment may have at most {MAX_SCENARIOS}"),
        ));
    }
    Ok(())
}
