//! `polesynth simulate`: the observer run against the model and against
//! the nonlinear spacecraft, in f64, f32 or exact arithmetic.
//!
//! * [`arith`] — the [`Scalar`] trait: one observer recursion for `f64`,
//!   `f32` and exact `rug::Rational`;
//! * [`plant`] — the spec's linear model and the paper's torque-free rigid
//!   body (Euler's equations (4), kinematics (5), RK4);
//! * [`observer`] — the predictor-form observer of docs/design.md;
//! * [`gains`] — exact gains (the decomposition over Q) and `place`'s f64 gains;
//! * [`conditioning`] — gain size, transient peak and noise gain (discrete
//!   Lyapunov equation, solved exactly);
//! * [`plot`] — the paper's figure (|ω̃| per step, log scale) with `plotters`.
//!
//! # One channel per spec
//!
//! A spec is one observer channel (the roll/yaw channel from γ, the pitch
//! channel from ϑ). [`simulate`] takes several channels and runs them side
//! by side on the same time grid: against the linear plant each channel has
//! its own model; against the rigid body all channels observe **one** body,
//! each through its own measurement (`C` applied to the body's values of the
//! channel's states, matched by name).
//!
//! # Any model
//!
//! Nothing here is specific to the paper's channels: every state of every
//! channel is recorded; the initial true state comes from the spec's
//! `[initial]` table or the caller's `x0` (zero otherwise); the estimate
//! starts at zero; known inputs (`B`, `inputs`) drive the plant and the
//! observer alike ([`InputSignal`]). States that two channels share are
//! qualified by the spec's name in the output ([`Trace::state_names`]).
//!
//! # Example
//!
//! ```
//! use polesynth::simulate::{self, Arith, Options, PlantKind};
//! use polesynth::spec::Spec;
//! let spec = Spec::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../specs/pitch.toml"))).unwrap();
//! let ch = simulate::Channel::from_spec(&spec, &[], "deadbeat", &[]).unwrap();
//! let opts = Options { arith: Arith::Exact, plant: PlantKind::Linear, steps: 3, ..Options::default() };
//! let trace = simulate::simulate(&[ch], &opts).unwrap();
//! // Deadbeat in exact arithmetic: the error is exactly zero from step 2 (n = 2).
//! assert!(trace.steps[2..].iter().all(|s| s.error.iter().all(|e| *e == 0.0)));
//! ```

pub mod arith;
pub mod closed_loop;
pub mod conditioning;
pub mod controller;
pub mod gains;
#[cfg(feature = "noise")]
pub mod noise;
pub mod observer;
pub mod plant;
#[cfg(feature = "cli")]
pub mod plot;

pub use arith::Scalar;
pub use plant::{BodyParams, RigidBody};

use crate::linalg::q::QMatrix;
use crate::place::{self, NumericPoles};
use crate::spec::{Spec, Synthesis};
use crate::system::{self, ExactSystem};
use observer::Observer;
use plant::LinearPlant;
use rug::Rational;
use std::fmt;

/// The number type of the observer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arith {
    F64,
    F32,
    Exact,
}

impl Arith {
    pub fn as_str(self) -> &'static str {
        match self {
            Arith::F64 => "f64",
            Arith::F32 => "f32",
            Arith::Exact => "exact",
        }
    }
}

/// What the observer is run against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantKind {
    /// The spec's linear discrete model.
    Linear,
    /// The paper's nonlinear torque-free rigid body.
    Nonlinear,
}

impl PlantKind {
    pub fn as_str(self) -> &'static str {
        match self {
            PlantKind::Linear => "linear",
            PlantKind::Nonlinear => "nonlinear",
        }
    }
}

/// Which gain a floating-point observer uses (exact arithmetic always uses
/// the exact gain).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainSource {
    /// `polesynth place`'s verified f64 gain.
    Place,
    /// The exact gain rounded to nearest.
    Exact,
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct Options {
    pub arith: Arith,
    pub plant: PlantKind,
    /// Observer updates; the trace has `steps + 1` records (k = 0..=steps).
    pub steps: usize,
    pub gain: GainSource,
    /// The rigid body (nonlinear plant only).
    pub body: BodyParams,
    /// Sample period, s (nonlinear plant only).
    pub h: f64,
    /// RK4 substeps per sample (nonlinear plant only).
    pub substeps: usize,
    /// Noise and torques acting on the run (none by default).
    pub disturbances: Disturbances,
}

