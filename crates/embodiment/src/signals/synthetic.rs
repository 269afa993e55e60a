//! The synthetic operator made to emit raw samples: each second, the five signals the operator
//! draws (SPEC section 3) are acted out as an eye tracker, a hand and a task would record them,
//! so that the signals pipeline, run on those samples, finds them again (up to what sampling,
//! noise, blinks, dropouts and windows lose; `docs/findings.md` measures how much).
//!
//! The scene: a display with four panels in its corners (the static areas of interest) and a
//! reaching task in its middle. One target is shown every second, at the second's start, and
//! is reached in the next second, so the one shown is upcoming while the hand is on its way to
//! the one before. Each second `k` of the session:
//!
//! - **look-ahead**: about 0.1 s after the new target appears, the gaze glances at it (its
//!   first landing) for as long as the second's look-ahead ratio asks: the glance's share of
//!   the second's fixation time; the hand is then still on its way to the current target;
//! - **lead time**: the hand reaches the current target (a `reached` event, and the hand's
//!   samples entering its circle at that instant) the second's lead time after the gaze first
//!   landed on it (the glance of the second before);
//! - **transition entropy**: the rest of the second the gaze scans the panels, a fixation of
//!   0.18-0.3 s on each, moving to the next panel clockwise or, with a probability set by the
//!   second's entropy, to any panel; the chain's entropy rate, normalized, is the signal (the
//!   targets are not areas of interest here, so the glances are left out of the sequence);
//! - **pupil**: the diameter moves towards the baseline plus the second's value (a first-order
//!   response, 0.1 s), with tracker noise; the session is preceded by a rest of
//!   [`BASELINE_SECONDS`] (panels scanned, the pupil at its baseline) that the pipeline takes
//!   the baseline from;
//! - **task**: a `success` or `error` event at the second's end, and a `setting` event at its
//!   start.
//!
//! A bin becomes a raw value through the [`Calibration`] the controller bins the features
//! with ([`RawSignals::calibration`]): the centre of the bin's interval on [0, 1], jittered over
//! its inner 60 %. Saccades follow the main sequence (21 ms + 2.2 ms per degree), fixations hold
//! a small offset from their target's centre, the tracker adds Gaussian noise (`noise`, degrees),
//! blinks (`blinks` a minute, 100-300 ms, pupil 0 and no gaze) and dropouts (`dropouts` a
//! minute, 10-40 ms, no gaze, no pupil) come as Poisson processes.

use serde::{Deserialize, Serialize};
use uee_rng::Generator;

use super::features::{FeatureOptions, Features};
use super::recording::{GazeSample, Recording, Sample};
use super::stream::{Processor, StreamError};
use super::task::TaskEvent;
use crate::observation::{Calibration, Observation, Reading, SignalCalibration, GHLT, GTE, LAT, PUPIL, TASK};

/// The rest before the session (s): the pupil's baseline period.
pub const BASELINE_SECONDS: usize = 5;
/// The pupil's baseline diameter (mm).
const BASE_PUPIL: f64 = 3.5;
/// The hand's sampling rate (Hz).
const HAND_RATE: f64 = 100.0;
const TARGET_RADIUS: f64 = 0.06;
/// The first glance at a new target, after its showing (s), and its spread.
const LATENCY: f64 = 0.1;
const LATENCY_SPREAD: f64 = 0.02;

/// The knobs of a raw-signal operator and of the pipeline that reads it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RawSignals {
    /// The eye tracker's rate (Hz).
    pub rate: f64,
    /// The tracker's noise: the standard deviation of each gaze coordinate (degrees).
    pub noise: f64,
    /// Blinks a minute.
    pub blinks: f64,
    /// Dropouts (the tracker losing the eye for 10-40 ms) a minute.
    pub dropouts: f64,
    /// The window (s) the entropy and the look-ahead ratio are taken over.
    pub window: f64,
}

impl Default for RawSignals {
    fn default() -> Self {
        Self { rate: 250.0, noise: 0.03, blinks: 15.0, dropouts: 6.0, window: 3.0 }
    }
}

/// A knob out of its range: its key under `signals` and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("signals.{key} = {value}: {allowed}")]
pub struct RawSignalsError {
    pub key: &'static str,
    pub value: f64,
    pub allowed: &'static str,
}

