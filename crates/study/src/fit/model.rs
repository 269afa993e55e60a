//! What a fit estimates: the operator model a UEE controller holds ([`OperatorModel`]), the
//! parameters that may be freed ([`Parameter`]), and the coordinates the optimizer moves in.

use serde::{Deserialize, Serialize};
use uee_embodiment::{MatchFunction, PopulationModel, UeeConfig};

use super::FitError;

/// The controller's model of its operators: dynamics, signals and match ([`PopulationModel`]),
/// the cue-weighting types it distinguishes and its prior over them, and how fast cue weighting
/// drifts (`B_W = (1 - d) I + d / n`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatorModel {
    pub model: PopulationModel,
    pub types: Vec<f64>,
    /// Over `types`, summing to one.
    pub type_prior: Vec<f64>,
    pub drift: f64,
}

impl OperatorModel {
    /// The model a controller configuration holds (its `start_prior` normalized, uniform if none).
    pub fn of_controller(config: &UeeConfig) -> Result<Self, FitError> {
        let n = config.types.len();
        if n == 0 {
            return Err(FitError::Model("types: the controller distinguishes no types".into()));
        }
        let type_prior = match &config.start_prior {
            None => vec![1.0 / n as f64; n],
            Some(p) if p.len() != n => {
                return Err(FitError::Model(format!("start_prior has {} entries for {n} types", p.len())));
            }
            Some(p) => {
                let total: f64 = p.iter().sum();
                if !(total > 0.0 && total.is_finite()) || p.iter().any(|x| x.is_nan() || *x < 0.0) {
                    return Err(FitError::Model("start_prior must be non-negative with a positive sum".into()));
                }
                p.iter().map(|x| x / total).collect()
            }
        };
        Ok(Self { model: config.model, types: config.types.clone(), type_prior, drift: config.drift })
    }

    /// `config` with this model in it: what `uee control --config` and experiment files take.
    pub fn into_controller(self, mut config: UeeConfig) -> UeeConfig {
        config.model = self.model;
        config.types = self.types;
        config.start_prior = Some(self.type_prior);
        config.drift = self.drift;
        config
    }
}

/// A family of match functions; a fit estimates its width.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MatchFamily {
    /// `exp(-0.5 ((pos - mpos) / sigma)^2)`, starting at sigma 0.5 (the paper's).
    Gaussian,
    /// `max(0, 1 - |pos - mpos| / width)`, starting at width 1.
    Triangular,
}

impl MatchFamily {
    pub fn of(m: &MatchFunction) -> Self {
        match m {
            MatchFunction::Gaussian { .. } => Self::Gaussian,
            MatchFunction::Triangular { .. } => Self::Triangular,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Gaussian => "gaussian",
            Self::Triangular => "triangular",
        }
    }

    pub fn parse(name: &str) -> Result<Self, FitError> {
        match name {
            "gaussian" => Ok(Self::Gaussian),
            "triangular" => Ok(Self::Triangular),
            other => Err(FitError::Parameter(format!("unknown match {other:?}; allowed: gaussian, triangular"))),
        }
    }

    /// `m` if it is of this family, else the family's starting member.
    pub fn member(self, m: MatchFunction) -> MatchFunction {
        match (self, m) {
            (Self::Gaussian, MatchFunction::Triangular { .. }) => MatchFunction::Gaussian { sigma: 0.5 },
            (Self::Triangular, MatchFunction::Gaussian { .. }) => MatchFunction::Triangular { width: 1.0 },
            _ => m,
        }
    }
}

/// A parameter of the operator model that a fit may estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Parameter {
    Up,
    Down,
    LowGainPenalty,
    Lapse,
    Noise,
    PupilSlope,
    GhltSlope,
    /// The match function's width: the Gaussian's sigma or the triangle's half-width.
    MatchWidth,
    Drift,
    /// The prior over types (one fewer free coordinate than types).
    TypePrior,
}

impl Parameter {
    pub const ALL: [Parameter; 10] = [
        Self::Up,
        Self::Down,
        Self::LowGainPenalty,
        Self::Lapse,
        Self::Noise,
        Self::PupilSlope,
        Self::GhltSlope,
        Self::MatchWidth,
        Self::Drift,
        Self::TypePrior,
    ];

    /// What a fit frees unless told otherwise: everything but the drift.
    pub fn default_free() -> Vec<Parameter> {
        Self::ALL.into_iter().filter(|p| *p != Self::Drift).collect()
    }

