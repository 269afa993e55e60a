//! Experiments as files (TOML): the schema of `docs/experiments.md`, loaded into [`Scenario`]s and
//! validated before anything runs. Every error names the file, the line, the key and what is
//! allowed.
//!
//! A file has an `[experiment]` header, `[defaults]` that every `[[scenario]]` starts from, and
//! named `[controllers.NAME]`. A scenario's own keys override the defaults (tables merge key by
//! key), and its `[scenario.controllers.NAME]` tables override the named controllers for that
//! scenario only.

use std::borrow::Cow;
use std::ops::Range;

use serde::Deserialize;
use toml::de::{DeTable, DeValue, ValueDeserializer};
use toml::Spanned;
use uee_embodiment::{OperatorSpec, UeeConfig};

mod sweep;
pub use sweep::SweptValue;

pub use crate::condition::ReportKind;
use crate::scenario::{
    ChangeSpec, Condition, ControllerSpec, PilotSpec, PopulationDraw, Recording, Scenario, SignalSource, StreamLayout,
};

/// A loaded experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    pub name: String,
    pub description: String,
    /// How its results are reported: one of the paper's analyses or the comparison report.
    pub report: ReportKind,
    /// Paired comparisons `[x, y]` for the `comparison` report.
    pub compare: Vec<(String, String)>,
    /// For the `comparison` report: the condition gains are measured against (e.g. `MT`) and the
    /// one whose gain is the ceiling (e.g. `Oracle`); each condition's share of it is reported.
    pub baseline: Option<String>,
    pub oracle: Option<String>,
    pub scenarios: Vec<Scenario>,
    /// The files it takes controllers from (`config = "..."`), as read: part of what the
    /// experiment is, so that a shard carries them and a merge compares them.
    pub included: Vec<IncludedFile>,
}

/// A file an experiment takes a controller from: its path as the experiment writes it, and its
/// text as read when the experiment was loaded.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IncludedFile {
    pub path: String,
    pub text: String,
}

/// A problem in an experiment file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{origin}{}: {key}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct ExperimentError {
    pub origin: String,
    pub line: Option<usize>,
    pub key: String,
    pub message: String,
}

pub use crate::scenario::{ScenarioProblem, MAX_OPERATORS, MAX_STEPS, MAX_TYPES};
/// An experiment file's size and its number of scenarios: beyond them the file alone would take
/// gigabytes to hold.
pub const MAX_FILE_BYTES: usize = 4 << 20;
pub const MAX_SCENARIOS: usize = 100_000;

struct Ctx<'a> {
    text: &'a str,
    origin: &'a str,
    /// Where the included files come from: `None` from disk (beside the experiment file),
    /// `Some` as a shard carries them.
    given: Option<&'a [IncludedFile]>,
    /// The included files read so far, each path once.
    included: std::cell::RefCell<Vec<IncludedFile>>,
}

impl<'a> Ctx<'a> {
    fn new(text: &'a str, origin: &'a str, given: Option<&'a [IncludedFile]>) -> Self {
        Self { text, origin, given, included: Default::default() }
    }
}

impl Ctx<'_> {
    fn line(&self, span: &Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())].bytes().filter(|&b| b == b'\n').count() + 1
    }

    fn error(&self, span: Option<&Range<usize>>, key: &str, message: impl Into<String>) -> ExperimentError {
        ExperimentError {
            origin: self.origin.to_string(),
            line: span.map(|s| self.line(s)),
            key: key.to_string(),
            message: message.into(),
        }
    }

    /// Deserializes a value, reporting the innermost span the deserializer knows (and the key
    /// whose value it is), else the value's.
    fn de<T: for<'de> Deserialize<'de>>(&self, value: &Spanned<DeValue<'_>>, key: &str) -> Result<T, ExperimentError> {
        let owned = Spanned::new(value.span(), value.get_ref().clone());
        T::deserialize(ValueDeserializer::from(owned)).map_err(|e| {
            let span = e.span().unwrap_or_else(|| value.span());
            let key = match path_of_span(value, &span) {
                Some(path) if !path.is_empty() => format!("{key}: {path}"),
                _ => key.to_string(),
            };
            self.error(Some(&span), &key, plain(e.message()))
        })
    }
}

