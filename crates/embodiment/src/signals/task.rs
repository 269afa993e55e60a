//! The task's targets and what the eyes do about them: the gaze-hand lead time and the look-ahead
//! ratio.
//!
//! - **Gaze-hand lead time** (Johansson et al. 2001, "Eye-hand coordination in object
//!   manipulation", J. Neurosci. 21): for each target, the time the hand reaches it minus the time
//!   the gaze first lands on it (positive when the eyes lead, as the field states it). The gaze
//!   lands with the first fixation on the target that ends after the target was shown (at the
//!   later of its onset and the showing) and begins no later than `lag` seconds after the reach; a
//!   target the gaze does not land on by then has no lead time.
//! - **Look-ahead ratio** after Land (2001), "Eye movements and the control of actions in everyday
//!   life", and Mennie, Hayhoe and Sullivan (2007), "Look-ahead fixations": of the fixation time
//!   while the hand is on its way to the current target, the share spent on upcoming targets.
//!
//! The current target at a time is the earliest shown of those shown and not yet reached; the
//! upcoming ones are the others. A target is reached at its `reached` event, or, without one, at
//! the first hand sample on it after it was shown.

use serde::{Deserialize, Serialize};

use super::entropy::Area;

/// What the task says, and when.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TaskEvent {
    /// A target appears, a circle in normalized coordinates.
    Target {
        id: u64,
        x: f64,
        y: f64,
        radius: f64,
    },
    /// The hand reached the target of this id.
    Reached {
        id: u64,
    },
    Success,
    Error,
    /// The device setting (0-8) in force from now.
    Setting {
        setting: usize,
    },
}

/// A fixation where the features need it: its times and mean position (normalized).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fixation {
    pub onset: f64,
    pub offset: f64,
    pub x: f64,
    pub y: f64,
}

/// One target of the task: where it is, when it was shown and reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    pub id: u64,
    pub area: Area,
    pub shown: f64,
    pub reached: Option<f64>,
}

impl Target {
    fn pending_at(&self, t: f64) -> bool {
        self.shown <= t && self.reached.is_none_or(|r| t < r)
    }
}

/// The targets of `events` (time-ordered), each reached at its `reached` event (the latest target
/// of that id not yet reached), else at the first hand sample on it after its showing.
pub fn targets(events: &[(f64, TaskEvent)], hand: &[(f64, f64, f64)]) -> Vec<Target> {
    let mut out: Vec<Target> = Vec::new();
    for &(t, event) in events {
        match event {
            TaskEvent::Target { id, x, y, radius } => {
                out.push(Target { id, area: Area::Circle { x, y, radius }, shown: t, reached: None })
            }
            TaskEvent::Reached { id } => {
                if let Some(target) = out.iter_mut().rev().find(|g| g.id == id && g.reached.is_none()) {
                    target.reached = Some(t.max(target.shown));
                }
            }
            TaskEvent::Success | TaskEvent::Error | TaskEvent::Setting { .. } => {}
        }
    }
    let said: Vec<bool> = out.iter().map(|g| g.reached.is_some()).collect();
    for (target, said) in out.iter_mut().zip(said) {
        if !said {
            let from = hand.partition_point(|h| h.0 < target.shown);
            target.reached = hand[from..].iter().find(|h| target.area.contains(h.1, h.2)).map(|h| h.0);
        }
    }
    out
}

/// The time-ordered spans over which the targets pending stay the same: `(from, to, pending)`,
/// the pending targets (indices into `targets`) in showing order, the current one first.
pub fn spans(targets: &[Target]) -> Vec<(f64, f64, Vec<usize>)> {
    let mut cuts: Vec<f64> =
        targets.iter().flat_map(|g| std::iter::once(g.shown).chain(g.reached)).filter(|t| t.is_finite()).collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut order: Vec<usize> = (0..targets.len()).collect();
    order.sort_by(|&a, &b| targets[a].shown.total_cmp(&targets[b].shown).then(a.cmp(&b)));
    cuts.windows(2)
        .map(|w| (w[0], w[1], order.iter().copied().filter(|&g| targets[g].pending_at(w[0])).collect::<Vec<_>>()))
        .chain(
            cuts.last()
                .map(|&t| (t, f64::INFINITY, order.iter().copied().filter(|&g| targets[g].pending_at(t)).collect())),
        )
        .filter(|s| !s.2.is_empty())
        .collect()
}

/// One target's lead time and when it is known (the reach, or the landing fixation's end if
/// later).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lead {
    pub target: usize,
    pub lead: f64,
    pub known: f64,
}

/// The lead time of every reached target the gaze lands on (see the module), in target order;
/// `fixations` in time order.
pub fn leads(targets: &[Target], fixations: &[Fixation], lag: f64) -> Vec<Lead> {
    let mut out = Vec::new();
    for (k, target) in targets.iter().enumerate() {
        let Some(reached) = target.reached else { continue };
        let from = fixations.partition_point(|f| f.offset < target.shown);
        let landing = fixations[from..]
            .iter()
            .take_while(|f| f.onset <= reached + lag)
            .find(|f| f.offset >= target.shown && target.area.contains(f.x, f.y));
        if let Some(f) = landing {
            let landed = f.onset.max(target.shown);
            out.push(Lead { target: k, lead: reached - landed, known: reached.max(f.offset) });
        }
    }
    out
}

