//! Tests of the engine: unit tests for the error paths and fixed cases,
//! property tests (proptest) for the algebraic laws.
//!
//! The default case counts keep `cargo test` short; set `PROPTEST_CASES`
//! (e.g. `PROPTEST_CASES=20000`) for a long run — it then applies to every
//! property.

use super::expr::Expr;
use super::gcd::{gcd_brown_oracle, gcd_reference, gcd_sparse, gcd_u};
use super::poly::{heap_quotient, IntegerCoefficients};
use super::ring::by_word;
use super::*;
use proptest::prelude::*;
use rug::Rational;
use std::sync::Arc;

const VARS: [&str; 5] = ["a", "b", "c", "d", "e"];

fn ring() -> Arc<Ring> {
    Ring::new(&VARS).unwrap()
}

fn cfg(default_cases: u32) -> ProptestConfig {
    let mut c = ProptestConfig::default();
    if std::env::var("PROPTEST_CASES").is_err() {
        c.cases = default_cases;
    }
    c
}

fn p(r: &Arc<Ring>, s: &str) -> Poly {
    RationalFunction::parse(r, s).unwrap().to_poly().unwrap()
}

fn rf(r: &Arc<Ring>, s: &str) -> RationalFunction {
    RationalFunction::parse(r, s).unwrap()
}

/// The gcd of `x·g` and `y·g`, which is `g·gcd(x, y)` up to a unit, with
/// the reference run on the small cofactors only: its primitive remainder
/// sequence grows fast on the products (65 s in a debug build, minutes
/// under load, for the products of the pinned case
/// `reference_on_cofactors_pinned_case`, found by the random search).
fn gcd_of_multiples(x: &Poly, y: &Poly, g: &Poly) -> Poly {
    g.try_mul(&gcd_reference(x, y)).unwrap().primitive_part()
}

/// The input on which the reference took minutes when given the products:
/// the gcd of the products is `g`, by the front end, by Brown's method,
/// and by the reference on the cofactors.
#[test]
fn reference_on_cofactors_pinned_case() {
    let r = ring();
    let x = p(&r, "-8*a^2*b*c - 4*a^2 + 9*b");
    let y = p(&r, "9*a*b^2 - 5*a^2 + 5*a + 9*b");
    let g = p(&r, "7*a^2*b^2*c + 2*a^2*b*c^2 - 8*a^2*b^2 + 3*a");
    let (xg, yg) = (x.try_mul(&g).unwrap(), y.try_mul(&g).unwrap());
    assert_eq!(gcd_of_multiples(&x, &y, &g), g);
    assert_eq!(gcd_u(&xg, &yg), g);
    assert_eq!(gcd_brown_oracle(&xg, &yg), g);
    assert_eq!(gcd_u(&xg, &g), g);
}

/// Random sparse polynomial: up to `max_terms` terms, exponents ≤ 3,
/// small integer or half-integer coefficients.
pub(crate) fn poly_strategy(max_terms: usize) -> impl Strategy<Value = Poly> {
    prop::collection::vec(
        (prop::collection::vec(0u32..=3, 5), -9i64..=9, 1i64..=2),
        0..=max_terms,
    )
    .prop_map(|ts| {
        let r = ring();
        let terms: Vec<(Vec<u32>, Rational)> = ts
            .into_iter()
            .map(|(e, n, d)| (e, Rational::from((n, d))))
            .collect();
        Poly::from_terms(&r, &terms).unwrap()
    })
}

/// Polynomials in the first three variables with exponents ≤ 2: the
/// primitive-PRS reference gcd is exponential beyond that.
fn small_poly_strategy() -> impl Strategy<Value = Poly> {
    prop::collection::vec((prop::collection::vec(0u32..=2, 3), -9i64..=9), 0..=4).prop_map(|ts| {
        let r = ring();
        let terms: Vec<(Vec<u32>, Rational)> = ts
            .into_iter()
            .map(|(mut e, n)| {
                e.extend([0, 0]);
                (e, Rational::from(n))
            })
            .collect();
        Poly::from_terms(&r, &terms).unwrap()
    })
}

/// The 7-variable gcd benchmark's shape at small degree: a random dense
/// polynomial of total degree 1 or 2 in 7 variables, coefficients in −5..5
/// (a zero coefficient thins it out).
fn dense7_strategy() -> impl Strategy<Value = Poly> {
    let r = Ring::new(&["x1", "x2", "x3", "x4", "x5", "x6", "x7"]).unwrap();
    let mut monomials: Vec<Vec<u32>> = vec![vec![0; 7]];
    for i in 0..7 {
        let mut e = vec![0; 7];
        e[i] = 1;
        monomials.push(e.clone());
        for j in i..7 {
            let mut f = e.clone();
            f[j] += 1;
            monomials.push(f);
        }
    }
    (1u32..=2, prop::collection::vec(-5i64..=5, monomials.len()))
        .prop_map(move |(d, cs)| {
            let terms: Vec<(Vec<u32>, Rational)> = monomials
                .iter()
                .zip(cs)
                .filter(|(e, _)| e.iter().sum::<u32>() <= d)
                .map(|(e, c)| (e.clone(), Rational::from(c)))
                .collect();
            Poly::from_terms(&r, &terms).unwrap()
        })
        .prop_filter("non-constant", |p| !p.is_constant())
}

