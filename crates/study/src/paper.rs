//! The paper's analyses as scenario tables (SPEC section 6) and the summaries each reports.

use uee_embodiment::{SessionOutcome, Setting, TYPE_POSITIONS};

use crate::condition::PaperCondition;
use crate::experiment::Experiment;
use crate::runner::{ConditionResult, ScenarioResult};
use crate::scenario::Scenario;
use crate::stats::{mean, numpy, Paired, Summary};

/// Reads one outcome metric of a session.
pub type Metric = fn(&SessionOutcome) -> f64;

/// The per-operator metrics of the reference's results, by their keys.
pub const METRICS: [(&str, Metric); 7] = [
    ("E", |o| o.e_last60),
    ("E_all", |o| o.e_all),
    ("succ", |o| o.success),
    ("switches", |o| o.switches),
    ("lowgain", |o| o.low_gain),
    ("matched", |o| o.matched_last60),
    ("t_matched", |o| o.t_matched),
];

/// The paper's analyses as shipped experiment files (`experiments/*.toml`), in the order
/// `uee reproduce` runs them.
pub const EXPERIMENT_FILES: [(&str, &str); 5] = [
    ("main", include_str!("../../../experiments/main.toml")),
    ("ablation", include_str!("../../../experiments/ablation.toml")),
    ("robustness", include_str!("../../../experiments/robustness.toml")),
    ("generalization", include_str!("../../../experiments/generalization.toml")),
    ("epistemic", include_str!("../../../experiments/epistemic.toml")),
];

/// The ids of the shipped scenarios the claims and figures refer to (`id` in `experiments/*.toml`;
/// the labels are free to change).
pub mod ids {
    pub const MATCHED: &str = "matched";
    pub const NOISE_045: &str = "noise-0.45";
    pub const GHLT_UNAWARE: &str = "ghlt-uninformative-unaware";
    pub const GHLT_CALIBRATED: &str = "ghlt-uninformative-calibrated";
    pub const GHLT_PRIOR_06: &str = "ghlt-calibrated-prior-0.6";
    pub const GHLT_PRIOR_08: &str = "ghlt-calibrated-prior-0.8";
    pub const FLIP_NO_DRIFT: &str = "flip-60s";
    pub const FLIP_DRIFT_010: &str = "flip-60s-drift-0.010";
    pub const IN_FAMILY: &str = "five types, Gaussian match (in family)";
    pub const CONTINUOUS: &str = "continuous cue weighting";
    pub const TRIANGULAR: &str = "five types, triangular match";
    pub const WIDER: &str = "five types, match 1.6x wider";
    pub const CONTINUOUS_TRIANGULAR: &str = "continuous cue weighting, triangular match";

    /// The weighting flips at 60 s with the model's drift `d` (`"0.005"` ...).
    pub fn flip_with_drift(d: &str) -> String {
        format!("flip-60s-drift-{d}")
    }

    /// The matched model with drift `d` in the controller's model (the cost check).
    pub fn matched_with_drift(d: &str) -> String {
        format!("matched-drift-{d}")
    }

    /// The sweep's point with a fraction `p` (`"0.0"` ... `"1.0"`) of balanced operators.
    pub fn balanced_fraction(p: &str) -> String {
        format!("fraction balanced {p}")
    }
}

/// One of the paper's analyses, loaded from its shipped file (checked by the tests, so it loads).
pub fn experiment(name: &str) -> Experiment {
    let (_, text) =
        EXPERIMENT_FILES.iter().find(|(n, _)| *n == name).unwrap_or_else(|| panic!("no shipped experiment {name}"));
    crate::experiment::load(text, &format!("experiments/{name}.toml")).unwrap_or_else(|e| panic!("{e}"))
}

/// The main experiment: 300 operators, seed 2026, nine conditions.
pub fn main_scenario() -> Scenario {
    experiment("main").scenarios.remove(0)
}

/// The ablation: the main experiment's operators and streams, one UEE variant per row.
pub fn ablation_scenario() -> Scenario {
    experiment("ablation").scenarios.remove(0)
}

/// The 22 robustness scenarios of SPEC section 6, in order.
pub fn robustness_scenarios() -> Vec<Scenario> {
    experiment("robustness").scenarios
}

/// The out-of-family populations.
pub fn out_of_family_scenarios() -> Vec<Scenario> {
    experiment("generalization").scenarios.into_iter().filter(|s| s.group.as_deref() == Some("out_of_family")).collect()
}

