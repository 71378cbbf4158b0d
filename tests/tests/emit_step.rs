//! The generated observer update `x̂⁺ = A x̂ + B u + L (C x̂ − y)` (the
//! pitch channel has the known torque input Mz, roll/yaw none):
//! * its program is exactly the innovation form (exact evaluation at random
//!   rational points against `A x + B u + L (C x − y)` from the spec's
//!   matrices);
//! * the C (strict flags) and Rust f64 updates are bit-identical, and both
//!   agree with the exact update of the rounded inputs to a few ulps of the
//!   terms' magnitude;
//! * guards: a zero denominator of `A` or `B` returns its code, a NaN input −1,
//!   and the output is left untouched;
//! * over the paper's deadbeat run the innovation form loses less to
//!   round-off than the expanded `(A + L C) x̂ − L y`.

use polesynth::algebra::{RationalFunction, Ring};
use polesynth::emit::Float;
use polesynth::ir::StepProgram;
use polesynth::spec::Spec;
use polesynth_generated::{pitch, roll_yaw, GainError};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rug::Rational;
use std::path::{Path, PathBuf};

mod support;

// The pitch channel as a current estimator, through the macro (the path is
// relative to this package, `tests/`).
polesynth_macros::gains!(
    spec = "data/estimator/pitch_current.toml",
    error = ::polesynth_generated::GainError
);

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn spec(name: &str) -> Spec {
    Spec::load(&root().join("specs").join(format!("{name}.toml"))).unwrap()
}

type Matrix = Vec<Vec<RationalFunction>>;

/// `A`, `B` (empty without known inputs) and `C` of the spec over its
/// parameter ring.
fn matrices(s: &Spec) -> (Matrix, Matrix, Matrix) {
    let ring = Ring::new(&s.parameters).unwrap();
    let m = |rows: &[Vec<polesynth::algebra::expr::Expr>]| -> Vec<Vec<RationalFunction>> {
        rows.iter()
            .map(|r| {
                r.iter()
                    .map(|e| RationalFunction::from_expr(&ring, e).unwrap())
                    .collect()
            })
            .collect()
    };
    let b = s.inputs().map(|i| m(&i.b)).unwrap_or_default();
    (m(&s.a), b, m(s.c().unwrap()))
}

/// The exact update at rational inputs (`u` empty without known inputs).
fn exact_update(
    s: &Spec,
    params: &[Rational],
    gain: &[Rational],
    x: &[Rational],
    y: &[Rational],
    u: &[Rational],
) -> Vec<Rational> {
    let (a, b, c) = matrices(s);
    let (n, m) = (a.len(), c.len());
    let innovation: Vec<Rational> = (0..m)
        .map(|k| {
            let mut e = -y[k].clone();
            for j in 0..n {
                e += c[k][j].eval_rational(params).unwrap() * &x[j];
            }
            e
        })
        .collect();
    (0..n)
        .map(|i| {
            let mut v = Rational::new();
            for j in 0..n {
                v += a[i][j].eval_rational(params).unwrap() * &x[j];
            }
            for (l, ul) in u.iter().enumerate() {
                v += b[i][l].eval_rational(params).unwrap() * ul;
            }
            for k in 0..m {
                v += gain[i * m + k].clone() * &innovation[k];
            }
            v
        })
        .collect()
}

fn program(s: &Spec) -> StepProgram {
    polesynth::pipeline::step_program(s)
        .unwrap()
        .expect("an observer spec has an update")
}

fn rational_point(rng: &mut ChaCha8Rng, k: usize) -> Vec<Rational> {
    (0..k)
        .map(|_| Rational::from((rng.gen_range(-997i64..997), rng.gen_range(1i64..89))))
        .collect()
}

#[test]
fn step_program_is_exactly_the_innovation_form() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for name in ["roll_yaw", "pitch"] {
        let s = spec(name);
        let p = program(&s);
        assert_eq!(p.p, if name == "pitch" { 1 } else { 0 }, "{name}");
        let k = p.parameters;
        let mut checked = 0;
        for _ in 0..40 {
            let point = rational_point(&mut rng, p.program.arguments.len());
            let Some(got) = p.program.eval_outputs_exact(&point) else {
                continue; // a parameter hit a denominator's zero
            };
            let (params, rest) = point.split_at(k);
            let (gain, rest) = rest.split_at(p.n * p.m);
            let (x, rest) = rest.split_at(p.n);
            let (y, u) = rest.split_at(p.m);
            assert_eq!(u.len(), p.p);
            assert_eq!(got, exact_update(&s, params, gain, x, y, u), "{name}");
            checked += 1;
        }
        assert!(checked >= 30, "{name}: only {checked} points evaluated");
    }
}

/// Harness: `unit` (0 roll_yaw, 1 pitch) then the bits of every input;
/// prints the code and the output bits (prefilled with a sentinel).
const HARNESS: &str = r#"
#include <stdio.h>
#include <string.h>
#include <stdint.h>
#include "pitch.h"
#include "roll_yaw.h"

static int read(double *v, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        unsigned long long b;
        if (scanf("%llx", &b) != 1) return 0;
        memcpy(&v[i], &b, 8);
    }
    return 1;
}

static int readf(float *v, int n)
{
    int i;
    for (i = 0; i < n; i++) {
        unsigned long long b;
        uint32_t w;
        if (scanf("%llx", &b) != 1) return 0;
        w = (uint32_t)b;
        memcpy(&v[i], &w, 4);
    }
    return 1;
}

