// A pole outside the unit circle: `polesynth generate` refuses to write
// flight code for it, and so does the macro, with the same message.
polesynth_macros::gains!(spec = "../../../../macros/tests/ui/specs/unstable.toml");

fn main() {}
