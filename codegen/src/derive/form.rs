//! Printed forms of derived gains, and their sizes.
//!
//! A canonical rational function prints expanded (`num/den`). Gain formulas
//! read better with the denominator as a product of its factors — the
//! conditions are then visible in the formula — so [`best`] prints both and
//! keeps the one with fewer operations. Sizes are measured, not guessed: the
//! operation count is that of the printed expression as parsed back, with
//! `x^k` counted as `k − 1` multiplications.

use crate::algebra::expr::Expr;
use crate::algebra::{coprime_squarefree_basis, Poly, RationalFunction};
use rug::Rational;

/// Operation count of an expression in the spec syntax (see module docs).
pub fn count_ops(e: &Expr) -> usize {
    let mut n = 0;
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        match e {
            Expr::Num(_) | Expr::Sym(_) => {}
            Expr::Neg(a) => {
                n += 1;
                stack.push(a);
            }
            Expr::Pow(a, k) => {
                n += (k.unsigned_abs() as usize).saturating_sub(1) + usize::from(*k < 0);
                stack.push(a);
            }
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
                n += 1;
                stack.push(a);
                stack.push(b);
            }
        }
    }
    n
}

/// Operation count of a printed expression (0 if it does not parse, which
/// the round-trip tests rule out).
pub fn ops_of(printed: &str) -> usize {
    Expr::parse(printed).map(|e| count_ops(&e)).unwrap_or(0)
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

fn paren_if_sum(s: String, p: &Poly) -> String {
    if p.nterms() > 1 {
        format!("({s})")
    } else {
        s
    }
}

/// `r` with its denominator printed as a product of factors.
pub fn factored(r: &RationalFunction) -> String {
    if r.denom().is_constant() {
        return r.to_string();
    }
    let (c, factors) = factor_multiplicities(r.denom());
    // r = content · num / (c · Π f^e)
    let scale = Rational::from(r.content() / &c);
    let num = RationalFunction::from_poly(&r.numer().scale(&scale));
    let parts: Vec<String> = factors
        .iter()
        .map(|(f, e)| {
            let base = paren_if_sum(f.to_string(), f);
            let base = if f.nterms() == 1 && f.to_string().contains('*') {
                format!("({base})")
            } else {
                base
            };
            if *e == 1 {
                base
            } else {
                format!("{base}^{e}")
            }
        })
        .collect();
    let top = if r.numer().nterms() > 1 || num.to_string().starts_with('-') {
        format!("({num})")
    } else {
        num.to_string()
    };
    if parts.len() == 1 && factors[0].1 == 1 && !parts[0].contains('*') {
        format!("{top}/{}", parts[0])
    } else {
        format!("{top}/({})", parts.join("*"))
    }
}

/// `r` split into powers of the variable `k` when its denominator is
/// `x_k^e · D` with `D` free of `x_k`: `Σ_j (c_j / D) · x_k^(j − e)`, the
/// "partial fractions in the step variable" of the paper's printed gains
/// (each power of h on its own). `None` when the denominator has no such
/// shape or the split has a single term.
pub fn laurent(r: &RationalFunction, k: usize) -> Option<String> {
    let ring = r.ring().clone();
    let den = r.denom();
    let e = den.terms().iter().map(|(m, _)| m[k]).min()?;
    if e == 0 || den.coefficients_in(k).len() != 1 {
        return None;
    }
    let x = Poly::var(&ring, &ring.vars()[k]).ok()?;
    let rest = den.try_div_exact(&x.pow(e).ok()?).ok()?;
    let num = r.numer_with_content();
    let parts = num.coefficients_in(k);
    if parts.len() < 2 {
        return None;
    }
    let name = &ring.vars()[k];
    let shown: Vec<String> = parts
        .iter()
        .map(|(j, c)| {
            let coef = RationalFunction::new(c, &rest).ok()?;
            let power = i64::from(*j) - i64::from(e);
            let c_str = factored(&coef);
            let c_str = if coef.numer().nterms() > 1 || !coef.denom().is_one() {
                format!("({c_str})")
            } else {
                c_str
            };
            Some(match power {
                0 => c_str,
                1 => format!("{c_str}*{name}"),
                p if p > 0 => format!("{c_str}*{name}^{p}"),
                p => format!("{c_str}*{name}^({p})"),
            })
        })
        .collect::<Option<_>>()?;
    Some(shown.join(" + "))
}

/// The shortest printed form — expanded, factored denominator, or split
/// into powers of a variable of the denominator's monomial part — with its
/// op count (measured on the printed expression; ties keep the earlier).
pub fn best(r: &RationalFunction) -> (String, usize) {
    let mut candidates = vec![r.to_string(), factored(r)];
    for k in 0..r.ring().nvars() {
        candidates.extend(laurent(r, k));
    }
    candidates
        .into_iter()
        .map(|s| {
            let o = ops_of(&s);
            (s, o)
        })
        .min_by_key(|(_, o)| *o)
        .unwrap_or_default()
}

/// Number of terms (numerator plus denominator).
pub fn terms(r: &RationalFunction) -> usize {
    r.numer().nterms()
        + if r.denom().is_one() {
            0
        } else {
            r.denom().nterms()
        }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algebra::Ring;

    #[test]
    fn factored_form_round_trips_and_is_shorter_when_it_should_be() {
        let r = Ring::new(&["a", "h"]).unwrap();
        let f = RationalFunction::parse(&r, "(a + 1)/(h^3*(a - h)^2*(a + 2))").unwrap();
        let fact = factored(&f);
        assert_eq!(RationalFunction::parse(&r, &fact).unwrap(), f, "{fact}");
        let (shown, ops) = best(&f);
        assert_eq!(RationalFunction::parse(&r, &shown).unwrap(), f);
        assert!(ops <= ops_of(&f.to_string()));
        assert_eq!(shown, fact, "the factored form is shorter here");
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
        let g = RationalFunction::parse(&r, "3/(2*a*h^2)").unwrap();
        assert_eq!(RationalFunction::parse(&r, &factored(&g)).unwrap(), g);
    }

    #[test]
    fn laurent_split_in_a_step_variable_round_trips() {
        let r = Ring::new(&["a", "h"]).unwrap();
        let f = RationalFunction::parse(&r, "(a^2*h^4 - 6*a*h^2 - 1)/(h^3*(a + 1))").unwrap();
        let l = laurent(&f, 1).unwrap();
        assert_eq!(RationalFunction::parse(&r, &l).unwrap(), f, "{l}");
        assert!(laurent(&f, 0).is_none());
        let (shown, _) = best(&f);
        assert_eq!(RationalFunction::parse(&r, &shown).unwrap(), f);
    }

    #[test]
    fn ops_are_counted_on_the_printed_tree() {
        assert_eq!(ops_of("a*h^3 - 2"), 4);
        assert_eq!(ops_of("-a/(h + 1)"), 3);
        assert_eq!(ops_of("x^(-2)"), 2);
    }
}
