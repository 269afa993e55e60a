//! The live controller: one observation per second from a real session, one decision back; or,
//! with `[signals]` in its configuration, the eye tracker's, hand's and task's raw samples, one
//! a line, turned into the signals by the same pipeline as `uee features`
//! ([`crate::signals::Processor`]), one decision for each step they close.
//!
//! Input is one JSON object per line, either the five bins (`pupil`, `gte`, `ghlt`, `lat` in 0..3,
//! `task` 0 success or 1 error) or raw signals (`pupil_diameter`, `gaze_entropy`, `gaze_hand_lead`,
//! `look_ahead_ratio`, `task_success`) mapped to bins by a per-operator [`Calibration`]. A line that
//! cannot be used (whatever its bytes) is rejected with a message naming the field and what is
//! allowed, and changes nothing: no belief update, no step counted, the setting held.
//!
//! The clock: a session is *timed* when its first accepted line carries `t` (seconds, 0 to
//! [`MAX_T`](crate::observation::MAX_T)); every line after it must then carry a `t` greater than the last accepted one, and
//! the dwell is measured in `t` (a new setting at least `dwell` seconds after the last choice; one
//! model step is one second). A session whose first accepted line has no `t` is *untimed*: lines
//! must not carry `t`, and the dwell counts accepted lines. The feedback floor and the dwell are
//! properties of the controller, so they hold whatever the input.

mod input;
mod log;

pub use input::{from_hex, read_line, to_hex, Line, MAX_LINE_BYTES};
pub use log::{
    verify_log, Ending, LiveSession, LogError, LogRecord, RecordSink, ReplayError, SessionEvent, StepRecord, Summary,
    Verified, MAX_RECORD_BYTES,
};

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::controller::factor::{self, E, W};
use crate::controller::{Controller, ControllerError, UeeConfig, UeeController, UeeDesign};
use crate::observation::{self, Given, Object, Reading};
pub use crate::observation::{Calibration, SignalCalibration};
use crate::setting::Setting;
use crate::signals::features::Features;
use crate::signals::recording::sample_of;
use crate::signals::Processor;

/// Everything the live controller is configured with (the paper's UEE by default).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LiveConfig {
    pub controller: UeeConfig,
    pub calibration: Option<Calibration>,
    /// The signals pipeline, for raw samples (`uee features`, raw lines).
    pub signals: Option<Box<crate::signals::FeatureOptions>>,
}

impl LiveConfig {
    /// Checks what [`UeeConfig::build`] does not: the calibration, and keys that mean nothing live.
    pub fn check(&self) -> Result<(), ControllerError> {
        if self.controller.calibration_prior.is_some() {
            return Err(ControllerError::Config {
                field: "calibration_prior",
                why: "centres the prior on the operator's true type, which a live session does not know; \
                      give start_prior instead"
                    .into(),
            });
        }
        if let Some(Err((field, why))) = self.calibration.as_ref().map(Calibration::check) {
            return Err(ControllerError::Config { field, why });
        }
        match self.signals.as_deref().map(crate::signals::FeatureOptions::check) {
            Some(Err(e)) => Err(ControllerError::Config { field: e.key, why: e.why }),
            _ => Ok(()),
        }
    }
}

/// The decision for one input line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveOutput {
    /// The input's `t`, or the number of accepted inputs before this one when it has none.
    pub t: f64,
    /// The setting to apply next, 0..9, and its gain and mapping.
    pub setting: usize,
    pub gain: String,
    pub mapping: String,
    pub changed: bool,
    /// Whether the controller chose at this step (every `dwell` accepted inputs).
    pub choice_step: bool,
    /// The posterior over embodiment (`E`: low, mid, high) and cue weighting (`W`, by type).
    pub belief: Option<BTreeMap<String, Vec<f64>>>,
    /// At choice steps, the negative expected free energy of each admissible setting (the best
    /// policy starting with it, for multi-step policies), keyed by setting.
    #[serde(rename = "G", skip_serializing_if = "Option::is_none")]
    pub g: Option<BTreeMap<String, f64>>,
    /// Bins used, after calibration; `null` for a modality given as null (no valid data).
    pub bins: Option<Reading>,
    /// From raw samples: the step's signals and data quality, as `uee features` writes them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub features: Option<Features>,
    /// Set when the line was rejected and the setting held.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Whether the session held the setting ([`LiveController::set_hold`]: paused, a stream
    /// stale): no choice was made, beliefs moved.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub held: bool,
}

