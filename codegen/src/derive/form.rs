//! Printed forms of derived gains, and their sizes.
//!
//! A canonical rational function prints expanded (`num/den`). Gain formulas
//! read better factored — `-4*(Jx - Jz)*(Jy - Jz)/(Jy*(Jx + Jy - Jz))`, the
//! conditions visible in the denominator, the structure of a hand
//! derivation in the numerator — or split by powers of one variable, as the
//! paper prints its gains. [`best`] prints every candidate and keeps the
//! most readable by a measure on the printed text ([`readability`]: fewest
//! leaves — symbol and number occurrences a reviewer checks — then fewest
//! operations). Sizes are measured, not guessed: the operation count is
//! that of the printed expression as parsed back, with `x^k` counted as
//! `k − 1` multiplications.

use crate::algebra::expr::Expr;
use crate::algebra::Ring;
use crate::algebra::{AlgebraError, FactoredQuotient, Factorization, Poly, RationalFunction};
use rug::Rational;
use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::Arc;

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
    // The same count as `count_ops(&Expr::parse(printed)?)`, without the tree.
    Expr::count_ops_of_source(printed).unwrap_or(0)
}

/// The text of `|q| · Π fᵢ^eᵢ` (`None` when it is the constant 1): the
/// number first, then the factors, sums in parentheses.
fn product_text(q: &rug::Integer, factors: &[(Poly, u32)]) -> Option<String> {
    let mut parts = Vec::new();
    if *q != 1 {
        parts.push(q.to_string());
    }
    for (f, e) in factors {
        let base = if f.nterms() > 1 {
            format!("({f})")
        } else {
            f.to_string()
        };
        parts.push(if *e == 1 { base } else { format!("{base}^{e}") });
    }
    (!parts.is_empty()).then(|| parts.join("*"))
}

/// Whether a product text is a single factor, so it needs no parentheses
/// as a divisor.
fn is_single(factors: &[(Poly, u32)], q: &rug::Integer) -> bool {
    (factors.len() == 1 && *q == 1) || (factors.is_empty())
}

/// `-text` for a negative `sign`, with the sign in front.
fn signed(negative: bool, text: String) -> String {
    if negative {
        format!("-{text}")
    } else {
        text
    }
}

/// `r` expanded, `num/den`, with the sign of a fraction pulled in front:
/// `-(Jy - Jz)/h` rather than `(-Jy + Jz)/h`.
pub fn expanded(r: &RationalFunction) -> String {
    // A polynomial prints its terms with their own signs (`-k*h - 2`).
    if *r.content() >= 0 || r.numer().is_constant() || r.denom().is_one() {
        return r.to_string();
    }
    format!("-{}", -r)
}

/// Factorizations already computed on this thread. The printed forms
/// factor the same polynomials many times — the common denominator of a
/// gain's entries, and the denominators `D·x^j` of every term of every split
/// by powers. A polynomial's equality includes its ring's variables, which
/// fix the monomial packing, so the polynomial alone is the key; the map is
/// emptied when it reaches `FACTORIZATIONS_KEPT` entries, which bounds its
/// memory.
const FACTORIZATIONS_KEPT: usize = 4096;

thread_local! {
    static FACTORIZATIONS: RefCell<HashMap<Poly, Factorization>> = RefCell::new(HashMap::new());
}

/// The largest polynomial (in terms) whose factorization is remembered.
/// What repeats is small — on `randrat_6_4` with symbolic poles, 55 hits
/// of 42 terms on average, against 114 misses of 2,200 terms, each of which
/// the map would hash and copy twice for nothing.
const FACTORIZATION_KEPT_TERMS: usize = 256;

