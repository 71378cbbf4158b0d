//! The observer update as a [`Program`]: `x̂⁺ = A x̂ + B u + L (C x̂ − y)`
//! (the `B u` term when the spec gives known inputs), the innovation form;
//! or, for a current estimator (`[emit] estimator = "current"`), the time
//! update `x̂⁻ = A x̂ + B u` followed by the measurement update
//! `x̂⁺ = x̂⁻ + M (C x̂⁻ − y)`, `x̂⁺` then being x̂(k|k) from y(k). The innovation `e = C x̂ − y` is formed first and only
//! then scaled by the gain, so the large deadbeat gains (~1/(Ωh)³ for the
//! paper's roll/yaw channel) multiply a small difference instead of being
//! applied to `C x̂` and `y` separately as in `(A + L C) x̂ − L y`, where
//! their products cancel and leave the round-off of each.
//!
//! Arguments, in order: the spec's parameters, the gain entries `L[i][k]`
//! (row-major), the state estimate `x̂[j]`, the measurement `y[k]`, then
//! the known inputs `u[l]` (none without `B`, so such a spec's update is
//! the same program as before inputs existed); the outputs are `x̂⁺[i]`.
//! Each row sums `A x̂`, then `B u`, then `L e`. The validity conditions
//! are the denominators of `A`, `B` and `C` (e.g. `Jx ≠ 0` where `A`
//! divides by `Jx`).

use super::builder::{Builder, Cache, Signed, Strategy};
use super::schedule::schedule;
use super::{BuildError, Guard, Program};
use crate::algebra::{coprime_squarefree_basis, Poly, RationalFunction};
use rug::Rational;
use std::cell::RefCell;
use std::rc::Rc;

/// The program of the observer update and the shape of its arguments.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StepProgram {
    pub program: Program,
    /// Number of leading parameter arguments.
    pub parameters: usize,
    /// States.
    pub n: usize,
    /// Measurements.
    pub m: usize,
    /// Known inputs (columns of `B`; 0 without `B`).
    pub p: usize,
    /// The spec's names of the known inputs (`inputs`), `p` of them.
    pub input_names: Vec<String>,
    /// The current-estimator form (see the module documentation).
    pub current: bool,
}

impl StepProgram {
    /// What argument `i` of the program is.
    pub fn argument(&self, i: usize) -> StepArgument {
        let k = self.parameters;
        let gains = self.n * self.m;
        if i < k {
            StepArgument::Parameter(i)
        } else if i < k + gains {
            let g = i - k;
            StepArgument::Gain(g / self.m, g % self.m)
        } else if i < k + gains + self.n {
            StepArgument::State(i - k - gains)
        } else if i < k + gains + self.n + self.m {
            StepArgument::Measurement(i - k - gains - self.n)
        } else {
            StepArgument::Input(i - k - gains - self.n - self.m)
        }
    }
}

/// The role of a step program's argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepArgument {
    Parameter(usize),
    /// `L[row][column]`.
    Gain(usize, usize),
    State(usize),
    Measurement(usize),
    /// `u[l]`, a known input.
    Input(usize),
}

/// What the observer update is built from: the model over the field of
/// the parameters, without the spec (`derive::lowering::step_model` makes
/// it from one).
#[derive(Clone, Debug)]
pub struct StepModel {
    /// The parameters, in argument order (the ring's variables).
    pub parameters: Vec<String>,
    /// `A` (n×n).
    pub a: Vec<Vec<RationalFunction>>,
    /// `C` (m×n).
    pub c: Vec<Vec<RationalFunction>>,
    /// `B` (n×p) of the known inputs; empty rows without inputs.
    pub b: Vec<Vec<RationalFunction>>,
    /// The names of the known inputs, `p` of them.
    pub input_names: Vec<String>,
    /// The current-estimator form: `x̂⁺ = x̂⁻ + M (C x̂⁻ − y)`, `x̂⁻ = A x̂ + B u`.
    pub current: bool,
}

