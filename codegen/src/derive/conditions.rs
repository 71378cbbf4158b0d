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
    let mut all: Vec<Poly> = Vec::new();
    for p in dens.iter().chain(pivots) {
        if !p.is_constant() && !all.contains(p) {
            all.push(p.clone());
        }
    }
    if all.is_empty() {
        return Ok(Vec::new());
    }
    // Smallest first, and each one stripped of the factors already known
    // before it reaches the basis computation: the pivots and denominators
    // of a derivation are mostly products of a few small factors (h, Ω, the
    // inertias), and the basis' splitting (contents and derivative gcds per
    // variable) is what costs — callgrind on roll/yaw: 86 % of the
    // derivation before this, when every raw pivot went through it.
    all.sort_by(|a, b| a.nterms().cmp(&b.nterms()).then_with(|| a.canonical_cmp(b)));
    let mut basis: Vec<Poly> = Vec::new();
    for p in all {
        let mut rest = p;
        for f in &basis {
            while !rest.is_constant() {
                match rest.try_div_exact(f) {
                    Ok(q) => rest = q,
                    Err(_) => break,
                }
            }
        }
        if !rest.is_constant() {
            // The engine's basis splits contents per variable, so a factor
            // like Ω·Jy·(Jx + Jy − Jz) comes apart into its three conditions.
            basis.push(rest);
            basis = coprime_squarefree_basis(&basis)?;
        }
    }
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
