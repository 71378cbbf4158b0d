//! The generated Rust gain functions (crate `polesynth-generated`) against
//! the f64 matrix algorithm of `polesynth::place::place` (the decomposition
//! with nalgebra), at random physically plausible points: the parameters
//! within ±50 % of the spec's `[values]`, poles distinct, real and inside
//! the unit disc, charpoly coefficients from such poles by Vieta.
//!
//! The two sides share nothing but the spec: one evaluates the closed-form
//! formulas the derivation printed, the other runs the recursion on the
//! numeric matrices. Agreement is judged normwise, relative to the largest
//! gain entry, and must be ≤ 1e-9.
//!
//! Why normwise: the roll/yaw deadbeat gain spans 4 … 1e10 at the reference
//! point (l₁ = −4 exactly, the others carry 1/(Ωh)² ≈ 1e7 and more). The
//! matrix algorithm's error is backward-stable in the norm of the problem,
//! so its small entries carry an absolute error of about ε·‖L‖ — relative
//! to themselves that is 1e-6 and worse, a statement about the conditioning
//! of the small entries, not about either algorithm. A componentwise bound
//! would test conditioning; the normwise one tests that both compute the
//! same gain. Measured (seed below, `-- --nocapture` prints it): normwise at
//! most 4e-14 on every set, componentwise up to 1.3e-9 on the roll/yaw sets.

use nalgebra::DMatrix;
use polesynth::epp::PoleBlock;
use polesynth::linalg::scalar::to_f64_nearest;
use polesynth::place::{numeric_poles, place, NumericPoles};
use polesynth::spec::{PoleSpec, Spec};
use polesynth::system::ExactSystem;
use polesynth_generated::{pitch, roll_yaw, GainError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rug::Rational;
use std::path::Path;

/// Points per pole set.
const POINTS: usize = 100;
/// Normwise relative agreement required.
const BOUND: f64 = 1e-9;

type Generated = fn(&[f64]) -> Result<Vec<f64>, GainError>;

/// What the pole set asks for, i.e. how a random point is made.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    /// Fixed poles from the spec; only the parameters vary.
    Fixed,
    /// Symbolic poles: trailing arguments.
    Poles,
    /// Characteristic-polynomial coefficients `c0, …, c_{n−1}` as trailing
    /// arguments (`z^n + c_{n−1} z^{n−1} + … + c0`).
    Charpoly,
}

struct Case {
    spec: &'static str,
    set: &'static str,
    generated: Generated,
}

macro_rules! case {
    ($spec:literal, $module:ident, $set:ident, [$($a:literal),*]) => {
        Case {
            spec: $spec,
            set: stringify!($set),
            generated: |x| {
                $module::$set($(x[$a]),*).map(|g| g.iter().flatten().copied().collect())
            },
        }
    };
}

fn cases() -> Vec<Case> {
    vec![
        case!("pitch", pitch, deadbeat, [0]),
        case!("pitch", pitch, smooth, [0]),
        case!("pitch", pitch, tunable, [0, 1, 2]),
        case!("roll_yaw", roll_yaw, deadbeat, [0, 1, 2, 3, 4]),
        case!("roll_yaw", roll_yaw, smooth, [0, 1, 2, 3, 4]),
        case!("roll_yaw", roll_yaw, tunable, [0, 1, 2, 3, 4, 5, 6, 7, 8]),
        case!("roll_yaw", roll_yaw, charpoly, [0, 1, 2, 3, 4, 5, 6, 7, 8]),
    ]
}

fn load(name: &str) -> Spec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("specs")
        .join(format!("{name}.toml"));
    Spec::load(&path).unwrap()
}

/// The parameters at `value · (1 + u)`, `u` uniform in [−0.5, 0.5], drawn in
/// f64 and taken exactly, so that both sides see the very same point.
/// Inertias must satisfy the triangle inequalities of a rigid body
/// (`Jx + Jy ≥ Jz` and its permutations); points that do not are redrawn.
fn parameters(spec: &Spec, rng: &mut ChaCha8Rng) -> Vec<(String, Rational)> {
    loop {
        let drawn: Vec<(String, f64)> = spec
            .parameters
            .iter()
            .map(|p| {
                let (_, v) = spec
                    .values
                    .iter()
                    .find(|(n, _)| n == p)
                    .expect("every parameter has a value in [values]");
                (
                    p.clone(),
                    to_f64_nearest(v) * (1.0 + rng.gen_range(-0.5..=0.5)),
                )
            })
            .collect();
        let get = |n: &str| drawn.iter().find(|(p, _)| p == n).map(|(_, v)| *v);
        if let (Some(jx), Some(jy), Some(jz)) = (get("Jx"), get("Jy"), get("Jz")) {
            if jx + jy < jz || jy + jz < jx || jz + jx < jy {
                continue;
            }
        }
        return drawn
            .into_iter()
            .map(|(n, v)| (n, Rational::from_f64(v).unwrap()))
            .collect();
    }
}

/// `n` distinct real poles `k/256`, `|k| < 256`, at least 4/256 apart:
/// dyadic, so the poles and their Vieta coefficients are exact in f64 and
/// the generated function and the matrix algorithm get the same problem.
fn random_poles(rng: &mut ChaCha8Rng, n: usize) -> Vec<Rational> {
    let mut ks: Vec<i32> = Vec::with_capacity(n);
    while ks.len() < n {
        let k = rng.gen_range(-255..=255);
        if ks.iter().all(|&j| (j - k).abs() >= 4) {
            ks.push(k);
        }
    }
    ks.into_iter().map(|k| Rational::from((k, 256))).collect()
}

