//! Complete factorization of multivariate polynomials over Q.
//!
//! `p = unit · Π fᵢ^eᵢ` with every `fᵢ` irreducible over Q, integer,
//! primitive, with a positive leading coefficient, pairwise distinct. The
//! method is the classical one of Wang and of Geddes–Czapor–Labahn
//! (*Algorithms for Computer Algebra*, ch. 6 and 8):
//!
//! 1. **Contents and squarefree decomposition.** The monomial content is
//!    split off; the content with respect to a variable `x` (a polynomial in
//!    the other variables) is factored recursively; the primitive part is
//!    decomposed into squarefree layers by Yun's algorithm in `x`.
//! 2. **Univariate factorization over Z** (Zassenhaus): a prime `p` for which
//!    the polynomial stays squarefree, distinct-degree and Cantor–Zassenhaus
//!    equal-degree factorization mod `p`, linear Hensel lifting of each
//!    modular factor past twice the Landau–Mignotte bound, and recombination
//!    of the lifted factors by subsets of increasing size with exact trial
//!    division.
//! 3. **Multivariate factorization** of a squarefree primitive `f` of degree
//!    ≥ 2 in its main variable `x`: the other variables are fixed at a small
//!    integer point `a` at which `f(x, a)` keeps its degree and stays
//!    squarefree (the origin first: it keeps the polynomials sparse); the
//!    image is factored as in 2. Each split of the image factors into two
//!    groups, smallest groups first, is lifted to `Z[x, y]` by Hensel lifting
//!    in the total degree of `y − a`, with the leading coefficient of `f`
//!    imposed on both lifted factors (Wang's device against the
//!    leading-coefficient problem: lift `lc·f` instead of `f`), and accepted
//!    only when an exact division confirms it. The two parts are factored
//!    recursively. An image with one factor proves `f` irreducible.
//!
//! Every accepted factor is certified by exact division, so a wrong
//! evaluation point can only cost time, never give a wrong answer; and a
//! true factorization is always found, because lifting with the true
//! leading coefficients is unique (the image factors are pairwise coprime).

use super::finite_field::{self as ff, primes_from, symmetric_mod, Zp};
use super::gcd::gcd_u;
use super::poly::Poly;
use super::poly::{each_terms, is_unit, Terms};
use super::ring::{by_word, Word};
use super::AlgebraError;
use rug::ops::Pow;
use rug::{Integer, Rational};
use std::sync::Arc;

/// `unit · Π factorᵢ^multiplicityᵢ`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Factorization {
    /// The rational constant in front.
    pub unit: Rational,
    /// The factors with their multiplicities, in a deterministic order
    /// (see [`Poly::factor`]).
    pub factors: Vec<(Poly, u32)>,
}

impl Factorization {
    /// The product back, for checks.
    pub fn product(&self, ring: &Arc<super::Ring>) -> Result<Poly, AlgebraError> {
        let mut p = Poly::constant(ring, self.unit.clone());
        for (f, e) in &self.factors {
            p = p.try_mul(&f.pow(*e)?)?;
        }
        Ok(p)
    }
}

impl Factorization {
    /// `self / den` in lowest terms, `unit · Π nᵢ / Π dⱼ`: the unit and the
    /// factors left above and below the bar, each list in the order of
    /// [`Poly::factor`]. Both must be complete factorizations (as
    /// [`Poly::factor`] returns: irreducible factors, normalized), so a
    /// factor common to both is an equal polynomial and cancels without a
    /// gcd.
    pub fn over(&self, den: &Factorization) -> FactoredQuotient {
        let mut below: Vec<(Poly, u32)> = den.factors.clone();
        let mut above = Vec::with_capacity(self.factors.len());
        for (f, e) in &self.factors {
            match below.iter().position(|(g, _)| g == f) {
                Some(i) if below[i].1 > *e => below[i].1 -= e,
                Some(i) => {
                    let (_, d) = below.swap_remove(i);
                    if *e > d {
                        above.push((f.clone(), e - d));
                    }
                }
                None => above.push((f.clone(), *e)),
            }
        }
        sort_factors(&mut above);
        sort_factors(&mut below);
        FactoredQuotient {
            unit: Rational::from(&self.unit / &den.unit),
            numer: above,
            denom: below,
        }
    }
}

/// A rational function as `unit · Π nᵢ^aᵢ / Π dⱼ^bⱼ` with irreducible,
/// normalized factors and no factor on both sides: its unique factored
/// form over Q (see [`Factorization::over`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FactoredQuotient {
    /// The rational constant in front.
    pub unit: Rational,
    /// The numerator's factors, in the order of [`Poly::factor`].
    pub numer: Vec<(Poly, u32)>,
    /// The denominator's factors, in the order of [`Poly::factor`].
    pub denom: Vec<(Poly, u32)>,
}

impl Poly {
    /// The complete factorization over Q (see the module documentation).
    ///
    /// Factors are sorted: single variables first, then by the first
    /// variable (in the ring's order) they involve, then by total degree, number of terms and terms, so that
    /// `h (Jx − Jz) (Jy − Jz)²` prints in the declared parameter order.
    ///
    /// ```
    /// use polesynth::algebra::{RationalFunction, Ring};
    /// let r = Ring::new(&["Jx", "Jy", "Jz", "h"]).unwrap();
    /// let p = RationalFunction::parse(&r, "-4*Jx*Jy + 4*Jx*Jz + 4*Jy*Jz - 4*Jz^2")
    ///     .unwrap().to_poly().unwrap();
    /// let f = p.factor().unwrap();
    /// assert_eq!(f.unit, -4);
    /// let shown: Vec<String> = f.factors.iter().map(|(g, e)| format!("({g})^{e}")).collect();
    /// assert_eq!(shown, ["(Jx - Jz)^1", "(Jy - Jz)^1"]);
    /// ```
    pub fn factor(&self) -> Result<Factorization, AlgebraError> {
        if self.is_zero() {
            return Err(AlgebraError::DivisionByZero);
        }
        let mut factors = Vec::new();
        complete_factors(self.primitive_part(), &mut factors)?;
        sort_factors(&mut factors);
        Ok(Factorization {
            unit: self.content(),
            factors,
        })
    }