/// The population sweep over the fraction of balanced operators.
pub fn sweep_scenarios() -> Vec<Scenario> {
    experiment("generalization").scenarios.into_iter().filter(|s| s.group.as_deref() == Some("sweep")).collect()
}

/// The UEE against the expected-utility controller where information might matter.
pub fn epistemic_scenarios() -> Vec<Scenario> {
    experiment("epistemic").scenarios
}

/// A list of named values, serialized as a JSON object in its order.
#[derive(Debug, Clone, PartialEq)]
pub struct Named<T>(pub Vec<(String, T)>);

impl<T: serde::Serialize> serde::Serialize for Named<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_map(self.0.iter().map(|(k, v)| (k, v)))
    }
}

/// One metric's values over operators (`switches` as counts, as the reference writes them).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum MetricValues {
    Counts(Vec<u64>),
    Values(Vec<f64>),
}

/// `per_operator.json`: the reference's layout (`w`, `uee_schedules`, then every condition's
/// metrics).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PerOperator {
    pub w: Vec<usize>,
    pub uee_schedules: Vec<Vec<u8>>,
    #[serde(flatten)]
    pub conditions: Named<Named<MetricValues>>,
}

/// Every metric of one condition over its operators, as `per_operator.json` files write them
/// (the reference's layout: `switches` as counts).
pub fn condition_metrics(c: &ConditionResult) -> Named<MetricValues> {
    let metric = |key: &str, values: Vec<f64>| {
        if key == "switches" {
            MetricValues::Counts(values.iter().map(|&x| x as u64).collect())
        } else {
            MetricValues::Values(values)
        }
    };
    Named(METRICS.iter().map(|(key, f)| (key.to_string(), metric(key, c.metric(*f)))).collect())
}

pub fn per_operator(result: &ScenarioResult) -> PerOperator {
    let uee = PaperCondition::Uee.of(result);
    let conditions = result.conditions.iter().map(|c| (c.name.clone(), condition_metrics(c))).collect();
    PerOperator {
        w: result.draws.iter().map(|d| d.initial_type()).collect(),
        uee_schedules: uee.records.iter().map(|r| r.settings.clone()).collect(),
        conditions: Named(conditions),
    }
}

/// Belief in the true type and MAP accuracy at given times (seconds, i.e. after that many steps).
/// Sessions shorter than `seconds` count at their last step; without recorded beliefs both are NaN.
pub fn belief_at(records: &[uee_embodiment::SessionRecord], seconds: usize) -> (f64, f64) {
    let (belief, correct) = beliefs_at(records, seconds);
    (mean(&belief), mean(&correct))
}

/// Each recorded session's belief in the true type, and whether its MAP type is the true one
/// (1 or 0), at a given time (as [`belief_at`]).
fn beliefs_at(records: &[uee_embodiment::SessionRecord], seconds: usize) -> (Vec<f64>, Vec<f64>) {
    let at = |r: &uee_embodiment::SessionRecord| seconds.clamp(1, r.belief_true.len().max(1)) - 1;
    let with_beliefs: Vec<&uee_embodiment::SessionRecord> =
        records.iter().filter(|r| !r.belief_true.is_empty()).collect();
    let belief = with_beliefs.iter().map(|r| r.belief_true[at(r)]).collect();
    let correct = with_beliefs.iter().map(|r| f64::from(u8::from(r.map_type[at(r)] == r.belief_type[at(r)]))).collect();
    (belief, correct)
}

/// The paired comparisons of the main experiment's `summary.json`, (x, y) for `x_vs_y`, in the
/// reference's order.
pub const MAIN_TESTS: [(PaperCondition, PaperCondition); 10] = {
    use PaperCondition::*;
    [
        (Uee, Mt),
        (Uee, Yoked),
        (Uee, NaivePe),
        (Uee, Oracle),
        (Yoked, Mt),
        (UeeNoDwell, Uee),
        (Oracle, Uee),
        (Uee, UeeUtility),
        (Uee, Ts),
        (Uee, Ucb),
    ]
};

/// The metrics of [`MAIN_TESTS`].
const TESTED_METRICS: [&str; 3] = ["E", "E_all", "succ"];

