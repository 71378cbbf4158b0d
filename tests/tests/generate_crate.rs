//! `generate --out DIR` writes `DIR/Cargo.toml` beside `DIR/src/lib.rs`, so
//! that DIR builds with `cargo build` and nothing added: a `no_std` crate
//! without dependencies, named by the spec (or `[emit] crate`), a
//! workspace of its own (this test's DIR lies inside this workspace's
//! target directory, where a manifest without `[workspace]` would not
//! build). A manifest `generate` did not write is left alone.

use polesynth::cli::generate::run;
use polesynth::cli::{BudgetArgs, GenerateArgs};
use polesynth::spec::Language;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn generate(specs: &[&str], out: &Path, lang: Vec<Language>) {
    let args = GenerateArgs {
        specs: specs.iter().map(|s| root().join(s)).collect(),
        out: Some(out.to_path_buf()),
        check: false,
        gappa: None,
        acsl: None,
        fpcore: None,
        lang,
        budget: BudgetArgs {
            max_terms: polesynth::derive::budget::DEFAULT_MAX_TERMS as u64,
            timeout: None,
        },
    };
    let mut log = String::new();
    run(&args, &mut log).unwrap_or_else(|e| panic!("generate: {e}"));
}

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("generate_crate")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_crate_from_generate_out_builds_alone() {
    let dir = scratch("pitch");
    generate(&["specs/pitch.toml"], &dir, vec![]);
    let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    assert!(manifest.contains("name = \"pitch\""), "{manifest}");
    assert!(manifest.contains("[workspace]"), "{manifest}");
    let deps = manifest.split("[dependencies]").nth(1).unwrap();
    assert!(
        deps.lines()
            .take_while(|l| !l.starts_with('['))
            .all(|l| l.trim().is_empty() || l.starts_with('#')),
        "the crate has dependencies:\n{manifest}"
    );
    let lib = std::fs::read_to_string(dir.join("src").join("lib.rs")).unwrap();
    assert!(lib.contains("#![no_std]"));
    let out = Command::new(env!("CARGO"))
        .args(["build", "--offline", "--quiet"])
        .current_dir(&dir)
        .env("CARGO_TARGET_DIR", dir.join("target"))
        .env_remove("RUSTFLAGS")
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo build in {} failed:\n{}",
        dir.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let rlib = dir.join("target").join("debug").join("libpitch.rlib");
    assert!(rlib.exists(), "no {}", rlib.display());
}

#[test]
fn the_manifest_names_and_respects() {
    // Several specs without `[emit] crate`: the documented default name.
    let dir = scratch("two");
    generate(&["specs/pitch.toml", "specs/roll_yaw.toml"], &dir, vec![]);
    let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    assert!(
        manifest.contains("name = \"polesynth-gains\""),
        "{manifest}"
    );
    // A manifest of the user's is kept as it is.
    let own = "[package]\nname = \"mine\"\n";
    std::fs::write(dir.join("Cargo.toml"), own).unwrap();
    generate(&["specs/pitch.toml"], &dir, vec![]);
    assert_eq!(
        std::fs::read_to_string(dir.join("Cargo.toml")).unwrap(),
        own
    );
    // Without Rust there is no crate: no lib.rs, no manifest.
    let dir = scratch("matlab_only");
    generate(&["specs/pitch.toml"], &dir, vec![Language::Matlab]);
    assert!(!dir.join("Cargo.toml").exists());
    assert!(!dir.join("src").exists());
    assert!(dir.join("matlab").join("pitch_deadbeat.m").exists());
    assert!(!dir.join("c").exists());
}
