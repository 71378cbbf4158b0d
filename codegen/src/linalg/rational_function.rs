//! The exact backend: matrices over the field of rational functions.
//!
//! * **Rank** is generic rank: a pivot is usable when it is not identically
//!   zero. Every pivot divided by is recorded (its numerator; its
//!   denominator is a product of earlier pivots and entry denominators), so
//!   the derivation can state where its closed-form result holds.
//! * **Annihilator**: the rational left null space of `B` from the reduced
//!   row echelon form of `Bᵀ` — one row per free column, with a 1 there. For
//!   the paper's `B₁ = (h, a13 h, 0)ᵀ` this is its (19),
//!   `[[−a13, 1, 0], [0, 0, 1]]`.
//! * **Semi-inverse**: Moore–Penrose, `P⁻ = Pᵀ (P Pᵀ)⁻¹` — never `Pᵀ` alone,
//!   which is what made the paper's printed gains wrong (docs/design.md).
//!
//! Engine errors cannot come from bad input here (all entries share one
//! ring and pivots are nonzero), but an exponent can outgrow the ring's
//! packed width in a huge derivation. Such an error is *sticky*: it is kept,
//! later results are zero, and [`ExactBackend::error`] reports it, so the
//! recursion stays free of error plumbing and the caller checks once.

use super::{Backend, DualBasis, RankDeficient};
use crate::algebra::{AlgebraError, Poly, RationalFunction, Ring};
use std::cell::RefCell;
use std::sync::Arc;

/// A dense row-major matrix over rational functions.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactMatrix {
    rows: usize,
    cols: usize,
    data: Vec<RationalFunction>,
}

impl ExactMatrix {
    /// Entry `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> &RationalFunction {
        &self.data[i * self.cols + j]
    }

    /// Rows × columns.
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    /// The entries as nested rows.
    pub fn to_rows(&self) -> Vec<Vec<RationalFunction>> {
        (0..self.rows)
            .map(|i| self.data[i * self.cols..(i + 1) * self.cols].to_vec())
            .collect()
    }
}

/// Matrices over the rational functions of one [`Ring`].
#[derive(Debug)]
pub struct ExactBackend {
    ring: Arc<Ring>,
    conditions: Vec<Poly>,
    error: RefCell<Option<AlgebraError>>,
}

impl ExactBackend {
    /// A backend over `ring`.
    pub fn new(ring: &Arc<Ring>) -> Self {
        ExactBackend {
            ring: ring.clone(),
            conditions: Vec::new(),
            error: RefCell::new(None),
        }
    }

    /// The ring of the entries.
    pub fn ring(&self) -> &Arc<Ring> {
        &self.ring
    }

    /// Numerators of every pivot divided by so far, without repetitions and
    /// without constants, in the order they were met.
    pub fn conditions(&self) -> &[Poly] {
        &self.conditions
    }

    /// The first engine error met, if any (see the module docs).
    pub fn error(&self) -> Option<AlgebraError> {
        self.error.borrow().clone()
    }

    fn ok(&self, r: Result<RationalFunction, AlgebraError>) -> RationalFunction {
        r.unwrap_or_else(|e| {
            self.error.borrow_mut().get_or_insert(e);
            RationalFunction::zero(&self.ring)
        })
    }

    fn add_s(&self, a: &RationalFunction, b: &RationalFunction) -> RationalFunction {
        self.ok(a.try_add(b))
    }

    fn sub_s(&self, a: &RationalFunction, b: &RationalFunction) -> RationalFunction {
        self.ok(a.try_sub(b))
    }

    fn mul_s(&self, a: &RationalFunction, b: &RationalFunction) -> RationalFunction {
        if a.is_zero() || b.is_zero() {
            return RationalFunction::zero(&self.ring);
        }
        // Units are common (selection matrices, unit rows of annihilators);
        // the general product would cancel them with gcds.
        if b.is_constant() && b.content() == &1 {
            return a.clone();
        }
        if a.is_constant() && a.content() == &1 {
            return b.clone();
        }
        self.ok(a.try_mul(b))
    }

    fn div_s(&self, a: &RationalFunction, b: &RationalFunction) -> RationalFunction {
        self.ok(a.try_div(b))
    }

