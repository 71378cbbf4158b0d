//! The checked-in `generated/` is what `polesynth generate` produces now
//! (reviewers see formula changes as diffs), and the generated C and Rust
//! of the paper's channels are locked as insta snapshots (one per file).

use polesynth::cli::generate::{default_specs, render};
use polesynth::spec::Spec;
use std::path::Path;

/// Generation prints spec paths relative to the current directory, as the
/// CLI does when run from the repository root.
fn at_root() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    std::env::set_current_dir(root).unwrap();
}

#[test]
fn generated_directory_is_fresh() {
    at_root();
    let mut stale = Vec::new();
    for path in default_specs().unwrap() {
        let spec = Spec::load(&path).unwrap();
        for out in render(&spec, Path::new("generated")).unwrap() {
            if std::fs::read_to_string(&out.path).ok().as_deref() != Some(out.text.as_str()) {
                stale.push(out.path.display().to_string());
            }
        }
    }
    assert!(
        stale.is_empty(),
        "generated/ is stale, run `cargo run --release -- generate`: {stale:?}"
    );
}

#[test]
fn generated_code_of_the_paper_channels_is_locked() {
    at_root();
    for rel in ["specs/roll_yaw.toml", "specs/pitch.toml"] {
        let spec = Spec::load(Path::new(rel)).unwrap();
        for out in render(&spec, Path::new("generated")).unwrap() {
            let file = out.path.file_name().unwrap().to_string_lossy().into_owned();
            insta::assert_snapshot!(format!("emit__{}", file.replace('.', "_")), out.text);
        }
    }
}

#[test]
fn generation_is_deterministic() {
    at_root();
    let spec = Spec::load(Path::new("specs/roll_yaw.toml")).unwrap();
    let a = render(&spec, Path::new("generated")).unwrap();
    let b = render(&spec, Path::new("generated")).unwrap();
    assert_eq!(a, b);
}
