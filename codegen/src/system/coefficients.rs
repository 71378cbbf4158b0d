//! The gain as an affine function of the characteristic-polynomial
//! coefficients (one output or one input).
//!
//! With `m = 1` the gain is unique for a given spectrum and — by Ackermann's
//! formula, `L = −φ(A) O⁻¹ eₙ` with `φ(z) = zⁿ + Σ cᵢ zⁱ` — affine in the
//! coefficients: `L(c) = L_base + Σᵢ cᵢ vᵢ`. The decomposition is run once
//! with symbolic poles `z₁ … zₙ`; since `c_{n−k} = (−1)ᵏ e_k(z)` and the
//! monomial `z₁ z₂ ⋯ z_k` occurs in the elementary symmetric polynomial
//! `e_k` only, `v_{n−k}` is `(−1)ᵏ` times the coefficient of that monomial,
//! and `L_base` is the gain at `z = 0` (the deadbeat gain). The denominators
//! do not involve the poles (the recursion never divides by a Φ block), so
//! the extraction works on numerators alone.
//!
//! This gives (a) the `coefficients` pole-set form — complex pairs at run
//! time, and much smaller formulas — and (b) the symbolic-pole gain written
//! through the symmetric functions of its poles, used when that is smaller.

use crate::algebra::{AlgebraError, RationalFunction, Ring};
use rug::Rational;
use std::sync::Arc;

/// `L(c) = base + Σᵢ cᵢ · per_coefficient[i]`, entries row-major like the gain.
#[derive(Clone, Debug, PartialEq)]
pub struct CoefficientForm {
    /// The gain at `c = 0` (all poles at zero).
    pub base: Vec<Vec<RationalFunction>>,
    /// `vᵢ = ∂L/∂cᵢ` for `i = 0..n`.
    pub per_coefficient: Vec<Vec<Vec<RationalFunction>>>,
}

/// Splits a gain derived with symbolic poles `poles` (variables of its
/// ring) into its coefficient form over `target` (the ring without them).
pub fn split(
    gain: &[Vec<RationalFunction>],
    poles: &[usize],
    target: &Arc<Ring>,
) -> Result<CoefficientForm, AlgebraError> {
    let n = poles.len();
    // Coefficient of Π_{i<k} z_i in r, with all other poles at exponent 0,
    // moved to `target` before the one gcd (fewer variables).
    let extract = |r: &RationalFunction, k: usize| -> Result<RationalFunction, AlgebraError> {
        let monomial: Vec<(usize, u32)> = poles
            .iter()
            .enumerate()
            .map(|(i, &z)| (z, u32::from(i < k)))
            .collect();
        // Selected before the content is applied: the part is the smaller.
        let part = r
            .numer()
            .coefficient_of_monomial(&monomial)
            .scale(r.content())
            .in_ring(target)?;
        RationalFunction::new(&part, &r.denom().in_ring(target)?)
    };
    let map = |k: usize, sign: bool| -> Result<Vec<Vec<RationalFunction>>, AlgebraError> {
        gain.iter()
            .map(|row| {
                row.iter()
                    .map(|r| {
                        let v = extract(r, k)?;
                        Ok(if sign { -&v } else { v })
                    })
                    .collect()
            })
            .collect()
    };
    let base = map(0, false)?;
    // v_{n−k} = (−1)^k · [z₁⋯z_k] L.
    let mut per_coefficient = vec![Vec::new(); n];
    for k in 1..=n {
        per_coefficient[n - k] = map(k, k % 2 == 1)?;
    }
    Ok(CoefficientForm {
        base,
        per_coefficient,
    })
}

/// `base + Σ cᵢ vᵢ` for given coefficient values (in the form's ring).
pub fn assemble(
    form: &CoefficientForm,
    coefficients: &[RationalFunction],
) -> Result<Vec<Vec<RationalFunction>>, AlgebraError> {
    let mut out = form.base.clone();
    for (c, v) in coefficients.iter().zip(&form.per_coefficient) {
        for (row, vrow) in out.iter_mut().zip(v) {
            for (x, y) in row.iter_mut().zip(vrow) {
                *x = x.try_add(&c.try_mul(y)?)?;
            }
        }
    }
    Ok(out)
}

/// The exact gain at numeric values (`sys`, one output or one input) for
/// the monic characteristic polynomial `z^n + c_{n−1} z^{n−1} + … + c_0`:
/// the same split as the symbolic form ([`split`], [`assemble`]), over a
/// ring whose only variables are the auxiliary poles. This is how `place`
/// and `simulate` place a `coefficients` pole set, or complex pairs with a
/// single output, where every level of the decomposition takes one real
/// pole.
pub fn numeric_gain(
    sys: &crate::system::ExactSystem,
    coefficients: &[Rational],
) -> Result<crate::linalg::q::QMatrix, String> {
    use crate::epp::PoleBlock;
    use crate::linalg::rational_function::ExactBackend;
    let (n, m) = (sys.n(), sys.m());
    if m != 1 {
        return Err(format!(
            "the characteristic-polynomial form needs a single output (input), where the gain is \
             unique; this system has m = {m}"
        ));
    }
    if coefficients.len() != n {
        return Err(format!("{} coefficients for n = {n}", coefficients.len()));
    }
    let aux: Vec<String> = (1..=n).map(|i| format!("__z{i}")).collect();
    let ring = Ring::new(&aux).map_err(|e| e.to_string())?;
    let constants = Ring::new::<&str>(&[]).map_err(|e| e.to_string())?;
    let mut be = ExactBackend::new(&ring);
    let in_ring = sys.to_backend(&be, |q| RationalFunction::constant(&ring, q.clone()));
    let poles: Vec<PoleBlock<RationalFunction>> = aux
        .iter()
        .map(|z| RationalFunction::var(&ring, z).map(PoleBlock::Real))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let solved = in_ring
        .decompose(&mut be, &poles)
        .map_err(|e| e.to_string())?;
    if let Some(e) = be.error() {
        return Err(format!("engine: {e}"));
    }
    let gain = crate::system::rows(&be, &solved.gain);
    let idx: Vec<usize> = aux.iter().filter_map(|z| ring.index_of(z)).collect();
    let form = split(&gain, &idx, &constants).map_err(|e| format!("engine: {e}"))?;
    let cs: Vec<RationalFunction> = coefficients
        .iter()
        .map(|c| RationalFunction::constant(&constants, c.clone()))
        .collect();
    let assembled = assemble(&form, &cs).map_err(|e| format!("engine: {e}"))?;
    assembled
        .iter()
        .map(|row| {
            row.iter()
                .map(|r| r.eval_rational(&[]).map_err(|e| format!("engine: {e}")))
                .collect()
        })
        .collect()
}
