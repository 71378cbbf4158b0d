//! `polesynth tune SPEC [--json] [--write] [--set NAME=VALUE …] [--closed-form c|rust]`.

use super::{CliError, TuneArgs};
use crate::spec::Spec;
use crate::tune::{self, closed_form, SetOutcome, TuneError, TuneReport};
use nalgebra::Complex;
use serde_json::{json, Map, Value};
use std::fmt::Write as _;

impl From<TuneError> for CliError {
    fn from(e: TuneError) -> Self {
        match e {
            TuneError::Input(m) => CliError::input(m),
            TuneError::Job(m) => CliError::job(m),
        }
    }
}

/// Which closed form to print.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ClosedFormLanguage {
    C,
    Rust,
}

pub fn run(args: &TuneArgs, out: &mut String) -> Result<(), CliError> {
    let spec = Spec::load(&args.spec)?;
    if let Some(lang) = args.closed_form {
        if spec.noise.is_none() {
            // Same message as the analysis gives.
            let values = super::place::numeric_values(&spec, &args.set)?;
            tune::NoiseProblem::from_spec(&spec, &values)?;
        }
        let di = closed_form::recognize(&spec).ok_or_else(|| {
            CliError::input(format!(
                "{}: --closed-form: the closed form is for one output and one process input \
                 of the double integrator (A = [[1, T], [0, 1]], C = [1, 0], `process_input` \
                 2×1); this spec is not of that form",
                spec.path.display()
            ))
        })?;
        let lang = match lang {
            ClosedFormLanguage::C => closed_form::Language::C,
            ClosedFormLanguage::Rust => closed_form::Language::Rust,
        };
        out.push_str(&closed_form::emit(&spec, &di, lang));
        return Ok(());
    }
    let values = super::place::numeric_values(&spec, &args.set)?;
    if spec.synthesis == crate::spec::Synthesis::Controller {
        if args.write {
            return Err(CliError::input(format!(
                "{}: --write writes observer pole sets (the Kalman filter's); for a \
                 controller, copy the pole set `tune` recommends",
                spec.path.display()
            )));
        }
        let report = tune::lqr::tune(&spec, &values)?;
        if args.json {
            out.push_str(&serde_json::to_string_pretty(&lqr_json(&report)).unwrap_or_default());
            out.push('\n');
        } else {
            lqr_text(&spec, &report, out);
        }
        return Ok(());
    }
    let report = tune::tune(&spec, &values)?;
    if args.write {
        if report.recommended.is_empty() {
            return Err(CliError::job(format!(
                "{}: nothing to write: recommended pole sets exist for one output only",
                spec.path.display()
            )));
        }
        let text = tune::write::rewrite(&spec, &report.recommended)?;
        tune::write::write_atomic(&spec.path, &text)?;
    }
    if args.json {
        out.push_str(&serde_json::to_string_pretty(&to_json(&report)).unwrap_or_default());
        out.push('\n');
    } else {
        text(&spec, &report, args.write, out);
    }
    Ok(())
}

fn pole_pairs(poles: &[Complex<f64>]) -> Value {
    Value::Array(poles.iter().map(|z| json!([z.re, z.im])).collect())
}

fn by_state(states: &[String], v: &[f64]) -> Value {
    let mut m = Map::new();
    for (s, x) in states.iter().zip(v) {
        m.insert(s.clone(), json!(x));
    }
    Value::Object(m)
}

