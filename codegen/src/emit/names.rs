//! The names check of a unit: every identifier the generated C and Rust
//! declare (functions, macros, helpers, arguments, locals), after
//! prefixing, against every other in the same scope, against the names a
//! function body refers to (a parameter must not shadow a function it
//! calls or a macro it expands), and against C's limit of significant
//! characters. A clash is bad input at the spec key that causes it (exit
//! 2), naming both generated names; `generate` and `gains!` never write
//! code that does not compile.
//!
//! The spec loader already refuses names that are keywords of C (C99 to
//! C23) or Rust, reserved by the C standard, `gain`, `t<digits>` and the
//! library and prelude names ([`crate::spec::ident`]); this check adds
//! what only the assembled unit shows: the update's array arguments (`x`,
//! `y`, `u`, `x_next`), the function names a pole set produces (`step`,
//! `<set>_step`, sets equal after upper-casing in macros), and the helpers.

use super::{EmitError, Unit};
use crate::spec::{PoleSpec, Spec};

/// One declared or referenced name and the spec key responsible for it.
struct Name {
    text: String,
    /// What it is, for the message (`the C function`, `a parameter of …`).
    what: String,
    key: String,
}

/// The spec key of an argument name (a parameter or a run-time pole
/// symbol or argument).
fn argument_key(spec: &Spec, name: &str) -> String {
    if spec.exponential_arguments().iter().any(|(e, _)| e == name) {
        return "system.discretization".to_string();
    }
    if let Some(j) = spec.parameters.iter().position(|p| p == name) {
        return format!("parameters[{j}]");
    }
    let tables = [
        ("poles", &spec.pole_sets),
        ("control_poles", &spec.control_poles),
    ];
    for (table, sets) in tables {
        for (i, set) in sets.iter().enumerate() {
            let (list, field) = match &set.poles {
                PoleSpec::Symbols(s) => (s, "symbols"),
                PoleSpec::Coefficients { arguments, .. } => (arguments, "arguments"),
                PoleSpec::Values(_) => continue,
            };
            if let Some(j) = list.iter().position(|s| s == name) {
                return format!("{table}[{i}].{field}[{j}]");
            }
        }
    }
    "parameters".to_string()
}

/// The key of the pole set a function is named after: `poles[i].name`, or
/// `control_poles[i].name` for a state feedback (`control_<set>`).
fn set_key(spec: &Spec, f: &super::Function) -> String {
    if f.gain != spec.synthesis {
        let set = f.pole_set.strip_prefix(crate::spec::CONTROL_PREFIX);
        return spec
            .control_poles
            .iter()
            .position(|s| Some(s.name.as_str()) == set)
            .map_or("control_poles".to_string(), |i| {
                format!("control_poles[{i}].name")
            });
    }
    spec.pole_sets
        .iter()
        .position(|s| s.name == f.pole_set)
        .map_or("poles".to_string(), |i| format!("poles[{i}].name"))
}

/// The first clash in `names` (two equal texts), reported at the key of
/// the later one.
fn first_clash(names: &[Name]) -> Option<EmitError> {
    for (k, b) in names.iter().enumerate() {
        if let Some(a) = names[..k].iter().find(|a| a.text == b.text) {
            return Some(EmitError::Spec {
                key: b.key.clone(),
                message: format!(
                    "the generated name `{}` ({}) clashes with `{}` ({}); rename it",
                    b.text, b.what, a.text, a.what
                ),
            });
        }
    }
    None
}

