//! The generated C compiles warning-free under the strict flags, agrees with
//! exact evaluation of the canonical formulas (relative error ≤ 1e-13 in
//! f64), is bit-identical to the generated Rust (f64 and f32), and its
//! guards return the documented codes with the output left untouched.

use polesynth::derive::{derive, DerivedGain};
use polesynth::linalg::rational::to_f64_nearest;
use polesynth::spec::Spec;
use polesynth_generated::{pitch, roll_yaw, GainError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rug::Rational;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod support;

type RustF64 = fn(&[f64]) -> Result<Vec<f64>, GainError>;
type RustF32 = fn(&[f32]) -> Result<Vec<f32>, GainError>;

/// One generated function pair, with its Rust twins.
struct Case {
    spec: &'static str,
    set: &'static str,
    nargs: usize,
    rust64: RustF64,
    rust32: RustF32,
}

macro_rules! case {
    ($spec:literal, $module:ident, $set:ident, $set32:ident, [$($a:literal),*]) => {
        Case {
            spec: $spec,
            set: stringify!($set),
            nargs: [$($a),*].len(),
            rust64: |x| $module::$set($(x[$a]),*).map(|g| g.iter().flatten().copied().collect()),
            rust32: |x| $module::$set32($(x[$a]),*).map(|g| g.iter().flatten().copied().collect()),
        }
    };
}

fn cases() -> Vec<Case> {
    vec![
        case!("pitch", pitch, deadbeat, deadbeat_f32, [0]),
        case!("pitch", pitch, smooth, smooth_f32, [0]),
        case!("pitch", pitch, tunable, tunable_f32, [0, 1, 2]),
        case!(
            "roll_yaw",
            roll_yaw,
            deadbeat,
            deadbeat_f32,
            [0, 1, 2, 3, 4]
        ),
        case!("roll_yaw", roll_yaw, smooth, smooth_f32, [0, 1, 2, 3, 4]),
        case!(
            "roll_yaw",
            roll_yaw,
            tunable,
            tunable_f32,
            [0, 1, 2, 3, 4, 5, 6, 7, 8]
        ),
        case!(
            "roll_yaw",
            roll_yaw,
            charpoly,
            charpoly_f32,
            [0, 1, 2, 3, 4, 5, 6, 7, 8]
        ),
    ]
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn derived(case: &Case) -> (Spec, DerivedGain) {
    let spec = Spec::load(&root().join("specs").join(format!("{}.toml", case.spec))).unwrap();
    let i = spec
        .pole_sets
        .iter()
        .position(|s| s.name == case.set)
        .unwrap();
    let g = derive(&spec, i).unwrap();
    (spec, g)
}

/// A harness reading `index bits…` lines (f64 functions: indices 0..k,
/// f32: k..2k) and printing `code bits…` with the gain array prefilled with
/// a sentinel, so that "left untouched" is visible.
fn harness_source(cases: &[Case], sizes: &[usize]) -> String {
    let mut s = String::from(
        "#include <stdio.h>\n#include <string.h>\n#include <stdint.h>\n\
         #include \"pitch.h\"\n#include \"roll_yaw.h\"\n\n\
         int main(void)\n{\n    int k;\n    while (scanf(\"%d\", &k) == 1) {\n\
         \x20       uint64_t a[16];\n        double d[16];\n        float f[16];\n\
         \x20       double gd[64];\n        float gf[64];\n        int i, rc = 0, n = 0;\n\
         \x20       for (i = 0; i < 64; i++) { uint64_t s = 0x7ff4dead7ff4deadULL; uint32_t sf = 0x7fa0deadU; memcpy(&gd[i], &s, 8); memcpy(&gf[i], &sf, 4); }\n",
    );
    let k = cases.len();
    s.push_str("        switch (k % 1000) {\n");
    for (j, c) in cases.iter().enumerate() {
        let args64: Vec<String> = (0..c.nargs).map(|i| format!("d[{i}]")).collect();
        let args32: Vec<String> = (0..c.nargs).map(|i| format!("f[{i}]")).collect();
        s.push_str(&format!(
            "        case {j}: n = {n}; for (i = 0; i < {na}; i++) {{ if (scanf(\"%llx\", (unsigned long long *)&a[i]) != 1) return 1; memcpy(&d[i], &a[i], 8); }}\n\
             \x20           rc = {f}_{set}({a64}, gd); break;\n\
             \x20       case {j32}: n = {n}; for (i = 0; i < {na}; i++) {{ uint32_t b; if (scanf(\"%llx\", (unsigned long long *)&a[i]) != 1) return 1; b = (uint32_t)a[i]; memcpy(&f[i], &b, 4); }}\n\
             \x20           rc = {f}_{set}_f32({a32}, gf); break;\n",
            n = sizes[j],
            na = c.nargs,
            f = c.spec,
            set = c.set,
            a64 = args64.join(", "),
            a32 = args32.join(", "),
            j32 = j + k,
        ));
    }
    s.push_str(&format!(
        "        default: return 2;\n        }}\n        printf(\"%d\", rc);\n\
         \x20       for (i = 0; i < n; i++) {{\n            if (k < {k}) {{ uint64_t b; memcpy(&b, &gd[i], 8); printf(\" %llx\", (unsigned long long)b); }}\n\
         \x20           else {{ uint32_t b; memcpy(&b, &gf[i], 4); printf(\" %x\", (unsigned)b); }}\n        }}\n\
         \x20       printf(\"\\n\");\n    }}\n    return 0;\n}}\n"
    ));
    s
}

/// Compiles the generated C (strict flags) with the harness, once.
fn harness() -> &'static PathBuf {
    static EXE: OnceLock<PathBuf> = OnceLock::new();
    EXE.get_or_init(|| {
        let cs = cases();
        let sizes: Vec<usize> = cs
            .iter()
            .map(|c| derived(c).1.gain.iter().flatten().count())
            .collect();
        support::build_harness("emit_c", &harness_source(&cs, &sizes))
    })
}

/// Runs the harness on `(function index, argument bits)` calls.
fn run(calls: &[(usize, Vec<u64>)]) -> Vec<(i32, Vec<u64>)> {
    support::run_harness(harness(), calls)
}

const SENTINEL64: u64 = 0x7ff4dead7ff4dead;
const SENTINEL32: u64 = 0x7fa0dead;

/// A physically plausible point for a case: the paper's inertias ±30 %,
/// orbital rates and steps around the reference, poles inside the unit
/// disc, and charpoly coefficients from such poles.
fn plausible(case: &Case, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut poles = || -> [f64; 4] { std::array::from_fn(|_| rng.gen_range(-0.9..0.9)) };
    let p = poles();
    let mut x = match case.spec {
        "pitch" => vec![0.0],
        _ => vec![0.0; 5],
    };
    let mut rng2 = ChaCha8Rng::seed_from_u64(p[0].to_bits());
    if case.spec == "pitch" {
        x[0] = rng2.gen_range(0.05..2.0);
    } else {
        x[0] = 77521.0 * rng2.gen_range(0.7..1.3);
        x[1] = 274021.0 * rng2.gen_range(0.7..1.3);
        x[2] = 238845.0 * rng2.gen_range(0.7..1.3);
        x[3] = 0.00113 * rng2.gen_range(0.5..2.0);
        x[4] = rng2.gen_range(0.1..1.0);
    }
    let extra = case.nargs - x.len();
    if case.set == "charpoly" {
        // z^4 + c3 z^3 + c2 z^2 + c1 z + c0 = Π (z − p_i).
        let e1 = p.iter().sum::<f64>();
        let e2 = p[0] * p[1] + p[0] * p[2] + p[0] * p[3] + p[1] * p[2] + p[1] * p[3] + p[2] * p[3];
        let e3 = p[0] * p[1] * p[2] + p[0] * p[1] * p[3] + p[0] * p[2] * p[3] + p[1] * p[2] * p[3];
        let e4 = p[0] * p[1] * p[2] * p[3];
        x.extend([e4, -e3, e2, -e1]);
    } else {
        x.extend(&p[..extra]);
    }
    x
}

fn exact(g: &DerivedGain, x: &[f64]) -> Vec<Rational> {
    let q: Vec<Rational> = x.iter().map(|v| Rational::from_f64(*v).unwrap()).collect();
    g.gain
        .iter()
        .flatten()
        .map(|r| r.eval_rational(&q).unwrap())
        .collect()
}

fn ulps(a: f64, b: f64) -> u64 {
    let key = |x: f64| {
        let b = x.to_bits() as i64;
        if b < 0 {
            i64::MIN - b
        } else {
            b
        }
    };
    key(a).abs_diff(key(b))
}

#[test]
fn c_matches_exact_formulas_and_rust_bit_for_bit() {
    let cs = cases();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut report = String::new();
    let mut worst = Vec::new();
    for (k, case) in cs.iter().enumerate() {
        let (_, g) = derived(case);
        let points: Vec<Vec<f64>> = (0..1000).map(|_| plausible(case, &mut rng)).collect();
        let calls: Vec<(usize, Vec<u64>)> = points
            .iter()
            .map(|x| (k, x.iter().map(|v| v.to_bits()).collect()))
            .collect();
        let calls32: Vec<(usize, Vec<u64>)> = points
            .iter()
            .map(|x| {
                (
                    k + cs.len(),
                    x.iter().map(|v| (*v as f32).to_bits() as u64).collect(),
                )
            })
            .collect();
        let c64 = run(&calls);
        let c32 = run(&calls32);
        let (mut worst_rel, mut worst_ulps) = (0.0f64, 0u64);
        for (i, x) in points.iter().enumerate() {
            let (rc, bits) = &c64[i];
            assert_eq!(*rc, 0, "{} {} at {x:?}", case.spec, case.set);
            let rust = (case.rust64)(x).unwrap();
            let rust_bits: Vec<u64> = rust.iter().map(|v| v.to_bits()).collect();
            assert_eq!(
                bits, &rust_bits,
                "C and Rust differ: {} {} at {x:?}",
                case.spec, case.set
            );
            for (c, e) in rust.iter().zip(exact(&g, x)) {
                let e64 = to_f64_nearest(&e);
                let rel = if e == 0 {
                    c.abs()
                } else {
                    ((Rational::from_f64(*c).unwrap() - &e) / e.clone())
                        .abs()
                        .to_f64()
                };
                worst_rel = worst_rel.max(rel);
                worst_ulps = worst_ulps.max(ulps(*c, e64));
            }
            let x32: Vec<f32> = x.iter().map(|v| *v as f32).collect();
            let (rc32, bits32) = &c32[i];
            match (case.rust32)(&x32) {
                Ok(r) => {
                    assert_eq!(*rc32, 0);
                    let rb: Vec<u64> = r.iter().map(|v| v.to_bits() as u64).collect();
                    assert_eq!(
                        bits32, &rb,
                        "C and Rust f32 differ: {} {}",
                        case.spec, case.set
                    );
                }
                Err(e) => assert_eq!(*rc32, e.code()),
            }
        }
        report.push_str(&format!(
            "{}_{}: worst relative error {worst_rel:.3e}, {worst_ulps} ulps\n",
            case.spec, case.set
        ));
        worst.push((format!("{}_{}", case.spec, case.set), worst_rel));
    }
    println!("{report}");
    for (name, rel) in worst {
        // Every function is within 1e-13 (the worst is roll_yaw_charpoly at
        // 8e-15, whose inputs are the coefficients themselves). roll_yaw
        // tunable measured 1.2e-13 while its poles went through e_k(p),
        // which cancels for mixed-sign poles although the gain's condition
        // number is ~30; the IR now expands at z = 1 (e_k(1 − p), sums of
        // positive terms) and measures 7.6e-16.
        let bound = 1e-13;
        assert!(rel <= bound, "{name}: {rel:e}");
    }
}

#[test]
fn guards_return_their_codes_and_leave_the_output_untouched() {
    let cs = cases();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (k, case) in cs.iter().enumerate() {
        let (_, g) = derived(case);
        let base = plausible(case, &mut rng);
        let mut calls: Vec<(usize, Vec<f64>, i32)> = Vec::new();
        // Non-finite inputs, each argument in turn.
        for i in 0..case.nargs {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut x = base.clone();
                x[i] = bad;
                calls.push((k, x, -1));
            }
        }
        // Points exactly on each condition: solve a variable of degree one,
        // on integer-valued points so the solution is exact in f64.
        for (ci, c) in g.conditions.iter().enumerate() {
            let f = &c.factor;
            let var = (0..g.arguments.len())
                .find(|&v| f.degree(v) == Some(1))
                .unwrap();
            let mut x: Vec<f64> = base.iter().map(|v| v.round().max(1.0)).collect();
            let q: Vec<Rational> = x.iter().map(|v| Rational::from_f64(*v).unwrap()).collect();
            let coeffs = f.coefficients_in(var);
            let rest = |d: u32| {
                coeffs
                    .iter()
                    .find(|(e, _)| *e == d)
                    .map_or(Rational::new(), |(_, p)| p.eval_rational(&q).unwrap())
            };
            let (a, b) = (rest(1), rest(0));
            let sol = (-b) / a;
            let v = to_f64_nearest(&sol);
            assert_eq!(Rational::from_f64(v).unwrap(), sol);
            x[var] = v;
            assert_eq!(
                f.eval_rational(
                    &x.iter()
                        .map(|v| Rational::from_f64(*v).unwrap())
                        .collect::<Vec<_>>()
                )
                .unwrap(),
                0
            );
            // An earlier condition may vanish as well (e.g. a variable set
            // to zero): the first failing one is reported.
            let first = g.conditions.iter().position(|c| {
                c.factor
                    .eval_rational(
                        &x.iter()
                            .map(|v| Rational::from_f64(*v).unwrap())
                            .collect::<Vec<_>>(),
                    )
                    .unwrap()
                    == 0
            });
            calls.push((k, x, -2 - first.unwrap_or(ci) as i32));
        }
        let plain: Vec<(usize, Vec<u64>)> = calls
            .iter()
            .map(|(k, x, _)| (*k, x.iter().map(|v| v.to_bits()).collect()))
            .collect();
        for ((_, x, want), (rc, bits)) in calls.iter().zip(run(&plain)) {
            assert_eq!(rc, *want, "{} {} at {x:?}", case.spec, case.set);
            assert!(bits.iter().all(|&b| b == SENTINEL64), "output touched");
            let rust = (case.rust64)(x).unwrap_err();
            assert_eq!(rust.code(), *want);
        }
        let f32calls: Vec<(usize, Vec<u64>)> = calls
            .iter()
            .map(|(k, x, _)| {
                (
                    *k + cs.len(),
                    x.iter().map(|v| (*v as f32).to_bits() as u64).collect(),
                )
            })
            .collect();
        for ((_, x, want), (rc, bits)) in calls.iter().zip(run(&f32calls)) {
            assert_eq!(rc, *want, "f32 {} {} at {x:?}", case.spec, case.set);
            assert!(bits.iter().all(|&b| b == SENTINEL32), "f32 output touched");
        }
    }
}

