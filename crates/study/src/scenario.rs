//! An experiment as data: who the operators are, how their streams are laid out, and which
//! controllers they meet (SPEC section 6). One [`Scenario`] is one population run under a list of
//! conditions; an analysis is a list of scenarios.

use uee_embodiment::signals::RawSignals;
use uee_embodiment::{
    mechanical_transparency, CueWeighting, MatchFunction, OperatorSpec, PopulationModel, Rates, UeeConfig,
    TYPE_POSITIONS,
};
use uee_rng::{Generator, RandomError};

pub use crate::fit::PilotSpec;

/// One element of a stream's entropy list: `rng(seed, i, 0)` is `[Seed, Operator, Const(0)]`.
/// In files: `"seed"`, `"label_hash"`, `"operator"` or a non-negative integer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamKey {
    /// The scenario's seed.
    Seed,
    /// `crc32(label, UTF-8) % 1_000_000`.
    LabelHash,
    /// The operator's index.
    Operator,
    /// A fixed integer.
    Const(u64),
}

impl serde::Serialize for StreamKey {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Self::Seed => s.serialize_str("seed"),
            Self::LabelHash => s.serialize_str("label_hash"),
            Self::Operator => s.serialize_str("operator"),
            Self::Const(c) => s.serialize_u64(*c),
        }
    }
}

impl<'de> serde::Deserialize<'de> for StreamKey {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = StreamKey;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"seed\", \"label_hash\", \"operator\" or a non-negative integer")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<StreamKey, E> {
                match v {
                    "seed" => Ok(StreamKey::Seed),
                    "label_hash" => Ok(StreamKey::LabelHash),
                    "operator" => Ok(StreamKey::Operator),
                    other => Err(E::invalid_value(serde::de::Unexpected::Str(other), &self)),
                }
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<StreamKey, E> {
                Ok(StreamKey::Const(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<StreamKey, E> {
                u64::try_from(v)
                    .map(StreamKey::Const)
                    .map_err(|_| E::invalid_value(serde::de::Unexpected::Signed(v), &self))
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// The entropy lists of the three streams each operator uses. In files: a preset name (`"main"`,
/// `"robustness"`, `"labelled"`) or a table `{ population = [...], operator = [...], bandit = [...] }`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StreamLayout {
    /// Draws the operator's type or position (and a mirrored type).
    pub population: Vec<StreamKey>,
    /// The operator's own stream, a fresh copy for every condition (paired design).
    pub operator: Vec<StreamKey>,
    /// The bandits' stream.
    pub bandit: Vec<StreamKey>,
}

impl StreamLayout {
    /// Main experiment and ablation: `rng(seed, i)`, `rng(seed, i, 0)`, `rng(seed, i, 7)`.
    pub fn main() -> Self {
        use StreamKey::*;
        Self {
            population: vec![Seed, Operator],
            operator: vec![Seed, Operator, Const(0)],
            bandit: vec![Seed, Operator, Const(7)],
        }
    }

    /// Robustness: `rng(seed, i)` and `rng(seed, i, 1)`.
    pub fn robustness() -> Self {
        use StreamKey::*;
        Self {
            population: vec![Seed, Operator],
            operator: vec![Seed, Operator, Const(1)],
            bandit: vec![Seed, Operator, Const(7)],
        }
    }

    /// Out-of-family and sweep: `rng(seed, h, i)` and `rng(seed, h, i, 1)`.
    pub fn labelled() -> Self {
        use StreamKey::*;
        Self {
            population: vec![Seed, LabelHash, Operator],
            operator: vec![Seed, LabelHash, Operator, Const(1)],
            bandit: vec![Seed, LabelHash, Operator, Const(7)],
        }
    }
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct StreamTable {
    population: Vec<StreamKey>,
    operator: Vec<StreamKey>,
    #[serde(default = "default_bandit_keys")]
    bandit: Vec<StreamKey>,
}

fn default_bandit_keys() -> Vec<StreamKey> {
    StreamLayout::main().bandit
}

impl StreamLayout {
    /// A preset by name.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "main" => Some(Self::main()),
            "robustness" => Some(Self::robustness()),
            "labelled" => Some(Self::labelled()),
            _ => None,
        }
    }
}

impl<'de> serde::Deserialize<'de> for StreamLayout {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = StreamLayout;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"main\", \"robustness\", \"labelled\" or a table { population, operator, bandit }")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<StreamLayout, E> {
                StreamLayout::preset(v).ok_or_else(|| E::invalid_value(serde::de::Unexpected::Str(v), &self))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<StreamLayout, A::Error> {
                let t: StreamTable =
                    serde::Deserialize::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(StreamLayout { population: t.population, operator: t.operator, bandit: t.bandit })
            }
        }
        d.deserialize_any(Visitor)
    }
}

/// How each operator's cue weighting is drawn from its population stream.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PopulationDraw {
    /// One of the five types, `integers(5)`.
    UniformTypes,
    /// A type with the given weights, `choice(5, p = weights)`.
    WeightedTypes { weights: Vec<f64> },
    /// A fraction `p` balanced, the rest split evenly over the other four types (the sweep):
    /// `choice(5, p = ((1-p)/4, (1-p)/4, p, (1-p)/4, (1-p)/4))`.
    BalancedFraction { p: f64 },
    /// A position on [-1, 1], `uniform(-1, 1)`.
    Continuous,
}

