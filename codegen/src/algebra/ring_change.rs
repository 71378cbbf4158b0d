//! Moving values between rings, and the squarefree factors of a
//! polynomial with their multiplicities: the ring-level operations the
//! derivation and the lowering to code share.

use super::ring::{Wide, Word};
use super::{coprime_squarefree_basis, AlgebraError, Poly, RationalFunction, Ring};
use rug::Rational;
use std::sync::Arc;

impl Poly {
    /// `self` in the ring `target`, variables matched by name; every
    /// variable that occurs in `self` must exist in `target` (one that does
    /// not is [`AlgebraError::UnknownSymbol`]).
    pub fn in_ring(&self, target: &Arc<Ring>) -> Result<Poly, AlgebraError> {
        match (self.ring().is_wide(), target.is_wide()) {
            (false, false) => self.in_ring_w::<u128, u128>(target),
            (false, true) => self.in_ring_w::<u128, Wide>(target),
            (true, false) => self.in_ring_w::<Wide, u128>(target),
            (true, true) => self.in_ring_w::<Wide, Wide>(target),
        }
    }

    fn in_ring_w<S: Word, T: Word>(&self, target: &Arc<Ring>) -> Result<Poly, AlgebraError> {
        let src = self.ring();
        let map: Vec<Option<usize>> = src.vars().iter().map(|v| target.index_of(v)).collect();
        // Packed monomials are moved field by field; the integer
        // coefficients and the common denominator are kept as they are.
        let mut exps = vec![0u32; target.nvars()];
        let mut terms: Vec<(T, _)> = Vec::with_capacity(self.nterms());
        for (m, c) in self.t::<S>() {
            exps.iter_mut().for_each(|e| *e = 0);
            for (k, to) in map.iter().enumerate() {
                let e = src.exp(*m, k);
                if e == 0 {
                    continue;
                }
                match to {
                    Some(t) => exps[*t] = e,
                    None => return Err(AlgebraError::UnknownSymbol(src.vars()[k].clone())),
                }
            }
            terms.push((target.mono(&exps)?, c.clone()));
        }
        Ok(Poly::from_int_terms(target, terms, self.den.clone()))
    }
}

impl RationalFunction {
    /// `self` in the ring `target` (see [`Poly::in_ring`]).
    pub fn in_ring(&self, target: &Arc<Ring>) -> Result<RationalFunction, AlgebraError> {
        let num = self.numer_with_content().in_ring(target)?;
        let den = self.denom().in_ring(target)?;
        // Renaming variables keeps numerator and denominator coprime: only
        // the sign and content normalization depend on the ring's order.
        RationalFunction::from_coprime_parts(&num, &den)
    }
}

/// The factors of `p` with multiplicities, `p = c · Π fᵢ^eᵢ`, the `fᵢ`
/// pairwise coprime and squarefree.
///
/// Peels squarefree layers `s₁ = sqf(p)`, `s₂ = sqf(p/s₁)`, …; a factor's
/// multiplicity is the number of layers it divides, and refining the layers
/// into a coprime basis keeps factors of different multiplicity apart.
pub fn factor_multiplicities(p: &Poly) -> (Rational, Vec<(Poly, u32)>) {
    let mut layers: Vec<Poly> = Vec::new();
    let mut rest = p.clone();
    while !rest.is_constant() {
        let Ok(basis) = coprime_squarefree_basis(std::slice::from_ref(&rest)) else {
            break;
        };
        let mut layer = Poly::one(p.ring());
        for f in &basis {
            layer = layer.try_mul(f).unwrap_or(layer);
        }
        match rest.try_div_exact(&layer) {
            Ok(q) => rest = q,
            Err(_) => break,
        }
        layers.push(layer);
    }
    let basis = coprime_squarefree_basis(&layers).unwrap_or_default();
    let factors: Vec<(Poly, u32)> = basis
        .into_iter()
        .map(|f| {
            let e = layers
                .iter()
                .filter(|l| l.try_div_exact(&f).is_ok())
                .count() as u32;
            (f, e)
        })
        .collect();
    (
        rest.constant_value().unwrap_or_else(|| Rational::from(1)),
        factors,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_moves_between_rings_by_variable_name() {
        let a = Ring::new(&["x", "y"]).unwrap();
        let b = Ring::new(&["y", "z", "x"]).unwrap();
        let f = RationalFunction::parse(&a, "(x^2 - y)/(3*x*y + 1)").unwrap();
        let g = f.in_ring(&b).unwrap();
        assert_eq!(
            g,
            RationalFunction::parse(&b, "(x^2 - y)/(3*x*y + 1)").unwrap()
        );
        assert_eq!(g.in_ring(&a).unwrap(), f);
        let c = Ring::new(&["x"]).unwrap();
        assert_eq!(
            f.in_ring(&c),
            Err(AlgebraError::UnknownSymbol("y".to_string()))
        );
    }

    #[test]
    fn multiplicities_of_monomial_and_mixed_factors() {
        let r = Ring::new(&["a", "h"]).unwrap();
        let p = RationalFunction::parse(&r, "a*h^2*(a - h)^3")
            .unwrap()
            .to_poly()
            .unwrap();
        let (c, f) = factor_multiplicities(&p);
        let shown: Vec<(String, u32)> = f.iter().map(|(f, e)| (f.to_string(), *e)).collect();
        assert_eq!(c, 1);
        assert_eq!(
            shown,
            vec![("h".into(), 2), ("a".into(), 1), ("a - h".into(), 3)]
        );
    }
}