/// `p.factor()`, remembered for small `p` (see [`FACTORIZATIONS_KEPT`],
/// [`FACTORIZATION_KEPT_TERMS`]). Failures (a budget run out) are not kept.
fn factorization(p: &Poly) -> Result<Factorization, AlgebraError> {
    if p.nterms() > FACTORIZATION_KEPT_TERMS {
        return p.factor();
    }
    if let Some(f) = FACTORIZATIONS.with(|c| c.borrow().get(p).cloned()) {
        return Ok(f);
    }
    let f = p.factor()?;
    FACTORIZATIONS.with(|c| {
        let mut c = c.borrow_mut();
        if c.len() >= FACTORIZATIONS_KEPT {
            c.clear();
        }
        c.insert(p.clone(), f.clone());
    });
    Ok(f)
}

/// The text of `q · Π nᵢ / Π dⱼ`: the sign and the rational constant in
/// front, then the factors in the order given.
fn quotient_text(q: &FactoredQuotient) -> String {
    let negative = q.unit < 0;
    let (qn, qd) = (
        rug::Integer::from(q.unit.numer().abs_ref()),
        q.unit.denom().clone(),
    );
    let top = product_text(&qn, &q.numer).unwrap_or_else(|| "1".into());
    let text = match product_text(&qd, &q.denom) {
        None => top,
        Some(bottom) if is_single(&q.denom, &qd) => format!("{top}/{bottom}"),
        Some(bottom) => format!("{top}/({bottom})"),
    };
    signed(negative, text)
}

/// The leaves of `quotient_text(q)` without printing it: the constants
/// other than 1 and the leaves of each factor (an exponent is not a leaf; a
/// numerator that is the constant 1 is one).
fn quotient_leaves(q: &FactoredQuotient) -> usize {
    let product = |c: &rug::Integer, factors: &[(Poly, u32)]| {
        usize::from(*c.as_abs() != 1)
            + factors
                .iter()
                .map(|(f, _)| f.printed_leaves())
                .sum::<usize>()
    };
    product(q.unit.numer(), &q.numer).max(1) + product(q.unit.denom(), &q.denom)
}

/// `r` with numerator and denominator written as products of their
/// irreducible factors over Q (`Poly::factor`): the sign and the rational
/// constant in front, factors in the declared parameter order.
pub fn factored(r: &RationalFunction) -> String {
    if r.is_zero() {
        return "0".into();
    }
    let (Ok(num), Ok(den)) = (factorization(r.numer()), factorization(r.denom())) else {
        return expanded(r);
    };
    // r = content · (un · Π n) / (ud · Π d), numerator and denominator coprime.
    let q = FactoredQuotient {
        unit: Rational::from(r.content() * &num.unit) / &den.unit,
        numer: num.factors,
        denom: den.factors,
    };
    quotient_text(&q)
}

/// Joins signed terms: `a + b`, `a - b` for a term `-b`.
fn join_terms(terms: &[String]) -> String {
    let mut out = String::new();
    for t in terms {
        match (out.is_empty(), t.strip_prefix('-')) {
            (true, _) => out.push_str(t),
            (false, Some(rest)) => {
                out.push_str(" - ");
                out.push_str(rest);
            }
            (false, None) => {
                out.push_str(" + ");
                out.push_str(t);
            }
        }
    }
    if out.is_empty() {
        "0".into()
    } else {
        out
    }
}

/// `r` split into powers of the variable `k` when its denominator is
/// `x_k^e · D` with `D` free of `x_k`: `Σ_j c_j · x_k^(j − e) / D`, each
/// term in its factored form — the "partial fractions in the step
/// variable" of the paper's printed gains (each power of h on its own).
/// `None` when the denominator has no such shape or the split has a single
/// term.
pub fn laurent(r: &RationalFunction, k: usize) -> Option<String> {
    match laurent_within(r, &r.numer_with_content(), k, usize::MAX) {
        Split::Text(s) => Some(s),
        Split::None | Split::Exceeds => None,
    }
}

