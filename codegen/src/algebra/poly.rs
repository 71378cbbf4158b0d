//! Sparse multivariate polynomials over Q.

use super::ring::{by_word, Ring, Wide, Word};
use super::AlgebraError;
use rug::{Integer, Rational};
use std::cmp::Ordering;
use std::collections::{BTreeMap, BinaryHeap};
use std::sync::Arc;

/// A sparse polynomial over Q in the variables of a [`Ring`].
///
/// Representation: integer coefficients over one positive common
/// denominator `den` coprime to their gcd, terms in strictly decreasing
/// graded lexicographic order (see [`Ring`]). Integer coefficients were
/// chosen over `rug::Rational` because the engine works almost entirely with
/// integer polynomials (numerators and denominators of rational functions are
/// primitive); `docs/performance.md` records the measurement.
///
/// All operations that can fail on bad input (mixing rings, division by zero,
/// inexact division, exponent overflow) return [`AlgebraError`].
///
/// ```
/// use polesynth::algebra::{Poly, Ring};
/// use rug::Rational;
/// let r = Ring::new(&["x", "y"]).unwrap();
/// let x = Poly::var(&r, "x").unwrap();
/// let y = Poly::var(&r, "y").unwrap();
/// let p = x.try_add(&y).unwrap().pow(2).unwrap();            // (x + y)^2
/// assert_eq!(p.to_string(), "x^2 + 2*x*y + y^2");
/// let q = p.try_div_exact(&x.try_add(&y).unwrap()).unwrap();
/// assert_eq!(q.to_string(), "x + y");
/// assert_eq!(p.eval_rational(&[Rational::from(1), Rational::from((1, 2))]).unwrap(),
///            Rational::from((9, 4)));
/// ```
#[derive(Clone)]
pub struct Poly {
    pub(crate) ring: Arc<Ring>,
    pub(crate) terms: Terms,
    pub(crate) den: Integer,
}

/// The terms of a polynomial in the monomial word its ring chose (see
/// [`Word`]): `(monomial, integer coefficient)` in decreasing order.
#[derive(Clone, PartialEq, Eq, Hash)]
pub(crate) enum Terms {
    Narrow(Vec<(u128, Integer)>),
    Wide(Vec<(Wide, Integer)>),
}

/// Runs `$body` with `$v` bound to the term vector, whichever word it uses
/// (for code that does not read the monomials' layout).
macro_rules! each_terms {
    ($t:expr, $v:ident => $body:expr) => {
        match $t {
            $crate::algebra::poly::Terms::Narrow($v) => $body,
            $crate::algebra::poly::Terms::Wide($v) => $body,
        }
    };
}
pub(crate) use each_terms;

impl PartialEq for Poly {
    fn eq(&self, other: &Self) -> bool {
        Ring::same(&self.ring, &other.ring) && self.den == other.den && self.terms == other.terms
    }
}

impl Eq for Poly {}

impl std::hash::Hash for Poly {
    /// The terms and the denominator; the ring is left out (equal
    /// polynomials have equal terms, so the hash agrees with `==`, which
    /// compares the rings' variables).
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.terms.hash(state);
        self.den.hash(state);
    }
}

impl std::fmt::Debug for Poly {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Poly({self})")
    }
}

impl Poly {
    // ---- construction -------------------------------------------------

    /// The zero polynomial.
    pub fn zero(ring: &Arc<Ring>) -> Poly {
        Poly {
            ring: ring.clone(),
            terms: by_word!(ring, Poly::no_terms()),
            den: Integer::from(1),
        }
    }

    fn no_terms<W: Word>() -> Terms {
        W::wrap(Vec::new())
    }

    /// The terms in the word of the ring (`W` must be the ring's word).
    #[inline]
    pub(crate) fn t<W: Word>(&self) -> &Vec<(W, Integer)> {
        W::terms(self)
    }

    /// A polynomial from terms in decreasing order with nonzero
    /// coefficients and the denominator `den` (not normalized).
    #[inline]
    pub(crate) fn from_parts<W: Word>(
        ring: &Arc<Ring>,
        terms: Vec<(W, Integer)>,
        den: Integer,
    ) -> Poly {
        Poly {
            ring: ring.clone(),
            terms: W::wrap(terms),
            den,
        }
    }

    /// The constant `1`.
    pub fn one(ring: &Arc<Ring>) -> Poly {
        Poly::constant(ring, Rational::from(1))
    }

    /// A rational constant.
    pub fn constant(ring: &Arc<Ring>, c: impl Into<Rational>) -> Poly {
        let c: Rational = c.into();
        if c == 0 {
            return Poly::zero(ring);
        }
        let (n, d) = c.into_numer_denom();
        by_word!(ring, Poly::constant_w(ring, n, d))
    }

    fn constant_w<W: Word>(ring: &Arc<Ring>, n: Integer, d: Integer) -> Poly {
        Poly::from_parts(ring, vec![(W::ZERO, n)], d)
    }

