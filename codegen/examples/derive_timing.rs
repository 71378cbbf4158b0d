//! In-process timing of `polesynth derive` for the side-by-side benchmark
//! against SymPy (`bench/derive_vs_sympy.py`): one JSON line per pole set
//! with the median and minimum over repeated derivations (parsing excluded).
//!
//!     cargo run --release --example derive_timing -- SPEC [POLESET] [--budget SECONDS]

use polesynth::derive;
use polesynth::spec::Spec;
use std::path::Path;
use std::time::{Duration, Instant};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let budget = args
        .iter()
        .position(|a| a == "--budget")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(1.0);
    let positional: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| !a.starts_with("--") && (*i == 0 || args[i - 1] != "--budget"))
        .map(|(_, a)| a)
        .collect();
    let Some(path) = positional.first() else {
        eprintln!("usage: derive_timing SPEC [POLESET] [--budget SECONDS]");
        std::process::exit(2);
    };
    let spec = match Spec::load(Path::new(path.as_str())) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    for (i, set) in spec.pole_sets.iter().enumerate() {
        if positional.get(1).is_some_and(|n| n.as_str() != set.name) {
            continue;
        }
        let mut times = Vec::new();
        let mut terms = 0;
        let start = Instant::now();
        while times.len() < 5
            || (start.elapsed() < Duration::from_secs_f64(budget) && times.len() < 1000)
        {
            let t = Instant::now();
            let g = match derive::derive(&spec, i) {
                Ok(g) => g,
                Err(e) => {
                    eprintln!("{}: {e}", set.name);
                    std::process::exit(1);
                }
            };
            times.push(t.elapsed().as_secs_f64());
            terms = g
                .gain
                .iter()
                .flatten()
                .map(derive::form::terms)
                .sum::<usize>();
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{{\"poleset\": \"{}\", \"median\": {:.9}, \"min\": {:.9}, \"runs\": {}, \"terms\": {}}}",
            set.name,
            times[times.len() / 2],
            times[0],
            times.len(),
            terms
        );
    }
}