int main(void)
{
    int unit;
    while (scanf("%d", &unit) == 1) {
        double p[5], l[4], x[4], y[1], w[1], out[4];
        float pf[5], lf[4], xf[4], yf[1], wf[1], outf[4];
        int u = unit % 2, single = (unit & 2) != 0, fast = unit >= 4;
        int i, rc, n = u == 0 ? 4 : 2, k = u == 0 ? 5 : 1, m = 1, q = u == 0 ? 0 : 1;
        for (i = 0; i < 4; i++) {
            uint64_t s = 0x7ff4dead7ff4deadULL;
            uint32_t sf = 0x7fa0deadU;
            memcpy(&out[i], &s, 8);
            memcpy(&outf[i], &sf, 4);
        }
        if (!single) {
            if (!read(p, k) || !read(l, n * m) || !read(x, n) || !read(y, m) || !read(w, q)) return 1;
            if (fast)
                rc = u == 0 ? roll_yaw_step_envelope(p[0], p[1], p[2], p[3], p[4], x, y, l, out)
                            : pitch_step_envelope(p[0], x, y, w, l, out);
            else
                rc = u == 0 ? roll_yaw_step(p[0], p[1], p[2], p[3], p[4], x, y, l, out)
                            : pitch_step(p[0], x, y, w, l, out);
            printf("%d", rc);
            for (i = 0; i < n; i++) { uint64_t b; memcpy(&b, &out[i], 8); printf(" %llx", (unsigned long long)b); }
        } else {
            if (!readf(pf, k) || !readf(lf, n * m) || !readf(xf, n) || !readf(yf, m) || !readf(wf, q)) return 1;
            if (fast)
                rc = u == 0 ? roll_yaw_step_envelope_f32(pf[0], pf[1], pf[2], pf[3], pf[4], xf, yf, lf, outf)
                            : pitch_step_envelope_f32(pf[0], xf, yf, wf, lf, outf);
            else
                rc = u == 0 ? roll_yaw_step_f32(pf[0], pf[1], pf[2], pf[3], pf[4], xf, yf, lf, outf)
                            : pitch_step_f32(pf[0], xf, yf, wf, lf, outf);
            printf("%d", rc);
            for (i = 0; i < n; i++) { uint32_t b; memcpy(&b, &outf[i], 4); printf(" %x", (unsigned)b); }
        }
        printf("\n");
    }
    return 0;
}
"#;

/// Compiles the generated C with the harness, once per test process (the
/// tests run in parallel and would otherwise overwrite a running binary).
fn harness() -> PathBuf {
    static EXE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    EXE.get_or_init(build_harness).clone()
}

fn build_harness() -> PathBuf {
    support::build_harness("emit_step", &harness_source())
}

/// [`HARNESS`] with the FPU mode switch of [`support::HARNESS_MODE_C`]:
/// run with the argument `ftz`, it flushes to zero.
fn harness_source() -> String {
    HARNESS.replacen(
        "int main(void)\n{\n",
        &format!(
            "{}\nint main(int argc, char **argv)\n{{\n    if (harness_mode(argc, argv)) return 3;\n",
            support::HARNESS_MODE_C
        ),
        1,
    )
}

/// Runs the harness; units 0 and 1 are the f64 updates of roll/yaw and
/// pitch, 2 and 3 their f32 updates (inputs rounded to float), 4 to 7 the
/// same for the fast paths over the box (`_step_envelope`).
fn run_c(exe: &Path, calls: &[(u8, Vec<f64>)]) -> Vec<(i32, Vec<u64>)> {
    run_c_with(&support::HOST, exe, calls)
}

/// [`run_c`] for a harness built with another toolchain.
fn run_c_with(
    tc: &support::Toolchain,
    exe: &Path,
    calls: &[(u8, Vec<f64>)],
) -> Vec<(i32, Vec<u64>)> {
    let calls: Vec<(usize, Vec<u64>)> = calls
        .iter()
        .map(|(unit, v)| {
            let bits = if unit & 2 != 0 {
                v.iter().map(|x| u64::from((*x as f32).to_bits())).collect()
            } else {
                v.iter().map(|x| x.to_bits()).collect()
            };
            (*unit as usize, bits)
        })
        .collect();
    support::run_harness_with(tc, exe, &calls)
}

/// The f32 update of unit `unit % 2` at `v` rounded to float.
fn rust_step_f32(unit: u8, v: &[f64]) -> Result<Vec<f32>, GainError> {
    let f: Vec<f32> = v.iter().map(|x| *x as f32).collect();
    if unit % 2 == 0 {
        let (x, y) = ([f[9], f[10], f[11], f[12]], [f[13]]);
        let gain = [f[5], f[6], f[7], f[8]];
        roll_yaw::step_f32(f[0], f[1], f[2], f[3], f[4], &x, &y, &gain).map(|r| r.to_vec())
    } else {
        let (x, y, u) = ([f[3], f[4]], [f[5]], [f[6]]);
        let gain = [f[1], f[2]];
        pitch::step_f32(f[0], &x, &y, &u, &gain).map(|r| r.to_vec())
    }
}

/// The update's contract (S), exactly: `max_i |v_i − X_i| ≤ ε (max_i τ_i +
/// σ)` with `X` the exact update at the exact inputs `q`, `τ_i` the sum of
/// the magnitudes of row `i`'s exact terms (`A_ij x_j`, `B_il u_l`,
/// `L_ir e_r`) and
/// `ε`, `σ` the header's (2^-34, 2^-10; the floor from the lowering).
/// Returns the error relative to `max τ + σ`.
fn assert_step_contract(s: &Spec, q: &[Rational], values: &[f64], single: bool) -> f64 {
    let (a, b, c) = matrices(s);
    let (n, m, k) = (a.len(), c.len(), s.parameters.len());
    let (params, rest) = q.split_at(k);
    let (gain, rest) = rest.split_at(n * m);
    let (x, rest) = rest.split_at(n);
    let (y, u) = rest.split_at(m);
    let exact = exact_update(s, params, gain, x, y, u);
    let innovation: Vec<Rational> = (0..m)
        .map(|r| {
            let mut e = -y[r].clone();
            for j in 0..n {
                e += c[r][j].eval_rational(params).unwrap() * &x[j];
            }
            e
        })
        .collect();
    let mut tau = Rational::new();
    let mut err = Rational::new();
    for i in 0..n {
        let mut t = Rational::new();
        for j in 0..n {
            t += (a[i][j].eval_rational(params).unwrap() * &x[j]).abs();
        }
        for (l, ul) in u.iter().enumerate() {
            t += (b[i][l].eval_rational(params).unwrap() * ul).abs();
        }
        for r in 0..m {
            t += (gain[i * m + r].clone() * &innovation[r]).abs();
        }
        if t > tau {
            tau = t;
        }
        let d = (Rational::from_f64(values[i]).unwrap() - &exact[i]).abs();
        if d > err {
            err = d;
        }
    }
    let lowered = polesynth::emit::ast::step(&s.emit, &program(s)).unwrap();
    let contract = lowered
        .get(if single { Float::F32 } else { Float::F64 })
        .contract
        .as_ref()
        .expect("the update has a contract");
    let eps = Rational::from((1, rug::Integer::from(1) << contract.eps_bits));
    let scale = tau + contract.floor.clone().unwrap_or_default();
    let bound = Rational::from(&eps * &scale);
    assert!(
        err <= bound,
        "{}_step{}: error {:e} > eps (max tau + floor) = {:e} at {q:?}",
        s.name,
        if single { "_f32" } else { "" },
        err.to_f64(),
        bound.to_f64()
    );
    (err / scale).to_f64()
}

