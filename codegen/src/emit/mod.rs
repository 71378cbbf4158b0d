//! Printers for [`crate::ir::Program`]s: C99 ([`c`]) and Rust ([`rust`]).
//!
//! Each program is lowered once into a checked, language-neutral function
//! AST ([`ast`]: input checks, guards, statements, output checks, writes,
//! return); both printers only format its nodes — one operation per
//! temporary, in the program's order, constants rounded to nearest — so
//! that the C (compiled without floating-point contraction, see the C
//! header) and the Rust f64 functions return bit-identical gains. A change
//! of the emitted checks or statements is a change of [`ast`].
//!
//! **Checks and the contract.** A generated function computes, without
//! any branch, the formula, an error bound (a gain: one magnitude per
//! operation times a priori γ_k constants; the update: a running bound of
//! every operation; `docs/accuracy.md`) and four flags — inputs finite; each validity
//! condition factor `f` clear of zero, `|f| > tol · Σ|terms of f|` (for a
//! single-term factor, `f ≠ 0`), `tol` = 2⁻⁴⁰ for f64 and 2⁻¹⁶ for f32
//! (exact powers of two); outputs finite; and the bound proving the
//! contract. One branch then returns the code of the first flag that fails
//! — −1, −(2 + i) for condition `i`, −1, [`ast::INACCURATE`] — or writes
//! the output and returns 0. On every failure the output is left
//! untouched. The contract, for every finite input: on return 0 the gain
//! is within ε · max|g| of the exact gain g (ε = 2⁻³⁴ for f64, 2⁻¹⁰ for
//! f32), and an update within ε · (max row term sum + floor) of the exact
//! update. Divisions run before the branch (IEEE non-stop arithmetic: a
//! division by a vanishing factor gives ±∞ or NaN, which the flags
//! reject).

pub mod acsl;
pub mod ast;
pub mod c;
pub mod codes;
pub mod matlab;
pub mod names;
pub mod python;
pub mod rust;
pub mod trace;

use crate::ir::{self, BuildError, Program, StepProgram};
use crate::linalg::scalar::exact_decimal;
use crate::spec::{EmitOptions, Spec};
use ast::{AstError, FunctionAst, Lowered};
use rug::{Integer, Rational};
use sha2::{Digest, Sha256};
use std::path::Path;

/// ε of the f64 contract: 2⁻³⁴ ≈ 5.8e-11 (`docs/accuracy.md`).
pub const EPS_BITS_F64: u32 = 34;
/// ε of the f32 contract: 2⁻¹⁰ ≈ 9.8e-4.
pub const EPS_BITS_F32: u32 = 10;

/// Guard tolerance for f64 (2⁻⁴⁰).
pub const TOL_F64: f64 = 9.094947017729282e-13;
/// Guard tolerance for f32 (2⁻¹⁶).
pub const TOL_F32: f32 = 1.5258789e-5;

/// The floating-point type of a generated function.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Float {
    F64,
    F32,
}

impl Float {
    /// `"f64"` or `"f32"`.
    pub fn name(self) -> &'static str {
        match self {
            Float::F64 => "f64",
            Float::F32 => "f32",
        }
    }
}

/// One generated gain function (both precisions).
#[derive(Clone, Debug)]
pub struct Function {
    /// The pole set's name (`control_<set>` for `[[control_poles]]`).
    pub pole_set: String,
    /// Which gain the function computes: an observer's L, or a state
    /// feedback K (a controller spec's, or an observer spec's
    /// `[[control_poles]]`).
    pub gain: crate::spec::Synthesis,
    pub program: Program,
    /// What the printers format.
    pub ast: Lowered,
    /// Round-off certificate over the spec's `[envelope]`, when it bounds
    /// every argument.
    pub certificate: Option<crate::certify::Certificate>,
    /// The fast path over the envelope (`<name>_<set>_envelope`), when the
    /// function has a certificate and every validity condition is proved
    /// nonzero on the box.
    pub envelope: Option<FastPath>,
    /// The pole set as the spec gives it (`values = [...]`, `symbols =
    /// [...]` or `coefficients = [...]`).
    pub poles: String,
    /// Every gain entry's formula, row-major, exactly as `polesynth derive`
    /// prints it (the `matrix` of `derive --json`).
    pub formulas: Vec<String>,
}

