//! The steady-state Kalman predictor: the filter Riccati equation solved by
//! structured doubling in f64, then verified and refined exactly.
//!
//! Model: x(k+1) = A x(k) + G w(k), y(k) = C x(k) + v(k), Cov w = W,
//! Cov v = R (diagonal, positive). In the observer form of this crate,
//! x̂(k+1) = A x̂(k) + L (C x̂(k) − y(k)), the error e = x − x̂ obeys
//!
//! ```text
//! e(k+1) = (A + L C) e(k) + G w(k) + L v(k),
//! P = (A + L C) P (A + L C)ᵀ + Q + L R Lᵀ,     Q = G W Gᵀ,          (Lyapunov)
//! ```
//!
//! and the gain minimizing P (in the positive semidefinite order) is the
//! predictor gain of the Kalman filter with the **opposite sign** of the
//! textbook's x̂⁺ = A x̂ + K (y − C x̂):
//!
//! ```text
//! L = −A P Cᵀ (C P Cᵀ + R)⁻¹,
//! P = A P Aᵀ + Q − A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ.                      (DARE)
//! ```
//!
//! P is the a-priori (one-step prediction) error covariance, the error of
//! the estimate that the observer form carries.
//!
//! **Solver.** The structured doubling algorithm (Chu, Fan, Lin, Wang 2004)
//! on the DARE written as X = 𝒜ᵀ X (I + 𝒢 X)⁻¹ 𝒜 + ℋ with 𝒜 = Aᵀ,
//! 𝒢 = Cᵀ R⁻¹ C, ℋ = Q: each step squares the closed-loop contraction
//! (convergence is quadratic, ρ^(2^k)), no eigenvectors are needed, and
//! it handles the clustered, nearly defective poles near 1 of a low-noise
//! filter, where Schur-vector methods need care with the ordering.
//!
//! **Verification** ([`refine_exact`]): the f64 gain is taken exactly as
//! rationals and its error covariance P_L solved **exactly** (the Lyapunov
//! equation over Q). One Newton step (Hewer/Kleinman) from it, computed over
//! Q, gives L₁ = −A P_L Cᵀ (C P_L Cᵀ + R)⁻¹; rounded to 128 significant bits
//! it is still a stabilizing gain whose exact covariance P₁ satisfies
//! P* ≤ P₁ ≤ P_L (Hewer 1971: the step decreases P monotonically), and
//! P₁ − P* is of the order of ‖L₁ − L*‖², far below f64 resolution. The
//! reported Kalman figures are P₁'s; the agreement figures are
//! max|P_L − P₁|/P₁ on the diagonal and ‖L − L₁‖/‖L₁‖.

use crate::linalg::q::lyapunov;
use crate::linalg::q::to_f64;
use crate::linalg::q::{self, QMatrix};
use crate::linalg::scalar;
use nalgebra::DMatrix;
use rug::{Integer, Rational};

/// Most doubling steps (2^60 Riccati steps' worth: far more than any
/// contraction short of the unit circle needs).
const MAX_DOUBLING_STEPS: usize = 60;

/// The f64 solution of the DARE.
#[derive(Clone, Debug)]
pub struct DareSolution {
    /// P, the a-priori error covariance.
    pub p: DMatrix<f64>,
    /// L = −A P Cᵀ (C P Cᵀ + R)⁻¹, the gain in the observer form.
    pub gain: DMatrix<f64>,
    /// Doubling steps taken.
    pub steps: usize,
    /// ‖P − DARE(P)‖_F / ‖P‖_F.
    pub residual: f64,
}

/// Why the Kalman filter could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum RiccatiError {
    /// I + 𝒢 X became singular, or the iteration produced non-finite values.
    Breakdown(String),
    /// No convergence within [`MAX_DOUBLING_STEPS`].
    NoConvergence,
    /// The steady-state filter is not asymptotically stable: a mode on the
    /// unit circle that the process noise does not excite (the filter stops
    /// correcting it). The spectral radius found.
    NotStabilizing(f64),
}