    /// The variable called `name`.
    pub fn var(ring: &Arc<Ring>, name: &str) -> Result<Poly, AlgebraError> {
        let k = ring
            .index_of(name)
            .ok_or_else(|| AlgebraError::UnknownSymbol(name.to_string()))?;
        Ok(Poly::var_at(ring, k))
    }

    /// Variable number `k` of the ring. The caller guarantees `k < nvars`.
    pub(crate) fn var_at(ring: &Arc<Ring>, k: usize) -> Poly {
        by_word!(ring, Poly::var_at_w(ring, k))
    }

    fn var_at_w<W: Word>(ring: &Arc<Ring>, k: usize) -> Poly {
        let m = ring.with_exp(W::ZERO, k, 1);
        Poly::from_parts(ring, vec![(m, Integer::from(1))], Integer::from(1))
    }

    /// The monomial `Π x_k^e_k` with coefficient 1.
    pub(crate) fn monomial(ring: &Arc<Ring>, exps: &[u32]) -> Result<Poly, AlgebraError> {
        by_word!(ring, Poly::monomial_w(ring, exps))
    }

    fn monomial_w<W: Word>(ring: &Arc<Ring>, exps: &[u32]) -> Result<Poly, AlgebraError> {
        let m: W = ring.mono(exps)?;
        Ok(Poly::from_parts(
            ring,
            vec![(m, Integer::from(1))],
            Integer::from(1),
        ))
    }

    /// A polynomial from `(exponents, coefficient)` pairs in any order; equal
    /// monomials are added.
    pub fn from_terms(
        ring: &Arc<Ring>,
        terms: &[(Vec<u32>, Rational)],
    ) -> Result<Poly, AlgebraError> {
        by_word!(ring, Poly::from_terms_w(ring, terms))
    }

    fn from_terms_w<W: Word>(
        ring: &Arc<Ring>,
        terms: &[(Vec<u32>, Rational)],
    ) -> Result<Poly, AlgebraError> {
        let mut out: Vec<(W, Rational)> = Vec::with_capacity(terms.len());
        for (e, c) in terms {
            if e.len() != ring.nvars() {
                return Err(AlgebraError::Arity {
                    expected: ring.nvars(),
                    got: e.len(),
                });
            }
            out.push((ring.mono(e)?, c.clone()));
        }
        Ok(Poly::from_rational_terms(ring, out))
    }

    /// From rational-coefficient terms in any order.
    pub(crate) fn from_rational_terms<W: Word>(
        ring: &Arc<Ring>,
        terms: Vec<(W, Rational)>,
    ) -> Poly {
        let mut den = Integer::from(1);
        for (_, c) in &terms {
            if *c.denom() != 1 {
                den.lcm_mut(c.denom());
            }
        }
        let ints = terms
            .into_iter()
            .map(|(m, c)| {
                let (n, d) = c.into_numer_denom();
                (m, n * Integer::from(&den / &d))
            })
            .collect();
        Poly::from_int_terms(ring, ints, den)
    }

    /// From integer terms in any order over `den > 0`.
    pub(crate) fn from_int_terms<W: Word>(
        ring: &Arc<Ring>,
        mut terms: Vec<(W, Integer)>,
        den: Integer,
    ) -> Poly {
        terms.sort_unstable_by_key(|t| std::cmp::Reverse(t.0));
        let mut out: Vec<(W, Integer)> = Vec::with_capacity(terms.len());
        for (m, c) in terms {
            match out.last_mut() {
                Some((lm, lc)) if *lm == m => *lc += c,
                _ => {
                    if let Some((_, lc)) = out.last() {
                        if *lc == 0 {
                            out.pop();
                        }
                    }
                    out.push((m, c));
                }
            }
        }
        if let Some((_, lc)) = out.last() {
            if *lc == 0 {
                out.pop();
            }
        }
        let mut p = Poly::from_parts(ring, out, den);
        p.normalize_den();
        p
    }

    /// Restores `gcd(den, coefficients) = 1` (and `den = 1` for zero).
    fn normalize_den(&mut self) {
        if self.nterms() == 0 {
            self.den = Integer::from(1);
            return;
        }
        if self.den == 1 {
            return;
        }
        let mut g = self.den.clone();
        let coprime = each_terms!(&self.terms, t => {
            t.iter().any(|(_, c)| {
                g.gcd_mut(c);
                g == 1
            })
        });
        if coprime {
            return;
        }
        each_terms!(&mut self.terms, t => {
            for (_, c) in t.iter_mut() {
                c.div_exact_mut(&g);
            }
        });
        self.den.div_exact_mut(&g);
    }

    // ---- queries ------------------------------------------------------

    /// The ring this polynomial lives in.
    pub fn ring(&self) -> &Arc<Ring> {
        &self.ring
    }

    pub fn is_zero(&self) -> bool {
        self.nterms() == 0
    }

    /// True for constants (including zero).
    pub fn is_constant(&self) -> bool {
        each_terms!(&self.terms, t => t.is_empty() || (t.len() == 1 && is_unit(t[0].0)))
    }

    /// True when this is the constant 1.
    pub fn is_one(&self) -> bool {
        self.den == 1
            && each_terms!(&self.terms, t => t.len() == 1 && is_unit(t[0].0) && t[0].1 == 1)
    }

