//! The fast paths over the envelope (`<name>_<set>_envelope`, `_f32`;
//! `docs/certificates.md`), compiled from the checked-in `generated/c/`
//! and called beside the checked-in Rust and the general functions:
//!
//! * inside the box every call returns 0, the C and Rust gains agree bit
//!   for bit, the gain is bit-identical to the general function's wherever
//!   that one returns 0 (the same operations in the same order), and its
//!   error against the exact value of the program at the exact inputs
//!   (rug) is within the certificate's normwise and per-entry bounds;
//! * the box test's ends are the numbers of the format nearest inside the
//!   declared interval: both ends are accepted, and the next number beyond
//!   each end, NaN and ±∞ in each coordinate return OUTSIDE_ENVELOPE
//!   (−32768) with the gain untouched, in C and in Rust.

use polesynth::emit::{to_f32_nearest, Function, Unit};
use polesynth::linalg::scalar::to_f64_nearest;
use polesynth::spec::{Interval, Spec};
use polesynth_generated::{pitch, roll_yaw, GainError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rug::Rational;
use std::sync::OnceLock;

mod support;

type RustF64 = fn(&[f64]) -> Result<Vec<f64>, GainError>;
type RustF32 = fn(&[f32]) -> Result<Vec<f32>, GainError>;

/// One pole set: its general functions and fast paths in Rust.
struct Case {
    spec: &'static str,
    set: &'static str,
    general64: RustF64,
    fast64: RustF64,
    general32: RustF32,
    fast32: RustF32,
}

macro_rules! case {
    ($spec:literal, $module:ident, $set:ident, $fast:ident, $set32:ident, $fast32:ident, [$($a:literal),*]) => {
        Case {
            spec: $spec,
            set: stringify!($set),
            general64: |x| $module::$set($(x[$a]),*).map(|g| g.iter().flatten().copied().collect()),
            fast64: |x| $module::$fast($(x[$a]),*).map(|g| g.iter().flatten().copied().collect()),
            general32: |x| $module::$set32($(x[$a]),*).map(|g| g.iter().flatten().copied().collect()),
            fast32: |x| $module::$fast32($(x[$a]),*).map(|g| g.iter().flatten().copied().collect()),
        }
    };
}

fn cases() -> Vec<Case> {
    vec![
        case!(
            "pitch",
            pitch,
            deadbeat,
            deadbeat_envelope,
            deadbeat_f32,
            deadbeat_envelope_f32,
            [0]
        ),
        case!(
            "pitch",
            pitch,
            smooth,
            smooth_envelope,
            smooth_f32,
            smooth_envelope_f32,
            [0]
        ),
        case!(
            "pitch",
            pitch,
            tunable,
            tunable_envelope,
            tunable_f32,
            tunable_envelope_f32,
            [0, 1, 2]
        ),
        case!(
            "roll_yaw",
            roll_yaw,
            deadbeat,
            deadbeat_envelope,
            deadbeat_f32,
            deadbeat_envelope_f32,
            [0, 1, 2, 3, 4]
        ),
        case!(
            "roll_yaw",
            roll_yaw,
            smooth,
            smooth_envelope,
            smooth_f32,
            smooth_envelope_f32,
            [0, 1, 2, 3, 4]
        ),
        case!(
            "roll_yaw",
            roll_yaw,
            tunable,
            tunable_envelope,
            tunable_f32,
            tunable_envelope_f32,
            [0, 1, 2, 3, 4, 5, 6, 7, 8]
        ),
        case!(
            "roll_yaw",
            roll_yaw,
            charpoly,
            charpoly_envelope,
            charpoly_f32,
            charpoly_envelope_f32,
            [0, 1, 2, 3, 4, 5, 6, 7, 8]
        ),
    ]
}

/// The return code of the fast paths outside the box.
const OUTSIDE_ENVELOPE: i32 = -32768;

const SENTINEL64: u64 = 0x7ff4dead7ff4dead;
const SENTINEL32: u64 = 0x7fa0dead;

/// The units of `specs/`, as `generate` builds them.
fn units() -> &'static [(Spec, Unit)] {
    static UNITS: OnceLock<Vec<(Spec, Unit)>> = OnceLock::new();
    UNITS.get_or_init(|| {
        ["pitch", "roll_yaw"]
            .into_iter()
            .map(|name| {
                let spec = Spec::load(&support::root().join(format!("specs/{name}.toml"))).unwrap();
                let gains: Vec<_> = (0..spec.pole_sets.len())
                    .map(|i| polesynth::derive::derive(&spec, i).unwrap())
                    .collect();
                let unit = polesynth::pipeline::lower(&spec, &gains).unwrap();
                (spec, unit)
            })
            .collect()
    })
}

