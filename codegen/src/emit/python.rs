//! The Python printer: one module `<name>.py` per spec, for `DIR/python/`,
//! pure Python (the standard library's `math`, `numbers` and `struct`; no
//! NumPy needed, NumPy scalars and arrays accepted).
//!
//! It formats the same [`ast`](super::ast) nodes as the C and Rust
//! printers, statement for statement: one operation per temporary, in the
//! same order, the same constants, comparisons and return codes. A Python
//! `float` is an IEEE binary64 number and CPython evaluates each operation
//! of a statement as one rounded operation, so in double precision every
//! temporary is the C's, bit for bit. Two differences of Python are
//! bridged: a division by zero raises in Python, so divisions go through
//! `_div`, which returns the IEEE quotient (±∞ or NaN) as C does; and
//! `|x|` is the C's compare-and-negate (`_abs`), not `abs`.
//!
//! The f32 functions compute each operation in binary64 and round it to
//! binary32 (`_r32`, through `struct`): for `+ - * /` of binary32 operands
//! the binary64 result rounded to binary32 is the correctly rounded
//! binary32 result (binary64 has more than twice binary32's precision plus
//! two bits, so the double rounding is innocuous), so the f32 functions
//! return the C float functions' results too, as Python floats holding
//! binary32 values.

use super::ast::{
    Check, Code, Expr, FunctionAst, InputRole, Kind, Literal, Lowered, Stmt, Term, Value,
};
use super::{
    envelope_doc, function_doc, provenance, step_doc, step_envelope_doc, Float, Function, Unit,
};
use crate::ir::StepProgram;

/// Python keywords and the names the generated functions call (a
/// parameter of that name would shadow them).
#[rustfmt::skip]
const RESERVED: &[&str] = &[
    "False", "None", "True", "and", "as", "assert", "async", "await", "break", "class",
    "continue", "def", "del", "elif", "else", "except", "finally", "for", "from", "global",
    "if", "import", "in", "is", "lambda", "nonlocal", "not", "or", "pass", "raise", "return",
    "try", "while", "with", "yield",
    "float", "_div", "_abs", "_r32", "_isfinite", "_scalar", "_vector",
];

/// The Python name of an input called `name`: the name itself, or with
/// `_` appended while it is reserved or taken by another argument.
fn escape(name: &str, step: bool, taken: &[String]) -> String {
    let mut n = name.to_string();
    while RESERVED.contains(&n.as_str())
        || (step && ["x", "y", "u", "gain"].contains(&n.as_str()))
        || taken.contains(&n)
    {
        n.push('_');
    }
    n
}

fn parameter_names(ast: &FunctionAst) -> Vec<String> {
    let step = matches!(ast.kind, Kind::Step { .. });
    let mut out: Vec<String> = Vec::new();
    for p in ast.parameters() {
        let n = escape(p, step, &out);
        out.push(n);
    }
    out
}

fn upper(s: &str) -> String {
    s.to_ascii_uppercase()
}

/// A constant as a Python float literal holding the function precision's
/// value exactly.
fn constant(l: &Literal, ty: Float) -> String {
    let text = match ty {
        Float::F64 => l.magnitude.clone(),
        Float::F32 => {
            let x: f32 = l
                .magnitude
                .parse()
                .expect("checked: a binary32 literal parses");
            let exact = rug::Rational::from_f32(x).expect("checked: a finite literal");
            super::literal(&exact, Float::F64).expect("a binary32 value is a double")
        }
    };
    if l.negative {
        format!("(-{text})")
    } else {
        text
    }
}

fn value(names: &[String], temps: &[String], v: &Value, ty: Float) -> String {
    match v {
        Value::Input(i) => names[*i].clone(),
        Value::Temp(t) => temps[*t].clone(),
        Value::Const(l) => constant(l, ty),
    }
}

fn input_names(ast: &FunctionAst) -> Vec<String> {
    let m = ast.kind.gain_stride();
    let params = parameter_names(ast);
    let mut next = params.iter();
    ast.inputs
        .iter()
        .map(|i| match i.role {
            InputRole::Parameter => next.next().expect("one name per parameter").clone(),
            InputRole::Gain { row, col } => format!("gain[{}]", row * m + col),
            InputRole::State(j) => format!("x[{j}]"),
            InputRole::Measurement(k) => format!("y[{k}]"),
            InputRole::Input(l) => format!("u[{l}]"),
        })
        .collect()
}

