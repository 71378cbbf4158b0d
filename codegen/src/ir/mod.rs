//! Expression IR for generated gain functions: a hash-consed DAG of
//! arithmetic on the function arguments, built from all gain entries of a
//! pole set together so that common subexpressions are computed once.
//!
//! * The input is language-neutral and independent of the spec:
//!   [`GainFormulas`] — the entries as canonical rational functions, their
//!   validity conditions and the [`Plan`]s that may write them (the
//!   derivation prepares them, `derive::lowering`).
//! * [`build`] turns them into a [`Program`] (the `builder`: factored
//!   products over the condition polynomials, Horner forms for the
//!   remaining sums, shared powers and denominators; `products`: shared
//!   sub-products; `schedule`: the evaluation order and names).
//! * Constants stay exact ([`Rational`]) until a printer rounds them.
//! * [`Program`] fixes the evaluation order (guards first, then the
//!   formulas) and names temporaries in order of first use, so that the C
//!   and Rust printers emit the same operations in the same order — which is
//!   what makes their f64 results bit-identical.

pub mod build;
mod builder;
mod factor;
pub mod formulas;
mod products;
mod schedule;
pub mod step;
#[cfg(test)]
mod tests;

use rug::Rational;
use std::fmt;

pub use build::{build, BuildError};
pub use formulas::{Condition, GainFormulas, Plan, PlanName, SymmetricFunctions};
pub use step::{control_law, step, LawProgram, StepArgument, StepModel, StepProgram};

/// Index of a node in [`Program::nodes`].
pub type NodeId = usize;

/// One operation of the DAG. Operands always have smaller ids.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Op {
    /// Function argument `i` (in [`Program::arguments`] order).
    Arg(usize),
    /// An exact constant, rounded only when printed.
    Const(Rational),
    Neg(NodeId),
    Add(NodeId, NodeId),
    Sub(NodeId, NodeId),
    Mul(NodeId, NodeId),
    Div(NodeId, NodeId),
    /// `|x|`, printed as a compare-and-negate helper (no libm needed).
    Abs(NodeId),
    /// The larger operand (`a > b ? a : b`): exact. Used to order the
    /// terms of a condition factor at run time (see `builder.rs`).
    Max(NodeId, NodeId),
    /// The smaller operand (`a < b ? a : b`): exact.
    Min(NodeId, NodeId),
}

impl Op {
    /// The operands of the node.
    pub fn operands(&self) -> Vec<NodeId> {
        match *self {
            Op::Arg(_) | Op::Const(_) => Vec::new(),
            Op::Neg(a) | Op::Abs(a) => vec![a],
            Op::Add(a, b)
            | Op::Sub(a, b)
            | Op::Mul(a, b)
            | Op::Div(a, b)
            | Op::Max(a, b)
            | Op::Min(a, b) => vec![a, b],
        }
    }

    /// Whether the node is an operation (as opposed to a leaf).
    pub fn is_operation(&self) -> bool {
        !matches!(self, Op::Arg(_) | Op::Const(_))
    }
}

/// Exact operation counts by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpCounts {
    pub add: usize,
    /// Subtractions and negations.
    pub sub: usize,
    pub mul: usize,
    pub div: usize,
    /// Comparisons (guards, finiteness checks; an `abs` is one comparison
    /// plus, when taken, one negation, counted here as one comparison).
    pub cmp: usize,
}

impl OpCounts {
    /// Arithmetic operations (everything but comparisons).
    pub fn arithmetic(&self) -> usize {
        self.add + self.sub + self.mul + self.div
    }

    /// All operations.
    pub fn total(&self) -> usize {
        self.arithmetic() + self.cmp
    }

    fn count(&mut self, op: &Op) {
        match op {
            Op::Arg(_) | Op::Const(_) => {}
            Op::Neg(_) | Op::Sub(..) => self.sub += 1,
            Op::Add(..) => self.add += 1,
            Op::Mul(..) => self.mul += 1,
            Op::Div(..) => self.div += 1,
            Op::Abs(_) | Op::Max(..) | Op::Min(..) => self.cmp += 1,
        }
    }
}

impl fmt::Display for OpCounts {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ops ({} +, {} -, {} *, {} /), {} comparisons",
            self.arithmetic(),
            self.add,
            self.sub,
            self.mul,
            self.div,
            self.cmp
        )
    }
}

/// A validity condition checked before any division: the function fails
/// with code `−(2 + index)` unless `|value| > tol · scale` (see
/// [`crate::emit`] for the rule and the tolerances). `scale` is `None` for a
/// single-term factor, where the rule reduces to `value ≠ 0`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Guard {
    /// Position in the derived gain's condition list.
    pub index: usize,
    /// The condition factor as text (the expression syntax).
    pub text: String,
    /// Whether the factor divides a denominator of the final formula.
    pub in_formula: bool,
    /// `|factor|`.
    pub magnitude: NodeId,
    /// `Σ |terms of factor|`.
    pub scale: Option<NodeId>,
}