pub(crate) fn nonzero(max_terms: usize) -> impl Strategy<Value = Poly> {
    poly_strategy(max_terms).prop_filter("nonzero", |p| !p.is_zero())
}

fn point_strategy() -> impl Strategy<Value = Vec<Rational>> {
    prop::collection::vec((-7i64..=7, 1i64..=5), 5)
        .prop_map(|v| v.into_iter().map(|(n, d)| Rational::from((n, d))).collect())
}

pub(crate) fn expr_strategy() -> impl Strategy<Value = Expr> {
    let leaf = prop_oneof![
        (-5i64..=5, 1i64..=3).prop_map(|(n, d)| Expr::Num(Rational::from((n, d)))),
        prop::sample::select(VARS.to_vec()).prop_map(|s| Expr::Sym(s.to_string())),
    ];
    leaf.prop_recursive(5, 40, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Expr::Add(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Expr::Sub(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Expr::Mul(Box::new(a), Box::new(b))),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| Expr::Div(Box::new(a), Box::new(b))),
            inner.clone().prop_map(|a| Expr::Neg(Box::new(a))),
            (inner, -2i32..=3).prop_map(|(a, k)| Expr::Pow(Box::new(a), k)),
        ]
    })
}

// ---- unit tests --------------------------------------------------------------

#[test]
fn order_is_graded_lex_and_printing_follows_it() {
    let r = ring();
    let x = p(&r, "e + a*b + a^2 + 1 + b^3");
    assert_eq!(x.to_string(), "b^3 + a^2 + a*b + e + 1");
    assert_eq!(p(&r, "-a + 1/2").to_string(), "-a + 1/2");
}

#[test]
fn bad_input_is_an_error_value() {
    let r = ring();
    let other = Ring::new(&["a", "z"]).unwrap();
    let a = p(&r, "a");
    let z = Poly::var(&other, "a").unwrap();
    assert_eq!(a.try_add(&z), Err(AlgebraError::RingMismatch));
    assert_eq!(a.try_mul(&z), Err(AlgebraError::RingMismatch));
    assert_eq!(a.gcd(&z), Err(AlgebraError::RingMismatch));
    assert_eq!(
        a.try_div_exact(&Poly::zero(&r)),
        Err(AlgebraError::DivisionByZero)
    );
    assert_eq!(
        a.try_div_exact(&p(&r, "a + 1")),
        Err(AlgebraError::NotExact)
    );
    assert_eq!(
        p(&r, "a^2 + 1").try_div_exact(&p(&r, "a")),
        Err(AlgebraError::NotExact)
    );
    let ra = rf(&r, "a");
    assert_eq!(
        ra.try_div(&RationalFunction::zero(&r)),
        Err(AlgebraError::DivisionByZero)
    );
    assert_eq!(
        RationalFunction::parse(&r, "1/(a - a)"),
        Err(AlgebraError::DivisionByZero)
    );
    assert_eq!(
        RationalFunction::parse(&r, "q + 1"),
        Err(AlgebraError::UnknownSymbol("q".into()))
    );
    assert!(matches!(
        RationalFunction::parse(&r, "a +"),
        Err(AlgebraError::Parse(_))
    ));
    assert_eq!(
        RationalFunction::from_expr(&other, &Expr::parse("a").unwrap())
            .unwrap()
            .try_add(&ra),
        Err(AlgebraError::RingMismatch)
    );
    assert_eq!(a.pow(40_000), Err(AlgebraError::ExponentOverflow));
    assert!(Ring::new(&["1x"]).is_err());
    assert!(Ring::new(&vec!["v"; MAX_VARS + 1]).is_err());
    assert_eq!(
        a.eval_rational(&[Rational::from(1)]),
        Err(AlgebraError::Arity {
            expected: 5,
            got: 1
        })
    );
    assert_eq!(
        ra.eval_rational(&[
            Rational::new(),
            Rational::new(),
            Rational::new(),
            Rational::new(),
            Rational::new()
        ]),
        Ok(Rational::new())
    );
    assert_eq!(
        rf(&r, "1/a").eval_rational(&vec![Rational::new(); 5]),
        Err(AlgebraError::DivisionByZero)
    );
}

