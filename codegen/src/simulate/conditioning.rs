//! How usable a pole set is: gain size, transient peak and noise gain.
//!
//! For an observer with gain `L` the estimation error `e = x − x̂` obeys
//!
//! ```text
//! e(k+1) = F e(k) + L v(k),     F = A + L C,
//! ```
//!
//! when the measurement is `y = C x + v` (sign: the residual `C x̂ − y`
//! contains `−v`, and `e` subtracts the estimate). The report gives
//!
//! * the gain's size, `‖L‖₂` and its largest entry;
//! * the transient peak `max_k ‖F^k‖₂` — the largest error, over all unit
//!   initial errors, at any step (`F^k` computed **exactly** in rationals:
//!   with entries near 1e10, `F^k` in f64 would be round-off);
//! * the steady-state error covariance for white measurement noise of
//!   standard deviation σ on each output, the solution of the discrete
//!   Lyapunov equation `P = F P Fᵀ + σ² L Lᵀ`, and the standard deviation
//!   `√P_ii` of each state's error. `P = σ² P₁` and `P₁` is solved
//!   **exactly** as the linear system `(I − F ⊗ F) vec P₁ = vec(L Lᵀ)` over
//!   Q (Kronecker form restricted to the n(n+1)/2 entries of the symmetric
//!   P, Gauss–Jordan over Q; n ≤ [`MAX_STATES`]), so the answer has no
//!   conditioning problem even when F has 1e10 entries; the result is
//!   checked to satisfy the equation exactly.
//!
//! σ comes from the spec ([`MeasurementNoise::of_stds`]): the largest std of
//! its `[noise] measurement`, or, without a `[noise]` table, σ = 1 in the
//! outputs' units, so that each printed std is the error per unit of
//! measurement noise (nothing about the sensor is assumed).

use crate::linalg::q::{self, lyapunov, QMatrix};
use crate::linalg::scalar;
use rug::Rational;

/// The white measurement noise, of std σ on each output, a design's
/// conditioning is stated for, and where σ comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementNoise {
    pub sigma: f64,
    pub source: NoiseSource,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoiseSource {
    /// Given on the command line.
    Given,
    /// The spec's `[noise] measurement`, the same std on every output.
    Spec,
    /// The largest of the spec's unequal measurement stds. The error
    /// covariance `P` is monotone in the noise covariance `R` (Loewner
    /// order: `P = Σ_k F^k L R Lᵀ F^kᵀ`), so `R ≤ σ_max² I` makes each
    /// printed std an upper bound.
    SpecLargest,
    /// No `[noise]` table: σ = 1 in the outputs' units; every std scales
    /// with the real σ, and no verdict is drawn.
    Unit,
}

impl MeasurementNoise {
    /// From the spec's measurement stds (`None` without a `[noise]` table).
    pub fn of_stds(stds: Option<&[Rational]>) -> Self {
        let Some(stds) = stds.filter(|s| !s.is_empty()) else {
            return MeasurementNoise {
                sigma: 1.0,
                source: NoiseSource::Unit,
            };
        };
        let largest = stds.iter().max().expect("not empty");
        let uniform = stds.iter().all(|s| s == largest);
        MeasurementNoise {
            sigma: scalar::to_f64_nearest(largest),
            source: if uniform {
                NoiseSource::Spec
            } else {
                NoiseSource::SpecLargest
            },
        }
    }

    /// σ given by the user (`simulate --noise`).
    pub fn given(sigma: f64) -> Self {
        MeasurementNoise {
            sigma,
            source: NoiseSource::Given,
        }
    }

    /// Whether σ is a real noise level, against which a design can be
    /// judged usable or not.
    pub fn is_physical(&self) -> bool {
        self.source != NoiseSource::Unit
    }

    /// `σ = … on each output`, with its origin.
    pub fn describe(&self) -> String {
        let sigma = self.sigma;
        match self.source {
            NoiseSource::Given => format!("σ = {sigma:e} on each output"),
            NoiseSource::Spec => format!("σ = {sigma:e} on each output, the spec's [noise]"),
            NoiseSource::SpecLargest => format!(
                "σ = {sigma:e} on each output, the largest of the spec's [noise] stds: \
                 the stds below are upper bounds"
            ),
            NoiseSource::Unit => {
                "σ = 1 on each output, in the outputs' units: the spec has no [noise]; \
                 every std scales with σ"
                    .to_string()
            }
        }
    }

