//! Criterion benchmarks of the rational-polynomial engine on the inputs of
//! `polesynth::algebra::bench_inputs` (the same ones `bench/sympy_compare.py`
//! gives SymPy), plus the coefficient-type measurement behind `Poly`'s
//! representation.
//!
//! `cargo bench -p polesynth --bench engine`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use polesynth::algebra::bench_inputs::{self, Prepared};
use rug::{Integer, Rational};
use std::collections::BTreeMap;

fn engine(c: &mut Criterion) {
    let mut group = c.benchmark_group("engine");
    group.sample_size(10);
    for case in bench_inputs::cases() {
        let prepared = case.prepare().expect("generated inputs parse");
        group.bench_function(&case.name, |b| b.iter(|| black_box(prepared.run())));
    }
    group.finish();
}

/// The same sparse product (accumulate into a map keyed by exponent
/// vector) with `Integer` and with `Rational` coefficients, on integer
/// polynomials: what canonical numerators and denominators are.
fn coefficients(c: &mut Criterion) {
    let case = bench_inputs::cases()
        .into_iter()
        .find(|c| c.name == "dense_4v_deg6")
        .expect("case exists");
    let Ok(Prepared::Gcd(a, b)) = case.prepare() else {
        panic!("gcd case")
    };
    let (ta, tb) = (a.terms(), b.terms());
    let int = |t: &[(Vec<u32>, Rational)]| -> Vec<(Vec<u32>, Integer)> {
        t.iter()
            .map(|(e, q)| (e.clone(), q.numer().clone()))
            .collect()
    };
    let (ia, ib) = (int(&ta), int(&tb));
    let mut group = c.benchmark_group("coefficients");
    group.sample_size(10);
    group.bench_function("product_integer", |bench| {
        bench.iter(|| {
            let mut acc: BTreeMap<Vec<u32>, Integer> = BTreeMap::new();
            for (ea, ca) in &ia {
                for (eb, cb) in &ib {
                    let e: Vec<u32> = ea.iter().zip(eb).map(|(x, y)| x + y).collect();
                    *acc.entry(e).or_default() += ca * cb;
                }
            }
            black_box(acc.len())
        })
    });
    group.bench_function("product_rational", |bench| {
        bench.iter(|| {
            let mut acc: BTreeMap<Vec<u32>, Rational> = BTreeMap::new();
            for (ea, ca) in &ta {
                for (eb, cb) in &tb {
                    let e: Vec<u32> = ea.iter().zip(eb).map(|(x, y)| x + y).collect();
                    *acc.entry(e).or_default() += Rational::from(ca * cb);
                }
            }
            black_box(acc.len())
        })
    });
    group.finish();
}

criterion_group!(benches, engine, coefficients);
criterion_main!(benches);