/// What [`laurent_within`] found.
enum Split {
    /// No split by powers of this variable.
    None,
    /// The split, printed.
    Text(String),
    /// The split has more leaves than the bound: it cannot be the most
    /// readable form.
    Exceeds,
}

/// [`laurent`] of `r`, whose numerator with its content is `num`,
/// abandoned as soon as the leaves of the terms so far plus
/// one for each term still to come exceed `max_leaves`. The leaves of a sum
/// are the sum of its terms' leaves (`a - b` has the leaves of `a` and `b`),
/// so the bound is exact; terms are taken smallest coefficient first, so
/// that a hopeless split stops before its largest factorization. A term's
/// leaves are counted on its factorization ([`quotient_leaves`]); the text
/// is printed only once the whole split is within the bound (most splits
/// are abandoned, and printing and counting their terms' texts was a third
/// of the printed forms of a large gain).
fn laurent_within(r: &RationalFunction, num: &Poly, k: usize, max_leaves: usize) -> Split {
    let ring = r.ring().clone();
    let den = r.denom();
    let Some(e) = den.min_exponent(k) else {
        return Split::None;
    };
    if den.degree(k) != Some(e) {
        return Split::None;
    }
    let Ok(x) = Poly::var(&ring, &ring.vars()[k]) else {
        return Split::None;
    };
    let parts = num.coefficients_in(k);
    if parts.len() < 2 {
        return Split::None;
    }
    // Each term `c_j·x^j / (x^e·D)` comes from the factorizations of `c_j`
    // and of the denominator, cancelled factor by factor: the same unique
    // factored form as factoring the cancelled term, without its gcd and
    // its two factorizations.
    let den_factors = factorization(den).ok();
    let term = |j: u32, c: &Poly| -> Option<Term> {
        let from_factors = den_factors.as_ref().and_then(|d| {
            let mut above = factorization(c).ok()?;
            if j > 0 {
                above.factors.push((x.clone(), j));
            }
            Some(Term::Factored(above.over(d)))
        });
        from_factors.or_else(|| {
            // A factorization the engine could not finish: the term itself.
            let rest = den.try_div_exact(&x.pow(e).ok()?).ok()?;
            let (up, down) = if j >= e {
                (x.pow(j - e).ok()?, rest)
            } else {
                (Poly::one(&ring), rest.try_mul(&x.pow(e - j).ok()?).ok()?)
            };
            let term = RationalFunction::new(&c.try_mul(&up).ok()?, &down).ok()?;
            Some(Term::Printed(factored(&term)))
        })
    };
    let mut order: Vec<usize> = (0..parts.len()).collect();
    order.sort_by_key(|&i| (parts[i].1.nterms(), i));
    let mut terms: Vec<Option<Term>> = (0..parts.len()).map(|_| None).collect();
    let mut leaves = 0usize;
    for (done, &i) in order.iter().enumerate() {
        let (j, c) = &parts[i];
        let Some(t) = term(*j, c) else {
            return Split::None;
        };
        leaves = leaves.saturating_add(t.leaves());
        let still_to_come = order.len() - done - 1;
        if leaves.saturating_add(still_to_come) > max_leaves {
            return Split::Exceeds;
        }
        terms[i] = Some(t);
    }
    let shown: Vec<String> = terms.into_iter().flatten().map(Term::text).collect();
    Split::Text(join_terms(&shown))
}

/// One term of a split by powers, before it is printed.
enum Term {
    /// Its factored form.
    Factored(FactoredQuotient),
    /// Printed already (a factorization the engine could not finish).
    Printed(String),
}

impl Term {
    /// The leaves of [`Term::text`].
    fn leaves(&self) -> usize {
        match self {
            Term::Factored(q) => quotient_leaves(q),
            Term::Printed(text) => readability(text).0,
        }
    }

    fn text(self) -> String {
        match self {
            Term::Factored(q) => quotient_text(&q),
            Term::Printed(text) => text,
        }
    }
}

