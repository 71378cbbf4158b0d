//! The symbolic derivation against independent oracles:
//! * one output/input: Ackermann's formula over the exact field, computed
//!   here (Gaussian elimination written in this file), as an identity;
//! * one output: the f64 matrix algorithm of `place` at random rational
//!   parameter points;
//! * several outputs: the closed-loop characteristic polynomial, computed
//!   symbolically, equals the requested one identically.

use polesynth::algebra::{RationalFunction, Ring};
use polesynth::derive::{self, DerivedGain};
use polesynth::linalg::scalar::to_f64_nearest;
use polesynth::place::{self, NumericPoles};
use polesynth::spec::{PoleSpec, PoleValue, Spec, Synthesis};
use polesynth::system::ExactSystem;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rug::Rational;
use std::path::Path;
use std::sync::Arc;

type M = Vec<Vec<RationalFunction>>;

fn load(rel: &str) -> Spec {
    Spec::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)).expect("spec loads")
}

fn field(ring: &Arc<Ring>, m: &[Vec<polesynth::algebra::expr::Expr>]) -> M {
    m.iter()
        .map(|r| {
            r.iter()
                .map(|e| RationalFunction::from_expr(ring, e).unwrap())
                .collect()
        })
        .collect()
}

fn zero(ring: &Arc<Ring>) -> RationalFunction {
    RationalFunction::zero(ring)
}

fn mmul(a: &M, b: &M) -> M {
    let ring = a[0][0].ring().clone();
    (0..a.len())
        .map(|i| {
            (0..b[0].len())
                .map(|j| {
                    (0..b.len()).fold(zero(&ring), |s, k| {
                        s.try_add(&a[i][k].try_mul(&b[k][j]).unwrap()).unwrap()
                    })
                })
                .collect()
        })
        .collect()
}

fn transpose(a: &M) -> M {
    (0..a[0].len())
        .map(|j| a.iter().map(|r| r[j].clone()).collect())
        .collect()
}

fn identity(ring: &Arc<Ring>, n: usize) -> M {
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i == j {
                        RationalFunction::one(ring)
                    } else {
                        zero(ring)
                    }
                })
                .collect()
        })
        .collect()
}

/// Solves `m x = rhs` by Gauss–Jordan over the field (the test's own solver).
fn solve(m: &M, rhs: &[RationalFunction]) -> Vec<RationalFunction> {
    let n = m.len();
    let mut a: M = m
        .iter()
        .zip(rhs)
        .map(|(r, b)| r.iter().cloned().chain([b.clone()]).collect())
        .collect();
    for c in 0..n {
        let p = (c..n).find(|&i| !a[i][c].is_zero()).expect("nonsingular");
        a.swap(c, p);
        let piv = a[c][c].clone();
        for x in a[c][c..].iter_mut() {
            *x = x.try_div(&piv).unwrap();
        }
        let pivot_row = a[c].clone();
        for (i, row) in a.iter_mut().enumerate() {
            if i != c && !row[c].is_zero() {
                let f = row[c].clone();
                for (x, y) in row[c..].iter_mut().zip(&pivot_row[c..]) {
                    *x = x.try_sub(&f.try_mul(y).unwrap()).unwrap();
                }
            }
        }
    }
    (0..n).map(|i| a[i][n].clone()).collect()
}

/// φ(A) = Aⁿ + c_{n−1}Aⁿ⁻¹ + … + c₀ I by Horner.
fn phi_of(a: &M, coeffs: &[RationalFunction]) -> M {
    let ring = a[0][0].ring().clone();
    let n = a.len();
    let mut p = identity(&ring, n);
    for c in coeffs.iter().rev() {
        p = mmul(&p, a);
        for (i, row) in p.iter_mut().enumerate() {
            row[i] = row[i].try_add(c).unwrap();
        }
    }
    p
}

