//! The paper's experiment (Zubov, Mikrin et al. 2014, table and figure)
//! through `polesynth::simulate`: the reference case at the shipped specs'
//! values (Ω = 0.00113 rad/s, h = 0.5 s, the paper's inertias and initial
//! state, estimates from zero).

use polesynth::simulate::{self, Arith, Channel, GainSource, Options, PlantKind, RigidBody, Trace};
use polesynth::spec::Spec;
use std::path::Path;

fn spec(name: &str) -> Spec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../specs")
        .join(name);
    Spec::load(&path).expect("shipped spec loads")
}

fn channels(poles: &str) -> Vec<Channel> {
    ["roll_yaw.toml", "pitch.toml"]
        .iter()
        .map(|s| Channel::from_spec(&spec(s), &[], poles, &[]).expect("channel"))
        .collect()
}

fn run(arith: Arith, plant: PlantKind, steps: usize) -> Trace {
    let opts = Options {
        arith,
        plant,
        steps,
        ..Options::default()
    };
    simulate::simulate(&channels("deadbeat"), &opts).expect("runs")
}

fn col(t: &Trace, name: &str) -> usize {
    t.column(name).expect("state present")
}

#[test]
fn exact_arithmetic_is_exactly_deadbeat() {
    let t = run(Arith::Exact, PlantKind::Linear, 12);
    for s in &t.steps {
        for (i, name) in t.state_names().iter().enumerate() {
            let zero_from = if name == "theta" || name == "theta_dot" {
                2
            } else {
                4
            };
            if s.k >= zero_from {
                // `error` is truth − estimate computed exactly over Q, then
                // rounded: a nonzero rational never rounds to 0 at these sizes.
                assert_eq!(s.error[i], 0.0, "{name} at step {}", s.k);
            } else if s.k == zero_from - 1 {
                // Not deadbeat earlier: the last transient step is nonzero.
                assert_ne!(s.error[i], 0.0, "{name} at step {}", s.k);
            }
        }
    }
}

#[test]
fn exact_gain_is_nilpotent_and_matches_place() {
    for ch in channels("deadbeat") {
        let rep = simulate::conditioning(&ch).expect("n ≤ 12");
        // (A + L C)^n = 0 exactly, and not before.
        assert_eq!(rep.nilpotent_at, Some(ch.states.len()), "{}", ch.name);
        // place's f64 gain agrees with the exact one to the relative accuracy
        // the placement verification certifies (its l4 is the worst, 1.5e-10).
        for (row_e, row_f) in ch.exact_gain.iter().zip(&ch.float_gain) {
            let e = polesynth::linalg::scalar::to_f64_nearest(&row_e[0]);
            assert!(
                (e - row_f[0]).abs() <= 1e-9 * e.abs().max(1.0),
                "{e} vs {}",
                row_f[0]
            );
        }
    }
}

#[test]
fn f64_reproduces_the_papers_step_eight_pattern() {
    let t = run(Arith::F64, PlantKind::Linear, 30);
    let (wx, wy, wz) = (col(&t, "omega_x"), col(&t, "omega_y"), col(&t, "theta_dot"));
    for s in &t.steps {
        if s.k >= 4 {
            assert!(
                s.error[wy].abs() < 1e-4,
                "ω_y at {}: {:e}",
                s.k,
                s.error[wy]
            );
        }
        if s.k >= 8 {
            assert!(
                s.error[wx].abs() < 1e-8,
                "ω_x at {}: {:e}",
                s.k,
                s.error[wx]
            );
        }
        if s.k >= 2 {
            assert!(s.error[wz].abs() < 1e-9, "ϑ̇ at {}: {:e}", s.k, s.error[wz]);
        }
    }
    // …and ω_x is NOT right before step 8: round-off of the first steps (where
    // x̂ is ~1e9) is flushed by (A + L C)^4 = 0 only n steps later. Measured
    // |error| at steps 4..7: 2.7e-3, 5.4e-3, 3.4e-3, 3.4e-4.
    for k in 4..8 {
        assert!(t.steps[k].error[wx].abs() > 1e-5, "ω_x at {k}");
    }
}

#[test]
fn f32_never_settles() {
    let t = run(Arith::F32, PlantKind::Linear, 200);
    let (wx, wy) = (col(&t, "omega_x"), col(&t, "omega_y"));
    // Gains ~6e9 in f32 (24-bit significand): the rounded closed loop is
    // no longer nilpotent (its eigenvalues have moduli 0.50 and 0.78), and
    // every step re-injects round-off of order ulp(γ) · ‖L‖ ≈ 7e-9 · 6e9 rad
    // in ψ. Over steps 100..200 the ω_x error stays far above the 5e-3 rad/s
    // being estimated (measured: max 3.3, median 0.45 rad/s).
    let tail = &t.steps[100..];
    let max_wx = tail.iter().map(|s| s.error[wx].abs()).fold(0.0, f64::max);
    let max_wy = tail.iter().map(|s| s.error[wy].abs()).fold(0.0, f64::max);
    assert!(max_wx > 0.1, "f32 ω_x tail {max_wx:e}");
    assert!(max_wy > 1e-4, "f32 ω_y tail {max_wy:e}");
    // And the transient is worse still: 1e5..1e6 rad/s at steps 4..8.
    assert!(t.steps[4..9].iter().all(|s| s.error[wx].abs() > 1e3));
}

