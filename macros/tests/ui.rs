//! Compile-time behaviour of `gains!`: a spec that derives compiles and runs,
//! and each error class is a `compile_error!` at the spec literal with the
//! spec's file:line: key message (`tests/ui/*.stderr`).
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

#[test]
fn ui() {
    if !default_target_dir() {
        eprintln!("skipped: the UI cases' spec paths assume the default target directory");
        return;
    }
    let t = trybuild::TestCases::new();
    t.pass("tests/ui/pass.rs");
    for case in [
        "unknown_symbol",
        "non_square",
        "unobservable",
        "bad_expr",
        "missing_file",
        "bad_args",
        "inline_errors",
    ] {
        t.compile_fail(format!("tests/ui/{case}.rs"));
    }
}