    /// The squarefree decomposition `unit · Π sᵢ^eᵢ`: the `sᵢ` squarefree,
    /// pairwise coprime, integer primitive with positive leading coefficient.
    /// (One multiplicity may appear more than once, for pieces that were
    /// split off as contents; they are coprime.)
    pub fn squarefree_decomposition(&self) -> Result<Factorization, AlgebraError> {
        if self.is_zero() {
            return Err(AlgebraError::DivisionByZero);
        }
        let unit = self.content();
        let mut factors = Vec::new();
        squarefree_rec(&self.primitive_part(), &mut factors)?;
        sort_factors(&mut factors);
        Ok(Factorization { unit, factors })
    }
}

/// Deterministic order: monomials (single variables) first, then the first
/// variable involved (ring order), then total
/// degree, number of terms, then the terms (the earlier variable first).
fn sort_factors(factors: &mut [(Poly, u32)]) {
    factors.sort_by(|(a, ea), (b, eb)| {
        let first = |p: &Poly| p.variables().first().copied().unwrap_or(usize::MAX);
        (a.nterms() > 1)
            .cmp(&(b.nterms() > 1))
            .then(first(a).cmp(&first(b)))
            .then(a.total_degree().cmp(&b.total_degree()))
            .then(a.nterms().cmp(&b.nterms()))
            .then_with(|| match (&a.terms, &b.terms) {
                (Terms::Narrow(x), Terms::Narrow(y)) => cmp_terms_rev(x, y),
                (Terms::Wide(x), Terms::Wide(y)) => cmp_terms_rev(x, y),
                // One ring per factorization: never reached.
                _ => std::cmp::Ordering::Equal,
            })
            .then(ea.cmp(eb))
    });
}

/// Term lists compared by reversed monomial order, then coefficient.
fn cmp_terms_rev<W: Word>(a: &[(W, Integer)], b: &[(W, Integer)]) -> std::cmp::Ordering {
    for ((ma, ca), (mb, cb)) in a.iter().zip(b) {
        let o = mb.cmp(ma).then(ca.cmp(cb));
        if o.is_ne() {
            return o;
        }
    }
    std::cmp::Ordering::Equal
}

/// The irreducible factors of the primitive `p` with their multiplicities,
/// appended to `out` unsorted: the monomial content, then the linear case
/// below, else squarefree layers and their irreducible factors.
///
/// **Linear case.** When `p = a·x + b` for a variable `x` (degree one, `a`
/// and `b` free of `x`), the primitive part of `p` in `x` is irreducible —
/// a factorization of a polynomial of degree one in `x` has a factor free of
/// `x`, which divides the content — so the factors of `p` are those of its
/// content `gcd(a, b)` and that primitive part. The content divides `a`,
/// so it is found without a gcd: `a` is factored (recursively: it has fewer
/// terms and often its own linear variable) and each factor `f` is taken
/// out of `p` by exact division as often as it divides. Polynomials
/// multilinear in the pole symbols, such as the coefficients of a
/// characteristic polynomial in symbolic poles, stay on this path to the
/// end. The variable chosen is the one whose `a` has the fewest terms.
fn complete_factors(mut p: Poly, out: &mut Vec<(Poly, u32)>) -> Result<(), AlgebraError> {
    if p.is_constant() {
        return Ok(());
    }
    p = split_monomial_content(p, out)?;
    if p.is_constant() {
        return Ok(());
    }
    // The bitwise or of the packed monomials has, in each variable's field,
    // exactly 1 when that variable's exponents are all 0 or 1 and not all
    // 0: the variables of degree one, found in one pass of one instruction
    // per term. Then the terms of each one's coefficient `a` are counted.
    let linear = by_word!(p.ring(), linear_variable(&p));
    let Some(a) = linear.map(|k| p.coefficient_of(k, 1)) else {
        return layered_factors(&p, out);
    };
    let mut of_a = Vec::new();
    complete_factors(a.into_primitive_part(), &mut of_a)?;
    for (f, e) in of_a {
        let mut taken = 0;
        while taken < e {
            match p.div_integral(&f) {
                Ok(q) => {
                    p = q;
                    taken += 1;
                }
                Err(AlgebraError::NotExact) => break,
                Err(other) => return Err(other),
            }
        }
        if taken > 0 {
            out.push((f, taken));
        }
    }
    out.push((p.into_primitive_part(), 1));
    Ok(())
}

/// The variable of degree one whose coefficient has the fewest terms (see
/// [`complete_factors`]).
fn linear_variable<W: Word>(p: &Poly) -> Option<usize> {
    let ring = p.ring();
    let terms = p.t::<W>();
    let or = terms.iter().fold(W::ZERO, |acc, (m, _)| acc | *m);
    let linear_vars: Vec<usize> = (0..ring.nvars())
        .filter(|&k| ring.exp(or, k) == 1)
        .collect();
    let counts = ring.occurrence_counts(
        terms.iter().map(|(m, _)| *m),
        ring.fields_mask::<W>(&linear_vars),
    );
    linear_vars
        .iter()
        .map(|&k| (counts[k], k))
        .min()
        .map(|(_, k)| k)
}

/// The factors of the primitive `p` by its squarefree layers, each split
/// into irreducibles (steps 1–3 of the module documentation).
fn layered_factors(p: &Poly, out: &mut Vec<(Poly, u32)>) -> Result<(), AlgebraError> {
    let mut layers = Vec::new();
    squarefree_rec(p, &mut layers)?;
    for (s, e) in &layers {
        for f in irreducible_factors(s)? {
            out.push((f, *e));
        }
    }
    Ok(())
}

/// Normalizes to integer primitive with positive leading coefficient.
fn normal(p: &Poly) -> Poly {
    p.primitive_part()
}

/// The gcd of the coefficients of `p` as a polynomial in `x_k`.
fn content_in(p: &Poly, k: usize) -> Poly {
    let mut g = Poly::zero(p.ring());
    for (_, c) in p.coefficients_in(k) {
        g = gcd_u(&g, &c);
        if g.is_constant() {
            return Poly::one(p.ring());
        }
    }
    g
}

/// The monomial `x_k^e`.
fn var_pow(p: &Poly, k: usize, e: u32) -> Result<Poly, AlgebraError> {
    Poly::var_at(p.ring(), k).pow(e)
}

/// `p` without its monomial content, whose variables' powers are appended
/// to `out` (each an irreducible factor and a squarefree layer of its own).
fn split_monomial_content(p: Poly, out: &mut Vec<(Poly, u32)>) -> Result<Poly, AlgebraError> {
    let mc = p.monomial_content_exps();
    if mc.iter().all(|&e| e == 0) {
        return Ok(p);
    }
    let ring = p.ring().clone();
    for (k, &e) in mc.iter().enumerate() {
        if e > 0 {
            out.push((Poly::var_at(&ring, k), e));
        }
    }
    let m = Poly::monomial(&ring, &mc)?;
    p.div_exact_u(&m)
}