/// Noise and torques acting on a run; all off by default, as in the
/// paper's runs. One seed gives one realization: every source draws from
/// its own stream ([`noise::Source`]), so runs that differ only in the
/// pole set see exactly the same noise.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Disturbances {
    pub seed: u64,
    /// Add each channel's `[noise]` measurement noise to its outputs.
    pub measurement: bool,
    /// Linear plant: add each channel's `[noise]` process noise,
    /// `x(k+1) = A x(k) + B u(k) + G w(k)`.
    pub process: bool,
    /// Nonlinear plant: white torque about each body axis, N·m 1σ, held
    /// over each sample.
    pub torque_std: [f64; 3],
    /// Nonlinear plant: a constant torque in body axes, N·m.
    pub torque_bias: [f64; 3],
    /// Nonlinear plant: the gravity-gradient torque.
    pub gravity_gradient: bool,
}

impl Disturbances {
    /// Whether the run draws random numbers.
    pub fn draws_noise(&self) -> bool {
        self.measurement || self.process || self.torque_std.iter().any(|s| *s != 0.0)
    }
}

impl Default for Options {
    fn default() -> Self {
        Options {
            arith: Arith::F64,
            plant: PlantKind::Linear,
            steps: 10,
            gain: GainSource::Place,
            body: BodyParams::PAPER,
            h: 0.5,
            substeps: plant::DEFAULT_SUBSTEPS,
            disturbances: Disturbances::default(),
        }
    }
}

/// The known input of a channel over the run: `u(k)` for each update.
#[derive(Clone, Debug, PartialEq)]
pub enum InputSignal {
    /// The same `u` at every step (zero when the spec has no inputs).
    Constant(Vec<Rational>),
    /// `u(k)` for `k = 0, 1, …`, one row per step (at least `steps` rows).
    Sequence(Vec<Vec<Rational>>),
}

impl InputSignal {
    /// `u(k)`; the last row repeats past the end of a sequence.
    pub fn at(&self, k: usize) -> &[Rational] {
        match self {
            InputSignal::Constant(u) => u,
            InputSignal::Sequence(rows) => rows
                .get(k)
                .or_else(|| rows.last())
                .map_or(&[][..], Vec::as_slice),
        }
    }

    /// True when every `u(k)` is zero.
    pub fn is_zero(&self) -> bool {
        match self {
            InputSignal::Constant(u) => u.iter().all(|x| *x == 0),
            InputSignal::Sequence(rows) => rows.iter().flatten().all(|x| *x == 0),
        }
    }
}

/// One observer channel, ready to run.
#[derive(Clone, Debug)]
pub struct Channel {
    /// The spec's name.
    pub name: String,
    pub pole_set: String,
    /// State names (the spec's `states`, or `x1…xn`).
    pub states: Vec<String>,
    /// `A` and `C` at the parameter values, exact.
    pub a: QMatrix,
    pub c: QMatrix,
    /// The known-input matrix `B` (n×p) at the values, when the spec has inputs.
    pub b: Option<QMatrix>,
    /// The input names (empty without `B`).
    pub inputs: Vec<String>,
    /// `u(k)`, applied to the plant and to the observer alike.
    pub input: InputSignal,
    /// The exact gain `L`.
    pub exact_gain: QMatrix,
    /// `place`'s f64 gain `L`.
    pub float_gain: Vec<Vec<f64>>,
    /// Initial true state, exact: the spec's `[initial]`, overridden by
    /// `x0`; zero for states given in neither.
    pub x0: Vec<Rational>,
    /// Which states have an initial value from `[initial]` or `--x0`.
    pub x0_given: Vec<bool>,
    /// Parameter values used.
    pub values: Vec<(String, Rational)>,
    /// The spec's `[noise]` model at the values, when it has one.
    pub noise: Option<crate::tune::NoiseProblem>,
    /// The state feedback u = K x̂ of a closed-loop run
    /// ([`Channel::with_feedback`]); `None` runs the observer open loop,
    /// driven by [`Channel::input`].
    pub feedback: Option<closed_loop::Feedback>,
}

