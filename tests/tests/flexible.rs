//! The flexible-spacecraft models — one rigid axis and two flexible modes
//! (`tests/data/flex2.toml`: n = 6, 8 parameters) or three
//! (`tests/data/flex3.toml`: n = 8, 11 parameters) — through derive,
//! generate, the C build and the exact cross-check. With the pole symbols
//! or the coefficient arguments their rings have 14 to 19 variables, and
//! the lowering to code adds more: beyond the 17 of a one-word monomial,
//! so these models run on the engine's 512-bit monomials.

use polesynth::algebra::{RationalFunction, Ring};
use polesynth::derive::{derive, DerivedGain};
use polesynth::emit;
use polesynth::spec::Spec;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rug::Rational;
use std::path::Path;
use std::process::Command;
use std::sync::Arc;

#[allow(dead_code)]
mod support;

const MODELS: [&str; 2] = ["tests/data/flex2.toml", "tests/data/flex3.toml"];

fn load(rel: &str) -> Spec {
    Spec::load(&support::root().join(rel)).expect("spec loads")
}

fn derived(spec: &Spec) -> Vec<DerivedGain> {
    (0..spec.pole_sets.len())
        .map(|i| derive(spec, i).expect("derives"))
        .collect()
}

/// A physical point: each parameter within ±30 % of its `[values]` entry
/// (a rational with denominator 1000 times the value), and `n` distinct
/// poles in (−0.9, 0.9).
fn physical(spec: &Spec, rng: &mut ChaCha8Rng) -> (Vec<(String, Rational)>, Vec<Rational>) {
    let params = spec
        .parameters
        .iter()
        .map(|p| {
            let v = spec
                .values
                .iter()
                .find(|(n, _)| n == p)
                .map(|(_, v)| v.clone())
                .expect("every parameter has a value");
            let f = Rational::from((rng.gen_range(700..=1300), 1000));
            (p.clone(), v * f)
        })
        .collect();
    let mut poles: Vec<Rational> = Vec::new();
    while poles.len() < spec.n() {
        let p = Rational::from((rng.gen_range(-89..=89), 100));
        if !poles.contains(&p) {
            poles.push(p);
        }
    }
    (params, poles)
}

/// c₀ … c_{n−1} of Π (z − pᵢ), monic, c₀ first.
fn coefficients_of(poles: &[Rational]) -> Vec<Rational> {
    let mut c = vec![Rational::from(1)];
    for r in poles {
        let mut next = vec![Rational::new(); c.len() + 1];
        for (i, ci) in c.iter().enumerate() {
            next[i] -= Rational::from(r * ci);
            next[i + 1] += ci;
        }
        c = next;
    }
    c.truncate(poles.len());
    c
}

/// The values of the gain's run-time arguments at a physical point: the
/// parameters, then the pole symbols (the poles) or the coefficient
/// arguments (the poles' coefficients); a `values` set has none, its poles
/// are the set's own.
fn arguments(g: &DerivedGain, params: &[(String, Rational)], poles: &[Rational]) -> Vec<Rational> {
    let coefficients = coefficients_of(poles);
    g.arguments
        .iter()
        .map(|a| {
            if let Some((_, v)) = params.iter().find(|(n, _)| n == a) {
                return v.clone();
            }
            let (kind, index) = a.split_at(1);
            let i: usize = index.parse().expect("p<i> or c<i>");
            match kind {
                "p" => poles[i - 1].clone(),
                "c" => coefficients[i].clone(),
                _ => panic!("unexpected argument {a}"),
            }
        })
        .collect()
}

/// `x` at the point `values` (one per variable of `ring`), by name.
fn at(ring: &Arc<Ring>, names: &[String], values: &[Rational], x: &RationalFunction) -> Rational {
    let point: Vec<Rational> = ring
        .vars()
        .iter()
        .map(|v| {
            let k = names.iter().position(|n| n == v).expect("an argument");
            values[k].clone()
        })
        .collect();
    x.eval_rational(&point)
        .expect("defined at a physical point")
}

/// Exact determinant by Gaussian elimination over Q.
fn det(mut m: Vec<Vec<Rational>>) -> Rational {
    let n = m.len();
    let mut d = Rational::from(1);
    for k in 0..n {
        let Some(p) = (k..n).find(|&i| m[i][k] != 0) else {
            return Rational::new();
        };
        if p != k {
            m.swap(p, k);
            d = -d;
        }
        d *= &m[k][k];
        let (top, below) = m.split_at_mut(k + 1);
        let pivot = &top[k];
        for row in below.iter_mut() {
            let f = Rational::from(&row[k] / &pivot[k]);
            for (x, y) in row.iter_mut().zip(pivot).skip(k) {
                *x -= Rational::from(&f * y);
            }
        }
    }
    d
}

