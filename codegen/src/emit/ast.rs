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
//! - [`Stmt::Require`] returns a negative [`Code`] unless every [`Check`]
//!   (a finiteness test or a comparison) holds — the input checks, the
//!   condition guards and the output check are all of this kind;
//! - [`Stmt::Write`] stores an output entry; [`Stmt::ReturnOk`] ends the
//!   success path.
//!
//! [`FunctionAst::check`] enforces what the printers rely on: every
//! temporary is defined once and before it is read, every input and output
//! index is in range, every output is written exactly once, no write comes
//! before the last `Require` (a failing call leaves the output untouched),
//! and the body ends with the only `ReturnOk`.
//!
//! **Extension points** (each is one place here plus one formatting arm in
//! each printer):
//! - a new kind of function input (e.g. a known input vector `u` of the
//!   observer update): a variant of [`InputRole`];
//! - a new precondition (e.g. "every input lies in its declared box"): a
//!   variant of [`Check`] and a `Require` pushed by the lowering
//!   ([`lower`]), with its own [`Code`];
//! - a new return code: a variant of [`Code`];
//! - annotations a printer derives from the checks (e.g. ACSL `requires`
//!   clauses in C): read the `Require` statements of the AST.
//!
//! [`ir::Program`]: crate::ir::Program
//! [`ir::StepProgram`]: crate::ir::StepProgram

use super::{literal, tolerance, Float};
use crate::ir::{NodeId, Op, Program, StepArgument, StepProgram};
use crate::spec::EmitOptions;
use rug::Rational;
use std::fmt;

/// A constant rounded to nearest in the function's precision, finite.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Literal {
    /// `|value|` as the shortest decimal that reads back to it, always a
    /// floating literal (`4.0`, `1e-5`), without a type suffix.
    pub magnitude: String,
    pub negative: bool,
}

impl Literal {
    /// The literal of `q` in `ty`; an error when `q` rounds to infinity.
    pub fn new(q: &Rational, ty: Float) -> Result<Literal, AstError> {
        let magnitude = literal(&q.clone().abs(), ty)
            .ok_or_else(|| AstError(format!("constant {q} overflows")))?;
        Ok(Literal {
            magnitude,
            negative: *q < 0,
        })
    }
}

/// What a statement reads.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Value {
    /// Input `i` of [`FunctionAst::inputs`].
    Input(usize),
    /// Temporary `i` of [`FunctionAst::temps`].
    Temp(usize),
    Const(Literal),
}

/// One operation, one rounding.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Expr {
    Neg(Value),
    /// `|x|` by compare-and-negate (no libm).
    Abs(Value),
    Add(Value, Value),
    Sub(Value, Value),
    Mul(Value, Value),
    Div(Value, Value),
}

