//! The pupil trace, cleaned and baseline-corrected as Mathot et al. (2018), "Safe and sensible
//! preprocessing and baseline correction of pupil-size data", Behavior Research Methods 50,
//! recommend: samples during blinks (padded on each side, where the eyelid still covers the pupil)
//! and invalid samples removed, short gaps linearly interpolated, and a subtractive baseline
//! correction (the corrected size is the size minus the baseline's; a divisive one distorts the
//! signal when the baseline is small), the baseline the median of the cleaned size over a
//! configurable period (the median, as their `datamatrix.series.baseline` takes by default).

use super::Event;

/// Both eyes' sizes as one: their mean when both are valid, else the valid one's, else NaN. A
/// size is valid when finite and above 0 (trackers write 0 or NaN for a lost pupil).
pub fn both_eyes(left: f64, right: f64) -> f64 {
    let valid = |p: f64| p.is_finite() && p > 0.0;
    match (valid(left), valid(right)) {
        (true, true) => (left + right) / 2.0,
        (true, false) => left,
        (false, true) => right,
        (false, false) => f64::NAN,
    }
}

/// The cleaned trace: a sample invalid (not finite or not above 0) or within `padding` seconds of
/// a blink is NaN, then each run of NaN whose bounding valid samples are at most `max_gap` seconds
/// apart is filled linearly between them (runs at the ends, or longer, stay NaN).
pub fn clean(times: &[f64], sizes: &[f64], blinks: &[Event], padding: f64, max_gap: f64) -> Vec<f64> {
    let mut cleaner = Cleaner::new(padding, max_gap);
    let mut out = Vec::with_capacity(sizes.len());
    times.iter().zip(sizes).for_each(|(&t, &p)| cleaner.push(t, p));
    blinks.iter().for_each(|&b| cleaner.blink(b));
    cleaner.advance(f64::INFINITY, f64::INFINITY, true, &mut out);
    out
}

/// [`clean`] as the samples come: the samples not yet cleaned for good (from `base`), the first
/// whose blink mask is not settled (`masked`), the run of NaN under way after its valid sample
/// before (`anchor`), and the blinks that may still mask a sample.
#[derive(Debug, Clone)]
pub(super) struct Cleaner {
    padding: f64,
    max_gap: f64,
    base: usize,
    samples: std::collections::VecDeque<(f64, f64)>,
    masked: usize,
    anchor: Option<(f64, f64)>,
    blinks: std::collections::VecDeque<Event>,
}

impl Cleaner {
    pub(super) fn new(padding: f64, max_gap: f64) -> Self {
        Self {
            padding,
            max_gap,
            base: 0,
            samples: Default::default(),
            masked: 0,
            anchor: None,
            blinks: Default::default(),
        }
    }

    /// The next sample's time and size.
    pub(super) fn push(&mut self, t: f64, size: f64) {
        self.samples.push_back((t, if size.is_finite() && size > 0.0 { size } else { f64::NAN }));
    }

    /// A blink found (in onset order).
    pub(super) fn blink(&mut self, blink: Event) {
        self.blinks.push_back(blink);
    }

    /// The samples cleaned so far (the next to clean has this index).
    pub(super) fn done(&self) -> usize {
        self.base
    }

    /// Cleans what is settled: a sample's mask once every blink still to come begins at
    /// `blinks_from` or later, more than `padding` after it; a run of NaN once its next valid
    /// sample is there, or nothing before `now` (the time no sample to come precedes) is, and it
    /// is too late to fill it; with `last`, everything. The cleaned sizes go to `out` in order.
    pub(super) fn advance(&mut self, blinks_from: f64, now: f64, last: bool, out: &mut Vec<f64>) {
        let n = self.base + self.samples.len();
        while self.masked < n {
            let (t, size) = self.samples[self.masked - self.base];
            if !last && t >= blinks_from - self.padding {
                break;
            }
            while self.blinks.front().is_some_and(|b| b.offset + self.padding < t) {
                self.blinks.pop_front();
            }
            let covered =
                self.blinks.iter().take_while(|b| b.onset - self.padding <= t).any(|b| t <= b.offset + self.padding);
            self.samples[self.masked - self.base].1 = if covered { f64::NAN } else { size };
            self.masked += 1;
        }
        // Fill or leave the runs of NaN among the masked samples.
        while self.base < self.masked {
            let run = (self.base..self.masked).take_while(|&k| self.samples[k - self.base].1.is_nan()).count();
            let end = self.base + run;
            let Some((ta, pa)) = self.anchor else {
                self.emit(run, |_, _| f64::NAN, out);
                if end < self.masked {
                    self.anchor = Some(self.samples[0]);
                    self.emit(1, |_, p| p, out);
                }
                continue;
            };
            if end < self.masked {
                let (tb, pb) = self.samples[run];
                let span = tb - ta;
                let fill = span <= self.max_gap && span > 0.0;
                self.emit(run, |t, _| if fill { pa + (t - ta) / span * (pb - pa) } else { f64::NAN }, out);
                self.anchor = Some((tb, pb));
                self.emit(1, |_, p| p, out);
                continue;
            }
            // The run reaches the masked samples' end: its next valid sample is still to come,
            // no earlier than the next sample or `now`.
            let next = self.samples.get(run).map_or(now, |s| s.0);
            if last || next - ta > self.max_gap {
                self.anchor = None;
                self.emit(run, |_, _| f64::NAN, out);
            }
            break;
        }
    }