/// A gain function's fast path over the envelope.
#[derive(Clone, Debug)]
pub struct FastPath {
    /// The declared box, one interval per argument (exact).
    pub bx: Vec<crate::spec::Interval>,
    /// What the printers format.
    pub ast: Lowered,
}

/// The observer update's fast path over its box
/// (`<name>_step_envelope`).
#[derive(Clone, Debug)]
pub struct StepFastPath {
    /// The box, one interval per argument of the update's program
    /// (parameters, gain entries, states, measurements, known inputs;
    /// exact).
    pub bx: Vec<crate::spec::Interval>,
    /// Per-state absolute round-off bounds over the box.
    pub certificate: crate::certify::StepCertificate,
    /// What the printers format.
    pub ast: Lowered,
}

impl Function {
    /// Whether the function has a fast path over the envelope.
    pub fn has_fast_path(&self) -> bool {
        self.envelope.is_some()
    }
}

/// Everything the printers need for one spec.
#[derive(Clone, Debug)]
pub struct Unit {
    /// The spec's name (C prefix, Rust module name).
    pub name: String,
    /// The spec file as shown in the provenance comment.
    pub spec_file: String,
    /// SHA-256 of the spec file's text, hex.
    pub spec_hash: String,
    /// Observer or controller: the convention and the gain's name.
    pub synthesis: crate::spec::Synthesis,
    pub functions: Vec<Function>,
    /// The observer update `x̂⁺ = A x̂ + B u + L (C x̂ − y)` (observer specs;
    /// `B u` with known inputs).
    pub step: Option<StepProgram>,
    /// What the printers format of the update.
    pub step_ast: Option<Lowered>,
    /// The control law `u = K x̂` (`<name>_control_law`): written when the
    /// unit has a state feedback (a controller spec, or an observer spec's
    /// `[[control_poles]]`).
    pub law: Option<ir::LawProgram>,
    /// What the printers format of the control law.
    pub law_ast: Option<Lowered>,
    /// The update's certified fast path over its box, when the
    /// `[envelope]` bounds every argument ([`StepFastPath`]).
    pub step_envelope: Option<StepFastPath>,
    /// The spec's `[emit]` options.
    pub options: EmitOptions,
    /// The precisions written (`[emit] precisions`), f64 first.
    pub precisions: Vec<Float>,
    /// Whether the general gain functions are written (`[emit] general`);
    /// without them a pole set has only its fast path.
    pub general: bool,
    /// The unit's return codes ([`codes`]): one per condition, covering
    /// exactly what the written functions return.
    pub codes: codes::Table,
    /// The model as the spec gives it, for the head comment
    /// ([`trace::model_lines`]).
    pub model: Vec<String>,
    /// The spec's `[values]` the C values header writes (`[emit]
    /// values_header`; empty: no values header).
    pub values: Vec<(String, Rational)>,
}

impl Unit {
    /// Prefix of C functions and macros.
    pub fn c_prefix(&self) -> &str {
        self.options.prefix.as_deref().unwrap_or(&self.name)
    }

    /// The guard exponent of a precision: conditions fail below
    /// `2^-bits · Σ|terms|`.
    pub fn guard_bits(&self, ty: Float) -> u32 {
        match ty {
            Float::F64 => self.options.guard_bits_f64,
            Float::F32 => self.options.guard_bits_f32,
        }
    }

    /// `2^-bits`, exact.
    pub fn tolerance(&self, ty: Float) -> Rational {
        tolerance(&self.options, ty)
    }

    /// The ASTs of every function the unit writes (the `[emit]`
    /// selection: general functions, fast paths, update, precisions).
    pub fn asts(&self) -> impl Iterator<Item = &FunctionAst> {
        self.functions
            .iter()
            .flat_map(|f| {
                self.general
                    .then_some(&f.ast)
                    .into_iter()
                    .chain(f.envelope.as_ref().map(|e| &e.ast))
            })
            .chain(self.step_ast.as_ref())
            .chain(self.law_ast.as_ref())
            .chain(self.step_envelope.as_ref().map(|e| &e.ast))
            .flat_map(|l| self.precisions.iter().map(|&ty| l.get(ty)))
    }

    /// Whether a written function returns a code `pred` accepts.
    pub fn returns(&self, pred: impl Fn(&ast::Code) -> bool) -> bool {
        self.asts().any(|a| {
            a.body.iter().any(|s| match s {
                ast::Stmt::Branch { tests } => tests.iter().any(|(_, c)| pred(c)),
                _ => false,
            })
        })
    }

