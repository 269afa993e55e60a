//! The signals pipeline as the samples come: one [`Processor`] takes the samples of every stream
//! in time order and hands out each step's [`Features`] as soon as the samples after the step's
//! end settle them. `uee features` runs a recording through it and `uee control` its live
//! lines, so a session's features are the recording's, to the bit.
//!
//! A step `[start, end)` closes when a sample at `end` or later has come (every earlier one is
//! in), the gaze samples after it settle the fixations that end before it (two samples for the
//! velocity, a fixation under way), the blinks that begin in it (a blink under way; a short
//! run of samples between candidates), and the cleaned pupil of its samples (the blink padding
//! after them, a short gap to fill); the steps of the baseline period wait for the baseline.
//! What the field's definitions leave to the whole recording is taken from the start instead:
//!
//! - the tracker's rate, when not given, is one over the median interval between the gaze
//!   samples of the baseline period, and the blinks' `delta`, when not given, five times the
//!   95th percentile of their pupil changes (so neither waits for the recording's end);
//! - the pupil signal of a step before the baseline period's end is missing (the baseline is
//!   not known yet);
//! - a target is reached at its `reached` event or at the first hand sample on it after its
//!   showing, whichever comes first;
//! - gaze samples more than `gaze_timeout` apart are two stretches of recording: velocities,
//!   fixations and blinks do not run across the interval (a tracker that stopped).
//!
//! Samples of the same time are taken in the order they come; a recording's streams are merged
//! task events first, then hand, then gaze samples.

use std::collections::VecDeque;

use super::blinks::{candidate, delta_of, BlinkScan};
use super::entropy::{area_of, transition_entropy};
use super::features::{ExtractError, Extracted, FeatureOptions, Features, FixationMethod, Quality, MAX_STEPS};
use super::fixations::{IdtScan, IvtRun};
use super::pupil::Cleaner;
use super::recording::{GazeSample, Sample};
use super::task::{Fixation, Target, TaskEvent};
use super::velocity::VelocityStream;
use super::Recording;
use super::{entropy::Area, Event};

/// Why a sample is refused (nothing changed).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StreamError {
    #[error("t = {t} goes back from {last} (samples must come in time order, every stream on one clock)")]
    Backwards { t: f64, last: f64 },
    #[error(transparent)]
    Extract(#[from] ExtractError),
}

/// A fixation found, with what the steps read of it: its area of interest and, piece by piece
/// while a target was pending, its time and whether it was on an upcoming target.
#[derive(Debug, Clone)]
struct Found {
    fixation: Fixation,
    label: Option<usize>,
    pieces: Vec<(f64, bool)>,
}

/// A target and what is settled of it: the first fixation that landed on it after its showing,
/// and whether its lead is decided.
#[derive(Debug, Clone)]
struct TargetState {
    target: Target,
    landing: Option<Fixation>,
    decided: bool,
}

/// The stretch of gaze samples under way (see the module) and its detectors.
#[derive(Debug, Clone)]
struct Stretch {
    first: usize,
    velocity: Option<VelocityStream>,
    ivt: Option<IvtRun>,
    idt: Option<IdtScan>,
    blinks: BlinkScan,
    last_pupil: f64,
}

/// The rate and blink `delta` the detectors run with, once known.
#[derive(Debug, Clone, Copy)]
struct Tuned {
    rate: Option<f64>,
    delta: Option<f64>,
}

/// The gaze samples still read (from index `base`), with their positions in degrees and cleaned
/// pupil sizes (NaN until cleaned).
#[derive(Debug, Default, Clone)]
struct Store {
    base: usize,
    gaze: Vec<GazeSample>,
    degrees: Vec<(f64, f64)>,
    times: Vec<f64>,
    cleaned: Vec<f64>,
}

impl Store {
    fn len(&self) -> usize {
        self.base + self.gaze.len()
    }

    fn time(&self, i: usize) -> f64 {
        self.times[i - self.base]
    }

    /// Forgets the samples before `keep` (in blocks, so that it costs little a sample).
    fn trim(&mut self, keep: usize) {
        let k = keep.saturating_sub(self.base);
        if k >= 4096 && k * 2 >= self.gaze.len() {
            for v in [&mut self.times, &mut self.cleaned] {
                v.drain(..k);
            }
            self.gaze.drain(..k);
            self.degrees.drain(..k);
            self.base += k;
        }
    }
}

/// What a run keeps for figures and checks (see [`Extracted`]).
#[derive(Debug, Default, Clone)]
struct Trace {
    fixations: Vec<Fixation>,
    blinks: Vec<Event>,
    cleaned: Vec<f64>,
}

/// The signals pipeline, fed in time order (see the module).
#[derive(Debug, Clone)]
pub struct Processor {
    o: FeatureOptions,
    /// The latest time of any sample so far: no sample to come is earlier.
    now: f64,
    first: Option<f64>,
    tuned: Option<Tuned>,
    held: Vec<GazeSample>,
    store: Store,
    stretch: Option<Stretch>,
    velocities: Vec<(usize, (f64, f64))>,
    events: Vec<Event>,
    cleaned: Vec<f64>,
    cleaner: Cleaner,
    baseline_values: Vec<f64>,
    baseline: Option<Option<f64>>,
    targets: Vec<TargetState>,
    found: VecDeque<Found>,
    blinks: VecDeque<Event>,
    leads: Vec<(f64, f64)>,
    task: VecDeque<(f64, TaskEvent)>,
    setting: Option<usize>,
    last_valid: Option<f64>,
    step: usize,
    trace: Option<Trace>,
    /// Close steps only at the end (the tests' reference: every step from the whole run).
    lazy: bool,
    /// The time the next step is due at (its end), and the last gaze sample's.
    due: f64,
    last_gaze: f64,
}