/// `summary.json` of the main experiment in the reference's layout, computed with its arithmetic
/// (NumPy's `nanmean`, `nanstd(ddof = 1)`, SciPy's Wilcoxon p). Where the reference writes `NaN`
/// (a statistic of a zero-variance difference) this file has `null`, as JSON allows no NaN.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MainSummary {
    pub summary: ConditionSummaries,
    pub tests: MainTests,
    pub n_ops: usize,
    #[serde(rename = "T")]
    pub steps: usize,
    pub seed: u64,
    /// How many operators of each type.
    pub weighting_counts: Vec<usize>,
}

/// Per condition, each metric's mean and SD and the mean last-60-s embodiment per type; then
/// the UEE's belief in the true type.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ConditionSummaries {
    #[serde(flatten)]
    pub conditions: Named<ConditionStats>,
    /// The UEE's mean belief in the true type (`t10` ...) and MAP accuracy (`map_correct_t10` ...).
    #[serde(rename = "belief_true_W")]
    pub belief_true_w: Named<f64>,
}

/// One condition's metrics (NaN statistics written as null).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ConditionStats {
    #[serde(flatten)]
    pub metrics: Named<Summary>,
    /// Mean last-60-s embodiment of the operators of each type.
    #[serde(rename = "E_by_W")]
    pub e_by_w: Vec<f64>,
}

/// The paired comparisons: [`MAIN_TESTS`] on three metrics, and UEE against Mechanical
/// Transparency within each type.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MainTests {
    #[serde(flatten)]
    pub pairs: Named<ReferencePaired>,
    #[serde(rename = "UEE_vs_MT_E_by_W")]
    pub uee_vs_mt_by_type: Named<TypeDifference>,
}

/// A paired comparison as the reference writes it: the mean difference, `mean +- 1.96 SD /
/// sqrt(n)`, `dz = mean / SD` and the two-sided Wilcoxon signed-rank p.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ReferencePaired {
    pub diff: f64,
    pub ci95: [f64; 2],
    pub dz: f64,
    pub p: Option<f64>,
}

/// The UEE's gain over Mechanical Transparency within one type: operators, mean, 95% CI.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TypeDifference {
    pub n: usize,
    pub diff: f64,
    pub ci95: [f64; 2],
}

/// The mean difference `x - y`, its SD and its normal-approximation 95% interval, with NumPy's
/// arithmetic.
fn difference(x: &[f64], y: &[f64]) -> (f64, f64, [f64; 2]) {
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    let (m, s) = (numpy::nanmean(&d), numpy::nanstd(&d));
    let h = crate::stats::half_width(s, d.len());
    (m, s, [m - h, m + h])
}

pub fn main_summary(scenario: &Scenario, result: &ScenarioResult) -> MainSummary {
    let types: Vec<usize> = result.draws.iter().map(|d| d.initial_type()).collect();
    let of_type = |values: &[f64], w: usize| -> Vec<f64> {
        values.iter().zip(&types).filter(|(_, &t)| t == w).map(|(&v, _)| v).collect()
    };
    let conditions = result
        .conditions
        .iter()
        .map(|c| {
            let metrics = METRICS
                .iter()
                .map(|(k, f)| {
                    let v = c.metric(*f);
                    (k.to_string(), Summary { mean: numpy::nanmean(&v), sd: numpy::nanstd(&v) })
                })
                .collect();
            let e = c.e_last60();
            let e_by_w = (0..TYPE_POSITIONS.len()).map(|w| numpy::nanmean(&of_type(&e, w))).collect();
            (c.name.clone(), ConditionStats { metrics: Named(metrics), e_by_w })
        })
        .collect();
    let mut pairs = Vec::new();
    for (x, y) in MAIN_TESTS {
        for key in TESTED_METRICS {
            let f = METRICS.iter().find(|(k, _)| *k == key).map(|(_, f)| *f).expect("a metric of METRICS");
            let (a, b) = (x.of(result).metric(f), y.of(result).metric(f));
            let (diff, sd, ci95) = difference(&a, &b);
            let p = numpy::wilcoxon_p(&a, &b);
            pairs.push((
                format!("{}_vs_{}_{key}", x.name(), y.name()),
                ReferencePaired { diff, ci95, dz: diff / sd, p },
            ));
        }
    }
    let (uee, mt) = (PaperCondition::Uee.of(result).e_last60(), PaperCondition::Mt.of(result).e_last60());
    let by_type = (0..TYPE_POSITIONS.len())
        .map(|w| {
            let (diff, _, ci95) = difference(&of_type(&uee, w), &of_type(&mt, w));
            (w.to_string(), TypeDifference { n: of_type(&uee, w).len(), diff, ci95 })
        })
        .collect();
    MainSummary {
        summary: ConditionSummaries { conditions: Named(conditions), belief_true_w: uee_beliefs(result) },
        tests: MainTests { pairs: Named(pairs), uee_vs_mt_by_type: Named(by_type) },
        n_ops: result.draws.len(),
        steps: scenario.steps,
        seed: scenario.seed,
        weighting_counts: (0..TYPE_POSITIONS.len()).map(|w| types.iter().filter(|&&t| t == w).count()).collect(),
    }
}

