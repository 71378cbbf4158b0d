//! Rational functions over Q in canonical form.

use super::expr::Expr;
use super::gcd::{coprime_squarefree_basis, gcd_cofactors_u, gcd_u};
use super::poly::Poly;
use super::ring::Ring;
use super::AlgebraError;
use rug::Rational;
use std::sync::Arc;

/// A rational function `c · num / den` in canonical form:
///
/// * `num` and `den` are integer, primitive polynomials with positive
///   leading coefficient (graded lexicographic order of the ring);
/// * `gcd(num, den) = 1`;
/// * the rational constant `c` carries all content; zero is `0 · 1 / 1`.
///
/// Equal functions therefore have identical representations, so equality
/// is structural and printing is deterministic.
///
/// ```
/// use polesynth::algebra::{RationalFunction, Ring};
/// let r = Ring::new(&["a", "h"]).unwrap();
/// let f = RationalFunction::parse(&r, "1/(a - h) - 1/(a + h)").unwrap();
/// let g = RationalFunction::parse(&r, "2*h/(a^2 - h^2)").unwrap();
/// assert_eq!(f, g);
/// assert_eq!(f.to_string(), "2*h/(a^2 - h^2)");
/// assert!(f.check_canonical().is_ok());
/// ```
#[derive(Clone, PartialEq, Eq)]
pub struct RationalFunction {
    c: Rational,
    num: Poly,
    den: Poly,
}

impl std::fmt::Debug for RationalFunction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RationalFunction({self})")
    }
}

impl RationalFunction {
    /// Builds from parts that are already canonical except possibly for the
    /// content of `num`/`den` and the sign (they must be coprime).
    fn from_coprime(c: Rational, num: Poly, den: Poly) -> RationalFunction {
        if c == 0 || num.is_zero() {
            return RationalFunction::zero(num.ring());
        }
        let c = c * num.content() / den.content();
        let r = RationalFunction {
            c,
            num: num.primitive_part(),
            den: den.primitive_part(),
        };
        debug_assert!(r.check_shape().is_ok(), "{:?}", r.check_shape());
        r
    }

    /// The zero function.
    pub fn zero(ring: &Arc<Ring>) -> RationalFunction {
        RationalFunction {
            c: Rational::new(),
            num: Poly::one(ring),
            den: Poly::one(ring),
        }
    }

    /// The constant 1.
    pub fn one(ring: &Arc<Ring>) -> RationalFunction {
        RationalFunction::constant(ring, Rational::from(1))
    }

    /// A rational constant.
    pub fn constant(ring: &Arc<Ring>, c: impl Into<Rational>) -> RationalFunction {
        RationalFunction {
            c: c.into(),
            num: Poly::one(ring),
            den: Poly::one(ring),
        }
    }

    /// A variable of the ring.
    pub fn var(ring: &Arc<Ring>, name: &str) -> Result<RationalFunction, AlgebraError> {
        Ok(RationalFunction::from_poly(&Poly::var(ring, name)?))
    }

    /// A polynomial as a rational function.
    pub fn from_poly(p: &Poly) -> RationalFunction {
        RationalFunction::from_coprime(Rational::from(1), p.clone(), Poly::one(p.ring()))
    }

    /// `num / den`, cancelled.
    pub fn new(num: &Poly, den: &Poly) -> Result<RationalFunction, AlgebraError> {
        num.check_ring(den)?;
        if den.is_zero() {
            return Err(AlgebraError::DivisionByZero);
        }
        let (_, num, den) = gcd_cofactors_u(num, den);
        Ok(RationalFunction::from_coprime(Rational::from(1), num, den))
    }

    /// `num / den` for coprime `num` and `den` (`den` nonzero), without the
    /// gcd [`RationalFunction::new`] takes; the caller guarantees
    /// coprimality (checked in debug builds).
    pub fn from_coprime_parts(num: &Poly, den: &Poly) -> Result<RationalFunction, AlgebraError> {
        num.check_ring(den)?;
        if den.is_zero() {
            return Err(AlgebraError::DivisionByZero);
        }
        debug_assert!(num.is_zero() || gcd_u(num, den).is_one());
        Ok(RationalFunction::from_coprime(
            Rational::from(1),
            num.clone(),
            den.clone(),
        ))
    }