    /// `Σ xₖ yₖ`, cancelled once at the end instead of after every product
    /// and sum: the products' numerators are accumulated over a common
    /// denominator (the entries of one matrix mostly share a denominator, so
    /// the common one rarely grows), and a single gcd brings the result to
    /// canonical form. Measured on the roll/yaw derivation: the entry-wise
    /// canonical form of every partial product and sum was most of the time.
    fn dot<'a>(
        &self,
        pairs: impl Iterator<Item = (&'a RationalFunction, &'a RationalFunction)>,
    ) -> RationalFunction {
        let mut acc: Option<(Poly, Poly)> = None;
        let mut single: Option<RationalFunction> = None;
        let mut count = 0;
        for (x, y) in pairs {
            if x.is_zero() || y.is_zero() {
                continue;
            }
            count += 1;
            if count == 1 {
                single = Some(self.mul_s(x, y));
                continue;
            }
            if count == 2 {
                if let Some(first) = single.take() {
                    acc = Some((first.numer_with_content(), first.denom().clone()));
                }
            }
            let mut step = || -> Result<(Poly, Poly), AlgebraError> {
                let n = x.numer_with_content().try_mul(&y.numer_with_content())?;
                let d = x.denom().try_mul(y.denom())?;
                let (sn, sd) = acc
                    .take()
                    .unwrap_or_else(|| (Poly::zero(&self.ring), Poly::one(&self.ring)));
                if d == sd {
                    return Ok((sn.try_add(&n)?, sd));
                }
                let (sg, dg, _) = sd.gcd_cofactors(&d)?;
                Ok((
                    sn.try_mul(&dg)?.try_add(&n.try_mul(&sg)?)?,
                    sd.try_mul(&dg)?,
                ))
            };
            match step() {
                Ok(v) => acc = Some(v),
                Err(e) => {
                    self.error.borrow_mut().get_or_insert(e);
                    return RationalFunction::zero(&self.ring);
                }
            }
        }
        match (single, acc) {
            (Some(r), _) => r,
            (None, Some((n, d))) => self.ok(RationalFunction::new(&n, &d)),
            (None, None) => RationalFunction::zero(&self.ring),
        }
    }

    fn record(&mut self, pivot: &RationalFunction) {
        let p = pivot.numer().clone();
        if !p.is_constant() && !self.conditions.contains(&p) {
            self.conditions.push(p);
        }
    }

    /// Reduced row echelon form in place; returns the pivot columns.
    fn rref(&mut self, m: &mut ExactMatrix) -> Vec<usize> {
        let (rows, cols) = m.shape();
        let mut pivots = Vec::new();
        let mut r = 0;
        for c in 0..cols {
            if r == rows {
                break;
            }
            let Some(p) = (r..rows).find(|&i| !m.get(i, c).is_zero()) else {
                continue;
            };
            if p != r {
                for j in 0..cols {
                    m.data.swap(p * cols + j, r * cols + j);
                }
            }
            let pivot = m.get(r, c).clone();
            self.record(&pivot);
            for j in c..cols {
                let v = self.div_s(m.get(r, j), &pivot);
                m.data[r * cols + j] = v;
            }
            for i in 0..rows {
                if i == r || m.get(i, c).is_zero() {
                    continue;
                }
                let f = m.get(i, c).clone();
                for j in c..cols {
                    let v = self.sub_s(m.get(i, j), &self.mul_s(&f, m.get(r, j)));
                    m.data[i * cols + j] = v;
                }
            }
            pivots.push(c);
            r += 1;
        }
        pivots
    }

    /// The dual basis of a single column `b` by elimination on its first
    /// nonzero entry `b_i`: `b⁺ = e_iᵀ / b_i`, `P` has the rows
    /// `e_j − (b_j / b_i) e_i` for `j ≠ i` (the paper's (15), (19), (23)), and
    /// `P⁻` selects the coordinates `j ≠ i`. Then `[b⁺; P][b, P⁻] = I`.
    ///
    /// With one column the decomposition's gain is unique (it is the gain
    /// for the requested spectrum), so this basis gives exactly the gain of
    /// the Moore–Penrose one — the test suite checks it against Ackermann's
    /// formula identically — without the sums of squares `bᵀb` and `PPᵀ`
    /// that the Moore–Penrose pair divides by and that cancel at the end.
    /// Measured side by side (`derive_timing`, same machine state): roll/yaw
    /// deadbeat 1.5 ms against 3.0 ms with the Moore–Penrose pair, the
    /// physical-parameter spec 7.3 ms against 11.9 ms.
    fn column_annihilator(
        &mut self,
        b: &ExactMatrix,
    ) -> Result<DualBasis<ExactMatrix>, RankDeficient> {
        let r = b.rows;
        let Some(i0) = (0..r).find(|&i| !b.get(i, 0).is_zero()) else {
            return Err(RankDeficient {
                shape: (r, 1),
                rank: 0,
            });
        };
        let pivot = b.get(i0, 0).clone();
        self.record(&pivot);
        let others: Vec<usize> = (0..r).filter(|&j| j != i0).collect();
        let ratios: Vec<RationalFunction> = others
            .iter()
            .map(|&j| self.div_s(b.get(j, 0), &pivot))
            .collect();
        let p = self.from_fn(r - 1, r, &mut |row, col| {
            if col == others[row] {
                RationalFunction::one(&self.ring)
            } else if col == i0 {
                -&ratios[row]
            } else {
                RationalFunction::zero(&self.ring)
            }
        });
        let p_semi = self.from_fn(r, r - 1, &mut |row, col| {
            if row == others[col] {
                RationalFunction::one(&self.ring)
            } else {
                RationalFunction::zero(&self.ring)
            }
        });
        let inv_pivot = self.div_s(&RationalFunction::one(&self.ring), &pivot);
        let b_plus = self.from_fn(1, r, &mut |_, col| {
            if col == i0 {
                inv_pivot.clone()
            } else {
                RationalFunction::zero(&self.ring)
            }
        });
        Ok(DualBasis { p, p_semi, b_plus })
    }

    /// A basis of the null space `{v : a v = 0}` from the reduced row
    /// echelon form, one vector per free column (1 there, 0 at the other
    /// free columns) — the basis [`crate::linalg::q::null_space`] gives at
    /// any point where the generic pivots recorded here do not vanish.
    pub fn null_space(&mut self, a: &ExactMatrix) -> Vec<Vec<RationalFunction>> {
        let mut m = a.clone();
        let pivots = self.rref(&mut m);
        let cols = m.cols;
        (0..cols)
            .filter(|c| !pivots.contains(c))
            .map(|free| {
                let mut v = vec![RationalFunction::zero(&self.ring); cols];
                v[free] = RationalFunction::one(&self.ring);
                for (r, &pc) in pivots.iter().enumerate() {
                    v[pc] = -m.get(r, free);
                }
                v
            })
            .collect()
    }

    /// The inverse of a square matrix of full generic rank.
    pub fn inverse(&mut self, a: &ExactMatrix) -> Result<ExactMatrix, RankDeficient> {
        let n = a.rows;
        let mut aug = self.from_fn(n, 2 * n, &mut |i, j| {
            if j < n {
                a.get(i, j).clone()
            } else if j - n == i {
                RationalFunction::one(&self.ring)
            } else {
                RationalFunction::zero(&self.ring)
            }
        });
        let pivots = self.rref(&mut aug);
        let rank = pivots.iter().filter(|&&c| c < n).count();
        if rank < n {
            return Err(RankDeficient {
                shape: (n, n),
                rank,
            });
        }
        Ok(self.from_fn(n, n, &mut |i, j| aug.get(i, n + j).clone()))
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
                data.push(f(i, j));
            }
        }
        ExactMatrix { rows, cols, data }
    }

    fn shape(&self, m: &ExactMatrix) -> (usize, usize) {
        m.shape()
    }

    fn entry(&self, m: &ExactMatrix, i: usize, j: usize) -> RationalFunction {
        m.get(i, j).clone()
    }

    fn identity(&self, n: usize) -> ExactMatrix {
        self.from_fn(n, n, &mut |i, j| {
            if i == j {
                RationalFunction::one(&self.ring)
            } else {
                RationalFunction::zero(&self.ring)
            }
        })
    }

    fn mul(&self, a: &ExactMatrix, b: &ExactMatrix) -> ExactMatrix {
        debug_assert_eq!(a.cols, b.rows);
        self.from_fn(a.rows, b.cols, &mut |i, j| {
            self.dot((0..a.cols).map(|k| (a.get(i, k), b.get(k, j))))
        })
    }

    fn add(&self, a: &ExactMatrix, b: &ExactMatrix) -> ExactMatrix {
        self.from_fn(a.rows, a.cols, &mut |i, j| {
            self.add_s(a.get(i, j), b.get(i, j))
        })
    }

    fn sub(&self, a: &ExactMatrix, b: &ExactMatrix) -> ExactMatrix {
        self.from_fn(a.rows, a.cols, &mut |i, j| {
            self.sub_s(a.get(i, j), b.get(i, j))
        })
    }

    fn transpose(&self, a: &ExactMatrix) -> ExactMatrix {
        self.from_fn(a.cols, a.rows, &mut |i, j| a.get(j, i).clone())
    }

    fn rank(&mut self, a: &ExactMatrix) -> usize {
        // A single row or column has rank 1 when any entry is nonzero; the
        // elimination that the general case performs would only cancel the
        // other entries (measurably, on every level of a one-output
        // derivation). The first nonzero entry is the pivot it relies on.
        if a.rows == 1 || a.cols == 1 {
            return match a.data.iter().find(|x| !x.is_zero()) {
                Some(pivot) => {
                    let pivot = pivot.clone();
                    self.record(&pivot);
                    1
                }
                None => 0,
            };
        }
        let mut m = a.clone();
        self.rref(&mut m).len()
    }

    fn annihilator(&mut self, b: &ExactMatrix) -> Result<DualBasis<ExactMatrix>, RankDeficient> {
        let (r, c) = b.shape();
        if c == 1 {
            return self.column_annihilator(b);
        }
        let mut bt = self.transpose(b);
        let pivots = self.rref(&mut bt);
        if pivots.len() < c {
            return Err(RankDeficient {
                shape: (r, c),
                rank: pivots.len(),
            });
        }
        let free: Vec<usize> = (0..r).filter(|j| !pivots.contains(j)).collect();
        // Row for free column f: y_f = 1, y_{pivot_i} = −R[i][f].
        let p = self.from_fn(free.len(), r, &mut |row, col| {
            let f = free[row];
            if col == f {
                RationalFunction::one(&self.ring)
            } else if let Some(i) = pivots.iter().position(|&pc| pc == col) {
                -bt.get(i, f)
            } else {
                RationalFunction::zero(&self.ring)
            }
        });
        let pt = self.transpose(&p);
        let ppt = self.mul(&p, &pt);
        let inv = self.inverse(&ppt)?;
        let p_semi = self.mul(&pt, &inv);
        let b_plus = self.pseudo_inverse(b)?;
        Ok(DualBasis { p, p_semi, b_plus })
    }

    fn compress(&mut self, b: &ExactMatrix) -> (ExactMatrix, ExactMatrix, ExactMatrix) {
        // CR factorization: U = the pivot columns of B, W = the nonzero rows
        // of its reduced row echelon form (B = U W exactly).
        let mut rref = b.clone();
        let pivots = self.rref(&mut rref);
        let (rows, cols) = b.shape();
        let r = pivots.len();
        let u = self.from_fn(rows, r, &mut |i, j| b.get(i, pivots[j]).clone());
        let w = self.from_fn(r, cols, &mut |i, j| rref.get(i, j).clone());
        let wt = self.transpose(&w);
        let wwt = self.mul(&w, &wt);
        let w_plus = match self.inverse(&wwt) {
            Ok(inv) => self.mul(&wt, &inv),
            // W has full row rank by construction; keep the sticky-error
            // discipline rather than panic.
            Err(_) => {
                self.error
                    .borrow_mut()
                    .get_or_insert(AlgebraError::DivisionByZero);
                self.from_fn(cols, r, &mut |_, _| RationalFunction::zero(&self.ring))
            }
        };
        (u, w, w_plus)
    }

    fn pseudo_inverse(&mut self, b: &ExactMatrix) -> Result<ExactMatrix, RankDeficient> {
        let (r, c) = b.shape();
        let lost = |e: RankDeficient| RankDeficient {
            shape: (r, c),
            rank: e.rank,
        };
        if r == 1 && c == 1 {
            // One entry (the top level of every one-output system): its
            // reciprocal, the entry recorded as the pivot — what the
            // elimination of `inverse` would do, without dividing the entry
            // by itself. `bᵀb` would square the entry first — the largest
            // of the recursion — and divide by the square (the same
            // condition: squarefree bases).
            let entry = b.get(0, 0).clone();
            let Ok(reciprocal) = entry.inv() else {
                return Err(lost(RankDeficient {
                    shape: (1, 1),
                    rank: 0,
                }));
            };
            self.record(&entry);
            return Ok(self.from_fn(1, 1, &mut |_, _| reciprocal.clone()));
        }
        let bt = self.transpose(b);
        if r >= c {
            let g = self.mul(&bt, b);
            let inv = self.inverse(&g).map_err(lost)?;
            Ok(self.mul(&inv, &bt))
        } else {
            let g = self.mul(b, &bt);
            let inv = self.inverse(&g).map_err(lost)?;
            Ok(self.mul(&bt, &inv))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(be: &ExactBackend, rows: &[&[&str]]) -> ExactMatrix {
        let ring = be.ring().clone();
        be.from_fn(rows.len(), rows[0].len(), &mut |i, j| {
            RationalFunction::parse(&ring, rows[i][j]).unwrap()
        })
    }

    fn is_zero(m: &ExactMatrix) -> bool {
        m.data.iter().all(RationalFunction::is_zero)
    }

    #[test]
    fn annihilator_of_the_papers_b1_is_its_19() {
        let ring = Ring::new(&["a13", "h"]).unwrap();
        let mut be = ExactBackend::new(&ring);
        let b1 = matrix(&be, &[&["h"], &["a13*h"], &["0"]]);
        let DualBasis {
            p,
            p_semi: pm,
            b_plus: bp,
        } = be.annihilator(&b1).unwrap();
        assert_eq!(be.mul(&bp, &b1), be.identity(1));
        assert!(is_zero(&be.mul(&bp, &pm)));
        assert_eq!(p, matrix(&be, &[&["-a13", "1", "0"], &["0", "0", "1"]]));
        assert!(is_zero(&be.mul(&p, &b1)));
        assert_eq!(be.mul(&p, &pm), be.identity(2));
        // A dual basis: b b⁺ + P⁻ P = I.
        let sum = be.add(&be.mul(&b1, &bp), &be.mul(&pm, &p));
        assert_eq!(sum, be.identity(3));
        // Only the elimination pivot is divided by (no sums of squares).
        let conds: Vec<String> = be.conditions().iter().map(|c| c.to_string()).collect();
        assert_eq!(conds, ["h"]);
    }

    #[test]
    fn multi_column_annihilator_is_moore_penrose() {
        let ring = Ring::new(&["a", "b"]).unwrap();
        let mut be = ExactBackend::new(&ring);
        let b = matrix(&be, &[&["1", "0"], &["a", "1"], &["b", "a"], &["0", "b"]]);
        let DualBasis {
            p,
            p_semi: pm,
            b_plus: bp,
        } = be.annihilator(&b).unwrap();
        assert!(is_zero(&be.mul(&p, &b)));
        assert_eq!(be.mul(&p, &pm), be.identity(2));
        assert_eq!(be.mul(&bp, &b), be.identity(2));
        assert!(is_zero(&be.mul(&bp, &pm)));
        // Moore–Penrose: P⁻ P is symmetric (an orthogonal projector).
        let proj = be.mul(&pm, &p);
        assert_eq!(proj, be.transpose(&proj));
    }

    #[test]
    fn pseudo_inverse_and_inverse_identities() {
        let ring = Ring::new(&["a", "b"]).unwrap();
        let mut be = ExactBackend::new(&ring);
        let b = matrix(&be, &[&["a", "1"], &["b", "a"], &["1", "0"]]);
        let bp = be.pseudo_inverse(&b).unwrap();
        assert_eq!(be.mul(&bp, &b), be.identity(2));
        let w = be.transpose(&b);
        let wp = be.pseudo_inverse(&w).unwrap();
        assert_eq!(be.mul(&w, &wp), be.identity(2));
        let sq = matrix(&be, &[&["a", "b"], &["1", "a + b"]]);
        let inv = be.inverse(&sq).unwrap();
        assert_eq!(be.mul(&inv, &sq), be.identity(2));
        assert_eq!(be.rank(&sq), 2);
        let singular = matrix(&be, &[&["a", "b"], &["2*a", "2*b"]]);
        assert_eq!(be.rank(&singular), 1);
        assert!(be.inverse(&singular).is_err());
        assert!(be.error().is_none());
    }

    #[test]
    fn a_single_entry_is_inverted_and_recorded_as_it_is() {
        // The top level of a one-output recursion: 1/b, with b's numerator
        // (not its square, as bᵀb would give) among the conditions.
        let ring = Ring::new(&["a", "b"]).unwrap();
        let mut be = ExactBackend::new(&ring);
        let b = matrix(&be, &[&["(a^2 - b)/(a + 1)"]]);
        let bp = be.pseudo_inverse(&b).unwrap();
        assert_eq!(bp, matrix(&be, &[&["(a + 1)/(a^2 - b)"]]));
        let numerator = RationalFunction::parse(&ring, "a^2 - b").unwrap();
        assert_eq!(be.conditions(), [numerator.numer().clone()]);
        let zero = matrix(&be, &[&["0"]]);
        assert!(be.pseudo_inverse(&zero).is_err());
    }
}