/// A scheduled straight-line program computing one gain matrix.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Program {
    /// Argument names, in function-argument order.
    pub arguments: Vec<String>,
    /// Nodes in evaluation order: operands before users; every node needed
    /// by a guard comes before every node needed only by the formulas.
    pub nodes: Vec<Op>,
    /// Number of leading nodes needed by the guards.
    pub guard_prefix: usize,
    pub guards: Vec<Guard>,
    /// Gain entries, row-major.
    pub outputs: Vec<NodeId>,
    pub rows: usize,
    pub cols: usize,
    /// Temporary names (`t0`, `t1`, … in order of first use) per node;
    /// `None` for leaves.
    pub temps: Vec<Option<String>>,
    /// The spec's `[names]` the formulas are computed through, each once,
    /// in the spec's order (empty when computing through them would not
    /// make the program smaller).
    pub named: Vec<NamedValue>,
}

/// A quantity of the spec's `[names]` that the program computes once and
/// reuses: its value is `±nodes[node]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NamedValue {
    pub name: String,
    /// The definition as the spec writes it.
    pub written: String,
    /// The node holding the value (an operation, or an argument when the
    /// name is one up to sign).
    pub node: NodeId,
    /// Whether the value is `−nodes[node]` (the sign folds into the
    /// operations that use it).
    pub negated: bool,
}

impl NamedValue {
    /// "a24 = (Jz - Jy)*Omega/Jx", the line the generated code's comments
    /// show, with how the program holds it.
    pub fn describe(&self, p: &Program) -> String {
        let sign = if self.negated { "-" } else { "" };
        let held = match &p.nodes[self.node] {
            Op::Arg(i) => format!("the argument {sign}{}, no operation", p.arguments[*i]),
            Op::Const(q) => format!("the constant {sign}{q}"),
            _ => format!(
                "computed once as {sign}{}",
                p.temps[self.node].as_deref().unwrap_or_default()
            ),
        };
        format!("{} = {} ({held})", self.name, self.written)
    }
}

impl Program {
    /// Operations of the gain formulas alone (what the goals count).
    pub fn formula_counts(&self) -> OpCounts {
        let mut c = OpCounts::default();
        let used = self.reachable(&self.outputs);
        for (id, op) in self.nodes.iter().enumerate() {
            if used[id] {
                c.count(op);
            }
        }
        c
    }

    /// Operations of the guards (condition values that the formulas do not
    /// reuse, magnitudes, thresholds and comparisons) and of the finiteness
    /// checks of the inputs and outputs (two comparisons each).
    pub fn guard_counts(&self) -> OpCounts {
        let mut c = OpCounts::default();
        let used = self.reachable(&self.outputs);
        for (id, op) in self.nodes.iter().enumerate() {
            if !used[id] {
                c.count(op);
            }
        }
        for g in &self.guards {
            // tol · scale and the comparison.
            if g.scale.is_some() {
                c.mul += 1;
            }
            c.cmp += 1;
        }
        let computed = self
            .outputs
            .iter()
            .filter(|&&o| self.nodes[o].is_operation())
            .count();
        c.cmp += 2 * (self.arguments.len() + computed);
        c
    }

    /// Marks the nodes reachable from `roots`.
    pub fn reachable(&self, roots: &[NodeId]) -> Vec<bool> {
        reachable(&self.nodes, roots)
    }

    /// Exact value of every node at `point` (one rational per argument);
    /// `None` where a division by zero occurs. Constants are exact here,
    /// so this checks the algebra of the program, not its rounding.
    pub fn eval_exact(&self, point: &[Rational]) -> Option<Vec<Rational>> {
        let mut v: Vec<Rational> = Vec::with_capacity(self.nodes.len());
        for op in &self.nodes {
            let x = match op {
                Op::Arg(i) => point.get(*i)?.clone(),
                Op::Const(q) => q.clone(),
                Op::Neg(a) => Rational::from(-&v[*a]),
                Op::Abs(a) => v[*a].clone().abs(),
                Op::Add(a, b) => Rational::from(&v[*a] + &v[*b]),
                Op::Sub(a, b) => Rational::from(&v[*a] - &v[*b]),
                Op::Mul(a, b) => Rational::from(&v[*a] * &v[*b]),
                Op::Div(a, b) => {
                    if v[*b] == 0 {
                        return None;
                    }
                    Rational::from(&v[*a] / &v[*b])
                }
                Op::Max(a, b) => v[*a].clone().max(v[*b].clone()),
                Op::Min(a, b) => v[*a].clone().min(v[*b].clone()),
            };
            v.push(x);
        }
        Some(v)
    }

    /// Exact gain entries at `point` (see [`Program::eval_exact`]).
    pub fn eval_outputs_exact(&self, point: &[Rational]) -> Option<Vec<Rational>> {
        let v = self.eval_exact(point)?;
        Some(self.outputs.iter().map(|&o| v[o].clone()).collect())
    }