fn rust_step(unit: u8, v: &[f64]) -> Result<Vec<f64>, GainError> {
    if unit == 0 {
        let (x, y) = ([v[9], v[10], v[11], v[12]], [v[13]]);
        let gain = [v[5], v[6], v[7], v[8]];
        roll_yaw::step(v[0], v[1], v[2], v[3], v[4], &x, &y, &gain).map(|r| r.to_vec())
    } else {
        let (x, y, u) = ([v[3], v[4]], [v[5]], [v[6]]);
        let gain = [v[1], v[2]];
        pitch::step(v[0], &x, &y, &u, &gain).map(|r| r.to_vec())
    }
}

/// Inputs around the paper's reference: inertias ±30 %, rates and steps
/// around Ω = 0.00113, h = 0.5, gains of the deadbeat's size (~1e10) or
/// small, states and measurements of attitude size; for pitch a torque Mz
/// of up to 1 N m.
fn plausible(unit: u8, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut v = Vec::new();
    let gain_scale = if rng.gen_bool(0.5) { 1e10 } else { 1.0 };
    if unit == 0 {
        v.extend([
            77521.0 * rng.gen_range(0.7..1.3),
            274021.0 * rng.gen_range(0.7..1.3),
            238845.0 * rng.gen_range(0.7..1.3),
            0.00113 * rng.gen_range(0.5..2.0),
            rng.gen_range(0.1..1.0),
        ]);
        v.extend((0..4).map(|_| gain_scale * rng.gen_range(-1.0..1.0)));
        v.extend((0..5).map(|_| rng.gen_range(-0.2..0.2)));
    } else {
        v.push(rng.gen_range(0.1..1.0));
        v.extend((0..2).map(|_| rng.gen_range(-3.0..3.0)));
        v.extend((0..3).map(|_| rng.gen_range(-0.2..0.2)));
        v.push(rng.gen_range(-1.0..1.0));
    }
    v
}

#[test]
fn c_and_rust_updates_agree_bit_for_bit_and_with_exact_evaluation() {
    let exe = harness();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let calls: Vec<(u8, Vec<f64>)> = (0..1000)
        .map(|i| {
            let unit = (i % 2) as u8;
            (unit, plausible(unit, &mut rng))
        })
        .collect();
    let c = run_c(&exe, &calls);
    let specs = [spec("roll_yaw"), spec("pitch")];
    let mut worst = 0.0f64;
    for ((unit, v), (rc, bits)) in calls.iter().zip(&c) {
        let rust = rust_step(*unit, v).unwrap();
        assert_eq!(*rc, 0);
        let rust_bits: Vec<u64> = rust.iter().map(|x| x.to_bits()).collect();
        assert_eq!(bits, &rust_bits, "C and Rust differ at {v:?}");
        let s = &specs[*unit as usize];
        let q: Vec<Rational> = v.iter().map(|x| Rational::from_f64(*x).unwrap()).collect();
        let k = s.parameters.len();
        let n = s.n();
        let m = s.m();
        let exact = exact_update(
            s,
            &q[..k],
            &q[k..k + n * m],
            &q[k + n * m..k + n * m + n],
            &q[k + n * m + n..k + n * m + n + m],
            &q[k + n * m + n + m..],
        );
        // The bound is relative to the largest term |L e| + Σ|A x|, not to
        // the result: the update is a sum whose terms may cancel, and each
        // rounding is relative to a term (a handful of roundings in all).
        let scale = v.iter().fold(1e-300f64, |a, x| a.max(x.abs()));
        for (r, e) in rust.iter().zip(&exact) {
            let err = (Rational::from_f64(*r).unwrap() - e).abs().to_f64();
            let term = scale * scale;
            worst = worst.max(err / term);
        }
    }
    println!("worst error relative to the largest input product: {worst:.3e}");
    assert!(worst < 1e-14, "{worst:e}");
}

#[test]
fn guards_return_their_codes_and_leave_the_state_untouched() {
    let exe = harness();
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let base = plausible(0, &mut rng);
    let mut calls = Vec::new();
    let mut want = Vec::new();
    for i in 0..base.len() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut v = base.clone();
            v[i] = bad;
            calls.push((0u8, v));
            want.push(-1);
        }
    }
    // A divides by Jx and by Jy (conditions in the header's order), each
    // returning its unit-wide code.
    let s = program(&spec("roll_yaw"));
    let codes = support::condition_codes("roll_yaw");
    for g in &s.program.guards {
        let mut v = base.clone();
        let at = s
            .program
            .arguments
            .iter()
            .position(|a| *a == g.text)
            .unwrap();
        v[at] = 0.0;
        calls.push((0u8, v));
        want.push(codes.iter().find(|(f, _)| *f == g.text).unwrap().1);
    }
    // An overflowing update (state and gain near the largest double): the
    // overflow code, distinct from a non-finite input's.
    let mut v = base.clone();
    v[5] = 1e300;
    v[9] = 1e300;
    v[13] = -1e300;
    calls.push((0u8, v));
    want.push(-2);
    // Pitch: a non-finite torque is a non-finite input like any other.
    let pitch_base = plausible(1, &mut rng);
    for bad in [f64::NAN, f64::INFINITY] {
        let mut v = pitch_base.clone();
        v[6] = bad;
        calls.push((1u8, v));
        want.push(-1);
    }
    let c = run_c(&exe, &calls);
    for (((unit, v), (rc, bits)), w) in calls.iter().zip(&c).zip(&want) {
        assert_eq!(rc, w, "at {v:?}");
        assert!(
            bits.iter().all(|b| *b == 0x7ff4dead7ff4dead),
            "output written at {v:?}"
        );
        let r = rust_step(*unit, v).unwrap_err();
        assert_eq!(r.code(), *w);
    }
}