    /// Hands out the next `k` samples, cleaned by `value(t, size)`.
    fn emit(&mut self, k: usize, value: impl Fn(f64, f64) -> f64, out: &mut Vec<f64>) {
        for _ in 0..k {
            let (t, p) = self.samples.pop_front().expect("k samples are there");
            out.push(value(t, p));
            self.base += 1;
        }
    }
}

/// The baseline: the median of the cleaned sizes at times in `[from, to)`, `None` when none is
/// valid there.
pub fn baseline(times: &[f64], cleaned: &[f64], from: f64, to: f64) -> Option<f64> {
    let mut values: Vec<f64> =
        times.iter().zip(cleaned).filter(|(&t, p)| from <= t && t < to && !p.is_nan()).map(|(_, &p)| p).collect();
    median(&mut values)
}

/// The median of `values` (sorted in place), `None` of none.
pub(super) fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 { values[n / 2] } else { (values[n / 2 - 1] + values[n / 2]) / 2.0 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn times(n: usize, rate: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 / rate).collect()
    }

    #[test]
    fn gaps_filled_when_short_blinks_padded() {
        let t = times(10, 10.0);
        let sizes = [3.0, 3.2, 0.0, f64::NAN, 3.8, 4.0, 4.0, 0.0, 0.0, 0.0];
        let c = clean(&t, &sizes, &[], 0.0, 0.35);
        // 3.2 at 0.1 to 3.8 at 0.4: 3.4 and 3.6 between; the trailing run stays NaN.
        assert!((c[2] - 3.4).abs() < 1e-12 && (c[3] - 3.6).abs() < 1e-12, "{c:?}");
        assert!(c[7..].iter().all(|p| p.is_nan()));
        let short = clean(&t, &sizes, &[], 0.0, 0.2);
        assert!(short[2].is_nan() && short[3].is_nan());
        // A blink over samples 5-6, padded by 0.1 s: samples 4-7 removed; the valid samples
        // around them (0.3 s and 0.8 s) are 0.5 s apart, filled only when that is short enough.
        let blink = Event { first: 5, last: 6, onset: 0.5, offset: 0.6 };
        let b = clean(&t, &[4.0; 10], &[blink], 0.1, 0.5);
        assert_eq!(b.iter().filter(|p| p.is_nan()).count(), 0, "{b:?}");
        let b = clean(&t, &[4.0; 10], &[blink], 0.1, 0.2);
        assert!(b[4..=7].iter().all(|p| p.is_nan()) && !b[3].is_nan() && !b[8].is_nan(), "{b:?}");
    }

    #[test]
    fn the_baseline_is_a_median() {
        let t = times(6, 1.0);
        let c = [1.0, 5.0, 2.0, f64::NAN, 9.0, 9.0];
        assert_eq!(baseline(&t, &c, 0.0, 3.0), Some(2.0));
        assert_eq!(baseline(&t, &c, 0.0, 4.0), Some(2.0));
        assert_eq!(baseline(&t, &c, 0.0, 5.0), Some(3.5));
        assert_eq!(baseline(&t, &c, 3.0, 4.0), None);
        assert_eq!(both_eyes(3.0, 5.0), 4.0);
        assert_eq!(both_eyes(0.0, 5.0), 5.0);
        assert!(both_eyes(f64::NAN, -1.0).is_nan());
    }

    proptest! {
        #[test]
        fn a_constant_pupil_corrects_to_zero(size in 1.0f64..9.0, n in 20usize..200, holes in proptest::collection::vec(0usize..200, 0..10)) {
            let t = times(n, 250.0);
            let mut sizes = vec![size; n];
            for h in holes { if h < n { sizes[h] = 0.0; } }
            let c = clean(&t, &sizes, &[], 0.0, 0.1);
            if let Some(b) = baseline(&t, &c, 0.0, t[n - 1] + 1.0) {
                for p in c.iter().filter(|p| !p.is_nan()) {
                    prop_assert!((p - b).abs() < 1e-12);
                }
            }
        }
    }
}
