//! The rational-polynomial engine: expressions, sparse multivariate
//! polynomials over Q, their gcd, and rational functions in canonical form.
//!
//! * [`Ring`] — the ordered variables; every [`Poly`] and
//!   [`RationalFunction`] carries one, and values from different rings never
//!   mix (the fallible operations return [`AlgebraError::RingMismatch`]).
//! * [`Poly`] — a sparse polynomial over Q: integer coefficients over one
//!   positive common denominator, terms sorted in graded lexicographic order.
//! * [`gcd()`](Poly::gcd) — modular gcds over word-size primes, Brown's
//!   dense interpolation or Zippel's sparse one by a cost model, certified
//!   by exact trial division.
//! * [`RationalFunction`] — `c · num / den` in canonical form.
//!
//! See `docs/engine.md` for the design and the measurements behind it.
//!
//! ```
//! use polesynth::algebra::{Ring, RationalFunction};
//! let ring = Ring::new(&["a", "h"]).unwrap();
//! let f = RationalFunction::parse(&ring, "(a^2*h - h)/(2*a*h + 2*h)").unwrap();
//! assert_eq!(f.to_string(), "1/2*a - 1/2");
//! ```

#[doc(hidden)]
pub mod bench_inputs;
pub mod budget;
pub mod expr;
mod factor;
mod finite_field;
mod gcd;
mod modgcd;
mod poly;
mod print;
mod rational;
mod ring;
mod ring_change;
pub(crate) mod splitmix;
mod zippel;

#[cfg(test)]
pub(crate) mod tests;

pub use factor::{FactoredQuotient, Factorization};
pub use gcd::coprime_squarefree_basis;
pub use poly::Poly;
pub use rational::RationalFunction;
pub use ring::{Ring, MAX_VARS, NARROW_VARS};
pub use ring_change::factor_multiplicities;

use std::fmt;

/// What can go wrong in the engine. Bad input is always one of these, never
/// a panic.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AlgebraError {
    /// Two operands belong to different rings.
    RingMismatch,
    /// Division by the zero polynomial / rational function.
    DivisionByZero,
    /// An exact division that does not divide.
    NotExact,
    /// An exponent exceeds the ring's field width (see [`Ring::max_exponent`]).
    ExponentOverflow,
    /// More variables than [`MAX_VARS`].
    TooManyVariables(usize),
    /// A variable name that is not an identifier, or a duplicate.
    BadVariable(String),
    /// A symbol that is not a variable of the ring.
    UnknownSymbol(String),
    /// A divisor that must be univariate in the given variable is not.
    NotUnivariate,
    /// An evaluation point with the wrong number of coordinates.
    Arity { expected: usize, got: usize },
    /// Unparsable expression text.
    Parse(expr::ParseError),
}

impl fmt::Display for AlgebraError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AlgebraError::RingMismatch => write!(f, "operands belong to different rings"),
            AlgebraError::DivisionByZero => write!(f, "division by zero"),
            AlgebraError::NotExact => write!(f, "the division is not exact"),
            AlgebraError::ExponentOverflow => write!(f, "exponent too large for the ring"),
            AlgebraError::TooManyVariables(n) => {
                write!(f, "{n} variables; at most {MAX_VARS} are supported")
            }
            AlgebraError::BadVariable(v) => write!(f, "bad or duplicate variable name `{v}`"),
            AlgebraError::UnknownSymbol(s) => write!(f, "`{s}` is not a variable of the ring"),
            AlgebraError::NotUnivariate => {
                write!(f, "divisor is not univariate in the main variable")
            }
            AlgebraError::Arity { expected, got } => {
                write!(f, "expected {expected} values, got {got}")
            }
            AlgebraError::Parse(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for AlgebraError {}

impl From<expr::ParseError> for AlgebraError {
    fn from(e: expr::ParseError) -> Self {
        AlgebraError::Parse(e)
    }
}