#[test]
fn random_bit_patterns_never_write_nan_or_infinity() {
    let cs = cases();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for (k, case) in cs.iter().enumerate() {
        let calls: Vec<(usize, Vec<u64>)> = (0..100_000 / cs.len())
            .map(|_| {
                let args = (0..case.nargs)
                    .map(|_| {
                        // Mix arbitrary bit patterns with plausible magnitudes.
                        if rng.gen_bool(0.5) {
                            rng.gen::<u64>()
                        } else {
                            (rng.gen_range(-1e6..1e6f64) * 10f64.powi(rng.gen_range(-30..30)))
                                .to_bits()
                        }
                    })
                    .collect();
                (k, args)
            })
            .collect();
        for ((_, args), (rc, bits)) in calls.iter().zip(run(&calls)) {
            let x: Vec<f64> = args.iter().map(|b| f64::from_bits(*b)).collect();
            match (case.rust64)(&x) {
                Ok(g) => {
                    assert_eq!(rc, 0);
                    assert!(g.iter().all(|v| v.is_finite()));
                    assert_eq!(bits, g.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
                }
                Err(e) => {
                    assert_eq!(rc, e.code());
                    assert!(bits.iter().all(|&b| b == SENTINEL64));
                }
            }
        }
    }
}

/// Sweep sizes: `POLESYNTH_SWEEP_N` inputs per generated function and
/// precision (default 20 000 for CI; the full run of `docs/reliability.md`
/// uses 1 000 000), and one exact comparison every
/// `POLESYNTH_SWEEP_EXACT_EVERY` accepted inputs (default 10).
fn sweep_sizes() -> (usize, usize) {
    let get = |k: &str, d: usize| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    (
        get("POLESYNTH_SWEEP_N", 20_000),
        get("POLESYNTH_SWEEP_EXACT_EVERY", 10).max(1),
    )
}

/// One hostile argument: special values (NaN, ±∞, ±0, subnormals, the
/// extremes of the format), arbitrary bit patterns, plausible values
/// scaled by up to 10^±300, or plausible values as they are.
fn hostile_arg(rng: &mut ChaCha8Rng, plausible: f64) -> f64 {
    const SPECIAL: [f64; 14] = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -0.0,
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        f64::MAX,
        f64::MIN,
        f64::EPSILON,
        1e-300,
        -1e300,
        1e150,
        -1e-150,
    ];
    match rng.gen_range(0..10) {
        0 | 1 => SPECIAL[rng.gen_range(0..SPECIAL.len())],
        // A subnormal: exponent field zero, random mantissa and sign.
        2 => f64::from_bits((rng.gen::<u64>() & 0x800f_ffff_ffff_ffff) | 1),
        3 | 4 => f64::from_bits(rng.gen()),
        5 | 6 => plausible * 10f64.powi(rng.gen_range(-300..=300)),
        _ => plausible,
    }
}

