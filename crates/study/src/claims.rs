//! The numbers of the paper's text that the simulation produces, computed from the results, with
//! the paper's printed value beside ours. Where they differ, the table says so: nothing here is
//! fitted to the paper.

use serde::Serialize;
use uee_embodiment::{SessionRecord, TYPE_NAMES, TYPE_POSITIONS};

use crate::condition::PaperCondition::*;
use crate::paper::{belief_at, embodiment_trajectory, final_belief, ids};
use crate::stats::{mean, median, moving_average, Paired};
use crate::{ConditionResult, ScenarioResult};

/// The results the claims are computed from.
#[derive(Debug, Clone, Copy)]
pub struct PaperResults<'a> {
    pub main: &'a ScenarioResult,
    pub ablation: &'a ScenarioResult,
    pub robustness: &'a [ScenarioResult],
    pub out_of_family: &'a [ScenarioResult],
    pub sweep: &'a [ScenarioResult],
    pub epistemic: &'a [ScenarioResult],
}

/// One number of the text.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Claim {
    pub section: &'static str,
    pub statement: String,
    pub paper: String,
    pub ours: String,
    pub agrees: bool,
    /// Why ours is computed the way it is, where the text leaves room.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// The Oracle setting of each of the five types under the population model (SPEC section 1).
fn type_oracle(w: u8) -> uee_embodiment::Setting {
    uee_embodiment::oracle_setting(&uee_embodiment::PopulationModel::default(), TYPE_POSITIONS[usize::from(w)])
}

/// Whether a recorded setting has the mixed mapping.
fn is_mixed(s: u8) -> bool {
    uee_embodiment::Setting::from_index(usize::from(s)).is_some_and(|s| s.mapping() == uee_embodiment::Mapping::Mixed)
}

/// Fixed decimals; a small negative value keeps its sign (`-0.00`), as the paper prints it.
fn f(x: f64, d: usize) -> String {
    format!("{x:.d$}")
}

fn sf(x: f64, d: usize) -> String {
    let s = f(x, d);
    if s.starts_with('-') {
        s
    } else {
        format!("+{s}")
    }
}

fn pct(x: f64) -> String {
    format!("{:.0}%", 100.0 * x)
}

/// `34-38%`, or `34%` when both ends round alike.
fn pct_range(values: &[f64]) -> String {
    format!("{}%", range(values, |x| format!("{:.0}", 100.0 * x), "-"))
}

fn ci(p: &Paired, d: usize) -> String {
    format!("{} [{}, {}]", f(p.diff, d), f(p.ci95[0], d), f(p.ci95[1], d))
}

fn sci(p: &Paired, d: usize) -> String {
    format!("{} [{}, {}]", sf(p.diff, d), sf(p.ci95[0], d), sf(p.ci95[1], d))
}

fn scenario<'a>(rs: &'a [ScenarioResult], id: &str) -> &'a ScenarioResult {
    rs.iter().find(|r| r.id == id).unwrap_or_else(|| panic!("no scenario {id:?}"))
}

fn by_type(values: &[f64], r: &ScenarioResult, w: usize) -> Vec<f64> {
    values.iter().zip(&r.draws).filter(|(_, d)| d.initial_type() == w).map(|(&v, _)| v).collect()
}

fn range(values: &[f64], fmt: impl Fn(f64) -> String, sep: &str) -> String {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if fmt(lo) == fmt(hi) {
        fmt(lo)
    } else {
        format!("{}{sep}{}", fmt(lo), fmt(hi))
    }
}

/// The claims collected so far, in the order of the text.
#[derive(Default)]
struct Claims {
    out: Vec<Claim>,
}

impl Claims {
    fn claim(&mut self, section: &'static str, statement: &str, paper: &str, ours: String, note: Option<&str>) {
        self.out.push(Claim {
            section,
            statement: statement.to_string(),
            paper: paper.to_string(),
            agrees: paper == ours,
            ours,
            note: note.map(str::to_string),
        });
    }
}

/// Every claim, in the order of the text: one function per section of the paper.
pub fn compute(r: &PaperResults) -> Vec<Claim> {
    let mut claims = Claims::default();
    finding_the_setting(&mut claims, r);
    reading_the_operator(&mut claims, r);
    the_cost_of_not_knowing(&mut claims, r);
    model_based_inference(&mut claims, r);
    the_naive_objective(&mut claims, r);
    the_ablation(&mut claims, r);
    the_dwell(&mut claims, r);
    robustness(&mut claims, r);
    robustness_information_gain(&mut claims, r);
    robustness_when_the_operator_changes(&mut claims, r);
    out_of_the_model_family(&mut claims, r);
    population_variety(&mut claims, r);
    claims.out
}

