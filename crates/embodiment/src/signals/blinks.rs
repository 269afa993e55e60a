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

/// The default `delta` of a stretch of pupil sizes: five times the 95th percentile of its valid
/// sample-to-sample changes (`None` without any).
pub(super) fn default_delta(pupil: &[f64]) -> Option<f64> {
    let valid: Vec<f64> = pupil.windows(2).map(|w| (w[1] - w[0]).abs()).filter(|c| !c.is_nan()).collect();
    delta_of(&valid)
}

/// Five times the 95th percentile of `changes` (valid ones), `None` without any.
pub(super) fn delta_of(changes: &[f64]) -> Option<f64> {
    (!changes.is_empty()).then(|| 5.0 * percentile(changes, 95.0))
}

/// Whether a sample is a blink candidate: its pupil NaN or 0, or more than `delta` from the one
/// before (`previous`, NaN for a stretch's first).
pub(super) fn candidate(pupil: f64, previous: f64, delta: Option<f64>) -> bool {
    pupil.is_nan() || pupil == 0.0 || delta.is_some_and(|d| (pupil - previous).abs() > d)
}

/// Blinks: a sample is a candidate when its pupil is NaN or 0 (pupil loss), or when it differs
/// from the sample before by more than `delta`; short unflagged runs between candidates are
/// absorbed (`min_gap`, `around_gap`); runs of candidates within the duration bounds are blinks.
pub fn blinks(times: &[f64], pupil: &[f64], options: &BlinkOptions) -> Vec<Event> {
    let delta = options.delta.or_else(|| default_delta(pupil));
    let mut scan = BlinkScan::new(*options);
    let mut out = Vec::new();
    for (i, (&t, &p)) in times.iter().zip(pupil).enumerate() {
        scan.push(t, candidate(p, if i == 0 { f64::NAN } else { pupil[i - 1] }, delta));
    }
    scan.advance(true, &mut out);
    out
}

/// [`blinks`] as the samples come, over one stretch: each sample's candidate flag as given
/// (`flags`, from index `base` of the stretch), the flags after absorption decided up to
/// `decided`, and the blink under way.
#[derive(Debug, Clone)]
pub(super) struct BlinkScan {
    options: BlinkOptions,
    base: usize,
    times: std::collections::VecDeque<f64>,
    /// (as flagged, as it stands after absorption) per sample from `base`.
    flags: std::collections::VecDeque<(bool, bool)>,
    decided: usize,
    /// In a run of unflagged samples already longer than `min_gap`.
    long_run: bool,
    open: Option<(usize, usize)>,
}

impl BlinkScan {
    pub(super) fn new(options: BlinkOptions) -> Self {
        Self {
            options,
            base: 0,
            times: Default::default(),
            flags: Default::default(),
            decided: 0,
            long_run: false,
            open: None,
        }
    }

    /// The scan of a stretch that begins at sample `first`.
    pub(super) fn from(mut self, first: usize) -> Self {
        (self.base, self.decided) = (first, first);
        self
    }

    pub(super) fn push(&mut self, t: f64, flagged: bool) {
        self.times.push_back(t);
        self.flags.push_back((flagged, flagged));
    }

    /// The first sample of the stretch whose part in a blink is not settled (the blink under
    /// way's first, else the first undecided): no blink still to come begins before it.
    pub(super) fn unsettled(&self) -> Option<usize> {
        // A run of candidates already longer than a blink lasts is no blink, however it ends.
        let too_long = |(first, last): (usize, usize)| {
            let duration = self.times[last - self.base] - self.times[first - self.base];
            self.options.max_duration.is_some_and(|m| m != 0.0 && duration > m)
        };
        let undecided = (self.decided < self.base + self.flags.len()).then_some(self.decided);
        match self.open {
            Some(run) if !too_long(run) => Some(run.0),
            _ => undecided,
        }
    }

    /// Decides what the samples there are settle (all, with `last`: the stretch ended); the
    /// blinks ended go to `out`.
    pub(super) fn advance(&mut self, last: bool, out: &mut Vec<Event>) {
        let n = self.base + self.flags.len();
        let (min_gap, (before, after)) = (self.options.min_gap, self.options.around_gap);
        let orig = |s: &Self, k: usize| s.flags[k - s.base].0;
        while self.decided < n {
            let s = self.decided;
            if orig(self, s) {
                self.long_run = false;
                self.settle(s, true, out);
                continue;
            }
            if self.long_run {
                self.settle(s, false, out);
                continue;
            }
            let mut e = s;
            while e < n && !orig(self, e) {
                e += 1;
            }
            let absorbed = if e - s > min_gap {
                self.long_run = e == n;
                false
            } else if !last && (e == n || e + after > n) {
                break;
            } else {
                let right = (e..(e + after).min(n)).filter(|&k| orig(self, k)).count();
                let from = s.saturating_sub(before).max(self.base);
                let left = (from..s).filter(|&k| self.flags[k - self.base].1).count();
                left >= before && right >= after
            };
            for k in s..e {
                self.settle(k, absorbed, out);
            }
        }
        if last {
            self.close_blink(out);
        }
        // What a later decision reads: the blink under way and `before` samples back.
        let keep = self.open.map_or(self.decided, |o| o.0).min(self.decided.saturating_sub(before));
        while self.base < keep {
            self.flags.pop_front();
            self.times.pop_front();
            self.base += 1;
        }
    }

    /// Sample `k`'s flag after absorption is `flagged`; the next is `k + 1`.
    fn settle(&mut self, k: usize, flagged: bool, out: &mut Vec<Event>) {
        self.flags[k - self.base].1 = flagged;
        self.decided = k + 1;
        if flagged {
            let first = self.open.map_or(k, |o| o.0);
            self.open = Some((first, k));
        } else {
            self.close_blink(out);
        }
    }

    fn close_blink(&mut self, out: &mut Vec<Event>) {
        let Some((first, last)) = self.open.take() else { return };
        let (onset, offset) = (self.times[first - self.base], self.times[last - self.base]);
        let duration = offset - onset;
        let long_enough = self.options.min_duration == 0.0 || self.options.min_duration <= duration;
        let short_enough = self.options.max_duration.is_none_or(|m| m == 0.0 || duration <= m);
        if long_enough && short_enough {
            out.push(Event { first, last, onset, offset });
        }
    }
}
