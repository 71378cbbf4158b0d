//! The hostile-input corpus `tests/bad_specs/`: every spec there must give
//! the exit code and message fragments stored beside it (`NAME.expect`:
//! `exit N`, then `contains TEXT` lines), a single-line error, no panic, in
//! bounded time (5 s) and memory (1 GiB of address space, set with
//! `ulimit -v`). Inputs too large to commit — a 50 MB file, nesting 10^5
//! deep — are generated here.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/bad_specs")
}

struct Outcome {
    code: Option<i32>,
    stderr: String,
    stdout: String,
    elapsed: Duration,
}

fn run_place(spec: &Path) -> Outcome {
    let bin = assert_cmd::cargo::cargo_bin("polesynth");
    let start = Instant::now();
    let out = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 1048576; exec \"$0\" place \"$1\"")
        .arg(&bin)
        .arg(spec)
        .output()
        .expect("runs");
    Outcome {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        elapsed: start.elapsed(),
    }
}

fn check(name: &str, spec: &Path, code: i32, contains: &[String]) {
    let o = run_place(spec);
    assert_eq!(
        o.code,
        Some(code),
        "{name}: exit {:?}: {}",
        o.code,
        o.stderr
    );
    assert!(!o.stderr.contains("panicked"), "{name}: {}", o.stderr);
    assert_eq!(
        o.stderr.trim_end().lines().count(),
        1,
        "{name}: one line: {}",
        o.stderr
    );
    assert!(o.stdout.is_empty(), "{name}: no partial output");
    assert!(
        o.stderr.contains(&spec.display().to_string()),
        "{name}: names the file: {}",
        o.stderr
    );
    for c in contains {
        assert!(
            o.stderr.contains(c.as_str()),
            "{name}: expected `{c}` in: {}",
            o.stderr
        );
    }
    assert!(
        o.elapsed < Duration::from_secs(5),
        "{name}: took {:?}",
        o.elapsed
    );
}

#[test]
fn every_corpus_spec_fails_as_expected() {
    let mut names: Vec<String> = std::fs::read_dir(corpus())
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "toml").then(|| p.file_stem()?.to_str().map(String::from))?
        })
        .collect();
    names.sort();
    assert!(names.len() >= 40, "the corpus has {} specs", names.len());
    for name in &names {
        let spec = corpus().join(format!("{name}.toml"));
        let expect = std::fs::read_to_string(corpus().join(format!("{name}.expect")))
            .unwrap_or_else(|_| panic!("{name}.expect is missing"));
        let mut code = None;
        let mut contains = Vec::new();
        for line in expect.lines() {
            if let Some(c) = line.strip_prefix("exit ") {
                code = c.trim().parse::<i32>().ok();
            } else if let Some(t) = line.strip_prefix("contains ") {
                contains.push(t.to_string());
            }
        }
        check(name, &spec, code.expect("an exit line"), &contains);
    }
}

fn generated(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bad-specs");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn huge_and_deeply_nested_inputs_are_refused_quickly() {
    let mut big = b"name = \"big\"\n".to_vec();
    big.resize(50 * 1024 * 1024, b'#');
    let p = generated("huge.toml", &big);
    check("huge", &p, 2, &[]);

    let deep_toml = format!(
        "name = \"d\"\nx = {}{}\n",
        "[".repeat(100_000),
        "]".repeat(100_000)
    );
    let p = generated("deep_toml.toml", deep_toml.as_bytes());
    check("deep_toml", &p, 2, &[]);

    let deep_expr = format!(
        "name = \"d\"\nsynthesis = \"observer\"\nparameters = [\"h\"]\n[values]\nh = \"1\"\n[system]\nA = [[\"{}h{}\"]]\nC = [[\"1\"]]\n[[poles]]\nname = \"p\"\nvalues = [\"0\"]\n",
        "(".repeat(100_000),
        ")".repeat(100_000)
    );
    let p = generated("deep_expr.toml", deep_expr.as_bytes());
    check("deep_expr", &p, 2, &["system.A[0][0]".to_string()]);
}
