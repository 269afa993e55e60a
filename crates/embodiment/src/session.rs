//! Sessions and their outcomes (SPEC section 5).

use crate::controller::{Controller, ControllerError, Decision};
use crate::observation::{Observation, Reading, TASK};
use crate::operator::{OperatorError, SyntheticOperator};
use crate::setting::{Gain, Setting};
use crate::signals::{Agreement, RawLoop, RawSignals, RawSignalsError, StreamError};

/// The paper's session length, in one-second steps.
pub const SESSION_STEPS: usize = 120;

/// The outcome window: the last 60 s of a session (steps 60..120 of the paper's), or the whole
/// session when it is shorter.
pub const OUTCOME_WINDOW: usize = 60;

/// The steps of the outcome window of a session of `steps` steps.
pub fn outcome_window(steps: usize) -> std::ops::Range<usize> {
    steps.saturating_sub(OUTCOME_WINDOW)..steps
}

/// What a session records beyond settings, embodiment and success.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SessionOptions {
    /// Record the belief in the true type and the MAP type at every step.
    pub record_beliefs: bool,
    /// Record the observations and the full posteriors at every step (a microscope, not for studies).
    pub record_trace: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error(transparent)]
    Operator(#[from] OperatorError),
    #[error(transparent)]
    Controller(#[from] ControllerError),
    #[error(transparent)]
    Raw(#[from] RawSignalsError),
    #[error("raw samples: {0}")]
    Stream(#[from] StreamError),
}

/// Everything one session produced, step by step.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SessionRecord {
    /// The setting in force at each step.
    pub settings: Vec<u8>,
    /// Embodiment after each step's move.
    pub embodiment: Vec<u8>,
    pub success: Vec<bool>,
    /// Whether the step's mapping is the Oracle's mapping for the operator's type at that step.
    pub matched: Vec<bool>,
    /// The operator's (reported) type at each step.
    pub true_type: Vec<u8>,
    /// The true type among the controller's types, the one `belief_true` and `map_type` refer to
    /// (the five types' index unless the controller models other types; empty unless recorded).
    #[serde(default)]
    pub belief_type: Vec<u8>,
    /// The controller's belief in the true type (empty unless recorded).
    pub belief_true: Vec<f64>,
    /// The controller's MAP type, the first maximal (empty unless recorded).
    pub map_type: Vec<u8>,
    /// The observed bins (empty unless traced).
    pub observations: Vec<Observation>,
    /// The posterior over every factor after each step (empty unless traced or the controller has none).
    pub posteriors: Vec<Vec<Vec<f64>>>,
    /// Whether each step was a choice step (empty unless traced).
    pub choice_steps: Vec<bool>,
    /// A raw session's samples (traced raw sessions only; not serialized).
    #[serde(skip)]
    pub samples: Option<crate::signals::Recording>,
    /// The bins a traced raw session's controller observed, each step's found in its samples
    /// (`None`: missing); the acted-out bins are `observations`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub readings: Vec<Reading>,
    /// How a raw session's features compare with the bins acted out (raw sessions only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub found: Option<Agreement>,
}

/// The outcome metrics of one session.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SessionOutcome {
    /// Mean embodiment over the last 60 steps (60..120, the paper's outcome; the whole session
    /// when shorter).
    pub e_last60: f64,
    pub e_all: f64,
    pub success: f64,
    pub switches: f64,
    pub low_gain: f64,
    pub mid_gain_last60: f64,
    pub matched_last60: f64,
    pub t_matched: f64,
}

/// Runs a session: at each step the operator moves under the controller's setting, and the
/// controller observes the bins.
pub fn run_session(
    operator: &mut SyntheticOperator,
    controller: &mut dyn Controller,
    steps: usize,
    options: &SessionOptions,
) -> Result<SessionRecord, SessionError> {
    let mut rec = SessionRecord {
        settings: Vec::with_capacity(steps),
        embodiment: Vec::with_capacity(steps),
        success: Vec::with_capacity(steps),
        matched: Vec::with_capacity(steps),
        true_type: Vec::with_capacity(steps),
        ..SessionRecord::default()
    };
    for t in 0..steps {
        let s = controller.setting();
        let obs = operator.step(s)?;
        rec.push_step(s, operator, &obs, options);
        let decision = controller.observe(t, &obs)?;
        rec.push_observed(controller, &decision, operator.position().value(), t, options);
    }
    Ok(rec)
}

/// [`run_session`] from raw samples: each second the operator's bins are acted out as gaze,
/// hand and task samples ([`crate::signals::RawOperator`]), the signals pipeline takes them, and
/// the controller observes each step's features as the samples settle them (missing modalities
/// left out), so a decision lands in the second after the one it observed, and the setting it
/// chose holds from the second after that. The last steps are closed when the samples end.
/// Outcomes are the operator's (its embodiment, its task outcomes); the record's `found` counts
/// how the features found compare with the bins acted out, and a traced session keeps its
/// samples. `signals` draws the samples' randomness.
pub fn run_raw_session(
    operator: &mut SyntheticOperator,
    controller: &mut dyn Controller,
    steps: usize,
    raw: &RawSignals,
    signals: uee_rng::Generator,
    options: &SessionOptions,
) -> Result<SessionRecord, SessionError> {
    let mut pipeline = RawLoop::new(*raw, signals, options.record_trace)?;
    let mut run = RawRun {
        rec: SessionRecord::default(),
        acted: Vec::new(),
        positions: Vec::new(),
        tally: Agreement::default(),
        steps,
        options,
    };
    for t in 0..steps {
        let s = controller.setting();
        let obs = operator.step(s)?;
        run.rec.push_step(s, operator, &obs, options);
        run.positions.push(operator.position().value());
        run.acted.push(obs);
        let closed = pipeline.second(t, s.index(), &obs)?;
        run.observe(controller, closed)?;
    }
    let (closed, samples) = pipeline.finish();
    run.observe(controller, closed)?;
    run.rec.found = Some(run.tally);
    run.rec.samples = samples;
    Ok(run.rec)
}

/// A raw session under way: what it recorded, and what the operator acted out.
struct RawRun<'a> {
    rec: SessionRecord,
    acted: Vec<Observation>,
    positions: Vec<f64>,
    tally: Agreement,
    steps: usize,
    options: &'a SessionOptions,
}