/// Rounds an operation's text to the function's precision.
fn rounded(text: String, ty: Float) -> String {
    match ty {
        Float::F64 => text,
        Float::F32 => format!("_r32({text})"),
    }
}

/// The statements of `ast`; `codes` names a failure code's constant.
fn body(ast: &FunctionAst, codes: &dyn Fn(&Code) -> String) -> String {
    let ty = ast.ty;
    let names = input_names(ast);
    let v = |x: &Value| value(&names, &ast.temps, x, ty);
    let mut outputs: Vec<String> = vec![String::new(); ast.kind.outputs()];
    let mut out = String::new();
    let comment = |n: &Option<String>| n.as_ref().map(|n| format!("  # {n}")).unwrap_or_default();
    for s in &ast.body {
        match s {
            Stmt::Let { temp, expr, note } => {
                let rhs = match expr {
                    Expr::Neg(a) => format!("-{}", v(a)),
                    Expr::Abs(a) => format!("_abs({})", v(a)),
                    Expr::Add(a, b) => rounded(format!("{} + {}", v(a), v(b)), ty),
                    Expr::Sub(a, b) => rounded(format!("{} - {}", v(a), v(b)), ty),
                    Expr::Mul(a, b) => rounded(format!("{} * {}", v(a), v(b)), ty),
                    Expr::Div(a, b) => rounded(format!("_div({}, {})", v(a), v(b)), ty),
                    Expr::Select {
                        lhs,
                        op,
                        rhs,
                        then,
                        otherwise,
                    } => format!(
                        "({} if {} {} {} else {})",
                        v(then),
                        v(lhs),
                        op.symbol(),
                        v(rhs),
                        v(otherwise)
                    ),
                };
                out.push_str(&format!(
                    "    {} = {rhs}{}\n",
                    ast.temps[*temp],
                    comment(note)
                ));
            }
            Stmt::Flag { flag, checks, note } => {
                // `&` on bools does not short-circuit: the same work on
                // every path, as in C.
                let holds: Vec<String> = checks
                    .iter()
                    .map(|c| match c {
                        Check::Finite(x) => format!("_isfinite({})", v(x)),
                        Check::Compare { lhs, op, rhs } => {
                            let rhs = match rhs {
                                Term::Value(r) => v(r),
                                Term::Product(a, b) => {
                                    format!("({})", rounded(format!("{} * {}", v(a), v(b)), ty))
                                }
                            };
                            format!("({} {} {rhs})", v(lhs), op.symbol())
                        }
                    })
                    .collect();
                out.push_str(&format!(
                    "    {} = {}{}\n",
                    ast.flags[*flag],
                    holds.join(" & "),
                    comment(note)
                ));
            }
            Stmt::Branch { tests } => {
                let all: Vec<&str> = tests.iter().map(|(f, _)| ast.flags[*f].as_str()).collect();
                out.push_str(&format!("    if not ({}):\n", all.join(" & ")));
                let (last, first) = tests.split_last().expect("checked: a branch has tests");
                for (f, c) in first {
                    out.push_str(&format!(
                        "        if not {}:\n            return None, {}\n",
                        ast.flags[*f],
                        codes(c)
                    ));
                }
                out.push_str(&format!("        return None, {}\n", codes(&last.1)));
            }
            Stmt::Write { output, value } => outputs[*output] = v(value),
            Stmt::ReturnOk => {
                out.push_str(&format!("    return [{}], {{OK}}\n", outputs.join(", ")));
            }
        }
    }
    out
}

fn docstring(lines: &[String], indent: &str) -> String {
    let mut out = format!("{indent}\"\"\"");
    for (i, l) in lines.iter().enumerate() {
        let l = l.replace('\\', "\\\\").replace("\"\"\"", "\\\"\\\"\\\"");
        if i > 0 {
            out.push('\n');
            if !l.is_empty() {
                out.push_str(indent);
            }
        }
        out.push_str(&l);
    }
    out.push('\n');
    out.push_str(indent);
    out.push_str("\"\"\"\n");
    out
}

fn suffix(ty: Float) -> &'static str {
    match ty {
        Float::F64 => "",
        Float::F32 => "_f32",
    }
}

