//! A controller spec's closed loop: x(k+1) = A x(k) + B u(k), u(k) = K x(k),
//! from the spec's `[initial]` state (overridden by `--x0`), with the exact
//! gain K of the pole set (in f64/f32 runs, K and A, B rounded to nearest;
//! the state is then computed in that arithmetic).
//!
//! In exact arithmetic a deadbeat set (every pole 0) brings the state to
//! exactly zero in at most n steps ((A + B K)^n = 0, Cayley–Hamilton); the
//! run reports the first step from which it stays zero.

use super::arith::{self, Scalar};
use super::{input, Arith, SimError};
use crate::linalg::q::QMatrix;
use crate::place::{self, NumericPoles};
use crate::spec::{Spec, Synthesis};
use crate::system::ExactSystem;
use rug::Rational;

/// One record: the state and the input applied at step k.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlStep {
    pub k: usize,
    pub x: Vec<f64>,
    /// u(k) = K x(k).
    pub u: Vec<f64>,
    /// Whether x(k) is exactly zero in the run's arithmetic.
    pub zero: bool,
}

/// A closed-loop run of a controller spec.
#[derive(Clone, Debug)]
pub struct ControlRun {
    pub name: String,
    pub pole_set: String,
    pub states: Vec<String>,
    /// Input names `u1…up`.
    pub inputs: Vec<String>,
    /// The exact gain K (p×n).
    pub gain: QMatrix,
    pub arith: Arith,
    pub steps: Vec<ControlStep>,
}

impl ControlRun {
    /// The first k from which x stays exactly zero to the end, if any.
    pub fn zero_from(&self) -> Option<usize> {
        let last_nonzero = self.steps.iter().rposition(|s| !s.zero);
        match last_nonzero {
            None => Some(0),
            Some(i) if i + 1 < self.steps.len() => Some(self.steps[i + 1].k),
            Some(_) => None,
        }
    }
}

/// The exact gain of a controller pole set at `values`.
pub fn exact_gain(
    spec: &Spec,
    sys: &ExactSystem,
    index: usize,
    values: &[(String, Rational)],
) -> Result<QMatrix, SimError> {
    let set = &spec.pole_sets[index];
    let placed =
        place::numeric_poles(set, values, index).map_err(|e| input(Some(&e.key), e.message))?;
    let key = format!("poles[{index}].values");
    match placed {
        NumericPoles::Unavailable(why) => {
            Err(input(Some(&key), format!("pole set `{}`: {why}", set.name)))
        }
        NumericPoles::Polynomial(c) => place::polynomial_gain(sys, &c)
            .map_err(|e| input(Some(&key), format!("pole set `{}`: {e}", set.name))),
        NumericPoles::Poles(p) => super::gains::exact_gain(sys, &p)
            .map_err(|e| input(Some(&key), format!("pole set `{}`: {e}", set.name))),
    }
}

