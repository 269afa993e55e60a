//! Gaze velocity from positions sampled at a constant rate.

use serde::{Deserialize, Serialize};

/// How velocity is taken from positions (degrees) sampled at `rate` Hz, as pymovements'
/// `pos2vel` names and computes them. The rate is the tracker's nominal one: jittered time stamps
/// do not enter the velocity (they do enter the durations of events).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityMethod {
    /// `v[i] = (p[i] - p[i-1]) * rate`; `v[0] = 0`.
    Preceding,
    /// `v[i] = (p[i+1] - p[i-1]) * rate / 2`; the first and last are 0.
    Neighbors,
    /// The five-sample moving difference of Engbert and Kliegl (2003):
    /// `v[i] = (p[i+2] + p[i+1] - p[i-1] - p[i-2]) * rate / 6`; at the second and the
    /// second-to-last sample `(p[i+1] - p[i-1]) * rate / 2`; at the ends `(p[1] - p[0]) * rate / 2`
    /// and `(p[N-1] - p[N-2]) * rate / 2`.
    Smooth,
}

impl VelocityMethod {
    /// The fewest samples the method takes.
    pub fn min_samples(self) -> usize {
        match self {
            Self::Preceding => 2,
            Self::Neighbors => 3,
            Self::Smooth => 6,
        }
    }
}

/// The velocity (degrees per second) of each sample of `positions` (degrees), or `None` when
/// there are fewer samples than the method takes. A NaN position (an invalid sample) gives NaN
/// velocities wherever it enters.
pub fn velocities(positions: &[(f64, f64)], rate: f64, method: VelocityMethod) -> Option<Vec<(f64, f64)>> {
    if positions.len() < method.min_samples() {
        return None;
    }
    let xs: Vec<f64> = positions.iter().map(|p| p.0).collect();
    let ys: Vec<f64> = positions.iter().map(|p| p.1).collect();
    Some(axis(&xs, rate, method).into_iter().zip(axis(&ys, rate, method)).collect())
}

/// One axis' velocities (at least `method.min_samples()` positions).
fn axis(p: &[f64], rate: f64, method: VelocityMethod) -> Vec<f64> {
    (0..p.len()).map(|i| at(|k| p[k], i, p.len(), rate, method)).collect()
}

/// The velocity of sample `i` of `n` (at least `method.min_samples()`) on one axis, `p(k)` the
/// position of sample `k`: the samples it reads are `i - 2..=i + 2` at most, the end formulas
/// only at the ends.
fn at(p: impl Fn(usize) -> f64, i: usize, n: usize, rate: f64, method: VelocityMethod) -> f64 {
    match method {
        VelocityMethod::Preceding if i == 0 => 0.0,
        VelocityMethod::Preceding => (p(i) - p(i - 1)) * rate,
        VelocityMethod::Neighbors if i == 0 || i == n - 1 => 0.0,
        VelocityMethod::Neighbors => (p(i + 1) - p(i - 1)) * rate / 2.0,
        VelocityMethod::Smooth if i == 0 => (p(1) - p(0)) * rate / 2.0,
        VelocityMethod::Smooth if i == n - 1 => (p(n - 1) - p(n - 2)) * rate / 2.0,
        VelocityMethod::Smooth if i == 1 || i == n - 2 => (p(i + 1) - p(i - 1)) * rate / 2.0,
        VelocityMethod::Smooth => (p(i + 2) + p(i + 1) - p(i - 1) - p(i - 2)) * rate / 6.0,
    }
}

/// [`velocities`] as the positions come: one stretch of samples, each velocity given as soon as
/// the samples it reads are there and the stretch has the method's fewest samples (an end
/// formula waits for the stretch's end).
#[derive(Debug, Clone)]
pub(super) struct VelocityStream {
    rate: f64,
    method: VelocityMethod,
    /// The last eight positions, sample `k` at `k % 8` (a velocity reads back at most six).
    ring: [(f64, f64); 8],
    n: usize,
    given: usize,
}

impl VelocityStream {
    pub(super) fn new(rate: f64, method: VelocityMethod) -> Self {
        Self { rate, method, ring: [(f64::NAN, f64::NAN); 8], n: 0, given: 0 }
    }

    /// The velocities given so far (the next is of this sample of the stretch).
    pub(super) fn given(&self) -> usize {
        self.given
    }

    fn lookahead(&self) -> usize {
        match self.method {
            VelocityMethod::Preceding => 0,
            VelocityMethod::Neighbors => 1,
            VelocityMethod::Smooth => 2,
        }
    }

    fn velocity(&self, i: usize, n: usize) -> (f64, f64) {
        let p = |k: usize| self.ring[k % 8];
        (at(|k| p(k).0, i, n, self.rate, self.method), at(|k| p(k).1, i, n, self.rate, self.method))
    }

    /// Takes the next position; `out` gets each velocity now known, by sample index within the
    /// stretch.
    pub(super) fn push(&mut self, position: (f64, f64), out: &mut Vec<(usize, (f64, f64))>) {
        self.ring[self.n % 8] = position;
        self.n += 1;
        if self.n < self.method.min_samples() {
            return;
        }
        // Not an end formula of the stretch's last samples: `i + lookahead < n`, with a stretch
        // at least this long.
        while self.given + self.lookahead() < self.n {
            out.push((self.given, self.velocity(self.given, usize::MAX)));
            self.given += 1;
        }
    }

    /// Ends the stretch: the velocities still owed (none when it was too short).
    pub(super) fn close(&mut self, out: &mut Vec<(usize, (f64, f64))>) {
        if self.n >= self.method.min_samples() {
            while self.given < self.n {
                out.push((self.given, self.velocity(self.given, self.n)));
                self.given += 1;
            }
        }
    }
}