impl PopulationDraw {
    /// The type weights of a typed population (None for continuous positions).
    pub fn type_weights(&self) -> Option<Vec<f64>> {
        match self {
            Self::UniformTypes => Some(vec![0.2; 5]),
            Self::WeightedTypes { weights } => Some(weights.clone()),
            Self::BalancedFraction { p } => {
                let q = (1.0 - p) / 4.0;
                Some(vec![q, q, *p, q, q])
            }
            Self::Continuous => None,
        }
    }

    /// Draws one operator's type or position from its population stream (SPEC section 6).
    pub fn draw(&self, r: &mut Generator) -> Result<CueWeighting, RandomError> {
        Ok(match self {
            Self::UniformTypes => CueWeighting::Type(r.integers(5)? as usize),
            Self::WeightedTypes { .. } | Self::BalancedFraction { .. } => {
                CueWeighting::Type(r.choice_p(&self.type_weights().unwrap_or_default())?)
            }
            Self::Continuous => CueWeighting::Continuous(r.uniform(-1.0, 1.0)),
        })
    }

    /// The population as weighted positions, for the Mechanical Transparency setting: the five
    /// types with their weights, or a grid of 41 equally spaced positions for continuous operators.
    pub fn weighted_positions(&self) -> Vec<(f64, f64)> {
        match self.type_weights() {
            Some(w) => TYPE_POSITIONS.iter().zip(w).map(|(&p, w)| (p, w)).collect(),
            None => uee_embodiment::type_grid(41).into_iter().map(|p| (p, 1.0 / 41.0)).collect(),
        }
    }
}

/// A change of cue weighting during the session.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ChangeSpec {
    /// At step `at` each type becomes its mirror `4 - w`; balanced operators become a random
    /// extreme, `choice([0, 4])` drawn next from the population stream.
    Mirror { at: usize },
}

/// A controller, as data. Files are read by the experiment loader's own `kind` parser (which keeps
/// each key's TOML span for its messages), so this type only serializes (for `--dry-run` and the
/// results), in that same schema: `kind` and the controller's keys.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ControllerSpec {
    /// The population's Mechanical Transparency setting.
    MechanicalTransparency,
    /// The Oracle setting for each operator's (initial) position.
    Oracle,
    /// One setting for everyone.
    Fixed {
        setting: uee_embodiment::Setting,
    },
    /// An active-inference controller.
    Uee(Box<UeeConfig>),
    /// An active-inference controller whose operator model is first fitted to the scenario's
    /// pilot sessions (`kind = "uee"` with `model = "fitted"` in files); its configuration is
    /// what the pilot's UEE schedule runs, where the fit starts and what it holds fixed.
    FittedUee(Box<UeeConfig>),
    /// Operator i replays the schedule another condition chose for operator i - 1.
    Yoked {
        source: String,
    },
    Thompson,
    Ucb {
        c: f64,
    },
}

impl ControllerSpec {
    /// The configuration of a UEE controller, fitted or not.
    pub fn uee_config(&self) -> Option<&UeeConfig> {
        match self {
            Self::Uee(c) | Self::FittedUee(c) => Some(c),
            _ => None,
        }
    }
}

/// A named condition.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Condition {
    pub name: String,
    pub controller: ControllerSpec,
}

impl Condition {
    pub fn new(name: &str, controller: ControllerSpec) -> Self {
        Self { name: name.to_string(), controller }
    }

    pub fn uee(name: &str, config: UeeConfig) -> Self {
        Self::new(name, ControllerSpec::Uee(Box::new(config)))
    }
}

/// What a run keeps beyond the per-operator outcomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Recording {
    /// Per-step mean embodiment, success and belief in the true type (small: steps x conditions).
    pub mean_trajectories: bool,
    /// Every operator's belief in the true type and MAP type at every step.
    pub beliefs: bool,
    /// Every operator's settings at every step.
    pub schedules: bool,
}

/// One swept key and its value at a point of the sweep.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SweptValue {
    /// The dotted key, e.g. `controllers.UEE.drift`.
    pub key: String,
    /// The value as written (or computed, for a range).
    pub value: String,
    /// The value as a number, when it is one.
    pub number: Option<f64>,
}

