//! Sessions already run, for scenarios that repeat them. The paper's analyses do: three rows of
//! the ablation are conditions of the main experiment (the UEE, without information gain, the
//! naive objective without floor), and every UEE session of the epistemic analysis is one of the
//! robustness or generalization scenarios' (same streams, operators and controller). A session is
//! a function of what its key holds, so an outcome found under an equal key is the one the session
//! would give; the key is every input of the session, compared whole (no hash stands in for it).

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use uee_embodiment::signals::RawSignals;
use uee_embodiment::{BanditRule, CueWeighting, OperatorSpec, SessionOutcome, Setting, TypeSwitch, UeeConfig};

/// The controller of a session, as what decides its every choice.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum ControllerKey {
    /// One setting throughout (Mechanical Transparency, the oracle's setting, a fixed condition).
    Fixed(Setting),
    /// A UEE controller built from this configuration (told the operator's type at the start).
    Uee(Arc<UeeConfig>),
    /// A bandit and its stream's entropy.
    Bandit(BanditRule, Vec<u64>),
}

/// Every input of one session but the operator's stream (the memo's bucket).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SessionKey {
    pub(crate) controller: ControllerKey,
    pub(crate) operator: OperatorSpec,
    pub(crate) position: CueWeighting,
    pub(crate) switch: Option<TypeSwitch>,
    pub(crate) steps: usize,
    /// Raw samples with these knobs, or the bins.
    pub(crate) signals: Option<RawSignals>,
}

/// The sessions run with one operator stream: each key and its outcome.
type Bucket = Vec<(SessionKey, SessionOutcome)>;

/// The outcomes of the sessions run so far, by the operator stream's entropy and then the rest
/// of the key. Meant for a bounded set of scenarios (a reproduction's some 20,000 sessions): it
/// keeps every outcome until dropped.
#[derive(Debug, Default)]
pub struct SessionMemo {
    outcomes: Mutex<HashMap<Vec<u64>, Bucket>>,
    reused: AtomicUsize,
}

impl SessionMemo {
    pub fn new() -> Self {
        Self::default()
    }

    /// The outcome of a session already run with this stream and key.
    pub(crate) fn get(&self, stream: &[u64], key: &SessionKey) -> Option<SessionOutcome> {
        let outcomes = self.outcomes.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let found = outcomes.get(stream)?.iter().find(|(k, _)| k == key).map(|&(_, outcome)| outcome);
        if found.is_some() {
            self.reused.fetch_add(1, Ordering::Relaxed);
        }
        found
    }

    /// Records a session's outcome (once per key).
    pub(crate) fn insert(&self, stream: Vec<u64>, key: SessionKey, outcome: SessionOutcome) {
        let mut outcomes = self.outcomes.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        let bucket = outcomes.entry(stream).or_default();
        if !bucket.iter().any(|(k, _)| *k == key) {
            bucket.push((key, outcome));
        }
    }

    /// Sessions whose outcome was taken from the memo.
    pub fn reused(&self) -> usize {
        self.reused.load(Ordering::Relaxed)
    }
}