    /// f64 evaluation in program order — the reference semantics of the
    /// printed C and Rust (one rounding per operation, constants rounded to
    /// nearest). Guards are not applied.
    pub fn eval_f64(&self, point: &[f64]) -> Option<Vec<f64>> {
        self.eval_in_format(point)
    }

    /// The same in binary32, the `f32` functions' semantics (each argument
    /// first rounded to the nearest f32, as the caller's conversion does).
    pub fn eval_f32(&self, point: &[f64]) -> Option<Vec<f32>> {
        self.eval_in_format(point)
    }

    fn eval_in_format<F: EvalFormat>(&self, point: &[f64]) -> Option<Vec<F>> {
        let mut v: Vec<F> = Vec::with_capacity(self.nodes.len());
        for op in &self.nodes {
            let x = match op {
                Op::Arg(i) => F::from_f64(*point.get(*i)?),
                Op::Const(q) => F::nearest(q),
                Op::Neg(a) => -v[*a],
                Op::Abs(a) => v[*a].abs(),
                Op::Add(a, b) => v[*a] + v[*b],
                Op::Sub(a, b) => v[*a] - v[*b],
                Op::Mul(a, b) => v[*a] * v[*b],
                Op::Div(a, b) => v[*a] / v[*b],
                // As printed: `a > b ? a : b`, `a < b ? a : b` (NaN picks b).
                Op::Max(a, b) => {
                    if v[*a] > v[*b] {
                        v[*a]
                    } else {
                        v[*b]
                    }
                }
                Op::Min(a, b) => {
                    if v[*a] < v[*b] {
                        v[*a]
                    } else {
                        v[*b]
                    }
                }
            };
            v.push(x);
        }
        Some(self.outputs.iter().map(|&o| v[o]).collect())
    }
}

impl fmt::Display for Program {
    /// A language-neutral listing (for review and debugging).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = |id: NodeId| -> String {
            match &self.nodes[id] {
                Op::Arg(i) => self.arguments[*i].clone(),
                Op::Const(q) => q.to_string(),
                _ => self.temps[id].clone().unwrap_or_default(),
            }
        };
        for (id, op) in self.nodes.iter().enumerate() {
            let rhs = match op {
                Op::Arg(_) | Op::Const(_) => continue,
                Op::Neg(a) => format!("-{}", name(*a)),
                Op::Abs(a) => format!("|{}|", name(*a)),
                Op::Add(a, b) => format!("{} + {}", name(*a), name(*b)),
                Op::Sub(a, b) => format!("{} - {}", name(*a), name(*b)),
                Op::Mul(a, b) => format!("{} * {}", name(*a), name(*b)),
                Op::Div(a, b) => format!("{} / {}", name(*a), name(*b)),
                Op::Max(a, b) => format!("max({}, {})", name(*a), name(*b)),
                Op::Min(a, b) => format!("min({}, {})", name(*a), name(*b)),
            };
            writeln!(f, "{} = {rhs}", name(id))?;
            if id + 1 == self.guard_prefix {
                for g in &self.guards {
                    let s = g
                        .scale
                        .map_or("0".to_string(), |s| format!("tol * {}", name(s)));
                    writeln!(
                        f,
                        "guard {}: {} > {s}   ({})",
                        g.index,
                        name(g.magnitude),
                        g.text
                    )?;
                }
            }
        }
        for (k, &o) in self.outputs.iter().enumerate() {
            writeln!(f, "gain[{k}] = {}", name(o))?;
        }
        Ok(())
    }
}

/// Marks the nodes of `nodes` (operands before users) reachable from
/// `roots`: the one walk behind scheduling, product sharing, cost counting
/// and [`Program::reachable`].
pub fn reachable(nodes: &[Op], roots: &[NodeId]) -> Vec<bool> {
    let mut seen = vec![false; nodes.len()];
    let mut stack: Vec<NodeId> = roots.to_vec();
    while let Some(id) = stack.pop() {
        if !std::mem::replace(&mut seen[id], true) {
            stack.extend(nodes[id].operands());
        }
    }
    seen
}

/// A binary format a program is evaluated in, operation by operation as
/// printed.
trait EvalFormat:
    Copy
    + PartialOrd
    + std::ops::Neg<Output = Self>
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
{
    fn from_f64(x: f64) -> Self;
    fn nearest(q: &Rational) -> Self;
    fn abs(self) -> Self;
}

impl EvalFormat for f64 {
    fn from_f64(x: f64) -> Self {
        x
    }
    fn nearest(q: &Rational) -> Self {
        crate::linalg::scalar::to_f64_nearest(q)
    }
    fn abs(self) -> Self {
        f64::abs(self)
    }
}

impl EvalFormat for f32 {
    fn from_f64(x: f64) -> Self {
        x as f32
    }
    fn nearest(q: &Rational) -> Self {
        crate::linalg::scalar::to_f32_nearest(q)
    }
    fn abs(self) -> Self {
        f32::abs(self)
    }
}
