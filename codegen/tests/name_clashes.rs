//! The colliding-names corpus `tests/name_clashes/`: every spec there is
//! run through `polesynth generate`, and must either exit 2 with a
//! one-line error naming the file, line and key of the clash and the
//! fragments of its `.expect` file (`exit 2`, `contains TEXT`), writing
//! nothing, or (`compiles`) exit 0 with C that gcc compiles under the
//! strict flags and a Rust crate that rustc compiles with warnings denied.
//! Never exit 0 with code that does not compile.

use std::path::{Path, PathBuf};
use std::process::Command;

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/name_clashes")
}

fn tool(name: &str) -> bool {
    Command::new(name)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

fn compiles(name: &str, out: &Path) {
    for c in std::fs::read_dir(out.join("c")).unwrap() {
        let c = c.unwrap().path();
        if c.extension().is_none_or(|x| x != "c") {
            continue;
        }
        let o = Command::new("gcc")
            .args([
                "-std=c99",
                "-Wall",
                "-Wextra",
                "-Wpedantic",
                "-Wconversion",
                "-Wdouble-promotion",
                "-Werror",
                "-c",
            ])
            .arg(&c)
            .arg("-o")
            .arg(out.join("unit.o"))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}: gcc: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let o = Command::new("rustc")
        .args(["--edition", "2021", "--crate-type", "lib", "-D", "warnings"])
        .arg("--out-dir")
        .arg(out)
        .arg(out.join("src/lib.rs"))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{name}: rustc: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn every_clash_exits_2_at_its_key_or_compiles() {
    if !tool("gcc") || !tool("rustc") {
        assert!(
            std::env::var_os("POLESYNTH_REQUIRE_GCC").is_none(),
            "gcc and rustc are required"
        );
        eprintln!("note: gcc or rustc missing; name_clashes skipped");
        return;
    }
    let bin = assert_cmd::cargo::cargo_bin("polesynth");
    let mut names: Vec<String> = std::fs::read_dir(corpus())
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "toml").then(|| p.file_stem()?.to_str().map(String::from))?
        })
        .collect();
    names.sort();
    assert!(names.len() >= 15, "{} specs", names.len());
    for name in &names {
        let spec = corpus().join(format!("{name}.toml"));
        let expect = std::fs::read_to_string(corpus().join(format!("{name}.expect"))).unwrap();
        let out = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join("name_clashes")
            .join(name);
        let _ = std::fs::remove_dir_all(&out);
        let o = Command::new(&bin)
            .arg("generate")
            .arg(&spec)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        if expect.trim() == "compiles" {
            assert_eq!(o.status.code(), Some(0), "{name}: {err}");
            compiles(name, &out);
            continue;
        }
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        let file_line = format!("{}:", spec.display());
        let after = err.split_once(&file_line).map_or("", |(_, r)| r);
        assert!(
            after.starts_with(|c: char| c.is_ascii_digit()) && err.contains("key `"),
            "{name}: names no line and key: {err}"
        );
        for l in expect.lines() {
            if let Some(t) = l.strip_prefix("contains ") {
                assert!(err.contains(t), "{name}: expected `{t}` in: {err}");
            }
        }
        assert!(!out.exists(), "{name}: partial output");
    }
}
