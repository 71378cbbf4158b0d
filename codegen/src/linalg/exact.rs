//! Exact backend: matrices over [`RationalFunction`] (the field Q(params)).
//!
//! Elimination is Gauss–Jordan over the field with the generic-nonzero rule:
//! a pivot is usable when it is not identically zero. Every pivot the
//! backend divides by is recorded: its numerator and denominator are split
//! into pairwise coprime squarefree factors and kept in
//! [`ExactBackend::conditions`] — the formula derived is valid wherever none
//! of them vanishes. Among the usable pivots of a column the smallest one
//! (fewest terms, then lowest degree, then first row) is taken, which keeps
//! both the expressions and the conditions small and makes the choice
//! deterministic.
//!
//! Fraction-free (Bareiss) elimination was not used: the matrices of the
//! recursion are at most n×n with n ≤ 6 and their entries are rational
//! functions already, and canonical cancellation after each step keeps the
//! entries as small as the Bareiss determinants would be.
//!
//! ```
//! use polesynth::algebra::Ring;
//! use polesynth::linalg::{exact::ExactBackend, Backend};
//! let ring = Ring::new(&["a", "h"]).unwrap();
//! let mut be = ExactBackend::new(&ring);
//! let b = be.parse_matrix(&[&["1"], &["a*h"], &["h"]]).unwrap();
//! let (p, p_semi) = be.annihilator(&b).unwrap();
//! let zero = be.mul(&p, &b);
//! assert!((0..2).all(|i| be.entry(&zero, i, 0).is_zero()));
//! assert_eq!(be.mul(&p, &p_semi), be.identity(2));
//! ```

use super::{Backend, RankDeficient};
use crate::algebra::{add_to_basis, AlgebraError, Poly, RationalFunction, Ring};
use std::sync::Arc;

/// A dense matrix of rational functions, row-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExactMatrix {
    rows: usize,
    cols: usize,
    data: Vec<RationalFunction>,
}

