//! The envelope as ACSL, for Frama-C: one file per spec beside the
//! generated C, `<name>_envelope.c`, with
//!
//! * for every certified function and format, a wrapper
//!   `<function>_in_envelope` whose ACSL contract `requires` the box (and a
//!   valid `gain` array) and that calls the generated function, and the
//!   same for its fast path over the envelope
//!   (`<name>_<set>_envelope_in_envelope`, `…_envelope_f32_in_envelope`),
//!   and for the observer update's fast path over its box
//!   (`<name>_step_envelope_in_envelope`: every argument in its box);
//! * an EVA driver `main` that draws each argument over the box
//!   (`Frama_C_double_interval`, `Frama_C_float_interval`) and calls every
//!   wrapper, so that `frama-c -eva` checks each contract at its call and
//!   analyses the generated functions for every input of the box: division
//!   by zero, overflow, NaN/invalid operations and out-of-bounds accesses
//!   (`tests/tests/frama_c.rs`, run in CI, fails on any alarm).

use super::Unit;
use crate::spec::{Interval, Spec};
use rug::Rational;
use std::fmt::Write as _;

/// A box end as a C decimal literal, rounded outward to 20 significant
/// digits when not exact (the contract only widens).
fn end(q: &Rational, down: bool) -> String {
    let text = crate::linalg::scalar::exact_decimal(q);
    if !text.contains('/') {
        // An exact decimal, printed exactly (as a double literal).
        return if text.contains('.') {
            text
        } else {
            format!("{text}.0")
        };
    }
    let x = crate::linalg::scalar::to_f64_nearest(q);
    let y = if down { x.next_down() } else { x.next_up() };
    format!("{y:e}")
}

/// The number of the format nearest to `q` inside the box: rounded up for
/// a lower end, down for an upper end, as a C literal that reads back as
/// exactly that number.
fn draw(q: &Rational, lower: bool, single: bool) -> String {
    if single {
        let mut x = crate::linalg::scalar::to_f32_nearest(q);
        let r = Rational::from_f32(x).unwrap_or_default();
        if lower && r < *q {
            x = x.next_up();
        } else if !lower && r > *q {
            x = x.next_down();
        }
        format!("{x:e}f")
    } else {
        let mut x = crate::linalg::scalar::to_f64_nearest(q);
        let r = Rational::from_f64(x).unwrap_or_default();
        if lower && r < *q {
            x = x.next_up();
        } else if !lower && r > *q {
            x = x.next_down();
        }
        format!("{x:e}")
    }
}

/// Largest magnitude of a state estimate, measurement or known input given
/// to the observer update in the EVA run: the spec bounds none of them, and
/// any physical attitude, rate (rad, rad/s) or torque (N m) of these
/// channels is far below.
pub const STEP_RANGE: &str = "1e6";

