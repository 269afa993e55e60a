//! The reference's statistics (NumPy's sums, nanmean, nanstd; SciPy's Wilcoxon p) against NumPy
//! and SciPy themselves: `tests/golden/scipy_stats.json`, written by `tests/scipy/generate_stats.py`.
use serde::Deserialize;
use uee_study::stats::numpy;

#[derive(Deserialize)]
struct Cases {
    sums: Vec<SumCase>,
    wilcoxon: Vec<WilcoxonCase>,
}

#[derive(Deserialize)]
struct SumCase {
    x: Vec<Option<f64>>,
    sum: Option<f64>,
    nanmean: Option<f64>,
    nanstd: Option<f64>,
}

#[derive(Deserialize)]
struct WilcoxonCase {
    kind: String,
    x: Vec<Option<f64>>,
    y: Vec<Option<f64>>,
    p: Option<f64>,
}

fn values(x: &[Option<f64>]) -> Vec<f64> {
    x.iter().map(|v| v.unwrap_or(f64::NAN)).collect()
}

fn cases() -> Cases {
    serde_json::from_str(include_str!("../../../tests/golden/scipy_stats.json")).unwrap()
}

fn finite(v: f64) -> Option<f64> {
    (!v.is_nan()).then_some(v)
}

#[test]
fn sums_means_and_sds_are_numpys_to_the_bit() {
    for (i, c) in cases().sums.iter().enumerate() {
        let x = values(&c.x);
        if let Some(sum) = c.sum {
            assert_eq!(numpy::sum(&x).to_bits(), sum.to_bits(), "case {i}: sum of {} values", x.len());
        }
        if !x.is_empty() {
            assert_eq!(finite(numpy::nanmean(&x)), c.nanmean, "case {i}: nanmean of {} values", x.len());
        }
        if x.len() > 1 {
            assert_eq!(finite(numpy::nanstd(&x)), c.nanstd, "case {i}: nanstd of {} values", x.len());
        }
    }
}

#[test]
fn wilcoxon_p_is_scipys() {
    let cases = cases().wilcoxon;
    for (i, c) in cases.iter().enumerate() {
        let p = numpy::wilcoxon_p(&values(&c.x), &values(&c.y));
        let what = format!("case {i} ({}, n = {})", c.kind, c.x.len());
        match (p, c.p) {
            (None, None) => {}
            (Some(p), Some(q)) if c.x.len() <= 50 && c.kind != "rounded" || c.x.len() <= 13 => {
                assert_eq!(p, q, "{what}: exact or permutation p")
            }
            // The normal tail: ranks, statistic and z are exact, erfc agrees to 1e-12 relative.
            (Some(p), Some(q)) => assert!(((p - q) / q).abs() < 1e-12, "{what}: {p} against {q}"),
            (p, q) => panic!("{what}: {p:?} against SciPy's {q:?}"),
        }
    }
    assert!(cases.iter().filter(|c| c.p.is_none()).count() >= 10 && cases.iter().any(|c| c.p == Some(1.0)));
}
