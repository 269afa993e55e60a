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

/// The reference's statistics as NumPy and SciPy compute them, to the bit where their arithmetic
/// allows: `summary.json` is written with these so that it diffs clean against the reference's.
pub mod numpy {
    /// `np.sum` of a contiguous float64 array: the reduction's identity 0 plus NumPy's pairwise
    /// sum (eight accumulators in blocks of at most 128 values, halves above that).
    pub fn sum(x: &[f64]) -> f64 {
        0.0 + pairwise(x)
    }

    fn pairwise(x: &[f64]) -> f64 {
        const BLOCK: usize = 128;
        let n = x.len();
        if n < 8 {
            x.iter().fold(-0.0, |acc, v| acc + v)
        } else if n <= BLOCK {
            let mut r = [0.0; 8];
            r.copy_from_slice(&x[..8]);
            let whole = n - n % 8;
            for chunk in x[8..whole].chunks_exact(8) {
                for (acc, v) in r.iter_mut().zip(chunk) {
                    *acc += v;
                }
            }
            let head = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
            x[whole..].iter().fold(head, |acc, v| acc + v)
        } else {
            let half = n / 2;
            let half = half - half % 8;
            pairwise(&x[..half]) + pairwise(&x[half..])
        }
    }

    /// `np.nanmean`: the mean of the values that are not NaN (NaN when there are none).
    pub fn nanmean(x: &[f64]) -> f64 {
        let (zeroed, count) = without_nan(x);
        sum(&zeroed) / count as f64
    }

    /// `np.nanstd(x, ddof = 1)`: the sample SD of the values that are not NaN (NaN below two).
    pub fn nanstd(x: &[f64]) -> f64 {
        let (mut zeroed, count) = without_nan(x);
        let mean = sum(&zeroed) / count as f64;
        for (v, original) in zeroed.iter_mut().zip(x) {
            if !original.is_nan() {
                *v = (*v - mean) * (*v - mean);
            }
        }
        (sum(&zeroed) / (count as f64 - 1.0)).sqrt()
    }

    /// The values with NaN replaced by 0, and how many were not NaN.
    fn without_nan(x: &[f64]) -> (Vec<f64>, usize) {
        let zeroed: Vec<f64> = x.iter().map(|v| if v.is_nan() { 0.0 } else { *v }).collect();
        (zeroed, x.iter().filter(|v| !v.is_nan()).count())
    }

    /// `scipy.stats.wilcoxon(x, y).pvalue` with SciPy's defaults (`zero_method = "wilcox"`, no
    /// continuity correction, two-sided, `method = "auto"`): zero differences dropped, average
    /// ranks for ties; the exact null distribution for at most 50 pairs without ties or zeros,
    /// else the normal approximation with the tie correction. None where SciPy's p is NaN (a NaN
    /// difference, every difference zero) and for at most 13 pairs with ties or zeros, where SciPy
    /// runs a permutation test.
    ///
    /// Ranks, statistic and z are exact; the normal tail is `libm`'s erfc, which agrees with
    /// SciPy's `special.erfc` to a few units in the 13th digit far in the tail (p < 1e-20).
    pub fn wilcoxon_p(x: &[f64], y: &[f64]) -> Option<f64> {
        let all: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
        if all.iter().any(|d| d.is_nan()) {
            return None;
        }
        let d: Vec<f64> = all.iter().copied().filter(|d| *d != 0.0).collect();
        let (ranks, ties) = ranks(&d);
        let r_plus: f64 = d.iter().zip(&ranks).filter(|(d, _)| **d > 0.0).map(|(_, r)| r).sum();
        let zeros = all.len() - d.len();
        if all.len() <= 50 && ties == 0.0 && zeros == 0 {
            return Some(exact_p(d.len(), r_plus));
        }
        if all.len() <= 13 {
            return Some(permutation_p(&ranks, r_plus));
        }
        if d.is_empty() {
            return None;
        }
        let n = d.len() as f64;
        let mean = n * (n + 1.0) * 0.25;
        let se = ((n * (n + 1.0) * (2.0 * n + 1.0) - ties / 2.0) / 24.0).sqrt();
        let z = (r_plus - mean) / se;
        Some(2.0 * normal_sf(z.abs()))
    }

