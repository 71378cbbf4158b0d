//! The TOML spec (docs/contract.md) and its validation.
//!
//! A spec names a linear discrete-time model with symbolic parameters and the
//! pole sets to place. [`Spec::load`] reads and validates it completely: once a
//! [`Spec`] exists, every matrix has the right shape, every entry parses and
//! mentions only declared parameters, every name is a usable identifier and
//! every pole set has n poles. Errors are [`SpecError`]s naming the file, the
//! 1-based line and the TOML key, with a distinct [`SpecErrorKind`] per class.
//!
//! # Format
//!
//! ```toml
//! name = "roll_yaw"                  # identifier prefix of the generated code
//! synthesis = "observer"             # or "controller"
//! parameters = ["a13", "a24", "a42", "a31", "h"]   # ordered; may be empty
//! states = ["phi", "psi", "p", "r"]  # optional: n state names
//! description = "free text"          # optional, ignored
//!
//! [meta]                             # optional, free-form, ignored
//! author = "…"
//!
//! [values]                           # optional numeric defaults
//! h = "0.5"                          # strings in the expression syntax; must be constant
//!
//! [names]                            # optional: quantities to read formulas in
//! a24 = "(Jz - Jy)*Omega/Jx"         # expressions in the parameters and other names
//!
//! [system]
//! A = [["1", "h", "a13*h", "0"], ["0", "1", "0", "a24*h"],
//!      ["a31*h", "0", "1", "h"], ["0", "a42*h", "0", "1"]]
//! C = [["1", "0", "0", "0"]]         # observer: C (m×n); a controller gives B (n×m)
//! # continuous = true                # optional: A (and B) are continuous-time;
//! # discretization = "zoh"           #   required with it: "zoh", "tustin" or "euler"
//! # step = "h"                       #   required with it, an expression in the parameters
//!
//! [[poles]]
//! name = "deadbeat"
//! values = ["0", "0", "0", "0"]      # n poles, expressions in the parameters
//! description = "optional, ignored"
//!
//! [[poles]]
//! name = "tunable"
//! symbols = ["p1", "p2", "p3", "p4"] # n new symbols: trailing function arguments
//!
//! [[poles]]
//! name = "by_polynomial"
//! coefficients = ["0", "0", "0", "1/16"]  # c0 … c_{n-1} of z^n + c_{n-1} z^{n-1} + … + c0
//! ```
//!
//! * Matrix entries, pole values, coefficients and `step` are strings in the
//!   syntax of [`crate::algebra::expr`], mentioning only `parameters` (pole
//!   values may not mention pole symbols). TOML numbers are rejected there, so
//!   that no entry is ever silently rounded through binary floating point.
//! * **Complex poles** (our extension): an element of `values` may be a
//!   two-element array `["re", "im"]`, the conjugate pair re ± i·im, with im
//!   not zero; it counts as two poles. TOML 1.0 allows such mixed arrays:
//!   `values = ["0.5", ["0.9", "0.1"]]` is three poles for n = 3. Whether a
//!   numeric command can place a pair (m = 1 cannot, see docs/design.md) is for
//!   that command to decide.
//! * **`[values]`** entries are strings in the expression syntax (exact:
//!   `"0.1"` is 1/10) or TOML integers. A TOML float is accepted when finite
//!   and taken exactly **as the decimal written** (`h = 0.1` is 1/10, not the
//!   binary double nearest to it), the same value as the string `"0.1"`.
//!   `inf` and `nan`, as floats or in strings, are errors.
//! * **`[names]`** (our extension): `derive` and `report` print each gain
//!   entry in these names where that is more readable (see
//!   `derive::form::NamedForms`). A name must be a new identifier (not a
//!   parameter or pole symbol), its value an expression in the parameters
//!   and other names, without cycles, and a rational function (no division
//!   by zero); otherwise the spec is rejected at the key (`names.a24`).
//! * `description` (top level and in each pole set) and the table `[meta]` are
//!   for users' notes and are not interpreted; any other unknown key is an error.
//! * With `continuous = true`, the `A` (and `B`) given are continuous-time and
//!   are discretized with the given step by the method named (`discretize.rs`):
//!   the zero-order hold (closed form where A is nilpotent, otherwise computed
//!   at the values by the numeric commands), Tustin, or Euler
//!   (A_d = I + step·A, B_d = step·B). [`Spec::a`] and [`Spec::b`] hold the
//!   discrete matrices, built as expression trees; the given matrices are kept
//!   in [`Discretization`].
//!
//! * **`[noise]`** (observers, optional): `measurement` (m stds),
//!   `process` (q stds), `process_input` (n×q expressions, default the
//!   identity); see [`NoiseModel`] and `noise.rs`.
//!
//! # Keys in messages
//!
//! Key paths are dotted with **0-based** indices, as in TOML tooling:
//! `system.A[1][3]` is row 2, column 4 (a24) — messages about entries say
//! "row 2, column 4" as well; `poles[0]` is the first `[[poles]]` table.
//!
//! # Limits
//!
//! Hostile input must neither be slow nor crash: files over
//! [`MAX_SPEC_BYTES`] are refused before parsing; an expression may hold at
//! most [`MAX_EXPR_OPERATORS`] operators and nest [`MAX_EXPR_DEPTH`] deep, and
//! expressions whose exact evaluation would need huge numbers (towers like
//! `((h^1000)^1000)^1000`) are refused, see [`MAX_EXPR_DEGREE`] and
//! [`MAX_CONSTANT_BITS`].