/// The wrapper (appended to `s`) and the driver's call of the observer
/// update of pole set `f` in one format: parameters in the box, states and
/// measurements (and known inputs) within ±[`STEP_RANGE`], the gain computed by the driver.
/// Empty when the unit has no update.
fn step_call(
    unit: &Unit,
    f: &super::Function,
    bx: &[Interval],
    suffix: &str,
    ty_name: &str,
    interval: &str,
    s: &mut String,
) -> String {
    let Some(step) = &unit.step else {
        return String::new();
    };
    if f.gain != crate::spec::Synthesis::Observer {
        // A state feedback has no update under its name.
        return String::new();
    }
    let prefix = unit.c_prefix();
    let func = format!("{prefix}_{}_step{suffix}", f.pole_set);
    let (n, m, inputs) = (step.n, step.m, step.p);
    let params: Vec<&String> = step.program.arguments[..step.parameters].iter().collect();
    // The driver draws the parameters for the gain function; an update
    // parameter the gain does not take has no draw (not the case in specs/).
    let Some(ranges) = params
        .iter()
        .map(|a| {
            let k = f.program.arguments.iter().position(|b| b == *a)?;
            bx.get(k)
        })
        .collect::<Option<Vec<&Interval>>>()
    else {
        return String::new();
    };
    let mut req: Vec<String> = params
        .iter()
        .zip(ranges)
        .map(|(a, Interval { lo, hi })| {
            format!("requires {} <= {a} <= {};", end(lo, true), end(hi, false))
        })
        .collect();
    let arrays: Vec<(&str, usize)> = [("x", n), ("y", m), ("u", inputs)]
        .into_iter()
        .filter(|(_, k)| *k > 0)
        .collect();
    for &(v, k) in &arrays {
        req.push(format!("requires \\valid_read({v} + (0 .. {}));", k - 1));
        req.push(format!(
            "requires \\forall integer i; 0 <= i < {k} ==> -{STEP_RANGE} <= {v}[i] <= {STEP_RANGE};"
        ));
    }
    req.push(format!(
        "requires \\valid_read(gain + (0 .. {}));",
        n * m - 1
    ));
    req.push(format!("requires \\valid(x_next + (0 .. {}));", n - 1));
    let _ = writeln!(
        s,
        "/*@ {}\n  @ assigns x_next[0 .. {}];\n  @*/",
        req.join("\n  @ "),
        n - 1
    );
    let decl: Vec<String> = params.iter().map(|a| format!("{ty_name} {a}")).collect();
    let names: Vec<&str> = params.iter().map(|a| a.as_str()).collect();
    let decl_arrays: Vec<String> = arrays
        .iter()
        .map(|(v, k)| format!("const {ty_name} {v}[{k}]"))
        .collect();
    let names_arrays: Vec<&str> = arrays.iter().map(|(v, _)| *v).collect();
    let decl_all: Vec<String> = decl
        .into_iter()
        .chain(decl_arrays)
        .chain([
            format!("const {ty_name} gain[{}]", n * m),
            format!("{ty_name} x_next[{n}]"),
        ])
        .collect();
    let call: Vec<&str> = names
        .iter()
        .chain(&names_arrays)
        .copied()
        .chain(["gain", "x_next"])
        .collect();
    let _ = writeln!(
        s,
        "static int {func}_in_envelope({})\n{{\n    return {func}({});\n}}\n",
        decl_all.join(", "),
        call.join(", ")
    );
    let lit = |neg: bool| {
        let sign = if neg { "-" } else { "" };
        if suffix.is_empty() {
            format!("{sign}{STEP_RANGE}")
        } else {
            format!("{sign}{STEP_RANGE}f")
        }
    };
    let draw = |v: &str, k: usize| -> String {
        (0..k)
            .map(|i| {
                format!(
                    "        {v}[{i}] = {interval}({}, {});\n",
                    lit(true),
                    lit(false)
                )
            })
            .collect()
    };
    let mut body = String::new();
    for &(v, k) in &arrays {
        let _ = writeln!(body, "        {ty_name} {v}[{k}];");
        body.push_str(&draw(v, k));
    }
    format!(
        "{body}        {ty_name} x_next[{n}];\n        status |= {func}_in_envelope({});\n",
        call.join(", ")
    )
}

