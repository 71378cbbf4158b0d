//! The matrix exponential over Q, exact where its series terminates and
//! otherwise certified to a stated absolute error: what the zero-order hold
//! and Van Loan's noise discretization compute at numeric parameter values.
//!
//! # Method
//!
//! For `M` (square, exact rationals):
//!
//! 1. **Nilpotent `M`**: the powers `M^k` are computed exactly; when one is
//!    the zero matrix (at the latest `M^dim`), `e^M = Σ_{k<K} M^k/k!` is a
//!    finite sum and the result is exact (error bound 0).
//! 2. **Otherwise, scaling and squaring with dyadic rounding**: `s ≥ 0` is the
//!    least with `‖M‖/2^s ≤ 1/2` (∞-norm, computed exactly); `X = M/2^s`. The
//!    Taylor sum `T = Σ_{k≤N} X^k/k!` is formed with each power rounded to the
//!    nearest multiple of `2^-w`, `N` the least order whose tail bound
//!    `2 ‖X‖^{N+1}/(N+1)!` (valid for ‖X‖ ≤ 1/2, the tail being dominated by a
//!    geometric series of ratio ≤ 1/4) is ≤ `2^-w`; then `T` is squared `s`
//!    times, each square rounded to `2^-w`. The error `ε` (an ∞-norm bound of
//!    computed − exact) is carried exactly in rationals through every step:
//!    a rounding adds `dim · 2^-(w+1)`, a product `Ŷ = X̂ X̂` turns `ε` into
//!    `(2‖X̂‖ + ε) ε`, a truncated tail adds its bound, and each rounded power
//!    `P̂_k = round(P̂_{k-1} X/k)` carries `ε_k ≤ ε_{k-1}‖X‖/k + rounding`.
//!    If the final bound exceeds the target, `w` is doubled and the whole
//!    computation repeated (up to a limit; past it the input is refused).
//!
//! The entries of the result are exact dyadic rationals; the bound holds for
//! each entry (an entry's error is at most the ∞-norm of the error matrix).

use super::q::QMatrix;
use rug::{Integer, Rational};

/// The largest working precision tried, in bits. `h·‖A‖` near 2^60 would
/// need more; such a step is refused rather than computed for minutes.
const MAX_WORKING_BITS: u32 = 1 << 14;

/// The largest ∞-norm of the exponentiated matrix accepted.
const MAX_NORM: u32 = 512;

/// `e^M` and a bound of its error.
#[derive(Clone, Debug, PartialEq)]
pub struct Exponential {
    /// The computed `e^M` (exact rationals).
    pub value: QMatrix,
    /// An upper bound of every entry's absolute error (0 when exact).
    pub error_bound: Rational,
}

/// The ∞-norm (largest row sum of absolute values), exactly.
pub fn norm_inf(m: &QMatrix) -> Rational {
    let mut best = Rational::new();
    for row in m {
        let mut s = Rational::new();
        for x in row {
            s += Rational::from(x.abs_ref());
        }
        if s > best {
            best = s;
        }
    }
    best
}

fn identity(n: usize) -> QMatrix {
    (0..n)
        .map(|i| (0..n).map(|j| Rational::from(u32::from(i == j))).collect())
        .collect()
}

fn is_zero(m: &QMatrix) -> bool {
    m.iter().all(|r| r.iter().all(|x| *x == 0))
}

fn scale(m: &QMatrix, c: &Rational) -> QMatrix {
    m.iter()
        .map(|r| r.iter().map(|x| Rational::from(x * c)).collect())
        .collect()
}

/// Each entry to the nearest multiple of `2^-w` (ties away from zero).
fn round_dyadic(m: &QMatrix, w: u32) -> QMatrix {
    let unit = Integer::from(1) << w;
    m.iter()
        .map(|r| {
            r.iter()
                .map(|x| {
                    let scaled = Rational::from(x * &unit);
                    let k: Rational = scaled.round();
                    k / Rational::from(&unit)
                })
                .collect()
        })
        .collect()
}

/// `e^M` exactly when the series terminates, `None` otherwise.
pub fn expm_nilpotent(m: &QMatrix) -> Option<QMatrix> {
    let n = m.len();
    let mut sum = identity(n);
    let mut power = identity(n);
    let mut fact = Integer::from(1);
    for k in 1..=n {
        power = super::q::mul(&power, m);
        if is_zero(&power) {
            return Some(sum);
        }
        fact *= k as u32;
        let term = scale(&power, &Rational::from((Integer::from(1), fact.clone())));
        sum = super::q::add(&sum, &term);
    }
    None
}