fn function(case: &Case) -> &'static Function {
    let (_, unit) = units().iter().find(|(s, _)| s.name == case.spec).unwrap();
    let f = unit
        .functions
        .iter()
        .find(|f| f.pole_set == case.set)
        .unwrap();
    assert!(
        f.certificate.is_some() && f.envelope.is_some(),
        "{}_{}: no certificate or no fast path",
        case.spec,
        case.set
    );
    f
}

/// Harness: line `k bits…` calls variant `k % 4` of case `k / 4` —
/// general f64, fast f64, general f32, fast f32 — with the gain prefilled
/// with a sentinel, and prints `code bits…`.
fn harness_source(cs: &[Case]) -> String {
    let mut s = String::from(
        "#include <stdio.h>\n#include <string.h>\n#include <stdint.h>\n\
         #include \"pitch.h\"\n#include \"roll_yaw.h\"\n\n",
    );
    s.push_str(support::HARNESS_MODE_C);
    s.push_str(
        "\nint main(int argc, char **argv)\n{\n    int k;\n\
         \x20   if (harness_mode(argc, argv)) return 3;\n    while (scanf(\"%d\", &k) == 1) {\n\
         \x20       unsigned long long a[16];\n        double d[16];\n        float f[16];\n\
         \x20       double gd[16];\n        float gf[16];\n        int i, rc = 0, n = 0, na = 0;\n\
         \x20       for (i = 0; i < 16; i++) { uint64_t s = 0x7ff4dead7ff4deadULL; uint32_t sf = 0x7fa0deadU; memcpy(&gd[i], &s, 8); memcpy(&gf[i], &sf, 4); }\n\
         \x20       switch (k / 4) {\n",
    );
    for (j, c) in cs.iter().enumerate() {
        let f = function(c);
        let nargs = f.program.arguments.len();
        let n = f.program.rows * f.program.cols;
        s.push_str(&format!(
            "        case {j}: na = {nargs}; n = {n}; break;\n"
        ));
    }
    s.push_str(
        "        default: return 2;\n        }\n\
         \x20       for (i = 0; i < na; i++) {\n\
         \x20           if (scanf(\"%llx\", &a[i]) != 1) return 1;\n\
         \x20           { uint64_t b = (uint64_t)a[i]; uint32_t b32 = (uint32_t)a[i]; memcpy(&d[i], &b, 8); memcpy(&f[i], &b32, 4); }\n\
         \x20       }\n\
         \x20       switch (k) {\n",
    );
    for (j, c) in cs.iter().enumerate() {
        let nargs = function(c).program.arguments.len();
        let a64: Vec<String> = (0..nargs).map(|i| format!("d[{i}]")).collect();
        let a32: Vec<String> = (0..nargs).map(|i| format!("f[{i}]")).collect();
        let (a64, a32) = (a64.join(", "), a32.join(", "));
        let base = format!("{}_{}", c.spec, c.set);
        s.push_str(&format!(
            "        case {}: rc = {base}({a64}, gd); break;\n\
             \x20       case {}: rc = {base}_envelope({a64}, gd); break;\n\
             \x20       case {}: rc = {base}_f32({a32}, gf); break;\n\
             \x20       case {}: rc = {base}_envelope_f32({a32}, gf); break;\n",
            4 * j,
            4 * j + 1,
            4 * j + 2,
            4 * j + 3
        ));
    }
    s.push_str(
        "        default: return 2;\n        }\n        printf(\"%d\", rc);\n\
         \x20       for (i = 0; i < n; i++) {\n\
         \x20           if (k % 4 < 2) { uint64_t b; memcpy(&b, &gd[i], 8); printf(\" %llx\", (unsigned long long)b); }\n\
         \x20           else { uint32_t b; memcpy(&b, &gf[i], 4); printf(\" %x\", (unsigned)b); }\n\
         \x20       }\n        printf(\"\\n\");\n    }\n    return 0;\n}\n",
    );
    s
}

