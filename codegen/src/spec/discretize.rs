//! Symbolic discretization of a continuous-time model (`continuous = true`),
//! over the rational functions of the parameters.
//!
//! * `"zoh"` (zero-order hold): `A_d = e^{A h}`, `B_d = ∫_0^h e^{A τ} dτ B`.
//!   Exact as a polynomial in `h` when `A` is nilpotent over the rational
//!   functions (decided exactly: `A^k = 0` for some `k ≤ n`): then
//!   `A_d = Σ_{k<n} A^k h^k/k!`, `B_d = Σ_{k<n} A^k h^{k+1}/(k+1)! B`.
//!   Otherwise, when every eigenvalue of `A` is a rational function of the
//!   parameters (the characteristic polynomial splits into linear factors
//!   over Q(parameters), decided by exact factorization), the hold is exact
//!   in the exponentials `E_i = e^{λ_i h}` of the nonzero eigenvalues, which
//!   become trailing arguments ([`zoh_in_exponentials`]). Otherwise there is
//!   no closed form here; the spec keeps the continuous matrices and the
//!   numeric commands compute the hold at the values (`linalg::expm`).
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
    /// `A_d` and `B_d` as expressions in the parameters and the
    /// exponentials `E_i = e^{λ_i h}`, which the list names (in argument
    /// order) with their eigenvalues `λ_i`.
    InExponentials {
        a: Vec<Vec<Expr>>,
        b: Option<Vec<Vec<Expr>>>,
        exponentials: Vec<super::ExponentialArgument>,
    },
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
        return zoh_in_exponentials(params, &af, b, &h);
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

/// The characteristic polynomial `det(s I − A)` as a polynomial in the
/// ring of `params` and the extra variable `s` (last), denominators
/// cleared: Faddeev–LeVerrier over the rational functions
/// (`M_k = A M_{k−1} + c_{n−k+1} I`, `c_{n−k} = −tr(A M_k)/k`).
fn charpoly_in(
    a: &RfMatrix,
    ring: &Arc<Ring>,
    with_s: &Arc<Ring>,
) -> Result<crate::algebra::Poly, String> {
    let e = |x: crate::algebra::AlgebraError| x.to_string();
    let n = a.len();
    let mut coefficients = vec![RationalFunction::zero(ring); n + 1];
    coefficients[n] = RationalFunction::one(ring);
    let mut m = vec![vec![RationalFunction::zero(ring); n]; n];
    for k in 1..=n {
        let mut next = mul(a, &m, ring)?;
        for (i, row) in next.iter_mut().enumerate() {
            row[i] = row[i].try_add(&coefficients[n - k + 1]).map_err(e)?;
        }
        m = next;
        check_size(&m)?;
        let am = mul(a, &m, ring)?;
        let mut trace = RationalFunction::zero(ring);
        for (i, row) in am.iter().enumerate() {
            trace = trace.try_add(&row[i]).map_err(e)?;
        }
        coefficients[n - k] = -&trace
            .try_div(&RationalFunction::constant(ring, k as u32))
            .map_err(e)?;
    }
    let s = RationalFunction::var(with_s, "__s").map_err(e)?;
    let mut chi = RationalFunction::zero(with_s);
    for c in coefficients.iter().rev() {
        chi = chi.try_mul(&s).map_err(e)?;
        chi = chi.try_add(&c.in_ring(with_s).map_err(e)?).map_err(e)?;
    }
    Ok(chi.numer_with_content())
}