impl std::fmt::Display for RiccatiError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RiccatiError::Breakdown(w) => write!(f, "the Riccati doubling broke down: {w}"),
            RiccatiError::NoConvergence => write!(
                f,
                "the Riccati doubling did not converge in {MAX_DOUBLING_STEPS} steps"
            ),
            RiccatiError::NotStabilizing(r) => write!(
                f,
                "the steady-state Kalman filter is not asymptotically stable (spectral radius \
                 {r}): the process noise does not excite a mode on the unit circle, so the \
                 optimal gain stops correcting it; give that mode process noise"
            ),
        }
    }
}

/// The right-hand side of the DARE at P (f64).
pub fn dare_map(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let apc = a * p * c.transpose();
    let s = c * p * c.transpose() + r;
    let s_inv = s.try_inverse()?;
    Some(a * p * a.transpose() + q - &apc * s_inv * apc.transpose())
}

/// The observer-form gain L = −A P Cᵀ (C P Cᵀ + R)⁻¹ for a given P (f64).
pub fn gain_of(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let s = c * p * c.transpose() + r;
    Some(-(a * p * c.transpose()) * s.try_inverse()?)
}

/// Solves the filter DARE by structured doubling.
pub fn solve_dare(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DareSolution, RiccatiError> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let r_inv = r
        .clone()
        .try_inverse()
        .ok_or_else(|| RiccatiError::Breakdown("R is singular".into()))?;
    let mut ak = a.transpose();
    let mut gk = c.transpose() * r_inv * c;
    let mut hk = q.clone();
    let mut steps = 0;
    let mut converged = false;
    for k in 1..=MAX_DOUBLING_STEPS {
        steps = k;
        let w = (&eye + &gk * &hk)
            .lu()
            .try_inverse()
            .ok_or_else(|| RiccatiError::Breakdown("I + G H is singular".into()))?;
        let a_next = &ak * &w * &ak;
        let g_next = &gk + &ak * &w * &gk * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w * &ak;
        // Symmetrize: the iterates are symmetric in exact arithmetic.
        let g_next = (&g_next + g_next.transpose()) * 0.5;
        let h_next = (&h_next + h_next.transpose()) * 0.5;
        if !h_next.iter().all(|x| x.is_finite()) || !a_next.iter().all(|x| x.is_finite()) {
            return Err(RiccatiError::Breakdown("non-finite iterate".into()));
        }
        let change = (&h_next - &hk).norm();
        let size = h_next.norm();
        ak = a_next;
        gk = g_next;
        hk = h_next;
        // A_k → 0 like ρ^(2^k); stop when H no longer moves at f64 resolution.
        if change <= 1e-15 * size || size == 0.0 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(RiccatiError::NoConvergence);
    }
    let p = hk;
    let gain = gain_of(a, c, r, &p)
        .ok_or_else(|| RiccatiError::Breakdown("C P Cᵀ + R is singular".into()))?;
    let residual = match dare_map(a, c, q, r, &p) {
        Some(back) if p.norm() > 0.0 => (&p - back).norm() / p.norm(),
        Some(back) => back.norm(),
        None => f64::INFINITY,
    };
    let f = a + &gain * c;
    let radius = f
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    if radius >= 1.0 - 1e-12 {
        return Err(RiccatiError::NotStabilizing(radius));
    }
    Ok(DareSolution {
        p,
        gain,
        steps,
        residual,
    })
}

/// The exact error covariance of an observer gain: the solution of
/// P = F P Fᵀ + Q + L R Lᵀ over Q, F = A + L C; `None` when F is not stable.
pub fn error_covariance(
    a: &QMatrix,
    c: &QMatrix,
    q: &QMatrix,
    r: &QMatrix,
    l: &QMatrix,
) -> Option<QMatrix> {
    let f = q::add(a, &q::mul(l, c));
    let lrl = q::mul(&q::mul(l, r), &q::transpose(l));
    lyapunov(&f, &q::add(q, &lrl))
}

