//! Polynomial gcd (front end), the slow reference gcd used by tests, and the
//! coprime squarefree basis used for validity conditions.

use super::modgcd::{modular_gcd, CoreGcd};
use super::poly::Poly;
use super::ring::{by_word, Word};
use super::AlgebraError;
use rug::Integer;

impl Poly {
    /// The gcd over Q, normalized: integer primitive with positive leading
    /// coefficient (zero only when both inputs are zero).
    ///
    /// ```
    /// use polesynth::algebra::{Poly, Ring};
    /// let r = Ring::new(&["x", "y"]).unwrap();
    /// let p = |s: &str| polesynth::algebra::RationalFunction::parse(&r, s).unwrap().to_poly().unwrap();
    /// let g = p("(x + y)*(x - 2*y)").gcd(&p("3*(x + y)^2*y")).unwrap();
    /// assert_eq!(g, p("x + y"));
    /// ```
    pub fn gcd(&self, other: &Poly) -> Result<Poly, AlgebraError> {
        self.check_ring(other)?;
        Ok(gcd_u(self, other))
    }

    /// `self / gcd(self, other)` and `other / gcd(self, other)` with the gcd.
    pub fn gcd_cofactors(&self, other: &Poly) -> Result<(Poly, Poly, Poly), AlgebraError> {
        self.check_ring(other)?;
        if self.is_zero() && other.is_zero() {
            let zero = Poly::zero(&self.ring);
            return Ok((zero.clone(), zero.clone(), zero));
        }
        let (g, a, b) = gcd_cofactors_u(self, other);
        Ok((a, b, g))
    }
}

/// `(g, a / g, b / g)` with `g = gcd(a, b)`, same ring assumed, not both
/// zero. The cofactors come without a division where the gcd's computation
/// already has them: a gcd of 1 leaves the inputs, and when one input
/// divides the other (the usual case of a derivation, modular_gcd's
/// division case) its quotient is the cofactor. Cancelling a fraction
/// divided its numerator twice before, once to find the gcd and once more
/// by it.
pub(crate) fn gcd_cofactors_u(a: &Poly, b: &Poly) -> (Poly, Poly, Poly) {
    let (g, cofactors) = by_word!(a.ring, gcd_with(a, b, modular_gcd));
    if g.is_one() {
        return (g, a.clone(), b.clone());
    }
    let (ca, cb) = cofactors.unwrap_or_else(|| {
        (
            a.div_exact_u(&g).expect("the gcd divides"),
            b.div_exact_u(&g).expect("the gcd divides"),
        )
    });
    (g, ca, cb)
}

/// gcd, same ring assumed.
pub(crate) fn gcd_u(a: &Poly, b: &Poly) -> Poly {
    by_word!(a.ring, gcd_with(a, b, modular_gcd)).0
}

/// The gcd with Brown's method behind the same front end and no easy
/// division case: the gcd as it was before the cost model, kept as the
/// oracle the current one is tested against.
#[cfg(test)]
pub(crate) fn gcd_brown_oracle(a: &Poly, b: &Poly) -> Poly {
    by_word!(
        a.ring,
        gcd_with(a, b, |a, b| (super::modgcd::brown_gcd_oracle(a, b), None))
    )
    .0
}

/// Zippel's method behind the same front end (see
/// [`super::modgcd::sparse_gcd_oracle`]), over primes below 2^31 and, in
/// the second, below 2^10; Brown's method where it gave up, which the
/// tests count.
#[cfg(test)]
pub(crate) fn gcd_sparse(a: &Poly, b: &Poly, small_primes: bool) -> Option<Poly> {
    fn core_big(a: &Poly, b: &Poly) -> CoreGcd {
        sparse_or_flag(super::modgcd::sparse_gcd_oracle(a, b, 1 << 31), a)
    }
    fn core_small(a: &Poly, b: &Poly) -> CoreGcd {
        sparse_or_flag(super::modgcd::sparse_gcd_oracle(a, b, 1 << 10), a)
    }
    // A gave-up is returned as the zero polynomial, which no gcd is.
    fn sparse_or_flag(g: Option<Poly>, a: &Poly) -> CoreGcd {
        (g.unwrap_or_else(|| Poly::zero(&a.ring)), None)
    }
    let core = if small_primes { core_small } else { core_big };
    let g = by_word!(a.ring, gcd_with(a, b, core)).0;
    (!g.is_zero() || (a.is_zero() && b.is_zero())).then_some(g)
}