/// Task success per operator.
fn succ(c: &ConditionResult) -> Vec<f64> {
    c.metric(|o| o.success)
}

/// Whole-session embodiment per operator.
fn all(c: &ConditionResult) -> Vec<f64> {
    c.metric(|o| o.e_all)
}

/// The UEE against Mechanical Transparency in the last 60 s.
fn diff(res: &ScenarioResult) -> Paired {
    Paired::of(&Uee.of(res).e_last60(), &Mt.of(res).e_last60())
}

/// UEE minus MT, Oracle minus MT, UEE minus Oracle in the last 60 s.
fn gen(res: &ScenarioResult) -> (Paired, Paired, Paired) {
    let (u, t, o) = (Uee.of(res).e_last60(), Mt.of(res).e_last60(), Oracle.of(res).e_last60());
    (Paired::of(&u, &t), Paired::of(&o, &t), Paired::of(&u, &o))
}

/// Results: finding the setting.
fn finding_the_setting(claims: &mut Claims, r: &PaperResults) {
    let s = "Results: finding the setting";
    let m = r.main;
    let uee = Uee.of(m);
    for (t, b, c) in [(10, "0.44", "54%"), (30, "0.66", "74%"), (60, "0.80", "85%")] {
        let (belief, correct) = belief_at(&uee.records, t);
        claims.claim(s, &format!("belief in the true type after {t} s"), b, f(belief, 2), None);
        claims.claim(s, &format!("MAP type correct after {t} s"), c, pct(correct), None);
    }
    let at30: Vec<&SessionRecord> = uee.records.iter().filter(|rec| rec.map_type[29] != rec.belief_type[29]).collect();
    let neighbours =
        at30.iter().filter(|rec| (i16::from(rec.map_type[29]) - i16::from(rec.belief_type[29])).abs() == 1).count();
    let same_setting =
        at30.iter().filter(|rec| type_oracle(rec.map_type[29]) == type_oracle(rec.belief_type[29])).count();
    claims.claim(s, "MAP errors at 30 s", "79", at30.len().to_string(), None);
    claims.claim(s, "of them, confusing neighbouring types", "78", neighbours.to_string(), None);
    claims.claim(s, "of them, confusing types that call for the same setting", "57", same_setting.to_string(), None);
    let tm = uee.metric(|o| o.t_matched);
    claims.claim(
        s,
        "operators whose mapping settles on the suitable one within 30 s",
        "89%",
        pct(mean(&tm.iter().map(|&t| f64::from(u8::from(t <= 30.0))).collect::<Vec<_>>())),
        None,
    );
    let med = |w: usize| median(&by_type(&tm, m, w));
    claims.claim(
        s,
        "median settling time, the two extreme types",
        "5 s",
        format!("{} s", range(&[med(0), med(4)], |x| f(x, 0), "-")),
        None,
    );
    claims.claim(s, "median settling time, balanced operators", "10 s", format!("{} s", f(med(2), 0)), None);
    claims.claim(
        s,
        "median settling time, the two mild types",
        "15 s",
        format!("{} s", range(&[med(1), med(3)], |x| f(x, 0), "-")),
        None,
    );
    let never: Vec<usize> =
        tm.iter().zip(&m.draws).filter(|(&t, _)| t >= 120.0).map(|(_, d)| d.initial_type()).collect();
    claims.claim(
        s,
        "operators that never settle (their types)",
        "1 (mildly proprioceptive)",
        format!("{} ({})", never.len(), never.iter().map(|&w| TYPE_NAMES[w]).collect::<Vec<_>>().join(", ")),
        None,
    );
}