/// Why a channel could not be set up or run. `key` is a spec key (for the
/// line) when the problem is in the spec.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SimError {
    pub key: Option<String>,
    pub message: String,
    /// Bad input (exit 2) or a failed job (exit 1).
    pub bad_input: bool,
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(k) = &self.key {
            write!(f, "key `{k}`: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for SimError {}

fn input(key: Option<&str>, message: String) -> SimError {
    SimError {
        key: key.map(str::to_string),
        message,
        bad_input: true,
    }
}

fn job(message: String) -> SimError {
    SimError {
        key: None,
        message,
        bad_input: false,
    }
}

impl Channel {
    /// The channel of `spec` for pole set `pole_set`, at `values` (all the
    /// spec's parameters and any pole symbols, as from
    /// [`crate::cli::place::numeric_values`]; empty means the spec's
    /// `[values]`), started at the spec's `[initial]` state overridden by
    /// `x0` (state name, exact value); other states start at zero. The
    /// input is zero until [`Channel::with_input`] gives one.
    pub fn from_spec(
        spec: &Spec,
        values: &[(String, Rational)],
        pole_set: &str,
        x0: &[(String, Rational)],
    ) -> Result<Channel, SimError> {
        if spec.synthesis != Synthesis::Observer {
            return Err(input(
                Some("synthesis"),
                "simulate runs observers; this spec is a controller".into(),
            ));
        }
        if spec.emit.estimator == crate::spec::Estimator::Current {
            return Err(input(
                Some("emit.estimator"),
                "simulate runs the predictor form x̂(k+1|k); the current-estimator gain (placed \
                 with C A) does not drive that recurrence, so it is not simulated here \
                 (remove `estimator = \"current\"` to simulate the predictor of the same pole set)"
                    .into(),
            ));
        }
        let values: Vec<(String, Rational)> = if values.is_empty() && !spec.parameters.is_empty() {
            let v = spec
                .numeric_values(&[])
                .map_err(|e| input(Some(&e.key), e.message))?;
            spec.parameters.iter().cloned().zip(v).collect()
        } else {
            values.to_vec()
        };
        let (index, set) = spec
            .pole_sets
            .iter()
            .enumerate()
            .find(|(_, p)| p.name == pole_set)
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
        let sys =
            ExactSystem::for_f64(spec, &values).map_err(|e| input(Some(&e.key), e.message))?;
        let b = match spec.inputs() {
            // Through the discretization (a hold without closed form is
            // computed at the values).
            Some(_) => {
                system::values::discrete_at(spec, &values)
                    .map_err(|e| input(Some(&e.key), e.message))?
                    .1
            }
            None => None,
        };
        let (float_gain, exact_gain) = match place::numeric_poles(set, &values, index)
            .map_err(|e| input(Some(&e.key), e.message))?
        {
            NumericPoles::Poles(poles) => {
                let float_gain = gains::float_gain(&sys, &poles).map_err(|e| match e {
                    place::PlaceError::Recursion(crate::epp::EppError::Poles(e)) => input(
                        Some(&format!("poles[{index}].values")),
                        format!("pole set `{pole_set}`: {e}"),
                    ),
                    e => job(format!(
                        "pole set `{pole_set}`: {}",
                        e.with_states(&spec.state_names())
                    )),
                })?;
                let exact_gain =
                    gains::exact_gain(&sys, &poles).map_err(|e| job(format!("exact gain: {e}")))?;
                (float_gain, exact_gain)
            }
            NumericPoles::Polynomial(coefficients) => {
                if sys.m() != 1 {
                    return Err(input(
                        Some(&format!("poles[{index}].coefficients")),
                        format!(
                            "pole set `{pole_set}`: the characteristic-polynomial form needs a \
                             single output, where the gain is unique; this system has m = {}",
                            sys.m()
                        ),
                    ));
                }
                // The f64 gain is the exact one rounded: `place` does the same
                // for this form.
                let exact_gain = place::polynomial_gain(&sys, &coefficients)
                    .map_err(|e| job(format!("pole set `{pole_set}`: {e}")))?;
                let float_gain = exact_gain
                    .iter()
                    .map(|r| {
                        r.iter()
                            .map(crate::linalg::scalar::to_f64_nearest)
                            .collect()
                    })
                    .collect();
                (float_gain, exact_gain)
            }
            NumericPoles::Unavailable(why) => {
                return Err(input(
                    Some(&format!("poles[{index}]")),
                    format!("pole set `{pole_set}`: {why}"),
                ))
            }
        };
        let states = spec.state_names();
        let mut start = Vec::with_capacity(states.len());
        let mut given = Vec::with_capacity(states.len());
        for s in &states {
            let v = x0
                .iter()
                .chain(&spec.initial)
                .find(|(name, _)| name == s)
                .map(|(_, v)| v.clone());
            given.push(v.is_some());
            start.push(v.unwrap_or_default());
        }
        let inputs: Vec<String> = spec.inputs().map(|i| i.names.clone()).unwrap_or_default();
        let noise = match spec.noise {
            Some(_) => Some(
                crate::tune::NoiseProblem::from_spec(spec, &values).map_err(|e| SimError {
                    key: Some("noise".into()),
                    message: e.to_string(),
                    bad_input: true,
                })?,
            ),
            None => None,
        };
        Ok(Channel {
            name: spec.name.clone(),
            pole_set: pole_set.to_string(),
            states,
            a: sys.a,
            c: sys.io,
            input: InputSignal::Constant(vec![Rational::new(); inputs.len()]),
            b,
            inputs,
            exact_gain,
            float_gain,
            x0: start,
            x0_given: given,
            values,
            noise,
            feedback: None,
        })
    }

    /// The channel with the loop closed through control pole set
    /// `control` of `spec` (its `[[control_poles]]`): u(k) = K x̂(k) drives
    /// the plant and the observer ([`closed_loop`]). The channel's input
    /// must be zero: u is the feedback's.
    pub fn with_feedback(mut self, spec: &Spec, control: &str) -> Result<Channel, SimError> {
        if !self.input.is_zero() {
            return Err(input(
                Some("inputs"),
                format!(
                    "{}: the closed loop computes u = K x̂; a known input (--u, --inputs) \
                     cannot be given with --control",
                    self.name
                ),
            ));
        }
        self.feedback = Some(closed_loop::Feedback::of(spec, &self.values, control)?);
        Ok(self)
    }

    /// The channel driven by `signal` (one value per input name, in
    /// `inputs` order).
    pub fn with_input(mut self, signal: InputSignal) -> Result<Channel, SimError> {
        let p = self.inputs.len();
        let ok = match &signal {
            InputSignal::Constant(u) => u.len() == p,
            InputSignal::Sequence(rows) => !rows.is_empty() && rows.iter().all(|r| r.len() == p),
        };
        if !ok {
            return Err(input(
                Some("inputs"),
                format!(
                    "{}: the input needs {p} value(s) per step ({})",
                    self.name,
                    if p == 0 {
                        "the spec has no `B`".to_string()
                    } else {
                        self.inputs.join(", ")
                    }
                ),
            ));
        }
        self.input = signal;
        Ok(self)
    }

    /// The value of a parameter, if the channel has it.
    pub fn value(&self, name: &str) -> Option<&Rational> {
        self.values.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }
}

/// One record of a run: the states of every channel, concatenated.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    pub k: usize,
    pub truth: Vec<f64>,
    pub estimate: Vec<f64>,
    /// `truth − estimate`, computed exactly from the two values held (so an
    /// exact run's zero is a true zero), then rounded.
    pub error: Vec<f64>,
    /// The input u(k) = K x̂(k) of a closed-loop channel (empty for open
    /// loops), in input order, channels concatenated.
    pub u: Vec<f64>,
}

/// A run: channels and their records.
#[derive(Clone, Debug)]
pub struct Trace {
    pub arith: Arith,
    pub plant: PlantKind,
    /// `(channel name, pole set, state names)`.
    pub channels: Vec<(String, String, Vec<String>)>,
    pub steps: Vec<Step>,
}

impl Trace {
    /// All state names, in column order. A state name that two channels
    /// share is qualified by its spec's name (`pitch.theta`); the others
    /// are shown as the spec names them.
    pub fn state_names(&self) -> Vec<String> {
        let bare: Vec<&str> = self
            .channels
            .iter()
            .flat_map(|(_, _, s)| s.iter().map(String::as_str))
            .collect();
        self.channels
            .iter()
            .flat_map(|(name, _, states)| {
                let bare = &bare;
                states.iter().map(move |s| {
                    if bare.iter().filter(|b| **b == s.as_str()).count() > 1 {
                        format!("{name}.{s}")
                    } else {
                        s.clone()
                    }
                })
            })
            .collect()
    }

    /// Column of a state by name.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.state_names().iter().position(|s| s == name)
    }
}

