//! Robust multi-output placement (`robust = true`, docs/design.md):
//!
//! * the robust gain places the poles exactly — the exact characteristic
//!   polynomial of the closed loop over Q equals the requested one;
//! * its κ(V) is at most 1.1 × that of SciPy's `place_poles(method="YT")`
//!   on the same problem (SciPy through `bench/robust_vs_scipy.py --oracle`
//!   in the venv `.ci/run` creates; skipped with a note where the venv is
//!   absent, a failure when `POLESYNTH_REQUIRE_SCIPY=1`);
//! * `derive`'s robust formulas evaluated at `[values]` equal `place`'s
//!   exact robust gain, entry by entry, exactly.
//!
//! The problems: every multi-output pole set given by `values` in
//! tests/data (poles repeated at most m times) and six seeded random
//! observers and controllers of 6 to 10 states and 2 or 3 outputs.

#[allow(dead_code)]
mod support;

use polesynth::epp::PoleBlock;
use polesynth::linalg::q::{self, QMatrix};
use polesynth::place::{self, robust, NumericPoles};
use polesynth::spec::{PoleSpec, Spec, Synthesis};
use polesynth::system::{self, ExactSystem};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rug::Rational;
use serde_json::{json, Value};
use std::io::Write;
use std::process::{Command, Stdio};
use support::root;

struct Problem {
    label: String,
    sys: ExactSystem,
    poles: Vec<PoleBlock<Rational>>,
    /// The exact robust gain (the synthesis' shape).
    gain: QMatrix,
    /// κ(V) as `place` reports it.
    kappa: f64,
}

/// The spec's `[values]`, or `None` when a parameter has none (then no
/// numeric placement exists to compare).
fn spec_values(spec: &Spec) -> Option<Vec<(String, Rational)>> {
    let point = spec.numeric_values(&[]).ok()?;
    Some(spec.parameters.iter().cloned().zip(point).collect())
}

fn multiplicity_ok(poles: &[PoleBlock<Rational>], m: usize) -> bool {
    poles
        .iter()
        .all(|p| poles.iter().filter(|o| *o == p).count() <= m)
}

/// Every multi-output `values` pole set of tests/data, at its `[values]`.
fn data_problems() -> Vec<(String, ExactSystem, Vec<PoleBlock<Rational>>)> {
    let mut out = Vec::new();
    let mut paths: Vec<_> = std::fs::read_dir(root().join("tests/data"))
        .expect("tests/data")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    for path in paths {
        let spec = Spec::load(&path).expect("loads");
        if spec.m() < 2 {
            continue;
        }
        let Some(values) = spec_values(&spec) else {
            continue;
        };
        let sys = ExactSystem::for_f64(&spec, &values).expect("system at values");
        for (i, set) in spec.pole_sets.iter().enumerate() {
            if !matches!(set.poles, PoleSpec::Values(_)) {
                continue;
            }
            let NumericPoles::Poles(poles) = place::numeric_poles(set, &values, i).expect("poles")
            else {
                continue;
            };
            let label = format!("{}:{}", spec.name, set.name);
            if !multiplicity_ok(&poles, spec.m()) {
                // No gain diagonalizes the closed loop: refused, with the reason.
                let e = robust::robust_gain(&sys, &poles, None).expect_err("refused");
                assert!(e.to_string().contains("requested"), "{label}: {e}");
                continue;
            }
            out.push((label, sys.clone(), poles));
        }
    }
    out
}

/// Seeded random controllable pairs with distinct rational poles (one or
/// two complex pairs).
fn random_problems() -> Vec<(String, ExactSystem, Vec<PoleBlock<Rational>>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x32_2026);
    let shapes = [
        (6, 2, Synthesis::Observer),
        (7, 3, Synthesis::Observer),
        (8, 2, Synthesis::Controller),
        (9, 3, Synthesis::Observer),
        (10, 2, Synthesis::Controller),
        (10, 3, Synthesis::Observer),
    ];
    let mut out = Vec::new();
    for (k, &(n, m, synthesis)) in shapes.iter().enumerate() {
        let r = |rng: &mut ChaCha8Rng, lo: i64, hi: i64| Rational::from(rng.gen_range(lo..=hi));
        let a: QMatrix = (0..n)
            .map(|_| (0..n).map(|_| r(&mut rng, -4, 4) / 4).collect())
            .collect();
        let io: QMatrix = match synthesis {
            Synthesis::Observer => (0..m)
                .map(|_| (0..n).map(|_| r(&mut rng, -2, 2)).collect())
                .collect(),
            Synthesis::Controller => (0..n)
                .map(|_| (0..m).map(|_| r(&mut rng, -2, 2)).collect())
                .collect(),
        };
        let sys = ExactSystem { synthesis, a, io };
        system::check_levels(&sys).expect("a random pair is observable / controllable");
        let mut poles: Vec<PoleBlock<Rational>> = Vec::new();
        let pairs = 1 + k % 2;
        let mut count = 0;
        while count < n {
            let candidate = if count < 2 * pairs {
                PoleBlock::Pair {
                    re: r(&mut rng, -9, 9) / 10,
                    im: r(&mut rng, 1, 6) / 10,
                }
            } else {
                PoleBlock::Real(r(&mut rng, -19, 19) / 20)
            };
            if !poles.contains(&candidate) {
                count += if matches!(candidate, PoleBlock::Pair { .. }) {
                    2
                } else {
                    1
                };
                poles.push(candidate);
            }
        }
        out.push((format!("random{k} ({n}x{m} {synthesis:?})"), sys, poles));
    }
    out
}