/// `x` rounded to a dyadic rational with about `bits` significant bits
/// (within one: the size is estimated from the bit lengths).
pub fn round_bits(x: &Rational, bits: u32) -> Rational {
    if *x == 0 {
        return Rational::new();
    }
    // x = num/den; scale by 2^s so that |x| 2^s has `bits` bits before the point.
    let mag = i64::from(x.numer().significant_bits()) - i64::from(x.denom().significant_bits());
    let shift = i64::from(bits) - mag;
    let scaled = if shift >= 0 {
        Rational::from(x << (shift as u32))
    } else {
        Rational::from(x >> ((-shift) as u32))
    };
    let (num, den) = scaled.into_numer_denom();
    let r = Rational::from(round_half_away(&num, &den));
    if shift >= 0 {
        r >> (shift as u32)
    } else {
        r << ((-shift) as u32)
    }
}

/// num/den rounded to the nearest integer, halves away from zero (den > 0).
pub fn round_half_away(num: &Integer, den: &Integer) -> Integer {
    let twice = Integer::from(num.abs_ref()) * 2u32 + den;
    let q = twice / Integer::from(den * 2u32);
    if *num < 0 {
        -q
    } else {
        q
    }
}

/// The exact inverse of a small square rational matrix (Gauss–Jordan).
pub fn inverse(m: &QMatrix) -> Option<QMatrix> {
    let n = m.len();
    let mut a: QMatrix = m
        .iter()
        .enumerate()
        .map(|(i, row)| {
            let mut r = row.clone();
            r.extend((0..n).map(|j| Rational::from(u32::from(i == j))));
            r
        })
        .collect();
    for col in 0..n {
        let pivot = (col..n).find(|&r| a[r][col] != 0)?;
        a.swap(col, pivot);
        let inv = Rational::from(1) / a[col][col].clone();
        for x in a[col].iter_mut() {
            *x *= &inv;
        }
        let prow = a[col].clone();
        for (r, row) in a.iter_mut().enumerate() {
            if r == col || row[col] == 0 {
                continue;
            }
            let factor = row[col].clone();
            for (x, p) in row.iter_mut().zip(&prow) {
                *x -= Rational::from(&factor * p);
            }
        }
    }
    Some(a.into_iter().map(|r| r[n..].to_vec()).collect())
}

/// The exact Newton (Hewer) update of a gain from its covariance:
/// L₁ = −A P Cᵀ (C P Cᵀ + R)⁻¹.
pub fn newton_gain(a: &QMatrix, c: &QMatrix, r: &QMatrix, p: &QMatrix) -> Option<QMatrix> {
    let ct = q::transpose(c);
    let s = q::add(&q::mul(&q::mul(c, p), &ct), r);
    let apc = q::mul(&q::mul(a, p), &ct);
    let g = q::mul(&apc, &inverse(&s)?);
    Some(
        g.into_iter()
            .map(|row| row.into_iter().map(|x| -x).collect())
            .collect(),
    )
}

/// The verified Kalman predictor.
#[derive(Clone, Debug)]
pub struct Refined {
    /// L₁ (rounded to 128 bits), exact.
    pub gain: QMatrix,
    /// P₁, the exact error covariance of `gain`.
    pub p: QMatrix,
    /// max_i |(P_L − P₁)_ii| / (P₁)_ii: how far the f64 gain's exact
    /// variance is above the refined one.
    pub variance_agreement: f64,
    /// ‖L − L₁‖_F / ‖L₁‖_F.
    pub gain_agreement: f64,
}

/// Bits kept of the refined gain: far below any f64 figure, and it keeps
/// the exact Lyapunov solve small.
const REFINED_BITS: u32 = 128;

