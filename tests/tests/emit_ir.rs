//! Op counts of the expression IR for the shipped specs (recorded goals).

use polesynth::derive::derive;
use polesynth::ir;
use polesynth::spec::Spec;
use std::path::Path;

fn program(spec: &str, set: &str) -> ir::Program {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(spec);
    let spec = Spec::load(&path).unwrap();
    let i = spec.pole_sets.iter().position(|s| s.name == set).unwrap();
    let g = derive(&spec, i).unwrap();
    ir::build(&spec, &g).unwrap()
}

#[test]
fn dump() {
    for (s, set) in [
        ("specs/roll_yaw.toml", "deadbeat"),
        ("specs/roll_yaw.toml", "smooth"),
        ("specs/roll_yaw.toml", "tunable"),
        ("specs/roll_yaw.toml", "charpoly"),
        ("specs/pitch.toml", "deadbeat"),
        ("specs/pitch.toml", "tunable"),
        ("tests/data/attitude6.toml", "deadbeat"),
        ("tests/data/attitude6.toml", "tunable"),
    ] {
        let p = program(s, set);
        println!(
            "== {s} {set}: formula {} | guards {}",
            p.formula_counts(),
            p.guard_counts()
        );
        println!("{p}");
    }
}