/// The wrapper (appended to `s`) and the driver's block of the observer
/// update's fast path in one format: every argument — parameter, gain
/// entry, state, measurement, known input — required in and drawn over the
/// update's box (`<name>_step_envelope_in_envelope`). Empty when the unit
/// has no such fast path.
fn step_envelope_call(
    unit: &Unit,
    suffix: &str,
    ty_name: &str,
    interval: &str,
    s: &mut String,
) -> String {
    let (Some(step), Some(fast)) = (&unit.step, &unit.step_envelope) else {
        return String::new();
    };
    let func = format!("{}_step_envelope{suffix}", unit.c_prefix());
    let single = !suffix.is_empty();
    let (n, m) = (step.n, step.m);
    let k = step.parameters;
    // Every argument of the program as the C names it, with its box.
    let mut arrays: Vec<(&str, usize)> = vec![("gain", n * m), ("x", n), ("y", m)];
    if step.p > 0 {
        arrays.push(("u", step.p));
    }
    let c_name = |i: usize| -> String {
        match step.argument(i) {
            crate::ir::StepArgument::Parameter(_) => step.program.arguments[i].clone(),
            crate::ir::StepArgument::Gain(r, c) => format!("gain[{}]", r * m + c),
            crate::ir::StepArgument::State(j) => format!("x[{j}]"),
            crate::ir::StepArgument::Measurement(j) => format!("y[{j}]"),
            crate::ir::StepArgument::Input(j) => format!("u[{j}]"),
        }
    };
    let mut req: Vec<String> = arrays
        .iter()
        .map(|(v, len)| format!("requires \\valid_read({v} + (0 .. {}));", len - 1))
        .collect();
    req.extend(fast.bx.iter().enumerate().map(|(i, Interval { lo, hi })| {
        format!(
            "requires {} <= {} <= {};",
            end(lo, true),
            c_name(i),
            end(hi, false)
        )
    }));
    req.push(format!("requires \\valid(x_next + (0 .. {}));", n - 1));
    let _ = writeln!(
        s,
        "/*@ {}\n  @ assigns x_next[0 .. {}];\n  @*/",
        req.join("\n  @ "),
        n - 1
    );
    let params = &step.program.arguments[..k];
    // The C argument order: parameters, x, y, [u,] gain, x_next.
    let order: Vec<(&str, usize)> = ["x", "y", "u", "gain"]
        .iter()
        .filter_map(|v| arrays.iter().find(|(a, _)| a == v).copied())
        .collect();
    let decl: Vec<String> = params
        .iter()
        .map(|a| format!("{ty_name} {a}"))
        .chain(
            order
                .iter()
                .map(|(v, len)| format!("const {ty_name} {v}[{len}]")),
        )
        .chain([format!("{ty_name} x_next[{n}]")])
        .collect();
    let call: Vec<&str> = params
        .iter()
        .map(String::as_str)
        .chain(order.iter().map(|(v, _)| *v))
        .chain(["x_next"])
        .collect();
    let _ = writeln!(
        s,
        "static int {func}_in_envelope({})\n{{\n    return {func}({});\n}}\n",
        decl.join(", "),
        call.join(", ")
    );
    let mut body = String::new();
    for (v, len) in &order {
        let _ = writeln!(body, "        {ty_name} {v}[{len}];");
    }
    let _ = writeln!(body, "        {ty_name} x_next[{n}];");
    for (i, iv) in fast.bx.iter().enumerate() {
        let name = c_name(i);
        let lo = draw(&iv.lo, true, single);
        let hi = draw(&iv.hi, false, single);
        if i < k {
            let _ = writeln!(
                body,
                "        const {ty_name} {name} = {interval}({lo}, {hi});"
            );
        }
    }
    for (i, iv) in fast.bx.iter().enumerate().skip(k) {
        let _ = writeln!(
            body,
            "        {} = {interval}({}, {});",
            c_name(i),
            draw(&iv.lo, true, single),
            draw(&iv.hi, false, single)
        );
    }
    format!(
        "    {{\n{body}        status |= {func}_in_envelope({});\n    }}",
        call.join(", ")
    )
}

