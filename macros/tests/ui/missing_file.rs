// The spec file does not exist (paths are relative to CARGO_MANIFEST_DIR).
polesynth_macros::gains!(spec = "specs/no_such_spec.toml");

fn main() {}
