//! `polesynth report [SPEC…] [--out DIR] [--check]`: the review artefact of
//! a spec, `DIR/<name>.md` (default `docs/formulas/`): each gain in LaTeX,
//! its validity conditions solved for a parameter and evaluated at the
//! spec's values, the generated code's operation counts and the
//! conditioning figures. Checked in beside `generated/` and kept fresh by
//! the same kind of stale check, so a pole change shows up as a readable
//! diff of formulas, conditions and figures.

use super::derive::{derive_all, write_conditioning};
use super::generate::{default_specs, write_or_check, Output};
use super::{CliError, ReportArgs};
use crate::algebra::expr::Expr;
use crate::algebra::{Poly, RationalFunction};
use crate::derive::budget::Budget;
use crate::derive::{form, DerivedGain};
use crate::emit::{display_path, sha256_hex, TOL_F64};
use crate::spec::Spec;
use rug::Rational;
use std::fmt::Write as _;
use std::path::PathBuf;

/// `f ≠ 0` solved for the last parameter that occurs linearly with a
/// constant coefficient (`Jx + Jy − Jz` → `Jz ≠ Jx + Jy`), or `None`.
fn solved(f: &Poly) -> Option<String> {
    let ring = f.ring().clone();
    for k in f.variables().into_iter().rev() {
        let parts = f.coefficients_in(k);
        let (one, zero) = match parts.as_slice() {
            [(1, a), (0, b)] => (a, b),
            [(1, _)] => return Some(format!("{} ≠ 0", ring.vars()[k])),
            _ => continue,
        };
        let c = one.constant_value()?;
        let rest = RationalFunction::from_poly(&zero.scale(&(Rational::from(-1) / c)));
        return Some(format!("{} ≠ {rest}", ring.vars()[k]));
    }
    None
}

/// `|f|` and `|f| / Σ|terms of f|` at the point (the quantity the generated
/// guards compare with 2⁻⁴⁰).
fn margin(f: &Poly, point: &[Rational]) -> Option<(Rational, f64)> {
    let v = f.eval_rational(point).ok()?;
    let mut scale = Rational::new();
    for (e, c) in f.terms() {
        let mut t = c.abs();
        for (x, k) in point.iter().zip(&e) {
            for _ in 0..*k {
                t *= x.clone().abs();
            }
        }
        scale += t;
    }
    let rel = if scale == 0 {
        0.0
    } else {
        (v.clone().abs() / &scale).to_f64()
    };
    Some((v, rel))
}

/// The envelope section of a pole set: each condition's margin on the box,
/// and each certified bound beside the worst error found by search.
fn envelope_section(
    spec: &Spec,
    g: &DerivedGain,
    margins: &[Option<crate::certify::Decision>],
    out: &mut String,
) {
    use crate::certify::{search, Decision, Format};
    if spec.envelope.is_empty() {
        return;
    }
    let rows: Vec<String> = g
        .conditions
        .iter()
        .zip(margins)
        .filter_map(|(c, m)| match m {
            Some(Decision::Margin { lower, sampled }) => Some(format!(
                "| ${} \\neq 0$ | {:.6e} | {:.6e} |",
                c.factor.to_latex(),
                lower.to_f64(),
                sampled.to_f64()
            )),
            _ => None,
        })
        .collect();
    if !rows.is_empty() {
        let _ = writeln!(
            out,
            "On the envelope every condition is proved nonzero (exact interval \
             arithmetic over a cover of the box; docs/certificates.md): |f| ≥ the proved \
             lower bound everywhere in the box, and the smallest |f| met at an exact \
             point of the box beside it.\n"
        );
        let _ = writeln!(out, "| factor | proved \\|f\\| ≥ | smallest met |");
        let _ = writeln!(out, "|---|---:|---:|");
        for r in rows {
            let _ = writeln!(out, "{r}");
        }
        let _ = writeln!(out);
    }
    let Ok(p) = crate::pipeline::program(spec, g) else {
        return;
    };
    let Some(bx) = spec.envelope.box_of(&p.arguments) else {
        let _ = writeln!(
            out,
            "Round-off: not certified (an argument of this function is not bounded by the envelope).\n"
        );
        return;
    };
    let Some(c) = crate::pipeline::certificate(spec, &p) else {
        let _ = writeln!(out, "Round-off: the box could not be certified.\n");
        return;
    };
    let _ = writeln!(
        out,
        "Round-off of the generated code over the box: the rigorous bound (normwise: \
         relative to the largest exact entry; per entry: relative to the entry, — where \
         it may vanish) beside the worst error found by {} samples and a local search, \
         measured against exact evaluation at the binary inputs.\n",
        search::DEFAULT_SAMPLES
    );
    let _ = writeln!(out, "| format | quantity | bound | worst found | ratio |");
    let _ = writeln!(out, "|---|---|---:|---:|---:|");
    for (fmt, b) in [(Format::Binary64, &c.f64), (Format::Binary32, &c.f32)] {
        let o = search::worst_error(&p, &bx, fmt, search::DEFAULT_SAMPLES, 1);
        let ratio = |b: f64, o: f64| {
            if o > 0.0 {
                format!("{:.2}", b / o)
            } else {
                "—".into()
            }
        };
        let _ = writeln!(
            out,
            "| {} | normwise | {:.3e} | {:.3e} | {} |",
            fmt.name(),
            b.normwise,
            o.normwise,
            ratio(b.normwise, o.normwise)
        );
        for (k, (be, oe)) in b.entries.iter().zip(&o.entries).enumerate() {
            let shown = be.map_or("—".to_string(), |x| format!("{x:.3e}"));
            let r = be.map_or("—".to_string(), |x| ratio(x, *oe));
            let _ = writeln!(
                out,
                "| {} | entry {} | {shown} | {oe:.3e} | {r} |",
                fmt.name(),
                k + 1
            );
        }
    }
    let _ = writeln!(out);
}