/// The front end: zero, constant, equal and monomial cases, integer and
/// monomial contents; `core` takes the rest (primitive, non-constant,
/// without monomial content). With the gcd come both cofactors when the
/// core found one input to divide the other (see [`gcd_cofactors_u`]).
fn gcd_with<W: Word>(
    a: &Poly,
    b: &Poly,
    core: fn(&Poly, &Poly) -> CoreGcd,
) -> (Poly, Option<(Poly, Poly)>) {
    if a.is_zero() {
        return (b.primitive_part(), None);
    }
    if b.is_zero() {
        return (a.primitive_part(), None);
    }
    if a.is_constant() || b.is_constant() {
        return (Poly::one(&a.ring), None);
    }
    let (pa, pb) = (a.primitive_part(), b.primitive_part());
    if pa == pb {
        // Each input is its content times the gcd.
        let content = |p: &Poly| Poly::constant(&p.ring, p.content());
        let cofactors = (content(a), content(b));
        return (pa, Some(cofactors));
    }
    let ring = &pa.ring;
    let (ma, mb): (W, W) = (pa.monomial_content(), pb.monomial_content());
    let m = ring.mono_min(ma, mb);
    let monomial = |m: W| Poly::from_int_terms(ring, vec![(m, Integer::from(1))], Integer::from(1));
    let mono = monomial(m);
    if pa.nterms() == 1 || pb.nterms() == 1 {
        return (mono, None);
    }
    let strip = |p: &Poly, mp: W| {
        if mp == W::ZERO {
            p.clone()
        } else {
            p.div_integral(&monomial(mp))
                .expect("monomial content divides")
        }
    };
    let (sa, sb) = (strip(&pa, ma), strip(&pb, mb));
    let (g, quotient) = if sa.is_constant() || sb.is_constant() {
        (Poly::one(ring), None)
    } else {
        core(&sa, &sb)
    };
    // An input is `content · x^(its monomial content) · stripped`, and the
    // gcd `x^m · g`; the stripped divisor is `g` itself (primitive, with a
    // positive leading coefficient), so its cofactor is the rest.
    let cofactors = quotient.map(|(divided, q)| {
        let cofactor = |p: &Poly, mp: W, q: Poly| {
            let shift = ring.mono_div(mp, m).expect("m is the smaller content");
            let q = if shift == W::ZERO {
                q
            } else {
                q.mul_u(&monomial(shift)).expect("divides the input")
            };
            q.scale(&p.content())
        };
        let one = Poly::one(ring);
        if divided == 0 {
            (cofactor(a, ma, q), cofactor(b, mb, one))
        } else {
            (cofactor(a, ma, one), cofactor(b, mb, q))
        }
    });
    let g = if m == W::ZERO {
        g
    } else {
        g.mul_u(&mono).expect("divides the inputs")
    };
    (g, cofactors)
}

/// Reference gcd by the primitive polynomial remainder sequence, recursive in
/// the variables. Slow and simple: it exists to check the modular gcd.
#[cfg(test)]
pub(crate) fn gcd_reference(a: &Poly, b: &Poly) -> Poly {
    if a.is_zero() {
        return b.primitive_part();
    }
    if b.is_zero() {
        return a.primitive_part();
    }
    if a.is_constant() || b.is_constant() {
        return Poly::one(&a.ring);
    }
    let mut vars = a.variables();
    vars.extend(b.variables());
    vars.sort_unstable();
    let k = vars[0];
    let content = |p: &Poly| {
        p.coefficients_in(k)
            .iter()
            .fold(Poly::zero(&p.ring), |g, (_, c)| gcd_reference(&g, c))
    };
    let (ca, cb) = (content(a), content(b));
    let c = gcd_reference(&ca, &cb);
    let mut x = a.div_exact_u(&ca).expect("content divides");
    let mut y = b.div_exact_u(&cb).expect("content divides");
    let deg = |p: &Poly| p.degree(k).unwrap_or(0);
    if deg(&x) < deg(&y) {
        std::mem::swap(&mut x, &mut y);
    }
    let g = loop {
        if deg(&y) == 0 {
            // y is free of x_k and primitive in x_k: a unit of the recursion.
            break Poly::one(&a.ring);
        }
        let r = pseudo_remainder(&x, &y, k);
        if r.is_zero() {
            break y;
        }
        let cr = content(&r);
        x = y;
        y = r.div_exact_u(&cr).expect("content divides");
    };
    g.mul_u(&c).expect("divides the inputs").primitive_part()
}

/// Pseudo-remainder of `a` by `b` in variable `k`.
#[cfg(test)]
fn pseudo_remainder(a: &Poly, b: &Poly, k: usize) -> Poly {
    let db = b.degree(k).unwrap_or(0);
    let lb = b.coefficients_in(k).remove(0).1;
    let mut r = a.clone();
    while !r.is_zero() && r.degree(k).unwrap_or(0) >= db {
        let dr = r.degree(k).unwrap_or(0);
        let lr = r.coefficients_in(k).remove(0).1;
        let shift = Poly::var_at(&r.ring, k)
            .pow(dr - db)
            .expect("within the inputs' degrees");
        let t = lr
            .mul_u(&shift)
            .and_then(|t| t.mul_u(b))
            .expect("degree bounded");
        r = lb.mul_u(&r).expect("degree bounded").add_u(&t, true);
    }
    r
}

