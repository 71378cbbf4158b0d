//! `discretization = "zoh"` and `"tustin"` of a continuous model, and Van
//! Loan's discretization of its noise density, against independent
//! computations: the exact series written by hand (nilpotent A), an exact
//! alternating-series bracket of e^{-βh/J}, and SciPy (`cont2discrete`,
//! `expm`) in the venv under bench/ (`.ci/run` creates it; without it these
//! comparisons are skipped with a note, unless POLESYNTH_REQUIRE_SCIPY=1).

// Matrix entries are compared by index, as the formulas are written.
#![allow(clippy::needless_range_loop)]

use assert_cmd::Command;
use polesynth::algebra::{RationalFunction, Ring};
use polesynth::linalg::q::QMatrix;
use polesynth::linalg::scalar::to_f64_nearest;
use polesynth::spec::{DiscretizationMethod, Spec};
use polesynth::system::values::discrete_at;
use polesynth::tune::NoiseProblem;
use rug::{Integer, Rational};
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
}

fn load(name: &str) -> Spec {
    Spec::load(&data(name)).expect("spec loads")
}

fn values(spec: &Spec) -> Vec<(String, Rational)> {
    spec.parameters
        .iter()
        .cloned()
        .zip(spec.numeric_values(&[]).expect("values"))
        .collect()
}

/// The venv's python with SciPy, or `None` (skip) when absent and not required.
fn scipy() -> Option<PathBuf> {
    let py = Path::new(env!("CARGO_MANIFEST_DIR")).join("../bench/.venv/bin/python");
    let ok = py.exists()
        && std::process::Command::new(&py)
            .args(["-c", "import scipy.signal, scipy.linalg"])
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

/// Runs `script` in the venv with `input` (JSON) on stdin; its JSON answer.
fn python(py: &Path, script: &str, input: &serde_json::Value) -> serde_json::Value {
    use std::io::Write;
    let mut child = std::process::Command::new(py)
        .args(["-c", script])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("python runs");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.to_string().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "python failed");
    serde_json::from_slice(&out.stdout).expect("python prints JSON")
}

fn json_matrix(m: &QMatrix) -> serde_json::Value {
    // Exact decimals would be long; the oracle works in f64 anyway, and the
    // entries given are the spec's decimal values (exact in the spec).
    serde_json::json!(m
        .iter()
        .map(|r| r.iter().map(to_f64_nearest).collect::<Vec<_>>())
        .collect::<Vec<_>>())
}

