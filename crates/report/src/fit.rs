//! What `uee fit` writes: the estimates, the model comparison and each operator's type as
//! tables, observed against predicted bin frequencies as a figure, `fit.json`, the fitted
//! `[controller]` section (`fitted.toml`) and `fit.html`.

use std::io::Write;
use std::path::PathBuf;

use serde::Serialize;
use uee_embodiment::{LiveConfig, Setting};
use uee_study::fit::{Fit, FitOptions, MODALITIES};

use crate::figures::{self, Figure};
use crate::files::FilesError;
use crate::{OutputDir, Table};

/// One row of the model comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComparisonRow {
    pub label: String,
    pub log_likelihood: f64,
    pub parameters: usize,
    pub aic: f64,
    pub bic: f64,
    /// Against the best of the compared models (0 for it).
    pub delta_aic: f64,
    pub delta_bic: f64,
}

/// `fit.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FitFile<'a> {
    pub uee_version: &'static str,
    pub inputs: &'a [String],
    pub options: &'a FitOptions,
    pub fit: &'a Fit,
    pub comparison: Vec<ComparisonRow>,
}

pub fn comparison(fits: &[Fit]) -> Vec<ComparisonRow> {
    let best = |f: fn(&Fit) -> f64| fits.iter().map(f).fold(f64::INFINITY, f64::min);
    let (aic, bic) = (best(|f| f.aic), best(|f| f.bic));
    fits.iter()
        .map(|f| ComparisonRow {
            label: f.label.clone(),
            log_likelihood: f.log_likelihood,
            parameters: f.parameters,
            aic: f.aic,
            bic: f.bic,
            delta_aic: f.aic - aic,
            delta_bic: f.bic - bic,
        })
        .collect()
}

fn num(x: f64, decimals: usize) -> String {
    if x.is_finite() {
        format!("{x:.decimals$}")
    } else {
        "-".into()
    }
}

/// The estimates with their standard errors and 95 % intervals.
pub fn estimates_table(fit: &Fit) -> Table {
    let mut t = Table::new(
        &format!("Estimates: {} ({} sessions, {} steps)", fit.label, fit.sessions, fit.observations),
        &["parameter", "estimate", "SE", "95% CI", "note"],
    );
    for e in &fit.estimates {
        t.row(vec![
            e.key.clone(),
            num(e.value, 4),
            e.se.map_or("-".into(), |s| num(s, 4)),
            e.ci95.map_or("-".into(), |[lo, hi]| format!("[{}, {}]", num(lo, 4), num(hi, 4))),
            e.note.clone().unwrap_or_default(),
        ]);
    }
    t.note = Some(format!(
        "ln L = {:.2}, {} free numbers, AIC {:.1}, BIC {:.1}. Standard errors from the outer product of the operators' \
         scores; an interior interval is symmetric in the optimizer's logit coordinates.",
        fit.log_likelihood, fit.parameters, fit.aic, fit.bic
    ));
    t
}

pub fn comparison_table(rows: &[ComparisonRow]) -> Table {
    let mut t = Table::new("Model comparison", &["model", "ln L", "free", "AIC", "BIC", "dAIC", "dBIC"]);
    for r in rows {
        t.row(vec![
            r.label.clone(),
            num(r.log_likelihood, 2),
            r.parameters.to_string(),
            num(r.aic, 1),
            num(r.bic, 1),
            num(r.delta_aic, 1),
            num(r.delta_bic, 1),
        ]);
    }
    t.note = Some("Each model fitted with the same free parameters; d = difference from the best (lowest).".into());
    t
}

pub fn starts_table(fit: &Fit) -> Table {
    let mut t = Table::new("Optimizer starts", &["start", "ln L", "iterations", "ended"]);
    for (k, s) in fit.starts.iter().enumerate() {
        t.row(vec![k.to_string(), num(s.log_likelihood, 3), s.iterations.to_string(), s.termination.clone()]);
    }
    t
}

pub fn operators_table(fit: &Fit) -> Table {
    let mut t = Table::new("Operators: posterior over types", &["operator", "steps", "ln L", "MAP type", "P(MAP)"]);
    for o in &fit.operators {
        t.row(vec![
            o.operator.clone(),
            o.steps.to_string(),
            num(o.log_likelihood, 2),
            format!("{} (position {})", o.map_type, num(fit.model.types[o.map_type], 2)),
            num(o.type_posterior[o.map_type], 3),
        ]);
    }
    t
}

/// Observed against predicted frequency of every bin at every applied setting.
pub fn bins_table(fit: &Fit) -> Table {
    let mut t = Table::new("Bin frequencies: observed / predicted", &["setting", "steps", "modality", "bins"]);
    let mut rows = fit.bins.iter().peekable();
    while let Some(first) = rows.next() {
        let mut cells = vec![format!("{} / {}", num(first.observed, 3), num(first.predicted, 3))];
        while let Some(b) = rows.next_if(|b| b.setting == first.setting && b.modality == first.modality) {
            cells.push(format!("{} / {}", num(b.observed, 3), num(b.predicted, 3)));
        }
        let s = Setting::from_index(first.setting).map_or(first.setting.to_string(), |s| {
            format!("{} ({} gain, {})", s.index(), s.gain_name(), s.mapping_name())
        });
        t.row(vec![s, first.steps.to_string(), MODALITIES[first.modality].into(), cells.join("  ")]);
    }
    t
}