/// Number of leaves (symbol and number occurrences) of an expression: what
/// a reviewer reads and checks against a hand derivation.
pub fn count_leaves(e: &Expr) -> usize {
    let mut n = 0;
    let mut stack = vec![e];
    while let Some(e) = stack.pop() {
        match e {
            Expr::Num(_) | Expr::Sym(_) => n += 1,
            Expr::Neg(a) | Expr::Pow(a, _) => stack.push(a),
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
                stack.push(a);
                stack.push(b);
            }
        }
    }
    n
}

/// The readability measure of a printed form, smaller is better: first the
/// number of leaves (symbols and numbers a reader has to check), then the
/// operation count.
pub fn readability(printed: &str) -> (usize, usize) {
    // The same as `(count_leaves, count_ops)` of `Expr::parse(printed)`,
    // without building the tree (a test holds the two equal).
    Expr::leaves_and_ops_of_source(printed).unwrap_or((usize::MAX, usize::MAX))
}

/// The printed forms considered for `r`, in a fixed order: expanded,
/// factored, then the split by powers of each variable (ring order).
pub fn candidates(r: &RationalFunction) -> Vec<String> {
    let mut out = vec![expanded(r), factored(r)];
    for k in 0..r.ring().nvars() {
        out.extend(laurent(r, k));
    }
    out
}

/// The most readable printed form (see [`readability`]; ties keep the
/// earlier candidate) with its op count (measured on the printed
/// expression).
///
/// The same choice as the minimum over [`candidates`], without finishing a
/// split by powers once its leaves exceed those of the best candidate so
/// far (see [`laurent_within`]): such a split could not win, nor tie.
pub fn best(r: &RationalFunction) -> (String, usize) {
    let mut best: Option<(String, (usize, usize))> = None;
    let consider = |text: String, best: &mut Option<(String, (usize, usize))>| {
        let m = readability(&text);
        if best.as_ref().is_none_or(|(_, b)| m < *b) {
            *best = Some((text, m));
        }
    };
    consider(expanded(r), &mut best);
    consider(factored(r), &mut best);
    // `r`'s numerator with its content, split by every variable in turn.
    let num = r.numer_with_content();
    for k in 0..r.ring().nvars() {
        let bound = best.as_ref().map_or(usize::MAX, |(_, (leaves, _))| *leaves);
        if let Split::Text(text) = laurent_within(r, &num, k, bound) {
            consider(text, &mut best);
        }
    }
    best.map(|(s, (_, o))| (s, o)).unwrap_or_default()
}

/// `base + Σ nameᵢ · vᵢ` in readable form: each `vᵢ` in its best form,
/// signs pulled into the joins, no `1*` and no `*(-1)`:
/// `-4 - c3`, `2*c2*Jx/(h^2*Omega)`.
pub fn combination(base: &RationalFunction, terms: &[(&str, &RationalFunction)]) -> String {
    let mut parts = Vec::new();
    if !base.is_zero() {
        parts.push(best(base).0);
    }
    for (name, v) in terms {
        if v.is_zero() {
            continue;
        }
        let negative = *v.content() < 0;
        let v = if negative { -*v } else { (*v).clone() };
        let s = best(&v).0;
        let text = if s == "1" {
            name.to_string()
        } else if Expr::parse(&s).is_ok_and(|e| matches!(e, Expr::Add(..) | Expr::Sub(..))) {
            format!("{name}*({s})")
        } else {
            // A product or quotient: the number first, then the name.
            let digits = s.find(|c: char| !c.is_ascii_digit()).unwrap_or(s.len());
            match (&s[..digits], &s[digits..]) {
                ("", _) => format!("{name}*{s}"),
                (n, "") => format!("{n}*{name}"),
                (n, rest) if rest.starts_with('*') => format!("{n}*{name}{rest}"),
                (n, rest) => format!("{n}*{name}{rest}"),
            }
        };
        parts.push(signed(negative, text));
    }
    join_terms(&parts)
}

