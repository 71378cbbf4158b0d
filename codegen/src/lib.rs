//! polesynth: exact pole placement (Zubov et al.) for linear discrete-time
//! observers and controllers — numeric gains, closed-form gain formulas and
//! dependency-free flight code.

pub mod algebra;
pub mod cli;
pub mod derive;
pub mod emit;
pub mod epp;
#[doc(hidden)]
pub mod fuzzing;
pub mod ir;
pub mod linalg;
pub mod place;
pub mod simulate;
pub mod spec;
