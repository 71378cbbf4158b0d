//! Time per call of the generated gain functions, C (gcc -O2, its own
//! translation unit, called through FFI; compiled by `build.rs`) and Rust
//! (`polesynth-generated`, another crate, so not inlined into the loop),
//! against the f64 matrix algorithm computing the same gain at the same
//! point, side by side in one run:
//!
//! * `matrix` — `polesynth::epp::decompose` with the nalgebra
//!   `FloatBackend` on the f64 matrices `place` builds (shifted `Aᵀ`, `Cᵀ`,
//!   shifted poles), prepared once outside the timed loop: the recursion
//!   alone, the matrix side at its most favourable;
//! * `place` — the whole `polesynth::place::place`, which adds the exact
//!   observability staircase and the exact/f64 verification (reference only).
//!
//! Guards are included in the generated functions (they always run).
//! Points: the spec's `[values]`; `tunable` at the poles 0.3, 0.4, 0.5, 0.6
//! (roll/yaw's `smooth` set). Results: `docs/performance.md`.
//!
//! `cargo bench -p polesynth-tests --bench gains`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;
use polesynth::epp::{self, PoleBlock};
use polesynth::linalg::float::FloatBackend;
use polesynth::linalg::q::to_f64;
use polesynth::linalg::q::transpose;
use polesynth::linalg::scalar::to_f64_nearest;
use polesynth::place::place;
use polesynth::spec::Spec;
use polesynth::system::ExactSystem;
use polesynth_generated::{pitch, roll_yaw};
use rug::Rational;
use std::os::raw::c_int;
use std::path::Path;

// Built by `build.rs` (which also puts its directory on the search path).
#[link(name = "polesynth_generated_c", kind = "static")]
extern "C" {
    fn roll_yaw_deadbeat(jx: f64, jy: f64, jz: f64, omega: f64, h: f64, gain: *mut f64) -> c_int;
    #[allow(clippy::too_many_arguments)]
    fn roll_yaw_tunable(
        jx: f64,
        jy: f64,
        jz: f64,
        omega: f64,
        h: f64,
        p1: f64,
        p2: f64,
        p3: f64,
        p4: f64,
        gain: *mut f64,
    ) -> c_int;
    fn pitch_deadbeat(h: f64, gain: *mut f64) -> c_int;
}

/// The spec's parameter values, exact.
fn spec_point(name: &str) -> (Spec, Vec<(String, Rational)>) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("specs")
        .join(format!("{name}.toml"));
    let spec = Spec::load(&path).unwrap();
    let values = spec.values.clone();
    (spec, values)
}

/// The f64 problem `place` hands to the decomposition: `(Aᵀ − sI, Cᵀ)` and
/// the poles shifted by `s = trace(A)/n`, the shift taken exactly.
struct Matrix {
    a0: DMatrix<f64>,
    b0: DMatrix<f64>,
    poles: Vec<PoleBlock<f64>>,
}

impl Matrix {
    fn new(sys: &ExactSystem, poles: &[Rational]) -> Matrix {
        let mut a0 = transpose(&sys.a);
        let n = a0.len();
        let mut trace = Rational::new();
        for (i, row) in a0.iter().enumerate() {
            trace += &row[i];
        }
        let shift = trace / Rational::from(n as u32);
        for (i, row) in a0.iter_mut().enumerate() {
            row[i] -= &shift;
        }
        Matrix {
            a0: to_f64(&a0),
            b0: to_f64(&transpose(&sys.io)),
            poles: poles
                .iter()
                .map(|p| PoleBlock::Real(to_f64_nearest(&Rational::from(p - &shift))))
                .collect(),
        }
    }

    /// `L` (n × 1), row-major.
    fn gain(&self) -> Vec<f64> {
        let mut be = FloatBackend::default();
        let dec = epp::decompose(&mut be, &self.a0, &self.b0, &self.poles).unwrap();
        dec.gain_t.iter().copied().collect()
    }
}