impl Processor {
    /// A pipeline with `options` (checked); with `trace`, it keeps the fixations, blinks and
    /// cleaned pupil of the whole run for [`Processor::finish`].
    pub fn new(options: FeatureOptions, trace: bool) -> Result<Self, ExtractError> {
        options.check()?;
        let cleaner = Cleaner::new(options.blink_padding, options.pupil_max_gap);
        let needs_rate = matches!(options.fixations, FixationMethod::Ivt { .. }) && options.rate.is_none();
        let tuned = (!needs_rate && options.blinks.delta.is_some())
            .then_some(Tuned { rate: options.rate, delta: options.blinks.delta });
        Ok(Self {
            o: options,
            now: f64::NEG_INFINITY,
            first: None,
            tuned,
            held: Vec::new(),
            store: Store::default(),
            stretch: None,
            velocities: Vec::new(),
            events: Vec::new(),
            cleaned: Vec::new(),
            cleaner,
            baseline_values: Vec::new(),
            baseline: None,
            targets: Vec::new(),
            found: VecDeque::new(),
            blinks: VecDeque::new(),
            leads: Vec::new(),
            task: VecDeque::new(),
            setting: None,
            last_valid: None,
            step: 0,
            trace: trace.then(Trace::default),
            lazy: false,
            due: f64::NEG_INFINITY,
            last_gaze: f64::NEG_INFINITY,
        })
    }

    pub fn options(&self) -> &FeatureOptions {
        &self.o
    }

    /// The latest time seen.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// Takes the next sample; the steps it closes go to `out`. A sample earlier than the last,
    /// or past [`MAX_STEPS`] steps from the first gaze sample, is refused and changes nothing.
    pub fn push(&mut self, sample: Sample, out: &mut Vec<Features>) -> Result<(), StreamError> {
        let t = sample.t();
        self.check_time(t)?;
        self.now = t;
        match sample {
            Sample::Gaze(g) => {
                self.first.get_or_insert(g.t);
                match self.tuned {
                    None => self.held.push(g),
                    Some(_) => self.gaze(g),
                }
            }
            Sample::Hand(t, x, y) => self.hand(t, x, y),
            Sample::Task(t, e) => self.event(t, e),
        }
        self.settle(false, out);
        Ok(())
    }

    /// The clock reached `t` with no sample (a live session's time passing): the steps this
    /// settles go to `out`.
    pub fn advance(&mut self, t: f64, out: &mut Vec<Features>) -> Result<(), StreamError> {
        self.check_time(t)?;
        self.now = t;
        self.settle(false, out);
        Ok(())
    }

    fn check_time(&self, t: f64) -> Result<(), StreamError> {
        if t < self.now {
            return Err(StreamError::Backwards { t, last: self.now });
        }
        if let Some(first) = self.first {
            if ((t - first) / self.o.step).floor() >= MAX_STEPS as f64 {
                return Err(ExtractError::TooLong { first, last: t, step: self.o.step }.into());
            }
        }
        Ok(())
    }

    /// No more samples: every step up to the one of the last sample goes to `out`, and what
    /// the run found with them.
    pub fn finish(mut self, out: &mut Vec<Features>) -> Extracted {
        self.settle(true, out);
        let trace = self.trace.take().unwrap_or_default();
        let baseline = self.baseline.flatten();
        let pupil = trace.cleaned.iter().map(|p| baseline.map_or(f64::NAN, |b| p - b)).collect();
        Extracted { fixations: trace.fixations, blinks: trace.blinks, pupil, baseline, steps: Vec::new() }
    }

    /// Fixes the rate and `delta` from the baseline period's samples (see the module).
    fn tune(&mut self) {
        let Some(first) = self.first else { return };
        let (from, to) = (first + self.o.baseline[0], first + self.o.baseline[1]);
        let period: Vec<&GazeSample> = self.held.iter().filter(|g| from <= g.t && g.t < to).collect();
        let timeout = self.o.gaze_timeout;
        let pairs = || period.windows(2).filter(|w| w[1].t - w[0].t <= timeout);
        let rate = self.o.rate.or_else(|| {
            let mut dt: Vec<f64> = pairs().map(|w| w[1].t - w[0].t).filter(|d| *d > 0.0).collect();
            dt.sort_by(f64::total_cmp);
            dt.get(dt.len() / 2).map(|d| 1.0 / d)
        });
        let delta = self.o.blinks.delta.or_else(|| {
            let changes: Vec<f64> = pairs().map(|w| (w[1].pupil - w[0].pupil).abs()).filter(|c| !c.is_nan()).collect();
            delta_of(&changes)
        });
        self.tuned = Some(Tuned { rate, delta });
        for g in std::mem::take(&mut self.held) {
            self.gaze(g);
        }
    }

