// A is 2x3, not square.
polesynth_macros::gains!(spec = "../../../../macros/tests/ui/specs/non_square.toml");

fn main() {}