/// Results: reading the operator.
fn reading_the_operator(claims: &mut Claims, r: &PaperResults) {
    let s = "Results: reading the operator";
    let m = r.main;
    let uee = Uee.of(m);
    let mt = Mt.of(m);
    let yoked = Yoked.of(m);
    let e_uee = uee.e_last60();
    let e_mt = mt.e_last60();
    let e_y = yoked.e_last60();
    claims.claim(s, "UEE embodiment, last 60 s", "1.68", f(mean(&e_uee), 2), None);
    claims.claim(s, "MT embodiment, last 60 s", "0.73", f(mean(&e_mt), 2), None);
    let p = Paired::of(&e_uee, &e_mt);
    claims.claim(s, "UEE minus MT [95% CI]", "0.95 [0.87, 1.04]", ci(&p, 2), None);
    claims.claim(s, "UEE minus MT, dz", "1.30", f(p.dz.unwrap_or(f64::NAN), 2), None);
    claims.claim(s, "Yoked embodiment, last 60 s", "0.78", f(mean(&e_y), 2), None);
    let p = Paired::of(&e_uee, &e_y);
    claims.claim(s, "UEE minus Yoked [95% CI]", "0.90 [0.81, 1.00]", ci(&p, 2), None);
    claims.claim(s, "UEE minus Yoked, dz", "1.07", f(p.dz.unwrap_or(f64::NAN), 2), None);
    claims.claim(
        s,
        "task success UEE / MT / Yoked",
        "0.90 / 0.82 / 0.82",
        format!("{} / {} / {}", f(mean(&succ(uee)), 2), f(mean(&succ(mt)), 2), f(mean(&succ(yoked)), 2)),
        None,
    );
    claims.claim(
        s,
        "task success dz, UEE vs MT and vs Yoked",
        "1.14 and 1.01",
        format!(
            "{} and {}",
            f(Paired::of(&succ(uee), &succ(mt)).dz.unwrap_or(f64::NAN), 2),
            f(Paired::of(&succ(uee), &succ(yoked)).dz.unwrap_or(f64::NAN), 2)
        ),
        None,
    );
    claims.claim(s, "Yoked minus MT [95% CI]", "0.05 [-0.07, 0.18]", ci(&Paired::of(&e_y, &e_mt), 2), None);
    for (w, paper) in
        [(0, "1.86 vs 0.13"), (4, "1.88 vs 0.15"), (1, "1.32 vs 0.83"), (3, "1.42 vs 0.85"), (2, "1.89 vs 1.89")]
    {
        let ours = format!("{} vs {}", f(mean(&by_type(&e_uee, m, w)), 2), f(mean(&by_type(&e_mt, m, w)), 2));
        claims.claim(s, &format!("UEE vs MT, {} operators", TYPE_NAMES[w]), paper, ours, None);
    }
}

/// Results: the cost of not knowing.
fn the_cost_of_not_knowing(claims: &mut Claims, r: &PaperResults) {
    let s = "Results: the cost of not knowing";
    let m = r.main;
    let uee = Uee.of(m);
    let oracle = Oracle.of(m);
    let e_uee = uee.e_last60();
    let e_or = oracle.e_last60();
    let p = Paired::of(&e_uee, &e_or);
    claims.claim(s, "UEE minus Oracle, last 60 s [95% CI]", "-0.009 [-0.016, -0.002]", ci(&p, 3), None);
    claims.claim(s, "UEE minus Oracle, last 60 s, dz", "-0.14", f(p.dz.unwrap_or(f64::NAN), 2), None);
    let differing: Vec<usize> = uee
        .records
        .iter()
        .zip(&oracle.records)
        .zip(&m.draws)
        .filter(|((a, b), _)| {
            let w = uee_embodiment::outcome_window(a.settings.len());
            a.settings[w.clone()] != b.settings[w]
        })
        .map(|(_, d)| d.initial_type())
        .collect();
    claims.claim(
        s,
        "operators whose UEE choices differ from the Oracle's in the last 60 s",
        "11 of 300",
        format!("{} of {}", differing.len(), m.draws.len()),
        None,
    );
    claims.claim(
        s,
        "of them, mildly proprioceptive",
        "7",
        differing.iter().filter(|&&w| w == 3).count().to_string(),
        None,
    );
    let p = Paired::of(&all(uee), &all(oracle));
    claims.claim(s, "UEE minus Oracle, whole session [95% CI]", "-0.10 [-0.12, -0.09]", ci(&p, 2), None);
    claims.claim(s, "UEE minus Oracle, whole session, dz", "-0.81", f(p.dz.unwrap_or(f64::NAN), 2), None);
    let p = Paired::of(&succ(uee), &succ(oracle));
    claims.claim(s, "UEE minus Oracle, task success", "-0.009", f(p.diff, 3), None);
    claims.claim(s, "UEE minus Oracle, task success, dz", "-0.66", f(p.dz.unwrap_or(f64::NAN), 2), None);
    let cost: Vec<f64> =
        embodiment_trajectory(oracle).iter().zip(embodiment_trajectory(uee)).map(|(o, u)| o - u).collect();
    let total: f64 = cost.iter().sum();
    let note = "cost per step = Oracle mean embodiment minus UEE mean embodiment; share = sum over the first steps / sum over the session";
    claims.claim(
        s,
        "share of the whole-session cost paid in the first 30 s",
        "80%",
        pct(cost[..30].iter().sum::<f64>() / total),
        Some(note),
    );
    claims.claim(
        s,
        "share of the whole-session cost paid in the first 60 s",
        "96%",
        pct(cost[..60].iter().sum::<f64>() / total),
        Some(note),
    );
    let gap = |w: usize| mean(&by_type(&all(oracle), m, w)) - mean(&by_type(&all(uee), m, w));
    claims.claim(s, "whole-session gap to the Oracle, mildly proprioceptive", "0.14", f(gap(3), 2), None);
    claims.claim(
        s,
        "whole-session gap to the Oracle, the other types",
        "0.07-0.11",
        range(&[gap(0), gap(1), gap(2), gap(4)], |x| f(x, 2), "-"),
        None,
    );
}