/// Zippel's method where it is hard: leading coefficients in the main
/// variable that are not constant (the normalization by their gcd), a
/// content in the other variables, large coefficients (several primes), a
/// gcd of 1, a variable only one input has; each against Brown's method
/// and the construction, over large and over small primes.
#[test]
fn sparse_gcd_fixed_hard_cases() {
    let r = ring();
    let cases = [
        // γ non-constant, the gcd's content (b + c) free of the main variable.
        (
            "(b + c)*(a^2*b*c - 3*a*d + b^2 - 7)",
            "(a*c + d^2 - 1)*(b*a + e)",
            "(a*b*d - c + 2)*(c*a^2 + 1)",
        ),
        // Several primes: coefficients near 10^20.
        (
            "123456789012345678901*a*b*c - 98765432109876543211*c^2*d + e",
            "a - 77777777777*e*b",
            "a*d + 1 + b^3",
        ),
        // Coprime cofactors of high degree, gcd of degree 1 in each variable.
        (
            "a*b*c*d*e + 2",
            "(a + b + c)^3 - d*e",
            "(a - b*c)^3 + d^2 + e",
        ),
        // The gcd dense in three variables, e only in one input.
        ("(a + b + c + 1)^3", "a*b - c*e", "a^2 - b + c^3"),
    ];
    for (g, x, y) in cases {
        let g = p(&r, g);
        let (xg, yg) = (p(&r, x).try_mul(&g).unwrap(), p(&r, y).try_mul(&g).unwrap());
        let want = gcd_of_multiples(&p(&r, x), &p(&r, y), &g);
        assert_eq!(gcd_brown_oracle(&xg, &yg), want, "{g}");
        assert_eq!(gcd_sparse(&xg, &yg, false), Some(want.clone()), "{g}");
        assert_eq!(
            gcd_sparse(&xg, &yg, true),
            Some(want.clone()),
            "{g} (small primes)"
        );
        assert_eq!(gcd_u(&xg, &yg), want, "{g}");
    }
}

#[test]
fn gcd_fixed_cases() {
    let r = ring();
    let g = p(&r, "a^2*b - 3*c + 1");
    let x = p(&r, "(a + b)^3*(c - d)").try_mul(&g).unwrap();
    let y = p(&r, "(a + b)*(c + d)^2*e").try_mul(&g).unwrap();
    assert_eq!(x.gcd(&y).unwrap(), g.try_mul(&p(&r, "a + b")).unwrap());
    assert_eq!(
        p(&r, "6*a^2*b").gcd(&p(&r, "4*a*b^3 + 2*a^2")).unwrap(),
        p(&r, "a")
    );
    assert_eq!(p(&r, "a + 1").gcd(&p(&r, "a - 1")).unwrap(), p(&r, "1"));
    assert_eq!(
        p(&r, "-2*a - 2").gcd(&Poly::zero(&r)).unwrap(),
        p(&r, "a + 1")
    );
    // Content in the non-main variables only.
    assert_eq!(
        p(&r, "b*a + b").gcd(&p(&r, "b*a^2 - b")).unwrap(),
        p(&r, "a*b + b")
    );
    // Large coefficients need several primes.
    let big = p(&r, "123456789012345678901*a*b - 98765432109876543211*c^2");
    let x = big.try_mul(&p(&r, "a - 77777777777*e")).unwrap();
    let y = big.try_mul(&p(&r, "a + 1")).unwrap();
    assert_eq!(x.gcd(&y).unwrap(), big);
}

#[test]
fn division_with_remainder_by_univariate() {
    let r = ring();
    let a = p(&r, "a^3*b + 2*a*c - 5");
    let d = p(&r, "2*a^2 + 1");
    let (q, rem) = a.div_rem_univariate(&d, 0).unwrap();
    assert_eq!(q.try_mul(&d).unwrap().try_add(&rem).unwrap(), a);
    assert!(rem.degree(0).unwrap() < 2);
    assert_eq!(
        a.div_rem_univariate(&p(&r, "a + b"), 0),
        Err(AlgebraError::NotUnivariate)
    );
}

#[test]
fn coprime_basis_refines_shared_factors() {
    let r = ring();
    let basis = coprime_squarefree_basis(&[
        p(&r, "(a + 1)^2*(b - 1)"),
        p(&r, "(a + 1)*(a - b)"),
        p(&r, "3*(b - 1)^3*c"),
    ])
    .unwrap();
    let shown: Vec<String> = basis.iter().map(|f| f.to_string()).collect();
    assert_eq!(shown, ["c", "b - 1", "a + 1", "a - b"]);
    let f = rf(&r, "1/((a + 1)^2*(a*b - a))");
    let shown: Vec<String> = f
        .denominator_factors()
        .iter()
        .map(|f| f.to_string())
        .collect();
    assert_eq!(shown, ["a", "b - 1", "a + 1"]);
}

#[test]
fn latex_output() {
    let r = Ring::new(&["a13", "Omega", "p_1"]).unwrap();
    let f = RationalFunction::parse(&r, "(a13^2 - Omega)/(3*p_1)").unwrap();
    assert_eq!(
        f.to_latex(),
        "\\frac{\\frac{1}{3} a_{13}^{2} - \\frac{1}{3} \\mathit{Omega}}{p_{1}}"
    );
}

