//! The C99 printer: `<name>.h` and `<name>.c` per spec.
//!
//! No allocation, recursion or globals; `static` helpers only, and only
//! those used; no `==`/`!=` on floating values (guards compare with `>`,
//! which also rejects NaN); no header beyond the unit's own, since the
//! finiteness test compares against the largest finite value instead of
//! calling `isfinite`, and `|x|` is a compare-and-negate helper.

use super::ast::{
    Check, Code, Expr, FunctionAst, InputRole, Lowered, Stmt, Term, Value, OUTSIDE_ENVELOPE,
};
use super::{
    envelope_doc, function_doc, provenance, step_doc, step_envelope_doc, Float, Function, Unit,
};
use crate::ir::StepProgram;
use crate::spec::CStandard;

/// Largest finite values, as literals that round to exactly them.
const F64_MAX: &str = "1.7976931348623157e308";
const F32_MAX: &str = "3.4028235e38f";

fn upper(s: &str) -> String {
    s.to_ascii_uppercase()
}

/// The C type of a precision: `double`/`float` or the `[emit]` names.
fn ctype(unit: &Unit, ty: Float) -> String {
    match ty {
        Float::F64 => unit.options.float64.as_deref().unwrap_or("double"),
        Float::F32 => unit.options.float32.as_deref().unwrap_or("float"),
    }
    .to_string()
}

fn c89(unit: &Unit) -> bool {
    unit.options.c_standard == CStandard::C89
}

/// Storage class of the generated definitions: external, or `static
/// inline` in the header-only mode.
fn storage(unit: &Unit) -> &'static str {
    if unit.options.header_only {
        "static inline "
    } else {
        ""
    }
}

fn suffix(ty: Float) -> &'static str {
    match ty {
        Float::F64 => "",
        Float::F32 => "f",
    }
}

fn helper(unit: &Unit, name: &str, ty: Float) -> String {
    let s = match ty {
        Float::F64 => "",
        Float::F32 => "f",
    };
    // Header-only units of several specs meet in one translation unit:
    // their helpers need distinct names.
    if unit.options.header_only {
        format!("polesynth_{}_{name}{s}", unit.c_prefix())
    } else {
        format!("polesynth_{name}{s}")
    }
}

/// ` /* note */` after a statement (nothing without a note); a `*/` in
/// the note cannot end the comment early.
fn trailing_comment(note: &Option<String>) -> String {
    note.as_ref()
        .map(|n| format!(" /* {} */", n.replace("*/", "* /")))
        .unwrap_or_default()
}

/// The exact values of the literals `values` reads that are not short
/// exact decimals (`4/3`, `2^-53`; `lit = exact` when a line has several),
/// joined with the statement's own note.
fn note_with_exact(note: &Option<String>, values: &[&Value]) -> Option<String> {
    let exact: Vec<(String, String)> = values
        .iter()
        .filter_map(|v| match v {
            Value::Const(l) => l.exact.clone().map(|e| (l.magnitude.clone(), e)),
            _ => None,
        })
        .fold(Vec::new(), |mut acc, x| {
            if !acc.contains(&x) {
                acc.push(x);
            }
            acc
        });
    let text = match exact.len() {
        0 => None,
        1 if values
            .iter()
            .filter(|v| matches!(v, Value::Const(_)))
            .count()
            == 1 =>
        {
            Some(exact[0].1.clone())
        }
        _ => Some(
            exact
                .iter()
                .map(|(l, e)| format!("{l} = {e}"))
                .collect::<Vec<_>>()
                .join(", "),
        ),
    };
    match (note, text) {
        (None, t) => t,
        (Some(n), None) => Some(n.clone()),
        (Some(n), Some(t)) => Some(format!("{t}; {n}")),
    }
}

fn comment_block(lines: &[String]) -> String {
    let mut out = String::from("/*\n");
    for l in lines {
        if l.is_empty() {
            out.push_str(" *\n");
        } else {
            out.push_str(&format!(" * {}\n", l.replace("*/", "* /")));
        }
    }
    out.push_str(" */\n");
    out
}

/// Which of a pole set's gain functions: the general one or its fast path
/// over the envelope.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Variant {
    General,
    Envelope,
}

