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
    let mut out: Vec<f64> = sizes.iter().map(|&p| if p.is_finite() && p > 0.0 { p } else { f64::NAN }).collect();
    for blink in blinks {
        let (from, to) = (blink.onset - padding, blink.offset + padding);
        let first = times.partition_point(|&t| t < from);
        for (value, _) in out[first..].iter_mut().zip(&times[first..]).take_while(|(_, &t)| t <= to) {
            *value = f64::NAN;
        }
    }
    let mut i = 0;
    while i < out.len() {
        if !out[i].is_nan() {
            i += 1;
            continue;
        }
        let start = i;
        while i < out.len() && out[i].is_nan() {
            i += 1;
        }
        if start == 0 || i == out.len() {
            continue;
        }
        let (a, b) = (start - 1, i);
        let span = times[b] - times[a];
        if span <= max_gap && span > 0.0 {
            for k in start..b {
                let w = (times[k] - times[a]) / span;
                out[k] = out[a] + w * (out[b] - out[a]);
            }
        }
    }
    out
}

/// The baseline: the median of the cleaned sizes at times in `[from, to)`, `None` when none is
/// valid there.
pub fn baseline(times: &[f64], cleaned: &[f64], from: f64, to: f64) -> Option<f64> {
    let mut values: Vec<f64> =
        times.iter().zip(cleaned).filter(|(&t, p)| from <= t && t < to && !p.is_nan()).map(|(_, &p)| p).collect();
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
