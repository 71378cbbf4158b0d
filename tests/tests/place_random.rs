//! The f64 decomposition on random systems: the spectrum it achieves, and for
//! one output the gain against Ackermann's formula computed here, exactly,
//! independently of the code under test.

use nalgebra::DMatrix;
use polesynth::epp::PoleBlock;
use polesynth::linalg::q::QMatrix;
use polesynth::linalg::scalar::to_f64_nearest;
use polesynth::place::place;
use polesynth::spec::Synthesis;
use polesynth::system::ExactSystem;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rug::Rational;

/// Random matrix with entries k/8, k in [-8, 8]: exact in f64, so the f64
/// problem and the exact one are the same problem.
fn random_q(rng: &mut ChaCha8Rng, rows: usize, cols: usize) -> QMatrix {
    (0..rows)
        .map(|_| {
            (0..cols)
                .map(|_| Rational::from((rng.gen_range(-8i32..=8), 8)))
                .collect()
        })
        .collect()
}

/// n distinct real poles in (-0.9, 0.9), at least 1.6/n apart: random
/// positions on a grid, so that the eigenvalue problem is well conditioned.
fn random_poles(rng: &mut ChaCha8Rng, n: usize) -> Vec<Rational> {
    let mut slots: Vec<i64> = (0..n as i64).collect();
    for i in (1..slots.len()).rev() {
        slots.swap(i, rng.gen_range(0..=i));
    }
    slots
        .iter()
        .map(|&k| {
            // -0.8 + 1.6 k/(n-1) with a small jitter, as an exact rational.
            let jitter: i64 = rng.gen_range(-10..=10);
            let base = if n == 1 {
                Rational::from((1, 3))
            } else {
                Rational::from((-4, 5)) + Rational::from((8 * k, 5 * (n as i64 - 1)))
            };
            base + Rational::from((jitter, 1000 * n as i64))
        })
        .collect()
}

/// Solves `m x = rhs` over Q by Gaussian elimination (the test's own solver).
fn solve(m: &QMatrix, rhs: &[Rational]) -> Option<Vec<Rational>> {
    let n = m.len();
    let mut a: Vec<Vec<Rational>> = m
        .iter()
        .zip(rhs)
        .map(|(r, b)| r.iter().cloned().chain([b.clone()]).collect())
        .collect();
    for c in 0..n {
        let p = (c..n).find(|&i| a[i][c] != 0)?;
        a.swap(c, p);
        for i in 0..n {
            if i != c && a[i][c] != 0 {
                let f = Rational::from(&a[i][c] / &a[c][c]);
                let pivot_row = a[c].clone();
                for (x, y) in a[i][c..].iter_mut().zip(&pivot_row[c..]) {
                    *x -= Rational::from(&f * y);
                }
            }
        }
    }
    Some(
        (0..n)
            .map(|i| Rational::from(&a[i][n] / &a[i][i]))
            .collect(),
    )
}

fn qmul(a: &QMatrix, b: &QMatrix) -> QMatrix {
    (0..a.len())
        .map(|i| {
            (0..b[0].len())
                .map(|j| {
                    (0..b.len()).fold(Rational::new(), |s, k| {
                        s + Rational::from(&a[i][k] * &b[k][j])
                    })
                })
                .collect()
        })
        .collect()
}

/// Ackermann's observer gain with the convention eig(A + L C):
/// L = −φ(A) O⁻¹ eₙ, O = [C; CA; …; CAⁿ⁻¹], φ the requested polynomial.
fn ackermann(a: &QMatrix, c: &QMatrix, poles: &[Rational]) -> Option<Vec<Rational>> {
    let n = a.len();
    let mut obs: QMatrix = vec![c[0].clone()];
    for k in 1..n {
        let row = vec![obs[k - 1].clone()];
        obs.push(qmul(&row, a).remove(0));
    }
    let mut en = vec![Rational::new(); n];
    en[n - 1] = Rational::from(1);
    let x = solve(&obs, &en)?;
    // φ(A) = Π (A − pᵢ I)
    let mut phi: QMatrix = (0..n)
        .map(|i| (0..n).map(|j| Rational::from(u32::from(i == j))).collect())
        .collect();
    for p in poles {
        let mut f = a.clone();
        for (i, row) in f.iter_mut().enumerate() {
            row[i] -= p;
        }
        phi = qmul(&phi, &f);
    }
    let xcol: QMatrix = x.into_iter().map(|v| vec![v]).collect();
    Some(
        qmul(&phi, &xcol)
            .into_iter()
            .map(|r| -r[0].clone())
            .collect(),
    )
}

/// max over `roots` of |φ(λ)| / (‖c‖∞ Σ|λ|^i) with φ = z^n + Σ c_i z^i
/// (c_n = 1): the normwise relative backward error, the smallest perturbation
/// of the coefficient vector, relative to its norm, that makes λ a root.
fn backward_error(roots: &[nalgebra::Complex<f64>], coeffs: &[Rational]) -> f64 {
    let c: Vec<f64> = coeffs.iter().map(to_f64_nearest).collect();
    roots
        .iter()
        .map(|&z| {
            let norm = c.iter().fold(1.0f64, |m, ci| m.max(ci.abs()));
            let (mut val, mut mag) = (nalgebra::Complex::new(1.0, 0.0), 1.0f64);
            for &ci in c.iter().rev() {
                val = val * z + ci;
                mag = mag * z.norm() + 1.0;
            }
            val.norm() / (norm * mag)
        })
        .fold(0.0, f64::max)
}

fn rel_err(got: f64, want: f64, scale: f64) -> f64 {
    (got - want).abs() / scale.max(f64::MIN_POSITIVE)
}

