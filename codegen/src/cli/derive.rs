//! `polesynth derive SPEC [--json | --latex | --markdown] [--poles NAME]`.

use super::progress::Progress;
use super::{CliError, DeriveArgs};
use crate::derive::budget::Budget;
use crate::derive::reference::ReferenceGain;
use crate::derive::{form, DerivedGain};
use crate::pipeline;
use crate::simulate::conditioning::MeasurementNoise;
use crate::spec::{Spec, Synthesis};
use serde_json::{json, Map, Value};
use std::fmt::Write as _;

/// Derives every (selected) pole set within `budget` (the pipeline's
/// derivation, with the progress bar).
pub fn derive_all(
    spec: &Spec,
    only: Option<&str>,
    budget: &Budget,
) -> Result<Vec<DerivedGain>, CliError> {
    if let Some(name) = only {
        if !spec.pole_sets.iter().any(|p| p.name == name) {
            return Err(CliError::input(format!(
                "--poles {name}: {} has no pole set `{name}`",
                spec.path.display()
            )));
        }
    }
    let progress = Progress::new(
        spec.pole_sets
            .iter()
            .filter(|p| only.is_none_or(|n| n == p.name))
            .count(),
    );
    Ok(pipeline::derive_all(spec, only, budget, &progress)?)
}

/// The derived `[[control_poles]]` of a spec: its controller view
/// ([`Spec::control_view`]), the gains K and their envelope decisions.
pub struct ControlGains {
    pub view: Spec,
    pub gains: Vec<DerivedGain>,
    pub margins: Vec<Vec<Option<crate::certify::Decision>>>,
    /// N̄ of each gain when the spec declares `[system] reference`.
    pub references: Vec<ReferenceGain>,
}

/// Derives the `[[control_poles]]` of `spec` (or only `only`, a name
/// `control_<set>`), with the progress bar; `None` without control poles.
pub fn derive_control(
    spec: &Spec,
    only: Option<&str>,
    budget: &Budget,
) -> Result<Option<ControlGains>, CliError> {
    let Some(view) = spec.control_view() else {
        return Ok(None);
    };
    let progress = Progress::new(
        view.pole_sets
            .iter()
            .filter(|p| only.is_none_or(|n| n == p.name))
            .count(),
    );
    let gains = pipeline::derive_control(&view, only, budget, &progress)?;
    let margins = pipeline::decide_envelope(&view, &gains).map_err(pipeline::in_spec)?;
    let references = pipeline::derive_references(spec, &gains)?;
    Ok(Some(ControlGains {
        view,
        gains,
        margins,
        references,
    }))
}

pub fn run(args: &DeriveArgs, out: &mut String) -> Result<(), CliError> {
    let budget = args.budget.budget();
    let spec = Spec::load(&args.spec)?;
    let only = args.poles.as_deref();
    // `--poles control_<set>` names a control pole set: only that one.
    let control_only = only.filter(|name| {
        spec.control_view()
            .is_some_and(|v| v.pole_sets.iter().any(|p| p.name == *name))
    });
    let (gains, margins) = if control_only.is_some() {
        (Vec::new(), Vec::new())
    } else {
        let gains = derive_all(&spec, only, &budget)?;
        // A warning, not an error: the formulas hold wherever the condition
        // does, and derive is where one studies them; on stderr, so that the
        // JSON, LaTeX and Markdown outputs stay what they are.
        if let Some(e) = pipeline::condition_vanishing_at_values(&spec, &gains) {
            eprintln!(
                "polesynth: warning: {e}; the formulas below hold wherever the condition does \
                 (generate refuses these values)"
            );
        }
        let margins = pipeline::decide_envelope(&spec, &gains)?;
        (gains, margins)
    };
    let control = if only.is_none() || control_only.is_some() {
        derive_control(&spec, control_only, &budget)?
    } else {
        None
    };
    if args.json {
        write_json(&spec, &gains, &margins, control.as_ref(), out);
    } else if args.latex {
        write_latex(&spec, &gains, out);
        if let Some(c) = &control {
            write_latex(&c.view, &c.gains, out);
        }
    } else if args.markdown {
        write_markdown(&spec, &gains, out);
        if let Some(c) = &control {
            write_markdown(&c.view, &c.gains, out);
        }
    } else {
        write_text(&spec, &gains, &margins, out);
        if let Some(c) = &control {
            let _ = writeln!(
                out,
                "\nstate feedback u = K x̂ ([[control_poles]], through B): convention {}",
                c.view.synthesis.convention()
            );
            write_text_gains(&c.view, &c.gains, &c.margins, out);
            write_text_references(&spec, &c.references, out);
        }
    }
    Ok(())
}

