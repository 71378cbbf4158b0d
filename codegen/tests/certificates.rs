//! Certificates over the envelope (docs/certificates.md): every function of
//! `specs/` is certified in f64 and f32; no error found by sampling and
//! local search (measured against exact rational evaluation at the binary
//! inputs) exceeds its bound; the ratio bound / worst found is printed and
//! asserted; conditions that meet the box fail with an exact point.

use assert_cmd::Command;
use polesynth::certify::{self, search, Format};
use polesynth::spec::Spec;
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Largest accepted bound / worst-found ratio: the target, 4, for every
/// function (measured 1.0–2.7 per entry, 1.0–2.4 normwise; the figures
/// are in docs/certificates.md).
const RATIO_CAP: f64 = 4.0;

#[test]
fn every_function_of_specs_is_certified_soundly_and_tightly() {
    for name in ["roll_yaw", "pitch"] {
        let spec = Spec::load(&repo().join(format!("specs/{name}.toml"))).unwrap();
        for (i, set) in spec.pole_sets.iter().enumerate() {
            let g = polesynth::derive::derive(&spec, i).unwrap();
            for d in certify::decide_conditions(&g, &spec.envelope) {
                assert!(
                    matches!(d, Some(certify::Decision::Margin { .. })),
                    "{name}/{}: {d:?}",
                    set.name
                );
            }
            let p = polesynth::derive::lowering::program(&spec, &g).unwrap();
            let c = certify::certify(&p, &spec.envelope)
                .unwrap_or_else(|| panic!("{name}/{}: no certificate", set.name));
            let bx = spec.envelope.box_of(&p.arguments).unwrap();
            for (fmt, b) in [(Format::Binary64, &c.f64), (Format::Binary32, &c.f32)] {
                let o = search::worst_error(&p, &bx, fmt, 1500, 7);
                let ratio = b.normwise / o.normwise;
                eprintln!(
                    "{name}_{} {}: normwise bound {:.3e}, worst found {:.3e}, ratio {ratio:.2} ({} points)",
                    set.name,
                    fmt.name(),
                    b.normwise,
                    o.normwise,
                    o.points
                );
                assert!(o.normwise <= b.normwise, "unsound normwise bound");
                assert!(o.normwise > 0.0 && ratio <= RATIO_CAP, "ratio {ratio}");
                for (k, (bound, found)) in b.entries.iter().zip(&o.entries).enumerate() {
                    if let Some(bound) = bound {
                        assert!(found <= bound, "entry {k}: {found} > {bound}");
                        if *found > 0.0 {
                            let ratio = bound / found;
                            eprintln!(
                                "    entry {k}: bound {bound:.3e}, worst found {found:.3e}, ratio {ratio:.2}"
                            );
                            assert!(ratio <= RATIO_CAP, "entry {k}: ratio {ratio}");
                        }
                    }
                }
            }
        }
    }
}

fn spec_file(name: &str, text: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("certificate-specs");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

/// The roll/yaw spec with its envelope replaced by `envelope`.
fn roll_yaw_with(envelope: &str) -> String {
    let text = std::fs::read_to_string(repo().join("specs/roll_yaw.toml")).unwrap();
    let cut = text.find("[envelope]").expect("the spec has an envelope");
    format!("{}[envelope]\n{envelope}\n", &text[..cut])
}

#[test]
fn a_flat_plate_inside_the_box_fails_with_an_exact_point() {
    // Jz reaches Jx + Jy inside the box: 70000 + 250000 = 320000.
    let path = spec_file(
        "flat_plate",
        &roll_yaw_with(
            "Jx = [\"70000\", \"80000\"]\nJy = [\"250000\", \"260000\"]\nJz = [\"300000\", \"330000\"]",
        ),
    );
    for cmd in ["derive", "generate"] {
        let mut c = Command::cargo_bin("polesynth").unwrap();
        c.current_dir(repo()).arg(cmd).arg(&path);
        if cmd == "generate" {
            c.arg("--out")
                .arg(Path::new(env!("CARGO_TARGET_TMPDIR")).join("flat-out"));
        }
        let out = c.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{cmd}: {err}");
        assert!(err.contains("Jx + Jy - Jz"), "{err}");
        assert!(err.contains("exact point"), "{err}");
        assert!(err.contains("key `envelope`"), "{err}");
        // The point is exact and on the condition: parse it back.
        let at = err.split("exact point ").nth(1).unwrap().trim();
        let mut v = std::collections::BTreeMap::new();
        for part in at.split(", ") {
            let (k, q) = part.split_once(" = ").unwrap();
            v.insert(k.to_string(), polesynth::spec::parse_constant(q).unwrap());
        }
        let (jx, jy, jz) = (&v["Jx"], &v["Jy"], &v["Jz"]);
        assert_eq!(rug::Rational::from(jx + jy), *jz, "{err}");
        assert!(*jz >= 300000 && *jz <= 330000);
    }
}

#[test]
fn derive_json_carries_the_accuracy_and_the_margins() {
    let out = Command::cargo_bin("polesynth")
        .unwrap()
        .current_dir(repo())
        .args(["derive", "specs/pitch.toml", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for set in ["deadbeat", "smooth", "tunable"] {
        let acc = &v["gains"][set]["accuracy"];
        for fmt in ["f64", "f32"] {
            let b = acc[fmt]["normwise"].as_f64().unwrap();
            assert!(
                b > 0.0 && b < if fmt == "f64" { 1e-12 } else { 1e-4 },
                "{set} {fmt}: {b}"
            );
            assert_eq!(acc[fmt]["entries"].as_array().unwrap().len(), 2);
        }
    }
    let h = &v["gains"]["deadbeat"]["condition_detail"][0]["envelope_margin"];
    // h ≥ 0.25 on the box: the margin is exact here.
    assert_eq!(h["lower_bound"].as_f64(), Some(0.25));
}