/// The paper's deadbeat run (roll/yaw, the generated f64 deadbeat gain at
/// the spec's values, true state the paper's initial condition, estimate from zero):
/// the innovation form's distance from the exact-arithmetic run of the same
/// f64 gain, against the expanded form `(A + L C) x̂ − L y` in f64.
#[test]
fn innovation_form_loses_less_than_the_expanded_form() {
    let s = spec("roll_yaw");
    let values: Vec<(String, Rational)> = s.values.clone();
    let pv = |n: &str| values.iter().find(|(m, _)| m == n).unwrap().1.to_f64();
    let g = roll_yaw::deadbeat(pv("Jx"), pv("Jy"), pv("Jz"), pv("Omega"), pv("h")).unwrap();
    let q: Vec<Rational> = s
        .parameters
        .iter()
        .map(|p| values.iter().find(|(n, _)| n == p).unwrap().1.clone())
        .collect();
    let (a, _, c) = matrices(&s);
    let af: Vec<Vec<f64>> = a
        .iter()
        .map(|r| {
            r.iter()
                .map(|e| e.eval_rational(&q).unwrap().to_f64())
                .collect()
        })
        .collect();
    let cf: Vec<f64> = c[0]
        .iter()
        .map(|e| e.eval_rational(&q).unwrap().to_f64())
        .collect();
    let lf: Vec<f64> = (0..4).map(|i| g[i][0]).collect();
    let p: Vec<f64> = s
        .parameters
        .iter()
        .map(|n| values.iter().find(|(m, _)| m == n).unwrap().1.to_f64())
        .collect();
    // Closed-loop matrix of the expanded form, rounded once.
    let acl: Vec<Vec<f64>> = (0..4)
        .map(|i| (0..4).map(|j| af[i][j] + lf[i] * cf[j]).collect())
        .collect();
    let mut truth = [0.1, 0.005, -0.1, 0.002];
    let (mut inno, mut expd) = ([0.0f64; 4], [0.0f64; 4]);
    let mut exact: Vec<Rational> = vec![Rational::new(); 4];
    let lq: Vec<Rational> = lf.iter().map(|x| Rational::from_f64(*x).unwrap()).collect();
    let (mut worst_inno, mut worst_expd) = (0.0f64, 0.0f64);
    for step in 1..=30 {
        let y = truth[0];
        let yq = Rational::from_f64(y).unwrap();
        let gain = [lf[0], lf[1], lf[2], lf[3]];
        inno = roll_yaw::step(p[0], p[1], p[2], p[3], p[4], &inno, &[y], &gain).unwrap();
        let mut next = [0.0; 4];
        for (i, v) in next.iter_mut().enumerate() {
            *v = (0..4).map(|j| acl[i][j] * expd[j]).sum::<f64>() - lf[i] * y;
        }
        expd = next;
        let lflat: Vec<Rational> = lq.clone();
        exact = exact_update(&s, &q, &lflat, &exact, &[yq], &[]);
        // After the transient (the deadbeat run settles at step 4 in exact
        // arithmetic, step 8 in f64): what the flight code would report.
        if step >= 8 {
            for i in 0..4 {
                let e = exact[i].to_f64();
                worst_inno = worst_inno.max((inno[i] - e).abs());
                worst_expd = worst_expd.max((expd[i] - e).abs());
            }
        }
        if std::env::var_os("STEP_DEBUG").is_some() {
            println!(
                "{step}: inno {:?} expd {:?} exact {:?}",
                inno,
                expd,
                exact.iter().map(|e| e.to_f64()).collect::<Vec<_>>()
            );
        }
        let mut t = [0.0; 4];
        for (i, v) in t.iter_mut().enumerate() {
            *v = (0..4).map(|j| af[i][j] * truth[j]).sum();
        }
        truth = t;
    }
    println!("largest distance from the exact run over steps 8-30: innovation {worst_inno:.3e}, expanded {worst_expd:.3e}");
    // Measured: 3.2e-7 against 0.67. Every step injects round-off that the
    // error dynamics amplify by up to max_j ‖(A + L C)^j‖ (~1e9 here) before
    // the deadbeat flush. The expanded form computes (A + L C) x̂ and L y,
    // each ~|L|·|y| ~ 1e8, and cancels them: ~1e-8 injected per step. The
    // innovation form scales the small difference C x̂ − y instead, so after
    // the transient it injects round-off of the size of A x̂ (~1e-17).
    assert!(worst_inno < 1e-6, "innovation form {worst_inno:e}");
    assert!(
        worst_expd > 1e3 * worst_inno,
        "innovation {worst_inno:e} vs expanded {worst_expd:e}"
    );
}

/// A hostile value: special values, subnormals, extreme magnitudes or
/// arbitrary bit patterns, else a plausible one.
fn hostile(plausible: f64, rng: &mut ChaCha8Rng) -> f64 {
    match rng.gen_range(0..10) {
        0 => [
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
        ][rng.gen_range(0..10)],
        1 => {
            f64::from_bits(rng.gen_range(1..(1u64 << 52)))
                * if rng.gen_bool(0.5) { 1.0 } else { -1.0 }
        }
        2 => f64::from_bits(rng.gen()),
        3 => plausible * 10f64.powi(rng.gen_range(-300..300)),
        _ => plausible,
    }
}

/// 100,000 hostile inputs per update and precision (the full figure for
/// the gain functions is in docs/reliability.md §6): every return code
/// documented, C and Rust identical in code and bits, nothing non-finite
/// written, a rejected call leaves the output untouched, and every accepted
/// call meets the update's contract (S) against exact evaluation (every
/// `POLESYNTH_STEP_EXACT_EVERY`-th, default every tenth).
#[test]
fn hostile_inputs_never_write_non_finite_values_and_keep_the_contract() {
    let exe = harness();
    let get = |k: &str, d: usize| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let n = get("POLESYNTH_STEP_SWEEP_N", 100_000);
    let exact_every = get("POLESYNTH_STEP_EXACT_EVERY", 10).max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let calls: Vec<(u8, Vec<f64>)> = (0..2 * n)
        .map(|i| {
            let unit = (i % 4) as u8;
            let base = plausible(unit % 2, &mut rng);
            (unit, base.iter().map(|&x| hostile(x, &mut rng)).collect())
        })
        .collect();
    let c = run_c(&exe, &calls);
    let specs = [spec("roll_yaw"), spec("pitch")];
    // Documented codes: 0, −1, the inaccurate code, and −(2 + i) for the
    // update's conditions (roll/yaw's A divides by Jx and Jy; pitch's A and
    // B divide by constants only).
    let conditions = [
        program(&specs[0]).program.guards.len(),
        program(&specs[1]).program.guards.len(),
    ];
    assert_eq!(conditions, [2, 0]);
    let unit_codes: Vec<Vec<i32>> = ["roll_yaw", "pitch"]
        .iter()
        .zip(&specs)
        .map(|(name, s)| {
            let codes = support::condition_codes(name);
            program(s)
                .program
                .guards
                .iter()
                .map(|g| codes.iter().find(|(f, _)| *f == g.text).unwrap().1)
                .collect()
        })
        .collect();
    let mut counts = std::collections::BTreeMap::new();
    let mut accepted = [0usize; 4];
    let mut worst = [0f64; 4];
    for ((unit, v), (rc, bits)) in calls.iter().zip(&c) {
        let (u, single) = ((*unit % 2) as usize, *unit >= 2);
        *counts.entry((*unit, *rc)).or_insert(0usize) += 1;
        // Success, a non-finite input, an overflow, an unproved accuracy,
        // or one of the update's conditions under its unit-wide code.
        let ok_code =
            *rc == 0 || *rc == -1 || *rc == -2 || *rc == -32767 || unit_codes[u].contains(rc);
        assert!(ok_code, "undocumented code {rc} at {v:?}");
        let rust: Result<Vec<f64>, GainError> = if single {
            rust_step_f32(*unit, v).map(|r| r.iter().map(|x| f64::from(*x)).collect())
        } else {
            rust_step(*unit, v)
        };
        match &rust {
            Ok(x) => {
                assert_eq!(*rc, 0, "C {rc}, Rust Ok at {v:?}");
                let rb: Vec<u64> = if single {
                    x.iter().map(|y| u64::from((*y as f32).to_bits())).collect()
                } else {
                    x.iter().map(|y| y.to_bits()).collect()
                };
                assert_eq!(bits, &rb, "C and Rust differ at {v:?}");
                assert!(
                    x.iter().all(|y| y.is_finite()),
                    "non-finite written at {v:?}"
                );
                accepted[*unit as usize] += 1;
                if (accepted[*unit as usize] - 1) % exact_every == 0 {
                    let q: Vec<Rational> = v
                        .iter()
                        .map(|x| {
                            let x = if single { f64::from(*x as f32) } else { *x };
                            Rational::from_f64(x).unwrap()
                        })
                        .collect();
                    let r = assert_step_contract(&specs[u], &q, x, single);
                    worst[*unit as usize] = worst[*unit as usize].max(r);
                }
            }
            Err(e) => {
                assert_eq!(*rc, e.code(), "codes differ at {v:?}");
                let sentinel = if single {
                    0x7fa0dead
                } else {
                    0x7ff4dead7ff4dead
                };
                assert!(
                    bits.iter().all(|b| *b == sentinel),
                    "rejected call wrote at {v:?}"
                );
            }
        }
    }
    println!(
        "step sweep, {n} inputs per precision: (unit, code) → count {counts:?}; accepted \
         {accepted:?}, worst error / (max tau + floor) {worst:?} (units: roll_yaw, pitch, \
         roll_yaw f32, pitch f32)"
    );
}

