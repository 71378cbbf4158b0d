//! The fuzz targets of `fuzz/` on stable Rust: the same bodies
//! (`polesynth::fuzzing`), driven by
//!
//! 1. the committed corpus `fuzz/corpus/<target>/` (seeds and the inputs
//!    libFuzzer kept for new coverage, minimized with `cargo fuzz cmin`; an
//!    even sample of 300 per target, all with `POLESYNTH_FUZZ_CORPUS=all`)
//!    and every past finding in `fuzz/regressions/<target>/` — a finding
//!    becomes a regression test by dropping its file there;
//! 2. a bounded random run: byte-level mutations of the corpus (flip, insert,
//!    delete, duplicate a range, splice two inputs, insert a token) from a
//!    seeded ChaCha generator, for `POLESYNTH_FUZZ_SECS` seconds per target
//!    (default 2; `.ci/run` uses 13). The seed is printed and can be set
//!    with `POLESYNTH_FUZZ_SEED` to replay a failure.
//!
//! libFuzzer (`cargo +nightly fuzz run …`) is the real fuzzer; this harness
//! keeps its findings and a smoke run working on a stable-only machine.

use polesynth::fuzzing;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

type Target = fn(&[u8]);

const TARGETS: [(&str, Target); 3] = [
    ("expr_parser", fuzzing::expr_parser),
    ("spec_loader", fuzzing::spec_loader),
    ("engine_differential", fuzzing::engine_differential),
];

const TOKENS: &[&str] = &[
    "name = \"x\"\n",
    "synthesis = \"controller\"\n",
    "parameters = [\"h\", \"a\"]\n",
    "[values]\n",
    "[system]\n",
    "[[poles]]\n",
    "A = [[\"1\", \"h\"], [\"0\", \"1\"]]\n",
    "C = [[\"1\", \"0\"]]\n",
    "B = [[\"0\"], [\"h\"]]\n",
    "symbols = [\"p1\", \"p2\"]\n",
    "coefficients = [\"0\", \"1/4\"]\n",
    "values = [\"0.5\", [\"0.9\", \"0.1\"]]\n",
    "continuous = true\n",
    "discretization = \"euler\"\n",
    "step = \"h\"\n",
    "^1000",
    "^(-3)",
    "(",
    ")",
    "/0",
    "1e-400",
    "0.000001",
    "\"",
    "[",
    "]",
    "\u{00e9}",
    "\n",
];

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<(PathBuf, Vec<u8>)> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect();
    out.sort();
    out
}

fn run_one(name: &str, target: Target, what: &str, data: &[u8]) {
    let r = std::panic::catch_unwind(|| target(data));
    if let Err(e) = r {
        let msg = e
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-findings");
        let _ = std::fs::create_dir_all(&dir);
        let path = dir.join(format!("{name}-{}", data.len()));
        let _ = std::fs::write(&path, data);
        panic!(
            "{name}: {what} fails: {msg}\ninput saved to {}",
            path.display()
        );
    }
}

/// Corpus files replayed per target: an even sample of at most this many
/// (every file with `POLESYNTH_FUZZ_CORPUS=all`); past findings always.
const CORPUS_SAMPLE: usize = 300;

#[test]
fn corpus_and_past_findings_pass() {
    let all = std::env::var("POLESYNTH_FUZZ_CORPUS").is_ok_and(|v| v == "all");
    let mut count = 0;
    for (name, target) in TARGETS {
        let corpus = files(&fuzz_dir().join("corpus").join(name));
        let step = if all {
            1
        } else {
            corpus.len().div_ceil(CORPUS_SAMPLE).max(1)
        };
        let findings = files(&fuzz_dir().join("regressions").join(name));
        for (path, data) in corpus.iter().step_by(step).chain(&findings) {
            run_one(name, target, &path.display().to_string(), data);
            count += 1;
        }
    }
    // The seed corpus alone has the specs and the bad-spec corpus.
    assert!(count >= 60, "only {count} inputs found under fuzz/");
}

fn mutate(rng: &mut ChaCha8Rng, pool: &[Vec<u8>], base: &[u8]) -> Vec<u8> {
    let mut d = base.to_vec();
    for _ in 0..rng.gen_range(1..=4) {
        let len = d.len();
        match rng.gen_range(0..7) {
            0 if len > 0 => {
                let i = rng.gen_range(0..len);
                d[i] ^= 1 << rng.gen_range(0..8);
            }
            1 => {
                let i = rng.gen_range(0..=len);
                d.insert(i, rng.gen());
            }
            2 if len > 0 => {
                let i = rng.gen_range(0..len);
                let j = (i + rng.gen_range(1..=16)).min(len);
                d.drain(i..j);
            }
            3 if len > 0 => {
                let i = rng.gen_range(0..len);
                let j = (i + rng.gen_range(1..=32)).min(len);
                let chunk = d[i..j].to_vec();
                let at = rng.gen_range(0..=d.len());
                d.splice(at..at, chunk);
            }
            4 if !pool.is_empty() => {
                let other = &pool[rng.gen_range(0..pool.len())];
                let cut = rng.gen_range(0..=d.len());
                let from = rng.gen_range(0..=other.len());
                d.truncate(cut);
                d.extend_from_slice(&other[from..]);
            }
            5 => {
                let t = TOKENS[rng.gen_range(0..TOKENS.len())].as_bytes();
                let at = rng.gen_range(0..=len);
                d.splice(at..at, t.iter().copied());
            }
            _ => {
                let n = rng.gen_range(0..8);
                d.extend((0..n).map(|_| rng.gen::<u8>()));
            }
        }
    }
    d.truncate(1 << 16);
    d
}

#[test]
fn bounded_random_run() {
    let secs: f64 = std::env::var("POLESYNTH_FUZZ_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.0);
    let seed: u64 = std::env::var("POLESYNTH_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20261213);
    for (name, target) in TARGETS {
        let mut pool: Vec<Vec<u8>> = files(&fuzz_dir().join("corpus").join(name))
            .into_iter()
            .map(|(_, d)| d)
            .collect();
        if pool.is_empty() {
            pool.push(Vec::new());
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ name.len() as u64);
        let start = Instant::now();
        let mut execs = 0u64;
        while start.elapsed() < Duration::from_secs_f64(secs) {
            let base = pool[rng.gen_range(0..pool.len())].clone();
            let input = mutate(&mut rng, &pool, &base);
            run_one(name, target, &format!("a mutant (seed {seed})"), &input);
            execs += 1;
            // Keep some mutants as bases: deeper mutations over time.
            if rng.gen_ratio(1, 64) && pool.len() < 4096 {
                pool.push(input);
            }
        }
        println!(
            "{name}: {execs} executions in {:.1} s (seed {seed})",
            start.elapsed().as_secs_f64()
        );
        assert!(execs > 0);
    }
}
