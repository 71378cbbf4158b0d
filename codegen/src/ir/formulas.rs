//! What [`build`](super::build) lowers: one pole set's gain, independent
//! of the spec and of any language — the entries it must compute, their
//! validity conditions, and the ways ([`Plan`]s) to write them. The
//! derivation prepares them (`derive::lowering`).

use crate::algebra::{Poly, RationalFunction, Ring};
use std::sync::Arc;

/// A validity condition of the gain: the program tests it before any
/// division.
#[derive(Clone, Debug, PartialEq)]
pub struct Condition {
    pub factor: Poly,
    /// Whether the factor divides a denominator of the final formula.
    pub in_formula: bool,
}

/// One pole set's gain, as [`build`](super::build) takes it.
#[derive(Clone, Debug, PartialEq)]
pub struct GainFormulas {
    /// The pole set's name, for messages.
    pub name: String,
    /// The program's arguments, in order: the variables of the entries'
    /// ring.
    pub arguments: Vec<String>,
    pub rows: usize,
    pub cols: usize,
    /// In the ring of the arguments.
    pub conditions: Vec<Condition>,
    /// The gain, row-major, in the ring of the arguments: what every
    /// program must compute (checked exactly before it is returned).
    pub entries: Vec<RationalFunction>,
    /// Ways to write the entries: each is built, and the program with the
    /// fewest formula operations is kept (ties: the earlier plan).
    pub plans: Vec<Plan>,
}

/// The gain entries written in a ring of the arguments and of extra
/// variables, each bound to a value the program computes before the
/// formulas.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The arguments, then `symmetric`'s variables, then `names`'.
    pub ring: Arc<Ring>,
    /// Row-major, in `ring`.
    pub entries: Vec<RationalFunction>,
    pub symmetric: Option<SymmetricFunctions>,
    pub names: Vec<PlanName>,
}

/// `n` extra variables bound to the elementary symmetric functions
/// `e_1 … e_n` of the `n` poles (argument indices), or of `1 − poles`.
#[derive(Clone, Debug, PartialEq)]
pub struct SymmetricFunctions {
    pub poles: Vec<usize>,
    pub shifted: bool,
}

/// An extra variable bound to a quantity of the spec's `[names]`.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanName {
    pub name: String,
    /// The definition as the spec writes it (for the comments).
    pub written: String,
    /// Its value, a function of the arguments alone, in the plan's ring.
    pub value: RationalFunction,
}