/// The exact refinement and check of an f64 Kalman gain (module docs).
pub fn refine_exact(
    a: &QMatrix,
    c: &QMatrix,
    q: &QMatrix,
    r: &QMatrix,
    gain: &DMatrix<f64>,
) -> Option<Refined> {
    let l0: QMatrix = (0..gain.nrows())
        .map(|i| {
            (0..gain.ncols())
                .map(|j| Rational::from_f64(gain[(i, j)]).unwrap_or_default())
                .collect()
        })
        .collect();
    let p0 = error_covariance(a, c, q, r, &l0)?;
    let l1: QMatrix = newton_gain(a, c, r, &p0)?
        .iter()
        .map(|row| row.iter().map(|x| round_bits(x, REFINED_BITS)).collect())
        .collect();
    let p1 = error_covariance(a, c, q, r, &l1)?;
    let n = a.len();
    let variance_agreement = (0..n)
        .map(|i| {
            if p1[i][i] == 0 {
                0.0
            } else {
                scalar::to_f64_nearest(&(Rational::from(&p0[i][i] - &p1[i][i]) / &p1[i][i])).abs()
            }
        })
        .fold(0.0, f64::max);
    let l1f = to_f64(&l1);
    let gain_agreement = if l1f.norm() > 0.0 {
        (gain - &l1f).norm() / l1f.norm()
    } else {
        gain.norm()
    };
    Some(Refined {
        gain: l1,
        p: p1,
        variance_agreement,
        gain_agreement,
    })
}