    /// The value of a constant polynomial.
    pub fn constant_value(&self) -> Option<Rational> {
        each_terms!(&self.terms, t => match t.as_slice() {
            [] => Some(Rational::new()),
            [(m, c)] if is_unit(*m) => Some(Rational::from((c.clone(), self.den.clone()))),
            _ => None,
        })
    }

    /// Number of terms.
    pub fn nterms(&self) -> usize {
        each_terms!(&self.terms, t => t.len())
    }

    /// Total degree (`None` for zero).
    pub fn total_degree(&self) -> Option<u32> {
        // Graded order: the leading term has the largest total degree.
        each_terms!(&self.terms, t => t.first().map(|(m, _)| Ring::deg(*m)))
    }

    /// Degree in variable `k` (`None` for zero or an out-of-range `k`).
    pub fn degree(&self, k: usize) -> Option<u32> {
        if k >= self.ring.nvars() {
            return None;
        }
        each_terms!(&self.terms, t => t.iter().map(|(m, _)| self.ring.exp(*m, k)).max())
    }

    /// Smallest exponent of variable `k` over the terms (`None` for zero or
    /// an out-of-range `k`): `x_k` to this power divides `self`.
    pub fn min_exponent(&self, k: usize) -> Option<u32> {
        if k >= self.ring.nvars() {
            return None;
        }
        each_terms!(&self.terms, t => t.iter().map(|(m, _)| self.ring.exp(*m, k)).min())
    }

    /// The terms in the engine's order (decreasing graded lex) as
    /// `(exponents, coefficient)`.
    pub fn terms(&self) -> Vec<(Vec<u32>, Rational)> {
        each_terms!(&self.terms, t => t
            .iter()
            .map(|(m, c)| {
                (
                    self.ring.exps(*m),
                    Rational::from((c.clone(), self.den.clone())),
                )
            })
            .collect())
    }

    /// The exponents of the leading term (graded lex), `None` for zero:
    /// [`Poly::terms`]`[0].0` without converting every term.
    pub fn leading_exponents(&self) -> Option<Vec<u32>> {
        each_terms!(&self.terms, t => t.first().map(|(m, _)| self.ring.exps(*m)))
    }

    /// The integer coefficient of term `i` (internal order), over `den`.
    pub(crate) fn coeff_int(&self, i: usize) -> &Integer {
        each_terms!(&self.terms, t => &t[i].1)
    }

    /// Rational coefficient of term `i` (internal order).
    pub(crate) fn coeff_q(&self, i: usize) -> Rational {
        Rational::from((self.coeff_int(i).clone(), self.den.clone()))
    }

    /// True when the coefficients are integers.
    pub fn is_integral(&self) -> bool {
        self.den == 1
    }

    /// Variables that occur, as a sorted list of indices.
    pub fn variables(&self) -> Vec<usize> {
        each_terms!(&self.terms, t => (0..self.ring.nvars())
            .filter(|&k| t.iter().any(|(m, _)| self.ring.exp(*m, k) > 0))
            .collect())
    }

    /// The rational content: positive gcd of the coefficients over the
    /// denominator, signed like the leading coefficient, so that
    /// `self = content · primitive_part`. Zero for zero.
    pub fn content(&self) -> Rational {
        if self.is_zero() {
            return Rational::new();
        }
        let mut g = Integer::new();
        each_terms!(&self.terms, t => {
            for (_, c) in t {
                g.gcd_mut(c);
                if g == 1 {
                    break;
                }
            }
        });
        if *self.coeff_int(0) < 0 {
            g = -g;
        }
        Rational::from((g, self.den.clone()))
    }

    /// Integer primitive polynomial with positive leading coefficient.
    pub fn primitive_part(&self) -> Poly {
        if self.is_zero() {
            return self.clone();
        }
        let c = self.content();
        let g = c.numer();
        if *g == 1 {
            // Already primitive with a positive leading coefficient.
            return Poly {
                ring: self.ring.clone(),
                terms: self.terms.clone(),
                den: Integer::from(1),
            };
        }
        let terms = each_terms!(&self.terms, t => {
            let t = t
                .iter()
                .map(|(m, k)| (*m, Integer::from(k.div_exact_ref(g))))
                .collect();
            Word::wrap(t)
        });
        Poly {
            ring: self.ring.clone(),
            terms,
            den: Integer::from(1),
        }
    }

    /// [`Poly::primitive_part`], reusing `self` when it already is one.
    pub(crate) fn into_primitive_part(self) -> Poly {
        if self.den == 1 && self.content() == 1 {
            self
        } else {
            self.primitive_part()
        }
    }

    /// A total order used to sort polynomials deterministically: total
    /// degree, number of terms, then the terms themselves.
    pub fn canonical_cmp(&self, other: &Poly) -> Ordering {
        self.total_degree()
            .cmp(&other.total_degree())
            .then(self.nterms().cmp(&other.nterms()))
            .then_with(|| match (&self.terms, &other.terms) {
                (Terms::Narrow(a), Terms::Narrow(b)) => cmp_terms(a, b),
                (Terms::Wide(a), Terms::Wide(b)) => cmp_terms(a, b),
                // Different rings: the narrow one first (any fixed order).
                (Terms::Narrow(_), Terms::Wide(_)) => Ordering::Less,
                (Terms::Wide(_), Terms::Narrow(_)) => Ordering::Greater,
            })
            .then(self.den.cmp(&other.den))
    }