/// `p` with variable `k` replaced by the rational function `v` (same ring).
fn substitute_poly(p: &Poly, k: usize, v: &RationalFunction) -> Option<RationalFunction> {
    let ring = p.ring();
    let mut out = RationalFunction::zero(ring);
    let coeffs = p.coefficients_in(k);
    let top = coeffs.first().map_or(0, |(e, _)| *e);
    let mut it = coeffs.iter().peekable();
    for e in (0..=top).rev() {
        out = out.try_mul(v).ok()?;
        if let Some((ce, c)) = it.peek() {
            if *ce == e {
                out = out.try_add(&RationalFunction::from_poly(c)).ok()?;
                it.next();
            }
        }
    }
    Some(out)
}

/// `r` with variable `k` replaced by `v` (same ring).
fn substitute(r: &RationalFunction, k: usize, v: &RationalFunction) -> Option<RationalFunction> {
    let num = substitute_poly(&r.numer_with_content(), k, v)?;
    let den = substitute_poly(r.denom(), k, v)?;
    num.try_div(&den).ok()
}

/// `r` moved to the ring `to`, whose variables include those of `r`'s ring.
fn move_to(r: &RationalFunction, to: &Arc<Ring>) -> Option<RationalFunction> {
    RationalFunction::parse(to, &r.to_string()).ok()
}

/// Formulas rewritten in the spec's named quantities (`[names]`).
///
/// Each name `n = v(params)` is used to eliminate one parameter in which
/// `n·den(v) − num(v)` is linear (the first in parameter order, after the
/// substitutions of the earlier names): `Omega = -a13`, then `Jx = …`. A
/// formula is rewritten by these substitutions; when every eliminated
/// parameter is gone (scale-invariant formulas lose the inertias
/// altogether), the result is a rational function of the names and the
/// remaining parameters, checked exactly by substituting the names back.
/// A name whose equation has no such parameter left (e.g. `a31 = Omega`
/// after `a13 = -Omega`) is not used.
pub struct NamedForms {
    /// The formulas' ring.
    ring: Arc<Ring>,
    /// The names, then the formulas' variables.
    ext: Arc<Ring>,
    /// Eliminated variable (index in `ext`) → its value in `ext`.
    subs: Vec<(usize, RationalFunction)>,
    /// Name (index in `ext`) → its value in the parameters, in `ext`.
    values: Vec<(usize, RationalFunction)>,
}

impl NamedForms {
    /// `None` without names or when the names cannot be set up in `ring`
    /// (a name that clashes with one of its variables, too many variables).
    pub fn new(ring: &Arc<Ring>, names: &[(String, Expr)]) -> Option<NamedForms> {
        if names.is_empty() {
            return None;
        }
        let mut vars: Vec<String> = names.iter().map(|(n, _)| n.clone()).collect();
        vars.extend(ring.vars().iter().cloned());
        let ext = Ring::new(&vars).ok()?;
        let mut subs: Vec<(usize, RationalFunction)> = Vec::new();
        let mut values = Vec::new();
        for (i, (_, value)) in names.iter().enumerate() {
            let v = RationalFunction::from_expr(&ext, value).ok()?;
            values.push((i, v.clone()));
            let mut w = v;
            for (k, s) in &subs {
                w = substitute(&w, *k, s)?;
            }
            let n = RationalFunction::var(&ext, &vars[i]).ok()?;
            let eq = n.try_sub(&w).ok()?.numer_with_content();
            let Some(k) = (names.len()..vars.len()).find(|&k| eq.degree(k) == Some(1)) else {
                continue;
            };
            // eq = A·x_k + B  ⇒  x_k = −B/A.
            let parts = eq.coefficients_in(k);
            let a = parts
                .iter()
                .find(|(e, _)| *e == 1)
                .map(|(_, c)| c.clone())?;
            let b = parts
                .iter()
                .find(|(e, _)| *e == 0)
                .map(|(_, c)| c.clone())
                .unwrap_or_else(|| Poly::zero(&ext));
            let sol = RationalFunction::new(&(-&b), &a).ok()?;
            for (_, s) in subs.iter_mut() {
                *s = substitute(s, k, &sol)?;
            }
            subs.push((k, sol));
        }
        (!subs.is_empty()).then(|| NamedForms {
            ring: ring.clone(),
            ext,
            subs,
            values,
        })
    }

