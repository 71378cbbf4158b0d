//! The function AST: one language-neutral description of each generated
//! function and precision, built once from an [`ir::Program`] (a gain
//! function) or an [`ir::StepProgram`] (the observer update) and checked
//! before any printer sees it. The C ([`super::c`]) and Rust
//! ([`super::rust`]) printers only format its nodes, so the two languages
//! run the same comparisons, the same operations in the same order and the
//! same constants — bit-identity of their results follows from the
//! structure, not from two printers kept in step by hand.
//!
//! A function is a list of [`Stmt`]s over [`Value`]s:
//! - [`Stmt::Let`] defines a temporary by one operation ([`Expr`]);
//! - [`Stmt::Flag`] defines a boolean: every [`Check`] of a list holds,
//!   combined without short-circuit (constant work on every path);
//! - [`Stmt::Branch`] is the one branch of the success path: unless every
//!   flag holds it returns the [`Code`] of the first flag that does not;
//! - [`Stmt::Write`] stores an output entry; [`Stmt::ReturnOk`] ends the
//!   success path.
//!
//! The lowering ([`lower`]) emits, in order: the program's operations; the
//! error bound of the outputs — for a gain, the a-priori bound (Higham's
//! γ_k form: one computed magnitude per operation, see [`signs`] and
//! `apriori_bound`), for the observer update a running error bound of
//! every operation (`docs/accuracy.md` proves both); the flags — inputs finite, each
//! condition factor clear of zero, outputs finite, the accuracy test —;
//! the branch; the writes; the success return.
//!
//! The fast path over the envelope ([`envelope`]) is a second function of
//! the same program, for a box the certificate covers: one flag (every
//! input within its box), the branch, the formula's operations in the
//! program's order, the writes and the success return.
//!
//! [`FunctionAst::check`] enforces what the printers rely on: every
//! temporary and flag is defined once and before it is read, every input
//! and output index is in range, every output is written exactly once, no
//! flag, branch or definition comes after the first write (a failing call
//! leaves the output untouched), there is exactly one branch and the body
//! ends with the only `ReturnOk`.
//!
//! **Extension points** (each is one place here plus one formatting arm in
//! each printer):
//! - a new kind of function input (as the known inputs `u` of the
//!   observer update, [`InputRole::Input`]): a variant of [`InputRole`];
//! - a new precondition: a [`Stmt::Flag`] of [`Check::Compare`]s pushed by
//!   [`lower`] with a new [`Code`], listed in the [`Stmt::Branch`] where its
//!   code should win (as the box test of [`envelope`]);
//! - a new return code: a variant of [`Code`];
//! - annotations a printer derives from the checks (e.g. ACSL `requires`
//!   clauses in C): read the `Flag` statements and the branch of the AST.
//!
//! [`ir::Program`]: crate::ir::Program
//! [`ir::StepProgram`]: crate::ir::StepProgram

use super::{literal, tolerance, Float};
use crate::ir::{NodeId, Op, Program, StepArgument, StepProgram};
use crate::spec::{EmitOptions, Interval};
use rug::{Integer, Rational};
use std::collections::HashMap;
use std::fmt;

/// A constant of the function's precision, finite.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Literal {
    /// `|value|` as the shortest decimal that reads back to it, always a
    /// floating literal (`4.0`, `1e-5`), without a type suffix.
    pub magnitude: String,
    pub negative: bool,
    /// The exact constant `|q|` the literal rounds, when the literal is not
    /// a short exact decimal (more than 12 significant characters, or not
    /// equal to the constant): what a reviewer checks against `derive`,
    /// printed beside it (`4/3`, `2^-53`).
    pub exact: Option<String>,
}

impl Literal {
    /// The literal of `q` rounded to nearest in `ty`; an error when `q`
    /// rounds to infinity.
    pub fn new(q: &Rational, ty: Float) -> Result<Literal, AstError> {
        let magnitude = literal(&q.clone().abs(), ty)
            .ok_or_else(|| AstError(format!("constant {q} overflows")))?;
        let abs = q.clone().abs();
        let exact = (!short_exact(&magnitude, &abs)).then(|| exact_text(&abs));
        Ok(Literal {
            magnitude,
            negative: *q < 0,
            exact,
        })
    }
}

/// Whether `text` (a decimal literal) is short (at most 12 characters)
/// and exactly `q`.
fn short_exact(text: &str, q: &Rational) -> bool {
    text.len() <= 12 && crate::linalg::scalar::exact_decimal(q) == text.trim_end_matches(".0")
        || text.len() <= 12 && format!("{}.0", crate::linalg::scalar::exact_decimal(q)) == text
}

/// The exact value of a positive constant: `2^k` for a power of two, the
/// exact decimal when it has at most 20 characters, `m*2^-k` for a small
/// multiple of a tiny power of two (the bound's floors, `3*2^-1021`,
/// whose `p/q` would be a 300-digit denominator), else `p/q`.
pub fn exact_text(q: &Rational) -> String {
    let (n, d) = (q.numer(), q.denom());
    if *n == 1 && d.is_power_of_two() && *d > 1 {
        return format!("2^-{}", d.significant_bits() - 1);
    }
    if d.is_power_of_two() && d.significant_bits() > 64 && n.significant_bits() <= 16 {
        return format!("{n}*2^-{}", d.significant_bits() - 1);
    }
    if *d == 1 && n.is_power_of_two() && n.significant_bits() > 20 {
        return format!("2^{}", n.significant_bits() - 1);
    }
    let dec = crate::linalg::scalar::exact_decimal(q);
    if dec.len() <= 20 && !dec.contains('/') {
        dec
    } else {
        format!("{n}/{d}")
    }
}

/// What a statement reads.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Value {
    /// Input `i` of [`FunctionAst::inputs`].
    Input(usize),
    /// Temporary `i` of [`FunctionAst::temps`].
    Temp(usize),
    Const(Literal),
}

/// One operation, one rounding.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Expr {
    Neg(Value),
    /// `|x|` by compare-and-negate (no libm).
    Abs(Value),
    Add(Value, Value),
    Sub(Value, Value),
    Mul(Value, Value),
    Div(Value, Value),
    /// `lhs op rhs ? then : otherwise`, exact (a compare and a select).
    Select {
        lhs: Value,
        op: Cmp,
        rhs: Value,
        then: Value,
        otherwise: Value,
    },
}

impl Expr {
    /// The operands, in order.
    pub fn operands(&self) -> Vec<&Value> {
        match self {
            Expr::Neg(a) | Expr::Abs(a) => vec![a],
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => vec![a, b],
            Expr::Select {
                lhs,
                rhs,
                then,
                otherwise,
                ..
            } => vec![lhs, rhs, then, otherwise],
        }
    }
}

/// The right-hand side of a comparison: a value, or a product of two
/// values rounded once.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Term {
    Value(Value),
    Product(Value, Value),
}

/// A comparison operator. Every comparison is false for a NaN operand.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Cmp {
    Less,
    Greater,
    GreaterEqual,
    LessEqual,
}

impl Cmp {
    /// The operator's text (the same in C and Rust).
    pub fn symbol(self) -> &'static str {
        match self {
            Cmp::Less => "<",
            Cmp::Greater => ">",
            Cmp::GreaterEqual => ">=",
            Cmp::LessEqual => "<=",
        }
    }
}

/// A test that holds on the success path.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Check {
    /// The value is neither NaN nor ±∞.
    Finite(Value),
    /// `lhs op rhs`.
    Compare { lhs: Value, op: Cmp, rhs: Term },
}

impl Check {
    /// The values the check reads, in order.
    pub fn reads(&self) -> Vec<&Value> {
        self.values()
    }

    fn values(&self) -> Vec<&Value> {
        match self {
            Check::Finite(v) => vec![v],
            Check::Compare { lhs, rhs, .. } => {
                let mut out = vec![lhs];
                match rhs {
                    Term::Value(v) => out.push(v),
                    Term::Product(a, b) => out.extend([a, b]),
                }
                out
            }
        }
    }
}

/// A failure code of a function (the success code is implied by
/// [`Stmt::ReturnOk`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Code {
    /// −1: an input is NaN or infinite.
    NonFinite,
    /// −2: every input is finite, but an output is not (it overflowed).
    Overflow,
    /// Condition factor `i` of the function is too close to zero (the
    /// unit's code table, [`super::codes`], numbers it for the unit).
    Condition(usize),
    /// [`INACCURATE`]: the error bound does not prove the stated accuracy.
    Inaccurate,
    /// [`OUTSIDE_ENVELOPE`]: an input of a fast path lies outside the
    /// certified box, or is NaN.
    OutsideEnvelope,
}

/// The return code "accuracy not guaranteed": the same in every unit and
/// outside the range −(3 + k) of the condition codes (at most 32764
/// conditions per unit, so that every code fits a 16-bit `int`).
pub const INACCURATE: i32 = -32767;

/// The largest number of condition factors a function may have.
pub const MAX_CONDITIONS: usize = 32764;

/// The return code "an input is outside the certified box" of the fast
/// paths over the envelope ([`envelope`]): the one 16-bit code left below
/// [`INACCURATE`], printed in C as `(-32767 - 1)` so that its type is `int`
/// also where `int` has 16 bits.
pub const OUTSIDE_ENVELOPE: i32 = -32768;

/// One statement.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Stmt {
    /// `temps[temp] = expr`, a constant of the rest of the function.
    Let {
        temp: usize,
        expr: Expr,
        /// What the value is, for a comment next to it (a quantity of the
        /// spec's `[names]`).
        note: Option<String>,
    },
    /// `flags[flag]` = every check holds, evaluated without short-circuit.
    Flag {
        flag: usize,
        checks: Vec<Check>,
        /// What the checks test, for a comment next to them.
        note: Option<String>,
    },
    /// Unless every listed flag holds, return the code of the first one
    /// that does not.
    Branch { tests: Vec<(usize, Code)> },
    /// Output entry `output` (row-major) takes `value`.
    Write { output: usize, value: Value },
    /// Return success.
    ReturnOk,
}

/// What an input of the function is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputRole {
    /// A spec parameter or pole symbol, passed by value.
    Parameter,
    /// `gain[row][col]` of the observer update.
    Gain { row: usize, col: usize },
    /// `x[j]`, the state estimate of the observer update.
    State(usize),
    /// `y[k]`, the measurement of the observer update.
    Measurement(usize),
    /// `u[l]`, a known input of the observer update (specs with `B`).
    Input(usize),
}

/// An input of the function.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Input {
    /// The spec's name for a parameter; a descriptive name otherwise.
    pub name: String,
    pub role: InputRole,
}

/// What the function computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A gain matrix, `rows × cols`, row-major.
    Gain { rows: usize, cols: usize },
    /// The observer update: `n` states from `m` measurements.
    Step { n: usize, m: usize },
    /// The control law `u = K x̂`: `p` inputs from `n` states (K is p×n,
    /// the stride of its [`InputRole::Gain`] entries is `n`). Its contract
    /// is the update's: relative to the sum of |terms| of each row.
    Law { p: usize, n: usize },
}