    pub(crate) fn check_ring(&self, other: &Poly) -> Result<(), AlgebraError> {
        if Ring::same(&self.ring, &other.ring) {
            Ok(())
        } else {
            Err(AlgebraError::RingMismatch)
        }
    }

    // ---- arithmetic -----------------------------------------------------

    /// `self + other`.
    pub fn try_add(&self, other: &Poly) -> Result<Poly, AlgebraError> {
        self.check_ring(other)?;
        Ok(self.add_u(other, false))
    }

    /// `self − other`.
    pub fn try_sub(&self, other: &Poly) -> Result<Poly, AlgebraError> {
        self.check_ring(other)?;
        Ok(self.add_u(other, true))
    }

    /// `self · other`.
    pub fn try_mul(&self, other: &Poly) -> Result<Poly, AlgebraError> {
        self.check_ring(other)?;
        self.mul_u(other)
    }

    /// `self / other` when `other` divides `self` exactly over Q.
    pub fn try_div_exact(&self, other: &Poly) -> Result<Poly, AlgebraError> {
        self.check_ring(other)?;
        self.div_exact_u(other)
    }

    /// Sum or difference, same ring assumed.
    pub(crate) fn add_u(&self, other: &Poly, subtract: bool) -> Poly {
        if other.is_zero() {
            return self.clone();
        }
        by_word!(self.ring, Poly::add_w(self, other, subtract))
    }

    fn add_w<W: Word>(&self, other: &Poly, subtract: bool) -> Poly {
        let (fa, fb, den) = if self.den == other.den {
            (None, None, self.den.clone())
        } else {
            let l = Integer::from(self.den.lcm_ref(&other.den));
            (
                Some(Integer::from(&l / &self.den)),
                Some(Integer::from(&l / &other.den)),
                l,
            )
        };
        let scale = |c: &Integer, f: &Option<Integer>, neg: bool| {
            let mut v = match f {
                Some(f) => Integer::from(c * f),
                None => c.clone(),
            };
            if neg {
                v = -v;
            }
            v
        };
        let (a, b) = (self.t::<W>(), other.t::<W>());
        super::budget::work(a.len() + b.len());
        super::budget::terms(a.len().max(b.len()));
        let mut out = Vec::with_capacity(a.len() + b.len());
        let (mut i, mut j) = (0, 0);
        while i < a.len() && j < b.len() {
            match a[i].0.cmp(&b[j].0) {
                Ordering::Greater => {
                    out.push((a[i].0, scale(&a[i].1, &fa, false)));
                    i += 1;
                }
                Ordering::Less => {
                    out.push((b[j].0, scale(&b[j].1, &fb, subtract)));
                    j += 1;
                }
                Ordering::Equal => {
                    let s = if subtract {
                        scale(&a[i].1, &fa, false) - scale(&b[j].1, &fb, false)
                    } else {
                        scale(&a[i].1, &fa, false) + scale(&b[j].1, &fb, false)
                    };
                    if s != 0 {
                        out.push((a[i].0, s));
                    }
                    i += 1;
                    j += 1;
                }
            }
        }
        out.extend(a[i..].iter().map(|(m, c)| (*m, scale(c, &fa, false))));
        out.extend(b[j..].iter().map(|(m, c)| (*m, scale(c, &fb, subtract))));
        let mut p = Poly::from_parts(&self.ring, out, den);
        p.normalize_den();
        p
    }

    /// Product, same ring assumed.
    pub(crate) fn mul_u(&self, other: &Poly) -> Result<Poly, AlgebraError> {
        if self.is_zero() || other.is_zero() {
            return Ok(Poly::zero(&self.ring));
        }
        by_word!(self.ring, Poly::mul_w(self, other))
    }