fn function_name(unit: &Unit, f: &Function, ty: Float, variant: Variant) -> String {
    let fast = match variant {
        Variant::General => "",
        Variant::Envelope => "_envelope",
    };
    match ty {
        Float::F64 => format!("{}_{}{fast}", unit.c_prefix(), f.pole_set),
        Float::F32 => format!("{}_{}{fast}_f32", unit.c_prefix(), f.pole_set),
    }
}

fn macro_prefix(unit: &Unit, f: &Function) -> String {
    format!("{}_{}", upper(unit.c_prefix()), upper(&f.pole_set))
}

fn signature(unit: &Unit, f: &Function, ast: &FunctionAst, variant: Variant) -> String {
    let ty = ast.ty;
    let t = ctype(unit, ty);
    let mut args: Vec<String> = ast
        .parameters()
        .iter()
        .map(|a| format!("{t} {a}"))
        .collect();
    let m = macro_prefix(unit, f);
    args.push(format!("{t} gain[{m}_ROWS * {m}_COLS]"));
    format!(
        "{}int {}({})",
        storage(unit),
        function_name(unit, f, ty, variant),
        args.join(", ")
    )
}

/// The header text.
pub fn header(unit: &Unit) -> String {
    let guard = format!("POLESYNTH_GENERATED_{}_H", upper(unit.c_prefix()));
    let mut out = comment_block(&provenance(unit));
    out.push_str(&format!("#ifndef {guard}\n#define {guard}\n\n"));
    out.push_str(&types_block(unit));
    out.push_str("#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n");
    out.push_str(&code_macros(unit));
    out.push('\n');
    for f in &unit.functions {
        let m = macro_prefix(unit, f);
        let p = &f.program;
        if unit.general {
            out.push_str(&comment_block(&function_doc(unit, f)));
        }
        out.push_str(&format!(
            "#define {m}_ROWS {}\n#define {m}_COLS {}\n",
            p.rows, p.cols
        ));
        if unit.general && !unit.options.header_only {
            for &ty in &unit.precisions {
                out.push_str(&format!(
                    "{};\n",
                    signature(unit, f, f.ast.get(ty), Variant::General)
                ));
            }
        }
        out.push('\n');
        if let Some(fast) = &f.envelope {
            out.push_str(&comment_block(&envelope_doc(unit, f)));
            if !unit.options.header_only {
                for &ty in &unit.precisions {
                    out.push_str(&format!(
                        "{};\n",
                        signature(unit, f, fast.ast.get(ty), Variant::Envelope)
                    ));
                }
            }
            out.push('\n');
        }
    }
    if let (Some(s), Some(lowered)) = (&unit.step, &unit.step_ast) {
        out.push_str(&step_header(unit, s, lowered));
    }
    if let (Some(s), Some(lowered)) = (&unit.law, &unit.law_ast) {
        out.push_str(&law_header(unit, s, lowered));
    }
    if unit.options.header_only {
        out.push_str(&definitions(unit));
    }
    out.push_str("#ifdef __cplusplus\n}\n#endif\n\n");
    out.push_str(&format!("#endif /* {guard} */\n"));
    out
}

/// The unit's return codes as macros: `<PREFIX>_OK` and one macro per
/// entry of the unit's table, its condition in a comment (the caller's
/// action per code is in the file's head comment).
fn code_macros(unit: &Unit) -> String {
    let u = upper(unit.c_prefix());
    let mut out = String::from(
        "/* Return codes: one per condition for the whole unit, the same number in every\n * function that tests it (the caller's action for each: see the top of this file). */\n",
    );
    out.push_str(&format!("#define {u}_OK 0\n"));
    for e in &unit.codes.entries {
        let value = if e.value == OUTSIDE_ENVELOPE {
            // -32768 written so that its type is int also with a 16-bit int.
            format!("({} - 1)", OUTSIDE_ENVELOPE + 1)
        } else {
            format!("({})", e.value)
        };
        out.push_str(&format!(
            "#define {u}_{} {value} /* {} */\n",
            e.name,
            e.meaning.replace("*/", "* /")
        ));
    }
    out
}