/// The eigenvalues of `a` with their algebraic multiplicities, in the
/// order of the factorization of the characteristic polynomial, when
/// every one is a rational function of the parameters; otherwise the
/// reason (an irreducible factor of degree ≥ 2 in `s`).
fn rational_eigenvalues(
    params: &[String],
    a: &RfMatrix,
    ring: &Arc<Ring>,
) -> Result<Result<Vec<(RationalFunction, u32)>, String>, String> {
    let e = |x: crate::algebra::AlgebraError| x.to_string();
    let mut vars = params.to_vec();
    vars.push("__s".into());
    let with_s = Ring::new(&vars).map_err(e)?;
    let s_index = params.len();
    let chi = charpoly_in(a, ring, &with_s)?;
    let factors = chi.factor().map_err(e)?;
    let mut out: Vec<(RationalFunction, u32)> = Vec::new();
    for (f, multiplicity) in &factors.factors {
        match f.degree(s_index).unwrap_or(0) {
            // A factor in the parameters alone is a cleared denominator.
            0 => continue,
            1 => {
                let mut c0 = crate::algebra::Poly::zero(&with_s);
                let mut c1 = crate::algebra::Poly::zero(&with_s);
                for (d, c) in f.coefficients_in(s_index) {
                    if d == 0 {
                        c0 = c;
                    } else {
                        c1 = c;
                    }
                }
                let lambda = RationalFunction::new(&-&c0, &c1)
                    .and_then(|l| l.in_ring(ring))
                    .map_err(e)?;
                match out.iter_mut().find(|(l, _)| *l == lambda) {
                    Some((_, m)) => *m += multiplicity,
                    None => out.push((lambda, *multiplicity)),
                }
            }
            d => {
                let shown = RationalFunction::from_poly(f)
                    .to_string()
                    .replace("__s", "s");
                return Ok(Err(format!(
                    "the zero-order hold e^{{A h}} of this A has no closed form in the \
                     parameters here: A is not nilpotent and its characteristic polynomial has \
                     the irreducible factor `{shown}` of degree {d} in s, so not every \
                     eigenvalue is a rational function of the parameters (the hold is exact in \
                     the exponentials e^{{λ h}} only when they all are); the numeric commands \
                     (place, simulate, tune) compute it at the values, to 2^-100; for a closed \
                     form use `discretization = \"tustin\"`, or give the discrete-time matrices"
                )));
            }
        }
    }
    Ok(Ok(out))
}

/// The name of the argument `e^{λ_i h}` of the `i`-th nonzero eigenvalue
/// (1-based): `exp_lambda<i>`, with trailing underscores until it differs
/// from every parameter (a spec identifier cannot end the other way round).
fn exponential_name(i: usize, taken: &[String]) -> String {
    let mut name = format!("exp_lambda{i}");
    while taken.contains(&name) {
        name.push('_');
    }
    name
}