    fn mul_w<W: Word>(&self, other: &Poly) -> Result<Poly, AlgebraError> {
        let (small, big) = if self.nterms() <= other.nterms() {
            (self.t::<W>(), other.t::<W>())
        } else {
            (other.t::<W>(), self.t::<W>())
        };
        let den = Integer::from(&self.den * &other.den);
        if small.len() == 1 {
            // Monomial times polynomial keeps the order: no sort needed.
            let (ms, cs) = &small[0];
            super::budget::work(big.len());
            let mut terms = Vec::with_capacity(big.len());
            for (m, c) in big {
                let m = self
                    .ring
                    .mono_mul(*ms, *m)
                    .ok_or(AlgebraError::ExponentOverflow)?;
                terms.push((m, Integer::from(cs * c)));
            }
            let mut p = Poly::from_parts(&self.ring, terms, den);
            p.normalize_den();
            return Ok(p);
        }
        // Heap merge (Johnson; Monagan–Pearce): one cursor per term of the
        // smaller factor walks the larger one, the heap yields the products
        // in decreasing order, and equal monomials accumulate in one Integer
        // by add-mul. No map nodes and no temporaries: the BTreeMap this
        // replaced spent most of its time in the allocator.
        let (s, b) = (small, big);
        let mut heap: BinaryHeap<ByMonomial<W, (u32, u32)>> = BinaryHeap::with_capacity(s.len());
        for (i, (ms, _)) in s.iter().enumerate() {
            let m = self
                .ring
                .mono_mul(*ms, b[0].0)
                .ok_or(AlgebraError::ExponentOverflow)?;
            heap.push(ByMonomial(m, (i as u32, 0)));
        }
        let mut terms: Vec<(W, Integer)> = Vec::new();
        let mut acc = Integer::new();
        let mut since_check = 0usize;
        while let Some(&ByMonomial(m, _)) = heap.peek() {
            while let Some(&ByMonomial(mt, (i, j))) = heap.peek() {
                if mt != m {
                    break;
                }
                let (i, j) = (i as usize, j as usize);
                acc += &s[i].1 * &b[j].1;
                if j + 1 < b.len() {
                    let next = self
                        .ring
                        .mono_mul(s[i].0, b[j + 1].0)
                        .ok_or(AlgebraError::ExponentOverflow)?;
                    if let Some(mut top) = heap.peek_mut() {
                        *top = ByMonomial(next, (i as u32, (j + 1) as u32));
                    }
                } else {
                    heap.pop();
                }
                since_check += 1;
            }
            if acc != 0 {
                terms.push((m, std::mem::take(&mut acc)));
            }
            if since_check >= s.len() {
                super::budget::work(since_check);
                super::budget::terms(terms.len());
                since_check = 0;
            }
        }
        super::budget::work(since_check);
        super::budget::terms(terms.len());
        let mut p = Poly::from_parts(&self.ring, terms, den);
        p.normalize_den();
        Ok(p)
    }

    /// `self · q` for a rational `q`.
    pub fn scale(&self, q: &Rational) -> Poly {
        if *q == 0 || self.is_zero() {
            return Poly::zero(&self.ring);
        }
        let terms = each_terms!(&self.terms, t => Word::wrap(
            t.iter()
                .map(|(m, c)| (*m, Integer::from(c * q.numer())))
                .collect(),
        ));
        let mut p = Poly {
            ring: self.ring.clone(),
            terms,
            den: Integer::from(&self.den * q.denom()),
        };
        if *q.numer() < 0 && p.den < 0 {
            p.den = -p.den;
        }
        p.normalize_den();
        p
    }

    /// Exact division, same ring assumed.
    pub(crate) fn div_exact_u(&self, other: &Poly) -> Result<Poly, AlgebraError> {
        if other.is_zero() {
            return Err(AlgebraError::DivisionByZero);
        }
        if self.is_zero() || other.is_one() {
            // Cancelling by a gcd of 1 is the common case of a derivation;
            // the general path below would copy every term twice.
            return Ok(self.clone());
        }
        // Dividing by the primitive part keeps the quotient integral (Gauss's
        // lemma); the rational content is applied at the end.
        let cb = other.content();
        let bp = other.primitive_part();
        let q = self.div_integral(&bp)?;
        let factor = Rational::from((self.den.clone(), 1)).recip() / cb;
        Ok(q.scale(&factor))
    }

    /// Exact quotient of the integer numerator of `self` by the primitive
    /// integer polynomial `b` (the denominator of `self` is ignored).
    pub(crate) fn div_integral(&self, b: &Poly) -> Result<Poly, AlgebraError> {
        by_word!(self.ring, Poly::div_integral_w(self, b))
    }

    fn div_integral_w<W: Word>(&self, b: &Poly) -> Result<Poly, AlgebraError> {
        let ring = &self.ring;
        let (a_terms, b_terms) = (self.t::<W>(), b.t::<W>());
        let (lm, lc) = &b_terms[0];
        if b_terms.len() == 1 {
            let mut terms = Vec::with_capacity(a_terms.len());
            for (m, c) in a_terms {
                let qm = ring.mono_div(*m, *lm).ok_or(AlgebraError::NotExact)?;
                if !c.is_divisible(lc) {
                    return Err(AlgebraError::NotExact);
                }
                terms.push((qm, Integer::from(c.div_exact_ref(lc))));
            }
            return Ok(Poly::from_parts(ring, terms, Integer::from(1)));
        }
        let quot = heap_quotient(ring, a_terms, b_terms, &IntegerCoefficients)
            .ok_or(AlgebraError::NotExact)?;
        Ok(Poly::from_parts(ring, quot, Integer::from(1)))
    }

    /// `self^k`.
    pub fn pow(&self, k: u32) -> Result<Poly, AlgebraError> {
        let mut result = Poly::one(&self.ring);
        let mut base = self.clone();
        let mut k = k;
        while k > 0 {
            if k & 1 == 1 {
                result = result.mul_u(&base)?;
            }
            k >>= 1;
            if k > 0 {
                base = base.mul_u(&base)?;
            }
        }
        Ok(result)
    }