#[test]
fn deep_sums_do_not_overflow_the_stack() {
    let r = ring();
    let s = vec!["a"; 20_000].join(" + ");
    assert_eq!(rf(&r, &s).to_string(), "20000*a");
}

// ---- properties -----------------------------------------------------------------

/// `mono_min` and `mono_nvars` of the packed exponents `a`, `b` against
/// the exponent-wise minimum and count, in the ring's word.
fn check_fieldwise<W: super::ring::Word>(
    r: &Ring,
    a: &[u32],
    b: &[u32],
) -> Result<(), TestCaseError> {
    let (ma, mb): (W, W) = (r.mono(a).unwrap(), r.mono(b).unwrap());
    let min: Vec<u32> = a.iter().zip(b).map(|(x, y)| *x.min(y)).collect();
    prop_assert_eq!(r.mono_min(ma, mb), r.mono::<W>(&min).unwrap());
    prop_assert_eq!(r.exps(r.mono_min(ma, mb)), min);
    prop_assert_eq!(
        r.mono_nvars(ma) as usize,
        a.iter().filter(|&&e| e > 0).count()
    );
    // Division and multiplication of packed monomials are field-wise.
    let prod: Vec<u32> = a.iter().zip(b).map(|(x, y)| x + y).collect();
    let fits = prod.iter().all(|&e| e <= r.max_exponent());
    match r.mono_mul(ma, mb) {
        Some(m) => {
            prop_assert!(fits);
            prop_assert_eq!(r.exps(m), prod);
            prop_assert_eq!(r.mono_div(m, mb), Some(ma));
        }
        None => prop_assert!(!fits),
    }
    let divides = a.iter().zip(b).all(|(x, y)| y <= x);
    prop_assert_eq!(r.mono_div(ma, mb).is_some(), divides);
    Ok(())
}

/// `occurrence_counts` of the packed `exps` over the fields of `counted`.
fn packed_counts<W: super::ring::Word>(
    r: &Ring,
    exps: &[Vec<u32>],
    counted: &[usize],
) -> Vec<usize> {
    let packed: Vec<W> = exps.iter().map(|e| r.mono(e).unwrap()).collect();
    r.occurrence_counts(packed.into_iter(), r.fields_mask::<W>(counted))
}

/// A ring of `n > NARROW_VARS` variables holding the variables of `narrow`
/// in their order, each after `spread` variables of its own (`u0`, `u1`,
/// …), the rest at the end: a polynomial of `narrow` moved into it keeps
/// its monomial order, while every field moves to another place in the
/// 512-bit word.
fn wide_ring_around(narrow: &Ring, n: usize, spread: usize) -> Arc<Ring> {
    let mut names = Vec::new();
    let mut extra = 0;
    for v in narrow.vars() {
        for _ in 0..spread {
            names.push(format!("u{extra}"));
            extra += 1;
        }
        names.push(v.clone());
    }
    while names.len() < n {
        names.push(format!("u{extra}"));
        extra += 1;
    }
    let r = Ring::new(&names).unwrap();
    assert!(r.is_wide());
    r
}

