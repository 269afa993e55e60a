//! The paper's signals, step by step (every second by default), from a recording's samples: the
//! pipeline that joins the parts of this module. For each step `[start, end)`:
//!
//! - `pupil_diameter`: the mean of the cleaned, baseline-corrected pupil size (mm) over the step's
//!   samples ([`super::pupil`]), missing when less than `min_valid_share` of them have a size;
//! - `gaze_entropy`: the normalized gaze transition entropy ([`super::entropy`]) of the fixations
//!   that end within the last `window` seconds, over the static areas and, with `target_areas`,
//!   the task's current and next targets (a fixation's AOI taken at its onset, targets first);
//! - `gaze_hand_lead`: the mean lead time of the targets whose lead becomes known in the step
//!   ([`super::task`]), missing when none does;
//! - `look_ahead_ratio`: the look-ahead ratio of the fixations that end within the last `window`
//!   seconds, missing when they spend no time while a target is pending;
//! - `task_success`: the last `success` or `error` event of the step, missing when none;
//! - quality: the samples received, the share with valid gaze, the effective rate, the blinks
//!   that begin in the step and the longest interval without valid gaze.
//!
//! A fixation belongs to the window in which it ends, so a step's features depend only on
//! samples up to its end and on the one sample after a fixation that ends it.

use serde::{Deserialize, Serialize};

use super::entropy::{area_of, transition_entropy, Area, SelfTransitions};
use super::recording::{GazeSample, Input, Recording};
use super::task::{self, Fixation, TaskEvent};
use super::{blinks, idt, ivt, pupil, velocities, BlinkOptions, Display, Event, VelocityMethod};
use crate::observation::{Calibration, Modality, Reading};

/// How fixations are found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub enum FixationMethod {
    /// I-VT: slower than `threshold` deg/s for at least `min_duration` s.
    Ivt { threshold: f64, min_duration: f64 },
    /// I-DT: dispersion within `threshold` degrees over at least `min_samples` samples.
    Idt { threshold: f64, min_samples: usize },
}

/// The pipeline's settings (the config's `[signals]` table); every one but the display has a
/// default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeatureOptions {
    pub display: Display,
    /// How the recording's files and lines are laid out.
    #[serde(default)]
    pub input: Input,
    /// The tracker's nominal rate (Hz); left out, the median of the sample intervals gives it.
    #[serde(default)]
    pub rate: Option<f64>,
    #[serde(default = "defaults::velocity")]
    pub velocity: VelocityMethod,
    #[serde(default = "defaults::fixations")]
    pub fixations: FixationMethod,
    #[serde(default)]
    pub blinks: BlinkOptions,
    /// Seconds removed on each side of a blink from the pupil trace.
    #[serde(default = "defaults::blink_padding")]
    pub blink_padding: f64,
    /// The longest gap (s) in the pupil trace filled by linear interpolation.
    #[serde(default = "defaults::max_gap")]
    pub pupil_max_gap: f64,
    /// The pupil baseline's period, seconds from the recording's start.
    #[serde(default = "defaults::baseline")]
    pub baseline: [f64; 2],
    /// Static areas of interest.
    #[serde(default)]
    pub areas: Vec<Area>,
    /// Whether the current and next targets are areas of interest too.
    #[serde(default = "defaults::yes")]
    pub target_areas: bool,
    #[serde(default)]
    pub self_transitions: SelfTransitions,
    /// The step (s) between feature rows.
    #[serde(default = "defaults::step")]
    pub step: f64,
    /// The window (s) of fixations the entropy and the look-ahead ratio are taken over.
    #[serde(default = "defaults::window")]
    pub window: f64,
    /// How long after a reach (s) the gaze may still land on its target.
    #[serde(default = "defaults::lead_lag")]
    pub lead_lag: f64,
    /// The least share of a step's samples with a pupil size for its pupil signal.
    #[serde(default = "defaults::min_valid_share")]
    pub min_valid_share: f64,
}

