//! The spec's `[names]` in generated code: `tests/data/roll_yaw_named.toml`
//! is the roll/yaw channel with the paper's model coefficients a13, a24,
//! a31, a42 as names. Its gain programs compute a24 and a42 once and the
//! formulas from them, which is smaller than from the inertias directly;
//! the programs are exact, the C (compiled under the strict flags) equals
//! the Rust of `gains!` bit for bit, and every accepted call keeps the
//! contract of the header against the exact formula (rug).

use polesynth::derive::{derive, DerivedGain};
use polesynth::pipeline::program;
use polesynth::spec::Spec;
use polesynth::{emit, ir};
use polesynth_generated as checked_in;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rug::Rational;
use std::path::{Path, PathBuf};
use std::process::Command;

#[allow(dead_code)]
mod support;

polesynth_macros::gains!(spec = "../tests/data/roll_yaw_named.toml");

const NAMED: &str = "tests/data/roll_yaw_named.toml";
const SETS: [&str; 4] = ["deadbeat", "smooth", "tunable", "charpoly"];

fn load(spec: &str) -> Spec {
    Spec::load(&support::root().join(spec)).unwrap()
}

fn derived(spec: &Spec, set: &str) -> DerivedGain {
    let i = spec.pole_sets.iter().position(|s| s.name == set).unwrap();
    derive(spec, i).unwrap()
}

/// Deterministic rational points away from every condition's zero set
/// (inertias near the paper's, positive rate and step, poles in (−1, 1)).
fn rational_points(nargs: usize) -> Vec<Vec<Rational>> {
    (0..4u32)
        .map(|k| {
            let mut q = vec![
                Rational::from((77_521 + 1_013 * k, 1)),
                Rational::from((274_021 - 2_027 * k, 1)),
                Rational::from((238_845 + 3_001 * k, 1)),
                Rational::from((113 + 7 * k, 100_000)),
                Rational::from((1 + k, 2)),
            ];
            q.extend((0..nargs - 5).map(|j| Rational::from((3 + 2 * j as u32 + k, 17))));
            q
        })
        .collect()
}

#[test]
fn names_make_every_program_smaller_and_each_is_computed_once_exactly() {
    let named = load(NAMED);
    let plain = load("specs/roll_yaw.toml");
    for set in SETS {
        let g = derived(&named, set);
        let p = program(&named, &g).unwrap();
        let q = program(&plain, &derived(&plain, set)).unwrap();
        let (with, without) = (
            p.formula_counts().arithmetic(),
            q.formula_counts().arithmetic(),
        );
        println!("{set}: {with} ops through the names, {without} from the inertias");
        assert!(
            with < without,
            "{set}: {with} ops, not fewer than {without}"
        );
        let used: Vec<&str> = p.named.iter().map(|n| n.name.as_str()).collect();
        assert!(
            used.contains(&"a24") && used.contains(&"a42"),
            "{set}: names used {used:?}"
        );
        // Each name is one node (no second computation of its value) ...
        for n in &p.named {
            assert_eq!(
                p.named.iter().filter(|m| m.name == n.name).count(),
                1,
                "{set}: {} listed twice",
                n.name
            );
        }
        // ... whose exact value is the name's, and the outputs are the
        // derived formulas, at rational points.
        for point in rational_points(p.arguments.len()) {
            let values = p.eval_exact(&point).expect("no division by zero here");
            for n in &p.named {
                let def = named.names.iter().find(|d| d.name == n.name).unwrap();
                let want = polesynth::algebra::RationalFunction::from_expr(&g.ring, &def.value)
                    .unwrap()
                    .eval_rational(&point)
                    .unwrap();
                let got = if n.negated {
                    -values[n.node].clone()
                } else {
                    values[n.node].clone()
                };
                assert_eq!(got, want, "{set}: {} at {point:?}", n.name);
            }
            let outputs = p.eval_outputs_exact(&point).unwrap();
            for (r, v) in g.gain.iter().flatten().zip(&outputs) {
                assert_eq!(&r.eval_rational(&point).unwrap(), v, "{set} at {point:?}");
            }
        }
    }
}

#[test]
fn a_name_that_does_not_shrink_the_program_leaves_it_unchanged() {
    // Jx·Jy + Jz eliminates Jz; the formulas in it are larger.
    let text = std::fs::read_to_string(support::root().join("specs/roll_yaw.toml")).unwrap();
    let path = support::root().join("specs/roll_yaw.toml");
    let plain = Spec::from_str(&path, &text).unwrap();
    let with_name =
        Spec::from_str(&path, &format!("{text}\n[names]\nq = \"Jx*Jy + Jz\"\n")).unwrap();
    for set in SETS {
        let p = program(&with_name, &derived(&with_name, set)).unwrap();
        let q = program(&plain, &derived(&plain, set)).unwrap();
        assert!(p.named.is_empty(), "{set}: {:?}", p.named);
        assert_eq!(p, q, "{set}: the program changed");
    }
}

