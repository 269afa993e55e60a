//! Blinks from the pupil signal: the velocity-based method of Hershman et al. (2018), "A novel
//! blink detection method based on pupillometry noise", Behavior Research Methods 50, as PupilPre
//! adapts it and pymovements implements it (`pymovements.events.detection.blink`).

use super::Event;

/// How blinks are found: see [`blinks`]. The defaults are pymovements' (and `uee.signals.blinks`').
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BlinkOptions {
    /// The absolute sample-to-sample change that flags a sample; `None`: five times the 95th
    /// percentile (numpy's linear interpolation) of the valid changes.
    pub delta: Option<f64>,
    /// A blink's last sample's time minus its first's: at least this (0: no bound) ...
    pub min_duration: f64,
    /// ... and at most this (`None`: no bound). Typical blinks last 50 to 500 ms (Nystrom et al. 2024).
    pub max_duration: Option<f64>,
    /// Runs of at most this many unflagged samples between flagged ones are absorbed (0: none) ...
    pub min_gap: usize,
    /// ... when at least this many of the samples just before and just after them are flagged.
    pub around_gap: (usize, usize),
}

impl Default for BlinkOptions {
    fn default() -> Self {
        Self { delta: None, min_duration: 0.05, max_duration: Some(0.5), min_gap: 5, around_gap: (2, 2) }
    }
}

/// numpy's `percentile(values, q)` with its default (linear) interpolation, of values without NaN.
fn percentile(values: &[f64], q: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let at = (n - 1) as f64 * (q / 100.0);
    if at >= (n - 1) as f64 {
        return sorted[n - 1];
    }
    let below = at.floor();
    let gamma = at - below;
    let (a, b) = (sorted[below as usize], sorted[below as usize + 1]);
    let diff = b - a;
    if gamma >= 0.5 {
        b - diff * (1.0 - gamma)
    } else {
        a + diff * gamma
    }
}

/// Blinks: a sample is a candidate when its pupil is NaN or 0 (pupil loss), or when it differs
/// from the sample before by more than `delta`; short unflagged runs between candidates are
/// absorbed (`min_gap`, `around_gap`); runs of candidates within the duration bounds are blinks.
pub fn blinks(times: &[f64], pupil: &[f64], options: &BlinkOptions) -> Vec<Event> {
    let n = pupil.len();
    let mut flagged: Vec<bool> = pupil.iter().map(|&p| p.is_nan() || p == 0.0).collect();
    // |p[i] - p[i-1]|, NaN for the first sample.
    let changes: Vec<f64> = (0..n).map(|i| if i == 0 { f64::NAN } else { (pupil[i] - pupil[i - 1]).abs() }).collect();
    let valid: Vec<f64> = changes.iter().copied().filter(|c| !c.is_nan()).collect();
    if !valid.is_empty() {
        let delta = options.delta.unwrap_or_else(|| 5.0 * percentile(&valid, 95.0));
        for (f, c) in flagged.iter_mut().zip(&changes) {
            *f |= *c > delta;
        }
    }
    if options.min_gap > 0 {
        absorb_gaps(&mut flagged, options.min_gap, options.around_gap);
    }
    let mut out = Vec::new();
    let mut i = 0;
    while i < n {
        if !flagged[i] {
            i += 1;
            continue;
        }
        let first = i;
        while i + 1 < n && flagged[i + 1] {
            i += 1;
        }
        let duration = times[i] - times[first];
        let long_enough = options.min_duration == 0.0 || options.min_duration <= duration;
        let short_enough = options.max_duration.is_none_or(|m| m == 0.0 || duration <= m);
        if long_enough && short_enough {
            out.push(Event { first, last: i, onset: times[first], offset: times[i] });
        }
        i += 1;
    }
    out
}

/// Flags each run of at most `min_gap` unflagged samples (the runs as the flags stood before)
/// with at least `around.0` flagged among the samples just before it and `around.1` just after
/// (counted as the flags stand, earlier runs absorbed), in order.
fn absorb_gaps(flagged: &mut [bool], min_gap: usize, around: (usize, usize)) {
    let n = flagged.len();
    let before = flagged.to_vec();
    let mut runs = Vec::new();
    let mut i = 0;
    while i < n {
        if before[i] {
            i += 1;
            continue;
        }
        let start = i;
        while i + 1 < n && !before[i + 1] {
            i += 1;
        }
        runs.push((start, i));
        i += 1;
    }
    for (start, end) in runs {
        if end + 1 - start > min_gap {
            continue;
        }
        // Counted on the flags as they are now: a run absorbed before this one counts.
        let left = flagged[start.saturating_sub(around.0)..start].iter().filter(|&&f| f).count();
        let right = flagged[end + 1..(end + 1 + around.1).min(n)].iter().filter(|&&f| f).count();
        if left >= around.0 && right >= around.1 {
            flagged[start..=end].iter_mut().for_each(|f| *f = true);
        }
    }
}
