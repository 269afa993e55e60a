//! Areas of interest and gaze transition entropy after Krejtz et al. (2015), "Gaze transition
//! entropy", ACM Transactions on Applied Perception 13(1): the fixations' sequence of areas of
//! interest (AOIs) as a first-order Markov chain, its transition matrix `p_ij` estimated from the
//! counts of transitions `i -> j`, and the entropy of the transitions weighted by the chain's
//! stationary distribution `pi`, normalized by the most a chain over the `n` AOIs can have:
//!
//! ```text
//! H_t = -sum_i pi_i sum_j p_ij log2 p_ij / log2 n        (0 <= H_t <= 1)
//! ```
//!
//! The open choices, made here and said in docs/signals.md:
//! - `pi`, the chain's stationary distribution, is estimated by each AOI's share of the
//!   transitions that leave it (the counts' row sums over their total): defined for any window, and
//!   exactly stationary for the estimated chain when the window's sequence ends on the AOI it began
//!   on (otherwise off by that one transition);
//! - an AOI no transition leaves in the window (an empty row) has `pi_i = 0` and adds nothing;
//! - self-transitions (two fixations in a row on the same AOI) are counted by default, as in
//!   Krejtz et al.; [`SelfTransitions::Collapse`] merges such runs first (one visit per dwell);
//! - fixations on no AOI are left out of the sequence;
//! - `n` is the number of AOIs defined, visited or not; with one AOI, or no transition, the
//!   entropy is undefined (`None`: the modality is missing).

use serde::{Deserialize, Serialize};

/// An area of interest on the display, in normalized coordinates (0 to 1 from the upper left).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Area {
    Circle { x: f64, y: f64, radius: f64 },
    Rectangle { left: f64, top: f64, right: f64, bottom: f64 },
}

impl Area {
    /// Whether the point (x, y) is on the area (its edge included).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        match *self {
            Self::Circle { x: cx, y: cy, radius } => (x - cx).powi(2) + (y - cy).powi(2) <= radius * radius,
            Self::Rectangle { left, top, right, bottom } => left <= x && x <= right && top <= y && y <= bottom,
        }
    }
}

/// The first area (in order) that holds the point, if any.
pub fn area_of(areas: &[Area], x: f64, y: f64) -> Option<usize> {
    areas.iter().position(|a| a.contains(x, y))
}

/// How two fixations in a row on the same AOI count: see the module's choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelfTransitions {
    #[default]
    Count,
    Collapse,
}