mod build;
mod discretize;
mod error;
pub mod ident;
mod initial;
mod inputs;
mod tree;

pub use build::names::NamedQuantity;
pub use build::KNOWN_KEYS;
pub use error::{SpecError, SpecErrorKind};
pub use ident::{check_identifier, IdentError, IdentRole};

use crate::algebra::expr::Expr;
use rug::Rational;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Bits of the numeric zero-order hold: every entry of A_d and B_d within
/// 2^-100 of the exact hold (see [`crate::linalg::expm`]). The spec's own
/// exponential arguments are evaluated to the same accuracy, so it lives
/// here, below the system stage that computes the hold.
pub const ZOH_BITS: u32 = 100;

/// Exact value of an entry at `values`, refused (before any work) when its
/// size could exceed [`MAX_CONSTANT_BITS`]: the loader bounds
/// each expression and each value separately, but a large value raised to a
/// large power in an entry (`(h^1000)^4` with a 10^5-bit `h`) would need
/// gigabytes.
pub fn eval_entry(
    e: &Expr,
    values: &[(String, Rational)],
) -> Result<Rational, crate::algebra::expr::EvalError> {
    let limit = MAX_CONSTANT_BITS;
    let bits = e.value_bits_bound(&|name| {
        values
            .iter()
            .find(|(n, _)| n == name)
            .map_or(0, |(_, v)| crate::algebra::expr::rational_bits(v))
    });
    if bits > limit {
        return Err(crate::algebra::expr::EvalError::TooLarge { bits, limit });
    }
    e.eval_rational(&|name| {
        values
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.clone())
    })
}

/// Largest spec file accepted (4 MiB). Real specs are a few kilobytes; the
/// bound keeps a hostile or mistaken input (a 50 MB file) from costing time.
pub const MAX_SPEC_BYTES: u64 = 4 << 20;
/// Most operators (`+ - * / ^`) and parentheses in one expression. Checked on
/// the text before parsing: the expression tree is dropped recursively, so its
/// depth must be bounded before it is built.
pub const MAX_EXPR_OPERATORS: usize = 4096;
/// Deepest expression tree accepted (`a+b+…` with k terms has depth k).
/// Evaluation recurses over the tree; 256 levels are safe on a 2 MiB thread.
pub const MAX_EXPR_DEPTH: usize = 256;
/// Largest total degree of an expression in its symbols, counting through
/// powers (`(h^10)^10` has degree 100). Bounds the cost of exact evaluation.
pub const MAX_EXPR_DEGREE: u64 = 4096;
/// Largest size, in bits, that the constants of an expression may reach
/// through products and powers. Bounds the cost of exact evaluation.
pub const MAX_CONSTANT_BITS: u64 = 1 << 20;

/// An exact constant in the expression syntax, with the limits of `[values]`
/// (operators, depth, size of the constants): what `--set NAME=VALUE` takes.
/// The error is a one-line message without location.
pub fn parse_constant(text: &str) -> Result<Rational, String> {
    build::constant(text).map_err(|(_, message)| message)
}

/// What the spec synthesizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Synthesis {
    /// An observer gain L for (A, C), placing eig(A + L C).
    Observer,
    /// A state-feedback gain K for (A, B), placing eig(A + B K).
    Controller,
}

