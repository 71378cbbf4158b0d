//! Controller specs in `tune` (the LQR of `[cost]`) and `simulate` (the
//! closed loop u = K x), against independent computations: SciPy's
//! `solve_discrete_are` (venv under bench/, skipped with a note when absent
//! unless POLESYNTH_REQUIRE_SCIPY=1), the exact Riccati recursion over Q, and
//! the exact powers of A + B K.

// Matrix entries are compared by index, as the formulas are written.
#![allow(clippy::needless_range_loop)]

use assert_cmd::Command;
use polesynth::linalg::q::{self, QMatrix};
use polesynth::linalg::scalar::to_f64_nearest;
use polesynth::spec::Spec;
use polesynth::tune::lqr::{self, LqrOutcome, LqrProblem};
use polesynth::tune::riccati;
use rug::Rational;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
}

fn values(spec: &Spec) -> Vec<(String, Rational)> {
    spec.parameters
        .iter()
        .cloned()
        .zip(spec.numeric_values(&[]).expect("values"))
        .collect()
}

fn scipy() -> Option<PathBuf> {
    let py = Path::new(env!("CARGO_MANIFEST_DIR")).join("../bench/.venv/bin/python");
    let ok = py.exists()
        && std::process::Command::new(&py)
            .args(["-c", "import scipy.linalg"])
            .status()
            .is_ok_and(|s| s.success());
    if ok {
        return Some(py);
    }
    assert!(
        std::env::var("POLESYNTH_REQUIRE_SCIPY").as_deref() != Ok("1"),
        "POLESYNTH_REQUIRE_SCIPY=1 but bench/.venv has no SciPy (see .ci/run)"
    );
    eprintln!("note: bench/.venv with SciPy not found; the SciPy comparison is skipped");
    None
}

fn f64_rows(m: &QMatrix) -> Vec<Vec<f64>> {
    m.iter()
        .map(|r| r.iter().map(to_f64_nearest).collect())
        .collect()
}

#[test]
fn dlqr_matches_scipy_solve_discrete_are() {
    let Some(py) = scipy() else { return };
    let spec = Spec::load(&data("double_integrator_lqr.toml")).unwrap();
    let vals = values(&spec);
    let problem = LqrProblem::from_spec(&spec, &vals).unwrap();
    let opt = lqr::lqr(&problem).unwrap();
    let input = serde_json::json!({
        "a": f64_rows(&problem.sys.a), "b": f64_rows(&problem.sys.io),
        "q": f64_rows(&problem.q), "r": f64_rows(&problem.r),
    });
    let script = r#"
import json, sys
import numpy as np
from scipy.linalg import solve_discrete_are
d = json.load(sys.stdin)
a, b, q, r = (np.array(d[k]) for k in "abqr")
x = solve_discrete_are(a, b, q, r)
k = -np.linalg.solve(r + b.T @ x @ b, b.T @ x @ a)
print(json.dumps({"x": x.tolist(), "k": k.tolist()}))
"#;
    use std::io::Write;
    let mut child = std::process::Command::new(&py)
        .args(["-c", script])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let want: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cmp = |ours: &QMatrix, theirs: &serde_json::Value, what: &str| {
        let t: Vec<Vec<f64>> = theirs
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                r.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect();
        let scale = t.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        for (r, tr) in ours.iter().zip(&t) {
            for (x, y) in r.iter().zip(tr) {
                // 1e-9 relative to the largest entry: SciPy's DARE (QZ of
                // the symplectic pencil) is accurate to about cond · 1e-16,
                // cond ~ 1e3 for this weighting; ours is refined exactly.
                assert!(
                    (to_f64_nearest(x) - y).abs() <= 1e-9 * scale,
                    "{what}: {} vs {y}",
                    to_f64_nearest(x)
                );
            }
        }
    };
    cmp(&opt.x, &want["x"], "X");
    cmp(&opt.gain, &want["k"], "K");
}