fn solve(all: Vec<(String, ExactSystem, Vec<PoleBlock<Rational>>)>) -> Vec<Problem> {
    all.into_iter()
        .map(|(label, sys, poles)| {
            let r = place::place_robust(&sys, &poles).unwrap_or_else(|e| panic!("{label}: {e}"));
            // Exact placement: det(zI − (A + L C)) over Q is the requested
            // polynomial, coefficient by coefficient, with no tolerance.
            let closed = sys.closed_loop(&r.exact);
            assert_eq!(
                q::charpoly(&closed),
                place::charpoly_of(&poles),
                "{label}: the robust gain does not place the poles exactly"
            );
            let c = robust::conditioning(&sys, &q::to_f64(&r.exact), &poles);
            let kappa = c.kappa.expect("distinct or m-fold poles: diagonalizable");
            // Never worse than the decomposition's gain it started from
            // (1e-9 relative: the two κ are measured on gains rounded to
            // f64 once each).
            if let Some(before) = r.decomposition_conditioning.kappa {
                assert!(
                    kappa <= before * (1.0 + 1e-9),
                    "{label}: {kappa} > {before}"
                );
            }
            Problem {
                label,
                sys,
                poles,
                gain: r.exact,
                kappa,
            }
        })
        .collect()
}

fn controller_form(p: &Problem) -> (QMatrix, QMatrix, QMatrix) {
    match p.sys.synthesis {
        Synthesis::Controller => (p.sys.a.clone(), p.sys.io.clone(), p.gain.clone()),
        Synthesis::Observer => (
            q::transpose(&p.sys.a),
            q::transpose(&p.sys.io),
            q::transpose(&p.gain),
        ),
    }
}

/// SciPy YT's κ(V) per problem, and our gain's κ(V) measured by NumPy,
/// or `None` (with a note) where the venv is absent.
fn scipy_oracle(problems: &[Problem]) -> Option<Vec<Value>> {
    let python = root().join("bench/.venv/bin/python");
    let required = std::env::var("POLESYNTH_REQUIRE_SCIPY").is_ok_and(|v| v == "1");
    let have = python.exists()
        && Command::new(&python)
            .args(["-c", "import scipy, numpy"])
            .status()
            .is_ok_and(|s| s.success());
    if !have {
        assert!(
            !required,
            "POLESYNTH_REQUIRE_SCIPY=1 but bench/.venv has no SciPy (.ci/run creates it)"
        );
        eprintln!("note: bench/.venv with SciPy absent; the SciPy YT comparison is skipped");
        return None;
    }
    let text = |m: &QMatrix| -> Value {
        Value::Array(
            m.iter()
                .map(|r| Value::Array(r.iter().map(|x| json!(x.to_string())).collect()))
                .collect(),
        )
    };
    let problems_json: Vec<Value> = problems
        .iter()
        .map(|p| {
            let (a, b, x) = controller_form(p);
            let mut poles = Vec::new();
            for blk in &p.poles {
                match blk {
                    PoleBlock::Real(r) => poles.push(json!([r.to_f64(), 0.0])),
                    PoleBlock::Pair { re, im } => {
                        let (re, im) = (re.to_f64(), im.to_f64().abs());
                        poles.push(json!([re, im]));
                        poles.push(json!([re, -im]));
                    }
                }
            }
            let gain: QMatrix = x
                .iter()
                .map(|r| {
                    r.iter()
                        .map(|v| Rational::from_f64(v.to_f64()).expect("finite"))
                        .collect()
                })
                .collect();
            json!({ "a": text(&a), "b": text(&b), "poles": poles, "gain": text(&gain) })
        })
        .collect();
    let mut child = Command::new(&python)
        .arg(root().join("bench/robust_vs_scipy.py"))
        .arg("--oracle")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(json!({ "problems": problems_json }).to_string().as_bytes())
        .expect("writes");
    let out = child.wait_with_output().expect("oracle finishes");
    assert!(out.status.success(), "the SciPy oracle failed");
    let doc: Value = serde_json::from_slice(&out.stdout).expect("oracle JSON");
    Some(doc["results"].as_array().expect("results").clone())
}