    /// `r` in the names, exact, or `None` when the rewrite does not apply.
    pub fn rewrite(&self, r: &RationalFunction) -> Option<RationalFunction> {
        if r.ring().vars() != self.ring.vars() {
            return None;
        }
        let orig = move_to(r, &self.ext)?;
        let mut w = orig.clone();
        for (k, s) in &self.subs {
            w = substitute(&w, *k, s)?;
        }
        // Check: the names replaced by their values give `r` back.
        (self.expand(&w)? == orig).then_some(w)
    }

    /// The ring of the rewrites: the names, then the formulas' variables.
    pub fn named_ring(&self) -> &Arc<Ring> {
        &self.ext
    }

    /// `w` (in [`NamedForms::named_ring`]) with every name replaced by its
    /// value: a function of the formulas' variables alone.
    pub fn expand(&self, w: &RationalFunction) -> Option<RationalFunction> {
        let mut back = w.clone();
        for (k, v) in &self.values {
            back = substitute(&back, *k, v)?;
        }
        Some(back)
    }

    /// The value of the name at index `k` of [`NamedForms::named_ring`], in the
    /// formulas' variables (`None` for a variable that is not a name).
    pub fn value_of(&self, k: usize) -> Option<&RationalFunction> {
        self.values.iter().find(|(n, _)| *n == k).map(|(_, v)| v)
    }

    /// The indices (in [`NamedForms::named_ring`]) of the names `w` mentions,
    /// ascending.
    pub fn names_in(&self, w: &RationalFunction) -> Vec<usize> {
        let vars = w
            .numer()
            .variables()
            .into_iter()
            .chain(w.denom().variables());
        let mut used: Vec<usize> = vars.filter(|&k| self.value_of(k).is_some()).collect();
        used.sort_unstable();
        used.dedup();
        used
    }

    /// The names the rewrite of `r` uses.
    pub fn used_in(&self, r: &RationalFunction) -> Vec<String> {
        let Some(w) = self.rewrite(r) else {
            return Vec::new();
        };
        self.names_in(&w)
            .into_iter()
            .map(|k| self.ext.vars()[k].clone())
            .collect()
    }

    /// The more readable of `best(r)` and the best form of its rewrite in
    /// the names (ties keep the parameters), with the op count.
    pub fn best(&self, r: &RationalFunction) -> (String, usize) {
        let plain = best(r);
        let Some(w) = self.rewrite(r) else {
            return plain;
        };
        let named = best(&w);
        if readability(&named.0) < readability(&plain.0) {
            named
        } else {
            plain
        }
    }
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

    use crate::algebra::expr::Expr;
    use crate::algebra::tests::{expr_strategy, nonzero, poly_strategy};
    use crate::algebra::RationalFunction;

    proptest! {
        // The engine's operation count from the source text agrees with the
        // count over the parsed tree, on printed and factored forms.
    #[test]
    fn op_count_without_tree_matches_the_tree(e in expr_strategy(), x in poly_strategy(5), y in nonzero(4)) {
        let tree = |s: &str| Expr::parse(s).map(|e| count_ops(&e));
        let src = e.to_string();
        prop_assert_eq!(Expr::count_ops_of_source(&src).ok(), tree(&src).ok());
        let Ok(r) = RationalFunction::new(&x, &y) else { return Ok(()) };
        for s in [r.to_string(), factored(&r), format!("-({r})^(-3)"), format!("-(2)*-3.5e1/{r}")] {
            prop_assert_eq!(Expr::count_ops_of_source(&s).ok(), tree(&s).ok(), "{}", s);
        }
    }

    }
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