/// The updates on two other architectures (Debian's cross compilers under
/// `qemu-user`, as for the gain functions in `emit_c.rs`): the same codes
/// and bits as on x86-64 for plausible states, measurements and gains, in
/// f64 and f32. Skipped with a note where the packages are missing, unless
/// `POLESYNTH_REQUIRE_CROSS` is set.
#[test]
fn other_architectures_update_with_the_same_bits_as_x86_64() {
    let required = std::env::var_os("POLESYNTH_REQUIRE_CROSS").is_some();
    let mut rng = ChaCha8Rng::seed_from_u64(0xa4c5);
    let calls: Vec<(u8, Vec<f64>)> = (0..2000)
        .map(|i| {
            let unit = (i % 4) as u8;
            (unit, plausible(unit % 2, &mut rng))
        })
        .collect();
    let host = run_c(&harness(), &calls);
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
        let exe = support::build_harness_with(tc, "emit_step", &harness_source());
        let theirs = run_c_with(tc, &exe, &calls);
        assert_eq!(theirs.len(), host.len(), "{}: answers missing", tc.name);
        let differing = (0..host.len()).filter(|&i| theirs[i] != host[i]).count();
        assert_eq!(
            differing,
            0,
            "{}: {differing} of {} updates differ from x86-64",
            tc.name,
            calls.len()
        );
        println!(
            "{}: {} updates bit-identical to x86-64",
            tc.name,
            calls.len()
        );
    }
}

/// The pitch channel as a current estimator (`[emit] estimator =
/// "current"`): the update is exactly `x̂⁻ = A x̂ + B u`, `x̂⁺ = x̂⁻ +
/// M (C x̂⁻ − y)` at random rational points; each explicit pole set's gain
/// M makes the error dynamics `(I + M C) A` have exactly the pole set's
/// characteristic polynomial, and the predictor's gain of the same set is
/// `L = A M` (one output: both gains are unique, and `A + A M C =
/// A (I + M C)` has the spectrum of `(I + M C) A`).
#[test]
fn current_estimator_update_and_gain_are_exact() {
    use polesynth::linalg::q::{charpoly, mul};
    let s = Spec::load(&root().join("tests/data/estimator/pitch_current.toml")).unwrap();
    let predictor = spec("pitch");
    assert_eq!(s.convention(), "eig(A + L C A)");
    let p = program(&s);
    assert!(p.current && !program(&predictor).current);
    let (a, b, c) = matrices(&s);
    let mut rng = ChaCha8Rng::seed_from_u64(30);
    let mut checked = 0;
    for _ in 0..40 {
        let point = rational_point(&mut rng, p.program.arguments.len());
        let Some(got) = p.program.eval_outputs_exact(&point) else {
            continue;
        };
        let (params, rest) = point.split_at(p.parameters);
        let (gain, rest) = rest.split_at(p.n * p.m);
        let (x, rest) = rest.split_at(p.n);
        let (y, u) = rest.split_at(p.m);
        let at = |r: &RationalFunction| r.eval_rational(params).unwrap();
        let prior: Vec<Rational> = (0..p.n)
            .map(|i| {
                let mut v = Rational::new();
                for j in 0..p.n {
                    v += at(&a[i][j]) * &x[j];
                }
                for (l, ul) in u.iter().enumerate() {
                    v += at(&b[i][l]) * ul;
                }
                v
            })
            .collect();
        let want: Vec<Rational> = (0..p.n)
            .map(|i| {
                let mut v = prior[i].clone();
                for k in 0..p.m {
                    let mut e = -y[k].clone();
                    for j in 0..p.n {
                        e += at(&c[k][j]) * &prior[j];
                    }
                    v += gain[i * p.m + k].clone() * e;
                }
                v
            })
            .collect();
        assert_eq!(got, want, "the current-form update");
        checked += 1;
    }
    assert!(checked >= 30, "only {checked} points evaluated");

    let values: Vec<(String, Rational)> = s
        .parameters
        .iter()
        .cloned()
        .zip(s.numeric_values(&[]).unwrap())
        .collect();
    let point: Vec<Rational> = values.iter().map(|(_, v)| v.clone()).collect();
    let eval = |m: &[Vec<RationalFunction>]| -> Vec<Vec<Rational>> {
        m.iter()
            .map(|r| r.iter().map(|x| x.eval_rational(&point).unwrap()).collect())
            .collect()
    };
    let (aq, cq) = (eval(&a), eval(&c));
    let mut sets = 0;
    for (i, set) in s.pole_sets.iter().enumerate() {
        let polesynth::place::NumericPoles::Poles(poles) =
            polesynth::place::numeric_poles(set, &values, i).unwrap()
        else {
            continue; // run-time pole symbols
        };
        let m = eval(&polesynth::derive::derive(&s, i).unwrap().gain);
        let l = eval(&polesynth::derive::derive(&predictor, i).unwrap().gain);
        // (I + M C) A
        let mut i_mc = mul(&m, &cq);
        for (k, row) in i_mc.iter_mut().enumerate() {
            row[k] += 1u32;
        }
        let error_dynamics = mul(&i_mc, &aq);
        assert_eq!(
            charpoly(&error_dynamics),
            polesynth::place::charpoly_of(&poles),
            "pole set `{}`: the spectrum of (I + M C) A",
            set.name
        );
        assert_eq!(l, mul(&aq, &m), "pole set `{}`: L = A M", set.name);
        sets += 1;
    }
    assert_eq!(sets, 2, "deadbeat and smooth");
}