/// A value as C text.
fn value(names: &[String], temps: &[String], v: &Value, ty: Float) -> String {
    match v {
        Value::Input(i) => names[*i].clone(),
        Value::Temp(t) => temps[*t].clone(),
        Value::Const(l) => {
            let lit = format!("{}{}", l.magnitude, suffix(ty));
            if l.negative {
                format!("(-{lit})")
            } else {
                lit
            }
        }
    }
}

/// What a printed function is called and where its inputs and outputs
/// are: the signature, the C text of each input, the return-code macro of
/// its conditions and the C text of each output entry.
struct Shape {
    signature: String,
    names: Vec<String>,
    /// The factor of each condition index (for the unit's code table).
    factors: Vec<String>,
    targets: Vec<String>,
}

/// The C text of each input of `ast`.
fn input_names(ast: &FunctionAst) -> Vec<String> {
    let m = ast.kind.gain_stride();
    ast.inputs
        .iter()
        .map(|i| match i.role {
            InputRole::Parameter => i.name.clone(),
            InputRole::Gain { row, col } => format!("gain[{}]", row * m + col),
            InputRole::State(j) => format!("x[{j}]"),
            InputRole::Measurement(k) => format!("y[{k}]"),
            InputRole::Input(l) => format!("u[{l}]"),
        })
        .collect()
}

