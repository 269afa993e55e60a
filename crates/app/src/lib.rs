//! The application layer of uee: every job that a front end offers, orchestrated once. The `uee`
//! binary, the Python package and the front ends to come (LSL, the dashboard) adapt their
//! arguments into the typed jobs here, and print or convert what comes back:
//!
//! | job | module |
//! | --- | --- |
//! | `run`, `reproduce`, `merge` (experiments, whole or in shards) | [`experiments`] |
//! | `slurm` (a job array of shards and a merge job) | [`slurm`] |
//! | `simulate` (one operator, step by step) | [`simulate`] |
//! | `fit`, `pilot` (the operator model from recorded sessions) | [`fit`] |
//! | `features` (raw samples to the per-step signals) | [`features`] |
//! | the live session and `replay` | [`live`] |
//!
//! Configuration files are read once ([`config`]), inputs discovered once ([`inputs`]); every
//! error is an [`Error`] whose kind says what the front end does with it.

pub mod config;
pub mod dashboard;
mod error;
pub mod experiments;
pub mod features;
pub mod fit;
pub mod inputs;
pub mod live;
pub mod lsl;
pub mod recording;
pub mod simulate;
pub mod slurm;

pub use error::{Error, Result};

/// The most worker threads a job takes.
pub const MAX_THREADS: u16 = 256;

/// `threads`, checked: 1 to [`MAX_THREADS`], or None for one per core.
pub fn check_threads(threads: Option<u16>) -> Result<()> {
    match threads {
        Some(t) if !(1..=MAX_THREADS).contains(&t) => {
            Err(Error::argument("threads", format!("{t}; allowed: 1 to {MAX_THREADS}, or None for one per core")))
        }
        _ => Ok(()),
    }
}

/// A pool of `threads` workers (None: one per core); results do not depend on the count.
pub fn pool(threads: Option<u16>) -> Result<uee_study::Workers> {
    check_threads(threads)?;
    uee_study::thread_pool(threads.map(usize::from)).map_err(|e| Error::failed(format!("thread pool: {e}")))
}
