//! `polesynth_macros::gains!` expands to the same functions as the
//! checked-in `polesynth-generated` crate: for every spec in `specs/`, every
//! function (f64 and f32) returns bit-identical gains, and the same error
//! codes, at 1,000 random points — mostly near the spec's values, some at
//! degenerate or non-finite inputs so that every guard is exercised.

use polesynth_generated as generated;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

// Paths are relative to this package (`tests/`). `roll_yaw` gets its own
// `GainError` (the default), `pitch` shares the generated crate's.
polesynth_macros::gains!(spec = "../specs/roll_yaw.toml");
polesynth_macros::gains!(
    spec = "../specs/pitch.toml",
    error = ::polesynth_generated::GainError
);
polesynth_macros::gains!(
    spec = "../specs/altitude_loop.toml",
    error = ::polesynth_generated::GainError
);

const POINTS: usize = 1000;

/// A parameter near `nominal`: a random factor in [1/4, 4], sometimes
/// negated; with small probability 0, a tie with `tie`, or non-finite.
fn param(rng: &mut ChaCha8Rng, nominal: f64, tie: Option<f64>) -> f64 {
    match rng.gen_range(0..100) {
        0 => 0.0,
        1 => f64::NAN,
        2 => f64::INFINITY,
        3 if tie.is_some() => tie.unwrap_or(0.0),
        4 => -nominal,
        _ => nominal * 4f64.powf(rng.gen_range(-1.0..1.0)),
    }
}

/// A pole or polynomial coefficient in [-1, 1], sometimes repeated.
fn pole(rng: &mut ChaCha8Rng, previous: f64) -> f64 {
    match rng.gen_range(0..50) {
        0 => previous,
        1 => f64::NAN,
        _ => rng.gen_range(-1.0..1.0),
    }
}

/// Bits of a result: the gain entries' bit patterns, or the error code.
fn bits64<const R: usize, const C: usize, E>(
    r: Result<[[f64; C]; R], E>,
    code: impl Fn(E) -> i32,
) -> Result<Vec<u64>, i32> {
    r.map(|g| g.iter().flatten().map(|x| x.to_bits()).collect())
        .map_err(code)
}

fn bits32<const R: usize, const C: usize, E>(
    r: Result<[[f32; C]; R], E>,
    code: impl Fn(E) -> i32,
) -> Result<Vec<u32>, i32> {
    r.map(|g| g.iter().flatten().map(|x| x.to_bits()).collect())
        .map_err(code)
}

#[test]
fn roll_yaw_macro_matches_generated() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut outcomes = [0usize; 2]; // [ok, err] over all calls
    for _ in 0..POINTS {
        let jx = param(&mut rng, 77521.0, None);
        let jy = param(&mut rng, 274021.0, Some(jx));
        let jz = param(&mut rng, 238845.0, Some(jx));
        let om = param(&mut rng, 0.00113, None);
        let h = param(&mut rng, 0.5, None);
        let mut p = [0.0; 4];
        for k in 0..4 {
            p[k] = pole(&mut rng, if k > 0 { p[k - 1] } else { 0.0 });
        }
        let [p1, p2, p3, p4] = p;
        let (f1, f2, f3, f4) = (p1 as f32, p2 as f32, p3 as f32, p4 as f32);
        let s = (jx as f32, jy as f32, jz as f32, om as f32, h as f32);
        let ours = |e: roll_yaw::GainError| e.code();
        let theirs = |e: generated::GainError| e.code();
        macro_rules! same {
            ($bits:ident, $f:ident ( $($a:expr),* )) => {{
                let a = $bits(roll_yaw::$f($($a),*), ours);
                let b = $bits(generated::roll_yaw::$f($($a),*), theirs);
                assert_eq!(a, b, "{} at {:?}", stringify!($f), ($($a),*));
                a.is_ok()
            }};
        }
        for ok in [
            same!(bits64, deadbeat(jx, jy, jz, om, h)),
            same!(bits64, smooth(jx, jy, jz, om, h)),
            same!(bits64, tunable(jx, jy, jz, om, h, p1, p2, p3, p4)),
            same!(bits64, charpoly(jx, jy, jz, om, h, p1, p2, p3, p4)),
            same!(bits32, deadbeat_f32(s.0, s.1, s.2, s.3, s.4)),
            same!(bits32, smooth_f32(s.0, s.1, s.2, s.3, s.4)),
            same!(bits32, tunable_f32(s.0, s.1, s.2, s.3, s.4, f1, f2, f3, f4)),
            same!(
                bits32,
                charpoly_f32(s.0, s.1, s.2, s.3, s.4, f1, f2, f3, f4)
            ),
        ] {
            outcomes[usize::from(!ok)] += 1;
        }
    }
    // Both branches were exercised substantially.
    assert!(outcomes[0] > 4000 && outcomes[1] > 200, "{outcomes:?}");
}