impl Synthesis {
    /// The spelling in spec files and JSON output.
    pub fn as_str(self) -> &'static str {
        match self {
            Synthesis::Observer => "observer",
            Synthesis::Controller => "controller",
        }
    }

    /// The spectrum the gain places, as every output states it (the
    /// `convention` of docs/contract.md).
    pub fn convention(self) -> &'static str {
        match self {
            Synthesis::Observer => "eig(A + L C)",
            Synthesis::Controller => "eig(A + B K)",
        }
    }

    /// The gain's name: `L` (n×m) for an observer, `K` (m×n) for a controller.
    pub fn gain_name(self) -> &'static str {
        match self {
            Synthesis::Observer => "L",
            Synthesis::Controller => "K",
        }
    }
}

/// A validated spec.
#[derive(Clone, Debug)]
pub struct Spec {
    /// The file as given by the user (for messages and provenance).
    pub path: PathBuf,
    /// The file text (for provenance hashing).
    pub source: String,
    /// The identifier prefix of generated code.
    pub name: String,
    /// Observer or controller.
    pub synthesis: Synthesis,
    /// The parameters, in the order generated functions take them: the
    /// spec's `parameters`, then the exponential arguments of a zero-order
    /// hold ([`Discretization::exponentials`]).
    pub parameters: Vec<String>,
    /// `[values]`, in `parameters` order, only those given; exact.
    pub values: Vec<(String, Rational)>,
    /// The optional state names (n of them).
    pub states: Option<Vec<String>>,
    /// The discrete-time A, n×n (after discretization if continuous; see `Discretization::no_closed_form`).
    pub a: Vec<Vec<Expr>>,
    /// What is measured and what drives the model: C (and known inputs) of
    /// an observer, the actuated B of a controller.
    pub model: Model,
    /// `[initial]`: the simulator's initial true state, in state order, only
    /// the states given; exact.
    pub initial: Vec<(String, Rational)>,
    /// `Some` when the spec has `continuous = true`.
    pub discretization: Option<Discretization>,
    /// The pole sets, in file order (at least one).
    pub pole_sets: Vec<PoleSet>,
    /// `[[control_poles]]` of an observer spec with known inputs: the pole
    /// sets of the state feedback u = K x̂, eig(A + B K), in file order
    /// (empty when absent). See [`Spec::control_view`].
    pub control_poles: Vec<PoleSet>,
    /// `[system] reference`: the output (row of C, 0-based here) whose DC
    /// gain from r the feed-forward N̄ of each control pole set makes 1.
    pub reference: Option<usize>,
    /// `[names]`: the quantities the formulas are read in, in file order.
    pub names: Vec<NamedQuantity>,
    /// `[emit]`: how the generated code is written.
    pub emit: EmitOptions,
    /// `[noise]`: the white-noise model (observers only).
    pub noise: Option<NoiseModel>,
    /// `[cost]`: the LQR weights (controllers only).
    pub cost: Option<CostModel>,
    /// `[envelope]`: the declared operating box (empty when absent).
    pub envelope: Envelope,
    /// 1-based line of every key path seen, for [`Spec::line_of`].
    key_lines: BTreeMap<String, usize>,
}

/// The matrices besides A, by what the spec synthesizes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Model {
    /// An observer of x⁺ = A x + B u, y = C x: C (m×n), and the known
    /// inputs u when the spec gives `B`.
    Observer {
        c: Vec<Vec<Expr>>,
        inputs: Option<Inputs>,
    },
    /// A state feedback u = K x for x⁺ = A x + B u: B (n×m).
    Controller { b: Vec<Vec<Expr>> },
}

/// Known inputs of an observer: x⁺ = A x + B u + L (C x − y).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Inputs {
    /// The discrete-time B, n×p (after discretization if continuous; see `Discretization::no_closed_form`).
    pub b: Vec<Vec<Expr>>,
    /// The p input names (`inputs = [...]`, default `u1…up`).
    pub names: Vec<String>,
}

/// The C language level of the generated code.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CStandard {
    /// C99 (the default): declarations where values are computed, `const`.
    #[default]
    C99,
    /// C89/C90: every temporary declared at the top of its function, no
    /// `inline` (so no header-only mode).
    C89,
}