fn harness() -> &'static std::path::PathBuf {
    static EXE: OnceLock<std::path::PathBuf> = OnceLock::new();
    EXE.get_or_init(|| support::build_harness("emit_envelope", &harness_source(&cases())))
}

/// The number of the format nearest inside `[lo, hi]` at one end: the
/// smallest number `≥ q` (`lower`) or the largest `≤ q`, computed here
/// independently of the generator, exactly.
fn inward64(q: &Rational, lower: bool) -> f64 {
    let x = to_f64_nearest(q);
    let r = Rational::from_f64(x).unwrap();
    if lower && r < *q {
        x.next_up()
    } else if !lower && r > *q {
        x.next_down()
    } else {
        x
    }
}

fn inward32(q: &Rational, lower: bool) -> f32 {
    let x = to_f32_nearest(q);
    let r = Rational::from_f32(x).unwrap();
    if lower && r < *q {
        x.next_up()
    } else if !lower && r > *q {
        x.next_down()
    } else {
        x
    }
}

/// One call of a C variant and its Rust twin: `(code, bits)` from C,
/// asserted equal to Rust's (code and bits), with the sentinel in every
/// entry of a rejected call. Points are f64 bit patterns (f64 variants)
/// or f32 bit patterns (f32 variants).
struct Caller<'a> {
    cs: &'a [Case],
}

impl Caller<'_> {
    fn run(&self, j: usize, variant: usize, points: &[Vec<u64>]) -> Vec<(i32, Vec<u64>)> {
        let calls: Vec<(usize, Vec<u64>)> = points
            .iter()
            .map(|p| (4 * j + variant, p.clone()))
            .collect();
        let out = support::run_harness_with(&support::HOST, harness(), &calls);
        let c = &self.cs[j];
        let name = format!(
            "{}_{}{}{}",
            c.spec,
            c.set,
            if variant % 2 == 1 { "_envelope" } else { "" },
            if variant >= 2 { "_f32" } else { "" }
        );
        for (p, (rc, bits)) in points.iter().zip(&out) {
            let rust: Result<Vec<u64>, GainError> = if variant < 2 {
                let x: Vec<f64> = p.iter().map(|b| f64::from_bits(*b)).collect();
                let f = if variant == 0 { c.general64 } else { c.fast64 };
                f(&x).map(|g| g.iter().map(|v| v.to_bits()).collect())
            } else {
                let x: Vec<f32> = p.iter().map(|b| f32::from_bits(*b as u32)).collect();
                let f = if variant == 2 { c.general32 } else { c.fast32 };
                f(&x).map(|g| g.iter().map(|v| u64::from(v.to_bits())).collect())
            };
            match rust {
                Ok(r) => {
                    assert_eq!(*rc, 0, "{name}: C code {rc}, Rust 0 at {p:x?}");
                    assert_eq!(*bits, r, "{name}: C/Rust bits at {p:x?}");
                }
                Err(e) => {
                    assert_eq!(*rc, e.code(), "{name}: C/Rust codes at {p:x?}");
                    let sentinel = if variant < 2 { SENTINEL64 } else { SENTINEL32 };
                    assert!(
                        bits.iter().all(|&b| b == sentinel),
                        "{name}: gain touched on code {rc} at {p:x?}"
                    );
                }
            }
        }
        out
    }
}

