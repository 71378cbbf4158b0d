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
