//! The spec's system over the field of rational functions of the
//! parameters (and, for a derivation, the pole symbols): what `derive`
//! decomposes and what the observer update is built from.

use super::System;
use crate::algebra::expr::Expr;
use crate::algebra::{AlgebraError, RationalFunction, Ring};
use crate::spec::{Estimator, Spec, Synthesis};
use std::sync::Arc;

/// A system over the rational functions of one ring.
pub type RationalFunctionSystem = System<Vec<Vec<RationalFunction>>>;

/// An entry that could not be brought into the field.
#[derive(Clone, Debug, PartialEq)]
pub struct EntryError {
    /// `system.A[i][j]` (0-based, as the spec module's keys).
    pub key: String,
    /// The entry and the engine's reason.
    pub message: String,
    /// The engine's error itself.
    pub error: AlgebraError,
}

/// The matrix `m` of expressions in `ring`; errors name the entry's key
/// (`key[i][j]`).
pub fn field_matrix(
    ring: &Arc<Ring>,
    m: &[Vec<Expr>],
    key: &str,
) -> Result<Vec<Vec<RationalFunction>>, EntryError> {
    super::map_entries(m, |i, j, e| {
        RationalFunction::from_expr(ring, e).map_err(|error| EntryError {
            key: format!("{key}[{i}][{j}]"),
            message: format!("`{e}`: {error}"),
            error,
        })
    })
}

/// The product `a b` over the rational functions (zero entries skipped).
pub fn mul_matrices(
    a: &[Vec<RationalFunction>],
    b: &[Vec<RationalFunction>],
) -> Result<Vec<Vec<RationalFunction>>, AlgebraError> {
    let ring = a[0][0].ring().clone();
    let mut out = Vec::with_capacity(a.len());
    for row in a {
        let mut r = vec![RationalFunction::zero(&ring); b[0].len()];
        for (x, b_row) in row.iter().zip(b) {
            if x.is_zero() {
                continue;
            }
            for (acc, y) in r.iter_mut().zip(b_row) {
                if !y.is_zero() {
                    *acc = acc.try_add(&x.try_mul(y)?)?;
                }
            }
        }
        out.push(r);
    }
    Ok(out)
}

/// The matrix the gain is placed with, in `ring`: `C` of a predictor, `C A`
/// of a current estimator (`[emit] estimator = "current"`: its error
/// evolves by `(I + M C) A`, with the spectrum of `A + M C A`), `B` of a
/// controller; `a` is the spec's A in `ring`.
pub fn placed_output_map(
    spec: &Spec,
    ring: &Arc<Ring>,
    a: &[Vec<RationalFunction>],
) -> Result<Vec<Vec<RationalFunction>>, EntryError> {
    match spec.synthesis {
        Synthesis::Observer => {
            let c = field_matrix(ring, spec.io(), "system.C")?;
            match spec.emit.estimator {
                Estimator::Predictor => Ok(c),
                Estimator::Current => mul_matrices(&c, a).map_err(|error| EntryError {
                    key: "system.C".into(),
                    message: format!("C A, the output map of the current estimator: {error}"),
                    error,
                }),
            }
        }
        Synthesis::Controller => field_matrix(ring, spec.io(), "system.B"),
    }
}

impl RationalFunctionSystem {
    /// The spec's `(A, C)` (`(A, C A)` for a current estimator, see
    /// [`placed_output_map`]) or `(A, B)` in `ring`, whose variables
    /// include the spec's parameters.
    pub fn from_spec(spec: &Spec, ring: &Arc<Ring>) -> Result<RationalFunctionSystem, EntryError> {
        let a = field_matrix(ring, &spec.a, "system.A")?;
        let io = placed_output_map(spec, ring, &a)?;
        Ok(System {
            synthesis: spec.synthesis,
            a,
            io,
        })
    }
}