/// The a-priori Riccati recursion P ↦ A P Aᵀ + Q − A P Cᵀ (C P Cᵀ + R)⁻¹ C P Aᵀ
/// over Q, `steps` times from `p0`: an independent, exact oracle (monotone
/// from P₀ = 0 to the stabilizing solution) for small cases.
pub fn riccati_recursion_exact(
    a: &QMatrix,
    c: &QMatrix,
    q: &QMatrix,
    r: &QMatrix,
    p0: &QMatrix,
    steps: usize,
) -> Option<QMatrix> {
    let at = q::transpose(a);
    let ct = q::transpose(c);
    let mut p = p0.clone();
    for _ in 0..steps {
        let apc = q::mul(&q::mul(a, &p), &ct);
        let s = q::add(&q::mul(&q::mul(c, &p), &ct), r);
        let corr = q::mul(&q::mul(&apc, &inverse(&s)?), &q::transpose(&apc));
        let apa = q::mul(&q::mul(a, &p), &at);
        p = q::add(&apa, q)
            .into_iter()
            .zip(corr)
            .map(|(row, crow)| row.into_iter().zip(crow).map(|(x, y)| x - y).collect())
            .collect();
    }
    Some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(s: &str) -> Rational {
        crate::spec::parse_constant(s).unwrap()
    }

    fn m(rows: &[&[&str]]) -> QMatrix {
        rows.iter()
            .map(|r| r.iter().map(|s| q(s)).collect())
            .collect()
    }

    /// The exact Riccati recursion from P₀ = 0 iterated until successive
    /// iterates agree to 1e-30 (relative, on every entry) against the f64
    /// doubling solution and its exact refinement.
    fn check_against_exact_recursion(a: QMatrix, c: QMatrix, qq: QMatrix, r: QMatrix) {
        let n = a.len();
        let zero: QMatrix = vec![vec![Rational::new(); n]; n];
        let mut p = zero;
        let mut converged = None;
        for k in 0..400 {
            let next = riccati_recursion_exact(&a, &c, &qq, &r, &p, 1).unwrap();
            let close = next.iter().flatten().zip(p.iter().flatten()).all(|(x, y)| {
                let d = Rational::from(x - y).abs();
                let tolerance = Rational::from((1, 1_000_000_000_000_000u64)).square();
                d <= x.clone().abs() * tolerance
            });
            p = next;
            if close && k > 0 {
                converged = Some(k);
                break;
            }
        }
        assert!(converged.is_some(), "the exact recursion did not converge");
        let sol = solve_dare(&to_f64(&a), &to_f64(&c), &to_f64(&qq), &to_f64(&r)).unwrap();
        assert!(sol.residual < 1e-14, "residual {}", sol.residual);
        let pe = to_f64(&p);
        // f64 doubling against the exact fixed point: 1e-12 relative (the
        // doubling's round-off, well above f64 resolution for safety).
        assert!(
            (&sol.p - &pe).norm() <= 1e-12 * pe.norm(),
            "{} vs {}",
            sol.p,
            pe
        );
        let refined = refine_exact(&a, &c, &qq, &r, &sol.gain).unwrap();
        // The refined covariance is exact for its gain and within
        // O(|ΔL|²) of the optimum: it agrees with the recursion's limit to
        // the recursion's own 1e-30 convergence, far below 1e-20.
        for (i, (refined_row, row)) in refined.p.iter().zip(&p).enumerate() {
            let d = Rational::from(&refined_row[i] - &row[i]).abs();
            let rel = scalar::to_f64_nearest(&d) / scalar::to_f64_nearest(&row[i]);
            assert!(rel < 1e-20, "state {i}: {rel}");
            // The refinement never goes below the optimum (Hewer: P₁ ≥ P*),
            // and the recursion from 0 approaches it from below.
            assert!(refined_row[i] >= row[i]);
        }
    }

    #[test]
    fn scalar_riccati_against_exact_recursion() {
        // x⁺ = 0.9 x + w, y = x + v, Var w = 1/4, Var v = 1.
        check_against_exact_recursion(m(&[&["0.9"]]), m(&[&["1"]]), m(&[&["1/4"]]), m(&[&["1"]]));
    }

    #[test]
    fn double_integrator_against_exact_recursion() {
        // Pitch-like with h = 1/2, G = (h²/2, h) σ_a, σ_a = 1/2, σ_v = 1:
        // Q = σ_a² G Gᵀ.
        check_against_exact_recursion(
            m(&[&["1", "1/2"], &["0", "1"]]),
            m(&[&["1", "0"]]),
            m(&[&["1/256", "1/64"], &["1/64", "1/16"]]),
            m(&[&["1"]]),
        );
    }

    #[test]
    fn three_states_two_outputs_against_exact_recursion() {
        check_against_exact_recursion(
            m(&[
                &["1", "1/2", "0"],
                &["0", "1", "1/2"],
                &["1/10", "0", "9/10"],
            ]),
            m(&[&["1", "0", "0"], &["0", "0", "1"]]),
            m(&[
                &["1/100", "0", "0"],
                &["0", "1/50", "0"],
                &["0", "0", "1/10"],
            ]),
            m(&[&["1/4", "0"], &["0", "1"]]),
        );
    }

    #[test]
    fn unexcited_marginal_mode_is_reported() {
        // No process noise: the optimal gain is zero and the filter keeps
        // the double integrator's poles at 1.
        let a = to_f64(&m(&[&["1", "1/2"], &["0", "1"]]));
        let c = to_f64(&m(&[&["1", "0"]]));
        let qq = DMatrix::zeros(2, 2);
        let r = DMatrix::identity(1, 1);
        assert!(matches!(
            solve_dare(&a, &c, &qq, &r),
            Err(RiccatiError::NotStabilizing(_))
        ));
    }

    #[test]
    fn rounding_to_bits() {
        assert_eq!(round_bits(&q("1/3"), 4), q("11/32"));
        assert_eq!(round_bits(&q("-1/3"), 4), q("-11/32"));
        // 5 = 101₂: the size estimate (numerator bits − denominator bits)
        // counts 2 bits before the point, so 2 bits keep it whole.
        assert_eq!(round_bits(&q("5"), 2), q("5"));
        assert_eq!(round_bits(&q("5"), 1), q("6"));
        assert_eq!(round_half_away(&Integer::from(-5), &Integer::from(2)), -3);
    }
}
