//! Two models of other physical systems than the paper's, through every
//! command, as a new user meets them: a reaction-wheel pitch axis with a
//! disturbance-torque state and a known wheel-torque input
//! (`tests/data/reaction_wheel.toml`), and a gyro-bias model
//! (`tests/data/gyro_bias.toml`). Also: complex pairs with one output
//! against eig(A + L C), the unstable-pole refusal, every state in the
//! simulator's outputs, known inputs in the simulation (the wheel's and the
//! paper's pitch torque).

use serde_json::Value;
use std::path::{Path, PathBuf};

mod support;
use support::{repo, run};

fn tmp(name: &str) -> PathBuf {
    support::scratch_file("other-models", name)
}

const WHEEL: &str = "tests/data/reaction_wheel.toml";
const GYRO: &str = "tests/data/gyro_bias.toml";

fn json(args: &[&str]) -> Value {
    let r = run(args);
    assert_eq!(r.code, 0, "{args:?}: {}", r.stderr);
    serde_json::from_str(&r.stdout).expect("JSON")
}

/// `place --json` spectra: every achieved eigenvalue of A + L C within
/// `tol` of its requested pole, for every pole set of the file.
fn assert_spectra(doc: &Value, tol: f64) {
    let gains = doc["gains"].as_object().expect("gains");
    assert!(!gains.is_empty());
    for (name, g) in gains {
        let got = g["spectrum"].as_array().unwrap();
        let want = g["requested"].as_array().unwrap();
        assert_eq!(got.len(), want.len());
        for (a, b) in got.iter().zip(want) {
            let d = ((a[0].as_f64().unwrap() - b[0].as_f64().unwrap()).powi(2)
                + (a[1].as_f64().unwrap() - b[1].as_f64().unwrap()).powi(2))
            .sqrt();
            assert!(d < tol, "{name}: {a} vs {b}");
        }
        // The exact characteristic polynomial of A + L C with the f64 gain.
        assert!(
            g["charpoly"]["rel_error"].as_f64().unwrap() < 1e-12,
            "{name}"
        );
    }
}

#[test]
fn place_every_pole_set_of_both_models() {
    // Deadbeat is judged by its coefficients (eigenvalues of a nilpotent
    // block move like the cube root of the round-off); the rest by the
    // spectrum: 1e-9 is far above the ~1e-13 distances measured and far
    // below any misplacement.
    for (spec, set) in [
        (
            WHEEL,
            &["--set", "p1=0.5", "--set", "p2=0.6", "--set", "p3=0.7"][..],
        ),
        (GYRO, &[][..]),
    ] {
        let mut args = vec!["place", spec, "--json"];
        args.extend_from_slice(set);
        let mut doc = json(&args);
        doc["gains"].as_object_mut().unwrap().remove("deadbeat");
        assert_spectra(&doc, 1e-9);
    }
}

