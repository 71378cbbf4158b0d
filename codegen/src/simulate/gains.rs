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

use crate::algebra::{RationalFunction, Ring};
use crate::epp::PoleBlock;
use crate::linalg::q::QMatrix;
use crate::linalg::rational_function::ExactBackend;
use crate::place::{self, PlaceError};
use crate::system::{self, ExactSystem};
use rug::Rational;

/// The exact gain (`L`, n×m, or `K`, m×n) placing `poles` for `sys`.
pub fn exact_gain(sys: &ExactSystem, poles: &[PoleBlock<Rational>]) -> Result<QMatrix, String> {
    system::check_levels(sys).map_err(|e| e.to_string())?;
    if place::needs_polynomial(sys, poles) {
        return place::polynomial_gain(sys, &place::charpoly_of(poles)).map_err(|e| e.to_string());
    }
    let ring = Ring::new::<&str>(&[]).map_err(|e| e.to_string())?;
    let mut be = ExactBackend::new(&ring);
    let k = |q: &Rational| RationalFunction::constant(&ring, q.clone());
    let poles: Vec<PoleBlock<RationalFunction>> = poles
        .iter()
        .map(|p| match p {
            PoleBlock::Real(r) => PoleBlock::Real(k(r)),
            PoleBlock::Pair { re, im } => PoleBlock::Pair {
                re: k(re),
                im: k(im),
            },
        })
        .collect();
    let solved = sys
        .to_backend(&be, k)
        .decompose(&mut be, &poles)
        .map_err(|e| e.to_string())?;
    if let Some(e) = be.error() {
        return Err(format!("engine: {e}"));
    }
    system::rows(&be, &solved.gain)
        .iter()
        .map(|row| {
            row.iter()
                .map(|x| x.eval_rational(&[]).map_err(|e| format!("engine: {e}")))
                .collect()
        })
        .collect()
}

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
