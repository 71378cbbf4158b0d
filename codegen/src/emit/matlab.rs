//! The MATLAB/Octave printer: one function file `<function>.m` per
//! generated function (gain, fast path over the envelope, observer update
//! and its per-pole-set names, each in f64 and f32), for `DIR/matlab/`.
//!
//! It formats the same [`ast`](super::ast) nodes as the C and Rust
//! printers, statement for statement: one operation per temporary, in the
//! same order, the same constants, the same comparisons and the same
//! return codes, so that in double precision every temporary — and so the
//! gain — is the C's, bit for bit. MATLAB and Octave evaluate a scalar
//! expression of one operation as one IEEE operation (no contraction into
//! fused multiply-adds, no extended precision on x86-64 and aarch64), and
//! read a decimal literal to the nearest double; the constants are the
//! shortest decimals that read back to the C's (for `single`, the exact
//! binary32 value written as a double, then `single(...)`, which is exact).
//! `|x|` and the selects are the C's compare-and-negate and compare-and-
//! choose, written as `if`, so that `-0` and NaN come out as in C.
//!
//! Each function checks its arguments' shapes (a real numeric scalar per
//! parameter, arrays of the C's lengths, in any orientation) with `error`,
//! which C's types do at compile time, then converts them with `double` or
//! `single` as a C call converts its arguments. It returns `[out, code]`:
//! `out` the flat row-major gain (or the update's next state) as a row
//! vector, `[]` on a nonzero code.

use super::ast::{Check, Code, Expr, FunctionAst, InputRole, Kind, Lowered, Stmt, Term, Value};
use super::{
    envelope_doc, function_doc, provenance, step_doc, step_envelope_doc, Float, Function, Unit,
};
use crate::ir::StepProgram;

/// Words a MATLAB/Octave variable cannot be, and the functions the
/// generated files call (a parameter of that name would shadow them).
#[rustfmt::skip]
const RESERVED: &[&str] = &[
    // MATLAB keywords
    "break", "case", "catch", "classdef", "continue", "else", "elseif", "end", "for",
    "function", "global", "if", "otherwise", "parfor", "persistent", "return", "spmd",
    "switch", "try", "while",
    // Octave's further keywords
    "do", "until", "unwind_protect", "unwind_protect_cleanup", "end_unwind_protect",
    "end_try_catch", "endfunction", "endif", "endwhile", "endfor", "endparfor", "endswitch",
    "methods", "properties", "events", "enumeration", "arguments",
    // functions the generated files call, and their outputs
    "single", "double", "isfinite", "isnumeric", "isreal", "isscalar", "numel", "error",
    "code", "gain", "x_next",
];

/// The MATLAB name of an input called `name`: the name itself, or with
/// `_` appended while it is reserved or taken by another argument.
fn escape(name: &str, step: bool, taken: &[String]) -> String {
    let mut n = name.to_string();
    while RESERVED.contains(&n.as_str())
        || (step && ["x", "y", "u"].contains(&n.as_str()))
        || taken.contains(&n)
    {
        n.push('_');
    }
    n
}

/// The MATLAB names of the by-value parameters of `ast`, in order.
fn parameter_names(ast: &FunctionAst) -> Vec<String> {
    let step = matches!(ast.kind, Kind::Step { .. });
    let mut out: Vec<String> = Vec::new();
    for p in ast.parameters() {
        let n = escape(p, step, &out);
        out.push(n);
    }
    out
}

/// A constant as MATLAB text of the function's precision.
fn constant(l: &super::ast::Literal, ty: Float) -> String {
    let sign = if l.negative { "-" } else { "" };
    match ty {
        Float::F64 => {
            if l.negative {
                format!("(-{})", l.magnitude)
            } else {
                l.magnitude.clone()
            }
        }
        Float::F32 => {
            // The binary32 value, exactly, as a double; `single` of it is
            // exact (no double rounding through a decimal).
            let x: f32 = l
                .magnitude
                .parse()
                .expect("checked: a binary32 literal parses");
            let exact = rug::Rational::from_f32(x).expect("checked: a finite literal");
            let text = super::literal(&exact, Float::F64).expect("a binary32 value is a double");
            format!("single({sign}{text})")
        }
    }
}

fn value(names: &[String], temps: &[String], v: &Value, ty: Float) -> String {
    match v {
        Value::Input(i) => names[*i].clone(),
        Value::Temp(t) => temps[*t].clone(),
        Value::Const(l) => constant(l, ty),
    }
}