#[test]
fn a_name_whose_denominator_no_guard_covers_is_not_computed() {
    // s = 1/(Jz − Jy) eliminates Jz, and a24 = Ω/(s·Jx) reads well in it,
    // but Jz − Jy is no validity condition: computing s could divide by
    // zero where the gain is defined.
    let path = support::root().join(NAMED);
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text.replace("[names]\n", "[names]\ns = \"1/(Jz - Jy)\"\n");
    let spec = Spec::from_str(&path, &text).unwrap();
    for set in SETS {
        let p = program(&spec, &derived(&spec, set)).unwrap();
        assert!(
            p.named.iter().all(|n| n.name != "s"),
            "{set}: {:?}",
            p.named
        );
        let divisions = p
            .nodes
            .iter()
            .filter(|op| matches!(op, ir::Op::Div(..)))
            .count();
        assert!(divisions > 0);
    }
}

/// The C of the named spec and a harness: lines `k bits…` call function
/// k (0..4 the f64 sets, 4..8 their f32 twins), answers `rc bits…`.
fn harness() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("emit_names");
    std::fs::create_dir_all(&dir).unwrap();
    let spec = load(NAMED);
    let gains: Vec<DerivedGain> = SETS.iter().map(|s| derived(&spec, s)).collect();
    let unit = polesynth::pipeline::lower(&spec, &gains).unwrap();
    let source = emit::c::source(&unit);
    assert!(
        source.contains("/* -a24, where a24 = (Jz - Jy)*Omega/Jx */")
            && source.contains("/* a42 = -(Jz - Jx)*Omega/Jy */"),
        "the C names what it computes"
    );
    let rust = emit::rust::module(&unit).unwrap();
    assert!(rust.contains("///   a24 = (Jz - Jy)*Omega/Jx (computed once as -t"));
    std::fs::write(dir.join("roll_yaw_named.h"), emit::c::header(&unit)).unwrap();
    std::fs::write(dir.join("roll_yaw_named.c"), source).unwrap();
    let mut calls = String::new();
    for (k, set) in SETS.iter().enumerate() {
        let nargs = gains[k].arguments.len();
        for (j, (ty, suffix, read)) in [
            ("double", "", "memcpy(&d[i], &a[i], 8);"),
            (
                "float",
                "_f32",
                "{ uint32_t b = (uint32_t)a[i]; memcpy(&f[i], &b, 4); }",
            ),
        ]
        .iter()
        .enumerate()
        {
            let v = if *ty == "double" { "d" } else { "f" };
            let args: Vec<String> = (0..nargs).map(|i| format!("{v}[{i}]")).collect();
            calls.push_str(&format!(
                "        case {c}: for (i = 0; i < {nargs}; i++) {{ if (scanf(\"%llx\", &a[i]) != 1) return 1; {read} }}\n\
                 \x20           rc = roll_yaw_named_{set}{suffix}({args}, g{v}); wide = {w}; break;\n",
                c = k + 4 * j,
                args = args.join(", "),
                w = usize::from(*ty == "double"),
            ));
        }
    }
    let main = format!(
        "#include <stdio.h>\n#include <string.h>\n#include <stdint.h>\n#include \"roll_yaw_named.h\"\n\
         int main(void)\n{{\n    int k;\n    while (scanf(\"%d\", &k) == 1) {{\n\
         \x20       unsigned long long a[16];\n        double d[16], gd[4];\n        float f[16], gf[4];\n\
         \x20       int i, rc = 0, wide = 1;\n\
         \x20       memset(gd, 0, sizeof gd);\n        memset(gf, 0, sizeof gf);\n\
         \x20       switch (k) {{\n{calls}        default: return 2;\n        }}\n\
         \x20       printf(\"%d\", rc);\n\
         \x20       for (i = 0; i < 4; i++) {{\n\
         \x20           if (wide) {{ uint64_t b; memcpy(&b, &gd[i], 8); printf(\" %llx\", (unsigned long long)b); }}\n\
         \x20           else {{ uint32_t b; memcpy(&b, &gf[i], 4); printf(\" %x\", (unsigned)b); }}\n\
         \x20       }}\n        printf(\"\\n\");\n    }}\n    return 0;\n}}\n"
    );
    std::fs::write(dir.join("harness.c"), main).unwrap();
    let out = Command::new("gcc")
        .args(support::STRICT)
        .arg("-I")
        .arg(&dir)
        .arg(dir.join("roll_yaw_named.c"))
        .arg(dir.join("harness.c"))
        .arg("-o")
        .arg(dir.join("harness"))
        .output()
        .expect("gcc runs");
    assert!(
        out.status.success() && out.stderr.is_empty(),
        "the named C does not compile cleanly:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir.join("harness")
}