/// Checks the names of `unit` (built from `spec`).
pub fn check(spec: &Spec, unit: &Unit) -> Result<(), EmitError> {
    let p = unit.c_prefix().to_string();
    let up = p.to_ascii_uppercase();
    let mut c_file: Vec<Name> = Vec::new();
    let mut rust_file: Vec<Name> = Vec::new();
    let mut macros: Vec<Name> = Vec::new();
    let name = |text: String, what: String, key: String| Name { text, what, key };
    let prefix_key = if unit.options.prefix.is_some() {
        "emit.prefix"
    } else {
        "name"
    };
    macros.push(name(
        format!("{up}_OK"),
        "the success code".into(),
        prefix_key.into(),
    ));
    for e in &unit.codes.entries {
        macros.push(name(
            format!("{up}_{}", e.name),
            "a return code".into(),
            prefix_key.into(),
        ));
    }
    let suffixes: Vec<&str> = unit
        .precisions
        .iter()
        .map(|ty| match ty {
            super::Float::F64 => "",
            super::Float::F32 => "_f32",
        })
        .collect();
    for f in &unit.functions {
        let key = set_key(spec, f);
        let set_up = f.pole_set.to_ascii_uppercase();
        for m in ["ROWS", "COLS"] {
            macros.push(name(
                format!("{up}_{set_up}_{m}"),
                format!("the gain size of pole set `{}`", f.pole_set),
                key.clone(),
            ));
        }
        let mut variants = Vec::new();
        if unit.general {
            variants.push(String::new());
        }
        if f.envelope.is_some() {
            variants.push("_envelope".to_string());
        }
        if unit.step.is_some() && f.gain == crate::spec::Synthesis::Observer {
            variants.push("_step".to_string());
        }
        for v in &variants {
            for s in &suffixes {
                let what = format!("a function of pole set `{}`", f.pole_set);
                c_file.push(name(
                    format!("{p}_{}{v}{s}", f.pole_set),
                    what.clone(),
                    key.clone(),
                ));
                rust_file.push(name(format!("{}{v}{s}", f.pole_set), what, key.clone()));
            }
        }
    }
    if let Some(s) = &unit.step {
        for m in ["STATES", "MEASUREMENTS"] {
            macros.push(name(
                format!("{up}_{m}"),
                "the update's size".into(),
                prefix_key.into(),
            ));
        }
        if s.p > 0 {
            macros.push(name(
                format!("{up}_INPUTS"),
                "the update's size".into(),
                prefix_key.into(),
            ));
        }
        for sfx in &suffixes {
            c_file.push(name(
                format!("{p}_step{sfx}"),
                "the observer update".into(),
                prefix_key.into(),
            ));
            rust_file.push(name(
                format!("step{sfx}"),
                "the observer update".into(),
                "synthesis".into(),
            ));
            if unit.step_envelope.is_some() {
                c_file.push(name(
                    format!("{p}_step_envelope{sfx}"),
                    "the observer update's fast path".into(),
                    prefix_key.into(),
                ));
                rust_file.push(name(
                    format!("step_envelope{sfx}"),
                    "the observer update's fast path".into(),
                    "synthesis".into(),
                ));
            }
        }
    }
    for (param, _) in &unit.values {
        for &ty in &unit.precisions {
            macros.push(name(
                super::c::value_macro(unit, param, ty),
                format!("the values header's macro of `{param}`"),
                format!("values.{param}"),
            ));
        }
    }
    if unit.law.is_some() {
        // The law is named after the spec; a pole set named `control_law`
        // of a controller spec clashes with it, reported at that set.
        for m in ["CONTROL_STATES", "CONTROL_INPUTS"] {
            macros.push(name(
                format!("{up}_{m}"),
                "the control law's size".into(),
                prefix_key.into(),
            ));
        }
        for sfx in &suffixes {
            c_file.push(name(
                format!("{p}_control_law{sfx}"),
                "the control law".into(),
                prefix_key.into(),
            ));
            rust_file.push(name(
                format!("control_law{sfx}"),
                "the control law".into(),
                "name".into(),
            ));
        }
    }
    for h in ["abs_f64", "abs_f32"] {
        rust_file.push(name(h.into(), "the |x| helper".into(), "name".into()));
    }
    // Declarations first, so that a clash is reported at the later name.
    rust_file.sort_by_key(|n| n.key != "name" && n.key != "synthesis");
    c_file.sort_by_key(|n| n.key != prefix_key);
    macros.sort_by_key(|n| n.key != prefix_key);
    for list in [&c_file, &rust_file, &macros] {
        if let Some(e) = first_clash(list) {
            return Err(e);
        }
    }
    // C99 guarantees 31 significant characters of external names and 63
    // of internal ones (5.2.4.1); the loader limits spec names to 63.
    for n in c_file.iter().chain(&macros) {
        if n.text.len() > crate::spec::ident::MAX_IDENT_LEN {
            return Err(EmitError::Spec {
                key: n.key.clone(),
                message: format!(
                    "the generated name `{}` ({}) is {} characters long (at most {})",
                    n.text,
                    n.what,
                    n.text.len(),
                    crate::spec::ident::MAX_IDENT_LEN
                ),
            });
        }
    }
    // Function scope: the by-value arguments beside the array arguments,
    // the temporaries, the functions a body calls and every macro (a
    // parameter named like a macro would be replaced by the preprocessor).
    for (what, ast, arrays, calls_c, calls_rust) in function_scopes(unit, &p) {
        let mut scope: Vec<Name> = arrays
            .iter()
            .map(|a| {
                name(
                    a.to_string(),
                    format!("an array argument of {what}"),
                    String::new(),
                )
            })
            .chain(
                calls_c
                    .iter()
                    .chain(&calls_rust)
                    .map(|c| name(c.clone(), format!("a function {what} calls"), String::new())),
            )
            .collect();
        scope.extend(
            macros
                .iter()
                .map(|m| name(m.text.clone(), m.what.clone(), String::new())),
        );
        for t in ast.temps.iter().chain(&ast.flags) {
            scope.push(name(t.clone(), format!("a local of {what}"), String::new()));
        }
        for a in ast.parameters() {
            scope.push(name(
                a.to_string(),
                format!("an argument of {what}"),
                argument_key(spec, a),
            ));
        }
        // Only a clash that involves an argument can come from the spec
        // (the generated names above are distinct by construction).
        for (k, b) in scope.iter().enumerate() {
            if b.key.is_empty() {
                continue;
            }
            if let Some(a) = scope[..k].iter().find(|a| a.text == b.text) {
                return Err(EmitError::Spec {
                    key: b.key.clone(),
                    message: format!(
                        "the argument `{}` of {what} clashes with `{}` ({}); rename it",
                        b.text, a.text, a.what
                    ),
                });
            }
        }
    }
    Ok(())
}

