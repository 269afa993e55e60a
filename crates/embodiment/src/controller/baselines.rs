//! The controllers the UEE is compared with: a fixed setting (Mechanical Transparency, Oracle),
//! a replayed schedule (Yoked), the Thompson-sampling and UCB bandits.

use super::*;

/// A fixed setting for the whole session (Mechanical Transparency, Oracle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedSetting(pub Setting);

impl Controller for FixedSetting {
    fn setting(&self) -> Setting {
        self.0
    }

    fn observe(&mut self, _t: usize, _obs: &Observation) -> Result<Decision, ControllerError> {
        Ok(Decision { setting: self.0, changed: false, choice_step: false })
    }

    fn observe_partial(&mut self, _t: usize, _reading: &Reading) -> Result<Decision, ControllerError> {
        Ok(Decision { setting: self.0, changed: false, choice_step: false })
    }
}

/// Replays a recorded schedule of settings (the Yoked control).
#[derive(Debug, Clone, PartialEq)]
pub struct Yoked {
    pub(super) schedule: Vec<Setting>,
    pub(super) next: usize,
}

impl Yoked {
    pub fn new(schedule: Vec<usize>) -> Result<Self, ControllerError> {
        if schedule.is_empty() {
            return Err(config_error("schedule", "is empty"));
        }
        let schedule = schedule
            .iter()
            .map(|&s| {
                Setting::from_index(s).ok_or_else(|| {
                    config_error("schedule", format!("{s} is not a setting: allowed 0 to {}", NUM_SETTINGS - 1))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self { schedule, next: 0 })
    }
}

impl Controller for Yoked {
    fn setting(&self) -> Setting {
        self.schedule[self.next.min(self.schedule.len() - 1)]
    }

    fn observe(&mut self, t: usize, _obs: &Observation) -> Result<Decision, ControllerError> {
        self.observe_partial(t, &[None; 5])
    }

    fn observe_partial(&mut self, t: usize, _reading: &Reading) -> Result<Decision, ControllerError> {
        let before = self.setting();
        self.next = t + 1;
        if self.next > self.schedule.len() {
            return Err(ControllerError::ScheduleTooShort { len: self.schedule.len(), t: self.next });
        }
        let setting = self.setting();
        Ok(Decision { setting, changed: setting != before, choice_step: false })
    }
}

/// How a bandit picks an arm.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BanditRule {
    /// Draw `beta(a, b)` for each arm in order, take the first maximal.
    Thompson,
    /// The first untried arm, else the first maximal `mean + c sqrt(2 ln N / n)`.
    Ucb { c: f64 },
}

/// A multi-armed bandit over settings (SPEC section 4): reward per step
/// `([task success] + [GTE low] + [LAT high]) / 3`, Beta(1, 1) priors, a new arm every `every` steps.
#[derive(Debug, Clone)]
pub struct Bandit {
    pub(super) rule: BanditRule,
    pub(super) arms: Vec<Setting>,
    pub(super) current: usize,
    pub(super) every: usize,
    pub(super) rng: Generator,
    pub(super) a: Vec<f64>,
    pub(super) b: Vec<f64>,
    pub(super) n: Vec<f64>,
    pub(super) total: Vec<f64>,
}

impl Bandit {
    /// A bandit over `arms` starting at `start`, drawing from `rng`.
    pub fn new(
        rule: BanditRule,
        arms: Vec<Setting>,
        start: Setting,
        every: usize,
        rng: Generator,
    ) -> Result<Self, ControllerError> {
        if arms.is_empty() {
            return Err(config_error("arms", "needs at least one arm"));
        }
        if every == 0 {
            return Err(config_error("every", "must be at least 1"));
        }
        if let BanditRule::Ucb { c } = rule {
            if !(c.is_finite() && c >= 0.0) {
                return Err(config_error("c", format!("must be a non-negative number, got {c}")));
            }
        }
        let current = arms.iter().position(|&s| s == start).ok_or_else(|| {
            let arms: Vec<usize> = arms.iter().map(|a| a.index()).collect();
            config_error("start", format!("setting {} is not one of the arms {arms:?}", start.index()))
        })?;
        let k = arms.len();
        Ok(Self {
            rule,
            arms,
            current,
            every,
            rng,
            a: vec![1.0; k],
            b: vec![1.0; k],
            n: vec![0.0; k],
            total: vec![0.0; k],
        })
    }

    /// The paper's bandit of a rule: over the feedback floor, starting at MT, a new arm every 5
    /// steps.
    pub fn paper(rule: BanditRule, rng: Generator) -> Result<Self, ControllerError> {
        Self::new(rule, Setting::above_floor().collect(), MECHANICAL_TRANSPARENCY, 5, rng)
    }

    /// Thompson sampling over the feedback floor, starting at MT (the paper's TS).
    pub fn thompson(rng: Generator) -> Self {
        Self::paper(BanditRule::Thompson, rng).expect("valid bandit")
    }

    /// UCB with c = 0.1 over the feedback floor, starting at MT (the paper's UCB).
    pub fn ucb(rng: Generator) -> Self {
        Self::paper(BanditRule::Ucb { c: 0.1 }, rng).expect("valid bandit")
    }

    pub(super) fn pick(&mut self) -> Result<usize, ControllerError> {
        let first_max = |values: &[f64]| {
            let mut best = 0;
            for k in 1..values.len() {
                if values[k] > values[best] {
                    best = k;
                }
            }
            best
        };
        Ok(match self.rule {
            BanditRule::Thompson => {
                let mut draws = Vec::with_capacity(self.arms.len());
                for k in 0..self.arms.len() {
                    draws.push(self.rng.beta(self.a[k], self.b[k])?);
                }
                first_max(&draws)
            }
            BanditRule::Ucb { c } => match self.n.iter().position(|&n| n == 0.0) {
                Some(untried) => untried,
                None => {
                    let pulls: f64 = self.n.iter().sum();
                    let scores: Vec<f64> = (0..self.arms.len())
                        .map(|k| self.total[k] / self.n[k] + c * (2.0 * pulls.ln() / self.n[k]).sqrt())
                        .collect();
                    first_max(&scores)
                }
            },
        })
    }
}

impl Controller for Bandit {
    fn setting(&self) -> Setting {
        self.arms[self.current]
    }

    fn observe(&mut self, t: usize, obs: &Observation) -> Result<Decision, ControllerError> {
        self.observe_partial(t, &obs.map(Some))
    }

    /// A missing modality is no hit: the reward counts what was seen to go well.
    fn observe_partial(&mut self, t: usize, reading: &Reading) -> Result<Decision, ControllerError> {
        let hits =
            u8::from(reading[TASK] == Some(0)) + u8::from(reading[GTE] == Some(0)) + u8::from(reading[LAT] == Some(2));
        let r = f64::from(hits) / 3.0;
        let k = self.current;
        self.a[k] += r;
        self.b[k] += 1.0 - r;
        self.n[k] += 1.0;
        self.total[k] += r;
        let before = self.setting();
        let choice_step = t % self.every == self.every - 1;
        if choice_step {
            self.current = self.pick()?;
        }
        let setting = self.setting();
        Ok(Decision { setting, changed: setting != before, choice_step })
    }
}