/// `[emit]` keys: what flight projects configure in generated code. Every
/// key is optional; the defaults give the output of docs/contract.md.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EmitOptions {
    /// Prefix of C functions and macros (`prefix = "gnc_roll"` gives
    /// `gnc_roll_deadbeat`, `GNC_ROLL_OK`); default the spec name. The Rust
    /// module keeps the spec name.
    pub prefix: Option<String>,
    /// C type names of the two precisions (`float64_t`, `float32_t`);
    /// default `double` and `float`. With a name other than the default,
    /// the header includes `types_header` if given, else defines the type
    /// itself (`typedef double float64_t;`, guarded).
    pub float64: Option<String>,
    pub float32: Option<String>,
    /// Header that defines `float64`/`float32` (e.g. `"types.h"`).
    pub types_header: Option<String>,
    /// All functions `static inline` in the header (the `.c` file is then
    /// empty apart from its provenance and an include). C99 only.
    pub header_only: bool,
    /// Guard threshold exponents: a condition fails when
    /// `|f| ≤ 2^-bits · Σ|terms of f|`; default 40 (f64) and 16 (f32).
    pub guard_bits_f64: u32,
    pub guard_bits_f32: u32,
    pub c_standard: CStandard,
    /// The languages `generate` writes for the spec without `--lang`;
    /// default C and Rust, in this order of [`Language`].
    pub languages: Vec<Language>,
    /// The Cargo package name of the crate `generate --out DIR` writes
    /// (`[emit] crate`); default the spec name.
    pub crate_name: Option<String>,
    /// What is emitted (`pole_sets`, `precisions`, `general`, `envelope`,
    /// `step`); the default is everything.
    pub selection: Selection,
    /// `values_header`: whether the C output includes `<name>_values.h`,
    /// the spec's `[values]` as literals; `None` (the default) writes it
    /// whenever the spec has `[values]`.
    pub values_header: Option<bool>,
    /// The observer's form (`[emit] estimator`): which estimate the update
    /// gives and so which gain the pole sets derive.
    pub estimator: Estimator,
    /// How the general gain functions prove their contract at run time
    /// (`[emit] bound`).
    pub bound: ErrorBound,
}

/// How a general gain function proves its contract (`[emit] bound`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ErrorBound {
    /// Higham's γ_k form: one magnitude per operation, a fixed constant
    /// per node (about a third of the running bound's operations), but
    /// pessimistic where cancelled quantities are multiplied together.
    #[default]
    APriori,
    /// A bound of each operation's accumulated error beside it (the
    /// observer update's method): 2–3 times the work, and it accepts
    /// formulas with deep cancellation that the a-priori bound refuses.
    Running,
}

/// The form of an observer (`[emit] estimator`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Estimator {
    /// `x̂(k+1|k) = A x̂ + B u + L (C x̂ − y)`, eig(A + L C) = the set.
    #[default]
    Predictor,
    /// `x̂(k|k) = x̂⁻ + M (C x̂⁻ − y)` after the time update
    /// `x̂⁻ = A x̂(k−1|k−1) + B u(k−1)`: the latest measurement corrects the
    /// estimate it belongs to. The estimation error evolves by
    /// `(I + M C) A`, whose spectrum is that of `A + M (C A)`: M is the gain
    /// of the pair `(A, C A)`, derived exactly as L is for `(A, C)`.
    Current,
}

/// A language `generate` can write (`[emit] languages`, `--lang`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Language {
    C,
    Rust,
    Matlab,
    Python,
}

impl Language {
    /// Every language, in the order of their names in messages.
    pub const ALL: [Language; 4] = [
        Language::C,
        Language::Rust,
        Language::Matlab,
        Language::Python,
    ];

    /// The name in `[emit] languages` and `--lang`.
    pub fn as_str(self) -> &'static str {
        match self {
            Language::C => "c",
            Language::Rust => "rust",
            Language::Matlab => "matlab",
            Language::Python => "python",
        }
    }

    /// The language of a name, if it is one.
    pub fn parse(s: &str) -> Option<Language> {
        Language::ALL.into_iter().find(|l| l.as_str() == s)
    }
}