/// `(max_i |v_i − g_i|, max_i |g_i|)` and the per-entry errors, exactly.
fn errors(exact: &[Rational], values: &[Rational]) -> (Rational, Rational, Vec<Rational>) {
    let mut err = Rational::new();
    let mut size = Rational::new();
    let mut each = Vec::with_capacity(exact.len());
    for (g, v) in exact.iter().zip(values) {
        let d = Rational::from(v - g).abs();
        if d > err {
            err = d.clone();
        }
        let a = Rational::from(g.abs_ref());
        if a > size {
            size = a;
        }
        each.push(d);
    }
    (err, size, each)
}

/// Points of the box in one format (as bit patterns): every corner of the
/// inward ends (up to 2^9), then uniform draws rounded to the format and
/// kept within the inward ends.
fn box_points(bx: &[Interval], single: bool, n: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<u64>> {
    let ends: Vec<(f64, f64)> = bx
        .iter()
        .map(|iv| {
            if single {
                (
                    f64::from(inward32(&iv.lo, true)),
                    f64::from(inward32(&iv.hi, false)),
                )
            } else {
                (inward64(&iv.lo, true), inward64(&iv.hi, false))
            }
        })
        .collect();
    let bits = |x: &[f64]| -> Vec<u64> {
        x.iter()
            .map(|v| {
                if single {
                    u64::from((*v as f32).to_bits())
                } else {
                    v.to_bits()
                }
            })
            .collect()
    };
    let mut out = Vec::new();
    for mask in 0u32..(1 << ends.len()) {
        let x: Vec<f64> = ends
            .iter()
            .enumerate()
            .map(|(i, (lo, hi))| if mask >> i & 1 == 1 { *hi } else { *lo })
            .collect();
        out.push(bits(&x));
    }
    for _ in 0..n {
        let x: Vec<f64> = ends
            .iter()
            .map(|(lo, hi)| {
                let v = if lo == hi {
                    *lo
                } else {
                    rng.gen_range(*lo..=*hi)
                };
                // Rounding to f32 may step past an end: clamp to it.
                let v = if single { f64::from(v as f32) } else { v };
                v.clamp(*lo, *hi)
            })
            .collect();
        out.push(bits(&x));
    }
    out
}

fn exact_inputs(p: &[u64], single: bool) -> Vec<Rational> {
    p.iter()
        .map(|b| {
            if single {
                Rational::from_f32(f32::from_bits(*b as u32)).unwrap()
            } else {
                Rational::from_f64(f64::from_bits(*b)).unwrap()
            }
        })
        .collect()
}

fn value_of(b: u64, single: bool) -> Rational {
    if single {
        Rational::from_f32(f32::from_bits(b as u32)).unwrap()
    } else {
        Rational::from_f64(f64::from_bits(b)).unwrap()
    }
}

/// Asserts that `values` (the entries of a fast path's answer at point
/// `p`, exact inputs `q`) are within the certified normwise and per-entry
/// bounds of the exact value of the formula; returns the normwise ratio.
fn assert_within_certificate(
    name: &str,
    f: &Function,
    bound: &polesynth::certify::Bound,
    p: &[u64],
    q: &[Rational],
    values: &[Rational],
) -> f64 {
    let exact = f
        .program
        .eval_outputs_exact(q)
        .expect("no zero divisor in the box");
    let normwise = Rational::from_f64(bound.normwise).unwrap();
    let (err, size, each) = errors(&exact, values);
    assert!(
        err <= Rational::from(&size * &normwise),
        "{name}: normwise error {:e} > {:e} * max|g| at {p:x?}",
        (err.clone() / &size).to_f64(),
        bound.normwise
    );
    for (i, (e, b)) in each.iter().zip(&bound.entries).enumerate() {
        if let Some(b) = b {
            let allowed = Rational::from_f64(*b).unwrap() * exact[i].clone().abs();
            assert!(
                *e <= allowed,
                "{name}: entry {i} beyond its bound {b:e} at {p:x?}"
            );
        }
    }
    if size == 0 {
        0.0
    } else {
        (err / &size).to_f64()
    }
}

/// The value of bits `b` of the format as an FPU with denormals-are-zero
/// reads it (a subnormal is zero), exactly.
fn value_as_read_with_daz(b: u64, single: bool) -> Rational {
    let v = if single {
        f64::from(f32::from_bits(b as u32))
    } else {
        f64::from_bits(b)
    };
    Rational::from_f64(support::as_read_with_daz(v, single)).unwrap()
}

/// Inside the box with the FPU flushing to zero (MXCSR FTZ|DAZ, set by the
/// harness, which checks that it took effect): the fast path, f64 and
/// f32, still answers 0 at every point (box corners included) and its
/// entries are within the certificate against exact evaluation at the
/// inputs as read. The answers are also compared with the IEEE mode's:
/// the report says how many are bit-identical (on a box where no
/// operation can leave the normal range, all of them).
#[test]
fn inside_the_box_under_flush_to_zero_within_the_certificate() {
    let cs = cases();
    let mut report = String::new();
    for (j, c) in cs.iter().enumerate() {
        let f = function(c);
        let fast = f.envelope.as_ref().unwrap();
        let cert = f.certificate.as_ref().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0xf7e1 + j as u64);
        for single in [false, true] {
            let bound = if single { &cert.f32 } else { &cert.f64 };
            let points = box_points(&fast.bx, single, 300, &mut rng);
            let variant = if single { 3 } else { 1 };
            let calls: Vec<(usize, Vec<u64>)> = points
                .iter()
                .map(|p| (4 * j + variant, p.clone()))
                .collect();
            let flushed = support::run_harness_in(&support::HOST, harness(), true, &calls);
            let ieee = support::run_harness_with(&support::HOST, harness(), &calls);
            let name = format!(
                "{}_{}_envelope{} (flush-to-zero)",
                c.spec,
                c.set,
                if single { "_f32" } else { "" }
            );
            let mut worst = 0f64;
            for (p, (rc, bits)) in points.iter().zip(&flushed) {
                assert_eq!(*rc, 0, "{name}: code {rc} inside the box at {p:x?}");
                let q: Vec<Rational> = p
                    .iter()
                    .map(|b| value_as_read_with_daz(*b, single))
                    .collect();
                let values: Vec<Rational> = bits
                    .iter()
                    .map(|b| value_as_read_with_daz(*b, single))
                    .collect();
                worst = worst.max(assert_within_certificate(&name, f, bound, p, &q, &values));
            }
            let same = flushed.iter().zip(&ieee).filter(|(a, b)| a == b).count();
            report.push_str(&format!(
                "{name}: {} points, all accepted within the certificate (worst normwise error \
                 {worst:.3e}); {same} bit-identical to the IEEE mode\n",
                points.len()
            ));
        }
    }
    println!("{report}");
}