    /// The ranks of |d| (average ranks for ties), and the tie term `sum(t^3 - t)` over groups of
    /// equal |d|.
    fn ranks(d: &[f64]) -> (Vec<f64>, f64) {
        let mut order: Vec<usize> = (0..d.len()).collect();
        order.sort_by(|&i, &j| d[i].abs().total_cmp(&d[j].abs()));
        let mut ranks = vec![0.0; d.len()];
        let mut ties = 0.0;
        let mut start = 0;
        while start < order.len() {
            let end = start + order[start..].iter().take_while(|&&i| d[i].abs() == d[order[start]].abs()).count();
            let count = (end - start) as f64;
            for &i in &order[start..end] {
                ranks[i] = (start + 1) as f64 + (count - 1.0) / 2.0;
            }
            ties += count * count * count - count;
            start = end;
        }
        (ranks, ties)
    }

    /// SciPy's exact permutation test of the signed-rank statistic over every sign flip of the
    /// nonzero differences (SciPy flips the zeros too, which doubles every count and the total
    /// alike); values within 100 machine epsilons of the observed count as equal.
    fn permutation_p(ranks: &[f64], observed: f64) -> f64 {
        let gamma = (100.0 * f64::EPSILON * observed).abs();
        let (mut below, mut above) = (0u64, 0u64);
        for signs in 0u64..1 << ranks.len() {
            let t: f64 = ranks.iter().enumerate().filter(|(i, _)| signs >> i & 1 == 1).map(|(_, r)| r).sum();
            below += u64::from(t <= observed + gamma);
            above += u64::from(t >= observed - gamma);
        }
        let total = (1u64 << ranks.len()) as f64;
        (2.0 * (below as f64 / total).min(above as f64 / total)).clamp(0.0, 1.0)
    }

    /// The two-sided p of the signed-rank statistic `r_plus` over `n` untied ranks, from its exact
    /// null distribution (SciPy's: the probabilities halved in, summed as NumPy sums them).
    fn exact_p(n: usize, r_plus: f64) -> f64 {
        let mut pmf = vec![1.0];
        for k in 1..=n {
            let mut next = vec![0.0; k * (k + 1) / 2 + 1];
            let m = pmf.len();
            let len = next.len();
            for (i, p) in pmf.iter().enumerate() {
                next[i] = p * 0.5;
            }
            for (i, p) in pmf.iter().enumerate() {
                next[len - m + i] += p * 0.5;
            }
            pmf = next;
        }
        let mean = (n * (n + 1)) as f64 / 4.0;
        let cdf_sum = |k: usize| sum(&pmf[..=k.min(pmf.len() - 1)]);
        let sf_sum = |k: usize| if k < pmf.len() { sum(&pmf[k..]) } else { 0.0 };
        let cdf = |k: usize| if k as f64 <= mean { cdf_sum(k) } else { 1.0 - sf_sum(k + 1) };
        let sf = |k: usize| if k as f64 <= mean { sf_sum(k) } else { 1.0 - cdf_sum(k - 1) };
        (2.0 * sf(r_plus.floor() as usize).min(cdf(r_plus.ceil() as usize))).clamp(0.0, 1.0)
    }

    /// The standard normal's upper tail, as SciPy's `ndtr(-x)`.
    fn normal_sf(x: f64) -> f64 {
        let t = -x * std::f64::consts::FRAC_1_SQRT_2;
        if t.abs() < 1.0 {
            0.5 + 0.5 * libm::erf(t)
        } else if t > 0.0 {
            1.0 - 0.5 * libm::erfc(t)
        } else {
            0.5 * libm::erfc(-t)
        }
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