/// Monic coefficients [c0..c_{n−1}] of Π (z − p) for real poles and pairs.
fn coeffs_from_poles(
    ring: &Arc<Ring>,
    reals: &[RationalFunction],
    pairs: &[(RationalFunction, RationalFunction)],
) -> Vec<RationalFunction> {
    let mut p = vec![RationalFunction::one(ring)];
    let mul = |p: &[RationalFunction], f: &[RationalFunction]| {
        let mut out = vec![zero(ring); p.len() + f.len() - 1];
        for (i, x) in p.iter().enumerate() {
            for (j, y) in f.iter().enumerate() {
                out[i + j] = out[i + j].try_add(&x.try_mul(y).unwrap()).unwrap();
            }
        }
        out
    };
    for r in reals {
        p = mul(&p, &[-r, RationalFunction::one(ring)]);
    }
    for (re, im) in pairs {
        let c0 = re
            .try_mul(re)
            .unwrap()
            .try_add(&im.try_mul(im).unwrap())
            .unwrap();
        let c1 = re.try_mul(&RationalFunction::constant(ring, -2)).unwrap();
        p = mul(&p, &[c0, c1, RationalFunction::one(ring)]);
    }
    p.pop();
    p
}

/// The requested characteristic polynomial of a pole set, in the gain's ring.
fn requested(spec: &Spec, g: &DerivedGain, set: usize) -> Vec<RationalFunction> {
    let ring = &g.ring;
    match &spec.pole_sets[set].poles {
        PoleSpec::Values(v) => {
            let mut reals = Vec::new();
            let mut pairs = Vec::new();
            for p in v {
                match p {
                    PoleValue::Real(e) => reals.push(RationalFunction::from_expr(ring, e).unwrap()),
                    PoleValue::Complex { re, im } => pairs.push((
                        RationalFunction::from_expr(ring, re).unwrap(),
                        RationalFunction::from_expr(ring, im).unwrap(),
                    )),
                }
            }
            coeffs_from_poles(ring, &reals, &pairs)
        }
        PoleSpec::Symbols(s) => {
            let reals: Vec<_> = s
                .iter()
                .map(|x| RationalFunction::var(ring, x).unwrap())
                .collect();
            coeffs_from_poles(ring, &reals, &[])
        }
        PoleSpec::Coefficients { coefficients, .. } => coefficients
            .iter()
            .map(|e| RationalFunction::from_expr(ring, e).unwrap())
            .collect(),
    }
}

/// Ackermann, convention eig(A + L C): L = −φ(A) O⁻¹ eₙ (observer);
/// K = −eₙᵀ Q⁻¹ φ(A), Q = [B, AB, …] (controller).
fn ackermann(spec: &Spec, g: &DerivedGain, set: usize) -> M {
    let ring = &g.ring;
    let a = field(ring, &spec.a);
    let n = a.len();
    let coeffs = requested(spec, g, set);
    let phi = phi_of(&a, &coeffs);
    let mut en = vec![zero(ring); n];
    en[n - 1] = RationalFunction::one(ring);
    match spec.synthesis {
        Synthesis::Observer => {
            let c = field(ring, spec.c().unwrap());
            let mut obs = vec![c[0].clone()];
            for k in 1..n {
                let row = mmul(&vec![obs[k - 1].clone()], &a).remove(0);
                obs.push(row);
            }
            let x = solve(&obs, &en);
            let xcol: M = x.into_iter().map(|v| vec![v]).collect();
            mmul(&phi, &xcol)
                .into_iter()
                .map(|r| vec![-&r[0]])
                .collect()
        }
        Synthesis::Controller => {
            let b = field(ring, spec.b().unwrap());
            let mut cols = vec![transpose(&b).remove(0)];
            for k in 1..n {
                let prev: M = cols[k - 1].iter().map(|v| vec![v.clone()]).collect();
                cols.push(transpose(&mmul(&a, &prev)).remove(0));
            }
            let q = transpose(&cols);
            // eₙᵀ Q⁻¹ = yᵀ with Qᵀ y = eₙ.
            let y = solve(&transpose(&q), &en);
            let k = mmul(&vec![y], &phi);
            vec![k[0].iter().map(|v| -v).collect()]
        }
    }
}

const SINGLE: &[&str] = &[
    "specs/roll_yaw.toml",
    "specs/pitch.toml",
    "tests/data/roll_yaw_a.toml",
    "tests/data/double_integrator.toml",
    "tests/data/chain3.toml",
];

#[test]
fn single_output_gains_are_ackermanns_identically() {
    for path in SINGLE {
        let spec = load(path);
        for set in 0..spec.pole_sets.len() {
            let g = derive::derive(&spec, set).unwrap();
            let want = ackermann(&spec, &g, set);
            assert_eq!(g.gain, want, "{path} / {}", g.pole_set);
            for row in &g.gain {
                for r in row {
                    r.check_canonical().unwrap();
                }
            }
        }
    }
}