fn section(
    spec: &Spec,
    g: &DerivedGain,
    margins: &[Option<crate::certify::Decision>],
    point: Option<&[Rational]>,
    out: &mut String,
) {
    let sym = spec.synthesis.gain_name();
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
    // One equation per entry in the printed form chosen for reading (the
    // most readable of expanded, factored and split forms, in the spec's
    // [names] where that reads better): the canonical expanded fraction is
    // unreadable past a few terms.
    let named = super::derive::named_forms(spec, g);
    if let Some(line) = named
        .as_ref()
        .and_then(|n| super::derive::names_line(spec, n, g))
    {
        let _ = writeln!(out, "Written {line}.\n");
    }
    let (rows, cols) = (g.gain.len(), g.gain.first().map_or(0, Vec::len));
    let _ = writeln!(out, "$$\n\\begin{{aligned}}");
    for (i, row) in g.gain.iter().enumerate() {
        for (j, r) in row.iter().enumerate() {
            let (printed, _) = match &named {
                Some(n) => n.best(r),
                None => form::best(r),
            };
            let latex = Expr::parse(&printed)
                .map(|e| e.to_latex())
                .unwrap_or_else(|_| r.to_latex());
            let index = if cols == 1 {
                format!("{}", i + 1)
            } else {
                format!("{},{}", i + 1, j + 1)
            };
            let end = if i + 1 == rows && j + 1 == cols {
                ""
            } else {
                " \\\\"
            };
            let _ = writeln!(out, "{sym}_{{{index}}} &= {latex}{end}");
        }
    }
    let _ = writeln!(out, "\\end{{aligned}}\n$$\n");
    if g.conditions.is_empty() {
        let _ = writeln!(out, "Valid everywhere (no denominator, no pivot).\n");
    } else {
        let _ = writeln!(
            out,
            "Valid where every factor below is nonzero (return code of the generated \
             function when it is not, the factor solved for a parameter, its value and \
             relative size |f| / Σ|terms of f| at the spec's values — the generated f64 \
             guard fails below 2⁻⁴⁰ ≈ 9.1e-13):\n"
        );
        let _ = writeln!(
            out,
            "| code | factor | i.e. | at the values | relative size |"
        );
        let _ = writeln!(out, "|---:|---|---|---:|---:|");
        for (i, c) in g.conditions.iter().enumerate() {
            let arity = c.factor.ring().nvars();
            let at = point
                .filter(|p| p.len() == arity)
                .and_then(|p| margin(&c.factor, p));
            let (value, rel) = match at {
                Some((v, r)) => (
                    format!("{:.6e}", v.to_f64()),
                    if r < TOL_F64 {
                        format!("{r:.3e} (**fails the guard**)")
                    } else {
                        format!("{r:.3e}")
                    },
                ),
                None => ("—".into(), "—".into()),
            };
            let _ = writeln!(
                out,
                "| {} | ${} \\neq 0$ | {} | {value} | {rel} |",
                -2 - i as i64,
                c.factor.to_latex(),
                solved(&c.factor).unwrap_or_else(|| format!("{} ≠ 0", c.factor)),
            );
        }
        let _ = writeln!(out);
    }
    envelope_section(spec, g, margins, out);
    match crate::pipeline::program(spec, g) {
        Ok(p) => {
            let _ = writeln!(
                out,
                "Generated code: formula {}; guards {}.\n",
                p.formula_counts(),
                p.guard_counts()
            );
        }
        Err(e) => {
            let _ = writeln!(out, "Generated code: not built ({e}).\n");
        }
    }
    let mut text = crate::derive::limits::text(spec, g);
    write_conditioning(spec, g, &mut text);
    let _ = writeln!(out, "```text\n{}```\n", text);
}