/// A rejected input line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// What one input line produced: the decisions to report, and the reason if the line was
/// rejected (the setting then held and nothing else changed). A per-second line, or a rejected
/// line, gives one decision; a raw sample one for each step it closes (most give none).
#[derive(Debug, Clone, PartialEq)]
pub struct LiveStep {
    pub outputs: Vec<LiveOutput>,
    pub rejected: Option<BadInput>,
}

/// The session's clock, fixed by its first accepted line.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Clock {
    /// No line accepted yet.
    Unset,
    /// Lines carry `t`; the next choice is due at `next_choice` seconds.
    Timed { last_t: f64, next_choice: f64 },
    /// Lines carry no `t`; the dwell counts accepted lines.
    Untimed,
}

/// Slack for times written in decimal (0.1 * 50 is not exactly 5): a choice due at 5 s is taken
/// at t = 4.999999999999.
const CLOCK_SLACK: f64 = 1e-9;

/// The controller of one live session.
#[derive(Debug, Clone)]
pub struct LiveController {
    config: LiveConfig,
    design: UeeDesign,
    uee: UeeController,
    accepted: usize,
    clock: Clock,
    /// The signals pipeline of a session of raw samples.
    signals: Option<Box<Processor>>,
    /// Whether the setting is held: no choice is made (beliefs still move).
    hold: bool,
}

impl LiveController {
    pub fn new(config: LiveConfig) -> Result<Self, ControllerError> {
        config.check()?;
        let design = config.controller.build()?;
        let uee = UeeController::new(&design);
        let signals = match config.signals.as_deref() {
            Some(o) => Some(Box::new(
                Processor::new(o.clone(), false)
                    .map_err(|e| ControllerError::Config { field: "signals", why: e.to_string() })?,
            )),
            None => None,
        };
        Ok(Self { config, design, uee, accepted: 0, clock: Clock::Unset, signals, hold: false })
    }

    /// Holds the setting (no choice is made until released) or releases it. Holding only narrows
    /// what the controller may do: the floor and the dwell hold as ever.
    pub fn set_hold(&mut self, hold: bool) {
        self.hold = hold;
    }

    /// Whether the setting is held.
    pub fn is_held(&self) -> bool {
        self.hold
    }

    /// Whether the session takes raw samples (its configuration has `[signals]`).
    pub fn takes_samples(&self) -> bool {
        self.signals.is_some()
    }

    pub fn config(&self) -> &LiveConfig {
        &self.config
    }

    /// The setting in force now.
    pub fn setting(&self) -> Setting {
        self.uee.setting()
    }

    /// Observations taken so far (accepted lines, or the steps raw samples closed).
    pub fn steps(&self) -> usize {
        self.accepted
    }

    /// The session's time now: the last accepted `t` (of raw samples, the latest), or the count
    /// of accepted lines.
    fn now(&self) -> f64 {
        match (self.clock, self.signals.as_deref()) {
            (_, Some(p)) if p.now().is_finite() => p.now(),
            (Clock::Timed { last_t, .. }, _) => last_t,
            _ => self.accepted as f64,
        }
    }

    fn check_time(&self, t: Option<f64>) -> Result<Option<f64>, BadInput> {
        match (self.clock, t) {
            (Clock::Timed { last_t, .. }, Some(t)) if t <= last_t => {
                Err(BadInput(format!("t = {t} does not advance the clock (the last accepted input had t = {last_t})")))
            }
            (Clock::Timed { last_t, .. }, None) => Err(BadInput(format!(
                "missing t: this session is timed (its first accepted input had t); the last accepted t was {last_t}"
            ))),
            (Clock::Untimed, Some(_)) => Err(BadInput(
                "unexpected t: this session is untimed (its first accepted input had no t); send no t".into(),
            )),
            _ => Ok(t),
        }
    }

