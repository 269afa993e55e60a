//! Pure data preparation for the figures (means and intervals, trajectories, by-type splits),
//! unit-tested here.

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

pub(super) const TYPE_SHORT: [&str; 5] = ["vision-dom.", "mild vision", "balanced", "mild propr.", "propr.-dom."];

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

/// Where a legend may go, in the order preferred on ties (plotters' positions).
pub(super) const LEGEND_PLACES: [LegendAt; 8] = [
    LegendAt::LowerRight,
    LegendAt::UpperRight,
    LegendAt::LowerLeft,
    LegendAt::UpperLeft,
    LegendAt::LowerMiddle,
    LegendAt::UpperMiddle,
    LegendAt::MiddleRight,
    LegendAt::MiddleLeft,
];

/// Of [`LEGEND_PLACES`], the one whose box (`size` pixels, laid out in an area of `area` pixels
/// as plotters lays it out: 5 px from the edges, or centred) covers the fewest of `points`
/// (pixels from the area's top left); the first on ties.
pub(super) fn emptiest_place(points: &[(i32, i32)], area: (u32, u32), size: (i32, i32)) -> LegendAt {
    let (w, h) = (area.0 as i32, area.1 as i32);
    let origin = |at: &LegendAt| -> (i32, i32) {
        use LegendAt::*;
        let x = match at {
            UpperLeft | MiddleLeft | LowerLeft => 5,
            UpperMiddle | MiddleMiddle | LowerMiddle => (w - size.0) / 2,
            _ => w - size.0 - 5,
        };
        let y = match at {
            UpperLeft | UpperMiddle | UpperRight => 5,
            MiddleLeft | MiddleMiddle | MiddleRight => (h - size.1) / 2,
            _ => h - size.1 - 5,
        };
        (x, y)
    };
    let covered = |at: &LegendAt| {
        let (x0, y0) = origin(at);
        points.iter().filter(|&&(x, y)| x >= x0 && x <= x0 + size.0 && y >= y0 && y <= y0 + size.1).count()
    };
    let mut best = (usize::MAX, LegendAt::LowerRight);
    for at in LEGEND_PLACES {
        let n = covered(&at);
        if n < best.0 {
            best = (n, at);
        }
    }
    best.1
}

/// A polyline sampled along its length (eight points per segment), for what a legend must not
/// cover.
pub(super) fn along(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = points.first().copied().into_iter().collect();
    for pair in points.windows(2) {
        let ((x0, y0), (x1, y1)) = (pair[0], pair[1]);
        out.extend((1..=8).map(|k| {
            let f = f64::from(k) / 8.0;
            (x0 + f * (x1 - x0), y0 + f * (y1 - y0))
        }));
    }
    out
}

/// The width of a grouped chart's category axis, in pixels (the 900-px figure less its margins
/// and the value axis).
pub(super) const GROUPED_AXIS_PX: usize = 800;

/// The x labels of a category axis `axis_px` wide: the labels (at most 28 characters) where they
/// fit side by side (about 9 px a character and 12 px between them), else the numbers 1, 2, ...
/// with the key `1 = label; 2 = label; ...` for the caption (where even the numbers do not fit,
/// the first and every `step`-th).
pub(super) fn category_labels(labels: &[&str], axis_px: usize) -> (Vec<String>, Option<String>) {
    let width = |chars: usize| 9 * chars + 12;
    let short: Vec<String> = labels.iter().map(|l| l.chars().take(28).collect()).collect();
    let widest = short.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    if labels.len() * width(widest) <= axis_px {
        return (short, None);
    }
    let step = (labels.len() * width(labels.len().to_string().len())).div_ceil(axis_px.max(1));
    let numbers =
        (1..=labels.len()).map(|k| if k == 1 || k % step == 0 { k.to_string() } else { String::new() }).collect();
    let key = labels.iter().enumerate().map(|(k, l)| format!("{} = {l}", k + 1)).collect::<Vec<_>>().join("; ");
    (numbers, Some(key))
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
    fn the_legend_goes_where_it_covers_least_and_prefers_the_lower_right_on_ties() {
        let (area, size) = ((800, 400), (200, 100));
        assert!(matches!(emptiest_place(&[], area, size), LegendAt::LowerRight));
        // A point in the lower right corner moves it up; points in both right corners, to the left.
        assert!(matches!(emptiest_place(&[(700, 350)], area, size), LegendAt::UpperRight));
        assert!(matches!(emptiest_place(&[(700, 350), (700, 50)], area, size), LegendAt::LowerLeft));
        let corners = [(700, 350), (700, 50), (100, 350), (100, 50)];
        assert!(matches!(emptiest_place(&corners, area, size), LegendAt::LowerMiddle));
        // The fewest covered, not the first: two points in the upper right, three everywhere else.
        let three = |x: i32, y: i32| [(x, y), (x, y + 10), (x, y + 20)];
        let mut points: Vec<(i32, i32)> =
            [(700, 330), (100, 330), (100, 50), (400, 330), (400, 50), (700, 190), (100, 190)]
                .iter()
                .flat_map(|&(x, y)| three(x, y))
                .collect();
        points.extend([(700, 50), (700, 60)]);
        assert!(matches!(emptiest_place(&points, area, size), LegendAt::UpperRight));
    }

    #[test]
    fn category_labels_are_numbered_with_a_key_where_they_do_not_fit() {
        let (labels, key) = category_labels(&["a", "b"], 800);
        assert_eq!((labels, key), (vec!["a".to_string(), "b".to_string()], None));
        let long = "a scenario label of well over twenty-eight characters";
        let (labels, key) = category_labels(&[long, long], 800);
        assert_eq!(labels[0].chars().count(), 28);
        assert!(key.is_none());
        let many: Vec<&str> = (0..50).map(|_| "noise 0.05, drift 0.0").collect();
        let (labels, key) = category_labels(&many, 800);
        // 50 numbers of two digits need 1,500 px: every second one is shown.
        assert_eq!(&labels[..4], ["1", "2", "", "4"]);
        assert_eq!(labels.last().map(String::as_str), Some("50"));
        assert!(key.is_some_and(
            |k| k.starts_with("1 = noise 0.05, drift 0.0; 2 = ") && k.ends_with("50 = noise 0.05, drift 0.0")
        ));
    }

    #[test]
    fn lines_are_sampled_along_their_length() {
        assert_eq!(along(&[(0.0, 0.0), (8.0, 4.0)]).len(), 9);
        assert_eq!(along(&[(0.0, 0.0), (8.0, 4.0)])[4], (4.0, 2.0));
        assert_eq!(along(&[(1.0, 1.0)]), [(1.0, 1.0)]);
        assert!(along(&[]).is_empty());
    }

    #[test]
    fn values_by_type_go_to_their_operators_type() {
        let cis = cis_by_type(&[1.0, 2.0, 3.0, 5.0], &[0, 4, 0, 4]);
        assert_eq!(cis.len(), 5);
        assert_eq!((cis[0].0, cis[4].0), (2.0, 3.5));
        assert!(cis[1].0.is_nan() && cis[2].0.is_nan() && cis[3].0.is_nan(), "types with no operators have no mean");
    }
}
