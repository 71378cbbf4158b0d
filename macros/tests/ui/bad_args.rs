// An argument other than `spec` and `error`.
polesynth_macros::gains!(spec = "specs/pitch.toml", specs = "x");

fn main() {}