mod defaults {
    use super::{FixationMethod, VelocityMethod};
    pub fn velocity() -> VelocityMethod {
        VelocityMethod::Smooth
    }
    pub fn fixations() -> FixationMethod {
        FixationMethod::Ivt { threshold: 20.0, min_duration: 0.1 }
    }
    pub fn blink_padding() -> f64 {
        0.1
    }
    pub fn max_gap() -> f64 {
        0.25
    }
    pub fn baseline() -> [f64; 2] {
        [0.0, 5.0]
    }
    pub fn yes() -> bool {
        true
    }
    pub fn step() -> f64 {
        1.0
    }
    pub fn window() -> f64 {
        5.0
    }
    pub fn lead_lag() -> f64 {
        0.5
    }
    pub fn min_valid_share() -> f64 {
        0.5
    }
}

/// A setting that cannot be: its key under `signals` and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {why}")]
pub struct OptionsError {
    /// The key from the config's top, `signals.window` say.
    pub key: &'static str,
    pub why: String,
}

/// The most steps of one recording: 11.5 days of seconds.
pub const MAX_STEPS: usize = 1_000_000;

/// Why a recording's features cannot be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExtractError {
    #[error(transparent)]
    Options(#[from] OptionsError),
    #[error(
        "the samples run from t = {first} to t = {last}: more than {MAX_STEPS} steps of {step} s (a clock that jumped? \
         each stream's times must be on one clock, in seconds after time_scale)"
    )]
    TooLong { first: f64, last: f64, step: f64 },
}

impl FeatureOptions {
    /// Every setting in its range.
    pub fn check(&self) -> Result<(), OptionsError> {
        let bad = |key: &'static str, why: &str| Err(OptionsError { key, why: why.into() });
        self.display.check().map_err(|e| OptionsError {
            key: match e.key {
                "width_px" => "signals.display.width_px",
                "height_px" => "signals.display.height_px",
                "width_cm" => "signals.display.width_cm",
                "height_cm" => "signals.display.height_cm",
                _ => "signals.display.distance_cm",
            },
            why: format!("must be a finite number above 0, got {}", e.value),
        })?;
        self.input.check().map_err(|(key, why)| OptionsError { key, why })?;
        let positive = [("signals.step", self.step), ("signals.window", self.window)];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0 && v <= 3600.0) {
                return bad(key, "must be a number of seconds above 0, at most 3600");
            }
        }
        for (key, v) in [
            ("signals.blink_padding", self.blink_padding),
            ("signals.pupil_max_gap", self.pupil_max_gap),
            ("signals.lead_lag", self.lead_lag),
        ] {
            if !(v.is_finite() && (0.0..=60.0).contains(&v)) {
                return bad(key, "must be a number of seconds from 0 to 60");
            }
        }
        if let Some(r) = self.rate {
            if !(r.is_finite() && (1.0..=100_000.0).contains(&r)) {
                return bad("signals.rate", "must be a rate in Hz from 1 to 100000");
            }
        }
        if !(self.min_valid_share.is_finite() && (0.0..=1.0).contains(&self.min_valid_share)) {
            return bad("signals.min_valid_share", "must be a share from 0 to 1");
        }
        let [from, to] = self.baseline;
        if !(from.is_finite() && to.is_finite() && from < to) {
            return bad("signals.baseline", "must be [from, to] in seconds with from < to");
        }
        match self.fixations {
            FixationMethod::Ivt { threshold, min_duration } => {
                if !(threshold.is_finite() && threshold > 0.0 && min_duration.is_finite() && min_duration >= 0.0) {
                    return bad("signals.fixations", "I-VT needs a threshold above 0 and a min_duration of at least 0");
                }
            }
            FixationMethod::Idt { threshold, min_samples } => {
                if !(threshold.is_finite() && threshold > 0.0 && (2..=1_000_000).contains(&min_samples)) {
                    return bad(
                        "signals.fixations",
                        "I-DT needs a threshold above 0 and min_samples from 2 to 1000000",
                    );
                }
            }
        }
        if self.areas.len() > 1000 {
            return bad("signals.areas", "at most 1000 areas of interest");
        }
        Ok(())
    }
}