/// `[c0, …, c_{n−1}]` of `Π (z − pᵢ)` (monic, Vieta).
fn vieta(poles: &[Rational]) -> Vec<Rational> {
    // Coefficients from the constant term up; starts as the polynomial 1.
    let mut c = vec![Rational::from(1)];
    for p in poles {
        let mut next = vec![Rational::new(); c.len() + 1];
        for (i, ci) in c.iter().enumerate() {
            next[i + 1] += ci;
            next[i] -= Rational::from(ci * p);
        }
        c = next;
    }
    c.pop();
    c
}

fn exact_f64(q: &Rational) -> f64 {
    let v = to_f64_nearest(q);
    assert_eq!(
        Rational::from_f64(v).unwrap(),
        *q,
        "{q} is not exact in f64"
    );
    v
}

/// `(max |a − b| / max |b|, max |a − b| / |b|)` over all entries: the
/// normwise figure the test judges by, and the componentwise one, reported
/// only (see the module comment).
fn differences(a: &[f64], b: &DMatrix<f64>) -> (f64, f64) {
    // Row-major, as the generated functions return it.
    let b: Vec<f64> = (0..b.nrows())
        .flat_map(|i| (0..b.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| b[(i, j)])
        .collect();
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (mut normwise, mut componentwise) = (0.0f64, 0.0f64);
    for (x, y) in a.iter().zip(&b) {
        let d = (x - y).abs();
        normwise = normwise.max(d / scale);
        if d > 0.0 {
            componentwise = componentwise.max(d / y.abs());
        }
    }
    (normwise, componentwise)
}

#[test]
fn generated_rust_agrees_with_the_matrix_algorithm() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_e317);
    let mut report = String::new();
    let mut failures = Vec::new();
    for case in cases() {
        let spec = load(case.spec);
        let (index, set) = spec
            .pole_sets
            .iter()
            .enumerate()
            .find(|(_, s)| s.name == case.set)
            .unwrap();
        let kind = match &set.poles {
            PoleSpec::Values(_) => Kind::Fixed,
            PoleSpec::Symbols(_) => Kind::Poles,
            PoleSpec::Coefficients { .. } => Kind::Charpoly,
        };
        let n = spec.a.len();
        let (mut worst, mut worst_at) = (0.0f64, Vec::new());
        let mut worst_componentwise = 0.0f64;
        let mut spread = (f64::INFINITY, 0.0f64);
        for _ in 0..POINTS {
            let values = parameters(&spec, &mut rng);
            let sys = ExactSystem::from_spec(&spec, &values).unwrap();
            let mut args: Vec<f64> = values.iter().map(|(_, v)| exact_f64(v)).collect();
            let poles: Vec<PoleBlock<Rational>> = match kind {
                Kind::Fixed => match numeric_poles(set, &values, index).unwrap() {
                    NumericPoles::Poles(p) => p,
                    NumericPoles::Polynomial(_) => {
                        panic!("{}: fixed cases give poles", case.set)
                    }
                    NumericPoles::Unavailable(why) => panic!("{}: {why}", case.set),
                },
                Kind::Poles => {
                    let p = random_poles(&mut rng, n);
                    args.extend(p.iter().map(exact_f64));
                    p.into_iter().map(PoleBlock::Real).collect()
                }
                Kind::Charpoly => {
                    let p = random_poles(&mut rng, n);
                    args.extend(vieta(&p).iter().map(exact_f64));
                    p.into_iter().map(PoleBlock::Real).collect()
                }
            };
            let placed = place(&sys, &poles).unwrap_or_else(|e| {
                panic!("{}_{}: place fails at {args:?}: {e}", case.spec, case.set)
            });
            let generated = (case.generated)(&args).unwrap_or_else(|e| {
                panic!(
                    "{}_{}: the generated function refuses {args:?}: {e}",
                    case.spec, case.set
                )
            });
            let (rel, componentwise) = differences(&generated, &placed.gain);
            worst_componentwise = worst_componentwise.max(componentwise);
            let magnitude = generated.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            spread = (spread.0.min(magnitude), spread.1.max(magnitude));
            if rel > worst || worst_at.is_empty() {
                worst = rel;
                worst_at = args.clone();
            }
        }
        report.push_str(&format!(
            "{}_{}: worst normwise relative difference {worst:.2e} at {worst_at:?} \
             (largest gain entry {:.1e} … {:.1e}; componentwise, not judged: \
             {worst_componentwise:.2e})\n",
            case.spec, case.set, spread.0, spread.1
        ));
        if worst > BOUND {
            failures.push(format!("{}_{}: {worst:e}", case.spec, case.set));
        }
    }
    println!("{report}");
    assert!(failures.is_empty(), "above {BOUND:e}: {failures:?}");
}

#[test]
fn vieta_is_the_expanded_product() {
    // (z − 1/2)(z + 1/4) = z² − z/4 − 1/8.
    let c = vieta(&[Rational::from((1, 2)), Rational::from((-1, 4))]);
    assert_eq!(c, vec![Rational::from((-1, 8)), Rational::from((-1, 4))]);
}