fn body(unit: &Unit, ast: &FunctionAst, shape: &Shape) -> String {
    let ty = ast.ty;
    let u = upper(unit.c_prefix());
    let abs = helper(unit, "abs", ty);
    let max = match ty {
        Float::F64 => F64_MAX,
        Float::F32 => F32_MAX,
    };
    let v = |x: &Value| value(&shape.names, &ast.temps, x, ty);
    let mut out = String::new();
    out.push_str(&format!("{}\n{{\n", shape.signature));
    if c89(unit) {
        // C89 wants every declaration before the first statement.
        for chunk in ast.temps.chunks(12) {
            out.push_str(&format!("    {} {};\n", ctype(unit, ty), chunk.join(", ")));
        }
        for chunk in ast.flags.chunks(12) {
            out.push_str(&format!("    int {};\n", chunk.join(", ")));
        }
    }
    let code = |c: &Code| {
        let e = unit
            .codes
            .lookup(c, &shape.factors)
            .expect("checked: the unit's table has every written code");
        format!("{u}_{}", e.name)
    };
    // C99 declares each temporary where it is computed; a declaration
    // after the box test's branch opens a block, so that every block
    // starts with its declarations (`-Wdeclaration-after-statement`, C90
    // 6.6.2) and the temporaries stay `const`.
    let mut branched = false;
    let mut nested = false;
    let mut ind = "    ";
    for s in &ast.body {
        if !c89(unit) && branched && !nested && matches!(s, Stmt::Let { .. } | Stmt::Flag { .. }) {
            out.push_str("    {\n");
            nested = true;
            ind = "        ";
        }
        match s {
            Stmt::Let { temp, expr, note } => {
                let rhs = match expr {
                    Expr::Neg(a) => format!("-{}", v(a)),
                    Expr::Abs(a) => format!("{abs}({})", v(a)),
                    Expr::Add(a, b) => format!("{} + {}", v(a), v(b)),
                    Expr::Sub(a, b) => format!("{} - {}", v(a), v(b)),
                    Expr::Mul(a, b) => format!("{} * {}", v(a), v(b)),
                    Expr::Div(a, b) => format!("{} / {}", v(a), v(b)),
                    Expr::Select {
                        lhs,
                        op,
                        rhs,
                        then,
                        otherwise,
                    } => format!(
                        "({} {} {}) ? {} : {}",
                        v(lhs),
                        op.symbol(),
                        v(rhs),
                        v(then),
                        v(otherwise)
                    ),
                };
                let t = &ast.temps[*temp];
                let note = trailing_comment(&note_with_exact(note, &expr.operands()));
                if c89(unit) {
                    // Declared at the top of the function.
                    out.push_str(&format!("{ind}{t} = {rhs};{note}\n"));
                } else {
                    out.push_str(&format!(
                        "{ind}const {} {t} = {rhs};{note}\n",
                        ctype(unit, ty)
                    ));
                }
            }
            Stmt::Flag { flag, checks, note } => {
                // `&` on the comparisons' results, not `&&`: no
                // short-circuit, the same work on every path.
                let holds: Vec<String> = checks
                    .iter()
                    .map(|c| match c {
                        Check::Finite(x) => {
                            let x = v(x);
                            format!("({x} >= -{max}) & ({x} <= {max})")
                        }
                        Check::Compare { lhs, op, rhs } => {
                            let rhs = match rhs {
                                Term::Value(r) => v(r),
                                Term::Product(a, b) => format!("({} * {})", v(a), v(b)),
                            };
                            format!("({} {} {rhs})", v(lhs), op.symbol())
                        }
                    })
                    .collect();
                let reads: Vec<&Value> = checks.iter().flat_map(|c| c.reads()).collect();
                let mut note = note_with_exact(note, &reads);
                if checks.iter().any(|c| matches!(c, Check::Finite(_))) {
                    // The exact value of the largest finite number compared with.
                    let max = match ty {
                        Float::F64 => "2^1024 - 2^971",
                        Float::F32 => "2^128 - 2^104",
                    };
                    note = Some(match note {
                        None => max.to_string(),
                        Some(n) => format!("{max}; {n}"),
                    });
                }
                let note = trailing_comment(&note);
                let f = &ast.flags[*flag];
                // `_Bool` in the C99 source; `int` where the definitions may
                // meet C89 or a C++ includer (C89, header-only mode).
                let decl = if c89(unit) {
                    String::new()
                } else if unit.options.header_only {
                    "const int ".to_string()
                } else {
                    "const _Bool ".to_string()
                };
                out.push_str(&format!("{ind}{decl}{f} = {};{note}\n", holds.join(" & ")));
            }
            Stmt::Branch { tests } => {
                branched = true;
                let all: Vec<&str> = tests.iter().map(|(f, _)| ast.flags[*f].as_str()).collect();
                out.push_str(&format!("{ind}if (!({})) {{\n", all.join(" & ")));
                let (last, first) = tests.split_last().expect("checked: a branch has tests");
                for (f, c) in first {
                    out.push_str(&format!(
                        "{ind}    if (!{}) {{\n{ind}        return {};\n{ind}    }}\n",
                        ast.flags[*f],
                        code(c)
                    ));
                }
                out.push_str(&format!("{ind}    return {};\n{ind}}}\n", code(&last.1)));
            }
            Stmt::Write { output, value } => {
                out.push_str(&format!(
                    "{ind}{} = {};\n",
                    shape.targets[*output],
                    v(value)
                ));
            }
            Stmt::ReturnOk => out.push_str(&format!("{ind}return {u}_OK;\n")),
        }
    }
    if nested {
        out.push_str("    }\n");
    }
    out.push_str("}\n");
    out
}

fn gain_shape(unit: &Unit, f: &Function, ast: &FunctionAst, variant: Variant) -> Shape {
    Shape {
        signature: signature(unit, f, ast, variant),
        names: input_names(ast),
        factors: f.program.guards.iter().map(|g| g.text.clone()).collect(),
        targets: (0..ast.kind.outputs())
            .map(|k| format!("gain[{k}]"))
            .collect(),
    }
}

/// The update's C name: `<prefix>_step`, under a pole set's name
/// `<prefix>_<set>_step`, its fast path `<prefix>_step_envelope` (`fast`);
/// `_f32` appended in single precision.
fn step_name(unit: &Unit, pole_set: Option<&str>, fast: bool, ty: Float) -> String {
    let base = match pole_set {
        None => format!("{}_step", unit.c_prefix()),
        Some(s) => format!("{}_{s}_step", unit.c_prefix()),
    };
    let base = if fast {
        format!("{base}_envelope")
    } else {
        base
    };
    match ty {
        Float::F64 => base,
        Float::F32 => format!("{base}_f32"),
    }
}