/// The certificate of a derived gain's generated function over the
/// envelope, if the spec bounds all its arguments.
pub(super) fn certificate(spec: &Spec, g: &DerivedGain) -> Option<crate::certify::Certificate> {
    spec.envelope.box_of(&g.arguments)?;
    let program = pipeline::program(spec, g).ok()?;
    pipeline::certificate(spec, &program)
}

fn write_json(
    spec: &Spec,
    gains: &[DerivedGain],
    margins: &[Vec<Option<crate::certify::Decision>>],
    control: Option<&ControlGains>,
    out: &mut String,
) {
    let mut doc = json!({
        "name": spec.name,
        "synthesis": spec.synthesis.as_str(),
        "convention": spec.convention(),
        "gains": Value::Object(gains_json(spec, gains, margins)),
    });
    let exponentials = spec.exponential_arguments();
    if !exponentials.is_empty() {
        doc["exponential_arguments"] = Value::Object(
            exponentials
                .into_iter()
                .map(|(name, definition)| (name, Value::String(definition)))
                .collect(),
        );
    }
    if let Some(c) = control {
        // The state feedback beside the observer gains, which keep their
        // place: `control_gains` has the entries of `gains`, for K.
        doc["control_convention"] = json!(c.view.synthesis.convention());
        doc["control_gains"] = Value::Object(gains_json(&c.view, &c.gains, &c.margins));
        if !c.references.is_empty() {
            doc["control_references"] = references_json(spec, &c.references);
        }
    }
    let _ = writeln!(out, "{doc}");
}

/// The output `[system] reference` names, as docs/spec-reference.md
/// numbers them (1-based).
fn reference_output(spec: &Spec) -> usize {
    spec.reference.map_or(0, |r| r + 1)
}

/// `control_references` of `derive --json`: per control pole set
/// (`control_<set>`), N̄ and its conditions.
fn references_json(spec: &Spec, references: &[ReferenceGain]) -> Value {
    let sets: Map<String, Value> = references
        .iter()
        .map(|r| {
            let entry = json!({
                "output": reference_output(spec),
                "arguments": r.arguments,
                "nbar": form::best(&r.nbar).0,
                "conditions": r.conditions.iter().map(|c| c.factor.to_string()).collect::<Vec<_>>(),
            });
            (r.pole_set.clone(), entry)
        })
        .collect();
    Value::Object(sets)
}

/// N̄ of each control pole set, after K, in the text of `derive`.
fn write_text_references(spec: &Spec, references: &[ReferenceGain], out: &mut String) {
    if references.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "\nreference feed-forward u = K x̂ + N̄ r: unit DC gain from r to output {} (row {} of C)",
        reference_output(spec),
        reference_output(spec)
    );
    for r in references {
        let _ = writeln!(
            out,
            "\npole set `{}` — N̄({})",
            r.pole_set,
            r.arguments.join(", ")
        );
        let _ = writeln!(out, "  N̄ = {}", form::best(&r.nbar).0);
        if r.conditions.is_empty() {
            let _ = writeln!(out, "  holds for all parameter values");
        } else {
            let _ = writeln!(out, "  holds where:");
            for c in &r.conditions {
                let _ = writeln!(out, "    {} ≠ 0", c.factor);
            }
        }
    }
}

