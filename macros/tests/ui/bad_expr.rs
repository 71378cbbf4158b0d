// A matrix entry does not parse.
polesynth_macros::gains!(spec = "../../../../macros/tests/ui/specs/bad_expr.toml");

fn main() {}