/// A function's argument checks and conversions.
fn prologue(fname: &str, ast: &FunctionAst, arrays: &[(&str, usize)]) -> String {
    let single = if ast.ty == Float::F32 {
        "True"
    } else {
        "False"
    };
    let mut out = String::new();
    for p in parameter_names(ast) {
        out.push_str(&format!(
            "    {p} = _scalar({p}, \"{p}\", \"{fname}\", {single})\n"
        ));
    }
    for (a, n) in arrays {
        out.push_str(&format!(
            "    {a} = _vector({a}, {n}, \"{a}\", \"{fname}\", {single})\n"
        ));
    }
    out
}

fn identity_line(ty: Float, c_name: &str) -> String {
    match ty {
        Float::F64 => format!(
            "Bit identity: the operations of the C function {c_name} in its order, each one \
             IEEE binary64 operation (CPython floats), so the result and code are the C's \
             (compiled without contraction), bit for bit."
        ),
        Float::F32 => format!(
            "Bit identity: the operations of the C function {c_name} in its order, each \
             rounded to binary32 (_r32), so the result and code are the C float function's \
             (FLT_EVAL_METHOD == 0), bit for bit; the values are Python floats holding \
             binary32 numbers."
        ),
    }
}

fn gain_function(
    unit: &Unit,
    f: &Function,
    ast: &FunctionAst,
    fast: &str,
    mut doc: Vec<String>,
) -> String {
    let ty = ast.ty;
    let u = upper(unit.c_prefix());
    let fname = format!("{}_{}{fast}{}", unit.c_prefix(), f.pole_set, suffix(ty));
    let params = parameter_names(ast);
    let sig: Vec<String> = params.iter().map(|p| format!("{p}: float")).collect();
    let mut out = format!(
        "def {fname}({}) -> Tuple[Optional[List[float]], int]:\n",
        sig.join(", ")
    );
    let mut lines = vec![format!(
        "{} of pole set `{}`{}: (gain, code), gain flat and row-major ({} entries), None on a \
         nonzero code.",
        unit.synthesis.gain_name(),
        f.pole_set,
        if fast.is_empty() {
            ""
        } else {
            ", fast path over the envelope"
        },
        f.program.rows * f.program.cols
    )];
    if ty == Float::F32 {
        lines.push(format!(
            "The f32 variant of {}_{}{fast}: the same operations in single precision.",
            unit.c_prefix(),
            f.pole_set
        ));
    }
    lines.push(String::new());
    lines.append(&mut doc);
    lines.push(String::new());
    lines.push(identity_line(ty, &fname));
    out.push_str(&docstring(&lines, "    "));
    out.push_str(&prologue(&fname, ast, &[]));
    let factors: Vec<String> = f.program.guards.iter().map(|g| g.text.clone()).collect();
    let codes = |c: &Code| format!("{u}_{}", unit_code(unit, &factors, c).name);
    out.push_str(&body(ast, &codes).replace("{OK}", &format!("{u}_OK")));
    out
}

/// A failure code of a function as the unit's code table numbers it:
/// `factors` are the function's condition factors.
fn unit_code<'a>(unit: &'a Unit, factors: &[String], c: &Code) -> &'a super::codes::Entry {
    unit.codes
        .lookup(c, factors)
        .expect("checked: the unit's table has every written code")
}

/// `<prefix>_control_law[_f32](x, gain)`: u = K x̂.
fn law_functions(unit: &Unit, s: &crate::ir::LawProgram, lowered: &Lowered) -> String {
    let u = upper(unit.c_prefix());
    let mut out = String::new();
    for (_, ast) in unit.precision_asts(lowered) {
        let ty = ast.ty;
        let fname = format!("{}_control_law{}", unit.c_prefix(), suffix(ty));
        out.push_str(&format!(
            "def {fname}(x: Sequence[float], gain: Sequence[float]) -> Tuple[Optional[List[float]], int]:\n"
        ));
        let mut lines = vec![format!(
            "The control law: (u, code), u a list of {} entries, None on a nonzero code.",
            s.p
        )];
        lines.push(String::new());
        lines.extend(super::law_doc(unit, s));
        lines.push(String::new());
        lines.push(identity_line(ty, &fname));
        out.push_str(&docstring(&lines, "    "));
        out.push_str(&prologue(&fname, ast, &[("x", s.n), ("gain", s.p * s.n)]));
        let codes = |c: &Code| format!("{u}_{}", unit_code(unit, &[], c).name);
        out.push_str(&body(ast, &codes).replace("{OK}", &format!("{u}_OK")));
        out.push_str("\n\n");
    }
    out
}