/// The `gains` object of `derive --json`: one entry per derived pole set.
fn gains_json(
    spec: &Spec,
    gains: &[DerivedGain],
    margins: &[Vec<Option<crate::certify::Decision>>],
) -> Map<String, Value> {
    let mut map = Map::new();
    for (g, margins) in gains.iter().zip(margins) {
        let matrix: Vec<Vec<String>> = g
            .gain
            .iter()
            .map(|row| row.iter().map(|r| form::best(r).0).collect())
            .collect();
        let conditions: Vec<String> = g.conditions.iter().map(|c| c.factor.to_string()).collect();
        let detail: Vec<Value> = g
            .conditions
            .iter()
            .zip(margins)
            .map(|(c, m)| {
                let mut d = json!({"factor": c.factor.to_string(), "in_formula": c.in_formula});
                if let Some(m) = super::envelope::margin_json(m) {
                    d["envelope_margin"] = m;
                }
                d
            })
            .collect();
        let mut entry = json!({
            "arguments": g.arguments,
            "matrix": matrix,
            "conditions": conditions,
            "condition_detail": detail,
        });
        if let Some(c) = certificate(spec, g) {
            entry["accuracy"] = super::envelope::accuracy_json(&c);
        }
        entry["limits"] = crate::derive::limits::json(spec, g);
        if let Ok(rep) = conditioning_at_values(spec, g) {
            entry["conditioning"] = super::simulate::conditioning_json(
                &spec.state_names(),
                &rep,
                &spec_measurement_noise(spec),
            );
        }
        map.insert(g.pole_set.clone(), entry);
    }
    map
}

/// The rewriter into the spec's `[names]` for the ring of `g`, if any.
pub(crate) fn named_forms(spec: &Spec, g: &DerivedGain) -> Option<form::NamedForms> {
    let names: Vec<(String, crate::algebra::expr::Expr)> = spec
        .names
        .iter()
        .map(|n| (n.name.clone(), n.value.clone()))
        .collect();
    form::NamedForms::new(&g.ring, &names)
}

/// "in the spec's names: a13 = -Omega, …" for the names the printed
/// entries of `g` use, or `None` when they use none.
pub(crate) fn names_line(spec: &Spec, n: &form::NamedForms, g: &DerivedGain) -> Option<String> {
    let mut used: Vec<String> = Vec::new();
    for r in g.gain.iter().flatten() {
        if n.best(r) != form::best(r) {
            used.extend(n.used_in(r));
        }
    }
    let shown: Vec<String> = spec
        .names
        .iter()
        .filter(|q| used.contains(&q.name))
        .map(|q| format!("{} = {}", q.name, q.written))
        .collect();
    (!shown.is_empty()).then(|| format!("in the spec's names: {}", shown.join(", ")))
}

fn write_text(
    spec: &Spec,
    gains: &[DerivedGain],
    margins: &[Vec<Option<crate::certify::Decision>>],
    out: &mut String,
) {
    let _ = writeln!(
        out,
        "{} ({}): {}, convention {}",
        spec.name,
        spec.path.display(),
        spec.synthesis.as_str(),
        spec.convention()
    );
    for (name, definition) in spec.exponential_arguments() {
        let _ = writeln!(
            out,
            "argument {name} = {definition} (the zero-order hold's exponential, given by the caller)"
        );
    }
    write_text_gains(spec, gains, margins, out);
}

