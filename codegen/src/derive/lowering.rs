//! Preparing a derived gain for the lowering to code: the plans
//! [`ir::build`] chooses among — the gain as derived, through the
//! symmetric functions of symbolic poles (`vieta_plan`), and through the
//! spec's `[names]` (`names_plan`).

use super::form::NamedForms;
use super::DerivedGain;
use crate::algebra::{Poly, RationalFunction, Ring};
use crate::ir::StepModel;
use crate::ir::{
    self, BuildError, Condition, GainFormulas, Plan, PlanName, Program, SymmetricFunctions,
};
use crate::spec::{PoleSpec, Spec};
use crate::system::field::field_matrix;
use crate::system::EntryError;
use rug::Rational;

/// The program of one derived pole set of `spec`: [`formulas`] lowered by
/// [`ir::build`].
pub fn program(spec: &Spec, g: &DerivedGain) -> Result<Program, BuildError> {
    ir::build(&formulas(spec, g)?)
}

/// The model of an observer spec's update over the field of its
/// parameters ([`ir::step`] builds the update from it).
pub fn step_model(spec: &Spec) -> Result<StepModel, BuildError> {
    let ring = Ring::new(&spec.parameters)?;
    let entry_error = |e: EntryError| BuildError::from(e.error);
    // The measurement map C itself (a current estimator's gain is placed
    // with C A, but its update measures with C).
    let a = field_matrix(&ring, &spec.a, "system.A").map_err(entry_error)?;
    let c = field_matrix(&ring, spec.io(), "system.C").map_err(entry_error)?;
    let (b, input_names) = match spec.inputs() {
        Some(inputs) => (
            field_matrix(&ring, &inputs.b, "system.B").map_err(entry_error)?,
            inputs.names.clone(),
        ),
        None => (Vec::new(), Vec::new()),
    };
    Ok(StepModel {
        parameters: spec.parameters.clone(),
        a,
        c,
        b,
        input_names,
        current: spec.emit.estimator == crate::spec::Estimator::Current,
    })
}

/// The derived gain `g` of `spec` with its plans.
pub fn formulas(spec: &Spec, g: &DerivedGain) -> Result<GainFormulas, BuildError> {
    let rows = g.gain.len();
    let cols = g.gain.first().map_or(0, Vec::len);
    if g.gain.iter().any(|r| r.len() != cols) {
        return Err(BuildError::Shape("the gain has ragged rows".into()));
    }
    let mut plans = vec![direct_plan(g)];
    let set = spec.pole_sets.iter().find(|s| s.name == g.pole_set);
    if let Some(PoleSpec::Symbols(symbols)) = set.map(|s| &s.poles) {
        // The expansion at z = 1, when it exists, is the only plan: it
        // costs a few operations more than the others but removes their
        // cancellation (see `vieta_plan`), measured 1.2e-13 → see
        // tests/tests/emit_c.rs for roll/yaw with poles in (−0.9, 0.9).
        if let Some(shifted) = vieta_plan(g, symbols, true)? {
            plans = vec![shifted];
        }
    }
    // Through the names, after the plans without them: a tie keeps the
    // program in the arguments alone.
    let mut with_names = Vec::new();
    for plan in &plans {
        with_names.extend(names_plan(spec, g, plan)?);
    }
    plans.extend(with_names);
    Ok(GainFormulas {
        name: g.pole_set.clone(),
        arguments: g.arguments.clone(),
        rows,
        cols,
        conditions: g
            .conditions
            .iter()
            .map(|c| Condition {
                factor: c.factor.clone(),
                in_formula: c.in_formula,
            })
            .collect(),
        entries: g.gain.iter().flatten().cloned().collect(),
        plans,
    })
}

/// The gain as written: entries in the arguments, no extra variables.
fn direct_plan(g: &DerivedGain) -> Plan {
    Plan {
        ring: g.ring.clone(),
        entries: g.gain.iter().flatten().cloned().collect(),
        symmetric: None,
        names: Vec::new(),
    }
}

