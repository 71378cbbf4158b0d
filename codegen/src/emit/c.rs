//! The C99 printer: `<name>.h` and `<name>.c` per spec.
//!
//! No allocation, recursion or globals; `static` helpers only, and only
//! those used; no `==`/`!=` on floating values (guards compare with `>`,
//! which also rejects NaN); no header beyond the unit's own, since the
//! finiteness test compares against the largest finite value instead of
//! calling `isfinite`, and `|x|` is a compare-and-negate helper.

use super::{function_doc, literal, provenance, step_doc, Float, Function, Unit};
use crate::ir::{NodeId, Op, Program, StepArgument, StepProgram};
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

fn function_name(unit: &Unit, f: &Function, ty: Float) -> String {
    match ty {
        Float::F64 => format!("{}_{}", unit.c_prefix(), f.pole_set),
        Float::F32 => format!("{}_{}_f32", unit.c_prefix(), f.pole_set),
    }
}

fn macro_prefix(unit: &Unit, f: &Function) -> String {
    format!("{}_{}", upper(unit.c_prefix()), upper(&f.pole_set))
}

fn signature(unit: &Unit, f: &Function, ty: Float) -> String {
    let t = ctype(unit, ty);
    let mut args: Vec<String> = f
        .program
        .arguments
        .iter()
        .map(|a| format!("{t} {a}"))
        .collect();
    let m = macro_prefix(unit, f);
    args.push(format!("{t} gain[{m}_ROWS * {m}_COLS]"));
    format!(
        "{}int {}({})",
        storage(unit),
        function_name(unit, f, ty),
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
    let u = upper(unit.c_prefix());
    out.push_str("/* Return codes shared by every function of this unit. */\n");
    out.push_str(&format!("#define {u}_OK 0\n"));
    out.push_str(&format!(
        "#define {u}_NONFINITE (-1) /* an input is NaN or infinite, or the gain overflowed */\n\n"
    ));
    for f in &unit.functions {
        let m = macro_prefix(unit, f);
        let p = &f.program;
        out.push_str(&comment_block(&function_doc(unit, f)));
        out.push_str(&format!(
            "#define {m}_ROWS {}\n#define {m}_COLS {}\n",
            p.rows, p.cols
        ));
        for g in &p.guards {
            out.push_str(&format!(
                "#define {m}_CONDITION_{} ({}) /* {} */\n",
                g.index,
                -2 - g.index as i64,
                g.text
            ));
        }
        if !unit.options.header_only {
            for ty in [Float::F64, Float::F32] {
                out.push_str(&format!("{};\n", signature(unit, f, ty)));
            }
        }
        out.push('\n');
    }
    if let Some(s) = &unit.step {
        out.push_str(&step_header(unit, s));
    }
    if unit.options.header_only {
        // The definitions are the header's; `source` renders the same
        // definitions first, so a failure surfaces there.
        out.push_str(&definitions(unit).unwrap_or_default());
    }
    out.push_str("#ifdef __cplusplus\n}\n#endif\n\n");
    out.push_str(&format!("#endif /* {guard} */\n"));
    out
}

/// How the printed code refers to each program argument.
fn operand(p: &Program, names: &[String], id: NodeId, ty: Float) -> Result<String, String> {
    Ok(match &p.nodes[id] {
        Op::Arg(i) => names[*i].clone(),
        Op::Const(q) => {
            let lit = literal(q, ty).ok_or_else(|| format!("constant {q} overflows"))?;
            let lit = format!("{lit}{}", suffix(ty));
            if lit.starts_with('-') {
                format!("({lit})")
            } else {
                lit
            }
        }
        _ => p.temps[id].clone().unwrap_or_default(),
    })
}

fn statement(
    unit: &Unit,
    p: &Program,
    names: &[String],
    id: NodeId,
    ty: Float,
) -> Result<Option<String>, String> {
    let o = |x: NodeId| operand(p, names, x, ty);
    let rhs = match &p.nodes[id] {
        Op::Arg(_) | Op::Const(_) => return Ok(None),
        Op::Neg(a) => format!("-{}", o(*a)?),
        Op::Abs(a) => format!("{}({})", helper(unit, "abs", ty), o(*a)?),
        Op::Add(a, b) => format!("{} + {}", o(*a)?, o(*b)?),
        Op::Sub(a, b) => format!("{} - {}", o(*a)?, o(*b)?),
        Op::Mul(a, b) => format!("{} * {}", o(*a)?, o(*b)?),
        Op::Div(a, b) => format!("{} / {}", o(*a)?, o(*b)?),
    };
    let t = p.temps[id].clone().unwrap_or_default();
    Ok(Some(if c89(unit) {
        // Declared at the top of the function (see `body`).
        format!("    {t} = {rhs};\n")
    } else {
        format!("    const {} {t} = {rhs};\n", ctype(unit, ty))
    }))
}

/// What a printed function is: its signature, the names of the program's
/// arguments, the values whose finiteness is checked first, the return-code
/// macro of its conditions and where each output goes.
struct Shape {
    signature: String,
    names: Vec<String>,
    inputs: Vec<String>,
    condition_macro: String,
    targets: Vec<String>,
}

fn body(unit: &Unit, p: &Program, shape: &Shape, ty: Float) -> Result<String, String> {
    let u = upper(unit.c_prefix());
    let names = &shape.names;
    let fin = helper(unit, "finite", ty);
    let mut out = String::new();
    out.push_str(&format!("{}\n{{\n", shape.signature));
    if c89(unit) {
        // C89 wants every declaration before the first statement.
        let temps: Vec<&str> = p.temps.iter().flatten().map(String::as_str).collect();
        for chunk in temps.chunks(12) {
            out.push_str(&format!("    {} {};\n", ctype(unit, ty), chunk.join(", ")));
        }
    }
    // The finiteness check reads every argument, so every parameter is used
    // even where the formula does not need it.
    if !shape.inputs.is_empty() {
        let checks: Vec<String> = shape
            .inputs
            .iter()
            .map(|a| format!("!{fin}({a})"))
            .collect();
        out.push_str(&format!(
            "    if ({}) {{\n        return {u}_NONFINITE;\n    }}\n",
            checks.join(" || ")
        ));
    }
    for id in 0..p.guard_prefix {
        if let Some(s) = statement(unit, p, names, id, ty)? {
            out.push_str(&s);
        }
    }
    let zero = format!("0.0{}", suffix(ty));
    let tol = literal(&unit.tolerance(ty), ty).unwrap_or_default();
    for g in &p.guards {
        let lhs = operand(p, names, g.magnitude, ty)?;
        let rhs = match g.scale {
            None => zero.clone(),
            Some(s) => format!("{tol}{} * {}", suffix(ty), operand(p, names, s, ty)?),
        };
        out.push_str(&format!(
            "    if (!({lhs} > {rhs})) {{ /* {} */\n        return {}_{};\n    }}\n",
            g.text, shape.condition_macro, g.index
        ));
    }
    for id in p.guard_prefix..p.nodes.len() {
        if let Some(s) = statement(unit, p, names, id, ty)? {
            out.push_str(&s);
        }
    }
    let computed: Vec<String> = p
        .outputs
        .iter()
        .filter(|&&o| p.nodes[o].is_operation())
        .map(|&o| format!("!{fin}({})", operand(p, names, o, ty).unwrap_or_default()))
        .collect();
    if !computed.is_empty() {
        out.push_str(&format!(
            "    if ({}) {{\n        return {u}_NONFINITE;\n    }}\n",
            computed.join(" || ")
        ));
    }
    for (target, &o) in shape.targets.iter().zip(&p.outputs) {
        out.push_str(&format!("    {target} = {};\n", operand(p, names, o, ty)?));
    }
    out.push_str(&format!("    return {u}_OK;\n}}\n"));
    Ok(out)
}

fn gain_shape(unit: &Unit, f: &Function, ty: Float) -> Shape {
    let p = &f.program;
    Shape {
        signature: signature(unit, f, ty),
        names: p.arguments.clone(),
        inputs: p.arguments.clone(),
        condition_macro: format!("{}_CONDITION", macro_prefix(unit, f)),
        targets: (0..p.outputs.len()).map(|k| format!("gain[{k}]")).collect(),
    }
}

fn step_name(unit: &Unit, pole_set: Option<&str>, ty: Float) -> String {
    let base = match pole_set {
        None => format!("{}_step", unit.c_prefix()),
        Some(s) => format!("{}_{s}_step", unit.c_prefix()),
    };
    match ty {
        Float::F64 => base,
        Float::F32 => format!("{base}_f32"),
    }
}

fn step_signature(unit: &Unit, s: &StepProgram, pole_set: Option<&str>, ty: Float) -> String {
    let t = ctype(unit, ty);
    let u = upper(unit.c_prefix());
    let mut args: Vec<String> = s.program.arguments[..s.parameters]
        .iter()
        .map(|a| format!("{t} {a}"))
        .collect();
    args.push(format!("const {t} x[{u}_STATES]"));
    args.push(format!("const {t} y[{u}_MEASUREMENTS]"));
    args.push(format!("const {t} gain[{u}_STATES * {u}_MEASUREMENTS]"));
    args.push(format!("{t} x_next[{u}_STATES]"));
    format!(
        "{}int {}({})",
        storage(unit),
        step_name(unit, pole_set, ty),
        args.join(", ")
    )
}

fn step_shape(unit: &Unit, s: &StepProgram, ty: Float) -> Shape {
    let p = &s.program;
    let names: Vec<String> = (0..p.arguments.len())
        .map(|i| match s.argument(i) {
            StepArgument::Parameter(k) => p.arguments[k].clone(),
            StepArgument::Gain(r, c) => format!("gain[{}]", r * s.m + c),
            StepArgument::State(j) => format!("x[{j}]"),
            StepArgument::Measurement(k) => format!("y[{k}]"),
        })
        .collect();
    Shape {
        signature: step_signature(unit, s, None, ty),
        inputs: names.clone(),
        names,
        condition_macro: format!("{}_STEP_CONDITION", upper(unit.c_prefix())),
        targets: (0..s.n).map(|i| format!("x_next[{i}]")).collect(),
    }
}

/// Header lines of the observer update.
fn step_header(unit: &Unit, s: &StepProgram) -> String {
    let u = upper(unit.c_prefix());
    let mut out = comment_block(&step_doc(unit, s));
    out.push_str(&format!(
        "#define {u}_STATES {}\n#define {u}_MEASUREMENTS {}\n",
        s.n, s.m
    ));
    for g in &s.program.guards {
        out.push_str(&format!(
            "#define {u}_STEP_CONDITION_{} ({}) /* {} */\n",
            g.index,
            -2 - g.index as i64,
            g.text
        ));
    }
    if unit.options.header_only {
        out.push('\n');
        return out;
    }
    for ty in [Float::F64, Float::F32] {
        out.push_str(&format!("{};\n", step_signature(unit, s, None, ty)));
    }
    out.push_str(
        "/* The same update under each pole set's name (its gain has the same shape). */\n",
    );
    for f in &unit.functions {
        for ty in [Float::F64, Float::F32] {
            out.push_str(&format!(
                "{};\n",
                step_signature(unit, s, Some(&f.pole_set), ty)
            ));
        }
    }
    out.push('\n');
    out
}

fn step_source(unit: &Unit, s: &StepProgram) -> Result<String, String> {
    let mut out = String::new();
    for ty in [Float::F64, Float::F32] {
        out.push_str(&body(unit, &s.program, &step_shape(unit, s, ty), ty)?);
        out.push('\n');
    }
    let params: Vec<&str> = s.program.arguments[..s.parameters]
        .iter()
        .map(String::as_str)
        .collect();
    let mut call_args = params.clone();
    call_args.extend(["x", "y", "gain", "x_next"]);
    for f in &unit.functions {
        for ty in [Float::F64, Float::F32] {
            out.push_str(&format!(
                "{}\n{{\n    return {}({});\n}}\n\n",
                step_signature(unit, s, Some(&f.pole_set), ty),
                step_name(unit, None, ty),
                call_args.join(", ")
            ));
        }
    }
    Ok(out)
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
fn definitions(unit: &Unit) -> Result<String, String> {
    let mut out = String::new();
    let uses_abs = unit
        .programs()
        .any(|p| p.nodes.iter().any(|op| matches!(op, Op::Abs(_))));
    let uses_finite = unit
        .programs()
        .any(|p| !p.arguments.is_empty() || p.outputs.iter().any(|&o| p.nodes[o].is_operation()));
    let st = if unit.options.header_only {
        "static inline"
    } else {
        "static"
    };
    for ty in [Float::F64, Float::F32] {
        let t = ctype(unit, ty);
        let s = suffix(ty);
        if uses_abs {
            out.push_str(&format!(
                "{st} {t} {}({t} x)\n{{\n    return x < 0.0{s} ? -x : x;\n}}\n\n",
                helper(unit, "abs", ty)
            ));
        }
        if uses_finite {
            let max = match ty {
                Float::F64 => F64_MAX,
                Float::F32 => F32_MAX,
            };
            out.push_str(&format!(
                "/* False for NaN and for +/-infinity, without <math.h>. */\n{st} int {}({t} x)\n{{\n    return x >= -{max} && x <= {max};\n}}\n\n",
                helper(unit, "finite", ty)
            ));
        }
    }
    for f in &unit.functions {
        for ty in [Float::F64, Float::F32] {
            out.push_str(&body(unit, &f.program, &gain_shape(unit, f, ty), ty)?);
            out.push('\n');
        }
    }
    if let Some(s) = &unit.step {
        out.push_str(&step_source(unit, s)?);
    }
    Ok(out)
}

/// The source text.
pub fn source(unit: &Unit) -> Result<String, String> {
    let mut out = comment_block(&provenance(unit));
    out.push_str(&format!("#include \"{}.h\"\n\n", unit.name));
    let defs = definitions(unit)?;
    if unit.options.header_only {
        out.push_str(
            "/* Header-only mode ([emit] header_only = true): every function is static inline\n * in the header; this file only checks that the header compiles on its own. */\n",
        );
        return Ok(out);
    }
    out.push_str(
        "/* Bit-identical results with the Rust functions need IEEE binary64/binary32 \
         arithmetic\n * without contraction into fused multiply-adds: compile with \
         -ffp-contract=off\n * (the default of GCC in ISO C mode) and FLT_EVAL_METHOD == 0. */\n\n",
    );
    out.push_str(&defs);
    Ok(out.trim_end().to_string() + "\n")
}