/// Harness of the generated current-estimator pitch channel: each line is
/// `h x0 x1 y mz l0 l1` (f64 bits); prints the update's code and bits, then
/// the `smooth` gain's code and bits at h.
const CURRENT_HARNESS: &str = r#"
#include <stdio.h>
#include <string.h>
#include <stdint.h>
#include "pitch_current.h"

int main(void)
{
    for (;;) {
        double v[7], out[2], gain[2];
        int i, rc;
        for (i = 0; i < 7; i++) {
            unsigned long long b;
            if (scanf("%llx", &b) != 1) return 0;
            memcpy(&v[i], &b, 8);
        }
        out[0] = out[1] = gain[0] = gain[1] = 0.0;
        rc = pitch_current_step(v[0], &v[1], &v[3], &v[4], &v[5], out);
        printf("%d", rc);
        for (i = 0; i < 2; i++) { uint64_t b; memcpy(&b, &out[i], 8); printf(" %llx", (unsigned long long)b); }
        rc = pitch_current_smooth(v[0], gain);
        printf(" %d", rc);
        for (i = 0; i < 2; i++) { uint64_t b; memcpy(&b, &gain[i], 8); printf(" %llx", (unsigned long long)b); }
        printf("\n");
    }
}
"#;

/// The current-estimator pitch channel generated as C (strict flags) and
/// expanded by `gains!` as Rust: the updates and the gains are bit for bit
/// the same at random inputs, the update is the exact current-form update
/// of its (rounded) inputs to 2^-40 of its terms' magnitude, and the gain
/// is the exact M at h to 2^-45 relative.
#[test]
fn current_estimator_c_and_macro_rust_agree_bit_for_bit() {
    use std::io::Write;
    let path = root().join("tests/data/estimator/pitch_current.toml");
    let s = Spec::load(&path).unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("emit-step-current");
    let out = assert_cmd::Command::cargo_bin("polesynth")
        .unwrap()
        .args(["generate", "--lang", "c", "--out"])
        .arg(&dir)
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let c_dir = dir.join("c");
    std::fs::write(c_dir.join("harness.c"), CURRENT_HARNESS).unwrap();
    let exe = c_dir.join("harness");
    let cc = std::process::Command::new("gcc")
        .args(support::STRICT)
        .arg(c_dir.join("harness.c"))
        .arg(c_dir.join("pitch_current.c"))
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(
        cc.status.success() && cc.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );

    let mut rng = ChaCha8Rng::seed_from_u64(3030);
    let points: Vec<[f64; 7]> = (0..300)
        .map(|_| {
            [
                rng.gen_range(0.25..1.0),
                rng.gen_range(-0.2..0.2),
                rng.gen_range(-0.01..0.01),
                rng.gen_range(-0.2..0.2),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-3.0..1.0),
                rng.gen_range(-4.0..1.0),
            ]
        })
        .collect();
    let mut input = String::new();
    for v in &points {
        let line: Vec<String> = v.iter().map(|x| format!("{:x}", x.to_bits())).collect();
        input.push_str(&line.join(" "));
        input.push('\n');
    }
    let mut child = std::process::Command::new(&exe)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success());
    let text = String::from_utf8(output.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), points.len());

    let (a, b, c) = matrices(&s);
    let smooth = s.pole_sets.iter().position(|p| p.name == "smooth").unwrap();
    let m_exact = polesynth::derive::derive(&s, smooth).unwrap().gain;
    for (v, line) in points.iter().zip(lines) {
        let f: Vec<&str> = line.split_whitespace().collect();
        let bits = |i: usize| u64::from_str_radix(f[i], 16).unwrap();
        let rust = pitch_current::step(v[0], &[v[1], v[2]], &[v[3]], &[v[4]], &[v[5], v[6]])
            .expect("finite inputs inside the model's domain");
        assert_eq!(f[0], "0", "C update code at {v:?}");
        assert_eq!(
            [bits(1), bits(2)],
            rust.map(f64::to_bits),
            "C vs Rust update at {v:?}"
        );
        let gain = pitch_current::smooth(v[0]).unwrap();
        assert_eq!(f[3], "0");
        assert_eq!(
            [bits(4), bits(5)],
            [gain[0][0].to_bits(), gain[1][0].to_bits()]
        );

        // The exact current-form update at the rounded inputs.
        let q: Vec<Rational> = v.iter().map(|x| Rational::from_f64(*x).unwrap()).collect();
        let params = &q[..1];
        let at = |r: &RationalFunction| r.eval_rational(params).unwrap();
        let mut terms = Rational::new();
        let prior: Vec<Rational> = (0..2)
            .map(|i| {
                let mut p = Rational::new();
                for j in 0..2 {
                    let t = at(&a[i][j]) * &q[1 + j];
                    terms += t.clone().abs();
                    p += t;
                }
                let t = at(&b[i][0]) * &q[4];
                terms += t.clone().abs();
                p + t
            })
            .collect();
        let mut e = -q[3].clone();
        for j in 0..2 {
            e += at(&c[0][j]) * &prior[j];
        }
        for i in 0..2 {
            let t = q[5 + i].clone() * &e;
            terms += t.clone().abs();
            let want = Rational::from(&prior[i] + &t);
            let err = (Rational::from_f64(rust[i]).unwrap() - want).abs();
            let bound = terms.clone() / Rational::from(rug::Integer::from(1) << 40u32);
            assert!(err <= bound, "x̂[{i}] at {v:?}: error {:e}", err.to_f64());
            let m = m_exact[i][0].eval_rational(params).unwrap().to_f64();
            assert!(
                (gain[i][0] - m).abs() <= m.abs() * 2f64.powi(-45),
                "M[{i}] at h = {}: {} vs exact {m}",
                v[0],
                gain[i][0]
            );
        }
    }
}

