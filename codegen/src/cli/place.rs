//! `polesynth place SPEC [--json] [--set NAME=VALUE …] [--poles NAME]`.

use super::{parse_assignments, CliError, PlaceArgs};
use crate::linalg::scalar::to_f64_nearest;
use crate::place::{self, NumericPoles, Placement};
use crate::spec::{Spec, Synthesis};
use crate::system::{self, EvalFailure, ExactSystem};
use rug::Rational;
use serde_json::{json, Map, Value};
use std::fmt::Write as _;

fn located(spec: &Spec, key: &str, table_key: &str, message: &str) -> CliError {
    let line = spec.line_of(key).or_else(|| spec.line_of(table_key));
    let at = line.map(|l| format!(":{l}")).unwrap_or_default();
    CliError::input(format!(
        "{}{at}: key `{key}`: {message}",
        spec.path.display()
    ))
}

fn eval_failure(spec: &Spec, e: EvalFailure) -> CliError {
    located(spec, &e.key, &e.table_key, &e.message)
}

/// Parameter values and pole-symbol values for a numeric command.
pub fn numeric_values(spec: &Spec, set: &[String]) -> Result<Vec<(String, Rational)>, CliError> {
    let assignments = parse_assignments(set)?;
    let pole_symbols: Vec<String> = spec
        .pole_sets
        .iter()
        .flat_map(crate::derive::pole_symbols)
        .collect();
    let mut param_overrides = Vec::new();
    let mut pole_values = Vec::new();
    for (name, value) in assignments {
        if spec.parameters.contains(&name) {
            param_overrides.push((name, value));
        } else if pole_symbols.contains(&name) {
            // The bounded parser of `[values]`: a tower like
            // `((9^1000)^1000)^1000` is refused, not evaluated.
            let v = crate::spec::parse_constant(&value)
                .map_err(|e| CliError::input(format!("--set {name}={value}: {e}")))?;
            pole_values.retain(|(n, _): &(String, Rational)| *n != name);
            pole_values.push((name, v));
        } else {
            return Err(CliError::input(format!(
                "--set {name}=…: `{name}` is neither a parameter nor a pole symbol of {}",
                spec.path.display()
            )));
        }
    }
    let params = spec.numeric_values(&param_overrides)?;
    let mut values: Vec<(String, Rational)> = spec.parameters.iter().cloned().zip(params).collect();
    values.extend(pole_values);
    Ok(values)
}

/// One placed pole set, or why it was skipped.
pub enum Outcome {
    Placed(Box<Placement>),
    Skipped(String),
}