fn as_f64(v: &serde_json::Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

/// max |ours − theirs| / max(1, max |theirs|) over the matrix.
fn rel_diff(ours: &QMatrix, theirs: &[Vec<f64>]) -> f64 {
    let scale = theirs
        .iter()
        .flatten()
        .fold(0.0f64, |m, x| m.max(x.abs()))
        .max(f64::MIN_POSITIVE);
    let mut d = 0.0f64;
    for (r, t) in ours.iter().zip(theirs) {
        for (x, y) in r.iter().zip(t) {
            d = d.max((to_f64_nearest(x) - y).abs());
        }
    }
    d / scale
}

fn continuous(spec: &Spec, vals: &[(String, Rational)]) -> (QMatrix, QMatrix, f64) {
    let d = spec.discretization.as_ref().expect("continuous");
    let a = polesynth::system::eval_matrix(&d.a_continuous, vals, "A").unwrap();
    let b = polesynth::system::eval_matrix(d.b_continuous.as_ref().unwrap(), vals, "B").unwrap();
    let h = d
        .step
        .eval_rational(&|n| vals.iter().find(|(k, _)| k == n).map(|(_, v)| v.clone()))
        .unwrap();
    (a, b, to_f64_nearest(&h))
}

const ORACLE: &str = r#"
import json, sys
import numpy as np
from scipy.signal import cont2discrete
from scipy.linalg import expm
d = json.load(sys.stdin)
a = np.array(d["a"]); b = np.array(d["b"]); h = d["h"]; w = np.array(d["w"])
n = a.shape[0]
c = np.zeros((1, n)); dd = np.zeros((1, b.shape[1]))
az, bz, *_ = cont2discrete((a, b, c, dd), h, method="zoh")
at, bt, *_ = cont2discrete((a, b, c, dd), h, method="bilinear")
m = np.zeros((2 * n, 2 * n)); m[:n, :n] = -a; m[:n, n:] = w; m[n:, n:] = a.T
f = expm(m * h)
qd = f[n:, n:].T @ f[:n, n:]
print(json.dumps({"zoh_a": az.tolist(), "zoh_b": bz.tolist(), "tustin_a": at.tolist(),
                  "tustin_b": bt.tolist(), "expm_a": expm(a * h).tolist(), "qd": qd.tolist()}))
"#;

/// The quadrotor altitude channel: A nilpotent, so the hold is the exact
/// (terminating) series, here written out by hand and compared as rational
/// functions of h.
#[test]
fn nilpotent_hold_is_the_exact_series_symbolically() {
    let spec = load("quad_altitude_zoh.toml");
    let d = spec.discretization.as_ref().unwrap();
    assert_eq!(d.method, DiscretizationMethod::Zoh);
    assert!(d.no_closed_form.is_none());
    let ring = Ring::new(&spec.parameters).unwrap();
    let rf = |s: &str| RationalFunction::parse(&ring, s).unwrap();
    // e^{A h} = I + A h + A² h²/2 (A³ = 0): A = [[0,1,0],[0,0,-1],[0,0,0]].
    let want_a = [["1", "h", "-h^2/2"], ["0", "1", "-h"], ["0", "0", "1"]];
    // ∫_0^h e^{Aτ} dτ B = (I h + A h²/2 + A² h³/6) B, B = e2.
    let want_b = ["h^2/2", "h", "0"];
    for i in 0..3 {
        for j in 0..3 {
            let got = RationalFunction::from_expr(&ring, &spec.a[i][j]).unwrap();
            assert_eq!(got, rf(want_a[i][j]), "A_d[{i}][{j}]");
        }
        let b = &spec.inputs().unwrap().b;
        let got = RationalFunction::from_expr(&ring, &b[i][0]).unwrap();
        assert_eq!(got, rf(want_b[i]), "B_d[{i}]");
    }
}

/// A 4-chain with a symbolic rate (A nilpotent of index 4): the hold must
/// equal Σ_{k<4} A^k h^k/k!, computed here by the powers of A.
#[test]
fn nilpotent_hold_of_a_chain_with_parameters() {
    let text = r#"
name = "chain4"
synthesis = "controller"
parameters = ["h", "w"]
[system]
continuous = true
discretization = "zoh"
step = "h"
A = [["0", "w", "0", "0"], ["0", "0", "1", "0"], ["0", "0", "0", "2*w"], ["0", "0", "0", "0"]]
B = [["0"], ["0"], ["0"], ["1"]]
[[poles]]
name = "deadbeat"
values = ["0", "0", "0", "0"]
"#;
    let spec = Spec::from_str(Path::new("chain4.toml"), text).unwrap();
    let ring = Ring::new(&spec.parameters).unwrap();
    let rf = |s: &str| RationalFunction::parse(&ring, s).unwrap();
    // Independent: A_d[i][j] for i ≤ j is (product of the superdiagonal
    // entries from i to j) · h^{j-i}/(j-i)!; B_d = ∫ e^{Aτ} dτ e4: entry i is
    // (product from i to 3) · h^{4-i}/(4-i)!.
    let sup = ["w", "1", "2*w"];
    let fact = [1, 1, 2, 6, 24];
    for i in 0..4 {
        for j in 0..4 {
            let want = if j < i {
                rf("0")
            } else {
                let prod: Vec<&str> = sup[i..j].to_vec();
                let p = if prod.is_empty() {
                    "1".to_string()
                } else {
                    prod.join("*")
                };
                rf(&format!("({p})*h^{}/{}", j - i, fact[j - i]))
            };
            let got = RationalFunction::from_expr(&ring, &spec.a[i][j]).unwrap();
            assert_eq!(got, want, "A_d[{i}][{j}]");
        }
        let prod: Vec<&str> = sup[i..3].to_vec();
        let p = if prod.is_empty() {
            "1".to_string()
        } else {
            prod.join("*")
        };
        let want = rf(&format!("({p})*h^{}/{}", 4 - i, fact[4 - i]));
        let got = RationalFunction::from_expr(&ring, &spec.b().unwrap()[i][0]).unwrap();
        assert_eq!(got, want, "B_d[{i}]");
    }
}

/// The DC motor (eigenvalues 0, 0, −β/J): no closed form, so the numeric
/// hold at the values. Its entry A_d[1][1] = e^{-βh/J} = e^{-1/100} is
/// bracketed exactly by partial sums of the alternating series; the claim is
/// an error ≤ 2^-100.
#[test]
fn numeric_hold_is_within_2_pow_minus_100_of_the_exponential() {
    let spec = load("dc_motor_zoh.toml");
    assert!(spec.discretization.as_ref().unwrap().held_numerically());
    let vals = values(&spec);
    let (ad, _) = discrete_at(&spec, &vals).unwrap();
    let x = Rational::from((-1, 100));
    // Partial sums S_N of Σ x^k/k!: for x < 0 consecutive sums bracket e^x.
    let mut s = Rational::new();
    let mut term = Rational::from(1);
    let mut prev = Rational::new();
    for k in 1..=40u32 {
        prev = s.clone();
        s += &term;
        term = term * &x / k;
    }
    let (lo, hi) = if s < prev { (s, prev) } else { (prev, s) };
    let tol = Rational::from((1, Integer::from(1) << 100u32));
    let got = &ad[1][1];
    assert!(
        *got >= Rational::from(&lo - &tol) && *got <= Rational::from(&hi + &tol),
        "A_d[1][1] outside the exact bracket of e^(-1/100) widened by 2^-100"
    );
    // The bracket itself is far narrower than 2^-100 (|x|^40/40! < 2^-400).
    assert!(Rational::from(&hi - &lo) < tol);
}

#[test]
fn hold_tustin_and_van_loan_match_scipy() {
    let Some(py) = scipy() else { return };
    for name in ["dc_motor_zoh.toml", "quad_altitude_zoh.toml"] {
        let spec = load(name);
        let vals = values(&spec);
        let (a, b, h) = continuous(&spec, &vals);
        // The density W = G diag(σ²) Gᵀ, from tune's own problem with the
        // Van Loan step undone: recompute it here from the spec.
        let noise = spec.noise.as_ref().unwrap();
        let g = polesynth::system::eval_matrix(noise.process_input.as_ref().unwrap(), &vals, "G")
            .unwrap();
        let n = a.len();
        let w: QMatrix = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let mut s = Rational::new();
                        for (k, sd) in noise.process.iter().enumerate() {
                            s += Rational::from(&g[i][k] * &g[j][k]) * Rational::from(sd * sd);
                        }
                        s
                    })
                    .collect()
            })
            .collect();
        let want = python(
            &py,
            ORACLE,
            &serde_json::json!({"a": json_matrix(&a), "b": json_matrix(&b), "h": h, "w": json_matrix(&w)}),
        );
        let (ad, bd) = discrete_at(&spec, &vals).unwrap();
        let bd = bd.unwrap();
        // The closed form (in exponentials for the DC motor, a polynomial
        // for the altitude channel) at the values, the exponentials from
        // `numeric_values`: the same hold.
        let closed_a = polesynth::system::eval_matrix(&spec.a, &vals, "A").unwrap();
        let closed_b = polesynth::system::eval_matrix(spec.b().unwrap(), &vals, "B").unwrap();
        assert!(
            rel_diff(&closed_a, &as_f64(&want["zoh_a"])) < 1e-12,
            "{name}: closed-form A_d vs cont2discrete"
        );
        assert!(
            rel_diff(&closed_b, &as_f64(&want["zoh_b"])) < 1e-12,
            "{name}: closed-form B_d vs cont2discrete"
        );
        // 1e-12 relative to the matrix's largest entry: SciPy's Padé
        // approximant and the solve in cont2discrete work in f64 (errors of a
        // few ulps times the condition of the step, about 1e-15 here); the
        // issue's stated agreement is 1e-12.
        assert!(
            rel_diff(&ad, &as_f64(&want["zoh_a"])) < 1e-12,
            "{name}: A_d vs cont2discrete"
        );
        assert!(
            rel_diff(&ad, &as_f64(&want["expm_a"])) < 1e-12,
            "{name}: A_d vs expm"
        );
        assert!(
            rel_diff(&bd, &as_f64(&want["zoh_b"])) < 1e-12,
            "{name}: B_d vs cont2discrete"
        );
        let problem = NoiseProblem::from_spec(&spec, &vals).unwrap();
        assert!(problem.van_loan);
        // Same tolerance and reason (expm of the 2n×2n Van Loan matrix).
        assert!(
            rel_diff(&problem.q, &as_f64(&want["qd"])) < 1e-12,
            "{name}: Q_d vs Van Loan in SciPy"
        );

        // Tustin: the same model with discretization = "tustin", symbolic,
        // evaluated at the values, against cont2discrete(method="bilinear")'s
        // A_d and B_d (its C_d, D_d are a change of output map we do not make).
        let text = std::fs::read_to_string(data(name))
            .unwrap()
            .replace("discretization = \"zoh\"", "discretization = \"tustin\"");
        let t = Spec::from_str(Path::new("tustin.toml"), &text).unwrap();
        assert!(t.discretization.as_ref().unwrap().no_closed_form.is_none());
        let (at, bt) = discrete_at(&t, &vals).unwrap();
        // Tolerance as above (a 3×3 solve in f64).
        assert!(
            rel_diff(&at, &as_f64(&want["tustin_a"])) < 1e-12,
            "{name}: tustin A_d"
        );
        assert!(
            rel_diff(&bt.unwrap(), &as_f64(&want["tustin_b"])) < 1e-12,
            "{name}: tustin B_d"
        );
    }
}

