//! The unit-wide table of return codes: one code per condition for the
//! whole unit, shared by every printer (C macros, the Rust `GainError`,
//! and any other language reading the [`super::Unit`]).
//!
//! Numbering: 0 success; −1 an input is NaN or infinite; −2 a result
//! overflowed (a gain entry or an updated state is not finite although
//! every input is); −(3 + k) validity condition `k` of the unit (a factor
//! that must not vanish, numbered in order of first appearance over the
//! written functions: gain functions in spec order, then the observer
//! update), the same number in every function that tests that factor;
//! [`INACCURATE`] the running error bound does not prove the accuracy;
//! [`OUTSIDE_ENVELOPE`] a fast path's input lies outside its certified
//! box. Only the codes some written function can return are in the table.

use super::ast::{Code, INACCURATE, OUTSIDE_ENVELOPE};
use super::Unit;

/// What a code reports.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Condition {
    /// An input is NaN or ±∞.
    NonFiniteInput,
    /// Every input is finite but a result (gain entry or updated state)
    /// is not representable.
    Overflow,
    /// Unit condition `index`: `factor` is too close to zero.
    Factor { index: usize, factor: String },
    /// The running error bound does not prove the accuracy.
    Inaccurate,
    /// A fast path's input lies outside its certified box, or is NaN.
    OutsideEnvelope,
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Entry {
    /// The macro name after the prefix: `NONFINITE_INPUT`, `OVERFLOW`,
    /// `CONDITION_<k>`, `INACCURATE`, `OUTSIDE_ENVELOPE`.
    pub name: String,
    /// The (negative) return value.
    pub value: i32,
    pub condition: Condition,
    /// The condition, in words.
    pub meaning: String,
    /// What the caller should do on this code.
    pub action: String,
    /// The written functions (C names without the prefix and precision
    /// suffix: `deadbeat`, `smooth_envelope`, `step`) that return it.
    pub functions: Vec<String>,
}

/// The codes of a unit.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Table {
    pub entries: Vec<Entry>,
}

/// The return value of unit condition `k`.
pub fn condition_value(k: usize) -> i32 {
    -3 - k as i32
}

impl Table {
    /// The table of the functions `unit` writes. `conditions` lists, per
    /// written function (its base name) the factor text of each of its
    /// condition indices.
    pub fn of(unit: &Unit) -> Table {
        let mut t = Table::default();
        for (func, factors, codes) in written(unit) {
            for c in codes {
                let condition = match c {
                    Code::NonFinite => Condition::NonFiniteInput,
                    Code::Overflow => Condition::Overflow,
                    Code::Condition(i) => {
                        let factor = factors[i].clone();
                        let index = t
                            .entries
                            .iter()
                            .filter_map(|e| match &e.condition {
                                Condition::Factor { index, factor: f } if *f == factor => {
                                    Some(*index)
                                }
                                _ => None,
                            })
                            .next()
                            .unwrap_or_else(|| {
                                t.entries
                                    .iter()
                                    .filter(|e| matches!(e.condition, Condition::Factor { .. }))
                                    .count()
                            });
                        Condition::Factor { index, factor }
                    }
                    Code::Inaccurate => Condition::Inaccurate,
                    Code::OutsideEnvelope => Condition::OutsideEnvelope,
                };
                match t.entries.iter_mut().find(|e| e.condition == condition) {
                    Some(e) => {
                        if !e.functions.contains(&func) {
                            e.functions.push(func.clone());
                        }
                    }
                    None => {
                        let mut e = entry(unit, condition);
                        e.functions.push(func.clone());
                        t.entries.push(e);
                    }
                }
            }
        }
        t.entries.sort_by_key(|e| std::cmp::Reverse(e.value));
        t
    }

    /// The entry of code `c` of a function whose condition `i` is the
    /// factor `factors[i]`.
    pub fn lookup(&self, c: &Code, factors: &[String]) -> Option<&Entry> {
        self.entries.iter().find(|e| match (&e.condition, c) {
            (Condition::NonFiniteInput, Code::NonFinite)
            | (Condition::Overflow, Code::Overflow)
            | (Condition::Inaccurate, Code::Inaccurate)
            | (Condition::OutsideEnvelope, Code::OutsideEnvelope) => true,
            (Condition::Factor { factor, .. }, Code::Condition(i)) => {
                factors.get(*i) == Some(factor)
            }
            _ => false,
        })
    }