/// A point on (or a few ulps off) condition `ci`: a variable of degree one
/// in the factor is solved for exactly at the other coordinates and rounded
/// to the nearest double, then moved by 0, ±1 or ±2^j ulps.
fn near_condition(g: &DerivedGain, ci: usize, base: &[f64], rng: &mut ChaCha8Rng) -> Vec<f64> {
    let f = &g.conditions[ci].factor;
    let mut x = base.to_vec();
    let Some(var) = (0..g.arguments.len()).find(|&v| f.degree(v) == Some(1)) else {
        return x;
    };
    let q: Vec<Rational> = x.iter().map(|v| Rational::from_f64(*v).unwrap()).collect();
    let coeffs = f.coefficients_in(var);
    let part = |d: u32| {
        coeffs
            .iter()
            .find(|(e, _)| *e == d)
            .map_or(Rational::new(), |(_, p)| p.eval_rational(&q).unwrap())
    };
    let (a, b) = (part(1), part(0));
    if a == 0 {
        return x;
    }
    let sol = to_f64_nearest(&(-b / a));
    let steps: i64 = match rng.gen_range(0..4) {
        0 => 0,
        1 => rng.gen_range(-2..=2),
        _ => {
            let s = 1i64 << rng.gen_range(0..40);
            if rng.gen_bool(0.5) {
                s
            } else {
                -s
            }
        }
    };
    if sol.is_finite() && sol != 0.0 {
        let bits = sol.to_bits() as i64 + steps;
        x[var] = f64::from_bits(bits as u64);
    } else {
        x[var] = sol;
    }
    x
}

