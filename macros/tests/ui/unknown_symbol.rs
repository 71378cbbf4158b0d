// A matrix entry names a symbol that is not a parameter.
polesynth_macros::gains!(spec = "../../../../macros/tests/ui/specs/unknown_symbol.toml");

fn main() {}
