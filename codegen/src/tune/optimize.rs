//! The best observer with real poles (one output).
//!
//! With one output the gain is unique for a given spectrum and, written
//! around z = 1, affine in the elementary symmetric functions of
//! u_i = 1 − p_i:
//!
//! ```text
//! det(zI − A − L C) = Π (z − p_i) = Σ_k e_k(u) (z − 1)^{n−k}
//! L(p) = −Σ_k e_k(u) w_{n−k},     w_j = (A − I)^j O⁻¹ eₙ   (Ackermann),
//! ```
//!
//! with the w_j computed once, exactly, then rounded. The u_i near 0 of a
//! low-noise design (poles near 1) are held to full relative precision, so
//! the gain is accurate where Ackermann's expansion in powers of A would
//! cancel. The cost — the mean ratio of each state's error variance to the
//! Kalman filter's, J(p) = (1/n) Σ_i P_ii(p) / P*_ii — is a rational
//! function of the poles: P(p) solves a linear (Lyapunov) system whose
//! entries are polynomials in the e_k(u). J ≥ 1, with equality only at
//! the Kalman filter's spectrum. J is symmetric in the poles, smooth
//! inside the stability region and infinite on its boundary, so the
//! minimization runs unconstrained in p_i = tanh θ_i (Nelder–Mead from the
//! Kalman poles' real parts and moduli, restarted at each result until it
//! no longer improves); the rational structure also gives the exact value
//! of J at the rounded result, which is what is reported.

use super::{Kalman, NoiseProblem};
use crate::linalg::q::{self, QMatrix};
use nalgebra::DMatrix;
use rug::Rational;

/// Most cost evaluations per Nelder–Mead run.
const MAX_EVALUATIONS: usize = 4000;

/// The mean variance ratio Σ (s_i/k_i)² / n.
pub fn cost_of_std(std: &[f64], kalman: &[f64]) -> f64 {
    let n = std.len().max(1) as f64;
    std.iter()
        .zip(kalman)
        .map(|(s, k)| if *k > 0.0 { (s / k).powi(2) } else { 1.0 })
        .sum::<f64>()
        / n
}

/// The f64 steady-state covariance P = F P Fᵀ + Q (Kronecker form);
/// `None` when F is not stable.
pub fn lyapunov_f64(f: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = f.nrows();
    let radius = f
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    if radius.is_nan() || radius >= 1.0 {
        return None;
    }
    let kron = f.kronecker(f);
    let m = DMatrix::<f64>::identity(n * n, n * n) - kron;
    let rhs = DMatrix::from_iterator(n * n, 1, q.iter().copied());
    let sol = m.lu().solve(&rhs)?;
    Some(DMatrix::from_iterator(n, n, sol.iter().copied()))
}

/// The precomputed affine structure of L(p).
pub struct RealPoleCost {
    a: DMatrix<f64>,
    c: DMatrix<f64>,
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    /// w_0 … w_n.
    w: Vec<DMatrix<f64>>,
    kalman_var: Vec<f64>,
}

impl RealPoleCost {
    pub fn new(problem: &NoiseProblem, kalman: &Kalman) -> Option<RealPoleCost> {
        let a = &problem.sys.a;
        let n = a.len();
        let s = super::ackermann_vector(a, &problem.sys.io)?;
        let mut am_i = a.clone();
        for (i, row) in am_i.iter_mut().enumerate() {
            row[i] -= 1u32;
        }
        let mut w: Vec<QMatrix> = vec![s.iter().map(|x| vec![x.clone()]).collect()];
        for j in 1..=n {
            let next = q::mul(&am_i, &w[j - 1]);
            w.push(next);
        }
        Some(RealPoleCost {
            a: super::f64_matrix(a),
            c: super::f64_matrix(&problem.sys.io),
            q: super::f64_matrix(&problem.q),
            r: super::f64_matrix(&problem.r),
            w: w.iter().map(super::f64_matrix).collect(),
            kalman_var: kalman.std.iter().map(|s| s * s).collect(),
        })
    }

    /// L(p) for real poles p (f64).
    pub fn gain(&self, poles: &[f64]) -> DMatrix<f64> {
        let n = poles.len();
        // e_k(u), u_i = 1 − p_i.
        let mut e = vec![0.0; n + 1];
        e[0] = 1.0;
        for p in poles {
            let u = 1.0 - p;
            for k in (1..=n).rev() {
                e[k] += u * e[k - 1];
            }
        }
        let mut l = DMatrix::<f64>::zeros(n, 1);
        for (k, ek) in e.iter().enumerate() {
            l -= &self.w[n - k] * *ek;
        }
        l
    }