impl ExactMatrix {
    pub fn rows(&self) -> usize {
        self.rows
    }

    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Entry `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> &RationalFunction {
        &self.data[i * self.cols + j]
    }

    fn get_mut(&mut self, i: usize, j: usize) -> &mut RationalFunction {
        &mut self.data[i * self.cols + j]
    }

    fn swap_rows(&mut self, a: usize, b: usize) {
        if a != b {
            for j in 0..self.cols {
                self.data.swap(a * self.cols + j, b * self.cols + j);
            }
        }
    }
}

/// The exact backend: owns the ring and the recorded validity conditions.
///
/// # Panics
/// The [`Backend`] methods are infallible by signature; they panic if given
/// entries from another ring (`from_fn`) or if an exponent overflows the
/// ring's field width — both contract violations, not data errors. Use
/// [`ExactBackend::parse_matrix`] to build matrices from user text.
#[derive(Clone, Debug)]
pub struct ExactBackend {
    ring: Arc<Ring>,
    conditions: Vec<Poly>,
}

const OVERFLOW: &str = "exponent overflow in exact matrix arithmetic";

impl ExactBackend {
    pub fn new(ring: &Arc<Ring>) -> ExactBackend {
        ExactBackend {
            ring: ring.clone(),
            conditions: Vec::new(),
        }
    }

    pub fn ring(&self) -> &Arc<Ring> {
        &self.ring
    }

    /// Pairwise coprime squarefree polynomials, sorted, that must all be
    /// nonzero for the results computed so far to hold (pivots and their
    /// denominators).
    pub fn conditions(&self) -> &[Poly] {
        &self.conditions
    }

    /// Adds the factors of a rational function's numerator and denominator
    /// to the conditions (e.g. denominators of the final formulas).
    pub fn record(&mut self, f: &RationalFunction) {
        add_to_basis(&mut self.conditions, f.numer());
        add_to_basis(&mut self.conditions, f.denom());
    }

    /// A matrix from rows of expression strings (DESIGN.md §4 syntax).
    pub fn parse_matrix<S: AsRef<str>>(&self, rows: &[&[S]]) -> Result<ExactMatrix, AlgebraError> {
        let cols = rows.first().map_or(0, |r| r.len());
        let mut data = Vec::with_capacity(rows.len() * cols);
        for r in rows {
            if r.len() != cols {
                return Err(AlgebraError::Arity {
                    expected: cols,
                    got: r.len(),
                });
            }
            for s in r.iter() {
                data.push(RationalFunction::parse(&self.ring, s.as_ref())?);
            }
        }
        Ok(ExactMatrix {
            rows: rows.len(),
            cols,
            data,
        })
    }

    /// Reduced row echelon form and the pivot columns.
    fn rref(&mut self, m: &ExactMatrix) -> (ExactMatrix, Vec<usize>) {
        let mut a = m.clone();
        let mut pivots = Vec::new();
        let mut row = 0;
        for col in 0..a.cols {
            if row == a.rows {
                break;
            }
            let size = |f: &RationalFunction| {
                (
                    f.numer().nterms() + f.denom().nterms(),
                    f.numer().total_degree().unwrap_or(0) + f.denom().total_degree().unwrap_or(0),
                )
            };
            let Some(pr) = (row..a.rows)
                .filter(|&r| !a.get(r, col).is_zero())
                .min_by_key(|&r| (size(a.get(r, col)), r))
            else {
                continue;
            };
            a.swap_rows(row, pr);
            let piv = a.get(row, col).clone();
            self.record(&piv);
            let inv = piv.inv().expect("pivot is nonzero");
            for j in col..a.cols {
                let v = a.get(row, j).mul_u(&inv).expect(OVERFLOW);
                *a.get_mut(row, j) = v;
            }
            for r in 0..a.rows {
                let f = a.get(r, col).clone();
                if r == row || f.is_zero() {
                    continue;
                }
                for j in col..a.cols {
                    let t = f.mul_u(a.get(row, j)).expect(OVERFLOW);
                    let v = a.get(r, j).add_u(&-&t);
                    *a.get_mut(r, j) = v;
                }
            }
            pivots.push(col);
            row += 1;
        }
        (a, pivots)
    }

    /// The inverse of a square matrix (pivots recorded as conditions).
    pub fn inverse(&mut self, a: &ExactMatrix) -> Result<ExactMatrix, RankDeficient> {
        let n = a.rows;
        if a.cols != n {
            let rank = self.rank(a);
            return Err(RankDeficient {
                shape: (a.rows, a.cols),
                rank,
            });
        }
        let zero = RationalFunction::zero(&self.ring);
        let one = RationalFunction::one(&self.ring);
        let aug = self.from_fn(n, 2 * n, &mut |i, j| {
            if j < n {
                a.get(i, j).clone()
            } else if j - n == i {
                one.clone()
            } else {
                zero.clone()
            }
        });
        let (r, piv) = self.rref(&aug);
        if piv.len() < n || piv[n - 1] >= n {
            let rank = piv.iter().filter(|&&c| c < n).count();
            return Err(RankDeficient {
                shape: (n, n),
                rank,
            });
        }
        Ok(self.from_fn(n, n, &mut |i, j| r.get(i, n + j).clone()))
    }

    /// Multiplies each row by the lcm of its denominators, so that the
    /// annihilator has polynomial entries (P·B = 0 is unaffected).
    fn clear_row_denominators(&self, m: &mut ExactMatrix) {
        for i in 0..m.rows {
            let mut l = Poly::one(&self.ring);
            for j in 0..m.cols {
                let d = m.get(i, j).denom();
                let g = l.gcd(d).expect("same ring");
                l = l
                    .try_mul(&d.try_div_exact(&g).expect("gcd divides"))
                    .expect(OVERFLOW);
            }
            let lf = RationalFunction::from_poly(&l);
            for j in 0..m.cols {
                let v = m.get(i, j).mul_u(&lf).expect(OVERFLOW);
                *m.get_mut(i, j) = v;
            }
        }
    }
}

impl Backend for ExactBackend {
    type Scalar = RationalFunction;
    type Matrix = ExactMatrix;

    fn zero(&self) -> RationalFunction {
        RationalFunction::zero(&self.ring)
    }

    fn neg(&self, a: &RationalFunction) -> RationalFunction {
        -a
    }

    fn from_fn(
        &self,
        rows: usize,
        cols: usize,
        f: &mut dyn FnMut(usize, usize) -> RationalFunction,
    ) -> ExactMatrix {
        let mut data = Vec::with_capacity(rows * cols);
        for i in 0..rows {
            for j in 0..cols {
                let v = f(i, j);
                assert!(
                    v.ring() == &self.ring || **v.ring() == *self.ring,
                    "matrix entry from another ring"
                );
                data.push(v);
            }
        }
        ExactMatrix { rows, cols, data }
    }

    fn shape(&self, m: &ExactMatrix) -> (usize, usize) {
        (m.rows, m.cols)
    }

    fn entry(&self, m: &ExactMatrix, i: usize, j: usize) -> RationalFunction {
        m.get(i, j).clone()
    }

    fn identity(&self, n: usize) -> ExactMatrix {
        let (zero, one) = (self.zero(), RationalFunction::one(&self.ring));
        self.from_fn(n, n, &mut |i, j| {
            if i == j {
                one.clone()
            } else {
                zero.clone()
            }
        })
    }

    fn mul(&self, a: &ExactMatrix, b: &ExactMatrix) -> ExactMatrix {
        assert_eq!(a.cols, b.rows, "matrix product shapes");
        self.from_fn(a.rows, b.cols, &mut |i, j| {
            (0..a.cols).fold(RationalFunction::zero(&self.ring), |s, k| {
                s.add_u(&a.get(i, k).mul_u(b.get(k, j)).expect(OVERFLOW))
            })
        })
    }

    fn add(&self, a: &ExactMatrix, b: &ExactMatrix) -> ExactMatrix {
        assert_eq!((a.rows, a.cols), (b.rows, b.cols), "matrix sum shapes");
        self.from_fn(a.rows, a.cols, &mut |i, j| a.get(i, j).add_u(b.get(i, j)))
    }

    fn sub(&self, a: &ExactMatrix, b: &ExactMatrix) -> ExactMatrix {
        assert_eq!(
            (a.rows, a.cols),
            (b.rows, b.cols),
            "matrix difference shapes"
        );
        self.from_fn(a.rows, a.cols, &mut |i, j| a.get(i, j).add_u(&-b.get(i, j)))
    }

    fn transpose(&self, a: &ExactMatrix) -> ExactMatrix {
        self.from_fn(a.cols, a.rows, &mut |i, j| a.get(j, i).clone())
    }

    fn rank(&mut self, a: &ExactMatrix) -> usize {
        self.rref(a).1.len()
    }

    fn annihilator(
        &mut self,
        b: &ExactMatrix,
    ) -> Result<(ExactMatrix, ExactMatrix), RankDeficient> {
        let (r, c) = (b.rows, b.cols);
        // Left null space of b = right null space of bᵀ, read off its RREF.
        let bt = self.transpose(b);
        let (red, piv) = self.rref(&bt);
        if piv.len() < c {
            return Err(RankDeficient {
                shape: (r, c),
                rank: piv.len(),
            });
        }
        let free: Vec<usize> = (0..r).filter(|j| !piv.contains(j)).collect();
        let zero = self.zero();
        let mut p = self.from_fn(free.len(), r, &mut |_, _| zero.clone());
        for (k, &f) in free.iter().enumerate() {
            *p.get_mut(k, f) = RationalFunction::one(&self.ring);
            for (i, &pc) in piv.iter().enumerate() {
                *p.get_mut(k, pc) = -red.get(i, f);
            }
        }
        self.clear_row_denominators(&mut p);
        // The semi-inverse must be Moore–Penrose (DESIGN.md §3), not Pᵀ.
        let pt = self.transpose(&p);
        let gram = self.mul(&p, &pt);
        let gi = self.inverse(&gram)?;
        let semi = self.mul(&pt, &gi);
        Ok((p, semi))
    }

    fn pseudo_inverse(&mut self, b: &ExactMatrix) -> Result<ExactMatrix, RankDeficient> {
        let bt = self.transpose(b);
        let fail = |e: RankDeficient| RankDeficient {
            shape: (b.rows, b.cols),
            rank: e.rank,
        };
        if b.rows >= b.cols {
            let g = self.mul(&bt, b);
            let gi = self.inverse(&g).map_err(fail)?;
            Ok(self.mul(&gi, &bt))
        } else {
            let g = self.mul(b, &bt);
            let gi = self.inverse(&g).map_err(fail)?;
            Ok(self.mul(&bt, &gi))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> ExactBackend {
        ExactBackend::new(&Ring::new(&["a13", "a24", "a31", "a42", "h"]).unwrap())
    }

    fn is_zero(be: &ExactBackend, m: &ExactMatrix) -> bool {
        let (r, c) = be.shape(m);
        (0..r).all(|i| (0..c).all(|j| m.get(i, j).is_zero()))
    }

    #[test]
    fn inverse_times_a_is_identity_and_pivots_are_recorded() {
        let mut be = setup();
        let a = be
            .parse_matrix(&[
                &["a13", "h", "1"],
                &["0", "a24*h", "1/h"],
                &["1", "0", "a31 - h"],
            ])
            .unwrap();
        let ai = be.inverse(&a).unwrap();
        assert_eq!(be.mul(&ai, &a), be.identity(3));
        assert_eq!(be.mul(&a, &ai), be.identity(3));
        // det(a) (up to the h factors) must be among the conditions.
        let shown: Vec<String> = be.conditions().iter().map(|p| p.to_string()).collect();
        assert!(shown.contains(&"h".to_string()), "{shown:?}");
        let singular = be
            .parse_matrix(&[&["h", "a13"], &["2*h", "2*a13"]])
            .unwrap();
        assert_eq!(
            be.inverse(&singular),
            Err(RankDeficient {
                shape: (2, 2),
                rank: 1
            })
        );
        assert_eq!(be.rank(&singular), 1);
    }

    #[test]
    fn annihilator_and_semi_inverse() {
        let mut be = setup();
        let b = be
            .parse_matrix(&[&["1", "0"], &["h", "a13"], &["a31*h", "1"], &["0", "a42*h"]])
            .unwrap();
        let (p, ps) = be.annihilator(&b).unwrap();
        assert_eq!(be.shape(&p), (2, 4));
        assert!(is_zero(&be, &be.mul(&p, &b)));
        assert_eq!(be.mul(&p, &ps), be.identity(2));
        assert_eq!(be.rank(&p), 2);
        // Moore–Penrose: P⁻ P is symmetric (Pᵀ alone would not give P P⁻ = I
        // for this non-orthonormal P).
        let proj = be.mul(&ps, &p);
        assert_eq!(be.transpose(&proj), proj);
        assert_ne!(be.mul(&p, &be.transpose(&p)), be.identity(2));
        let deficient = be
            .parse_matrix(&[&["1", "2"], &["h", "2*h"], &["0", "0"]])
            .unwrap();
        assert!(be.annihilator(&deficient).is_err());
    }

    #[test]
    fn pseudo_inverse_identities() {
        let mut be = setup();
        for rows in [
            vec![vec!["1", "a13"], vec!["h", "0"], vec!["a42", "h^2"]],
            vec![vec!["1", "h", "a24"], vec!["0", "a31", "1"]],
        ] {
            let rows: Vec<&[&str]> = rows.iter().map(|r| r.as_slice()).collect();
            let b = be.parse_matrix(&rows).unwrap();
            let bp = be.pseudo_inverse(&b).unwrap();
            let bbp = be.mul(&b, &bp);
            let bpb = be.mul(&bp, &b);
            assert_eq!(be.mul(&bbp, &b), b);
            assert_eq!(be.mul(&bpb, &bp), bp);
            assert_eq!(be.transpose(&bbp), bbp);
            assert_eq!(be.transpose(&bpb), bpb);
        }
    }

    #[test]
    fn ackermann_deadbeat_roll_yaw_is_nilpotent() {
        // Observer gain for eig(A + L C) = {0,0,0,0} by Ackermann's formula:
        // L = −A⁴ O⁻¹ e₄; then (A + L C)⁴ = 0 exactly and l1 = −trace(A) = −4.
        let mut be = setup();
        let a = be
            .parse_matrix(&[
                &["1", "h", "a13*h", "0"],
                &["0", "1", "0", "a24*h"],
                &["a31*h", "0", "1", "h"],
                &["0", "a42*h", "0", "1"],
            ])
            .unwrap();
        let c = be.parse_matrix(&[&["1", "0", "0", "0"]]).unwrap();
        let mut rows = vec![c.clone()];
        for _ in 1..4 {
            let last = rows.last().unwrap().clone();
            rows.push(be.mul(&last, &a));
        }
        let o = be.from_fn(4, 4, &mut |i, j| rows[i].get(0, j).clone());
        let oi = be.inverse(&o).unwrap();
        let a2 = be.mul(&a, &a);
        let a4 = be.mul(&a2, &a2);
        let e4 = be.from_fn(4, 1, &mut |i, _| {
            RationalFunction::constant(be.ring(), i32::from(i == 3))
        });
        let l = be.mul(&be.mul(&a4, &oi), &e4);
        let l = be.from_fn(4, 1, &mut |i, _| -l.get(i, 0));
        assert_eq!(l.get(0, 0).to_string(), "-4");
        let closed = be.add(&a, &be.mul(&l, &c));
        let c2 = be.mul(&closed, &closed);
        assert!(is_zero(&be, &be.mul(&c2, &c2)));
        assert!(!be.conditions().is_empty());
    }
}