/// Inside the box: the fast path always answers 0, agrees with Rust and,
/// wherever the general function returns 0, with it bit for bit; and its
/// error against the exact value of the formula is within the certified
/// normwise and per-entry bounds.
#[test]
fn inside_the_box_bit_identical_and_within_the_certificate() {
    let cs = cases();
    let caller = Caller { cs: &cs };
    let n: usize = std::env::var("POLESYNTH_ENVELOPE_POINTS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1500);
    let mut report = String::new();
    for (j, c) in cs.iter().enumerate() {
        let f = function(c);
        let fast = f.envelope.as_ref().unwrap();
        let cert = f.certificate.as_ref().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0xe7e1 + j as u64);
        for single in [false, true] {
            let bound = if single { &cert.f32 } else { &cert.f64 };
            let points = box_points(&fast.bx, single, n, &mut rng);
            let (g, v) = if single { (2, 3) } else { (0, 1) };
            let general = caller.run(j, g, &points);
            let quick = caller.run(j, v, &points);
            let (mut same, mut worst) = (0usize, 0f64);
            for ((p, (grc, gbits)), (rc, bits)) in points.iter().zip(&general).zip(&quick) {
                let name = format!(
                    "{}_{}_envelope{}",
                    c.spec,
                    c.set,
                    if single { "_f32" } else { "" }
                );
                assert_eq!(*rc, 0, "{name}: code {rc} inside the box at {p:x?}");
                if *grc == 0 {
                    assert_eq!(
                        gbits, bits,
                        "{name}: bits differ from the general function at {p:x?}"
                    );
                    same += 1;
                }
                let q = exact_inputs(p, single);
                let values: Vec<Rational> = bits.iter().map(|b| value_of(*b, single)).collect();
                worst = worst.max(assert_within_certificate(&name, f, bound, p, &q, &values));
            }
            // The sweep must exercise the comparison with the general
            // function, not skip it.
            assert!(
                same * 2 > points.len(),
                "{}_{}: the general function refused most of the box",
                c.spec,
                c.set
            );
            report.push_str(&format!(
                "{}_{}_envelope{}: {} points in the box, all accepted; {same} bit-identical to the general function (the rest refused by it); worst normwise error {worst:.3e} <= certified {:.3e}\n",
                c.spec,
                c.set,
                if single { "_f32" } else { "" },
                points.len(),
                bound.normwise
            ));
        }
    }
    println!("{report}");
}