#[test]
fn pitch_macro_matches_generated() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut outcomes = [0usize; 2];
    let code = |e: generated::GainError| e.code();
    for _ in 0..POINTS {
        let h = param(&mut rng, 0.5, None);
        let p1 = pole(&mut rng, 0.0);
        let p2 = pole(&mut rng, p1);
        let (hf, f1, f2) = (h as f32, p1 as f32, p2 as f32);
        // Same error type: compare the results themselves, not only codes.
        assert_eq!(
            pitch::deadbeat(h).map_err(code),
            generated::pitch::deadbeat(h).map_err(code)
        );
        for ok in [
            bits64(pitch::deadbeat(h), code) == bits64(generated::pitch::deadbeat(h), code),
            bits64(pitch::smooth(h), code) == bits64(generated::pitch::smooth(h), code),
            bits64(pitch::tunable(h, p1, p2), code)
                == bits64(generated::pitch::tunable(h, p1, p2), code),
            bits32(pitch::deadbeat_f32(hf), code)
                == bits32(generated::pitch::deadbeat_f32(hf), code),
            bits32(pitch::smooth_f32(hf), code) == bits32(generated::pitch::smooth_f32(hf), code),
            bits32(pitch::tunable_f32(hf, f1, f2), code)
                == bits32(generated::pitch::tunable_f32(hf, f1, f2), code),
        ] {
            assert!(ok, "pitch differs at h={h}, p=({p1}, {p2})");
        }
        outcomes[usize::from(pitch::tunable(h, p1, p2).is_err())] += 1;
    }
    assert!(outcomes[0] > 800 && outcomes[1] > 10, "{outcomes:?}");
}

/// The altitude loop's observer and state-feedback gains (general and
/// fast paths, f64 and f32) and its control law: the same bits and codes.
#[test]
fn altitude_loop_matches_generated() {
    use generated::altitude_loop as g;
    let mut rng = ChaCha8Rng::seed_from_u64(30);
    let code = |e: generated::GainError| e.code();
    for _ in 0..POINTS {
        let h = param(&mut rng, 0.02, None);
        let hf = h as f32;
        macro_rules! same {
            ($($f:ident),*) => {$(
                assert!(
                    bits64(altitude_loop::$f(h), code) == bits64(g::$f(h), code),
                    "{} differs at h={h}", stringify!($f)
                );
            )*};
        }
        macro_rules! same32 {
            ($($f:ident),*) => {$(
                assert!(
                    bits32(altitude_loop::$f(hf), code) == bits32(g::$f(hf), code),
                    "{} differs at h={hf}", stringify!($f)
                );
            )*};
        }
        same!(
            deadbeat,
            deadbeat_envelope,
            smooth,
            smooth_envelope,
            control_deadbeat,
            control_deadbeat_envelope,
            control_smooth,
            control_smooth_envelope
        );
        same32!(
            deadbeat_f32,
            deadbeat_envelope_f32,
            smooth_f32,
            smooth_envelope_f32,
            control_deadbeat_f32,
            control_deadbeat_envelope_f32,
            control_smooth_f32,
            control_smooth_envelope_f32
        );
        let x = [pole(&mut rng, 0.5), pole(&mut rng, 0.5) * 10.0];
        let k = [param(&mut rng, -2500.0, None), param(&mut rng, -75.0, None)];
        let ours = altitude_loop::control_law(&x, &k).map(|u| u.map(f64::to_bits));
        let theirs = g::control_law(&x, &k).map(|u| u.map(f64::to_bits));
        assert!(
            ours.map_err(code) == theirs.map_err(code),
            "control_law differs at x={x:?}, K={k:?}"
        );
    }
}

/// Every spec in `specs/` is covered above.
#[test]
fn every_spec_is_compared() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs");
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert_eq!(names, ["altitude_loop.toml", "pitch.toml", "roll_yaw.toml"]);
}