type Answer = Result<Vec<u64>, i32>;

/// The Rust of `gains!` for function `k` at `x` (f32 twins at `x` rounded).
fn rust(k: usize, x: &[f64]) -> Answer {
    let b64 = |r: Result<[[f64; 1]; 4], roll_yaw_named::GainError>| {
        r.map(|g| g.iter().flatten().map(|v| v.to_bits()).collect())
            .map_err(|e| e.code())
    };
    let b32 = |r: Result<[[f32; 1]; 4], roll_yaw_named::GainError>| {
        r.map(|g| g.iter().flatten().map(|v| u64::from(v.to_bits())).collect())
            .map_err(|e| e.code())
    };
    let s: Vec<f32> = x.iter().map(|v| *v as f32).collect();
    match k {
        0 => b64(roll_yaw_named::deadbeat(x[0], x[1], x[2], x[3], x[4])),
        1 => b64(roll_yaw_named::smooth(x[0], x[1], x[2], x[3], x[4])),
        2 => b64(roll_yaw_named::tunable(
            x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8],
        )),
        3 => b64(roll_yaw_named::charpoly(
            x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8],
        )),
        4 => b32(roll_yaw_named::deadbeat_f32(s[0], s[1], s[2], s[3], s[4])),
        5 => b32(roll_yaw_named::smooth_f32(s[0], s[1], s[2], s[3], s[4])),
        6 => b32(roll_yaw_named::tunable_f32(
            s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8],
        )),
        _ => b32(roll_yaw_named::charpoly_f32(
            s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8],
        )),
    }
}

/// The checked-in roll/yaw function (the same gain from the inertias).
fn from_inertias(k: usize, x: &[f64]) -> Option<Vec<f64>> {
    let g = match k {
        0 => checked_in::roll_yaw::deadbeat(x[0], x[1], x[2], x[3], x[4]),
        1 => checked_in::roll_yaw::smooth(x[0], x[1], x[2], x[3], x[4]),
        2 => checked_in::roll_yaw::tunable(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]),
        _ => checked_in::roll_yaw::charpoly(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8]),
    };
    g.ok().map(|g| g.iter().flatten().copied().collect())
}

/// A point for function `k`: inertias within ±30 % of the paper's, with
/// some points near the conditions Jx = Jz and Jx + Jy = Jz, sometimes
/// zero, negative or NaN; rate and step around the reference; poles in
/// (−0.9, 0.9) (charpoly: the coefficients of such poles).
fn point(k: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut x = vec![
        77_521.0 * rng.gen_range(0.7..1.3),
        274_021.0 * rng.gen_range(0.7..1.3),
        238_845.0 * rng.gen_range(0.7..1.3),
        1.13e-3 * rng.gen_range(0.5..2.0),
        rng.gen_range(0.1..2.0),
    ];
    match rng.gen_range(0..20) {
        0 => x[2] = x[0] * (1.0 + rng.gen_range(-1e-9..1e-9)),
        1 => x[2] = (x[0] + x[1]) * (1.0 + rng.gen_range(-1e-9..1e-9)),
        2 => x[rng.gen_range(0..5)] = 0.0,
        3 => x[rng.gen_range(0..5)] *= -1.0,
        4 => x[rng.gen_range(0..5)] = f64::NAN,
        _ => {}
    }
    if k % 4 >= 2 {
        let p: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-0.9..0.9));
        if k % 4 == 2 {
            x.extend(p);
        } else {
            // (z − p1)(z − p2)(z − p3)(z − p4) = z⁴ + c3 z³ + c2 z² + c1 z + c0.
            let mut c = vec![1.0];
            for r in p {
                let mut next = vec![0.0; c.len() + 1];
                for (i, ci) in c.iter().enumerate() {
                    next[i] -= r * ci;
                    next[i + 1] += ci;
                }
                c = next;
            }
            x.extend(&c[..4]);
        }
    }
    x
}