    /// The source's name in JSON.
    pub fn source_name(&self) -> &'static str {
        match self.source {
            NoiseSource::Given => "option",
            NoiseSource::Spec => "spec",
            NoiseSource::SpecLargest => "spec_largest",
            NoiseSource::Unit => "unit",
        }
    }
}

/// Longest horizon for the transient peak.
const MAX_HORIZON: usize = 400;
/// Largest entry size (numerator plus denominator bits) of an exact power
/// `F^k` before the transient search stops.
const MAX_POWER_BITS: u64 = 1 << 15;
/// Largest n the report is computed for (the Lyapunov system has
/// n(n+1)/2 exact unknowns).
pub const MAX_STATES: usize = 12;

/// The conditioning of an observer design.
#[derive(Clone, Debug, PartialEq)]
pub struct Conditioning {
    /// `‖L‖₂` (spectral norm).
    pub gain_norm: f64,
    /// `max |L_ij|`.
    pub gain_max: f64,
    /// `max_k ‖F^k‖₂` over the horizon examined, and the k where it occurs.
    pub peak: f64,
    pub peak_step: usize,
    /// The first k with `F^k = 0` exactly (a deadbeat design), if met.
    pub nilpotent_at: Option<usize>,
    /// The horizon examined.
    pub horizon: usize,
    /// `√(P₁)_ii`: steady-state error standard deviation per unit σ, for each
    /// state; `None` when F is not stable (no steady state).
    pub noise_gain: Option<Vec<f64>>,
}

/// ‖m‖₂ of an exact matrix, in f64. The matrix is first scaled exactly by a
/// power of two that brings its largest entry near 1, so entries beyond the
/// f64 range (powers of an unstable or huge F, gains at extreme values) reach
/// the SVD finite instead of as ±∞ or NaN, on which nalgebra's SVD panics;
/// the norm is scaled back, saturating to +∞ when it exceeds f64.
fn spectral_norm(m: &QMatrix) -> f64 {
    let exponent = m
        .iter()
        .flatten()
        .filter(|q| **q != 0)
        .map(|q| {
            let bits = |z: &rug::Integer| i64::from(z.significant_bits());
            bits(q.numer()) - bits(q.denom())
        })
        .max();
    let Some(exponent) = exponent else {
        return 0.0;
    };
    let scale = power_of_two(-exponent);
    let scaled: QMatrix = m
        .iter()
        .map(|row| {
            row.iter()
                .map(|q| rug::Rational::from(q * &scale))
                .collect()
        })
        .collect();
    let norm = crate::linalg::q::to_f64(&scaled).singular_values().max();
    // 2^exponent in f64 by steps that cannot overflow before the end.
    let mut out = norm;
    let mut e = exponent;
    while e != 0 && out.is_finite() && out != 0.0 {
        let step = e.clamp(-1000, 1000);
        out *= 2f64.powi(step as i32);
        e -= step;
    }
    out
}

/// 2^e exactly.
fn power_of_two(e: i64) -> rug::Rational {
    let shift = u32::try_from(e.unsigned_abs()).unwrap_or(u32::MAX);
    let p = rug::Integer::from(1) << shift;
    if e >= 0 {
        rug::Rational::from(p)
    } else {
        rug::Rational::from((rug::Integer::from(1), p))
    }
}

fn is_zero(m: &QMatrix) -> bool {
    m.iter().all(|r| r.iter().all(|x| *x == 0))
}

