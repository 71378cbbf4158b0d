//! Compile-time behaviour of `gains!`: a spec that derives compiles and runs,
//! and each error class is a `compile_error!` at the spec literal with the
//! spec's file:line: key message (`tests/ui/*.stderr`); the README's Rust
//! example compiles and runs as written (a pass case taken from README.md).
//!
//! trybuild builds the cases as a crate in `target/tests/trybuild/polesynth-macros`,
//! whose `CARGO_MANIFEST_DIR` the spec paths are relative to; the cases reach
//! the repository through `../../../../` (the default target directory; with
//! another target directory the test says so and skips).
//! Regenerate expectations with `TRYBUILD=overwrite cargo test -p polesynth-macros --test ui`.

/// Whether the target directory is the workspace's `target/` (the test
/// binary is `<target>/<profile>/deps/ui-…`), where the relative spec paths
/// of the cases resolve.
fn default_target_dir() -> bool {
    let exe = std::env::current_exe().ok();
    let target = exe.as_deref().and_then(|e| e.ancestors().nth(3));
    let expected = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target");
    match (
        target.map(std::fs::canonicalize),
        std::fs::canonicalize(expected),
    ) {
        (Some(Ok(t)), Ok(e)) => t == e,
        _ => false,
    }
}

/// The README's Rust example, written out as a pass case: the README's
/// first `rust` block exactly as printed, except that its spec path
/// (relative to the user's Cargo.toml) is made relative to the trybuild
/// crate's, like the other cases' paths.
fn readme_example() -> std::path::PathBuf {
    let manifest = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(manifest.join("../README.md")).unwrap();
    let (_, rest) = readme
        .split_once("```rust\n")
        .expect("the README has a rust block");
    let (block, _) = rest.split_once("```").unwrap();
    let spec = "spec = \"specs/pitch.toml\"";
    assert!(block.contains(spec), "the README example uses {spec}");
    assert!(
        block.contains("fn main()"),
        "the README example is a program"
    );
    let case = block.replace(spec, "spec = \"../../../../specs/pitch.toml\"");
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("readme_example.rs");
    std::fs::write(&path, case).unwrap();
    path
}

#[test]
fn ui() {
    if !default_target_dir() {
        eprintln!("skipped: the UI cases' spec paths assume the default target directory");
        return;
    }
    let t = trybuild::TestCases::new();
    t.pass("tests/ui/pass.rs");
    t.pass(readme_example());
    for case in [
        "unknown_symbol",
        "non_square",
        "unobservable",
        "bad_expr",
        "missing_file",
        "bad_args",
        "inline_errors",
        "unstable",
        "envelope_vanishes",
        "control_unstable",
    ] {
        t.compile_fail(format!("tests/ui/{case}.rs"));
    }
}
