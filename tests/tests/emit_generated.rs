//! Generation is deterministic: the same spec renders to the same bytes
//! twice in one process. (That the checked-in `generated/` is what
//! `polesynth generate` produces now is `generate --check`, run from the
//! repository root by `codegen/tests/report.rs`; reviewers see every change
//! of the generated code as a diff of the checked-in files.)

use polesynth::cli::generate::render;
use polesynth::spec::Spec;
use std::path::Path;

#[test]
fn generation_is_deterministic() {
    let spec_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/roll_yaw.toml");
    let spec = Spec::load(&spec_path).unwrap();
    let a = render(&spec, Path::new("generated")).unwrap();
    let b = render(&spec, Path::new("generated")).unwrap();
    assert_eq!(a, b);
}