/// `base` with its entries written in the spec's `[names]` where
/// [`NamedForms`] can rewrite them: the ring gains the names used, after
/// `base`'s variables, each bound to its value in the arguments. `None`
/// when the spec has no names or no entry can use one.
///
/// A rewrite may divide by names and by their values' denominators, which
/// the derived formula need not: `1/a42` with `a42 = −(Jz − Jx)·Ω/Jy`
/// divides by `Jy` and by `(Jz − Jx)·Ω`. The plan therefore takes a name
/// only if its value's denominator, and an entry's rewrite only if the
/// numerator of its denominator (names replaced by their values), is a
/// product of the validity conditions: whenever the guards pass, nothing
/// the names plan divides by vanishes, just as for the derived formula.
fn names_plan(spec: &Spec, g: &DerivedGain, base: &Plan) -> Result<Option<Plan>, BuildError> {
    let names: Vec<(String, crate::algebra::expr::Expr)> = spec
        .names
        .iter()
        .map(|n| (n.name.clone(), n.value.clone()))
        .collect();
    let Some(forms) = NamedForms::new(&base.ring, &names) else {
        return Ok(None);
    };
    let ext = forms.named_ring();
    let conditions: Vec<Poly> = g
        .conditions
        .iter()
        .map(|c| c.factor.in_ring(ext))
        .collect::<Result<_, _>>()?;
    let guarded_name = |k: usize| {
        forms
            .value_of(k)
            .is_some_and(|v| products_of(v.denom(), &conditions))
    };
    let mut rewritten = Vec::with_capacity(base.entries.len());
    let mut used: Vec<usize> = Vec::new();
    for r in &base.entries {
        let w = forms.rewrite(r).filter(|w| {
            let in_names = forms.names_in(w);
            !in_names.is_empty()
                && in_names.iter().all(|&k| guarded_name(k))
                && forms
                    .expand(&RationalFunction::from_poly(w.denom()))
                    .is_some_and(|d| products_of(&d.numer_with_content(), &conditions))
        });
        if let Some(w) = &w {
            used.extend(forms.names_in(w));
        }
        rewritten.push(w);
    }
    used.sort_unstable();
    used.dedup();
    if used.is_empty() {
        return Ok(None);
    }
    let mut vars = base.ring.vars().to_vec();
    vars.extend(used.iter().map(|&k| ext.vars()[k].clone()));
    let ring = Ring::new(&vars)?;
    let entries = rewritten
        .into_iter()
        .zip(&base.entries)
        .map(|(w, r)| w.as_ref().unwrap_or(r).in_ring(&ring))
        .collect::<Result<_, _>>()?;
    let mut plan_names = Vec::with_capacity(used.len());
    for &k in &used {
        let name = &ext.vars()[k];
        let Some(q) = spec.names.iter().find(|q| &q.name == name) else {
            return Err(BuildError::Shape(format!("internal: name `{name}` lost")));
        };
        let Some(value) = forms.value_of(k) else {
            return Err(BuildError::Shape(format!(
                "internal: name `{name}` has no value"
            )));
        };
        plan_names.push(PlanName {
            name: name.clone(),
            written: q.written.to_string(),
            value: value.in_ring(&ring)?,
        });
    }
    Ok(Some(Plan {
        ring,
        entries,
        symmetric: base.symmetric.clone(),
        names: plan_names,
    }))
}

/// Whether `p` is a constant times a product of powers of `factors`
/// (exact division; the factors need not be irreducible).
fn products_of(p: &Poly, factors: &[Poly]) -> bool {
    let mut rest = p.clone();
    for f in factors.iter().filter(|f| !f.is_constant()) {
        while let Ok(q) = rest.try_div_exact(f) {
            if rest.is_constant() {
                break;
            }
            rest = q;
        }
    }
    rest.is_constant()
}

