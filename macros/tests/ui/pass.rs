// The workspace's pitch spec (the trybuild crate lives in
// target/tests/trybuild/polesynth-macros, hence the path).
polesynth_macros::gains!(spec = "../../../../specs/pitch.toml");

fn main() {
    // Double integrator, h = 1/2: deadbeat L = [-2, -1/h].
    assert_eq!(pitch::deadbeat(0.5), Ok([[-2.0], [-2.0]]));
    assert_eq!(pitch::deadbeat_f32(0.5), Ok([[-2.0], [-2.0]]));
    let e: pitch::GainError = pitch::smooth(0.0).unwrap_err();
    assert_eq!(e.code(), -3);
    assert_eq!(pitch::tunable(f64::NAN, 0.1, 0.2), Err(pitch::GainError::NonFiniteInput));
    inline_agrees();
}

// The inline form: the same validation and derivation as a spec file.
mod inline {
    polesynth_macros::gains! {
        name: double_integrator,
        parameters: [h],
        A: [[1, h], [0, 1]],
        C: [[1, 0]],
        poles: {
            deadbeat: [0, 0],
            tunable: symbols[p1, p2],
        },
    }
}

fn inline_agrees() {
    let a = inline::double_integrator::tunable(0.5, 0.1, -0.3).unwrap();
    let b = pitch::tunable(0.5, 0.1, -0.3).unwrap();
    assert_eq!(a, b);
    assert_eq!(
        inline::double_integrator::tunable(0.0, 0.1, -0.3).map_err(|e| e.code()),
        pitch::tunable(0.0, 0.1, -0.3).map_err(|e| e.code())
    );
}