/// The data quality of a step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quality {
    pub samples: usize,
    pub valid_share: f64,
    pub effective_rate: f64,
    pub blinks: usize,
    pub longest_gap: f64,
}

/// One step's signals (`None`: missing) and quality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Features {
    pub start: f64,
    pub end: f64,
    pub pupil_diameter: Option<f64>,
    pub gaze_entropy: Option<f64>,
    pub gaze_hand_lead: Option<f64>,
    pub look_ahead_ratio: Option<f64>,
    pub task_success: Option<bool>,
    /// The device setting in force at the step's end (the last `setting` event), if the task
    /// says.
    pub setting: Option<usize>,
    pub quality: Quality,
}

/// The columns a features file has beside the operator, `t`, the setting and the raw signals:
/// the step's bounds, its bins (with a calibration) and its quality. `uee fit` reads the
/// signals of such a file and passes over these.
pub const EXTRA_COLUMNS: [&str; 12] = [
    "start",
    "end",
    "pupil_bin",
    "gte_bin",
    "ghlt_bin",
    "lat_bin",
    "task_bin",
    "samples",
    "valid_share",
    "effective_rate",
    "blinks",
    "longest_gap",
];

impl Features {
    /// The raw signal of a binned modality (`None`: missing, and always for the task, which is
    /// an outcome, not a number).
    pub fn signal(&self, m: Modality) -> Option<f64> {
        match m {
            Modality::Pupil => self.pupil_diameter,
            Modality::Gte => self.gaze_entropy,
            Modality::Ghlt => self.gaze_hand_lead,
            Modality::Lat => self.look_ahead_ratio,
            Modality::Task => None,
        }
    }

    /// The step's bins through `calibration`, a missing signal missing.
    pub fn reading(&self, calibration: &Calibration) -> Reading {
        let mut out: Reading = [None; 5];
        for m in Modality::ALL {
            out[m.index()] = match m {
                Modality::Task => self.task_success.map(|ok| usize::from(!ok)),
                _ => self.signal(m).zip(calibration.of(m)).map(|(v, c)| c.bin(v).1),
            };
        }
        out
    }
}

/// What the pipeline found in a recording on the way: the fixations, blinks and cleaned,
/// corrected pupil trace (for figures and checks), and the steps' features.
#[derive(Debug, Clone, PartialEq)]
pub struct Extracted {
    pub fixations: Vec<Fixation>,
    pub blinks: Vec<Event>,
    pub pupil: Vec<f64>,
    pub baseline: Option<f64>,
    pub steps: Vec<Features>,
}

/// The nominal rate: the one given, else one over the median interval between samples.
fn nominal_rate(times: &[f64], given: Option<f64>) -> Option<f64> {
    if given.is_some() {
        return given;
    }
    let mut dt: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).collect();
    if dt.is_empty() {
        return None;
    }
    dt.sort_by(f64::total_cmp);
    Some(1.0 / dt[dt.len() / 2])
}

/// The fixations of the gaze samples, each with its mean position.
fn fixations(gaze: &[GazeSample], options: &FeatureOptions) -> Vec<Fixation> {
    let times: Vec<f64> = gaze.iter().map(|g| g.t).collect();
    let degrees: Vec<(f64, f64)> = gaze
        .iter()
        .map(|g| {
            if g.valid() {
                let (px, py) = options.display.pixels(g.x, g.y);
                options.display.degrees(px, py)
            } else {
                (f64::NAN, f64::NAN)
            }
        })
        .collect();
    let events = match options.fixations {
        FixationMethod::Ivt { threshold, min_duration } => {
            let Some(rate) = nominal_rate(&times, options.rate) else { return Vec::new() };
            match velocities(&degrees, rate, options.velocity) {
                Some(v) => ivt(&times, &v, threshold, min_duration, false),
                None => Vec::new(),
            }
        }
        FixationMethod::Idt { threshold, min_samples } => idt(&times, &degrees, threshold, min_samples, false),
    };
    events
        .iter()
        .map(|e| {
            let valid: Vec<&GazeSample> = gaze[e.first..=e.last].iter().filter(|g| g.valid()).collect();
            let n = valid.len().max(1) as f64;
            Fixation {
                onset: e.onset,
                offset: e.offset,
                x: valid.iter().map(|g| g.x).sum::<f64>() / n,
                y: valid.iter().map(|g| g.y).sum::<f64>() / n,
            }
        })
        .collect()
}

