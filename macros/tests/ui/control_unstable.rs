// A [[control_poles]] set outside the unit circle: refused at its key by
// `polesynth generate` and by the macro alike, with the same message.
polesynth_macros::gains!(spec = "../../../../macros/tests/ui/specs/control_unstable.toml");

fn main() {}