/// The MATLAB text of each input of `ast` (1-based indices).
fn input_names(ast: &FunctionAst) -> Vec<String> {
    let m = ast.kind.gain_stride();
    let params = parameter_names(ast);
    let mut next = params.iter();
    ast.inputs
        .iter()
        .map(|i| match i.role {
            InputRole::Parameter => next.next().expect("one name per parameter").clone(),
            InputRole::Gain { row, col } => format!("gain({})", row * m + col + 1),
            InputRole::State(j) => format!("x({})", j + 1),
            InputRole::Measurement(k) => format!("y({})", k + 1),
            InputRole::Input(l) => format!("u({})", l + 1),
        })
        .collect()
}

/// A failure code of a function as the unit's code table numbers it (the
/// C macro's value and name suffix): `factors` are the function's
/// condition factors, which the table maps to unit-wide codes.
fn unit_code(unit: &Unit, factors: &[String], c: &Code) -> (i32, String) {
    let e = unit
        .codes
        .lookup(c, factors)
        .expect("checked: the unit's table has every written code");
    (e.value, e.name.clone())
}

fn comment_lines(lines: &[String], out: &mut String) {
    for l in lines {
        if l.is_empty() {
            out.push_str("%\n");
        } else {
            out.push_str(&format!("%   {l}\n"));
        }
    }
}

/// The bit-identity conditions every file states.
fn identity_lines(ty: Float) -> Vec<String> {
    match ty {
        Float::F64 => vec![
            "Bit identity: each statement is one IEEE binary64 operation in the order of the C \
             function of this name, so on an IEEE machine (x86-64, aarch64) in MATLAB or \
             Octave >= 6 the returned gain and code are the C's (compiled without contraction), \
             bit for bit."
                .to_string(),
        ],
        Float::F32 => vec![
            "Bit identity: the same statements on single values (binary32, each operation \
             rounded once), as the C float function with FLT_EVAL_METHOD == 0."
                .to_string(),
        ],
    }
}

/// A function's argument checks and conversions.
fn prologue(fname: &str, ast: &FunctionAst, arrays: &[(&str, usize)]) -> String {
    let conv = match ast.ty {
        Float::F64 => "double",
        Float::F32 => "single",
    };
    let mut out = String::new();
    for p in parameter_names(ast) {
        out.push_str(&format!(
            "  if ~(isnumeric({p}) && isreal({p}) && isscalar({p}))\n    \
             error('{fname}: {p} must be a real numeric scalar');\n  end\n  {p} = {conv}({p});\n"
        ));
    }
    for (a, n) in arrays {
        out.push_str(&format!(
            "  if ~(isnumeric({a}) && isreal({a}) && numel({a}) == {n})\n    \
             error('{fname}: {a} must be a real numeric array of {n} entries');\n  end\n  \
             {a} = {conv}({a});\n"
        ));
    }
    out
}