    /// A line's object, or why it is none: `Err(length)` is a line over the limit.
    fn object(line: Result<&[u8], usize>) -> Result<Object, BadInput> {
        let bytes =
            line.map_err(|n| BadInput(format!("line of {n} bytes; at most {MAX_LINE_BYTES} bytes are taken")))?;
        let line = input::text(bytes).map_err(BadInput)?;
        // A byte-order mark (some tools start a stream with one) is not part of the object.
        let line = line.strip_prefix('\u{feff}').unwrap_or(line);
        Object::parse(line).map_err(BadInput)
    }

    /// Parses a line's bytes: its time and its observation, through the observation schema's
    /// one conversion.
    fn parse(&self, line: Result<&[u8], usize>) -> Result<(Option<f64>, Reading), BadInput> {
        let obj = Self::object(line)?;
        let mut t = None;
        let mut given = Given::default();
        for (key, value) in obj.0 {
            if key == "t" {
                t = value.as_ref().map(observation::time).transpose().map_err(BadInput)?;
            } else if !given.take(&key, value) {
                return Err(BadInput(format!(
                    "unknown field {key:?}; allowed: t, the bins ({}) or the raw signals ({})",
                    observation::MODALITY_NAMES.join(", "),
                    observation::SIGNAL_NAMES.join(", ")
                )));
            }
        }
        let t = self.check_time(t)?;
        let reading = given.reading(self.config.calibration.as_ref()).map_err(BadInput)?;
        Ok((t, reading))
    }

    /// The current posterior over embodiment (`E`) and cue weighting (`W`), once there is one.
    pub fn belief(&self) -> Option<BTreeMap<String, Vec<f64>>> {
        self.uee.beliefs().map(|q| BTreeMap::from([E, W].map(|f| (factor::NAMES[f].to_string(), q[f].to_vec()))))
    }

    fn output(
        &self,
        t: f64,
        changed: bool,
        choice_step: bool,
        g: Option<BTreeMap<String, f64>>,
        bins: Option<Reading>,
        error: Option<String>,
    ) -> LiveOutput {
        let s = self.setting();
        LiveOutput {
            t,
            setting: s.index(),
            gain: s.gain_name().into(),
            mapping: s.mapping_name().into(),
            changed,
            choice_step,
            belief: self.belief(),
            g,
            bins,
            features: None,
            error,
            held: self.hold,
        }
    }

    /// Takes one input line (text) and returns the decision to report; a rejected line leaves
    /// the controller unchanged and says why.
    pub fn handle_line(&mut self, line: &str) -> LiveStep {
        self.step(Ok(line.as_bytes()))
    }

    /// Takes one input line as read from the wire, whatever its bytes.
    pub fn handle(&mut self, line: &Line) -> LiveStep {
        self.step(match line {
            Line::Bytes(b) => Ok(b),
            Line::TooLong { bytes } => Err(*bytes),
        })
    }

    fn step(&mut self, line: Result<&[u8], usize>) -> LiveStep {
        if self.signals.is_some() {
            return match self.try_sample(line) {
                Ok(outputs) => LiveStep { outputs, rejected: None },
                Err(bad) => self.held(bad),
            };
        }
        match self.try_line(line) {
            Ok(output) => LiveStep { outputs: vec![output], rejected: None },
            Err((bad, output)) => LiveStep { outputs: vec![*output], rejected: Some(bad) },
        }
    }

    /// A rejected line's one decision: the setting held, the reason said.
    fn held(&self, bad: BadInput) -> LiveStep {
        let output = self.output(self.now(), false, false, None, None, Some(bad.0.clone()));
        LiveStep { outputs: vec![output], rejected: Some(bad) }
    }