/// Each derived pole set as `derive` prints it.
fn write_text_gains(
    spec: &Spec,
    gains: &[DerivedGain],
    margins: &[Vec<Option<crate::certify::Decision>>],
    out: &mut String,
) {
    let sym = spec.synthesis.gain_name();
    for (g, margins) in gains.iter().zip(margins) {
        let _ = writeln!(out);
        let _ = writeln!(
            out,
            "pole set `{}` — {sym}({})",
            g.pole_set,
            g.arguments.join(", ")
        );
        let (mut terms, mut ops) = (0, 0);
        let named = named_forms(spec, g);
        if let Some(line) = named.as_ref().and_then(|n| names_line(spec, n, g)) {
            let _ = writeln!(out, "  {line}");
        }
        for (i, row) in g.gain.iter().enumerate() {
            for (j, r) in row.iter().enumerate() {
                let (shown, o) = match &named {
                    Some(n) => n.best(r),
                    None => form::best(r),
                };
                terms += form::terms(r);
                ops += o;
                let idx = if row.len() == 1 {
                    format!("{}", i + 1)
                } else {
                    format!("{},{}", i + 1, j + 1)
                };
                let _ = writeln!(out, "  {sym}[{idx}] = {shown}");
            }
        }
        let summary = coefficient_summary(spec, g);
        if let Some(cf) = &summary {
            out.push_str(&cf.text);
            let _ = writeln!(
                out,
                "  size in coefficient form: {} operations including the {} of the poles-to-coefficients step ({} as expanded above){}",
                cf.ops,
                cf.vieta_ops,
                ops,
                if cf.ops < ops { " — the smaller form" } else { "" }
            );
        }
        if g.conditions.is_empty() {
            let _ = writeln!(out, "  holds for all parameter values");
        } else {
            let _ = writeln!(out, "  holds where:");
            for (c, m) in g.conditions.iter().zip(margins) {
                let origin = if c.in_formula {
                    "denominator"
                } else {
                    "pivot of the recursion"
                };
                let margin = match m {
                    Some(crate::certify::Decision::Margin { lower, sampled }) => format!(
                        "; on the envelope |value| ≥ {:.6e} (smallest met {:.6e})",
                        lower.to_f64(),
                        sampled.to_f64()
                    ),
                    _ => String::new(),
                };
                let _ = writeln!(out, "    {} ≠ 0   ({origin}{margin})", c.factor);
            }
        }
        if let Some(c) = certificate(spec, g) {
            let _ = writeln!(
                out,
                "  round-off over the envelope (rigorous, docs/certificates.md): f64 normwise ≤ {:.3e}, f32 normwise ≤ {:.3e}",
                c.f64.normwise, c.f32.normwise
            );
            for (name, b) in [("f64", &c.f64), ("f32", &c.f32)] {
                let e: Vec<String> = b
                    .entries
                    .iter()
                    .map(|x| x.map_or("—".to_string(), |x| format!("{x:.3e}")))
                    .collect();
                let _ = writeln!(out, "    {name} per entry ≤ [{}]", e.join(", "));
            }
        }
        out.push_str(&crate::derive::limits::text(spec, g));
        let _ = writeln!(
            out,
            "  size: {terms} terms, {ops} operations as printed; derived in {:.3} ms",
            g.elapsed.as_secs_f64() * 1e3
        );
        if let Some(cf) = summary.as_ref().filter(|_| terms > LARGE_POLE_FORM_TERMS) {
            let n = cf_len(g);
            let _ = writeln!(
                out,
                "  note: the pole form is large ({terms} terms); for a model of this size the \
                 coefficient form is the recommended route — a pole set with \
                 `coefficients = [\"c0\", …, \"c{}\"]` as `arguments` keeps the gain affine in \
                 the coefficients, its terms not multiplied out over the poles (its printed form \
                 above: {} operations)",
                n.saturating_sub(1),
                cf.ops
            );
        }
        if let Some(i) = spec.pole_sets.iter().position(|s| s.name == g.pole_set) {
            if let Some(why) = crate::place::instability_at_spec_values(spec, i) {
                let _ = writeln!(out, "  WARNING: at the spec's values, {why}");
            }
        }
        write_conditioning(spec, g, out);
        write_eigenvector_conditioning(spec, g, out);
    }
}

