//! Triage of an `engine_differential` fuzz finding: prints the decoded
//! expressions and times the steps of the target.
//! `cargo run --release --example fuzz_triage -- FILE`
use polesynth::algebra::{RationalFunction, Ring};
use std::time::Instant;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: fuzz_triage FILE");
        std::process::exit(2);
    };
    let data = std::fs::read(path).unwrap_or_default();
    let text = polesynth::fuzzing::describe_engine_input(&data);
    println!("{text}");
    let ring = Ring::new(&["x", "y", "z"]).unwrap_or_else(|e| panic!("{e}"));
    let mut exprs = text.lines().map(|l| l[5..].to_string());
    let (Some(a), Some(b)) = (exprs.next(), exprs.next()) else {
        return;
    };
    let t = Instant::now();
    let (Ok(f), Ok(g)) = (
        RationalFunction::parse(&ring, &a),
        RationalFunction::parse(&ring, &b),
    ) else {
        println!("not both functions");
        return;
    };
    println!("convert {:?}", t.elapsed());
    let steps: [(&str, &dyn Fn() -> Option<RationalFunction>); 4] = [
        ("f+g", &|| f.try_add(&g).ok()),
        ("f-g", &|| f.try_sub(&g).ok()),
        ("f*g", &|| f.try_mul(&g).ok()),
        ("f/g", &|| f.try_div(&g).ok()),
    ];
    for (what, op) in steps {
        let t = Instant::now();
        let Some(r) = op() else { continue };
        let op_time = t.elapsed();
        let t = Instant::now();
        let _ = polesynth::derive::form::best(&r);
        println!(
            "{what}: {op_time:?}; form::best {:?}; terms {}/{}",
            t.elapsed(),
            r.numer().nterms(),
            r.denom().nterms()
        );
    }
    let t = Instant::now();
    polesynth::fuzzing::engine_differential(&data);
    println!("whole target {:?}", t.elapsed());
}