/// Tustin is exact: A_d = (I − A h/2)^{-1}(I + A h/2) is checked over Q at
/// the values by multiplying back: (I − A h/2) A_d = I + A h/2 exactly.
#[test]
fn tustin_is_exact_at_the_values() {
    let text = std::fs::read_to_string(data("dc_motor_zoh.toml"))
        .unwrap()
        .replace("discretization = \"zoh\"", "discretization = \"tustin\"");
    let t = Spec::from_str(Path::new("tustin.toml"), &text).unwrap();
    let vals = values(&t);
    let (a, b, _) = continuous(&t, &vals);
    let h = Rational::from((1, 1000));
    let (ad, bd) = discrete_at(&t, &vals).unwrap();
    let bd = bd.unwrap();
    let n = a.len();
    for i in 0..n {
        for j in 0..n {
            let mut lhs = Rational::new();
            for k in 0..n {
                let m = Rational::from(u32::from(i == k)) - Rational::from(&a[i][k] * &h) / 2u32;
                lhs += m * &ad[k][j];
            }
            let rhs = Rational::from(u32::from(i == j)) + Rational::from(&a[i][j] * &h) / 2u32;
            assert_eq!(lhs, rhs, "(I - Ah/2) A_d = I + Ah/2 at [{i}][{j}]");
        }
        let mut lhs = Rational::new();
        for k in 0..n {
            let m = Rational::from(u32::from(i == k)) - Rational::from(&a[i][k] * &h) / 2u32;
            lhs += m * &bd[k][0];
        }
        assert_eq!(
            lhs,
            Rational::from(&b[i][0] * &h),
            "(I - Ah/2) B_d = B h at [{i}]"
        );
    }
}