/// Upper limits that keep a typo from asking for more memory than any machine has.
pub const MAX_OPERATORS: usize = 100_000_000;
pub const MAX_STEPS: usize = 1_000_000;
pub const MAX_TYPES: usize = 1_000;

/// What is wrong with a scenario: the key path within it and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {why}", path.join("."))]
pub struct ScenarioProblem {
    pub path: Vec<String>,
    pub why: String,
}

/// One population under a list of conditions.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Scenario {
    /// The scenario's stable name: what code, shard merges and the `labelled` streams' hash refer
    /// to (in the shipped files of the reference's labelled analyses, the reference's own name).
    pub id: String,
    /// What tables, figures and files show; free to change.
    pub label: String,
    /// The point of the experiment's sweep this scenario is (empty outside a sweep).
    #[serde(default)]
    pub sweep: Vec<SweptValue>,
    /// A group within the experiment (e.g. `out_of_family`, `sweep`), for its report.
    #[serde(default)]
    pub group: Option<String>,
    pub seed: u64,
    pub operators: usize,
    pub steps: usize,
    pub streams: StreamLayout,
    pub population: PopulationDraw,
    pub operator: OperatorSpec,
    pub change: Option<ChangeSpec>,
    pub conditions: Vec<Condition>,
    pub recording: Recording,
    /// Pilot sessions on fresh operators, to which the `FittedUee` conditions' models are fitted
    /// before the conditions run.
    #[serde(default)]
    pub pilot: Option<PilotSpec>,
    /// The operators' signals: `None` the five bins a second (the paper), `Some` raw samples
    /// with these knobs, through the signals pipeline (`signals = "raw"` or `{ rate, ... }`).
    #[serde(default)]
    pub signals: Option<RawSignals>,
}

/// A scenario's `signals`: `"bins"` (the paper's per-second bins), `"raw"` (raw samples at the
/// default knobs) or a table of the raw samples' knobs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SignalSource(pub Option<RawSignals>);

impl<'de> serde::Deserialize<'de> for SignalSource {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = SignalSource;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(
                    "\"bins\", \"raw\" or a table of raw-signal knobs { rate, noise, blinks, dropouts, window }",
                )
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<SignalSource, E> {
                match v {
                    "bins" => Ok(SignalSource(None)),
                    "raw" => Ok(SignalSource(Some(RawSignals::default()))),
                    other => Err(E::invalid_value(serde::de::Unexpected::Str(other), &self)),
                }
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<SignalSource, A::Error> {
                let knobs =
                    <RawSignals as serde::Deserialize>::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(SignalSource(Some(knobs)))
            }
        }
        d.deserialize_any(Visitor)
    }
}

impl Scenario {
    /// Every check a scenario must pass before it runs: the one validation of a scenario, whether
    /// it comes from a file (which adds the key's line) or is built in code (the runner calls it).
    pub fn check(&self) -> Result<(), ScenarioProblem> {
        let s = self;
        let at =
            |p: &[&str], m: String| Err(ScenarioProblem { path: p.iter().map(|x| x.to_string()).collect(), why: m });
        if s.operators == 0 {
            return at(&["operators"], "must be at least 1 (an empty population)".into());
        }
        if s.operators > MAX_OPERATORS {
            return at(
                &["operators"],
                format!("must be at most {MAX_OPERATORS} per run; split larger runs into shards"),
            );
        }
        if s.steps == 0 || s.steps > MAX_STEPS {
            return at(&["steps"], format!("must be 1 to {MAX_STEPS}, got {}", s.steps));
        }
        for c in &s.conditions {
            if matches!(c.controller, ControllerSpec::FittedUee(_)) && s.pilot.is_none() {
                return at(
                    &["conditions"],
                    format!(
                        "controller {:?} has model = \"fitted\" but the scenario has no pilot = {{ operators = N, ... }}",
                        c.name
                    ),
                );
            }
            if let Some(config) = c.controller.uee_config() {
                if config.types.len() > MAX_TYPES {
                    return at(
                        &["conditions"],
                        format!("controller {:?} has {} types; at most {MAX_TYPES}", c.name, config.types.len()),
                    );
                }
            }
        }
        if s.conditions.is_empty() {
            return at(&["conditions"], "needs at least one condition".into());
        }
        if let Some((i, c)) =
            s.conditions.iter().enumerate().find(|(i, c)| s.conditions[..*i].iter().any(|d| d.name == c.name))
        {
            return at(&["conditions"], format!("condition {:?} (conditions[{i}]) is listed twice", c.name));
        }
        check_population(&s.population)?;
        check_operator(&s.operator)?;
        if let Some(pilot) = &s.pilot {
            if let Err((key, why)) = pilot.check() {
                return at(&["pilot", key], why);
            }
        }
        if let Some(Err(e)) = s.signals.map(|k| k.check()) {
            return at(&["signals", e.key], format!("{} (got {})", e.allowed, e.value));
        }
        if let Some(ChangeSpec::Mirror { at: t }) = s.change {
            if t >= s.steps {
                return at(&["change", "at"], format!("must be a step before the end ({}), got {t}", s.steps));
            }
        }
        Ok(())
    }