#[test]
fn c_equals_the_rust_of_gains_bit_for_bit_and_keeps_the_contract() {
    let spec = load(NAMED);
    let gains: Vec<DerivedGain> = SETS.iter().map(|s| derived(&spec, s)).collect();
    let exe = harness();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut calls = Vec::new();
    for _ in 0..400 {
        for k in 0..8 {
            let x = point(k, &mut rng);
            let bits: Vec<u64> = if k < 4 {
                x.iter().map(|v| v.to_bits()).collect()
            } else {
                x.iter().map(|v| u64::from((*v as f32).to_bits())).collect()
            };
            calls.push((k, x, bits));
        }
    }
    let lines: Vec<(usize, Vec<u64>)> = calls.iter().map(|(k, _, b)| (*k, b.clone())).collect();
    let answers = support::run_harness_with(&support::HOST, &exe, &lines);
    assert_eq!(answers.len(), calls.len());
    let (mut accepted, mut both, mut named_only, mut inertias_only) = (0, 0, 0, 0);
    let mut worst = [0f64; 2];
    // The unit's code of each condition factor (one per factor for the
    // whole unit).
    let unit_codes = support::condition_codes_of(NAMED);
    // Per function, the unit codes of its own conditions (the programs are
    // built once, not per call).
    let own_codes: Vec<Vec<i32>> = gains
        .iter()
        .map(|g| {
            program(&spec, g)
                .unwrap()
                .guards
                .iter()
                .filter_map(|guard| unit_codes.iter().find(|(f, _)| *f == guard.text))
                .map(|(_, c)| *c)
                .collect()
        })
        .collect();
    for ((k, x, _), (rc, bits)) in calls.iter().zip(&answers) {
        let c: Answer = if *rc == 0 { Ok(bits.clone()) } else { Err(*rc) };
        assert_eq!(c, rust(*k, x), "C and Rust differ: function {k} at {x:?}");
        let single = *k >= 4;
        let ncond = gains[k % 4].conditions.len();
        let own = &own_codes[k % 4];
        assert_eq!(own.len(), ncond, "every condition has its unit code");
        assert!(
            *rc == 0 || *rc == -1 || *rc == -2 || *rc == -32767 || own.contains(rc),
            "undocumented code {rc}"
        );
        if *rc != 0 {
            if !single && from_inertias(*k, x).is_some() {
                // Through the names, Jx + Jy − Jz is Jx·(a24 − a13)/Ω: a
                // difference of two computed quantities, which cancels where
                // Jz ≈ Jx + Jy (a flat body); from the inertias it is an
                // ordered sum of the arguments, accurate everywhere. So the
                // named code may answer INACCURATE there — and only there:
                // losing the contract's 2^-34 from u = 2^-53 needs a
                // cancellation factor Jz/|Jx + Jy − Jz| of about 1e5, and
                // more than 1e4 is allowed for the formulas' constants.
                let flatness = ((x[0] + x[1] - x[2]) / x[2]).abs();
                assert!(
                    *rc == -32767 && flatness < 1e-4,
                    "function {k} refuses ({rc}) where the inertias' code accepts,                      |Jx + Jy - Jz|/Jz = {flatness:e}: {x:?}"
                );
                inertias_only += 1;
            }
            continue;
        }
        accepted += 1;
        // The contract: max |G − g| ≤ ε max |g| against the exact formula
        // at the exact (rounded) inputs, ε = 2^-34 (f64), 2^-10 (f32).
        let q: Vec<Rational> = x
            .iter()
            .map(|v| Rational::from_f64(if single { f64::from(*v as f32) } else { *v }).unwrap())
            .collect();
        let exact: Vec<Rational> = gains[k % 4]
            .gain
            .iter()
            .flatten()
            .map(|r| {
                r.eval_rational(&q)
                    .expect("accepted where the formula is defined")
            })
            .collect();
        let values: Vec<Rational> = bits
            .iter()
            .map(|b| {
                let v = if single {
                    f64::from(f32::from_bits(*b as u32))
                } else {
                    f64::from_bits(*b)
                };
                Rational::from_f64(v).unwrap()
            })
            .collect();
        let err = exact
            .iter()
            .zip(&values)
            .map(|(e, v)| Rational::from(v - e).abs())
            .max()
            .unwrap();
        let size = exact.iter().map(|e| e.clone().abs()).max().unwrap();
        let eps = Rational::from((1, rug::Integer::from(1) << if single { 10 } else { 34 }));
        assert!(
            err <= Rational::from(&size * &eps),
            "function {k}: the contract fails at {x:?}"
        );
        if size > 0 {
            let r = (err / size).to_f64();
            worst[usize::from(single)] = worst[usize::from(single)].max(r);
        }
        if !single {
            if from_inertias(*k, x).is_some() {
                both += 1;
            } else {
                named_only += 1;
            }
        }
    }
    println!(
        "{accepted} of {} calls accepted; f64: {both} accepted by both codes, {named_only} only \
         through the names, {inertias_only} only from the inertias; worst normwise error \
         f64 {:.2e}, f32 {:.2e}",
        calls.len(),
        worst[0],
        worst[1]
    );
    assert!(accepted > calls.len() / 2, "too few accepted: {accepted}");
}