/// The UEE's mean belief in the true type after 10, 30, 60 and 120 s, then its MAP accuracy
/// after 10, 30 and 60 s.
fn uee_beliefs(result: &ScenarioResult) -> Named<f64> {
    let records = &PaperCondition::Uee.of(result).records;
    let times = [10, 30, 60, 120];
    let at = |t| beliefs_at(records, t);
    let beliefs = times.iter().map(|&t| (format!("t{t}"), numpy::nanmean(&at(t).0)));
    let correct = times[..3].iter().map(|&t| (format!("map_correct_t{t}"), numpy::nanmean(&at(t).1)));
    Named(beliefs.chain(correct).collect())
}

/// Per-step means over operators of one condition: embodiment and (if recorded) belief in the true type.
pub fn mean_trajectory(c: &ConditionResult, f: impl Fn(&uee_embodiment::SessionRecord, usize) -> f64) -> Vec<f64> {
    let steps = c.records.first().map_or(0, |r| r.settings.len());
    (0..steps).map(|t| mean(&c.records.iter().map(|r| f(r, t)).collect::<Vec<_>>())).collect()
}

/// Per-step mean embodiment over operators of one condition.
pub fn embodiment_trajectory(c: &ConditionResult) -> Vec<f64> {
    mean_trajectory(c, |r, t| f64::from(r.embodiment[t]))
}

/// `trajectories.json` of the main experiment: per-step mean embodiment per condition, and the
/// UEE's per-step belief in the true type per operator (the data of Figure 2).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MainTrajectories {
    pub mean_embodiment: Named<Vec<f64>>,
    #[serde(rename = "uee_belief_true_W")]
    pub uee_belief_true_w: Vec<Vec<f64>>,
    pub uee_map_correct: Vec<Vec<bool>>,
}

pub fn main_trajectories(result: &ScenarioResult) -> MainTrajectories {
    let mean_embodiment = result
        .conditions
        .iter()
        .map(|c| (c.name.clone(), mean_trajectory(c, |r, t| f64::from(r.embodiment[t]))))
        .collect();
    let uee = PaperCondition::Uee.of(result);
    MainTrajectories {
        mean_embodiment: Named(mean_embodiment),
        uee_belief_true_w: uee.records.iter().map(|r| r.belief_true.clone()).collect(),
        uee_map_correct: uee
            .records
            .iter()
            .map(|r| r.map_type.iter().zip(&r.belief_type).map(|(a, b)| a == b).collect())
            .collect(),
    }
}

/// One row of the ablation (Table 2): a UEE variant's outcomes, and for every row after the
/// first its paired difference from the full UEE.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AblationRow {
    #[serde(skip)]
    pub label: String,
    #[serde(rename = "E")]
    pub e: f64,
    #[serde(rename = "E_sd")]
    pub e_sd: f64,
    pub succ: f64,
    pub succ_sd: f64,
    pub lowgain: f64,
    pub midgain_last60: f64,
    pub matched_last60: f64,
    #[serde(rename = "E_minus_full", skip_serializing_if = "Option::is_none")]
    pub e_minus_full: Option<Paired>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub succ_minus_full: Option<Paired>,
}

/// The ablation: `ablation.json` is an object keyed by the row labels, in row order.
#[derive(Debug, Clone, PartialEq)]
pub struct Ablation {
    pub rows: Vec<AblationRow>,
}

impl serde::Serialize for Ablation {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.rows.len()))?;
        for row in &self.rows {
            map.serialize_entry(&row.label, row)?;
        }
        map.end()
    }
}