/// The exact check, independently: the exact Riccati recursion over Q from
/// X₀ = 0 increases monotonically to the stabilizing solution, so the
/// refined X₁ ≥ X* must be above its iterates; and X₁ must solve the
/// Riccati equation, evaluated exactly.
#[test]
fn lqr_cost_bounds_the_exact_riccati_recursion() {
    let spec = Spec::load(&data("double_integrator_lqr.toml")).unwrap();
    let vals = values(&spec);
    let problem = LqrProblem::from_spec(&spec, &vals).unwrap();
    let opt = lqr::lqr(&problem).unwrap();
    let at = q::transpose(&problem.sys.a);
    let bt = q::transpose(&problem.sys.io);
    let zero = vec![vec![Rational::new(); 2]; 2];
    // 10 steps: the exact iterates' sizes roughly double each step.
    let xk = riccati::riccati_recursion_exact(&at, &bt, &problem.q, &problem.r, &zero, 10)
        .expect("the recursion runs");
    for i in 0..2 {
        // X₁ ≥ X* ≥ X_10 on the diagonal (monotone from 0), exactly.
        assert!(
            opt.x[i][i] >= xk[i][i],
            "X1[{i}][{i}] below the recursion's iterate"
        );
    }
    // X₁ solves the control Riccati equation to far below f64 resolution,
    // evaluated exactly over Q here (one input: the inverse is a scalar):
    // X' = Aᵀ X A + Q − Aᵀ X B (R + Bᵀ X B)⁻¹ Bᵀ X A.
    let a = &problem.sys.a;
    let b = &problem.sys.io;
    let x = &opt.x;
    let atxa = q::mul(&q::mul(&at, x), a);
    let xb = q::mul(x, b);
    let btxa = q::mul(&q::transpose(&xb), a);
    let s = Rational::from(&problem.r[0][0] + &q::mul(&q::transpose(b), &xb)[0][0]);
    for i in 0..2 {
        for j in 0..2 {
            let next = Rational::from(&atxa[i][j] + &problem.q[i][j])
                - Rational::from(&btxa[0][i] * &btxa[0][j]) / &s;
            let res = to_f64_nearest(&Rational::from(&next - &x[i][j])).abs();
            // The Newton-refined X₁ is within ~‖L₁ − L*‖² (< 1e-30) of X*;
            // 1e-20 leaves room and is still 1e4 below f64 resolution.
            assert!(
                res <= 1e-20 * to_f64_nearest(&x[0][0]),
                "DARE residual {res} at [{i}][{j}]"
            );
        }
    }
    // Every pole set costs at least the optimum (it is the optimum over all
    // stabilizing gains), exactly.
    let report = lqr::tune(&spec, &vals).unwrap();
    for (name, o) in &report.pole_sets {
        if let LqrOutcome::Measured { ratio, .. } = o {
            assert!(*ratio >= 1.0, "{name}: ratio {ratio} below the optimum");
        } else {
            panic!("{name}: {o:?}");
        }
    }
    assert_eq!(report.measure, "initial");
    assert!(report.recommended.is_some());
}