    /// A gaze sample into the detectors.
    fn gaze(&mut self, g: GazeSample) {
        let tuned = self.tuned.expect("tuned before samples go in");
        let i = self.store.len();
        if self.stretch.as_ref().is_some_and(|_| i > 0 && g.t - self.store.time(i - 1) > self.o.gaze_timeout) {
            self.end_stretch();
        }
        let degrees = if g.valid() {
            let (px, py) = self.o.display.pixels(g.x, g.y);
            self.o.display.degrees(px, py)
        } else {
            (f64::NAN, f64::NAN)
        };
        self.last_gaze = g.t;
        self.store.gaze.push(g);
        self.store.degrees.push(degrees);
        self.store.times.push(g.t);
        self.store.cleaned.push(f64::NAN);
        self.cleaner.push(g.t, g.pupil);
        let stretch = self.stretch.get_or_insert_with(|| Stretch {
            first: i,
            velocity: match (self.o.fixations, tuned.rate) {
                (FixationMethod::Ivt { .. }, Some(rate)) => Some(VelocityStream::new(rate, self.o.velocity)),
                _ => None,
            },
            ivt: match self.o.fixations {
                FixationMethod::Ivt { threshold, min_duration } => Some(IvtRun::new(threshold, min_duration, false)),
                FixationMethod::Idt { .. } => None,
            },
            idt: match self.o.fixations {
                FixationMethod::Idt { threshold, min_samples } => {
                    Some(IdtScan::new(threshold, min_samples, false).from(i))
                }
                FixationMethod::Ivt { .. } => None,
            },
            blinks: BlinkScan::new(self.o.blinks).from(i),
            last_pupil: f64::NAN,
        });
        let flagged = candidate(g.pupil, stretch.last_pupil, tuned.delta);
        stretch.last_pupil = g.pupil;
        stretch.blinks.push(g.t, flagged);
        if let Some(v) = stretch.velocity.as_mut() {
            v.push(degrees, &mut self.velocities);
        }
        self.detect(false);
    }

    /// Runs the stretch's detectors over what they can take; with `last`, the stretch ended.
    fn detect(&mut self, last: bool) {
        let Some(stretch) = self.stretch.as_mut() else { return };
        let mut fixations = Vec::new();
        if let Some(ivt) = stretch.ivt.as_mut() {
            for (k, v) in self.velocities.drain(..) {
                let i = stretch.first + k;
                fixations.extend(ivt.push(i, self.store.time(i), v));
            }
            if last {
                fixations.extend(ivt.close());
            }
        }
        if let Some(idt) = stretch.idt.as_mut() {
            let from = self.store.base;
            idt.run(from, &self.store.times, &self.store.degrees, last, &mut fixations);
        }
        stretch.blinks.advance(last, &mut self.events);
        for e in fixations {
            self.fixation(e);
        }
        for b in std::mem::take(&mut self.events) {
            self.cleaner.blink(b);
            self.blinks.push_back(b);
            if let Some(trace) = self.trace.as_mut() {
                trace.blinks.push(b);
            }
        }
    }

    fn end_stretch(&mut self) {
        if let Some(v) = self.stretch.as_mut().and_then(|s| s.velocity.as_mut()) {
            v.close(&mut self.velocities);
        }
        self.detect(true);
        self.stretch = None;
    }

    /// A fixation found, as samples `e.first..=e.last`.
    fn fixation(&mut self, e: Event) {
        let samples = &self.store.gaze[e.first - self.store.base..=e.last - self.store.base];
        let valid: Vec<&GazeSample> = samples.iter().filter(|g| g.valid()).collect();
        let n = valid.len().max(1) as f64;
        let f = Fixation {
            onset: e.onset,
            offset: e.offset,
            x: valid.iter().map(|g| g.x).sum::<f64>() / n,
            y: valid.iter().map(|g| g.y).sum::<f64>() / n,
        };
        self.found(f);
    }

    /// A fixation with its mean position: its area of interest and pieces, the leads it settles.
    fn found(&mut self, f: Fixation) {
        for s in self.targets.iter_mut().filter(|s| s.landing.is_none()) {
            if f.offset >= s.target.shown && s.target.area.contains(f.x, f.y) {
                s.landing = Some(f);
            }
        }
        let label = self.label(&f);
        let pieces = self.pieces(&f);
        self.found.push_back(Found { fixation: f, label, pieces });
        if let Some(trace) = self.trace.as_mut() {
            trace.fixations.push(f);
        }
        self.decide_leads();
    }

    /// The targets pending at `t`, in showing order (the current one first).
    fn pending(&self, t: f64) -> Vec<usize> {
        let mut out: Vec<usize> = (0..self.targets.len()).filter(|&k| self.targets[k].target.pending_at(t)).collect();
        out.sort_by(|&a, &b| self.targets[a].target.shown.total_cmp(&self.targets[b].target.shown).then(a.cmp(&b)));
        out
    }

    /// The fixation's area of interest at its onset: the current target, the next, then the
    /// static areas in order.
    fn label(&self, f: &Fixation) -> Option<usize> {
        let offset = if self.o.target_areas { 2 } else { 0 };
        if self.o.target_areas {
            let pending = self.pending(f.onset);
            for (k, g) in pending.iter().take(2).enumerate() {
                if self.targets[*g].target.area.contains(f.x, f.y) {
                    return Some(k);
                }
            }
        }
        area_of(&self.o.areas, f.x, f.y).map(|a| a + offset)
    }

