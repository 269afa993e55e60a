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

use super::entropy::{Area, SelfTransitions};
use super::recording::Input;
use super::task::Fixation;
use super::{BlinkOptions, Display, Event, VelocityMethod};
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
    /// The longest interval (s) between gaze samples of one stretch of recording: velocities,
    /// fixations and blinks do not run across a longer one.
    #[serde(default = "defaults::gaze_timeout")]
    pub gaze_timeout: f64,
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
    pub fn gaze_timeout() -> f64 {
        1.0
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
    #[error("t = {t} comes after t = {last}: a stream's samples must be in time order")]
    Backwards { t: f64, last: f64 },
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
        if !(self.gaze_timeout.is_finite() && self.gaze_timeout > 0.0 && self.gaze_timeout <= 60.0) {
            return bad("signals.gaze_timeout", "must be a number of seconds above 0, at most 60");
        }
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
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Quality {
    pub samples: usize,
    pub valid_share: f64,
    pub effective_rate: f64,
    pub blinks: usize,
    pub longest_gap: f64,
}

/// One step's signals (`None`: missing) and quality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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

    /// The step's bins through `calibration`, a missing signal missing (and without a
    /// calibration every signal but the task's).
    pub fn reading(&self, calibration: Option<&Calibration>) -> Reading {
        let mut out: Reading = [None; 5];
        for m in Modality::ALL {
            out[m.index()] = match m {
                Modality::Task => self.task_success.map(|ok| usize::from(!ok)),
                _ => self.signal(m).zip(calibration.and_then(|c| c.of(m))).map(|(v, c)| c.bin(v).1),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signals::{extract, GazeSample, Recording};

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
