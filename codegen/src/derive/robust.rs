//! Robust pole sets (`robust = true`) in closed form.
//!
//! The eigenvector choice is made once, numerically, at the spec's
//! `[values]` ([`crate::place::place_robust`]) and frozen as rational
//! parameter vectors `z_i`. Over the field of the parameters the kernel
//! basis `N_i(θ)` of `[A₀(θ) − λ_i I, B₀(θ)]` is the same reduced row
//! echelon basis that `place` uses at the values, so
//! `V(θ) = [N_v,i(θ) z_i]`, `W(θ) = [N_w,i(θ) z_i]` and the gain
//! `X(θ) = W(θ) V(θ)⁻¹` is rational in the parameters, places the poles
//! wherever its conditions (the pivots of the kernels and of `V⁻¹`) hold,
//! and equals `place`'s exact robust gain at the values — checked here
//! before the formulas are returned.

use super::{DeriveError, RankLoss};
use crate::algebra::{Poly, RationalFunction, Ring};
use crate::epp::PoleBlock;
use crate::linalg::rational_function::ExactBackend;
use crate::linalg::Backend;
use crate::place::{self, NumericPoles};
use crate::spec::{Spec, Synthesis};
use crate::system::{ExactSystem, RationalFunctionSystem};
use rug::Rational;
use std::sync::Arc;