type Scope<'a> = (
    String,
    &'a super::ast::FunctionAst,
    Vec<&'static str>,
    Vec<String>,
    Vec<String>,
);

/// Every written function's AST with its array arguments and the names
/// its body (or its wrappers') refers to.
fn function_scopes<'a>(unit: &'a Unit, p: &str) -> Vec<Scope<'a>> {
    let mut out = Vec::new();
    let helpers = |ty: super::Float| -> Vec<String> {
        let (c, r) = match ty {
            super::Float::F64 => ("polesynth_abs", "abs_f64"),
            super::Float::F32 => ("polesynth_absf", "abs_f32"),
        };
        let mut v = vec![
            r.to_string(),
            "GainError".to_string(),
            "Ok".into(),
            "Err".into(),
        ];
        if unit.options.header_only {
            v.push(format!("polesynth_{p}_{}", &c["polesynth_".len()..]));
        } else {
            v.push(c.to_string());
        }
        v
    };
    for f in &unit.functions {
        let mut lowered = Vec::new();
        if unit.general {
            lowered.push(("gain function", &f.ast));
        }
        if let Some(e) = &f.envelope {
            lowered.push(("fast path", &e.ast));
        }
        for (kind, l) in lowered {
            for &ty in &unit.precisions {
                out.push((
                    format!("the generated {kind} of pole set `{}`", f.pole_set),
                    l.get(ty),
                    vec!["gain"],
                    helpers(ty),
                    Vec::new(),
                ));
            }
        }
    }
    if let (Some(s), Some(l)) = (&unit.step, &unit.step_ast) {
        let mut arrays = vec!["x", "y", "gain", "x_next"];
        if s.p > 0 {
            arrays.push("u");
        }
        for &ty in &unit.precisions {
            let sfx = match ty {
                super::Float::F64 => "",
                super::Float::F32 => "_f32",
            };
            // The wrappers `<set>_step` call the update by name.
            out.push((
                "the generated observer update".to_string(),
                l.get(ty),
                arrays.clone(),
                helpers(ty),
                vec![format!("{p}_step{sfx}"), format!("step{sfx}")],
            ));
            if let Some(e) = &unit.step_envelope {
                out.push((
                    "the generated observer update's fast path".to_string(),
                    e.ast.get(ty),
                    arrays.clone(),
                    helpers(ty),
                    Vec::new(),
                ));
            }
        }
    }
    if let Some(l) = &unit.law_ast {
        for &ty in &unit.precisions {
            out.push((
                "the generated control law".to_string(),
                l.get(ty),
                vec!["x", "gain", "u"],
                helpers(ty),
                Vec::new(),
            ));
        }
    }
    out
}