#[test]
fn coefficient_form_reassembles_the_symbolic_pole_gain() {
    // L(p) from symbolic poles equals base + Σ cᵢ(p) vᵢ with cᵢ from Vieta.
    for path in ["tests/data/roll_yaw_a.toml", "tests/data/chain3.toml"] {
        let spec = load(path);
        let set = spec
            .pole_sets
            .iter()
            .position(|p| p.name == "tunable")
            .unwrap();
        let g = derive::derive(&spec, set).unwrap();
        let form = g
            .coefficient_form
            .as_ref()
            .expect("m = 1 has a coefficient form");
        let cs = requested(&spec, &g, set);
        let base_ring = form.base[0][0].ring().clone();
        let lift = |r: &RationalFunction| r.in_ring(&g.ring).unwrap();
        let lifted = derive::CoefficientForm {
            base: form
                .base
                .iter()
                .map(|r| r.iter().map(lift).collect())
                .collect(),
            per_coefficient: form
                .per_coefficient
                .iter()
                .map(|m| m.iter().map(|r| r.iter().map(lift).collect()).collect())
                .collect(),
        };
        assert_eq!(base_ring.vars(), spec.parameters.as_slice());
        assert_eq!(
            derive::coefficients::assemble(&lifted, &cs).unwrap(),
            g.gain,
            "{path}"
        );
    }
}

/// A rational near `v` (within ±50%), with a small denominator.
fn near(rng: &mut ChaCha8Rng, v: &Rational) -> Rational {
    let f = Rational::from((rng.gen_range(500..=1500), 1000));
    let x = Rational::from(v * &f);
    if x == 0 {
        Rational::from((rng.gen_range(1..=9), 10))
    } else {
        x
    }
}

#[test]
fn derived_gains_match_the_f64_algorithm_at_random_points() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for path in [
        "specs/roll_yaw.toml",
        "specs/pitch.toml",
        "tests/data/chain3.toml",
    ] {
        let spec = load(path);
        for set in 0..spec.pole_sets.len() {
            let g = derive::derive(&spec, set).unwrap();
            let mut worst = 0.0f64;
            for _ in 0..100 {
                let mut values: Vec<(String, Rational)> = spec
                    .parameters
                    .iter()
                    .map(|p| {
                        let base = spec
                            .values
                            .iter()
                            .find(|(n, _)| n == p)
                            .map(|(_, v)| v.clone())
                            .unwrap_or_else(|| Rational::from((1, 3)));
                        (p.clone(), near(&mut rng, &base))
                    })
                    .collect();
                // Pole symbols and coefficient arguments: distinct real poles.
                let extra: Vec<String> = g.arguments[spec.parameters.len()..].to_vec();
                let poles: Vec<Rational> = (0..spec.n())
                    .map(|i| {
                        Rational::from((2 * i as i64 + 1, 2 * spec.n() as i64 + 3))
                            - Rational::from((rng.gen_range(0..50), 1000))
                    })
                    .collect();
                let is_coeff = matches!(spec.pole_sets[set].poles, PoleSpec::Coefficients { .. });
                if is_coeff {
                    let c = polesynth::linalg::q::poly_from_roots(&poles, &[]);
                    for (name, v) in extra.iter().zip(c) {
                        values.push((name.clone(), v));
                    }
                } else {
                    for (name, v) in extra.iter().zip(&poles) {
                        values.push((name.clone(), v.clone()));
                    }
                }
                let sys = ExactSystem::from_spec(&spec, &values).unwrap();
                let blocks = if is_coeff {
                    poles
                        .iter()
                        .cloned()
                        .map(polesynth::epp::PoleBlock::Real)
                        .collect()
                } else {
                    match place::numeric_poles(&spec.pole_sets[set], &values, set).unwrap() {
                        NumericPoles::Poles(p) => p,
                        NumericPoles::Polynomial(_) => unreachable!("handled above"),
                        NumericPoles::Unavailable(why) => panic!("{why}"),
                    }
                };
                let numeric = place::place(&sys, &blocks).unwrap();
                let point: Vec<Rational> = g
                    .arguments
                    .iter()
                    .map(|a| values.iter().find(|(n, _)| n == a).unwrap().1.clone())
                    .collect();
                // Normwise: relative to the largest entry of the gain. The
                // deadbeat roll/yaw gain spans 4 to 1e10; an f64 algorithm
                // gets its small entries only to ε·max|L| absolutely (the
                // split ascent makes l1 exact, see epp), so a componentwise
                // 1e-9 would test the conditioning, not the algorithm.
                let exact: Vec<Vec<f64>> = g
                    .gain
                    .iter()
                    .map(|row| {
                        row.iter()
                            .map(|r| to_f64_nearest(&r.eval_rational(&point).unwrap()))
                            .collect()
                    })
                    .collect();
                let scale = exact
                    .iter()
                    .flatten()
                    .fold(0.0f64, |m, v| m.max(v.abs()))
                    .max(f64::MIN_POSITIVE);
                for (i, row) in exact.iter().enumerate() {
                    for (j, &e) in row.iter().enumerate() {
                        let got = numeric.gain[(i, j)];
                        let d = (got - e).abs() / scale;
                        worst = worst.max(d);
                        assert!(
                            d <= 1e-9,
                            "{path}/{}: entry ({i},{j}) {got:e} vs {e:e}",
                            g.pole_set
                        );
                    }
                }
            }
            eprintln!("{path}/{}: worst relative difference {worst:e}", g.pole_set);
        }
    }
}

