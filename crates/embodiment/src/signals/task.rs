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
    /// Whether the target is pending at `t`: shown, not yet reached.
    pub fn pending_at(&self, t: f64) -> bool {
        self.shown <= t && self.reached.is_none_or(|r| t < r)
    }
}