impl Kind {
    /// Number of output entries.
    pub fn outputs(self) -> usize {
        match self {
            Kind::Gain { rows, cols } => rows * cols,
            Kind::Step { n, .. } => n,
            Kind::Law { p, .. } => p,
        }
    }

    /// The row stride of the gain argument (`gain[row * stride + col]`) of
    /// an update or a control law; 0 for a gain function (no such input).
    pub fn gain_stride(self) -> usize {
        match self {
            Kind::Step { m, .. } => m,
            Kind::Law { n, .. } => n,
            Kind::Gain { .. } => 0,
        }
    }

    /// Whether the contract is the update's, relative to each row's sum of
    /// |terms| (the observer update and the control law).
    pub fn is_update(self) -> bool {
        matches!(self, Kind::Step { .. } | Kind::Law { .. })
    }
}

/// What a return of 0 guarantees (`docs/accuracy.md`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Contract {
    /// ε, a power of two: `2^-eps_bits`.
    pub eps_bits: u32,
    /// The absolute floor of the update's contract (`None` for a gain):
    /// `max_i |x̂⁺_i − x⁺_i| ≤ ε · (max_i τ_i + floor)`.
    pub floor: Option<Rational>,
    /// The smallest `Σ |ĝ_i|` a gain function accepts (below it the call
    /// returns the inaccurate code).
    pub smallest_sum: Rational,
}

/// Operation counts of a whole function body (every statement runs on
/// the success path, so this is also its worst case).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub add: usize,
    /// Subtractions and negations.
    pub sub: usize,
    pub mul: usize,
    pub div: usize,
    /// Comparisons (an `|x|` is one; a finiteness test two).
    pub cmp: usize,
    /// Boolean `&` of the flags and the branch.
    pub logic: usize,
    /// Conditional branches on the success path.
    pub branches: usize,
}

impl Counts {
    pub fn arithmetic(&self) -> usize {
        self.add + self.sub + self.mul + self.div
    }
}

impl fmt::Display for Counts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ops ({} +, {} -, {} *, {} /), {} comparisons, {} boolean ands, {} branch{}",
            self.arithmetic(),
            self.add,
            self.sub,
            self.mul,
            self.div,
            self.cmp,
            self.logic,
            self.branches,
            if self.branches == 1 { "" } else { "es" }
        )
    }
}

/// One generated function in one precision.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FunctionAst {
    pub ty: Float,
    pub kind: Kind,
    pub inputs: Vec<Input>,
    /// Temporary names, in order of definition.
    pub temps: Vec<String>,
    /// Flag names, in order of definition.
    pub flags: Vec<String>,
    pub body: Vec<Stmt>,
    /// What a return of 0 guarantees for every finite input (the general
    /// functions); `None` for a fast path over the envelope, whose
    /// guarantee is the certificate over its box.
    pub contract: Option<Contract>,
}

/// The AST of one function in both precisions.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Lowered {
    pub f64: FunctionAst,
    pub f32: FunctionAst,
}

impl Lowered {
    pub fn get(&self, ty: Float) -> &FunctionAst {
        match ty {
            Float::F64 => &self.f64,
            Float::F32 => &self.f32,
        }
    }
}

/// A program that cannot be lowered (a constant out of range) or an AST
/// that breaks an invariant (a bug of the lowering).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AstError(pub String);

impl fmt::Display for AstError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "code generation: {}", self.0)
    }
}

impl std::error::Error for AstError {}

impl FunctionAst {
    /// Names of the by-value parameters, in signature order.
    pub fn parameters(&self) -> Vec<&str> {
        self.inputs
            .iter()
            .filter(|i| i.role == InputRole::Parameter)
            .map(|i| i.name.as_str())
            .collect()
    }

    /// Whether any statement takes an absolute value.
    pub fn uses_abs(&self) -> bool {
        self.body.iter().any(|s| {
            matches!(
                s,
                Stmt::Let {
                    expr: Expr::Abs(_),
                    ..
                }
            )
        })
    }

    /// Operation counts of the body.
    pub fn counts(&self) -> Counts {
        let mut c = Counts::default();
        for s in &self.body {
            match s {
                Stmt::Let { expr, .. } => match expr {
                    Expr::Neg(_) | Expr::Sub(..) => c.sub += 1,
                    Expr::Abs(_) | Expr::Select { .. } => c.cmp += 1,
                    Expr::Add(..) => c.add += 1,
                    Expr::Mul(..) => c.mul += 1,
                    Expr::Div(..) => c.div += 1,
                },
                Stmt::Flag { checks, .. } => {
                    c.logic += checks.len() - 1;
                    for k in checks {
                        match k {
                            Check::Finite(_) => {
                                c.cmp += 2;
                                c.logic += 1;
                            }
                            Check::Compare { rhs, .. } => {
                                c.cmp += 1;
                                if matches!(rhs, Term::Product(..)) {
                                    c.mul += 1;
                                }
                            }
                        }
                    }
                }
                Stmt::Branch { tests } => {
                    c.logic += tests.len().saturating_sub(1);
                    c.branches += 1;
                }
                Stmt::Write { .. } | Stmt::ReturnOk => {}
            }
        }
        c
    }

    /// The invariants the printers rely on (see the module doc).
    pub fn check(&self) -> Result<(), AstError> {
        let bad = |m: String| Err(AstError(format!("internal: function AST: {m}")));
        let mut defined = vec![false; self.temps.len()];
        let mut flagged = vec![false; self.flags.len()];
        let mut written = vec![false; self.kind.outputs()];
        let mut writing = false;
        let mut branches = 0;
        let read = |v: &Value, defined: &[bool]| -> Result<(), AstError> {
            match v {
                Value::Input(i) if *i >= self.inputs.len() => Err(AstError(format!(
                    "internal: function AST: input {i} out of range"
                ))),
                Value::Temp(t) if !defined.get(*t).copied().unwrap_or(false) => Err(AstError(
                    format!("internal: function AST: temporary {t} read before its definition"),
                )),
                _ => Ok(()),
            }
        };
        for (k, s) in self.body.iter().enumerate() {
            if writing && !matches!(s, Stmt::Write { .. } | Stmt::ReturnOk) {
                return bad("a statement other than a write after an output write".to_string());
            }
            match s {
                Stmt::Let { temp, expr, .. } => {
                    for v in expr.operands() {
                        read(v, &defined)?;
                    }
                    match defined.get_mut(*temp) {
                        None => return bad(format!("temporary {temp} out of range")),
                        Some(true) => return bad(format!("temporary {temp} defined twice")),
                        Some(d) => *d = true,
                    }
                }
                Stmt::Flag { flag, checks, .. } => {
                    if checks.is_empty() {
                        return bad("a flag without checks".to_string());
                    }
                    for c in checks {
                        for v in c.values() {
                            read(v, &defined)?;
                        }
                    }
                    match flagged.get_mut(*flag) {
                        None => return bad(format!("flag {flag} out of range")),
                        Some(true) => return bad(format!("flag {flag} defined twice")),
                        Some(d) => *d = true,
                    }
                }
                Stmt::Branch { tests } => {
                    branches += 1;
                    if tests.is_empty() {
                        return bad("a branch without tests".to_string());
                    }
                    for (f, _) in tests {
                        if !flagged.get(*f).copied().unwrap_or(false) {
                            return bad(format!("flag {f} tested before its definition"));
                        }
                    }
                }
                Stmt::Write { output, value } => {
                    writing = true;
                    read(value, &defined)?;
                    match written.get_mut(*output) {
                        None => return bad(format!("output {output} out of range")),
                        Some(true) => return bad(format!("output {output} written twice")),
                        Some(w) => *w = true,
                    }
                }
                Stmt::ReturnOk => {
                    if k + 1 != self.body.len() {
                        return bad("statements after the success return".to_string());
                    }
                }
            }
        }
        if self.body.last() != Some(&Stmt::ReturnOk) {
            return bad("no success return".to_string());
        }
        if branches > 1 {
            return bad(format!("{branches} branches on the success path"));
        }
        if let Some(o) = written.iter().position(|w| !w) {
            return bad(format!("output {o} never written"));
        }
        Ok(())
    }
}

/// A gain function's inputs (its arguments, all parameters) and kind.
fn gain_signature(p: &Program) -> (Vec<Input>, Kind) {
    let inputs = p
        .arguments
        .iter()
        .map(|a| Input {
            name: a.clone(),
            role: InputRole::Parameter,
        })
        .collect();
    let kind = Kind::Gain {
        rows: p.rows,
        cols: p.cols,
    };
    (inputs, kind)
}

/// Lowers a gain function's program in both precisions.
pub fn gain(options: &EmitOptions, p: &Program) -> Result<Lowered, AstError> {
    let (inputs, kind) = gain_signature(p);
    Ok(Lowered {
        f64: lower(options, p, &inputs, kind, Float::F64)?,
        f32: lower(options, p, &inputs, kind, Float::F32)?,
    })
}

/// The observer update's inputs (its arguments by role) and kind.
fn step_signature(s: &StepProgram) -> (Vec<Input>, Kind) {
    let p = &s.program;
    let inputs: Vec<Input> = (0..p.arguments.len())
        .map(|i| Input {
            name: p.arguments[i].clone(),
            role: match s.argument(i) {
                StepArgument::Parameter(_) => InputRole::Parameter,
                StepArgument::Gain(row, col) => InputRole::Gain { row, col },
                StepArgument::State(j) => InputRole::State(j),
                StepArgument::Measurement(k) => InputRole::Measurement(k),
                StepArgument::Input(l) => InputRole::Input(l),
            },
        })
        .collect();
    (inputs, Kind::Step { n: s.n, m: s.m })
}

/// Lowers the observer update in both precisions.
pub fn step(options: &EmitOptions, s: &StepProgram) -> Result<Lowered, AstError> {
    let (inputs, kind) = step_signature(s);
    let p = &s.program;
    Ok(Lowered {
        f64: lower(options, p, &inputs, kind, Float::F64)?,
        f32: lower(options, p, &inputs, kind, Float::F32)?,
    })
}

/// Lowers the control law `u = K x̂` in both precisions.
pub fn law(options: &EmitOptions, s: &crate::ir::LawProgram) -> Result<Lowered, AstError> {
    let p = &s.program;
    let gains = s.p * s.n;
    let inputs: Vec<Input> = (0..p.arguments.len())
        .map(|i| Input {
            name: p.arguments[i].clone(),
            role: if i < gains {
                InputRole::Gain {
                    row: i / s.n,
                    col: i % s.n,
                }
            } else {
                InputRole::State(i - gains)
            },
        })
        .collect();
    let kind = Kind::Law { p: s.p, n: s.n };
    Ok(Lowered {
        f64: lower(options, p, &inputs, kind, Float::F64)?,
        f32: lower(options, p, &inputs, kind, Float::F32)?,
    })
}

