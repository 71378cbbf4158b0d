//! Shared by the tests that compile the checked-in generated C: the strict
//! warning flags and building a harness against `generated/c/`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The flags the generated C must compile under without a diagnostic.
pub const STRICT: &[&str] = &[
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wconversion",
    "-Wdouble-promotion",
    "-Wfloat-equal",
    "-Werror",
    "-O2",
    "-ffp-contract=off",
];

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Compiles `generated/c/{pitch,roll_yaw}.c` under [`STRICT`] (no output
/// at all allowed) and links them with the harness `source` into
/// `$CARGO_TARGET_TMPDIR/<name>/harness`.
pub fn build_harness(name: &str, source: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::create_dir_all(&dir).unwrap();
    let c_dir = root().join("generated").join("c");
    let mut objs = Vec::new();
    for unit in ["pitch", "roll_yaw"] {
        let obj = dir.join(format!("{unit}.o"));
        let out = Command::new("gcc")
            .args(STRICT)
            .arg("-c")
            .arg(c_dir.join(format!("{unit}.c")))
            .arg("-o")
            .arg(&obj)
            .output()
            .expect("gcc runs");
        assert!(
            out.status.success() && out.stderr.is_empty(),
            "generated {unit}.c does not compile cleanly:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        objs.push(obj);
    }
    let src = dir.join("harness.c");
    std::fs::write(&src, source).unwrap();
    let exe = dir.join("harness");
    let out = Command::new("gcc")
        .args(["-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Werror"])
        .arg("-I")
        .arg(&c_dir)
        .arg(&src)
        .args(&objs)
        .arg("-o")
        .arg(&exe)
        .output()
        .expect("gcc runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// Runs a harness built by [`build_harness`]: each call is written as one
/// line `index bits…` (hex), each answer read as `code bits…`.
pub fn run_harness(exe: &Path, calls: &[(usize, Vec<u64>)]) -> Vec<(i32, Vec<u64>)> {
    use std::io::Write;
    use std::process::Stdio;
    let mut input = String::new();
    for (k, args) in calls {
        input.push_str(&k.to_string());
        for a in args {
            input.push_str(&format!(" {a:x}"));
        }
        input.push('\n');
    }
    let mut child = Command::new(exe)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // Written from another thread: the harness answers while it reads, and
    // a full pipe would otherwise block both sides.
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let mut it = l.split_whitespace();
            let rc: i32 = it.next().unwrap().parse().unwrap();
            let bits = it.map(|b| u64::from_str_radix(b, 16).unwrap()).collect();
            (rc, bits)
        })
        .collect()
}
