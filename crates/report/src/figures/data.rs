//! Pure data preparation for the figures (means and intervals, trajectories, by-type splits),
//! unit-tested here.

use uee_embodiment::SessionRecord;
use uee_study::paper::mean_trajectory;
use uee_study::stats::mean_ci95;
use uee_study::ConditionResult;

use super::plots::*;
use super::style::*;

/// A mean with its 95% CI: (mean, low, high).
pub(super) type Ci = (f64, f64, f64);

/// One interval of a forest plot: its look, mean, low, high.
pub(super) type Interval = (Look, f64, f64, f64);

/// Mean and normal-approximation 95% CI.
pub(super) fn ci(x: &[f64]) -> Ci {
    mean_ci95(x)
}

/// Trailing 5-s moving average.
pub(super) fn moving_average(x: &[f64]) -> Vec<f64> {
    uee_study::stats::moving_average(x, 5)
}

pub(super) fn embodiment_trajectory(c: &ConditionResult) -> Vec<f64> {
    mean_trajectory(c, |r: &SessionRecord, t| f64::from(r.embodiment[t]))
}

pub(super) const TYPE_SHORT: [&str; 5] = ["vision-dom.", "mild vision", "balanced", "mild propr.", "propr.-dom."];

pub(super) fn e60(c: &ConditionResult) -> Vec<f64> {
    c.metric(|o| o.e_last60)
}

/// The mean belief in the true type over operators at each step, with its 95% interval.
pub(super) fn belief_band(uee: &ConditionResult) -> Band {
    let steps = uee.records.first().map_or(0, |r| r.belief_true.len());
    let cis: Vec<Ci> =
        (0..steps).map(|t| ci(&uee.records.iter().map(|r| r.belief_true[t]).collect::<Vec<_>>())).collect();
    Band {
        mean: cis.iter().map(|c| c.0).collect(),
        lo: cis.iter().map(|c| c.1).collect(),
        hi: cis.iter().map(|c| c.2).collect(),
    }
}

/// Each type's values (the operators of that type, by their initial type) and 95% interval.
pub(super) fn cis_by_type(values: &[f64], types: &[usize]) -> Vec<Ci> {
    (0..TYPE_SHORT.len())
        .map(|w| ci(&values.iter().zip(types).filter(|(_, &t)| t == w).map(|(&x, _)| x).collect::<Vec<_>>()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use uee_embodiment::SessionRecord;

    fn with_beliefs(beliefs: &[&[f64]]) -> ConditionResult {
        let records = beliefs.iter().map(|b| SessionRecord { belief_true: b.to_vec(), ..Default::default() }).collect();
        ConditionResult { name: "UEE".into(), outcomes: Vec::new(), records }
    }

    #[test]
    fn the_belief_band_is_the_mean_and_interval_over_operators_at_each_step() {
        let band = belief_band(&with_beliefs(&[&[0.2, 0.4, 1.0], &[0.2, 0.8, 0.6]]));
        assert_eq!(band.mean, [0.2, 0.6000000000000001, 0.8]);
        assert_eq!((band.lo[0], band.hi[0]), (0.2, 0.2));
        let h = 1.96 * (0.08f64).sqrt() / 2f64.sqrt();
        assert!((band.hi[1] - band.mean[1] - h).abs() < 1e-12 && (band.mean[1] - band.lo[1] - h).abs() < 1e-12);
        assert!(belief_band(&with_beliefs(&[])).mean.is_empty());
    }

    #[test]
    fn values_by_type_go_to_their_operators_type() {
        let cis = cis_by_type(&[1.0, 2.0, 3.0, 5.0], &[0, 4, 0, 4]);
        assert_eq!(cis.len(), 5);
        assert_eq!((cis[0].0, cis[4].0), (2.0, 3.5));
        assert!(cis[1].0.is_nan() && cis[2].0.is_nan() && cis[3].0.is_nan(), "types with no operators have no mean");
    }
}