/// Results: model-based inference.
fn model_based_inference(claims: &mut Claims, r: &PaperResults) {
    let s = "Results: model-based inference";
    let m = r.main;
    let uee = Uee.of(m);
    let e_uee = uee.e_last60();
    let util = UeeUtility.of(m);
    let identical = uee
        .outcomes
        .iter()
        .zip(&util.outcomes)
        .filter(|(a, b)| a.e_last60 == b.e_last60 && a.success == b.success)
        .count();
    claims.claim(
        s,
        "operators with identical embodiment and success, UEE vs expected utility",
        "300 of 300",
        format!("{identical} of {}", m.draws.len()),
        None,
    );
    let (ucb, ts) = (Ucb.of(m), Ts.of(m));
    let (e_ucb, e_ts) = (ucb.e_last60(), ts.e_last60());
    claims.claim(s, "UCB embodiment, last 60 s", "1.30", f(mean(&e_ucb), 2), None);
    let p = Paired::of(&e_uee, &e_ucb);
    claims.claim(
        s,
        "UEE minus UCB [95% CI], dz",
        "0.39 [0.33, 0.45], 0.72",
        format!("{}, {}", ci(&p, 2), f(p.dz.unwrap_or(f64::NAN), 2)),
        None,
    );
    claims.claim(s, "Thompson sampling embodiment, last 60 s", "0.85", f(mean(&e_ts), 2), None);
    let p = Paired::of(&e_uee, &e_ts);
    claims.claim(
        s,
        "UEE minus Thompson [95% CI], dz",
        "0.83 [0.78, 0.89], 1.70",
        format!("{}, {}", ci(&p, 2), f(p.dz.unwrap_or(f64::NAN), 2)),
        None,
    );
    claims.claim(
        s,
        "task success UCB and Thompson",
        "0.80 and 0.75",
        format!("{} and {}", f(mean(&succ(ucb)), 2), f(mean(&succ(ts)), 2)),
        None,
    );
    let sw = |c: &ConditionResult| mean(&c.metric(|o| o.switches));
    claims.claim(
        s,
        "setting changes per session, UCB and Thompson",
        "10.3 and 18.5",
        format!("{} and {}", f(sw(ucb), 1), f(sw(ts), 1)),
        None,
    );
}