fn step_signature(unit: &Unit, ast: &FunctionAst, pole_set: Option<&str>, fast: bool) -> String {
    let ty = ast.ty;
    let t = ctype(unit, ty);
    let u = upper(unit.c_prefix());
    let mut args: Vec<String> = ast
        .parameters()
        .iter()
        .map(|a| format!("{t} {a}"))
        .collect();
    args.push(format!("const {t} x[{u}_STATES]"));
    args.push(format!("const {t} y[{u}_MEASUREMENTS]"));
    if step_inputs(unit) > 0 {
        args.push(format!("const {t} u[{u}_INPUTS]"));
    }
    args.push(format!("const {t} gain[{u}_STATES * {u}_MEASUREMENTS]"));
    args.push(format!("{t} x_next[{u}_STATES]"));
    format!(
        "{}int {}({})",
        storage(unit),
        step_name(unit, pole_set, fast, ty),
        args.join(", ")
    )
}

/// The number of known inputs the observer update takes (0 without `B`).
fn step_inputs(unit: &Unit) -> usize {
    unit.step.as_ref().map_or(0, |s| s.p)
}

fn step_shape(unit: &Unit, ast: &FunctionAst, fast: bool) -> Shape {
    Shape {
        signature: step_signature(unit, ast, None, fast),
        names: input_names(ast),
        factors: unit
            .step
            .iter()
            .flat_map(|s| s.program.guards.iter().map(|g| g.text.clone()))
            .collect(),
        targets: (0..ast.kind.outputs())
            .map(|i| format!("x_next[{i}]"))
            .collect(),
    }
}

/// `<prefix>_control_law[_f32](x, gain, u)`: u = K x̂.
fn law_signature(unit: &Unit, ast: &FunctionAst) -> String {
    let ty = ast.ty;
    let t = ctype(unit, ty);
    let u = upper(unit.c_prefix());
    let name = match ty {
        Float::F64 => format!("{}_control_law", unit.c_prefix()),
        Float::F32 => format!("{}_control_law_f32", unit.c_prefix()),
    };
    format!(
        "{}int {name}(const {t} x[{u}_CONTROL_STATES], const {t} gain[{u}_CONTROL_INPUTS * \
         {u}_CONTROL_STATES], {t} u[{u}_CONTROL_INPUTS])",
        storage(unit)
    )
}

fn law_shape(unit: &Unit, ast: &FunctionAst) -> Shape {
    Shape {
        signature: law_signature(unit, ast),
        names: input_names(ast),
        factors: Vec::new(),
        targets: (0..ast.kind.outputs()).map(|i| format!("u[{i}]")).collect(),
    }
}

/// Header lines of the control law.
fn law_header(unit: &Unit, s: &crate::ir::LawProgram, lowered: &Lowered) -> String {
    let u = upper(unit.c_prefix());
    let mut out = comment_block(&super::law_doc(unit, s));
    out.push_str(&format!(
        "#define {u}_CONTROL_STATES {}\n#define {u}_CONTROL_INPUTS {}\n",
        s.n, s.p
    ));
    if !unit.options.header_only {
        for &ty in &unit.precisions {
            out.push_str(&format!("{};\n", law_signature(unit, lowered.get(ty))));
        }
    }
    out.push('\n');
    out
}

/// Header lines of the observer update.
fn step_header(unit: &Unit, s: &StepProgram, lowered: &Lowered) -> String {
    let u = upper(unit.c_prefix());
    let mut out = comment_block(&step_doc(unit, s));
    out.push_str(&format!(
        "#define {u}_STATES {}\n#define {u}_MEASUREMENTS {}\n",
        s.n, s.m
    ));
    if s.p > 0 {
        out.push_str(&format!("#define {u}_INPUTS {}\n", s.p));
    }
    if unit.options.header_only {
        out.push('\n');
        if let Some(fast) = &unit.step_envelope {
            out.push_str(&comment_block(&step_envelope_doc(unit, s, fast)));
            out.push('\n');
        }
        return out;
    }
    for &ty in &unit.precisions {
        out.push_str(&format!(
            "{};\n",
            step_signature(unit, lowered.get(ty), None, false)
        ));
    }
    out.push_str(
        "/* The same update under each pole set's name (its gain has the same shape). */\n",
    );
    for f in unit.observer_functions() {
        for &ty in &unit.precisions {
            out.push_str(&format!(
                "{};\n",
                step_signature(unit, lowered.get(ty), Some(&f.pole_set), false)
            ));
        }
    }
    out.push('\n');
    if let Some(fast) = &unit.step_envelope {
        out.push_str(&comment_block(&step_envelope_doc(unit, s, fast)));
        for &ty in &unit.precisions {
            out.push_str(&format!(
                "{};\n",
                step_signature(unit, fast.ast.get(ty), None, true)
            ));
        }
        out.push('\n');
    }
    out
}