/// The display (a 24-inch monitor at 65 cm).
const DISPLAY: (f64, f64, f64, f64, f64) = (1920.0, 1080.0, 53.0, 30.0, 65.0);

impl RawSignals {
    /// Every knob in its range.
    pub fn check(&self) -> Result<(), RawSignalsError> {
        let knobs: [(&'static str, f64, f64, f64, &'static str); 5] = [
            ("rate", self.rate, 30.0, 2000.0, "a rate from 30 to 2000 Hz"),
            ("noise", self.noise, 0.0, 2.0, "from 0 to 2 degrees"),
            ("blinks", self.blinks, 0.0, 60.0, "from 0 to 60 a minute"),
            ("dropouts", self.dropouts, 0.0, 120.0, "from 0 to 120 a minute"),
            ("window", self.window, 1.0, 30.0, "from 1 to 30 s"),
        ];
        for (key, value, low, high, allowed) in knobs {
            if !(low..=high).contains(&value) {
                return Err(RawSignalsError { key, value, allowed });
            }
        }
        Ok(())
    }

    /// The `[signals]` table the pipeline reads this operator's samples with (also written
    /// beside a simulated recording).
    pub fn options_toml(&self) -> String {
        let (w, h, wc, hc, d) = DISPLAY;
        let panels: Vec<String> = PANELS
            .iter()
            .map(|&(l, t, r, b)| {
                format!("{{ shape = \"rectangle\", left = {l}, top = {t}, right = {r}, bottom = {b} }}")
            })
            .collect();
        format!(
            "display = {{ width_px = {w}, height_px = {h}, width_cm = {wc}, height_cm = {hc}, distance_cm = {d} }}\n\
             rate = {rate:?}\n\
             fixations = {{ method = \"ivt\", threshold = 30.0, min_duration = 0.06 }}\n\
             areas = [{areas}]\n\
             target_areas = false\n\
             window = {window:?}\n",
            rate = self.rate,
            areas = panels.join(", "),
            window = self.window,
        )
    }

    /// The pipeline's options for this operator's samples.
    pub fn options(&self) -> FeatureOptions {
        toml::from_str(&self.options_toml()).expect("the raw operator's own signals table is valid")
    }

    /// The calibration the features are binned with, and the bins acted out through.
    pub fn calibration() -> Calibration {
        let c = |low: f64, high: f64| SignalCalibration { low, high, thresholds: [1.0 / 3.0, 2.0 / 3.0] };
        Calibration {
            pupil_diameter: c(-0.3, 0.3),
            gaze_entropy: c(0.5, 0.0),
            gaze_hand_lead: c(1.35, 1.75),
            look_ahead_ratio: c(0.1, 0.4),
        }
    }
}

/// The panels (normalized: left, top, right, bottom), clockwise from the top left.
const PANELS: [(f64, f64, f64, f64); 4] =
    [(0.02, 0.02, 0.18, 0.18), (0.82, 0.02, 0.98, 0.18), (0.82, 0.82, 0.98, 0.98), (0.02, 0.82, 0.18, 0.98)];

/// A panel's centre.
fn centre(panel: usize) -> (f64, f64) {
    let (l, t, r, b) = PANELS[panel];
    ((l + r) / 2.0, (t + b) / 2.0)
}
/// The targets' four places (a target is shown at the next, each jittered by up to 0.03).
const SLOTS: [(f64, f64); 4] = [(0.35, 0.35), (0.65, 0.4), (0.35, 0.65), (0.65, 0.6)];

/// A piece of the gaze's path: a fixation (`from == to`) or a saccade.
#[derive(Debug, Clone, Copy)]
struct Piece {
    t0: f64,
    t1: f64,
    from: (f64, f64),
    to: (f64, f64),
}

/// A move of the hand: it leaves `from` at `leaves` and is at `to` at `arrives`.
#[derive(Debug, Clone, Copy)]
struct Move {
    leaves: f64,
    arrives: f64,
    from: (f64, f64),
    to: (f64, f64),
}