/// Results: the naive objective.
fn the_naive_objective(claims: &mut Claims, r: &PaperResults) {
    let s = "Results: the naive objective";
    let m = r.main;
    let uee = Uee.of(m);
    let e_uee = uee.e_last60();
    let naive = NaivePe.of(m);
    let low = naive.metric(|o| o.low_gain);
    claims.claim(s, "naive PE: time at the lowest gain", "19%", pct(mean(&low)), None);
    claims.claim(s, "naive PE: task success", "0.74", f(mean(&succ(naive)), 2), None);
    let p = Paired::of(&succ(uee), &succ(naive));
    claims.claim(
        s,
        "UEE minus naive PE, task success, dz",
        "0.16, 1.31",
        format!("{}, {}", f(p.diff, 2), f(p.dz.unwrap_or(f64::NAN), 2)),
        None,
    );
    let e_naive = naive.e_last60();
    let p = Paired::of(&e_uee, &e_naive);
    claims.claim(
        s,
        "naive PE embodiment, last 60 s, and dz of the UEE's advantage",
        "1.35, 0.77",
        format!("{}, {}", f(mean(&e_naive), 2), f(p.dz.unwrap_or(f64::NAN), 2)),
        None,
    );
    let mild = |v: &[f64]| [mean(&by_type(v, m, 1)), mean(&by_type(v, m, 3))];
    claims.claim(s, "naive PE, mild types: time at the lowest gain", "34-38%", pct_range(&mild(&low)), None);
    claims.claim(
        s,
        "naive PE, mild types: embodiment, last 60 s",
        "0.63-0.67",
        range(&mild(&e_naive), |x| f(x, 2), "-"),
        None,
    );
    let mild_success: Vec<f64> =
        succ(naive).iter().zip(&m.draws).filter(|(_, d)| matches!(d.initial_type(), 1 | 3)).map(|(&v, _)| v).collect();
    claims.claim(
        s,
        "naive PE, mild types: task success (about)",
        "0.60",
        f(mean(&mild_success), 2),
        Some("over the operators of both mild types together"),
    );
    for w in 0..5 {
        claims.claim(
            s,
            &format!("naive PE: time at the lowest gain, {} operators", TYPE_NAMES[w]),
            "-",
            pct(mean(&by_type(&low, m, w))),
            Some("not in the text; for reference"),
        );
    }
}

/// Results: the naive objective, the ablation's part (Table 2).
fn the_ablation(claims: &mut Claims, r: &PaperResults) {
    let s = "Results: the naive objective";
    let a = r.ablation;
    let info = AblationEpistemicFloor.of(a);
    claims.claim(
        s,
        "information only, floor: matched mapping, last 60 s (embodiment)",
        "55% (0.93)",
        format!("{} ({})", pct(mean(&info.metric(|o| o.matched_last60))), f(mean(&info.e_last60()), 2)),
        None,
    );
    claims.claim(
        s,
        "information only, no floor: time at the lowest gain",
        "26%",
        pct(mean(&AblationEpistemicNoFloor.of(a).metric(|o| o.low_gain))),
        None,
    );
    let nf = AblationNaiveFloor.of(a);
    claims.claim(
        s,
        "naive objective + floor: mid gain in the last 60 s",
        "53%",
        pct(mean(&nf.metric(|o| o.mid_gain_last60))),
        None,
    );
    let full = AblationFull.of(a);
    let p = Paired::of(&succ(full), &succ(nf));
    claims.claim(
        s,
        "naive objective + floor: task success vs the UEE's, dz",
        "0.81 vs 0.90, 1.58",
        format!("{} vs {}, {}", f(mean(&succ(nf)), 2), f(mean(&succ(full)), 2), f(p.dz.unwrap_or(f64::NAN), 2)),
        None,
    );
}

/// Results: the dwell.
fn the_dwell(claims: &mut Claims, r: &PaperResults) {
    let s = "Results: the dwell";
    let sw = |c: &ConditionResult| mean(&c.metric(|o| o.switches));
    let m = r.main;
    let uee = Uee.of(m);
    let e_uee = uee.e_last60();
    let nodwell = UeeNoDwell.of(m);
    claims.claim(
        s,
        "setting changes without and with the dwell",
        "3.4 vs 1.5",
        format!("{} vs {}", f(sw(nodwell), 1), f(sw(uee), 1)),
        None,
    );
    claims.claim(
        s,
        "whole-session embodiment without and with the dwell",
        "1.53 vs 1.51",
        format!("{} vs {}", f(mean(&all(nodwell)), 2), f(mean(&all(uee)), 2)),
        None,
    );
    claims.claim(
        s,
        "whole-session difference [95% CI]",
        "0.02 [0.01, 0.03]",
        ci(&Paired::of(&all(nodwell), &all(uee)), 2),
        None,
    );
    claims.claim(
        s,
        "last-60-s difference [95% CI]",
        "0.00 [-0.00, 0.00]",
        ci(&Paired::of(&nodwell.e_last60(), &e_uee), 2),
        None,
    );
}