/// The largest number of steps [`simulate`] accepts (the exact plant's
/// numbers grow by tens of bits per step).
pub const MAX_STEPS: usize = 100_000;

/// The largest number of steps in exact arithmetic: the numbers of the
/// exact plant and observer grow by the bits of A's entries every step, so
/// the cost is quadratic (measured, release build, both channels: 500 steps
/// 0.8 s, 2000 steps 21 s).
pub const MAX_EXACT_STEPS: usize = 2000;

/// Runs the channels.
pub fn simulate(channels: &[Channel], opts: &Options) -> Result<Trace, SimError> {
    if opts.steps > MAX_STEPS {
        return Err(input(
            None,
            format!("--steps {}: at most {MAX_STEPS}", opts.steps),
        ));
    }
    if opts.arith == Arith::Exact && opts.steps > MAX_EXACT_STEPS {
        return Err(input(
            None,
            format!(
                "--steps {}: at most {MAX_EXACT_STEPS} in exact arithmetic (its numbers grow every step)",
                opts.steps
            ),
        ));
    }
    for (i, ch) in channels.iter().enumerate() {
        if let Some(other) = channels[..i].iter().find(|o| o.name == ch.name) {
            if other.states.iter().any(|s| ch.states.contains(s)) {
                return Err(input(
                    Some("name"),
                    format!(
                        "two channels are named `{}` and share state names: their columns \
                         could not be told apart; give the specs distinct names",
                        ch.name
                    ),
                ));
            }
        }
    }
    if opts.plant == PlantKind::Nonlinear {
        for ch in channels {
            for s in &ch.states {
                if !plant::BODY_STATES.contains(&s.as_str()) {
                    return Err(input(
                        Some("states"),
                        format!(
                            "--plant nonlinear: the rigid body has no state `{s}` (it has {})",
                            plant::BODY_STATES.join(", ")
                        ),
                    ));
                }
            }
            if !ch.input.is_zero() || ch.feedback.is_some() {
                return Err(input(
                    Some("inputs"),
                    format!(
                        "--plant nonlinear: the rigid body is torque-free; {}'s inputs act only \
                         on the linear plant",
                        ch.name
                    ),
                ));
            }
        }
    }
    check_disturbances(channels, opts)?;
    let per_channel: Vec<Vec<Step>> = match opts.arith {
        Arith::F64 => run_all::<f64>(channels, opts),
        Arith::F32 => run_all::<f32>(channels, opts),
        Arith::Exact => run_all::<Rational>(channels, opts),
    };
    // Concatenate the channels' columns per step.
    let steps = (0..=opts.steps)
        .map(|k| {
            let mut s = Step {
                k,
                truth: Vec::new(),
                estimate: Vec::new(),
                error: Vec::new(),
                u: Vec::new(),
            };
            for ch in &per_channel {
                s.truth.extend_from_slice(&ch[k].truth);
                s.estimate.extend_from_slice(&ch[k].estimate);
                s.error.extend_from_slice(&ch[k].error);
                s.u.extend_from_slice(&ch[k].u);
            }
            s
        })
        .collect();
    Ok(Trace {
        arith: opts.arith,
        plant: opts.plant,
        channels: channels
            .iter()
            .map(|c| (c.name.clone(), c.pole_set.clone(), c.states.clone()))
            .collect(),
        steps,
    })
}