/// κ(V) and ‖gain‖₂ at the spec's values for a multi-output (multi-input)
/// pole set with explicit poles, as `place` prints them.
fn write_eigenvector_conditioning(spec: &Spec, g: &DerivedGain, out: &mut String) {
    if spec.m() < 2 {
        return;
    }
    let Some(i) = spec.pole_sets.iter().position(|s| s.name == g.pole_set) else {
        return;
    };
    let Ok(point) = spec.numeric_values(&[]) else {
        return;
    };
    if g.arguments.len() != spec.parameters.len() {
        return;
    }
    let values: Vec<(String, rug::Rational)> =
        spec.parameters.iter().cloned().zip(point.clone()).collect();
    let Ok(crate::place::NumericPoles::Poles(poles)) =
        crate::place::numeric_poles(&spec.pole_sets[i], &values, i)
    else {
        return;
    };
    let Ok(sys) = crate::system::ExactSystem::for_f64(spec, &values) else {
        return;
    };
    let Ok(gain) = g
        .gain
        .iter()
        .map(|row| {
            row.iter()
                .map(|r| r.eval_rational(&point))
                .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<Vec<_>, _>>()
    else {
        return;
    };
    let c = crate::place::robust::conditioning(&sys, &crate::linalg::q::to_f64(&gain), &poles);
    let _ = writeln!(
        out,
        "  eigenvector conditioning at the spec's values: κ(V) = {}, ‖{}‖₂ = {:.4e}{}",
        super::place::kappa_text(c.kappa),
        spec.synthesis.gain_name(),
        c.gain_norm,
        if spec.pole_sets[i].robust {
            " (robust = true: eigenvectors chosen for κ(V))"
        } else {
            ""
        }
    );
}

/// Printed terms beyond which `derive` recommends the coefficient form over
/// a symbolic-pole gain (docs/usage.md): the specs of the repository stay
/// below 400, the flexible-spacecraft models go far beyond.
const LARGE_POLE_FORM_TERMS: usize = 1000;

/// The number of coefficients of a gain's coefficient form (n).
fn cf_len(g: &DerivedGain) -> usize {
    g.coefficient_form
        .as_ref()
        .map_or(0, |cf| cf.per_coefficient.len())
}

/// The conditioning of a derived observer gain at the spec's values
/// ([`crate::simulate::conditioning`]), or why there is none.
fn conditioning_at_values(
    spec: &Spec,
    g: &DerivedGain,
) -> Result<crate::simulate::conditioning::Conditioning, String> {
    if spec.synthesis != Synthesis::Observer {
        return Err("observers only".into());
    }
    if g.arguments.len() > spec.parameters.len() {
        return Err(
            "run-time pole arguments: see `polesynth simulate --poles NAME --set …`".into(),
        );
    }
    if spec.n() > crate::simulate::conditioning::MAX_STATES {
        return Err(format!(
            "n = {} > {}",
            spec.n(),
            crate::simulate::conditioning::MAX_STATES
        ));
    }
    let point = spec
        .numeric_values(&[])
        .map_err(|_| "no values for every parameter in [values]".to_string())?;
    let values: Vec<(String, rug::Rational)> =
        spec.parameters.iter().cloned().zip(point.clone()).collect();
    let sys = crate::system::ExactSystem::for_f64(spec, &values).map_err(|e| e.message)?;
    let l: Vec<Vec<rug::Rational>> = g
        .gain
        .iter()
        .map(|row| {
            row.iter()
                .map(|r| r.eval_rational(&point))
                .collect::<Result<_, _>>()
        })
        .collect::<Result<_, _>>()
        .map_err(|e| format!("the formula does not evaluate at the values: {e}"))?;
    Ok(crate::simulate::conditioning::analyze(&sys.a, &sys.io, &l))
}

/// The measurement noise of the spec's `[noise]`, or σ = 1 without one.
fn spec_measurement_noise(spec: &Spec) -> MeasurementNoise {
    MeasurementNoise::of_stds(spec.noise.as_ref().map(|n| n.measurement.as_slice()))
}

pub(super) fn write_conditioning(spec: &Spec, g: &DerivedGain, out: &mut String) {
    if spec.synthesis == Synthesis::Controller {
        write_control_conditioning(spec, g, out);
        return;
    }
    let noise = spec_measurement_noise(spec);
    match conditioning_at_values(spec, g) {
        Ok(rep) => {
            let _ = writeln!(
                out,
                "  conditioning at the spec's values (white measurement noise {}):",
                noise.describe()
            );
            let states = spec.state_names();
            let text = super::simulate::conditioning_text(
                &spec.name,
                &g.pole_set,
                &states,
                &rep,
                noise.sigma,
            );
            for line in text.lines() {
                let _ = writeln!(out, "  {line}");
            }
            // The verdict needs the size of each state: the spec's
            // `[initial]` values.
            let x0: Vec<f64> = states
                .iter()
                .map(|s| {
                    spec.initial
                        .iter()
                        .find(|(n, _)| n == s)
                        .map_or(0.0, |(_, q)| crate::linalg::scalar::to_f64_nearest(q))
                })
                .collect();
            let verdict = noise
                .is_physical()
                .then(|| super::simulate::verdict(&states, &x0, &rep, noise.sigma))
                .flatten();
            if let Some(v) = verdict {
                let _ = writeln!(
                    out,
                    "      verdict (against the spec's [initial] state): {v}"
                );
            }
        }
        Err(why) => {
            let _ = writeln!(out, "  conditioning: not computed ({why})");
        }
    }
}

/// A state feedback's conditioning at the spec's values: ‖K‖₂ and the
/// peak input of the loop x⁺ = (A + B K) x from the `[initial]` state
/// ([`crate::simulate::controller::peak_inputs`], exact arithmetic).
fn write_control_conditioning(spec: &Spec, g: &DerivedGain, out: &mut String) {
    let Some((k, sys)) = control_gain_at_values(spec, g) else {
        let _ = writeln!(
            out,
            "  conditioning: not computed (needs [values] for every parameter and no run-time \
             pole arguments)"
        );
        return;
    };
    let norm = crate::linalg::q::to_f64(&k)
        .singular_values()
        .iter()
        .fold(0.0f64, |m, &s| m.max(s));
    let _ = writeln!(
        out,
        "  conditioning at the spec's values: ‖K‖₂ = {norm:.4e} (largest singular value, f64)"
    );
    let states = spec.state_names();
    let start: Vec<rug::Rational> = states
        .iter()
        .map(|s| {
            spec.initial
                .iter()
                .find(|(n, _)| n == s)
                .map_or_else(rug::Rational::new, |(_, q)| q.clone())
        })
        .collect();
    if start.iter().all(|x| *x == 0) {
        let _ = writeln!(
            out,
            "  peak input: not computed (the spec has no nonzero [initial] state)"
        );
        return;
    }
    let steps = crate::simulate::controller::PEAK_STEPS_PER_STATE * spec.n();
    let peak = crate::simulate::controller::peak_inputs(&sys, &k, &start, steps);
    let parts: Vec<String> = peak
        .peaks
        .iter()
        .enumerate()
        .map(|(i, (v, at))| {
            format!(
                "|u{}| ≤ {:.6e} (reached at k = {at})",
                i + 1,
                crate::linalg::scalar::to_f64_nearest(v)
            )
        })
        .collect();
    let _ = writeln!(
        out,
        "  peak input from the [initial] state, exact over k = 0..{steps}: {}; {}",
        parts.join(", "),
        match peak.zero_from {
            Some(k) => format!("the state is exactly 0 from k = {k}"),
            None => format!(
                "the state is not yet 0 at k = {steps} (max |x_i| there {:.3e})",
                peak.final_state_max
            ),
        }
    );
}

/// K of a derived state feedback at the spec's values, with the exact
/// system there; `None` without values for every argument.
fn control_gain_at_values(
    spec: &Spec,
    g: &DerivedGain,
) -> Option<(crate::linalg::q::QMatrix, crate::system::ExactSystem)> {
    if g.arguments.len() > spec.parameters.len() {
        return None;
    }
    let point = spec.numeric_values(&[]).ok()?;
    let values: Vec<(String, rug::Rational)> =
        spec.parameters.iter().cloned().zip(point.clone()).collect();
    let sys = crate::system::ExactSystem::for_f64(spec, &values).ok()?;
    let k = g
        .gain
        .iter()
        .map(|row| {
            row.iter()
                .map(|r| r.eval_rational(&point))
                .collect::<Result<Vec<_>, _>>()
        })
        .collect::<Result<Vec<_>, _>>()
        .ok()?;
    Some((k, sys))
}

struct CoefficientSummary {
    text: String,
    ops: usize,
    vieta_ops: usize,
}

/// The gain of a symbolic pole set written as `base + Σ cᵢ vᵢ` in the
/// coefficients `cᵢ` of the requested polynomial, with its operation count
/// (Vieta's step from poles to coefficients included), so a reader can see
/// which form is smaller.
fn coefficient_summary(spec: &Spec, g: &DerivedGain) -> Option<CoefficientSummary> {
    let cf = g.coefficient_form.as_ref()?;
    let symbolic = matches!(
        spec.pole_sets
            .iter()
            .find(|p| p.name == g.pole_set)
            .map(|p| &p.poles),
        Some(crate::spec::PoleSpec::Symbols(_))
    );
    if !symbolic {
        return None;
    }
    let n = cf.per_coefficient.len();
    let sym = spec.synthesis.gain_name();
    let mut text = String::new();
    let poles = &g.arguments[spec.parameters.len()..];
    let _ = writeln!(
        text,
        "  in the coefficients of (z − {}) = z^{n} + c{} z^{} + … + c0:",
        poles.join(")(z − "),
        n - 1,
        n - 1
    );
    // e_k by the recurrence over the poles: about n(n−1) multiply-adds.
    let vieta_ops = n * n.saturating_sub(1);
    let mut ops = vieta_ops;
    for (i, row) in cf.base.iter().enumerate() {
        for (j, base) in row.iter().enumerate() {
            let names: Vec<String> = (0..cf.per_coefficient.len())
                .map(|k| format!("c{k}"))
                .collect();
            let terms: Vec<(&str, &crate::algebra::RationalFunction)> = cf
                .per_coefficient
                .iter()
                .enumerate()
                .map(|(k, v)| (names[k].as_str(), &v[i][j]))
                .collect();
            let printed = form::combination(base, &terms);
            ops += form::ops_of(&printed);
            let idx = if row.len() == 1 {
                format!("{}", i + 1)
            } else {
                format!("{},{}", i + 1, j + 1)
            };
            let _ = writeln!(text, "    {sym}[{idx}] = {printed}");
        }
    }
    Some(CoefficientSummary {
        text,
        ops,
        vieta_ops,
    })
}

fn latex_matrix(g: &DerivedGain) -> String {
    let rows: Vec<String> = g
        .gain
        .iter()
        .map(|row| {
            row.iter()
                .map(|r| r.to_latex())
                .collect::<Vec<_>>()
                .join(" & ")
        })
        .collect();
    format!(
        "\\begin{{pmatrix}} {} \\end{{pmatrix}}",
        rows.join(" \\\\ ")
    )
}

fn write_latex(spec: &Spec, gains: &[DerivedGain], out: &mut String) {
    let sym = spec.synthesis.gain_name();
    for g in gains {
        let _ = writeln!(
            out,
            "% {} / {}: {}",
            spec.name,
            g.pole_set,
            spec.convention()
        );
        let _ = writeln!(
            out,
            "{sym}_{{\\mathrm{{{}}}}} = {}",
            g.pole_set.replace('_', "\\_"),
            latex_matrix(g)
        );
        for c in &g.conditions {
            let _ = writeln!(out, "% condition: {} \\neq 0", c.factor.to_latex());
        }
    }
}

fn write_markdown(spec: &Spec, gains: &[DerivedGain], out: &mut String) {
    let sym = spec.synthesis.gain_name();
    let _ = writeln!(out, "# `{}`: closed-form gains\n", spec.name);
    let _ = writeln!(
        out,
        "Convention: the gain places the spectrum of ${}$.\n",
        spec.synthesis
            .convention()
            .replace("eig", "\\operatorname{eig}")
    );
    for g in gains {
        let _ = writeln!(out, "## Pole set `{}`\n", g.pole_set);
        let _ = writeln!(
            out,
            "Arguments: {}.\n",
            g.arguments
                .iter()
                .map(|a| format!("`{a}`"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(out, "$$\n{sym} = {}\n$$\n", latex_matrix(g));
        if !g.conditions.is_empty() {
            let _ = writeln!(out, "Valid where:\n");
            for c in &g.conditions {
                let _ = writeln!(out, "- ${} \\neq 0$", c.factor.to_latex());
            }
            let _ = writeln!(out);
        }
    }
}