/// The ACSL/EVA file of a unit, `None` when no function is certified.
pub fn envelope_file(spec: &Spec, unit: &Unit) -> Option<String> {
    let prefix = unit.c_prefix();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "/* Generated by polesynth from {} -- do not edit. The envelope's box as ACSL \
         contracts, and an EVA driver: frama-c -eva {}.c {}_envelope.c */",
        unit.spec_file, unit.name, unit.name
    );
    let _ = writeln!(s, "#include \"__fc_builtin.h\"");
    let _ = writeln!(s, "#include \"{}.h\"\n", unit.name);
    let mut calls = Vec::new();
    for f in &unit.functions {
        if f.certificate.is_none() {
            continue;
        }
        let Some(bx) = spec.envelope.box_of(&f.program.arguments) else {
            continue;
        };
        let n = f.program.rows * f.program.cols;
        // The general function and, where it exists, its fast path over
        // the envelope (the same contract: the box and a valid gain).
        // Only what the unit writes ([emit] selection).
        let variants: Vec<&str> = [(unit.general, ""), (f.has_fast_path(), "_envelope")]
            .into_iter()
            .filter_map(|(on, v)| on.then_some(v))
            .collect();
        let formats: Vec<(&str, &str)> = unit
            .precisions
            .iter()
            .map(|ty| match ty {
                crate::emit::Float::F64 => ("", "Frama_C_double_interval"),
                crate::emit::Float::F32 => ("_f32", "Frama_C_float_interval"),
            })
            .collect();
        for (variant, (suffix, interval)) in variants
            .iter()
            .flat_map(|v| formats.iter().map(move |f| (*v, *f)))
        {
            let func = format!("{prefix}_{}{variant}{suffix}", f.pole_set);
            let ty_name = if suffix.is_empty() {
                unit.options.float64.clone().unwrap_or("double".into())
            } else {
                unit.options.float32.clone().unwrap_or("float".into())
            };
            let mut req: Vec<String> = f
                .program
                .arguments
                .iter()
                .zip(&bx)
                .map(|(a, Interval { lo, hi })| {
                    format!("requires {} <= {a} <= {};", end(lo, true), end(hi, false))
                })
                .collect();
            req.push(format!("requires \\valid(gain + (0 .. {}));", n - 1));
            let _ = writeln!(
                s,
                "/*@ {}\n  @ assigns gain[0 .. {}];\n  @*/",
                req.join("\n  @ "),
                n - 1
            );
            let params: Vec<String> = f
                .program
                .arguments
                .iter()
                .map(|a| format!("{ty_name} {a}"))
                .collect();
            let _ = writeln!(
                s,
                "static int {func}_in_envelope({}, {ty_name} gain[{n}])\n{{\n    return {func}({}, gain);\n}}\n",
                params.join(", "),
                f.program.arguments.join(", ")
            );
            let draws: Vec<String> = f
                .program
                .arguments
                .iter()
                .zip(&bx)
                .map(|(a, i)| {
                    let single = !suffix.is_empty();
                    format!(
                        "        const {ty_name} {a} = {interval}({}, {});",
                        draw(&i.lo, true, single),
                        draw(&i.hi, false, single)
                    )
                })
                .collect();
            // The gain starts at 0 so that it is initialised whatever the
            // call returns; the update then runs with it (and with 0).
            let update = if variant == variants[0] {
                step_call(unit, f, &bx, suffix, &ty_name, interval, &mut s)
            } else {
                String::new()
            };
            calls.push(format!(
                "    {{\n{}\n        {ty_name} gain[{n}] = {{0}};\n        status |= {func}_in_envelope({}, gain);\n{update}    }}",
                draws.join("\n"),
                f.program.arguments.join(", ")
            ));
        }
    }
    for ty in &unit.precisions {
        let (suffix, interval, ty_name) = match ty {
            crate::emit::Float::F64 => (
                "",
                "Frama_C_double_interval",
                unit.options.float64.clone().unwrap_or("double".into()),
            ),
            crate::emit::Float::F32 => (
                "_f32",
                "Frama_C_float_interval",
                unit.options.float32.clone().unwrap_or("float".into()),
            ),
        };
        let block = step_envelope_call(unit, suffix, &ty_name, interval, &mut s);
        if !block.is_empty() {
            calls.push(block);
        }
    }
    if calls.is_empty() {
        return None;
    }
    let _ = writeln!(
        s,
        "/* Every input of the box, every function: EVA must report no alarm. */\nint main(void)\n{{\n    int status = 0;\n{}\n    return status;\n}}",
        calls.join("\n")
    );
    Some(s)
}
