//! Compile-time behaviour of `gains!`: a spec that derives compiles and runs,
//! and each error class is a `compile_error!` at the spec literal with the
//! spec's file:line: key message (`tests/ui/*.stderr`).
//!
//! trybuild builds the cases as a crate in `target/tests/trybuild/polesynth-macros`,
//! whose `CARGO_MANIFEST_DIR` the spec paths are relative to; the cases reach
//! the repository through `../../../../` (the default target directory).
//! Regenerate expectations with `TRYBUILD=overwrite cargo test -p polesynth-macros --test ui`.

#[test]
fn ui() {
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
