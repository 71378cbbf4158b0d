//! From [`GainFormulas`] to a [`Program`]: every plan is built with every
//! builder [`Strategy`], the smallest program is kept and checked exactly
//! against the entries before it is returned.

use super::builder::{Builder, Cache, Redo, Signed, Strategy};
use super::products::share_products;
use super::schedule::schedule;
use super::{GainFormulas, Guard, NamedValue, NodeId, Plan, Program};
use crate::algebra::{AlgebraError, Poly, RationalFunction};
use rug::Rational;
use std::cell::RefCell;
use std::fmt;
use std::rc::Rc;

/// Why a program could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum BuildError {
    /// The engine failed on a formula (a bug or an exotic spec).
    Algebra(AlgebraError),
    /// The input is inconsistent (e.g. entries that do not fill the gain).
    Shape(String),
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BuildError::Algebra(e) => write!(f, "code generation: engine: {e}"),
            BuildError::Shape(m) => write!(f, "code generation: {m}"),
        }
    }
}

impl std::error::Error for BuildError {}

impl From<AlgebraError> for BuildError {
    fn from(e: AlgebraError) -> Self {
        BuildError::Algebra(e)
    }
}

/// Lowers one pole set's gain to the smallest program of its plans.
pub fn build(f: &GainFormulas) -> Result<Program, BuildError> {
    if f.entries.len() != f.rows * f.cols {
        return Err(BuildError::Shape(format!(
            "{} entries for a {}x{} gain",
            f.entries.len(),
            f.rows,
            f.cols
        )));
    }
    let mut best: Option<Program> = None;
    for plan in &f.plans {
        // Keyed by the printed polynomial, so one per ring.
        let cache = Rc::new(RefCell::new(Cache::default()));
        let forms: Vec<Vec<Vec<RationalFunction>>> = plan
            .entries
            .iter()
            .map(entry_forms)
            .collect::<Result<_, _>>()?;
        for strategy in Strategy::all() {
            let p = build_plan(f, plan, &forms, strategy, &cache)?;
            if best
                .as_ref()
                .is_none_or(|b| p.formula_counts().total() < b.formula_counts().total())
            {
                best = Some(p);
            }
        }
    }
    let program = best.ok_or_else(|| BuildError::Shape("no program was built".into()))?;
    self_check(&program, f)?;
    Ok(program)
}

fn build_plan(
    f: &GainFormulas,
    plan: &Plan,
    forms: &[Vec<Vec<RationalFunction>>],
    strategy: Strategy,
    cache: &Rc<RefCell<Cache>>,
) -> Result<Program, BuildError> {
    let conditions: Vec<Poly> = f
        .conditions
        .iter()
        .map(|c| c.factor.in_ring(&plan.ring))
        .collect::<Result<_, _>>()?;
    let nargs = f.arguments.len();
    let mut b = Builder::new(nargs, conditions.clone(), strategy, cache.clone());
    if let Some(symmetric) = &plan.symmetric {
        // e_k by the recurrence e_k ← e_k + p·e_{k−1}, one pole at a time
        // (of q = 1 − p when shifted).
        let one = b.konst(&Rational::from(1));
        let mut e: Vec<Signed> = Vec::new();
        for &p in &symmetric.poles {
            let pv = if symmetric.shifted {
                let p = b.vars[p].flip_sign();
                let q = b.add(one, p);
                Signed::pos(b.materialize(q))
            } else {
                b.vars[p]
            };
            let mut next = e.clone();
            for k in 0..=e.len() {
                let lower = if k == 0 { None } else { Some(e[k - 1]) };
                let term = match lower {
                    None => pv,
                    Some(l) => b.mul(pv, l),
                };
                next_set(&mut next, k, term, &mut b);
            }
            e = next;
        }
        debug_assert_eq!(e.len(), symmetric.poles.len());
        b.vars.extend(e);
    }
    // Each name once, from the arguments; the formulas read it as a ring
    // variable.
    let mut named = Vec::with_capacity(plan.names.len());
    for q in &plan.names {
        let v = b.rational(&q.value)?;
        b.vars.push(v);
        named.push((q, v));
    }
    // Guards first, so that their factors (shared with the denominators)
    // are the products the formulas then reuse.
    let mut guards = Vec::new();
    for (i, (c, p)) in f.conditions.iter().zip(&conditions).enumerate() {
        let (magnitude, scale) = b.guard(p)?;
        guards.push(Guard {
            index: i,
            text: c.factor.to_string(),
            in_formula: c.in_formula,
            magnitude,
            scale,
        });
    }
    if strategy.denominators_first {
        let mut denominators: Vec<&Poly> = plan.entries.iter().map(|r| r.denom()).collect();
        denominators.sort_by_key(|d| (d.total_degree(), d.terms().len()));
        for d in denominators {
            if !d.is_constant() {
                b.poly(d)?;
            }
        }
    }
    // Each entry in the form that adds the fewest operations to what the
    // earlier entries built (ties: the first), each form built as a trial.
    let mut outputs = Vec::new();
    for r in forms {
        let mut best: Option<(usize, Vec<Redo>, NodeId)> = None;
        for pieces in r {
            let ((cost, out), redo) = b.trial(|t| {
                let mut acc: Option<Signed> = None;
                for piece in pieces {
                    let v = t.rational(piece)?;
                    acc = Some(match acc {
                        None => v,
                        Some(a) => t.add(a, v),
                    });
                }
                let s = acc.unwrap_or_else(|| t.konst(&Rational::from(0)));
                let out = t.materialize(s);
                let mut roots = outputs.clone();
                roots.push(out);
                Ok((t.formula_cost(&roots), out))
            })?;
            if best.as_ref().is_none_or(|(c, _, _)| cost < *c) {
                best = Some((cost, redo, out));
            }
        }
        let Some((_, redo, out)) = best else {
            return Err(BuildError::Shape("an entry has no form".into()));
        };
        b.redo(redo);
        outputs.push(out);
    }
    // Share sub-products across formulas and guards (never adds an
    // operation; see `products`).
    let mut roots: Vec<NodeId> = guards
        .iter()
        .flat_map(|g| std::iter::once(g.magnitude).chain(g.scale))
        .collect();
    roots.extend(&outputs);
    // The names stay the nodes the comments say they are.
    roots.extend(named.iter().map(|(_, v)| v.node));
    let (nodes, new_id) = share_products(&b.into_nodes(), &roots);
    let at = |id: NodeId| new_id[id].expect("a root is reachable");
    let guards = guards
        .into_iter()
        .map(|g| Guard {
            magnitude: at(g.magnitude),
            scale: g.scale.map(at),
            ..g
        })
        .collect();
    let outputs = outputs.into_iter().map(at).collect();
    let named = named
        .into_iter()
        .map(|(q, v)| NamedValue {
            name: q.name.clone(),
            written: q.written.clone(),
            node: at(v.node),
            negated: v.neg,
        })
        .collect();
    Ok(schedule(
        nodes,
        guards,
        outputs,
        named,
        &f.arguments,
        f.rows,
        f.cols,
    ))
}

