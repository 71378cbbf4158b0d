// (A, C) is not observable for any parameter value.
polesynth_macros::gains!(spec = "../../../../macros/tests/ui/specs/unobservable.toml");

fn main() {}