/// The disturbances must fit the plant and the channels' noise models.
fn check_disturbances(channels: &[Channel], opts: &Options) -> Result<(), SimError> {
    let d = &opts.disturbances;
    if d.draws_noise() && !cfg!(feature = "noise") {
        return Err(job(
            "noise runs need polesynth built with the `noise` feature (the command line has it)"
                .into(),
        ));
    }
    let bad_torque = d
        .torque_std
        .iter()
        .chain(&d.torque_bias)
        .any(|t| !t.is_finite())
        || d.torque_std.iter().any(|s| *s < 0.0);
    if bad_torque {
        return Err(input(
            None,
            "torques must be finite and their σ non-negative".into(),
        ));
    }
    let torques =
        d.gravity_gradient || d.torque_std.iter().chain(&d.torque_bias).any(|t| *t != 0.0);
    if torques && opts.plant != PlantKind::Nonlinear {
        return Err(input(
            None,
            "torques (--torque-noise, --disturbance, --gravity-gradient) act on the nonlinear \
             rigid body; on the linear plant use --process-noise (the spec's [noise] table)"
                .into(),
        ));
    }
    if d.process && opts.plant != PlantKind::Linear {
        return Err(input(
            None,
            "--process-noise enters through the spec's process_input, on the linear plant; \
             the rigid body takes --torque-noise"
                .into(),
        ));
    }
    if d.process {
        if let Some(ch) = channels
            .iter()
            .find(|c| c.noise.as_ref().is_some_and(|n| n.van_loan))
        {
            return Err(input(
                Some("noise"),
                format!(
                    "{}: --process-noise on a continuous model discretized by \"zoh\" or \
                     \"tustin\": its [noise].process is a spectral density whose per-step \
                     covariance (Van Loan, as `tune` uses) is not sampled by simulate yet; \
                     use --measurement-noise, or a discrete model",
                    ch.name
                ),
            ));
        }
    }
    if d.measurement || d.process {
        if let Some(ch) = channels.iter().find(|c| c.noise.is_none()) {
            return Err(input(
                Some("noise"),
                format!(
                    "{}: --measurement-noise and --process-noise draw from the spec's [noise] \
                     table, which this spec does not have",
                    ch.name
                ),
            ));
        }
    }
    Ok(())
}