/// The report for `F = A + L C`, exact `a`, `c`, `l` (an f64 gain can be
/// passed exactly through [`super::gains::exact_from_f64`]).
pub fn analyze(a: &QMatrix, c: &QMatrix, l: &QMatrix) -> Conditioning {
    let n = a.len();
    let f = q::add(a, &q::mul(l, c));
    let gain_norm = spectral_norm(l);
    let gain_max = l
        .iter()
        .flatten()
        .map(|x| scalar::to_f64_nearest(x).abs())
        .fold(0.0, f64::max);

    // Transient: stop at an exact zero power, once the norm has fallen a
    // millionfold below the peak (after n steps), or at the horizon.
    let mut power = identity(n);
    let (mut peak, mut peak_step, mut nilpotent_at) = (1.0f64, 0usize, None);
    let mut horizon = 0;
    for k in 1..=MAX_HORIZON {
        power = q::mul(&f, &power);
        horizon = k;
        if is_zero(&power) {
            nilpotent_at = Some(k);
            break;
        }
        let norm = spectral_norm(&power);
        if norm > peak {
            peak = norm;
            peak_step = k;
        }
        if k >= n && norm < 1e-6 * peak {
            break;
        }
        // Exact powers grow by the bits of F per step; past this size the
        // peak (always early for a stable design) has long been seen.
        let bits = power
            .iter()
            .flatten()
            .map(crate::algebra::expr::rational_bits)
            .max()
            .unwrap_or(0);
        if bits > MAX_POWER_BITS {
            break;
        }
    }

    let noise_gain = lyapunov(&f, &q::mul(l, &q::transpose(l))).map(|p| {
        (0..n)
            .map(|i| scalar::to_f64_nearest(&p[i][i]).max(0.0).sqrt())
            .collect()
    });
    Conditioning {
        gain_norm,
        gain_max,
        peak,
        peak_step,
        nilpotent_at,
        horizon,
        noise_gain,
    }
}

fn identity(n: usize) -> QMatrix {
    (0..n)
        .map(|i| (0..n).map(|j| Rational::from(u32::from(i == j))).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(x: i64, d: u64) -> Rational {
        Rational::from((x, d))
    }

    #[test]
    fn spectral_norm_is_exact_scaling_invariant_beyond_the_f64_range() {
        // ‖[[3, 4]]‖₂ = 5; scaled by 2^±2000 the entries have no f64 image,
        // yet the norm of the scaled matrix is 5·2^-2000 (flushes to 0 in
        // f64) and 5·2^2000 (saturates to +∞), never NaN or a panic.
        let m = |e: i64| vec![vec![q(3, 1) * power_of_two(e), q(4, 1) * power_of_two(e)]];
        assert_eq!(spectral_norm(&m(0)), 5.0);
        assert_eq!(spectral_norm(&m(-2000)), 0.0);
        assert_eq!(spectral_norm(&m(2000)), f64::INFINITY);
        // Within range after scaling back: 5·2^1000 and 5·2^-1000 are f64.
        assert_eq!(spectral_norm(&m(1000)), 5.0 * 2f64.powi(1000));
        assert_eq!(spectral_norm(&m(-1000)), 5.0 * 2f64.powi(-1000));
        assert_eq!(spectral_norm(&vec![vec![q(0, 1)]]), 0.0);
    }

    #[test]
    fn scalar_lyapunov_is_the_geometric_series() {
        // e⁺ = f e + l v: Var = l² / (1 − f²). f = 1/2, l = 1: 4/3.
        let p = lyapunov(&vec![vec![q(1, 2)]], &vec![vec![q(1, 1)]]).unwrap();
        assert_eq!(p[0][0], q(4, 3));
        // Unstable: no steady state.
        assert!(lyapunov(&vec![vec![q(2, 1)]], &vec![vec![q(1, 1)]]).is_none());
    }

    #[test]
    fn deadbeat_double_integrator() {
        // A = [[1, h], [0, 1]], C = [1 0], L = (−2, −1/h), h = 1/2.
        let a = vec![vec![q(1, 1), q(1, 2)], vec![q(0, 1), q(1, 1)]];
        let c = vec![vec![q(1, 1), q(0, 1)]];
        let l = vec![vec![q(-2, 1)], vec![q(-2, 1)]];
        let r = analyze(&a, &c, &l);
        assert_eq!(r.nilpotent_at, Some(2));
        // P = L Lᵀ + F L Lᵀ Fᵀ, F L = (−1 + (−2)/2·… ) computed by hand:
        // F = [[−1, 1/2], [−2, 1]], F L = (2 − 1, 4 − 2) = (1, 2);
        // P_11 = 4 + 1 = 5, P_22 = 4 + 4 = 8.
        let ng = r.noise_gain.unwrap();
        assert!((ng[0] - 5f64.sqrt()).abs() < 1e-15);
        assert!((ng[1] - 8f64.sqrt()).abs() < 1e-15);
        assert!((r.gain_norm - 8f64.sqrt()).abs() < 1e-15);
    }
}