/// The JSON of `tune --json`: `{"kalman": {"gain", "poles", "error_std"},
/// "pole_sets": {set: {"error_std", "ratio"}}, "recommended": {set:
/// {"poles", "error_std", "toml"}}}`. Pole sets without a steady state
/// (unstable, or symbolic without values) are left out.
pub fn to_json(r: &TuneReport) -> Value {
    let mut sets = Map::new();
    for (name, outcome) in &r.pole_sets {
        if let SetOutcome::Measured { std, ratio } = outcome {
            sets.insert(
                name.clone(),
                json!({"error_std": by_state(&r.states, std), "ratio": by_state(&r.states, ratio)}),
            );
        }
    }
    let mut recs = Map::new();
    for rec in &r.recommended {
        recs.insert(
            rec.name.clone(),
            json!({
                "poles": pole_pairs(&rec.poles),
                "error_std": by_state(&r.states, &rec.std),
                "toml": tune::write::toml_text(rec),
            }),
        );
    }
    json!({
        "kalman": {
            "gain": tune::gain_rows(&r.kalman.gain),
            "poles": pole_pairs(&r.kalman.poles),
            "error_std": by_state(&r.states, &r.kalman.std),
        },
        "pole_sets": Value::Object(sets),
        "recommended": Value::Object(recs),
    })
}

fn pole_text(z: &Complex<f64>) -> String {
    if z.im == 0.0 {
        format!("{:.9}", z.re)
    } else {
        format!(
            "{:.9} {} {:.9}i",
            z.re,
            if z.im < 0.0 { "-" } else { "+" },
            z.im.abs()
        )
    }
}

fn stds_text(states: &[String], std: &[f64], ratio: Option<&[f64]>) -> String {
    let parts: Vec<String> = states
        .iter()
        .zip(std)
        .enumerate()
        .map(|(i, (s, x))| match ratio {
            Some(r) => format!("{s} {x:.4e} (×{:.4})", r[i]),
            None => format!("{s} {x:.4e}"),
        })
        .collect();
    parts.join(", ")
}

fn text(spec: &Spec, r: &TuneReport, wrote: bool, out: &mut String) {
    let k = &r.kalman;
    let _ = writeln!(
        out,
        "{}: tune (steady state, at the spec's values)",
        spec.path.display()
    );
    let _ = writeln!(
        out,
        "\nKalman predictor, observer form x̂⁺ = A x̂ + L (C x̂ − y):"
    );
    for (i, row) in tune::gain_rows(&k.gain).iter().enumerate() {
        let cells: Vec<String> = row.iter().map(|x| format!("{x:.12e}")).collect();
        let _ = writeln!(out, "  L[{}] = [{}]", i + 1, cells.join(", "));
    }
    let poles: Vec<String> = k.poles.iter().map(pole_text).collect();
    let _ = writeln!(out, "  poles: {}", poles.join(", "));
    let _ = writeln!(out, "  error std: {}", stds_text(&r.states, &k.std, None));
    let _ = writeln!(
        out,
        "  verified: DARE residual {:.1e} after {} doubling steps; exact Newton refinement: \
         gain agrees to {:.1e}, variance to {:.1e}",
        k.residual, k.steps, k.gain_agreement, k.variance_agreement
    );
    if let Some((l, diff)) = &r.closed_form {
        let _ = writeln!(
            out,
            "  closed form (double integrator, `--closed-form c|rust`): L = [{:.12e}, {:.12e}], \
             relative difference {diff:.1e}",
            l[0], l[1]
        );
    }
    let _ = writeln!(out, "\nPole sets (error std per state, ratio to Kalman):");
    for (name, outcome) in &r.pole_sets {
        match outcome {
            SetOutcome::Measured { std, ratio } => {
                let _ = writeln!(out, "  {name}: {}", stds_text(&r.states, std, Some(ratio)));
            }
            SetOutcome::Unstable => {
                let _ = writeln!(out, "  {name}: not stable, no steady state");
            }
            SetOutcome::Skipped(why) => {
                let _ = writeln!(out, "  {name}: skipped ({why})");
            }
        }
    }
    let _ = writeln!(out, "\nRecommended pole sets:");
    if r.recommended.is_empty() {
        let _ = writeln!(
            out,
            "  none: with several outputs the gain is not determined by the poles, so no pole \
             set reproduces the Kalman filter"
        );
    }
    for rec in &r.recommended {
        let ratio: Vec<f64> = rec.std.iter().zip(&k.std).map(|(s, q)| s / q).collect();
        let _ = writeln!(
            out,
            "  {} ({} decimals, variance penalty {}): {}",
            rec.name,
            rec.decimals,
            tune::percent(rec.penalty),
            stds_text(&r.states, &rec.std, Some(&ratio))
        );
        for line in tune::write::toml_text(rec).lines() {
            let _ = writeln!(out, "    {line}");
        }
    }
    if wrote {
        let _ = writeln!(
            out,
            "\nwrote the recommended sets into {}",
            spec.path.display()
        );
    }
}