/// The random draws of a run (module [`noise`]; zero where a source is off).
struct Draws {
    #[cfg(feature = "noise")]
    measurement: Vec<Option<noise::Channels>>,
    #[cfg(feature = "noise")]
    process: Vec<Option<noise::Channels>>,
    #[cfg(feature = "noise")]
    torque: Option<noise::Channels>,
    outputs: Vec<usize>,
}

impl Draws {
    fn new(channels: &[Channel], d: &Disturbances) -> Draws {
        let outputs = channels.iter().map(|c| c.c.len()).collect();
        #[cfg(feature = "noise")]
        {
            let stds = |v: &[Rational]| -> Vec<f64> {
                v.iter()
                    .map(crate::linalg::scalar::to_f64_nearest)
                    .collect()
            };
            let measurement = channels
                .iter()
                .enumerate()
                .map(|(ci, c)| {
                    let n = c.noise.as_ref().filter(|_| d.measurement)?;
                    Some(noise::Channels::new(
                        d.seed,
                        &stds(&n.measurement_std),
                        |i| noise::Source::Measurement {
                            channel: ci,
                            output: i,
                        },
                    ))
                })
                .collect();
            let process = channels
                .iter()
                .enumerate()
                .map(|(ci, c)| {
                    let n = c.noise.as_ref().filter(|_| d.process)?;
                    Some(noise::Channels::new(d.seed, &stds(&n.process_std), |i| {
                        noise::Source::Process {
                            channel: ci,
                            input: i,
                        }
                    }))
                })
                .collect();
            let torque = d
                .torque_std
                .iter()
                .any(|s| *s != 0.0)
                .then(|| noise::Channels::new(d.seed, &d.torque_std, noise::Source::Torque));
            Draws {
                measurement,
                process,
                torque,
                outputs,
            }
        }
        #[cfg(not(feature = "noise"))]
        {
            let _ = d;
            Draws { outputs }
        }
    }

