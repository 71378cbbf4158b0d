//! The f64 backend (nalgebra).
//!
//! Annihilators are orthonormal (left singular vectors of the zero singular
//! values), so their semi-inverse is the transpose — the floating-point route
//! of docs/design.md. Pseudo-inverses come from the SVD.
//!
//! **Rank tolerance.** A singular value σ counts as nonzero when
//! `σ > max(rows, cols) · ε · scale`, with ε the f64 machine epsilon and
//! `scale` the larger of the matrix's own largest singular value and the
//! backend's reference scale (see [`FloatBackend::with_scale`]). The reference
//! scale matters for the decomposition: `B_k` shrinks level by level (like
//! `(Ωh)^k` in the paper's model), so a `B_k` that is zero up to round-off is
//! only recognisable as such against the size of the data it was computed
//! from, not against its own norm.

use super::{Backend, DualBasis, RankDeficient};
use nalgebra::DMatrix;

/// f64 matrices with nalgebra.
#[derive(Clone, Debug)]
pub struct FloatBackend {
    scale: f64,
}

impl Default for FloatBackend {
    fn default() -> Self {
        FloatBackend { scale: 0.0 }
    }
}

impl FloatBackend {
    /// A backend whose rank decisions use `scale` as the reference magnitude
    /// (in addition to each matrix's own norm).
    pub fn with_scale(scale: f64) -> Self {
        FloatBackend { scale }
    }

    /// The reference magnitude.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// Singular values in decreasing order and the rank threshold.
    fn singular_values(&self, a: &DMatrix<f64>) -> (Vec<f64>, f64) {
        let mut s: Vec<f64> = a.clone().singular_values().iter().copied().collect();
        s.sort_by(|x, y| y.total_cmp(x));
        let smax = s.first().copied().unwrap_or(0.0);
        let tol = (a.nrows().max(a.ncols()) as f64) * f64::EPSILON * smax.max(self.scale);
        (s, tol)
    }
}

/// Numerical rank of `a` with the tolerance `max(rows, cols)·ε·max(σ_max, scale)`.
pub fn numerical_rank(a: &DMatrix<f64>, scale: f64) -> usize {
    FloatBackend::with_scale(scale).rank_of(a)
}

impl FloatBackend {
    fn rank_of(&self, a: &DMatrix<f64>) -> usize {
        if a.is_empty() {
            return 0;
        }
        let (s, tol) = self.singular_values(a);
        s.iter().filter(|&&x| x > tol).count()
    }
}

impl Backend for FloatBackend {
    type Scalar = f64;
    type Matrix = DMatrix<f64>;

    fn zero(&self) -> f64 {
        0.0
    }

    fn neg(&self, a: &f64) -> f64 {
        -a
    }

    fn from_fn(
        &self,
        rows: usize,
        cols: usize,
        f: &mut dyn FnMut(usize, usize) -> f64,
    ) -> DMatrix<f64> {
        DMatrix::from_fn(rows, cols, f)
    }

    fn shape(&self, m: &DMatrix<f64>) -> (usize, usize) {
        m.shape()
    }

    fn entry(&self, m: &DMatrix<f64>, i: usize, j: usize) -> f64 {
        m[(i, j)]
    }

    fn identity(&self, n: usize) -> DMatrix<f64> {
        DMatrix::identity(n, n)
    }

    fn mul(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
        a * b
    }

    fn add(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
        a + b
    }

    fn sub(&self, a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
        a - b
    }

    fn transpose(&self, a: &DMatrix<f64>) -> DMatrix<f64> {
        a.transpose()
    }

    fn rank(&mut self, a: &DMatrix<f64>) -> usize {
        self.rank_of(a)
    }

    fn annihilator(&mut self, b: &DMatrix<f64>) -> Result<DualBasis<DMatrix<f64>>, RankDeficient> {
        let (r, c) = b.shape();
        let rank = self.rank_of(b);
        if rank < c {
            return Err(RankDeficient {
                shape: (r, c),
                rank,
            });
        }
        // nalgebra's SVD is thin; padding B with zero columns to a square
        // matrix makes U complete, and the left singular vectors of the zero
        // singular values are an orthonormal basis of the left null space.
        let mut padded = DMatrix::<f64>::zeros(r, r);
        padded.view_mut((0, 0), (r, c)).copy_from(b);
        let svd = padded.svd(true, false);
        let u = svd.u.expect("SVD computed with U");
        let mut order: Vec<usize> = (0..r).collect();
        order.sort_by(|&i, &j| {
            svd.singular_values[j]
                .total_cmp(&svd.singular_values[i])
                .then(i.cmp(&j))
        });
        let null: Vec<usize> = order[c..].to_vec();
        let p = DMatrix::from_fn(r - c, r, |i, j| u[(j, null[i])]);
        let p_semi = p.transpose();
        let b_plus = self.pseudo_inverse(b)?;
        Ok(DualBasis { p, p_semi, b_plus })
    }