/// `[emit]`'s selection of the functions to write: only these are
/// emitted, in C and Rust, by `generate` and `gains!` alike.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Selection {
    /// `pole_sets = [names]`: the pole sets whose functions are written, in
    /// spec order; `None` (the default) is every pole set.
    pub pole_sets: Option<Vec<String>>,
    /// `control_pole_sets = [names]`: the same for `[[control_poles]]`
    /// (names as the spec gives them, without [`CONTROL_PREFIX`]).
    pub control_pole_sets: Option<Vec<String>>,
    /// `precisions` ⊆ `["f64", "f32"]`: whether the binary64 and the
    /// binary32 functions are written (default both).
    pub f64: bool,
    pub f32: bool,
    /// `general`: the gain functions valid for every input (default true).
    pub general: bool,
    /// `envelope`: the fast paths over the `[envelope]`; `None` (the
    /// default) writes them wherever the envelope certifies one.
    pub envelope: Option<bool>,
    /// `step`: the observer update; `None` (the default) writes it for
    /// observers.
    pub step: Option<bool>,
}

impl Default for Selection {
    fn default() -> Self {
        Selection {
            pole_sets: None,
            control_pole_sets: None,
            f64: true,
            f32: true,
            general: true,
            envelope: None,
            step: None,
        }
    }
}

impl Selection {
    /// Whether pole set `name` is selected.
    pub fn has_pole_set(&self, name: &str) -> bool {
        self.pole_sets
            .as_ref()
            .is_none_or(|s| s.iter().any(|n| n == name))
    }

    /// Whether the fast paths over the envelope are written (given whether
    /// the spec has an `[envelope]`).
    pub fn envelope(&self, has_envelope: bool) -> bool {
        self.envelope.unwrap_or(has_envelope)
    }

    /// Whether the observer update is written (given the synthesis).
    pub fn step(&self, synthesis: Synthesis) -> bool {
        self.step.unwrap_or(synthesis == Synthesis::Observer)
    }
}

impl Default for EmitOptions {
    fn default() -> Self {
        EmitOptions {
            prefix: None,
            float64: None,
            float32: None,
            types_header: None,
            header_only: false,
            guard_bits_f64: 40,
            guard_bits_f32: 16,
            c_standard: CStandard::C99,
            languages: vec![Language::C, Language::Rust],
            crate_name: None,
            selection: Selection::default(),
            values_header: None,
            estimator: Estimator::default(),
            bound: ErrorBound::default(),
        }
    }
}

/// `[noise]`: x(k+1) = A x(k) + G w(k), y(k) = C x(k) + v(k), with w, v
/// white and independent, Cov w = diag(process²), Cov v = diag(measurement²).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NoiseModel {
    /// Std of each output's white noise (m entries, each > 0), exact.
    pub measurement: Vec<Rational>,
    /// Std of each process-noise input (q entries, each ≥ 0), exact.
    pub process: Vec<Rational>,
    /// G, n×q, expressions in the parameters; `None` is the identity (q = n).
    pub process_input: Option<Vec<Vec<Expr>>>,
    /// 1-based line of the `[noise]` table.
    pub line: usize,
}

/// `[cost]`: J = Σ x(k)ᵀ Q x(k) + u(k)ᵀ R u(k) of a state feedback (`cost.rs`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CostModel {
    /// Q, n×n, expressions in the parameters.
    pub q: Vec<Vec<Expr>>,
    /// R, p×p, expressions in the parameters.
    pub r: Vec<Vec<Expr>>,
    /// 1-based line of the `[cost]` table.
    pub line: usize,
}

/// A closed interval `[lo, hi]` with exact ends, `lo ≤ hi`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Interval {
    pub lo: Rational,
    pub hi: Rational,
}

/// The `[envelope]` table: a closed interval per bounded name (parameters,
/// then run-time pole symbols and arguments, in argument order), and the
/// observer update's run-time bounds (`x.<state>`, `y`, `u.<input>`).
/// Names left out are unbounded.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Envelope {
    pub bounds: Vec<(String, Interval)>,
    /// The observer update's state estimate, measurement and known-input
    /// bounds (the box of `<name>_step_envelope`, with the parameters'
    /// intervals and the gains the fast paths return).
    pub step: StepBounds,
}

/// Bounds of the observer update's run-time inputs, `[envelope]`'s
/// `x.<state>`, `y` and `u.<input>`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct StepBounds {
    /// One per state, in state order (`None`: unbounded).
    pub x: Vec<Option<Interval>>,
    /// The interval of every measurement (`y`).
    pub y: Option<Interval>,
    /// One per known input, in `inputs` order.
    pub u: Vec<Option<Interval>>,
}

impl StepBounds {
    /// Whether every state, every measurement and every known input is
    /// bounded (the update's box is then complete).
    pub fn complete(&self) -> bool {
        self.y.is_some() && self.x.iter().chain(&self.u).all(Option::is_some)
    }
}

