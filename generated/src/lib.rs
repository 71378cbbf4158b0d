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
pub mod altitude_loop;
#[rustfmt::skip]
pub mod pitch;
#[rustfmt::skip]
pub mod roll_yaw;

/// Why a generated gain function refused its inputs.
///
/// The numeric codes are the negative return values of the C functions in
/// `generated/c/`, so Rust and C report failures identically; each unit's
/// header lists its codes with the action the caller should take.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GainError {
    /// An input was NaN or infinite.
    NonFiniteInput,
    /// Every input was finite, but a result (a gain entry or an updated
    /// state) overflowed to ±∞: it is not representable at these inputs.
    Overflow,
    /// Validity condition `index` of the unit (numbered from 0 in its
    /// header, the same number in every function that tests that factor)
    /// is too close to zero for the formula to hold.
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
    /// The C return code: −1 for a non-finite input, −2 for an overflowed
    /// result, −(3 + index) for a condition (index ≤ 32763), −32767 for an
    /// unproved accuracy, −32768 for an input outside a fast path's box —
    /// every code fits a 16-bit `int`.
    pub const fn code(self) -> i32 {
        match self {
            GainError::NonFiniteInput => -1,
            GainError::Overflow => -2,
            GainError::Condition(i) => -3 - i as i32,
            GainError::Inaccurate => -32767,
            GainError::OutsideEnvelope => -32768,
        }
    }

    /// The error for a C return code, if it is one.
    pub const fn from_code(code: i32) -> Option<GainError> {
        match code {
            -1 => Some(GainError::NonFiniteInput),
            -2 => Some(GainError::Overflow),
            -32767 => Some(GainError::Inaccurate),
            -32768 => Some(GainError::OutsideEnvelope),
            c if c <= -3 && c >= -3 - 32763 => Some(GainError::Condition((-3 - c) as u16)),
            _ => None,
        }
    }
}

impl core::fmt::Display for GainError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            GainError::NonFiniteInput => f.write_str("an input is NaN or infinite"),
            GainError::Overflow => f.write_str("a result overflowed at finite inputs"),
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
        let mut seen = [0i32; 66];
        let errors = [
            GainError::NonFiniteInput,
            GainError::Overflow,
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
            Some(GainError::Condition(32763))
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