/// Runs the closed loop of `spec`'s pole set `pole_set` for `steps` steps.
pub fn run(
    spec: &Spec,
    values: &[(String, Rational)],
    pole_set: &str,
    x0: &[(String, Rational)],
    steps: usize,
    arith: Arith,
) -> Result<ControlRun, SimError> {
    if spec.synthesis != Synthesis::Controller {
        return Err(input(
            Some("synthesis"),
            "the closed loop u = K x runs controller specs".into(),
        ));
    }
    if steps > super::MAX_STEPS || (arith == Arith::Exact && steps > super::MAX_EXACT_STEPS) {
        return Err(input(
            None,
            format!(
                "--steps {steps}: at most {} ({} in exact arithmetic)",
                super::MAX_STEPS,
                super::MAX_EXACT_STEPS
            ),
        ));
    }
    let index = spec
        .pole_sets
        .iter()
        .position(|p| p.name == pole_set)
        .ok_or_else(|| {
            input(
                None,
                format!(
                    "--poles {pole_set}: no such pole set (the spec has: {})",
                    spec.pole_sets
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?;
    let sys = ExactSystem::for_f64(spec, values).map_err(|e| input(Some(&e.key), e.message))?;
    let gain = exact_gain(spec, &sys, index, values)?;
    let states = spec.state_names();
    let start: Vec<Rational> = states
        .iter()
        .map(|s| {
            x0.iter()
                .chain(&spec.initial)
                .find(|(n, _)| n == s)
                .map(|(_, v)| v.clone())
                .unwrap_or_default()
        })
        .collect();
    let p = spec.m();
    let records = match arith {
        Arith::F64 => iterate::<f64>(&sys, &gain, &start, steps),
        Arith::F32 => iterate::<f32>(&sys, &gain, &start, steps),
        Arith::Exact => iterate::<Rational>(&sys, &gain, &start, steps),
    };
    Ok(ControlRun {
        name: spec.name.clone(),
        pole_set: pole_set.to_string(),
        states,
        inputs: (1..=p).map(|i| format!("u{i}")).collect(),
        gain,
        arith,
        steps: records,
    })
}

/// Steps per state over which `report` and `derive` take a state
/// feedback's peak input (and say whether the state has reached zero): a
/// deadbeat loop is at zero after n steps, and a pole of modulus 0.95
/// decays to 0.6 % in 100 steps (n = 2); exact arithmetic keeps the run
/// in milliseconds for the specs' sizes.
pub const PEAK_STEPS_PER_STATE: usize = 50;

/// The largest |u_i(k)| of the loop x⁺ = (A + B K) x, u = K x from
/// `start` over k = 0..=steps, exact.
#[derive(Clone, Debug, PartialEq)]
pub struct PeakInputs {
    /// Per input: the peak |u_i| and the first k where it is reached.
    pub peaks: Vec<(Rational, usize)>,
    /// The first k from which the state is exactly zero, if within the run.
    pub zero_from: Option<usize>,
    /// max_i |x_i(steps)| (f64, for the message when not zero).
    pub final_state_max: f64,
}

/// [`PeakInputs`] of the loop of `sys` (A, and B as `io`) with gain `gain`.
pub fn peak_inputs(
    sys: &ExactSystem,
    gain: &QMatrix,
    start: &[Rational],
    steps: usize,
) -> PeakInputs {
    let p = gain.len();
    let mut peaks = vec![(Rational::new(), 0usize); p];
    let mut x = start.to_vec();
    let mut zero_from = None;
    for k in 0..=steps {
        let zero = x.iter().all(|v| *v == 0);
        match (zero, zero_from) {
            (true, None) => zero_from = Some(k),
            (false, _) => zero_from = None,
            _ => {}
        }
        let u = arith::mat_vec(gain, &x);
        for (peak, ui) in peaks.iter_mut().zip(&u) {
            let a = ui.clone().abs();
            if a > peak.0 {
                *peak = (a, k);
            }
        }
        if k < steps {
            let ax = arith::mat_vec(&sys.a, &x);
            let bu = arith::mat_vec(&sys.io, &u);
            x = ax.iter().zip(&bu).map(|(p, q)| p.add(q)).collect();
        }
    }
    let final_state_max = x
        .iter()
        .map(|v| crate::linalg::scalar::to_f64_nearest(v).abs())
        .fold(0.0, f64::max);
    PeakInputs {
        peaks,
        zero_from,
        final_state_max,
    }
}

fn iterate<S: Scalar>(
    sys: &ExactSystem,
    gain: &QMatrix,
    start: &[Rational],
    steps: usize,
) -> Vec<ControlStep> {
    let a: arith::Mat<S> = arith::convert(&sys.a);
    let b: arith::Mat<S> = arith::convert(&sys.io);
    let k: arith::Mat<S> = arith::convert(gain);
    let mut x: Vec<S> = start.iter().map(S::from_rational).collect();
    let mut out = Vec::with_capacity(steps + 1);
    for step in 0..=steps {
        let u = arith::mat_vec(&k, &x);
        out.push(ControlStep {
            k: step,
            x: x.iter().map(S::to_f64).collect(),
            u: u.iter().map(S::to_f64).collect(),
            zero: x.iter().all(S::is_zero),
        });
        if step < steps {
            let ax = arith::mat_vec(&a, &x);
            let bu = arith::mat_vec(&b, &u);
            x = ax.iter().zip(&bu).map(|(p, q)| p.add(q)).collect();
        }
    }
    out
}