impl Envelope {
    /// Whether the spec declared no envelope for the gains' arguments.
    pub fn is_empty(&self) -> bool {
        self.bounds.is_empty()
    }

    /// The interval of `name`, if bounded.
    pub fn get(&self, name: &str) -> Option<&Interval> {
        self.bounds.iter().find(|(n, _)| n == name).map(|(_, i)| i)
    }

    /// The box of a function with these arguments: `None` when any of them
    /// is unbounded (then no certificate can be given).
    pub fn box_of(&self, arguments: &[String]) -> Option<Vec<Interval>> {
        arguments.iter().map(|a| self.get(a).cloned()).collect()
    }
}

/// How a continuous-time model was discretized.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Discretization {
    /// The method.
    pub method: DiscretizationMethod,
    /// The step, an expression in the parameters.
    pub step: Expr,
    /// The continuous-time A as written in the spec.
    pub a_continuous: Vec<Vec<Expr>>,
    /// The continuous-time B as written (a controller's, or an observer's
    /// known inputs).
    pub b_continuous: Option<Vec<Vec<Expr>>>,
    /// `Some(reason)` when the discrete matrices have no closed form in the
    /// parameters (a zero-order hold of a non-nilpotent A): then
    /// [`Spec::a`] and the B's hold the *continuous* matrices, the numeric
    /// commands compute the hold at the values ([`Spec::discrete_at`]) and
    /// the symbolic ones refuse with the reason ([`Spec::symbolic_refusal`]).
    pub no_closed_form: Option<String>,
    /// The exponential arguments of a zero-order hold of a non-nilpotent A
    /// whose eigenvalues are rational in the parameters (empty otherwise):
    /// [`Spec::a`] and the B's are exact in them, and their names end
    /// [`Spec::parameters`], in this order.
    pub exponentials: Vec<ExponentialArgument>,
}

/// An argument `E = e^{λ h}` of the generated functions (`h` the step): the
/// zero-order hold in closed form needs the exponential of each nonzero
/// eigenvalue `λ` of the continuous A, which generated code takes as an
/// argument instead of calling libm; the numeric commands compute it from
/// the values (within 2^-100).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ExponentialArgument {
    /// The argument's name: `exp_lambda<i>` (trailing `_` added until it
    /// differs from every parameter).
    pub name: String,
    /// The eigenvalue `λ`, an expression in the parameters.
    pub eigenvalue: Expr,
}

impl Discretization {
    /// Whether the numeric commands compute the hold at the values from the
    /// continuous matrices (no closed form, or one in exponentials, whose
    /// evaluation at rounded exponentials would lose the hold's accuracy to
    /// cancellation, e.g. in `(E − 1)/λ` for a small `λ h`).
    pub fn held_numerically(&self) -> bool {
        self.no_closed_form.is_some() || !self.exponentials.is_empty()
    }

    /// The definition of an exponential argument, `e^{(λ)·(h)}`, as the
    /// generated code's comments and `derive` print it.
    pub fn definition(&self, e: &ExponentialArgument) -> String {
        format!("e^(({})*({}))", e.eigenvalue, self.step)
    }
}

/// A discretization method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DiscretizationMethod {
    /// Forward Euler: A_d = I + step·A, B_d = step·B.
    Euler,
    /// Zero-order hold: A_d = e^{A step}, B_d = ∫_0^step e^{A τ} dτ B
    /// (`discretize.rs`: closed form where A is nilpotent).
    Zoh,
    /// Tustin (bilinear, state-preserving): A_d = (I − A step/2)^{-1}(I + A step/2),
    /// B_d = (I − A step/2)^{-1} B step.
    Tustin,
}

impl DiscretizationMethod {
    /// The spelling in spec files.
    pub fn as_str(self) -> &'static str {
        match self {
            DiscretizationMethod::Euler => "euler",
            DiscretizationMethod::Zoh => "zoh",
            DiscretizationMethod::Tustin => "tustin",
        }
    }
}