    /// The population model the Oracle and Mechanical Transparency are computed with: the
    /// population's rates and the operators' match function.
    pub fn reference_model(&self) -> PopulationModel {
        PopulationModel { rates: Rates::default(), match_fn: self.operator.match_fn, ..PopulationModel::default() }
    }

    /// The Mechanical Transparency setting of this scenario's population.
    pub fn mechanical_transparency(&self) -> uee_embodiment::Setting {
        mechanical_transparency(&self.reference_model(), &self.population.weighted_positions())
    }

    /// `crc32(id) % 1_000_000`, the hash of the `labelled` streams (the reference hashes its
    /// scenario names, which are the shipped files' ids).
    pub fn label_hash(&self) -> u64 {
        label_hash(&self.id)
    }

    pub fn condition_index(&self, name: &str) -> Option<usize> {
        self.conditions.iter().position(|c| c.name == name)
    }
}

/// A problem at a key path within a scenario.
fn problem(path: &[&str], why: String) -> Result<(), ScenarioProblem> {
    Err(ScenarioProblem { path: path.iter().map(|x| x.to_string()).collect(), why })
}

/// The population's parameters: a fraction in [0, 1], five type weights that sum to 1.
fn check_population(population: &PopulationDraw) -> Result<(), ScenarioProblem> {
    if let PopulationDraw::BalancedFraction { p } = *population {
        if !(0.0..=1.0).contains(&p) {
            return problem(&["population", "p"], format!("a fraction must lie in [0, 1], got {p}"));
        }
    }
    if let PopulationDraw::WeightedTypes { weights } = population {
        if weights.len() != 5 {
            return problem(
                &["population", "weights"],
                format!("needs 5 weights (one per type), got {}", weights.len()),
            );
        }
        if let Some(w) = weights.iter().find(|w| !(w.is_finite() && (0.0..=1.0).contains(*w))) {
            return problem(&["population", "weights"], format!("probabilities must lie in [0, 1], got {w}"));
        }
        let total: f64 = weights.iter().sum();
        if (total - 1.0).abs() > 1e-8 {
            return problem(&["population", "weights"], format!("must sum to 1, got {total}"));
        }
    }
    Ok(())
}

/// The operators' parameters: rates in [0, 1], non-negative scales, finite slopes, a positive
/// match width.
fn check_operator(o: &OperatorSpec) -> Result<(), ScenarioProblem> {
    for (name, v) in [("rate_scale", o.rate_scale), ("lapse_scale", o.lapse_scale)] {
        if !(v.is_finite() && v >= 0.0) {
            return problem(&["operator", name], format!("must be a non-negative number, got {v}"));
        }
    }
    for (name, v) in [
        ("up", o.rates.up),
        ("down", o.rates.down),
        ("low_gain_penalty", o.rates.low_gain_penalty),
        ("lapse", o.rates.lapse),
    ] {
        if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
            return problem(&["operator", "rates", name], format!("must be a rate in [0, 1], got {v}"));
        }
    }
    if let Some(eps) = o.fixed_noise {
        if !(0.0..=1.0).contains(&eps) {
            return problem(&["operator", "fixed_noise"], format!("must be a probability in [0, 1], got {eps}"));
        }
    }
    for (name, v) in [("pupil_slope", o.pupil_slope), ("ghlt_slope", o.ghlt_slope)] {
        if !v.is_finite() {
            return problem(&["operator", name], format!("must be a finite number, got {v}"));
        }
    }
    match o.match_fn {
        MatchFunction::Gaussian { sigma } if !(sigma.is_finite() && sigma > 0.0) => {
            return problem(&["operator", "match_fn", "sigma"], format!("must be positive, got {sigma}"))
        }
        MatchFunction::Triangular { width } if !(width.is_finite() && width > 0.0) => {
            return problem(&["operator", "match_fn", "width"], format!("must be positive, got {width}"))
        }
        _ => {}
    }
    Ok(())
}

/// `crc32(label, UTF-8) % 1_000_000`, the label's share of the out-of-family streams.
pub fn label_hash(label: &str) -> u64 {
    u64::from(crc32fast::hash(label.as_bytes())) % 1_000_000
}