    /// The unit condition index of factor `text`, if a written function
    /// tests it.
    pub fn condition_index(&self, text: &str) -> Option<usize> {
        self.entries.iter().find_map(|e| match &e.condition {
            Condition::Factor { index, factor } if factor == text => Some(*index),
            _ => None,
        })
    }
}

/// Per written function: its base name, the factor text of each of its
/// condition indices, and the codes its branch returns (in order).
fn written(unit: &Unit) -> Vec<(String, Vec<String>, Vec<Code>)> {
    let mut out = Vec::new();
    let codes = |l: &super::ast::Lowered| -> Vec<Code> {
        let mut v = Vec::new();
        for (_, a) in unit.precision_asts(l) {
            for s in &a.body {
                if let super::ast::Stmt::Branch { tests } = s {
                    for (_, c) in tests {
                        if !v.contains(c) {
                            v.push(*c);
                        }
                    }
                }
            }
        }
        v
    };
    for f in &unit.functions {
        let factors: Vec<String> = f.program.guards.iter().map(|g| g.text.clone()).collect();
        if unit.general {
            out.push((f.pole_set.clone(), factors.clone(), codes(&f.ast)));
        }
        if let Some(e) = &f.envelope {
            out.push((format!("{}_envelope", f.pole_set), factors, codes(&e.ast)));
        }
    }
    if let (Some(s), Some(l)) = (&unit.step, &unit.step_ast) {
        let factors: Vec<String> = s.program.guards.iter().map(|g| g.text.clone()).collect();
        out.push(("step".to_string(), factors.clone(), codes(l)));
        if let Some(e) = &unit.step_envelope {
            out.push(("step_envelope".to_string(), factors, codes(&e.ast)));
        }
    }
    if let Some(l) = &unit.law_ast {
        out.push(("control_law".to_string(), Vec::new(), codes(l)));
    }
    out
}

fn entry(unit: &Unit, condition: Condition) -> Entry {
    let gain = unit.synthesis.gain_name();
    let general_written = unit.general;
    let (name, value, meaning, action) = match &condition {
        Condition::NonFiniteInput => (
            "NONFINITE_INPUT".to_string(),
            -1,
            "an input is NaN or infinite".to_string(),
            format!(
                "a fault upstream (sensor, estimator or parameter source): keep the previous \
                 {gain} (or state) and report the input; retrying with the same inputs gives \
                 the same code"
            ),
        ),
        Condition::Overflow => (
            "OVERFLOW".to_string(),
            -2,
            "every input is finite, but a result (gain entry or updated state) overflowed"
                .to_string(),
            format!(
                "the inputs are far outside any sensible range or next to a singular point of \
                 the formula: keep the previous {gain} (or state) and check the inputs' ranges"
            ),
        ),
        Condition::Factor { index, factor } => (
            format!("CONDITION_{index}"),
            condition_value(*index),
            format!(
                "the factor {factor} is too close to zero (|f| <= tol * sum of |terms of f|, \
                 tol = 2^-{} for f64, 2^-{} for f32; f = 0 for a single term)",
                unit.guard_bits(super::Float::F64),
                unit.guard_bits(super::Float::F32)
            ),
            format!(
                "the model is at (or next to) a singular point where the formula does not \
                 hold (e.g. the pair is not observable or not controllable there): keep the \
                 previous {gain}; do not retry at the same parameters"
            ),
        ),
        Condition::Inaccurate => (
            "INACCURATE".to_string(),
            INACCURATE,
            "the running error bound computed with the result does not prove the stated \
             accuracy"
                .to_string(),
            format!(
                "the inputs are close to a cancellation: keep the previous {gain}; an f32 \
                 caller may retry with the f64 function (its bound is tighter); at the same \
                 inputs the same function returns the same code"
            ),
        ),
        Condition::OutsideEnvelope => (
            "OUTSIDE_ENVELOPE".to_string(),
            OUTSIDE_ENVELOPE,
            "an input of a fast path lies outside its certified box, or is NaN".to_string(),
            if general_written {
                "fall back to the general function of the same pole set (same arguments; it \
                 is valid for every input), or keep the previous gain; for the update's fast \
                 path (step_envelope), call the general update (step) with the same arguments"
                    .to_string()
            } else {
                format!(
                    "the operating point left the declared [envelope] (the general function \
                     is not written): keep the previous {gain} and report it"
                )
            },
        ),
    };
    Entry {
        name,
        value,
        condition,
        meaning,
        action,
        functions: Vec::new(),
    }
}
