//! From raw eye-tracker samples to the paper's signals (issue 36). The first parts: the display's
//! geometry (normalized coordinates to degrees of visual angle), gaze velocity by the methods the
//! field names, fixation detection by velocity threshold (I-VT) and by dispersion threshold
//! (I-DT), and blinks from the pupil signal. Each follows its published definition and is checked against pymovements, the field's
//! own tool (`python/tests/test_signals.py` runs pymovements 0.28 on the same samples).

mod blinks;
pub mod entropy;
pub mod features;
mod fixations;
mod geometry;
pub mod pupil;
pub mod recording;
pub mod stream;
pub mod synthetic;
pub mod task;
mod velocity;
pub mod xdf;

pub use blinks::{blinks, BlinkOptions};
pub use entropy::{transition_entropy, Area, SelfTransitions};
pub use features::{FeatureOptions, Features, FixationMethod};
pub use fixations::{idt, ivt, Event};
pub use geometry::{Display, DisplayError};
pub use recording::{GazeSample, Recording};
pub use stream::{extract, Processor, StreamError};
pub use synthetic::{Agreement, RawLoop, RawOperator, RawSignals, RawSignalsError};
pub use velocity::{velocities, VelocityMethod};