/// Robustness: model mismatch (Table 3).
fn robustness(claims: &mut Claims, r: &PaperResults) {
    let s = "Robustness";
    let rob = |id: &str| scenario(r.robustness, id);
    claims.claim(
        s,
        "matched model: UEE minus MT [95% CI]",
        "+0.92 [+0.82, +1.03]",
        sci(&diff(rob(ids::MATCHED)), 2),
        None,
    );
    let n45 = rob(ids::NOISE_045);
    claims.claim(
        s,
        "noise 0.45: benefit, final belief",
        "+0.85, 0.60",
        format!("{}, {}", sf(diff(n45).diff, 2), f(final_belief(Uee.of(n45)), 2)),
        None,
    );
    let unaware = rob(ids::GHLT_UNAWARE);
    claims.claim(
        s,
        "GHLT uninformative, controller unaware: benefit [95% CI]",
        "+0.06 [+0.01, +0.10]",
        sci(&diff(unaware), 2),
        None,
    );
    let mixed: Vec<f64> = Uee
        .of(unaware)
        .records
        .iter()
        .map(|rec| mean(&rec.settings[60..].iter().map(|&s| f64::from(u8::from(is_mixed(s)))).collect::<Vec<_>>()))
        .collect();
    claims.claim(s, "GHLT unaware: time at the mixed mapping, last 60 s", "90%", pct(mean(&mixed)), None);
    claims.claim(s, "GHLT unaware: final belief in the true type", "0.27", f(final_belief(Uee.of(unaware)), 2), None);
    let calibrated = rob(ids::GHLT_CALIBRATED);
    claims.claim(
        s,
        "GHLT uninformative, controller calibrated: benefit [95% CI]",
        "+0.64 [+0.53, +0.76]",
        sci(&diff(calibrated), 2),
        None,
    );
}

/// Robustness: what information gain adds, settling and matching under a calibrated model.
fn robustness_information_gain(claims: &mut Claims, r: &PaperResults) {
    let s = "Robustness";
    let rob = |id: &str| scenario(r.robustness, id);
    let calibrated = rob(ids::GHLT_CALIBRATED);
    let epi = |id: &str| {
        let res = scenario(r.epistemic, id);
        Paired::of(&Uee.of(res).e_last60(), &UtilityOnly.of(res).e_last60())
    };
    let p = epi(ids::GHLT_CALIBRATED);
    claims.claim(
        s,
        "calibrated: UEE minus expected utility [95% CI]",
        "0.03 [0.004, 0.048]",
        format!("{} [{}, {}]", f(p.diff, 2), f(p.ci95[0], 3), f(p.ci95[1], 3)),
        None,
    );
    claims.claim(
        s,
        "calibrated: operators whose embodiment differs with and without information gain",
        "23 of 200",
        format!("{} of {}", p.n_differing, scenario(r.epistemic, ids::GHLT_CALIBRATED).draws.len()),
        None,
    );
    let others = [ids::GHLT_UNAWARE, ids::NOISE_045, ids::CONTINUOUS].map(|id| epi(id).diff.abs());
    claims.claim(
        s,
        "other scenarios: largest |UEE minus expected utility|",
        "<= 0.01",
        format!("<= {}", f((others.iter().copied().fold(0.0, f64::max) * 100.0).ceil() / 100.0, 2)),
        Some("the text says within +-0.01; ours rounded up to the next hundredth"),
    );
    let medians = |res: &ScenarioResult, types: &[usize]| -> Vec<f64> {
        let t = Uee.of(res).metric(|o| o.t_matched);
        types.iter().map(|&w| median(&by_type(&t, res, w))).collect()
    };
    claims.claim(
        s,
        "calibrated: median time to settle on the suitable mapping, non-balanced types",
        "25-115 s",
        format!("{} s", range(&medians(calibrated, &[0, 1, 3, 4]), |x| f(x, 0), "-")),
        None,
    );
    claims.claim(
        s,
        "matched model: the same medians",
        "5-15 s",
        format!("{} s", range(&medians(rob(ids::MATCHED), &[0, 1, 2, 3, 4]), |x| f(x, 0), "-")),
        Some("over all five types"),
    );
    let matched = Uee.of(calibrated).metric(|o| o.matched_last60);
    let share = |w: usize| mean(&by_type(&matched, calibrated, w));
    claims.claim(
        s,
        "calibrated: suitable mapping in the last 60 s, mild types",
        "52% and 76%",
        format!("{} and {}", pct(share(1)), pct(share(3))),
        None,
    );
    claims.claim(s, "calibrated: the same, other types", "83-91%", pct_range(&[share(0), share(2), share(4)]), None);
    claims.claim(
        s,
        "calibration prior 0.6 and 0.8: benefit",
        "+0.85 and +0.89",
        format!("{} and {}", sf(diff(rob(ids::GHLT_PRIOR_06)).diff, 2), sf(diff(rob(ids::GHLT_PRIOR_08)).diff, 2)),
        None,
    );
}