/// `e^M` with every entry's absolute error at most `2^-target_bits`.
/// `Err` names why no such result was computed (a norm too large for the
/// working precision allowed).
pub fn expm(m: &QMatrix, target_bits: u32) -> Result<Exponential, String> {
    if let Some(value) = expm_nilpotent(m) {
        return Ok(Exponential {
            value,
            error_bound: Rational::new(),
        });
    }
    // e^{‖M‖} bounds every intermediate; past 2^9 the entries could need
    // thousands of bits (and e^512 is beyond f64 anyway): refused, not
    // computed for minutes.
    let norm = norm_inf(m);
    if norm > MAX_NORM {
        return Err(format!(
            "‖M‖∞ = {:.3e} (the step times the model's rates) is above {MAX_NORM}: the \
             exponential's entries may reach e^{MAX_NORM}, beyond f64; use a shorter step",
            norm.to_f64()
        ));
    }
    let target = Rational::from((Integer::from(1), Integer::from(1) << target_bits));
    let mut w = target_bits + 32;
    loop {
        let e = expm_at(m, w);
        if e.error_bound <= target {
            return Ok(e);
        }
        if w >= MAX_WORKING_BITS {
            return Err(format!(
                "the exponential was not certified to 2^-{target_bits} with {w} working bits \
                 (‖M‖∞ = {:.3e} is too large; use a smaller step)",
                norm_inf(m).to_f64()
            ));
        }
        w = (w * 2).min(MAX_WORKING_BITS);
    }
}

/// One scaling-and-squaring run at working precision `w`.
fn expm_at(m: &QMatrix, w: u32) -> Exponential {
    let n = m.len();
    let dim = Rational::from(n as u32);
    let rounding = Rational::from((Integer::from(1), Integer::from(1) << (w + 1))) * &dim;
    let norm = norm_inf(m);
    let half = Rational::from((1, 2));
    let mut s = 0u32;
    let mut scaled_norm = norm.clone();
    while scaled_norm > half {
        scaled_norm /= 2;
        s += 1;
    }
    let x = scale(
        m,
        &Rational::from((Integer::from(1), Integer::from(1) << s)),
    );
    let xn = scaled_norm; // ‖X‖ ≤ 1/2, exact
    let ulp = Rational::from((Integer::from(1), Integer::from(1) << w));
    // Taylor: P_0 = I exact; P_k = round(P_{k-1} X / k).
    let mut sum = identity(n);
    let mut power = identity(n);
    let mut power_err = Rational::new();
    let mut sum_err = Rational::new();
    let mut k = 0u32;
    // tail bound after order k: 2 ‖X‖^{k+1}/(k+1)!
    let mut xpow = xn.clone(); // ‖X‖^{k+1}
    let mut fact = Rational::from(1); // (k+1)!
    loop {
        let tail = Rational::from(&xpow * 2u32) / &fact;
        if tail <= ulp || xn == 0 {
            sum_err += tail;
            break;
        }
        k += 1;
        let exact_next = scale(&super::q::mul(&power, &x), &Rational::from((1, k)));
        power = round_dyadic(&exact_next, w);
        power_err = Rational::from(&power_err * &xn) / k + &rounding;
        sum = super::q::add(&sum, &power);
        sum_err += &power_err;
        xpow *= &xn;
        fact *= k + 1;
    }
    let mut value = sum;
    let mut err = sum_err;
    for _ in 0..s {
        let vn = norm_inf(&value);
        let sq = super::q::mul(&value, &value);
        value = round_dyadic(&sq, w);
        err = (Rational::from(&vn * 2u32) + &err) * &err + &rounding;
    }
    Exponential {
        value,
        error_bound: err,
    }
}

/// The zero-order hold of `ẋ = A x + B u` with step `h` (exact rational):
/// `A_d = e^{A h}`, `B_d = ∫_0^h e^{A τ} dτ B`, from the exponential of the
/// augmented matrix `[[A h, B h], [0, 0]]`. `b` may have no columns.
pub fn zoh(
    a: &QMatrix,
    b: &QMatrix,
    h: &Rational,
    target_bits: u32,
) -> Result<(QMatrix, QMatrix, Rational), String> {
    let n = a.len();
    let p = b.first().map_or(0, Vec::len);
    let mut m = vec![vec![Rational::new(); n + p]; n + p];
    for i in 0..n {
        for j in 0..n {
            m[i][j] = Rational::from(&a[i][j] * h);
        }
        for j in 0..p {
            m[i][n + j] = Rational::from(&b[i][j] * h);
        }
    }
    let e = expm(&m, target_bits)?;
    let ad = (0..n).map(|i| e.value[i][..n].to_vec()).collect();
    let bd = (0..n).map(|i| e.value[i][n..].to_vec()).collect();
    Ok((ad, bd, e.error_bound))
}