/// Serde's type names in words a user knows.
fn plain(message: &str) -> String {
    message
        .replace("expected usize", "expected a non-negative integer")
        .replace("expected u64", "expected a non-negative integer")
        .replace("expected f64", "expected a number")
        .replace("expected a boolean", "expected true or false")
}

fn key_str<'a>(k: &'a Spanned<Cow<'_, str>>) -> &'a str {
    k.get_ref().as_ref()
}

fn get<'a, 'i>(table: &'a DeTable<'i>, name: &str) -> Option<&'a Spanned<DeValue<'i>>> {
    table.iter().find(|(k, _)| key_str(k) == name).map(|(_, v)| v)
}

/// A copy of the table without one key.
fn without<'i>(table: &DeTable<'i>, name: &str) -> DeTable<'i> {
    let mut out = DeTable::new();
    for (k, v) in table.iter().filter(|(k, _)| key_str(k) != name) {
        out.insert(k.clone(), v.clone());
    }
    out
}

/// Deep merge: tables merge key by key; anything else in `over` replaces `base`.
fn merge<'i>(base: &DeTable<'i>, over: &DeTable<'i>) -> DeTable<'i> {
    let mut out = base.clone();
    for (k, v) in over.iter() {
        let existing = out.iter_mut().find(|(ok, _)| key_str(ok) == key_str(k)).map(|(_, ov)| ov);
        match (existing, v.get_ref()) {
            (Some(slot), DeValue::Table(t)) if matches!(slot.get_ref(), DeValue::Table(_)) => {
                let DeValue::Table(b) = slot.get_ref() else { unreachable!() };
                let merged = merge(b, t);
                *slot = Spanned::new(v.span(), DeValue::Table(merged));
            }
            (Some(slot), _) => *slot = v.clone(),
            (None, _) => {
                out.insert(k.clone(), v.clone());
            }
        }
    }
    out
}

fn as_table<'a, 'i>(ctx: &Ctx, v: &'a Spanned<DeValue<'i>>, key: &str) -> Result<&'a DeTable<'i>, ExperimentError> {
    match v.get_ref() {
        DeValue::Table(t) => Ok(t),
        _ => Err(ctx.error(Some(&v.span()), key, "must be a table")),
    }
}

/// The dotted path of the key or value with this span inside a value, if any.
fn path_of_span(value: &Spanned<DeValue<'_>>, span: &Range<usize>) -> Option<String> {
    if let DeValue::Table(t) = value.get_ref() {
        for (k, v) in t.iter() {
            if &k.span() == span || &v.span() == span {
                return Some(key_str(k).to_string());
            }
            if v.span().start <= span.start && span.end <= v.span().end {
                if let Some(inner) = path_of_span(v, span) {
                    return Some(format!("{}.{inner}", key_str(k)));
                }
            }
        }
    }
    None
}

/// The span of the value at a dotted path in a table, if present.
fn span_at(table: &DeTable<'_>, path: &[&str]) -> Option<Range<usize>> {
    let (first, rest) = path.split_first()?;
    let v = get(table, first)?;
    if rest.is_empty() {
        return Some(v.span());
    }
    match v.get_ref() {
        DeValue::Table(t) => span_at(t, rest).or(Some(v.span())),
        _ => Some(v.span()),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Header {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default = "default_report")]
    report: String,
    #[serde(default)]
    compare: Vec<(String, String)>,
    #[serde(default)]
    baseline: Option<String>,
    #[serde(default)]
    oracle: Option<String>,
}

/// The longest experiment name: it names files (`figures/NAME_....svg`) and SLURM jobs.
pub const MAX_NAME_CHARS: usize = 64;

