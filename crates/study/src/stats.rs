//! Summary statistics and paired comparisons (SPEC section 5).

/// Mean of a sample (NaN when empty).
pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample standard deviation with n - 1 in the denominator (NaN below two values).
pub fn sd(x: &[f64]) -> f64 {
    let m = mean(x);
    let ss: f64 = x.iter().map(|v| (v - m) * (v - m)).sum();
    (ss / (x.len() as f64 - 1.0)).sqrt()
}

/// Mean and SD of a sample.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Summary {
    pub mean: f64,
    pub sd: f64,
}

impl Summary {
    pub fn of(x: &[f64]) -> Self {
        Self { mean: mean(x), sd: sd(x) }
    }
}

/// A trailing moving average over `window` values (fewer at the start).
pub fn moving_average(x: &[f64], window: usize) -> Vec<f64> {
    (0..x.len()).map(|t| mean(&x[(t + 1).saturating_sub(window.max(1))..=t])).collect()
}

/// The mean with its normal-approximation 95 % interval, `mean +- 1.96 SD / sqrt(n)` (no width
/// for fewer than two values): (mean, low, high).
pub fn mean_ci95(x: &[f64]) -> (f64, f64, f64) {
    let m = mean(x);
    let h = if x.len() > 1 { half_width(sd(x), x.len()) } else { 0.0 };
    (m, m - h, m + h)
}

/// `1.96 SD / sqrt(n)`, the half-width of a normal-approximation 95 % interval.
pub fn half_width(sd: f64, n: usize) -> f64 {
    1.96 * sd / (n as f64).sqrt()
}

/// A paired comparison of x and y: `d = x - y`, its mean, a normal-approximation 95% CI and the
/// standardized difference `dz = mean / SD` (None when SD = 0).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Paired {
    pub diff: f64,
    pub ci95: [f64; 2],
    pub dz: Option<f64>,
    /// How many pairs differ at all.
    #[serde(skip)]
    pub n_differing: usize,
}

impl Paired {
    pub fn of(x: &[f64], y: &[f64]) -> Self {
        assert_eq!(x.len(), y.len(), "paired samples of different sizes");
        let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
        let m = mean(&d);
        let s = sd(&d);
        let half = half_width(s, d.len());
        Self {
            diff: m,
            ci95: [m - half, m + half],
            dz: if s > 0.0 { Some(m / s) } else { None },
            n_differing: d.iter().filter(|v| **v != 0.0).count(),
        }
    }
}

/// The median (the mean of the two middle values for an even count; NaN when empty).
pub fn median(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let mut v = x.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paired_difference_by_hand() {
        let ma = moving_average(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 5);
        assert_eq!(ma, [1.0, 1.5, 2.0, 2.5, 3.0, 4.0]);
        assert_eq!(mean_ci95(&[2.0]), (2.0, 2.0, 2.0));
        let (m, lo, hi) = mean_ci95(&[1.0, 3.0]);
        assert!(
            (m - 2.0).abs() < 1e-15
                && (hi - m - 1.96 * 2f64.sqrt() / 2f64.sqrt()).abs() < 1e-12
                && (m - lo - (hi - m)).abs() < 1e-15
        );
        let p = Paired::of(&[3.0, 5.0, 7.0], &[1.0, 2.0, 3.0]);
        assert_eq!(p.diff, 3.0);
        assert_eq!(p.dz, Some(3.0));
        assert!((p.ci95[0] - (3.0 - 1.96 / 3f64.sqrt())).abs() < 1e-15);
        assert_eq!(Paired::of(&[1.0, 1.0], &[0.0, 0.0]).dz, None);
        assert_eq!(sd(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]), (32.0f64 / 7.0).sqrt());
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }
}