/// Van Loan's discretization of a continuous white noise of spectral density
/// `W` (n×n, symmetric) through `ẋ = A x + w`: `Q_d = ∫_0^h e^{A τ} W e^{Aᵀ τ} dτ`.
/// With `F = exp([[−A, W], [0, Aᵀ]] h)`, `Q_d = F22ᵀ F12`. The bound covers
/// the product of the two approximate blocks.
pub fn van_loan(
    a: &QMatrix,
    w: &QMatrix,
    h: &Rational,
    target_bits: u32,
) -> Result<(QMatrix, Rational), String> {
    let n = a.len();
    let target = Rational::from((Integer::from(1), Integer::from(1) << target_bits));
    let mut bits = target_bits;
    loop {
        let mut m = vec![vec![Rational::new(); 2 * n]; 2 * n];
        for i in 0..n {
            for j in 0..n {
                m[i][j] = Rational::from(-&a[i][j]) * h;
                m[i][n + j] = Rational::from(&w[i][j] * h);
                m[n + i][n + j] = Rational::from(&a[j][i] * h);
            }
        }
        let e = expm(&m, bits)?;
        let f12: QMatrix = (0..n).map(|i| e.value[i][n..].to_vec()).collect();
        let f22: QMatrix = (0..n).map(|i| e.value[n + i][n..].to_vec()).collect();
        let q = super::q::mul(&super::q::transpose(&f22), &f12);
        // The exact Q_d is symmetric; so is its approximation (averaging
        // with the transpose does not increase an entrywise error bound).
        let q: QMatrix = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| Rational::from(&q[i][j] + &q[j][i]) / 2u32)
                    .collect()
            })
            .collect();
        let eps = &e.error_bound;
        // ‖F22ᵀ‖∞ = ‖F22‖₁ ≤ n ‖F22‖∞ (and entrywise errors ≤ eps give an
        // ∞-norm error ≤ n eps): a product's error ≤ n(‖F22‖ + ‖F12‖ + n eps) eps.
        let nn = Rational::from(n as u32);
        let bound = if *eps == 0 {
            Rational::new()
        } else {
            (&nn * (norm_inf(&f22) + norm_inf(&f12) + Rational::from(&nn * eps))) * eps * &nn
        };
        if bound <= target {
            return Ok((q, bound));
        }
        if bits >= MAX_WORKING_BITS {
            return Err("Van Loan's exponential was not certified (step too large)".into());
        }
        bits = (bits * 2).min(MAX_WORKING_BITS);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(s: &str) -> Rational {
        s.parse().unwrap()
    }

    #[test]
    fn scalar_exponential_is_certified() {
        // e^1 against the exact series bracket: e lies in (Σ_{k≤30} 1/k!, that + 1/30!·2).
        let e = expm(&vec![vec![q("1")]], 100).unwrap();
        let mut lo = Rational::new();
        let mut f = Integer::from(1);
        for k in 0..40u32 {
            if k > 0 {
                f *= k;
            }
            lo += Rational::from((Integer::from(1), f.clone()));
        }
        // lo underestimates e by less than 2/40! < 2^-150.
        let diff = Rational::from(&e.value[0][0] - &lo).abs();
        assert!(e.error_bound <= Rational::from((1, Integer::from(1) << 100u32)));
        assert!(diff <= Rational::from((1, Integer::from(1) << 99u32)));
    }

    #[test]
    fn large_norm_needs_squaring_and_stays_certified() {
        // e^{-20}·e^{20} = 1: both certified, product within the bounds.
        let a = expm(&vec![vec![q("-20")]], 100).unwrap();
        let b = expm(&vec![vec![q("20")]], 100).unwrap();
        let p = Rational::from(&a.value[0][0] * &b.value[0][0]);
        let tol = Rational::from(&b.value[0][0] * &a.error_bound)
            + Rational::from(&a.value[0][0] * &b.error_bound)
            + Rational::from(&a.error_bound * &b.error_bound);
        assert!(Rational::from(&p - 1u32).abs() <= tol);
        assert!(a.error_bound <= Rational::from((1, Integer::from(1) << 100u32)));
    }

    #[test]
    fn nilpotent_is_exact() {
        let e = expm(
            &vec![
                vec![q("0"), q("1/10"), q("0")],
                vec![q("0"), q("0"), q("1/10")],
                vec![q("0"), q("0"), q("0")],
            ],
            100,
        )
        .unwrap();
        assert_eq!(e.error_bound, 0);
        assert_eq!(e.value[0][2], q("1/200"));
    }
}
