//! Fixations by velocity threshold (I-VT) and by dispersion threshold (I-DT), after Salvucci and
//! Goldberg (2000), "Identifying fixations and saccades in eye-tracking protocols", ETRA, as
//! pymovements implements them; where the paper leaves a choice open (the window's last sample,
//! invalid samples), the choices are pymovements' and are said at each function.

/// A detected event: its first and last sample (indices) and their times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    pub first: usize,
    pub last: usize,
    pub onset: f64,
    pub offset: f64,
}

impl Event {
    fn of(first: usize, last: usize, times: &[f64]) -> Self {
        Self { first, last, onset: times[first], offset: times[last] }
    }

    /// The same event, its indices `by` samples later.
    pub(super) fn shifted(self, by: usize) -> Self {
        Self { first: self.first + by, last: self.last + by, ..self }
    }
}

fn is_nan(p: (f64, f64)) -> bool {
    p.0.is_nan() || p.1.is_nan()
}

/// Runs of consecutive indices among `indices` (sorted).
fn runs(indices: impl IntoIterator<Item = usize>) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    for i in indices {
        match out.last_mut() {
            Some((_, last)) if *last + 1 == i => *last = i,
            _ => out.push((i, i)),
        }
    }
    out
}

/// I-VT: a sample whose speed `sqrt(vx^2 + vy^2)` is below `threshold` (degrees per second) is
/// a fixation sample; consecutive ones form a fixation, kept when its last sample's time minus
/// its first's is at least `min_duration`. An invalid sample (a NaN velocity) ends a fixation,
/// or with `include_nan` is taken into it, though never as its first or last sample.
pub fn ivt(
    times: &[f64],
    velocities: &[(f64, f64)],
    threshold: f64,
    min_duration: f64,
    include_nan: bool,
) -> Vec<Event> {
    let mut run = IvtRun::new(threshold, min_duration, include_nan);
    let mut out: Vec<Event> = (0..velocities.len()).filter_map(|i| run.push(i, times[i], velocities[i])).collect();
    out.extend(run.close());
    out
}

/// [`ivt`] one sample at a time: the run of fixation samples under way, its first and last
/// samples with a velocity (index and time).
#[derive(Debug, Clone, Copy)]
pub(super) struct IvtRun {
    threshold: f64,
    min_duration: f64,
    include_nan: bool,
    open: bool,
    first: Option<(usize, f64)>,
    last: Option<(usize, f64)>,
}

impl IvtRun {
    pub(super) fn new(threshold: f64, min_duration: f64, include_nan: bool) -> Self {
        Self { threshold, min_duration, include_nan, open: false, first: None, last: None }
    }

    /// Takes sample `i` (at time `t`, velocity `v`); the fixation it ends, if any.
    pub(super) fn push(&mut self, i: usize, t: f64, v: (f64, f64)) -> Option<Event> {
        let nan = is_nan(v);
        if !((v.0 * v.0 + v.1 * v.1).sqrt() < self.threshold || (self.include_nan && nan)) {
            return self.close();
        }
        self.open = true;
        if !nan {
            self.first.get_or_insert((i, t));
            self.last = Some((i, t));
        }
        None
    }

    /// Ends the run under way (the samples ended); the fixation it makes, if any.
    pub(super) fn close(&mut self) -> Option<Event> {
        let (first, last) = (self.first.take(), self.last.take());
        self.open = false;
        let ((first, onset), (last, offset)) = first.zip(last)?;
        (offset - onset >= self.min_duration).then_some(Event { first, last, onset, offset })
    }

    /// The first sample and its time of the run under way.
    pub(super) fn began(&self) -> Option<f64> {
        self.first.filter(|_| self.open).map(|f| f.1)
    }

    pub(super) fn first(&self) -> Option<usize> {
        self.first.filter(|_| self.open).map(|f| f.0)
    }

    /// The time of the run's last fixation sample while one is under way: no fixation still to
    /// come ends before it.
    pub(super) fn under_way(&self) -> Option<f64> {
        if self.open {
            self.last.map(|l| l.1)
        } else {
            None
        }
    }
}