/// Every table of a fit: the estimates, the comparison (with several fits), the starts, the bin
/// check, the operators.
pub fn tables(fits: &[Fit]) -> Vec<Table> {
    let Some(fit) = fits.first() else { return Vec::new() };
    let mut tables = vec![estimates_table(fit)];
    if fits.len() > 1 {
        tables.push(comparison_table(&comparison(fits)));
    }
    tables.extend([starts_table(fit), bins_table(fit), operators_table(fit)]);
    if !fit.own.is_empty() {
        tables.push(own_table(fit));
    }
    tables
}

/// Each operator's own noise and rates.
pub fn own_table(fit: &Fit) -> Table {
    let keys: Vec<String> = fit.own.first().map_or(Vec::new(), |o| o.estimates.iter().map(|e| e.key.clone()).collect());
    let mut header = vec!["operator", "ln L"];
    header.extend(keys.iter().map(|k| k.rsplit('.').next().unwrap_or(k)));
    let mut t = Table::new("Operators: own noise and rates [95% CI]", &header);
    for o in &fit.own {
        let mut row = vec![o.operator.clone(), num(o.log_likelihood, 2)];
        row.extend(o.estimates.iter().map(|e| match e.ci95 {
            Some([lo, hi]) => format!("{} [{}, {}]", num(e.value, 3), num(lo, 3), num(hi, 3)),
            None => num(e.value, 3),
        }));
        t.row(row);
    }
    t.note = Some(
        "Each operator's session fitted alone, the other parameters held at the pooled estimates; intervals from \
         the observed information of one session."
            .into(),
    );
    t
}

/// The `[controller]` section of a fit: `base` with the fitted model, and the calibration of
/// raw signals if there was one. `uee control --config` takes the file as it is, and so does an
/// experiment file's `[controllers.NAME]` with `kind = "uee"` and `config = "PATH"`.
pub fn fitted_toml(fit: &Fit, base: &LiveConfig, inputs: &[String]) -> String {
    let config = LiveConfig { controller: fit.model.clone().into_controller(base.controller.clone()), ..base.clone() };
    let body = toml::to_string(&config).unwrap_or_else(|e| format!("# not written: {e}\n"));
    format!(
        "# Written by `uee fit` {} from {} session(s) ({} steps): {}.\n# ln L = {:.3}, AIC {:.2}, BIC {:.2}. \
         Take it with `uee control --config FILE`, or in an experiment file as\n# [controllers.NAME] with \
         kind = \"uee\" and config = \"FILE\".\n{body}",
        env!("CARGO_PKG_VERSION"),
        fit.sessions,
        fit.observations,
        inputs.join(", "),
        fit.log_likelihood,
        fit.aic,
        fit.bic
    )
}

/// A finished `uee fit`: what was fitted and how, for its files.
#[derive(Debug, Clone)]
pub struct FitRun<'a> {
    /// `fits[0]` is the fit reported; the others are compared with it.
    pub fits: &'a [Fit],
    pub options: &'a FitOptions,
    /// The configuration fitted from: its other keys (the calibration, the signals) go into
    /// `fitted.toml` as they were.
    pub base: &'a LiveConfig,
    pub inputs: &'a [String],
    /// Shown at the top of `fit.html`.
    pub params: Vec<(String, String)>,
}

/// Everything `uee fit` writes, as one set in `dir`: fit.json, fitted.toml, fit.html and the
/// figure; the estimates (and the comparison) are printed on `log`.
pub fn write_fit(dir: &mut OutputDir, run: &FitRun<'_>, log: &mut dyn Write) -> Result<Vec<PathBuf>, FilesError> {
    let FitRun { fits, options, base, inputs, params } = run.clone();
    let Some(fit) = fits.first() else { return Ok(Vec::new()) };
    let rows = comparison(fits);
    let tables = tables(fits);
    let figure: Figure = figures::draw_fit_check(fit).map_err(FilesError::Figures)?;
    let mut written = Vec::new();
    let file = FitFile { uee_version: env!("CARGO_PKG_VERSION"), inputs, options, fit, comparison: rows };
    written.push(dir.write_json("fit.json", &file)?);
    written.push(dir.write("fitted.toml", fitted_toml(fit, base, inputs).as_bytes())?);
    written.push(dir.write(&format!("figures/{}.svg", figure.name), figure.svg.as_bytes())?);
    written.push(dir.write(&format!("figures/{}.png", figure.name), &figure.png)?);
    let page = crate::html::report(&format!("uee fit: {}", fit.label), &params, &tables, &[figure]);
    written.push(dir.write("fit.html", page.as_bytes())?);
    for t in &tables[..tables.len().min(2)] {
        writeln!(log, "{}", t.to_text())?;
    }
    Ok(written)
}
