//! The paper's channels through the numeric placement: the figures the
//! paper and docs/design.md let us check exactly.

use polesynth::linalg::scalar::to_f64_nearest;
use polesynth::place::{numeric_poles, place, NumericPoles};
use polesynth::spec::Spec;
use polesynth::system::ExactSystem;
use rug::Rational;
use std::path::Path;

fn spec(name: &str) -> Spec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../specs")
        .join(name);
    Spec::load(&path).expect("shipped spec loads")
}

fn values(spec: &Spec, overrides: &[(&str, &str)]) -> Vec<(String, Rational)> {
    let o: Vec<(String, String)> = overrides
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    spec.parameters
        .iter()
        .cloned()
        .zip(spec.numeric_values(&o).expect("values"))
        .collect()
}

fn placed(spec: &Spec, values: &[(String, Rational)], set: &str) -> polesynth::place::Placement {
    let sys = ExactSystem::from_spec(spec, values).expect("evaluates");
    let (i, ps) = spec
        .pole_sets
        .iter()
        .enumerate()
        .find(|(_, p)| p.name == set)
        .expect("pole set");
    let NumericPoles::Poles(poles) = numeric_poles(ps, values, i).expect("poles") else {
        panic!("numeric pole set")
    };
    place(&sys, &poles).expect("places")
}

#[test]
fn roll_yaw_deadbeat_has_l1_minus_four_and_a_nilpotent_closed_loop() {
    let s = spec("roll_yaw.toml");
    for h in ["0.5", "1", "0.25"] {
        let v = values(&s, &[("h", h)]);
        let p = placed(&s, &v, "deadbeat");
        // trace(A + L C) = trace(A) + l1 = 4 + l1 must vanish: l1 = −4 exactly.
        let l1 = p.gain[(0, 0)];
        assert!((l1 + 4.0).abs() <= 1e-12, "h = {h}: l1 = {l1:.17}");
        // All coefficients of det(zI − A − L C) are zero for deadbeat; the f64
        // gain (entries near 1e10) taken exactly gets them within 1e-8.
        assert!(
            p.charpoly_abs_error <= 1e-8,
            "h = {h}: coefficient error {:e}",
            p.charpoly_abs_error
        );
        assert!(p.requested_charpoly.iter().all(|c| *c == 0));
        // The gains are large — like 1/(Ωh)^3 — which is why float32 cannot
        // hold this design (docs/design.md).
        assert!(p.gain.abs().max() > 1e8, "h = {h}");
    }
}

#[test]
fn roll_yaw_real_poles_are_placed() {
    let s = spec("roll_yaw.toml");
    let v = values(&s, &[]);
    let p = placed(&s, &v, "smooth");
    // l1 = Σ poles − trace A = 1.8 − 4.
    assert!((p.gain[(0, 0)] + 2.2).abs() <= 1e-12, "{}", p.gain[(0, 0)]);
    assert!(p.charpoly_rel_error <= 1e-8, "{:e}", p.charpoly_rel_error);
    // Distinct poles: the eigenvalues themselves are meaningful, but
    // conditioned by the 1e9 gain; 1e-4 is what f64 buys here.
    assert!(p.max_pole_distance <= 1e-4, "{:e}", p.max_pole_distance);
}

#[test]
fn roll_yaw_symbolic_poles_evaluate_through_set() {
    let s = spec("roll_yaw.toml");
    let mut v = values(&s, &[]);
    for (k, p) in ["p1", "p2", "p3", "p4"].iter().zip([3, 4, 5, 6]) {
        v.push((k.to_string(), Rational::from((p, 10))));
    }
    let tunable = placed(&s, &v, "tunable");
    let smooth = placed(&s, &v, "smooth");
    // Same poles, same (unique, m = 1) gain, same arithmetic.
    assert_eq!(tunable.gain, smooth.gain);
}

#[test]
fn pitch_deadbeat_is_minus_two_minus_one_over_h() {
    let s = spec("pitch.toml");
    for h in ["0.5", "0.1", "2", "1/3"] {
        let v = values(&s, &[("h", h)]);
        let p = placed(&s, &v, "deadbeat");
        let hq = v[0].1.clone();
        let want = [-2.0, to_f64_nearest(&(-Rational::from(1) / hq))];
        for (i, w) in want.iter().enumerate() {
            let got = p.gain[(i, 0)];
            assert!(
                // A handful of roundings in a two-level recursion.
                (got - w).abs() <= 4.0 * f64::EPSILON * w.abs(),
                "h = {h}: l{} = {got:.17}, want {w:.17}",
                i + 1
            );
        }
    }
}
