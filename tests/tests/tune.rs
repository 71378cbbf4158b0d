//! `polesynth tune` against independent computations: the JSON shape,
//! `--write` round trips, the recommended set placed by the symbolic
//! derivation (not by tune's own Ackermann formula), and a Monte Carlo run
//! of plant and observer against the predicted error stds.

use assert_cmd::Command;
use nalgebra::DMatrix;
use polesynth::linalg::q::QMatrix;
use polesynth::linalg::scalar::to_f64_nearest;
use polesynth::spec::Spec;
use polesynth::tune::{self, NoiseProblem};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rug::Rational;
use std::path::{Path, PathBuf};

fn spec_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../specs")
        .join(name)
}

fn values(spec: &Spec) -> Vec<(String, Rational)> {
    spec.parameters
        .iter()
        .cloned()
        .zip(spec.numeric_values(&[]).expect("values"))
        .collect()
}

fn polesynth() -> Command {
    Command::cargo_bin("polesynth").expect("binary")
}

fn scratch(tag: &str) -> PathBuf {
    let dir =
        Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("tune-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

#[test]
fn json_has_the_documented_shape() {
    let out = polesynth()
        .args(["tune", "--json"])
        .arg(spec_path("pitch.toml"))
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let top: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(top, ["kalman", "pole_sets", "recommended"]);
    let k = &v["kalman"];
    assert_eq!(k["gain"].as_array().unwrap().len(), 2);
    assert_eq!(k["gain"][0].as_array().unwrap().len(), 1);
    assert_eq!(k["poles"].as_array().unwrap().len(), 2);
    assert_eq!(k["poles"][0].as_array().unwrap().len(), 2);
    let ks = k["error_std"].as_object().unwrap();
    assert_eq!(ks.keys().collect::<Vec<_>>(), ["theta", "theta_dot"]);
    // Every measured pole set is no better than the Kalman bound.
    let sets = v["pole_sets"].as_object().unwrap();
    assert!(sets.contains_key("deadbeat") && sets.contains_key("smooth"));
    for (name, s) in sets {
        for (state, r) in s["ratio"].as_object().unwrap() {
            assert!(r.as_f64().unwrap() >= 1.0 - 1e-12, "{name}.{state}: {r}");
        }
    }
    // The symbolic set has no steady state to report.
    assert!(!sets.contains_key("tunable"));
    let rec = v["recommended"].as_object().unwrap();
    for (name, r) in rec {
        let toml = r["toml"].as_str().unwrap();
        assert!(toml.contains(&format!("name = \"{name}\"")), "{toml}");
        assert!(r["poles"].as_array().unwrap().len() == 2);
    }
    assert!(rec.contains_key("kalman") && rec.contains_key("best_real"));
}

/// Runs `tune --write` on `spec`, which must succeed.
fn tune_write(spec: &Path) {
    let out = polesynth()
        .args(["tune", "--write"])
        .arg(spec)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `--write` on copies of the shipped specs: the written spec loads, keeps
/// every line of the original in order (comments included),
/// generates code with the new functions (pitch), and a second `--write` changes
/// nothing (the sets are updated in place, not duplicated).
#[test]
fn write_round_trip_keeps_every_comment_and_generates() {
    let dir = scratch("write");
    for name in ["pitch.toml", "roll_yaw.toml"] {
        let original = std::fs::read_to_string(spec_path(name)).unwrap();
        let copy = dir.join(name);
        std::fs::write(&copy, &original).unwrap();
        tune_write(&copy);
        let written = std::fs::read_to_string(&copy).unwrap();
        // Every original line, in order (the new tables go after the last
        // [[poles]] table, before the [noise] table and its comment).
        let mut lines = written.lines();
        for l in original.lines() {
            assert!(lines.any(|w| w == l), "{name}: line `{l}` lost or moved");
        }
        let comments = original
            .lines()
            .filter(|l| l.trim_start().starts_with('#'))
            .count();
        let kept = written
            .lines()
            .filter(|l| l.trim_start().starts_with('#'))
            .count();
        assert!(kept > comments, "{name}: the new sets carry their comment");
        let spec = Spec::load(&copy).expect("written spec loads");
        assert!(spec.pole_sets.iter().any(|s| s.name == "kalman"));
        let again = polesynth()
            .args(["tune", "--write"])
            .arg(&copy)
            .output()
            .unwrap();
        assert!(again.status.success());
        assert_eq!(
            std::fs::read_to_string(&copy).unwrap(),
            written,
            "{name}: not idempotent"
        );
        if name != "pitch.toml" {
            // Generating roll/yaw's new sets is the symbolic derivation of
            // `recommended_set_placed_by_derive…` again: 10 s in a debug build.
            continue;
        }
        let gen = dir.join(format!("gen-{name}"));
        let out = polesynth()
            .args(["generate", "--out"])
            .arg(&gen)
            .arg(&copy)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stem = name.trim_end_matches(".toml");
        let c = std::fs::read_to_string(gen.join(format!("c/{stem}.c"))).unwrap();
        assert!(
            c.contains(&format!("int {stem}_kalman(")),
            "{name}: no kalman function"
        );
    }
}

/// The recommended `kalman` set, placed by the symbolic derivation
/// (`derive`, evaluated exactly at the spec's values), has an error std
/// within 0.1 % of the Kalman filter's on every state.
#[test]
fn recommended_set_placed_by_derive_is_within_a_tenth_of_a_percent() {
    let dir = scratch("derive");
    for name in ["pitch.toml", "roll_yaw.toml"] {
        let copy = dir.join(name);
        std::fs::copy(spec_path(name), &copy).unwrap();
        tune_write(&copy);
        let spec = Spec::load(&copy).unwrap();
        let vals = values(&spec);
        let problem = NoiseProblem::from_spec(&spec, &vals).unwrap();
        let kalman = tune::kalman(&problem).unwrap();
        let idx = spec
            .pole_sets
            .iter()
            .position(|s| s.name == "kalman")
            .unwrap();
        let derived = polesynth::derive::derive(&spec, idx).expect("derives");
        let point: Vec<Rational> = vals.iter().map(|(_, v)| v.clone()).collect();
        let l: QMatrix = derived
            .gain
            .iter()
            .map(|row| {
                row.iter()
                    .map(|e| e.eval_rational(&point).unwrap())
                    .collect()
            })
            .collect();
        let p = problem.covariance(&l).expect("stable");
        let std = tune::stds(&p);
        for (i, (s, k)) in std.iter().zip(&kalman.std).enumerate() {
            let excess = s / k - 1.0;
            assert!(
                (0.0..1e-3).contains(&(excess + 1e-15)),
                "{name} state {i}: {s} vs {k} ({excess})"
            );
        }
    }
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    // Box–Muller.
    let u1: f64 = 1.0 - rng.gen::<f64>();
    let u2: f64 = rng.gen();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Plant x⁺ = A x + G w, y = C x + v and observer x̂⁺ = A x̂ + L (C x̂ − y)
/// simulated in f64 for 10⁵ steps (after a burn-in of 10⁴), seeded, and the
/// error recursion e⁺ = (A + L C) e + G w + L v driven by the same noise;
/// each state's sample error variance must lie within 3σ of the predicted P_ii,
/// σ² = (2/N) Σ_τ γ(τ)² the variance of a Gaussian stationary series'
/// sample variance (γ(τ) = (F^τ P)_ii its autocovariance), computed from
/// the same P and F. Cases whose band is wider than 30 % of P_ii (poles so
/// near 1 that 10⁵ steps hold few independent samples) are left out, so
/// the check cannot pass vacuously.
#[test]
fn monte_carlo_error_variance_matches_prediction() {
    let mut checked = 0;
    for (name, set) in [
        ("pitch.toml", "kalman"),
        ("pitch.toml", "smooth"),
        ("pitch.toml", "deadbeat"),
        ("roll_yaw.toml", "smooth"),
        ("roll_yaw.toml", "kalman"),
    ] {
        let spec = Spec::load(&spec_path(name)).unwrap();
        let vals = values(&spec);
        let problem = NoiseProblem::from_spec(&spec, &vals).unwrap();
        let kalman = tune::kalman(&problem).unwrap();
        let l_exact = if set == "kalman" {
            kalman.gain.clone()
        } else {
            let idx = spec.pole_sets.iter().position(|s| s.name == set).unwrap();
            tune::pole_set_gain(&spec, &problem, idx, &vals)
                .unwrap()
                .unwrap()
        };
        let p = problem.covariance(&l_exact).unwrap();
        let f64m =
            |m: &QMatrix| DMatrix::from_fn(m.len(), m[0].len(), |i, j| to_f64_nearest(&m[i][j]));
        let (a, c, g, l) = (
            f64m(&problem.sys.a),
            f64m(&problem.sys.io),
            f64m(&problem.g),
            f64m(&l_exact),
        );
        let pf = f64m(&p);
        let f = &a + &l * &c;
        let n = a.nrows();
        // The roll/yaw model is unstable (Jz is the intermediate inertia:
        // a real eigenvalue above 1), so over 10⁵ steps its state grows
        // past 1e20 and x − x̂ in f64 is round-off; there only the error
        // recursion, which is what the prediction describes, is checked.
        let radius = a
            .complex_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        let plant_bounded = radius <= 1.0 + 1e-12;
        let sw: Vec<f64> = problem.process_std.iter().map(to_f64_nearest).collect();
        let sv: Vec<f64> = problem.measurement_std.iter().map(to_f64_nearest).collect();
        // The band: Σ_τ γ(τ)² with γ(τ) = (F^τ P)_ii, until it is negligible
        // (plain vectors: the slowest case needs 2·10⁵ products).
        let fr: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|j| f[(i, j)]).collect())
            .collect();
        let mut fp: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|j| pf[(i, j)]).collect())
            .collect();
        let p_norm = pf.norm();
        let mut gamma_sq = vec![0.0; n];
        for tau in 0..400_000 {
            for i in 0..n {
                gamma_sq[i] += if tau == 0 { 1.0 } else { 2.0 } * fp[i][i].powi(2);
            }
            let next: Vec<Vec<f64>> = (0..n)
                .map(|i| {
                    (0..n)
                        .map(|j| (0..n).map(|k| fr[i][k] * fp[k][j]).sum())
                        .collect()
                })
                .collect();
            fp = next;
            if fp.iter().flatten().map(|x| x * x).sum::<f64>().sqrt() < 1e-9 * p_norm {
                break;
            }
        }
        const STEPS: usize = 100_000;
        const BURN_IN: usize = 10_000;
        let mut rng = ChaCha8Rng::seed_from_u64(0x7e57_7e57);
        // Plain vectors: DMatrix temporaries per step made this test 30 s
        // in a debug build.
        let rows = |m: &DMatrix<f64>| -> Vec<Vec<f64>> {
            (0..m.nrows())
                .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
                .collect()
        };
        let mul = |m: &[Vec<f64>], v: &[f64]| -> Vec<f64> {
            m.iter()
                .map(|r| r.iter().zip(v).map(|(a, b)| a * b).sum())
                .collect()
        };
        let (ar, cr, gr, lr) = (rows(&a), rows(&c), rows(&g), rows(&l));
        let mut x = vec![0.0; n];
        let mut xh = vec![0.0; n];
        let mut e = vec![0.0; n];
        let mut sum_e = vec![0.0; n];
        let mut sum_sq = vec![0.0; n];
        for k in 0..STEPS + BURN_IN {
            let v: Vec<f64> = sv.iter().map(|s| s * normal(&mut rng)).collect();
            let w: Vec<f64> = sw.iter().map(|s| s * normal(&mut rng)).collect();
            let innovation: Vec<f64> = mul(&cr, &xh)
                .iter()
                .zip(mul(&cr, &x))
                .zip(&v)
                .map(|((cxh, cx), vi)| cxh - (cx + vi))
                .collect();
            let (axh, lin) = (mul(&ar, &xh), mul(&lr, &innovation));
            let (ax, gw) = (mul(&ar, &x), mul(&gr, &w));
            let (fe, lv) = (mul(&fr, &e), mul(&lr, &v));
            for i in 0..n {
                xh[i] = axh[i] + lin[i];
                x[i] = ax[i] + gw[i];
                e[i] = fe[i] + gw[i] + lv[i];
            }
            if k >= BURN_IN {
                for i in 0..n {
                    sum_e[i] += e[i] * e[i];
                    sum_sq[i] += (x[i] - xh[i]).powi(2);
                }
            }
        }
        for i in 0..n {
            let predicted = pf[(i, i)];
            let band = 3.0 * (2.0 * gamma_sq[i] / STEPS as f64).sqrt();
            if band > 0.3 * predicted {
                continue;
            }
            let recursion = sum_e[i] / STEPS as f64;
            assert!(
                (recursion - predicted).abs() <= band,
                "{name} {set} state {i}: error recursion {recursion:e}, predicted {predicted:e} ± {band:e}"
            );
            if plant_bounded {
                let sample = sum_sq[i] / STEPS as f64;
                assert!(
                    (sample - predicted).abs() <= band,
                    "{name} {set} state {i}: plant and observer {sample:e}, predicted {predicted:e} ± {band:e}"
                );
            }
            checked += 1;
        }
    }
    assert!(checked >= 8, "only {checked} states had a usable band");
}