    /// Channel `ci`'s measurement noise for one sample.
    fn measurement(&mut self, ci: usize) -> Vec<f64> {
        #[cfg(feature = "noise")]
        if let Some(c) = &mut self.measurement[ci] {
            return c.draw();
        }
        vec![0.0; self.outputs[ci]]
    }

    /// Channel `ci`'s process noise `w(k)`, or `None` when off.
    fn process(&mut self, ci: usize) -> Option<Vec<f64>> {
        #[cfg(feature = "noise")]
        if let Some(c) = &mut self.process[ci] {
            return Some(c.draw());
        }
        let _ = ci;
        None
    }

    /// The white torque for one sample.
    fn torque(&mut self) -> [f64; 3] {
        #[cfg(feature = "noise")]
        if let Some(c) = &mut self.torque {
            let t = c.draw();
            return [t[0], t[1], t[2]];
        }
        [0.0; 3]
    }
}

/// `v + e` for a measurement `v` and its noise `e` (exact in the scalar's
/// own arithmetic where it is exact).
fn noisy<S: Scalar>(v: &S, e: f64) -> S {
    if e == 0.0 {
        v.clone()
    } else {
        v.add(&S::from_f64(e))
    }
}

fn gain_in<S: Scalar>(ch: &Channel, src: GainSource) -> arith::Mat<S> {
    if S::EXACT || src == GainSource::Exact {
        arith::convert(&ch.exact_gain)
    } else {
        ch.float_gain
            .iter()
            .map(|r| r.iter().map(|&x| S::from_f64(x)).collect())
            .collect()
    }
}

fn record<S: Scalar, T: Scalar>(k: usize, truth: &[T], est: &[S]) -> Step {
    let error = truth
        .iter()
        .zip(est)
        .map(|(t, e)| {
            let (tf, ef) = (t.to_f64(), e.to_f64());
            if tf.is_finite() && ef.is_finite() {
                crate::linalg::scalar::to_f64_nearest(&(t.to_rational() - e.to_rational()))
            } else {
                // An overflowed float estimate: its error is not a number.
                tf - ef
            }
        })
        .collect();
    Step {
        k,
        truth: truth.iter().map(Scalar::to_f64).collect(),
        estimate: est.iter().map(Scalar::to_f64).collect(),
        error,
        u: Vec::new(),
    }
}

fn run_all<S: Scalar>(channels: &[Channel], opts: &Options) -> Vec<Vec<Step>> {
    let mut observers: Vec<Observer<S>> = channels
        .iter()
        .map(|ch| {
            Observer::new(
                arith::convert(&ch.a),
                arith::convert(&ch.c),
                gain_in(ch, opts.gain),
            )
            .with_inputs(ch.b.as_deref().map(arith::convert))
        })
        .collect();
    let mut out: Vec<Vec<Step>> = vec![Vec::with_capacity(opts.steps + 1); channels.len()];
    let mut draws = Draws::new(channels, &opts.disturbances);
    match opts.plant {
        PlantKind::Linear => {
            // The truth is exact for an exact observer and f64 otherwise: its
            // own round-off (1e-16 relative, no large gain to amplify it) is
            // far below every effect shown.
            if S::EXACT {
                run_linear::<S, Rational>(
                    channels,
                    &mut observers,
                    &mut out,
                    opts.steps,
                    &mut draws,
                );
            } else {
                run_linear::<S, f64>(channels, &mut observers, &mut out, opts.steps, &mut draws);
            }
        }
        PlantKind::Nonlinear => {
            // The body starts where the first channel observing each of its
            // states says; states no channel observes start at zero.
            let x0 = |name: &str| {
                channels
                    .iter()
                    .find_map(|c| {
                        c.states
                            .iter()
                            .position(|s| s == name)
                            .map(|i| c.x0[i].to_f64())
                    })
                    .unwrap_or(0.0)
            };
            let mut body = RigidBody::from_paper_states(
                opts.body,
                x0("gamma"),
                x0("omega_x"),
                x0("psi"),
                x0("omega_y"),
                x0("theta"),
                x0("theta_dot"),
            );
            body.substeps = opts.substeps;
            body.gravity_gradient = opts.disturbances.gravity_gradient;
            for k in 0..=opts.steps {
                for (ci, ch) in channels.iter().enumerate() {
                    let truth: Vec<f64> = ch
                        .states
                        .iter()
                        .map(|s| body.state_by_name(s).unwrap_or(0.0))
                        .collect();
                    out[ci].push(record(k, &truth, &observers[ci].x));
                    if k < opts.steps {
                        let c: arith::Mat<f64> = arith::convert(&ch.c);
                        let e = draws.measurement(ci);
                        let y: Vec<S> = arith::mat_vec(&c, &truth)
                            .iter()
                            .zip(&e)
                            .map(|(&v, &e)| S::from_f64(v + e))
                            .collect();
                        observers[ci].step(&y, &[]);
                    }
                }
                if k < opts.steps {
                    let white = draws.torque();
                    for (t, (b, w)) in body
                        .torque
                        .iter_mut()
                        .zip(opts.disturbances.torque_bias.iter().zip(white))
                    {
                        *t = b + w;
                    }
                    body.advance(opts.h);
                }
            }
        }
    }
    out
}