/// Squarefree layers of the primitive `p`, appended to `out`.
fn squarefree_rec(p: &Poly, out: &mut Vec<(Poly, u32)>) -> Result<(), AlgebraError> {
    if p.is_constant() {
        return Ok(());
    }
    // Monomial content: each variable's power is its own layer.
    let mut p = split_monomial_content(p.clone(), out)?;
    if p.is_constant() {
        return Ok(());
    }
    let k = p.variables()[0];
    let c = content_in(&p, k);
    if !c.is_constant() {
        squarefree_rec(&normal(&c), out)?;
        p = p.div_exact_u(&c)?;
    }
    // Yun's algorithm in x_k on the primitive part.
    let p = normal(&p);
    let dp = p.derivative(k);
    let a = gcd_u(&p, &dp);
    let mut b = p.div_exact_u(&a)?;
    let mut cc = dp.div_exact_u(&a)?;
    let mut d = cc.add_u(&b.derivative(k), true);
    let mut i = 1;
    while !b.is_constant() {
        let ai = gcd_u(&b, &d);
        b = b.div_exact_u(&ai)?;
        cc = d.div_exact_u(&ai)?;
        d = cc.add_u(&b.derivative(k), true);
        if !ai.is_constant() {
            out.push((normal(&ai), i));
        }
        i += 1;
    }
    Ok(())
}

/// The irreducible factors of a squarefree primitive `f` (positive
/// leading coefficients, unsorted).
fn irreducible_factors(f: &Poly) -> Result<Vec<Poly>, AlgebraError> {
    let f = normal(f);
    let vars = f.variables();
    if vars.is_empty() {
        return Ok(Vec::new());
    }
    // A main variable of least positive degree: fewest image factors.
    let k = *vars
        .iter()
        .min_by_key(|&&k| (f.degree(k).unwrap_or(0), k))
        .expect("non-constant");
    let c = content_in(&f, k);
    if !c.is_constant() {
        let mut out = irreducible_factors(&c)?;
        out.extend(irreducible_factors(&f.div_exact_u(&c)?)?);
        return Ok(out);
    }
    let d = f.degree(k).unwrap_or(0);
    if d == 1 {
        return Ok(vec![f]);
    }
    if vars.len() == 1 {
        let u = to_dense_z(&f, k);
        return Ok(factor_univariate_z(&u)
            .into_iter()
            .map(|g| normal(&from_dense_z(&f, k, &g)))
            .collect());
    }
    let others: Vec<usize> = vars.iter().copied().filter(|&j| j != k).collect();
    let (point, images) = best_image(&f, k, &others)?;
    if images.len() <= 1 {
        return Ok(vec![f]);
    }
    let r = images.len();
    // Subsets of the image factors, smallest first; for r even the half-size
    // subsets are taken only with the first factor (the complement is the
    // same split).
    for size in 1..=r / 2 {
        for subset in subsets(r, size) {
            if 2 * size == r && subset[0] != 0 {
                continue;
            }
            let mut g0 = vec![Integer::from(1)];
            let mut h0 = vec![Integer::from(1)];
            for (i, u) in images.iter().enumerate() {
                if subset.contains(&i) {
                    g0 = mul_z(&g0, u);
                } else {
                    h0 = mul_z(&h0, u);
                }
            }
            if let Some(g) = lift_split(&f, k, &others, &point, &g0, &h0)? {
                let h = f.div_exact_u(&g)?;
                let mut out = irreducible_factors(&g)?;
                out.extend(irreducible_factors(&h)?);
                return Ok(out);
            }
        }
    }
    Ok(vec![f])
}

/// All `size`-subsets of `0..n` in lexicographic order.
fn subsets(n: usize, size: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut cur: Vec<usize> = (0..size).collect();
    if size > n {
        return out;
    }
    loop {
        out.push(cur.clone());
        let mut i = size;
        loop {
            if i == 0 {
                return out;
            }
            i -= 1;
            if cur[i] < n - size + i {
                cur[i] += 1;
                for j in i + 1..size {
                    cur[j] = cur[j - 1] + 1;
                }
                break;
            }
        }
    }
}

/// An evaluation point of the variables `others` at which `f` keeps its
/// degree in `x_k` and stays squarefree, and the factors of the image. Of
/// the first few admissible points (the origin first) the one with the
/// fewest image factors is kept.
#[allow(clippy::type_complexity)]
fn best_image(
    f: &Poly,
    k: usize,
    others: &[usize],
) -> Result<(Vec<Integer>, Vec<Vec<Integer>>), AlgebraError> {
    let d = f.degree(k).unwrap_or(0) as usize;
    let mut best: Option<(Vec<Integer>, Vec<Vec<Integer>>)> = None;
    let mut admissible = 0;
    let mut rng = 0x9e37_79b9_7f4a_7c15_u64;
    for attempt in 0..200u32 {
        let point: Vec<Integer> = if attempt == 0 {
            vec![Integer::new(); others.len()]
        } else {
            let spread = 2 + i64::from(attempt / 8);
            others
                .iter()
                .map(|_| {
                    Integer::from((next_random(&mut rng) % (2 * spread as u64 + 1)) as i64 - spread)
                })
                .collect()
        };
        let img = evaluate_others(f, k, others, &point);
        if img.len() != d + 1 || !squarefree_z(&img) {
            continue;
        }
        admissible += 1;
        let factors = factor_univariate_z(&primitive_z(&img));
        let better = best.as_ref().is_none_or(|(_, b)| factors.len() < b.len());
        if better {
            best = Some((point, factors));
        }
        if admissible >= 3 || best.as_ref().is_some_and(|(_, b)| b.len() == 1) {
            break;
        }
    }
    // A squarefree polynomial has admissible points in any large enough box;
    // 200 attempts failing means a degenerate case: treat as one image factor
    // (irreducible), which the caller then reports unfactored.
    Ok(best.unwrap_or_else(|| (Vec::new(), Vec::new())))
}

