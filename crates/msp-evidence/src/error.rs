//! The crate's one error type.
//!
//! Every fallible function returns [`Result`]. No function of this crate panics on user data:
//! each bad input is a variant that names the offending field and the value that was rejected.

use thiserror::Error;

use crate::focal::FocalSet;

/// Shorthand for results of this crate.
pub type Result<T, E = EvidenceError> = core::result::Result<T, E>;

/// Why an evidence computation could not be carried out.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EvidenceError {
    /// A frame of discernment must hold between 1 and 64 elements.
    #[error("frame size {size} is out of range: a frame holds 1 to 64 elements")]
    FrameSize {
        /// The rejected number of elements.
        size: usize,
    },
    /// An element name appears twice in a named frame.
    #[error("frame element {name:?} is listed twice")]
    DuplicateElement {
        /// The repeated name.
        name: String,
    },
    /// A name that is not an element of the named frame.
    #[error("{name:?} is not an element of the frame")]
    UnknownElement {
        /// The unknown name.
        name: String,
    },
    /// An element index at or beyond the frame size.
    #[error("element index {index} is outside a frame of {frame_size} elements")]
    ElementIndex {
        /// The rejected index.
        index: usize,
        /// The size of the frame.
        frame_size: usize,
    },
    /// A focal set with elements outside the frame.
    #[error("focal set {set:?} is not a subset of a frame of {frame_size} elements")]
    SetOutsideFrame {
        /// The rejected set.
        set: FocalSet,
        /// The size of the frame.
        frame_size: usize,
    },
    /// The same focal set was given twice.
    #[error("focal set {set:?} is listed twice")]
    DuplicateSet {
        /// The repeated set.
        set: FocalSet,
    },
    /// A normalised mass function gives the empty set no mass.
    #[error("mass {mass} on the empty set: a normalised mass function gives it none")]
    MassOnEmptySet {
        /// The rejected mass.
        mass: f64,
    },
    /// A mass that is negative, NaN or infinite.
    #[error("mass of focal set {set:?} is {mass}: masses must be finite and non-negative")]
    InvalidMass {
        /// The focal set the mass was given to.
        set: FocalSet,
        /// The rejected mass.
        mass: f64,
    },
    /// Masses that do not sum to 1 within [`SUM_TOLERANCE`](crate::mass::SUM_TOLERANCE).
    #[error("masses sum to {sum}, not 1 (tolerance {tolerance})")]
    NotNormalised {
        /// The sum of the masses given.
        sum: f64,
        /// The tolerance that was exceeded.
        tolerance: f64,
    },
    /// Two mass functions on frames of different sizes.
    #[error("frames differ: {left} elements and {right} elements")]
    FrameMismatch {
        /// Size of the first frame.
        left: usize,
        /// Size of the second frame.
        right: usize,
    },
    /// A combination of zero sources.
    #[error("no sources to combine")]
    NoSources,
    /// Dempster's rule is undefined: every product of focal sets has an empty intersection.
    #[error("total conflict: no two focal sets of the sources intersect (kappa = 1)")]
    TotalConflict,
    /// A dogmatic mass function (`m(Θ) = 0`) has no canonical decomposition, so the cautious
    /// rule is not defined for it.
    #[error(
        "a dogmatic mass function (m(Θ) = 0) has no canonical decomposition: discount it first"
    )]
    Dogmatic,
    /// A dense (2^n table) computation was asked for on a frame too large for it.
    #[error("a dense table of a frame of {size} elements exceeds the limit of {max} elements")]
    DenseLimit {
        /// Size of the frame.
        size: usize,
        /// The largest frame a dense table is built for.
        max: usize,
    },
    /// A mass function, or the result of a combination, with more focal sets than
    /// [`MAX_FOCAL_SETS`](crate::mass::MAX_FOCAL_SETS). A combination is stopped as soon as its
    /// result grows past the limit, so `count` is a lower bound there.
    #[error("at least {count} focal sets, beyond the limit of {max}")]
    TooManyFocalSets {
        /// The number of focal sets (at least).
        count: usize,
        /// The limit.
        max: usize,
    },
    /// A pairwise combination of more products of focal sets than
    /// [`MAX_PRODUCTS`](crate::combine::MAX_PRODUCTS), refused before any is computed.
    #[error("{products} products of focal sets, beyond the limit of {max}")]
    TooManyProducts {
        /// The product of the two sources' focal counts.
        products: usize,
        /// The limit.
        max: usize,
    },
    /// A value that must be finite was NaN or infinite.
    #[error("{field} must be finite, got {value}")]
    NotFinite {
        /// Path of the field.
        field: String,
        /// The rejected value.
        value: f64,
    },
    /// A finite value outside its allowed closed range.
    #[error("{field} = {value} is out of range [{min}, {max}]")]
    OutOfRange {
        /// Path of the field.
        field: String,
        /// The rejected value.
        value: f64,
        /// Lower end of the allowed range.
        min: f64,
        /// Upper end of the allowed range.
        max: f64,
    },
    /// A membership ramp whose start `nu1` is not below its end `nu2`.
    #[error("{field}: nu1 = {nu1} must be below nu2 = {nu2}")]
    InvalidRamp {
        /// Path of the ramp.
        field: String,
        /// The start of the ramp.
        nu1: f64,
        /// The end of the ramp.
        nu2: f64,
    },
    /// Trapezoid corners that are not finite and ordered `a <= b <= c <= d` with `a < d`.
    #[error("trapezoid corners ({a}, {b}, {c}, {d}) must be finite with a <= b <= c <= d, a < d")]
    InvalidTrapezoid {
        /// Where the membership starts to rise.
        a: f64,
        /// Where it reaches 1.
        b: f64,
        /// Where it starts to fall.
        c: f64,
        /// Where it reaches 0 again.
        d: f64,
    },
    /// The normalisation factor L of the fuzzy BPA (52) is 0: every membership is 0.
    #[error("fuzzy BPA normalisation L = 0: every membership is 0")]
    ZeroNormalisation,
    /// A slice of the wrong length.
    #[error("{field}: expected {expected} values, got {actual}")]
    LengthMismatch {
        /// Path of the field.
        field: String,
        /// The length required.
        expected: usize,
        /// The length given.
        actual: usize,
    },
    /// A list that must hold at least one entry is empty.
    #[error("{field} must not be empty")]
    Empty {
        /// Path of the field.
        field: String,
    },
    /// A vector that must have a direction has length 0.
    #[error("{field} has zero length")]
    ZeroVector {
        /// Path of the field.
        field: String,
    },
}

/// Checks that `value` is finite, naming `field` otherwise.
pub(crate) fn finite(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(EvidenceError::NotFinite {
            field: field.to_owned(),
            value,
        })
    }
}

/// Checks that `value` is finite and in `[min, max]`, naming `field` otherwise.
pub(crate) fn in_range(field: &str, value: f64, min: f64, max: f64) -> Result<f64> {
    finite(field, value)?;
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(EvidenceError::OutOfRange {
            field: field.to_owned(),
            value,
            min,
            max,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Measured: a second variant as large as `OutOfRange` (a `String` and three `f64`) takes
    /// away the niche that encodes the other variants, grows the error from 48 to 56 bytes and
    /// `Result<Combination>` from 56 to 64, and doubles the time of the 2-element Dempster
    /// combination (`evidence/combine/2`, 17 ns to 35 ns). Keep new variants smaller.
    #[test]
    #[cfg(target_pointer_width = "64")]
    fn the_error_stays_small() {
        assert_eq!(core::mem::size_of::<EvidenceError>(), 48);
        assert_eq!(
            core::mem::size_of::<Result<crate::Combination>>(),
            core::mem::size_of::<crate::Combination>()
        );
    }
}