#[test]
fn robust_gains_are_exact_and_no_worse_than_scipy_yt() {
    let mut all = data_problems();
    assert!(
        all.len() >= 5,
        "tests/data holds the robust specs (found {})",
        all.len()
    );
    all.extend(random_problems());
    let problems = solve(all);
    let Some(results) = scipy_oracle(&problems) else {
        return;
    };
    for (p, r) in problems.iter().zip(&results) {
        let yt = r["scipy_kappa"].as_f64().expect("kappa");
        let numpy = r["kappa"].as_f64().expect("kappa");
        eprintln!(
            "{:40} κ robust {:10.4} (NumPy {:10.4})  SciPy YT {:10.4}",
            p.label, p.kappa, numpy, yt
        );
        // The same κ(V) measured two ways (our SVD null vectors, NumPy's
        // eig) on the same f64 gain: distinct eigenvalues fix the unit
        // eigenvectors up to phase, so only round-off separates them;
        // 1e-4 relative is far above round-off times κ for κ < 1e6. A
        // repeated pole leaves its eigenspace's basis free (place takes an
        // orthonormal one, NumPy's eig an arbitrary one), so κ is compared
        // only for distinct poles.
        let distinct = p
            .poles
            .iter()
            .enumerate()
            .all(|(i, a)| p.poles[..i].iter().all(|b| a != b));
        assert!(
            !distinct || (p.kappa - numpy).abs() <= 1e-4 * numpy,
            "{}: κ {} here, {} by NumPy",
            p.label,
            p.kappa,
            numpy
        );
        // The bound: no worse than 1.1 × SciPy YT.
        assert!(
            numpy <= 1.1 * yt,
            "{}: κ(V) {numpy} > 1.1 × SciPy YT's {yt}",
            p.label
        );
    }
}

#[test]
fn derive_robust_formulas_equal_place_at_the_values() {
    let mut checked = 0;
    for entry in std::fs::read_dir(root().join("tests/data")).expect("tests/data") {
        let path = entry.expect("entry").path();
        if !path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("robust_"))
        {
            continue;
        }
        let spec = Spec::load(&path).expect("loads");
        let values = spec_values(&spec).expect("robust specs give [values]");
        let sys = ExactSystem::for_f64(&spec, &values).expect("system");
        for (i, set) in spec.pole_sets.iter().enumerate() {
            if !set.robust {
                continue;
            }
            let NumericPoles::Poles(poles) = place::numeric_poles(set, &values, i).expect("poles")
            else {
                panic!("robust sets have values");
            };
            let placed = place::place_robust(&sys, &poles).expect("robust");
            let derived = polesynth::derive::derive(&spec, i).expect("derives");
            let point: Vec<Rational> = derived
                .ring
                .vars()
                .iter()
                .map(|v| {
                    values
                        .iter()
                        .find(|(n, _)| n == v)
                        .expect("value")
                        .1
                        .clone()
                })
                .collect();
            for (r, row) in derived.gain.iter().enumerate() {
                for (c, f) in row.iter().enumerate() {
                    assert_eq!(
                        f.eval_rational(&point).expect("defined at the values"),
                        placed.exact[r][c],
                        "{}:{} entry ({r}, {c})",
                        spec.name,
                        set.name
                    );
                }
            }
            // And the formulas are not constants: they are functions of h
            // that place the poles at another step too (h = 1/3, exactly).
            let other: Vec<Rational> = point.iter().map(|_| Rational::from((1, 3))).collect();
            let mut gain_other: QMatrix = Vec::new();
            for row in &derived.gain {
                gain_other.push(
                    row.iter()
                        .map(|f| f.eval_rational(&other).expect("defined"))
                        .collect(),
                );
            }
            let other_values: Vec<(String, Rational)> = spec
                .parameters
                .iter()
                .cloned()
                .zip(other.iter().cloned())
                .collect();
            let sys_other = ExactSystem::for_f64(&spec, &other_values).expect("system");
            assert_eq!(
                q::charpoly(&sys_other.closed_loop(&gain_other)),
                place::charpoly_of(&poles),
                "{}:{}: the formulas place the poles at h = 1/3",
                spec.name,
                set.name
            );
            checked += 1;
        }
    }
    assert!(checked >= 5, "robust pole sets checked: {checked}");
}
