//! # uee-rng: NumPy-compatible random streams
//!
//! The published reference draws every operator, type and bandit sample from NumPy's
//! `default_rng([k1, k2, ...])`. To reproduce its results value for value this crate rebuilds that
//! generator bit for bit (SPEC section 7):
//!
//! - [`SeedSequence`]: NumPy's entropy pool (itself after M.E. O'Neill's `seed_seq` design), taking
//!   integers of any size;
//! - [`Generator`]: PCG64 (XSL-RR 128/64, through `rand_pcg`) plus NumPy's buffered 32-bit draws and
//!   the `Generator` methods the study uses: `random`, `uniform`, `integers`, `choice`,
//!   `standard_normal`, `standard_exponential` (NumPy's ziggurats), `standard_gamma`, `beta`.
//!
//! It is *not* a general distributions library: only what NumPy computes, exactly as NumPy computes it.
//! Invalid arguments give a [`RandomError`] with NumPy's meaning, never a panic.
//!
//! ```
//! use uee_rng::Generator;
//! let mut rng = Generator::from_entropy(&[2026, 0]);
//! let w = rng.integers(5).unwrap(); // numpy: default_rng([2026, 0]).integers(5)
//! assert!(w < 5);
//! let e = rng.choice_p(&[0.2, 0.5, 0.3]).unwrap();
//! assert!(e < 3);
//! ```
//!
//! [`Generator`] implements `rand_core::TryRng` (and so `rand_core::Rng`): any code written against
//! `rand_core` can draw from it, and its `next_u32` shares NumPy's 32-bit buffer.

mod distributions;
mod generator;
mod seed_sequence;
mod ziggurat_tables;

pub use generator::{validate_probabilities, Cdf, Generator};
pub use seed_sequence::{EntropyInt, SeedSequence};

/// The ways a draw can be asked for wrongly; the messages follow NumPy's `ValueError`s.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RandomError {
    /// `integers(high)` with `high < 1`.
    #[error("high <= 0: integers(high) needs high >= 1, got {0}")]
    EmptyRange(i128),
    /// `choice` over an empty list or an empty probability vector.
    #[error("a cannot be empty unless no samples are taken")]
    EmptyChoice,
    /// A probability below zero or not finite.
    #[error("probabilities are not non-negative: p[{index}] = {value}")]
    NegativeProbability { index: usize, value: f64 },
    /// Probabilities whose sum is off 1 by more than sqrt(machine epsilon), as NumPy checks.
    #[error("probabilities do not sum to 1 (sum = {0})")]
    NotNormalized(f64),
    /// A shape or scale parameter out of its domain (`a <= 0` for `beta`, `shape < 0` for gamma).
    #[error("{name} <= 0: {name} must be positive, got {value}")]
    NonPositive { name: &'static str, value: f64 },
    /// An entropy integer given as text that is not a non-negative decimal number.
    #[error("entropy must be non-negative integers, got {0:?}")]
    BadEntropy(String),
}
