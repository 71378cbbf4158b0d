//! The `[envelope]` table: the operating box over which conditions are
//! decided and round-off is certified.
//!
//! ```toml
//! [envelope]
//! Jx = ["70000", "85000"]   # closed interval, exact decimals or p/q
//! p1 = ["0", "0.95"]        # pole symbols and `arguments` may be bounded too
//! ```
//!
//! An observer may also bound the update's run-time inputs, the box of
//! `<name>_step_envelope`:
//!
//! ```toml
//! x.gamma = ["-0.5", "0.5"] # each state by name (`states`, or x1…xn)
//! y = ["-0.5", "0.5"]       # one interval for every measurement
//! u.torque = ["-1", "1"]    # each known input by name (`inputs`)
//! ```
//!
//! (`y` bounds a parameter or pole symbol of that name when there is one.)
//!
//! A name left out is unbounded. Every interval is read exactly (like
//! `[values]`); a malformed entry (not a two-element array of constants),
//! an inverted interval (`lo > hi`, which is empty) and a name that is not a
//! parameter, pole symbol or run-time argument (or, under `x` and `u`, not
//! a state or known input) are bad input at the key.

use super::Builder;
use crate::spec::tree::{Node, Value};
use crate::spec::{
    Envelope, Interval, PoleSet, PoleSpec, SpecError, SpecErrorKind as K, StepBounds,
};

impl Builder<'_> {
    /// Reads `[envelope]`; `params` and the pole sets' run-time symbols are
    /// the names it may bound, and for an observer (`step`: its state and
    /// known-input names) the update's `x.<state>`, `y` and `u.<input>`.
    pub(super) fn envelope(
        &mut self,
        node: Node,
        params: &[String],
        sets: &[PoleSet],
        step: Option<(&[String], &[String])>,
    ) -> Result<Envelope, SpecError> {
        let mut runtime: Vec<&String> = Vec::new();
        for set in sets {
            let names = match &set.poles {
                PoleSpec::Symbols(s) => s.as_slice(),
                PoleSpec::Coefficients { arguments, .. } => arguments.as_slice(),
                PoleSpec::Values(_) => &[],
            };
            for s in names {
                if !runtime.contains(&s) {
                    runtime.push(s);
                }
            }
        }
        let mut f = self.table(node, "envelope", None)?;
        let mut given: Vec<(String, Interval)> = Vec::new();
        let mut bounds = StepBounds {
            x: vec![None; step.map_or(0, |(s, _)| s.len())],
            y: None,
            u: vec![None; step.map_or(0, |(_, u)| u.len())],
        };
        for (name, v) in std::mem::take(&mut f.entries) {
            let key = format!("envelope.{name}");
            let declared = params.contains(&name) || runtime.contains(&&name);
            if let Some((states, inputs)) = step.filter(|_| !declared) {
                match name.as_str() {
                    "x" => {
                        self.step_bounds(v, &key, states, "state", &mut bounds.x)?;
                        continue;
                    }
                    "u" => {
                        self.step_bounds(v, &key, inputs, "known input", &mut bounds.u)?;
                        continue;
                    }
                    "y" => {
                        bounds.y = Some(self.interval(&key, &v)?);
                        continue;
                    }
                    _ => {}
                }
            }
            if !declared {
                let line = self.key_lines.get(&key).copied();
                let mut known: Vec<&str> = params.iter().map(String::as_str).collect();
                known.extend(runtime.iter().map(|s| s.as_str()));
                let step_keys = if step.is_some() {
                    "; the observer update's bounds are x.<state>, y and u.<input>"
                } else {
                    ""
                };
                return Err(self.err(
                    K::BadEnvelope,
                    &key,
                    line,
                    format!(
                        "`{}` is not a parameter, pole symbol or argument (declared: {}){step_keys}",
                        name.escape_default(),
                        known.join(", ")
                    ),
                ));
            }
            let iv = self.interval(&key, &v)?;
            given.push((name, iv));
        }
        // In argument order: parameters, then the run-time symbols in the
        // order the pole sets declare them.
        let order: Vec<&String> = params.iter().chain(runtime.iter().copied()).collect();
        given.sort_by_key(|(n, _)| order.iter().position(|o| *o == n));
        Ok(Envelope {
            bounds: given,
            step: bounds,
        })
    }

    /// The table `envelope.x` or `envelope.u` (at `key`): one interval per
    /// name of `names` (the states or the known inputs, `what`), stored at
    /// that name's position in `out`.
    fn step_bounds(
        &mut self,
        node: Node,
        key: &str,
        names: &[String],
        what: &str,
        out: &mut [Option<Interval>],
    ) -> Result<(), SpecError> {
        if !matches!(node.value, Value::Table(_)) {
            return Err(self.at(
                K::BadEnvelope,
                key,
                &node,
                format!(
                    "expected a table of intervals by {what} name ({key}.<name> = [\"lo\", \"hi\"]), found {}",
                    node.value.type_name()
                ),
            ));
        }
        let mut t = self.table(node, key, None)?;
        for (name, v) in std::mem::take(&mut t.entries) {
            let k = format!("{key}.{name}");
            let Some(i) = names.iter().position(|n| *n == name) else {
                let line = self.key_lines.get(&k).copied();
                let declared = if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                };
                return Err(self.err(
                    K::BadEnvelope,
                    &k,
                    line,
                    format!(
                        "`{}` is not a {what} of this spec (declared: {declared})",
                        name.escape_default()
                    ),
                ));
            };
            out[i] = Some(self.interval(&k, &v)?);
        }
        Ok(())
    }

    /// A closed interval `["lo", "hi"]` of exact constants at `key`.
    fn interval(&self, key: &str, v: &Node) -> Result<Interval, SpecError> {
        let items = match v.value {
            Value::Array(ref items) => items,
            _ => {
                return Err(self.at(
                    K::BadEnvelope,
                    key,
                    v,
                    format!(
                        "expected an interval [\"lo\", \"hi\"], found {}",
                        v.value.type_name()
                    ),
                ))
            }
        };
        if items.is_empty() {
            return Err(self.at(
                K::BadEnvelope,
                key,
                v,
                "the interval is empty: give [\"lo\", \"hi\"] (a name left out is unbounded)"
                    .into(),
            ));
        }
        if items.len() != 2 {
            return Err(self.at(
                K::BadEnvelope,
                key,
                v,
                format!(
                    "an interval has two ends [\"lo\", \"hi\"], found {} entries",
                    items.len()
                ),
            ));
        }
        let mut ends = Vec::with_capacity(2);
        for (j, item) in items.iter().enumerate() {
            let k = format!("{key}[{j}]");
            let q = match &item.value {
                Value::Str(s) => {
                    super::constant(s).map_err(|(kind, msg)| self.at(kind, &k, item, msg))?
                }
                Value::Int(i) => rug::Rational::from(*i),
                Value::Float(x) => self.float(*x, item, &k)?,
                _ => {
                    return Err(self.wrong_type(
                        &k,
                        item,
                        "a string (an exact constant) or a number",
                    ))
                }
            };
            ends.push(q);
        }
        let hi = ends.pop().unwrap_or_default();
        let lo = ends.pop().unwrap_or_default();
        if lo > hi {
            return Err(self.at(
                K::BadEnvelope,
                key,
                v,
                format!("the interval is inverted: lo = {lo} > hi = {hi} (it would be empty)"),
            ));
        }
        Ok(Interval { lo, hi })
    }
}