/// What the raw operator acts out, second by second.
#[derive(Debug, Clone)]
pub struct RawOperator {
    knobs: RawSignals,
    calibration: Calibration,
    rng: Generator,
    /// Degrees per normalized unit, across and down.
    scale: (f64, f64),
    /// The next gaze sample's index (its time `n / rate`).
    n: u64,
    /// The next hand sample's index.
    hand_n: u64,
    /// The gaze's path from the last fixation on (the last piece open-ended).
    path: Vec<Piece>,
    panel: usize,
    pupil: f64,
    /// The targets shown: (id, centre); the last is upcoming.
    targets: Vec<(u64, (f64, f64))>,
    /// When the gaze first landed on the upcoming target.
    landing: f64,
    /// The hand's moves; it rests where the last one ended.
    hand_moves: Vec<Move>,
    blink_at: f64,
    dropout_at: f64,
    /// The current invalid stretch: until when, and whether the pupil reads 0 (a blink).
    lost: Option<(f64, bool)>,
}

impl RawOperator {
    /// A raw operator drawing from `rng`, its knobs checked.
    pub fn new(knobs: RawSignals, mut rng: Generator) -> Result<Self, RawSignalsError> {
        knobs.check()?;
        let (_, _, wc, hc, d) = DISPLAY;
        let scale = ((wc / d).atan().to_degrees(), (hc / d).atan().to_degrees());
        let first = centre(0);
        let blink_at = next_event(&mut rng, 0.0, knobs.blinks);
        let dropout_at = next_event(&mut rng, 0.0, knobs.dropouts);
        Ok(Self {
            knobs,
            calibration: RawSignals::calibration(),
            rng,
            scale,
            n: 0,
            hand_n: 0,
            path: vec![Piece { t0: 0.0, t1: f64::INFINITY, from: first, to: first }],
            panel: 0,
            pupil: BASE_PUPIL,
            targets: Vec::new(),
            landing: 0.0,
            hand_moves: vec![Move { leaves: 0.0, arrives: 0.0, from: (0.5, 0.5), to: (0.5, 0.5) }],
            blink_at,
            dropout_at,
            lost: None,
        })
    }

    /// The rest before the session: [`BASELINE_SECONDS`] of panel scanning at the baseline
    /// pupil; the first target is shown in its last second.
    pub fn rest(&mut self, out: &mut Vec<Sample>) {
        for k in 0..BASELINE_SECONDS {
            let t = k as f64;
            if k + 1 == BASELINE_SECONDS {
                self.show_target(t, out);
                let glance = self.glance(t, 0.15);
                self.scan(glance, 0.5);
            } else {
                self.scan(t, 0.5);
            }
            self.render(t, BASE_PUPIL, out);
        }
    }

    /// Session second `k` (from 0) under `setting`, acting out the operator's bins.
    pub fn second(&mut self, k: usize, setting: usize, bins: &Observation, out: &mut Vec<Sample>) {
        let t = (BASELINE_SECONDS + k) as f64;
        let value = |op: &mut Self, m: usize| {
            let c = *op.calibration.of(crate::observation::Modality::ALL[m]).expect("a binned signal");
            op.raw(&c, bins[m])
        };
        let pupil = value(self, PUPIL);
        let entropy = value(self, GTE).clamp(0.0, 0.5);
        let lead = value(self, GHLT);
        let ahead = value(self, LAT).clamp(0.0, 1.0);
        out.push(Sample::Task(t, TaskEvent::Setting { setting }));
        // The hand reaches the current target `lead` after the gaze first landed on it.
        let reach = (self.landing + lead).clamp(t + 0.05, t + 0.97);
        self.reach(reach, out);
        self.show_target(t, out);
        // The glance: its share of the second's fixation time, ending before the reach.
        let latency = LATENCY + self.rng.uniform(0.0, LATENCY_SPREAD);
        let longest = (reach - (t + latency) - 0.03).max(0.07);
        let glance = self.glance(t + latency - self.saccade_to(self.upcoming()), (ahead * 0.75).clamp(0.07, longest));
        self.scan(glance, entropy_mixing(entropy));
        let outcome = if bins[TASK] == 0 { TaskEvent::Success } else { TaskEvent::Error };
        out.push(Sample::Task(t + 0.98, outcome));
        self.render(t, BASE_PUPIL + pupil, out);
    }

    /// A bin's raw value through its calibration: its interval's centre on [0, 1], jittered over
    /// the inner 60 %.
    fn raw(&mut self, c: &SignalCalibration, bin: usize) -> f64 {
        let [a, b] = c.thresholds;
        let (lo, hi) = [(0.0, a), (a, b), (b, 1.0)][bin.min(2)];
        let x = (lo + hi) / 2.0 + self.rng.uniform(-0.3, 0.3) * (hi - lo);
        c.low + x * (c.high - c.low)
    }

