//! Symbolic discretization of a continuous-time model (`continuous = true`),
//! over the rational functions of the parameters.
//!
//! * `"zoh"` (zero-order hold): `A_d = e^{A h}`, `B_d = ∫_0^h e^{A τ} dτ B`.
//!   Exact as a polynomial in `h` when `A` is nilpotent over the rational
//!   functions (decided exactly: `A^k = 0` for some `k ≤ n`): then
//!   `A_d = Σ_{k<n} A^k h^k/k!`, `B_d = Σ_{k<n} A^k h^{k+1}/(k+1)! B`.
//!   Otherwise there is no closed form here; the spec keeps the continuous
//!   matrices and the numeric commands compute the hold at the values
//!   (`linalg::expm`).
//! * `"tustin"` (bilinear, state-preserving): `A_d = (I − A h/2)^{-1}(I + A h/2)`,
//!   `B_d = (I − A h/2)^{-1} B h`, `C` unchanged. These are the `A_d`, `B_d`
//!   of SciPy's `cont2discrete(method="bilinear")`, which also changes the
//!   output map (`C (I − A h/2)^{-1}`, `D + C B_d/2`); the observer here keeps
//!   the state of the continuous model and its `C`.
//!
//! Results come back as expression trees (each entry printed from its
//! canonical rational function and parsed back, so trees are as small as the
//! function is).

use crate::algebra::expr::Expr;
use crate::algebra::{RationalFunction, Ring};
use std::sync::Arc;

type RfMatrix = Vec<Vec<RationalFunction>>;

/// Most terms (numerators and denominators, all entries) a matrix of the
/// symbolic discretization may reach: keeps a hostile spec's load fast (a
/// real model's hold or Tustin matrix has tens to hundreds).
const MAX_TERMS: usize = 50_000;

fn check_size(m: &RfMatrix) -> Result<(), String> {
    let terms: usize = m
        .iter()
        .flatten()
        .map(|r| r.numer().nterms() + r.denom().nterms())
        .sum();
    if terms > MAX_TERMS {
        return Err(format!(
            "the discretized matrices grow past {MAX_TERMS} terms; give the discrete-time \
             matrices instead"
        ));
    }
    Ok(())
}

/// What a symbolic discretization gives.
pub(super) enum Symbolic {
    /// `A_d` and `B_d` (when `B` was given) as expressions.
    Exact(Vec<Vec<Expr>>, Option<Vec<Vec<Expr>>>),
    /// The zero-order hold has no closed form (A is not nilpotent): the
    /// reason, for the symbolic commands' refusal.
    NoClosedForm(String),
}

fn to_field(ring: &Arc<Ring>, m: &[Vec<Expr>]) -> Result<RfMatrix, String> {
    m.iter()
        .map(|row| {
            row.iter()
                .map(|e| {
                    RationalFunction::from_expr(ring, e).map_err(|err| format!("`{e}`: {err}"))
                })
                .collect()
        })
        .collect()
}

fn to_exprs(m: &RfMatrix) -> Result<Vec<Vec<Expr>>, String> {
    m.iter()
        .map(|row| {
            row.iter()
                .map(|r| {
                    let e = Expr::parse(&r.to_string()).map_err(|e| e.to_string())?;
                    if e.depth() > super::MAX_EXPR_DEPTH {
                        return Err(format!(
                            "a discretized entry nests {} deep (at most {})",
                            e.depth(),
                            super::MAX_EXPR_DEPTH
                        ));
                    }
                    Ok(e)
                })
                .collect()
        })
        .collect()
}

fn mul(a: &RfMatrix, b: &RfMatrix, ring: &Arc<Ring>) -> Result<RfMatrix, String> {
    let cols = b.first().map_or(0, Vec::len);
    a.iter()
        .map(|row| {
            (0..cols)
                .map(|j| {
                    let mut s = RationalFunction::zero(ring);
                    for (k, x) in row.iter().enumerate() {
                        if !x.is_zero() && !b[k][j].is_zero() {
                            let t = x.try_mul(&b[k][j]).map_err(|e| e.to_string())?;
                            s = s.try_add(&t).map_err(|e| e.to_string())?;
                        }
                    }
                    Ok(s)
                })
                .collect()
        })
        .collect()
}

fn scale(m: &RfMatrix, c: &RationalFunction) -> Result<RfMatrix, String> {
    m.iter()
        .map(|r| {
            r.iter()
                .map(|x| x.try_mul(c).map_err(|e| e.to_string()))
                .collect()
        })
        .collect()
}

fn add(a: &RfMatrix, b: &RfMatrix) -> Result<RfMatrix, String> {
    a.iter()
        .zip(b)
        .map(|(ra, rb)| {
            ra.iter()
                .zip(rb)
                .map(|(x, y)| x.try_add(y).map_err(|e| e.to_string()))
                .collect()
        })
        .collect()
}

fn identity(n: usize, ring: &Arc<Ring>) -> RfMatrix {
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i == j {
                        RationalFunction::one(ring)
                    } else {
                        RationalFunction::zero(ring)
                    }
                })
                .collect()
        })
        .collect()
}