impl RawRun<'_> {
    /// The controller observes the steps the samples closed.
    fn observe(&mut self, controller: &mut dyn Controller, closed: Vec<(usize, Reading)>) -> Result<(), SessionError> {
        for (k, reading) in closed.into_iter().filter(|(k, _)| *k < self.steps) {
            self.tally.add(&self.acted[k], &reading);
            let decision = controller.observe_partial(k, &reading)?;
            if self.options.record_trace {
                self.rec.readings.push(reading);
            }
            self.rec.push_observed(controller, &decision, self.positions[k], k, self.options);
        }
        Ok(())
    }
}

impl SessionRecord {
    /// Records step's setting `s` and what the operator did under it.
    fn push_step(&mut self, s: Setting, operator: &SyntheticOperator, obs: &Observation, options: &SessionOptions) {
        self.settings.push(s.index() as u8);
        self.embodiment.push(operator.embodiment() as u8);
        self.success.push(obs[TASK] == 0);
        self.matched.push(s.mapping() == operator.oracle().mapping());
        self.true_type.push(operator.true_type() as u8);
        if options.record_trace {
            self.observations.push(*obs);
        }
    }

    /// Records what the controller holds after observing step `t` (of an operator at
    /// `position`), as `options` ask.
    fn push_observed(
        &mut self,
        controller: &dyn Controller,
        decision: &Decision,
        position: f64,
        t: usize,
        options: &SessionOptions,
    ) {
        if options.record_trace {
            self.choice_steps.push(decision.choice_step);
            if let Some(q) = controller.beliefs() {
                self.posteriors.push(q.factors.clone());
            }
        }
        if let Some(q) = controller.type_belief().filter(|_| options.record_beliefs) {
            // The truth among the controller's own types: the nearest (first on ties).
            let w = nearest(controller.type_positions(), position).unwrap_or(usize::from(self.true_type[t]));
            self.belief_type.push(w as u8);
            self.belief_true.push(q.get(w).copied().unwrap_or(0.0));
            self.map_type.push(uee_aif::first_max(q) as u8);
        }
    }
}

/// The index of the position nearest to `x`, the first on ties.
fn nearest(positions: &[f64], x: f64) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (k, p) in positions.iter().enumerate() {
        if best.is_none_or(|b| (x - p).abs() < (x - positions[b]).abs()) {
            best = Some(k);
        }
    }
    best
}

fn mean<I: Iterator<Item = f64>>(values: I) -> f64 {
    let (mut total, mut n) = (0.0, 0usize);
    for v in values {
        total += v;
        n += 1;
    }
    total / n as f64
}

/// 1 where a recorded setting has gain `g`, else 0.
fn at_gain(s: u8, g: Gain) -> f64 {
    f64::from(u8::from(Setting::from_index(usize::from(s)).is_some_and(|s| s.gain() == g)))
}

impl SessionRecord {
    /// The outcome metrics (SPEC section 5).
    pub fn outcome(&self) -> SessionOutcome {
        let n = self.settings.len();
        let window = outcome_window(n);
        let e = |r: std::ops::Range<usize>| mean(self.embodiment[r].iter().map(|&e| f64::from(e)));
        let switches = (1..n).filter(|&t| self.settings[t] != self.settings[t - 1]).count();
        let t_matched = self.matched.iter().rposition(|&m| !m).map_or(0, |t| t + 1);
        SessionOutcome {
            e_last60: e(window.clone()),
            e_all: e(0..n),
            success: mean(self.success.iter().map(|&s| f64::from(u8::from(s)))),
            switches: switches as f64,
            low_gain: mean(self.settings.iter().map(|&s| at_gain(s, Gain::Low))),
            mid_gain_last60: mean(self.settings[window.clone()].iter().map(|&s| at_gain(s, Gain::Mid))),
            matched_last60: mean(self.matched[window].iter().map(|&m| f64::from(u8::from(m)))),
            t_matched: t_matched as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(steps: usize) -> SessionRecord {
        SessionRecord {
            settings: (0..steps).map(|t| (t % 9) as u8).collect(),
            embodiment: (0..steps).map(|t| (t % 3) as u8).collect(),
            success: vec![true; steps],
            matched: vec![true; steps],
            true_type: vec![0; steps],
            ..SessionRecord::default()
        }
    }

    #[test]
    fn the_outcome_window_is_the_last_60_steps_or_the_whole_of_a_short_session() {
        assert_eq!(outcome_window(120), 60..120);
        assert_eq!(outcome_window(240), 180..240);
        assert_eq!(outcome_window(30), 0..30);
        let short = record(30).outcome();
        assert!(short.e_last60.is_finite() && short.mid_gain_last60.is_finite() && short.matched_last60.is_finite());
        assert_eq!(short.e_last60, short.e_all);
        let long = record(240);
        let e: f64 = long.embodiment[180..].iter().map(|&e| f64::from(e)).sum::<f64>() / 60.0;
        assert_eq!(long.outcome().e_last60, e);
    }
}
