//! Where an observer's gain comes from.
//!
//! * [`exact_gain`]: the decomposition run with the exact backend at
//!   rational parameter values — rational annihilators and the
//!   Moore–Penrose semi-inverse over Q, no rounding at all. This is the
//!   gain of `polesynth derive` evaluated at the values, obtained without
//!   the symbolic detour (the ring has no variables).
//! * [`float_gain`]: `polesynth place`'s verified f64 gain.
//!
//! The generated functions (`polesynth-generated`) give the same f64 gains;
//! the tests package checks that on the simulation itself.

use crate::epp::PoleBlock;
use crate::linalg::q::QMatrix;
use crate::place::{self, PlaceError};
use crate::system::ExactSystem;
use rug::Rational;

pub use crate::place::exact_gain;

/// The verified f64 gain of `polesynth place`, as a matrix of f64.
pub fn float_gain(
    sys: &ExactSystem,
    poles: &[PoleBlock<Rational>],
) -> Result<Vec<Vec<f64>>, PlaceError> {
    let p = place::place(sys, poles)?;
    Ok((0..p.gain.nrows())
        .map(|i| (0..p.gain.ncols()).map(|j| p.gain[(i, j)]).collect())
        .collect())
}

/// An f64 matrix taken exactly as rationals.
pub fn exact_from_f64(m: &[Vec<f64>]) -> QMatrix {
    m.iter()
        .map(|row| {
            row.iter()
                .map(|&x| Rational::from_f64(x).unwrap_or_default())
                .collect()
        })
        .collect()
}
