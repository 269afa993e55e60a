//! The population model (SPEC section 1): how embodiment moves under a setting, what the implicit
//! signals and the task outcome look like at each embodiment level, long-run embodiment, and the
//! Oracle and Mechanical Transparency settings.

use crate::setting::{Gain, Mapping, Setting, MAPPING_POSITIONS};

/// The five cue-weighting types on [-1, 1]: strongly visual ... strongly proprioceptive.
pub const TYPE_POSITIONS: [f64; 5] = [-1.0, -0.6, 0.0, 0.6, 1.0];

/// The names of the five types, in the order of [`TYPE_POSITIONS`].
pub const TYPE_NAMES: [&str; 5] =
    ["vision-dominant", "mildly vision", "balanced", "mildly proprioceptive", "proprioception-dominant"];

/// Centres of the three signal bins.
const BIN_CENTRES: [f64; 3] = [0.0, 0.5, 1.0];
/// Widths of the soft bins: pupil, GTE, GHLT, LAT.
const BIN_WIDTHS: [f64; 4] = [0.55, 0.55, 0.35, 0.55];
/// P(task success) by gain, and its shift by embodiment level.
const TASK_SUCCESS_BY_GAIN: [f64; 3] = [0.45, 0.70, 0.85];
const TASK_SUCCESS_BY_EMBODIMENT: [f64; 3] = [-0.1, 0.0, 0.1];
/// Transition probabilities are capped here.
const MAX_MOVE: f64 = 0.95;

/// How well a mapping suits an operator's cue weighting.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum MatchFunction {
    /// `exp(-0.5 ((pos - mpos) / sigma)^2)`; the paper's model has sigma 0.5, "1.6x wider" 0.8.
    Gaussian { sigma: f64 },
    /// `max(0, 1 - |pos - mpos| / width)`; the out-of-family analysis uses width 1.
    Triangular { width: f64 },
}

impl MatchFunction {
    /// The paper's match, a Gaussian with sigma 0.5.
    pub const PAPER: Self = Self::Gaussian { sigma: 0.5 };

    /// `mu(pos, mapping)`.
    pub fn eval(&self, position: f64, mapping: usize) -> f64 {
        let d = position - MAPPING_POSITIONS[mapping];
        match *self {
            Self::Gaussian { sigma } => {
                let z = d / sigma;
                (-0.5 * (z * z)).exp()
            }
            Self::Triangular { width } => (1.0 - d.abs() / width).max(0.0),
        }
    }
}

impl Default for MatchFunction {
    fn default() -> Self {
        Self::PAPER
    }
}

/// Embodiment dynamics: rates of moving up and down, the low-gain penalty `lambda`, the lapse rate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Rates {
    pub up: f64,
    pub down: f64,
    pub low_gain_penalty: f64,
    pub lapse: f64,
}

impl Default for Rates {
    /// The population values (0.25, 0.25, 0.25, 0.03).
    fn default() -> Self {
        Self { up: 0.25, down: 0.25, low_gain_penalty: 0.25, lapse: 0.03 }
    }
}

/// How the implicit signals depend on embodiment: noise `eps`, the pupil's conflict slope and
/// the gaze-hand lead time's cue-weighting slope.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SignalModel {
    pub noise: f64,
    pub pupil_slope: f64,
    pub ghlt_slope: f64,
}

impl Default for SignalModel {
    /// The controller's values (eps 0.1, pupil slope 0.4, GHLT slope 0.35).
    fn default() -> Self {
        Self { noise: 0.1, pupil_slope: 0.4, ghlt_slope: 0.35 }
    }
}

/// A full model of one kind of operator: dynamics, signals and match.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PopulationModel {
    pub rates: Rates,
    pub signals: SignalModel,
    pub match_fn: MatchFunction,
}

/// `softbins(nu, width)`: Gaussian weights on the bin centres, normalized.
fn softbins(nu: f64, width: f64) -> [f64; 3] {
    let mut p = BIN_CENTRES.map(|c| {
        let z = (c - nu) / width;
        (-0.5 * (z * z)).exp()
    });
    let total = p[0] + p[1] + p[2];
    for v in p.iter_mut() {
        *v /= total;
    }
    p
}