fn step_source(unit: &Unit, lowered: &Lowered) -> String {
    let mut out = String::new();
    for &ty in &unit.precisions {
        let ast = lowered.get(ty);
        out.push_str(&body(unit, ast, &step_shape(unit, ast, false)));
        out.push('\n');
    }
    let mut call_args = lowered.f64.parameters();
    call_args.extend(["x", "y"]);
    if step_inputs(unit) > 0 {
        call_args.push("u");
    }
    call_args.extend(["gain", "x_next"]);
    for f in unit.observer_functions() {
        for &ty in &unit.precisions {
            out.push_str(&format!(
                "{}\n{{\n    return {}({});\n}}\n\n",
                step_signature(unit, lowered.get(ty), Some(&f.pole_set), false),
                step_name(unit, None, false, ty),
                call_args.join(", ")
            ));
        }
    }
    if let Some(fast) = &unit.step_envelope {
        for &ty in &unit.precisions {
            let ast = fast.ast.get(ty);
            out.push_str(&body(unit, ast, &step_shape(unit, ast, true)));
            out.push('\n');
        }
    }
    out
}

/// The `#include` or `typedef`s that define non-default type names.
fn types_block(unit: &Unit) -> String {
    let o = &unit.options;
    let custom: Vec<(&str, &str)> = [
        (o.float64.as_deref(), "double"),
        (o.float32.as_deref(), "float"),
    ]
    .into_iter()
    .filter_map(|(name, base)| name.filter(|n| *n != base).map(|n| (n, base)))
    .collect();
    if custom.is_empty() {
        return String::new();
    }
    if let Some(h) = &o.types_header {
        let names: Vec<&str> = custom.iter().map(|(n, _)| *n).collect();
        return format!("#include \"{h}\" /* defines {} */\n\n", names.join(", "));
    }
    let mut out = String::new();
    for (name, base) in custom {
        let g = format!("POLESYNTH_TYPEDEF_{}", upper(name));
        out.push_str(&format!(
            "#ifndef {g}\n#define {g}\ntypedef {base} {name};\n#endif\n"
        ));
    }
    out.push('\n');
    out
}

/// Helpers and function definitions: the `.c` file's body, or the header's
/// in the header-only mode.
fn definitions(unit: &Unit) -> String {
    let mut out = String::new();
    let uses_abs = unit.asts().any(FunctionAst::uses_abs);
    let st = if unit.options.header_only {
        "static inline"
    } else {
        "static"
    };
    for &ty in &unit.precisions {
        let t = ctype(unit, ty);
        let s = suffix(ty);
        if uses_abs {
            out.push_str(&format!(
                "{st} {t} {}({t} x)\n{{\n    return x < 0.0{s} ? -x : x;\n}}\n\n",
                helper(unit, "abs", ty)
            ));
        }
    }
    for f in &unit.functions {
        for &ty in unit.precisions.iter().filter(|_| unit.general) {
            let ast = f.ast.get(ty);
            out.push_str(&body(
                unit,
                ast,
                &gain_shape(unit, f, ast, Variant::General),
            ));
            out.push('\n');
        }
        if let Some(fast) = &f.envelope {
            for &ty in &unit.precisions {
                let ast = fast.ast.get(ty);
                out.push_str(&body(
                    unit,
                    ast,
                    &gain_shape(unit, f, ast, Variant::Envelope),
                ));
                out.push('\n');
            }
        }
    }
    if let Some(lowered) = &unit.step_ast {
        out.push_str(&step_source(unit, lowered));
    }
    if let Some(lowered) = &unit.law_ast {
        for &ty in &unit.precisions {
            let ast = lowered.get(ty);
            out.push_str(&body(unit, ast, &law_shape(unit, ast)));
            out.push('\n');
        }
    }
    out
}

