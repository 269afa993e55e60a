//! Device settings: feedback gain x visuo-motor mapping (SPEC section 1).

/// The number of settings (3 gains x 3 mappings).
pub const NUM_SETTINGS: usize = 9;

/// Settings the feedback-gain floor admits (gain mid or high).
pub const FEEDBACK_FLOOR: std::ops::RangeInclusive<usize> = 3..=8;

/// The Mechanical Transparency setting of the uniform five-type population (high gain, mixed mapping).
pub const MECHANICAL_TRANSPARENCY: usize = 7;

/// The cue factor `kappa` of each gain level (low, mid, high).
pub const KAPPA: [f64; 3] = [0.2, 0.7, 1.0];

/// Positions of the visual, mixed and proprioceptive mappings on the cue-weighting axis.
pub const MAPPING_POSITIONS: [f64; 3] = [-1.0, 0.0, 1.0];

/// A device setting: `gain` in 0..3 (low, mid, high) and `mapping` in 0..3 (visual, mixed,
/// proprioceptive); its index is `3 * gain + mapping`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Setting {
    pub gain: usize,
    pub mapping: usize,
}

impl Setting {
    pub const GAIN_NAMES: [&'static str; 3] = ["low", "mid", "high"];
    pub const MAPPING_NAMES: [&'static str; 3] = ["visual", "mixed", "proprioceptive"];

    /// The setting of an index in 0..9.
    pub fn from_index(index: usize) -> Option<Self> {
        (index < NUM_SETTINGS).then_some(Self { gain: index / 3, mapping: index % 3 })
    }

    pub fn index(self) -> usize {
        3 * self.gain + self.mapping
    }

    pub fn gain_name(self) -> &'static str {
        Self::GAIN_NAMES[self.gain]
    }

    pub fn mapping_name(self) -> &'static str {
        Self::MAPPING_NAMES[self.mapping]
    }
}

/// The gain level of a setting index.
#[inline]
pub fn gain_of(s: usize) -> usize {
    s / 3
}

/// The mapping of a setting index.
#[inline]
pub fn mapping_of(s: usize) -> usize {
    s % 3
}
