//! What the operator gives the controller each second (SPEC section 2): a leaf module, so that
//! the operator, the controllers and the session all use it without importing one another.

/// The five binned observations of one second: pupil, GTE, GHLT, LAT (0-2), task (0 success, 1 error).
pub type Observation = [usize; 5];

/// Modality indices in an [`Observation`].
pub const PUPIL: usize = 0;
pub const GTE: usize = 1;
pub const GHLT: usize = 2;
pub const LAT: usize = 3;
pub const TASK: usize = 4;