/// Lowers the observer update's fast path over its box `bx` (one interval
/// per argument: parameters, gain entries, states, measurements, known
/// inputs) in both precisions: the body of [`envelope`]'s, the update's
/// operations in the program's order after the one box test.
pub fn step_envelope(s: &StepProgram, bx: &[Interval]) -> Result<Lowered, AstError> {
    let p = &s.program;
    if bx.len() != p.arguments.len() {
        return Err(AstError(
            "internal: the box and the update's arguments disagree".to_string(),
        ));
    }
    let (inputs, kind) = step_signature(s);
    Ok(Lowered {
        f64: lower_envelope(p, bx, &inputs, kind, Float::F64)?,
        f32: lower_envelope(p, bx, &inputs, kind, Float::F32)?,
    })
}

/// The number of operations of `p`, checking that they are named `t0`,
/// `t1`, … in order (the printed temporaries keep the program's names).
fn named_operations(p: &Program) -> Result<usize, AstError> {
    let mut named = 0usize;
    for (id, op) in p.nodes.iter().enumerate() {
        if op.is_operation() {
            let name = p.temps[id]
                .clone()
                .ok_or_else(|| AstError(format!("internal: operation {id} has no temporary")))?;
            if name != format!("t{named}") {
                return Err(AstError(format!(
                    "internal: operation {id} is named {name}, not t{named}"
                )));
            }
            named += 1;
        }
    }
    Ok(named)
}

/// Lowers the fast path over the envelope of a gain function's program in
/// both precisions: `bx` is the certified box, one interval per argument
/// (every argument bounded: a function with an unbounded argument has no
/// certificate and no fast path).
///
/// The body is: one flag, every input within its box end to end
/// (`lo ≤ x` and `x ≤ hi`, combined without short-circuit, so a NaN fails
/// it); the one branch, returning [`Code::OutsideEnvelope`] unless the flag
/// holds; the formula's operations — the program's nodes the outputs
/// depend on, in the program's order, with the program's temporary names,
/// exactly the operations of [`lower`]'s function and of the Gappa script —
/// the writes and the success return. No guard, no finiteness test and no
/// running error bound: the certificate proves, for every input of the box,
/// the conditions nonzero, every divisor nonzero, nothing overflowing and
/// the error within its bound (`docs/certificates.md`).
///
/// The box ends are numbers of the format: the lower end rounded up, the
/// upper end rounded down ([`inward`]). A number of the format passes the
/// test exactly when it lies in the declared box, so the test neither
/// accepts an input the certificate does not cover nor refuses one it does.
pub fn envelope(p: &Program, bx: &[Interval]) -> Result<Lowered, AstError> {
    if bx.len() != p.arguments.len() {
        return Err(AstError(
            "internal: the box and the program's arguments disagree".to_string(),
        ));
    }
    let (inputs, kind) = gain_signature(p);
    Ok(Lowered {
        f64: lower_envelope(p, bx, &inputs, kind, Float::F64)?,
        f32: lower_envelope(p, bx, &inputs, kind, Float::F32)?,
    })
}

/// A box end as a number of `ty` inside the box: the smallest number of
/// the format `≥ q` for a lower end, the largest `≤ q` for an upper end
/// (an end beyond the format's range becomes its largest finite number).
/// `None` when no finite number of the format lies on that side of `q`.
pub fn inward(q: &Rational, ty: Float, lower: bool) -> Option<Rational> {
    let max = match ty {
        Float::F64 => Rational::from_f64(f64::MAX)?,
        Float::F32 => Rational::from_f32(f32::MAX)?,
    };
    let neg_max = Rational::from(-&max);
    if lower && *q > max || !lower && *q < neg_max {
        return None;
    }
    if lower && *q <= neg_max {
        return Some(neg_max);
    }
    if !lower && *q >= max {
        return Some(max);
    }
    directed(q, ty, lower).ok()
}

/// The value of node `id` of `p` in a function being lowered in `ty`: an
/// input, a literal, or the temporary of an operation lowered before it.
fn node_value(
    p: &Program,
    ty: Float,
    value_of: &[Option<Value>],
    id: NodeId,
) -> Result<Value, AstError> {
    Ok(match &p.nodes[id] {
        Op::Arg(i) => Value::Input(*i),
        Op::Const(q) => Value::Const(Literal::new(q, ty)?),
        _ => value_of[id].clone().ok_or_else(|| {
            AstError(format!(
                "internal: operation {id} read before it is computed"
            ))
        })?,
    })
}

fn lower_envelope(
    p: &Program,
    bx: &[Interval],
    inputs: &[Input],
    kind: Kind,
    ty: Float,
) -> Result<FunctionAst, AstError> {
    let mut em = Emitter {
        ty,
        temps: Vec::new(),
        flags: Vec::new(),
        body: Vec::new(),
        next_name: 0,
        defined: HashMap::new(),
    };
    // The formula's temporaries keep the program's names; the flag takes
    // the next one.
    em.next_name = named_operations(p)?;
    let mut checks = Vec::with_capacity(2 * bx.len());
    for (i, iv) in bx.iter().enumerate() {
        let (Some(lo), Some(hi)) = (inward(&iv.lo, ty, true), inward(&iv.hi, ty, false)) else {
            return Err(AstError(format!(
                "the envelope of `{}` holds no finite number of the format",
                p.arguments[i]
            )));
        };
        if lo > hi {
            return Err(AstError(format!(
                "the envelope of `{}` holds no number of the format",
                p.arguments[i]
            )));
        }
        checks.push(Check::Compare {
            lhs: Value::Input(i),
            op: Cmp::GreaterEqual,
            rhs: Term::Value(em.konst(&lo)?),
        });
        checks.push(Check::Compare {
            lhs: Value::Input(i),
            op: Cmp::LessEqual,
            rhs: Term::Value(em.konst(&hi)?),
        });
    }
    let inside = em.flag(checks, Some("every input in the certified box".to_string()));
    em.body.push(Stmt::Branch {
        tests: vec![(inside, Code::OutsideEnvelope)],
    });
    let value_of = em.program_operations(p, &p.reachable(&p.outputs))?;
    for (output, &o) in p.outputs.iter().enumerate() {
        let v = node_value(p, ty, &value_of, o)?;
        em.body.push(Stmt::Write { output, value: v });
    }
    em.body.push(Stmt::ReturnOk);
    let ast = FunctionAst {
        ty,
        kind,
        inputs: inputs.to_vec(),
        temps: em.temps,
        flags: em.flags,
        body: em.body,
        contract: None,
    };
    ast.check()?;
    Ok(ast)
}

/// The expression of one operation of a program, its operands given by
/// `value` (one rounding per operation; `max`/`min` as exact selections).
fn operation(
    op: &Op,
    mut value: impl FnMut(NodeId) -> Result<Value, AstError>,
) -> Result<Expr, AstError> {
    Ok(match op {
        Op::Arg(_) | Op::Const(_) => {
            return Err(AstError(
                "internal: a leaf lowered as an operation".to_string(),
            ))
        }
        Op::Neg(a) => Expr::Neg(value(*a)?),
        Op::Abs(a) => Expr::Abs(value(*a)?),
        Op::Add(a, b) => Expr::Add(value(*a)?, value(*b)?),
        Op::Sub(a, b) => Expr::Sub(value(*a)?, value(*b)?),
        Op::Mul(a, b) => Expr::Mul(value(*a)?, value(*b)?),
        Op::Div(a, b) => Expr::Div(value(*a)?, value(*b)?),
        Op::Max(a, b) | Op::Min(a, b) => {
            let (a, b) = (value(*a)?, value(*b)?);
            Expr::Select {
                lhs: a.clone(),
                op: if matches!(op, Op::Max(..)) {
                    Cmp::Greater
                } else {
                    Cmp::Less
                },
                rhs: b.clone(),
                then: a,
                otherwise: b,
            }
        }
    })
}

/// The rounding model of a precision (`docs/accuracy.md`, section 1).
#[derive(Clone, Copy, Debug)]
pub struct Model {
    /// Unit roundoff `u = 2^-p` (p = 53, 24).
    pub u_bits: u32,
    /// `η = 2^-eta_bits = 2λ`, twice the underflow unit λ of the shared
    /// model ([`crate::certify::Format::underflow_unit`], the smallest
    /// normal number): λ bounds the absolute error of one operation below
    /// the normal range with gradual underflow, flush-to-zero or
    /// denormals-are-zero alike, so the floor terms `κ` of the bound, made
    /// of η, are normal numbers (`docs/accuracy.md`, section 1).
    pub eta_bits: u32,
    /// ε of the contract, `2^-eps_bits`.
    pub eps_bits: u32,
}

impl Model {
    pub fn of(ty: Float) -> Model {
        let (u_bits, format, eps_bits) = match ty {
            Float::F64 => (53, crate::certify::Format::Binary64, super::EPS_BITS_F64),
            Float::F32 => (24, crate::certify::Format::Binary32, super::EPS_BITS_F32),
        };
        Model {
            u_bits,
            eta_bits: format.underflow_bits() - 1,
            eps_bits,
        }
    }

    fn pow2(bits: u32) -> Rational {
        Rational::from((1, Integer::from(1) << bits))
    }

    pub fn u(&self) -> Rational {
        Self::pow2(self.u_bits)
    }

    pub fn eta(&self) -> Rational {
        Self::pow2(self.eta_bits)
    }

    pub fn eps(&self) -> Rational {
        Self::pow2(self.eps_bits)
    }

    /// The magnitude floor `F = η/(2u)` of the a-priori bound
    /// (`docs/accuracy.md`, section 6): `u·F` is (M1)'s absolute error
    /// below the normal range, so a rounding errs by at most
    /// `u·max(|y|, F)`; `F` is the smallest normal number (2^-1022,
    /// 2^-126), a power of two.
    pub fn floor(&self) -> Rational {
        self.eta() / (Rational::from(2) * self.u())
    }

    /// Higham's `γ_k = k u / (1 − k u)`, for `k u < 1/2` (the lemma's
    /// `k u < 1` with room for `γ_k/(1 − γ_k)`); `None` beyond.
    pub fn gamma(&self, k: usize) -> Option<Rational> {
        let ku = Rational::from(k as u64) * self.u();
        (ku < (1, 2)).then(|| ku.clone() / (Rational::from(1) - ku))
    }

    /// `1 + 2 k u`, exact in the precision for the small `k` used here:
    /// at least `(1 − u)^-(k − 1)` (`docs/accuracy.md`, lemma 2).
    pub fn inflation(&self, k: usize) -> Rational {
        Rational::from(1) + Rational::from(2 * k as u64) * self.u()
    }
}