/// A harmonic oscillator: eigenvalues ±i w, not rational in w (the
/// characteristic polynomial s² + w² is irreducible over Q(w)).
const OSCILLATOR: &str = r#"
name = "osc"
synthesis = "observer"
parameters = ["w", "h"]
[values]
w = "2"
h = "0.01"
[system]
continuous = true
discretization = "zoh"
step = "h"
A = [["0", "1"], ["-w^2", "0"]]
C = [["1", "0"]]
[[poles]]
name = "p"
values = ["0.5", "0.6"]
"#;

#[test]
fn symbolic_commands_refuse_a_hold_with_irrational_eigenvalues() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("discretize-osc");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("osc_zoh.toml");
    std::fs::write(&path, OSCILLATOR).unwrap();
    let out = Command::cargo_bin("polesynth")
        .unwrap()
        .arg("derive")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("osc_zoh.toml:10:"), "{err}");
    assert!(err.contains("key `system.discretization`"), "{err}");
    assert!(
        err.contains("irreducible factor `w^2 + s^2` of degree 2"),
        "{err}"
    );
    assert!(out.stdout.is_empty(), "no partial output");
    // The numeric commands work on it.
    let out = Command::cargo_bin("polesynth")
        .unwrap()
        .arg("place")
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `D f = ∂f/∂h + Σ_i λ_i E_i ∂f/∂E_i`: the derivative in h of a rational
/// function of the parameters and the exponentials `E_i = e^{λ_i h}`.
fn d_dh(f: &RationalFunction, ring: &std::sync::Arc<Ring>, spec: &Spec) -> RationalFunction {
    let d = spec.discretization.as_ref().unwrap();
    let h = ring
        .index_of(&d.step.to_string())
        .expect("the step is a parameter");
    let lift = |p: &polesynth::algebra::Poly| RationalFunction::from_poly(p);
    let deriv = |p: &polesynth::algebra::Poly| {
        let mut acc = lift(&p.derivative(h));
        for e in &d.exponentials {
            let k = ring.index_of(&e.name).unwrap();
            let lambda = RationalFunction::from_expr(ring, &e.eigenvalue).unwrap();
            let ek = RationalFunction::var(ring, &e.name).unwrap();
            let t = lambda
                .try_mul(&ek)
                .unwrap()
                .try_mul(&lift(&p.derivative(k)))
                .unwrap();
            acc = acc.try_add(&t).unwrap();
        }
        acc
    };
    let (num, den) = (f.numer_with_content(), f.denom().clone());
    deriv(&num)
        .try_mul(&lift(&den))
        .unwrap()
        .try_sub(&lift(&num).try_mul(&deriv(&den)).unwrap())
        .unwrap()
        .try_div(&lift(&den).try_mul(&lift(&den)).unwrap())
        .unwrap()
}