/// What the a-priori error bound of one gain entry N/D needs (see the
/// sweep test's comment).
/// A polynomial as `(exponents, coefficient)` terms.
type Terms = Vec<(Vec<u32>, Rational)>;

struct EntryBound {
    num: Terms,
    den: Terms,
    den_factors: Vec<(Terms, u32)>,
    content: Rational,
    /// t + d of numerator and denominator: the length of the longest chain
    /// of roundings in a sum-of-products evaluation.
    chain: f64,
}

fn abs_and_value(terms: &[(Vec<u32>, Rational)], q: &[Rational]) -> (Rational, Rational) {
    let (mut abs, mut val) = (Rational::new(), Rational::new());
    for (e, c) in terms {
        let mut t = c.clone();
        for (x, k) in q.iter().zip(e) {
            if *k > 0 {
                t *= polesynth::algebra::expr::rational_pow(x, *k as i32);
            }
        }
        abs += Rational::from(t.abs_ref());
        val += t;
    }
    (abs, val)
}

impl EntryBound {
    fn new(r: &polesynth::algebra::RationalFunction) -> EntryBound {
        let degree = |p: &polesynth::algebra::Poly| f64::from(p.total_degree().unwrap_or(0));
        let (_, factors) = polesynth::derive::form::factor_multiplicities(r.denom());
        EntryBound {
            num: r.numer().terms(),
            den: r.denom().terms(),
            den_factors: factors.iter().map(|(f, e)| (f.terms(), *e)).collect(),
            content: r.content().clone(),
            chain: (r.numer().nterms() + r.denom().nterms()) as f64
                + degree(r.numer())
                + degree(r.denom()),
        }
    }