/// The fast path of the update of specs/`name`.toml as `generate` builds
/// it (its box and certificate), once per test process.
fn step_fast_path(name: &str) -> &'static polesynth::emit::StepFastPath {
    use polesynth::emit::StepFastPath;
    static PATHS: std::sync::OnceLock<Vec<StepFastPath>> = std::sync::OnceLock::new();
    let all = PATHS.get_or_init(|| {
        ["roll_yaw", "pitch"]
            .iter()
            .map(|n| {
                let unit = polesynth::pipeline::generate(
                    &spec(n),
                    &polesynth::pipeline::Budget::unlimited(),
                    &polesynth::pipeline::Quiet,
                )
                .unwrap();
                unit.step_envelope.expect("the spec bounds x and y")
            })
            .collect()
    });
    &all[usize::from(name == "pitch")]
}

/// The fast path in Rust at `v` (unit as for the harness, 4 to 7).
fn rust_step_envelope(unit: u8, v: &[f64]) -> Result<Vec<f64>, GainError> {
    if unit & 2 != 0 {
        let f: Vec<f32> = v.iter().map(|x| *x as f32).collect();
        let r = if unit % 2 == 0 {
            let (x, y, gain) = (
                [f[9], f[10], f[11], f[12]],
                [f[13]],
                [f[5], f[6], f[7], f[8]],
            );
            roll_yaw::step_envelope_f32(f[0], f[1], f[2], f[3], f[4], &x, &y, &gain)
                .map(|r| r.to_vec())
        } else {
            let (x, y, u, gain) = ([f[3], f[4]], [f[5]], [f[6]], [f[1], f[2]]);
            pitch::step_envelope_f32(f[0], &x, &y, &u, &gain).map(|r| r.to_vec())
        };
        return r.map(|r| r.iter().map(|&x| f64::from(x)).collect());
    }
    if unit % 2 == 0 {
        let (x, y, gain) = (
            [v[9], v[10], v[11], v[12]],
            [v[13]],
            [v[5], v[6], v[7], v[8]],
        );
        roll_yaw::step_envelope(v[0], v[1], v[2], v[3], v[4], &x, &y, &gain).map(|r| r.to_vec())
    } else {
        let (x, y, u, gain) = ([v[3], v[4]], [v[5]], [v[6]], [v[1], v[2]]);
        pitch::step_envelope(v[0], &x, &y, &u, &gain).map(|r| r.to_vec())
    }
}

/// The box of a fast path as numbers of the format: each end rounded
/// inward, as the generated box test holds it (f32 ends as f64 values).
fn format_box(fast: &polesynth::emit::StepFastPath, ty: Float) -> Vec<(f64, f64)> {
    use polesynth::emit::ast::inward;
    fast.bx
        .iter()
        .map(|iv| {
            let lo = inward(&iv.lo, ty, true).unwrap().to_f64();
            let hi = inward(&iv.hi, ty, false).unwrap().to_f64();
            (lo, hi)
        })
        .collect()
}

/// A point of the box: each coordinate an end (a quarter of the time
/// each) or uniform between them (rounded to the format).
fn box_point(b: &[(f64, f64)], single: bool, corner: bool, rng: &mut ChaCha8Rng) -> Vec<f64> {
    b.iter()
        .map(|&(lo, hi)| {
            let pick = if corner {
                rng.gen_range(0..2)
            } else {
                rng.gen_range(0..4)
            };
            let x = match pick {
                0 => lo,
                1 => hi,
                _ => lo + (hi - lo) * rng.gen_range(0.0..1.0),
            };
            let x = if single { f64::from(x as f32) } else { x };
            x.clamp(lo, hi)
        })
        .collect()
}

/// The fast path over its box (roll/yaw, pitch with its torque; f64 and
/// f32): at corners and random points (fixed seed) the C and Rust results
/// are the same bits, the same as the general update's, and within the
/// certified per-state bound of the exact update at the same inputs
/// (rug); an input just outside the box, NaN or infinite returns
/// OUTSIDE_ENVELOPE with the state untouched, in C and Rust.
#[test]
fn step_envelope_is_within_its_certified_bound_over_its_box() {
    let exe = harness();
    let mut rng = ChaCha8Rng::seed_from_u64(28);
    let specs = [spec("roll_yaw"), spec("pitch")];
    for unit in 4u8..8 {
        let model = unit % 2;
        let single = unit & 2 != 0;
        let ty = if single { Float::F32 } else { Float::F64 };
        let s = &specs[model as usize];
        let fast = step_fast_path(&s.name);
        let bounds = if single {
            &fast.certificate.f32
        } else {
            &fast.certificate.f64
        };
        let b = format_box(fast, ty);
        let points: Vec<Vec<f64>> = (0..300)
            .map(|i| box_point(&b, single, i < 100, &mut rng))
            .collect();
        let calls: Vec<(u8, Vec<f64>)> = points.iter().map(|v| (unit, v.clone())).collect();
        let general: Vec<(u8, Vec<f64>)> = points.iter().map(|v| (unit - 4, v.clone())).collect();
        let c = run_c(&exe, &calls);
        let g = run_c(&exe, &general);
        let (k, n, m) = (s.parameters.len(), s.n(), s.m());
        let mut worst = 0.0f64;
        for ((v, (rc, bits)), (grc, gbits)) in points.iter().zip(&c).zip(&g) {
            assert_eq!(*rc, 0, "{}: refused a point of its box {v:?}", s.name);
            let got: Vec<f64> = if single {
                bits.iter()
                    .map(|&w| f64::from(f32::from_bits(w as u32)))
                    .collect()
            } else {
                bits.iter().map(|&w| f64::from_bits(w)).collect()
            };
            let rust = rust_step_envelope(unit, v).unwrap();
            assert_eq!(
                got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                rust.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "{}: C and Rust differ at {v:?}",
                s.name
            );
            if *grc == 0 {
                assert_eq!(
                    bits, gbits,
                    "{}: fast path and general update differ",
                    s.name
                );
            }
            let q: Vec<Rational> = v.iter().map(|x| Rational::from_f64(*x).unwrap()).collect();
            let exact = exact_update(
                s,
                &q[..k],
                &q[k..k + n * m],
                &q[k + n * m..k + n * m + n],
                &q[k + n * m + n..k + n * m + n + m],
                &q[k + n * m + n + m..],
            );
            for (i, ((x, e), &b)) in got.iter().zip(&exact).zip(bounds).enumerate() {
                let err = (Rational::from_f64(*x).unwrap() - e).abs();
                assert!(
                    err <= Rational::from_f64(b).unwrap(),
                    "{}_step_envelope{}: state {i} error {:e} > certified {b:e} at {v:?}",
                    s.name,
                    if single { "_f32" } else { "" },
                    err.to_f64(),
                );
                worst = worst.max(err.to_f64() / b);
            }
        }
        println!(
            "{}_step_envelope ({}): largest error / certified bound {worst:.3e}",
            s.name,
            ty.name()
        );
        // Outside: each input just beyond either end, NaN and infinite.
        let base = box_point(&b, single, false, &mut rng);
        let mut outside = Vec::new();
        for (i, &(lo, hi)) in b.iter().enumerate() {
            let (below, above) = if single {
                (
                    f64::from((lo as f32).next_down()),
                    f64::from((hi as f32).next_up()),
                )
            } else {
                (lo.next_down(), hi.next_up())
            };
            for bad in [below, above, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut v = base.clone();
                v[i] = bad;
                outside.push((unit, v));
            }
        }
        let c = run_c(&exe, &outside);
        let sentinel = if single {
            0x7fa0dead
        } else {
            0x7ff4dead7ff4dead
        };
        for ((_, v), (rc, bits)) in outside.iter().zip(&c) {
            assert_eq!(*rc, polesynth::emit::ast::OUTSIDE_ENVELOPE, "at {v:?}");
            assert!(
                bits.iter().all(|w| *w == sentinel),
                "state written at {v:?}"
            );
            assert_eq!(
                rust_step_envelope(unit, v).unwrap_err(),
                GainError::OutsideEnvelope
            );
        }
    }
}