/// `q` rounded toward +∞ (`up`) or toward −∞ in `ty`, as a finite value.
fn directed(q: &Rational, ty: Float, up: bool) -> Result<Rational, AstError> {
    let overflow = || AstError(format!("constant {q} overflows"));
    let near = match ty {
        Float::F64 => {
            let x = crate::linalg::scalar::to_f64_nearest(q);
            let r = Rational::from_f64(x).ok_or_else(overflow)?;
            if (up && r < *q) || (!up && r > *q) {
                let y = if up { x.next_up() } else { x.next_down() };
                Rational::from_f64(y).ok_or_else(overflow)?
            } else {
                r
            }
        }
        Float::F32 => {
            let x = super::to_f32_nearest(q);
            let r = Rational::from_f32(x).ok_or_else(overflow)?;
            if (up && r < *q) || (!up && r > *q) {
                let y = if up { x.next_up() } else { x.next_down() };
                Rational::from_f32(y).ok_or_else(overflow)?
            } else {
                r
            }
        }
    };
    Ok(near)
}

/// The constant `q` rounded to nearest in `ty` (what its literal holds).
fn rounded_constant(q: &Rational, ty: Float) -> Result<Rational, AstError> {
    match ty {
        Float::F64 => Rational::from_f64(crate::linalg::scalar::to_f64_nearest(q)),
        Float::F32 => Rational::from_f32(super::to_f32_nearest(q)),
    }
    .ok_or_else(|| AstError(format!("constant {q} overflows")))
}

/// The bounded factor of a term of a running bound.
#[derive(Clone, Debug)]
enum Factor {
    Value(Value),
    Rational(Rational),
}

/// Builds the statement list.
struct Emitter {
    ty: Float,
    temps: Vec<String>,
    flags: Vec<String>,
    body: Vec<Stmt>,
    next_name: usize,
    /// Every operation defined so far, with its value: what
    /// [`Emitter::let_shared`] reuses.
    defined: HashMap<Expr, Value>,
}

impl Emitter {
    fn name(&mut self) -> String {
        let n = format!("t{}", self.next_name);
        self.next_name += 1;
        n
    }

    fn let_(&mut self, expr: Expr) -> Value {
        let temp = self.temps.len();
        let name = self.name();
        self.temps.push(name);
        self.defined
            .entry(expr.clone())
            .or_insert(Value::Temp(temp));
        self.body.push(Stmt::Let {
            temp,
            expr,
            note: None,
        });
        Value::Temp(temp)
    }

    /// The value of `expr`: an earlier temporary computing exactly it (an
    /// operation of the formula, a guard's or the bound's), else a new one.
    fn let_shared(&mut self, expr: Expr) -> Value {
        match self.defined.get(&expr) {
            Some(v) => v.clone(),
            None => self.let_(expr),
        }
    }

    /// The operations of `p` that `keep` selects, in the program's order
    /// and under its temporary names (checked by [`named_operations`]),
    /// each quantity of the spec's `[names]` noted where it is computed.
    /// Returns the value of every lowered node.
    fn program_operations(
        &mut self,
        p: &Program,
        keep: &[bool],
    ) -> Result<Vec<Option<Value>>, AstError> {
        let mut value_of: Vec<Option<Value>> = vec![None; p.nodes.len()];
        for (id, op) in p.nodes.iter().enumerate() {
            if !keep[id] || !op.is_operation() {
                continue;
            }
            let expr = operation(op, |a| node_value(p, self.ty, &value_of, a))?;
            let notes: Vec<String> = p
                .named
                .iter()
                .filter(|q| q.node == id)
                .map(|q| {
                    if q.negated {
                        format!("-{}, where {} = {}", q.name, q.name, q.written)
                    } else {
                        format!("{} = {}", q.name, q.written)
                    }
                })
                .collect();
            let temp = self.temps.len();
            self.temps.push(p.temps[id].clone().unwrap_or_default());
            self.defined
                .entry(expr.clone())
                .or_insert(Value::Temp(temp));
            self.body.push(Stmt::Let {
                temp,
                expr,
                note: (!notes.is_empty()).then(|| notes.join("; ")),
            });
            value_of[id] = Some(Value::Temp(temp));
        }
        Ok(value_of)
    }

    fn flag(&mut self, checks: Vec<Check>, note: Option<String>) -> usize {
        let flag = self.flags.len();
        let name = self.name();
        self.flags.push(name);
        self.body.push(Stmt::Flag { flag, checks, note });
        flag
    }

    fn konst(&self, q: &Rational) -> Result<Value, AstError> {
        Ok(Value::Const(Literal::new(q, self.ty)?))
    }

    /// `Σ values`, left to right (`None` for an empty sum).
    fn sum(&mut self, values: Vec<Value>) -> Option<Value> {
        let mut it = values.into_iter();
        let first = it.next()?;
        Some(it.fold(first, |acc, v| self.let_(Expr::Add(acc, v))))
    }

    fn factor(&self, f: &Factor) -> Result<Value, AstError> {
        match f {
            Factor::Value(v) => Ok(v.clone()),
            Factor::Rational(q) => self.konst(q),
        }
    }
}

