// The inline form reports spec errors at the offending token.
mod unknown_symbol {
    polesynth_macros::gains! {
        name: s,
        parameters: [h],
        A: [[1, h], [0, 1]],
        C: [[1, k]],
        poles: { deadbeat: [0, 0] },
    }
}

mod unobservable {
    polesynth_macros::gains! {
        name: s,
        parameters: [h],
        A: [[1, h], [0, 1]],
        C: [[0, 1]],
        poles: { deadbeat: [0, 0] },
    }
}

mod wrong_pole_count {
    polesynth_macros::gains! {
        name: s,
        parameters: [h],
        A: [[1, h], [0, 1]],
        C: [[1, 0]],
        poles: { deadbeat: [0, 0, 0] },
    }
}

fn main() {}