fn mat_mul(a: &[Vec<Rational>], b: &[Vec<Rational>]) -> Vec<Vec<Rational>> {
    let n = a.len();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    (0..n).fold(Rational::new(), |s, k| {
                        s + Rational::from(&a[i][k] * &b[k][j])
                    })
                })
                .collect()
        })
        .collect()
}

/// The closed loop `A_d + L C` of the observer at the point, exactly.
fn closed_loop(spec: &Spec, g: &DerivedGain, values: &[Rational]) -> Vec<Vec<Rational>> {
    let ring = &g.ring;
    let ev = |e: &polesynth::algebra::expr::Expr| {
        at(
            ring,
            &g.arguments,
            values,
            &RationalFunction::from_expr(ring, e).unwrap(),
        )
    };
    let c: Vec<Vec<Rational>> = spec
        .c()
        .unwrap()
        .iter()
        .map(|r| r.iter().map(ev).collect())
        .collect();
    let l: Vec<Vec<Rational>> = g
        .gain
        .iter()
        .map(|r| {
            r.iter()
                .map(|x| at(ring, &g.arguments, values, x))
                .collect()
        })
        .collect();
    let n = spec.n();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    let lc = (0..c.len()).fold(Rational::new(), |s, r| {
                        s + Rational::from(&l[i][r] * &c[r][j])
                    });
                    ev(&spec.a[i][j]) + lc
                })
                .collect()
        })
        .collect()
}

#[test]
fn flexible_gains_place_the_poles_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    for path in MODELS {
        let spec = load(path);
        for g in derived(&spec) {
            for _ in 0..3 {
                let (params, poles) = physical(&spec, &mut rng);
                let values = arguments(&g, &params, &poles);
                let m = closed_loop(&spec, &g, &values);
                if g.pole_set == "deadbeat" {
                    // Every pole at 0: the closed loop is nilpotent.
                    let mut p = m.clone();
                    for _ in 1..spec.n() {
                        p = mat_mul(&p, &m);
                    }
                    assert!(
                        p.iter().flatten().all(|x| *x == 0),
                        "{path} deadbeat: (A + LC)^n ≠ 0"
                    );
                } else {
                    // n distinct poles, each an eigenvalue: exactly the spectrum.
                    for p in &poles {
                        let mut s = m.clone();
                        for (i, row) in s.iter_mut().enumerate() {
                            row[i] -= p;
                        }
                        assert_eq!(det(s), 0, "{path} {}: {p} is not a pole", g.pole_set);
                    }
                }
            }
        }
    }
}

#[test]
fn flexible_coefficient_form_is_the_symbolic_pole_gain() {
    // The recommended route for large models, `coefficients` with run-time
    // coefficient arguments, gives the symbolic-pole gain once the
    // coefficients are those of the poles: equal exactly at random points.
    let mut rng = ChaCha8Rng::seed_from_u64(30);
    for path in MODELS {
        let spec = load(path);
        let gains = derived(&spec);
        let by_name = |n: &str| gains.iter().find(|g| g.pole_set == n).unwrap();
        let (tunable, coefficients) = (by_name("tunable"), by_name("coefficients"));
        for _ in 0..3 {
            let (params, poles) = physical(&spec, &mut rng);
            let vt = arguments(tunable, &params, &poles);
            let vc = arguments(coefficients, &params, &poles);
            for (rt, rc) in tunable
                .gain
                .iter()
                .flatten()
                .zip(coefficients.gain.iter().flatten())
            {
                assert_eq!(
                    at(&tunable.ring, &tunable.arguments, &vt, rt),
                    at(&coefficients.ring, &coefficients.arguments, &vc, rc),
                    "{path}"
                );
            }
        }
    }
}

/// ε of the f64 functions' contract: 2^-34.
fn eps() -> Rational {
    Rational::from((1, rug::Integer::from(1) << 34))
}