    /// (exact value, magnitude M = |c|·Σ|N terms|/|D| + |value|·D̃/|D|),
    /// with D̃ the larger of Σ|D terms| and Π (Σ|factor terms|)^e — the
    /// printed form may evaluate D through its factors.
    fn at(&self, q: &[Rational]) -> Option<(Rational, Rational)> {
        let (na, nv) = abs_and_value(&self.num, q);
        let (da, dv) = abs_and_value(&self.den, q);
        if dv == 0 {
            return None;
        }
        let mut fa = Rational::from(1);
        for (f, e) in &self.den_factors {
            let (a, _) = abs_and_value(f, q);
            fa *= polesynth::algebra::expr::rational_pow(&a, *e as i32);
        }
        let dt = if fa > da { fa } else { da };
        let value = Rational::from(&self.content * &nv) / &dv;
        let dabs = Rational::from(dv.abs_ref());
        let m = Rational::from(self.content.abs_ref()) * na / &dabs
            + Rational::from(value.abs_ref()) * dt / dabs;
        Some((value, m))
    }
}

/// The robustness sweep: every generated function, in C and in Rust, on
/// hostile inputs — NaN, ±∞, ±0, subnormals, the format's extremes,
/// arbitrary bit patterns, magnitudes 10^±300 and points on or a few ulps
/// off each validity condition:
///
/// * the return code is documented: 0, −1 or −(2 + i) for a condition i;
/// * C and Rust agree (code, and the bits of every entry in f64 and f32);
/// * success writes only finite entries; a rejection leaves the sentinel
///   in every entry (output untouched);
/// * on success the result agrees with exact (rug) evaluation of the
///   canonical formula at the exact input: |computed − exact| ≤ K·u·M,
///   u = 2^-53 (2^-24 for f32), M the magnitude of `EntryBound::at` and
///   K = 16·(t + d + 2) with t + d the terms plus degrees of numerator and
///   denominator: the first-order bound of a sum-of-products evaluation
///   is (t + d)·u·M, and 16 covers the constants' rounding and the shared
///   subexpressions of the emitted DAG. Results in the subnormal range
///   (below 2^-1022, resp. 2^-126) are held to an absolute 2^-1074·K
///   (2^-149·K) in addition, the spacing there.
#[test]
fn sweep_hostile_inputs_documented_codes_finite_outputs_exact_agreement() {
    let (n, exact_every) = sweep_sizes();
    let cs = cases();
    let mut report = String::new();
    for (k, case) in cs.iter().enumerate() {
        let (_, g) = derived(case);
        let ncond = g.conditions.len() as i32;
        let bounds: Vec<EntryBound> = g.gain.iter().flatten().map(EntryBound::new).collect();
        let documented = |rc: i32| rc == 0 || rc == -1 || (-1 - ncond..=-2).contains(&rc);
        let mut rng = ChaCha8Rng::seed_from_u64(0x5eed + k as u64);
        for single in [false, true] {
            let (u, tiny) = if single {
                (2f64.powi(-24), 2f64.powi(-149))
            } else {
                (2f64.powi(-53), f64::from_bits(1))
            };
            let mut codes: std::collections::BTreeMap<i32, usize> = Default::default();
            let (mut checked, mut worst) = (0usize, 0f64);
            let (mut physical_ok, mut accepted_hostile) = (0usize, 0usize);
            let (mut hostile_over, mut hostile_worst) = (0usize, 0f64);
            let mut hostile_example = String::new();
            let chunk = 50_000;
            let mut done = 0;
            while done < n {
                let m = chunk.min(n - done);
                done += m;
                // (point, whether it lies in the physical range: plausible
                // or moved onto a condition; only there is accuracy claimed)
                let tagged: Vec<(Vec<f64>, bool)> = (0..m)
                    .map(|_| {
                        let base = plausible(case, &mut rng);
                        match rng.gen_range(0..8) {
                            0 | 1 if ncond > 0 => {
                                let ci = rng.gen_range(0..ncond as usize);
                                (near_condition(&g, ci, &base, &mut rng), true)
                            }
                            2 => (base, true),
                            _ => {
                                let x: Vec<f64> =
                                    base.iter().map(|&p| hostile_arg(&mut rng, p)).collect();
                                let physical = x == base;
                                (x, physical)
                            }
                        }
                    })
                    .collect();
                let points: Vec<Vec<f64>> = tagged.iter().map(|(x, _)| x.clone()).collect();
                let calls: Vec<(usize, Vec<u64>)> = points
                    .iter()
                    .map(|x| {
                        if single {
                            (
                                k + cs.len(),
                                x.iter().map(|v| u64::from((*v as f32).to_bits())).collect(),
                            )
                        } else {
                            (k, x.iter().map(|v| v.to_bits()).collect())
                        }
                    })
                    .collect();
                for ((x, physical), (rc, bits)) in tagged.iter().zip(run(&calls)) {
                    *codes.entry(rc).or_default() += 1;
                    assert!(
                        documented(rc),
                        "{}_{}: undocumented code {rc}",
                        case.spec,
                        case.set
                    );
                    let (rust_rc, rust_bits, values): (i32, Vec<u64>, Vec<f64>) = if single {
                        let x32: Vec<f32> = x.iter().map(|v| *v as f32).collect();
                        match (case.rust32)(&x32) {
                            Ok(r) => (
                                0,
                                r.iter().map(|v| u64::from(v.to_bits())).collect(),
                                r.iter().map(|v| f64::from(*v)).collect(),
                            ),
                            Err(e) => (e.code(), Vec::new(), Vec::new()),
                        }
                    } else {
                        match (case.rust64)(x) {
                            Ok(r) => (0, r.iter().map(|v| v.to_bits()).collect(), r),
                            Err(e) => (e.code(), Vec::new(), Vec::new()),
                        }
                    };
                    assert_eq!(
                        rc, rust_rc,
                        "{}_{} C/Rust codes at {x:?}",
                        case.spec, case.set
                    );
                    if rc != 0 {
                        let sentinel = if single { SENTINEL32 } else { SENTINEL64 };
                        assert!(
                            bits.iter().all(|&b| b == sentinel),
                            "output touched at {x:?}"
                        );
                        continue;
                    }
                    assert_eq!(
                        bits, rust_bits,
                        "{}_{} C/Rust bits at {x:?}",
                        case.spec, case.set
                    );
                    assert!(
                        values.iter().all(|v| v.is_finite()),
                        "non-finite written at {x:?}"
                    );
                    let q: Vec<Rational> = if single {
                        x.iter()
                            .map(|v| Rational::from_f64(f64::from(*v as f32)).unwrap())
                            .collect()
                    } else {
                        x.iter().map(|v| Rational::from_f64(*v).unwrap()).collect()
                    };
                    if !physical {
                        // Outside the physical range only finiteness and
                        // the codes are claimed; the accuracy is measured
                        // and reported (docs/reliability.md).
                        accepted_hostile += 1;
                        if (accepted_hostile - 1) % exact_every == 0 {
                            for (b, c) in bounds.iter().zip(&values) {
                                if let Some((exact, mag)) = b.at(&q) {
                                    let err =
                                        (Rational::from_f64(*c).unwrap() - exact).abs().to_f64();
                                    let r = err / (u * mag.to_f64() + tiny) / (b.chain + 2.0);
                                    if r > 16.0 {
                                        hostile_over += 1;
                                        if r > hostile_worst {
                                            hostile_worst = r;
                                            hostile_example = format!("{x:?}");
                                        }
                                    }
                                }
                            }
                        }
                        continue;
                    }
                    physical_ok += 1;
                    if (physical_ok - 1) % exact_every != 0 {
                        continue;
                    }
                    for (b, c) in bounds.iter().zip(&values) {
                        let Some((exact, mag)) = b.at(&q) else {
                            panic!(
                                "{}_{}: accepted a point where D = 0: {x:?}",
                                case.spec, case.set
                            );
                        };
                        let err = (Rational::from_f64(*c).unwrap() - exact).abs().to_f64();
                        let kk = 16.0 * (b.chain + 2.0);
                        let allowed = kk * u * mag.to_f64() + kk * tiny;
                        assert!(
                            err <= allowed,
                            "{}_{}{}: error {err:e} > {allowed:e} at {x:?}",
                            case.spec,
                            case.set,
                            if single { "_f32" } else { "" }
                        );
                        let scale = u * mag.to_f64() + tiny;
                        worst = worst.max(err / scale / (b.chain + 2.0));
                    }
                    checked += 1;
                }
            }
            report.push_str(&format!(
                "{}_{}{}: {n} inputs, codes {codes:?}; accepted: {physical_ok} in range \
                 ({checked} compared exactly, worst error {worst:.3} × (t+d+2)·u·M), \
                 {accepted_hostile} outside it ({hostile_over} sampled entries over the bound, \
                 worst {hostile_worst:.1e} at {hostile_example})\n",
                case.spec,
                case.set,
                if single { "_f32" } else { "" }
            ));
        }
    }
    println!("{report}");
}