/// Evaluates the program exactly at deterministic rational points and
/// compares with the derived formulas: a wrong rewrite is a bug, and it
/// must never reach generated code.
fn self_check(program: &Program, f: &GainFormulas) -> Result<(), BuildError> {
    let entries = &f.entries;
    let mut checked = 0;
    for attempt in 0..8u32 {
        let point: Vec<Rational> = (0..f.arguments.len() as u32)
            .map(|k| Rational::from((1009 + 37 * k + 101 * attempt, 211 + 13 * k + 7 * attempt)))
            .collect();
        let Some(got) = program.eval_outputs_exact(&point) else {
            continue;
        };
        for (r, v) in entries.iter().zip(&got) {
            match r.eval_rational(&point) {
                Ok(want) if want == *v => {}
                Ok(_) => {
                    return Err(BuildError::Shape(format!(
                        "internal: the program for `{}` disagrees with its formula",
                        f.name
                    )))
                }
                Err(_) => break,
            }
        }
        checked += 1;
        if checked == 2 {
            return Ok(());
        }
    }
    Err(BuildError::Shape(format!(
        "internal: no check point evaluates the program for `{}`",
        f.name
    )))
}

/// Ways to write the entry `r` as a sum of canonical pieces: `r` itself,
/// and for each variable `x` of its numerator the lowest power of `x` apart
/// from the rest, and every power apart (the paper's per-power style), each
/// piece cancelled against the denominator. A split is offered only when
/// some piece cancels, e.g. `(1 − a·w·T)/(a·w·D) = 1/(a·w·D) − T/D` trades
/// two multiplications for a division and an addition.
fn entry_forms(r: &RationalFunction) -> Result<Vec<Vec<RationalFunction>>, BuildError> {
    let mut forms = vec![vec![r.clone()]];
    if r.is_zero() || r.denom().is_constant() {
        return Ok(forms);
    }
    let num = r.numer_with_content();
    let den = r.denom();
    let ring = r.ring().clone();
    for k in 0..ring.nvars() {
        let parts = num.coefficients_in(k);
        if parts.len() < 2 {
            continue;
        }
        let x = Poly::var(&ring, &ring.vars()[k])?;
        let mut pieces = Vec::with_capacity(parts.len());
        for (j, c) in &parts {
            let term = c.try_mul(&x.pow(*j)?)?;
            pieces.push(RationalFunction::new(&term, den)?);
        }
        if !pieces.iter().any(|p| p.denom() != den) {
            continue;
        }
        // Decreasing powers: the lowest is the last piece.
        let (lowest, higher) = pieces.split_last().expect("two or more pieces");
        let mut rest = higher[0].clone();
        for p in &higher[1..] {
            rest = rest.try_add(p)?;
        }
        let head = vec![lowest.clone(), rest];
        if !forms.contains(&head) {
            forms.push(head);
        }
        if pieces.len() > 2 && !forms.contains(&pieces) {
            forms.push(pieces);
        }
    }
    Ok(forms)
}

/// `next[k] = e[k] + term` (or `term` for a new top coefficient).
fn next_set(next: &mut Vec<Signed>, k: usize, term: Signed, b: &mut Builder) {
    if k < next.len() {
        next[k] = b.add(next[k], term);
    } else {
        next.push(term);
    }
}