/// The look-ahead ratio of `fixations`: their time on upcoming targets over their time while a
/// target is pending, over `spans` (from [`spans`]); `None` when no fixation time falls while a
/// target is pending.
pub fn look_ahead(targets: &[Target], spans: &[(f64, f64, Vec<usize>)], fixations: &[Fixation]) -> Option<f64> {
    let (mut ahead, mut travel) = (0.0, 0.0);
    for f in fixations {
        let first = spans.partition_point(|s| s.1 <= f.onset);
        for (from, to, pending) in spans[first..].iter().take_while(|s| s.0 < f.offset) {
            let overlap = f.offset.min(*to) - f.onset.max(*from);
            if overlap <= 0.0 {
                continue;
            }
            travel += overlap;
            if pending[1..].iter().any(|&g| targets[g].area.contains(f.x, f.y)) {
                ahead += overlap;
            }
        }
    }
    (travel > 0.0).then(|| ahead / travel)
}

/// The current and next target at time `t` (indices into `targets`), from `spans`.
pub fn current_and_next(spans: &[(f64, f64, Vec<usize>)], t: f64) -> (Option<usize>, Option<usize>) {
    let k = spans.partition_point(|s| s.1 <= t);
    match spans.get(k) {
        Some((from, _, pending)) if *from <= t => (pending.first().copied(), pending.get(1).copied()),
        _ => (None, None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64, y: f64, onset: f64, offset: f64) -> Fixation {
        Fixation { onset, offset, x, y }
    }

    /// Two targets, A at (0.2, 0.5) shown at 0 and B at (0.8, 0.5) shown at 0.5; the hand reaches
    /// A at 1.0 (event) and B at 2.0 (its samples). The gaze lands on A at 0.3 and on B at 1.2
    /// (a fixation on B from 0.7 to 0.9 looks ahead, before A is reached).
    fn scene() -> (Vec<Target>, Vec<Fixation>) {
        let events = [
            (0.0, TaskEvent::Target { id: 1, x: 0.2, y: 0.5, radius: 0.05 }),
            (0.5, TaskEvent::Target { id: 2, x: 0.8, y: 0.5, radius: 0.05 }),
            (1.0, TaskEvent::Reached { id: 1 }),
            (1.0, TaskEvent::Success),
        ];
        let hand: Vec<(f64, f64, f64)> =
            (0..=25).map(|i| (i as f64 * 0.1, 0.2 + 0.6 * (i as f64 / 20.0).min(1.0), 0.5)).collect();
        let fixations = vec![
            at(0.5, 0.5, 0.0, 0.25),
            at(0.2, 0.5, 0.3, 0.6),
            at(0.8, 0.51, 0.7, 0.9),
            at(0.2, 0.5, 0.95, 1.1),
            at(0.8, 0.5, 1.2, 1.6),
        ];
        (targets(&events, &hand), fixations)
    }

    #[test]
    fn lead_times_from_known_arrivals() {
        let (targets, fixations) = scene();
        assert_eq!(targets[0].reached, Some(1.0));
        // B reached by the hand's samples: x = 0.2 + 0.6 i / 20 reaches 0.75 at i = 19 (x = 0.77).
        assert_eq!(targets[1].reached, Some(1.9000000000000001));
        let leads = leads(&targets, &fixations, 0.5);
        assert_eq!(leads.len(), 2);
        // A: reached 1.0, landed 0.3: 0.7, known at the reach. B: landed 0.7 (the look-ahead
        // fixation is its first), reached 1.9: 1.2.
        assert!((leads[0].lead - 0.7).abs() < 1e-12 && leads[0].known == 1.0);
        assert!((leads[1].lead - 1.2).abs() < 1e-12);
    }

    #[test]
    fn look_ahead_is_the_share_on_upcoming_targets() {
        let (targets, fixations) = scene();
        let spans = spans(&targets);
        // From 0: A pending; from 0.5: A then B; from 1.0: B; from 1.9: none.
        assert_eq!(spans.iter().map(|s| s.2.clone()).collect::<Vec<_>>(), vec![vec![0], vec![0, 1], vec![1]]);
        // Travel time covered by fixations: 0.25 + 0.3 + 0.2 + 0.15 + 0.4 = 1.3; ahead: the
        // fixation on B from 0.7 to 0.9 (0.2). 0.2 / 1.3.
        let r = look_ahead(&targets, &spans, &fixations).unwrap();
        assert!((r - 0.2 / 1.3).abs() < 1e-12, "{r}");
        assert_eq!(current_and_next(&spans, 0.8), (Some(0), Some(1)));
        assert_eq!(current_and_next(&spans, 1.5), (Some(1), None));
        assert_eq!(current_and_next(&spans, 5.0), (None, None));
        assert_eq!(look_ahead(&targets, &spans, &[at(0.5, 0.5, 3.0, 3.5)]), None);
    }
}