    /// Division with remainder by a divisor that involves only variable `k`
    /// (the main variable): `self = q·d + r` with `deg_k(r) < deg_k(d)`.
    pub fn div_rem_univariate(&self, d: &Poly, k: usize) -> Result<(Poly, Poly), AlgebraError> {
        self.check_ring(d)?;
        if d.is_zero() {
            return Err(AlgebraError::DivisionByZero);
        }
        if k >= self.ring.nvars() {
            return Err(AlgebraError::NotUnivariate);
        }
        by_word!(self.ring, Poly::div_rem_univariate_w(self, d, k))
    }

    fn div_rem_univariate_w<W: Word>(
        &self,
        d: &Poly,
        k: usize,
    ) -> Result<(Poly, Poly), AlgebraError> {
        let ring = &self.ring;
        let (st, dt) = (self.t::<W>(), d.t::<W>());
        if dt.iter().any(|(m, _)| ring.with_exp(*m, k, 0) != W::ZERO) {
            return Err(AlgebraError::NotUnivariate);
        }
        let dl = ring.exp(dt[0].0, k);
        let lcd = d.coeff_q(0);
        let dterms: Vec<(u32, Rational)> = (0..dt.len())
            .map(|i| (ring.exp(dt[i].0, k), d.coeff_q(i)))
            .collect();
        let mut rem: BTreeMap<W, Rational> =
            (0..st.len()).map(|i| (st[i].0, self.coeff_q(i))).collect();
        let mut quot = Vec::new();
        // Process terms from the top in graded order: subtracting qm·d only
        // creates smaller monomials, so a single downward sweep suffices.
        let mut upper: Option<W> = None;
        loop {
            let next = match upper {
                None => rem.iter().rev().find(|(m, _)| ring.exp(**m, k) >= dl),
                Some(u) => rem.range(..u).rev().find(|(m, _)| ring.exp(**m, k) >= dl),
            }
            .map(|(m, c)| (*m, c.clone()));
            let Some((m, c)) = next else { break };
            super::budget::work(dterms.len());
            super::budget::terms(rem.len().max(quot.len()));
            let e = ring.exp(m, k);
            let qm = ring.with_exp(m, k, e - dl);
            let qc = c / &lcd;
            for (de, dc) in &dterms {
                let t = ring.with_exp(qm, k, ring.exp(qm, k) + de);
                let entry = rem.entry(t).or_default();
                *entry -= Rational::from(&qc * dc);
                if *entry == 0 {
                    rem.remove(&t);
                }
            }
            quot.push((qm, qc));
            upper = Some(m);
        }
        Ok((
            Poly::from_rational_terms(ring, quot),
            Poly::from_rational_terms(ring, rem.into_iter().collect()),
        ))
    }

    /// The coefficient of `x_k^e` (a polynomial free of `x_k`).
    pub(crate) fn coefficient_of(&self, k: usize, e: u32) -> Poly {
        self.coefficient_of_monomial(&[(k, e)])
    }

    /// The coefficient of the monomial `Π x_k^e` over the given `(k, e)`:
    /// the terms with exactly those exponents in those variables, the
    /// variables removed (a polynomial free of them).
    pub(crate) fn coefficient_of_monomial(&self, exponents: &[(usize, u32)]) -> Poly {
        by_word!(self.ring, Poly::coefficient_of_monomial_w(self, exponents))
    }

    fn coefficient_of_monomial_w<W: Word>(&self, exponents: &[(usize, u32)]) -> Poly {
        let ring = &self.ring;
        // Removing the same monomial from every term keeps their order.
        let terms: Vec<(W, Integer)> = self
            .t::<W>()
            .iter()
            .filter(|(m, _)| exponents.iter().all(|&(k, e)| ring.exp(*m, k) == e))
            .map(|(m, c)| {
                let m = exponents
                    .iter()
                    .fold(*m, |m, &(k, _)| ring.with_exp(m, k, 0));
                (m, c.clone())
            })
            .collect();
        Poly::from_int_terms(ring, terms, self.den.clone())
    }

    /// Coefficients of `self` as a polynomial in variable `k`:
    /// `(exponent, coefficient free of x_k)`, decreasing exponents.
    pub fn coefficients_in(&self, k: usize) -> Vec<(u32, Poly)> {
        by_word!(self.ring, Poly::coefficients_in_w(self, k))
    }

    fn coefficients_in_w<W: Word>(&self, k: usize) -> Vec<(u32, Poly)> {
        let ring = &self.ring;
        let mut groups: BTreeMap<u32, Vec<(W, Integer)>> = BTreeMap::new();
        for (m, c) in self.t::<W>() {
            groups
                .entry(ring.exp(*m, k))
                .or_default()
                .push((ring.with_exp(*m, k, 0), c.clone()));
        }
        groups
            .into_iter()
            .rev()
            .map(|(e, t)| (e, Poly::from_int_terms(ring, t, self.den.clone())))
            .collect()
    }

