//! Honest but huge jobs: a derivation whose expressions
//! explode stops at `--timeout` or `--max-terms` with a one-line message and
//! exit 1, within bounded memory, printing nothing and writing nothing; and
//! progress is drawn on a terminal only.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

mod support;
use support::bin;

fn tmp(name: &str) -> PathBuf {
    support::scratch_dir("resource-bounds", name)
}

/// An n-state observer with a chain of `h` above the diagonal, couplings
/// `a*h` and `b*h` scattered below it, one output, and n symbolic poles:
/// 3 + n variables. n = 8 takes about a minute to derive in a debug build
/// (measured 71 s; its printed gain has ~10^5 terms); n = 10 far longer.
fn dense_spec(n: usize) -> String {
    let mut rows = Vec::new();
    for i in 0..n {
        let row: Vec<String> = (0..n)
            .map(|j| {
                let e = if i == j {
                    "1"
                } else if j == i + 1 {
                    "h"
                } else if (3 * i + 5 * j) % 7 == 0 {
                    "a*h"
                } else if (i * j) % 5 == 3 {
                    "b*h"
                } else {
                    "0"
                };
                format!("\"{e}\"")
            })
            .collect();
        rows.push(format!("  [{}],", row.join(", ")));
    }
    let c: Vec<&str> = (0..n)
        .map(|j| if j == 0 { "\"1\"" } else { "\"0\"" })
        .collect();
    let syms: Vec<String> = (1..=n).map(|k| format!("\"p{k}\"")).collect();
    format!(
        "name = \"dense{n}\"\nsynthesis = \"observer\"\nparameters = [\"a\", \"b\", \"h\"]\n\
         [system]\nA = [\n{}\n]\nC = [[{}]]\n[[poles]]\nname = \"tunable\"\nsymbols = [{}]\n",
        rows.join("\n"),
        c.join(", "),
        syms.join(", ")
    )
}

/// Runs the binary with 1 GiB of address space (the corpus' memory bound).
fn run_limited(args: &[&str]) -> (Output, Duration) {
    let start = Instant::now();
    let out = Command::new("sh")
        .arg("-c")
        .arg("ulimit -v 1048576; exec \"$@\"")
        .arg("sh")
        .arg(bin())
        .args(args)
        .output()
        .unwrap();
    (out, start.elapsed())
}

fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let bytes = std::fs::read(&p).unwrap();
                out.push((p, bytes));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn derive_stops_at_the_timeout_with_a_clear_message_and_no_output() {
    let d = tmp("derive-timeout");
    let spec = d.join("dense10.toml");
    std::fs::write(&spec, dense_spec(10)).unwrap();
    let (out, took) = run_limited(&["derive", spec.to_str().unwrap(), "--timeout", "2"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        out.stdout.is_empty(),
        "partial output: {:?}",
        out.stdout.len()
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("did not finish within 2 s (--timeout)"),
        "{err}"
    );
    assert!(
        err.contains("dense10.toml") && err.contains("tunable"),
        "{err}"
    );
    // The engine checks the clock about every millisecond of work; process
    // start and spec loading take milliseconds. 1.5 s of slack absorbs a
    // loaded CI machine; measured overshoot here: under 20 ms.
    assert!(took < Duration::from_millis(3500), "took {took:?}");
    assert!(took >= Duration::from_secs(2), "stopped early: {took:?}");
}

#[test]
fn generate_stops_at_the_timeout_and_leaves_the_output_directory_alone() {
    let d = tmp("generate-timeout");
    let out_dir = d.join("out");
    // Previous output of another spec, which must survive untouched.
    let pitch = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/pitch.toml");
    let (o, _) = run_limited(&[
        "generate",
        pitch.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = snapshot(&out_dir);
    // pitch's header, source, values header and module, the crate root
    // src/lib.rs and the crate's Cargo.toml.
    assert_eq!(before.len(), 6);
    assert!(before.iter().any(|(p, _)| p.ends_with("src/lib.rs")));
    let spec = d.join("dense10.toml");
    std::fs::write(&spec, dense_spec(10)).unwrap();
    let (o, took) = run_limited(&[
        "generate",
        pitch.to_str().unwrap(),
        spec.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--timeout",
        "1.5",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("dense10.toml: pole set `tunable`"), "{err}");
    assert!(err.contains("(--timeout)"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(o.stdout.is_empty());
    assert!(took < Duration::from_millis(3000), "took {took:?}");
    assert_eq!(snapshot(&out_dir), before, "the output directory changed");
}

#[test]
fn max_terms_stops_an_exploding_derivation_quickly() {
    let d = tmp("max-terms");
    let spec = d.join("dense8.toml");
    std::fs::write(&spec, dense_spec(8)).unwrap();
    let (out, took) = run_limited(&["derive", spec.to_str().unwrap(), "--max-terms", "2000"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("over the limit of 2000 (--max-terms)"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(out.stdout.is_empty());
    assert!(took < Duration::from_secs(10), "took {took:?}");

    // An entry that alone expands to ~1.7·10^8 terms: stopped by the
    // default limit? It would take minutes to reach it, so the timeout is
    // what bounds time; memory stays within the 1 GiB limit either way.
    let bomb = d.join("bomb.toml");
    std::fs::write(
        &bomb,
        "name = \"s\"\nsynthesis = \"observer\"\nparameters = [\"a\", \"b\", \"c\", \"d\"]\n\
         [system]\nA = [[\"1\", \"(a+b+c+d)^1000\"], [\"0\", \"1\"]]\nC = [[\"1\", \"0\"]]\n\
         [[poles]]\nname = \"t\"\nvalues = [\"0\", \"0\"]\n",
    )
    .unwrap();
    let (out, took) = run_limited(&["derive", bomb.to_str().unwrap(), "--timeout", "1"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("(--timeout)"), "{err}");
    assert!(took < Duration::from_millis(2500), "took {took:?}");
    let (out, _) = run_limited(&["derive", bomb.to_str().unwrap(), "--max-terms", "5000"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("(--max-terms)"), "{err}");
}

#[test]
fn budget_arguments_are_validated() {
    for bad in [
        ["--timeout", "0"],
        ["--timeout", "-1"],
        ["--timeout", "nan"],
        ["--max-terms", "0"],
    ] {
        let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/pitch.toml");
        let (out, _) = run_limited(&["derive", spec.to_str().unwrap(), bad[0], bad[1]]);
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
    }
}

#[test]
fn progress_is_silent_off_a_terminal_and_drawn_on_one() {
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/roll_yaw.toml");
    let (out, _) = run_limited(&["derive", spec.to_str().unwrap(), "--timeout", "60"]);
    assert!(out.status.success());
    assert!(
        out.stderr.is_empty(),
        "stderr off a terminal: {:?}",
        out.stderr
    );
    // On a pseudo-terminal (util-linux `script`, where available) the bar
    // is drawn; a slow enough job shows the spinner's message.
    if Command::new("script").arg("--version").output().is_err() {
        eprintln!("`script` not found: the terminal half is skipped");
        return;
    }
    let d = tmp("progress");
    let dense = d.join("dense10.toml");
    std::fs::write(&dense, dense_spec(10)).unwrap();
    let cmd = format!("{} derive {} --timeout 1", bin().display(), dense.display());
    let out = Command::new("script")
        .args(["-qec", &cmd, "/dev/null"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("deriving dense10/tunable"), "{text:?}");
    assert!(text.contains("(--timeout)"), "{text:?}");
}
