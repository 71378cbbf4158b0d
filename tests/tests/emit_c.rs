//! The generated C compiles warning-free under the strict flags, agrees with
//! exact evaluation of the canonical formulas (relative error ≤ 1e-13 in
//! f64 at physical inputs), is bit-identical to the generated Rust (f64 and
//! f32), its guards return the documented codes with the output left
//! untouched, and every call that returns 0 — on hostile inputs, on the
//! findings that motivated the contract and under an adversarial search —
//! meets the accuracy contract of `docs/accuracy.md` against exact rug
//! evaluation.

use polesynth::derive::{derive, DerivedGain};
use polesynth::linalg::scalar::to_f64_nearest;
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
         #include \"pitch.h\"\n#include \"roll_yaw.h\"\n\n",
    );
    s.push_str(support::HARNESS_MODE_C);
    s.push_str(
        "\nint main(int argc, char **argv)\n{\n    int k;\n\
         \x20   if (harness_mode(argc, argv)) return 3;\n    while (scanf(\"%d\", &k) == 1) {\n\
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
    EXE.get_or_init(|| support::build_harness("emit_c", &harness_for_every_case()))
}

/// The harness source for [`cases`], the gain sizes read off the derivations.
fn harness_for_every_case() -> String {
    let cs = cases();
    let sizes: Vec<usize> = cs
        .iter()
        .map(|c| derived(c).1.gain.iter().flatten().count())
        .collect();
    harness_source(&cs, &sizes)
}