    /// J(p); `f64::INFINITY` outside the stability region.
    pub fn cost(&self, poles: &[f64]) -> f64 {
        if poles.iter().any(|p| p.is_nan() || p.abs() >= 1.0) {
            return f64::INFINITY;
        }
        let l = self.gain(poles);
        let f = &self.a + &l * &self.c;
        let q = &self.q + &l * &self.r * l.transpose();
        match lyapunov_f64(&f, &q) {
            Some(p) => {
                let n = p.nrows() as f64;
                (0..p.nrows())
                    .map(|i| {
                        if self.kalman_var[i] > 0.0 {
                            p[(i, i)] / self.kalman_var[i]
                        } else {
                            1.0
                        }
                    })
                    .sum::<f64>()
                    / n
            }
            None => f64::INFINITY,
        }
    }
}

/// Nelder–Mead on θ ↦ J(tanh θ) from `start`; returns (θ, J).
fn nelder_mead(f: &dyn Fn(&[f64]) -> f64, start: &[f64], step: f64) -> (Vec<f64>, f64) {
    let n = start.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((start.to_vec(), f(start)));
    for i in 0..n {
        let mut x = start.to_vec();
        x[i] += step;
        let fx = f(&x);
        simplex.push((x, fx));
    }
    let mut evals = n + 1;
    while evals < MAX_EVALUATIONS {
        simplex.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal));
        let best = simplex[0].1;
        let worst = simplex[n].1;
        if (worst - best).abs() <= 1e-13 * best.abs().max(1e-300) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|(x, _)| x[j]).sum::<f64>() / n as f64)
            .collect();
        let towards = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|j| centroid[j] + t * (simplex[n].0[j] - centroid[j]))
                .collect()
        };
        let xr = towards(-1.0);
        let fr = f(&xr);
        evals += 1;
        if fr < simplex[0].1 {
            let xe = towards(-2.0);
            let fe = f(&xe);
            evals += 1;
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            let (xc, fc) = if fr < simplex[n].1 {
                let x = towards(-0.5);
                let fx = f(&x);
                (x, fx)
            } else {
                let x = towards(0.5);
                let fx = f(&x);
                (x, fx)
            };
            evals += 1;
            if fc < simplex[n].1.min(fr) {
                simplex[n] = (xc, fc);
            } else {
                // Shrink towards the best vertex.
                let x0 = simplex[0].0.clone();
                for v in simplex.iter_mut().skip(1) {
                    for (vj, x0j) in v.0.iter_mut().zip(&x0) {
                        *vj = x0j + 0.5 * (*vj - x0j);
                    }
                    v.1 = f(&v.0);
                }
                evals += n;
            }
        }
    }
    simplex.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal));
    simplex.swap_remove(0)
}

/// The real poles minimizing J, sorted descending; `None` when the cost
/// cannot be set up (unobservable) or no stable start exists.
pub fn best_real(problem: &NoiseProblem, kalman: &Kalman) -> Option<Vec<f64>> {
    let cost = RealPoleCost::new(problem, kalman)?;
    let clamp = |x: f64| x.clamp(-0.999_999, 0.999_999);
    let starts: Vec<Vec<f64>> = vec![
        kalman.poles.iter().map(|z| clamp(z.re)).collect(),
        kalman.poles.iter().map(|z| clamp(z.norm())).collect(),
    ];
    let f = |theta: &[f64]| {
        let p: Vec<f64> = theta.iter().map(|t| t.tanh()).collect();
        cost.cost(&p)
    };
    let mut best: Option<(Vec<f64>, f64)> = None;
    for start in starts {
        // Distinct starting poles: a simplex on identical poles is degenerate
        // only in θ, which is fine, but spreading helps the first moves.
        let mut theta: Vec<f64> = start
            .iter()
            .enumerate()
            .map(|(i, p)| p.atanh() + 1e-3 * i as f64)
            .collect();
        if !f(&theta).is_finite() {
            continue;
        }
        let mut value = f64::INFINITY;
        for _ in 0..20 {
            let (t, v) = nelder_mead(&f, &theta, 0.05);
            let improved = v < value * (1.0 - 1e-12);
            theta = t;
            value = v;
            if !improved {
                break;
            }
        }
        if best.as_ref().is_none_or(|(_, b)| value < *b) {
            best = Some((theta, value));
        }
    }
    let (theta, _) = best?;
    let mut poles: Vec<f64> = theta.iter().map(|t| t.tanh()).collect();
    poles.sort_by(|a, b| b.partial_cmp(a).unwrap_or(std::cmp::Ordering::Equal));
    Some(poles)
}

/// `p` as an exact rational (f64 taken exactly).
pub fn exact(p: f64) -> Rational {
    Rational::from_f64(p).unwrap_or_default()
}