    /// The name `--free` takes.
    pub fn name(self) -> &'static str {
        match self {
            Self::Up => "up",
            Self::Down => "down",
            Self::LowGainPenalty => "low_gain_penalty",
            Self::Lapse => "lapse",
            Self::Noise => "noise",
            Self::PupilSlope => "pupil_slope",
            Self::GhltSlope => "ghlt_slope",
            Self::MatchWidth => "match_width",
            Self::Drift => "drift",
            Self::TypePrior => "type_prior",
        }
    }

    /// Its key in a `[controller]` section.
    pub fn key(self, model: &OperatorModel) -> &'static str {
        match self {
            Self::Up => "model.rates.up",
            Self::Down => "model.rates.down",
            Self::LowGainPenalty => "model.rates.low_gain_penalty",
            Self::Lapse => "model.rates.lapse",
            Self::Noise => "model.signals.noise",
            Self::PupilSlope => "model.signals.pupil_slope",
            Self::GhltSlope => "model.signals.ghlt_slope",
            Self::MatchWidth => match model.model.match_fn {
                MatchFunction::Gaussian { .. } => "model.match_fn.sigma",
                MatchFunction::Triangular { .. } => "model.match_fn.width",
            },
            Self::Drift => "drift",
            Self::TypePrior => "start_prior",
        }
    }

    pub fn parse(name: &str) -> Result<Self, FitError> {
        Self::ALL.into_iter().find(|p| p.name() == name).ok_or_else(|| {
            let allowed: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
            FitError::Parameter(format!("unknown parameter {name:?}; allowed: {}", allowed.join(", ")))
        })
    }

    /// A list of names as `--free` takes it: names, `all`, `none` (`all` and `none` alone).
    pub fn parse_list<S: AsRef<str>>(names: &[S]) -> Result<Vec<Self>, FitError> {
        let mut out = Vec::new();
        let whole = names.iter().find(|n| matches!(n.as_ref().trim(), "all" | "none"));
        if let (Some(w), true) = (whole, names.len() > 1) {
            return Err(FitError::Parameter(format!(
                "{:?} stands alone: give it by itself, or a list of parameter names",
                w.as_ref().trim()
            )));
        }
        for n in names {
            match n.as_ref().trim() {
                "all" => out.extend(Self::ALL),
                "none" => {}
                name => out.push(Self::parse(name).map_err(|e| FitError::Parameter(format!("{e}, all, none")))?),
            }
        }
        Ok(out)
    }

    /// The open interval a scalar parameter is estimated in. The rate bounds keep every
    /// embodiment transition a distribution: from the middle level `p_up + p_down` is at most
    /// `max(kappa up, down) + penalty + lapse`, which is at most `0.45 + 0.35 + 0.2` at low gain
    /// (`kappa = 0.2`) and `0.8 + 0.2` at the others.
    pub fn bounds(self) -> Option<(f64, f64)> {
        match self {
            Self::Up => Some((0.0, 0.8)),
            Self::Down => Some((0.0, 0.45)),
            Self::LowGainPenalty => Some((0.0, 0.35)),
            Self::Lapse => Some((0.0, 0.2)),
            Self::Noise => Some((0.0, 1.0)),
            Self::PupilSlope | Self::GhltSlope => Some((-2.0, 2.0)),
            Self::MatchWidth => Some((0.05, 3.0)),
            Self::Drift => Some((0.0, 0.5)),
            Self::TypePrior => None,
        }
    }

    /// A scalar parameter's value in `m`.
    pub fn get(self, m: &OperatorModel) -> f64 {
        let p = &m.model;
        match self {
            Self::Up => p.rates.up,
            Self::Down => p.rates.down,
            Self::LowGainPenalty => p.rates.low_gain_penalty,
            Self::Lapse => p.rates.lapse,
            Self::Noise => p.signals.noise,
            Self::PupilSlope => p.signals.pupil_slope,
            Self::GhltSlope => p.signals.ghlt_slope,
            Self::MatchWidth => match p.match_fn {
                MatchFunction::Gaussian { sigma } => sigma,
                MatchFunction::Triangular { width } => width,
            },
            Self::Drift => m.drift,
            Self::TypePrior => f64::NAN,
        }
    }

    fn set(self, m: &mut OperatorModel, v: f64) {
        let p = &mut m.model;
        match self {
            Self::Up => p.rates.up = v,
            Self::Down => p.rates.down = v,
            Self::LowGainPenalty => p.rates.low_gain_penalty = v,
            Self::Lapse => p.rates.lapse = v,
            Self::Noise => p.signals.noise = v,
            Self::PupilSlope => p.signals.pupil_slope = v,
            Self::GhltSlope => p.signals.ghlt_slope = v,
            Self::MatchWidth => match &mut p.match_fn {
                MatchFunction::Gaussian { sigma } => *sigma = v,
                MatchFunction::Triangular { width } => *width = v,
            },
            Self::Drift => m.drift = v,
            Self::TypePrior => {}
        }
    }
}

/// The free parameters laid out as one vector. In the *natural* coordinates `theta` a scalar is
/// itself and the type prior is `n - 1` log-ratios `ln(pi_k / pi_0)`; the optimizer moves in
/// unbounded coordinates `u`, a scalar being `lo + (hi - lo) * sigmoid(u)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Coordinates {
    free: Vec<Parameter>,
    n_types: usize,
}

fn sigmoid(u: f64) -> f64 {
    1.0 / (1.0 + (-u).exp())
}

impl Coordinates {
    /// `free` in the order of [`Parameter::ALL`], each once.
    pub fn new(free: &[Parameter], n_types: usize) -> Self {
        let free = Parameter::ALL.into_iter().filter(|p| free.contains(p)).collect();
        Self { free, n_types }
    }