impl PopulationModel {
    /// `B_E[:, e, pos, s]` as a row: the distribution of the next embodiment level from `e`.
    pub fn embodiment_transition(&self, position: f64, s: Setting, e: usize) -> [f64; 3] {
        let mu = self.match_fn.eval(position, s.mapping().index());
        let kappa = s.gain().kappa();
        let r = &self.rates;
        let mut p_up = (r.up * mu * kappa).min(MAX_MOVE);
        let penalty = if s.gain() == Gain::Low { r.low_gain_penalty } else { 0.0 };
        let mut p_down = (r.down * (1.0 - mu) + penalty + r.lapse).min(MAX_MOVE);
        if e == 2 {
            p_up = 0.0;
        }
        if e == 0 {
            p_down = 0.0;
        }
        let mut row = [0.0; 3];
        row[e] = 1.0 - p_up - p_down;
        if e < 2 {
            row[e + 1] = p_up;
        }
        if e > 0 {
            row[e - 1] = p_down;
        }
        row
    }

    /// The distributions of the four implicit signals (pupil, GTE, GHLT, LAT) at embodiment `e`,
    /// position `position`, setting `s`, each mixed with the noise.
    pub fn signal_likelihoods(&self, position: f64, s: Setting, e: usize) -> [[f64; 3]; 4] {
        let e_n = e as f64 / 2.0;
        let kappa = s.gain().kappa();
        let conflict = kappa * (1.0 - self.match_fn.eval(position, s.mapping().index()));
        let sig = &self.signals;
        let pupil = (0.75 - 0.5 * e_n + sig.pupil_slope * conflict).clamp(0.0, 1.0);
        let gte = 1.0 - e_n;
        let ghlt = (0.5 + sig.ghlt_slope * position + 0.2 * (e_n - 0.5)).clamp(0.0, 1.0);
        let lat = e_n;
        let eps = sig.noise;
        let mut out = [[0.0; 3]; 4];
        for (k, nu) in [pupil, gte, ghlt, lat].into_iter().enumerate() {
            out[k] = softbins(nu, BIN_WIDTHS[k]).map(|p| (1.0 - eps) * p + eps / 3.0);
        }
        out
    }

    /// P(task outcome) at embodiment `e` and setting `s`: (success, error).
    pub fn task_likelihood(s: Setting, e: usize) -> [f64; 2] {
        let p = TASK_SUCCESS_BY_GAIN[s.gain().index()] + TASK_SUCCESS_BY_EMBODIMENT[e];
        [p, 1.0 - p]
    }

    /// The stationary distribution of embodiment when held at `s`. The chain only moves one level
    /// at a time, so detailed balance gives it exactly.
    pub fn stationary(&self, position: f64, s: Setting) -> [f64; 3] {
        let up0 = self.embodiment_transition(position, s, 0)[1];
        let row1 = self.embodiment_transition(position, s, 1);
        let down2 = self.embodiment_transition(position, s, 2)[1];
        let (up1, down1) = (row1[2], row1[0]);
        let pi1 = up0 / down1;
        let pi2 = pi1 * up1 / down2;
        let total = 1.0 + pi1 + pi2;
        [1.0 / total, pi1 / total, pi2 / total]
    }
}

/// Long-run embodiment of an operator at `position` held at `s`: the mean stationary level.
pub fn long_run_embodiment(model: &PopulationModel, position: f64, s: Setting) -> f64 {
    let pi = model.stationary(position, s);
    pi[1] + 2.0 * pi[2]
}

/// The Oracle setting for a position: the maximal key `(round(long-run level, 9), gain)` over all
/// nine settings, the first on full ties.
pub fn oracle_setting(model: &PopulationModel, position: f64) -> Setting {
    let key = |s: Setting| ((long_run_embodiment(model, position, s) * 1e9).round() as i64, s.gain());
    let mut best = Setting::ALL[0];
    for s in Setting::ALL.into_iter().skip(1) {
        if key(s) > key(best) {
            best = s;
        }
    }
    best
}

/// The Mechanical Transparency setting for a population given as weighted positions: over the
/// high-gain settings (6, 7, 8), the first maximal weighted mean long-run level.
pub fn mechanical_transparency(model: &PopulationModel, positions: &[(f64, f64)]) -> Setting {
    let score = |s: Setting| -> f64 { positions.iter().map(|&(pos, w)| w * long_run_embodiment(model, pos, s)).sum() };
    let mut high = Mapping::ALL.into_iter().map(|m| Setting::new(Gain::High, m));
    let mut best = high.next().expect("three mappings");
    for s in high {
        if score(s) > score(best) {
            best = s;
        }
    }
    best
}