/// The source text.
pub fn source(unit: &Unit) -> String {
    let mut out = comment_block(&provenance(unit));
    out.push_str(&format!("#include \"{}.h\"\n\n", unit.name));
    if unit.options.header_only {
        out.push_str(
            "/* Header-only mode ([emit] header_only = true): every function is static inline\n * in the header; this file only checks that the header compiles on its own. */\n",
        );
        return out;
    }
    out.push_str(
        "/* Bit-identical results with the Rust functions need IEEE binary64/binary32 \
         arithmetic\n * without contraction into fused multiply-adds: compile with \
         -ffp-contract=off\n * (the default of GCC in ISO C mode) and FLT_EVAL_METHOD == 0. */\n\n",
    );
    out.push_str(&definitions(unit));
    out.trim_end().to_string() + "\n"
}

/// The macro of parameter `param`'s `[values]` entry in precision `ty`:
/// `<PREFIX>_VALUE_<param>` (f64) and `<PREFIX>_VALUE_<param>_F32`; the
/// parameter keeps its spelling, so two parameters never share a macro.
pub fn value_macro(unit: &Unit, param: &str, ty: Float) -> String {
    let up = upper(unit.c_prefix());
    match ty {
        Float::F64 => format!("{up}_VALUE_{param}"),
        Float::F32 => format!("{up}_VALUE_{param}_F32"),
    }
}

/// The values header `<name>_values.h`: the spec's `[values]`, one macro
/// per parameter and written precision, each the value rounded to nearest
/// as a literal of that precision (the same literals as the function
/// bodies), with the exact value beside it; `None` when the unit writes
/// none (`[emit] values_header`, or no `[values]`). A caller that takes
/// its parameters from here cannot go stale against the spec: the file is
/// regenerated with the gains.
pub fn values_header(unit: &Unit) -> Option<String> {
    if unit.values.is_empty() {
        return None;
    }
    let guard = format!("POLESYNTH_GENERATED_{}_VALUES_H", upper(unit.c_prefix()));
    let mut head: Vec<String> = provenance(unit).into_iter().take(2).collect();
    head.push(format!(
        "The spec's [values], its nominal parameter values: one macro per parameter and \
         written precision ({}), each the value rounded to nearest in that precision, with \
         the exact value in its comment. The functions of {}.h take the parameters as \
         arguments; pass these where the mission uses the spec's values, so that they are \
         regenerated with the gains instead of copied by hand.",
        unit.precisions
            .iter()
            .map(|t| t.name())
            .collect::<Vec<_>>()
            .join(", "),
        unit.name
    ));
    let mut out = comment_block(&head);
    out.push_str(&format!("#ifndef {guard}\n#define {guard}\n\n"));
    for (param, q) in &unit.values {
        // The decimal the spec can write (`0.5`, not `2^-1`), else `p/q`.
        let abs = q.clone().abs();
        let decimal = crate::linalg::scalar::exact_decimal(&abs);
        let magnitude = if decimal.len() <= 24 && !decimal.contains('/') {
            decimal
        } else {
            super::ast::exact_text(&abs)
        };
        let exact = if *q < 0 {
            format!("-{magnitude}")
        } else {
            magnitude
        };
        for &ty in &unit.precisions {
            let name = value_macro(unit, param, ty);
            match super::ast::Literal::new(q, ty) {
                Ok(l) => {
                    let lit = value(&[], &[], &Value::Const(l), ty);
                    let lit = if lit.starts_with('(') {
                        lit
                    } else {
                        format!("({lit})")
                    };
                    out.push_str(&format!(
                        "#define {name} {lit} /* {param} = {exact} in [values], rounded to nearest */\n"
                    ));
                }
                Err(_) => out.push_str(&format!(
                    "/* {name}: not written, {param} = {exact} overflows {} */\n",
                    ty.name()
                )),
            }
        }
    }
    out.push_str(&format!("\n#endif /* {guard} */\n"));
    Some(out)
}
