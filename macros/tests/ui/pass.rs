// The workspace's pitch spec (the trybuild crate lives in
// target/tests/trybuild/polesynth-macros, hence the path).
polesynth_macros::gains!(spec = "../../../../specs/pitch.toml");

fn main() {
    // Double integrator, h = 1/2: deadbeat L = [-2, -1/h].
    assert_eq!(pitch::deadbeat(0.5), Ok([[-2.0], [-2.0]]));
    assert_eq!(pitch::deadbeat_f32(0.5), Ok([[-2.0], [-2.0]]));
    let e: pitch::GainError = pitch::smooth(0.0).unwrap_err();
    assert_eq!(e.code(), -2);
    assert_eq!(pitch::tunable(f64::NAN, 0.1, 0.2), Err(pitch::GainError::NonFinite));
}