/// The dispersion of a window: `(max x - min x) + (max y - min y)`, each axis over its valid
/// values (NaN when an axis has none), as numpy's `nanmax` and `nanmin` take them.
fn dispersion(window: &[(f64, f64)]) -> f64 {
    let range = |values: &mut dyn Iterator<Item = f64>| {
        let (mut lo, mut hi, mut any) = (f64::INFINITY, f64::NEG_INFINITY, false);
        for v in values.filter(|v| !v.is_nan()) {
            (lo, hi, any) = (lo.min(v), hi.max(v), true);
        }
        if any {
            hi - lo
        } else {
            f64::NAN
        }
    };
    range(&mut window.iter().map(|p| p.0)) + range(&mut window.iter().map(|p| p.1))
}

/// I-DT over `positions` (degrees) sampled at a constant interval, a window of `min_samples`
/// samples (fewer than 2 are taken as 2) moving over them: a window whose dispersion is at most `threshold` grows
/// while it stays below, and then is a fixation up to and including the sample that ended the
/// growth (pymovements' choice), the next window starting after it; otherwise the window moves on
/// by one sample. A window with invalid samples (NaN) before its last is split at them (with
/// `include_nan`, only trimmed of them at its ends), each part kept if it has `min_samples`.
pub fn idt(
    times: &[f64],
    positions: &[(f64, f64)],
    threshold: f64,
    min_samples: usize,
    include_nan: bool,
) -> Vec<Event> {
    let mut scan = IdtScan::new(threshold, min_samples, include_nan);
    let mut out = Vec::new();
    scan.run(0, times, positions, true, &mut out);
    out
}

/// [`idt`] as the samples come: the window under way (`start..end`, absolute indices) and
/// whether it is growing.
#[derive(Debug, Clone, Copy)]
pub(super) struct IdtScan {
    threshold: f64,
    min_samples: usize,
    include_nan: bool,
    start: usize,
    end: usize,
    growing: bool,
    /// The body's samples before this are in the parts handed out early.
    emitted: usize,
}

impl IdtScan {
    pub(super) fn new(threshold: f64, min_samples: usize, include_nan: bool) -> Self {
        let min_samples = min_samples.max(2);
        Self { threshold, min_samples, include_nan, start: 0, end: min_samples, growing: false, emitted: 0 }
    }

    /// The scan of a stretch that begins at sample `first`.
    pub(super) fn from(mut self, first: usize) -> Self {
        (self.start, self.end, self.emitted) = (first, first + self.min_samples, first);
        self
    }

    /// The first sample of the window under way: no fixation still to come begins before it.
    pub(super) fn start(&self) -> usize {
        self.start
    }

    /// A sample no fixation still to come ends before: the window's start, or, while a window
    /// grows (without `include_nan`), its second-to-last sample: the parts an invalid sample
    /// ended are out already, and the last ends there or later.
    pub(super) fn ends_from(&self) -> usize {
        if self.growing && !self.include_nan && self.end >= self.start + 2 {
            self.end - 2
        } else {
            self.start
        }
    }

    /// Moves the window over the samples there are, `positions[k]` and `times[k]` being sample
    /// `base + k` (none before the window's start is read); with `last`, no more samples come.
    /// The fixations found go to `out`.
    pub(super) fn run(
        &mut self,
        base: usize,
        times: &[f64],
        positions: &[(f64, f64)],
        last: bool,
        out: &mut Vec<Event>,
    ) {
        let n = base + positions.len();
        let at = |a: usize, b: usize| &positions[a - base..b - base];
        while self.start < n {
            if !self.growing {
                self.end = (self.start + self.min_samples).max(self.end);
                if self.end > n {
                    if last {
                        self.end = n;
                    }
                    return;
                }
                // NaN compares false: a window of invalid samples only moves on.
                if dispersion(at(self.start, self.end)) <= self.threshold {
                    self.growing = true;
                    self.emitted = self.start;
                } else {
                    self.start += 1;
                    continue;
                }
            }
            while dispersion(at(self.start, self.end)) < self.threshold && self.end < n {
                self.end += 1;
            }
            if self.end == n && !last && dispersion(at(self.start, self.end)) < self.threshold {
                self.early_parts(base, times, positions, out);
                return;
            }
            self.emit(base, times, positions, out);
            self.start = self.end;
            self.growing = false;
        }
    }