fn run_linear<S: Scalar, T: Scalar>(
    channels: &[Channel],
    observers: &mut [Observer<S>],
    out: &mut [Vec<Step>],
    steps: usize,
    draws: &mut Draws,
) {
    for (ci, ch) in channels.iter().enumerate() {
        let mut plant: LinearPlant<T> =
            LinearPlant::new(&ch.a, &ch.c, &ch.x0).with_inputs(ch.b.as_deref());
        let g: Option<arith::Mat<T>> = ch.noise.as_ref().map(|n| arith::convert(&n.g));
        // u = K x̂ in the observer's arithmetic (K rounded to nearest in a
        // float run), applied to the plant as computed.
        let k_gain: Option<arith::Mat<S>> =
            ch.feedback.as_ref().map(|f| arith::convert(&f.exact_gain));
        let obs = &mut observers[ci];
        for k in 0..=steps {
            let u: Vec<S> = match &k_gain {
                Some(gain) => arith::mat_vec(gain, &obs.x),
                None => ch.input.at(k).iter().map(S::from_rational).collect(),
            };
            let mut rec = record(k, &plant.x, &obs.x);
            if k_gain.is_some() {
                rec.u = u.iter().map(S::to_f64).collect();
            }
            out[ci].push(rec);
            if k < steps {
                let e = draws.measurement(ci);
                let y: Vec<S> = plant
                    .output()
                    .iter()
                    .zip(&e)
                    .map(|(v, &e)| noisy(&S::from_rational(&v.to_rational()), e))
                    .collect();
                // The plant takes u as computed: exactly in an exact run,
                // as the observer's float (an overflow included) otherwise.
                let u_plant: Vec<T> = u
                    .iter()
                    .map(|x| {
                        if T::EXACT {
                            T::from_rational(&x.to_rational())
                        } else {
                            T::from_f64(x.to_f64())
                        }
                    })
                    .collect();
                obs.step(&y, &u);
                plant.step(&u_plant);
                if let (Some(w), Some(g)) = (draws.process(ci), &g) {
                    let w: Vec<T> = w.iter().map(|&x| T::from_f64(x)).collect();
                    for (x, d) in plant.x.iter_mut().zip(arith::mat_vec(g, &w)) {
                        *x = x.add(&d);
                    }
                }
            }
        }
    }
}

/// The conditioning report of a channel's design (exact gain), see
/// [`conditioning`]; `None` above [`conditioning::MAX_STATES`] states.
pub fn conditioning(ch: &Channel) -> Option<conditioning::Conditioning> {
    (ch.states.len() <= conditioning::MAX_STATES)
        .then(|| conditioning::analyze(&ch.a, &ch.c, &ch.exact_gain))
}