/// Robustness: an operator whose cue weighting flips, and drift in the model.
fn robustness_when_the_operator_changes(claims: &mut Claims, r: &PaperResults) {
    let s = "Robustness";
    let rob = |id: &str| scenario(r.robustness, id);
    let flip = rob(ids::FLIP_NO_DRIFT);
    claims.claim(s, "mirrored, no drift: final belief in the new type", "0.15", f(final_belief(Uee.of(flip)), 2), None);
    let ue = embodiment_trajectory(Uee.of(flip));
    let me = embodiment_trajectory(Mt.of(flip));
    claims.claim(
        s,
        "mirrored, no drift: UEE embodiment at 76 s",
        "0.10",
        f(ue[75], 2),
        Some("mean over operators after 76 steps, no smoothing"),
    );
    let below = (60..ue.len()).filter(|&t| ue[t] < me[t]).count();
    claims.claim(
        s,
        "mirrored, no drift: seconds below fixed control",
        "29",
        below.to_string(),
        Some("steps after 60 s at which the UEE's mean embodiment is below MT's"),
    );
    claims.claim(s, "mirrored, no drift: benefit [95% CI]", "+0.06 [-0.00, +0.12]", sci(&diff(flip), 2), None);
    let drifts = ["0.005", "0.010", "0.020"];
    let flips: Vec<f64> = drifts.iter().map(|d| diff(rob(&ids::flip_with_drift(d))).diff).collect();
    claims.claim(
        s,
        "mirrored with drift 0.005-0.02: benefit",
        "+0.91 to +0.96",
        range(&flips, |x| sf(x, 2), " to "),
        None,
    );
    let recovery: Vec<String> = drifts
        .iter()
        .map(|d| {
            let res = rob(&ids::flip_with_drift(d));
            let ma = moving_average(&embodiment_trajectory(Uee.of(res)), 5);
            let pre = mean(&ma[50..60]);
            let dip = (60..ma.len()).min_by(|&a, &b| ma[a].total_cmp(&ma[b])).unwrap_or(60);
            (dip..ma.len()).find(|&t| ma[t] >= 0.9 * pre).map_or("never".into(), |t| format!("{}", t + 1 - 60))
        })
        .collect();
    claims.claim(s, "mirrored with drift: seconds after the change to regain 90% of the pre-change level", "about 35", recovery.join(", "), Some("5-s moving average of the UEE's mean embodiment; pre-change level = its mean over 50-60 s; first time after the dip; drift 0.005, 0.010, 0.020"));
    let costs: Vec<String> = drifts.iter().map(|d| sf(diff(rob(&ids::matched_with_drift(d))).diff, 2)).collect();
    claims.claim(s, "no change, drift in the model: benefit", "+0.90, +0.89, +0.86", costs.join(", "), None);
    let beliefs: Vec<f64> = drifts.iter().map(|d| final_belief(Uee.of(rob(&ids::matched_with_drift(d))))).collect();
    claims.claim(
        s,
        "no change, drift in the model: final belief",
        "0.83 to 0.72",
        format!("{} to {}", f(beliefs[0], 2), f(beliefs[2], 2)),
        None,
    );
}