/// The ablation of a scenario whose first condition is the full UEE.
pub fn ablation(result: &ScenarioResult) -> Ablation {
    let Some(full) = result.conditions.first() else { return Ablation { rows: Vec::new() } };
    let (full_e, full_succ) = (full.e_last60(), full.metric(|o| o.success));
    let rows = result
        .conditions
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let e = c.e_last60();
            let succ = c.metric(|o| o.success);
            AblationRow {
                label: c.name.clone(),
                e: mean(&e),
                e_sd: crate::stats::sd(&e),
                succ: mean(&succ),
                succ_sd: crate::stats::sd(&succ),
                lowgain: mean(&c.metric(|o| o.low_gain)),
                midgain_last60: mean(&c.metric(|o| o.mid_gain_last60)),
                matched_last60: mean(&c.metric(|o| o.matched_last60)),
                e_minus_full: (k > 0).then(|| Paired::of(&e, &full_e)),
                succ_minus_full: (k > 0).then(|| Paired::of(&succ, &full_succ)),
            }
        })
        .collect();
    Ablation { rows }
}

// ---------------------------------------------------------------------------------------------
// Robustness (Table 3, Figure 3)

/// Mean belief in the true type at the last step (the type after any change).
pub fn final_belief(c: &ConditionResult) -> f64 {
    mean(&c.records.iter().map(|r| r.belief_true.last().copied().unwrap_or(f64::NAN)).collect::<Vec<_>>())
}

/// One robustness scenario (a row of Table 3): the UEE against MT in the last 60 s.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobustnessEntry {
    pub label: String,
    #[serde(rename = "UEE")]
    pub uee: f64,
    #[serde(rename = "MT")]
    pub mt: f64,
    pub diff: f64,
    pub ci95: [f64; 2],
    pub dz: Option<f64>,
    pub belief_true_w_end: f64,
}

/// One scenario's mean trajectories (Figure 3B).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RobustnessTrajectory {
    pub label: String,
    #[serde(rename = "UEE_E")]
    pub uee_e: Vec<f64>,
    #[serde(rename = "MT_E")]
    pub mt_e: Vec<f64>,
    #[serde(rename = "UEE_belief_true_W")]
    pub uee_belief_true_w: Vec<f64>,
}

/// The robustness analysis: one entry per scenario (`robustness.json`, the reference's list), and
/// the mean trajectories of Figure 3B (`robustness_trajectories.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Robustness {
    pub scenarios: Vec<RobustnessEntry>,
    pub trajectories: Vec<RobustnessTrajectory>,
}

pub fn robustness(results: &[ScenarioResult]) -> Robustness {
    let scenarios = results
        .iter()
        .map(|r| {
            let (uee, mt) = (PaperCondition::Uee.of(r), PaperCondition::Mt.of(r));
            let (e_uee, e_mt) = (uee.e_last60(), mt.e_last60());
            let p = Paired::of(&e_uee, &e_mt);
            RobustnessEntry {
                label: r.label.clone(),
                uee: mean(&e_uee),
                mt: mean(&e_mt),
                diff: p.diff,
                ci95: p.ci95,
                dz: p.dz,
                belief_true_w_end: final_belief(uee),
            }
        })
        .collect();
    let trajectories = results
        .iter()
        .map(|r| {
            let (uee, mt) = (PaperCondition::Uee.of(r), PaperCondition::Mt.of(r));
            RobustnessTrajectory {
                label: r.label.clone(),
                uee_e: embodiment_trajectory(uee),
                mt_e: embodiment_trajectory(mt),
                uee_belief_true_w: mean_trajectory(uee, |rec, t| rec.belief_true[t]),
            }
        })
        .collect();
    Robustness { scenarios, trajectories }
}

// ---------------------------------------------------------------------------------------------
// Out-of-family and population sweep (Figure 4)

/// The share of the Oracle's gain over MT that the UEE achieves (None when the Oracle gains nothing).
pub fn share_of_oracle_gain(uee_minus_mt: f64, oracle_minus_mt: f64) -> Option<f64> {
    (oracle_minus_mt > 1e-9).then(|| uee_minus_mt / oracle_minus_mt)
}

/// A setting as the reference writes it in `generalization.json`: `[gain, mapping]`.
fn gain_and_mapping<S: serde::Serializer>(s: &Setting, to: S) -> Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&[s.gain().index(), s.mapping().index()], to)
}