    use proptest::prelude::*;

    /// A polynomial in `a, b, h` from `(exponents, coefficient)` terms.
    fn poly(r: &Arc<Ring>, terms: &[([u32; 3], i64)]) -> Poly {
        let terms: Vec<(Vec<u32>, Rational)> = terms
            .iter()
            .map(|(e, c)| (e.to_vec(), Rational::from(*c)))
            .collect();
        Poly::from_terms(r, &terms).unwrap()
    }

    fn factor_strategy() -> impl Strategy<Value = Vec<([u32; 3], i64)>> {
        prop::collection::vec((prop::array::uniform3(0u32..=2), -4i64..=4), 1..=3)
    }

    /// `Π numerator factors / (h^e · Π denominator factors)`, so that
    /// splits by powers of `h` (and of the others) exist and factors repeat.
    fn fraction_strategy() -> impl Strategy<Value = RationalFunction> {
        (
            prop::collection::vec(factor_strategy(), 1..=3),
            prop::collection::vec(factor_strategy(), 0..=2),
            0u32..=3,
        )
            .prop_filter_map("a zero factor", |(up, down, e)| {
                let r = Ring::new(&["a", "b", "h"]).unwrap();
                let product = |fs: &[Vec<([u32; 3], i64)>]| {
                    fs.iter().try_fold(Poly::one(&r), |acc, f| {
                        let f = poly(&r, f);
                        (!f.is_zero()).then(|| acc.try_mul(&f).unwrap())
                    })
                };
                let h = Poly::var(&r, "h").unwrap().pow(e).unwrap();
                let den = product(&down)?.try_mul(&h).unwrap();
                RationalFunction::new(&product(&up)?, &den).ok()
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(
            std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(200),
        ))]

        /// The leaves counted on polynomials and factorizations are those of
        /// the printed texts, which the choice of the printed form measures.
        #[test]
        fn leaves_counted_without_printing_are_those_of_the_text(r in fraction_strategy()) {
            for p in [r.numer(), r.denom()] {
                prop_assert_eq!(p.printed_leaves(), readability(&p.to_string()).0, "{}", p);
            }
            let (num, den) = (factorization(r.numer()).unwrap(), factorization(r.denom()).unwrap());
            let q = num.over(&den);
            let text = quotient_text(&q);
            prop_assert_eq!(quotient_leaves(&q), readability(&text).0, "{}", text);
        }

        /// The pruned choice is the minimum over every candidate, ties to
        /// the earlier one, and each split read back is the function.
        #[test]
        fn the_best_form_is_the_most_readable_candidate(r in fraction_strategy()) {
            let all = candidates(&r);
            for c in &all {
                prop_assert_eq!(&RationalFunction::parse(r.ring(), c).unwrap(), &r, "{}", c);
            }
            let first_minimum = all
                .iter()
                .min_by_key(|c| readability(c))
                .unwrap();
            prop_assert_eq!(&best(&r).0, first_minimum);
        }
    }

    #[test]
    fn readability_is_that_of_the_parsed_tree() {
        for text in [
            "-4",
            "-4 - c3",
            "-(a + b)*h^3",
            "1/3*x^2 - 2/7",
            "x^(-2)",
            "-4*(Jx - Jz)*(Jy - Jz)/(Jy*(Jx + Jy - Jz))",
            "(h*(Jy - Jz)^2*(Jx - Jz))*Omega^2/(Jx*Jy^2) + 2/h",
            "-(-a)",
        ] {
            let e = Expr::parse(text).unwrap();
            assert_eq!(
                readability(text),
                (count_leaves(&e), count_ops(&e)),
                "{text}"
            );
        }
    }
}
