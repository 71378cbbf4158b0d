//! polesynth: exact pole placement (Zubov et al.) for linear discrete-time
//! observers and controllers — numeric gains, closed-form gain formulas and
//! dependency-free flight code.
//!
//! The stages, one module each, data flowing one way: [`spec`] (the TOML
//! file, validated) → [`system`] (the spec's matrices over Q, over the
//! rational functions of the parameters or over f64; the decomposition run
//! for a synthesis) → [`linalg`] and [`epp`] (the decomposition, for f64 and
//! for the exact field) → [`place`] (numeric gains, verified) and [`derive`]
//! (closed-form gains over the field of the parameters) → [`ir`] (flat
//! programs of single operations) → [`certify`] (round-off bounds) →
//! [`emit`] (the printers: C99 and Rust). [`pipeline`] is the one path
//! through those stages that `polesynth generate` and the `gains!` macro
//! share. [`algebra`] is the exact rational-polynomial engine under all of
//! them; with the `analysis` feature (on with `cli`), `simulate` runs
//! observers against their models and `tune` compares pole sets with the
//! Kalman filter. The items most programs need are re-exported here.
//!
//! ```
//! use polesynth::{derive, Spec};
//!
//! // The paper's pitch channel: x = (θ, θ̇), A = [[1, h], [0, 1]], C = [1 0].
//! let text = r#"
//! name = "pitch"
//! synthesis = "observer"
//! parameters = ["h"]
//! [system]
//! A = [["1", "h"], ["0", "1"]]
//! C = [["1", "0"]]
//! [[poles]]
//! name = "deadbeat"
//! values = ["0", "0"]
//! "#;
//! let spec = Spec::from_str(std::path::Path::new("pitch.toml"), text)?;
//! let gain = derive(&spec, 0)?;
//! // L = (−2, −1/h): eig(A + L C) = {0, 0} for every h ≠ 0.
//! assert_eq!(gain.gain[0][0].to_string(), "-2");
//! assert_eq!(gain.gain[1][0].to_string(), "-1/h");
//! assert_eq!(gain.conditions.len(), 1);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod algebra;
pub mod atomic_file;
pub mod certify;
/// The `polesynth` binary's command line; not a library API (only the
/// binary and the integration tests use it).
#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod cli;
pub mod derive;
pub mod emit;
pub mod epp;
pub mod error;
#[doc(hidden)]
pub mod fuzzing;
pub mod ir;
pub mod linalg;
pub mod pipeline;
pub mod place;
#[cfg(feature = "analysis")]
pub mod simulate;
pub mod spec;
pub mod system;
#[cfg(feature = "analysis")]
pub mod tune;

pub use derive::{derive, DeriveError, DerivedGain, RankLoss};
pub use error::ExitClass;
pub use place::{place, verify, PlaceError, Placement};
pub use spec::{PoleSet, Spec, SpecError, SpecErrorKind, Synthesis};
pub use system::{ExactSystem, System};