/// Places every (selected) pole set of a spec.
pub fn place_all(
    spec: &Spec,
    values: &[(String, Rational)],
    only: Option<&str>,
) -> Result<Vec<(String, Outcome)>, CliError> {
    if let Some(name) = only {
        if !spec.pole_sets.iter().any(|p| p.name == name) {
            return Err(CliError::input(format!(
                "--poles {name}: {} has no pole set `{name}` (it has: {})",
                spec.path.display(),
                spec.pole_sets
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    }
    let sys = ExactSystem::for_f64(spec, values).map_err(|e| eval_failure(spec, e))?;
    // The exact level check does not depend on the poles: fail once, early.
    system::check_levels(&sys).map_err(|e| {
        CliError::job(format!(
            "{}: {}",
            super::rank_location(spec),
            e.with_states(&spec.state_names())
        ))
    })?;
    let mut out = Vec::new();
    for (i, set) in spec.pole_sets.iter().enumerate() {
        if only.is_some_and(|n| n != set.name) {
            continue;
        }
        let poles = place::numeric_poles(set, values, i).map_err(|e| eval_failure(spec, e))?;
        let poles_for_kappa = match &poles {
            NumericPoles::Poles(p) => Some(p.clone()),
            _ => None,
        };
        let outcome = match poles {
            NumericPoles::Unavailable(why) => Outcome::Skipped(why),
            NumericPoles::Polynomial(_) if sys.m() != 1 => {
                return Err(located(
                    spec,
                    &format!("poles[{i}].coefficients"),
                    &format!("poles[{i}]"),
                    &format!(
                        "pole set `{}`: the characteristic-polynomial form needs a single output \
                         (input), where the gain is unique; this system has m = {}",
                        set.name,
                        sys.m()
                    ),
                ))
            }
            NumericPoles::Polynomial(c) => match place::place_polynomial(&sys, &c) {
                Ok(placed) => Outcome::Placed(Box::new(placed)),
                Err(e) => {
                    return Err(CliError::job(format!(
                        "{}: pole set `{}`: {e}",
                        spec.path.display(),
                        set.name
                    )))
                }
            },
            NumericPoles::Poles(p) if set.robust => match place::place_robust(&sys, &p) {
                Ok(r) => Outcome::Placed(Box::new(Placement {
                    robust_from: Some(r.decomposition_conditioning),
                    ..r.placement
                })),
                Err(place::RobustPlaceError::Place(place::PlaceError::Recursion(
                    crate::epp::EppError::Poles(e),
                ))) => {
                    return Err(located(
                        spec,
                        &format!("poles[{i}].values"),
                        &format!("poles[{i}]"),
                        &format!("pole set `{}`: {e}", set.name),
                    ))
                }
                Err(place::RobustPlaceError::Robust(e)) => {
                    return Err(located(
                        spec,
                        &format!("poles[{i}].robust"),
                        &format!("poles[{i}]"),
                        &format!("pole set `{}`: {e}", set.name),
                    ))
                }
                Err(e) => {
                    return Err(CliError::job(format!(
                        "{}: pole set `{}`: {e}",
                        spec.path.display(),
                        set.name
                    )))
                }
            },
            NumericPoles::Poles(p) => match place::place(&sys, &p) {
                Ok(placed) => Outcome::Placed(Box::new(placed)),
                Err(place::PlaceError::Recursion(crate::epp::EppError::Poles(e))) => {
                    return Err(located(
                        spec,
                        &format!("poles[{i}].values"),
                        &format!("poles[{i}]"),
                        &format!("pole set `{}`: {e}", set.name),
                    ))
                }
                Err(e) => {
                    return Err(CliError::job(format!(
                        "{}: pole set `{}`: {e}",
                        spec.path.display(),
                        set.name
                    )))
                }
            },
        };
        let outcome = match outcome {
            Outcome::Placed(p) => Outcome::Placed(Box::new(Placement {
                unstable: place::instability(set, values, i, spec.synthesis),
                conditioning: match (&poles_for_kappa, sys.m()) {
                    (Some(blocks), m) if m > 1 => {
                        Some(place::robust::conditioning(&sys, &p.gain, blocks))
                    }
                    _ => None,
                },
                ..*p
            })),
            o => o,
        };
        out.push((set.name.clone(), outcome));
    }
    Ok(out)
}

pub fn run(args: &PlaceArgs, out: &mut String) -> Result<(), CliError> {
    let spec = Spec::load(&args.spec)?;
    let values = numeric_values(&spec, &args.set)?;
    let results = place_all(&spec, &values, args.poles.as_deref())?;
    if args.json {
        write_json(&spec, &values, &results, out);
    } else {
        write_text(&spec, &values, &results, out);
    }
    Ok(())
}

fn complex_pairs(zs: &[nalgebra::Complex<f64>]) -> Value {
    Value::Array(zs.iter().map(|z| json!([z.re, z.im])).collect())
}

fn rational_json(q: &Rational) -> Value {
    json!(q.to_string())
}

fn write_json(
    spec: &Spec,
    values: &[(String, Rational)],
    results: &[(String, Outcome)],
    out: &mut String,
) {
    let mut gains = Map::new();
    let mut skipped = Map::new();
    for (name, outcome) in results {
        match outcome {
            Outcome::Skipped(why) => {
                skipped.insert(name.clone(), json!(why));
            }
            Outcome::Placed(p) => {
                let matrix: Vec<Vec<f64>> = (0..p.gain.nrows())
                    .map(|i| (0..p.gain.ncols()).map(|j| p.gain[(i, j)]).collect())
                    .collect();
                let mut entry = json!({
                        "matrix": matrix,
                        "spectrum": complex_pairs(&p.spectrum),
                        "requested": complex_pairs(&p.requested),
                        "max_pole_distance": p.max_pole_distance,
                        "unstable": p.unstable,
                        "charpoly": {
                            "requested": p.requested_charpoly.iter().map(rational_json).collect::<Vec<_>>(),
                            "achieved": p.achieved_charpoly.iter().map(to_f64_nearest).collect::<Vec<_>>(),
                            "abs_error": p.charpoly_abs_error,
                            "rel_error": p.charpoly_rel_error,
                        },
                });
                // Added keys only where they apply, so the JSON of a
                // single-output pole set is unchanged.
                if let Value::Object(map) = &mut entry {
                    if let Some(c) = p.conditioning {
                        map.insert(
                            "conditioning".into(),
                            json!({ "kappa": c.kappa, "gain_norm": c.gain_norm }),
                        );
                    }
                    if let Some(c) = p.robust_from {
                        map.insert(
                            "robust".into(),
                            json!({
                                "decomposition_kappa": c.kappa,
                                "decomposition_gain_norm": c.gain_norm,
                            }),
                        );
                    }
                }
                gains.insert(name.clone(), entry);
            }
        }
    }
    let vals: Map<String, Value> = values
        .iter()
        .map(|(n, v)| (n.clone(), json!(v.to_string())))
        .collect();
    let mut doc = Map::new();
    doc.insert("name".into(), json!(spec.name));
    doc.insert(
        "synthesis".into(),
        json!(match spec.synthesis {
            Synthesis::Observer => "observer",
            Synthesis::Controller => "controller",
        }),
    );
    doc.insert("convention".into(), json!(spec.convention()));
    doc.insert("values".into(), Value::Object(vals));
    doc.insert("gains".into(), Value::Object(gains));
    if !skipped.is_empty() {
        doc.insert("skipped".into(), Value::Object(skipped));
    }
    // serde_json's Map keeps insertion order only with `preserve_order`;
    // without it keys are sorted — deterministic either way.
    let _ = writeln!(out, "{}", Value::Object(doc));
}

fn fmt_complex(z: &nalgebra::Complex<f64>) -> String {
    if z.im == 0.0 {
        format!("{:+.6e}", z.re)
    } else {
        format!("{:+.6e}{:+.6e}i", z.re, z.im)
    }
}

fn write_text(
    spec: &Spec,
    values: &[(String, Rational)],
    results: &[(String, Outcome)],
    out: &mut String,
) {
    let (gain_name, shape_note) = match spec.synthesis {
        Synthesis::Observer if spec.emit.estimator == crate::spec::Estimator::Current => (
            "L",
            "n×m; current estimator x̂⁻ = A x̂ + B u, x̂ = x̂⁻ + L (C x̂⁻ − y)",
        ),
        Synthesis::Observer => ("L", "n×m; observer x̂⁺ = A x̂ + B u + L (C x̂ − y)"),
        Synthesis::Controller => ("K", "m×n; control u = K x"),
    };
    let _ = writeln!(
        out,
        "{} ({}): convention {}, gain {gain_name} ({shape_note})",
        spec.name,
        spec.path.display(),
        spec.convention()
    );
    let vals: Vec<String> = values
        .iter()
        .map(|(n, v)| format!("{n} = {}", crate::linalg::scalar::exact_decimal(v)))
        .collect();
    let _ = writeln!(out, "at {}", vals.join(", "));
    for (name, outcome) in results {
        let _ = writeln!(out);
        match outcome {
            Outcome::Skipped(why) => {
                let _ = writeln!(out, "pole set `{name}`: skipped — {why}");
            }
            Outcome::Placed(p) => {
                let req: Vec<String> = p.requested.iter().map(fmt_complex).collect();
                let _ = writeln!(out, "pole set `{name}`: requested {}", req.join(", "));
                if p.from_polynomial {
                    let _ = writeln!(
                        out,
                        "  (through the characteristic polynomial: the exact coefficient form, rounded to f64 — \
                         with one output every level of the recursion takes one real pole)"
                    );
                }
                let _ = writeln!(out, "  {gain_name} =");
                for i in 0..p.gain.nrows() {
                    let row: Vec<String> = (0..p.gain.ncols())
                        .map(|j| format!("{:>24.16e}", p.gain[(i, j)]))
                        .collect();
                    let _ = writeln!(out, "    [{} ]", row.join(""));
                }
                let ach: Vec<String> = p.spectrum.iter().map(fmt_complex).collect();
                let _ = writeln!(out, "  achieved eigenvalues: {}", ach.join(", "));
                let _ = writeln!(
                    out,
                    "  max distance to requested poles: {:.3e}",
                    p.max_pole_distance
                );
                let _ = writeln!(
                    out,
                    "  characteristic polynomial of {} (exact, with this f64 gain): max coefficient error {:.3e} (relative {:.3e})",
                    spec.convention().trim_start_matches("eig"),
                    p.charpoly_abs_error,
                    p.charpoly_rel_error
                );
                if let Some(c) = &p.conditioning {
                    let _ = writeln!(
                        out,
                        "  conditioning: κ(V) = {}, ‖{gain_name}‖₂ = {:.4e}",
                        kappa_text(c.kappa),
                        c.gain_norm
                    );
                }
                if let Some(c) = &p.robust_from {
                    let _ = writeln!(
                        out,
                        "  robust: eigenvectors chosen for κ(V), gain exact over Q (rounded to f64 once); \
                         the decomposition's gain had κ(V) = {}, ‖{gain_name}‖₂ = {:.4e}",
                        kappa_text(c.kappa),
                        c.gain_norm
                    );
                }
                if let Some(why) = &p.unstable {
                    let _ = writeln!(out, "  WARNING: {why}; `generate` refuses it unless the pole set says allow_unstable = true");
                }
                if has_repeated(&p.requested) {
                    let _ = writeln!(
                        out,
                        "  note: repeated poles — their eigenvalues are ill-conditioned (they move like the k-th root of a perturbation); judge by the coefficients"
                    );
                }
            }
        }
    }
}

/// κ(V) for printing: `∞` where the closed loop is not diagonalizable.
pub fn kappa_text(kappa: Option<f64>) -> String {
    match kappa {
        Some(k) => format!("{k:.4e}"),
        None => "∞ (not diagonalizable: a repeated pole with a Jordan block)".into(),
    }
}

fn has_repeated(zs: &[nalgebra::Complex<f64>]) -> bool {
    zs.iter()
        .enumerate()
        .any(|(i, a)| zs[i + 1..].iter().any(|b| a == b))
}