    /// A raw sample through the signals pipeline, and a decision on each step it closes. A
    /// sample refused changes nothing.
    fn try_sample(&mut self, line: Result<&[u8], usize>) -> Result<Vec<LiveOutput>, BadInput> {
        let o = self.config.signals.as_deref().expect("a session of samples has [signals]");
        let pixels = Some((o.display.width_px, o.display.height_px));
        let object = Self::object(line)?;
        let per_second = |k: &str| observation::MODALITY_NAMES.contains(&k) || observation::SIGNAL_NAMES.contains(&k);
        if let Some((k, _)) = object.0.iter().find(|(k, _)| o.input.field_of(k).is_none() && per_second(k)) {
            return Err(BadInput(format!(
                "{k:?} is a per-second signal: this session takes raw samples ([signals] in its config), each line \
                 a gaze, hand or task sample"
            )));
        }
        let sample = sample_of(object, &o.input, pixels).map_err(BadInput)?;
        let mut closed = Vec::new();
        self.signals
            .as_mut()
            .expect("there is a pipeline")
            .push(sample, &mut closed)
            .map_err(|e| BadInput(e.to_string()))?;
        // Without a calibration only the task's outcome is binned (a session refuses to open so).
        let calibration = self.config.calibration;
        let mut outputs = Vec::with_capacity(closed.len());
        for f in closed {
            let reading = f.reading(calibration.as_ref());
            let mut output = self.decide(Some(f.end), reading).map_err(|(bad, _)| bad)?;
            output.features = Some(f);
            outputs.push(output);
        }
        Ok(outputs)
    }

    /// Whether the line just parsed is a choice step, and the clock after it. Timed: the first
    /// choice is due `dwell - 1` seconds after the first line (as at step `dwell - 1` of a
    /// session), each next one `dwell` seconds after the last choice.
    fn schedule(&self, t: Option<f64>) -> (bool, Clock) {
        let dwell = self.design.dwell();
        match t {
            Some(t) => {
                let due = match self.clock {
                    Clock::Timed { next_choice, .. } => next_choice,
                    _ => t + (dwell - 1) as f64,
                };
                let choice = t >= due - CLOCK_SLACK;
                (choice, Clock::Timed { last_t: t, next_choice: if choice { t + dwell as f64 } else { due } })
            }
            None => (self.accepted % dwell == dwell - 1, Clock::Untimed),
        }
    }

    fn try_line(&mut self, line: Result<&[u8], usize>) -> Result<LiveOutput, (BadInput, Box<LiveOutput>)> {
        let (t, obs) = match self.parse(line) {
            Ok(parsed) => parsed,
            Err(bad) => {
                let held = self.output(self.now(), false, false, None, None, Some(bad.0.clone()));
                return Err((bad, Box::new(held)));
            }
        };
        self.decide(t, obs)
    }

    /// The decision on one observation at `t` (`None`: untimed).
    fn decide(&mut self, t: Option<f64>, obs: Reading) -> Result<LiveOutput, (BadInput, Box<LiveOutput>)> {
        let step = self.accepted;
        let (choice_step, clock) = self.schedule(t);
        let decision = match self.uee.observe_reading(step, &obs, choice_step && !self.hold) {
            Ok(d) => d,
            Err(e) => {
                let held = self.output(self.now(), false, false, None, Some(obs), Some(e.to_string()));
                return Err((BadInput(e.to_string()), Box::new(held)));
            }
        };
        self.accepted += 1;
        self.clock = clock;
        let evaluation = if decision.choice_step { self.uee.evaluation() } else { None };
        let g = evaluation.map(|eval| {
            let mut best: BTreeMap<String, f64> = BTreeMap::new();
            for (&u, &g) in self.design.first_actions().iter().zip(&eval.g) {
                let slot = best.entry(u.to_string()).or_insert(f64::NEG_INFINITY);
                *slot = slot.max(g);
            }
            best
        });
        Ok(self.output(t.unwrap_or(step as f64), decision.changed, decision.choice_step, g, Some(obs), None))
    }
}