#[test]
fn random_systems_place_their_poles() {
    let mut rng = ChaCha8Rng::seed_from_u64(20261213);
    let mut worst_spec = 0.0f64;
    let mut worst_ack = 0.0f64;
    let mut draws = 0;
    for n in 1..=12usize {
        for m in 1..=4usize.min(n) {
            for _ in 0..3 {
                let a = random_q(&mut rng, n, n);
                let c = random_q(&mut rng, m, n);
                let sys = ExactSystem {
                    synthesis: Synthesis::Observer,
                    a: a.clone(),
                    io: c.clone(),
                };
                let poles = random_poles(&mut rng, n);
                let blocks: Vec<_> = poles.iter().cloned().map(PoleBlock::Real).collect();
                let placed = match place(&sys, &blocks) {
                    Ok(p) => p,
                    // A random pair can be (exactly) unobservable or have
                    // unequal indices; the exact check says so. Draw again.
                    Err(e) => {
                        eprintln!("n={n} m={m}: skipped draw: {e}");
                        continue;
                    }
                };
                draws += 1;
                // Eigenvalues of an n-fold spectrum are as sensitive as the
                // roots of its polynomial: for n = 12 poles 0.15 apart a
                // coefficient error of 1e-13 moves a root by ~1e-9. The
                // scale-free figure is the relative backward error of each
                // achieved eigenvalue as a root of the requested polynomial.
                let eta = backward_error(&placed.spectrum, &placed.requested_charpoly);
                worst_spec = worst_spec.max(eta);
                if std::env::var("PLACE_DEBUG").is_ok() {
                    eprintln!(
                        "n={n} m={m} eta={eta:e} dist={:e} cp={:e}",
                        placed.max_pole_distance, placed.charpoly_rel_error
                    );
                }
                assert!(eta <= 1e-9, "n={n} m={m}: backward error {eta:e}");
                assert!(
                    placed.charpoly_rel_error <= 1e-9,
                    "n={n} m={m}: characteristic polynomial off by {:e}",
                    placed.charpoly_rel_error
                );
                if n <= 6 {
                    // Few, well separated poles: the distance itself is small.
                    assert!(
                        placed.max_pole_distance <= 1e-9,
                        "n={n} m={m}: {:e}",
                        placed.max_pole_distance
                    );
                }
                if m == 1 {
                    let l = ackermann(&a, &c, &poles).expect("observable");
                    let scale = l.iter().map(|v| v.to_f64().abs()).fold(0.0, f64::max);
                    for (i, want) in l.iter().enumerate() {
                        let e = rel_err(placed.gain[(i, 0)], to_f64_nearest(want), scale);
                        worst_ack = worst_ack.max(e);
                        assert!(e <= 1e-9, "n={n}: L[{i}] off Ackermann by {e:e} (relative)");
                    }
                }
            }
        }
    }
    assert!(draws >= 100, "too few usable draws: {draws}");
    eprintln!(
        "{draws} draws; worst spectrum error {worst_spec:e}; worst Ackermann error {worst_ack:e}"
    );
}

#[test]
fn m_not_dividing_n_uses_structured_top_block() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (n, m) in [(5usize, 2usize), (7, 3), (5, 3), (7, 2)] {
        let mut done = 0;
        while done < 5 {
            let a = random_q(&mut rng, n, n);
            let c = random_q(&mut rng, m, n);
            let sys = ExactSystem {
                synthesis: Synthesis::Observer,
                a,
                io: c,
            };
            let poles = random_poles(&mut rng, n);
            let blocks: Vec<_> = poles.into_iter().map(PoleBlock::Real).collect();
            let Ok(placed) = place(&sys, &blocks) else {
                continue;
            };
            assert!(
                placed.max_pole_distance <= 1e-9,
                "n={n} m={m}: {:e}",
                placed.max_pole_distance
            );
            assert!(
                placed.charpoly_rel_error <= 1e-9,
                "n={n} m={m}: {:e}",
                placed.charpoly_rel_error
            );
            done += 1;
        }
    }
}

#[test]
fn complex_pairs_with_two_outputs_and_controllers() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut done = 0;
    while done < 10 {
        let n = 6;
        let a = random_q(&mut rng, n, n);
        let b = random_q(&mut rng, n, 2);
        let sys = ExactSystem {
            synthesis: Synthesis::Controller,
            a,
            io: b,
        };
        let blocks = vec![
            PoleBlock::Pair {
                re: Rational::from((1, 2)),
                im: Rational::from((1, 4)),
            },
            PoleBlock::Real(Rational::from((-1, 3))),
            PoleBlock::Pair {
                re: Rational::from((-1, 5)),
                im: Rational::from((3, 5)),
            },
            PoleBlock::Real(Rational::from((1, 10))),
        ];
        let Ok(placed) = place(&sys, &blocks) else {
            continue;
        };
        assert_eq!(placed.gain.shape(), (2, 6));
        assert!(
            placed.max_pole_distance <= 1e-9,
            "{:e}",
            placed.max_pole_distance
        );
        assert!(
            placed.charpoly_rel_error <= 1e-9,
            "{:e}",
            placed.charpoly_rel_error
        );
        done += 1;
    }
}

#[test]
fn unobservable_pair_names_the_level() {
    // x2 never reaches y = x1: A = diag(1, 2), C = [1 0].
    let q = |v: i64| Rational::from(v);
    let sys = ExactSystem {
        synthesis: Synthesis::Observer,
        a: vec![vec![q(1), q(0)], vec![q(0), q(2)]],
        io: vec![vec![q(1), q(0)]],
    };
    let e = place(&sys, &[PoleBlock::Real(q(0)), PoleBlock::Real(q(0))]).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("not observable") && msg.contains("level 1"),
        "{msg}"
    );
    let _ = DMatrix::<f64>::zeros(1, 1);
}