#[test]
fn complex_pairs_with_one_output_are_placed_through_the_polynomial() {
    // values = ["0.6", ["0.7", "0.2"]]: 0.6 and 0.7 ± 0.2i in eig(A + L C).
    let doc = json(&["place", WHEEL, "--json", "--poles", "damped"]);
    let g = &doc["gains"]["damped"];
    let mut got: Vec<(f64, f64)> = g["spectrum"]
        .as_array()
        .unwrap()
        .iter()
        .map(|z| (z[0].as_f64().unwrap(), z[1].as_f64().unwrap()))
        .collect();
    got.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let want = [(0.6, 0.0), (0.7, -0.2), (0.7, 0.2)];
    for (a, b) in got.iter().zip(want) {
        assert!(
            (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9,
            "{got:?}"
        );
    }
    // The same spectrum as the pole set written as its polynomial.
    let by_values = json(&["place", GYRO, "--json", "--poles", "oscillatory"]);
    let by_coefficients = json(&["place", GYRO, "--json", "--poles", "by_polynomial"]);
    assert_eq!(
        by_values["gains"]["oscillatory"]["matrix"],
        by_coefficients["gains"]["by_polynomial"]["matrix"]
    );
    // derive gives the formula: at the spec's values, the f64 gain.
    let d = json(&["derive", GYRO, "--json"]);
    let m = d["gains"]["oscillatory"]["matrix"].as_array().unwrap();
    assert_eq!(m.len(), 3);
    assert!(d["gains"]["oscillatory"]["conditions"].as_array().is_some());
}

#[test]
fn simulate_shows_every_state_of_a_three_state_model() {
    // The spec has no [noise]: the verdict needs a sensor noise, given here.
    let r = run(&[
        "simulate", GYRO, "--poles", "smooth", "--steps", "40", "--noise", "1e-3",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for state in ["theta", "omega", "bias"] {
        assert!(
            r.stdout.contains(&format!("{state}: |error| < 5e-5")),
            "{state} missing:\n{}",
            r.stdout
        );
        assert!(r.stdout.contains(&format!(" {state} ")), "{}", r.stdout);
    }
    // The spec's [initial], not the paper's values.
    assert!(
        r.stdout
            .contains("theta = 0.01, omega = 0.002, bias = 0.0005"),
        "{}",
        r.stdout
    );
    // The verdict judges the bias too: its error std is far above its size.
    assert!(r.stdout.contains("NOT usable"), "{}", r.stdout);
    assert!(r.stdout.contains("bias error std"), "{}", r.stdout);
    // Deadbeat of a 3-state model: the settling note speaks of n = 3.
    let r = run(&["simulate", GYRO, "--steps", "8"]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(
        r.stdout.contains("(A + L C)^3 = 0 exactly (n = 3)"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains("only at step j + 4"), "{}", r.stdout);

    // JSON, CSV and plot hold every state.
    let csv = tmp("gyro.csv");
    let svg = tmp("gyro.svg");
    let v = json(&[
        "simulate",
        GYRO,
        "--steps",
        "5",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    let step = &v["steps"][5];
    for state in ["theta", "omega", "bias"] {
        assert!(step["error"][state].is_number(), "{step}");
    }
    let header = std::fs::read_to_string(&csv).unwrap();
    let header = header.lines().next().unwrap();
    assert!(
        header.contains("error_bias") && header.contains("true_omega"),
        "{header}"
    );
    let plot = std::fs::read_to_string(&svg).unwrap();
    for state in ["theta", "omega", "bias"] {
        assert!(plot.contains(state), "the plot has no panel for {state}");
    }
}

#[test]
fn known_inputs_drive_plant_and_observer_alike() {
    // Deadbeat in exact arithmetic: with the same input applied to both,
    // the error is exactly zero from step n = 3 whatever the input.
    let inputs = tmp("torque.csv");
    std::fs::write(&inputs, "T_w\n0.01\n-0.02\n0.005\n0.3\n0\n").unwrap();
    for extra in [
        vec!["--u", "T_w=0.01"],
        vec!["--inputs", inputs.to_str().unwrap()],
    ] {
        let mut args = vec!["simulate", WHEEL, "--arith", "exact", "--steps", "6"];
        args.extend(extra.iter().copied());
        let r = run(&args);
        assert_eq!(r.code, 0, "{}", r.stderr);
        for state in ["theta", "omega", "T_d"] {
            assert!(
                r.stdout.contains(&format!(
                    "{state}: |error| < 5e-5 (0.0000 at four decimals) from step 3"
                )),
                "{state}: {}",
                r.stdout
            );
            assert!(r.stdout.contains(&format!("{state}: |error| < 5e-5 (0.0000 at four decimals) from step 3; < 1e-8 from step 3; exactly 0 from step 3")), "{}", r.stdout);
        }
    }
    // The input moves the true state: the run differs from the free one.
    let free = json(&[
        "simulate", WHEEL, "--arith", "exact", "--steps", "4", "--json",
    ]);
    let driven = json(&[
        "simulate", WHEEL, "--arith", "exact", "--steps", "4", "--json", "--u", "T_w=0.5",
    ]);
    assert_ne!(
        free["steps"][4]["true"]["omega"],
        driven["steps"][4]["true"]["omega"]
    );
    // An input that no spec has is bad input.
    let r = run(&["simulate", WHEEL, "--u", "M_z=1"]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("no spec given has an input `M_z`"),
        "{}",
        r.stderr
    );
}

#[test]
fn the_pitch_channels_torque_enters_the_plant_through_b() {
    // specs/pitch.toml: B = (h^2/(2 Jz), h/Jz), h = 0.5, Jz = 238845. A
    // constant Mz adds, after k steps, k h Mz/Jz to theta_dot and
    // (k^2/2) h^2 Mz/Jz to theta (the double integrator's response to a
    // held torque), on top of the free run.
    let pitch = "specs/pitch.toml";
    let free = json(&[
        "simulate", pitch, "--arith", "exact", "--steps", "6", "--json",
    ]);
    let driven = json(&[
        "simulate", pitch, "--arith", "exact", "--steps", "6", "--json", "--u", "Mz=0.5",
    ]);
    let (h, jz, mz) = (0.5f64, 238845.0f64, 0.5f64);
    for k in 1..=6usize {
        let at = |v: &Value, s: &str| v["steps"][k]["true"][s].as_f64().unwrap();
        let kf = k as f64;
        let d_rate = at(&driven, "theta_dot") - at(&free, "theta_dot");
        let d_angle = at(&driven, "theta") - at(&free, "theta");
        // The runs are exact and printed rounded to f64: each printed value
        // is within 2^-53 relative of the exact one (|theta| < 0.2), so the
        // differences are within 5e-17 of the exact ones.
        assert!(
            (d_rate - kf * h * mz / jz).abs() < 5e-17,
            "step {k}: {d_rate:e}"
        );
        assert!(
            (d_angle - kf * kf / 2.0 * h * h * mz / jz).abs() < 5e-17,
            "step {k}: {d_angle:e}"
        );
    }
    // The observer is driven by the same torque: the deadbeat error is
    // exactly zero from step n = 2, with the input as without it.
    let r = run(&[
        "simulate", pitch, "--arith", "exact", "--steps", "6", "--u", "Mz=0.5",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for state in ["theta", "theta_dot"] {
        assert!(
            r.stdout.contains(&format!("{state}: |error| < 5e-5 (0.0000 at four decimals) from step 2; < 1e-8 from step 2; exactly 0 from step 2")),
            "{state}: {}",
            r.stdout
        );
    }
}

#[test]
fn specs_may_share_state_names() {
    // Both models have `theta` and `omega`: the output qualifies them.
    let v = json(&[
        "simulate",
        WHEEL,
        GYRO,
        "--steps",
        "2",
        "--json",
        "--x0",
        "gyro_bias.theta=0.5",
    ]);
    let truth = &v["steps"][0]["true"];
    assert_eq!(truth["gyro_bias.theta"], 0.5);
    assert_eq!(truth["reaction_wheel.theta"], 0.02);
    assert!(
        truth["T_d"].is_number() && truth["bias"].is_number(),
        "{truth}"
    );
}

#[test]
fn generate_refuses_unstable_poles_unless_allowed() {
    let text = std::fs::read_to_string(repo().join(GYRO)).unwrap();
    let unstable = text.replace(
        "name = \"smooth\"\nvalues = [\"0.8\", \"0.85\", \"0.9\"]",
        "name = \"smooth\"\nvalues = [\"0.8\", \"0.85\", \"1.2\"]",
    );
    assert_ne!(unstable, text);
    let spec = tmp("gyro_unstable.toml");
    std::fs::write(&spec, &unstable).unwrap();
    let out = tmp("unstable-out");
    let _ = std::fs::remove_dir_all(&out);
    let r = run(&[
        "generate",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let line = unstable
        .lines()
        .position(|l| l == "name = \"smooth\"")
        .unwrap();
    // The pole set's table header is the line before its name.
    assert!(
        r.stderr
            .contains(&format!("gyro_unstable.toml:{line}: key `poles[1]`")),
        "{}",
        r.stderr
    );
    assert!(r.stderr.contains("allow_unstable = true"), "{}", r.stderr);
    assert!(!out.exists(), "nothing written");
    // place and derive flag it and still succeed.
    let r = run(&["place", spec.to_str().unwrap()]);
    assert_eq!(r.code, 0);
    assert!(
        r.stdout
            .contains("WARNING: pole set `smooth` is not stable: 6/5"),
        "{}",
        r.stdout
    );
    let r = run(&["derive", spec.to_str().unwrap()]);
    assert!(r.stdout.contains("WARNING"), "{}", r.stdout);
    // A characteristic polynomial with a root outside: the exact Schur–Cohn test.
    let poly = unstable.replace(
        "coefficients = [\"-0.544\", \"1.96\", \"-2.4\"]",
        "coefficients = [\"-0.6\", \"2.35\", \"-2.8\"]",
    );
    let spec2 = tmp("gyro_unstable_poly.toml");
    std::fs::write(&spec2, poly.replace("\"1.2\"]", "\"0.9\"]")).unwrap();
    let r = run(&[
        "generate",
        spec2.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("key `poles[2]`") && r.stderr.contains("Schur–Cohn"),
        "{}",
        r.stderr
    );
    // allow_unstable = true: written.
    let allowed = unstable.replace(
        "name = \"smooth\"\n",
        "name = \"smooth\"\nallow_unstable = true\n",
    );
    std::fs::write(&spec, allowed).unwrap();
    let r = run(&[
        "generate",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(out.join("c/gyro_bias.c").exists());
}

#[test]
fn both_models_through_derive_report_and_generate() {
    for spec in [WHEEL, GYRO] {
        let r = run(&["derive", spec]);
        assert_eq!(r.code, 0, "{spec}: {}", r.stderr);
        let name = Path::new(spec).file_stem().unwrap().to_str().unwrap();
        let out = tmp(&format!("gen-{name}"));
        let r = run(&["generate", spec, "--out", out.to_str().unwrap()]);
        assert_eq!(r.code, 0, "{spec}: {}", r.stderr);
        for f in [
            format!("c/{name}.h"),
            format!("c/{name}.c"),
            format!("src/{name}.rs"),
        ] {
            assert!(out.join(&f).exists(), "{f}");
        }
        let rep = tmp(&format!("report-{name}"));
        let r = run(&["report", spec, "--out", rep.to_str().unwrap()]);
        assert_eq!(r.code, 0, "{spec}: {}", r.stderr);
        assert!(rep.join(format!("{name}.md")).exists());
    }
}

#[test]
fn an_unobservable_model_names_the_direction_in_state_names() {
    // A constant bias (tau → ∞): a rate and a bias that change together
    // change no attitude measurement, ever.
    let text = std::fs::read_to_string(repo().join(GYRO)).unwrap();
    let constant = text.replace("\"1 - h/tau\"", "\"1\"");
    assert_ne!(constant, text);
    let spec = tmp("gyro_constant_bias.toml");
    std::fs::write(&spec, constant).unwrap();
    for cmd in ["place", "derive", "simulate"] {
        let r = run(&[cmd, spec.to_str().unwrap()]);
        assert_eq!(r.code, 1, "{cmd}: {}", r.stderr);
        assert!(
            r.stderr
                .contains("cannot tell the states apart along the direction omega + bias"),
            "{cmd}: {}",
            r.stderr
        );
        // The decomposition's level is a detail, after the direction.
        assert!(r.stderr.contains("level 2"), "{cmd}: {}", r.stderr);
        assert_eq!(r.stderr.trim_end().lines().count(), 1, "{cmd}: one line");
    }
}

#[test]
fn the_rust_of_generate_out_compiles_as_a_crate_by_itself() {
    // DIR/src alone, with rustc (no Cargo.toml, no workspace): lib.rs holds
    // GainError and the modules; `?` turns a GainError into Box<dyn Error>.
    let out = tmp("standalone");
    let _ = std::fs::remove_dir_all(&out);
    let r = run(&["generate", GYRO, WHEEL, "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let lib = out.join("src/lib.rs");
    let text = std::fs::read_to_string(&lib).unwrap();
    assert!(text.contains("#![no_std]") && text.contains("pub mod gyro_bias;"));
    let rlib = out.join("libgains.rlib");
    let status = std::process::Command::new("rustc")
        .args([
            "--edition",
            "2021",
            "--crate-type",
            "rlib",
            "--crate-name",
            "gains",
            "-o",
        ])
        .arg(&rlib)
        .arg(&lib)
        .status()
        .expect("rustc runs");
    assert!(status.success(), "DIR/src does not compile by itself");
    let main = out.join("main.rs");
    std::fs::write(
        &main,
        "fn main() -> Result<(), Box<dyn std::error::Error>> {\n    \
         let l = gains::gyro_bias::smooth(0.1, 100.0)?;\n    \
         println!(\"{}\", l[0][0]);\n    \
         let e: Box<dyn std::error::Error> = gains::gyro_bias::smooth(f64::NAN, 1.0).unwrap_err().into();\n    \
         println!(\"{e}\");\n    Ok(())\n}\n",
    )
    .unwrap();
    let exe = out.join("main");
    let status = std::process::Command::new("rustc")
        .args(["--edition", "2021", "--extern"])
        .arg(format!("gains={}", rlib.display()))
        .arg("-o")
        .arg(&exe)
        .arg(&main)
        .status()
        .expect("rustc runs");
    assert!(
        status.success(),
        "the example does not compile against the crate"
    );
    let o = std::process::Command::new(&exe).output().unwrap();
    assert!(o.status.success());
    let stdout = String::from_utf8_lossy(&o.stdout);
    // L[0] of the smooth set is h/tau... exactly (h - 9/20 tau)/tau at h = 0.1, tau = 100.
    let first: f64 = stdout.lines().next().unwrap().parse().unwrap();
    assert!((first - (0.1 - 45.0) / 100.0).abs() < 1e-15, "{stdout}");
    assert!(stdout.contains("NaN or infinite"), "{stdout}");
}

/// `derive --json` carries the limits the text prints: for the gyro-bias
/// model, det O = h³/τ, so observability is lost as τ → ∞ and not as
/// τ → 0, and some gain entry grows like τ there; with two outputs
/// (`coupled4`) the loss is not checked (`null`).
#[test]
fn derive_json_carries_the_limits() {
    let d = json(&["derive", GYRO, "--json", "--poles", "deadbeat"]);
    let tau = &d["gains"]["deadbeat"]["limits"]["tau"];
    assert_eq!(tau["at_infinity"]["loses_pair"], true, "{tau}");
    assert_eq!(tau["at_zero"]["loses_pair"], false, "{tau}");
    let entries = tau["at_infinity"]["entries"].as_array().unwrap();
    assert_eq!(entries.len(), 3, "L is 3×1");
    assert!(entries.iter().any(|e| e.as_i64() == Some(1)), "{tau}");
    let text = run(&["derive", GYRO, "--poles", "deadbeat"]);
    assert!(text.stdout.contains("tau → ∞:"), "{}", text.stdout);
    assert!(
        text.stdout
            .contains("LOSES observability: det O ~ tau^-1 → 0"),
        "{}",
        text.stdout
    );
    let two = json(&[
        "derive",
        "tests/data/coupled4.toml",
        "--json",
        "--poles",
        "deadbeat",
    ]);
    let k = &two["gains"]["deadbeat"]["limits"]["k"];
    assert!(k["at_zero"]["loses_pair"].is_null(), "{k}");
    assert_eq!(
        k["at_zero"]["entries"].as_array().unwrap().len(),
        8,
        "L is 4×2"
    );
}
