//! Op counts of the expression IR (formula arithmetic, guards excluded),
//! locked as ceilings so a regression in the CSE shows up. The code-emission
//! goals are noted beside the cases that have one (for the 6-state attitude
//! model the goal is 0.8× SymPy `cse`'s count: 31 and 100 by
//! `bench/cse_ops.py`); measured values are the ceilings.

use polesynth::derive::derive;
use polesynth::ir;
use polesynth::spec::Spec;
use std::path::Path;

fn program(spec: &str, set: &str) -> ir::Program {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(spec);
    let spec = Spec::load(&path).unwrap();
    let i = spec.pole_sets.iter().position(|s| s.name == set).unwrap();
    let g = derive(&spec, i).unwrap();
    polesynth::pipeline::program(&spec, &g).unwrap()
}

#[test]
fn op_counts_do_not_regress() {
    // (spec, pole set, ceiling, goal)
    // The roll/yaw ceilings include the run-time ordering of the condition
    // factor Jx + Jy − Jz as (max(Jx, Jy) − Jz) + min(Jx, Jy), which keeps it
    // accurate whichever inertia is larger (one subtraction more where
    // Jy − Jz is also needed elsewhere; max and min are comparisons).
    let cases: &[(&str, &str, usize, Option<usize>)] = &[
        ("specs/roll_yaw.toml", "deadbeat", 30, Some(30)),
        ("specs/roll_yaw.toml", "smooth", 32, None),
        ("specs/roll_yaw.toml", "tunable", 48, Some(60)),
        ("specs/roll_yaw.toml", "charpoly", 57, Some(60)),
        ("specs/pitch.toml", "deadbeat", 1, None),
        ("specs/pitch.toml", "tunable", 7, None),
        ("tests/data/roll_yaw_a.toml", "deadbeat", 20, Some(30)),
        ("tests/data/roll_yaw_a.toml", "tunable", 39, Some(60)),
        ("tests/data/attitude6.toml", "deadbeat", 21, Some(24)),
        ("tests/data/attitude6.toml", "tunable", 65, Some(80)),
    ];
    for &(spec, set, ceiling, goal) in cases {
        let p = program(spec, set);
        let n = p.formula_counts().arithmetic();
        println!(
            "{spec} {set}: formula {} | guards {} | goal {goal:?}",
            p.formula_counts(),
            p.guard_counts()
        );
        assert!(n <= ceiling, "{spec} {set}: {n} ops > {ceiling}\n{p}");
    }
}
