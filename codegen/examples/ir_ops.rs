//! Operation counts of the expression IR per pole set, one JSON line each,
//! for the side-by-side comparison with SymPy's `cse`
//! (`bench/cse_ops.py`). Formula arithmetic only: the guards are extra
//! work SymPy's code does not do, and are reported separately.
//!
//!     cargo run --release --example ir_ops -- SPEC [POLESET] [--listing]
//!
//! `--listing` prints each program after its line (one operation a line).

use polesynth::derive::derive;
use polesynth::spec::Spec;
use std::path::Path;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let listing = args.iter().any(|a| a == "--listing");
    args.retain(|a| a != "--listing");
    let Some(path) = args.first() else {
        eprintln!("usage: ir_ops SPEC [POLESET] [--listing]");
        std::process::exit(2);
    };
    let spec = match Spec::load(Path::new(path)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    for (i, set) in spec.pole_sets.iter().enumerate() {
        if args.get(1).is_some_and(|n| *n != set.name) {
            continue;
        }
        let program = derive(&spec, i).map_err(|e| e.to_string()).and_then(|g| {
            polesynth::derive::lowering::program(&spec, &g).map_err(|e| e.to_string())
        });
        match program {
            Ok(p) => {
                let f = p.formula_counts();
                let g = p.guard_counts();
                println!(
                    "{{\"pole_set\":\"{}\",\"formula\":{{\"add\":{},\"sub\":{},\"mul\":{},\"div\":{},\"total\":{}}},\"guards\":{{\"arithmetic\":{},\"comparisons\":{}}}}}",
                    set.name,
                    f.add,
                    f.sub,
                    f.mul,
                    f.div,
                    f.arithmetic(),
                    g.arithmetic(),
                    g.cmp
                );
                if listing {
                    print!("{p}");
                }
            }
            Err(e) => {
                eprintln!("{}: {e}", set.name);
                std::process::exit(1);
            }
        }
    }
}