    /// The fixation's time between the targets' showings and reaches while one is pending, and
    /// whether it was on an upcoming one (the look-ahead ratio's parts, see `task`).
    fn pieces(&self, f: &Fixation) -> Vec<(f64, bool)> {
        let mut cuts: Vec<f64> = self
            .targets
            .iter()
            .flat_map(|s| std::iter::once(s.target.shown).chain(s.target.reached))
            .filter(|&c| f.onset < c && c < f.offset)
            .collect();
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        let starts = std::iter::once(f.onset).chain(cuts.iter().copied());
        let ends = cuts.iter().copied().chain(std::iter::once(f64::INFINITY));
        let mut out = Vec::new();
        for (from, to) in starts.zip(ends) {
            let pending = self.pending(from);
            let overlap = f.offset.min(to) - f.onset.max(from);
            if pending.is_empty() || overlap <= 0.0 {
                continue;
            }
            out.push((overlap, pending[1..].iter().any(|&g| self.targets[g].target.area.contains(f.x, f.y))));
        }
        out
    }

    /// The leads now settled: a reached target's landing fixation (first on it after its
    /// showing) counts when it began no later than `lead_lag` after the reach.
    fn decide_leads(&mut self) {
        let lag = self.o.lead_lag;
        let from = self.onsets_from();
        for s in self.targets.iter_mut().filter(|s| !s.decided) {
            let Some(reached) = s.target.reached else { continue };
            match s.landing {
                Some(f) => {
                    s.decided = true;
                    if f.onset <= reached + lag {
                        let landed = f.onset.max(s.target.shown);
                        self.leads.push((reached.max(f.offset), reached - landed));
                    }
                }
                None => s.decided = from > reached + lag,
            }
        }
    }

    fn hand(&mut self, t: f64, x: f64, y: f64) {
        let mut reached = false;
        for s in self.targets.iter_mut() {
            if s.target.reached.is_none() && s.target.shown <= t && s.target.area.contains(x, y) {
                s.target.reached = Some(t);
                reached = true;
            }
        }
        if reached {
            self.decide_leads();
        }
    }

    fn event(&mut self, t: f64, e: TaskEvent) {
        match e {
            TaskEvent::Target { id, x, y, radius } => self.targets.push(TargetState {
                target: Target { id, area: Area::Circle { x, y, radius }, shown: t, reached: None },
                landing: None,
                decided: false,
            }),
            TaskEvent::Reached { id } => {
                if let Some(s) = self.targets.iter_mut().rev().find(|s| s.target.id == id && s.target.reached.is_none())
                {
                    s.target.reached = Some(t.max(s.target.shown));
                    self.decide_leads();
                }
            }
            TaskEvent::Success | TaskEvent::Error | TaskEvent::Setting { .. } => {}
        }
        self.task.push_back((t, e));
    }

    /// No fixation still to come ends before this.
    fn offsets_from(&self) -> f64 {
        self.fixations_from(IvtRun::under_way, IdtScan::ends_from)
    }

    /// No fixation still to come begins before this.
    fn onsets_from(&self) -> f64 {
        self.fixations_from(IvtRun::began, IdtScan::start)
    }

    /// The time no fixation still to come reaches back before, as the detector under way bounds
    /// it: I-VT's run under way (`ivt`), else its first sample not yet classified; I-DT's sample
    /// `idt` names; without samples held, a stretch or a detector, the clock.
    fn fixations_from(&self, ivt: fn(&IvtRun) -> Option<f64>, idt: fn(&IdtScan) -> usize) -> f64 {
        if !self.held.is_empty() {
            return self.held[0].t;
        }
        let Some(stretch) = &self.stretch else { return self.now };
        let unclassified = |i: usize| if i < self.store.len() { self.store.time(i) } else { self.now };
        match (&stretch.ivt, &stretch.idt, &stretch.velocity) {
            (Some(run), _, Some(v)) => ivt(run).unwrap_or_else(|| unclassified(stretch.first + v.given())),
            (None, Some(scan), _) => unclassified(idt(scan)),
            _ => self.now,
        }
    }

    /// No blink still to come begins before this.
    fn blinks_from(&self) -> f64 {
        if !self.held.is_empty() {
            return self.held[0].t;
        }
        match self.stretch.as_ref().and_then(|s| s.blinks.unsettled()) {
            Some(i) => self.store.time(i),
            None => self.now,
        }
    }