/// The statements of `ast` as MATLAB, the outputs assigned to `output`.
fn body(unit: &Unit, factors: &[String], ast: &FunctionAst, output: &str) -> String {
    let code = |c: &Code| unit_code(unit, factors, c);
    let ty = ast.ty;
    let names = input_names(ast);
    let v = |x: &Value| value(&names, &ast.temps, x, ty);
    let mut outputs: Vec<String> = vec![String::new(); ast.kind.outputs()];
    let mut out = String::new();
    for s in &ast.body {
        match s {
            Stmt::Let { temp, expr, note } => {
                let t = &ast.temps[*temp];
                let note = note.as_ref().map(|n| format!(" % {n}")).unwrap_or_default();
                let line = match expr {
                    Expr::Neg(a) => format!("{t} = -{};", v(a)),
                    Expr::Abs(a) => {
                        let a = v(a);
                        format!("if {a} < 0, {t} = -{a}; else, {t} = {a}; end")
                    }
                    Expr::Add(a, b) => format!("{t} = {} + {};", v(a), v(b)),
                    Expr::Sub(a, b) => format!("{t} = {} - {};", v(a), v(b)),
                    Expr::Mul(a, b) => format!("{t} = {} * {};", v(a), v(b)),
                    Expr::Div(a, b) => format!("{t} = {} / {};", v(a), v(b)),
                    Expr::Select {
                        lhs,
                        op,
                        rhs,
                        then,
                        otherwise,
                    } => format!(
                        "if {} {} {}, {t} = {}; else, {t} = {}; end",
                        v(lhs),
                        op.symbol(),
                        v(rhs),
                        v(then),
                        v(otherwise)
                    ),
                };
                out.push_str(&format!("  {line}{note}\n"));
            }
            Stmt::Flag { flag, checks, note } => {
                // `&` on scalars does not short-circuit: the same work on
                // every path, as in C.
                let holds: Vec<String> = checks
                    .iter()
                    .map(|c| match c {
                        Check::Finite(x) => format!("isfinite({})", v(x)),
                        Check::Compare { lhs, op, rhs } => {
                            let rhs = match rhs {
                                Term::Value(r) => v(r),
                                Term::Product(a, b) => format!("({} * {})", v(a), v(b)),
                            };
                            format!("({} {} {rhs})", v(lhs), op.symbol())
                        }
                    })
                    .collect();
                let note = note.as_ref().map(|n| format!(" % {n}")).unwrap_or_default();
                out.push_str(&format!(
                    "  {} = {};{note}\n",
                    ast.flags[*flag],
                    holds.join(" & ")
                ));
            }
            Stmt::Branch { tests } => {
                let all: Vec<&str> = tests.iter().map(|(f, _)| ast.flags[*f].as_str()).collect();
                out.push_str(&format!("  if ~({})\n", all.join(" & ")));
                let (last, first) = tests.split_last().expect("checked: a branch has tests");
                for (f, c) in first {
                    let (value, name) = code(c);
                    out.push_str(&format!(
                        "    if ~{}\n      code = {value}; % {name}\n      return;\n    end\n",
                        ast.flags[*f],
                    ));
                }
                let (value, name) = code(&last.1);
                out.push_str(&format!(
                    "    code = {value}; % {name}\n    return;\n  end\n"
                ));
            }
            Stmt::Write { output, value } => outputs[*output] = v(value),
            Stmt::ReturnOk => {
                out.push_str(&format!("  {output} = [{}];\n", outputs.join(", ")));
                out.push_str("  code = 0; % OK\n");
            }
        }
    }
    out
}

/// The text of one function file.
fn file(
    unit: &Unit,
    fname: &str,
    signature: &str,
    summary: &str,
    doc: &[String],
    ty: Float,
    code: &str,
) -> String {
    let mut out = format!("function {signature}\n");
    out.push_str(&format!("%{} {summary}\n", fname.to_ascii_uppercase()));
    out.push_str(&format!("%   {signature}\n%\n"));
    comment_lines(doc, &mut out);
    out.push_str("%\n");
    comment_lines(&identity_lines(ty), &mut out);
    out.push_str("%\n");
    comment_lines(&provenance(unit), &mut out);
    out.push_str(code);
    out.push_str("end\n");
    out
}

fn suffix(ty: Float) -> &'static str {
    match ty {
        Float::F64 => "",
        Float::F32 => "_f32",
    }
}

fn gain_file(
    unit: &Unit,
    f: &Function,
    ast: &FunctionAst,
    fast: &str,
    doc: Vec<String>,
) -> (String, String) {
    let ty = ast.ty;
    let base = format!("{}_{}{fast}", unit.c_prefix(), f.pole_set);
    let fname = format!("{base}{}", suffix(ty));
    let signature = format!(
        "[gain, code] = {fname}({})",
        parameter_names(ast).join(", ")
    );
    let summary = match (ty, fast.is_empty()) {
        (Float::F64, true) => format!(
            "{} of pole set `{}`, flat and row-major.",
            unit.synthesis.gain_name(),
            f.pole_set
        ),
        (Float::F64, false) => format!(
            "fast path of pole set `{}` over the envelope (outside it: OUTSIDE_ENVELOPE).",
            f.pole_set
        ),
        (Float::F32, _) => format!("{base} in single precision: the same operations."),
    };
    let mut code = String::from("  gain = [];\n");
    code.push_str(&prologue(&fname, ast, &[]));
    let factors: Vec<String> = f.program.guards.iter().map(|g| g.text.clone()).collect();
    code.push_str(&body(unit, &factors, ast, "gain"));
    (
        format!("{fname}.m"),
        file(unit, &fname, &signature, &summary, &doc, ty, &code),
    )
}