/// The zero-order hold of a non-nilpotent `A` whose eigenvalues are
/// rational functions `λ_i` of the parameters, exact in `E_i = e^{λ_i h}`.
///
/// The hold and its input integral come together from the augmented
/// matrix `M = [[A, B], [0, 0]]`: `e^{M h} = [[A_d, B_d], [0, I]]`
/// (Van Loan), whose eigenvalues are those of `A` and `p` more zeros.
/// `f(M)` for `f(s) = e^{s h}` is the Hermite interpolant of `f` on the
/// eigenvalues counted with multiplicity, in Newton's form (Putzer's
/// algorithm): `f(M) = Σ_k f[x_0…x_k] Π_{j<k} (M − x_j I)`, the nodes
/// `x_j` grouped by eigenvalue so that a run of equal nodes is a
/// confluent divided difference, `f[λ, …, λ] (k+1 nodes) = h^k E/k!` (the
/// `h e^{λh}` terms of a repeated eigenvalue). `E = 1` for `λ = 0`. The
/// divisions by `x_j − x_i` are by differences of distinct eigenvalues,
/// nonzero rational functions (they become validity conditions where they
/// vanish at some parameter values).
fn zoh_in_exponentials(
    params: &[String],
    af: &RfMatrix,
    b: Option<&Vec<Vec<Expr>>>,
    h: &RationalFunction,
) -> Result<Symbolic, String> {
    let e = |x: crate::algebra::AlgebraError| x.to_string();
    let ring = h.ring().clone();
    let eigenvalues = match rational_eigenvalues(params, af, &ring)? {
        Ok(v) => v,
        Err(why) => return Ok(Symbolic::NoClosedForm(why)),
    };
    let n = af.len();
    let bf = b.map(|b| to_field(&ring, b)).transpose()?;
    let p = bf.as_ref().and_then(|b| b.first()).map_or(0, Vec::len);
    // The exponential arguments, one per nonzero eigenvalue.
    let mut exponentials = Vec::new();
    let mut vars = params.to_vec();
    for (lambda, _) in &eigenvalues {
        if !lambda.is_zero() {
            let name = exponential_name(exponentials.len() + 1, params);
            let eigenvalue = Expr::parse(&lambda.to_string()).map_err(|e| e.to_string())?;
            vars.push(name.clone());
            exponentials.push(super::ExponentialArgument { name, eigenvalue });
        }
    }
    let ering = Ring::new(&vars).map_err(e)?;
    let lift = |r: &RationalFunction| r.in_ring(&ering).map_err(e);
    // Nodes, grouped: (λ, E) per node; the input columns add zeros.
    let mut nodes: Vec<(RationalFunction, RationalFunction)> = Vec::new();
    let mut next_exp = 0;
    let has_zero = eigenvalues.iter().any(|(l, _)| l.is_zero());
    for (lambda, multiplicity) in &eigenvalues {
        let (exp, extra) = if lambda.is_zero() {
            (RationalFunction::one(&ering), p)
        } else {
            next_exp += 1;
            let name = &exponentials[next_exp - 1].name;
            (RationalFunction::var(&ering, name).map_err(e)?, 0)
        };
        for _ in 0..(*multiplicity as usize + extra) {
            nodes.push((lift(lambda)?, exp.clone()));
        }
    }
    if !has_zero {
        for _ in 0..p {
            nodes.push((
                RationalFunction::zero(&ering),
                RationalFunction::one(&ering),
            ));
        }
    }
    let size = n + p;
    debug_assert_eq!(nodes.len(), size);
    let hh = lift(h)?;
    // Newton coefficients f[x_0…x_k] of f(s) = e^{s h}.
    let mut dd: Vec<RationalFunction> = nodes.iter().map(|(_, x)| x.clone()).collect();
    let mut newton = vec![dd[0].clone()];
    let mut hk = RationalFunction::one(&ering); // h^k / k!
    for k in 1..size {
        hk = hk
            .try_mul(&hh)
            .and_then(|x| x.try_div(&RationalFunction::constant(&ering, k as u32)))
            .map_err(e)?;
        for j in (k..size).rev() {
            dd[j] = if nodes[j].0 == nodes[j - k].0 {
                hk.try_mul(&nodes[j].1).map_err(e)?
            } else {
                dd[j]
                    .try_sub(&dd[j - 1])
                    .and_then(|d| d.try_div(&nodes[j].0.try_sub(&nodes[j - k].0)?))
                    .map_err(e)?
            };
        }
        newton.push(dd[k].clone());
    }
    // M = [[A, B], [0, 0]] over the ring with the exponentials.
    let mut m = vec![vec![RationalFunction::zero(&ering); size]; size];
    for i in 0..n {
        for j in 0..n {
            m[i][j] = lift(&af[i][j])?;
        }
        if let Some(bf) = &bf {
            for j in 0..p {
                m[i][n + j] = lift(&bf[i][j])?;
            }
        }
    }
    let mut product = identity(size, &ering);
    let mut sum = scale(&product, &newton[0])?;
    for k in 1..size {
        let mut shifted = m.clone();
        for (i, row) in shifted.iter_mut().enumerate() {
            row[i] = row[i].try_sub(&nodes[k - 1].0).map_err(e)?;
        }
        product = mul(&product, &shifted, &ering)?;
        check_size(&product)?;
        sum = add(&sum, &scale(&product, &newton[k])?)?;
        check_size(&sum)?;
    }
    let ad: RfMatrix = sum[..n].iter().map(|r| r[..n].to_vec()).collect();
    let bd: Option<RfMatrix> = bf
        .as_ref()
        .map(|_| sum[..n].iter().map(|r| r[n..].to_vec()).collect());
    Ok(Symbolic::InExponentials {
        a: to_exprs(&ad)?,
        b: bd.as_ref().map(to_exprs).transpose()?,
        exponentials,
    })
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