    fn upcoming(&self) -> (f64, f64) {
        self.targets.last().map_or((0.5, 0.5), |t| t.1)
    }

    /// A target at the next place, shown at `t`.
    fn show_target(&mut self, t: f64, out: &mut Vec<Sample>) {
        let id = self.targets.len() as u64;
        let (x, y) = SLOTS[id as usize % SLOTS.len()];
        let at = (x + self.rng.uniform(-0.03, 0.03), y + self.rng.uniform(-0.03, 0.03));
        self.targets.push((id, at));
        out.push(Sample::Task(t, TaskEvent::Target { id, x: at.0, y: at.1, radius: TARGET_RADIUS }));
    }

    /// The hand reaches the current target at `at`: it sets off from the target before once
    /// there (or now), and enters this one's circle at `at` exactly (then goes on to its centre).
    fn reach(&mut self, at: f64, out: &mut Vec<Sample>) {
        let Some(&(id, to)) = self.targets.last() else { return };
        out.push(Sample::Task(at, TaskEvent::Reached { id }));
        let &Move { arrives: arrived, to: from, .. } = self.hand_moves.last().expect("the hand has a first rest");
        let distance = ((to.0 - from.0).powi(2) + (to.1 - from.1).powi(2)).sqrt();
        let share = (1.0 - TARGET_RADIUS / distance.max(1e-9)).max(1e-3);
        let now = self.hand_n as f64 / HAND_RATE;
        let leaves = arrived.max(now).min(at - 0.02);
        self.hand_moves.push(Move { leaves, arrives: leaves + (at - leaves) / share, from, to });
    }

    /// The glance at the upcoming target: a saccade from `from_t`, a fixation of `duration`.
    /// Returns when it ends.
    fn glance(&mut self, from_t: f64, duration: f64) -> f64 {
        let to = self.offset(self.upcoming());
        let landed = self.saccade(from_t, to);
        self.landing = landed;
        landed + duration
    }

    /// The gaze scans the panels from `from_t` to past the second's end, each move clockwise
    /// or, with probability `mixing`, to any panel.
    fn scan(&mut self, from_t: f64, mixing: f64) {
        let end = from_t.floor() + 1.0;
        let mut t = from_t;
        while t < end {
            let back = self.rng.random() < mixing;
            self.panel = (self.panel + if back { PANELS.len() - 1 } else { 1 }) % PANELS.len();
            let to = self.offset(centre(self.panel));
            t = self.saccade(t, to) + self.rng.uniform(0.15, 0.25);
        }
    }

    /// A fixation point: `centre` with the fixation's own small offset.
    fn offset(&mut self, centre: (f64, f64)) -> (f64, f64) {
        (centre.0 + 0.004 * self.rng.standard_normal(), centre.1 + 0.004 * self.rng.standard_normal())
    }

    /// The main sequence's duration of a saccade from the current fixation to `to`.
    fn saccade_to(&self, to: (f64, f64)) -> f64 {
        let from = self.path.last().map_or(to, |p| p.to);
        let amplitude = ((to.0 - from.0) * self.scale.0).hypot((to.1 - from.1) * self.scale.1);
        0.021 + 0.0022 * amplitude
    }

    /// Ends the open fixation at `t` and saccades to `to`; the fixation there is open. Returns
    /// the landing time.
    fn saccade(&mut self, t: f64, to: (f64, f64)) -> f64 {
        let duration = self.saccade_to(to);
        let last = self.path.last_mut().expect("the path is never empty");
        let t = t.max(last.t0);
        last.t1 = t;
        let from = last.to;
        self.path.push(Piece { t0: t, t1: t + duration, from, to });
        self.path.push(Piece { t0: t + duration, t1: f64::INFINITY, from: to, to });
        t + duration
    }