proptest! {
    #![proptest_config(cfg(250))]

    #[test]
    fn ring_axioms(x in poly_strategy(5), y in poly_strategy(5), z in poly_strategy(5)) {
        let add = |a: &Poly, b: &Poly| a.try_add(b).unwrap();
        let mul = |a: &Poly, b: &Poly| a.try_mul(b).unwrap();
        prop_assert_eq!(add(&add(&x, &y), &z), add(&x, &add(&y, &z)));
        prop_assert_eq!(add(&x, &y), add(&y, &x));
        prop_assert_eq!(mul(&mul(&x, &y), &z), mul(&x, &mul(&y, &z)));
        prop_assert_eq!(mul(&x, &y), mul(&y, &x));
        prop_assert_eq!(mul(&x, &add(&y, &z)), add(&mul(&x, &y), &mul(&x, &z)));
        prop_assert!(x.try_sub(&x).unwrap().is_zero());
        prop_assert_eq!(mul(&x, &Poly::one(x.ring())), x.clone());
        prop_assert_eq!(add(&x, &-&y), x.try_sub(&y).unwrap());
    }

    #[test]
    fn packed_monomial_minimum_and_variable_count_are_fieldwise(
        width_vars in 1usize..=MAX_VARS,
        a in prop::collection::vec(0u32..=40, MAX_VARS),
        b in prop::collection::vec(0u32..=40, MAX_VARS),
    ) {
        // Any number of variables, so every field width (6 to 16 bits) of
        // both words (u128 up to NARROW_VARS variables, the 512-bit word
        // above) and exponents up to each width's maximum.
        let names: Vec<String> = (0..width_vars).map(|k| format!("x{k}")).collect();
        let r = Ring::new(&names).unwrap();
        prop_assert_eq!(r.is_wide(), width_vars > NARROW_VARS);
        let top = r.max_exponent();
        let clip = |v: &[u32]| v[..width_vars].iter().map(|&e| e.min(top)).collect::<Vec<u32>>();
        let (a, b) = (clip(&a), clip(&b));
        by_word!(r, check_fieldwise(&r, &a, &b))?;
    }

    #[test]
    fn occurrence_counts_are_those_of_the_fields(
        nvars in 1usize..=MAX_VARS,
        monomials in prop::collection::vec(prop::collection::vec(prop::bool::weighted(0.95), MAX_VARS), 0..300),
        others in prop::collection::vec(0u32..=5, MAX_VARS),
    ) {
        // 0/1 exponents in the counted variables, nearly all 1 so that a
        // field fills up (up to 300 monomials: past the spill of the
        // narrowest fields, every 63), anything in the rest.
        let names: Vec<String> = (0..nvars).map(|k| format!("x{k}")).collect();
        let r = Ring::new(&names).unwrap();
        let counted: Vec<usize> = (0..nvars).filter(|k| k % 3 != 2).collect();
        let exps: Vec<Vec<u32>> = monomials
            .iter()
            .map(|e| (0..nvars).map(|k| if counted.contains(&k) { u32::from(e[k]) } else { others[k] }).collect())
            .collect();
        let counts = by_word!(r, packed_counts(&r, &exps, &counted));
        for &k in &counted {
            prop_assert_eq!(counts[k], exps.iter().filter(|e| e[k] == 1).count());
        }
    }

    #[test]
    fn cofactors_are_the_inputs_divided_by_the_gcd(
        x in nonzero(4), y in nonzero(4), g in nonzero(4),
        mx in prop::collection::vec(0u32..=2, 5), my in prop::collection::vec(0u32..=2, 5),
        divides in any::<bool>(),
    ) {
        // Shared factors, monomial contents, rational contents, and half the
        // time one input dividing the other (the gcd's division case, whose
        // quotient becomes a cofactor without a second division).
        let r = x.ring().clone();
        let monomial = |e: &[u32]| Poly::from_terms(&r, &[(e.to_vec(), Rational::from((3, 2)))]).unwrap();
        let a = x.try_mul(&g).unwrap().try_mul(&monomial(&mx)).unwrap();
        let b = if divides { g.try_mul(&monomial(&my)).unwrap() } else { y.try_mul(&g).unwrap() };
        let b = b.try_mul(&monomial(&my)).unwrap();
        // And the equal case: an input against a multiple of itself.
        let multiple = a.scale(&Rational::from((-2, 3)));
        for (a, b) in [(&a, &b), (&b, &a), (&a, &multiple)] {
            let (ca, cb, d) = a.gcd_cofactors(b).unwrap();
            prop_assert_eq!(&d, &a.gcd(b).unwrap());
            prop_assert_eq!(&ca, &a.try_div_exact(&d).unwrap());
            prop_assert_eq!(&cb, &b.try_div_exact(&d).unwrap());
        }
    }

    #[test]
    fn exact_division_inverts_multiplication(x in poly_strategy(6), y in nonzero(6)) {
        let xy = x.try_mul(&y).unwrap();
        prop_assert_eq!(xy.try_div_exact(&y).unwrap(), x);
    }

    #[test]
    fn gcd_laws(x in nonzero(4), y in nonzero(4), g in nonzero(4)) {
        let xg = x.try_mul(&g).unwrap();
        let yg = y.try_mul(&g).unwrap();
        let d = xg.gcd(&yg).unwrap();
        // gcd(x·g, y·g) = g·gcd(x, y) up to a unit (both sides normalized).
        prop_assert_eq!(&d, &g.try_mul(&x.gcd(&y).unwrap()).unwrap().primitive_part());
        prop_assert!(xg.try_div_exact(&d).is_ok());
        prop_assert!(yg.try_div_exact(&d).is_ok());
        let (cx, cy, _) = xg.gcd_cofactors(&yg).unwrap();
        prop_assert!(cx.gcd(&cy).unwrap().is_one());
    }

    #[test]
    fn heap_product_matches_the_sum_of_all_term_products(x in poly_strategy(12), y in poly_strategy(12)) {
        let r = x.ring().clone();
        let mut all = Vec::new();
        for (mx, cx) in x.t::<u128>() {
            for (my, cy) in y.t::<u128>() {
                all.push((r.mono_mul(*mx, *my).unwrap(), rug::Integer::from(cx * cy)));
            }
        }
        let den = rug::Integer::from(&x.den * &y.den);
        let reference = Poly::from_int_terms(&r, all, den);
        prop_assert_eq!(x.try_mul(&y).unwrap(), reference);
    }

    #[test]
    fn gcd_matches_reference(x in small_poly_strategy(), y in small_poly_strategy(), g in small_poly_strategy()) {
        let (xg, yg) = (x.try_mul(&g).unwrap(), y.try_mul(&g).unwrap());
        prop_assert_eq!(gcd_u(&xg, &yg), gcd_of_multiples(&x, &y, &g));
    }

    #[test]
    fn heap_division_is_exact_division(x in poly_strategy(8), y in nonzero(6), r in poly_strategy(3)) {
        let (x, y) = (x.primitive_part(), y.primitive_part());
        let ring = x.ring().clone();
        let xy = x.try_mul(&y).unwrap();
        // A multiple of y is divided with the right quotient ...
        let q = heap_quotient(&ring, xy.t::<u128>(), y.t::<u128>(), &IntegerCoefficients);
        prop_assert_eq!(q.map(|t| Poly::from_int_terms(&ring, t, rug::Integer::from(1))), Some(x.clone()));
        // ... and any other dividend only when the quotient is exact.
        let other = xy.try_add(&r.primitive_part()).unwrap();
        if let Some(t) = heap_quotient(&ring, other.t::<u128>(), y.t::<u128>(), &IntegerCoefficients) {
            let q = Poly::from_int_terms(&ring, t, rug::Integer::from(1));
            prop_assert_eq!(q.try_mul(&y).unwrap(), other);
        }
    }

    #[test]
    fn wide_rings_compute_what_narrow_rings_compute(
        x in poly_strategy(8), y in nonzero(6), r in poly_strategy(3),
        gx in small_poly_strategy(), gy in small_poly_strategy(), g in small_poly_strategy(),
        n in (NARROW_VARS + 3)..=MAX_VARS, spread in 0usize..=3,
        point in point_strategy(),
    ) {
        // Products, exact and inexact division, gcd with cofactors,
        // squarefree factors, evaluation and printing of polynomials moved
        // from the 5-variable ring (u128 monomials) into a ring of 20 to
        // MAX_VARS variables (512-bit monomials): the wide path must give
        // the narrow path's results, moved. Back in the narrow ring, they
        // must be the narrow results exactly.
        let narrow = x.ring().clone();
        let wide = wide_ring_around(&narrow, n, spread);
        let up = |p: &Poly| p.in_ring(&wide).unwrap();
        let down = |p: &Poly| p.in_ring(&narrow).unwrap();
        let (wx, wy) = (up(&x), up(&y));
        let xy = x.try_mul(&y).unwrap();
        let wxy = wx.try_mul(&wy).unwrap();
        prop_assert_eq!(&wxy, &up(&xy));
        prop_assert_eq!(down(&wxy), xy.clone());
        prop_assert_eq!(wxy.to_string(), xy.to_string());
        prop_assert_eq!(wx.try_add(&wy).unwrap(), up(&x.try_add(&y).unwrap()));
        prop_assert_eq!(wxy.try_div_exact(&wy).unwrap(), wx.clone());
        let other = xy.try_add(&r).unwrap();
        prop_assert_eq!(
            up(&other).try_div_exact(&wy).ok(),
            other.try_div_exact(&y).ok().map(|q| up(&q))
        );
        let (xg, yg) = (gx.try_mul(&g).unwrap(), gy.try_mul(&g).unwrap());
        let (wxg, wyg) = (up(&xg), up(&yg));
        prop_assert_eq!(wxg.gcd(&wyg).unwrap(), up(&xg.gcd(&yg).unwrap()));
        let (a, b, c) = xg.gcd_cofactors(&yg).unwrap();
        let (wa, wb, wc) = wxg.gcd_cofactors(&wyg).unwrap();
        prop_assert_eq!((wa, wb, wc), (up(&a), up(&b), up(&c)));
        let (content, factors) = factor_multiplicities(&xg);
        let (wcontent, wfactors) = factor_multiplicities(&wxg);
        prop_assert_eq!(wcontent, content);
        prop_assert_eq!(wfactors, factors.iter().map(|(f, e)| (up(f), *e)).collect::<Vec<_>>());
        let mut wide_point = vec![Rational::from(0); wide.nvars()];
        for (k, v) in narrow.vars().iter().enumerate() {
            wide_point[wide.index_of(v).unwrap()] = point[k].clone();
        }
        prop_assert_eq!(wxy.eval_rational(&wide_point).unwrap(), xy.eval_rational(&point).unwrap());
        let f = RationalFunction::new(&xg, &yg);
        if let Ok(f) = f {
            let wf = f.in_ring(&wide).unwrap();
            prop_assert_eq!(wf.to_string(), f.to_string());
            prop_assert_eq!(wf.in_ring(&narrow).unwrap(), f);
        }
    }

    #[test]
    fn gcd_front_end_matches_brown_and_reference(x in small_poly_strategy(), y in small_poly_strategy(), g in small_poly_strategy()) {
        let (xg, yg) = (x.try_mul(&g).unwrap(), y.try_mul(&g).unwrap());
        let expected = gcd_of_multiples(&x, &y, &g);
        prop_assert_eq!(gcd_u(&xg, &yg), expected.clone());
        prop_assert_eq!(gcd_brown_oracle(&xg, &yg), expected);
        // One input a multiple of the other (the easy division case): the
        // gcd is the divisor itself, made primitive.
        prop_assert_eq!(gcd_u(&xg, &g), g.primitive_part());
    }

    #[test]
    fn canonical_form_is_unique(a in poly_strategy(4), b in nonzero(4), c in poly_strategy(4), d in nonzero(4), g in nonzero(3)) {
        let r = a.ring().clone();
        let f = |n: &Poly, m: &Poly| RationalFunction::new(n, m).unwrap();
        // a/b + c/d two ways: Henrici's sum, and one fraction over b·d·g / g.
        let s1 = f(&a, &b).try_add(&f(&c, &d)).unwrap();
        let num = a.try_mul(&d).unwrap().try_add(&c.try_mul(&b).unwrap()).unwrap().try_mul(&g).unwrap();
        let den = b.try_mul(&d).unwrap().try_mul(&g).unwrap();
        let s2 = f(&num, &den);
        prop_assert!(s1.check_canonical().is_ok(), "{:?}", s1.check_canonical());
        prop_assert!(s2.check_canonical().is_ok());
        prop_assert_eq!(&s1, &s2);
        prop_assert_eq!(s1.to_string(), s2.to_string());
        // Products, quotients and inverses stay canonical.
        let q = f(&a, &b).try_div(&f(&d, &g)).unwrap();
        prop_assert!(q.check_canonical().is_ok());
        prop_assert_eq!(q.try_mul(&f(&d, &g)).unwrap(), f(&a, &b));
        let _ = r;
    }

    #[test]
    fn print_parse_round_trip(a in poly_strategy(5), b in nonzero(5), k in -2i32..=2) {
        let x = RationalFunction::new(&a, &b).unwrap();
        let x = if x.is_zero() && k < 0 { x } else { x.pow(k).unwrap() };
        let back = RationalFunction::parse(a.ring(), &x.to_string()).unwrap();
        prop_assert_eq!(&back, &x);
        let pb = RationalFunction::parse(a.ring(), &a.to_string()).unwrap();
        prop_assert_eq!(pb.to_poly().unwrap(), a);
    }

    #[test]
    fn evaluation_agrees_with_the_unexpanded_expression(e in expr_strategy(), pt in point_strategy()) {
        let r = ring();
        let env = |s: &str| VARS.iter().position(|v| *v == s).map(|i| pt[i].clone());
        match e.eval_rational(&env) {
            Ok(v) => {
                let f = RationalFunction::from_expr(&r, &e).unwrap();
                prop_assert!(f.check_canonical().is_ok());
                prop_assert_eq!(f.eval_rational(&pt).unwrap(), v.clone());
                let fl: Vec<f64> = pt.iter().map(|q| q.to_f64()).collect();
                let approx = f.eval_f64(&fl).unwrap();
                prop_assert!((approx - v.to_f64()).abs() <= 1e-6 * (1.0 + v.to_f64().abs()));
            }
            Err(_) => {
                // Division by zero inside the expression at this point, or
                // identically: the engine may still have a value there.
                let _ = RationalFunction::from_expr(&r, &e);
            }
        }
    }

    #[test]
    fn order_of_operations_does_not_change_the_output(ts in prop::collection::vec((poly_strategy(3), nonzero(2)), 1..6)) {
        let fs: Vec<RationalFunction> = ts.iter().map(|(n, d)| RationalFunction::new(n, d).unwrap()).collect();
        let r = ring();
        let fwd = fs.iter().fold(RationalFunction::zero(&r), |s, f| s.try_add(f).unwrap());
        let rev = fs.iter().rev().fold(RationalFunction::zero(&r), |s, f| f.try_add(&s).unwrap());
        // Pairwise tree sum.
        let mut level = fs.clone();
        while level.len() > 1 {
            level = level.chunks(2).map(|c| if c.len() == 2 { c[0].try_add(&c[1]).unwrap() } else { c[0].clone() }).collect();
        }
        prop_assert_eq!(fwd.to_string(), rev.to_string());
        prop_assert_eq!(fwd.to_string(), level[0].to_string());
        prop_assert_eq!(fwd.to_latex(), rev.to_latex());
    }

    #[test]
    fn substitution_and_derivative(x in poly_strategy(5), y in poly_strategy(5), q in poly_strategy(3), pt in point_strategy(), k in 0usize..5) {
        // Evaluating after substitution = evaluating at the substituted point.
        let s = x.substitute(k, &q).unwrap();
        let mut pt2 = pt.clone();
        pt2[k] = q.eval_rational(&pt).unwrap();
        prop_assert_eq!(s.eval_rational(&pt).unwrap(), x.eval_rational(&pt2).unwrap());
        // Product rule.
        let xy = x.try_mul(&y).unwrap();
        let lhs = xy.derivative(k);
        let rhs = x.derivative(k).try_mul(&y).unwrap().try_add(&x.try_mul(&y.derivative(k)).unwrap()).unwrap();
        prop_assert_eq!(lhs, rhs);
        // Content times primitive part.
        prop_assert_eq!(x.primitive_part().scale(&x.content()), x);
    }

    #[test]
    fn squarefree_basis_is_coprime_and_covers(x in nonzero(3), y in nonzero(3)) {
        let xy2 = x.try_mul(&y).unwrap().try_mul(&y).unwrap();
        let basis = coprime_squarefree_basis(&[xy2.clone(), x.clone()]).unwrap();
        for (i, f) in basis.iter().enumerate() {
            for g in &basis[i + 1..] {
                prop_assert!(f.gcd(g).unwrap().is_one());
            }
            prop_assert!(!f.is_constant());
            prop_assert!(xy2.try_div_exact(f).is_ok());
        }
        // Every irreducible factor of x·y² is covered: dividing out the gcd
        // with the product of the basis until it is 1 leaves a constant.
        let prod = basis.iter().fold(Poly::one(x.ring()), |a, f| a.try_mul(f).unwrap());
        let mut rest = xy2.clone();
        loop {
            let g = rest.gcd(&prod).unwrap();
            if g.is_constant() {
                break;
            }
            rest = rest.try_div_exact(&g).unwrap();
        }
        prop_assert!(rest.is_constant(), "{} left over", rest);
    }
}