/// The statements of a program (see the module doc for their order).
pub fn lower(
    options: &EmitOptions,
    p: &Program,
    inputs: &[Input],
    kind: Kind,
    ty: Float,
) -> Result<FunctionAst, AstError> {
    if inputs.len() != p.arguments.len() || kind.outputs() != p.outputs.len() {
        return Err(AstError(
            "internal: program and function shape disagree".to_string(),
        ));
    }
    if p.guards.len() > MAX_CONDITIONS {
        return Err(AstError(format!(
            "{} condition factors, more than the {MAX_CONDITIONS} return codes allow",
            p.guards.len()
        )));
    }
    let model = Model::of(ty);
    let mut em = Emitter {
        ty,
        temps: Vec::new(),
        flags: Vec::new(),
        body: Vec::new(),
        next_name: 0,
        defined: HashMap::new(),
    };
    // The program's operations keep their names t0, t1, …; the bound's
    // temporaries and the flags continue the numbering.
    em.next_name = named_operations(p)?;
    let value_of = em.program_operations(p, &vec![true; p.nodes.len()])?;
    let value = |value_of: &[Option<Value>], id: NodeId| node_value(p, ty, value_of, id);
    let outputs: Vec<Value> = p
        .outputs
        .iter()
        .map(|&o| value(&value_of, o))
        .collect::<Result<_, _>>()?;

    // Running error bound (docs/accuracy.md, section 2): bound[x] ≥ |x̂ − x|
    // for every node the outputs read; `None` where x̂ = x exactly.
    let in_formula = p.reachable(&p.outputs);
    let mut bound: Vec<Option<Value>> = vec![None; p.nodes.len()];
    let mut magnitude: Vec<Option<Value>> = vec![None; p.nodes.len()];
    // The program's own |x| nodes (the guards') serve the bound too.
    for (id, op) in p.nodes.iter().enumerate() {
        if let Op::Abs(a) = op {
            if magnitude[*a].is_none() {
                magnitude[*a] = value_of[id].clone();
            }
        }
    }
    let mut divisor_checks: Vec<Check> = Vec::new();
    let u = model.u();
    let eta = model.eta();
    let abs_of = |em: &mut Emitter,
                  magnitude: &mut Vec<Option<Value>>,
                  value_of: &[Option<Value>],
                  id: NodeId|
     -> Result<Value, AstError> {
        if let Some(m) = &magnitude[id] {
            return Ok(m.clone());
        }
        let m = match &p.nodes[id] {
            Op::Const(q) => em.konst(&q.clone().abs())?,
            _ => {
                let v = value(value_of, id)?;
                em.let_(Expr::Abs(v))
            }
        };
        magnitude[id] = Some(m.clone());
        Ok(m)
    };
    let n = p.outputs.len();
    // The update keeps the running bound of every operation (section 3):
    // its contract is relative to the terms of its sums, which cancel by
    // design. A gain takes the a-priori bound (section 6), whose work is a
    // magnitude per operation instead of a bound.
    let (total, divisor_checks, rho) = if matches!(kind, Kind::Step { .. }) {
        for id in 0..p.nodes.len() {
            if !in_formula[id] {
                continue;
            }
            let op = &p.nodes[id];
            // Terms of the bound: products of two factors, each rounded once.
            let mut products: Vec<(Factor, Factor)> = Vec::new();
            // A quotient term (numerator terms, divisor) of a division by an
            // inexact divisor.
            let mut quotient: Option<(Vec<(Factor, Factor)>, Value)> = None;
            // Plain terms, added without rounding error of their own.
            let mut plain: Vec<Value> = Vec::new();
            let mut value_eta = false;
            // Rounded operations computed before the terms (the divisor
            // margin |b̂| − ê_b and |x̂| + η of a quotient).
            let mut rounded = 0usize;
            let mut underflows = 0usize;
            match op {
                Op::Arg(_) => continue,
                Op::Const(q) => {
                    let r = rounded_constant(q, ty)?;
                    let mut err = Rational::from(&r - q).abs();
                    // Every bound literal is a normal number (denormals-are-zero
                    // would read a subnormal one as 0), and a literal held as a
                    // subnormal is itself read as ±0 there, an error |q| < λ.
                    let lambda = eta.clone() / 2u32;
                    if (err != 0 && err < lambda) || (r != 0 && r.clone().abs() < lambda) {
                        err = lambda;
                    }
                    if err != 0 {
                        bound[id] = Some(em.konst(&directed(&err, ty, true)?)?);
                    }
                    continue;
                }
                Op::Neg(a) | Op::Abs(a) => {
                    bound[id] = bound[*a].clone();
                    continue;
                }
                Op::Max(a, b) | Op::Min(a, b) => {
                    // Exact selections: |max(â, b̂) − max(a, b)| ≤ max(e_a, e_b).
                    if bound[*a].is_none() && bound[*b].is_none() {
                        continue;
                    }
                    plain.extend(bound[*a].clone());
                    plain.extend(bound[*b].clone());
                }
                Op::Add(a, b) | Op::Sub(a, b) => {
                    plain.extend(bound[*a].clone());
                    plain.extend(bound[*b].clone());
                    // u|x̂|, or 0 where |x̂| < min(|â|, |b̂|): the operation was
                    // exact there (Sterbenz; docs/accuracy.md, (M2')).
                    let m = abs_of(&mut em, &mut magnitude, &value_of, id)?;
                    let ma = abs_of(&mut em, &mut magnitude, &value_of, *a)?;
                    let mb = abs_of(&mut em, &mut magnitude, &value_of, *b)?;
                    let u_v = em.konst(&u)?;
                    let rounding = em.let_(Expr::Mul(u_v, m.clone()));
                    let smaller = em.let_(Expr::Select {
                        lhs: ma.clone(),
                        op: Cmp::Less,
                        rhs: mb.clone(),
                        then: ma,
                        otherwise: mb,
                    });
                    let zero = em.konst(&Rational::new())?;
                    plain.push(em.let_(Expr::Select {
                        lhs: m,
                        op: Cmp::Less,
                        rhs: smaller,
                        then: zero,
                        otherwise: rounding,
                    }));
                    rounded += 1;
                    underflows += 1;
                    // Flush-to-zero flushes a sum below the normal range: an
                    // error below λ = η/2, like a product's (docs/accuracy.md,
                    // (M2)).
                    value_eta = true;
                }
                Op::Mul(a, b) => {
                    let (ea, eb) = (bound[*a].clone(), bound[*b].clone());
                    if let Some(eb) = &eb {
                        let ma = abs_of(&mut em, &mut magnitude, &value_of, *a)?;
                        products.push((Factor::Value(ma), Factor::Value(eb.clone())));
                    }
                    if let Some(ea) = &ea {
                        let mb = abs_of(&mut em, &mut magnitude, &value_of, *b)?;
                        products.push((Factor::Value(ea.clone()), Factor::Value(mb)));
                    }
                    if let (Some(ea), Some(eb)) = (&ea, &eb) {
                        products.push((Factor::Value(ea.clone()), Factor::Value(eb.clone())));
                    }
                    let m = abs_of(&mut em, &mut magnitude, &value_of, id)?;
                    products.push((Factor::Rational(u.clone()), Factor::Value(m)));
                    value_eta = true;
                }
                Op::Div(a, b) => {
                    let (ea, eb) = (bound[*a].clone(), bound[*b].clone());
                    let mb = abs_of(&mut em, &mut magnitude, &value_of, *b)?;
                    let mx = abs_of(&mut em, &mut magnitude, &value_of, id)?;
                    match eb {
                        None => {
                            if let Some(ea) = ea {
                                quotient = Some((
                                    vec![(Factor::Value(ea), Factor::Rational(Rational::from(1)))],
                                    mb,
                                ));
                            }
                        }
                        Some(eb) => {
                            let check = Check::Compare {
                                lhs: mb.clone(),
                                op: Cmp::Greater,
                                rhs: Term::Value(eb.clone()),
                            };
                            // Two divisions by one divisor test it once.
                            if !divisor_checks.contains(&check) {
                                divisor_checks.push(check);
                            }
                            let d = em.let_(Expr::Sub(mb, eb.clone()));
                            let eta_v = em.konst(&eta)?;
                            let mq = em.let_(Expr::Add(mx.clone(), eta_v));
                            rounded += 2;
                            let mut num = vec![(Factor::Value(mq), Factor::Value(eb))];
                            if let Some(ea) = ea {
                                num.push((Factor::Value(ea), Factor::Rational(Rational::from(1))));
                            }
                            quotient = Some((num, d));
                        }
                    }
                    products.push((Factor::Rational(u.clone()), Factor::Value(mx)));
                    value_eta = true;
                }
            }
            let mut terms: Vec<Value> = plain;
            for (f, g) in &products {
                let (f, g) = (em.factor(f)?, em.factor(g)?);
                terms.push(em.let_(Expr::Mul(f, g)));
                rounded += 1;
                underflows += 1;
            }
            if let Some((num, d)) = quotient {
                let mut nterms = Vec::new();
                let mut inner_underflows = 0usize;
                for (f, g) in &num {
                    match g {
                        Factor::Rational(one) if *one == 1 => nterms.push(em.factor(f)?),
                        _ => {
                            let (f, g) = (em.factor(f)?, em.factor(g)?);
                            nterms.push(em.let_(Expr::Mul(f, g)));
                            rounded += 1;
                            inner_underflows += 1;
                        }
                    }
                }
                if inner_underflows > 0 {
                    // An underflowed product inside the numerator would be
                    // amplified by the division: compensate it before.
                    nterms.push(
                        em.konst(&(eta.clone() * Rational::from(2 * inner_underflows as u64)))?,
                    );
                }
                rounded += nterms.len() - 1;
                let n = em.sum(nterms).ok_or_else(|| {
                    AstError("internal: empty numerator of a division bound".to_string())
                })?;
                terms.push(em.let_(Expr::Div(n, d)));
                rounded += 1;
                underflows += 1;
            }
            // κ = (underflowing products + value underflow + 1) η, and the
            // inflation φ ≥ (1 − u)^-(rounded sums + products + 2), (1 + u)
            // included for the quotient's |q| ≤ (1 + u)|x̂| + η.
            let kappa =
                eta.clone() * Rational::from((underflows + usize::from(value_eta) + 1) as u64);
            terms.push(em.konst(&kappa)?);
            rounded += terms.len() - 1;
            let s = em
                .sum(terms)
                .ok_or_else(|| AstError("internal: empty bound".to_string()))?;
            let phi = em.konst(&model.inflation(rounded + 3))?;
            bound[id] = Some(em.let_(Expr::Mul(s, phi)));
        }

        let out_bounds: Vec<Value> = p.outputs.iter().filter_map(|&o| bound[o].clone()).collect();
        // (1 − u)^-(n − 1) ≤ 1 + 2(n − 1)u.
        let rho = model.inflation(n.saturating_sub(1));
        (em.sum(out_bounds), divisor_checks, rho)
    } else {
        let mut mag_of = |em: &mut Emitter, id: NodeId| abs_of(em, &mut magnitude, &value_of, id);
        let (total, checks) = apriori_bound(&mut em, p, &model, &in_formula, &mut mag_of)?;
        // Ê bounds the sum of the errors itself (section 6).
        (total, checks, Rational::from(1))
    };

    let mut tests: Vec<(usize, Code)> = Vec::new();
    // The finiteness check reads every input, so every parameter is used
    // even where the formula does not need it.
    if !inputs.is_empty() {
        let f = em.flag(
            (0..inputs.len())
                .map(|i| Check::Finite(Value::Input(i)))
                .collect(),
            None,
        );
        tests.push((f, Code::NonFinite));
    }
    let tol = em.konst(&tolerance(options, ty))?;
    let zero = em.konst(&Rational::new())?;
    for g in &p.guards {
        let rhs = match g.scale {
            None => Term::Value(zero.clone()),
            Some(s) => Term::Product(tol.clone(), value(&value_of, s)?),
        };
        let f = em.flag(
            vec![Check::Compare {
                lhs: value(&value_of, g.magnitude)?,
                op: Cmp::Greater,
                rhs,
            }],
            Some(g.text.clone()),
        );
        tests.push((f, Code::Condition(g.index)));
    }
    let computed: Vec<Check> = p
        .outputs
        .iter()
        .filter(|&&o| p.nodes[o].is_operation())
        .map(|&o| value(&value_of, o).map(Check::Finite))
        .collect::<Result<_, _>>()?;
    if !computed.is_empty() {
        let f = em.flag(computed, None);
        tests.push((f, Code::Overflow));
    }

    // The accuracy test (docs/accuracy.md, section 3).
    let one = Rational::from(1);
    let eps = model.eps();
    let (contract, accuracy) = if let Some(total) = total {
        let (sum, terms_in_sum, floor) = match kind {
            Kind::Gain { .. } => {
                let mags: Vec<Value> = p
                    .outputs
                    .iter()
                    .map(|&o| abs_of(&mut em, &mut magnitude, &value_of, o))
                    .collect::<Result<_, _>>()?;
                let s = em
                    .sum(mags)
                    .ok_or_else(|| AstError("internal: no outputs".to_string()))?;
                (s, n, false)
            }
            Kind::Step { .. } | Kind::Law { .. } => {
                let mut leaves = Vec::new();
                for &o in &p.outputs {
                    collect_terms(p, o, &mut leaves);
                }
                let mut mags = Vec::with_capacity(leaves.len());
                for l in leaves {
                    mags.push(abs_of(&mut em, &mut magnitude, &value_of, l)?);
                }
                let count = mags.len() + 1;
                (em.sum(mags).unwrap_or_else(|| zero.clone()), count, true)
            }
        };
        // c ≤ ε / (n (1 + u)^(terms − 1) (1 + 2u) ρ (1 + ε)), rounded down;
        // (1 + u)^k ≤ 1 + 2ku for the k used here.
        let denom = Rational::from(n as u64)
            * model.inflation(terms_in_sum)
            * (one.clone() + Rational::from(2u32) * &u)
            * &rho
            * (one.clone() + &eps);
        let c = directed(&(eps.clone() / denom), ty, false)?;
        // σ: the smallest power of two with σ c u ≥ η, so that rounding
        // σ c (and anything larger) costs at most a relative 2u.
        let need = eta.clone() / (c.clone() * &u);
        let mut sigma = Rational::from(1);
        while sigma < need {
            sigma *= Rational::from(2u32);
        }
        while sigma.clone() / 2u32 >= need {
            sigma /= Rational::from(2u32);
        }
        let c_v = em.konst(&c)?;
        let sigma_v = em.konst(&sigma)?;
        let mut checks = divisor_checks;
        let scaled = if floor {
            em.let_(Expr::Add(sum, sigma_v))
        } else {
            checks.push(Check::Compare {
                lhs: sum.clone(),
                op: Cmp::GreaterEqual,
                rhs: Term::Value(sigma_v),
            });
            sum
        };
        checks.push(Check::Finite(scaled.clone()));
        checks.push(Check::Compare {
            lhs: total,
            op: Cmp::LessEqual,
            rhs: Term::Product(scaled, c_v),
        });
        (
            Contract {
                eps_bits: model.eps_bits,
                floor: floor.then(|| sigma.clone()),
                smallest_sum: sigma,
            },
            Some(checks),
        )
    } else {
        // Every output is exact: nothing to bound.
        (
            Contract {
                eps_bits: model.eps_bits,
                floor: kind.is_update().then(Rational::new),
                smallest_sum: Rational::new(),
            },
            None,
        )
    };
    if let Some(checks) = accuracy {
        let f = em.flag(
            checks,
            Some("error bound within the stated accuracy".to_string()),
        );
        tests.push((f, Code::Inaccurate));
    }
    if !tests.is_empty() {
        em.body.push(Stmt::Branch { tests });
    }
    for (output, v) in outputs.into_iter().enumerate() {
        em.body.push(Stmt::Write { output, value: v });
    }
    em.body.push(Stmt::ReturnOk);
    let ast = FunctionAst {
        ty,
        kind,
        inputs: inputs.to_vec(),
        temps: em.temps,
        flags: em.flags,
        body: em.body,
        contract: Some(contract),
    };
    ast.check()?;
    Ok(ast)
}

/// What the structure of a program proves about the sign of a node's
/// exact value, for every input whatsoever (the inputs' signs are never
/// assumed: a sign is known only from constants, `|x|`, squares `x·x`
/// and the operations that preserve a known sign).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sign {
    NonNegative,
    NonPositive,
    Unknown,
}