/// The robust gain of pole set `set_index` (explicit `values`, several
/// outputs or inputs; the spec loader refused the rest) over `ring`, with
/// the pivots it divides by.
pub(super) fn gain(
    spec: &Spec,
    ring: &Arc<Ring>,
    poles: &[PoleBlock<RationalFunction>],
    set_index: usize,
) -> Result<(Vec<Vec<RationalFunction>>, Vec<Poly>), DeriveError> {
    let set = &spec.pole_sets[set_index];
    let key = format!("poles[{set_index}].robust");
    let fail = |message: String| DeriveError::Poles {
        key: key.clone(),
        message: format!("pole set `{}`: {message}", set.name),
    };
    let at_values = spec.numeric_values(&[]).map_err(|e| {
        fail(format!(
            "the robust choice is made at the spec's [values]: {}",
            e.message
        ))
    })?;
    let values: Vec<(String, Rational)> = spec
        .parameters
        .iter()
        .cloned()
        .zip(at_values.iter().cloned())
        .collect();
    let sys = ExactSystem::for_f64(spec, &values).map_err(|e| fail(e.message))?;
    let numeric =
        match place::numeric_poles(set, &values, set_index).map_err(|e| fail(e.message))? {
            NumericPoles::Poles(p) => p,
            _ => return Err(fail("robust = true needs explicit `values`".into())),
        };
    let placed = place::place_robust(&sys, &numeric).map_err(|e| fail(e.to_string()))?;

    let mut be = ExactBackend::new(ring);
    let field = RationalFunctionSystem::from_spec(spec, ring)?;
    let (a0, b0) = match field.synthesis {
        Synthesis::Controller => (field.a.clone(), field.io.clone()),
        Synthesis::Observer => (transpose(&field.a), transpose(&field.io)),
    };
    let n = a0.len();
    let m = b0.first().map_or(0, Vec::len);
    let zero = || RationalFunction::zero(ring);
    let mut v: Vec<Vec<RationalFunction>> = vec![Vec::with_capacity(n); n];
    let mut w: Vec<Vec<RationalFunction>> = vec![Vec::with_capacity(n); m];
    for ((pole, at), z) in poles.iter().zip(&numeric).zip(&placed.params) {
        let (pair, mat) = match pole {
            PoleBlock::Real(l) => {
                let shifted = shift(&a0, l)?;
                let mat = be.from_fn(n, n + m, &mut |r, c| {
                    if c < n {
                        shifted[r][c].clone()
                    } else {
                        b0[r][c - n].clone()
                    }
                });
                (false, mat)
            }
            PoleBlock::Pair { re, im } => {
                // The numeric side takes |im|: the same sign here.
                let negative = matches!(at, PoleBlock::Pair { im, .. } if *im < 0);
                let b = if negative { -im } else { im.clone() };
                let shifted = shift(&a0, re)?;
                let mat = be.from_fn(2 * n, 2 * n + 2 * m, &mut |row, c| {
                    let (half, r) = (row / n, row % n);
                    if c < 2 * n {
                        let (ch, cc) = (c / n, c % n);
                        if ch == half {
                            shifted[r][cc].clone()
                        } else if r == cc {
                            if half == 0 {
                                b.clone()
                            } else {
                                -&b
                            }
                        } else {
                            zero()
                        }
                    } else {
                        let k = c - 2 * n;
                        if k / m == half {
                            b0[r][k % m].clone()
                        } else {
                            zero()
                        }
                    }
                });
                (true, mat)
            }
        };
        let basis = be.null_space(&mat);
        if basis.len() != z.len() {
            return Err(DeriveError::Rank {
                key: key.clone(),
                loss: RankLoss::Parametrization(format!(
                    "the eigenvector space at a pole has generic dimension {} where the values \
                     give {}",
                    basis.len(),
                    z.len()
                )),
            });
        }
        let combine = |entry: usize| -> Result<RationalFunction, DeriveError> {
            let mut s = zero();
            for (vec, zi) in basis.iter().zip(z) {
                if *zi != 0 {
                    s = s.try_add(
                        &vec[entry].try_mul(&RationalFunction::constant(ring, zi.clone()))?,
                    )?;
                }
            }
            Ok(s)
        };
        let parts: &[(usize, usize)] = if pair {
            &[(0, 2 * n), (n, 2 * n + m)]
        } else {
            &[(0, n)]
        };
        for &(vo, wo) in parts {
            for (i, row) in v.iter_mut().enumerate() {
                row.push(combine(vo + i)?);
            }
            for (i, row) in w.iter_mut().enumerate() {
                row.push(combine(wo + i)?);
            }
        }
    }
    let vm = be.from_fn(n, n, &mut |i, j| v[i][j].clone());
    let wm = be.from_fn(m, n, &mut |i, j| w[i][j].clone());
    let vinv = be.inverse(&vm).map_err(|e| DeriveError::Rank {
        key: key.clone(),
        loss: RankLoss::Parametrization(format!(
            "the robust eigenvector matrix is singular identically: {e}"
        )),
    })?;
    let x = be.mul(&wm, &vinv);
    if let Some(e) = be.error() {
        return Err(DeriveError::Algebra(e));
    }
    let x_rows = crate::system::rows(&be, &x);
    let gain = match spec.synthesis {
        Synthesis::Controller => x_rows,
        Synthesis::Observer => transpose(&x_rows),
    };
    // The formulas at the values are `place`'s exact gain, entry by entry.
    let point: Vec<Rational> = ring
        .vars()
        .iter()
        .map(|name| {
            values
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, q)| q.clone())
                .unwrap_or_default()
        })
        .collect();
    for (i, row) in gain.iter().enumerate() {
        for (j, f) in row.iter().enumerate() {
            let at = f.eval_rational(&point).ok();
            if at.as_ref() != Some(&placed.exact[i][j]) {
                return Err(DeriveError::Rank {
                    key: key.clone(),
                    loss: RankLoss::Parametrization(format!(
                        "the robust formulas differ from the gain at [values] in entry ({i}, {j}): \
                         a pivot of the parametrization vanishes at the values"
                    )),
                });
            }
        }
    }
    Ok((gain, be.conditions().to_vec()))
}

/// `a − λ I`.
fn shift(
    a: &[Vec<RationalFunction>],
    l: &RationalFunction,
) -> Result<Vec<Vec<RationalFunction>>, DeriveError> {
    let mut out = a.to_vec();
    for (i, row) in out.iter_mut().enumerate() {
        row[i] = row[i].try_sub(l)?;
    }
    Ok(out)
}

fn transpose(a: &[Vec<RationalFunction>]) -> Vec<Vec<RationalFunction>> {
    let cols = a.first().map_or(0, Vec::len);
    (0..cols)
        .map(|j| a.iter().map(|row| row[j].clone()).collect())
        .collect()
}