impl Expr {
    /// The operands, in order.
    pub fn operands(&self) -> Vec<&Value> {
        match self {
            Expr::Neg(a) | Expr::Abs(a) => vec![a],
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => vec![a, b],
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

/// A test that holds on the success path. Each is false for NaN operands.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Check {
    /// The value is neither NaN nor ±∞.
    Finite(Value),
    /// `lhs > rhs`.
    Greater { lhs: Value, rhs: Term },
}

impl Check {
    fn values(&self) -> Vec<&Value> {
        match self {
            Check::Finite(v) => vec![v],
            Check::Greater { lhs, rhs } => {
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
    /// −1: an input is NaN or infinite, or an output overflowed.
    NonFinite,
    /// −(2 + i): condition factor `i` is too close to zero.
    Condition(usize),
}

/// One statement.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Stmt {
    /// `temps[temp] = expr`, a constant of the rest of the function.
    Let { temp: usize, expr: Expr },
    /// Return `fail` unless every check holds.
    Require {
        checks: Vec<Check>,
        fail: Code,
        /// What the checks test, for a comment next to them.
        note: Option<String>,
    },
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
}

impl Kind {
    /// Number of output entries.
    pub fn outputs(self) -> usize {
        match self {
            Kind::Gain { rows, cols } => rows * cols,
            Kind::Step { n, .. } => n,
        }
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
    pub body: Vec<Stmt>,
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

    /// Whether any check is a finiteness test.
    pub fn uses_finite(&self) -> bool {
        self.body.iter().any(|s| match s {
            Stmt::Require { checks, .. } => checks.iter().any(|c| matches!(c, Check::Finite(_))),
            _ => false,
        })
    }

    /// The invariants the printers rely on (see the module doc).
    pub fn check(&self) -> Result<(), AstError> {
        let bad = |m: String| Err(AstError(format!("internal: function AST: {m}")));
        let mut defined = vec![false; self.temps.len()];
        let mut written = vec![false; self.kind.outputs()];
        let mut writing = false;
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
            match s {
                Stmt::Let { temp, expr } => {
                    for v in expr.operands() {
                        read(v, &defined)?;
                    }
                    match defined.get_mut(*temp) {
                        None => return bad(format!("temporary {temp} out of range")),
                        Some(true) => return bad(format!("temporary {temp} defined twice")),
                        Some(d) => *d = true,
                    }
                }
                Stmt::Require { checks, .. } => {
                    if writing {
                        return bad("a check after an output write".to_string());
                    }
                    if checks.is_empty() {
                        return bad("a require without checks".to_string());
                    }
                    for c in checks {
                        for v in c.values() {
                            read(v, &defined)?;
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
        if let Some(o) = written.iter().position(|w| !w) {
            return bad(format!("output {o} never written"));
        }
        Ok(())
    }
}

/// Lowers a gain function's program in both precisions.
pub fn gain(options: &EmitOptions, p: &Program) -> Result<Lowered, AstError> {
    let inputs: Vec<Input> = p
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
    Ok(Lowered {
        f64: lower(options, p, &inputs, kind, Float::F64)?,
        f32: lower(options, p, &inputs, kind, Float::F32)?,
    })
}

/// Lowers the observer update in both precisions.
pub fn step(options: &EmitOptions, s: &StepProgram) -> Result<Lowered, AstError> {
    let p = &s.program;
    let inputs: Vec<Input> = (0..p.arguments.len())
        .map(|i| Input {
            name: p.arguments[i].clone(),
            role: match s.argument(i) {
                StepArgument::Parameter(_) => InputRole::Parameter,
                StepArgument::Gain(row, col) => InputRole::Gain { row, col },
                StepArgument::State(j) => InputRole::State(j),
                StepArgument::Measurement(k) => InputRole::Measurement(k),
            },
        })
        .collect();
    let kind = Kind::Step { n: s.n, m: s.m };
    Ok(Lowered {
        f64: lower(options, p, &inputs, kind, Float::F64)?,
        f32: lower(options, p, &inputs, kind, Float::F32)?,
    })
}

/// The statements of a program: the inputs' finiteness, the guard prefix,
/// the guards in condition order, the formulas, the outputs' finiteness,
/// the writes and the success return.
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
    let mut temps = Vec::new();
    let mut temp_of: Vec<Option<usize>> = vec![None; p.nodes.len()];
    for (id, op) in p.nodes.iter().enumerate() {
        if op.is_operation() {
            let name = p.temps[id]
                .clone()
                .ok_or_else(|| AstError(format!("internal: operation {id} has no temporary")))?;
            temp_of[id] = Some(temps.len());
            temps.push(name);
        }
    }
    let value =
        |id: NodeId| -> Result<Value, AstError> {
            Ok(match &p.nodes[id] {
                Op::Arg(i) => Value::Input(*i),
                Op::Const(q) => Value::Const(Literal::new(q, ty)?),
                _ => Value::Temp(temp_of[id].ok_or_else(|| {
                    AstError(format!("internal: operation {id} has no temporary"))
                })?),
            })
        };
    let statement = |id: NodeId| -> Result<Option<Stmt>, AstError> {
        let expr = match &p.nodes[id] {
            Op::Arg(_) | Op::Const(_) => return Ok(None),
            Op::Neg(a) => Expr::Neg(value(*a)?),
            Op::Abs(a) => Expr::Abs(value(*a)?),
            Op::Add(a, b) => Expr::Add(value(*a)?, value(*b)?),
            Op::Sub(a, b) => Expr::Sub(value(*a)?, value(*b)?),
            Op::Mul(a, b) => Expr::Mul(value(*a)?, value(*b)?),
            Op::Div(a, b) => Expr::Div(value(*a)?, value(*b)?),
        };
        Ok(temp_of[id].map(|temp| Stmt::Let { temp, expr }))
    };
    let mut body = Vec::new();
    // The finiteness check reads every input, so every parameter is used
    // even where the formula does not need it.
    if !inputs.is_empty() {
        body.push(Stmt::Require {
            checks: (0..inputs.len())
                .map(|i| Check::Finite(Value::Input(i)))
                .collect(),
            fail: Code::NonFinite,
            note: None,
        });
    }
    for id in 0..p.guard_prefix {
        body.extend(statement(id)?);
    }
    let tol = Value::Const(Literal::new(&tolerance(options, ty), ty)?);
    let zero = Value::Const(Literal::new(&Rational::new(), ty)?);
    for g in &p.guards {
        let rhs = match g.scale {
            None => Term::Value(zero.clone()),
            Some(s) => Term::Product(tol.clone(), value(s)?),
        };
        body.push(Stmt::Require {
            checks: vec![Check::Greater {
                lhs: value(g.magnitude)?,
                rhs,
            }],
            fail: Code::Condition(g.index),
            note: Some(g.text.clone()),
        });
    }
    for id in p.guard_prefix..p.nodes.len() {
        body.extend(statement(id)?);
    }
    let computed: Vec<Check> = p
        .outputs
        .iter()
        .filter(|&&o| p.nodes[o].is_operation())
        .map(|&o| value(o).map(Check::Finite))
        .collect::<Result<_, _>>()?;
    if !computed.is_empty() {
        body.push(Stmt::Require {
            checks: computed,
            fail: Code::NonFinite,
            note: None,
        });
    }
    for (output, &o) in p.outputs.iter().enumerate() {
        body.push(Stmt::Write {
            output,
            value: value(o)?,
        });
    }
    body.push(Stmt::ReturnOk);
    let ast = FunctionAst {
        ty,
        kind,
        inputs: inputs.to_vec(),
        temps,
        body,
    };
    ast.check()?;
    Ok(ast)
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
            body: vec![
                Stmt::Require {
                    checks: vec![Check::Finite(Value::Input(0))],
                    fail: Code::NonFinite,
                    note: None,
                },
                Stmt::Let {
                    temp: 0,
                    expr: Expr::Mul(Value::Input(0), Value::Input(0)),
                },
                Stmt::Write {
                    output: 0,
                    value: Value::Temp(0),
                },
                Stmt::ReturnOk,
            ],
        }
    }

    #[test]
    fn a_well_formed_function_passes_the_check() {
        assert_eq!(tiny().check(), Ok(()));
    }

    #[test]
    fn the_check_rejects_each_broken_invariant() {
        let mut read_early = tiny();
        read_early.body.swap(1, 2);
        let mut check_after_write = tiny();
        check_after_write.body.insert(
            3,
            Stmt::Require {
                checks: vec![Check::Finite(Value::Temp(0))],
                fail: Code::NonFinite,
                note: None,
            },
        );
        let mut unwritten = tiny();
        unwritten.body.remove(2);
        let mut twice = tiny();
        twice.body.insert(
            3,
            Stmt::Write {
                output: 0,
                value: Value::Input(0),
            },
        );
        let mut no_return = tiny();
        no_return.body.pop();
        let mut bad_input = tiny();
        bad_input.body[1] = Stmt::Let {
            temp: 0,
            expr: Expr::Neg(Value::Input(1)),
        };
        for (what, ast) in [
            ("read before definition", read_early),
            ("check after write", check_after_write),
            ("output never written", unwritten),
            ("output written twice", twice),
            ("no success return", no_return),
            ("input out of range", bad_input),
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
                negative: true
            }
        );
        assert!(Literal::new(&(Rational::from(1) << 200u32), Float::F32).is_err());
    }
}