/// The box test's ends: both ends of each coordinate are accepted; the
/// next number of the format beyond each end, NaN, +∞ and −∞ are refused
/// with OUTSIDE_ENVELOPE and the gain untouched, whatever the other
/// coordinates (the box centre).
#[test]
fn just_outside_nan_and_infinities_return_the_code_untouched() {
    let cs = cases();
    let caller = Caller { cs: &cs };
    for (j, c) in cs.iter().enumerate() {
        let fast = function(c).envelope.as_ref().unwrap();
        for single in [false, true] {
            let ends: Vec<(f64, f64, f64, f64)> = fast
                .bx
                .iter()
                .map(|iv| {
                    if single {
                        let (lo, hi) = (inward32(&iv.lo, true), inward32(&iv.hi, false));
                        // The ends are the nearest inside: one step
                        // further is outside the declared interval.
                        assert!(Rational::from_f32(lo.next_down()).unwrap() < iv.lo);
                        assert!(Rational::from_f32(hi.next_up()).unwrap() > iv.hi);
                        (
                            f64::from(lo),
                            f64::from(hi),
                            f64::from(lo.next_down()),
                            f64::from(hi.next_up()),
                        )
                    } else {
                        let (lo, hi) = (inward64(&iv.lo, true), inward64(&iv.hi, false));
                        assert!(Rational::from_f64(lo.next_down()).unwrap() < iv.lo);
                        assert!(Rational::from_f64(hi.next_up()).unwrap() > iv.hi);
                        (lo, hi, lo.next_down(), hi.next_up())
                    }
                })
                .collect();
            let centre: Vec<f64> = ends
                .iter()
                .map(|(lo, hi, ..)| lo + (hi - lo) / 2.0)
                .collect();
            let bits = |x: &[f64]| -> Vec<u64> {
                x.iter()
                    .map(|v| {
                        if single {
                            u64::from((*v as f32).to_bits())
                        } else {
                            v.to_bits()
                        }
                    })
                    .collect()
            };
            let (mut inside, mut outside) = (Vec::new(), Vec::new());
            inside.push(bits(&centre));
            for (i, &(lo, hi, below, above)) in ends.iter().enumerate() {
                for v in [lo, hi] {
                    let mut x = centre.clone();
                    x[i] = v;
                    inside.push(bits(&x));
                }
                for v in [
                    below,
                    above,
                    f64::NAN,
                    -f64::NAN,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ] {
                    let mut x = centre.clone();
                    x[i] = v;
                    outside.push(bits(&x));
                }
            }
            // Every coordinate outside at once, and NaN everywhere.
            outside.push(bits(&ends.iter().map(|e| e.3).collect::<Vec<_>>()));
            outside.push(bits(&vec![f64::NAN; ends.len()]));
            let v = if single { 3 } else { 1 };
            let name = format!(
                "{}_{}_envelope{}",
                c.spec,
                c.set,
                if single { "_f32" } else { "" }
            );
            for (p, (rc, _)) in inside.iter().zip(caller.run(j, v, &inside)) {
                assert_eq!(rc, 0, "{name}: a box end refused at {p:x?}");
            }
            for (p, (rc, _)) in outside.iter().zip(caller.run(j, v, &outside)) {
                assert_eq!(
                    rc, OUTSIDE_ENVELOPE,
                    "{name}: code {rc} outside the box at {p:x?}"
                );
            }
        }
    }
    assert_eq!(GainError::OutsideEnvelope.code(), OUTSIDE_ENVELOPE);
}

