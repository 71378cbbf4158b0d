//! Factoring polynomials far enough for code generation — no complete
//! factorization over Q, only what is cheap and certain: the monomial part,
//! contents with respect to each variable (the engine's squarefree basis),
//! trial division by known factors (the validity conditions first), and
//! squarefree splitting (`gcd(f, ∂f/∂x)`). Every result is verified by
//! multiplying it back out.

use crate::algebra::{factor_multiplicities, AlgebraError, Poly};
use rug::Rational;

/// `p = x^mono · rest` with the largest monomial `x^mono`.
pub fn split_monomial(p: &Poly) -> Result<(Vec<u32>, Poly), AlgebraError> {
    let terms = p.terms();
    let nvars = p.ring().nvars();
    let mono: Vec<u32> = (0..nvars)
        .map(|k| terms.iter().map(|(e, _)| e[k]).min().unwrap_or(0))
        .collect();
    if mono.iter().all(|&e| e == 0) {
        return Ok((mono, p.clone()));
    }
    let rest: Vec<(Vec<u32>, Rational)> = terms
        .into_iter()
        .map(|(e, c)| (e.iter().zip(&mono).map(|(a, b)| a - b).collect(), c))
        .collect();
    Ok((mono, Poly::from_terms(p.ring(), &rest)?))
}

/// Squarefree pieces of `f` (with repetition), by `gcd(f, ∂f/∂x)`: in
/// characteristic 0 a repeated factor divides every partial derivative, so
/// one variable of positive degree decides.
fn squarefree_pieces(f: &Poly, out: &mut Vec<Poly>) -> Result<(), AlgebraError> {
    if f.is_constant() {
        return Ok(());
    }
    let Some(&k) = f.variables().first() else {
        return Ok(());
    };
    let g = f.gcd(&f.derivative(k))?;
    if g.is_constant() {
        out.push(f.primitive_part());
        return Ok(());
    }
    let cofactor = f.try_div_exact(&g)?;
    squarefree_pieces(&g, out)?;
    squarefree_pieces(&cofactor, out)
}

/// Factors `q` (primitive, positive leading coefficient, no monomial part)
/// into `(factor, multiplicity)` pairs, factors primitive with positive
/// leading coefficient, in order of discovery; `negated` when the product is
/// `−q`. New factors join `pool`, so later polynomials are tried against
/// them. Falls back to `[(q, 1)]` whenever verification fails.
pub fn factorize(q: &Poly, pool: &mut Vec<Poly>) -> Result<(Vec<(Poly, u32)>, bool), AlgebraError> {
    let mut found: Vec<Poly> = Vec::new();
    // Coprime squarefree factors with multiplicities (the engine's basis
    // splits monomial parts and contents per variable), one piece per power.
    let pieces_of_q: Vec<Poly> = factor_multiplicities(q)
        .1
        .into_iter()
        .flat_map(|(f, e)| std::iter::repeat_n(f, e as usize))
        .collect();
    for piece in pieces_of_q {
        let mut rest = piece;
        for f in pool.iter() {
            while !rest.is_constant() {
                match rest.try_div_exact(f) {
                    Ok(quot) => {
                        found.push(f.clone());
                        rest = quot;
                    }
                    Err(_) => break,
                }
            }
        }
        let mut pieces = Vec::new();
        squarefree_pieces(&rest, &mut pieces)?;
        for p in pieces {
            if !pool.contains(&p) {
                pool.push(p.clone());
            }
            found.push(p);
        }
    }
    let mut grouped: Vec<(Poly, u32)> = Vec::new();
    for f in found {
        let f = f.primitive_part();
        match grouped.iter_mut().find(|(g, _)| *g == f) {
            Some((_, m)) => *m += 1,
            None => grouped.push((f, 1)),
        }
    }
    let mut product = Poly::one(q.ring());
    for (f, m) in &grouped {
        product = product.try_mul(&f.pow(*m)?)?;
    }
    if product == *q {
        Ok((grouped, false))
    } else if product == -q {
        Ok((grouped, true))
    } else {
        Ok((vec![(q.clone(), 1)], false))
    }
}