    /// Takes what the samples so far settle: the stretch ended by time, the pupil cleaned, the
    /// baseline, and the steps that close (all of them, with `last`).
    fn settle(&mut self, last: bool, out: &mut Vec<Features>) {
        let Some(first) = self.first else { return };
        // Most samples settle nothing: no step due, the stretch under way, the detectors tuned.
        let stretch_on = self.stretch.is_some() && self.now - self.last_gaze <= self.o.gaze_timeout;
        if !last && self.tuned.is_some() && (self.stretch.is_none() || stretch_on) && self.now < self.due {
            return;
        }
        let baseline_end = first + self.o.baseline[1];
        if self.tuned.is_none() && (last || self.now >= baseline_end) {
            self.tune();
        }
        let timed_out = |s: &Self| s.store.len() > 0 && s.now - s.store.time(s.store.len() - 1) > s.o.gaze_timeout;
        if self.stretch.is_some() && (last || timed_out(self)) {
            self.end_stretch();
        }
        // The rest waits for a step to be due (what it settles does not depend on when).
        self.due = first + (self.step + 1) as f64 * self.o.step;
        if !(last || self.now >= self.due) {
            return;
        }
        if self.tuned.is_some() {
            self.clean(last);
        }
        if self.baseline.is_none() && (last || self.cleaned_from() >= baseline_end) {
            self.baseline = Some(super::pupil::median(&mut self.baseline_values));
        }
        self.decide_leads();
        let n_steps = if last { ((self.now - first) / self.o.step).floor() as usize + 1 } else { usize::MAX };
        while self.step < n_steps {
            let end = first + (self.step + 1) as f64 * self.o.step;
            let start = first + self.step as f64 * self.o.step;
            let ready = self.now >= end
                && self.offsets_from() >= end
                && self.blinks_from() >= end
                && self.cleaned_from() >= end
                && (start < baseline_end || self.baseline.is_some());
            if !(last || ready && !self.lazy) {
                break;
            }
            out.push(self.close_step(start, end, start >= baseline_end));
            self.step += 1;
            self.due = first + (self.step + 1) as f64 * self.o.step;
        }
        let keep = self.keep_from(first);
        self.store.trim(keep);
    }

    /// The pupil cleaned as far as it is settled, into the store and the baseline's values.
    fn clean(&mut self, last: bool) {
        let from = self.blinks_from();
        self.cleaner.advance(from, self.now, last, &mut self.cleaned);
        let first = self.first.expect("a sample came");
        let (b0, b1) = (first + self.o.baseline[0], first + self.o.baseline[1]);
        let start = self.cleaner.done() - self.cleaned.len();
        for (k, p) in self.cleaned.drain(..).enumerate() {
            let i = start + k;
            let t = self.store.time(i);
            self.store.cleaned[i - self.store.base] = p;
            if b0 <= t && t < b1 && !p.is_nan() {
                self.baseline_values.push(p);
            }
            if let Some(trace) = self.trace.as_mut() {
                trace.cleaned.push(p);
            }
        }
    }

    /// No sample still to clean is earlier than this.
    fn cleaned_from(&self) -> f64 {
        if !self.held.is_empty() {
            return self.held[0].t;
        }
        let i = self.cleaner.done();
        if i < self.store.len() {
            self.store.time(i)
        } else {
            self.now
        }
    }

    /// The first sample a later step or detector may read.
    fn keep_from(&self, first: f64) -> usize {
        let start = first + self.step as f64 * self.o.step;
        let step_first = self.store.base + self.store.times.partition_point(|&t| t < start);
        let mut keep = step_first.min(self.cleaner.done());
        if let Some(s) = &self.stretch {
            if let Some(i) = s.blinks.unsettled() {
                keep = keep.min(i);
            }
            if let Some(idt) = &s.idt {
                keep = keep.min(idt.start());
            }
            if let Some(i) = s.ivt.as_ref().and_then(IvtRun::first) {
                keep = keep.min(i);
            }
            if let Some(v) = &s.velocity {
                keep = keep.min(s.first + v.given());
            }
        }
        keep.max(self.store.base)
    }

    /// The step `[start, end)`'s features (its pupil signal only `with_pupil`), forgetting what
    /// no later step reads.
    fn close_step(&mut self, start: f64, end: f64, with_pupil: bool) -> Features {
        let st = &self.store;
        let a = st.base + st.times.partition_point(|&t| t < start);
        let b = st.base + st.times.partition_point(|&t| t < end);
        let baseline = self.baseline.flatten().filter(|_| with_pupil);
        let corrected = st.cleaned[a - st.base..b - st.base].iter().map(|p| baseline.map_or(f64::NAN, |v| p - v));
        let with_size = corrected.filter(|p| !p.is_nan());
        let sized = with_size.clone().count();
        let pupil_diameter = (b > a && sized as f64 >= self.o.min_valid_share * (b - a) as f64 && sized > 0)
            .then(|| with_size.sum::<f64>() / sized as f64);
        while self.found.front().is_some_and(|f| f.fixation.offset < end - self.o.window) {
            self.found.pop_front();
        }
        let window: Vec<&Found> = self.found.iter().take_while(|f| f.fixation.offset < end).collect();
        let sequence: Vec<usize> = window.iter().filter_map(|f| f.label).collect();
        let n_areas = self.o.areas.len() + if self.o.target_areas { 2 } else { 0 };
        let (mut ahead, mut travel) = (0.0, 0.0);
        for (overlap, on_next) in window.iter().flat_map(|f| &f.pieces) {
            travel += overlap;
            if *on_next {
                ahead += overlap;
            }
        }
        let known: Vec<f64> = self.leads.iter().filter(|l| start <= l.0 && l.0 < end).map(|l| l.1).collect();
        self.leads.retain(|l| l.0 >= end);
        let mut task_success = None;
        while self.task.front().is_some_and(|e| e.0 < end) {
            let (t, e) = self.task.pop_front().expect("there is one");
            match e {
                TaskEvent::Success if t >= start => task_success = Some(true),
                TaskEvent::Error if t >= start => task_success = Some(false),
                TaskEvent::Setting { setting } => self.setting = Some(setting),
                _ => {}
            }
        }
        let quality = self.quality(a, b, start, end);
        let from = self.onsets_from();
        // A target reached before any fixation to come begins is pending for none of them.
        self.targets.retain(|s| !(s.decided && s.target.reached.is_some_and(|r| r <= from)));
        Features {
            start,
            end,
            pupil_diameter,
            gaze_entropy: transition_entropy(&sequence, n_areas, self.o.self_transitions),
            gaze_hand_lead: (!known.is_empty()).then(|| known.iter().sum::<f64>() / known.len() as f64),
            look_ahead_ratio: (travel > 0.0).then(|| ahead / travel),
            task_success,
            setting: self.setting,
            quality,
        }
    }