/// One population of the out-of-family analysis or of the sweep (Figure 4): UEE, MT and Oracle
/// in the last 60 s and their paired differences.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GeneralizationEntry {
    pub label: String,
    /// The Mechanical Transparency setting of the population: (gain, mapping).
    #[serde(rename = "MT_setting")]
    #[serde(serialize_with = "gain_and_mapping")]
    pub mt_setting: Setting,
    #[serde(rename = "UEE")]
    pub uee: f64,
    #[serde(rename = "MT")]
    pub mt: f64,
    #[serde(rename = "Oracle")]
    pub oracle: f64,
    #[serde(rename = "UEE_minus_MT")]
    pub uee_minus_mt: f64,
    #[serde(rename = "UEE_minus_MT_ci")]
    pub uee_minus_mt_ci: [f64; 2],
    #[serde(rename = "dz_MT")]
    pub dz_mt: Option<f64>,
    #[serde(rename = "Oracle_minus_MT")]
    pub oracle_minus_mt: f64,
    #[serde(rename = "Oracle_minus_MT_ci")]
    pub oracle_minus_mt_ci: [f64; 2],
    #[serde(rename = "UEE_minus_Oracle")]
    pub uee_minus_oracle: f64,
    #[serde(rename = "UEE_minus_Oracle_ci")]
    pub uee_minus_oracle_ci: [f64; 2],
    pub share_of_oracle_gain: Option<f64>,
    /// In the sweep: the fraction of balanced operators (null for a population without type
    /// weights); absent out of family.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_balanced: Option<Option<f64>>,
}

fn generalization_entry(r: &ScenarioResult) -> GeneralizationEntry {
    let e = |c: PaperCondition| c.of(r).e_last60();
    let (uee, mt, oracle) = (e(PaperCondition::Uee), e(PaperCondition::Mt), e(PaperCondition::Oracle));
    let (u_m, o_m, u_o) = (Paired::of(&uee, &mt), Paired::of(&oracle, &mt), Paired::of(&uee, &oracle));
    // s = 3 g + m (SPEC section 1).
    let mt_setting = Setting::from_index(r.mechanical_transparency).expect("the runner's MT is a setting");
    GeneralizationEntry {
        label: r.label.clone(),
        mt_setting,
        uee: mean(&uee),
        mt: mean(&mt),
        oracle: mean(&oracle),
        uee_minus_mt: u_m.diff,
        uee_minus_mt_ci: u_m.ci95,
        dz_mt: u_m.dz,
        oracle_minus_mt: o_m.diff,
        oracle_minus_mt_ci: o_m.ci95,
        uee_minus_oracle: u_o.diff,
        uee_minus_oracle_ci: u_o.ci95,
        share_of_oracle_gain: share_of_oracle_gain(u_m.diff, o_m.diff),
        p_balanced: None,
    }
}

/// `generalization.json`: the out-of-family populations and the sweep, by the scenarios' groups.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Generalization {
    pub out_of_family: Vec<GeneralizationEntry>,
    pub sweep: Vec<GeneralizationEntry>,
}

pub fn generalization(results: &[ScenarioResult]) -> Generalization {
    fn group<'a>(results: &'a [ScenarioResult], g: &'static str) -> impl Iterator<Item = &'a ScenarioResult> {
        results.iter().filter(move |r| r.group.as_deref() == Some(g))
    }
    let sweep = group(results, "sweep")
        .map(|r| GeneralizationEntry {
            p_balanced: Some(r.population.type_weights().map(|w| w[2])),
            ..generalization_entry(r)
        })
        .collect();
    Generalization { out_of_family: group(results, "out_of_family").map(generalization_entry).collect(), sweep }
}

// ---------------------------------------------------------------------------------------------
// Information gain

/// One scenario of the information-gain analysis: the UEE against the expected-utility
/// controller (`epistemic.json` is a list of them).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EpistemicRow {
    pub label: String,
    #[serde(rename = "UEE")]
    pub uee: f64,
    pub utility_only: f64,
    pub diff: f64,
    pub ci95: [f64; 2],
    pub n_differing: usize,
}

pub fn epistemic(results: &[ScenarioResult]) -> Vec<EpistemicRow> {
    results
        .iter()
        .map(|r| {
            let a = PaperCondition::Uee.of(r).e_last60();
            let b = PaperCondition::UtilityOnly.of(r).e_last60();
            let p = Paired::of(&a, &b);
            EpistemicRow {
                label: r.label.clone(),
                uee: mean(&a),
                utility_only: mean(&b),
                diff: p.diff,
                ci95: p.ci95,
                n_differing: p.n_differing,
            }
        })
        .collect()
}
