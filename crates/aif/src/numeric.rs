//! The two numerical conventions pymdp's results depend on.

/// pymdp's `EPS_VAL`: `spm_log_single(x) = ln(x + 1e-16)`.
pub const SPM_EPS: f64 = 1e-16;

/// The threshold and offset of `spm_MDP_G`: states with `q(x) <= exp(-16)` are left out of the
/// information gain, and the outcome entropy of `A` uses `ln(A + exp(-16))`.
pub const LOG_EPS: f64 = 1.125_351_747_192_591_1e-7;

/// `ln(x + 1e-16)`.
#[inline]
pub fn ln_plus(x: f64) -> f64 {
    (x + SPM_EPS).ln()
}

/// The index of the first largest value (numpy's `argmax`: the lowest index on ties; 0 for an
/// empty slice).
pub fn first_max(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate() {
        if v > values[best] {
            best = i;
        }
    }
    best
}

/// `exp(x - max x) / sum exp(x - max x)`, in place.
pub fn softmax(x: &mut [f64]) {
    let max = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut total = 0.0;
    for v in x.iter_mut() {
        *v = (*v - max).exp();
        total += *v;
    }
    for v in x.iter_mut() {
        *v /= total;
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn log_eps_is_exp_minus_16() {
        assert_eq!(super::LOG_EPS, (-16.0f64).exp());
    }
}