    /// Parses the expression syntax (docs/contract.md) in `ring`.
    pub fn parse(ring: &Arc<Ring>, src: &str) -> Result<RationalFunction, AlgebraError> {
        RationalFunction::from_expr(ring, &Expr::parse(src)?)
    }

    /// Converts an expression tree; symbols must be variables of `ring`.
    pub fn from_expr(ring: &Arc<Ring>, e: &Expr) -> Result<RationalFunction, AlgebraError> {
        // Iterative post-order walk: sums of many terms nest deeply.
        enum Step<'a> {
            Visit(&'a Expr),
            Apply(&'a Expr),
            /// The last `signs.len()` values, negated where `true`, summed.
            Sum(Vec<bool>),
        }
        let mut stack = vec![Step::Visit(e)];
        let mut vals: Vec<RationalFunction> = Vec::new();
        while let Some(step) = stack.pop() {
            match step {
                Step::Visit(e) => match e {
                    Expr::Num(q) => vals.push(RationalFunction::constant(ring, q.clone())),
                    Expr::Sym(s) => vals.push(RationalFunction::var(ring, s)?),
                    Expr::Neg(a) | Expr::Pow(a, _) => {
                        stack.push(Step::Apply(e));
                        stack.push(Step::Visit(a));
                    }
                    Expr::Add(..) | Expr::Sub(..) => {
                        // A chain of sums is summed as a balanced tree: term
                        // by term, a sum of N monomials (a large input's
                        // printed form) costs N²/2 term copies — the 7-variable
                        // gcd benchmark's inputs took minutes to read. The
                        // summands are still visited left to right, so the
                        // first error is the same.
                        let mut leaves = Vec::new();
                        let mut chain = vec![(e, false)];
                        while let Some((x, neg)) = chain.pop() {
                            match x {
                                Expr::Add(a, b) => chain.extend([(&**b, neg), (&**a, neg)]),
                                Expr::Sub(a, b) => chain.extend([(&**b, !neg), (&**a, neg)]),
                                _ => leaves.push((x, neg)),
                            }
                        }
                        stack.push(Step::Sum(leaves.iter().map(|(_, neg)| *neg).collect()));
                        stack.extend(leaves.iter().rev().map(|(x, _)| Step::Visit(x)));
                    }
                    Expr::Mul(a, b) | Expr::Div(a, b) => {
                        stack.push(Step::Apply(e));
                        stack.push(Step::Visit(b));
                        stack.push(Step::Visit(a));
                    }
                },
                Step::Sum(signs) => {
                    // As in `pop`: cannot happen, an error rather than a wrong answer.
                    if vals.len() < signs.len() {
                        return Err(AlgebraError::NotExact);
                    }
                    let mut level: Vec<RationalFunction> = vals
                        .drain(vals.len() - signs.len()..)
                        .zip(&signs)
                        .map(|(v, &neg)| if neg { -&v } else { v })
                        .collect();
                    while level.len() > 1 {
                        let mut next = Vec::with_capacity(level.len().div_ceil(2));
                        let mut it = level.into_iter();
                        while let Some(a) = it.next() {
                            next.push(match it.next() {
                                Some(b) => a.add_u(&b),
                                None => a,
                            });
                        }
                        level = next;
                    }
                    vals.push(level.pop().ok_or(AlgebraError::NotExact)?);
                }
                Step::Apply(e) => {
                    let v = match e {
                        Expr::Neg(_) => -&pop(&mut vals)?,
                        Expr::Pow(_, k) => pop(&mut vals)?.pow(*k)?,
                        _ => {
                            let b = pop(&mut vals)?;
                            let a = pop(&mut vals)?;
                            match e {
                                Expr::Add(..) => a.add_u(&b),
                                Expr::Sub(..) => a.add_u(&-&b),
                                Expr::Mul(..) => a.mul_u(&b)?,
                                _ => a.div_u(&b)?,
                            }
                        }
                    };
                    vals.push(v);
                }
            }
        }
        pop(&mut vals)
    }

    // ---- queries ----------------------------------------------------------

    pub fn ring(&self) -> &Arc<Ring> {
        self.num.ring()
    }

    pub fn is_zero(&self) -> bool {
        self.c == 0
    }

    /// True for constants.
    pub fn is_constant(&self) -> bool {
        self.num.is_one() && self.den.is_one()
    }

    /// The rational content `c`.
    pub fn content(&self) -> &Rational {
        &self.c
    }

    /// The primitive numerator (without the content).
    pub fn numer(&self) -> &Poly {
        &self.num
    }

    /// The primitive denominator.
    pub fn denom(&self) -> &Poly {
        &self.den
    }

    /// `c · num` as a polynomial over Q.
    pub fn numer_with_content(&self) -> Poly {
        self.num.scale(&self.c)
    }

    /// The polynomial this function equals, if its denominator is 1.
    pub fn to_poly(&self) -> Option<Poly> {
        self.den.is_one().then(|| self.numer_with_content())
    }

    /// The denominator as pairwise coprime squarefree factors: the function
    /// is defined exactly where none of them vanishes.
    pub fn denominator_factors(&self) -> Vec<Poly> {
        coprime_squarefree_basis(std::slice::from_ref(&self.den))
            .expect("a canonical denominator is nonzero")
    }

    /// Checks every canonical-form invariant (tests and debug assertions).
    pub fn check_canonical(&self) -> Result<(), String> {
        self.check_shape()?;
        if !gcd_u(&self.num, &self.den).is_one() {
            return Err("numerator and denominator share a factor".into());
        }
        Ok(())
    }

    /// The invariants that are cheap to check (everything but coprimality).
    fn check_shape(&self) -> Result<(), String> {
        if !Ring::same(self.num.ring(), self.den.ring()) {
            return Err("numerator and denominator in different rings".into());
        }
        if self.c == 0 {
            return if self.num.is_one() && self.den.is_one() {
                Ok(())
            } else {
                Err("zero must be 0·1/1".into())
            };
        }
        for (what, p) in [("numerator", &self.num), ("denominator", &self.den)] {
            if p.is_zero() {
                return Err(format!("{what} is zero"));
            }
            if p.content() != 1 {
                return Err(format!(
                    "{what} is not primitive with positive leading coefficient"
                ));
            }
        }
        Ok(())
    }

    // ---- arithmetic ---------------------------------------------------------

    fn check_ring(&self, other: &RationalFunction) -> Result<(), AlgebraError> {
        self.num.check_ring(&other.num)
    }

    pub fn try_add(&self, other: &RationalFunction) -> Result<RationalFunction, AlgebraError> {
        self.check_ring(other)?;
        Ok(self.add_u(other))
    }

    pub fn try_sub(&self, other: &RationalFunction) -> Result<RationalFunction, AlgebraError> {
        self.check_ring(other)?;
        Ok(self.add_u(&-other))
    }

    pub fn try_mul(&self, other: &RationalFunction) -> Result<RationalFunction, AlgebraError> {
        self.check_ring(other)?;
        self.mul_u(other)
    }

    pub fn try_div(&self, other: &RationalFunction) -> Result<RationalFunction, AlgebraError> {
        self.check_ring(other)?;
        self.div_u(other)
    }

    /// Henrici's sum: only the gcd of the denominators, and of the new
    /// numerator with that gcd, is needed.
    pub(crate) fn add_u(&self, y: &RationalFunction) -> RationalFunction {
        let x = self;
        if x.is_zero() {
            return y.clone();
        }
        if y.is_zero() {
            return x.clone();
        }
        if x.den == y.den {
            let t = x.num.scale(&x.c).add_u(&y.num.scale(&y.c), false);
            if t.is_zero() || x.den.is_one() {
                return RationalFunction::from_coprime(Rational::from(1), t, x.den.clone());
            }
            let (_, t, den) = gcd_cofactors_u(&t, &x.den);
            return RationalFunction::from_coprime(Rational::from(1), t, den);
        }
        let (g, dx, dy) = gcd_cofactors_u(&x.den, &y.den);
        let mul = |a: &Poly, b: &Poly| a.mul_u(b).expect("exponents bounded by the inputs'");
        let t = mul(&x.num, &dy)
            .scale(&x.c)
            .add_u(&mul(&y.num, &dx).scale(&y.c), false);
        if t.is_zero() {
            return RationalFunction::zero(x.ring());
        }
        let den = mul(&dx, &dy);
        if g.is_one() {
            return RationalFunction::from_coprime(Rational::from(1), t, den);
        }
        let (_, t, g) = gcd_cofactors_u(&t, &g);
        RationalFunction::from_coprime(Rational::from(1), t, mul(&g, &den))
    }

    /// Product with cross-cancellation: gcd(num_x, den_y) and gcd(num_y, den_x).
    pub(crate) fn mul_u(&self, y: &RationalFunction) -> Result<RationalFunction, AlgebraError> {
        let x = self;
        if x.is_zero() || y.is_zero() {
            return Ok(RationalFunction::zero(x.ring()));
        }
        let cancel = |n: &Poly, d: &Poly| -> (Poly, Poly) {
            if n.is_one() || d.is_one() {
                return (n.clone(), d.clone());
            }
            let (_, n, d) = gcd_cofactors_u(n, d);
            (n, d)
        };
        let (n1, d2) = cancel(&x.num, &y.den);
        let (n2, d1) = cancel(&y.num, &x.den);
        Ok(RationalFunction::from_coprime(
            Rational::from(&x.c * &y.c),
            n1.mul_u(&n2)?,
            d1.mul_u(&d2)?,
        ))
    }

    pub(crate) fn div_u(&self, y: &RationalFunction) -> Result<RationalFunction, AlgebraError> {
        self.mul_u(&y.inv()?)
    }

    /// `1 / self`.
    pub fn inv(&self) -> Result<RationalFunction, AlgebraError> {
        if self.is_zero() {
            return Err(AlgebraError::DivisionByZero);
        }
        Ok(RationalFunction {
            c: Rational::from(self.c.recip_ref()),
            num: self.den.clone(),
            den: self.num.clone(),
        })
    }

    /// `self^k`; a negative `k` is a power of the inverse.
    pub fn pow(&self, k: i32) -> Result<RationalFunction, AlgebraError> {
        let base = if k < 0 { self.inv()? } else { self.clone() };
        if k == 0 {
            return Ok(RationalFunction::one(self.ring()));
        }
        if base.is_zero() {
            return Ok(base);
        }
        let e = k.unsigned_abs();
        Ok(RationalFunction {
            c: super::expr::rational_pow(&base.c, e as i32),
            num: base.num.pow(e)?,
            den: base.den.pow(e)?,
        })
    }

    // ---- evaluation -----------------------------------------------------------

    /// Exact value at `point`; an error if the denominator vanishes there.
    pub fn eval_rational(&self, point: &[Rational]) -> Result<Rational, AlgebraError> {
        let d = self.den.eval_rational(point)?;
        if d == 0 {
            return Err(AlgebraError::DivisionByZero);
        }
        Ok(self.num.eval_rational(point)? / d * &self.c)
    }

    /// Floating-point value at `point` (infinite or NaN where the
    /// denominator vanishes).
    pub fn eval_f64(&self, point: &[f64]) -> Result<f64, AlgebraError> {
        Ok(self.c.to_f64() * self.num.eval_f64(point)? / self.den.eval_f64(point)?)
    }
}

fn pop(vals: &mut Vec<RationalFunction>) -> Result<RationalFunction, AlgebraError> {
    // The walk pushes exactly one value per node; an empty stack cannot
    // happen, but a wrong answer is worse than an error.
    vals.pop().ok_or(AlgebraError::NotExact)
}

impl std::ops::Neg for &RationalFunction {
    type Output = RationalFunction;
    fn neg(self) -> RationalFunction {
        RationalFunction {
            c: Rational::from(-&self.c),
            num: self.num.clone(),
            den: self.den.clone(),
        }
    }
}