/// The hold in exponentials is exact, proved symbolically: over the field
/// of the parameters and the `E_i` (transcendental over it), with `E_i' =
/// λ_i E_i`, `A_d' = A_c A_d` and `B_d' = A_d B_c` hold identically, and
/// at `h = 0`, `E_i = 1`, `A_d = I` and `B_d = 0`. The solution of that
/// initial-value problem is unique, and `e^{A_c h}`, `∫_0^h e^{A_c τ} dτ B_c`
/// is it. Models: the DC motor (0 twice, −β/J), a repeated nonzero
/// eigenvalue (a Jordan block: the `h e^{λh}` terms) and two distinct
/// nonzero ones.
#[test]
fn hold_in_exponentials_solves_the_hold_equation_exactly() {
    let jordan = r#"
name = "jordan"
synthesis = "observer"
parameters = ["a", "c", "h"]
[values]
a = "3"
c = "2"
h = "1/100"
[system]
continuous = true
discretization = "zoh"
step = "h"
A = [["-a", "1", "0"], ["0", "-a", "0"], ["1", "0", "-c"]]
B = [["0"], ["1"], ["c"]]
C = [["0", "0", "1"]]
[[poles]]
name = "p"
values = ["0.5", "0.6", "0.7"]
"#;
    let motor = load("dc_motor_zoh.toml");
    let jordan = Spec::from_str(Path::new("jordan.toml"), jordan).unwrap();
    let names: Vec<Vec<String>> = [&motor, &jordan]
        .iter()
        .map(|s| s.exponential_arguments().into_iter().map(|e| e.1).collect())
        .collect();
    assert_eq!(names[0], ["e^((-beta/J)*(h))"]);
    assert_eq!(names[1], ["e^((-a)*(h))", "e^((-c)*(h))"]);
    for spec in [&motor, &jordan] {
        let d = spec.discretization.as_ref().unwrap();
        assert!(d.no_closed_form.is_none() && !d.exponentials.is_empty());
        let ring = Ring::new(&spec.parameters).unwrap();
        let field = |m: &[Vec<polesynth::algebra::expr::Expr>]| -> Vec<Vec<RationalFunction>> {
            m.iter()
                .map(|r| {
                    r.iter()
                        .map(|e| RationalFunction::from_expr(&ring, e).unwrap())
                        .collect()
                })
                .collect()
        };
        let (ac, bc) = (
            field(&d.a_continuous),
            field(d.b_continuous.as_ref().unwrap()),
        );
        let (ad, bd) = (field(&spec.a), field(spec.b().unwrap()));
        let n = ad.len();
        let product = |x: &[Vec<RationalFunction>], y: &[Vec<RationalFunction>], i: usize, j| {
            (0..y.len()).fold(RationalFunction::zero(&ring), |s, k| {
                s.try_add(&x[i][k].try_mul(&y[k][j]).unwrap()).unwrap()
            })
        };
        for i in 0..n {
            for j in 0..n {
                assert_eq!(
                    d_dh(&ad[i][j], &ring, spec),
                    product(&ac, &ad, i, j),
                    "{}: (A_d)' = A_c A_d at [{i}][{j}]",
                    spec.name
                );
            }
            assert_eq!(
                d_dh(&bd[i][0], &ring, spec),
                product(&ad, &bc, i, 0),
                "{}: (B_d)' = A_d B_c at [{i}]",
                spec.name
            );
        }
        // At h = 0 (every E_i = 1), the other parameters at their values.
        let mut at_zero = values(spec);
        for (name, v) in at_zero.iter_mut() {
            if *name == d.step.to_string() {
                *v = Rational::new();
            } else if d.exponentials.iter().any(|e| e.name == *name) {
                *v = Rational::from(1);
            }
        }
        let a0 = polesynth::system::eval_matrix(&spec.a, &at_zero, "A").unwrap();
        let b0 = polesynth::system::eval_matrix(spec.b().unwrap(), &at_zero, "B").unwrap();
        for i in 0..n {
            for j in 0..n {
                assert_eq!(a0[i][j], u32::from(i == j), "{}: A_d(0) = I", spec.name);
            }
            assert_eq!(b0[i][0], 0, "{}: B_d(0) = 0", spec.name);
        }
        // The numeric exponentials are within 2^-100 of e^{λh}: the closed
        // form at them agrees with the numeric hold to far below f64.
        let vals = values(spec);
        let (hold, _) = discrete_at(spec, &vals).unwrap();
        let closed = polesynth::system::eval_matrix(&spec.a, &vals, "A").unwrap();
        let tol = Rational::from((1, Integer::from(1) << 80u32));
        for i in 0..n {
            for j in 0..n {
                assert!(
                    Rational::from(&closed[i][j] - &hold[i][j]).abs() < tol,
                    "{}: closed form vs numeric hold at [{i}][{j}]",
                    spec.name
                );
            }
        }
    }
}