fn step_functions(unit: &Unit, s: &StepProgram, lowered: &Lowered) -> String {
    let u = upper(unit.c_prefix());
    let mut out = String::new();
    for (_, ast) in unit.precision_asts(lowered) {
        let ty = ast.ty;
        let fname = format!("{}_step{}", unit.c_prefix(), suffix(ty));
        let params = parameter_names(ast);
        let mut sig: Vec<String> = params.iter().map(|p| format!("{p}: float")).collect();
        let mut args = params.clone();
        let mut arrays = vec![("x", s.n), ("y", s.m)];
        sig.extend(["x: Sequence[float]".into(), "y: Sequence[float]".into()]);
        args.extend(["x".into(), "y".into()]);
        if s.p > 0 {
            sig.push("u: Sequence[float]".into());
            args.push("u".into());
            arrays.push(("u", s.p));
        }
        sig.push("gain: Sequence[float]".into());
        args.push("gain".into());
        arrays.push(("gain", s.n * s.m));
        out.push_str(&format!(
            "def {fname}({}) -> Tuple[Optional[List[float]], int]:\n",
            sig.join(", ")
        ));
        let mut lines = vec![format!(
            "The observer update: (x_next, code), x_next a list of {} entries, None on a \
             nonzero code.",
            s.n
        )];
        if ty == Float::F32 {
            lines.push(format!(
                "The f32 variant of {}_step: the same operations in single precision.",
                unit.c_prefix()
            ));
        }
        lines.push(String::new());
        lines.extend(step_doc(unit, s));
        lines.push(String::new());
        lines.push(identity_line(ty, &fname));
        out.push_str(&docstring(&lines, "    "));
        out.push_str(&prologue(&fname, ast, &arrays));
        let factors: Vec<String> = s.program.guards.iter().map(|g| g.text.clone()).collect();
        let codes = |c: &Code| format!("{u}_{}", unit_code(unit, &factors, c).name);
        out.push_str(&body(ast, &codes).replace("{OK}", &format!("{u}_OK")));
        out.push_str("\n\n");
        if let Some(fast) = &unit.step_envelope {
            let fast_name = format!("{}_step_envelope{}", unit.c_prefix(), suffix(ty));
            let fast_ast = fast.ast.get(ty);
            out.push_str(&format!(
                "def {fast_name}({}) -> Tuple[Optional[List[float]], int]:\n",
                sig.join(", ")
            ));
            let mut lines = vec![format!(
                "{fname}'s certified fast path over its box: (x_next, code), None on a nonzero \
                 code."
            )];
            lines.push(String::new());
            lines.extend(step_envelope_doc(unit, s, fast));
            lines.push(String::new());
            lines.push(identity_line(ty, &fast_name));
            out.push_str(&docstring(&lines, "    "));
            out.push_str(&prologue(&fast_name, fast_ast, &arrays));
            out.push_str(&body(fast_ast, &codes).replace("{OK}", &format!("{u}_OK")));
            out.push_str("\n\n");
        }
        for f in unit.observer_functions() {
            let w = format!("{}_{}_step{}", unit.c_prefix(), f.pole_set, suffix(ty));
            out.push_str(&format!(
                "def {w}({}) -> Tuple[Optional[List[float]], int]:\n",
                sig.join(", ")
            ));
            out.push_str(&docstring(
                &[format!(
                    "{fname} under the name of pole set `{}`, whose gain {}_{}{} it takes.",
                    f.pole_set,
                    unit.c_prefix(),
                    f.pole_set,
                    suffix(ty)
                )],
                "    ",
            ));
            out.push_str(&format!("    return {fname}({})\n\n\n", args.join(", ")));
        }
    }
    out
}