/// The emitted closed form, compiled: the C (gcc, `-lm`) and the Rust
/// (rustc) functions of the pitch spec against the f64 doubling solution of
/// the DARE over a grid of steps and noise stds, 1e-8 relative (the
/// doubling's own accuracy at the near-double poles; the two agree to
/// 1e-13 or better away from them), and C against Rust bit for bit.
#[test]
fn emitted_closed_form_compiles_and_matches_the_riccati_solution() {
    let spec = Spec::load(&spec_path("pitch.toml")).unwrap();
    let dir = scratch("closed-form");
    let emit = |lang: &str| {
        let out = polesynth()
            .args(["tune", "--closed-form", lang])
            .arg(spec_path("pitch.toml"))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let c_src = format!(
        "{}\n#include <stdio.h>\n#include <stdlib.h>\nint main(int argc, char **argv) {{\n    double g[2] = {{0.0, 0.0}};\n    int rc;\n    (void)argc;\n    rc = pitch_kalman_closed_form(strtod(argv[1], 0), strtod(argv[2], 0), strtod(argv[3], 0), g);\n    printf(\"%d %a %a\\n\", rc, g[0], g[1]);\n    return 0;\n}}\n",
        emit("c")
    );
    std::fs::write(dir.join("k.c"), c_src).unwrap();
    let cc = std::process::Command::new("cc")
        .args([
            "-std=c99",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-ffp-contract=off",
            "-o",
        ])
        .arg(dir.join("kc"))
        .arg(dir.join("k.c"))
        .arg("-lm")
        .output()
        .expect("cc runs");
    assert!(
        cc.status.success(),
        "{}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let rs_src = format!(
        "{}\nfn main() {{\n    let a: Vec<f64> = std::env::args().skip(1).map(|s| s.parse().unwrap()).collect();\n    let mut g = [0.0f64; 2];\n    let rc = pitch_kalman_closed_form(a[0], a[1], a[2], &mut g);\n    println!(\"{{}} {{:e}} {{:e}}\", rc, g[0], g[1]);\n}}\n",
        emit("rust")
    );
    std::fs::write(dir.join("k.rs"), rs_src).unwrap();
    let rustc = std::process::Command::new("rustc")
        .args(["--edition", "2021", "-O", "-o"])
        .arg(dir.join("kr"))
        .arg(dir.join("k.rs"))
        .output()
        .expect("rustc runs");
    assert!(
        rustc.status.success(),
        "{}",
        String::from_utf8_lossy(&rustc.stderr)
    );
    let parse_hex = |s: &str| -> f64 {
        // %a output: [-]0xh.hhhp±d
        let (neg, s) = s.strip_prefix('-').map_or((false, s), |r| (true, r));
        let s = s.trim_start_matches("0x");
        let (mant, exp) = s.split_once('p').unwrap();
        let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
        let mut m = u64::from_str_radix(int, 16).unwrap() as f64;
        for (i, ch) in frac.chars().enumerate() {
            m += ch.to_digit(16).unwrap() as f64 / 16f64.powi(i as i32 + 1);
        }
        let v = m * 2f64.powi(exp.parse::<i32>().unwrap());
        if neg {
            -v
        } else {
            v
        }
    };
    let di = polesynth::tune::closed_form::recognize(&spec).expect("pitch is a double integrator");
    let _ = di;
    let mut cases = 0;
    for &h in &[0.05, 0.5, 2.0] {
        for &sw in &[1e-9, 4.1868e-7, 1e-4, 1e-1] {
            let sv = 1e-3;
            let args = [h.to_string(), sv.to_string(), sw.to_string()];
            let c = std::process::Command::new(dir.join("kc"))
                .args(&args)
                .output()
                .unwrap();
            let r = std::process::Command::new(dir.join("kr"))
                .args(&args)
                .output()
                .unwrap();
            let c = String::from_utf8(c.stdout).unwrap();
            let r = String::from_utf8(r.stdout).unwrap();
            let cw: Vec<&str> = c.split_whitespace().collect();
            let rw: Vec<&str> = r.split_whitespace().collect();
            assert_eq!((cw[0], rw[0]), ("0", "0"));
            let cg = [parse_hex(cw[1]), parse_hex(cw[2])];
            let rg: [f64; 2] = [rw[1].parse().unwrap(), rw[2].parse().unwrap()];
            assert_eq!(cg, rg, "C and Rust differ at h {h}, σw {sw}");
            let a = DMatrix::from_row_slice(2, 2, &[1.0, h, 0.0, 1.0]);
            let cm = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
            let g = DMatrix::from_row_slice(2, 1, &[h * h / 2.0, h]);
            let q = &g * g.transpose() * (sw * sw);
            let rr = DMatrix::from_element(1, 1, sv * sv);
            let sol = polesynth::tune::riccati::solve_dare(&a, &cm, &q, &rr).unwrap();
            for i in 0..2 {
                let rel = ((cg[i] - sol.gain[(i, 0)]) / sol.gain[(i, 0)]).abs();
                assert!(rel < 1e-8, "h {h} σw {sw}: {cg:?} vs {}", sol.gain);
            }
            cases += 1;
        }
    }
    assert_eq!(cases, 12);
    // Bad inputs: the documented codes, gain untouched.
    for (args, code) in [
        (["nan", "1e-3", "1e-6"], "-1"),
        (["0.5", "0", "1e-6"], "-2"),
        (["0", "1e-3", "1e-6"], "-3"),
    ] {
        let c = std::process::Command::new(dir.join("kc"))
            .args(args)
            .output()
            .unwrap();
        let r = std::process::Command::new(dir.join("kr"))
            .args(args)
            .output()
            .unwrap();
        let c = String::from_utf8(c.stdout).unwrap();
        let r = String::from_utf8(r.stdout).unwrap();
        assert!(c.starts_with(&format!("{code} 0x0p+0 0x0p+0")), "{c}");
        assert!(r.starts_with(&format!("{code} 0e0 0e0")), "{r}");
    }
}
