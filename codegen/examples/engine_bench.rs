//! Exports the engine benchmark inputs and times the engine on them, for
//! the side-by-side comparison with SymPy (`bench/sympy_compare.py`).
//!
//! ```text
//! cargo run --release --example engine_bench -- export bench/inputs.txt
//! cargo run --release --example engine_bench -- time bench/inputs.txt
//! ```
//! `time` prints one JSON object: case name → median seconds and run count
//! (at least five runs after a warm-up); `once` times a single run, for
//! cases that take minutes (the 7-variable gcd at total degree 7).

use polesynth::algebra::bench_inputs;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(mode), Some(path)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: engine_bench export|time|once FILE");
        std::process::exit(2);
    };
    match mode.as_str() {
        "export" => {
            if let Err(e) = std::fs::write(path, bench_inputs::write(&bench_inputs::cases())) {
                eprintln!("{path}: {e}");
                std::process::exit(1);
            }
        }
        "time" | "once" => {
            let once = mode == "once";
            let text = std::fs::read_to_string(path).unwrap_or_else(|e| {
                eprintln!("{path}: {e}");
                std::process::exit(1)
            });
            let cases = bench_inputs::read(&text).unwrap_or_else(|e| {
                eprintln!("{path}: {e}");
                std::process::exit(2)
            });
            let mut out = Vec::new();
            for c in &cases {
                let prepared = c.prepare().unwrap_or_else(|e| {
                    eprintln!("{path}: case {}: {e}", c.name);
                    std::process::exit(2)
                });
                if once {
                    // One run without a warm-up: for cases that take minutes.
                    let t = Instant::now();
                    std::hint::black_box(prepared.run());
                    out.push(format!(
                        "\"{}\": {{\"median_s\": {:e}, \"runs\": 1}}",
                        c.name,
                        t.elapsed().as_secs_f64()
                    ));
                    continue;
                }
                std::hint::black_box(prepared.run());
                let mut times = Vec::new();
                let start = Instant::now();
                while times.len() < 5 || (start.elapsed().as_secs_f64() < 1.0 && times.len() < 1000)
                {
                    let t = Instant::now();
                    std::hint::black_box(prepared.run());
                    times.push(t.elapsed().as_secs_f64());
                }
                times.sort_by(f64::total_cmp);
                out.push(format!(
                    "\"{}\": {{\"median_s\": {:e}, \"runs\": {}}}",
                    c.name,
                    times[times.len() / 2],
                    times.len()
                ));
            }
            println!("{{{}}}", out.join(", "));
        }
        m => {
            eprintln!("unknown mode `{m}`");
            std::process::exit(2);
        }
    }
}