impl Sign {
    fn negated(self) -> Sign {
        match self {
            Sign::NonNegative => Sign::NonPositive,
            Sign::NonPositive => Sign::NonNegative,
            Sign::Unknown => Sign::Unknown,
        }
    }

    /// The sign of a product or quotient of values of signs `self` and
    /// `other`.
    fn times(self, other: Sign) -> Sign {
        match (self, other) {
            (Sign::Unknown, _) | (_, Sign::Unknown) => Sign::Unknown,
            (a, b) if a == b => Sign::NonNegative,
            _ => Sign::NonPositive,
        }
    }
}

/// The sign analysis of every node of `p` (docs/accuracy.md, section 6):
/// a sum of two terms of one known sign has that sign (a difference,
/// of opposite signs); a product or quotient of known signs, the product
/// of the signs; `x·x`, `|x|` are non-negative; `max` is non-negative when
/// either operand is, `min` non-positive when either is.
pub fn signs(p: &Program) -> Vec<Sign> {
    let mut s: Vec<Sign> = Vec::with_capacity(p.nodes.len());
    for op in &p.nodes {
        let sign = match op {
            Op::Arg(_) => Sign::Unknown,
            Op::Const(q) if *q >= 0 => Sign::NonNegative,
            Op::Const(_) => Sign::NonPositive,
            Op::Neg(a) => s[*a].negated(),
            Op::Abs(_) => Sign::NonNegative,
            Op::Add(a, b) if s[*a] == s[*b] => s[*a],
            Op::Sub(a, b) if s[*a] == s[*b].negated() => s[*a],
            Op::Add(..) | Op::Sub(..) => Sign::Unknown,
            Op::Mul(a, b) | Op::Div(a, b) if a == b => Sign::NonNegative,
            Op::Mul(a, b) | Op::Div(a, b) => s[*a].times(s[*b]),
            Op::Max(a, b) if s[*a] == Sign::NonNegative || s[*b] == Sign::NonNegative => {
                Sign::NonNegative
            }
            Op::Min(a, b) if s[*a] == Sign::NonPositive || s[*b] == Sign::NonPositive => {
                Sign::NonPositive
            }
            Op::Max(a, b) | Op::Min(a, b) if s[*a] == s[*b] => s[*a],
            Op::Max(..) | Op::Min(..) => Sign::Unknown,
        };
        s.push(sign);
    }
    s
}

/// The a-priori bound's knowledge of one node `x` (docs/accuracy.md,
/// section 6): a real `m ≥ |x|` with `|x̂ − x| ≤ γ_k m`, and the computed
/// magnitude `M̂ ≥ low · m` with `M̂ ≥ |x̂|`.
#[derive(Clone, Debug)]
struct Shadow {
    /// The γ index `k`.
    k: usize,
    /// `low ≤ 1`, a dyadic lower bound of `M̂/m`.
    low: Rational,
    /// `M̂`; `None` in relative form, where `M̂ = |x̂|` of [`Shadow::node`],
    /// computed only where a magnitude reads it.
    mag: Option<Value>,
    /// The node whose `|x̂|` is `M̂` in relative form (the operand's
    /// for a negation or `|·|`).
    node: NodeId,
    /// Higham's relative form: `m = |x|` and `M̂ = |x̂|` (an exact value,
    /// a rounded constant, a sum of two exact operands, a sum of
    /// same-sign relative terms).
    relative: bool,
    /// For a sum of two exact operands, the operands: the sum is exact
    /// when `|x̂| < min(|â|, |b̂|)` (Sterbenz; section 6, rule (S)).
    exact_operands: Option<(NodeId, NodeId)>,
}

/// `q` rounded toward zero to a multiple of 2^-160: the factors `low`
/// stay short, and a smaller lower bound is still a lower bound.
fn dyadic_below(q: Rational) -> Rational {
    let scale = Integer::from(1) << 160u32;
    let n = Integer::from((q * &scale).floor_ref()).max(Integer::new());
    Rational::from((n, scale))
}

/// The a-priori bound of a gain function (docs/accuracy.md, section 6):
/// after the formula's operations, one magnitude `M̂` per inexact node
/// (Higham's γ_k form, `|x̂ − x| ≤ γ_k m`, `M̂ ≥ low · m`), none where the
/// node is in relative form; for a division by an inexact divisor that is
/// not in relative form, the margin `|b̂| > ê_b`. Returns
/// `Ê ≥ Σ_i |Ĝ_i − g_i| − η/2` over the outputs (`None` when every output
/// is exact) and the divisor checks.
fn apriori_bound(
    em: &mut Emitter,
    p: &Program,
    model: &Model,
    in_formula: &[bool],
    abs_of: &mut dyn FnMut(&mut Emitter, NodeId) -> Result<Value, AstError>,
) -> Result<(Option<Value>, Vec<Check>), AstError> {
    let ty = em.ty;
    let u = model.u();
    let one = Rational::from(1);
    let below = Rational::from(&one - &u);
    let gamma = |k: usize| {
        model.gamma(k).ok_or_else(|| {
            AstError(format!(
                "the a-priori error bound needs γ_{k}, beyond k·u < 1/2"
            ))
        })
    };
    let floor = em.konst(&model.floor())?;
    let largest = em.konst(
        &match ty {
            Float::F64 => Rational::from_f64(f64::MAX),
            Float::F32 => Rational::from_f32(f32::MAX),
        }
        .ok_or_else(|| AstError("internal: the largest number".to_string()))?,
    )?;
    // max(v, F), written so that a NaN `v` stays NaN.
    let floored = |em: &mut Emitter, v: Value| {
        em.let_shared(Expr::Select {
            lhs: v.clone(),
            op: Cmp::Less,
            rhs: floor.clone(),
            then: floor.clone(),
            otherwise: v,
        })
    };
    let sign = signs(p);
    let mut shadow: Vec<Option<Shadow>> = vec![None; p.nodes.len()];
    let mut checks: Vec<Check> = Vec::new();
    let get = |shadow: &[Option<Shadow>], id: NodeId| {
        shadow[id]
            .clone()
            .ok_or_else(|| AstError(format!("internal: node {id} bounded before its operands")))
    };
    let exact = |node: NodeId| Shadow {
        k: 0,
        low: Rational::from(1),
        mag: None,
        node,
        relative: true,
        exact_operands: None,
    };
    // M̂ of a node's shadow.
    let mag = |em: &mut Emitter,
               abs_of: &mut dyn FnMut(&mut Emitter, NodeId) -> Result<Value, AstError>,
               s: &Shadow|
     -> Result<Value, AstError> {
        match &s.mag {
            Some(v) => Ok(v.clone()),
            None => abs_of(em, s.node),
        }
    };
    for id in 0..p.nodes.len() {
        if !in_formula[id] {
            continue;
        }
        let s = match &p.nodes[id] {
            Op::Arg(_) => exact(id),
            Op::Const(q) => {
                let r = rounded_constant(q, ty)?;
                if r == *q {
                    exact(id)
                } else {
                    // |ĉ − c| ≤ γ_k |c|, checked exactly (k = 1 in the
                    // normal range).
                    let err = Rational::from(&r - q).abs();
                    let c = q.clone().abs();
                    let mut k = 1;
                    while gamma(k)? * &c < err {
                        k += 1;
                    }
                    Shadow {
                        k,
                        low: dyadic_below(&one - gamma(k)?),
                        mag: None,
                        node: id,
                        relative: true,
                        exact_operands: None,
                    }
                }
            }
            Op::Neg(a) | Op::Abs(a) => get(&shadow, *a)?,
            Op::Max(a, b) | Op::Min(a, b) => {
                let (sa, sb) = (get(&shadow, *a)?, get(&shadow, *b)?);
                if sa.k == 0 && sb.k == 0 {
                    exact(id)
                } else {
                    // |max(â, b̂) − max(a, b)| ≤ max of the errors; the
                    // magnitude is a sum so that a NaN of either stays.
                    Shadow {
                        k: sa.k.max(sb.k),
                        low: dyadic_below(below.clone() * sa.low.clone().min(sb.low.clone())),
                        mag: {
                            let (ma, mb) = (mag(em, abs_of, &sa)?, mag(em, abs_of, &sb)?);
                            Some(em.let_shared(Expr::Add(ma, mb)))
                        },
                        node: id,
                        relative: false,
                        exact_operands: None,
                    }
                }
            }
            Op::Add(a, b) | Op::Sub(a, b) => {
                let (sa, sb) = (get(&shadow, *a)?, get(&shadow, *b)?);
                let kk = sa.k.max(sb.k) + 1;
                let same_sign = match &p.nodes[id] {
                    Op::Add(..) => sign[*a] == sign[*b],
                    _ => sign[*a] == sign[*b].negated(),
                } && sign[*a] != Sign::Unknown;
                if sa.k == 0 && sb.k == 0 {
                    // (R1): one rounding of exact operands.
                    Shadow {
                        k: 1,
                        low: dyadic_below(&one - gamma(1)?),
                        mag: None,
                        node: id,
                        relative: true,
                        exact_operands: Some((*a, *b)),
                    }
                } else if sa.relative && sb.relative && same_sign {
                    // (R2): terms of one sign, each in relative form.
                    Shadow {
                        k: kk,
                        low: dyadic_below(&one - gamma(kk)?),
                        mag: None,
                        node: id,
                        relative: true,
                        exact_operands: None,
                    }
                } else {
                    let (ma, mb) = (mag(em, abs_of, &sa)?, mag(em, abs_of, &sb)?);
                    let general = em.let_shared(Expr::Add(ma, mb));
                    let low = dyadic_below(below.clone() * sa.low.clone().min(sb.low.clone()));
                    // (S): an exact operand plus a sum of exact operands
                    // that was itself exact at run time is again a sum of
                    // exact operands.
                    let sterbenz = match (&sa, &sb) {
                        (x, y) if x.k == 0 && y.exact_operands.is_some() => y.exact_operands,
                        (x, y) if y.k == 0 && x.exact_operands.is_some() => x.exact_operands,
                        _ => None,
                    };
                    match sterbenz {
                        Some((c, d)) if kk == 2 => {
                            let inner = if sa.k == 0 { &sb } else { &sa };
                            let (mc, md) = (abs_of(em, c)?, abs_of(em, d)?);
                            let smaller = em.let_shared(Expr::Select {
                                lhs: mc.clone(),
                                op: Cmp::Less,
                                rhs: md.clone(),
                                then: mc,
                                otherwise: md,
                            });
                            let mx = abs_of(em, id)?;
                            let inner_mag = mag(em, abs_of, inner)?;
                            let selected = em.let_(Expr::Select {
                                lhs: inner_mag,
                                op: Cmp::Less,
                                rhs: smaller,
                                then: mx,
                                otherwise: general,
                            });
                            Shadow {
                                k: 2,
                                low: low.min(dyadic_below(&one - gamma(1)?)),
                                mag: Some(selected),
                                node: id,
                                relative: false,
                                exact_operands: None,
                            }
                        }
                        _ => Shadow {
                            k: kk,
                            low,
                            mag: Some(general),
                            node: id,
                            relative: false,
                            exact_operands: None,
                        },
                    }
                }
            }
            Op::Mul(a, b) => {
                let (sa, sb) = (get(&shadow, *a)?, get(&shadow, *b)?);
                let kk = sa.k + sb.k;
                if sa.relative && sb.relative {
                    // (P1): m = max(|ab|, F), M̂ = max(|x̂|, F).
                    let mx = abs_of(em, id)?;
                    Shadow {
                        k: kk + 1,
                        low: dyadic_below(below.clone() * (&one - gamma(kk)?)),
                        mag: Some(floored(em, mx)),
                        node: id,
                        relative: false,
                        exact_operands: None,
                    }
                } else {
                    // (P2): m = max(m_a m_b, F), M̂ = max(fl(M̂_a M̂_b), F).
                    let (ma, mb) = (mag(em, abs_of, &sa)?, mag(em, abs_of, &sb)?);
                    let prod = em.let_shared(Expr::Mul(ma, mb));
                    Shadow {
                        k: kk + 1,
                        low: dyadic_below(below.clone() * &sa.low * &sb.low),
                        mag: Some(floored(em, prod)),
                        node: id,
                        relative: false,
                        exact_operands: None,
                    }
                }
            }
            Op::Div(a, b) => {
                let (sa, sb) = (get(&shadow, *a)?, get(&shadow, *b)?);
                let mb = abs_of(em, *b)?;
                if sb.relative {
                    // (Q1): m = max(m_a/|b|, F), M̂ = max(fl(M̂_a/|b̂|), F).
                    let (k, low) = if sb.k == 0 {
                        (sa.k + 1, dyadic_below(below.clone() * &sa.low))
                    } else {
                        // An inexact divisor in relative form: finite is
                        // all it needs (b̂ ≠ 0 proves b ≠ 0).
                        checks.push(Check::Compare {
                            lhs: mb.clone(),
                            op: Cmp::LessEqual,
                            rhs: Term::Value(largest.clone()),
                        });
                        let (ga, gb) = (gamma(sa.k)?, gamma(sb.k)?);
                        let over = Rational::from(&one - &gb);
                        let c = gb.clone() * (one.clone() + &ga) / &over
                            + &ga
                            + u.clone() * (one.clone() + &ga) / &over;
                        let mut k = sa.k.max(sb.k) + 1;
                        while gamma(k)? < c {
                            k += 1;
                        }
                        (
                            k,
                            dyadic_below(below.clone() * &sa.low / (one.clone() + &gb)),
                        )
                    };
                    let q = if sa.relative {
                        abs_of(em, id)?
                    } else {
                        let ma = mag(em, abs_of, &sa)?;
                        em.let_shared(Expr::Div(ma, mb))
                    };
                    Shadow {
                        k,
                        low,
                        mag: Some(floored(em, q)),
                        node: id,
                        relative: false,
                        exact_operands: None,
                    }
                } else {
                    // (Q2): ê_b = max(fl(β_b M̂_b), F) ≥ γ_kb m_b, the margin
                    // |b̂| > ê_b, d̂ = fl(|b̂| − ê_b), A = max(|x̂|, F),
                    // M̂ = max(fl(fl(max(fl(A M̂_b), F) + M̂_a) / d̂), A).
                    let beta = directed(&(gamma(sb.k)? / (below.clone() * &sb.low)), ty, true)?;
                    let beta = em.konst(&beta)?;
                    let (ma, mbm) = (mag(em, abs_of, &sa)?, mag(em, abs_of, &sb)?);
                    let scaled = em.let_shared(Expr::Mul(beta, mbm.clone()));
                    let eb = floored(em, scaled);
                    let check = Check::Compare {
                        lhs: mb.clone(),
                        op: Cmp::Greater,
                        rhs: Term::Value(eb.clone()),
                    };
                    if !checks.contains(&check) {
                        checks.push(check);
                    }
                    let d = em.let_shared(Expr::Sub(mb, eb));
                    let mx = abs_of(em, id)?;
                    let big_a = floored(em, mx);
                    let pa = em.let_(Expr::Mul(big_a.clone(), mbm));
                    let pa = floored(em, pa);
                    let num = em.let_(Expr::Add(pa, ma));
                    let quo = em.let_(Expr::Div(num, d));
                    let selected = em.let_(Expr::Select {
                        lhs: quo.clone(),
                        op: Cmp::Less,
                        rhs: big_a.clone(),
                        then: big_a,
                        otherwise: quo,
                    });
                    let five = Rational::from(rug::ops::Pow::pow(&below, 5u32));
                    Shadow {
                        k: sa.k.max(sb.k) + 1,
                        low: dyadic_below(five * sa.low.clone().min(sb.low.clone())),
                        mag: Some(selected),
                        node: id,
                        relative: false,
                        exact_operands: None,
                    }
                }
            }
        };
        shadow[id] = Some(s);
    }
    // Σ_i |Ĝ_i − g_i| ≤ B Σ_i M̂_i, B = max_i γ_k_i / low_i over the
    // inexact outputs; the sum of T terms and the product by B̂ lose at
    // most (1 − u)^T, and the product's underflow η/2.
    let mut worst = Rational::new();
    let mut terms = Vec::new();
    for &o in &p.outputs {
        let s = get(&shadow, o)?;
        if s.k == 0 {
            continue;
        }
        worst = worst.max(gamma(s.k)? / &s.low);
        terms.push(mag(em, abs_of, &s)?);
    }
    let count = terms.len();
    let Some(sum) = em.sum(terms) else {
        return Ok((None, checks));
    };
    let b = directed(
        &(worst / Rational::from(rug::ops::Pow::pow(&below, count as u32))),
        ty,
        true,
    )?;
    let b = em.konst(&b)?;
    Ok((Some(em.let_(Expr::Mul(b, sum))), checks))
}