    /// The samples of the second from `t`: gaze along the path with noise, blinks and dropouts,
    /// the pupil towards `pupil`, the hand.
    fn render(&mut self, t: f64, pupil: f64, out: &mut Vec<Sample>) {
        let end = t + 1.0;
        let mut gaze = Vec::new();
        let dt = 1.0 / self.knobs.rate;
        let keep = 1.0 - (-dt / 0.1).exp();
        let mut piece = 0;
        loop {
            let s = self.n as f64 / self.knobs.rate;
            if s >= end {
                break;
            }
            self.n += 1;
            while piece + 1 < self.path.len() && self.path[piece].t1 <= s {
                piece += 1;
            }
            let p = self.path[piece];
            let u = if p.t1 > p.t0 && p.t1.is_finite() { ((s - p.t0) / (p.t1 - p.t0)).clamp(0.0, 1.0) } else { 1.0 };
            let w = (1.0 - (std::f64::consts::PI * u).cos()) / 2.0;
            let x = p.from.0 + w * (p.to.0 - p.from.0) + self.knobs.noise / self.scale.0 * self.rng.standard_normal();
            let y = p.from.1 + w * (p.to.1 - p.from.1) + self.knobs.noise / self.scale.1 * self.rng.standard_normal();
            self.pupil += keep * (pupil - self.pupil);
            let size = self.pupil + 0.01 * self.rng.standard_normal();
            gaze.push(match self.lost_at(s) {
                Some(blink) => GazeSample { t: s, x: f64::NAN, y: f64::NAN, pupil: if blink { 0.0 } else { f64::NAN } },
                None => GazeSample { t: s, x, y, pupil: size },
            });
        }
        let last = self.path.len() - 1;
        self.path.drain(..last.min(piece));
        let hand = self.hand_samples(end);
        merge_into(out, hand, gaze);
    }

    /// Whether the tracker has lost the eye at `s` (`Some(true)`: a blink).
    fn lost_at(&mut self, s: f64) -> Option<bool> {
        if let Some((until, blink)) = self.lost {
            if s < until {
                return Some(blink);
            }
            self.lost = None;
        }
        if s >= self.blink_at {
            self.lost = Some((s + self.rng.uniform(0.1, 0.3), true));
            self.blink_at = next_event(&mut self.rng, s + 0.3, self.knobs.blinks);
        } else if s >= self.dropout_at {
            self.lost = Some((s + self.rng.uniform(0.01, 0.04), false));
            self.dropout_at = next_event(&mut self.rng, s + 0.04, self.knobs.dropouts);
        }
        self.lost.map(|l| l.1)
    }

    /// The hand's samples up to `end`: along its moves, at rest between them.
    fn hand_samples(&mut self, end: f64) -> Vec<Sample> {
        let mut out = Vec::new();
        loop {
            let s = self.hand_n as f64 / HAND_RATE;
            if s >= end {
                break;
            }
            self.hand_n += 1;
            while self.hand_moves.len() > 1 && self.hand_moves[1].leaves <= s {
                self.hand_moves.remove(0);
            }
            let Move { leaves, arrives, from, to } = self.hand_moves[0];
            let u = if s >= arrives { 1.0 } else { ((s - leaves) / (arrives - leaves)).max(0.0) };
            out.push(Sample::Hand(s, from.0 + u * (to.0 - from.0), from.1 + u * (to.1 - from.1)));
        }
        out
    }
}

/// The chain's probability of moving counter-clockwise that gives normalized entropy rate `h`:
/// each row `(1 - m, m)` over the two neighbours has entropy `h log2 4` bits (at most 0.5 of
/// the normalization; found by bisection on m in [0, 0.5], where it rises).
fn entropy_mixing(h: f64) -> f64 {
    let rate = |m: f64| -[m, 1.0 - m].iter().filter(|&&p| p > 0.0).map(|p| p * p.log2()).sum::<f64>() / 2.0;
    let (mut lo, mut hi) = (0.0, 0.5);
    for _ in 0..50 {
        let mid = (lo + hi) / 2.0;
        if rate(mid) < h {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo + hi) / 2.0
}

/// The time of the next event of a Poisson process of `per_minute` after `t`.
fn next_event(rng: &mut Generator, t: f64, per_minute: f64) -> f64 {
    if per_minute <= 0.0 {
        return f64::INFINITY;
    }
    t + rng.standard_exponential() * 60.0 / per_minute
}

/// Appends the hand and gaze samples in time order (a hand sample before a gaze sample of its
/// time, as a recording's streams merge); task events were pushed first.
fn merge_into(out: &mut Vec<Sample>, hand: Vec<Sample>, gaze: Vec<GazeSample>) {
    let mut events = std::mem::take(out);
    events.sort_by(|a, b| a.t().total_cmp(&b.t()));
    let (mut e, mut h, mut g) =
        (events.into_iter().peekable(), hand.into_iter().peekable(), gaze.into_iter().peekable());
    loop {
        let te = e.peek().map_or(f64::INFINITY, Sample::t);
        let th = h.peek().map_or(f64::INFINITY, Sample::t);
        let tg = g.peek().map_or(f64::INFINITY, |s| s.t);
        if te == f64::INFINITY && th == f64::INFINITY && tg == f64::INFINITY {
            break;
        }
        if te <= th && te <= tg {
            out.extend(e.next());
        } else if th <= tg {
            out.extend(h.next());
        } else {
            out.extend(g.next().map(Sample::Gaze));
        }
    }
}

/// How a step's features compare with the bins the operator acted out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Agreement {
    /// Per modality: steps whose bin was found, found otherwise, missing.
    pub same: [usize; 5],
    pub other: [usize; 5],
    pub missing: [usize; 5],
}