/// `base + Σ cᵢ vᵢ` over the characteristic polynomial's coefficients `cᵢ`,
/// written through extra ring variables `__e1 … __en`:
/// * unshifted, `c_{n−k} = (−1)ᵏ e_k(p)`;
/// * shifted, the expansion at z = 1, `Π(z − pⱼ) = Σ_k e_{n−k}(q) (z − 1)ᵏ`
///   with `qⱼ = 1 − pⱼ`, so `cᵢ = Σ_{k≥i} C(k, i) (−1)^(k−i) e_{n−k}(q)`.
///
/// For stable real poles every `qⱼ` lies in (0, 2): `e_k(q)` is a sum of
/// positive terms and the gain's `Π(1 − pⱼ)`-like factors are computed
/// without cancellation, where `e_k(p)` of mixed-sign poles cancels (poles
/// near 0.9 lose ~4 digits to it: `(1 − 0.9)⁴ = 1e-4` from terms of size 1).
fn vieta_plan(
    g: &DerivedGain,
    symbols: &[String],
    shifted: bool,
) -> Result<Option<Plan>, BuildError> {
    let Some(form) = &g.coefficient_form else {
        return Ok(None);
    };
    let n = symbols.len();
    if form.per_coefficient.len() != n {
        return Ok(None);
    }
    let mut vars = g.arguments.clone();
    vars.extend((1..=n).map(|k| format!("__e{k}")));
    let ring = Ring::new(&vars)?;
    let poles: Vec<usize> = symbols
        .iter()
        .filter_map(|s| g.arguments.iter().position(|a| a == s))
        .collect();
    if poles.len() != n {
        return Ok(None);
    }
    // e_m as ring elements (e_0 = 1).
    let e = |m: usize| -> Result<RationalFunction, BuildError> {
        if m == 0 {
            Ok(RationalFunction::constant(&ring, 1))
        } else {
            Ok(RationalFunction::var(&ring, &format!("__e{m}"))?)
        }
    };
    let mut coefficients: Vec<RationalFunction> = Vec::with_capacity(n);
    for i in 0..n {
        let c = if shifted {
            let mut c = RationalFunction::zero(&ring);
            for k in i..=n {
                let w = Rational::from(binomial(k, i)) * if (k - i) % 2 == 1 { -1 } else { 1 };
                c = c.try_add(&e(n - k)?.try_mul(&RationalFunction::constant(&ring, w))?)?;
            }
            c
        } else {
            let c = e(n - i)?;
            if (n - i) % 2 == 1 {
                -&c
            } else {
                c
            }
        };
        coefficients.push(c);
    }
    let mut entries: Vec<RationalFunction> = Vec::new();
    for (j, base) in form.base.iter().flatten().enumerate() {
        let mut acc = base.in_ring(&ring)?;
        for (v, c) in form.per_coefficient.iter().zip(&coefficients) {
            let Some(vij) = v.iter().flatten().nth(j) else {
                return Err(BuildError::Shape("coefficient form has ragged rows".into()));
            };
            acc = acc.try_add(&c.try_mul(&vij.in_ring(&ring)?)?)?;
        }
        entries.push(acc);
    }
    Ok(Some(Plan {
        ring,
        entries,
        symmetric: Some(SymmetricFunctions { poles, shifted }),
        names: Vec::new(),
    }))
}

/// `C(n, k)`.
fn binomial(n: usize, k: usize) -> u64 {
    (0..k).fold(1u64, |acc, j| acc * (n - j) as u64 / (j + 1) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_of_the_conditions_and_nothing_else() {
        let r = Ring::new(&["a", "b", "c"]).unwrap();
        let p = |s: &str| RationalFunction::parse(&r, s).unwrap().numer_with_content();
        let conditions = [p("a"), p("b - c"), p("a + b")];
        assert!(products_of(&p("3*a^2*(b - c)*(a + b)^3"), &conditions));
        assert!(products_of(&p("-7"), &conditions));
        assert!(!products_of(&p("a*(b + c)"), &conditions));
        // A product of two conditions is covered even though no single
        // condition equals it.
        assert!(products_of(&p("a^2 + a*b"), &conditions));
        assert!(!products_of(&p("c"), &conditions));
    }
}