/// The helpers every module defines (only those it uses).
fn helpers(unit: &Unit) -> String {
    let mut out = String::from(
        r#"def _scalar(v: Any, name: str, function: str, single: bool) -> float:
    """A parameter as a float (binary32-rounded for the f32 functions), as a C call converts it."""
    if isinstance(v, (bool, str, bytes)) or not isinstance(v, _numbers.Real):
        raise TypeError(f"{function}: {name} must be a real number, not {type(v).__name__}")
    x = float(v)
    return _r32(x) if single else x


def _vector(v: Any, n: int, name: str, function: str, single: bool) -> List[float]:
    """An array argument (a sequence or a NumPy array of n entries) as a list of floats."""
    if hasattr(v, "ravel"):
        v = v.ravel()
    if isinstance(v, (str, bytes)) or len(v) != n:
        raise ValueError(f"{function}: {name} must have {n} entries")
    return [_scalar(e, name, function, single) for e in v]


def _div(a: float, b: float) -> float:
    """a / b as IEEE 754 (and C) divide: +-inf or NaN where Python raises ZeroDivisionError."""
    if b == 0.0:
        if a == 0.0 or a != a or b != b:
            return _math.nan
        return _math.copysign(_math.inf, a) * _math.copysign(1.0, b)
    return a / b


def _r32(x: float) -> float:
    """x rounded to nearest binary32 (ties to even), overflowing to +-inf, as a float."""
    if x >= _F32_OVERFLOW:
        return _math.inf
    if x <= -_F32_OVERFLOW:
        return -_math.inf
    return _struct.unpack("<f", _struct.pack("<f", x))[0]


# The binary32 rounding threshold 2^128 - 2^103: halfway between the largest
# binary32 number and 2^128, and from it up round to infinity (struct.pack
# raises there instead).
_F32_OVERFLOW = 3.4028235677973366e38
_isfinite = _math.isfinite

"#,
    );
    if unit.asts().any(FunctionAst::uses_abs) {
        out.push_str(
            r#"

def _abs(x: float) -> float:
    """|x| exactly as the C helper computes it (x < 0 ? -x : x)."""
    return -x if x < 0.0 else x
"#,
        );
    }
    out
}

/// The constants of the return codes and shapes.
fn constants(unit: &Unit) -> String {
    let u = upper(unit.c_prefix());
    let mut out = String::from(
        "# Return codes shared by every function of this module (the C header's table).\n",
    );
    out.push_str(&format!("{u}_OK = 0\n"));
    for e in &unit.codes.entries {
        out.push_str(&format!("{u}_{} = {}  # {}\n", e.name, e.value, e.meaning));
    }
    for f in &unit.functions {
        let m = format!("{u}_{}", upper(&f.pole_set));
        let p = &f.program;
        out.push_str(&format!("\n{m}_ROWS = {}\n{m}_COLS = {}\n", p.rows, p.cols));
    }
    if let Some(s) = &unit.step {
        out.push_str(&format!(
            "\n{u}_STATES = {}\n{u}_MEASUREMENTS = {}\n",
            s.n, s.m
        ));
        if s.p > 0 {
            out.push_str(&format!("{u}_INPUTS = {}\n", s.p));
        }
    }
    out
}

/// The module text.
pub fn module(unit: &Unit) -> String {
    let mut head = provenance(unit);
    head.push(String::new());
    head.push(
        "Pure Python: every function returns (result, code) with the C function's code; the \
         result is a flat row-major list of floats, None on a nonzero code. Arguments may be \
         Python or NumPy numbers and sequences or NumPy arrays; a wrong type or length raises \
         (TypeError, ValueError), as C rejects it at compile time."
            .to_string(),
    );
    head.push(
        "Bit identity with the C holds on CPython with IEEE 754 binary64 floats (every \
         current platform): each statement is one rounded operation in the C's order."
            .to_string(),
    );
    let mut out = docstring(&head, "");
    out.push_str(
        "\nimport math as _math\nimport numbers as _numbers\nimport struct as _struct\n\
         from typing import Any, List, Optional, Sequence, Tuple\n\n",
    );
    out.push_str(&constants(unit));
    out.push_str("\n\n");
    out.push_str(&helpers(unit));
    out.push_str("\n\n");
    // Exactly the functions and precisions the C writes ([emit]'s
    // selection).
    for f in &unit.functions {
        if unit.general {
            for (_, ast) in unit.precision_asts(&f.ast) {
                out.push_str(&gain_function(unit, f, ast, "", function_doc(unit, f)));
                out.push_str("\n\n");
            }
        }
        if let Some(fast) = &f.envelope {
            for (_, ast) in unit.precision_asts(&fast.ast) {
                out.push_str(&gain_function(
                    unit,
                    f,
                    ast,
                    "_envelope",
                    envelope_doc(unit, f),
                ));
                out.push_str("\n\n");
            }
        }
    }
    if let (Some(s), Some(lowered)) = (&unit.step, &unit.step_ast) {
        out.push_str(&step_functions(unit, s, lowered));
    }
    if let (Some(s), Some(lowered)) = (&unit.law, &unit.law_ast) {
        out.push_str(&law_functions(unit, s, lowered));
    }
    out.trim_end().to_string() + "\n"
}