/// Krejtz et al.'s normalized gaze transition entropy of a sequence of AOIs (each below `n`; see
/// the module for the choices); `None` with fewer than two AOIs or no transition.
pub fn transition_entropy(sequence: &[usize], n: usize, self_transitions: SelfTransitions) -> Option<f64> {
    if n < 2 {
        return None;
    }
    let mut counts = vec![0u64; n * n];
    let mut total = 0u64;
    let mut pairs = sequence.windows(2).filter(|w| w[0] < n && w[1] < n);
    let mut add = |i: usize, j: usize| {
        counts[i * n + j] += 1;
        total += 1;
    };
    match self_transitions {
        SelfTransitions::Count => pairs.by_ref().for_each(|w| add(w[0], w[1])),
        SelfTransitions::Collapse => pairs.by_ref().filter(|w| w[0] != w[1]).for_each(|w| add(w[0], w[1])),
    }
    if total == 0 {
        return None;
    }
    let mut h = 0.0;
    for row in counts.chunks(n) {
        let leaving: u64 = row.iter().sum();
        if leaving == 0 {
            continue;
        }
        let pi = leaving as f64 / total as f64;
        let row_entropy: f64 = row
            .iter()
            .filter(|&&c| c > 0)
            .map(|&c| {
                let p = c as f64 / leaving as f64;
                -p * p.log2()
            })
            .sum();
        h += pi * row_entropy;
    }
    Some(h / (n as f64).log2())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Three AOIs A, B, C (0, 1, 2) and the sequence A B A C A B B: six transitions,
    /// A->B 2, A->C 1, B->A 1, B->B 1, C->A 1. Rows: A leaves 3 times (pi 1/2) with p = (0, 2/3,
    /// 1/3), entropy 0.918296; B leaves twice (pi 1/3), p = (1/2, 1/2, 0), entropy 1; C once
    /// (pi 1/6), p = (1, 0, 0), entropy 0. H = 0.5 * 0.918296 + 1/3 = 0.792481, over log2 3 =
    /// 1.584963: 0.5. Collapsing B B: five transitions, A 3 (3/5), B 1 (1/5, entropy 0), C 1 (1/5,
    /// entropy 0): 0.6 * 0.918296 / 1.584963 = 0.347628.
    #[test]
    fn a_worked_three_aoi_sequence() {
        let seq = [0, 1, 0, 2, 0, 1, 1];
        let h = transition_entropy(&seq, 3, SelfTransitions::Count).unwrap();
        let row_a = -(2.0f64 / 3.0) * (2.0f64 / 3.0).log2() - (1.0f64 / 3.0) * (1.0f64 / 3.0).log2();
        assert!((row_a - 0.918_295_834_054_489_6).abs() < 1e-15);
        assert!((h - (0.5 * row_a + 1.0 / 3.0) / 3f64.log2()).abs() < 1e-15);
        assert!((h - 0.5).abs() < 1e-6, "{h}");
        let c = transition_entropy(&seq, 3, SelfTransitions::Collapse).unwrap();
        assert!((c - 0.6 * row_a / 3f64.log2()).abs() < 1e-15);
        assert!((c - 0.347_628).abs() < 1e-6, "{c}");
    }

    #[test]
    fn undefined_and_extreme_cases() {
        assert_eq!(transition_entropy(&[0], 3, SelfTransitions::Count), None);
        assert_eq!(transition_entropy(&[0, 0, 0], 1, SelfTransitions::Count), None);
        assert_eq!(transition_entropy(&[1, 1, 1], 3, SelfTransitions::Collapse), None);
        // A strict cycle is deterministic: 0.
        assert_eq!(transition_entropy(&[0, 1, 2, 0, 1, 2, 0], 3, SelfTransitions::Count), Some(0.0));
        // Every transition from every AOI equally often over two AOIs: 1.
        assert_eq!(transition_entropy(&[0, 0, 1, 1, 0], 2, SelfTransitions::Count), Some(1.0));
    }

    #[test]
    fn areas_hold_their_points() {
        let areas = [
            Area::Circle { x: 0.5, y: 0.5, radius: 0.1 },
            Area::Rectangle { left: 0.0, top: 0.0, right: 0.2, bottom: 0.2 },
        ];
        assert_eq!(area_of(&areas, 0.55, 0.45), Some(0));
        assert_eq!(area_of(&areas, 0.2, 0.1), Some(1));
        assert_eq!(area_of(&areas, 0.9, 0.9), None);
        assert_eq!(area_of(&areas, f64::NAN, 0.5), None);
    }

    proptest! {
        #[test]
        fn within_zero_and_one_and_blind_to_labels(seq in proptest::collection::vec(0usize..4, 0..60), perm in Just(vec![0usize, 1, 2, 3]).prop_shuffle(), collapse: bool) {
            let mode = if collapse { SelfTransitions::Collapse } else { SelfTransitions::Count };
            let h = transition_entropy(&seq, 4, mode);
            if let Some(h) = h {
                prop_assert!((0.0..=1.0 + 1e-12).contains(&h));
            }
            let relabelled: Vec<usize> = seq.iter().map(|&a| perm[a]).collect();
            let g = transition_entropy(&relabelled, 4, mode);
            match (h, g) {
                (Some(h), Some(g)) => prop_assert!((h - g).abs() < 1e-12),
                (h, g) => prop_assert_eq!(h, g),
            }
        }
    }
}