/// xorshift64. Not the engine's splitmix64: moving these draws to it
/// changed no factorization (they are unique) but the points tried, with
/// mixed timings on `factor_bench` (one case 1.3× slower, one 1.2× faster;
/// `docs/performance.md`), so the sequences stay as they were.
fn next_random(state: &mut u64) -> u64 {
    // Deterministic, so factorization output never varies.
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    *state
}

/// `f(x_k; others = point)` as a dense integer polynomial in `x_k`
/// (coefficients times the denominator of `f`, which is 1 for primitive `f`).
fn evaluate_others(f: &Poly, k: usize, others: &[usize], point: &[Integer]) -> Vec<Integer> {
    let ring = f.ring();
    let d = f.degree(k).unwrap_or(0) as usize;
    let mut out = vec![Integer::new(); d + 1];
    each_terms!(&f.terms, terms => for (m, c) in terms {
        let mut t = c.clone();
        for (j, &v) in others.iter().enumerate() {
            let e = ring.exp(*m, v);
            if e > 0 {
                t *= Integer::from(Pow::pow(&point[j], e));
            }
        }
        out[ring.exp(*m, k) as usize] += t;
    });
    trim_z(&mut out);
    out
}

/// Shifts `y_j → y_j + a_j` for the variables `others`.
fn shift(f: &Poly, others: &[usize], point: &[Integer], sign: i32) -> Result<Poly, AlgebraError> {
    let mut g = f.clone();
    for (j, &v) in others.iter().enumerate() {
        if point[j] != 0 {
            let a = Rational::from(Integer::from(&point[j] * sign));
            let y = Poly::var_at(f.ring(), v).add_u(&Poly::constant(f.ring(), a), false);
            g = g.substitute(v, &y)?;
        }
    }
    Ok(g)
}

/// Total degree of a monomial in the variables other than `x_k`.
fn y_degree<W: Word>(f: &Poly, m: W, k: usize) -> u32 {
    super::ring::Ring::deg(m) - f.ring().exp(m, k)
}

/// Lifts the image split `f(x, a) ∝ g0 · h0` to a factor `g` of `f` over
/// `Z[x, y]` (see the module documentation), or `None` when no factor of `f`
/// has the image `g0` (up to a constant).
fn lift_split(
    f: &Poly,
    k: usize,
    others: &[usize],
    point: &[Integer],
    g0: &[Integer],
    h0: &[Integer],
) -> Result<Option<Poly>, AlgebraError> {
    by_word!(f.ring(), lift_split_w(f, k, others, point, g0, h0))
}

fn lift_split_w<W: Word>(
    f: &Poly,
    k: usize,
    others: &[usize],
    point: &[Integer],
    g0: &[Integer],
    h0: &[Integer],
) -> Result<Option<Poly>, AlgebraError> {
    let ring = f.ring().clone();
    let fs = shift(f, others, point, 1)?;
    let d = fs.degree(k).unwrap_or(0);
    let lc = fs
        .coefficients_in(k)
        .into_iter()
        .next()
        .map(|(_, c)| c)
        .expect("non-zero");
    let lc0 = constant_term(&lc);
    if lc0 == 0 {
        return Ok(None);
    }
    let big_f = fs.mul_u(&lc)?;
    // Image factors scaled to the leading coefficient lc(0).
    let gq: Vec<Rational> = scale_to_lc(g0, &lc0);
    let hq: Vec<Rational> = scale_to_lc(h0, &lc0);
    let (dg, dh) = (gq.len() - 1, hq.len() - 1);
    if dg as u32 + dh as u32 != d {
        return Ok(None);
    }
    // τ with σ g + τ h = 1 (the images are coprime: f(x, a) is squarefree).
    let Some((_, tau)) = ext_gcd_q(&gq, &hq) else {
        return Ok(None);
    };
    let lc_rest = lc.add_u(&Poly::constant(&ring, lc0.clone()), true);
    let mut g =
        from_dense_q::<W>(&ring, k, &gq).add_u(&lc_rest.mul_u(&var_pow(f, k, dg as u32)?)?, false);
    let mut h =
        from_dense_q::<W>(&ring, k, &hq).add_u(&lc_rest.mul_u(&var_pow(f, k, dh as u32)?)?, false);
    let bound = big_f
        .t::<W>()
        .iter()
        .map(|(m, _)| y_degree(&big_f, *m, k))
        .max()
        .unwrap_or(0);
    for j in 1..=bound {
        let e = big_f.add_u(&g.mul_u(&h)?, true);
        if e.is_zero() {
            break;
        }
        // Group the error's terms of y-degree j by their y-monomial.
        let mut groups: std::collections::BTreeMap<W, Vec<Rational>> = Default::default();
        for i in 0..e.nterms() {
            let m = e.t::<W>()[i].0;
            let yd = y_degree(&e, m, k);
            if yd < j {
                return Ok(None);
            }
            if yd == j {
                let ym = ring.with_exp(m, k, 0);
                let x = ring.exp(m, k) as usize;
                let v = groups.entry(ym).or_default();
                if v.len() <= x {
                    v.resize(x + 1, Rational::new());
                }
                v[x] += e.coeff_q(i);
            }
        }
        let mut dg_terms = Vec::new();
        let mut dh_terms = Vec::new();
        for (ym, em) in groups {
            // s h0 + t g0 = em, deg s < deg g0: s = em τ mod g0.
            let s = rem_q(&mul_q(&em, &tau), &gq);
            let t = div_exact_q(&sub_q(&em, &mul_q(&s, &hq)), &gq);
            let Some(t) = t else {
                return Ok(None);
            };
            if t.len() > dh {
                return Ok(None);
            }
            for (x, c) in s.into_iter().enumerate() {
                if c != 0 {
                    dg_terms.push((ring.with_exp(ym, k, x as u32), c));
                }
            }
            for (x, c) in t.into_iter().enumerate() {
                if c != 0 {
                    dh_terms.push((ring.with_exp(ym, k, x as u32), c));
                }
            }
        }
        g = g.add_u(&Poly::from_rational_terms(&ring, dg_terms), false);
        h = h.add_u(&Poly::from_rational_terms(&ring, dh_terms), false);
    }
    if !big_f.add_u(&g.mul_u(&h)?, true).is_zero() {
        return Ok(None);
    }
    let g = normal(&g);
    let g = normal(&g.div_exact_u(&content_in(&g, k))?);
    let g = normal(&shift(&g, others, point, -1)?);
    if g.degree(k) != Some(dg as u32) {
        return Ok(None);
    }
    Ok(f.div_exact_u(&g).ok().map(|_| g))
}

