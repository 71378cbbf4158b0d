//! The arithmetic an observer runs in: one recursion, three number types.
//!
//! [`Scalar`] is the little the observer and the linear plant need — ring
//! operations and conversions. It is implemented for
//!
//! * `f64` — flight-software double precision;
//! * `f32` — single precision: gains, model and state all rounded to f32, as a
//!   float-only flight computer would hold them;
//! * [`rug::Rational`] — exact: no rounding anywhere, the proof that a design
//!   is deadbeat (the error is exactly zero after n steps).
//!
//! Conversions from exact values round to nearest (f64: correctly rounded via
//! [`to_f64_nearest`]; f32: the f64 nearest, then the f32 nearest to that —
//! a double rounding that can differ from the nearest f32 by one ulp in a
//! tie, far below anything the simulation shows).

use crate::linalg::scalar::to_f64_nearest;
use rug::Rational;
use std::fmt;

/// The operations of one observer step, over some number type.
pub trait Scalar: Clone + fmt::Debug {
    /// Short name for output (`"f64"`, `"f32"`, `"exact"`).
    const NAME: &'static str;
    /// Whether the arithmetic is exact (no rounding).
    const EXACT: bool;
    /// Nearest value to an exact rational.
    fn from_rational(q: &Rational) -> Self;
    /// The value of an f64 (exact for `f64` and `Rational`, rounded for `f32`).
    fn from_f64(x: f64) -> Self;
    fn zero() -> Self;
    fn add(&self, other: &Self) -> Self;
    fn sub(&self, other: &Self) -> Self;
    fn mul(&self, other: &Self) -> Self;
    /// The nearest f64, for output and plots.
    fn to_f64(&self) -> f64;
    /// Whether this is exactly zero.
    fn is_zero(&self) -> bool;
    /// The exact value (every finite float is a rational; a non-finite one
    /// maps to zero, so check [`Scalar::to_f64`] first).
    fn to_rational(&self) -> Rational;
}

impl Scalar for f64 {
    const NAME: &'static str = "f64";
    const EXACT: bool = false;
    fn from_rational(q: &Rational) -> Self {
        to_f64_nearest(q)
    }
    fn from_f64(x: f64) -> Self {
        x
    }
    fn zero() -> Self {
        0.0
    }
    fn add(&self, o: &Self) -> Self {
        self + o
    }
    fn sub(&self, o: &Self) -> Self {
        self - o
    }
    fn mul(&self, o: &Self) -> Self {
        self * o
    }
    fn to_f64(&self) -> f64 {
        *self
    }
    fn is_zero(&self) -> bool {
        *self == 0.0
    }
    fn to_rational(&self) -> Rational {
        Rational::from_f64(*self).unwrap_or_default()
    }
}

impl Scalar for f32 {
    const NAME: &'static str = "f32";
    const EXACT: bool = false;
    fn from_rational(q: &Rational) -> Self {
        to_f64_nearest(q) as f32
    }
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    fn zero() -> Self {
        0.0
    }
    fn add(&self, o: &Self) -> Self {
        self + o
    }
    fn sub(&self, o: &Self) -> Self {
        self - o
    }
    fn mul(&self, o: &Self) -> Self {
        self * o
    }
    fn to_f64(&self) -> f64 {
        f64::from(*self)
    }
    fn is_zero(&self) -> bool {
        *self == 0.0
    }
    fn to_rational(&self) -> Rational {
        Rational::from_f64(f64::from(*self)).unwrap_or_default()
    }
}

impl Scalar for Rational {
    const NAME: &'static str = "exact";
    const EXACT: bool = true;
    fn from_rational(q: &Rational) -> Self {
        q.clone()
    }
    fn from_f64(x: f64) -> Self {
        // Non-finite values never reach the simulator (inputs are exact or
        // verified gains); zero is the harmless fallback.
        Rational::from_f64(x).unwrap_or_default()
    }
    fn zero() -> Self {
        Rational::new()
    }
    fn add(&self, o: &Self) -> Self {
        Rational::from(self + o)
    }
    fn sub(&self, o: &Self) -> Self {
        Rational::from(self - o)
    }
    fn mul(&self, o: &Self) -> Self {
        Rational::from(self * o)
    }
    fn to_f64(&self) -> f64 {
        to_f64_nearest(self)
    }
    fn is_zero(&self) -> bool {
        *self == 0
    }
    fn to_rational(&self) -> Rational {
        self.clone()
    }
}

/// A dense row-major matrix over `S`.
pub type Mat<S> = Vec<Vec<S>>;

/// `M v`, summing left to right (the order matters for the float results
/// and is kept fixed so runs are reproducible bit for bit).
pub fn mat_vec<S: Scalar>(m: &Mat<S>, v: &[S]) -> Vec<S> {
    m.iter()
        .map(|row| {
            row.iter()
                .zip(v)
                .fold(S::zero(), |acc, (a, x)| acc.add(&a.mul(x)))
        })
        .collect()
}

/// Converts an exact matrix to `S`, entry by entry (nearest).
pub fn convert<S: Scalar>(m: &[Vec<Rational>]) -> Mat<S> {
    m.iter()
        .map(|row| row.iter().map(S::from_rational).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_round_to_nearest() {
        let third = Rational::from((1, 3));
        assert_eq!(<f64 as Scalar>::from_rational(&third), 1.0 / 3.0);
        assert_eq!(<f32 as Scalar>::from_rational(&third), 1.0f32 / 3.0);
        assert_eq!(<Rational as Scalar>::from_rational(&third), third);
    }

    #[test]
    fn mat_vec_is_exact_over_rationals() {
        let m: Mat<Rational> = vec![
            vec![Rational::from((1, 3)), Rational::from(1)],
            vec![Rational::from(0), Rational::from((2, 7))],
        ];
        let v = vec![Rational::from(3), Rational::from(7)];
        assert_eq!(mat_vec(&m, &v), vec![Rational::from(8), Rational::from(2)]);
    }
}