/// An experiment's name, checked before any work: it becomes part of file names, so it is 1 to
/// [`MAX_NAME_CHARS`] ASCII letters, digits, `-`, `_` and `.`, and does not start with `.`.
pub fn check_name(name: &str) -> Result<(), String> {
    if name.is_empty() || name.len() > MAX_NAME_CHARS {
        return Err(format!("{} characters; allowed: 1 to {MAX_NAME_CHARS}", name.chars().count()));
    }
    if name.starts_with('.') || !name.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)) {
        return Err(format!("{name:?}: names files, so letters, digits, - _ and . only, not starting with ."));
    }
    Ok(())
}

fn default_report() -> String {
    "comparison".into()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFields {
    #[serde(default)]
    id: Option<String>,
    label: String,
    #[serde(default)]
    group: Option<String>,
    seed: u64,
    operators: usize,
    #[serde(default = "default_steps")]
    steps: usize,
    #[serde(default = "default_streams")]
    streams: StreamLayout,
    #[serde(default = "default_population")]
    population: PopulationDraw,
    #[serde(default)]
    operator: OperatorSpec,
    #[serde(default)]
    change: Option<ChangeSpec>,
    conditions: Vec<String>,
    #[serde(default)]
    record: Recording,
    #[serde(default)]
    pilot: Option<PilotSpec>,
    #[serde(default)]
    signals: SignalSource,
}

fn default_steps() -> usize {
    uee_embodiment::SESSION_STEPS
}

fn default_streams() -> StreamLayout {
    StreamLayout::main()
}

fn default_population() -> PopulationDraw {
    PopulationDraw::UniformTypes
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NoFields {}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FixedFields {
    setting: uee_embodiment::Setting,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct YokedFields {
    source: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct UcbFields {
    #[serde(default = "default_ucb_c")]
    c: f64,
}

fn default_ucb_c() -> f64 {
    0.1
}

const KINDS: &str = "uee, mechanical_transparency, oracle, fixed, yoked, thompson, ucb";

fn controller(ctx: &Ctx, name: &str, value: &Spanned<DeValue<'_>>) -> Result<ControllerSpec, ExperimentError> {
    let key = format!("controllers.{name}");
    let table = as_table(ctx, value, &key)?;
    let kind_value = get(table, "kind")
        .ok_or_else(|| ctx.error(Some(&value.span()), &key, format!("needs a kind: one of {KINDS}")))?;
    let kind = match kind_value.get_ref() {
        DeValue::String(s) => s.to_string(),
        _ => {
            return Err(ctx.error(Some(&kind_value.span()), &format!("{key}.kind"), format!("must be one of {KINDS}")))
        }
    };
    let rest = Spanned::new(value.span(), DeValue::Table(without(table, "kind")));
    Ok(match kind.as_str() {
        "uee" if get(table, "config").is_some() => ControllerSpec::Uee(Box::new(controller_file(ctx, &key, table)?)),
        "uee" => match get(table, "model").map(|m| (m.span(), m.get_ref())) {
            // `model = "fitted"`: the model comes from the scenario's pilot.
            Some((_, DeValue::String(m))) if m.as_ref() == "fitted" => {
                let rest = Spanned::new(value.span(), DeValue::Table(without(&without(table, "kind"), "model")));
                ControllerSpec::FittedUee(Box::new(ctx.de::<UeeConfig>(&rest, &key)?))
            }
            Some((span, DeValue::String(_))) => {
                return Err(ctx.error(
                    Some(&span),
                    &format!("{key}.model"),
                    "must be \"fitted\" (fitted to the scenario's pilot) or a table of the operator model",
                ))
            }
            _ => ControllerSpec::Uee(Box::new(ctx.de::<UeeConfig>(&rest, &key)?)),
        },
        "mechanical_transparency" | "oracle" | "thompson" => {
            ctx.de::<NoFields>(&rest, &key)?;
            match kind.as_str() {
                "mechanical_transparency" => ControllerSpec::MechanicalTransparency,
                "oracle" => ControllerSpec::Oracle,
                _ => ControllerSpec::Thompson,
            }
        }
        "fixed" => ControllerSpec::Fixed { setting: ctx.de::<FixedFields>(&rest, &key)?.setting },
        "yoked" => ControllerSpec::Yoked { source: ctx.de::<YokedFields>(&rest, &key)?.source },
        "ucb" => {
            let c = ctx.de::<UcbFields>(&rest, &key)?.c;
            if !(c.is_finite() && c >= 0.0) {
                let span = span_at(table, &["c"]);
                return Err(ctx.error(
                    span.as_ref(),
                    &format!("{key}.c"),
                    format!("must be a non-negative number, got {c}"),
                ));
            }
            ControllerSpec::Ucb { c }
        }
        other => {
            return Err(ctx.error(
                Some(&kind_value.span()),
                &format!("{key}.kind"),
                format!("unknown kind {other:?}; allowed: {KINDS}"),
            ))
        }
    })
}

/// `config = "fitted.toml"`: the `[controller]` of a `uee control --config` file (what `uee fit`
/// writes), as it is. A relative path is taken from the experiment file's folder.
fn controller_file(ctx: &Ctx, key: &str, table: &DeTable<'_>) -> Result<UeeConfig, ExperimentError> {
    let value = get(table, "config").ok_or_else(|| ctx.error(None, key, "needs config"))?;
    let span = value.span();
    let DeValue::String(path) = value.get_ref() else {
        return Err(ctx.error(Some(&span), &format!("{key}.config"), "must be the path of a controller file (TOML)"));
    };
    if let Some((k, _)) = table.iter().find(|(k, _)| !["kind", "config"].contains(&key_str(k))) {
        return Err(ctx.error(
            Some(&k.span()),
            &format!("{key}.{}", key_str(k)),
            "a controller from config = \"...\" is taken as it is: no other keys beside kind and config",
        ));
    }
    let text =
        included_text(ctx, path.as_ref()).map_err(|why| ctx.error(Some(&span), &format!("{key}.config"), why))?;
    let shown = path.as_ref();
    let file: uee_embodiment::LiveConfig = toml::from_str(&text).map_err(|e| {
        ctx.error(Some(&span), &format!("{key}.config"), format!("{shown}: {}", e.to_string().trim_end()))
    })?;
    Ok(file.controller)
}

/// The text of the included file `path` (as written): as given, or read from disk (a relative
/// path from the experiment file's folder), and recorded.
fn included_text(ctx: &Ctx, path: &str) -> Result<String, String> {
    if let Some(f) = ctx.included.borrow().iter().find(|f| f.path == path) {
        return Ok(f.text.clone());
    }
    let text = match ctx.given {
        Some(given) => given
            .iter()
            .find(|f| f.path == path)
            .map(|f| f.text.clone())
            .ok_or_else(|| format!("{path} is not among the files the shards carry"))?,
        None => {
            let given = std::path::Path::new(path);
            let origin = std::path::Path::new(ctx.origin);
            let resolved = match origin.parent() {
                Some(dir) if given.is_relative() && origin.is_file() => dir.join(given),
                _ => given.to_path_buf(),
            };
            let meta = std::fs::metadata(&resolved).map_err(|e| format!("cannot read {}: {e}", resolved.display()))?;
            if !meta.is_file() || meta.len() > MAX_FILE_BYTES as u64 {
                return Err(format!(
                    "{}: not a controller file (a regular file of at most {MAX_FILE_BYTES} bytes)",
                    resolved.display()
                ));
            }
            std::fs::read_to_string(&resolved).map_err(|e| format!("cannot read {}: {e}", resolved.display()))?
        }
    };
    ctx.included.borrow_mut().push(IncludedFile { path: path.to_string(), text: text.clone() });
    Ok(text)
}

/// The line (1-based) of the value at a dotted key path in TOML text, or of the deepest table
/// on the path that exists; `None` if the text does not parse or the first key is absent.
pub fn line_of_key(text: &str, path: &[&str]) -> Option<usize> {
    let root = DeTable::parse(text).ok()?;
    let span = span_at(root.get_ref(), path)?;
    Some(Ctx::new(text, "", None).line(&span))
}

/// Loads an experiment from TOML text; `origin` names it in errors (a path).
pub fn load(text: &str, origin: &str) -> Result<Experiment, ExperimentError> {
    load_in(Ctx::new(text, origin, None))
}

/// Loads an experiment from TOML text with its included files as given (as a shard carries
/// them), not from disk: the experiment the shards were run with, wherever the merge runs.
pub fn load_with(text: &str, origin: &str, included: &[IncludedFile]) -> Result<Experiment, ExperimentError> {
    load_in(Ctx::new(text, origin, Some(included)))
}

fn load_in(ctx: Ctx<'_>) -> Result<Experiment, ExperimentError> {
    let text = ctx.text;
    if text.len() > MAX_FILE_BYTES {
        return Err(ctx.error(
            None,
            "file",
            format!("{} bytes; an experiment file may have at most {MAX_FILE_BYTES} bytes", text.len()),
        ));
    }
    let root = DeTable::parse(text).map_err(|e| {
        let span = e.span();
        ctx.error(span.as_ref(), "syntax", e.message().to_string())
    })?;
    let root_span = root.span();
    let root = root.into_inner();
    for (k, _) in root.iter() {
        if !["experiment", "defaults", "controllers", "scenario", "sweep"].contains(&key_str(k)) {
            return Err(ctx.error(
                Some(&k.span()),
                key_str(k),
                "unknown key; allowed at the top: experiment, defaults, controllers, scenario, sweep",
            ));
        }
    }
    let header_value = get(&root, "experiment")
        .ok_or_else(|| ctx.error(Some(&root_span), "experiment", "missing [experiment] table with at least a name"))?;
    let header: Header = ctx.de(header_value, "experiment")?;
    if let Err(why) = check_name(&header.name) {
        let span = span_at(as_table(&ctx, header_value, "experiment")?, &["name"]);
        return Err(ctx.error(span.as_ref(), "experiment.name", why));
    }
    let Some(report) = ReportKind::parse(&header.report) else {
        let span = span_at(as_table(&ctx, header_value, "experiment")?, &["report"]);
        let allowed: Vec<&str> = ReportKind::ALL.iter().map(|k| k.name()).collect();
        return Err(ctx.error(
            span.as_ref(),
            "experiment.report",
            format!("unknown report {:?}; allowed: {}", header.report, allowed.join(", ")),
        ));
    };
    let empty = DeTable::new();
    let defaults = match get(&root, "defaults") {
        Some(v) => as_table(&ctx, v, "defaults")?.clone(),
        None => empty.clone(),
    };
    let controllers = match get(&root, "controllers") {
        Some(v) => as_table(&ctx, v, "controllers")?.clone(),
        None => empty.clone(),
    };
    let scenario_values: Vec<Spanned<DeValue>> = match get(&root, "scenario").map(|v| (v.span(), v.get_ref())) {
        Some((_, DeValue::Array(items))) => items.iter().cloned().collect(),
        Some((span, _)) => return Err(ctx.error(Some(&span), "scenario", "must be an array of tables: [[scenario]]")),
        None => {
            return Err(ctx.error(Some(&root_span), "scenario", "no [[scenario]]: an experiment needs at least one"))
        }
    };

    if scenario_values.len() > MAX_SCENARIOS {
        return Err(ctx.error(
            None,
            "scenario",
            format!("{} scenarios; an experiment may have at most {MAX_SCENARIOS}", scenario_values.len()),
        ));
    }
    let scenarios = expand_scenarios(&ctx, &scenario_values, get(&root, "sweep"), &defaults, &controllers)?;
    check_reports(&ctx, report, &header, header_value, &scenarios)?;
    Ok(Experiment {
        name: header.name,
        description: header.description,
        report,
        compare: header.compare,
        baseline: header.baseline,
        oracle: header.oracle,
        scenarios,
        included: ctx.included.take(),
    })
}

/// Every scenario at every point of the sweep (one point, none swept, without a sweep), in file
/// order then point order; ids are unique.
fn expand_scenarios(
    ctx: &Ctx<'_>,
    scenario_values: &[Spanned<DeValue<'_>>],
    sweep_value: Option<&Spanned<DeValue<'_>>>,
    defaults: &DeTable<'_>,
    controllers: &DeTable<'_>,
) -> Result<Vec<Scenario>, ExperimentError> {
    let sweep = match sweep_value {
        Some(v) => {
            let parsed = sweep::parse(ctx, v, controllers)?;
            sweep::check_size(ctx, v.span(), scenario_values.len(), parsed.points())?;
            Some(parsed)
        }
        None => None,
    };
    let range_texts = sweep.as_ref().map(|s| s.range_texts()).unwrap_or_default();
    let axes = sweep.as_ref().map(|s| s.axes(ctx, &range_texts)).unwrap_or_default();
    let combinations = sweep.as_ref().map_or_else(|| vec![Vec::new()], |s| s.combinations());
    let mut scenarios = Vec::with_capacity(scenario_values.len() * combinations.len());
    for (n, value) in scenario_values.iter().enumerate() {
        let key = format!("scenario[{n}]");
        let base = as_table(ctx, value, &key)?;
        for point in &combinations {
            let (own, swept) = sweep::apply(base, &axes, point);
            let own = &own;
            let (scenario, id_field) = scenario_at_point(ctx, &key, value, own, swept, defaults, controllers)?;
            if scenarios.iter().any(|s: &Scenario| s.id == scenario.id) {
                return Err(ctx.error(
                    span_at(own, &[id_field]).as_ref(),
                    &format!("scenario {:?}.{id_field}", scenario.id),
                    "is the id of another scenario (scenarios without an `id` are named by their label)",
                ));
            }
            // Results are keyed by label in per_operator.json and in Python's outcomes.
            if scenarios.iter().any(|s: &Scenario| s.label == scenario.label) {
                return Err(ctx.error(
                    span_at(own, &["label"]).as_ref(),
                    &format!("scenario {:?}.label", scenario.label),
                    "is the label of another scenario; labels name the results and must differ",
                ));
            }
            scenarios.push(scenario);
        }
    }
    Ok(scenarios)
}

/// The conditions of a scenario: each name's controller, parsed and built once to check it.
fn scenario_conditions(
    ctx: &Ctx<'_>,
    key: &str,
    names: &[String],
    scenario_controllers: &DeTable<'_>,
    merged: &DeTable<'_>,
) -> Result<Vec<Condition>, ExperimentError> {
    let mut conditions = Vec::with_capacity(names.len());
    for (c, name) in names.iter().enumerate() {
        let spec = match get(scenario_controllers, name) {
            Some(v) => controller(ctx, name, v)?,
            None => {
                let span = span_at(merged, &["conditions"]);
                let known: Vec<&str> = scenario_controllers.iter().map(|(k, _)| key_str(k)).collect();
                return Err(ctx.error(
                    span.as_ref(),
                    &format!("{key}: conditions[{c}]"),
                    format!("no controller named {name:?}; defined: {}", known.join(", ")),
                ));
            }
        };
        if let ControllerSpec::Yoked { source } = &spec {
            if !names.contains(source) || source == name {
                let span = span_at(scenario_controllers, &[name, "source"]);
                return Err(ctx.error(
                    span.as_ref(),
                    &format!("controllers.{name}.source"),
                    format!(
                        "replays {source:?}, which is not another condition of {key}; its conditions: {}",
                        names.join(", ")
                    ),
                ));
            }
        }
        if let Some(config) = spec.uee_config() {
            if let Err(e) = config.build() {
                let (path, why) = match &e {
                    uee_embodiment::ControllerError::Config { field, why } => {
                        (vec![name.as_str(), *field], why.clone())
                    }
                    other => (vec![name.as_str()], other.to_string()),
                };
                let span = span_at(scenario_controllers, &path);
                return Err(ctx.error(span.as_ref(), &format!("controllers.{}", path.join(".")), why));
            }
        }
        conditions.push(Condition { name: name.clone(), controller: spec });
    }
    Ok(conditions)
}

/// One scenario at one point of the sweep: the defaults, the scenario's own keys and the swept
/// values merged, parsed, its conditions built and the whole checked; with the key that names it
/// (`id`, or `label` without one).
fn scenario_at_point(
    ctx: &Ctx<'_>,
    key: &str,
    value: &Spanned<DeValue<'_>>,
    own: &DeTable<'_>,
    swept: Vec<SweptValue>,
    defaults: &DeTable<'_>,
    controllers: &DeTable<'_>,
) -> Result<(Scenario, &'static str), ExperimentError> {
    let merged = merge(defaults, &without(own, "controllers"));
    let scenario_controllers = match get(own, "controllers") {
        Some(v) => merge(controllers, as_table(ctx, v, &format!("{key}.controllers"))?),
        None => controllers.clone(),
    };
    let f: ScenarioFields = ctx.de(&Spanned::new(value.span(), DeValue::Table(merged.clone())), key)?;
    let at_point = |name: &str| {
        if swept.is_empty() {
            name.to_string()
        } else {
            let point: Vec<String> = swept.iter().map(|v| format!("{}={}", v.key, v.value)).collect();
            format!("{name} [{}]", point.join(", "))
        }
    };
    let (id, label) = (at_point(f.id.as_deref().unwrap_or(&f.label)), at_point(&f.label));
    let key = format!("scenario {id:?}");
    if id.trim().is_empty() {
        let field = if f.id.is_some() { "id" } else { "label" };
        return Err(ctx.error(span_at(own, &[field]).as_ref(), &format!("{key}.{field}"), "must not be empty"));
    }
    let conditions = scenario_conditions(ctx, &key, &f.conditions, &scenario_controllers, &merged)?;
    let scenario = Scenario {
        id,
        label,
        sweep: swept,
        group: f.group,
        seed: f.seed,
        operators: f.operators,
        steps: f.steps,
        streams: f.streams,
        population: f.population,
        operator: f.operator,
        change: f.change,
        conditions,
        recording: f.record,
        pilot: f.pilot,
        signals: f.signals.0,
    };
    if let Err(ScenarioProblem { path, why }) = scenario.check() {
        let p: Vec<&str> = path.iter().map(String::as_str).collect();
        let span = span_at(&merged, &p).unwrap_or(value.span());
        return Err(ctx.error(Some(&span), &format!("{key}: {}", path.join(".")), why));
    }
    Ok((scenario, if f.id.is_some() { "id" } else { "label" }))
}

/// What the experiment's report and comparisons need of every scenario.
fn check_reports(
    ctx: &Ctx<'_>,
    report: ReportKind,
    header: &Header,
    header_value: &Spanned<DeValue<'_>>,
    scenarios: &[Scenario],
) -> Result<(), ExperimentError> {
    if let Some(needs) = report.needs() {
        for s in scenarios {
            if let Some(missing) = needs.iter().map(|c| c.name()).find(|n| s.condition_index(n).is_none()) {
                let span = span_at(as_table(ctx, header_value, "experiment")?, &["report"]);
                return Err(ctx.error(
                    span.as_ref(),
                    "experiment.report",
                    format!(
                        "the \"{report}\" report needs the conditions {}; scenario {:?} has no {missing:?} (use report = \"comparison\" for other conditions)",
                        needs.iter().map(|c| c.name()).collect::<Vec<_>>().join(", "),
                        s.label
                    ),
                ));
            }
        }
    }
    let named = header.baseline.iter().chain(header.oracle.iter());
    for (x, y) in header.compare.iter().map(|(x, y)| (x, y)).chain(named.map(|n| (n, n))) {
        for name in [x, y] {
            if !scenarios.iter().all(|s| s.condition_index(name).is_some()) {
                let span = span_at(as_table(ctx, header_value, "experiment")?, &["compare"]);
                return Err(ctx.error(
                    span.as_ref(),
                    "experiment.compare",
                    format!("{name:?} (in compare, baseline or oracle) is not a condition of every scenario"),
                ));
            }
        }
    }
    Ok(())
}