fn scale_to_lc(u: &[Integer], lc0: &Rational) -> Vec<Rational> {
    let l = Rational::from(lc0 / u.last().expect("non-zero"));
    u.iter().map(|c| Rational::from(c * &l)).collect()
}

/// The constant term of `p`.
fn constant_term(p: &Poly) -> Rational {
    each_terms!(&p.terms, t => match t.last() {
        Some((m, c)) if is_unit(*m) => Rational::from((c.clone(), p.den.clone())),
        _ => Rational::new(),
    })
}

// ---- dense univariate polynomials (coefficients low to high) ------------

fn to_dense_z(f: &Poly, k: usize) -> Vec<Integer> {
    let d = f.degree(k).unwrap_or(0) as usize;
    let mut out = vec![Integer::new(); d + 1];
    each_terms!(&f.terms, t => for (m, c) in t {
        out[f.ring().exp(*m, k) as usize] = c.clone();
    });
    out
}

fn from_dense_z(f: &Poly, k: usize, u: &[Integer]) -> Poly {
    by_word!(f.ring(), from_dense_z_w(f, k, u))
}

fn from_dense_z_w<W: Word>(f: &Poly, k: usize, u: &[Integer]) -> Poly {
    let ring = f.ring();
    let terms: Vec<(W, Integer)> = u
        .iter()
        .enumerate()
        .filter(|(_, c)| **c != 0)
        .map(|(i, c)| (ring.with_exp(W::ZERO, k, i as u32), c.clone()))
        .collect();
    Poly::from_int_terms(ring, terms, Integer::from(1))
}

fn from_dense_q<W: Word>(ring: &Arc<super::Ring>, k: usize, u: &[Rational]) -> Poly {
    let terms: Vec<(W, Rational)> = u
        .iter()
        .enumerate()
        .filter(|(_, c)| **c != 0)
        .map(|(i, c)| (ring.with_exp(W::ZERO, k, i as u32), c.clone()))
        .collect();
    Poly::from_rational_terms(ring, terms)
}

fn trim_z(u: &mut Vec<Integer>) {
    while u.len() > 1 && *u.last().expect("non-empty") == 0 {
        u.pop();
    }
    if u.len() == 1 && u[0] == 0 {
        u.clear();
    }
}

fn trim_q(u: &mut Vec<Rational>) {
    while u.last().is_some_and(|c| *c == 0) {
        u.pop();
    }
}

/// The product of two dense univariate polynomials (coefficients from
/// degree 0), over any coefficient ring: `mul_add(acc, x, y)` is
/// `acc += x·y` (rug fuses it without a temporary).
fn convolve<T: Default + Clone>(a: &[T], b: &[T], mul_add: impl Fn(&mut T, &T, &T)) -> Vec<T> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![T::default(); a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            mul_add(&mut out[i + j], x, y);
        }
    }
    out
}

fn mul_z(a: &[Integer], b: &[Integer]) -> Vec<Integer> {
    convolve(a, b, |acc, x, y| *acc += x * y)
}

fn primitive_z(u: &[Integer]) -> Vec<Integer> {
    let mut g = Integer::new();
    for c in u {
        g.gcd_mut(c);
    }
    if *u.last().expect("non-empty") < 0 {
        g = -g;
    }
    u.iter()
        .map(|c| Integer::from(c.div_exact_ref(&g)))
        .collect()
}

/// Exact quotient in Z[x], `None` if it does not divide.
fn div_exact_z(a: &[Integer], b: &[Integer]) -> Option<Vec<Integer>> {
    if a.len() < b.len() {
        return if a.is_empty() { Some(Vec::new()) } else { None };
    }
    let mut r = a.to_vec();
    let lb = b.last().expect("non-zero");
    let mut q = vec![Integer::new(); a.len() - b.len() + 1];
    for i in (0..q.len()).rev() {
        let c = &r[i + b.len() - 1];
        if !c.is_divisible(lb) {
            return None;
        }
        let qc = Integer::from(c.div_exact_ref(lb));
        for (j, bj) in b.iter().enumerate() {
            r[i + j] -= Integer::from(&qc * bj);
        }
        q[i] = qc;
    }
    r.iter().all(|c| *c == 0).then_some(q)
}

fn squarefree_z(u: &[Integer]) -> bool {
    let q: Vec<Rational> = u.iter().map(Rational::from).collect();
    let dq: Vec<Rational> = q
        .iter()
        .enumerate()
        .skip(1)
        .map(|(i, c)| Rational::from(c * i as u32))
        .collect();
    gcd_q(&q, &dq).len() == 1
}

fn mul_q(a: &[Rational], b: &[Rational]) -> Vec<Rational> {
    let mut out = convolve(a, b, |acc, x, y| *acc += Rational::from(x * y));
    trim_q(&mut out);
    out
}

fn sub_q(a: &[Rational], b: &[Rational]) -> Vec<Rational> {
    let mut out = vec![Rational::new(); a.len().max(b.len())];
    for (i, x) in a.iter().enumerate() {
        out[i] += x;
    }
    for (i, y) in b.iter().enumerate() {
        out[i] -= y;
    }
    trim_q(&mut out);
    out
}

fn divrem_q(a: &[Rational], b: &[Rational]) -> (Vec<Rational>, Vec<Rational>) {
    let mut r = a.to_vec();
    trim_q(&mut r);
    if r.len() < b.len() {
        return (Vec::new(), r);
    }
    let lb = b.last().expect("non-zero");
    let mut q = vec![Rational::new(); r.len() - b.len() + 1];
    for i in (0..q.len()).rev() {
        let qc = Rational::from(&r[i + b.len() - 1] / lb);
        if qc != 0 {
            for (j, bj) in b.iter().enumerate() {
                r[i + j] -= Rational::from(&qc * bj);
            }
        }
        q[i] = qc;
    }
    trim_q(&mut r);
    trim_q(&mut q);
    (q, r)
}

fn rem_q(a: &[Rational], b: &[Rational]) -> Vec<Rational> {
    divrem_q(a, b).1
}

fn div_exact_q(a: &[Rational], b: &[Rational]) -> Option<Vec<Rational>> {
    let (q, r) = divrem_q(a, b);
    r.is_empty().then_some(q)
}