    /// The written precisions' names and ASTs of `l`.
    pub fn precision_asts<'a>(
        &'a self,
        l: &'a Lowered,
    ) -> impl Iterator<Item = (&'static str, &'a FunctionAst)> + 'a {
        self.precisions
            .iter()
            .map(move |&ty| (ty.name(), l.get(ty)))
    }

    /// The written precisions' names and bounds of certificate `c`.
    pub fn precision_bounds<'a>(
        &'a self,
        c: &'a crate::certify::Certificate,
    ) -> impl Iterator<Item = (&'static str, &'a crate::certify::Bound)> + 'a {
        self.precisions.iter().map(move |&ty| {
            (
                ty.name(),
                match ty {
                    Float::F64 => &c.f64,
                    Float::F32 => &c.f32,
                },
            )
        })
    }

    /// The observer gain functions: those the observer update is written
    /// under the name of (not the state feedbacks of `[[control_poles]]`).
    pub fn observer_functions(&self) -> impl Iterator<Item = &Function> {
        self.functions
            .iter()
            .filter(|f| f.gain == crate::spec::Synthesis::Observer)
    }

    /// Whether any function of the unit has a fast path over the envelope
    /// (the unit then defines the outside-the-box code).
    pub fn has_fast_paths(&self) -> bool {
        self.functions.iter().any(Function::has_fast_path) || self.step_envelope.is_some()
    }
}

/// The guard tolerance `2^-bits` of a precision under `options`, exact.
pub fn tolerance(options: &EmitOptions, ty: Float) -> Rational {
    let bits = match ty {
        Float::F64 => options.guard_bits_f64,
        Float::F32 => options.guard_bits_f32,
    };
    Rational::from((1, Integer::from(1) << bits))
}

/// Why a unit could not be built.
#[derive(Clone, Debug)]
pub enum EmitError {
    /// The program of a formula could not be built.
    Build(BuildError),
    /// A program could not be lowered to a function (a constant out of
    /// range of a precision).
    Ast(AstError),
    /// The Rust printer produced text that does not parse (a bug).
    RustSyntax(String),
    /// The `[emit]` selection (or a name) cannot be honoured: bad input at
    /// spec key `key`.
    Spec { key: String, message: String },
}

impl std::fmt::Display for EmitError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EmitError::Build(e) => e.fmt(f),
            EmitError::Ast(e) => e.fmt(f),
            EmitError::RustSyntax(e) => write!(f, "internal: generated Rust does not parse: {e}"),
            EmitError::Spec { key, message } => write!(f, "key `{key}`: {message}"),
        }
    }
}

impl std::error::Error for EmitError {}

impl EmitError {
    /// The spec key of an error in the spec's input (exit 2), `None` for
    /// a job failure.
    pub fn key(&self) -> Option<&str> {
        match self {
            EmitError::Spec { key, .. } => Some(key),
            _ => None,
        }
    }
}

impl From<BuildError> for EmitError {
    fn from(e: BuildError) -> Self {
        EmitError::Build(e)
    }
}

impl From<AstError> for EmitError {
    fn from(e: AstError) -> Self {
        EmitError::Ast(e)
    }
}