/// The features of every step of `recording`, from its first gaze sample to its last sample of
/// any stream; the options checked first.
pub fn extract(recording: &Recording, options: &FeatureOptions) -> Result<Extracted, ExtractError> {
    options.check()?;
    let gaze = &recording.gaze;
    let times: Vec<f64> = gaze.iter().map(|g| g.t).collect();
    let sizes: Vec<f64> = gaze.iter().map(|g| g.pupil).collect();
    let blinks = blinks(&times, &sizes, &options.blinks);
    let cleaned = pupil::clean(&times, &sizes, &blinks, options.blink_padding, options.pupil_max_gap);
    let Some(&first) = times.first() else {
        return Ok(Extracted { fixations: Vec::new(), blinks, pupil: cleaned, baseline: None, steps: Vec::new() });
    };
    let baseline = pupil::baseline(&times, &cleaned, first + options.baseline[0], first + options.baseline[1]);
    let corrected: Vec<f64> = cleaned.iter().map(|p| baseline.map_or(f64::NAN, |b| p - b)).collect();
    let fixations = fixations(gaze, options);
    let targets = task::targets(&recording.events, &recording.hand);
    let spans = task::spans(&targets);
    let mut leads = task::leads(&targets, &fixations, options.lead_lag);
    leads.sort_by(|a, b| a.known.total_cmp(&b.known));
    let labels = labels(&fixations, &targets, &spans, options);
    let n_areas = options.areas.len() + if options.target_areas { 2 } else { 0 };
    let last = [times.last(), recording.hand.last().map(|h| &h.0), recording.events.last().map(|e| &e.0)]
        .into_iter()
        .flatten()
        .fold(first, |a, &b| a.max(b));
    let span = ((last - first) / options.step).floor();
    if span >= MAX_STEPS as f64 {
        return Err(ExtractError::TooLong { first, last, step: options.step });
    }
    let n_steps = span as usize + 1;
    let mut steps = Vec::with_capacity(n_steps);
    for k in 0..n_steps {
        let (start, end) = (first + k as f64 * options.step, first + (k + 1) as f64 * options.step);
        let (a, b) = (times.partition_point(|&t| t < start), times.partition_point(|&t| t < end));
        let from = fixations.partition_point(|f| f.offset < end - options.window);
        let to = fixations.partition_point(|f| f.offset < end);
        let sequence: Vec<usize> = labels[from..to.max(from)].iter().filter_map(|&l| l).collect();
        let with_size = corrected[a..b].iter().filter(|p| !p.is_nan());
        let sized = with_size.clone().count();
        let pupil_diameter = (b > a && sized as f64 >= options.min_valid_share * (b - a) as f64 && sized > 0)
            .then(|| with_size.sum::<f64>() / sized as f64);
        let known: Vec<f64> = leads[leads.partition_point(|l| l.known < start)..]
            .iter()
            .take_while(|l| l.known < end)
            .map(|l| l.lead)
            .collect();
        steps.push(Features {
            start,
            end,
            pupil_diameter,
            gaze_entropy: transition_entropy(&sequence, n_areas, options.self_transitions),
            gaze_hand_lead: (!known.is_empty()).then(|| known.iter().sum::<f64>() / known.len() as f64),
            look_ahead_ratio: task::look_ahead(&targets, &spans, &fixations[from..to.max(from)]),
            task_success: outcome(&recording.events, start, end),
            setting: recording.events[..recording.events.partition_point(|e| e.0 < end)].iter().rev().find_map(|e| {
                match e.1 {
                    TaskEvent::Setting { setting } => Some(setting),
                    _ => None,
                }
            }),
            quality: quality(gaze, a, b, start, end, &blinks),
        });
    }
    Ok(Extracted { fixations, blinks, pupil: corrected, baseline, steps })
}