fn gcd_q(a: &[Rational], b: &[Rational]) -> Vec<Rational> {
    let (mut a, mut b) = (a.to_vec(), b.to_vec());
    trim_q(&mut a);
    trim_q(&mut b);
    while !b.is_empty() {
        let r = rem_q(&a, &b);
        a = b;
        b = r;
    }
    a
}

/// `(σ, τ)` with `σ a + τ b = 1`, `None` when `a`, `b` are not coprime.
fn ext_gcd_q(a: &[Rational], b: &[Rational]) -> Option<(Vec<Rational>, Vec<Rational>)> {
    let (mut r0, mut r1) = (a.to_vec(), b.to_vec());
    let (mut s0, mut s1) = (vec![Rational::from(1)], Vec::new());
    let (mut t0, mut t1) = (Vec::new(), vec![Rational::from(1)]);
    while !r1.is_empty() {
        let (q, r) = divrem_q(&r0, &r1);
        let s = sub_q(&s0, &mul_q(&q, &s1));
        let t = sub_q(&t0, &mul_q(&q, &t1));
        (r0, r1) = (r1, r);
        (s0, s1) = (s1, s);
        (t0, t1) = (t1, t);
    }
    if r0.len() != 1 {
        return None;
    }
    let inv = Rational::from(r0[0].recip_ref());
    let scale = |v: Vec<Rational>| v.into_iter().map(|c| c * &inv).collect::<Vec<_>>();
    Some((scale(s0), scale(t0)))
}

// ---- univariate factorization over Z (Zassenhaus) ------------------------

/// The irreducible factors of a squarefree primitive `u ∈ Z[x]` of degree
/// ≥ 1 (positive leading coefficients).
fn factor_univariate_z(u: &[Integer]) -> Vec<Vec<Integer>> {
    let u = primitive_z(u);
    let n = u.len() - 1;
    if n <= 1 {
        return vec![u];
    }
    // x divides: split it off (no prime reduction needed for it).
    if u[0] == 0 {
        let mut out = vec![vec![Integer::new(), Integer::from(1)]];
        out.extend(factor_univariate_z(&u[1..]));
        return out;
    }
    let lc = u[n].clone();
    let mut best: Option<(Zp, Vec<Vec<u64>>)> = None;
    let mut tried = 0;
    for p in primes_from(3) {
        let f = Zp::new(p);
        if f.residue(&lc) == 0 {
            continue;
        }
        let up = ff::from_integers(f, &u);
        let dup = ff::derivative(f, &up);
        if ff::gcd(f, &up, &dup).len() != 1 {
            continue;
        }
        let factors = factor_mod_p(&up, f);
        tried += 1;
        if best.as_ref().is_none_or(|(_, b)| factors.len() < b.len()) {
            best = Some((f, factors));
        }
        if tried >= 5 || best.as_ref().is_some_and(|(_, b)| b.len() == 1) {
            break;
        }
    }
    let Some((f, modular)) = best else {
        return vec![u];
    };
    if modular.len() == 1 {
        return vec![u];
    }
    // Modulus past twice the Landau–Mignotte bound times lc.
    let mut norm2 = Integer::new();
    for c in &u {
        norm2 += Integer::from(c * c);
    }
    let bound = (Integer::from(norm2.sqrt_ref()) + 1u32) * (Integer::from(1) << n as u32) * &lc;
    let limit = bound * 2u32;
    let p = f.modulus();
    let mut modulus = Integer::from(p);
    let mut steps = 1;
    while modulus <= limit {
        modulus *= p;
        steps += 1;
    }
    let lifted: Vec<Vec<Integer>> = modular
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let mut rest = vec![f.residue(&lc)];
            for (j, h) in modular.iter().enumerate() {
                if j != i {
                    rest = ff::mul(f, &rest, h);
                }
            }
            hensel_lift(&u, g, &rest, f, steps)
        })
        .collect();
    recombine(u, lifted, &modulus)
}

/// Monic irreducible factors of a squarefree `u` mod `p` (distinct-degree,
/// then Cantor–Zassenhaus equal-degree), sorted.
fn factor_mod_p(u: &[u64], fp: Zp) -> Vec<Vec<u64>> {
    let mut f = ff::monic(fp, u.to_vec());
    let mut out = Vec::new();
    let x = vec![0u64, 1];
    let mut h = x.clone();
    let mut i = 1;
    let pz = Integer::from(fp.modulus());
    while f.len() > 2 * i {
        h = ff::powmod(fp, &h, &pz, &f);
        let g = ff::gcd(fp, &f, &ff::sub(fp, &h, &x));
        if g.len() > 1 {
            equal_degree(&g, i, fp, &mut out);
            f = ff::divrem(fp, &f, &g).0;
            h = ff::divrem(fp, &h, &f).1;
        }
        i += 1;
    }
    if f.len() > 1 {
        out.push(f);
    }
    out.sort();
    out
}

fn equal_degree(g: &[u64], d: usize, f: Zp, out: &mut Vec<Vec<u64>>) {
    if g.len() - 1 == d {
        out.push(g.to_vec());
        return;
    }
    let e = (Integer::from(Pow::pow(&Integer::from(f.modulus()), d as u32)) - 1u32) / 2u32;
    let mut rng = 0x2545_f491_4f6c_dd1d_u64 ^ (g.len() as u64);
    loop {
        let mut a: Vec<u64> = (0..g.len() - 1)
            .map(|_| f.reduce(next_random(&mut rng)))
            .collect();
        ff::trim(&mut a);
        if a.len() < 2 {
            continue;
        }
        let b = ff::sub(f, &ff::powmod(f, &a, &e, g), &[1]);
        let c = ff::gcd(f, g, &b);
        if c.len() > 1 && c.len() < g.len() {
            let rest = ff::divrem(f, g, &c).0;
            equal_degree(&c, d, f, out);
            equal_degree(&ff::monic(f, rest), d, f, out);
            return;
        }
    }
}