#[test]
fn flexible_c_compiles_cleanly_and_meets_the_contract_against_exact_evaluation() {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    for path in MODELS {
        let spec = load(path);
        // The 3-mode symbolic-pole functions are left out: their lowering
        // to code takes minutes (the IR builder on a 116 kB gain; see
        // docs/performance.md, "Models of real spacecraft size"); the
        // coefficient form is the route for that size, and is tested.
        let gains: Vec<DerivedGain> = derived(&spec)
            .into_iter()
            .filter(|g| !(spec.n() == 8 && g.pole_set == "tunable"))
            .collect();
        let unit = polesynth::pipeline::lower(&spec, &gains).expect("emits");
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("flexible_{}", spec.name));
        std::fs::create_dir_all(&dir).unwrap();
        let name = &spec.name;
        std::fs::write(dir.join(format!("{name}.h")), emit::c::header(&unit)).unwrap();
        std::fs::write(dir.join(format!("{name}.c")), emit::c::source(&unit)).unwrap();
        // Harness: lines `k bits…` call the f64 function of set k and print
        // `rc bits…` of the gain.
        let n = spec.n();
        let mut cases = String::new();
        for (k, g) in gains.iter().enumerate() {
            let args: Vec<String> = (0..g.arguments.len()).map(|i| format!("d[{i}]")).collect();
            cases.push_str(&format!(
                "        case {k}: for (i = 0; i < {}; i++) {{ if (scanf(\"%llx\", &a[i]) != 1) return 1; memcpy(&d[i], &a[i], 8); }}\n\
                 \x20           rc = {name}_{}({}, gain); break;\n",
                g.arguments.len(),
                g.pole_set,
                args.join(", ")
            ));
        }
        let main = format!(
            "#include <stdio.h>\n#include <string.h>\n#include <stdint.h>\n#include \"{name}.h\"\n\
             int main(void)\n{{\n    int k;\n    while (scanf(\"%d\", &k) == 1) {{\n\
             \x20       unsigned long long a[32];\n        double d[32], gain[{n}];\n        int i, rc = 0;\n\
             \x20       memset(gain, 0, sizeof gain);\n\
             \x20       switch (k) {{\n{cases}        default: return 2;\n        }}\n\
             \x20       printf(\"%d\", rc);\n\
             \x20       for (i = 0; i < {n}; i++) {{ uint64_t b; memcpy(&b, &gain[i], 8); printf(\" %llx\", (unsigned long long)b); }}\n\
             \x20       printf(\"\\n\");\n    }}\n    return 0;\n}}\n"
        );
        std::fs::write(dir.join("harness.c"), main).unwrap();
        let out = Command::new("gcc")
            .args(support::STRICT)
            .arg("-I")
            .arg(&dir)
            .arg(dir.join(format!("{name}.c")))
            .arg(dir.join("harness.c"))
            .arg("-o")
            .arg(dir.join("harness"))
            .output()
            .expect("gcc runs");
        assert!(
            out.status.success() && out.stderr.is_empty(),
            "{path}: the generated C does not compile cleanly:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let mut calls = Vec::new();
        let mut inputs = Vec::new();
        for (k, g) in gains.iter().enumerate() {
            for _ in 0..50 {
                let (params, poles) = physical(&spec, &mut rng);
                let x: Vec<f64> = arguments(g, &params, &poles)
                    .iter()
                    .map(|v| v.to_f64())
                    .collect();
                calls.push((k, x.iter().map(|v| v.to_bits()).collect::<Vec<u64>>()));
                inputs.push((k, x));
            }
        }
        let answers = support::run_harness_with(&support::HOST, &dir.join("harness"), &calls);
        let mut accepted = vec![0usize; gains.len()];
        for ((k, x), (rc, bits)) in inputs.iter().zip(&answers) {
            let g = &gains[*k];
            if *rc == -32767 {
                // The running bound could not prove the contract: allowed,
                // counted below.
                continue;
            }
            assert_eq!(
                *rc, 0,
                "{path} {}: code {rc} at a physical point {x:?}",
                g.pole_set
            );
            accepted[*k] += 1;
            // The contract (C) against the exact formula at the exact
            // (binary) inputs: max |G − g| ≤ 2^-34 · max |g|, in Q.
            let q: Vec<Rational> = x.iter().map(|v| Rational::from_f64(*v).unwrap()).collect();
            let (mut err, mut size) = (Rational::new(), Rational::new());
            for (r, b) in g.gain.iter().flatten().zip(bits) {
                let e = at(&g.ring, &g.arguments, &q, r);
                let d = (Rational::from_f64(f64::from_bits(*b)).unwrap() - &e).abs();
                if d > err {
                    err = d;
                }
                let a = e.abs();
                if a > size {
                    size = a;
                }
            }
            assert!(
                err <= size * eps(),
                "{path} {}: the contract fails at {x:?}",
                g.pole_set
            );
        }
        for (g, a) in gains.iter().zip(&accepted) {
            // At physical points nearly every call proves its accuracy; a
            // function that accepted none would test nothing.
            assert!(
                *a >= 25,
                "{path} {}: only {a} of 50 calls returned 0",
                g.pole_set
            );
        }
    }
}
