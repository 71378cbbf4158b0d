//! Gain functions emitted by `polesynth generate` from the specs it was given.
//!
//! This crate is checked in: reviewers see formula changes as diffs of its
//! sources. It is `no_std` and has no dependencies, so flight software can
//! vendor it as it is. Every generated function returns its gain or a
//! [`GainError`]; on error the caller's previous gain stays in force.
#![no_std]
#![forbid(unsafe_code)]

// Generated modules keep prettyplease's layout, byte for byte, so that
// `polesynth generate --check` and `cargo fmt --check` agree.
#[rustfmt::skip]
pub mod pitch;
#[rustfmt::skip]
pub mod roll_yaw;

/// Why a generated gain function refused its inputs.
///
/// The numeric codes are the negative return values of the C functions in
/// `generated/c/`, so Rust and C report failures identically.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GainError {
    /// An input was NaN or infinite, or a gain entry overflowed to ±∞
    /// (the formula's result is not representable at these inputs).
    NonFinite,
    /// Validity condition `index` (numbered from 0 in the function's
    /// documentation) is too close to zero for the formula to hold.
    Condition(u16),
    /// The running error bound computed with the result does not prove
    /// the accuracy the function's documentation states (the inputs are
    /// too close to a cancellation, or intermediate values under- or
    /// overflow).
    Inaccurate,
    /// An input of a fast path over the envelope (`<set>_envelope`) lies
    /// outside the box its certificate covers, or is NaN.
    OutsideEnvelope,
}

impl GainError {
    /// The C return code: −1 for non-finite input, −(2 + index) for a
    /// condition (index ≤ 32764), −32767 for an unproved accuracy, −32768
    /// for an input outside a fast path's box — every code fits a 16-bit
    /// `int`.
    pub const fn code(self) -> i32 {
        match self {
            GainError::NonFinite => -1,
            GainError::Condition(i) => -2 - i as i32,
            GainError::Inaccurate => -32767,
            GainError::OutsideEnvelope => -32768,
        }
    }

    /// The error for a C return code, if it is one.
    pub const fn from_code(code: i32) -> Option<GainError> {
        match code {
            -1 => Some(GainError::NonFinite),
            -32767 => Some(GainError::Inaccurate),
            -32768 => Some(GainError::OutsideEnvelope),
            c if c <= -2 && c >= -2 - 32764 => Some(GainError::Condition((-2 - c) as u16)),
            _ => None,
        }
    }
}

impl core::fmt::Display for GainError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            GainError::NonFinite => {
                f.write_str("an input is NaN or infinite, or the gain overflowed")
            }
            GainError::Condition(i) => write!(f, "validity condition {i} is too close to zero"),
            GainError::Inaccurate => {
                f.write_str("the error bound does not prove the stated accuracy")
            }
            GainError::OutsideEnvelope => {
                f.write_str("an input lies outside the certified envelope, or is NaN")
            }
        }
    }
}

/// So that `?` converts it into `Box<dyn Error>` (and any other error type
/// built on `core::error::Error`), with or without `std`.
impl core::error::Error for GainError {}

#[cfg(test)]
mod tests {
    use super::GainError;

    #[test]
    fn codes_are_negative_distinct_and_invertible() {
        let mut seen = [0i32; 65];
        let errors = [
            GainError::NonFinite,
            GainError::Inaccurate,
            GainError::OutsideEnvelope,
        ]
        .into_iter()
        .chain((0..62).map(GainError::Condition));
        for (k, e) in errors.enumerate() {
            let c = e.code();
            assert!(c < 0);
            assert!(!seen[..k].contains(&c));
            seen[k] = c;
            assert_eq!(GainError::from_code(c), Some(e));
        }
        assert_eq!(GainError::from_code(0), None);
        // The last condition code and the inaccurate code stay apart, and
        // every code fits a 16-bit int.
        assert_eq!(
            GainError::from_code(-32766),
            Some(GainError::Condition(32764))
        );
        assert_eq!(GainError::from_code(-32767), Some(GainError::Inaccurate));
        assert_eq!(
            GainError::from_code(-32768),
            Some(GainError::OutsideEnvelope)
        );
        assert_eq!(GainError::from_code(-32769), None);
        assert_eq!(GainError::from_code(1), None);
    }
}
