//! Locked derived formulas: one snapshot per spec and pole set, in canonical
//! text form (expanded numerator over expanded denominator, then the
//! conditions). A change in the engine or the recursion shows up here as a
//! reviewable diff: `cargo insta review` (install with
//! `cargo install cargo-insta`).

use polesynth::derive;
use polesynth::spec::Spec;
use std::fmt::Write;
use std::path::Path;

const SPECS: &[&str] = &[
    "specs/roll_yaw.toml",
    "specs/pitch.toml",
    "tests/data/roll_yaw_a.toml",
    "tests/data/double_integrator.toml",
    "tests/data/chain3.toml",
    "tests/data/attitude6.toml",
    "tests/data/coupled4.toml",
    "tests/data/roll_yaw_named.toml",
];

fn canonical_text(spec: &Spec, g: &derive::DerivedGain) -> String {
    let sym = match spec.synthesis {
        polesynth::spec::Synthesis::Observer => "L",
        polesynth::spec::Synthesis::Controller => "K",
    };
    let mut s = String::new();
    writeln!(
        s,
        "# {} / {}: arguments ({})",
        spec.name,
        g.pole_set,
        g.arguments.join(", ")
    )
    .unwrap();
    for (i, row) in g.gain.iter().enumerate() {
        for (j, r) in row.iter().enumerate() {
            writeln!(s, "{sym}[{}][{}] = {r}", i + 1, j + 1).unwrap();
        }
    }
    for c in &g.conditions {
        let origin = if c.in_formula { "denominator" } else { "pivot" };
        writeln!(s, "condition: {} != 0 ({origin})", c.factor).unwrap();
    }
    s
}

#[test]
fn derived_formulas_are_locked() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for rel in SPECS {
        let spec = Spec::load(&root.join(rel)).unwrap();
        for set in 0..spec.pole_sets.len() {
            let g = derive::derive(&spec, set).unwrap();
            let name = format!("derive__{}__{}", spec.name, g.pole_set);
            insta::assert_snapshot!(name, canonical_text(&spec, &g));
        }
    }
}

/// The printed form `derive` and `report` show for each entry (the most
/// readable of expanded, factored and split forms), locked per spec and pole
/// set; every printed form parses back to the canonical rational function.
#[test]
fn printed_formulas_are_locked_and_parse_back_to_the_canonical_function() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for rel in SPECS {
        let spec = Spec::load(&root.join(rel)).unwrap();
        let sym = match spec.synthesis {
            polesynth::spec::Synthesis::Observer => "L",
            polesynth::spec::Synthesis::Controller => "K",
        };
        let mut all = String::new();
        for set in 0..spec.pole_sets.len() {
            let g = derive::derive(&spec, set).unwrap();
            let names: Vec<(String, polesynth::algebra::expr::Expr)> = spec
                .names
                .iter()
                .map(|n| (n.name.clone(), n.value.clone()))
                .collect();
            let named = derive::form::NamedForms::new(&g.ring, &names);
            writeln!(all, "# {} / {}", spec.name, g.pole_set).unwrap();
            for (i, row) in g.gain.iter().enumerate() {
                for (j, r) in row.iter().enumerate() {
                    for candidate in derive::form::candidates(r) {
                        let back = polesynth::algebra::RationalFunction::parse(&g.ring, &candidate)
                            .unwrap();
                        assert_eq!(&back, r, "{rel} {}: {candidate}", g.pole_set);
                    }
                    let (printed, ops) = match &named {
                        // In the spec's names where that reads better; the
                        // rewrite is checked exactly inside `rewrite`.
                        Some(n) => n.best(r),
                        None => derive::form::best(r),
                    };
                    writeln!(all, "{sym}[{}][{}] = {printed}   ({ops} ops)", i + 1, j + 1).unwrap();
                }
            }
        }
        insta::assert_snapshot!(format!("printed__{}", spec.name), all);
    }
}