/// A named set of poles to place.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PoleSet {
    /// The name, part of generated function names.
    pub name: String,
    /// The requested poles.
    pub poles: PoleSpec,
    /// 1-based line of the pole set in the file.
    pub line: usize,
    /// `allow_unstable = true`: `generate` writes code for poles with
    /// |p| ≥ 1 instead of refusing them (default false).
    pub allow_unstable: bool,
    /// `robust = true`: the gain is chosen among those that place the
    /// poles for the best-conditioned closed-loop eigenvectors
    /// (`crate::place::robust`); multi-output (multi-input) `values` only.
    pub robust: bool,
    /// `values = [...]` exactly as the spec writes its poles (the strings
    /// of the file, `["0.3", ["0.5", "0.2"]]`), which the generated files'
    /// traceability comments quote; `None` for the other forms.
    pub written: Option<String>,
}

/// The three ways to request poles.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PoleSpec {
    /// `values = [...]`: explicit poles, expressions in the parameters.
    Values(Vec<PoleValue>),
    /// `symbols = [...]`: the poles become trailing function arguments.
    Symbols(Vec<String>),
    /// `coefficients = [c0, …, c_{n-1}]` of z^n + c_{n-1} z^{n-1} + … + c0,
    /// expressions in the parameters and in the optional `arguments`
    /// (run-time symbols that become trailing function arguments, so that
    /// complex pairs can be placed at run time).
    Coefficients {
        coefficients: Vec<Expr>,
        arguments: Vec<String>,
    },
}

/// One entry of a `values` list.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PoleValue {
    /// A real pole.
    Real(Expr),
    /// The conjugate pair re ± i·im (two poles); `im` is not identically zero.
    Complex {
        /// Real part.
        re: Expr,
        /// Imaginary part.
        im: Expr,
    },
}

impl PoleValue {
    /// How many poles this entry stands for.
    pub fn count(&self) -> usize {
        match self {
            PoleValue::Real(_) => 1,
            PoleValue::Complex { .. } => 2,
        }
    }
}

impl Spec {
    /// Reads and validates the spec file at `path`.
    pub fn load(path: &Path) -> Result<Spec, SpecError> {
        build::load(path)
    }

    /// Validates `text` as the content of the spec file `path` (which is used
    /// only in messages and provenance).
    #[allow(clippy::should_implement_trait)] // takes a path too; not `FromStr`
    pub fn from_str(path: &Path, text: &str) -> Result<Spec, SpecError> {
        build::from_str(path, text)
    }

    /// The state dimension n.
    pub fn n(&self) -> usize {
        self.a.len()
    }

    /// The number of outputs (rows of C) or inputs (columns of B) the
    /// synthesis places with.
    pub fn m(&self) -> usize {
        match &self.model {
            Model::Observer { c, .. } => c.len(),
            Model::Controller { b } => b.first().map_or(0, Vec::len),
        }
    }

    /// C (m×n) of an observer.
    pub fn c(&self) -> Option<&[Vec<Expr>]> {
        match &self.model {
            Model::Observer { c, .. } => Some(c),
            Model::Controller { .. } => None,
        }
    }

    /// B: a controller's actuation, or an observer's known inputs.
    pub fn b(&self) -> Option<&[Vec<Expr>]> {
        match &self.model {
            Model::Observer { inputs, .. } => inputs.as_ref().map(|i| i.b.as_slice()),
            Model::Controller { b } => Some(b),
        }
    }

    /// The matrix the synthesis places with: C (observer) or B (controller).
    pub fn io(&self) -> &[Vec<Expr>] {
        match &self.model {
            Model::Observer { c, .. } => c,
            Model::Controller { b } => b,
        }
    }

    /// An observer's known inputs, when it has `B`.
    pub fn inputs(&self) -> Option<&Inputs> {
        match &self.model {
            Model::Observer { inputs, .. } => inputs.as_ref(),
            Model::Controller { .. } => None,
        }
    }

    /// The state names: `states`, or `x1…xn`.
    pub fn state_names(&self) -> Vec<String> {
        self.states
            .clone()
            .unwrap_or_else(|| default_state_names(self.n()))
    }

    /// Exact values of all parameters, in `parameters` order, for a numeric
    /// command: `[values]` overridden by `overrides` (from `--set NAME=VALUE`;
    /// VALUE in the expression syntax, a constant). A parameter without a
    /// value is an error naming it, the `values` key and the line of
    /// `parameters`.
    pub fn numeric_values(
        &self,
        overrides: &[(String, String)],
    ) -> Result<Vec<Rational>, SpecError> {
        build::numeric_values(self, overrides)
    }

