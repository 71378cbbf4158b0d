//! The hostile-input corpus `tests/bad_specs/`: every spec there must give
//! the exit code and message fragments stored beside it (`NAME.expect`:
//! `exit N`, then `contains TEXT` lines; `noline` / `nokey` where the error
//! concerns a key that is missing or a file that is not TOML), a
//! single-line error naming the file, its line (`FILE:N:`) and key
//! (``key `…` ``), no panic, in bounded time (5 s) and memory (1 GiB of
//! address space, set with `ulimit -v`; the peak resident size is measured
//! with `/usr/bin/time` where it exists and printed). `derive` must treat
//! the same files as well: exit 0, 1 or 2, never a panic, one-line errors.
//! Inputs too large to commit — a 50 MB file, nesting 10^5 deep — are
//! generated here.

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
    /// Peak resident set size in KiB, when `/usr/bin/time` is available.
    peak_kib: Option<u64>,
}

/// Runs `polesynth COMMAND SPEC` under a 1 GiB address-space limit.
fn run(command: &str, spec: &Path) -> Outcome {
    let bin = assert_cmd::cargo::cargo_bin("polesynth");
    let time = Path::new("/usr/bin/time");
    let report = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "peak-{}-{:?}.txt",
        std::process::id(),
        std::thread::current().id()
    ));
    let start = Instant::now();
    let mut cmd = Command::new("sh");
    cmd.arg("-c");
    if time.exists() {
        cmd.arg("ulimit -v 1048576; exec /usr/bin/time -f %M -o \"$3\" \"$0\" \"$1\" \"$2\"");
    } else {
        cmd.arg("ulimit -v 1048576; exec \"$0\" \"$1\" \"$2\"");
    }
    let out = cmd
        .arg(&bin)
        .arg(command)
        .arg(spec)
        .arg(&report)
        .output()
        .expect("runs");
    let elapsed = start.elapsed();
    let peak_kib = std::fs::read_to_string(&report)
        .ok()
        .and_then(|t| t.lines().last().and_then(|l| l.trim().parse().ok()));
    let _ = std::fs::remove_file(&report);
    Outcome {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        elapsed,
        peak_kib,
    }
}

/// Checks one spec under `place`; returns the peak RSS (KiB) if measured.
fn check(name: &str, spec: &Path, code: i32, contains: &[String]) -> Option<u64> {
    check_with(name, spec, code, contains, true, true)
}

fn check_with(
    name: &str,
    spec: &Path,
    code: i32,
    contains: &[String],
    line: bool,
    key: bool,
) -> Option<u64> {
    let o = run("place", spec);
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
    if line {
        let file_line = format!("{}:", spec.display());
        let after = o
            .stderr
            .split_once(&file_line)
            .map(|(_, r)| r)
            .unwrap_or("");
        assert!(
            after.starts_with(|c: char| c.is_ascii_digit()),
            "{name}: names no line: {}",
            o.stderr
        );
    }
    if key {
        assert!(
            o.stderr.contains("key `"),
            "{name}: names no key: {}",
            o.stderr
        );
    }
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
    if let Some(kib) = o.peak_kib {
        assert!(kib < 1 << 20, "{name}: peak RSS {kib} KiB");
    }
    o.peak_kib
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
    let mut peak: (u64, String) = (0, String::new());
    for name in &names {
        let spec = corpus().join(format!("{name}.toml"));
        let expect = std::fs::read_to_string(corpus().join(format!("{name}.expect")))
            .unwrap_or_else(|_| panic!("{name}.expect is missing"));
        let mut code = None;
        let mut contains = Vec::new();
        let (mut line, mut key) = (true, true);
        for l in expect.lines() {
            if let Some(c) = l.strip_prefix("exit ") {
                code = c.trim().parse::<i32>().ok();
            } else if let Some(t) = l.strip_prefix("contains ") {
                contains.push(t.to_string());
            } else if l.trim() == "noline" {
                line = false;
            } else if l.trim() == "nokey" {
                key = false;
            }
        }
        let code = code.expect("an exit line");
        if let Some(kib) = check_with(name, &spec, code, &contains, line, key) {
            if kib > peak.0 {
                peak = (kib, name.clone());
            }
        }
    }
    println!(
        "{} specs; peak RSS {} KiB ({})",
        names.len(),
        peak.0,
        peak.1
    );
}

#[test]
fn derive_refuses_the_corpus_cleanly() {
    // `derive` does not evaluate at [values], so a few specs are fine for
    // it (exit 0); every failure is one line naming the file, and fast.
    for e in std::fs::read_dir(corpus()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let o = run("derive", &p);
        let name = p.display();
        assert!(
            matches!(o.code, Some(0..=2)),
            "{name}: exit {:?}: {}",
            o.code,
            o.stderr
        );
        assert!(!o.stderr.contains("panicked"), "{name}: {}", o.stderr);
        if o.code != Some(0) {
            assert_eq!(
                o.stderr.trim_end().lines().count(),
                1,
                "{name}: {}",
                o.stderr
            );
            assert!(o.stderr.contains(&name.to_string()), "{name}: {}", o.stderr);
            assert!(o.stdout.is_empty(), "{name}: partial output");
        }
        assert!(
            o.elapsed < Duration::from_secs(5),
            "{name}: {:?}",
            o.elapsed
        );
    }
}

#[test]
fn a_pole_value_tower_on_the_command_line_is_refused() {
    let spec = generated(
        "set_tower.toml",
        b"name = \"s\"\nsynthesis = \"observer\"\nparameters = [\"h\"]\n[values]\nh = \"1/2\"\n\
          [system]\nA = [[\"1\", \"h\"], [\"0\", \"1\"]]\nC = [[\"1\", \"0\"]]\n\
          [[poles]]\nname = \"t\"\nsymbols = [\"p1\", \"p2\"]\n",
    );
    let bin = assert_cmd::cargo::cargo_bin("polesynth");
    let start = Instant::now();
    let out = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 1048576; exec \"$0\" place \"$1\" --set \"$2\" --set p2=0")
        .arg(&bin)
        .arg(&spec)
        .arg("p1=(((9^1000)^1000)^1000)^1000")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("--set p1="), "{err}");
    assert!(start.elapsed() < Duration::from_secs(5));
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
    let peak = check_with("huge", &p, 2, &[], false, false);
    println!("50 MB file: peak RSS {peak:?} KiB");

    let deep_toml = format!(
        "name = \"d\"\nx = {}{}\n",
        "[".repeat(100_000),
        "]".repeat(100_000)
    );
    let p = generated("deep_toml.toml", deep_toml.as_bytes());
    let peak = check_with("deep_toml", &p, 2, &[], true, false);
    println!("TOML nested 10^5 deep: peak RSS {peak:?} KiB");

    let deep_expr = format!(
        "name = \"d\"\nsynthesis = \"observer\"\nparameters = [\"h\"]\n[values]\nh = \"1\"\n[system]\nA = [[\"{}h{}\"]]\nC = [[\"1\"]]\n[[poles]]\nname = \"p\"\nvalues = [\"0\"]\n",
        "(".repeat(100_000),
        ")".repeat(100_000)
    );
    let p = generated("deep_expr.toml", deep_expr.as_bytes());
    check("deep_expr", &p, 2, &["system.A[0][0]".to_string()]);
}
