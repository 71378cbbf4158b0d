//! Matrices over the fields the pipeline computes in, one module per field:
//!
//! * [`q`] — dense matrices over Q (`rug::Rational`), for exact checks at
//!   numeric values (ranks, characteristic polynomials, null spaces);
//! * [`rational_function`] — matrices over the rational functions of a
//!   [`Ring`](crate::algebra::Ring), with the exact backend;
//! * [`float`] — f64 with nalgebra, with the floating-point backend;
//! * [`scalar`] — the scalars' crossings: Q rounded to the nearest f64, and
//!   written back exactly.
//!
//! The exact-pole-placement recursion ([`crate::epp`]) is written once,
//! against the [`Backend`] trait. Two backends implement it:
//!
//! * [`float::FloatBackend`] — f64 with nalgebra: orthonormal annihilators from
//!   the SVD, so the semi-inverse is the transpose;
//! * [`rational_function::ExactBackend`] — rational functions over Q: rational
//!   annihilators and the Moore–Penrose semi-inverse `P^T (P P^T)^{-1}`
//!   (for a single column, the elimination basis that gives the same gain),
//!   recording every pivot it divides by as a validity condition.
//!
//! docs/design.md explains why the semi-inverse must be Moore–Penrose: the
//! paper's `P^T` with a non-normalized `P` does not place the poles.

pub mod expm;
pub mod float;
pub mod q;
pub mod rational_function;
pub mod scalar;

use std::fmt;

/// A matrix that was expected to have full rank did not.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RankDeficient {
    /// Rows × columns of the matrix that lost rank.
    pub shape: (usize, usize),
    /// The rank found (numerically: with the backend's documented tolerance).
    pub rank: usize,
}

impl fmt::Display for RankDeficient {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (r, c) = self.shape;
        write!(f, "{r}×{c} matrix has rank {} < {}", self.rank, r.min(c))
    }
}

impl std::error::Error for RankDeficient {}

/// An annihilator with its semi-inverse and a left inverse of the
/// annihilated matrix, forming a dual basis: `[b⁺; P] · [b, P⁻] = I`.
#[derive(Clone, Debug, PartialEq)]
pub struct DualBasis<M> {
    /// `P`, full row rank, `P b = 0`.
    pub p: M,
    /// `P⁻`, with `P P⁻ = I` and `b⁺ P⁻ = 0`.
    pub p_semi: M,
    /// `b⁺`, with `b⁺ b = I`.
    pub b_plus: M,
}

/// The scalar and matrix operations the decomposition needs.
///
/// Methods take `&mut self` so that an exact backend can record the pivots
/// it divides by (they become the validity conditions of a closed-form gain).
pub trait Backend {
    type Scalar: Clone + fmt::Debug;
    type Matrix: Clone + fmt::Debug;

    fn zero(&self) -> Self::Scalar;
    fn neg(&self, a: &Self::Scalar) -> Self::Scalar;

    /// An `rows × cols` matrix with entries `f(i, j)`.
    // The backend is the context (an exact backend owns the polynomial ring
    // its scalars live in), so this constructor takes `self`.
    #[allow(clippy::wrong_self_convention)]
    fn from_fn(
        &self,
        rows: usize,
        cols: usize,
        f: &mut dyn FnMut(usize, usize) -> Self::Scalar,
    ) -> Self::Matrix;
    fn shape(&self, m: &Self::Matrix) -> (usize, usize);
    fn entry(&self, m: &Self::Matrix, i: usize, j: usize) -> Self::Scalar;

    fn identity(&self, n: usize) -> Self::Matrix;
    fn mul(&self, a: &Self::Matrix, b: &Self::Matrix) -> Self::Matrix;
    fn add(&self, a: &Self::Matrix, b: &Self::Matrix) -> Self::Matrix;
    fn sub(&self, a: &Self::Matrix, b: &Self::Matrix) -> Self::Matrix;
    fn transpose(&self, a: &Self::Matrix) -> Self::Matrix;

    /// Rank of `a` (generic rank for the exact backend: a pivot counts when it
    /// is not identically zero, and it is recorded as a condition).
    fn rank(&mut self, a: &Self::Matrix) -> usize;

    /// A full-row-rank left annihilator `P` of the full-column-rank `b`
    /// (`P b = 0`, `P` has `rows(b) − cols(b)` rows), its semi-inverse `P⁻`
    /// and a left inverse `b⁺` of `b` that form a dual basis:
    /// `[b⁺; P] · [b, P⁻] = I`, i.e. `b⁺ b = I`, `P P⁻ = I`, `b⁺ P⁻ = 0`,
    /// `P b = 0` — which is all the recursion uses. The Moore–Penrose pair
    /// (`b⁺ = (bᵀb)⁻¹bᵀ`, `P⁻ = Pᵀ(PPᵀ)⁻¹`) is one such basis; `Pᵀ` with a
    /// non-orthonormal `P` is not (docs/design.md).
    fn annihilator(&mut self, b: &Self::Matrix) -> Result<DualBasis<Self::Matrix>, RankDeficient>;

    /// A rank factorization `b = U W` for a `b` of rank `r` below its column
    /// count: `U` (`rows × r`) of full column rank, `W` (`r × cols`) of full
    /// row rank, and `W⁺ = Wᵀ(WWᵀ)⁻¹`. Returns `(U, W, W⁺)`.
    fn compress(&mut self, b: &Self::Matrix) -> (Self::Matrix, Self::Matrix, Self::Matrix);

    /// The Moore–Penrose inverse of a full-rank `b`: `(bᵀb)⁻¹bᵀ` when `b` is
    /// tall, `bᵀ(bbᵀ)⁻¹` when it is wide.
    fn pseudo_inverse(&mut self, b: &Self::Matrix) -> Result<Self::Matrix, RankDeficient>;
}