    fn compress(&mut self, b: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        // B = U_r Σ_r V_rᵀ: U = U_r (orthonormal columns), W = Σ_r V_rᵀ,
        // W⁺ = V_r Σ_r⁻¹.
        let r = self.rank_of(b);
        let svd = b.clone().svd(true, true);
        let (u, vt) = (
            svd.u.expect("SVD computed with U"),
            svd.v_t.expect("SVD computed with Vᵀ"),
        );
        let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
        order.sort_by(|&i, &j| {
            svd.singular_values[j]
                .total_cmp(&svd.singular_values[i])
                .then(i.cmp(&j))
        });
        let keep = &order[..r];
        let (rows, cols) = b.shape();
        let uu = DMatrix::from_fn(rows, r, |i, j| u[(i, keep[j])]);
        let w = DMatrix::from_fn(r, cols, |i, j| {
            svd.singular_values[keep[i]] * vt[(keep[i], j)]
        });
        let w_plus = DMatrix::from_fn(cols, r, |i, j| {
            vt[(keep[j], i)] / svd.singular_values[keep[j]]
        });
        (uu, w, w_plus)
    }

    fn pseudo_inverse(&mut self, b: &DMatrix<f64>) -> Result<DMatrix<f64>, RankDeficient> {
        let (r, c) = b.shape();
        let (s, tol) = self.singular_values(b);
        let rank = s.iter().filter(|&&x| x > tol).count();
        if rank < r.min(c) {
            return Err(RankDeficient {
                shape: (r, c),
                rank,
            });
        }
        let svd = b.clone().svd(true, true);
        // All singular values passed the rank test, so no threshold is needed
        // beyond excluding exact zeros of the padding dimensions.
        svd.pseudo_inverse(0.0).map_err(|_| RankDeficient {
            shape: (r, c),
            rank,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn annihilator_is_orthonormal_and_annihilates() {
        let b = DMatrix::from_row_slice(4, 2, &[1.0, 2.0, 0.5, -1.0, 3.0, 0.0, 0.0, 1.0]);
        let mut be = FloatBackend::default();
        let DualBasis {
            p,
            p_semi: pm,
            b_plus: bp,
        } = be.annihilator(&b).unwrap();
        assert!((&bp * &b - DMatrix::identity(2, 2)).abs().max() < 1e-14);
        assert!((&bp * &pm).abs().max() < 1e-14);
        assert_eq!(p.shape(), (2, 4));
        // Round-off of a 4×4 SVD: a few ulps of ‖B‖ ≈ 4.
        assert!((&p * &b).abs().max() < 1e-14);
        assert!((&p * &pm - DMatrix::identity(2, 2)).abs().max() < 1e-14);
    }

    #[test]
    fn pseudo_inverse_of_tall_and_wide() {
        let b = DMatrix::from_row_slice(3, 1, &[1.0, 2.0, 2.0]);
        let mut be = FloatBackend::default();
        let bp = be.pseudo_inverse(&b).unwrap();
        assert!(((&bp * &b)[(0, 0)] - 1.0).abs() < 1e-15);
        let w = b.transpose();
        let wp = be.pseudo_inverse(&w).unwrap();
        assert!(((&w * &wp)[(0, 0)] - 1.0).abs() < 1e-15);
    }

    #[test]
    fn rank_uses_reference_scale() {
        let tiny = DMatrix::from_row_slice(2, 1, &[1e-17, 0.0]);
        assert_eq!(numerical_rank(&tiny, 0.0), 1);
        assert_eq!(numerical_rank(&tiny, 1.0), 0);
        let mut be = FloatBackend::with_scale(1.0);
        assert!(be.annihilator(&tiny).is_err());
    }
}