    /// Why this spec's discrete model has no closed form in the parameters
    /// (`derive`, `generate`, `report` and `gains!` refuse it at the key
    /// `system.discretization`; the numeric commands compute it at the
    /// values), or `None`.
    pub fn symbolic_refusal(&self) -> Option<String> {
        let d = self.discretization.as_ref()?;
        let why = d.no_closed_form.as_ref()?;
        Some(format!("`{}`: {why}", d.method.as_str()))
    }

    /// The pole-placement convention of the gain: the synthesis's, with
    /// `C A` for `C` in a current estimator (`[emit] estimator = "current"`).
    pub fn convention(&self) -> &'static str {
        match (self.synthesis, self.emit.estimator) {
            (Synthesis::Observer, Estimator::Current) => "eig(A + L C A)",
            (s, _) => s.convention(),
        }
    }

    /// The exponential arguments of a zero-order hold in closed form, each
    /// with its definition `e^((λ)*(h))` (empty for other models).
    pub fn exponential_arguments(&self) -> Vec<(String, String)> {
        self.discretization.as_ref().map_or_else(Vec::new, |d| {
            d.exponentials
                .iter()
                .map(|e| (e.name.clone(), d.definition(e)))
                .collect()
        })
    }

    /// 1-based line of a dotted key path, e.g. `"system.A"`, `"values.h"`,
    /// `"poles[1].values"`, `"system.A[1][3]"` (0-based indices).
    pub fn line_of(&self, key: &str) -> Option<usize> {
        self.key_lines.get(key).copied()
    }

    /// The indices of the pole sets `[emit] pole_sets` selects (every one
    /// by default), in spec order: the only ones derived for emission.
    pub fn selected_pole_sets(&self) -> Vec<usize> {
        (0..self.pole_sets.len())
            .filter(|&i| self.emit.selection.has_pole_set(&self.pole_sets[i].name))
            .collect()
    }
}

/// What the names of a `[[control_poles]]` set's functions, its entry in
/// `derive` and `report`, and its messages put before the set's name:
/// control set `fast` of spec `alt` gives `alt_control_fast`.
pub const CONTROL_PREFIX: &str = "control_";

/// The key of a [`Spec::control_view`]'s message in the spec it was made
/// from: `poles[1].values` there is `control_poles[1].values` here.
pub fn control_key(key: &str) -> String {
    match key.strip_prefix("poles") {
        Some(rest) => format!("control_poles{rest}"),
        None => key.to_string(),
    }
}

impl Spec {
    /// The state feedback of an observer spec with `[[control_poles]]`, as
    /// the controller spec it is by duality: synthesis `controller`, `B`
    /// the observer's known inputs, the control pole sets as its pole sets
    /// (named `control_<set>`, see [`CONTROL_PREFIX`]) and
    /// `[emit] control_pole_sets` as its selection. Every command derives,
    /// certifies and lowers K through this view, so a control gain is
    /// derived exactly as a controller spec's; a key in a message of the
    /// view is mapped back by [`control_key`]. `None` without control poles.
    pub fn control_view(&self) -> Option<Spec> {
        if self.control_poles.is_empty() {
            return None;
        }
        let inputs = self.inputs()?;
        let mut key_lines: BTreeMap<String, usize> = self
            .key_lines
            .iter()
            .filter(|(k, _)| !k.starts_with("poles"))
            .map(|(k, &l)| (k.clone(), l))
            .collect();
        for (k, &l) in &self.key_lines {
            if let Some(rest) = k.strip_prefix("control_poles") {
                key_lines.insert(format!("poles{rest}"), l);
            }
        }
        let prefixed = |name: &str| format!("{CONTROL_PREFIX}{name}");
        let pole_sets = self
            .control_poles
            .iter()
            .map(|s| PoleSet {
                name: prefixed(&s.name),
                ..s.clone()
            })
            .collect();
        let mut emit = self.emit.clone();
        emit.selection.pole_sets = emit
            .selection
            .control_pole_sets
            .take()
            .map(|names| names.iter().map(|n| prefixed(n)).collect());
        emit.selection.step = Some(false);
        Some(Spec {
            synthesis: Synthesis::Controller,
            model: Model::Controller {
                b: inputs.b.clone(),
            },
            pole_sets,
            control_poles: Vec::new(),
            reference: None,
            noise: None,
            emit,
            key_lines,
            ..self.clone()
        })
    }
}

/// The names of a spec's states when it gives none: `x1`, `x2`, …, `xn`.
pub fn default_state_names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("x{i}")).collect()
}