    /// `self` with `x_k` replaced by `q`.
    pub fn substitute(&self, k: usize, q: &Poly) -> Result<Poly, AlgebraError> {
        self.check_ring(q)?;
        if k >= self.ring.nvars() {
            return Err(AlgebraError::Arity {
                expected: self.ring.nvars(),
                got: k + 1,
            });
        }
        let coeffs = self.coefficients_in(k);
        let Some((top, _)) = coeffs.first() else {
            return Ok(self.clone());
        };
        // Horner in q, descending exponents.
        let mut r = Poly::zero(&self.ring);
        let mut it = coeffs.iter().peekable();
        for e in (0..=*top).rev() {
            r = r.mul_u(q)?;
            if let Some((ce, c)) = it.peek() {
                if *ce == e {
                    r = r.add_u(c, false);
                    it.next();
                }
            }
        }
        Ok(r)
    }

    /// Partial derivative with respect to variable `k`.
    pub fn derivative(&self, k: usize) -> Poly {
        let ring = &self.ring;
        if k >= ring.nvars() {
            return Poly::zero(ring);
        }
        // Dividing every term by x_k preserves the (multiplicative) order.
        let terms = each_terms!(&self.terms, t => Word::wrap(
            t.iter()
                .filter_map(|(m, c)| {
                    let e = ring.exp(*m, k);
                    (e > 0).then(|| (ring.with_exp(*m, k, e - 1), Integer::from(c * e)))
                })
                .collect(),
        ));
        let mut p = Poly {
            ring: ring.clone(),
            terms,
            den: self.den.clone(),
        };
        p.normalize_den();
        p
    }

    // ---- evaluation -----------------------------------------------------

    /// Exact value at `point` (one rational per ring variable).
    pub fn eval_rational(&self, point: &[Rational]) -> Result<Rational, AlgebraError> {
        let ring = &self.ring;
        if point.len() != ring.nvars() {
            return Err(AlgebraError::Arity {
                expected: ring.nvars(),
                got: point.len(),
            });
        }
        // Powers cached per variable: terms share them heavily.
        let mut pows: Vec<Vec<Rational>> = point
            .iter()
            .map(|x| vec![Rational::from(1), x.clone()])
            .collect();
        let mut sum = Rational::new();
        each_terms!(&self.terms, terms => for (m, c) in terms {
            let mut t = Rational::from(c);
            for (k, pk) in pows.iter_mut().enumerate() {
                let e = ring.exp(*m, k) as usize;
                if e == 0 {
                    continue;
                }
                while pk.len() <= e {
                    let next = Rational::from(&pk[pk.len() - 1] * &point[k]);
                    pk.push(next);
                }
                t *= &pk[e];
            }
            sum += t;
        });
        Ok(sum / &self.den)
    }

    /// Floating-point value at `point`.
    pub fn eval_f64(&self, point: &[f64]) -> Result<f64, AlgebraError> {
        let ring = &self.ring;
        if point.len() != ring.nvars() {
            return Err(AlgebraError::Arity {
                expected: ring.nvars(),
                got: point.len(),
            });
        }
        let mut sum = 0.0;
        each_terms!(&self.terms, terms => for (m, c) in terms {
            let mut t = c.to_f64();
            for (k, x) in point.iter().enumerate() {
                let e = ring.exp(*m, k);
                if e > 0 {
                    t *= x.powi(e as i32);
                }
            }
            sum += t;
        });
        Ok(sum / self.den.to_f64())
    }

    /// Leading monomial content: the largest monomial dividing every term.
    pub(crate) fn monomial_content<W: Word>(&self) -> W {
        let mut it = self.t::<W>().iter();
        let Some((first, _)) = it.next() else {
            return W::ZERO;
        };
        let lex = W::lex_mask();
        let mut acc = *first & lex;
        for (m, _) in it {
            acc = self.ring.lex_min(acc, *m & lex);
            if acc == W::ZERO {
                break;
            }
        }
        self.ring.with_total_degree(acc)
    }

    /// The exponents of [`Poly::monomial_content`].
    pub(crate) fn monomial_content_exps(&self) -> Vec<u32> {
        by_word!(self.ring, Poly::monomial_content_exps_w(self))
    }

    fn monomial_content_exps_w<W: Word>(&self) -> Vec<u32> {
        self.ring.exps(self.monomial_content::<W>())
    }
}

impl std::ops::Neg for &Poly {
    type Output = Poly;
    fn neg(self) -> Poly {
        Poly {
            ring: self.ring.clone(),
            terms: each_terms!(&self.terms, t => Word::wrap(
                t.iter().map(|(m, c)| (*m, Integer::from(-c))).collect(),
            )),
            den: self.den.clone(),
        }
    }
}

/// True for the constant monomial.
#[inline]
pub(crate) fn is_unit<W: Word>(m: W) -> bool {
    m == W::ZERO
}

/// Term lists compared monomial by monomial, then coefficient.
fn cmp_terms<W: Word>(a: &[(W, Integer)], b: &[(W, Integer)]) -> Ordering {
    for ((ma, ca), (mb, cb)) in a.iter().zip(b) {
        let o = ma.cmp(mb).then(ca.cmp(cb));
        if o != Ordering::Equal {
            return o;
        }
    }
    Ordering::Equal
}