/// The zero-order hold, exact where `A` is nilpotent.
pub(super) fn zoh(
    params: &[String],
    a: &[Vec<Expr>],
    b: Option<&Vec<Vec<Expr>>>,
    step: &Expr,
) -> Result<Symbolic, String> {
    let ring = Ring::new(params).map_err(|e| e.to_string())?;
    let n = a.len();
    let af = to_field(&ring, a)?;
    let h = RationalFunction::from_expr(&ring, step).map_err(|e| e.to_string())?;
    // Powers A^k h^k / k! until A^k = 0 (at the latest k = n).
    let mut terms: Vec<RfMatrix> = vec![identity(n, &ring)];
    let mut power = identity(n, &ring);
    let mut nilpotent = false;
    for _ in 1..=n {
        power = mul(&power, &af, &ring)?;
        check_size(&power)?;
        if power
            .iter()
            .all(|r| r.iter().all(RationalFunction::is_zero))
        {
            nilpotent = true;
            break;
        }
        terms.push(power.clone());
    }
    if !nilpotent {
        return Ok(Symbolic::NoClosedForm(
            "the zero-order hold e^{A h} of this A has no terminating series (A is not \
             nilpotent: it has a nonzero eigenvalue), so it has no closed form in the \
             parameters here; the numeric commands (place, simulate, tune) compute it at the \
             values, to 2^-100; for a closed form use `discretization = \"tustin\"`, or give \
             the discrete-time matrices"
                .into(),
        ));
    }
    // A_d = Σ A^k h^k/k!,  Γ = Σ A^k h^{k+1}/(k+1)!  (B_d = Γ B).
    let mut ad = identity(n, &ring);
    let mut gamma = scale(&identity(n, &ring), &h)?;
    let mut hk = RationalFunction::one(&ring); // h^k / k!
    for (k, t) in terms.iter().enumerate().skip(1) {
        let kk = RationalFunction::constant(&ring, k as u32);
        hk = hk
            .try_mul(&h)
            .and_then(|x| x.try_div(&kk))
            .map_err(|e| e.to_string())?;
        let next = hk
            .try_mul(&h)
            .and_then(|x| x.try_div(&RationalFunction::constant(&ring, (k + 1) as u32)))
            .map_err(|e| e.to_string())?;
        ad = add(&ad, &scale(t, &hk)?)?;
        gamma = add(&gamma, &scale(t, &next)?)?;
        check_size(&ad)?;
    }
    let bd = match b {
        Some(b) => Some(to_exprs(&mul(&gamma, &to_field(&ring, b)?, &ring)?)?),
        None => None,
    };
    Ok(Symbolic::Exact(to_exprs(&ad)?, bd))
}

/// Tustin (bilinear, state-preserving).
pub(super) fn tustin(
    params: &[String],
    a: &[Vec<Expr>],
    b: Option<&Vec<Vec<Expr>>>,
    step: &Expr,
) -> Result<Symbolic, String> {
    let ring = Ring::new(params).map_err(|e| e.to_string())?;
    let n = a.len();
    let af = to_field(&ring, a)?;
    let h = RationalFunction::from_expr(&ring, step).map_err(|e| e.to_string())?;
    let half_h = h
        .try_div(&RationalFunction::constant(&ring, 2u32))
        .map_err(|e| e.to_string())?;
    let ah2 = scale(&af, &half_h)?;
    let neg = ah2
        .iter()
        .map(|r| r.iter().map(|x| -x).collect())
        .collect::<RfMatrix>();
    let minus = add(&identity(n, &ring), &neg)?;
    let plus = add(&identity(n, &ring), &ah2)?;
    let inv = inverse(&minus, &ring)?;
    let ad = mul(&inv, &plus, &ring)?;
    check_size(&ad)?;
    let bd = match b {
        Some(b) => {
            let bh = scale(&to_field(&ring, b)?, &h)?;
            Some(to_exprs(&mul(&inv, &bh, &ring)?)?)
        }
        None => None,
    };
    Ok(Symbolic::Exact(to_exprs(&ad)?, bd))
}

/// Gauss–Jordan over the rational functions; a pivot is any entry that is
/// not identically zero.
fn inverse(m: &RfMatrix, ring: &Arc<Ring>) -> Result<RfMatrix, String> {
    let n = m.len();
    let mut a: RfMatrix = m.to_vec();
    let mut inv = identity(n, ring);
    let e = |x: crate::algebra::AlgebraError| x.to_string();
    for col in 0..n {
        let Some(p) = (col..n).find(|&r| !a[r][col].is_zero()) else {
            return Err("I - A·step/2 is singular for every value of the parameters".into());
        };
        a.swap(col, p);
        inv.swap(col, p);
        let piv = a[col][col].inv().map_err(e)?;
        for j in 0..n {
            a[col][j] = a[col][j].try_mul(&piv).map_err(e)?;
            inv[col][j] = inv[col][j].try_mul(&piv).map_err(e)?;
        }
        check_size(&inv)?;
        for r in 0..n {
            if r == col || a[r][col].is_zero() {
                continue;
            }
            let f = a[r][col].clone();
            for j in 0..n {
                let t = f.try_mul(&a[col][j]).map_err(e)?;
                a[r][j] = a[r][j].try_sub(&t).map_err(e)?;
                let t = f.try_mul(&inv[col][j]).map_err(e)?;
                inv[r][j] = inv[r][j].try_sub(&t).map_err(e)?;
            }
        }
    }
    Ok(inv)
}