/// The terms of a sum: the operands below the additions, subtractions and
/// negations from `id`, in order.
fn collect_terms(p: &Program, id: NodeId, out: &mut Vec<NodeId>) {
    match &p.nodes[id] {
        Op::Add(a, b) | Op::Sub(a, b) => {
            collect_terms(p, *a, out);
            collect_terms(p, *b, out);
        }
        Op::Neg(a) => collect_terms(p, *a, out),
        _ => out.push(id),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> FunctionAst {
        FunctionAst {
            ty: Float::F64,
            kind: Kind::Gain { rows: 1, cols: 1 },
            inputs: vec![Input {
                name: "a".to_string(),
                role: InputRole::Parameter,
            }],
            temps: vec!["t0".to_string()],
            flags: vec!["t1".to_string()],
            body: vec![
                Stmt::Let {
                    temp: 0,
                    expr: Expr::Mul(Value::Input(0), Value::Input(0)),
                    note: None,
                },
                Stmt::Flag {
                    flag: 0,
                    checks: vec![
                        Check::Finite(Value::Input(0)),
                        Check::Finite(Value::Temp(0)),
                    ],
                    note: None,
                },
                Stmt::Branch {
                    tests: vec![(0, Code::NonFinite)],
                },
                Stmt::Write {
                    output: 0,
                    value: Value::Temp(0),
                },
                Stmt::ReturnOk,
            ],
            contract: Some(Contract {
                eps_bits: 34,
                floor: None,
                smallest_sum: Rational::new(),
            }),
        }
    }

    /// A gain program of `ops` (arguments first), outputs `outputs`,
    /// without guards; operations named t0, t1, … in order.
    fn program(arguments: &[&str], ops: Vec<Op>, outputs: Vec<NodeId>) -> Program {
        let mut named = 0;
        let temps = ops
            .iter()
            .map(|op| {
                op.is_operation().then(|| {
                    named += 1;
                    format!("t{}", named - 1)
                })
            })
            .collect();
        Program {
            arguments: arguments.iter().map(|a| a.to_string()).collect(),
            nodes: ops,
            guard_prefix: 0,
            guards: Vec::new(),
            rows: outputs.len(),
            cols: 1,
            outputs,
            temps,
            named: Vec::new(),
        }
    }

    /// The f64 function `ast` at `x`: the return code and the output (the
    /// semantics the C and Rust printers give it, one rounding per
    /// operation, comparisons false on NaN).
    fn run_f64(ast: &FunctionAst, x: &[f64]) -> (i32, Vec<f64>) {
        let mut temps = vec![f64::NAN; ast.temps.len()];
        let mut flags = vec![false; ast.flags.len()];
        let mut out = vec![f64::NAN; ast.kind.outputs()];
        let val = |v: &Value, temps: &[f64]| match v {
            Value::Input(i) => x[*i],
            Value::Temp(t) => temps[*t],
            Value::Const(l) => {
                let m: f64 = l.magnitude.parse().unwrap();
                if l.negative {
                    -m
                } else {
                    m
                }
            }
        };
        let cmp = |a: f64, op: Cmp, b: f64| match op {
            Cmp::Less => a < b,
            Cmp::Greater => a > b,
            Cmp::GreaterEqual => a >= b,
            Cmp::LessEqual => a <= b,
        };
        for s in &ast.body {
            match s {
                Stmt::Let { temp, expr, .. } => {
                    let v = |w: &Value| val(w, &temps);
                    temps[*temp] = match expr {
                        Expr::Neg(a) => -v(a),
                        Expr::Abs(a) => {
                            if v(a) < 0.0 {
                                -v(a)
                            } else {
                                v(a)
                            }
                        }
                        Expr::Add(a, b) => v(a) + v(b),
                        Expr::Sub(a, b) => v(a) - v(b),
                        Expr::Mul(a, b) => v(a) * v(b),
                        Expr::Div(a, b) => v(a) / v(b),
                        Expr::Select {
                            lhs,
                            op,
                            rhs,
                            then,
                            otherwise,
                        } => {
                            if cmp(v(lhs), *op, v(rhs)) {
                                v(then)
                            } else {
                                v(otherwise)
                            }
                        }
                    };
                }
                Stmt::Flag { flag, checks, .. } => {
                    flags[*flag] = checks.iter().all(|c| match c {
                        Check::Finite(v) => val(v, &temps).is_finite(),
                        Check::Compare { lhs, op, rhs } => {
                            let r = match rhs {
                                Term::Value(v) => val(v, &temps),
                                Term::Product(a, b) => val(a, &temps) * val(b, &temps),
                            };
                            cmp(val(lhs, &temps), *op, r)
                        }
                    });
                }
                Stmt::Branch { tests } => {
                    if let Some((_, code)) = tests.iter().find(|(f, _)| !flags[*f]) {
                        let rc = match code {
                            Code::NonFinite => -1,
                            Code::Overflow => -2,
                            Code::Condition(k) => -3 - *k as i32,
                            Code::Inaccurate => INACCURATE,
                            Code::OutsideEnvelope => OUTSIDE_ENVELOPE,
                        };
                        return (rc, Vec::new());
                    }
                }
                Stmt::Write { output, value } => out[*output] = val(value, &temps),
                Stmt::ReturnOk => return (0, out),
            }
        }
        unreachable!("the check requires a success return")
    }

    /// A program exercising every rule of the a-priori bound (section 6
    /// of docs/accuracy.md), each marked at its node.
    fn every_rule() -> Program {
        use Op::*;
        let third = Rational::from((1, 3));
        program(
            &["a", "b", "c", "d"],
            vec![
                Arg(0),                         // 0 a
                Arg(1),                         // 1 b
                Arg(2),                         // 2 c
                Arg(3),                         // 3 d
                Sub(0, 1),                      // 4 a − b            (R1)
                Add(2, 4),                      // 5 c + (a − b)      (S)
                Const(Rational::from((1, 10))), // 6 0.1 rounded
                Const(third.clone()),           // 7 1/3 rounded
                Add(6, 7),                      // 8 0.1 + 1/3        (R2)
                Mul(4, 4),                      // 9 (a − b)²         (P1)
                Mul(9, 5),                      // 10                 (P2)
                Div(10, 3),                     // 11 / d             (Q1, exact)
                Div(11, 8),                     // 12 / (0.1 + 1/3)   (Q1, relative)
                Sub(9, 3),                      // 13 (a − b)² − d    (general)
                Div(12, 13),                    // 14                 (Q2)
                Add(14, 5),                     // 15
                Max(5, 13),                     // 16
                Mul(16, 7),                     // 17
            ],
            vec![14, 15, 17],
        )
    }

    /// Inputs chosen to break the bound where it could break: near
    /// cancellation of every difference, underflow and overflow of the
    /// products, exact Sterbenz cancellations, signs and zeros.
    fn adversarial(rng: &mut u64) -> Vec<f64> {
        let mut next = || {
            *rng ^= *rng << 13;
            *rng ^= *rng >> 7;
            *rng ^= *rng << 17;
            *rng
        };
        let pick = |next: &mut dyn FnMut() -> u64| -> f64 {
            let r = next();
            let sign = if r & 1 == 0 { 1.0 } else { -1.0 };
            let mantissa = 1.0 + (next() >> 11) as f64 / (1u64 << 53) as f64;
            let exp = match r >> 1 & 3 {
                0 => 0,
                1 => (next() % 40) as i32 - 20,
                2 => (next() % 600) as i32 - 300,
                _ => (next() % 2098) as i32 - 1075,
            };
            sign * mantissa
                * 2f64.powi(exp.clamp(-1000, 1000))
                * 2f64.powi((exp - exp.clamp(-1000, 1000)).max(-74))
        };
        let mut x: Vec<f64> = (0..4).map(|_| pick(&mut next)).collect();
        match next() % 6 {
            // a ≈ b: (R1) cancels, exactly (Sterbenz) or after rounding.
            0 => x[1] = x[0] * (1.0 + (next() % 64) as f64 * f64::EPSILON),
            // c ≈ −(a − b): the (S) sum cancels.
            1 => x[2] = -(x[0] - x[1]) * (1.0 + (next() % 8) as f64 * f64::EPSILON),
            // (a − b)² ≈ d: the general difference and the divisor of (Q2).
            2 => x[3] = (x[0] - x[1]) * (x[0] - x[1]) * (1.0 + (next() % 8) as f64 * f64::EPSILON),
            3 => x[3] = 0.0,
            4 => x[0] = x[1],
            _ => {}
        }
        x
    }

    #[test]
    fn the_a_priori_bound_keeps_the_contract_on_adversarial_inputs() {
        let p = every_rule();
        let ast = lower(
            &EmitOptions::default(),
            &p,
            &gain_signature(&p).0,
            gain_signature(&p).1,
            Float::F64,
        )
        .unwrap();
        let eps = Model::of(Float::F64).eps();
        let mut rng = 0x9e3779b97f4a7c15u64;
        let (mut accepted, mut codes) = (0, std::collections::BTreeMap::new());
        for _ in 0..40_000 {
            let x = adversarial(&mut rng);
            let (rc, got) = run_f64(&ast, &x);
            *codes.entry(rc).or_insert(0usize) += 1;
            if rc != 0 {
                continue;
            }
            accepted += 1;
            let q: Vec<Rational> = x.iter().map(|&v| Rational::from_f64(v).unwrap()).collect();
            let exact = p
                .eval_outputs_exact(&q)
                .expect("accepted at a pole of the formula");
            let big = exact.iter().map(|g| g.clone().abs()).max().unwrap();
            for (g, c) in exact.iter().zip(&got) {
                let err = (Rational::from_f64(*c).unwrap() - g).abs();
                assert!(
                    err <= eps.clone() * &big,
                    "contract broken at {x:?}: {c:e} against {}",
                    g.to_f64()
                );
            }
        }
        // Most inputs are far from every cancellation: the bound must not
        // refuse them all (a test that cannot fail would pass that way).
        assert!(accepted > 10_000, "{accepted} accepted; codes {codes:?}");
    }

    #[test]
    fn the_sign_analysis_holds_where_the_flagged_sums_would_cancel() {
        use Op::*;
        let p = program(
            &["a", "b"],
            vec![
                Arg(0),                    // 0
                Arg(1),                    // 1
                Sub(0, 1),                 // 2 unknown
                Mul(2, 2),                 // 3 ≥ 0 (square)
                Mul(1, 1),                 // 4 ≥ 0
                Add(3, 4),                 // 5 ≥ 0
                Neg(5),                    // 6 ≤ 0
                Sub(6, 3),                 // 7 ≤ 0
                Abs(2),                    // 8 ≥ 0
                Div(4, 5),                 // 9 ≥ 0
                Max(2, 8),                 // 10 ≥ 0
                Min(7, 0),                 // 11 ≤ 0
                Const(Rational::from(-2)), // 12 ≤ 0
                Mul(12, 3),                // 13 ≤ 0
                Sub(13, 9),                // 14 ≤ 0
                Add(0, 3),                 // 15 unknown
                Mul(15, 2),                // 16 unknown
                Add(2, 0),                 // 17 unknown
                Max(7, 2),                 // 18 unknown
                Min(8, 9),                 // 19 ≥ 0
            ],
            vec![14, 16, 17, 18, 19, 10, 11],
        );
        let s = signs(&p);
        use Sign::*;
        let expected = [
            Unknown,
            Unknown,
            Unknown,
            NonNegative,
            NonNegative,
            NonNegative,
            NonPositive,
            NonPositive,
            NonNegative,
            NonNegative,
            NonNegative,
            NonPositive,
            NonPositive,
            NonPositive,
            NonPositive,
            Unknown,
            Unknown,
            Unknown,
            Unknown,
            NonNegative,
        ];
        assert_eq!(s, expected);
        // Every claimed sign at inputs where the sums of the program
        // cancel (a = b, a = −(a − b)², tiny and huge magnitudes).
        let mut rng = 0x2545f4914f6cdd1du64;
        for _ in 0..5_000 {
            let x = adversarial(&mut rng);
            let (a, mut b) = (
                Rational::from_f64(x[0]).unwrap(),
                Rational::from_f64(x[1]).unwrap(),
            );
            if x[2] < 0.0 {
                b = a.clone();
            }
            let Some(v) = p.eval_exact(&[a, b]) else {
                continue;
            };
            for (id, sign) in s.iter().enumerate() {
                match sign {
                    NonNegative => assert!(v[id] >= 0, "node {id} negative at {x:?}"),
                    NonPositive => assert!(v[id] <= 0, "node {id} positive at {x:?}"),
                    Unknown => {}
                }
            }
        }
    }

    #[test]
    fn a_well_formed_function_passes_the_check() {
        assert_eq!(tiny().check(), Ok(()));
    }

    #[test]
    fn the_check_rejects_each_broken_invariant() {
        let mut read_early = tiny();
        read_early.body.swap(0, 1);
        let mut flag_after_write = tiny();
        flag_after_write.body.insert(
            4,
            Stmt::Flag {
                flag: 0,
                checks: vec![Check::Finite(Value::Temp(0))],
                note: None,
            },
        );
        let mut unwritten = tiny();
        unwritten.body.remove(3);
        let mut twice = tiny();
        twice.body.insert(
            4,
            Stmt::Write {
                output: 0,
                value: Value::Input(0),
            },
        );
        let mut no_return = tiny();
        no_return.body.pop();
        let mut bad_input = tiny();
        bad_input.body[0] = Stmt::Let {
            temp: 0,
            expr: Expr::Neg(Value::Input(1)),
            note: None,
        };
        let mut two_branches = tiny();
        two_branches.body.insert(
            3,
            Stmt::Branch {
                tests: vec![(0, Code::Inaccurate)],
            },
        );
        let mut untested_flag = tiny();
        untested_flag.body[2] = Stmt::Branch {
            tests: vec![(1, Code::NonFinite)],
        };
        for (what, ast) in [
            ("read before definition", read_early),
            ("flag after write", flag_after_write),
            ("output never written", unwritten),
            ("output written twice", twice),
            ("no success return", no_return),
            ("input out of range", bad_input),
            ("two branches", two_branches),
            ("undefined flag", untested_flag),
        ] {
            assert!(ast.check().is_err(), "{what} passed the check");
        }
    }

    #[test]
    fn negative_constants_keep_their_magnitude_and_sign() {
        let l = Literal::new(&Rational::from((-9, 2)), Float::F32).unwrap();
        assert_eq!(
            l,
            Literal {
                magnitude: "4.5".to_string(),
                negative: true,
                exact: None,
            }
        );
        assert!(Literal::new(&(Rational::from(1) << 200u32), Float::F32).is_err());
        // Not short and exact: the exact value rides along.
        let third = Literal::new(&Rational::from((4, 3)), Float::F64).unwrap();
        assert_eq!(third.exact.as_deref(), Some("4/3"));
        let tiny = Literal::new(
            &Rational::from((1, rug::Integer::from(1) << 53u32)),
            Float::F64,
        )
        .unwrap();
        assert_eq!(tiny.exact.as_deref(), Some("2^-53"));
        let tenth = Literal::new(&Rational::from((1, 10)), Float::F32).unwrap();
        // 1/10 reads exactly as its literal 0.1 (rounded to nearest).
        assert_eq!(tenth.exact, None);
    }

    #[test]
    fn directed_rounding_brackets_the_constant() {
        let third = Rational::from((1, 3));
        for ty in [Float::F64, Float::F32] {
            let up = directed(&third, ty, true).unwrap();
            let down = directed(&third, ty, false).unwrap();
            assert!(down < third && third < up, "{ty:?}");
        }
        let half = Rational::from((1, 2));
        assert_eq!(directed(&half, Float::F32, true).unwrap(), half);
    }
}