/// Lifts `u ≡ g · h (mod p)`, `g` monic, to the monic factor of `u` mod
/// `p^steps` congruent to `g` (linear Hensel lifting).
fn hensel_lift(u: &[Integer], g: &[u64], h: &[u64], f: Zp, steps: u32) -> Vec<Integer> {
    // s g + t h ≡ 1 (mod p).
    let (_, _, t) = ff::ext_gcd(f, g, h);
    let mut gz: Vec<Integer> = g.iter().map(|&c| Integer::from(c)).collect();
    let mut hz: Vec<Integer> = h.iter().map(|&c| Integer::from(c)).collect();
    // h's leading coefficient is lc(u) itself, so g·h has the right top term.
    hz[h.len() - 1] = u.last().expect("non-zero").clone();
    let pz = Integer::from(f.modulus());
    let mut m = pz.clone();
    for _ in 1..steps {
        let prod = mul_z(&gz, &hz);
        let mut e: Vec<Integer> = u
            .iter()
            .enumerate()
            .map(|(i, c)| c - prod.get(i).cloned().unwrap_or_default())
            .collect();
        for c in &mut e {
            *c = Integer::from(c.div_exact_ref(&m));
        }
        let ep = ff::from_integers(f, &e);
        // dg h + dh g ≡ e, deg dg < deg g: dg = e t mod g.
        let dg = ff::divrem(f, &ff::mul(f, &ep, &t), g).1;
        let dh = ff::divrem(f, &ff::sub(f, &ep, &ff::mul(f, &dg, h)), g).0;
        for (i, c) in dg.iter().enumerate() {
            gz[i] += Integer::from(&m * *c);
        }
        for (i, c) in dh.iter().enumerate() {
            hz[i] += Integer::from(&m * *c);
        }
        m *= &pz;
    }
    gz.iter().map(|c| symmetric_mod(c, &m)).collect()
}