/// Each fixation's area of interest at its onset: the current target, the next, then the static
/// areas in order (see the module).
fn labels(
    fixations: &[Fixation],
    targets: &[task::Target],
    spans: &[(f64, f64, Vec<usize>)],
    options: &FeatureOptions,
) -> Vec<Option<usize>> {
    let offset = if options.target_areas { 2 } else { 0 };
    fixations
        .iter()
        .map(|f| {
            if options.target_areas {
                let (current, next) = task::current_and_next(spans, f.onset);
                for (k, g) in [current, next].into_iter().enumerate() {
                    if g.is_some_and(|g| targets[g].area.contains(f.x, f.y)) {
                        return Some(k);
                    }
                }
            }
            area_of(&options.areas, f.x, f.y).map(|a| a + offset)
        })
        .collect()
}

/// The last outcome event in `[start, end)`.
fn outcome(events: &[(f64, TaskEvent)], start: f64, end: f64) -> Option<bool> {
    events.iter().filter(|(t, _)| start <= *t && *t < end).fold(None, |last, (_, e)| match e {
        TaskEvent::Success => Some(true),
        TaskEvent::Error => Some(false),
        _ => last,
    })
}

/// The quality of the samples `a..b` of the step `[start, end)`.
fn quality(gaze: &[GazeSample], a: usize, b: usize, start: f64, end: f64, blinks: &[Event]) -> Quality {
    let samples = b - a;
    let valid = gaze[a..b].iter().filter(|g| g.valid()).count();
    // The longest stretch without valid gaze: from the last valid sample before (or the step's
    // start) through each valid sample to the step's end.
    let mut longest = 0.0f64;
    let mut since = gaze[..a].iter().rev().find(|g| g.valid()).map_or(start, |g| g.t.max(start));
    for g in gaze[a..b].iter().filter(|g| g.valid()) {
        longest = longest.max(g.t - since);
        since = g.t;
    }
    longest = longest.max(end - since);
    Quality {
        samples,
        valid_share: if samples == 0 { 0.0 } else { valid as f64 / samples as f64 },
        effective_rate: samples as f64 / (end - start),
        blinks: blinks.iter().filter(|e| start <= e.onset && e.onset < end).count(),
        longest_gap: longest,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> FeatureOptions {
        let text =
            "display = { width_px = 1920, height_px = 1080, width_cm = 53.0, height_cm = 30.0, distance_cm = 65.0 }";
        toml::from_str(text).unwrap()
    }

    fn gaze(from: f64, to: f64, rate: f64) -> Vec<GazeSample> {
        let n = ((to - from) * rate) as usize;
        (0..n).map(|i| GazeSample { t: from + i as f64 / rate, x: 0.5, y: 0.5, pupil: 3.0 }).collect()
    }

    /// Minutes without samples are steps without data: no signal, their quality says so.
    #[test]
    fn a_gap_of_minutes_is_steps_without_data() {
        let mut g = gaze(0.0, 10.0, 100.0);
        g.extend(gaze(400.0, 410.0, 100.0));
        let out = extract(&Recording { gaze: g, ..Recording::default() }, &options()).unwrap();
        assert_eq!(out.steps.len(), 410);
        for s in &out.steps[10..400] {
            assert_eq!((s.quality.samples, s.quality.valid_share, s.pupil_diameter), (0, 0.0, None), "{}", s.start);
            assert!(s.quality.longest_gap >= 1.0 - 1e-9);
        }
        assert!(out.steps[405].pupil_diameter.is_some() && out.steps[405].quality.samples == 100);
    }

    /// A clock that jumps a month ahead is refused, not a million empty rows.
    #[test]
    fn a_clock_jump_is_refused() {
        let mut g = gaze(0.0, 2.0, 100.0);
        g.push(GazeSample { t: 3.0e6, x: 0.5, y: 0.5, pupil: 3.0 });
        let e = extract(&Recording { gaze: g, ..Recording::default() }, &options()).unwrap_err().to_string();
        assert!(e.contains("from t = 0 to t = 3000000: more than 1000000 steps of 1 s"), "{e}");
    }
}
