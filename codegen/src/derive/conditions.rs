//! Validity conditions of a derived gain.
//!
//! A closed-form gain holds where none of the polynomials the derivation
//! divided by vanishes: the pivots of every elimination and rank decision the
//! recursion made (recorded by the exact backend), and the denominators of
//! the result. They are reduced to a pairwise coprime, squarefree basis by
//! gcd refinement. A factor that cannot vanish for real parameters — every
//! monomial an even power, every coefficient positive, a constant term, such
//! as the `1 + a13^2` of a normalization — is not a condition and is left out.

use crate::algebra::{coprime_squarefree_basis, AlgebraError, Poly, RationalFunction};

/// A polynomial that must be nonzero.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Condition {
    /// The factor, primitive with positive leading coefficient.
    pub factor: Poly,
    /// Whether it divides a denominator of the final gain. A factor that
    /// only a pivot of the recursion needed is reported too: where it
    /// vanishes the recursion's construction breaks down, even if the final
    /// formula extends continuously across it.
    pub in_formula: bool,
}

/// Whether `p` is positive for every real point: all exponents even, all
/// coefficients positive, and a nonzero constant term.
pub fn is_positive_definite(p: &Poly) -> bool {
    let terms = p.terms();
    let has_constant = terms.iter().any(|(e, _)| e.iter().all(|&k| k == 0));
    has_constant
        && terms
            .iter()
            .all(|(e, c)| *c > 0 && e.iter().all(|k| k % 2 == 0))
}

/// Splits `p` into factors without factoring over Q: the monomial part
/// (each variable on its own) and, variable by variable, the content with
/// respect to that variable. `Ω·Jy·(Jx + Jy − Jz)` comes apart into its
/// three conditions this way, which gcd refinement alone cannot do for a
/// single polynomial. The product of the result is `p` up to a constant.
pub fn split_factors(p: &Poly) -> Vec<Poly> {
    let ring = p.ring().clone();
    if p.is_constant() {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut rest = p.clone();
    // Monomial part.
    let terms = rest.terms();
    for k in 0..ring.nvars() {
        let e = terms.iter().map(|(m, _)| m[k]).min().unwrap_or(0);
        if e > 0 {
            let x = Poly::var(&ring, &ring.vars()[k]).expect("variable of the ring");
            for _ in 0..e {
                out.push(x.clone());
                rest = rest.try_div_exact(&x).unwrap_or(rest);
            }
        }
    }
    // Contents with respect to each variable, recursively.
    let mut work = vec![rest];
    while let Some(q) = work.pop() {
        if q.is_constant() {
            continue;
        }
        let split = (0..ring.nvars()).find_map(|k| {
            let coeffs = q.coefficients_in(k);
            if coeffs.len() < 2 {
                return None;
            }
            let mut g = coeffs[0].1.clone();
            for (_, c) in &coeffs[1..] {
                g = g.gcd(c).ok()?;
                if g.is_constant() {
                    return None;
                }
            }
            let cofactor = q.try_div_exact(&g).ok()?;
            Some((g, cofactor))
        });
        match split {
            Some((g, cofactor)) => {
                work.push(g);
                work.push(cofactor);
            }
            None => out.push(q.primitive_part()),
        }
    }
    out
}

/// The conditions of a gain with the given recorded pivots.
pub fn collect(
    gain: &[Vec<RationalFunction>],
    pivots: &[Poly],
) -> Result<Vec<Condition>, AlgebraError> {
    let dens: Vec<Poly> = gain
        .iter()
        .flatten()
        .map(|r| r.denom().clone())
        .filter(|d| !d.is_constant())
        .collect();
    let mut all = dens.clone();
    all.extend(pivots.iter().filter(|p| !p.is_constant()).cloned());
    if all.is_empty() {
        return Ok(Vec::new());
    }
    let pieces: Vec<Poly> = all.iter().flat_map(split_factors).collect();
    let basis = coprime_squarefree_basis(&pieces)?;
    let mut out: Vec<Condition> = basis
        .into_iter()
        .filter(|f| !is_positive_definite(f))
        .map(|factor| {
            let in_formula = dens.iter().any(|d| d.try_div_exact(&factor).is_ok());
            Condition { factor, in_formula }
        })
        .collect();
    // Stable: formula factors first, each group in the basis' canonical order.
    out.sort_by_key(|c| !c.in_formula);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algebra::Ring;

    #[test]
    fn positive_definite_factors_are_recognised() {
        let r = Ring::new(&["a", "h"]).unwrap();
        let p = |s: &str| RationalFunction::parse(&r, s).unwrap().to_poly().unwrap();
        assert!(is_positive_definite(&p("1 + a^2")));
        assert!(is_positive_definite(&p("3 + a^2*h^4 + h^2")));
        assert!(!is_positive_definite(&p("a^2 + h^2")));
        assert!(!is_positive_definite(&p("1 - a^2")));
        assert!(!is_positive_definite(&p("1 + a")));
    }

    #[test]
    fn conditions_merge_pivots_and_denominators() {
        let r = Ring::new(&["a", "h"]).unwrap();
        let f = |s: &str| RationalFunction::parse(&r, s).unwrap();
        let gain = vec![vec![f("1/(a*h^2)")], vec![f("(a + 1)/(h*(a - h))")]];
        let pivots = vec![
            f("h*(1 + a^2)").to_poly().unwrap(),
            f("a + h").to_poly().unwrap(),
        ];
        let c = collect(&gain, &pivots).unwrap();
        let shown: Vec<(String, bool)> = c
            .iter()
            .map(|c| (c.factor.to_string(), c.in_formula))
            .collect();
        assert_eq!(
            shown,
            vec![
                ("h".to_string(), true),
                ("a".to_string(), true),
                ("a - h".to_string(), true),
                ("a + h".to_string(), false),
            ]
        );
    }
}