/// The hostile sweep of the updates a second time with the FPU flushing
/// to zero (MXCSR FTZ|DAZ, set by the harness, never by the generated
/// code), half of the inputs scaled so that the products of the update
/// (`A_ij x_j`, `L_ir e_r`) land near or below the smallest normal number
/// of the format: every code documented, nothing written on a refusal,
/// only finite values on success, and every success within the contract
/// (S) against exact evaluation at the inputs as read (a subnormal input,
/// or a subnormal entry of the result, is zero under DAZ). Some answers
/// must differ from the IEEE mode's in each format (the mode was reached).
#[test]
fn hostile_updates_under_flush_to_zero_keep_the_contract() {
    let exe = harness();
    let mut rng = ChaCha8Rng::seed_from_u64(0xf75);
    let calls: Vec<(u8, Vec<f64>)> = (0..4000)
        .map(|i| {
            let unit = (i % 4) as u8;
            let emin: i32 = if unit >= 2 { -126 } else { -1022 };
            let base = plausible(unit % 2, &mut rng);
            let v: Vec<f64> = if i % 8 < 4 {
                let k = rng.gen_range(emin / 2 - 20..=emin / 2 + 8);
                base.iter()
                    .map(|&x| {
                        if rng.gen_bool(0.7) {
                            x * 2f64.powi(k)
                        } else {
                            x
                        }
                    })
                    .collect()
            } else {
                base.iter().map(|&x| hostile(x, &mut rng)).collect()
            };
            (unit, v)
        })
        .collect();
    let bits_of = |unit: u8, v: &[f64]| -> Vec<u64> {
        if unit >= 2 {
            v.iter().map(|x| u64::from((*x as f32).to_bits())).collect()
        } else {
            v.iter().map(|x| x.to_bits()).collect()
        }
    };
    let raw: Vec<(usize, Vec<u64>)> = calls
        .iter()
        .map(|(unit, v)| (*unit as usize, bits_of(*unit, v)))
        .collect();
    let flushed = support::run_harness_in(&support::HOST, &exe, true, &raw);
    let ieee = run_c(&exe, &calls);
    let specs = [spec("roll_yaw"), spec("pitch")];
    let unit_codes: Vec<Vec<i32>> = ["roll_yaw", "pitch"]
        .iter()
        .zip(&specs)
        .map(|(name, s)| {
            let codes = support::condition_codes(name);
            program(s)
                .program
                .guards
                .iter()
                .map(|g| codes.iter().find(|(f, _)| *f == g.text).unwrap().1)
                .collect()
        })
        .collect();
    let mut accepted = [0usize; 4];
    let mut worst = [0f64; 4];
    let mut differing = [0usize; 2];
    for (((unit, v), (rc, bits)), theirs) in calls.iter().zip(&flushed).zip(&ieee) {
        let (u, single) = ((*unit % 2) as usize, *unit >= 2);
        differing[usize::from(single)] += usize::from((rc, bits) != (&theirs.0, &theirs.1));
        let ok_code =
            *rc == 0 || *rc == -1 || *rc == -2 || *rc == -32767 || unit_codes[u].contains(rc);
        assert!(ok_code, "flush-to-zero: undocumented code {rc} at {v:?}");
        if *rc != 0 {
            let sentinel = if single {
                0x7fa0dead
            } else {
                0x7ff4dead7ff4dead
            };
            assert!(
                bits.iter().all(|b| *b == sentinel),
                "flush-to-zero: rejected call wrote at {v:?}"
            );
            continue;
        }
        let as_read = |x: f64| support::as_read_with_daz(x, single);
        let values: Vec<f64> = bits
            .iter()
            .map(|&b| {
                as_read(if single {
                    f64::from(f32::from_bits(b as u32))
                } else {
                    f64::from_bits(b)
                })
            })
            .collect();
        assert!(
            values.iter().all(|y| y.is_finite()),
            "flush-to-zero: non-finite written at {v:?}"
        );
        let q: Vec<Rational> = v
            .iter()
            .map(|x| {
                let x = if single { f64::from(*x as f32) } else { *x };
                Rational::from_f64(as_read(x)).unwrap()
            })
            .collect();
        let r = assert_step_contract(&specs[u], &q, &values, single);
        accepted[*unit as usize] += 1;
        worst[*unit as usize] = worst[*unit as usize].max(r);
    }
    assert!(
        differing.iter().all(|&d| d > 0),
        "flush-to-zero changed no answer in some format: {differing:?} (f64, f32)"
    );
    println!(
        "step sweep under FTZ|DAZ, {} calls: accepted {accepted:?}, worst error / (max tau + \
         floor) {worst:?} (units: roll_yaw, pitch, roll_yaw f32, pitch f32); answers differing \
         from the IEEE mode (f64, f32): {differing:?}",
        calls.len()
    );
}