/// The fast paths on 32-bit ARM and AArch64 (Debian's cross compilers under
/// `qemu-user`, as for the general functions in `emit_c.rs`): the same code
/// and bits as on x86-64 at points of the box (corners and random draws)
/// and at the next number beyond each end of each coordinate. Skipped with
/// a note where the packages are missing, unless `POLESYNTH_REQUIRE_CROSS`
/// is set.
#[test]
fn fast_paths_on_other_architectures_return_the_same_bits_as_x86_64() {
    let required = std::env::var_os("POLESYNTH_REQUIRE_CROSS").is_some();
    let cs = cases();
    let mut calls: Vec<(usize, Vec<u64>)> = Vec::new();
    for (j, c) in cs.iter().enumerate() {
        let fast = function(c).envelope.as_ref().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0xa4c6 + j as u64);
        for (variant, single) in [(1, false), (3, true)] {
            let mut points = box_points(&fast.bx, single, 300, &mut rng);
            let inside = points[points.len() - 1].clone();
            for (k, iv) in fast.bx.iter().enumerate() {
                for below in [true, false] {
                    let mut p = inside.clone();
                    p[k] = if single {
                        let end = inward32(if below { &iv.lo } else { &iv.hi }, below);
                        u64::from(
                            if below {
                                end.next_down()
                            } else {
                                end.next_up()
                            }
                            .to_bits(),
                        )
                    } else {
                        let end = inward64(if below { &iv.lo } else { &iv.hi }, below);
                        if below {
                            end.next_down()
                        } else {
                            end.next_up()
                        }
                        .to_bits()
                    };
                    points.push(p);
                }
            }
            calls.extend(points.into_iter().map(|p| (4 * j + variant, p)));
        }
    }
    let host = support::run_harness_with(&support::HOST, harness(), &calls);
    let source = harness_source(&cs);
    for tc in &support::CROSS {
        if !tc.available() {
            assert!(
                !required,
                "{} is missing (POLESYNTH_REQUIRE_CROSS is set)",
                tc.cc
            );
            eprintln!(
                "skipped {}: {} or its emulator is not installed",
                tc.name, tc.cc
            );
            continue;
        }
        let exe = support::build_harness_with(tc, "emit_envelope", &source);
        let theirs = support::run_harness_with(tc, &exe, &calls);
        assert_eq!(theirs.len(), host.len(), "{}: answers missing", tc.name);
        let differing = (0..host.len()).filter(|&i| theirs[i] != host[i]).count();
        assert_eq!(
            differing,
            0,
            "{}: {differing} of {} fast-path calls differ from x86-64",
            tc.name,
            calls.len()
        );
        let outside = host.iter().filter(|(rc, _)| *rc != 0).count();
        println!(
            "{}: {} fast-path calls ({outside} outside the box) bit-identical to x86-64",
            tc.name,
            calls.len()
        );
    }
}