fn normwise(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

fn q(s: &str) -> Rational {
    s.parse::<Rational>().unwrap()
}

fn gains(c: &mut Criterion) {
    let (ry, ry_values) = spec_point("roll_yaw");
    let (pi, pi_values) = spec_point("pitch");
    let x: Vec<f64> = ry_values.iter().map(|(_, v)| to_f64_nearest(v)).collect();
    let h_pitch = to_f64_nearest(&pi_values[0].1);
    let ry_sys = ExactSystem::from_spec(&ry, &ry_values).unwrap();
    let pi_sys = ExactSystem::from_spec(&pi, &pi_values).unwrap();
    let tunable: Vec<Rational> = ["3/10", "2/5", "1/2", "3/5"].map(q).to_vec();
    let p: Vec<f64> = tunable.iter().map(to_f64_nearest).collect();
    let zeros = |n: usize| vec![Rational::new(); n];

    let cases: Vec<(&str, &ExactSystem, Vec<Rational>)> = vec![
        ("roll_yaw_deadbeat", &ry_sys, zeros(4)),
        ("roll_yaw_tunable", &ry_sys, tunable.clone()),
        ("pitch_deadbeat", &pi_sys, zeros(2)),
    ];

    let c_call = |name: &str| -> Vec<f64> {
        let mut g = [0.0f64; 4];
        // SAFETY: `g` holds at least ROWS*COLS doubles for every function.
        let rc = unsafe {
            match name {
                "roll_yaw_deadbeat" => {
                    roll_yaw_deadbeat(x[0], x[1], x[2], x[3], x[4], g.as_mut_ptr())
                }
                "roll_yaw_tunable" => roll_yaw_tunable(
                    x[0],
                    x[1],
                    x[2],
                    x[3],
                    x[4],
                    p[0],
                    p[1],
                    p[2],
                    p[3],
                    g.as_mut_ptr(),
                ),
                _ => pitch_deadbeat(h_pitch, g.as_mut_ptr()),
            }
        };
        assert_eq!(rc, 0);
        let n = if name.starts_with("pitch") { 2 } else { 4 };
        g[..n].to_vec()
    };

    let mut group = c.benchmark_group("gains");
    for (name, sys, poles) in &cases {
        let matrix = Matrix::new(sys, poles);
        let blocks: Vec<PoleBlock<Rational>> = poles.iter().cloned().map(PoleBlock::Real).collect();
        // The four compute the same gain (checked before timing).
        let placed: Vec<f64> = place(sys, &blocks).unwrap().gain.iter().copied().collect();
        let from_c = c_call(name);
        let from_rust: Vec<f64> = match *name {
            "roll_yaw_deadbeat" => roll_yaw::deadbeat(x[0], x[1], x[2], x[3], x[4])
                .unwrap()
                .iter()
                .flatten()
                .copied()
                .collect(),
            "roll_yaw_tunable" => {
                roll_yaw::tunable(x[0], x[1], x[2], x[3], x[4], p[0], p[1], p[2], p[3])
                    .unwrap()
                    .iter()
                    .flatten()
                    .copied()
                    .collect()
            }
            _ => pitch::deadbeat(h_pitch)
                .unwrap()
                .iter()
                .flatten()
                .copied()
                .collect(),
        };
        assert_eq!(from_c, from_rust, "{name}: C and Rust differ");
        assert!(normwise(&matrix.gain(), &placed) <= 1e-12, "{name}");
        assert!(normwise(&from_rust, &placed) <= 1e-9, "{name}");

        match *name {
            "roll_yaw_deadbeat" => {
                group.bench_function(format!("{name}/c"), |b| {
                    let mut g = [0.0f64; 4];
                    b.iter(|| {
                        let a = black_box(&x);
                        // SAFETY: `g` holds ROWS*COLS = 4 doubles.
                        let rc = unsafe {
                            roll_yaw_deadbeat(a[0], a[1], a[2], a[3], a[4], g.as_mut_ptr())
                        };
                        black_box((rc, &g));
                    })
                });
                group.bench_function(format!("{name}/rust"), |b| {
                    b.iter(|| {
                        let a = black_box(&x);
                        black_box(roll_yaw::deadbeat(a[0], a[1], a[2], a[3], a[4]))
                    })
                });
            }
            "roll_yaw_tunable" => {
                group.bench_function(format!("{name}/c"), |b| {
                    let mut g = [0.0f64; 4];
                    b.iter(|| {
                        let (a, s) = black_box((&x, &p));
                        // SAFETY: `g` holds ROWS*COLS = 4 doubles.
                        let rc = unsafe {
                            roll_yaw_tunable(
                                a[0],
                                a[1],
                                a[2],
                                a[3],
                                a[4],
                                s[0],
                                s[1],
                                s[2],
                                s[3],
                                g.as_mut_ptr(),
                            )
                        };
                        black_box((rc, &g));
                    })
                });
                group.bench_function(format!("{name}/rust"), |b| {
                    b.iter(|| {
                        let (a, s) = black_box((&x, &p));
                        black_box(roll_yaw::tunable(
                            a[0], a[1], a[2], a[3], a[4], s[0], s[1], s[2], s[3],
                        ))
                    })
                });
            }
            _ => {
                group.bench_function(format!("{name}/c"), |b| {
                    let mut g = [0.0f64; 2];
                    b.iter(|| {
                        let h = black_box(h_pitch);
                        // SAFETY: `g` holds ROWS*COLS = 2 doubles.
                        let rc = unsafe { pitch_deadbeat(h, g.as_mut_ptr()) };
                        black_box((rc, &g));
                    })
                });
                group.bench_function(format!("{name}/rust"), |b| {
                    b.iter(|| black_box(pitch::deadbeat(black_box(h_pitch))))
                });
            }
        }
        group.bench_function(format!("{name}/matrix"), |b| {
            b.iter(|| {
                let m = black_box(&matrix);
                let mut be = FloatBackend::default();
                black_box(epp::decompose(&mut be, &m.a0, &m.b0, &m.poles).map(|d| d.gain_t))
            })
        });
    }
    group.finish();

    // The whole `place` (exact staircase and verification included) is
    // orders of magnitude slower again; few samples suffice.
    let mut group = c.benchmark_group("place");
    group.sample_size(10);
    for (name, sys, poles) in &cases {
        let blocks: Vec<PoleBlock<Rational>> = poles.iter().cloned().map(PoleBlock::Real).collect();
        group.bench_function(*name, |b| {
            b.iter(|| black_box(place(black_box(sys), &blocks).map(|p| p.gain)))
        });
    }
    group.finish();
}

criterion_group!(benches, gains);
criterion_main!(benches);