    /// The quality of the samples `a..b` of the step `[start, end)`.
    fn quality(&mut self, a: usize, b: usize, start: f64, end: f64) -> Quality {
        let gaze = &self.store.gaze[a - self.store.base..b - self.store.base];
        let samples = b - a;
        let valid = gaze.iter().filter(|g| g.valid()).count();
        // The longest stretch without valid gaze: from the last valid sample before (or the
        // step's start) through each valid sample to the step's end.
        let mut longest = 0.0f64;
        let mut since = self.last_valid.map_or(start, |t| t.max(start));
        for g in gaze.iter().filter(|g| g.valid()) {
            longest = longest.max(g.t - since);
            since = g.t;
            self.last_valid = Some(g.t);
        }
        longest = longest.max(end - since);
        let mut blinks = 0;
        while self.blinks.front().is_some_and(|e| e.onset < end) {
            blinks += usize::from(self.blinks.pop_front().is_some_and(|e| start <= e.onset));
        }
        Quality {
            samples,
            valid_share: if samples == 0 { 0.0 } else { valid as f64 / samples as f64 },
            effective_rate: samples as f64 / (end - start),
            blinks,
            longest_gap: longest,
        }
    }
}

/// The features of every step of `recording`, from its first gaze sample to its last sample of
/// any stream: its samples through a [`Processor`], the options checked first.
pub fn extract(recording: &Recording, options: &FeatureOptions) -> Result<Extracted, ExtractError> {
    let mut processor = Processor::new(options.clone(), true)?;
    let mut steps = Vec::new();
    for sample in merged(recording) {
        processor.push(sample, &mut steps).map_err(|e| match e {
            StreamError::Backwards { t, last } => ExtractError::Backwards { t, last },
            StreamError::Extract(e) => e,
        })?;
    }
    let extracted = processor.finish(&mut steps);
    Ok(Extracted { steps, ..extracted })
}