#[test]
fn exact_gain_rounded_behaves_like_places_gain() {
    let opts = Options {
        arith: Arith::F64,
        steps: 20,
        gain: GainSource::Exact,
        ..Options::default()
    };
    let t = simulate::simulate(&channels("deadbeat"), &opts).unwrap();
    let wx = col(&t, "omega_x");
    assert!(t.steps[8..].iter().all(|s| s.error[wx].abs() < 1e-8));
}

#[test]
fn generated_gains_equal_places_gains_in_the_simulation() {
    // The shipped generated function and `place` give the same observer: the
    // f64 runs agree to the gains' own agreement.
    let mut chs = channels("deadbeat");
    let g = polesynth_generated::roll_yaw::deadbeat(77521.0, 274021.0, 238845.0, 0.00113, 0.5)
        .expect("generated gain");
    let from_place = chs[0].float_gain.clone();
    for (i, row) in g.iter().enumerate() {
        let rel = (row[0] - from_place[i][0]).abs() / from_place[i][0].abs().max(1.0);
        assert!(rel < 1e-9, "entry {i}: {} vs {}", row[0], from_place[i][0]);
        chs[0].float_gain[i][0] = row[0];
    }
    let opts = Options {
        steps: 20,
        ..Options::default()
    };
    let t = simulate::simulate(&chs, &opts).unwrap();
    let wx = col(&t, "omega_x");
    assert!(t.steps[8..].iter().all(|s| s.error[wx].abs() < 1e-8));
}

#[test]
fn nonlinear_plant_conserves_energy_and_inertial_momentum() {
    let mut body = RigidBody::paper(simulate::BodyParams::PAPER);
    let e0 = body.energy();
    let h0 = body.inertial_momentum();
    let n0 = h0.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut worst_e = 0.0f64;
    let mut worst_h = 0.0f64;
    let mut worst_vec = 0.0f64;
    // 2000 samples of 0.5 s (1000 s, ~1/6 orbit), 20 RK4 substeps each.
    for _ in 0..2000 {
        body.advance(0.5);
        worst_e = worst_e.max((body.energy() - e0).abs() / e0);
        let h = body.inertial_momentum();
        let n = h.iter().map(|x| x * x).sum::<f64>().sqrt();
        worst_h = worst_h.max((n - n0).abs() / n0);
        let d = h
            .iter()
            .zip(&h0)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        worst_vec = worst_vec.max(d / n0);
    }
    // Zero torque: both are invariants of the motion; RK4's truncation error
    // at |ω|τ ≈ 1e-4 rad per substep is ~1e-20, so what remains is round-off.
    eprintln!(
        "relative drift over 1000 s: energy {worst_e:e}, |H| {worst_h:e}, H vector {worst_vec:e}"
    );
    assert!(worst_e < 1e-10, "energy drift {worst_e:e}");
    assert!(worst_h < 1e-10, "|H| drift {worst_h:e}");
    // The inertial *vector* is constant only if the kinematics (5) and the
    // attitude sequence R_x(γ) R_y(ψ) R_z(ϑ − Ωt) are consistent with
    // Euler's equations — a check of the whole plant, not only of (4).
    assert!(worst_vec < 1e-10, "H vector drift {worst_vec:e}");
}