/// Out of the model family.
fn out_of_the_model_family(claims: &mut Claims, r: &PaperResults) {
    let s = "Out of the model family";
    let oof = |id: &str| gen(scenario(r.out_of_family, id));
    let share = |(um, om, _): &(Paired, Paired, Paired)| pct(um.diff / om.diff);
    let fam = oof(ids::IN_FAMILY);
    let cont = oof(ids::CONTINUOUS);
    claims.claim(
        s,
        "in family: UEE minus MT [95% CI]",
        "+0.96 [0.86, 1.06]",
        format!("{} [{}, {}]", sf(fam.0.diff, 2), f(fam.0.ci95[0], 2), f(fam.0.ci95[1], 2)),
        None,
    );
    claims.claim(
        s,
        "continuous: UEE minus MT [95% CI]",
        "+0.52 [0.41, 0.63]",
        format!("{} [{}, {}]", sf(cont.0.diff, 2), f(cont.0.ci95[0], 2), f(cont.0.ci95[1], 2)),
        None,
    );
    claims.claim(
        s,
        "gap to the Oracle, in family and continuous [95% CI]",
        "-0.01 and -0.10 [-0.14, -0.06]",
        format!("{} and {}", f(fam.2.diff, 2), ci(&cont.2, 2)),
        None,
    );
    claims.claim(
        s,
        "share of the Oracle's gain, continuous and in family",
        "84% and 99%",
        format!("{} and {}", share(&cont), share(&fam)),
        None,
    );
    claims.claim(s, "continuous: the Oracle's own gain", "+0.62", sf(cont.1.diff, 2), None);
    let tri = oof(ids::TRIANGULAR);
    claims.claim(
        s,
        "triangular match: benefit, share of the Oracle's gain",
        "+0.95, 97%",
        format!("{}, {}", sf(tri.0.diff, 2), share(&tri)),
        None,
    );
    let wide = oof(ids::WIDER);
    claims.claim(
        s,
        "match 1.6x wider: benefit, Oracle's gain",
        "+0.50, +0.51",
        format!("{}, {}", sf(wide.0.diff, 2), sf(wide.1.diff, 2)),
        None,
    );
    let ct = oof(ids::CONTINUOUS_TRIANGULAR);
    claims.claim(
        s,
        "continuous + triangular: benefit [95% CI], share",
        "+0.38 [0.28, 0.48], 82%",
        format!("{} [{}, {}], {}", sf(ct.0.diff, 2), f(ct.0.ci95[0], 2), f(ct.0.ci95[1], 2), share(&ct)),
        None,
    );
}

/// Population variety.
fn population_variety(claims: &mut Claims, r: &PaperResults) {
    let s = "Population variety";
    let sw = |id: &str| gen(scenario(r.sweep, id));
    claims.claim(
        s,
        "no balanced operators: MT mapping, UEE minus MT [95% CI]",
        "visual, +0.84 [0.72, 0.96]",
        {
            let res = scenario(r.sweep, &ids::balanced_fraction("0.0"));
            let p = sw(&ids::balanced_fraction("0.0")).0;
            let mapping =
                uee_embodiment::Setting::from_index(res.mechanical_transparency).map_or("?", |s| s.mapping_name());
            format!("{mapping}, {} [{}, {}]", sf(p.diff, 2), f(p.ci95[0], 2), f(p.ci95[1], 2))
        },
        None,
    );
    let p = sw(&ids::balanced_fraction("0.8")).0;
    claims.claim(
        s,
        "80% balanced: UEE minus MT [95% CI]",
        "+0.26 [0.18, 0.34]",
        format!("{} [{}, {}]", sf(p.diff, 2), f(p.ci95[0], 2), f(p.ci95[1], 2)),
        None,
    );
    let p = sw(&ids::balanced_fraction("1.0")).0;
    claims.claim(s, "all balanced: UEE minus MT [95% CI]", "-0.02 [-0.04, -0.01]", ci(&p, 2), None);
    let worst = r.sweep.iter().map(|res| gen(res).2.diff.abs()).fold(0.0, f64::max);
    claims.claim(
        s,
        "largest distance of the UEE from the Oracle over the sweep",
        "within 0.03",
        format!("within {}", f((worst * 100.0).ceil() / 100.0, 2)),
        Some("rounded up to the next hundredth"),
    );
}

/// One of the five types, by position and name.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TypeName {
    pub position: f64,
    pub name: &'static str,
}

/// `claims.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClaimsFile<'a> {
    pub n_compared: usize,
    pub n_agree: usize,
    pub types: Vec<TypeName>,
    pub claims: &'a [Claim],
}

pub fn claims_file(claims: &[Claim]) -> ClaimsFile<'_> {
    ClaimsFile {
        n_compared: claims.iter().filter(|c| c.paper != "-").count(),
        n_agree: claims.iter().filter(|c| c.agrees).count(),
        types: TYPE_POSITIONS.iter().zip(TYPE_NAMES).map(|(&position, name)| TypeName { position, name }).collect(),
        claims,
    }
}
