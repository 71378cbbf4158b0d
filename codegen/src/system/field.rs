//! The spec's system over the field of rational functions of the
//! parameters (and, for a derivation, the pole symbols): what `derive`
//! decomposes and what the observer update is built from.

use super::System;
use crate::algebra::expr::Expr;
use crate::algebra::{AlgebraError, RationalFunction, Ring};
use crate::spec::{Spec, Synthesis};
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

impl RationalFunctionSystem {
    /// The spec's `(A, C)` or `(A, B)` in `ring`, whose variables include
    /// the spec's parameters.
    pub fn from_spec(spec: &Spec, ring: &Arc<Ring>) -> Result<RationalFunctionSystem, EntryError> {
        let a = field_matrix(ring, &spec.a, "system.A")?;
        let io = match spec.synthesis {
            Synthesis::Observer => field_matrix(ring, spec.io(), "system.C")?,
            Synthesis::Controller => field_matrix(ring, spec.io(), "system.B")?,
        };
        Ok(System {
            synthesis: spec.synthesis,
            a,
            io,
        })
    }
}