/// Runs the harness on `(function index, argument bits)` calls.
fn run(calls: &[(usize, Vec<u64>)]) -> Vec<(i32, Vec<u64>)> {
    support::run_harness_with(&support::HOST, harness(), calls)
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
    let mut unit_codes = std::collections::BTreeMap::new();
    for (k, case) in cs.iter().enumerate() {
        let (_, g) = derived(case);
        // The unit-wide code of each condition factor (the same number in
        // every function of the unit that tests it).
        let codes = unit_codes
            .entry(case.spec)
            .or_insert_with(|| support::condition_codes(case.spec))
            .clone();
        let program = polesynth::derive::lowering::program(&derived(case).0, &g).unwrap();
        let code_of = |ci: usize| {
            let text = &program.guards[ci].text;
            codes.iter().find(|(f, _)| f == text).unwrap().1
        };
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
            calls.push((k, x, code_of(first.unwrap_or(ci))));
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
    if x.iter().any(|v| !v.is_finite()) {
        return x;
    }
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

/// ε of the contract stated in every header: 2^-34 (f64), 2^-10 (f32).
fn eps(single: bool) -> Rational {
    let bits = if single { 10 } else { 34 };
    Rational::from((1, rug::Integer::from(1) << bits))
}

/// The documented return codes of a function whose conditions have the
/// unit codes `conditions`: success, a non-finite input, an overflow, one
/// of its conditions or an unproved accuracy.
fn documented(rc: i32, conditions: &[i32]) -> bool {
    rc == 0 || rc == -1 || rc == -2 || rc == INACCURATE || conditions.contains(&rc)
}

/// The unit codes of the conditions of `case`'s function, in its order.
fn condition_codes(case: &Case) -> Vec<i32> {
    static CODES: OnceLock<std::sync::Mutex<std::collections::BTreeMap<String, Vec<i32>>>> =
        OnceLock::new();
    let key = format!("{}/{}", case.spec, case.set);
    let mut map = CODES.get_or_init(Default::default).lock().unwrap();
    map.entry(key)
        .or_insert_with(|| {
            let (spec, g) = derived(case);
            let unit = support::condition_codes(case.spec);
            let program = polesynth::derive::lowering::program(&spec, &g).unwrap();
            program
                .guards
                .iter()
                .map(|gd| unit.iter().find(|(f, _)| *f == gd.text).unwrap().1)
                .collect()
        })
        .clone()
}

/// The accuracy-not-guaranteed code of the headers.
const INACCURATE: i32 = -32767;

/// `(max_i |v_i − g_i|, max_i |g_i|)` against the exact gain `g` of the
/// formula at the exact inputs `q`; `None` where a denominator vanishes.
fn normwise(exact: &[Rational], values: &[f64]) -> (Rational, Rational) {
    let mut err = Rational::new();
    let mut size = Rational::new();
    for (e, v) in exact.iter().zip(values) {
        let d = (Rational::from_f64(*v).unwrap() - e).abs();
        if d > err {
            err = d;
        }
        let a = Rational::from(e.abs_ref());
        if a > size {
            size = a;
        }
    }
    (err, size)
}

/// Asserts the contract on an accepted call: `max |v − g| ≤ ε max |g|`,
/// exactly in the rationals; returns the ratio for the report.
fn assert_contract(
    what: &str,
    exact: Option<Vec<Rational>>,
    values: &[f64],
    single: bool,
    x: &[f64],
) -> f64 {
    let Some(exact) = exact else {
        panic!("{what}: returned 0 where a denominator of the formula vanishes: {x:?}");
    };
    let (err, size) = normwise(&exact, values);
    let bound = Rational::from(&size * &eps(single));
    assert!(
        err <= bound,
        "{what}: normwise error {:e} > eps * max|g| = {:e} at {x:?}",
        err.to_f64(),
        bound.to_f64()
    );
    if size == 0 {
        0.0
    } else {
        (err / size).to_f64()
    }
}

/// The exact gain of the canonical formula at `q`; `None` where a
/// denominator vanishes.
fn exact_at(g: &DerivedGain, q: &[Rational]) -> Option<Vec<Rational>> {
    g.gain
        .iter()
        .flatten()
        .map(|r| {
            if r.denom().eval_rational(q).ok()? == 0 {
                return None;
            }
            r.eval_rational(q).ok()
        })
        .collect()
}

/// The exact inputs of a call: the doubles, or the floats they round to.
fn exact_inputs(x: &[f64], single: bool) -> Vec<Rational> {
    x.iter()
        .map(|v| {
            let v = if single { f64::from(*v as f32) } else { *v };
            Rational::from_f64(v).unwrap()
        })
        .collect()
}

/// The harness line for function `k` at `x`: the f64 function's index and
/// bits, or the f32 twin's (index shifted by the number of cases, `x`
/// rounded to binary32).
fn harness_call(cs: &[Case], k: usize, x: &[f64], single: bool) -> (usize, Vec<u64>) {
    if single {
        (
            k + cs.len(),
            x.iter().map(|v| u64::from((*v as f32).to_bits())).collect(),
        )
    } else {
        (k, x.iter().map(|v| v.to_bits()).collect())
    }
}

/// Calls the C (f64 or f32) and Rust versions of `case` at `points`, and
/// checks, for every call: a documented code, the same code and bits in C
/// and Rust, nothing written on a rejection and, on return 0, only finite
/// values. Returns `(code, values)` per point.
fn call_both(
    cs: &[Case],
    k: usize,
    points: &[Vec<f64>],
    single: bool,
    ncond: i32,
) -> Vec<(i32, Vec<f64>)> {
    let case = &cs[k];
    let conditions = condition_codes(case);
    assert_eq!(conditions.len(), ncond as usize);
    let calls: Vec<(usize, Vec<u64>)> = points
        .iter()
        .map(|x| harness_call(cs, k, x, single))
        .collect();
    let mut out = Vec::with_capacity(points.len());
    for (x, (rc, bits)) in points.iter().zip(run(&calls)) {
        let name = format!(
            "{}_{}{}",
            case.spec,
            case.set,
            if single { "_f32" } else { "" }
        );
        assert!(
            documented(rc, &conditions),
            "{name}: undocumented code {rc}"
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
        assert_eq!(rc, rust_rc, "{name}: C/Rust codes at {x:?}");
        if rc != 0 {
            let sentinel = if single { SENTINEL32 } else { SENTINEL64 };
            assert!(
                bits.iter().all(|&b| b == sentinel),
                "{name}: output touched at {x:?}"
            );
        } else {
            assert_eq!(bits, rust_bits, "{name}: C/Rust bits at {x:?}");
            assert!(
                values.iter().all(|v| v.is_finite()),
                "{name}: non-finite written at {x:?}"
            );
        }
        out.push((rc, values));
    }
    out
}

/// One point of the hostile sweep: on or near a validity condition, a
/// plausible point, or a plausible point with hostile arguments; `true`
/// when the point is plausible as drawn.
fn sweep_point(case: &Case, g: &DerivedGain, rng: &mut ChaCha8Rng) -> (Vec<f64>, bool) {
    let ncond = g.conditions.len();
    let base = plausible(case, rng);
    match rng.gen_range(0..8) {
        0 | 1 if ncond > 0 => {
            let ci = rng.gen_range(0..ncond);
            (near_condition(g, ci, &base, rng), false)
        }
        2 => (base, true),
        _ => {
            let x: Vec<f64> = base.iter().map(|&p| hostile_arg(rng, p)).collect();
            let plain = x == base;
            (x, plain)
        }
    }
}

/// Every generated gain function, in C and in Rust, f64 and f32, on
/// hostile inputs — NaN, ±∞, ±0, subnormals, the format's extremes,
/// arbitrary bit patterns, magnitudes 10^±300 and points on or a few ulps
/// off each validity condition:
///
/// * the return code is documented: 0, −1, −(2 + i) for a condition i, or
///   the inaccurate code;
/// * C and Rust agree (code, and the bits of every entry);
/// * success writes only finite entries; a rejection leaves the sentinel
///   in every entry (output untouched);
/// * **the contract**: on every accepted call (every
///   `POLESYNTH_SWEEP_EXACT_EVERY`-th, default every tenth), the normwise
///   error against exact (rug) evaluation of the canonical formula at the
///   exact inputs is at most ε · max|g|, whatever the input.
#[test]
fn sweep_hostile_inputs_documented_codes_and_the_contract() {
    let (n, exact_every) = sweep_sizes();
    let cs = cases();
    let mut report = String::new();
    for (k, case) in cs.iter().enumerate() {
        let (_, g) = derived(case);
        let ncond = g.conditions.len() as i32;
        let mut rng = ChaCha8Rng::seed_from_u64(0x5eed + k as u64);
        for single in [false, true] {
            let mut codes: std::collections::BTreeMap<i32, usize> = Default::default();
            let (mut accepted, mut checked, mut worst) = (0usize, 0usize, 0f64);
            let (mut physical, mut physical_ok) = (0usize, 0usize);
            let chunk = 50_000;
            let mut done = 0;
            while done < n {
                let m = chunk.min(n - done);
                done += m;
                let tagged: Vec<(Vec<f64>, bool)> =
                    (0..m).map(|_| sweep_point(case, &g, &mut rng)).collect();
                let points: Vec<Vec<f64>> = tagged.iter().map(|(x, _)| x.clone()).collect();
                let results = call_both(&cs, k, &points, single, ncond);
                for ((x, plain), (rc, values)) in tagged.iter().zip(results) {
                    *codes.entry(rc).or_default() += 1;
                    if *plain {
                        physical += 1;
                        physical_ok += usize::from(rc == 0);
                    }
                    if rc != 0 {
                        continue;
                    }
                    accepted += 1;
                    if (accepted - 1) % exact_every != 0 {
                        continue;
                    }
                    let q = exact_inputs(x, single);
                    let name = format!(
                        "{}_{}{}",
                        case.spec,
                        case.set,
                        if single { "_f32" } else { "" }
                    );
                    worst = worst.max(assert_contract(&name, exact_at(&g, &q), &values, single, x));
                    checked += 1;
                }
            }
            report.push_str(&format!(
                "{}_{}{}: {n} inputs, codes {codes:?}; {accepted} accepted ({checked} compared \
                 exactly, worst normwise error {worst:.3e}); plausible points accepted: \
                 {physical_ok} of {physical}\n",
                case.spec,
                case.set,
                if single { "_f32" } else { "" }
            ));
        }
    }
    println!("{report}");
}

/// The findings that motivated the contract, each at its input: code 0
/// must come with a gain within ε of the exact one, for every function of
/// the channel in both precisions (a refusal with a documented code is
/// allowed; a wrong gain is not). The Jz ≈ Jx + Jy case must moreover be
/// accepted in f64: the condition factor's evaluation order makes it
/// accurate there.
#[test]
fn regressions_of_the_findings_keep_the_contract() {
    let cs = cases();
    let (jx, jy, jz, om, h) = (77521.0, 274021.0, 238845.0, 0.00113, 0.5);
    let poles = [0.3, 0.4, 0.5, 0.6];
    // z^4 + c3 z^3 + c2 z^2 + c1 z + c0 of the poles above.
    let charpoly = [0.036, -0.342, 1.19, -1.8];
    let scaled = |s: f64| [jx * s, jy * s, jz * s, om, h];
    let mut findings: Vec<(&str, [f64; 5])> = vec![
        (
            "Jz ~ Jx + Jy, Jx > Jy",
            [274021.3, 77521.7, 351543.0000007031, om, h],
        ),
        (
            "Jz ~ Jx + Jy, Jx < Jy",
            [77521.7, 274021.3, 351543.0000007031, om, h],
        ),
        ("inertias x 1e72", scaled(1e72)),
        ("inertias x 1e99", scaled(1e99)),
        ("inertias x 1e-113", scaled(1e-113)),
        (
            "Omega x 1e-152, h x 1e152",
            [jx, jy, jz, om * 1e-152, h * 1e152],
        ),
        ("subnormal Jx", [1e-310, jy, jz, om, h]),
        ("Omega = 1e-30, h = 1e30", [jx, jy, jz, 1e-30, 1e30]),
    ];
    for e in 12..=20 {
        findings.push(("inertias x 1e-12 ... 1e-20", scaled(10f64.powi(-e))));
    }
    let mut accepted = Vec::new();
    for (k, case) in cs.iter().enumerate() {
        if case.spec != "roll_yaw" {
            continue;
        }
        let (_, g) = derived(case);
        let ncond = g.conditions.len() as i32;
        let points: Vec<Vec<f64>> = findings
            .iter()
            .map(|(_, p)| {
                let mut x = p.to_vec();
                match case.set {
                    "tunable" => x.extend(poles),
                    "charpoly" => x.extend(charpoly),
                    _ => {}
                }
                x
            })
            .collect();
        for single in [false, true] {
            let results = call_both(&cs, k, &points, single, ncond);
            for (((what, _), x), (rc, values)) in findings.iter().zip(&points).zip(results) {
                let name = format!(
                    "{}_{}{} ({what})",
                    case.spec,
                    case.set,
                    if single { "_f32" } else { "" }
                );
                if rc == 0 {
                    assert_contract(
                        &name,
                        exact_at(&g, &exact_inputs(x, single)),
                        &values,
                        single,
                        x,
                    );
                    accepted.push(name.clone());
                }
                if !single && what.starts_with("Jz ~") {
                    assert_eq!(rc, 0, "{name}: refused");
                }
            }
        }
    }
    println!("accepted within the contract: {accepted:#?}");
}

/// Scales the arguments of `group` by 2^e (exact, unless the result leaves
/// the range).
fn scale_group(x: &mut [f64], group: &[usize], e: i32) {
    for &i in group {
        x[i] *= 2f64.powi(e.clamp(-1000, 1000));
        if e.abs() > 1000 {
            x[i] *= 2f64.powi(e - e.clamp(-1000, 1000));
        }
    }
}

/// A point on (or a few ulps off) a zero of gain entry `entry`'s numerator,
/// as [`near_condition`] does for the conditions: the cancellation inside
/// that entry is total there.
fn near_entry_zero(g: &DerivedGain, entry: usize, base: &[f64], rng: &mut ChaCha8Rng) -> Vec<f64> {
    let r = g.gain.iter().flatten().nth(entry).unwrap();
    let f = r.numer();
    let mut x = base.to_vec();
    let vars: Vec<usize> = (0..g.arguments.len())
        .filter(|&v| f.degree(v) == Some(1))
        .collect();
    if vars.is_empty() || x.iter().any(|v| !v.is_finite()) {
        return x;
    }
    let var = vars[rng.gen_range(0..vars.len())];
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
    if sol.is_finite() && sol != 0.0 {
        let steps: i64 = rng.gen_range(-4..=4) << rng.gen_range(0..30);
        x[var] = f64::from_bits((sol.to_bits() as i64 + steps) as u64);
    }
    x
}

/// The adversarial search: tries to break the contract by walking toward
/// each condition (ulp offsets 2^j shrinking to 0), toward overflow and
/// underflow of each parameter group (the inertias together, Ω and h
/// inversely, each argument alone, scaled by 2^e up to the format's
/// limits), toward total cancellation in each gain entry, and by mixing
/// these. `POLESYNTH_ADVERSARIAL_N` points in all (default 100 000, split
/// over the functions and precisions); every accepted call is compared
/// exactly with the program's value at the exact inputs.
#[test]
fn adversarial_search_never_breaks_the_contract() {
    let total: usize = std::env::var("POLESYNTH_ADVERSARIAL_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100_000);
    let cs = cases();
    let per = total / (2 * cs.len());
    let mut report = String::new();
    for (k, case) in cs.iter().enumerate() {
        let (spec, g) = derived(case);
        let program = polesynth::pipeline::program(&spec, &g).unwrap();
        let ncond = g.conditions.len() as i32;
        let nout = g.gain.iter().flatten().count();
        let groups: Vec<Vec<usize>> = {
            let mut v: Vec<Vec<usize>> = (0..case.nargs).map(|i| vec![i]).collect();
            if case.spec == "roll_yaw" {
                v.push(vec![0, 1, 2]);
            }
            v
        };
        for single in [false, true] {
            let limit = if single { 150 } else { 1100 };
            let mut rng = ChaCha8Rng::seed_from_u64(0xadd + 2 * k as u64 + u64::from(single));
            let points: Vec<Vec<f64>> = (0..per)
                .map(|_| {
                    let mut x = plausible(case, &mut rng);
                    let moves = rng.gen_range(1..=3);
                    for _ in 0..moves {
                        match rng.gen_range(0..4) {
                            0 if ncond > 0 => {
                                let ci = rng.gen_range(0..ncond as usize);
                                x = near_condition(&g, ci, &x, &mut rng);
                            }
                            1 => {
                                let gi = rng.gen_range(0..groups.len());
                                let e = rng.gen_range(-limit..=limit);
                                scale_group(&mut x, &groups[gi], e);
                            }
                            2 if case.spec == "roll_yaw" => {
                                // Ω up, h down (or the reverse): Ωh fixed.
                                let e = rng.gen_range(-limit..=limit);
                                scale_group(&mut x, &[3], e);
                                scale_group(&mut x, &[4], -e);
                            }
                            _ => {
                                let entry = rng.gen_range(0..nout);
                                x = near_entry_zero(&g, entry, &x, &mut rng);
                            }
                        }
                    }
                    x
                })
                .collect();
            let results = call_both(&cs, k, &points, single, ncond);
            let (mut accepted, mut worst) = (0usize, 0f64);
            let mut codes: std::collections::BTreeMap<i32, usize> = Default::default();
            let name = format!(
                "{}_{}{}",
                case.spec,
                case.set,
                if single { "_f32" } else { "" }
            );
            for (x, (rc, values)) in points.iter().zip(results) {
                *codes.entry(rc).or_default() += 1;
                if rc != 0 {
                    continue;
                }
                accepted += 1;
                let q = exact_inputs(x, single);
                worst = worst.max(assert_contract(
                    &name,
                    program.eval_outputs_exact(&q),
                    &values,
                    single,
                    x,
                ));
            }
            report.push_str(&format!(
                "{name}: {per} points, codes {codes:?}, {accepted} accepted, worst normwise \
                 error {worst:.3e}\n"
            ));
        }
    }
    println!("{report}");
}

/// The contract's and the certificates' assumptions — IEEE binary64 and
/// binary32, round to nearest, no contraction into FMA — checked on two
/// other architectures: the generated C, built by Debian's cross compilers
/// (`gcc-arm-linux-gnueabihf`, `gcc-aarch64-linux-gnu`) under the same
/// strict flags and run under `qemu-user`, returns the same code and the
/// same bits in every entry (or leaves the same sentinel) as on x86-64, for
/// every call of a hostile sweep of every gain function in both formats;
/// and, run again with flush-to-zero (FPSCR.FZ on armhf, FPCR.FZ on
/// AArch64), keeps the contract on every call of the flush-to-zero sweep
/// ([`contract_under_flush_to_zero`]). Where the packages are missing the test says so and passes, unless
/// `POLESYNTH_REQUIRE_CROSS` is set (`.ci/run` installs them and sets it).
#[test]
fn other_architectures_return_the_same_bits_as_x86_64() {
    const POINTS: usize = 2_000;
    let required = std::env::var_os("POLESYNTH_REQUIRE_CROSS").is_some();
    let cs = cases();
    let mut calls = Vec::new();
    for (k, case) in cs.iter().enumerate() {
        let (_, g) = derived(case);
        let mut rng = ChaCha8Rng::seed_from_u64(0xa4c4 + k as u64);
        for single in [false, true] {
            for _ in 0..POINTS {
                let (x, _) = sweep_point(case, &g, &mut rng);
                calls.push(harness_call(&cs, k, &x, single));
            }
        }
    }
    let host = run(&calls);
    let accepted = host.iter().filter(|(rc, _)| *rc == 0).count();
    let source = harness_for_every_case();
    let ftz_points = flush_to_zero_points(&cs, 150, 0xa4f7);
    let host_flushed: Vec<(i32, Vec<u64>)> = {
        let calls: Vec<(usize, Vec<u64>)> = ftz_points
            .iter()
            .map(|(k, single, x)| harness_call(&cs, *k, x, *single))
            .collect();
        support::run_harness_in(&support::HOST, harness(), true, &calls)
    };
    for tc in &support::CROSS {
        if !tc.available() {
            assert!(
                !required,
                "{} or {} is missing (POLESYNTH_REQUIRE_CROSS is set)",
                tc.cc,
                tc.runner.unwrap_or("-")
            );
            eprintln!(
                "skipped {}: {} or its emulator is not installed",
                tc.name, tc.cc
            );
            continue;
        }
        let exe = support::build_harness_with(tc, "emit_c", &source);
        let theirs = support::run_harness_with(tc, &exe, &calls);
        assert_eq!(theirs.len(), host.len(), "{}: answers missing", tc.name);
        let differing: Vec<usize> = (0..host.len()).filter(|&i| theirs[i] != host[i]).collect();
        if let Some(&i) = differing.first() {
            panic!(
                "{}: {} of {} calls differ from x86-64; first: function {} at {:x?}: \
                 x86-64 {:x?}, {} {:x?}",
                tc.name,
                differing.len(),
                calls.len(),
                calls[i].0,
                calls[i].1,
                host[i],
                tc.name,
                theirs[i]
            );
        }
        println!(
            "{}: {} calls ({accepted} accepted, the rest refused with a code) \
             bit-identical to x86-64",
            tc.name,
            calls.len()
        );
        // The same harness with FPSCR.FZ / FPCR.FZ set (the harness checks
        // that qemu-user honours it): the contract under flush-to-zero.
        let (flushed, tally) = contract_under_flush_to_zero(
            tc,
            &exe,
            support::FpuMode::FlushToZeroDaz,
            &cs,
            &ftz_points,
        );
        let host_ftz = &*host_flushed;
        let same = (0..flushed.len())
            .filter(|&i| flushed[i] == host_ftz[i])
            .count();
        let accepted: usize = tally.values().map(|t| t.accepted).sum();
        println!(
            "{} with flush-to-zero: {} calls, {accepted} accepted, all within the contract; \
             {same} answers bit-identical to x86-64 with FTZ|DAZ",
            tc.name,
            flushed.len()
        );
    }
}

/// The exact inputs of a call as an FPU with denormals-are-zero reads
/// them: the doubles (or the floats they round to), a subnormal read as
/// zero — the inputs of the contract under that mode (`docs/contract.md`).
fn inputs_as_read_with_daz(x: &[f64], single: bool) -> Vec<Rational> {
    x.iter()
        .map(|v| {
            let v = if single { f64::from(*v as f32) } else { *v };
            Rational::from_f64(support::as_read_with_daz(v, single)).unwrap()
        })
        .collect()
}

/// A point whose intermediates leave the normal range: a plausible point
/// with every argument, or a random subset of them, scaled by a power of
/// two chosen so that single arguments (DAZ on inputs), products of two
/// (a flushed product) or sums of such products (a flushed sum) land near
/// or below the smallest normal number of the call's format; or one
/// argument made a subnormal outright; or some arguments set a few λ
/// apart (λ the smallest normal number), so that their differences, exact
/// in gradual underflow, are flushed to zero, and the others scaled by a
/// common power of two, so that what divides or multiplies those
/// differences carries the flushed error up to the gain's own size.
fn underflowing_point(case: &Case, single: bool, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut x = plausible(case, rng);
    let emin: i32 = if single { -126 } else { -1022 };
    match rng.gen_range(0..5) {
        // Products of two arguments near the smallest normal.
        0 => {
            let k = rng.gen_range(emin / 2 - 24..=emin / 2 + 8);
            x.iter_mut().for_each(|v| *v *= 2f64.powi(k));
        }
        // Some arguments near the smallest normal: a product with an O(1)
        // argument, or the argument itself, leaves the normal range.
        1 => {
            for v in x.iter_mut() {
                if rng.gen_bool(0.5) {
                    *v *= 2f64.powi(rng.gen_range(emin - 8..=emin + 40));
                }
            }
        }
        // Small and large arguments side by side: quotients and products
        // of a small by a small underflow, the rest stays normal.
        2 => {
            let k = rng.gen_range(-emin / 2 - 16..=-emin / 2 + 4);
            for v in x.iter_mut() {
                *v *= 2f64.powi(if rng.gen_bool(0.5) { k } else { -k });
            }
        }
        // Arguments a few λ apart (λ, 1.25λ, … 4.75λ, or a subnormal
        // j λ / 4), the others scaled with them or left alone.
        3 => {
            let lambda = support::smallest_normal(single);
            let k = rng.gen_range(emin / 2..=0);
            for v in x.iter_mut() {
                match rng.gen_range(0..3) {
                    0 => *v = lambda * f64::from(rng.gen_range(1..20)) / 4.0,
                    1 => *v *= 2f64.powi(k),
                    _ => {}
                }
            }
        }
        // One argument subnormal in the call's format.
        _ => {
            let i = rng.gen_range(0..x.len());
            x[i] = support::smallest_normal(single) * rng.gen_range(-1.0..1.0);
        }
    }
    x
}

/// The calls of the flush-to-zero runs: `per` points of every function
/// and format, half of them underflowing ([`underflowing_point`]), half
/// from the hostile sweep ([`sweep_point`]: NaN, infinities, subnormals,
/// extremes, points near the conditions). Returns `(function, single,
/// point)` per call.
fn flush_to_zero_points(cs: &[Case], per: usize, seed: u64) -> Vec<(usize, bool, Vec<f64>)> {
    let mut out = Vec::new();
    for (k, case) in cs.iter().enumerate() {
        let (_, g) = derived(case);
        let mut rng = ChaCha8Rng::seed_from_u64(seed + k as u64);
        for single in [false, true] {
            for i in 0..per {
                let x = if i % 2 == 0 {
                    underflowing_point(case, single, &mut rng)
                } else {
                    sweep_point(case, &g, &mut rng).0
                };
                out.push((k, single, x));
            }
        }
    }
    out
}

/// A flush-to-zero run's answers and its tally per (function, format).
type FlushRun = (
    Vec<(i32, Vec<u64>)>,
    std::collections::BTreeMap<(usize, bool), FlushTally>,
);

/// What a flush-to-zero run found, per function and format.
#[derive(Default)]
struct FlushTally {
    calls: usize,
    accepted: usize,
    worst: f64,
}

/// A [`FlushTally`] per (function, single).
type FlushTallies = std::collections::BTreeMap<(usize, bool), FlushTally>;

/// Runs `points` on harness `exe` of toolchain `tc` with the FPU flushing
/// to zero in `mode` (x86 MXCSR FTZ|DAZ or FTZ alone, ARM FZ; set by the
/// harness, which checks that it took effect) and checks every answer: a
/// documented code, the sentinel left in every entry of a refusal, only
/// finite entries on success and, on every success, **the contract**
/// against exact rug evaluation of the formula at the inputs as read, for
/// the entries as read (a subnormal argument or entry is zero under DAZ,
/// itself under FTZ alone). Returns the answers and a tally per (function,
/// format).
fn contract_under_flush_to_zero(
    tc: &support::Toolchain,
    exe: &Path,
    mode: support::FpuMode,
    cs: &[Case],
    points: &[(usize, bool, Vec<f64>)],
) -> FlushRun {
    let gains: Vec<DerivedGain> = cs.iter().map(|c| derived(c).1).collect();
    let calls: Vec<(usize, Vec<u64>)> = points
        .iter()
        .map(|(k, single, x)| harness_call(cs, *k, x, *single))
        .collect();
    let daz = mode == support::FpuMode::FlushToZeroDaz;
    let answers = support::run_harness_mode(tc, exe, mode, &calls);
    assert_eq!(answers.len(), calls.len(), "{}: answers missing", tc.name);
    let mut tally: FlushTallies = Default::default();
    for ((k, single, x), (rc, bits)) in points.iter().zip(&answers) {
        let case = &cs[*k];
        let name = format!(
            "{} {}_{}{} ({mode:?})",
            tc.name,
            case.spec,
            case.set,
            if *single { "_f32" } else { "" }
        );
        let t = tally.entry((*k, *single)).or_default();
        t.calls += 1;
        assert!(
            documented(*rc, &condition_codes(case)),
            "{name}: undocumented code {rc} at {x:?}"
        );
        if *rc != 0 {
            let sentinel = if *single { SENTINEL32 } else { SENTINEL64 };
            assert!(
                bits.iter().all(|&b| b == sentinel),
                "{name}: output touched on code {rc} at {x:?}"
            );
            continue;
        }
        // The entries as read back under denormals-are-zero (a subnormal
        // entry, an argument copied through, reads as zero).
        let values: Vec<f64> = bits
            .iter()
            .map(|&b| {
                let v = if *single {
                    f64::from(f32::from_bits(b as u32))
                } else {
                    f64::from_bits(b)
                };
                if daz {
                    support::as_read_with_daz(v, *single)
                } else {
                    v
                }
            })
            .collect();
        assert!(
            values.iter().all(|v| v.is_finite()),
            "{name}: non-finite written at {x:?}"
        );
        let q = if daz {
            inputs_as_read_with_daz(x, *single)
        } else {
            exact_inputs(x, *single)
        };
        let ratio = assert_contract(&name, exact_at(&gains[*k], &q), &values, *single, x);
        t.accepted += 1;
        t.worst = t.worst.max(ratio);
    }
    (answers, tally)
}

/// The hostile sweep a second time with the FPU flushing to zero (MXCSR
/// FTZ|DAZ set in the harness, never in the generated code), on inputs
/// chosen to make intermediates subnormal as well as the sweep's own:
/// every answer is a documented code with the output untouched, or a
/// finite gain within ε of the exact one at the inputs as read. The same
/// calls in the IEEE mode show that the mode mattered: some answers
/// (codes or bits) must differ, in each format, or the inputs did not
/// reach the subnormal range. The same calls a third time with MXCSR FTZ
/// alone (0x8000): subnormal arguments are read as they are, and a sum of
/// them, or of one with a computed zero, is flushed.
#[test]
fn sweep_under_flush_to_zero_keeps_the_contract() {
    let cs = cases();
    let points = flush_to_zero_points(&cs, 600, 0xf72);
    let (flushed, tally) = contract_under_flush_to_zero(
        &support::HOST,
        harness(),
        support::FpuMode::FlushToZeroDaz,
        &cs,
        &points,
    );
    let (_, tally_ftz_only) = contract_under_flush_to_zero(
        &support::HOST,
        harness(),
        support::FpuMode::FlushToZeroOnly,
        &cs,
        &points,
    );
    let calls: Vec<(usize, Vec<u64>)> = points
        .iter()
        .map(|(k, single, x)| harness_call(&cs, *k, x, *single))
        .collect();
    let ieee = run(&calls);
    let mut report = String::new();
    for single in [false, true] {
        let differing = (0..points.len())
            .filter(|&i| points[i].1 == single && flushed[i] != ieee[i])
            .count();
        assert!(
            differing > 0,
            "flush-to-zero changed no answer ({}): the inputs never reached the subnormal range",
            if single { "f32" } else { "f64" }
        );
        report.push_str(&format!(
            "{}: {differing} answers differ from the IEEE mode\n",
            if single { "f32" } else { "f64" }
        ));
    }
    for ((k, single), t) in &tally {
        report.push_str(&format!(
            "{}_{}{}: {} calls under FTZ|DAZ, {} accepted, all within the contract \
             (worst normwise error {:.3e})\n",
            cs[*k].spec,
            cs[*k].set,
            if *single { "_f32" } else { "" },
            t.calls,
            t.accepted,
            t.worst
        ));
    }
    for ((k, single), t) in &tally_ftz_only {
        report.push_str(&format!(
            "{}_{}{}: {} calls under FTZ alone, {} accepted, all within the contract \
             (worst normwise error {:.3e})\n",
            cs[*k].spec,
            cs[*k].set,
            if *single { "_f32" } else { "" },
            t.calls,
            t.accepted,
            t.worst
        ));
    }
    println!("{report}");
}
