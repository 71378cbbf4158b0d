//! The optional `[names]` table: the quantities in which the user wants to
//! read the formulas, e.g. the paper's model coefficients
//!
//! ```toml
//! [names]
//! a13 = "-Omega"
//! a24 = "(Jz - Jy)*Omega/Jx"
//! ```
//!
//! Each value is an expression in the parameters and in other names. Bad
//! input, each an error at the key: a name that is not an identifier, that is
//! also a parameter or a pole symbol (`SymbolCollision`), that mentions an
//! unknown symbol, that refers to itself through other names
//! (`CyclicName`), or whose value is not a rational function of the
//! parameters (divides by zero: `NonFinite`).

use super::{Builder, Node, Res, Scope};
use crate::algebra::expr::Expr;
use crate::algebra::{RationalFunction, Ring};
use crate::spec::{check_identifier, IdentRole, PoleSet, PoleSpec, SpecErrorKind as K};
use std::sync::Arc;

/// One entry of `[names]`.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedQuantity {
    /// The name, an identifier distinct from every parameter and pole symbol.
    pub name: String,
    /// The expression as written (may mention other names).
    pub written: Expr,
    /// Its value in the parameters alone, canonical.
    pub value: Expr,
}

impl Builder<'_> {
    /// Reads and validates `[names]` (after the parameters and pole sets,
    /// whose symbols a name may not reuse). Entries keep the file order.
    pub(super) fn named_quantities(
        &mut self,
        node: Node,
        parameters: &[String],
        pole_sets: &[PoleSet],
    ) -> Res<Vec<NamedQuantity>> {
        let mut f = self.table(node, "names", None)?;
        let entries = std::mem::take(&mut f.entries);
        let names: Vec<String> = entries.iter().map(|(k, _)| k.clone()).collect();
        let mut scope: Vec<String> = parameters.to_vec();
        scope.extend(names.iter().cloned());
        let mut written = Vec::with_capacity(entries.len());
        for (k, v) in &entries {
            let key = format!("names.{k}");
            if let Err(e) = check_identifier(k, IdentRole::Argument) {
                let kind = if e.is_syntax() {
                    K::InvalidIdentifier
                } else {
                    K::ReservedIdentifier
                };
                return Err(self.at(kind, &key, v, format!("name `{}` {e}", k.escape_default())));
            }
            let symbol = pole_sets.iter().find_map(|p| match &p.poles {
                PoleSpec::Symbols(s) if s.contains(k) => Some(p.name.as_str()),
                PoleSpec::Coefficients { arguments, .. } if arguments.contains(k) => {
                    Some(p.name.as_str())
                }
                _ => None,
            });
            if parameters.contains(k) || symbol.is_some() {
                let what = match symbol {
                    Some(set) => format!("a symbol of pole set `{set}`"),
                    None => "a parameter".into(),
                };
                return Err(self.at(
                    K::SymbolCollision,
                    &key,
                    v,
                    format!("name `{k}` is already {what}; a name must be new"),
                ));
            }
            let e = self.expr(v, &key, Scope::Parameters(&scope), &format!("name `{k}`"))?;
            written.push(e);
        }
        // Values in dependency order; a name met again while being resolved
        // closes a cycle.
        let ring = Ring::new(parameters)
            .map_err(|e| self.err(K::BadExpression, "names", f.line, format!("names: {e}")))?;
        let mut values: Vec<Option<RationalFunction>> = vec![None; names.len()];
        for i in 0..names.len() {
            let mut path = Vec::new();
            self.resolve(i, &names, &written, &entries, &ring, &mut values, &mut path)?;
        }
        Ok(names
            .into_iter()
            .zip(written)
            .zip(values)
            .map(|((name, written), value)| {
                let value = value.expect("every name resolved");
                let value = Expr::parse(&value.to_string()).expect("printed forms parse");
                NamedQuantity {
                    name,
                    written,
                    value,
                }
            })
            .collect())
    }

    #[allow(clippy::too_many_arguments)]
    fn resolve(
        &self,
        i: usize,
        names: &[String],
        written: &[Expr],
        entries: &[(String, Node)],
        ring: &Arc<Ring>,
        values: &mut Vec<Option<RationalFunction>>,
        path: &mut Vec<usize>,
    ) -> Res<RationalFunction> {
        if let Some(v) = &values[i] {
            return Ok(v.clone());
        }
        let key = format!("names.{}", names[i]);
        if let Some(start) = path.iter().position(|&j| j == i) {
            let cycle: Vec<&str> = path[start..]
                .iter()
                .chain(std::iter::once(&i))
                .map(|&j| names[j].as_str())
                .collect();
            return Err(self.at(
                K::CyclicName,
                &key,
                &entries[i].1,
                format!(
                    "name `{}` is defined through itself: {}",
                    names[i],
                    cycle.join(" -> ")
                ),
            ));
        }
        path.push(i);
        let mut env: Vec<(String, RationalFunction)> = Vec::new();
        for s in written[i].symbols() {
            if let Some(j) = names.iter().position(|n| n == s) {
                let v = self.resolve(j, names, written, entries, ring, values, path)?;
                env.push((s.to_string(), v));
            }
        }
        path.pop();
        let v = eval(&written[i], ring, &env).map_err(|e| {
            self.at(
                K::NonFinite,
                &key,
                &entries[i].1,
                format!(
                    "name `{}` is not a rational function of the parameters: {e}",
                    names[i]
                ),
            )
        })?;
        values[i] = Some(v.clone());
        Ok(v)
    }
}

/// The value of `e` with the names in `env` replaced by their values.
fn eval(
    e: &Expr,
    ring: &Arc<Ring>,
    env: &[(String, RationalFunction)],
) -> Result<RationalFunction, crate::algebra::AlgebraError> {
    Ok(match e {
        Expr::Num(q) => RationalFunction::constant(ring, q.clone()),
        Expr::Sym(s) => match env.iter().find(|(n, _)| n == s) {
            Some((_, v)) => v.clone(),
            None => RationalFunction::var(ring, s)?,
        },
        Expr::Neg(a) => -&eval(a, ring, env)?,
        Expr::Pow(a, k) => eval(a, ring, env)?.pow(*k)?,
        Expr::Add(a, b) => eval(a, ring, env)?.try_add(&eval(b, ring, env)?)?,
        Expr::Sub(a, b) => eval(a, ring, env)?.try_sub(&eval(b, ring, env)?)?,
        Expr::Mul(a, b) => eval(a, ring, env)?.try_mul(&eval(b, ring, env)?)?,
        Expr::Div(a, b) => eval(a, ring, env)?.try_div(&eval(b, ring, env)?)?,
    })
}
