// A validity condition (h ≠ 0) that vanishes on the declared envelope:
// refused by `polesynth generate` and by the macro, with the same message.
polesynth_macros::gains!(spec = "../../../../macros/tests/ui/specs/envelope_vanishes.toml");

fn main() {}