/// The step's argument list (without the gain's name) and its arrays.
fn step_arguments(ast: &FunctionAst, s: &StepProgram) -> (Vec<String>, Vec<(&'static str, usize)>) {
    let mut args = parameter_names(ast);
    let mut arrays = vec![("x", s.n), ("y", s.m)];
    args.extend(["x".to_string(), "y".to_string()]);
    if s.p > 0 {
        args.push("u".to_string());
        arrays.push(("u", s.p));
    }
    args.push("gain".to_string());
    arrays.push(("gain", s.n * s.m));
    (args, arrays)
}

fn step_files(unit: &Unit, s: &StepProgram, lowered: &Lowered, out: &mut Vec<(String, String)>) {
    let factors: Vec<String> = s.program.guards.iter().map(|g| g.text.clone()).collect();
    for (_, ast) in unit.precision_asts(lowered) {
        let ty = ast.ty;
        let fname = format!("{}_step{}", unit.c_prefix(), suffix(ty));
        let (args, arrays) = step_arguments(ast, s);
        let summary = match ty {
            Float::F64 if s.current => "current-estimator update x_pred = A x + B u, \
                                        x_next = x_pred + L (C x_pred - y)."
                .to_string(),
            Float::F64 => "observer update x_next = A x + B u + L (C x - y).".to_string(),
            Float::F32 => format!("{}_step in single precision.", unit.c_prefix()),
        };
        // The file of the update (or of its fast path) `name` with body `ast`.
        let update_file = |name: &str, ast: &FunctionAst, summary: &str, doc: &[String]| {
            let signature = format!("[x_next, code] = {name}({})", args.join(", "));
            let mut code = String::from("  x_next = [];\n");
            code.push_str(&prologue(name, ast, &arrays));
            code.push_str(&body(unit, &factors, ast, "x_next"));
            (
                format!("{name}.m"),
                file(unit, name, &signature, summary, doc, ty, &code),
            )
        };
        out.push(update_file(&fname, ast, &summary, &step_doc(unit, s)));
        if let Some(fast) = &unit.step_envelope {
            let fast_name = format!("{}_step_envelope{}", unit.c_prefix(), suffix(ty));
            out.push(update_file(
                &fast_name,
                fast.ast.get(ty),
                &format!("{fname}'s certified fast path over its box."),
                &step_envelope_doc(unit, s, fast),
            ));
        }
        for f in unit.observer_functions() {
            let w = format!("{}_{}_step{}", unit.c_prefix(), f.pole_set, suffix(ty));
            let signature = format!("[x_next, code] = {w}({})", args.join(", "));
            let summary = format!("{fname} under the name of pole set `{}`.", f.pole_set);
            let code = format!("  [x_next, code] = {fname}({});\n", args.join(", "));
            out.push((
                format!("{w}.m"),
                file(unit, &w, &signature, &summary, &[], ty, &code),
            ));
        }
    }
}

/// The function files of `unit`: (file name, text), in a fixed order.
pub fn files(unit: &Unit) -> Vec<(String, String)> {
    let mut out = Vec::new();
    // Exactly the functions and precisions the C writes ([emit]'s
    // selection).
    for f in &unit.functions {
        if unit.general {
            for (_, ast) in unit.precision_asts(&f.ast) {
                out.push(gain_file(unit, f, ast, "", function_doc(unit, f)));
            }
        }
        if let Some(fast) = &f.envelope {
            for (_, ast) in unit.precision_asts(&fast.ast) {
                out.push(gain_file(unit, f, ast, "_envelope", envelope_doc(unit, f)));
            }
        }
    }
    if let (Some(s), Some(lowered)) = (&unit.step, &unit.step_ast) {
        step_files(unit, s, lowered, &mut out);
    }
    if let (Some(s), Some(lowered)) = (&unit.law, &unit.law_ast) {
        law_files(unit, s, lowered, &mut out);
    }
    out
}

/// `<prefix>_control_law[_f32].m`: u = K x̂.
fn law_files(
    unit: &Unit,
    s: &crate::ir::LawProgram,
    lowered: &Lowered,
    out: &mut Vec<(String, String)>,
) {
    for (_, ast) in unit.precision_asts(lowered) {
        let ty = ast.ty;
        let fname = format!("{}_control_law{}", unit.c_prefix(), suffix(ty));
        let signature = format!("[u, code] = {fname}(x, gain)");
        let summary = match ty {
            Float::F64 => "control law u = K x.".to_string(),
            Float::F32 => format!("{}_control_law in single precision.", unit.c_prefix()),
        };
        let mut code = String::from("  u = [];\n");
        code.push_str(&prologue(&fname, ast, &[("x", s.n), ("gain", s.p * s.n)]));
        code.push_str(&body(unit, &[], ast, "u"));
        out.push((
            format!("{fname}.m"),
            file(
                unit,
                &fname,
                &signature,
                &summary,
                &super::law_doc(unit, s),
                ty,
                &code,
            ),
        ));
    }
}
