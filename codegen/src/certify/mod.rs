//! Certificates over the declared envelope (`[envelope]`): validity
//! conditions decided exactly on the box ([`conditions`]), rigorous
//! round-off bounds of the emitted operation order ([`roundoff`]), and the
//! worst errors found by search, which judge the bounds' tightness
//! ([`search`]). The arguments are in `docs/certificates.md`.

pub mod conditions;
pub mod fpcore;
pub mod gappa;
pub mod roundoff;
pub mod search;

use crate::derive::DerivedGain;
use crate::ir::Program;
use crate::spec::{Envelope, Interval};
use rug::Rational;

pub use conditions::Decision;
pub use roundoff::{Bound, Format};

/// Each condition of `g` decided on the envelope, in condition order;
/// `None` for a condition that mentions an unbounded name.
pub fn decide_conditions(g: &DerivedGain, envelope: &Envelope) -> Vec<Option<Decision>> {
    // Unbounded variables get a placeholder: only conditions free of them
    // are decided.
    let bx: Vec<Interval> = g
        .arguments
        .iter()
        .map(|a| {
            envelope.get(a).cloned().unwrap_or(Interval {
                lo: Rational::new(),
                hi: Rational::new(),
            })
        })
        .collect();
    g.conditions
        .iter()
        .map(|c| {
            let bounded = c
                .factor
                .variables()
                .iter()
                .all(|&k| envelope.get(&g.arguments[k]).is_some());
            bounded.then(|| conditions::decide(&c.factor, &bx))
        })
        .collect()
}

/// The point of a decision as `name = value` text, for messages (only the
/// variables the factor mentions).
pub fn show_point(names: &[String], vars: &[usize], point: &[Rational]) -> String {
    vars.iter()
        .map(|&k| format!("{} = {}", names[k], point[k]))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A bound as printed: 3 significant digits rounded up, `0` for an exact
/// result.
pub fn bound_text(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else {
        gappa::ceil_decimal(x, 3)
    }
}

/// Round-off certificates of one generated function in both precisions.
#[derive(Clone, Debug, PartialEq)]
pub struct Certificate {
    pub f64: Bound,
    pub f32: Bound,
}

/// The certificate of `program` over the envelope, `None` when an argument
/// is unbounded or some part of the box cannot be certified in a format.
pub fn certify(program: &Program, envelope: &Envelope) -> Option<Certificate> {
    let bx = envelope.box_of(&program.arguments)?;
    Some(Certificate {
        f64: roundoff::bound(program, &bx, Format::Binary64)?,
        f32: roundoff::bound(program, &bx, Format::Binary32)?,
    })
}

/// Absolute round-off bounds of the observer update's fast path in both
/// precisions, one per state: `|x̂⁺_i − x⁺_i| ≤ b_i` over its box (the
/// next state may vanish there, so no relative bound exists).
#[derive(Clone, Debug, PartialEq)]
pub struct StepCertificate {
    pub f64: Vec<f64>,
    pub f32: Vec<f64>,
}

impl StepCertificate {
    /// The bounds of one precision.
    pub fn get(&self, fmt: Format) -> &[f64] {
        match fmt {
            Format::Binary64 => &self.f64,
            Format::Binary32 => &self.f32,
        }
    }
}

/// The certificate of the observer update `program` over `bx` (one
/// interval per argument), `None` where some part of the box cannot be
/// certified in a format.
pub fn certify_step(program: &Program, bx: &[Interval]) -> Option<StepCertificate> {
    Some(StepCertificate {
        f64: roundoff::absolute_bounds(program, bx, Format::Binary64)?,
        f32: roundoff::absolute_bounds(program, bx, Format::Binary32)?,
    })
}

#[cfg(test)]
mod tests;