/// The observer update `x̂⁺ = A x̂ + B u + L (C x̂ − y)` of `model`.
pub fn step(model: &StepModel) -> Result<StepProgram, BuildError> {
    let StepModel {
        parameters,
        a,
        c,
        b: bu,
        input_names,
        current,
    } = model;
    let (n, m, k) = (a.len(), c.len(), parameters.len());
    let p = bu.first().map_or(0, Vec::len);
    let mut names = parameters.clone();
    for i in 0..n {
        for j in 0..m {
            names.push(format!("L[{i}][{j}]"));
        }
    }
    names.extend((0..n).map(|j| format!("x[{j}]")));
    names.extend((0..m).map(|j| format!("y[{j}]")));
    names.extend((0..p).map(|l| format!("u[{l}]")));
    let denominators: Vec<Poly> = a
        .iter()
        .chain(c)
        .chain(bu)
        .flatten()
        .map(|r| r.denom().clone())
        .collect();
    let conditions = coprime_squarefree_basis(&denominators)?;
    let cache = Rc::new(RefCell::new(Cache::default()));
    let mut b = Builder::new(names.len(), conditions.clone(), Strategy::first(), cache);
    let mut guards = Vec::new();
    for (index, f) in conditions.iter().enumerate() {
        let (magnitude, scale) = b.guard(f)?;
        guards.push(Guard {
            index,
            text: f.to_string(),
            in_formula: true,
            magnitude,
            scale,
        });
    }
    let arg =
        |b: &Builder, i: usize| -> Signed { b.vars.get(i).copied().unwrap_or(Signed::pos(i)) };
    let state_at = k + n * m;
    let input_at = k + n * m + n + m;
    // acc + Σ_j M[i][j] v[j] (v the arguments from `first` on), zero
    // entries skipped.
    let row_times = |b: &mut Builder,
                     mut acc: Option<Signed>,
                     row: &[RationalFunction],
                     first: usize|
     -> Result<Option<Signed>, BuildError> {
        for (j, entry) in row.iter().enumerate() {
            if entry.is_zero() {
                continue;
            }
            let coef = b.rational(entry)?;
            let v = arg(b, first + j);
            let t = b.mul(coef, v);
            acc = Some(match acc {
                None => t,
                Some(s) => b.add(s, t),
            });
        }
        Ok(acc)
    };
    // Row i of the time update, A x̂ + B u (`None` for a zero row).
    let time_update = |b: &mut Builder, i: usize| -> Result<Option<Signed>, BuildError> {
        let acc = row_times(b, None, &a[i], state_at)?;
        match bu.get(i) {
            Some(b_row) => row_times(b, acc, b_row, input_at),
            None => Ok(acc),
        }
    };
    let predicted_first = if *current {
        Some(
            (0..n)
                .map(|i| time_update(&mut b, i))
                .collect::<Result<Vec<_>, _>>()?,
        )
    } else {
        None
    };
    let mut innovation = Vec::with_capacity(m);
    for (r, row) in c.iter().enumerate() {
        let y = arg(&b, k + n * m + n + r).flip_sign();
        let cx = match &predicted_first {
            Some(predicted) => {
                let mut acc: Option<Signed> = None;
                for (entry, xj) in row.iter().zip(predicted) {
                    let Some(xj) = *xj else { continue };
                    if entry.is_zero() {
                        continue;
                    }
                    let coef = b.rational(entry)?;
                    let t = b.mul(coef, xj);
                    acc = Some(match acc {
                        None => t,
                        Some(s) => b.add(s, t),
                    });
                }
                acc
            }
            None => row_times(&mut b, None, row, state_at)?,
        };
        let e = match cx {
            None => y,
            Some(cx) => b.add(cx, y),
        };
        innovation.push(e);
    }
    let mut outputs = Vec::with_capacity(n);
    for i in 0..n {
        let mut acc = match &predicted_first {
            Some(predicted) => predicted[i],
            None => time_update(&mut b, i)?,
        };
        for (r, &e) in innovation.iter().enumerate() {
            let l = arg(&b, k + i * m + r);
            let t = b.mul(l, e);
            acc = Some(match acc {
                None => t,
                Some(s) => b.add(s, t),
            });
        }
        let value = acc.unwrap_or_else(|| b.konst(&Rational::from(0)));
        outputs.push(b.materialize(value));
    }
    let program = schedule(b.into_nodes(), guards, outputs, Vec::new(), &names, n, 1);
    Ok(StepProgram {
        program,
        parameters: k,
        n,
        m,
        p,
        input_names: input_names.clone(),
        current: *current,
    })
}

/// The control law `u = K x̂` of a state feedback as a program: arguments
/// the gain entries `K[l][j]` (p×n, row-major), then the state estimate
/// `x̂[j]`; outputs `u[l] = Σ_j K[l][j] x̂[j]`, summed in `j` order. It
/// takes no parameter and has no validity condition: every pole set's K
/// (a controller spec's, or an observer spec's `[[control_poles]]`) has
/// this shape.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LawProgram {
    pub program: Program,
    /// States (columns of K).
    pub n: usize,
    /// Inputs (rows of K).
    pub p: usize,
}

/// The program of `u = K x̂` for n states and p inputs.
pub fn control_law(n: usize, p: usize) -> Result<LawProgram, BuildError> {
    let mut names = Vec::with_capacity(p * n + n);
    for l in 0..p {
        for j in 0..n {
            names.push(format!("K[{l}][{j}]"));
        }
    }
    names.extend((0..n).map(|j| format!("x[{j}]")));
    let cache = Rc::new(RefCell::new(Cache::default()));
    let mut b = Builder::new(names.len(), Vec::new(), Strategy::first(), cache);
    let arg =
        |b: &Builder, i: usize| -> Signed { b.vars.get(i).copied().unwrap_or(Signed::pos(i)) };
    let mut outputs = Vec::with_capacity(p);
    for l in 0..p {
        let mut acc: Option<Signed> = None;
        for j in 0..n {
            let t = b.mul(arg(&b, l * n + j), arg(&b, p * n + j));
            acc = Some(match acc {
                None => t,
                Some(s) => b.add(s, t),
            });
        }
        let value = acc.unwrap_or_else(|| b.konst(&Rational::from(0)));
        outputs.push(b.materialize(value));
    }
    let program = schedule(
        b.into_nodes(),
        Vec::new(),
        outputs,
        Vec::new(),
        &names,
        p,
        1,
    );
    Ok(LawProgram { program, n, p })
}