/// The content of `p` with respect to variable `k`: the gcd of its
/// coefficients as a polynomial in `x_k`, primitive (1 as soon as two
/// coefficients are coprime).
pub(crate) fn content_in(p: &Poly, k: usize) -> Poly {
    let mut g = Poly::zero(p.ring());
    for (_, c) in p.coefficients_in(k) {
        g = gcd_u(&g, &c);
        if g.is_one() {
            break;
        }
    }
    g
}

/// The squarefree part `p / gcd(p, ∂p/∂x_1, …, ∂p/∂x_n)`, primitive.
pub(crate) fn squarefree_part(p: &Poly) -> Poly {
    let mut g = p.primitive_part();
    for k in p.variables() {
        if g.is_constant() {
            break;
        }
        g = gcd_u(&g, &p.derivative(k));
    }
    p.primitive_part()
        .div_exact_u(&g)
        .expect("the gcd divides")
        .primitive_part()
}

/// A list of pairwise coprime, squarefree, primitive, non-constant
/// polynomials whose product vanishes exactly where the product of the
/// inputs vanishes (gcd-free basis by refinement). Sorted deterministically.
///
/// This is what validity conditions are made of: every factor must be
/// nonzero for a formula with these denominators/pivots to hold.
///
/// ```
/// use polesynth::algebra::{coprime_squarefree_basis, RationalFunction, Ring};
/// let r = Ring::new(&["a", "h"]).unwrap();
/// let p = |s: &str| RationalFunction::parse(&r, s).unwrap().to_poly().unwrap();
/// let basis = coprime_squarefree_basis(&[p("a^2*h^3"), p("(a + 1)*h"), p("7")]).unwrap();
/// let shown: Vec<String> = basis.iter().map(|f| f.to_string()).collect();
/// assert_eq!(shown, ["h", "a", "a + 1"]);
/// ```
pub fn coprime_squarefree_basis(polys: &[Poly]) -> Result<Vec<Poly>, AlgebraError> {
    let mut basis: Vec<Poly> = Vec::new();
    for (i, p) in polys.iter().enumerate() {
        if i > 0 {
            polys[0].check_ring(p)?;
        }
        if p.is_constant() {
            if p.is_zero() {
                return Err(AlgebraError::DivisionByZero);
            }
            continue;
        }
        add_to_basis(&mut basis, p);
    }
    Ok(basis)
}

/// Refines the sorted coprime squarefree `basis` with the factors of `p`
/// (same ring assumed); keeps it sorted.
pub(crate) fn add_to_basis(basis: &mut Vec<Poly>, p: &Poly) {
    if p.is_constant() {
        return;
    }
    for piece in pieces(p) {
        if !piece.is_constant() {
            refine(basis, squarefree_part(&piece));
        }
    }
    basis.sort_by(|a, b| a.canonical_cmp(b));
}

/// Cheap partial factors of `p` whose refinement splits it further than its
/// squarefree part: the variables of its monomial content, its contents with
/// respect to each variable (the factors free of that variable), and the
/// repeated parts `gcd(p, ∂p/∂x_k)` (which separate multiplicities).
fn pieces(p: &Poly) -> Vec<Poly> {
    let ring = p.ring();
    let mut out = vec![p.clone()];
    let mc = p.monomial_content_exps();
    for (k, &e) in mc.iter().enumerate() {
        if e > 0 {
            out.push(Poly::var_at(ring, k));
        }
    }
    for k in p.variables() {
        out.push(content_in(p, k));
        out.push(gcd_u(p, &p.derivative(k)));
    }
    out
}

/// Adds the squarefree `q` to the coprime squarefree `basis`.
fn refine(basis: &mut Vec<Poly>, mut q: Poly) {
    let mut i = 0;
    while i < basis.len() && !q.is_constant() {
        let g = gcd_u(&basis[i], &q);
        if g.is_constant() {
            i += 1;
            continue;
        }
        // f = g·(f/g) and q = g·(q/g): both cofactors are coprime to g since
        // f and q are squarefree, and to each other since gcd(f, q) = g.
        let rest = basis[i].div_exact_u(&g).expect("gcd divides");
        q = q.div_exact_u(&g).expect("gcd divides").primitive_part();
        basis[i] = g;
        if !rest.is_constant() {
            basis.push(rest.primitive_part());
        }
        i += 1;
    }
    if !q.is_constant() {
        basis.push(q.primitive_part());
    }
}