/// The DC motor's hold in exponentials through `derive` (the argument and
/// its definition listed) and `generate` (the C compiles under the strict
/// flags; called with e^{λh} from libm, its gain matches the exact gain at
/// the values).
#[test]
fn hold_in_exponentials_through_derive_and_compiled_c() {
    let spec_path = data("dc_motor_zoh.toml");
    let out = Command::cargo_bin("polesynth")
        .unwrap()
        .args(["derive", "--json"])
        .arg(&spec_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        doc["exponential_arguments"]["exp_lambda1"],
        "e^((-beta/J)*(h))"
    );
    assert_eq!(
        doc["gains"]["fast"]["arguments"],
        serde_json::json!(["J", "beta", "Kt", "h", "exp_lambda1"])
    );

    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("discretize-dc-motor");
    let out = Command::cargo_bin("polesynth")
        .unwrap()
        .args(["generate", "--lang", "c", "--out"])
        .arg(&dir)
        .arg(&spec_path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let c_dir = dir.join("c");
    let header = std::fs::read_to_string(c_dir.join("dc_motor.h")).unwrap();
    assert!(
        header.contains("Argument exp_lambda1 = e^((-beta/J)*(h))"),
        "the head comment defines the argument"
    );
    let harness = r#"
#include <math.h>
#include <stdio.h>
#include "dc_motor.h"
int main(void) {
    double J = 0.01, beta = 0.1, Kt = 0.05, h = 0.001;
    double gain[3];
    int rc = dc_motor_fast(J, beta, Kt, h, exp(-beta / J * h), gain);
    printf("%d %a %a %a\n", rc, gain[0], gain[1], gain[2]);
    return 0;
}
"#;
    std::fs::write(c_dir.join("harness.c"), harness).unwrap();
    let exe = c_dir.join("harness");
    let cc = std::process::Command::new("gcc")
        .args([
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-Wpedantic",
            "-Wconversion",
            "-Wdouble-promotion",
            "-Wfloat-equal",
            "-Werror",
            "-O2",
            "-ffp-contract=off",
        ])
        .arg(c_dir.join("harness.c"))
        .arg(c_dir.join("dc_motor.c"))
        .arg("-lm")
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let run = std::process::Command::new(&exe).output().unwrap();
    let text = String::from_utf8(run.stdout).unwrap();
    let fields: Vec<&str> = text.split_whitespace().collect();
    assert_eq!(fields[0], "0", "{text}");
    // The exact gain of the numeric hold at the values (place's system).
    let spec = load("dc_motor_zoh.toml");
    let vals = values(&spec);
    let g = polesynth::derive::derive(&spec, 0).unwrap();
    let point: Vec<Rational> = vals.iter().map(|(_, v)| v.clone()).collect();
    for (i, field) in fields[1..].iter().enumerate() {
        let got = parse_hex_float(field);
        let want = to_f64_nearest(&g.gain[i][0].eval_rational(&point).unwrap());
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1.0),
            "L[{i}]: C {got:e} vs exact {want:e}"
        );
    }
}

/// A C99 `%a` hexadecimal float.
fn parse_hex_float(s: &str) -> f64 {
    let (sign, body) = match s.strip_prefix('-') {
        Some(b) => (-1.0, b),
        None => (1.0, s),
    };
    let body = body.strip_prefix("0x").unwrap();
    let (mantissa, exp) = body.split_once('p').unwrap();
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let mut m = u64::from_str_radix(int, 16).unwrap() as f64;
    let mut scale = 1.0 / 16.0;
    for c in frac.chars() {
        m += f64::from(c.to_digit(16).unwrap()) * scale;
        scale /= 16.0;
    }
    sign * m * 2f64.powi(exp.parse::<i32>().unwrap())
}

#[test]
fn unknown_method_is_refused_with_the_methods() {
    let text = std::fs::read_to_string(data("dc_motor_zoh.toml"))
        .unwrap()
        .replace("discretization = \"zoh\"", "discretization = \"rk4\"");
    let e = Spec::from_str(Path::new("bad.toml"), &text).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("system.discretization"), "{msg}");
    assert!(msg.contains("\"zoh\", \"tustin\""), "{msg}");
}