impl std::ops::AddAssign for Agreement {
    fn add_assign(&mut self, other: Self) {
        for m in 0..5 {
            self.same[m] += other.same[m];
            self.other[m] += other.other[m];
            self.missing[m] += other.missing[m];
        }
    }
}

impl Agreement {
    /// Counts one step: the bins acted out and the reading found.
    pub fn add(&mut self, acted: &Observation, found: &Reading) {
        for m in 0..5 {
            match found[m] {
                Some(b) if b == acted[m] => self.same[m] += 1,
                Some(_) => self.other[m] += 1,
                None => self.missing[m] += 1,
            }
        }
    }
}

/// A raw session's pipeline: the operator's samples in, each session step's reading out.
pub struct RawLoop {
    pub operator: RawOperator,
    processor: Processor,
    samples: Vec<Sample>,
    closed: Vec<Features>,
    /// Every sample pushed, when kept.
    kept: Option<Recording>,
}

impl RawLoop {
    /// The operator's rest already acted out (its steps are not the session's); with `keep`,
    /// every sample is kept for [`RawLoop::finish`].
    pub fn new(knobs: RawSignals, rng: Generator, keep: bool) -> Result<Self, RawSignalsError> {
        let operator = RawOperator::new(knobs, rng)?;
        let processor = Processor::new(knobs.options(), false).expect("the raw operator's options are valid");
        let mut me =
            Self { operator, processor, samples: Vec::new(), closed: Vec::new(), kept: keep.then(Recording::default) };
        me.operator.rest(&mut me.samples);
        Ok(me)
    }

    /// Acts out session second `k` and returns the session steps its samples closed, each
    /// `(step, reading)`.
    pub fn second(
        &mut self,
        k: usize,
        setting: usize,
        bins: &Observation,
    ) -> Result<Vec<(usize, Reading)>, StreamError> {
        self.operator.second(k, setting, bins, &mut self.samples);
        for sample in self.samples.drain(..) {
            if let Some(r) = self.kept.as_mut() {
                r.push(sample);
            }
            self.processor.push(sample, &mut self.closed)?;
        }
        Ok(session_steps(self.closed.drain(..), &self.operator.calibration))
    }

    /// The steps still open when the samples end, closed with everything known, and the
    /// samples if kept.
    pub fn finish(self) -> (Vec<(usize, Reading)>, Option<Recording>) {
        let mut closed = self.closed;
        self.processor.finish(&mut closed);
        (session_steps(closed.into_iter(), &self.operator.calibration), self.kept)
    }
}