    pub fn free(&self) -> &[Parameter] {
        &self.free
    }

    /// How many numbers are estimated.
    pub fn len(&self) -> usize {
        self.free.iter().map(|p| self.width(*p)).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn width(&self, p: Parameter) -> usize {
        if p == Parameter::TypePrior {
            self.n_types - 1
        } else {
            1
        }
    }

    /// `(parameter, its first coordinate)` for each free parameter.
    pub fn slots(&self) -> impl Iterator<Item = (Parameter, usize)> + '_ {
        let mut at = 0;
        self.free.iter().map(move |&p| {
            let slot = (p, at);
            at += self.width(p);
            slot
        })
    }

    pub fn theta_of(&self, m: &OperatorModel) -> Vec<f64> {
        let mut theta = vec![0.0; self.len()];
        for (p, at) in self.slots() {
            if p == Parameter::TypePrior {
                for k in 1..self.n_types {
                    theta[at + k - 1] = (m.type_prior[k] / m.type_prior[0]).ln();
                }
            } else {
                theta[at] = p.get(m);
            }
        }
        theta
    }

    /// `base` with the free parameters set from `theta`.
    pub fn model_at(&self, base: &OperatorModel, theta: &[f64]) -> OperatorModel {
        let mut m = base.clone();
        for (p, at) in self.slots() {
            if p == Parameter::TypePrior {
                let z = &theta[at..at + self.n_types - 1];
                let top = z.iter().fold(0.0f64, |a, &b| a.max(b));
                let mut weights: Vec<f64> =
                    std::iter::once(-top).chain(z.iter().map(|x| x - top)).map(f64::exp).collect();
                let total: f64 = weights.iter().sum();
                weights.iter_mut().for_each(|w| *w /= total);
                m.type_prior = weights;
            } else {
                p.set(&mut m, theta[at]);
            }
        }
        m
    }

    pub fn theta_of_u(&self, u: &[f64]) -> Vec<f64> {
        self.map(u, |(lo, hi), x| lo + (hi - lo) * sigmoid(x))
    }

    /// `u` of `theta`, a scalar kept a little inside its bounds.
    pub fn u_of_theta(&self, theta: &[f64]) -> Vec<f64> {
        self.map(theta, |(lo, hi), x| {
            let f = ((x - lo) / (hi - lo)).clamp(1e-6, 1.0 - 1e-6);
            (f / (1.0 - f)).ln()
        })
    }

    /// `d theta / d u`, coordinate by coordinate.
    pub fn dtheta_du(&self, u: &[f64]) -> Vec<f64> {
        let mut d = self.map(u, |(lo, hi), x| {
            let s = sigmoid(x);
            (hi - lo) * s * (1.0 - s)
        });
        for (p, at) in self.slots() {
            if p == Parameter::TypePrior {
                d[at..at + self.n_types - 1].fill(1.0);
            }
        }
        d
    }

    fn map(&self, x: &[f64], f: impl Fn((f64, f64), f64) -> f64) -> Vec<f64> {
        let mut out = x.to_vec();
        for (p, at) in self.slots() {
            if let Some(bounds) = p.bounds() {
                out[at] = f(bounds, x[at]);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_and_none_stand_alone_in_a_list_of_free_parameters() {
        assert_eq!(Parameter::parse_list(&["all"]).unwrap(), Parameter::ALL.to_vec());
        assert!(Parameter::parse_list(&["none"]).unwrap().is_empty());
        assert_eq!(Parameter::parse_list(&["noise", "up"]).unwrap(), vec![Parameter::Noise, Parameter::Up]);
        for bad in [&["all", "none"][..], &["noise", "all"], &["none", "noise"]] {
            let e = Parameter::parse_list(bad).unwrap_err().to_string();
            assert!(e.contains("stands alone"), "{bad:?}: {e}");
        }
    }

    fn paper() -> OperatorModel {
        OperatorModel::of_controller(&UeeConfig::default()).unwrap()
    }

    #[test]
    fn coordinates_round_trip() {
        let mut m = paper();
        m.type_prior = vec![0.1, 0.2, 0.3, 0.15, 0.25];
        m.drift = 0.1;
        let c = Coordinates::new(&Parameter::ALL, 5);
        assert_eq!(c.len(), 9 + 4);
        let theta = c.theta_of(&m);
        let back = c.model_at(&paper(), &theta);
        for (a, b) in back.type_prior.iter().zip(&m.type_prior) {
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(back.model, m.model);
        let u = c.u_of_theta(&theta);
        let again = c.theta_of_u(&u);
        for (a, b) in again.iter().zip(&theta) {
            assert!((a - b).abs() < 1e-12, "{a} {b}");
        }
    }

    #[test]
    fn parameters_parse_by_name_and_refuse_others() {
        for p in Parameter::ALL {
            assert_eq!(Parameter::parse(p.name()).unwrap(), p);
        }
        let e = Parameter::parse("sigma").unwrap_err().to_string();
        assert!(e.contains("\"sigma\"") && e.contains("match_width"), "{e}");
    }
}