/// The JSON of `tune --json` for a controller: `{"lqr": {"gain", "poles",
/// "cost", "cost_measure", "cost_matrix"}, "pole_sets": {set: {"cost",
/// "ratio"}}, "recommended": set or null}`. Unstable and skipped pole sets
/// are left out of `pole_sets`.
pub fn lqr_json(r: &tune::lqr::LqrReport) -> Value {
    let mut sets = Map::new();
    for (name, outcome) in &r.pole_sets {
        if let tune::lqr::LqrOutcome::Measured { cost, ratio } = outcome {
            sets.insert(name.clone(), json!({"cost": cost, "ratio": ratio}));
        }
    }
    json!({
        "lqr": {
            "gain": tune::gain_rows(&r.lqr.gain),
            "poles": pole_pairs(&r.lqr.poles),
            "cost": crate::linalg::scalar::to_f64_nearest(&r.lqr.cost),
            "cost_measure": r.measure,
            "cost_matrix": tune::gain_rows(&r.lqr.x),
        },
        "pole_sets": Value::Object(sets),
        "recommended": r.recommended,
    })
}

fn lqr_text(spec: &Spec, r: &tune::lqr::LqrReport, out: &mut String) {
    let measure = match r.measure {
        "initial" => "x0ᵀ X x0 from the spec's [initial] state",
        _ => "trace X (x0 of identity covariance)",
    };
    let _ = writeln!(
        out,
        "{}: tune (LQR, steady state, at the spec's values)\n",
        spec.path.display()
    );
    let _ = writeln!(out, "LQR state feedback u = K x for J = Σ xᵀ Q x + uᵀ R u:");
    let k = crate::linalg::q::to_f64(&r.lqr.gain);
    for i in 0..k.nrows() {
        let row: Vec<String> = (0..k.ncols())
            .map(|j| format!("{:.12e}", k[(i, j)]))
            .collect();
        let _ = writeln!(out, "  K[{}] = [{}]", i + 1, row.join(", "));
    }
    let poles: Vec<String> = r.lqr.poles.iter().map(pole_text).collect();
    let _ = writeln!(out, "  poles: {}", poles.join(", "));
    let _ = writeln!(
        out,
        "  cost: {:.6e} ({measure})",
        crate::linalg::scalar::to_f64_nearest(&r.lqr.cost)
    );
    let _ = writeln!(
        out,
        "  verified: DARE residual {:.1e} after {} doubling steps; exact Newton refinement: gain \
         agrees to {:.1e}, cost matrix to {:.1e}\n",
        r.lqr.residual, r.lqr.steps, r.lqr.gain_agreement, r.lqr.cost_agreement
    );
    let _ = writeln!(out, "Pole sets (cost, ratio to the LQR's):");
    for (name, outcome) in &r.pole_sets {
        let _ = match outcome {
            tune::lqr::LqrOutcome::Measured { cost, ratio } => {
                writeln!(out, "  {name}: {cost:.6e} (×{ratio:.4})")
            }
            tune::lqr::LqrOutcome::Unstable => {
                writeln!(out, "  {name}: A + B K not stable (infinite cost)")
            }
            tune::lqr::LqrOutcome::Skipped(why) => writeln!(out, "  {name}: skipped ({why})"),
        };
    }
    match &r.recommended {
        Some(name) => {
            let _ = writeln!(
                out,
                "\nRecommended pole set: {name} (least cost of the spec's sets)"
            );
        }
        None => {
            let _ = writeln!(
                out,
                "\nRecommended pole set: none (no set has a finite cost)"
            );
        }
    }
}