proptest! {
    // Brown's method on 7 variables is slow in a debug build: few cases by
    // default, `PROPTEST_CASES` for a long run.
    #![proptest_config(cfg(16))]

    #[test]
    fn gcd_of_seven_variable_dense_products_matches_brown(
        a in dense7_strategy(), b in dense7_strategy(), g in dense7_strategy(),
    ) {
        let (ag, bg) = (a.try_mul(&g).unwrap(), b.try_mul(&g).unwrap());
        let d = gcd_u(&ag, &bg);
        prop_assert_eq!(&d, &gcd_brown_oracle(&ag, &bg));
        // The gcd divides both, and the cofactors are coprime.
        let (ca, cb) = (ag.try_div_exact(&d).unwrap(), bg.try_div_exact(&d).unwrap());
        prop_assert!(gcd_brown_oracle(&ca, &cb).is_one());
        prop_assert!(ag.try_div_exact(&g).is_ok());
        prop_assert_eq!(gcd_u(&ag, &g), gcd_brown_oracle(&ag, &g));
    }
}

proptest! {
    // Each case runs Brown's method and Zippel's (twice for the first):
    // fewer cases than the laws above keep the debug run to seconds.
    #![proptest_config(cfg(64))]

    /// Zippel's method against Brown's on random sparse products in five
    /// variables, over large primes and (where it did not give up) over
    /// primes below 2^10, where unlucky primes and points are frequent.
    #[test]
    fn sparse_gcd_matches_brown(x in poly_strategy(6), y in poly_strategy(6), g in nonzero(5)) {
        let (xg, yg) = (x.try_mul(&g).unwrap(), y.try_mul(&g).unwrap());
        let want = gcd_brown_oracle(&xg, &yg);
        prop_assert_eq!(gcd_sparse(&xg, &yg, false), Some(want.clone()));
        if let Some(small) = gcd_sparse(&xg, &yg, true) {
            prop_assert_eq!(small, want);
        }
    }

    /// The same through the wide monomials: the inputs moved into a ring
    /// of 20 to 40 variables, the gcd moved back.
    #[test]
    fn sparse_gcd_in_wide_rings(
        x in poly_strategy(5), y in poly_strategy(5), g in nonzero(4),
        n in 20usize..=40, spread in 0usize..=3,
    ) {
        let narrow = x.ring().clone();
        let wide = wide_ring_around(&narrow, n, spread);
        let up = |p: &Poly| p.in_ring(&wide).unwrap();
        let (xg, yg) = (x.try_mul(&g).unwrap(), y.try_mul(&g).unwrap());
        let want = gcd_brown_oracle(&xg, &yg);
        prop_assert_eq!(gcd_sparse(&up(&xg), &up(&yg), false), Some(up(&want)));
    }

    /// The 7-variable benchmark's shape at total degree 1 and 2: dense
    /// gcds, where the skeleton has every monomial.
    #[test]
    fn sparse_gcd_on_dense_7_variable_products(x in dense7_strategy(), y in dense7_strategy(), g in dense7_strategy()) {
        let (xg, yg) = (x.try_mul(&g).unwrap(), y.try_mul(&g).unwrap());
        let want = gcd_brown_oracle(&xg, &yg);
        prop_assert_eq!(gcd_sparse(&xg, &yg, false), Some(want.clone()));
        prop_assert_eq!(gcd_u(&xg, &yg), want);
    }
}