    /// While a window grows: the parts of its body (without `include_nan`) that an invalid
    /// sample has ended, which the window's end cannot change.
    fn early_parts(&mut self, base: usize, times: &[f64], positions: &[(f64, f64)], out: &mut Vec<Event>) {
        if self.include_nan {
            return;
        }
        let mut run: Option<usize> = None;
        for k in self.emitted..self.end - 1 {
            if is_nan(positions[k - base]) {
                if let Some(a) = run.take() {
                    if k - a >= self.min_samples {
                        out.push(Event::of(a - base, k - 1 - base, times).shifted(base));
                    }
                }
                self.emitted = k + 1;
            } else if run.is_none() {
                run = Some(k);
            }
        }
    }

    /// The fixation of the window `start..end` just ended (see [`idt`]): its parts from
    /// `emitted` when it is split.
    fn emit(&self, base: usize, times: &[f64], positions: &[(f64, f64)], out: &mut Vec<Event>) {
        let event = |first: usize, last: usize| Event::of(first - base, last - base, times).shifted(base);
        let body = self.start..self.end - 1;
        if self.emitted > self.start || positions[body.start - base..body.end - base].iter().any(|p| is_nan(*p)) {
            let valid = (self.emitted..body.end).filter(|&i| !is_nan(positions[i - base]));
            let parts = match (self.include_nan, runs(valid.clone()).as_slice()) {
                (_, []) => Vec::new(),
                (true, all) => vec![(all[0].0, all[all.len() - 1].1)],
                (false, all) => all.to_vec(),
            };
            for (first, last) in parts {
                if last + 1 - first >= self.min_samples {
                    out.push(event(first, last));
                }
            }
        } else {
            out.push(event(self.start, self.end - 1));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ivt_keeps_slow_runs_long_enough_and_trims_invalid_ends() {
        let t: Vec<f64> = (0..12).map(|i| i as f64 * 0.01).collect();
        let slow = (1.0, 1.0);
        let fast = (30.0, 0.0);
        let nan = (f64::NAN, f64::NAN);
        let v = [slow, slow, slow, fast, nan, slow, slow, nan, slow, slow, slow, fast];
        // Without invalid samples taken in: runs 0-2, 5-6, 8-10; at least 0.02 s keeps 0-2 and 8-10.
        let found = ivt(&t, &v, 20.0, 0.02, false);
        assert_eq!(found.iter().map(|e| (e.first, e.last)).collect::<Vec<_>>(), [(0, 2), (8, 10)]);
        // Taken in: 4-10 is one run, trimmed of its leading NaN to 5-10.
        let found = ivt(&t, &v, 20.0, 0.02, true);
        assert_eq!(found.iter().map(|e| (e.first, e.last)).collect::<Vec<_>>(), [(0, 2), (5, 10)]);
        assert_eq!(found[1].onset, t[5]);
    }

    #[test]
    fn dispersion_is_the_sum_of_the_ranges_over_valid_values() {
        let w = [(0.0, 1.0), (2.0, f64::NAN), (1.0, 4.0)];
        assert_eq!(dispersion(&w), 2.0 + 3.0);
        assert!(dispersion(&[(f64::NAN, f64::NAN)]).is_nan());
    }

    #[test]
    fn idt_grows_a_window_and_takes_the_sample_that_ended_it() {
        let t: Vec<f64> = (0..8).map(|i| i as f64).collect();
        let p = [(0.0, 0.0), (0.1, 0.0), (0.0, 0.1), (0.1, 0.1), (5.0, 5.0), (5.1, 5.0), (9.0, 9.0), (9.0, 9.1)];
        // 0-3 stays within 0.5; adding sample 4 breaks it and the fixation ends at 4
        // (pymovements' choice); 5-6 is over the threshold; 6-7 is the last window.
        let found = idt(&t, &p, 0.5, 3, false);
        assert_eq!(found.iter().map(|e| (e.first, e.last)).collect::<Vec<_>>(), [(0, 4)]);
    }
}
