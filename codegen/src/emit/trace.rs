//! Traceability text shared by the printers: the model as the spec gives
//! it (state, input and output names in order, A, B, C and the
//! discretization), each pole set as written, and every gain entry's
//! formula exactly as `polesynth derive` prints it, so that a reviewer can
//! check the generated file against the maths without another tool.

use super::{Function, Unit};
use crate::algebra::expr::Expr;
use crate::spec::{default_state_names, DiscretizationMethod, Model, PoleSpec, PoleValue, Spec};

fn matrix(m: &[Vec<Expr>]) -> String {
    let rows: Vec<String> = m
        .iter()
        .map(|r| {
            format!(
                "[{}]",
                r.iter()
                    .map(|e| e.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    format!("[{}]", rows.join(", "))
}

/// The model lines of a unit's head comment.
pub fn model_lines(spec: &Spec) -> Vec<String> {
    let n = spec.a.len();
    let states = spec
        .states
        .clone()
        .unwrap_or_else(|| default_state_names(n));
    let mut out = vec![format!(
        "Model ({} states, in this order): x = ({}); parameters ({}).",
        n,
        states.join(", "),
        spec.parameters.join(", ")
    )];
    if let Some(d) = &spec.discretization {
        let h = &d.step;
        let (a_d, b_d) = match d.method {
            DiscretizationMethod::Euler => (format!("I + ({h}) A_c"), format!("({h}) B_c")),
            DiscretizationMethod::Zoh => (
                format!("e^(A_c ({h}))"),
                format!("(integral of e^(A_c t) dt over [0, {h}]) B_c"),
            ),
            DiscretizationMethod::Tustin => (
                format!("(I - A_c ({h})/2)^-1 (I + A_c ({h})/2)"),
                format!("(I - A_c ({h})/2)^-1 B_c ({h})"),
            ),
        };
        out.push(format!(
            "Continuous-time model as written: A_c = {}{}; discretized by {:?} with step {h}: \
             A = {a_d}{}.",
            matrix(&d.a_continuous),
            d.b_continuous
                .as_ref()
                .map(|b| format!(", B_c = {}", matrix(b)))
                .unwrap_or_default(),
            d.method,
            if d.b_continuous.is_some() {
                format!(", B = {b_d}")
            } else {
                String::new()
            }
        ));
        for (name, definition) in spec.exponential_arguments() {
            out.push(format!(
                "Argument {name} = {definition}: the exponential of an eigenvalue of A_c times \
                 the step, in which the hold is exact (the caller computes it; no libm here)."
            ));
        }
    }
    out.push(format!("Discrete-time A = {}.", matrix(&spec.a)));
    match &spec.model {
        Model::Observer { c, inputs } => {
            if let Some(i) = inputs {
                out.push(format!(
                    "Known inputs u = ({}); B = {}.",
                    i.names.join(", "),
                    matrix(&i.b)
                ));
            }
            let ys: Vec<String> = (1..=c.len()).map(|k| format!("y{k}")).collect();
            out.push(format!(
                "Measurements y = ({}) = C x, C = {}.",
                ys.join(", "),
                matrix(c)
            ));
        }
        Model::Controller { b } => {
            let us: Vec<String> = (1..=b.first().map_or(0, Vec::len))
                .map(|k| format!("u{k}"))
                .collect();
            out.push(format!(
                "Inputs u = ({}) = K x, B = {}.",
                us.join(", "),
                matrix(b)
            ));
        }
    }
    out
}

/// Pole set `name` of `spec` as written.
pub fn poles_text(spec: &Spec, name: &str) -> String {
    let Some(set) = spec.pole_sets.iter().find(|s| s.name == name) else {
        return String::new();
    };
    match &set.poles {
        // As the file writes them (`"0.3"`, not its canonical `3/10`), so a
        // reviewer finds the text of the spec.
        PoleSpec::Values(_) if set.written.is_some() => {
            format!("values = {}", set.written.as_deref().unwrap_or_default())
        }
        // `assign` gives its own layout: the values list it stands for.
        PoleSpec::Values(v) => format!(
            "values = [{}]",
            v.iter()
                .map(|p| match p {
                    PoleValue::Real(e) => e.to_string(),
                    PoleValue::Complex { re, im } => format!("{re} +- {im} i"),
                })
                .collect::<Vec<_>>()
                .join(", ")
        ),
        PoleSpec::Symbols(s) => format!("symbols = [{}] (run-time arguments)", s.join(", ")),
        PoleSpec::Coefficients {
            coefficients,
            arguments,
        } => format!(
            "coefficients (c0 .. c_n-1 of z^n + c_n-1 z^n-1 + ... + c0) = [{}]{}",
            coefficients
                .iter()
                .map(|e| e.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            if arguments.is_empty() {
                String::new()
            } else {
                format!(", run-time arguments [{}]", arguments.join(", "))
            }
        ),
    }
}

/// A gain function's pole set and formulas, as `derive` prints them.
pub fn function_lines(unit: &Unit, f: &Function) -> Vec<String> {
    let g = unit.synthesis.gain_name();
    let cols = f.program.cols.max(1);
    let mut out = vec![
        format!("Poles: {}.", f.poles),
        format!("{g}, entry by entry (exactly as `polesynth derive` prints them):"),
    ];
    for (k, e) in f.formulas.iter().enumerate() {
        out.push(format!("  {g}[{}][{}] = {e}", k / cols, k % cols));
    }
    out
}