/// Coefficient arithmetic for [`heap_quotient`]: over Z (exact division of
/// integers) or modulo a prime.
pub(crate) trait DivisionCoefficients {
    type C: Clone;
    fn zero(&self) -> Self::C;
    fn is_zero(&self, c: &Self::C) -> bool;
    /// `acc -= x·y`.
    fn sub_mul(&self, acc: &mut Self::C, x: &Self::C, y: &Self::C);
    /// `c / lc` when it is exact.
    fn div_lead(&self, c: Self::C, lc: &Self::C) -> Option<Self::C>;
}

/// Integer coefficients: a quotient coefficient must be an exact integer.
pub(crate) struct IntegerCoefficients;

impl DivisionCoefficients for IntegerCoefficients {
    type C = Integer;
    fn zero(&self) -> Integer {
        Integer::new()
    }
    fn is_zero(&self, c: &Integer) -> bool {
        *c == 0
    }
    fn sub_mul(&self, acc: &mut Integer, x: &Integer, y: &Integer) {
        *acc -= x * y;
    }
    fn div_lead(&self, c: Integer, lc: &Integer) -> Option<Integer> {
        c.is_divisible(lc).then(|| c.div_exact(lc))
    }
}

/// A heap entry ordered by its monomial alone. The heap merges of
/// [`Poly::mul_u`] and [`heap_quotient`] add up all entries of one monomial
/// before they go on, so the order among equal monomials is immaterial, and
/// comparing one packed word instead of a tuple is most of the time the heap
/// spends.
#[derive(Clone, Copy)]
struct ByMonomial<W, T>(W, T);

impl<W: Word, T> PartialEq for ByMonomial<W, T> {
    fn eq(&self, other: &Self) -> bool {
        self.0 == other.0
    }
}

impl<W: Word, T> Eq for ByMonomial<W, T> {}

impl<W: Word, T> PartialOrd for ByMonomial<W, T> {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl<W: Word, T> Ord for ByMonomial<W, T> {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.cmp(&other.0)
    }
}

/// The exact quotient `a / b` of two term lists sorted by decreasing
/// monomial (any monomial order the packed comparison realizes: graded lex
/// for `Poly`, lex for the modular gcd's keys), or `None` when `b` does not
/// divide `a`. `b` must be nonempty.
///
/// Johnson's heap division (Monagan–Pearce, "Sparse polynomial division
/// using a heap", 2011): the terms of `q·b` still to be subtracted come out
/// of a heap with one cursor per term of `b` in decreasing order, so the
/// remainder is never stored — the dividend is read once, in order, and no
/// map or temporary polynomial is built. A cursor whose next quotient term
/// does not exist yet waits and is pushed when that term is produced. The
/// first leading term not divisible by `lm(b)` (or coefficient not divisible
/// by `lc(b)`) proves that `b` does not divide `a`, since division by a
/// divisor leaves a remainder of zero whatever the order of the steps.
pub(crate) fn heap_quotient<W: Word, D: DivisionCoefficients>(
    ring: &Ring,
    a: &[(W, D::C)],
    b: &[(W, D::C)],
    coefficients: &D,
) -> Option<Vec<(W, D::C)>> {
    let (lm, lc) = b.first()?;
    let mut quot: Vec<(W, D::C)> = Vec::new();
    let mut heap: BinaryHeap<ByMonomial<W, usize>> = BinaryHeap::with_capacity(b.len());
    // next[i]: the index of the quotient term that b's term i meets next.
    let mut next = vec![0usize; b.len()];
    let mut waiting: Vec<usize> = (1..b.len()).collect();
    let mut ai = 0;
    loop {
        let from_a = a.get(ai).map(|t| t.0);
        let m = match (from_a, heap.peek().map(|t| t.0)) {
            (None, None) => break,
            (Some(x), None) | (None, Some(x)) => x,
            (Some(x), Some(y)) => x.max(y),
        };
        let mut c = if from_a == Some(m) {
            ai += 1;
            a[ai - 1].1.clone()
        } else {
            coefficients.zero()
        };
        while let Some(mut top) = heap.peek_mut() {
            let ByMonomial(hm, i) = *top;
            if hm != m {
                break;
            }
            let j = next[i];
            coefficients.sub_mul(&mut c, &b[i].1, &quot[j].1);
            next[i] = j + 1;
            // The cursor's next product replaces it at the top (one sift
            // instead of a pop and a push).
            match quot.get(j + 1) {
                Some(t) => *top = ByMonomial(ring.mono_mul(b[i].0, t.0)?, i),
                None => {
                    std::collections::binary_heap::PeekMut::pop(top);
                    waiting.push(i);
                }
            }
        }
        if coefficients.is_zero(&c) {
            continue;
        }
        let qm = ring.mono_div(m, *lm)?;
        let qc = coefficients.div_lead(c, lc)?;
        super::budget::work(b.len());
        super::budget::terms(quot.len());
        quot.push((qm, qc));
        for i in waiting.drain(..) {
            heap.push(ByMonomial(ring.mono_mul(b[i].0, qm)?, i));
        }
    }
    Some(quot)
}