/// Zassenhaus recombination of the lifted monic factors mod `modulus`.
fn recombine(
    mut u: Vec<Integer>,
    mut lifted: Vec<Vec<Integer>>,
    modulus: &Integer,
) -> Vec<Vec<Integer>> {
    let mut out = Vec::new();
    let mut size = 1;
    while 2 * size <= lifted.len() {
        let mut found = false;
        for subset in subsets(lifted.len(), size) {
            let lc = u.last().expect("non-zero").clone();
            let mut cand = vec![lc];
            for &i in &subset {
                cand = mul_z(&cand, &lifted[i]);
                for c in &mut cand {
                    *c = symmetric_mod(c, modulus);
                }
            }
            let cand = primitive_z(&cand);
            if let Some(q) = div_exact_z(&u, &cand) {
                out.push(cand);
                u = q;
                for &i in subset.iter().rev() {
                    lifted.remove(i);
                }
                found = true;
                break;
            }
        }
        if !found {
            size += 1;
        }
    }
    out.push(primitive_z(&u));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algebra::{RationalFunction, Ring};
    use proptest::prelude::*;

    fn p(r: &Arc<Ring>, s: &str) -> Poly {
        RationalFunction::parse(r, s).unwrap().to_poly().unwrap()
    }

    fn shown(f: &Factorization) -> Vec<String> {
        f.factors
            .iter()
            .map(|(g, e)| format!("({g})^{e}"))
            .collect()
    }

    #[test]
    fn the_roll_yaw_numerators_factor_like_a_hand_derivation() {
        let r = Ring::new(&["Jx", "Jy", "Jz", "Omega", "h"]).unwrap();
        let f = p(
            &r,
            "Jx*Jy^2*h - 2*Jx*Jy*Jz*h + Jx*Jz^2*h - Jy^2*Jz*h + 2*Jy*Jz^2*h - Jz^3*h",
        )
        .factor()
        .unwrap();
        assert_eq!(f.unit, 1);
        assert_eq!(shown(&f), ["(h)^1", "(Jx - Jz)^1", "(Jy - Jz)^2"]);
        let g = p(&r, "-2*Jx*Jy*h + Jx*Jz*h - Jy^2*h + 2*Jy*Jz*h - Jz^2*h")
            .factor()
            .unwrap();
        assert_eq!(g.unit, -1);
        assert_eq!(
            shown(&g),
            ["(h)^1", "(2*Jx*Jy - Jx*Jz + Jy^2 - 2*Jy*Jz + Jz^2)^1"]
        );
    }

    #[test]
    fn univariate_cases_with_spurious_modular_factors() {
        let r = Ring::new(&["x", "y"]).unwrap();
        // x^4 + 1 is irreducible over Z but splits modulo every prime.
        let f = p(&r, "x^4 + 1").factor().unwrap();
        assert_eq!(shown(&f), ["(x^4 + 1)^1"]);
        // Swinnerton-Dyer-like: (x^2 - 2)(x^2 - 3)(x^4 - 10x^2 + 1).
        let g = p(&r, "6*(x^2 - 2)*(x^2 - 3)^2*(x^4 - 10*x^2 + 1)*(2*x + 3)")
            .factor()
            .unwrap();
        assert_eq!(g.unit, 6);
        assert_eq!(
            shown(&g),
            [
                "(2*x + 3)^1",
                "(x^2 - 3)^2",
                "(x^2 - 2)^1",
                "(x^4 - 10*x^2 + 1)^1"
            ]
        );
    }

    #[test]
    fn multivariate_with_leading_coefficients_and_bad_origin() {
        let r = Ring::new(&["x", "y", "z"]).unwrap();
        // At y = z = 0 the image is x^4, not squarefree: another point is used.
        let f = p(&r, "(x^2 + y^2 + z)*(y*x^2 - z^3 + 1)*(x*y*z + y + 2)")
            .factor()
            .unwrap();
        assert_eq!(f.factors.len(), 3);
        assert_eq!(
            f.product(&r).unwrap(),
            p(&r, "(x^2 + y^2 + z)*(y*x^2 - z^3 + 1)*(x*y*z + y + 2)")
        );
        // x^2 + y^2 is irreducible over Q (its image at y = 1 is x^2 + 1).
        assert_eq!(
            shown(&p(&r, "x^2 + y^2").factor().unwrap()),
            ["(x^2 + y^2)^1"]
        );
        assert_eq!(
            shown(&p(&r, "x^2 - y^2").factor().unwrap()),
            ["(x - y)^1", "(x + y)^1"]
        );
    }

    #[test]
    fn zero_is_an_error_and_constants_have_no_factors() {
        let r = Ring::new(&["x"]).unwrap();
        assert!(Poly::zero(&r).factor().is_err());
        let c = Poly::constant(&r, Rational::from((-3, 4)))
            .factor()
            .unwrap();
        assert_eq!(c.unit, Rational::from((-3, 4)));
        assert!(c.factors.is_empty());
    }

    /// `a·x_k + b`: the variable, then the terms `(e1, e2, c)` of `a` and
    /// `b` in the other two variables.
    type LinearSpec = (usize, Vec<(u32, u32, i32)>, Vec<(u32, u32, i32)>);

    /// A random polynomial in x, y, z that is linear in one variable with
    /// coprime coefficients, hence irreducible.
    fn irreducible_strategy() -> impl Strategy<Value = LinearSpec> {
        (
            0usize..3,
            prop::collection::vec((0u32..3, 0u32..3, -5i32..=5), 1..4),
            prop::collection::vec((0u32..3, 0u32..3, -5i32..=5), 1..4),
        )
    }

    fn build(r: &Arc<Ring>, (k, a, b): &LinearSpec) -> Option<Poly> {
        let others: Vec<usize> = (0..3).filter(|j| j != k).collect();
        let make = |t: &[(u32, u32, i32)], xk: u32| {
            let terms: Vec<(Vec<u32>, Rational)> = t
                .iter()
                .map(|(e1, e2, c)| {
                    let mut e = vec![0; 3];
                    e[others[0]] = *e1;
                    e[others[1]] = *e2;
                    e[*k] = xk;
                    (e, Rational::from(*c))
                })
                .collect();
            Poly::from_terms(r, &terms).unwrap()
        };
        let (pa, pb) = (make(a, 1), make(b, 0));
        if pa.is_zero() || pb.is_zero() {
            return None;
        }
        let ca = pa.try_div_exact(&Poly::var_at(r, *k)).unwrap();
        if !gcd_u(&ca, &pb).is_constant() {
            return None;
        }
        Some(pa.try_add(&pb).unwrap().primitive_part())
    }

    /// A random polynomial in x, y, z: terms `(e1, e2, e3, c)`.
    fn random_poly(r: &Arc<Ring>, terms: &[(u32, u32, u32, i32)]) -> Poly {
        let terms: Vec<(Vec<u32>, Rational)> = terms
            .iter()
            .map(|(a, b, c, k)| (vec![*a, *b, *c], Rational::from(*k)))
            .collect();
        Poly::from_terms(r, &terms).unwrap()
    }

    /// Terms `(e1, e2, e3, c)` of a polynomial in x, y, z.
    type Terms = Vec<(u32, u32, u32, i32)>;

    fn poly_strategy() -> impl Strategy<Value = Terms> {
        prop::collection::vec((0u32..3, 0u32..2, 0u32..3, -4i32..=4), 1..5)
    }

    #[test]
    fn the_linear_case_takes_repeated_content_factors_out() {
        let r = Ring::new(&["x", "y", "z"]).unwrap();
        // Linear in z with content (x - y)^2 (x + 1): the content's factors
        // come from factoring the coefficient of z, with multiplicities.
        let f = p(&r, "-3*(x - y)^2*(x + 1)*(x*z + y^2*z - y)*y^2")
            .factor()
            .unwrap();
        assert_eq!(f.unit, -3);
        assert_eq!(
            shown(&f),
            ["(y)^2", "(x - y)^2", "(x + 1)^1", "(y^2*z + x*z - y)^1"]
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(64),
            ..ProptestConfig::default()
        })]
        /// The linear case against the squarefree-layer method it shortcuts,
        /// on products of random polynomials (many of them linear in some
        /// variable, with shared and repeated factors).
        #[test]
        fn the_linear_case_agrees_with_the_layered_method(
            parts in prop::collection::vec((poly_strategy(), 1u32..3), 1..4),
        ) {
            let r = Ring::new(&["x", "y", "z"]).unwrap();
            let mut product = Poly::one(&r);
            for (terms, e) in &parts {
                let f = random_poly(&r, terms);
                prop_assume!(!f.is_zero());
                product = product.try_mul(&f.pow(*e).unwrap()).unwrap();
            }
            let got = product.factor().unwrap();
            let mut layered = Vec::new();
            layered_factors(&product.primitive_part(), &mut layered).unwrap();
            sort_factors(&mut layered);
            prop_assert_eq!(&got.factors, &layered);
            prop_assert_eq!(got.product(&r).unwrap(), product);
        }

        /// `over` cancels factor by factor to the factorization of the
        /// cancelled fraction.
        #[test]
        fn a_quotient_of_factorizations_is_the_fraction_factored(
            num in prop::collection::vec((poly_strategy(), 1u32..3), 1..3),
            den in prop::collection::vec((poly_strategy(), 1u32..3), 1..3),
        ) {
            let r = Ring::new(&["x", "y", "z"]).unwrap();
            let product = |parts: &[(Terms, u32)]| {
                let mut p = Poly::one(&r);
                for (terms, e) in parts {
                    p = p.try_mul(&random_poly(&r, terms).pow(*e).unwrap()).unwrap();
                }
                p
            };
            let (n, d) = (product(&num), product(&den));
            prop_assume!(!n.is_zero() && !d.is_zero());
            let q = n.factor().unwrap().over(&d.factor().unwrap());
            let cancelled = RationalFunction::new(&n, &d).unwrap();
            let top = cancelled.numer_with_content().factor().unwrap();
            let bottom = cancelled.denom().factor().unwrap();
            prop_assert_eq!(q.unit, Rational::from(&top.unit / &bottom.unit));
            prop_assert_eq!(q.numer, top.factors);
            prop_assert_eq!(q.denom, bottom.factors);
        }

        #[test]
        fn a_product_of_irreducibles_is_recovered(
            parts in prop::collection::vec((irreducible_strategy(), 1u32..3), 1..4),
            unit in -6i32..=6,
        ) {
            prop_assume!(unit != 0);
            let r = Ring::new(&["x", "y", "z"]).unwrap();
            let mut want: Vec<(Poly, u32)> = Vec::new();
            for (spec, e) in &parts {
                let Some(f) = build(&r, spec) else { return Ok(()); };
                match want.iter_mut().find(|(g, _)| *g == f) {
                    Some((_, m)) => *m += e,
                    None => want.push((f, *e)),
                }
            }
            let mut product = Poly::constant(&r, unit);
            for (f, e) in &want {
                product = product.try_mul(&f.pow(*e).unwrap()).unwrap();
            }
            let got = product.factor().unwrap();
            prop_assert_eq!(got.product(&r).unwrap(), product);
            sort_factors(&mut want);
            // Every factor of the input appears with its multiplicity.
            prop_assert_eq!(got.factors.len(), want.len(), "{:?}", got);
            for (f, e) in &want {
                prop_assert!(got.factors.iter().any(|(g, m)| g == f && m == e), "{:?} {:?}", f, got);
            }
        }
    }
}