/// Hex SHA-256 of `text`.
pub fn sha256_hex(text: &str) -> String {
    Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The spec path as shown in generated files: relative to the current
/// directory when below it, with `/` separators, so output does not depend
/// on where the repository is checked out.
pub fn display_path(path: &Path) -> String {
    let rel = std::env::current_dir()
        .ok()
        .and_then(|cwd| path.strip_prefix(&cwd).ok().map(Path::to_path_buf))
        .unwrap_or_else(|| path.to_path_buf());
    rel.components()
        .filter_map(|c| match c {
            std::path::Component::CurDir => None,
            c => Some(c.as_os_str().to_string_lossy().into_owned()),
        })
        .collect::<Vec<_>>()
        .join("/")
}

/// Checks that `unit` writes what the `[emit]` selection asks for: every
/// selected pole set has a function (with `general = false`, its fast
/// path), `envelope = true` gives at least one fast path, and the unit
/// writes at least one function. The loader refuses what it can decide
/// from the spec alone; this check needs the certificates.
pub fn select(spec: &Spec, unit: &Unit) -> Result<(), EmitError> {
    let sel = &spec.emit.selection;
    let fail = |key: &str, message: String| {
        Err(EmitError::Spec {
            key: key.to_string(),
            message,
        })
    };
    if !unit.general {
        if let Some(f) = unit.functions.iter().find(|f| f.envelope.is_none()) {
            let why = if sel.envelope == Some(false) {
                "envelope = false"
            } else if f.certificate.is_none() {
                "the [envelope] does not bound every argument of its gain"
            } else {
                "not every validity condition is proved nonzero on the [envelope]"
            };
            return fail(
                "emit.general",
                format!(
                    "general = false, but pole set `{}` has no fast path over the envelope \
                     ({why}), so nothing would be written for it; select general functions or \
                     leave it out of pole_sets",
                    f.pole_set
                ),
            );
        }
    }
    if sel.envelope == Some(true) && !unit.has_fast_paths() {
        return fail(
            "emit.envelope",
            "envelope = true, but no selected pole set has a certified fast path over the \
             [envelope] (every argument bounded, every condition proved nonzero)"
                .to_string(),
        );
    }
    if unit.asts().next().is_none() {
        return fail(
            "emit.general",
            "the selection writes no function".to_string(),
        );
    }
    Ok(())
}

pub use crate::linalg::scalar::to_f32_nearest;

/// A constant as a literal of `ty` (without sign handling: negative
/// constants print with a leading `-`), or `None` when it does not fit.
pub fn literal(q: &Rational, ty: Float) -> Option<String> {
    let s = match ty {
        Float::F64 => {
            let x = crate::linalg::scalar::to_f64_nearest(q);
            if !x.is_finite() {
                return None;
            }
            format!("{x:?}")
        }
        Float::F32 => {
            let x = to_f32_nearest(q);
            if !x.is_finite() {
                return None;
            }
            format!("{x:?}")
        }
    };
    // `{:?}` prints the shortest string that rounds back; make sure it reads
    // as a floating literal in both languages (`4` → `4.0`, `1e-5` stays).
    Some(if s.contains('.') || s.contains('e') || s.contains("inf") {
        s
    } else {
        format!("{s}.0")
    })
}

/// Provenance lines shared by the C and Rust files (without comment marks).
pub fn provenance(unit: &Unit) -> Vec<String> {
    let mut lines = vec![
        format!(
            "Generated by polesynth {} from {} -- do not edit; regenerate with `polesynth generate`.",
            env!("CARGO_PKG_VERSION"),
            unit.spec_file
        ),
        format!("Spec file SHA-256: {}", unit.spec_hash),
    ];
    lines.extend(unit.model.iter().cloned());
    lines.extend([format!(
        "Synthesis: {}; the gain {} places the spectrum of {}.",
        unit.synthesis.as_str(),
        unit.synthesis.gain_name(),
        unit.synthesis.convention()
    )]);
    lines.extend([
        "Return codes: 0 success, or one of this unit's codes (one per condition, the same \
         number in every function that tests it; on failure the output is left untouched), \
         each with the written functions that return it and what the caller should do:"
            .to_string(),
    ]);
    for e in &unit.codes.entries {
        lines.push(format!(
            "  {} {}: {}. Returned by: {}. Caller: {}.",
            e.value,
            e.name,
            e.meaning,
            e.functions.join(", "),
            e.action
        ));
    }
    lines.extend([
        format!(
            "Contract: on return 0, every gain function's written gain G satisfies \
             max_i |G_i - g_i| <= eps * max_i |g_i|, where g is the exact value of the formula at \
             the exact (binary) inputs, for every finite input whatsoever; eps is stated per \
             function (2^-{} for f64, 2^-{} for f32 unless stated otherwise). The observer update \
             satisfies max_i |x_next_i - X_i| <= eps * (max_i tau_i + floor), X the exact update and \
             tau_i the sum of |terms| of its row i at the exact inputs.",
            EPS_BITS_F64, EPS_BITS_F32
        ),
    ]);
    lines.extend(review_lines(unit));
    lines
}

/// What a reviewer of a vendored directory needs besides the code and the
/// codes: the rounding model the contracts assume, how the general
/// functions prove their contract at run time, and, when a function is
/// certified over the `[envelope]`, how the certificate was obtained — in
/// the file itself, so that the vendored files cite nothing outside them.
fn review_lines(unit: &Unit) -> Vec<String> {
    let mut lines = vec![format!(
        "Rounding model (every contract and certificate below assumes it): IEEE 754 \
         binary64/binary32 arithmetic, round to nearest ties to even, {UNDERFLOW_MODES}, \
         overflow to infinity, no traps, every operation rounded once: no contraction into \
         fused multiply-adds (C: compile with -ffp-contract=off, which is GCC's default in ISO \
         C mode, and FLT_EVAL_METHOD == 0; Rust never contracts); with u the unit roundoff \
         (2^-53, 2^-24) and lambda the smallest normal number (2^-1022, 2^-126), every rounded \
         operation, sums and differences included (flush-to-zero may flush them), errs by at \
         most u |result| + lambda; every literal of the bounds is a normal number, so \
         denormals-are-zero reads each as written."
    )];
    // The functions with a run-time bound: the general gains and the update.
    let apriori = unit.options.bound == crate::spec::ErrorBound::APriori;
    if unit.general && apriori && !unit.functions.is_empty() {
        lines.push(
            "How the general gain functions prove their contract on every call (an a-priori \
             bound, Higham's gamma_k form): each operation's error is at most a constant \
             gamma_k, fixed at generation time, times a magnitude the function computes beside \
             the formula (one per operation, at least the floor F = lambda/u, which absorbs \
             underflow in every mode); a quotient by an inexact divisor b only where |b| exceeds \
             its error bound; the function returns 0 only when B times the sum of the outputs' \
             magnitudes proves the stated eps (the bound multiplies the magnitudes of cancelled \
             operands, so it may refuse, with INACCURATE, inputs a running bound would accept); \
             a NaN or an infinity anywhere makes a final test false, so such a call returns a \
             code."
                .to_string(),
        );
    }
    if (unit.general && !apriori) || unit.step_ast.is_some() || unit.law_ast.is_some() {
        lines.push(
        "How the running-bound functions (the update, the control law, and the general gains \
         under [emit] bound = \"running\") prove their contract on every call: next to \
         each operation of the formula they compute, in their own precision and rounded so that it can only \
         grow, a bound of that operation's accumulated error (a running error bound: e_a + e_b \
         + u |x| + lambda for x = a +- b, |a| e_b + e_a |b| + e_a e_b + u |x| + lambda for x = a * b, and \
         a quotient by a computed divisor b only where |b| exceeds its error bound, which \
         proves the exact divisor nonzero), and return 0 only when the \
         outputs' bound proves the stated eps; a NaN or an infinity anywhere makes a final test \
         false (comparisons with NaN are false), so such a call returns a code."
            .to_string(),
        );
    }
    if unit.functions.iter().any(|f| f.certificate.is_some()) {
        lines.push(
            "How the certified bounds over the spec's [envelope] were obtained, at generation \
             time: the box is covered by sub-boxes; on each, for every operation of the \
             function (the same operations in the same order, the constants as printed), an \
             interval enclosing its exact value at every input of the sub-box (interval \
             arithmetic rounded outward) and a bound of its accumulated round-off under the \
             rounding model above (bound arithmetic rounded upward), propagated operation by \
             operation; a sub-box where an operation might overflow or divide by an interval \
             containing 0 is not certified. The stated B and b_i are the largest over the cover. \
             Every validity condition of a fast path was proved nonzero on the box exactly \
             (rational interval enclosures of its terms). `polesynth generate --gappa DIR` \
             writes Gappa scripts that re-prove each bound independently."
                .to_string(),
        );
    }
    lines
}

/// The underflow modes every contract holds in, as the headers state them
/// (`docs/accuracy.md`, section 1; `docs/contract.md`).
const UNDERFLOW_MODES: &str = "gradual underflow or flush-to-zero with or without \
     denormals-are-zero (x86 MXCSR FTZ|DAZ, ARM FPSCR.FZ / FPCR.FZ); under denormals-are-zero \
     the exact inputs are the arguments as the FPU reads them, a subnormal argument being zero";

/// `-3 - k CONDITION_k` of a factor in the unit's table.
fn condition_code_text(unit: &Unit, factor: &str) -> String {
    match unit.codes.condition_index(factor) {
        Some(k) => format!("{} CONDITION_{k}", codes::condition_value(k)),
        None => "-".to_string(),
    }
}

/// `2^-bits` with its decimal value.
fn power_text(bits: u32) -> String {
    format!("2^-{bits} (~{:.2e})", 0.5f64.powi(bits as i32))
}

/// A positive power of two `q` as `2^k`.
fn pow2_text(q: &Rational) -> String {
    let (n, d) = (q.numer(), q.denom());
    if *n == 1 {
        format!("2^-{}", d.significant_bits() - 1)
    } else {
        format!("2^{}", n.significant_bits() - 1)
    }
}

/// The contract and worst-case operation count lines of a function.
fn contract_doc(unit: &Unit, l: &Lowered) -> Vec<String> {
    let mut out = Vec::new();
    for (name, a) in unit.precision_asts(l) {
        let Some(c) = &a.contract else {
            continue;
        };
        let eps = power_text(c.eps_bits);
        let out_name = match a.kind {
            ast::Kind::Law { .. } => ("u", "U"),
            _ => ("x_next", "X"),
        };
        let statement = match (&a.kind, &c.floor) {
            (k, Some(floor)) if k.is_update() => format!(
                "on return 0, max_i |{}_i - {}_i| <= {eps} * (max_i tau_i + {})",
                out_name.0,
                out_name.1,
                if *floor == 0 {
                    "0".to_string()
                } else {
                    pow2_text(floor)
                }
            ),
            (k, None) if k.is_update() => format!(
                "on return 0, max_i |{}_i - {}_i| <= {eps} * max_i tau_i",
                out_name.0, out_name.1
            ),
            _ if c.smallest_sum == 0 => {
                format!("on return 0, the gain is exact (eps = {eps} holds trivially)")
            }
            _ => format!(
                "on return 0, max_i |G_i - g_i| <= {eps} * max_i |g_i|; returns INACCURATE \
                 also when sum_i |G_i| < {}",
                pow2_text(&c.smallest_sum)
            ),
        };
        out.push(format!("Contract ({name}): {statement}."));
        out.push(format!(
            "Worst case ({name}, every call; guards and error bound included): {}.",
            a.counts()
        ));
    }
    out
}

/// Per-function documentation lines shared by the printers.
pub fn function_doc(unit: &Unit, f: &Function) -> Vec<String> {
    let p = &f.program;
    let mut out = vec![
        format!(
            "Pole set `{}`: {} ({}x{}, row-major), arguments ({}).",
            f.pole_set,
            f.gain.gain_name(),
            p.rows,
            p.cols,
            p.arguments.join(", ")
        ),
        format!("Formula: {}.", p.formula_counts()),
        format!("Guards: {}.", p.guard_counts()),
    ];
    if f.gain != unit.synthesis {
        // A `[[control_poles]]` set of an observer spec.
        out.insert(
            1,
            format!(
                "State feedback u = K x_hat through the known inputs B: K places the \
                 spectrum of {}.",
                f.gain.convention()
            ),
        );
    }
    out.extend(trace::function_lines(unit, f));
    out.extend(contract_doc(unit, &f.ast));
    out.extend(named_doc(p));
    if p.guards.is_empty() {
        out.push("Conditions: none.".to_string());
    } else {
        out.push("Conditions (unit code: factor that must not vanish):".to_string());
        for g in &p.guards {
            out.push(format!(
                "  {}: {}{}",
                condition_code_text(unit, &g.text),
                g.text,
                if g.in_formula {
                    ""
                } else {
                    " (needed by the derivation, not a denominator)"
                }
            ));
        }
    }
    if let Some(c) = &f.certificate {
        out.push(
            "Certified accuracy for inputs in the spec's [envelope] (rounding model and certificate \
             method: \"Rounding model\" and \"How the certified bounds\" in this file): \
             max_i |gain_i - exact_i| <= B * max_i |exact_i|, and per entry \
             |gain_i - exact_i| <= b_i * |exact_i| (- where the entry may vanish):"
                .to_string(),
        );
        for (name, b) in unit.precision_bounds(c) {
            let e: Vec<String> = b
                .entries
                .iter()
                .map(|x| x.map_or("-".to_string(), crate::certify::bound_text))
                .collect();
            out.push(format!(
                "  {name}: B = {}; b = [{}]",
                crate::certify::bound_text(b.normwise),
                e.join(", ")
            ));
        }
    }
    out
}

/// Documentation lines of the fast path over the envelope of `f`, shared
/// by the printers: what it computes, the box test, the contract (the
/// certificate's bounds) and the operation counts.
/// The lines naming the spec's `[names]` a program computes once (none
/// when it computes none).
fn named_doc(p: &ir::Program) -> Vec<String> {
    if p.named.is_empty() {
        return Vec::new();
    }
    let mut out = vec![
        "Computed through the spec's [names], each once (smaller than from the arguments alone):"
            .to_string(),
    ];
    out.extend(p.named.iter().map(|q| format!("  {}", q.describe(p))));
    out
}

/// A fast path's box as `name in [lo, hi]`, exact decimals.
fn box_text(arguments: &[String], bx: &[crate::spec::Interval]) -> String {
    arguments
        .iter()
        .zip(bx)
        .map(|(a, iv)| {
            format!(
                "{a} in [{}, {}]",
                exact_decimal(&iv.lo),
                exact_decimal(&iv.hi)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// A fast path's conditions, proved on its box instead of tested.
fn proved_conditions_line(p: &Program) -> String {
    if p.guards.is_empty() {
        "Conditions: none.".to_string()
    } else {
        let conds: Vec<&str> = p.guards.iter().map(|g| g.text.as_str()).collect();
        format!(
            "Conditions proved nonzero on the box, not tested at run time: {}.",
            conds.join(", ")
        )
    }
}

pub fn envelope_doc(unit: &Unit, f: &Function) -> Vec<String> {
    let (Some(l), Some(c)) = (&f.envelope, &f.certificate) else {
        return Vec::new();
    };
    let p = &f.program;
    let general = format!("{}_{}", unit.c_prefix(), f.pole_set);
    let set = &f.pole_set;
    let general = if unit.general {
        format!("the general function ({general}; `{set}` in Rust)")
    } else {
        "the general function (not written: [emit] general = false)".to_string()
    };
    let mut out = vec![
        format!(
            "Fast path of pole set `{}` over the spec's [envelope]: {} ({}x{}, row-major), \
             arguments ({}). The formula's operations of {general} in the same order (the same \
             gain, bit for bit, wherever that one returns 0), without its guards and running \
             error bound.",
            f.pole_set,
            f.gain.gain_name(),
            p.rows,
            p.cols,
            p.arguments.join(", ")
        ),
        format!(
            "Box test (branch-free, then one branch; every comparison is false for a NaN): {}. \
             Each end is the number of the format nearest inside the declared interval (lower \
             end rounded up, upper end rounded down), so an accepted input lies in the \
             certified box.",
            box_text(&p.arguments, &l.bx)
        ),
        format!(
            "Outside the box, or NaN: returns OUTSIDE_ENVELOPE ({}), gain untouched.",
            ast::OUTSIDE_ENVELOPE
        ),
    ];
    if !unit.general {
        // The general function's comment is not written: the formulas here.
        out.extend(trace::function_lines(unit, f));
    }
    out.push(proved_conditions_line(p));
    out.push(
        "Contract: on return 0, max_i |gain_i - exact_i| <= B * max_i |exact_i|, and per entry \
         |gain_i - exact_i| <= b_i * |exact_i| (- where the entry may vanish), exact_i the \
         formula at the exact (binary) inputs (rounding model and certificate method: \
         \"Rounding model\" and \"How the certified bounds\" in this file):"
            .to_string(),
    );
    for ((name, b), (_, a)) in unit.precision_bounds(c).zip(unit.precision_asts(&l.ast)) {
        let e: Vec<String> = b
            .entries
            .iter()
            .map(|x| x.map_or("-".to_string(), crate::certify::bound_text))
            .collect();
        out.push(format!(
            "  {name}: B = {}; b = [{}]; every call: {}.",
            crate::certify::bound_text(b.normwise),
            e.join(", "),
            a.counts()
        ));
    }
    out
}

/// Documentation lines of the control law, shared by the printers.
pub fn law_doc(unit: &Unit, s: &ir::LawProgram) -> Vec<String> {
    let mut out = vec![
        format!(
            "Control law u = K x, the state feedback of any pole set's K ({p}x{n}, \
             row-major): {n} states (the estimate x_hat of the observer update, or the \
             measured state), {p} input(s). Each u_i sums K[i][j] x[j] in j order; no \
             parameters, no conditions. Pass the gain a pole set's function returned 0 for.",
            p = s.p,
            n = s.n
        ),
        format!("Law: {}.", s.program.formula_counts()),
    ];
    if let Some(l) = &unit.law_ast {
        out.extend(contract_doc(unit, l));
    }
    out.push("Conditions: none.".to_string());
    out
}

/// Documentation lines of the observer update, shared by the printers.
pub fn step_doc(unit: &Unit, s: &StepProgram) -> Vec<String> {
    let p = &s.program;
    let g = unit.synthesis.gain_name();
    // With known inputs the update adds B u (the names are `inputs`).
    let (bu, inputs, matrices) = if s.p > 0 {
        let names = s.input_names.join(", ");
        (
            " + B u",
            format!(", {} known input(s) u ({names})", s.p),
            "A, B or C",
        )
    } else {
        ("", String::new(), "A or C")
    };
    let form = if s.current {
        format!(
            "Current-estimator update: the time update x_pred = A x{bu} (x the estimate \
             x(k-1|k-1), u the input over that step), then x_next = x_pred + {g} (C x_pred - y) \
             with the measurement y = y(k), so x_next is x(k|k); the pole sets place the \
             spectrum of the error dynamics (I + {g} C) A. The innovation C x_pred - y is formed first, then scaled by {g}"
        )
    } else {
        format!(
            "Observer update x_next = A x{bu} + {g} (C x - y), the innovation form: the \
             innovation C x - y is formed first, then scaled by {g}"
        )
    };
    let mut out = vec![
        format!(
            "{form}, which keeps the round-off of large gains off the state. {n} states, \
             {m} measurement(s){inputs}, parameters ({}); {g} is the gain of any pole set \
             ({n}x{m}, row-major). x_next may be the same array as x.",
            p.arguments[..s.parameters].join(", "),
            n = s.n,
            m = s.m,
        ),
        format!("Update: {}.", p.formula_counts()),
    ];
    if let Some(l) = &unit.step_ast {
        out.extend(contract_doc(unit, l));
    }
    if p.guards.is_empty() {
        out.push("Conditions: none.".to_string());
    } else {
        out.push(format!(
            "Conditions (unit code: factor of a denominator of {matrices} that must not vanish):"
        ));
        for g in &p.guards {
            out.push(format!(
                "  {}: {}",
                condition_code_text(unit, &g.text),
                g.text
            ));
        }
    }
    out
}

/// Documentation lines of the observer update's fast path over its box,
/// shared by the printers.
pub fn step_envelope_doc(unit: &Unit, s: &StepProgram, fast: &StepFastPath) -> Vec<String> {
    let p = &s.program;
    let g = unit.synthesis.gain_name();
    let bu = if s.p > 0 { " + B u" } else { "" };
    let general = format!("{}_step", unit.c_prefix());
    let mut out = vec![
        format!(
            "Fast path of the observer update over its box: x_next = A x{bu} + {g} (C x - y), \
             the operations of {general} (`step` in Rust) in the same order (the same \
             x_next, bit for bit, wherever that one returns 0), without its finiteness tests, \
             guards and running error bound. x_next may be the same array as x."
        ),
        format!(
            "Box test (branch-free, then one branch; every comparison is false for a NaN): {}. \
             The {g} box is the hull, widened by their certified round-off, of the gains the \
             unit's fast paths return on the [envelope] ({}); the others come from [envelope]'s \
             parameters and its x, y and u bounds. Each end is the number of the format \
             nearest inside the interval, so an accepted input lies in the certified box.",
            box_text(&p.arguments, &fast.bx),
            unit.functions
                .iter()
                .filter(|f| f.has_fast_path())
                .map(|f| format!("{}_{}_envelope", unit.c_prefix(), f.pole_set))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        format!(
            "Outside the box, or NaN: returns OUTSIDE_ENVELOPE ({}), x_next untouched.",
            ast::OUTSIDE_ENVELOPE
        ),
    ];
    out.push(proved_conditions_line(p));
    out.push(
        "Contract: on return 0, |x_next_i - X_i| <= b_i for every state i, X the exact update \
         at the exact (binary) inputs (IEEE round to nearest, no contraction; absolute bounds, \
         certified over the whole box, no running bound at run time):"
            .to_string(),
    );
    for &ty in &unit.precisions {
        let fmt = match ty {
            Float::F64 => crate::certify::Format::Binary64,
            Float::F32 => crate::certify::Format::Binary32,
        };
        let b: Vec<String> = fast
            .certificate
            .get(fmt)
            .iter()
            .map(|&x| crate::certify::bound_text(x))
            .collect();
        out.push(format!(
            "  {}: b = [{}]; every call: {}.",
            ty.name(),
            b.join(", "),
            fast.ast.get(ty).counts()
        ));
    }
    out
}
