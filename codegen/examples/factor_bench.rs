//! Times `Poly::factor` on the inputs of `bench/factor_vs_sympy.py`.
//!
//! ```text
//! cargo run --release --example factor_bench -- bench/factor_inputs.txt
//! ```
//! Input: one case per line, `name<TAB>v1,v2,…<TAB>polynomial`. Output: one
//! JSON object, case name → median seconds, run count, and the factors
//! found (text with multiplicity) so the script can compare them with
//! SymPy's.

use polesynth::algebra::{RationalFunction, Ring};
use std::time::Instant;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: factor_bench FILE");
        std::process::exit(2);
    };
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(1)
    });
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let fields: Vec<&str> = line.split('\t').collect();
        let [name, vars, poly] = fields[..] else {
            eprintln!("{path}:{}: expected name, variables, polynomial", n + 1);
            std::process::exit(2)
        };
        let vars: Vec<&str> = vars.split(',').collect();
        let parsed = Ring::new(&vars).and_then(|r| RationalFunction::parse(&r, poly));
        let Some(p) = parsed.ok().and_then(|f| f.to_poly()) else {
            eprintln!("{path}:{}: not a polynomial in {vars:?}", n + 1);
            std::process::exit(2)
        };
        let f = p.factor().unwrap_or_else(|e| {
            eprintln!("{path}:{}: {e}", n + 1);
            std::process::exit(1)
        });
        let mut times = Vec::new();
        let start = Instant::now();
        while times.len() < 5 || (start.elapsed().as_secs_f64() < 1.0 && times.len() < 1000) {
            let t = Instant::now();
            std::hint::black_box(p.factor().ok());
            times.push(t.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let factors: Vec<String> = f
            .factors
            .iter()
            .map(|(g, e)| format!("[\"{g}\", {e}]"))
            .collect();
        out.push(format!(
            "\"{name}\": {{\"median_s\": {:e}, \"runs\": {}, \"factors\": [{}]}}",
            times[times.len() / 2],
            times.len(),
            factors.join(", ")
        ));
    }
    println!("{{{}}}", out.join(", "));
}