#[test]
fn nonlinear_plant_matches_the_linear_model_at_small_amplitude() {
    // At 1e-4 of the paper's initial state the body is linear to ~1e-5
    // relative. Over one sample it must follow the continuous linearized
    // model (11), x(h) = exp(h A_c) x(0) (the spec's a13, a24, a31, a42 with
    // the corrected sign of a24), much more closely than the spec's Euler
    // step x + h A_c x, which misses the O(h² A_c²) terms.
    let p = simulate::BodyParams::PAPER;
    let s = 1e-4;
    let mut body = RigidBody::from_paper_states(
        p,
        0.1 * s,
        0.005 * s,
        -0.1 * s,
        0.002 * s,
        0.1 * s,
        0.003 * s,
    );
    let x0 = [0.1 * s, 0.005 * s, -0.1 * s, 0.002 * s];
    body.advance(0.5);
    let a24 = (p.jz - p.jy) * p.omega / p.jx;
    let a42 = -(p.jz - p.jx) * p.omega / p.jy;
    let ac = [
        [0.0, 1.0, -p.omega, 0.0],
        [0.0, 0.0, 0.0, a24],
        [p.omega, 0.0, 0.0, 1.0],
        [0.0, a42, 0.0, 0.0],
    ];
    let apply = |v: &[f64; 4]| -> [f64; 4] {
        let mut o = [0.0; 4];
        for i in 0..4 {
            for j in 0..4 {
                o[i] += ac[i][j] * v[j];
            }
        }
        o
    };
    let h = 0.5;
    // exp(h A_c) x0 by its Taylor series (h‖A_c‖ ≤ 0.5: 20 terms are exact
    // to round-off).
    let mut term = x0;
    let mut exact = x0;
    for k in 1..20 {
        let t = apply(&term);
        for i in 0..4 {
            term[i] = t[i] * h / k as f64;
            exact[i] += term[i];
        }
    }
    let d = apply(&x0);
    let euler: Vec<f64> = (0..4).map(|i| x0[i] + h * d[i]).collect();
    let got = [
        body.state.gamma,
        body.state.omega[0],
        body.state.psi,
        body.state.omega[1],
    ];
    let scale = x0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let to_linear: Vec<f64> = (0..4).map(|i| got[i] - exact[i]).collect();
    let to_euler: Vec<f64> = (0..4).map(|i| got[i] - euler[i]).collect();
    eprintln!("body − exp(h A_c) x0: {to_linear:?}\nbody − Euler step: {to_euler:?}");
    for (i, d) in to_linear.iter().enumerate() {
        // What remains is second order in the amplitude, chiefly the pitch
        // coupling (ω_z + Ω) ψ = ϑ̇ ψ ≈ 3e-7 · 1e-5 rad/s in γ̇, times 0.5 s:
        // 1.5e-12, i.e. 1.5e-7 of the state's scale (measured).
        assert!(d.abs() < 1e-6 * scale, "state {i}: {d:e}");
    }
    // The Euler model is off by ~h²/2 |A_c² x0| in the angles (4e-11 here):
    // this is the mismatch the deadbeat gains amplify on the real body.
    assert!(to_euler[0].abs() > 1e-6 * scale && to_euler[2].abs() > 1e-6 * scale);
}

#[test]
fn linear_observer_does_not_reach_the_papers_accuracy_on_the_nonlinear_plant() {
    // Even in exact arithmetic (so no round-off at all): the model mismatch
    // (nonlinearity and the Euler discretization, seen through gains ~1e10)
    // leaves rate errors of the size of the rates themselves.
    for arith in [Arith::Exact, Arith::F64] {
        let t = run(arith, PlantKind::Nonlinear, 20);
        let (wx, wy, wz) = (col(&t, "omega_x"), col(&t, "omega_y"), col(&t, "theta_dot"));
        let last = &t.steps[20];
        assert!(
            last.error[wx].abs() > 1e-3,
            "{arith:?} ω_x {:e}",
            last.error[wx]
        );
        assert!(
            last.error[wy].abs() > 1e-3,
            "{arith:?} ω_y {:e}",
            last.error[wy]
        );
        // Pitch is a double integrator in both models up to the coupling with
        // the roll/yaw motion: small but not the paper's 0.0000.
        assert!(
            last.error[wz].abs() < 1e-5,
            "{arith:?} ϑ̇ {:e}",
            last.error[wz]
        );
    }
}

#[test]
fn deadbeat_is_not_usable_with_a_noisy_sensor() {
    let chs = channels("deadbeat");
    let rep = simulate::conditioning(&chs[0]).expect("n ≤ 12");
    let g = rep.noise_gain.expect("stable");
    let wx = 1; // (gamma, omega_x, psi, omega_y)
                // σ = 1e-3 rad, the spec's [noise] measurement std.
    let sigma = 1e-3;
    // ω_x error std per the exact Lyapunov solution: 3.27e4 rad/s for
    // σ = 1e-3 rad — six orders above the 5e-3 rad/s being estimated.
    assert!(g[wx] * sigma > 1e4, "{:e}", g[wx] * sigma);
    assert!(rep.gain_norm > 1e9);
    assert!(rep.peak > 1e10);
}

#[test]
fn plots_are_written_for_a_short_run() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("simulate-plots");
    std::fs::create_dir_all(&dir).unwrap();
    let runs: Vec<(String, Trace)> = [Arith::F64, Arith::F32, Arith::Exact]
        .iter()
        .map(|&a| (a.as_str().to_string(), run(a, PlantKind::Linear, 6)))
        .collect();
    let refs: Vec<(String, &Trace)> = runs.iter().map(|(l, t)| (l.clone(), t)).collect();
    for name in ["short.svg", "short.png"] {
        let path = dir.join(name);
        let _ = std::fs::remove_file(&path);
        let states = refs[0].1.state_names();
        simulate::plot::write_figure(&path, "test", &refs, &states).expect("plot written");
        let len = std::fs::metadata(&path).expect("exists").len();
        assert!(len > 1000, "{name}: {len} bytes");
    }
    let svg = std::fs::read_to_string(dir.join("short.svg")).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains("step k"),
        "axis labels as text"
    );
    let png = std::fs::read(dir.join("short.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // No temporary file left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());
}