/// The report of one spec.
pub fn render(spec: &Spec, budget: &Budget) -> Result<String, CliError> {
    let gains = derive_all(spec, None, budget)?;
    let margins = crate::pipeline::decide_envelope(spec, &gains)?;
    let mut out = String::new();
    let _ = writeln!(out, "# `{}`: gain formulas for review\n", spec.name);
    let _ = writeln!(
        out,
        "<!-- Generated by polesynth {} from {} (SHA-256 {}) -- do not edit; \
         regenerate with `polesynth report`. -->\n",
        env!("CARGO_PKG_VERSION"),
        display_path(&spec.path),
        sha256_hex(&spec.source)
    );
    let _ = writeln!(
        out,
        "Synthesis: {}; the gain places the spectrum of ${}$. Parameters, in the \
         generated functions' order: {}.\n",
        spec.synthesis.as_str(),
        spec.synthesis
            .convention()
            .replace("eig", "\\operatorname{eig}"),
        spec.parameters
            .iter()
            .map(|p| match spec.values.iter().find(|(n, _)| n == p) {
                Some((_, v)) => format!("`{p}` = {}", crate::linalg::scalar::exact_decimal(v)),
                None => format!("`{p}`"),
            })
            .collect::<Vec<_>>()
            .join(", ")
    );
    let point = spec.numeric_values(&[]).ok();
    if !spec.envelope.is_empty() {
        let _ = writeln!(out, "Envelope (the box the certificates hold on):\n");
        let _ = writeln!(out, "| name | from | to |");
        let _ = writeln!(out, "|---|---:|---:|");
        for (n, i) in &spec.envelope.bounds {
            let _ = writeln!(out, "| `{n}` | {} | {} |", i.lo, i.hi);
        }
        let _ = writeln!(out);
    }
    for (g, m) in gains.iter().zip(&margins) {
        // Pole-set arguments beyond the parameters have no spec value.
        section(spec, g, m, point.as_deref(), &mut out);
    }
    if let Some(c) = super::derive::derive_control(spec, None, budget)? {
        let _ = writeln!(
            out,
            "# State feedback u = K x̂ (`[[control_poles]]`)\n\nThrough the known inputs B: \
             K places the spectrum of ${}$; each set is named `{}<set>` in the generated \
             code.\n",
            c.view
                .synthesis
                .convention()
                .replace("eig", "\\operatorname{eig}"),
            crate::spec::CONTROL_PREFIX
        );
        for (g, m) in c.gains.iter().zip(&c.margins) {
            section(&c.view, g, m, point.as_deref(), &mut out);
        }
    }
    Ok(out.trim_end().to_string() + "\n")
}

/// Runs `report`.
pub fn run(args: &ReportArgs, out: &mut String) -> Result<(), CliError> {
    let specs = if args.specs.is_empty() {
        default_specs()?
    } else {
        args.specs.clone()
    };
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("docs").join("formulas"));
    let budget = args.budget.budget();
    let mut files: Vec<(PathBuf, String)> = Vec::new();
    for path in &specs {
        let spec = Spec::load(path)?;
        let file = dir.join(format!("{}.md", spec.name));
        if files.iter().any(|(f, _)| *f == file) {
            return Err(CliError::input(format!(
                "{}: spec name `{}` is used by another spec of this run",
                path.display(),
                spec.name
            )));
        }
        files.push((file, render(&spec, &budget)?));
    }
    let outputs: Vec<Output> = files
        .into_iter()
        .map(|(path, text)| Output { path, text })
        .collect();
    write_or_check(&outputs, args.check, "reports", "polesynth report", out)
}