/// The closed steps that are the session's (after the rest), each `(session step, reading)`.
fn session_steps(closed: impl Iterator<Item = Features>, calibration: &Calibration) -> Vec<(usize, Reading)> {
    closed
        .filter_map(|f| {
            let step = (f.start.round() as usize).checked_sub(BASELINE_SECONDS)?;
            Some((step, f.reading(Some(calibration))))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Acts out `seconds` of bins that hold for blocks of `block` seconds (each modality's bin
    /// drawn anew per block) and returns the agreement over the steps at least `settle` seconds
    /// into a block.
    fn act(knobs: RawSignals, seconds: usize, block: usize, settle: usize, seed: u64) -> Agreement {
        let mut lp = RawLoop::new(knobs, Generator::from_entropy(&[seed, 5]), false).unwrap();
        let mut rng = Generator::from_entropy(&[seed, 6]);
        let mut bins = Vec::new();
        let mut found = Vec::new();
        let mut now = [1, 1, 1, 1, 0];
        for k in 0..seconds {
            if k % block == 0 {
                now = [0, 1, 2, 3, 4].map(|m| rng.integers(if m == TASK { 2 } else { 3 }).unwrap() as usize);
            }
            bins.push(now);
            found.extend(lp.second(k, 4, &now).unwrap());
        }
        found.extend(lp.finish().0);
        assert_eq!(found.iter().map(|f| f.0).collect::<Vec<_>>(), (0..seconds).collect::<Vec<_>>());
        let mut a = Agreement::default();
        for (k, r) in &found {
            if k % block >= settle {
                a.add(&bins[*k], r);
            }
        }
        a
    }

    #[test]
    fn the_features_found_are_the_bins_acted_out_without_noise_or_blinks() {
        let clean = RawSignals { noise: 0.0, blinks: 0.0, dropouts: 0.0, window: 2.0, ..RawSignals::default() };
        for rate in [120.0, 250.0, 1000.0] {
            let a = act(RawSignals { rate, ..clean }, 240, 6, 2, 1);
            let n = a.same[0] + a.other[0] + a.missing[0];
            assert_eq!(n, 160);
            // The pupil, the lead and the outcome are acted out to the bin, every step.
            for m in [PUPIL, GHLT, TASK] {
                assert_eq!(a.same[m], n, "rate {rate}, modality {m}: {a:?}");
            }
            // The look-ahead ratio, once its window holds one block's bins only.
            assert!(a.same[LAT] as f64 >= 0.9 * n as f64, "rate {rate}: {a:?}");
            // The entropy, from a handful of transitions a window, is the weakest, but it
            // tells the bins apart better than chance (1/3).
            assert!(a.same[GTE] as f64 >= 0.4 * n as f64, "rate {rate}: {a:?}");
        }
    }

    #[test]
    fn blinks_dropouts_and_a_slow_tracker_lose_steps_never_the_order() {
        let a = act(RawSignals { rate: 60.0, blinks: 30.0, dropouts: 30.0, ..RawSignals::default() }, 240, 6, 3, 2);
        assert!(a.missing[PUPIL] + a.missing[GHLT] > 0, "{a:?}");
        assert_eq!(a.missing[TASK], 0);
    }

    #[test]
    fn the_same_streams_act_out_the_same_samples() {
        let run = |seed| {
            let mut op = RawOperator::new(RawSignals::default(), Generator::from_entropy(&[seed])).unwrap();
            let mut out = Vec::new();
            op.rest(&mut out);
            op.second(0, 3, &[2, 1, 0, 2, 1], &mut out);
            out
        };
        assert_eq!(format!("{:?}", run(3)), format!("{:?}", run(3)));
        assert_ne!(format!("{:?}", run(3)), format!("{:?}", run(4)));
        // 6 s at 250 Hz of gaze, 100 Hz of hand, and the task's events, in time order.
        let out = run(3);
        assert_eq!(out.iter().filter(|s| matches!(s, Sample::Gaze(_))).count(), 1500);
        assert_eq!(out.iter().filter(|s| matches!(s, Sample::Hand(..))).count(), 600);
        assert!(out.windows(2).all(|w| w[0].t() <= w[1].t()));
    }

    #[test]
    fn a_knob_out_of_range_is_named() {
        for (knobs, key) in [
            (RawSignals { rate: 10.0, ..RawSignals::default() }, "rate"),
            (RawSignals { noise: f64::NAN, ..RawSignals::default() }, "noise"),
            (RawSignals { blinks: -1.0, ..RawSignals::default() }, "blinks"),
            (RawSignals { dropouts: 1e9, ..RawSignals::default() }, "dropouts"),
            (RawSignals { window: 0.5, ..RawSignals::default() }, "window"),
        ] {
            let e = RawOperator::new(knobs, Generator::from_entropy(&[1])).unwrap_err();
            assert_eq!(e.key, key);
            assert!(e.to_string().starts_with(&format!("signals.{key} = ")), "{e}");
        }
    }
}