#[test]
fn tune_json_has_lqr_gain_and_cost() {
    let out = Command::cargo_bin("polesynth")
        .unwrap()
        .args(["tune", "--json"])
        .arg(data("double_integrator_lqr.toml"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let k = &v["lqr"]["gain"];
    assert_eq!(k.as_array().unwrap().len(), 1);
    assert_eq!(k[0].as_array().unwrap().len(), 2);
    let cost = v["lqr"]["cost"].as_f64().unwrap();
    assert!(cost > 0.0);
    for set in ["deadbeat", "damped", "slow"] {
        let c = v["pole_sets"][set]["cost"].as_f64().unwrap();
        assert!(c >= cost, "{set} below the LQR cost");
    }
}

#[test]
fn a_controller_spec_without_cost_is_refused_by_tune() {
    let out = Command::cargo_bin("polesynth")
        .unwrap()
        .args(["tune", "--set", "h=1/10"])
        .arg(data("double_integrator.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("key `cost`"));
}

/// A deadbeat controller in exact arithmetic: x(k) = (A + B K)^k x₀ is
/// exactly zero from k = n = 2 on (and not before, from [initial] = (1, 0)).
#[test]
fn deadbeat_controller_reaches_exactly_zero_in_n_steps() {
    let out = Command::cargo_bin("polesynth")
        .unwrap()
        .args([
            "simulate", "--json", "--arith", "exact", "--poles", "deadbeat", "--steps", "6",
        ])
        .arg(data("double_integrator_lqr.toml"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["zero_from"], 2);
    let steps = v["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 7);
    assert!(
        steps[1]["true"]["position"].as_f64().unwrap() != 0.0,
        "not zero at k = 1"
    );
    for s in &steps[2..] {
        assert_eq!(s["true"]["position"], 0.0);
        assert_eq!(s["true"]["velocity"], 0.0);
        assert_eq!(s["u"]["u1"], 0.0);
    }
    // Independently: (A + B K)² = 0 exactly with the library's exact gain.
    let spec = Spec::load(&data("double_integrator_lqr.toml")).unwrap();
    let vals = values(&spec);
    let run = polesynth::simulate::controller::run(
        &spec,
        &vals,
        "deadbeat",
        &[],
        2,
        polesynth::simulate::Arith::Exact,
    )
    .unwrap();
    let sys = polesynth::ExactSystem::from_spec(&spec, &vals).unwrap();
    let f = sys.closed_loop(&run.gain);
    let f2 = q::mul(&f, &f);
    assert!(f2.iter().flatten().all(|x| *x == 0));
    assert!(f.iter().flatten().any(|x| *x != 0));
}

// ---------------------------------------------------------------------------
// Controller and observer of one plant: `[[control_poles]]` of an observer
// spec (specs/altitude_loop.toml, a ZOH double integrator).

// The macro's expansion of the loop's spec: the control gains and the
// control law beside the observer gains.
polesynth_macros::gains!(spec = "../specs/altitude_loop.toml");

fn altitude_loop() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/altitude_loop.toml")
}

/// The separation principle, checked exactly over Q for every pair of an
/// observer and a control pole set: det(zI − A − L C) and det(zI − A − B K)
/// are the requested polynomials, and the 2n×2n loop of plant, observer
/// and u = K x̂ has their product as its characteristic polynomial. A
/// perturbed K breaks the last equality (the check can fail).
#[test]
fn the_closed_loop_spectrum_is_the_union_of_both_sets_exactly() {
    use polesynth::simulate::closed_loop::{self, monic_product};
    use polesynth::simulate::Channel;
    let spec = Spec::load(&altitude_loop()).unwrap();
    let vals = values(&spec);
    for obs in ["deadbeat", "smooth"] {
        for ctl in ["deadbeat", "smooth"] {
            let ch = Channel::from_spec(&spec, &vals, obs, &[])
                .unwrap()
                .with_feedback(&spec, ctl)
                .unwrap();
            let fb = ch.feedback.clone().unwrap();
            let b = ch.b.clone().unwrap();
            let a_lc = q::add(&ch.a, &q::mul(&ch.exact_gain, &ch.c));
            let a_bk = q::add(&ch.a, &q::mul(&b, &fb.exact_gain));
            let sep = closed_loop::separation(&spec, &ch).unwrap();
            assert_eq!(q::charpoly(&a_lc), sep.observer, "{obs}: eig(A + L C)");
            assert_eq!(q::charpoly(&a_bk), sep.control, "{ctl}: eig(A + B K)");
            assert_eq!(
                sep.closed_loop,
                monic_product(&sep.observer, &sep.control),
                "{obs} × {ctl}"
            );
            assert!(sep.holds());
            // The control set 0.95 ± 0.03i: z² − 1.9 z + 0.9034.
            if ctl == "smooth" {
                let want: Vec<Rational> = ["4517/5000", "-19/10"]
                    .iter()
                    .map(|s| s.parse().unwrap())
                    .collect();
                assert_eq!(sep.control, want);
            }
            let mut wrong = ch.clone();
            let mut fb = fb.clone();
            fb.exact_gain[0][0] += Rational::from((1, 1000));
            wrong.feedback = Some(fb);
            assert!(!closed_loop::separation(&spec, &wrong).unwrap().holds());
        }
    }
}

/// Plant + deadbeat observer + deadbeat controller in exact arithmetic:
/// the spectrum is {0, 0, 0, 0}, so the loop matrix is nilpotent and the
/// true state is exactly zero from k = 2n = 4 on (not before), with u = 0
/// there; `--json` keeps the observer's `steps` shape and adds `u`.
#[test]
fn a_deadbeat_loop_reaches_exactly_zero_in_exact_arithmetic() {
    let run = |json: bool| {
        let mut c = Command::cargo_bin("polesynth").unwrap();
        c.args([
            "simulate",
            "--arith",
            "exact",
            "--poles",
            "deadbeat",
            "--control",
            "deadbeat",
            "--steps",
            "8",
        ]);
        if json {
            c.arg("--json");
        }
        let out = c.arg(altitude_loop()).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let v: serde_json::Value = serde_json::from_str(&run(true)).unwrap();
    let steps = v["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 9);
    for s in steps {
        for key in ["k", "true", "estimate", "error", "u"] {
            assert!(s.get(key).is_some(), "step without `{key}`");
        }
    }
    let zero = |s: &serde_json::Value| {
        s["true"]["z"] == 0.0 && s["true"]["v"] == 0.0 && s["u"]["a"] == 0.0
    };
    assert!(!zero(&steps[3]), "not yet zero at k = 3");
    assert!(steps[4..].iter().all(zero), "zero from k = 4");
    let control = &v["channels"][0]["control"];
    assert_eq!(control["separation"], true);
    // K = [−1/h², −3/(2h)] at h = 1/50.
    assert_eq!(control["gain"][0][0], "-2500");
    assert_eq!(control["gain"][0][1], "-75");
    assert_eq!(
        control["closed_loop_charpoly"],
        serde_json::json!(["0", "0", "0", "0"])
    );
    let text = run(false);
    assert!(text.contains("= z^4 = (z^2) x (z^2)"), "{text}");
    assert!(
        text.contains("the true state x is exactly 0 from step 4"),
        "{text}"
    );
}

/// `derive --json` keeps the observer gains under `gains` and puts the
/// state feedback under `control_gains` (named `control_<set>`).
#[test]
fn derive_json_has_the_control_gains_beside_the_observer_gains() {
    let out = Command::cargo_bin("polesynth")
        .unwrap()
        .args(["derive", "--json"])
        .arg(altitude_loop())
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["convention"], "eig(A + L C)");
    assert_eq!(v["control_convention"], "eig(A + B K)");
    assert_eq!(
        v["gains"]["deadbeat"]["matrix"],
        serde_json::json!([["-2"], ["-1/h"]])
    );
    assert_eq!(
        v["control_gains"]["control_deadbeat"]["matrix"],
        serde_json::json!([["-1/h^2", "-3/2/h"]])
    );
}

/// Bad `[[control_poles]]` input is refused with exit 2 at its key, by
/// `derive`, `generate` and `simulate`.
#[test]
fn control_pole_refusals_are_bad_input_at_the_key() {
    let text = std::fs::read_to_string(altitude_loop()).unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("control_refusals");
    std::fs::create_dir_all(&dir).unwrap();
    let unstable = text.replace(r#"values = [["0.95", "0.03"]]"#, r#"values = ["1.5", "0"]"#);
    let no_b = text
        .replace("B = [[\"0\"], [\"1\"]]\n", "")
        .replace("inputs = [\"a\"]\n", "");
    let unknown = format!("{text}\n[emit]\ncontrol_pole_sets = [\"fast\"]\n");
    let cases = [
        ("unstable", &unstable, "generate", "control_poles[1]"),
        ("no_b", &no_b, "derive", "control_poles"),
        ("unknown", &unknown, "derive", "emit.control_pole_sets[0]"),
    ];
    for (name, spec, command, key) in cases {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, spec).unwrap();
        let mut c = Command::cargo_bin("polesynth").unwrap();
        c.arg(command).arg(&path);
        if command == "generate" {
            c.arg("--out").arg(dir.join("out"));
        }
        let out = c.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(&format!("key `{key}`")), "{name}: {err}");
        // Located in the file: the line of the key's table or entry.
        let lines: Vec<usize> = spec
            .lines()
            .enumerate()
            .filter(|(_, l)| {
                l.contains("[[control_poles]]")
                    || l.contains("1.5")
                    || l.contains("control_pole_sets")
            })
            .map(|(i, _)| i + 1)
            .collect();
        assert!(
            lines
                .iter()
                .any(|l| err.contains(&format!("{name}.toml:{l}: "))),
            "{name}: {err}"
        );
    }
    // `--control` on a spec without control poles, and an unknown set.
    for (spec, set, want) in [
        (
            root_spec("pitch.toml"),
            "deadbeat",
            "no spec of the run has [[control_poles]]",
        ),
        (altitude_loop(), "fast", "no such control pole set"),
    ] {
        let out = Command::cargo_bin("polesynth")
            .unwrap()
            .args(["simulate", "--control", set])
            .arg(spec)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        assert!(String::from_utf8_lossy(&out.stderr).contains(want));
    }
}

fn root_spec(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../specs")
        .join(name)
}

/// The generated C of the loop (`polesynth generate`) against the `gains!`
/// expansion of the same spec, bit for bit, and against exact evaluation:
/// the control law u = K x̂ within its contract 2⁻³⁴ · Σ|K_j x̂_j| (f64) and
/// 2⁻¹⁰ · Σ|…| (f32), and the control gains within 2⁻³⁴ · max|K| of the
/// exact K = [−1/h², −3/(2h)] (deadbeat) at the binary h.
#[test]
fn control_law_and_gains_c_match_rust_bit_for_bit_and_exact_values() {
    use rand::{Rng, SeedableRng};
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("control_law_c");
    let out = Command::cargo_bin("polesynth")
        .unwrap()
        .args(["generate", "--lang", "c", "--out"])
        .arg(&dir)
        .arg(altitude_loop())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let harness = r#"
#include <stdio.h>
#include <string.h>
#include <stdint.h>
#include "altitude_loop.h"
static double d(const char *s) { uint64_t b; double x; sscanf(s, "%lx", &b); memcpy(&x, &b, 8); return x; }
static uint64_t bd(double x) { uint64_t b; memcpy(&b, &x, 8); return b; }
static uint64_t bf(float x) { uint32_t b; memcpy(&b, &x, 4); return b; }
int main(void) {
    char a[5][64];
    while (scanf("%63s %63s %63s %63s %63s", a[0], a[1], a[2], a[3], a[4]) == 5) {
        double x[2] = {d(a[1]), d(a[2])}, k[2] = {d(a[3]), d(a[4])}, u[1] = {0}, g[2] = {0};
        float xf[2] = {(float)x[0], (float)x[1]}, kf[2] = {(float)k[0], (float)k[1]}, uf[1] = {0};
        int r = altitude_loop_control_law(x, k, u);
        int rf = altitude_loop_control_law_f32(xf, kf, uf);
        int rg = altitude_loop_control_deadbeat(x[0], g);
        printf("%d %lx %d %lx %d %lx %lx\n", r, (unsigned long)bd(u[0]), rf, (unsigned long)bf(uf[0]),
               rg, (unsigned long)bd(g[0]), (unsigned long)bd(g[1]));
        (void)a[0];
    }
    return 0;
}
"#;
    let src = dir.join("harness.c");
    std::fs::write(&src, harness).unwrap();
    let exe = dir.join("harness");
    let cc = std::process::Command::new("gcc")
        .args([
            "-std=c99",
            "-O2",
            "-ffp-contract=off",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Werror",
        ])
        .arg("-I")
        .arg(dir.join("c"))
        .arg(&src)
        .arg(dir.join("c/altitude_loop.c"))
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(30);
    let mut points = vec![
        [0.02, -0.5, -2500.0, -75.0],
        [0.0, 0.0, 0.0, 0.0],
        [f64::NAN, 1.0, 1.0, 1.0],
    ];
    for _ in 0..300 {
        let s = |rng: &mut rand_chacha::ChaCha8Rng| {
            let m = 10f64.powf(rng.gen_range(-4.0..4.0));
            if rng.gen_bool(0.5) {
                m
            } else {
                -m
            }
        };
        points.push([s(&mut rng), s(&mut rng), s(&mut rng), s(&mut rng)]);
    }
    let input: String = points
        .iter()
        .map(|p| {
            let b: Vec<String> = p.iter().map(|x| format!("{:x}", x.to_bits())).collect();
            format!("0 {}\n", b.join(" "))
        })
        .collect();
    let run = {
        use std::io::Write;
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
        child.wait_with_output().unwrap()
    };
    let lines: Vec<String> = String::from_utf8(run.stdout)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(lines.len(), points.len());
    let eps = |bits: u32| Rational::from((1, rug::Integer::from(1) << bits));
    let exact = |x: f64| Rational::from_f64(x).unwrap();
    let mut checked = 0;
    for (p, line) in points.iter().zip(&lines) {
        let w: Vec<&str> = line.split_whitespace().collect();
        let hex = |s: &str| u64::from_str_radix(s, 16).unwrap();
        let x = [p[0], p[1]];
        let k = [p[2], p[3]];
        // Rust (the macro's expansion) returns the same code and bits.
        let rust = altitude_loop::control_law(&x, &k);
        let c_rc: i32 = w[0].parse().unwrap();
        match rust {
            Ok(u) => {
                assert_eq!(c_rc, 0, "{p:?}");
                assert_eq!(u[0].to_bits(), hex(w[1]), "{p:?}");
                // Exact: |U − Σ K_j x_j| ≤ 2^-34 Σ|K_j x_j|.
                let terms: Vec<Rational> = (0..2).map(|j| exact(k[j]) * exact(x[j])).collect();
                let want: Rational = terms.iter().sum();
                let tau: Rational = terms.iter().map(|t| t.clone().abs()).sum();
                assert!((exact(u[0]) - &want).abs() <= eps(34) * tau, "{p:?}");
                checked += 1;
            }
            Err(e) => assert_eq!(c_rc, e.code(), "{p:?}"),
        }
        let xf = [x[0] as f32, x[1] as f32];
        let kf = [k[0] as f32, k[1] as f32];
        let rf: i32 = w[2].parse().unwrap();
        match altitude_loop::control_law_f32(&xf, &kf) {
            Ok(u) => {
                assert_eq!(rf, 0);
                assert_eq!(u64::from(u[0].to_bits()), hex(w[3]), "{p:?}");
                let terms: Vec<Rational> = (0..2)
                    .map(|j| exact(f64::from(kf[j])) * exact(f64::from(xf[j])))
                    .collect();
                let want: Rational = terms.iter().sum();
                let tau: Rational = terms.iter().map(|t| t.clone().abs()).sum();
                assert!(
                    (exact(f64::from(u[0])) - &want).abs() <= eps(10) * tau,
                    "{p:?}"
                );
            }
            Err(e) => assert_eq!(rf, e.code(), "{p:?}"),
        }
        // The deadbeat control gain at h = x[0].
        let rg: i32 = w[4].parse().unwrap();
        match altitude_loop::control_deadbeat(x[0]) {
            Ok(g) => {
                assert_eq!(rg, 0);
                assert_eq!(g[0][0].to_bits(), hex(w[5]));
                assert_eq!(g[0][1].to_bits(), hex(w[6]));
                let h = exact(x[0]);
                let want = [
                    Rational::from(-1) / (h.clone() * &h),
                    Rational::from((-3, 2)) / &h,
                ];
                let max = want.iter().map(|q| q.clone().abs()).max().unwrap();
                for (got, want) in [g[0][0], g[0][1]].iter().zip(&want) {
                    assert!((exact(*got) - want).abs() <= eps(34) * &max, "{p:?}");
                }
            }
            Err(e) => assert_eq!(rg, e.code(), "{p:?}"),
        }
    }
    assert!(checked > 250, "only {checked} control-law calls returned 0");
}