/// Faddeev–LeVerrier over the field: monic coefficients [c0..c_{n−1}].
fn charpoly(a: &M) -> Vec<RationalFunction> {
    let ring = a[0][0].ring().clone();
    let n = a.len();
    let mut c = vec![zero(&ring); n + 1];
    c[n] = RationalFunction::one(&ring);
    let mut m: M = vec![vec![zero(&ring); n]; n];
    for k in 1..=n {
        m = mmul(a, &m);
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = row[i].try_add(&c[n - k + 1]).unwrap();
        }
        let am = mmul(a, &m);
        let tr = (0..n).fold(zero(&ring), |s, i| s.try_add(&am[i][i]).unwrap());
        c[n - k] = (-&tr)
            .try_div(&RationalFunction::constant(&ring, k as i64))
            .unwrap();
    }
    c.truncate(n);
    c
}

#[test]
fn several_outputs_place_the_requested_polynomial_identically() {
    for path in ["tests/data/attitude6.toml", "tests/data/coupled4.toml"] {
        let spec = load(path);
        for set in 0..spec.pole_sets.len() {
            let g = derive::derive(&spec, set).unwrap();
            let ring = &g.ring;
            let a = field(ring, &spec.a);
            let c = field(ring, spec.c().unwrap());
            let lc = mmul(&g.gain, &c);
            let closed: M = a
                .iter()
                .zip(&lc)
                .map(|(ra, rb)| {
                    ra.iter()
                        .zip(rb)
                        .map(|(x, y)| x.try_add(y).unwrap())
                        .collect()
                })
                .collect();
            assert_eq!(
                charpoly(&closed),
                requested(&spec, &g, set),
                "{path} / {}",
                g.pole_set
            );
        }
    }
}

#[test]
fn pitch_channel_is_minus_two_minus_one_over_h() {
    let spec = load("specs/pitch.toml");
    let g = derive::derive(&spec, 0).unwrap();
    let r = &g.ring;
    assert_eq!(
        g.gain,
        vec![
            vec![RationalFunction::parse(r, "-2").unwrap()],
            vec![RationalFunction::parse(r, "-1/h").unwrap()]
        ]
    );
    let shown: Vec<String> = g.conditions.iter().map(|c| c.factor.to_string()).collect();
    assert_eq!(shown, ["h"]);
}

#[test]
fn roll_yaw_conditions_in_physical_parameters() {
    // Observable from roll only when Ω ≠ 0, Jz ≠ Jx (a42 ≠ 0) and
    // Jz ≠ Jx + Jy (a13 + a24 = Ω (Jz − Jy − Jx)/Jx ≠ 0); the inertias and
    // h must be nonzero for the model itself.
    let spec = load("specs/roll_yaw.toml");
    let g = derive::derive(&spec, 0).unwrap();
    let shown: Vec<String> = g.conditions.iter().map(|c| c.factor.to_string()).collect();
    assert_eq!(shown, ["h", "Omega", "Jy", "Jx", "Jx - Jz", "Jx + Jy - Jz"]);
    assert!(g.conditions.iter().all(|c| c.in_formula));
}