/// A recording's samples in time order: task events first, then hand, then gaze samples among
/// those of one time.
pub fn merged(recording: &super::Recording) -> impl Iterator<Item = Sample> + '_ {
    let (mut g, mut h, mut e) = (0, 0, 0);
    std::iter::from_fn(move || {
        let inf = f64::INFINITY;
        let te = recording.events.get(e).map_or(inf, |x| x.0);
        let th = recording.hand.get(h).map_or(inf, |x| x.0);
        let tg = recording.gaze.get(g).map_or(inf, |x| x.t);
        let k = if te <= th && te <= tg {
            0
        } else if th <= tg {
            1
        } else {
            2
        };
        if te.min(th).min(tg) == inf {
            return None; // no sample is at infinity: every stream is done
        }
        Some(match k {
            0 => {
                e += 1;
                Sample::Task(recording.events[e - 1].0, recording.events[e - 1].1)
            }
            1 => {
                h += 1;
                let (t, x, y) = recording.hand[h - 1];
                Sample::Hand(t, x, y)
            }
            _ => {
                g += 1;
                Sample::Gaze(recording.gaze[g - 1])
            }
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signals::extract;
    use proptest::prelude::*;

    fn options(fixations: &str) -> FeatureOptions {
        let text = format!(
            "display = {{ width_px = 1920, height_px = 1080, width_cm = 53.0, height_cm = 30.0, distance_cm = 65.0 }}\n\
             areas = [{{ shape = \"rectangle\", left = 0.0, top = 0.0, right = 0.3, bottom = 0.3 }}]\n\
             window = 3.0\nfixations = {fixations}"
        );
        toml::from_str(&text).unwrap()
    }

    /// A reaching task at `rate` Hz from a seed: fixations on targets and an area, saccades,
    /// blinks, a tracker that stops for a while, targets reached by event or by hand.
    fn recording(seed: u64, rate: f64, seconds: f64) -> Recording {
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut r = Recording::default();
        let spots = [(0.2, 0.2), (0.7, 0.3), (0.5, 0.8), (0.1, 0.1)];
        let (mut t, mut k) = (0.0, 0usize);
        let mut shown = 0.0;
        while t < seconds {
            if t >= shown {
                let (x, y) = spots[k % 3];
                r.events.push((shown, TaskEvent::Target { id: k as u64, x, y, radius: 0.06 }));
                if next() < 0.5 {
                    r.events.push((shown + 1.2, TaskEvent::Reached { id: k as u64 }));
                    r.events.push((shown + 1.21, TaskEvent::Success));
                }
                r.events.push((shown + 1.0, TaskEvent::Setting { setting: k % 9 }));
                r.hand.push((shown + 0.5, 0.5, 0.5));
                r.hand.push((shown + 1.1, x, y));
                k += 1;
                shown += 1.5;
            }
            let (x, y) = spots[(next() * 4.0) as usize % 4];
            let dwell = 0.1 + next() * 0.4;
            let end = t + dwell;
            let blink = next() < 0.1;
            let gap = next() < 0.03;
            while t < end {
                let lost = blink && t > end - 0.15;
                let (gx, gy) = if lost { (f64::NAN, f64::NAN) } else { (x + 0.002 * next(), y + 0.002 * next()) };
                let pupil = if lost { 0.0 } else { 3.0 + 0.2 * (t / 3.0).sin() + 0.01 * next() };
                r.gaze.push(GazeSample { t, x: gx, y: gy, pupil });
                t += (1.0 + 0.05 * (next() - 0.5)) / rate;
            }
            if gap {
                t += 1.5 + next();
            }
        }
        r.events.sort_by(|a, b| a.0.total_cmp(&b.0));
        r.hand.sort_by(|a, b| a.0.total_cmp(&b.0));
        r
    }

    /// Every step the samples before `cut` close is the step of the whole recording, and every
    /// step that ended a second before the cut (after the baseline period) is closed: closing a
    /// step early never uses less than the recording would give it. One wait is by design: when
    /// the tracker stops (a gap in the gaze of more than `gaze_timeout`), the fixation under way
    /// at the stop ends only when a sample shows the timeout passed, so until then the steps
    /// that end less than a second before the last gaze sample stay open.
    fn prefixes_close_the_recordings_steps(seed: u64, rate: f64, method: &str) {
        let o = options(method);
        let r = recording(seed, rate, 40.0);
        let whole = extract(&r, &o).unwrap();
        // The same samples with every step closed at the end, when everything is known.
        let mut lazy = Processor { lazy: true, ..Processor::new(o.clone(), false).unwrap() };
        let mut at_end = Vec::new();
        for sample in merged(&r) {
            lazy.push(sample, &mut at_end).unwrap();
        }
        assert!(at_end.is_empty());
        lazy.finish(&mut at_end);
        assert_eq!(at_end, whole.steps, "seed {seed}");
        assert!(
            whole.fixations.len() > 40 && !whole.blinks.is_empty(),
            "{} {}",
            whole.fixations.len(),
            whole.blinks.len()
        );
        for cut in [3.3, 7.9, 12.2, 20.05, 33.7] {
            let mut p = Processor::new(o.clone(), false).unwrap();
            let mut steps = Vec::new();
            for sample in merged(&r).take_while(|s| s.t() < cut) {
                p.push(sample, &mut steps).unwrap();
            }
            for (k, s) in steps.iter().enumerate() {
                assert_eq!(s, &whole.steps[k], "seed {seed}, cut {cut}, step {k}");
            }
            // Until the baseline period's end the samples wait for the blinks' delta.
            let before = |t: f64| t < cut;
            let last_gaze = r.gaze.iter().map(|g| g.t).filter(|&t| before(t)).fold(f64::NEG_INFINITY, f64::max);
            let now = merged(&r).map(|s| s.t()).filter(|&t| before(t)).fold(f64::NEG_INFINITY, f64::max);
            let next_gaze = r.gaze.iter().map(|g| g.t).find(|&t| !before(t)).unwrap_or(f64::INFINITY);
            let waiting = next_gaze - last_gaze > o.gaze_timeout && now - last_gaze <= o.gaze_timeout;
            let due = |end: f64| end <= cut - 1.0 && cut >= 6.0 && !(waiting && end > last_gaze - 1.0);
            let due = whole.steps.iter().filter(|s| due(s.end)).count();
            assert!(steps.len() >= due, "seed {seed}, cut {cut}: {} steps closed, {due} due", steps.len());
        }
    }

    /// The recording that showed the wait: its tracker stops at 19.03 s, so at a cut at 20.05 s
    /// (the last sample a hand's at 20.0) the step [18, 19) waits for the timeout.
    #[test]
    fn a_prefix_waits_for_the_timeout_of_a_tracker_stop() {
        prefixes_close_the_recordings_steps(98156, 60.0, "{ method = \"ivt\", threshold = 30.0, min_duration = 0.08 }");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]
        #[test]
        fn a_prefix_closes_the_steps_of_the_whole_ivt(seed in 0u64..1_000_000, rate in prop::sample::select(vec![60.0, 250.0, 1000.0])) {
            prefixes_close_the_recordings_steps(seed, rate, "{ method = \"ivt\", threshold = 30.0, min_duration = 0.08 }");
        }

        #[test]
        fn a_prefix_closes_the_steps_of_the_whole_idt(seed in 0u64..1_000_000, rate in prop::sample::select(vec![60.0, 250.0])) {
            prefixes_close_the_recordings_steps(seed, rate, "{ method = \"idt\", threshold = 1.0, min_samples = 8 }");
        }
    }

    /// Two targets, A at (0.2, 0.5) shown at 0 and B at (0.8, 0.5) shown at 0.5; the hand
    /// reaches A at 1.0 (event) and B at 1.9 (its samples). The gaze lands on A at 0.3 and on B
    /// at 0.7 (a fixation on B from 0.7 to 0.9 looks ahead, before A is reached). The fixations
    /// go in as found, between the task's samples in time order.
    fn scene() -> Processor {
        let o = options("{ method = \"ivt\", threshold = 30.0, min_duration = 0.08 }");
        let mut p = Processor::new(FeatureOptions { areas: Vec::new(), ..o }, false).unwrap();
        let at = |x: f64, y: f64, onset: f64, offset: f64| Fixation { onset, offset, x, y };
        let fixations = [
            at(0.5, 0.5, 0.0, 0.25),
            at(0.2, 0.5, 0.3, 0.6),
            at(0.8, 0.51, 0.7, 0.9),
            at(0.2, 0.5, 0.95, 1.1),
            at(0.8, 0.5, 1.2, 1.6),
        ];
        let mut samples: Vec<(f64, Option<Sample>, Option<Fixation>)> = vec![
            (0.0, Some(Sample::Task(0.0, TaskEvent::Target { id: 1, x: 0.2, y: 0.5, radius: 0.05 })), None),
            (0.5, Some(Sample::Task(0.5, TaskEvent::Target { id: 2, x: 0.8, y: 0.5, radius: 0.05 })), None),
            (1.0, Some(Sample::Task(1.0, TaskEvent::Reached { id: 1 })), None),
        ];
        samples.extend((0..=25).map(|i| {
            let t = i as f64 * 0.1;
            // Off the targets' line until A is reached.
            let y = if i <= 10 { 0.7 } else { 0.5 };
            (t + 1e-9, Some(Sample::Hand(t, 0.2 + 0.6 * (i as f64 / 20.0).min(1.0), y)), None)
        }));
        samples.extend(fixations.iter().map(|f| (f.offset + 0.01, None, Some(*f))));
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (t, sample, fixation) in samples {
            match (sample, fixation) {
                (Some(Sample::Task(t, e)), _) => p.event(t, e),
                (Some(Sample::Hand(t, x, y)), _) => p.hand(t, x, y),
                (_, Some(f)) => {
                    p.now = t;
                    p.found(f)
                }
                _ => {}
            }
        }
        p
    }

    #[test]
    fn lead_times_from_known_arrivals() {
        let p = scene();
        assert_eq!(p.targets[0].target.reached, Some(1.0));
        // B reached by the hand's samples: x = 0.2 + 0.6 i / 20 reaches 0.75 at i = 19 (x = 0.77).
        assert_eq!(p.targets[1].target.reached, Some(1.9000000000000001));
        assert_eq!(p.leads.len(), 2);
        // A: reached 1.0, landed 0.3: 0.7, known at the reach. B: landed 0.7 (the look-ahead
        // fixation is its first), reached 1.9: 1.2, known at the reach.
        assert!((p.leads[0].1 - 0.7).abs() < 1e-12 && p.leads[0].0 == 1.0, "{:?}", p.leads);
        assert!((p.leads[1].1 - 1.2).abs() < 1e-12 && p.leads[1].0 == 1.9000000000000001, "{:?}", p.leads);
    }

    #[test]
    fn look_ahead_is_the_share_on_upcoming_targets() {
        let p = scene();
        // Pending: from 0, A; from 0.5, A then B; from 1.0, B; from 1.9, none. Fixation time
        // while one is pending: 0.25 + 0.3 + 0.2 + 0.15 + 0.4 = 1.3; ahead: the fixation on B
        // from 0.7 to 0.9 (0.2): 0.2 / 1.3.
        let pieces: Vec<(f64, bool)> = p.found.iter().flat_map(|f| f.pieces.clone()).collect();
        let travel: f64 = pieces.iter().map(|x| x.0).sum();
        let ahead: f64 = pieces.iter().filter(|x| x.1).map(|x| x.0).sum();
        assert!((travel - 1.3).abs() < 1e-12 && (ahead - 0.2).abs() < 1e-12, "{pieces:?}");
        // The areas at onset: A current (0), B next (1) while A is pending, B current after.
        let labels: Vec<Option<usize>> = p.found.iter().map(|f| f.label).collect();
        assert_eq!(labels, [None, Some(0), Some(1), Some(0), Some(0)]);
        assert_eq!(p.pending(0.8), [0, 1]);
        assert_eq!(p.pending(1.5), [1]);
        assert!(p.pending(5.0).is_empty());
    }

    /// The clock advanced without samples settles what it can: a tracker that stopped ends its
    /// stretch, and the steps close with their signals missing.
    #[test]
    fn time_passing_closes_steps_without_samples() {
        let o = options("{ method = \"ivt\", threshold = 30.0, min_duration = 0.08 }");
        let r = recording(7, 250.0, 12.0);
        let mut p = Processor::new(o, false).unwrap();
        let mut steps = Vec::new();
        for sample in merged(&r) {
            p.push(sample, &mut steps).unwrap();
        }
        let last = p.now();
        let before = steps.len();
        p.advance(last + 5.0, &mut steps).unwrap();
        assert!(steps.len() >= before + 4, "{before} -> {}", steps.len());
        assert!(steps[steps.len() - 2..].iter().all(|s| s.quality.samples == 0 && s.pupil_diameter.is_none()));
        let e = p.push(Sample::Hand(last, 0.5, 0.5), &mut steps).unwrap_err();
        assert!(e.to_string().contains("goes back"), "{e}");
    }
}
