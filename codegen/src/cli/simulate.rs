//! `polesynth simulate SPEC… [--plant linear|nonlinear] [--arith f64|f32|exact]
//! [--steps N] [--poles NAME] [--csv FILE] [--plot FILE.svg|.png] [--json]`.
//!
//! Each spec is one observer channel; several specs run side by side (the
//! paper's roll/yaw and pitch channels: `polesynth simulate
//! specs/roll_yaw.toml specs/pitch.toml`). Against `--plant nonlinear` they
//! observe one rigid body. See [`crate::simulate`].

use super::{parse_assignments, CliError};
use crate::simulate::closed_loop::Separation;
use crate::simulate::conditioning::{self, Conditioning, MeasurementNoise};
use crate::simulate::{
    self, plot, Arith, BodyParams, Channel, Disturbances, GainSource, Options, PlantKind, SimError,
    Trace,
};
use crate::spec::Spec;
use rug::Rational;
use serde_json::{json, Map, Value};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `polesynth simulate`.
#[derive(clap::Args, Clone, Debug)]
pub struct SimulateArgs {
    /// Spec files, one observer channel each (e.g. specs/roll_yaw.toml specs/pitch.toml).
    #[arg(required = true)]
    pub specs: Vec<PathBuf>,
    /// The plant: the spec's linear model, or the paper's nonlinear rigid body.
    #[arg(long, value_enum, default_value = "linear")]
    pub plant: PlantArg,
    /// The observer's arithmetic.
    #[arg(long, value_enum, default_value = "f64")]
    pub arith: ArithArg,
    /// Observer updates (the table shows k = 0..=N).
    #[arg(long, default_value_t = 10, value_name = "N")]
    pub steps: usize,
    /// The pole set of every spec.
    #[arg(long = "poles", value_name = "NAME", default_value = "deadbeat")]
    pub poles: String,
    /// Gain of a floating-point observer: `place`'s f64 gain, or the exact gain rounded.
    #[arg(long, value_enum, default_value = "place")]
    pub gain: GainArg,
    /// Override a parameter or give a pole symbol's value (NAME=VALUE), in
    /// whichever spec has NAME.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    pub set: Vec<String>,
    /// Initial true state by name (NAME=VALUE, exact decimal; NAME may be
    /// qualified, SPEC.STATE); default the spec's [initial], else 0.
    #[arg(long = "x0", value_name = "NAME=VALUE")]
    pub x0: Vec<String>,
    /// A constant known input (NAME=VALUE, NAME from the spec's `inputs`,
    /// optionally SPEC.NAME); inputs not given are 0.
    #[arg(long = "u", value_name = "NAME=VALUE")]
    pub u: Vec<String>,
    /// Known inputs per step from a CSV file: a header row naming inputs
    /// (NAME or SPEC.NAME), then row k holds u(k); the last row holds for
    /// later steps. Inputs without a column are 0 (or their --u value).
    #[arg(long = "inputs", value_name = "FILE.csv")]
    pub inputs: Option<PathBuf>,
    /// The states shown in the table and the plot (comma-separated, as
    /// the table names them); default every state.
    #[arg(long = "states", value_name = "NAMES", value_delimiter = ',')]
    pub states: Vec<String>,
    /// Measurement noise σ, in the outputs' units, for the conditioning
    /// report [default: the largest std of each spec's `[noise]
    /// measurement`, or σ = 1 without one].
    #[arg(long, value_name = "SIGMA")]
    pub noise: Option<f64>,
    /// RK4 substeps per sample for the nonlinear plant.
    #[arg(long, value_name = "N", default_value_t = simulate::plant::DEFAULT_SUBSTEPS)]
    pub substeps: usize,
    /// Write every step (true, estimate, error of each state) as CSV.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Draw the paper's figure for f64, f32 and exact arithmetic (.svg or .png;
    /// the exact curve only up to 2000 steps).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Print JSON: {"steps": [{"k", "true", "estimate", "error"}, …], …}.
    #[arg(long)]
    pub json: bool,
    /// Add the spec's [noise] measurement noise to every output.
    #[arg(long)]
    pub measurement_noise: bool,
    /// Linear plant: add the spec's [noise] process noise through its
    /// process_input, x(k+1) = A x + B u + G w.
    #[arg(long)]
    pub process_noise: bool,
    /// Nonlinear plant: white torque about each body axis, N·m 1σ, held
    /// over each sample.
    #[arg(long, value_name = "SIGMA", default_value_t = 0.0)]
    pub torque_noise: f64,
    /// Nonlinear plant: a constant torque in body axes, N·m.
    #[arg(long, value_name = "MX,MY,MZ", value_delimiter = ',')]
    pub disturbance: Vec<f64>,
    /// Nonlinear plant: the gravity-gradient torque 3Ω² e × (J e).
    #[arg(long)]
    pub gravity_gradient: bool,
    /// Seed of the noise realization (one realization per seed).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub seed: u64,
    /// Close the loop with this `[[control_poles]]` set of each spec that
    /// has it: u = K x̂ drives plant and observer, and the closed-loop
    /// spectrum is checked exactly to be the union of the two sets.
    #[arg(long, value_name = "NAME")]
    pub control: Option<String>,
    /// Run these pole sets of one spec under the same noise realization and
    /// compare their errors (table; with --plot, one curve per set).
    #[arg(long, value_name = "SETS", value_delimiter = ',', conflicts_with_all = ["json", "csv"])]
    pub compare: Vec<String>,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantArg {
    Linear,
    Nonlinear,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArithArg {
    F64,
    F32,
    Exact,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum GainArg {
    Place,
    Exact,
}

fn sim_error(spec: &Spec, e: SimError) -> CliError {
    let file = spec.path.display();
    let line = e
        .key
        .as_deref()
        .and_then(|k| {
            spec.line_of(k)
                .or_else(|| spec.line_of(k.split(['[', '.']).next().unwrap_or(k)))
        })
        .map(|l| format!(":{l}"))
        .unwrap_or_default();
    let msg = format!("{file}{line}: {e}");
    if e.bad_input {
        CliError::input(msg)
    } else {
        CliError::job(msg)
    }
}

/// The names a spec accepts in `--set`.
fn settable(spec: &Spec) -> Vec<String> {
    let mut names = spec.parameters.clone();
    for p in &spec.pole_sets {
        names.extend(crate::derive::pole_symbols(p));
    }
    names
}

/// Whether `name` (bare, or qualified `SPEC.NAME`) refers to `own` of `spec`.
fn refers_to(name: &str, spec: &Spec, own: &str) -> bool {
    match name.split_once('.') {
        Some((sp, n)) => sp == spec.name && n == own,
        None => name == own,
    }
}

/// Exact values from NAME=VALUE assignments, for `flag`.
fn exact_assignments(list: &[String], flag: &str) -> Result<Vec<(String, Rational)>, CliError> {
    parse_assignments(list)
        .map_err(|_| CliError::input(format!("{flag}: expected NAME=VALUE, e.g. {flag} x1=0.1")))?
        .into_iter()
        .map(|(k, v)| {
            crate::spec::parse_constant(&v)
                .map(|q| (k.clone(), q))
                .map_err(|e| CliError::input(format!("{flag} {k}={v}: {e}")))
        })
        .collect()
}

/// The input CSV: a header of input names, then one row of exact values
/// per step.
fn read_inputs(path: &Path) -> Result<(Vec<String>, Vec<Vec<Rational>>), CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::input(format!("--inputs {}: cannot read: {e}", path.display())))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(CliError::input(format!(
            "--inputs {}: empty file; the first row names the inputs",
            path.display()
        )));
    };
    let names: Vec<String> = header.split(',').map(|h| h.trim().to_string()).collect();
    let mut rows = Vec::new();
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != names.len() {
            return Err(CliError::input(format!(
                "{}:{}: {} values but the header names {} inputs",
                path.display(),
                i + 1,
                cells.len(),
                names.len()
            )));
        }
        let row = cells
            .iter()
            .zip(&names)
            .map(|(c, n)| {
                crate::spec::parse_constant(c).map_err(|e| {
                    CliError::input(format!("{}:{}: input `{n}`: {e}", path.display(), i + 1))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(CliError::input(format!(
            "--inputs {}: no rows after the header",
            path.display()
        )));
    }
    Ok((names, rows))
}

/// The channels and run options the arguments describe.
pub fn setup(args: &SimulateArgs) -> Result<(Vec<Spec>, Vec<Channel>, Options), CliError> {
    if args.steps == 0 {
        return Err(CliError::input("--steps 0: give at least one step"));
    }
    if args.steps > simulate::MAX_STEPS {
        return Err(CliError::input(format!(
            "--steps {}: at most {}",
            args.steps,
            simulate::MAX_STEPS
        )));
    }
    if let Some(sigma) = args.noise.filter(|s| !(s.is_finite() && *s >= 0.0)) {
        return Err(CliError::input(format!(
            "--noise {sigma}: σ must be finite and ≥ 0"
        )));
    }
    if args.substeps == 0 || args.substeps > 100_000 {
        return Err(CliError::input(format!(
            "--substeps {}: give 1 to 100000",
            args.substeps
        )));
    }
    if let Some(p) = &args.plot {
        if plot::Format::of(p).is_none() {
            return Err(CliError::input(format!(
                "--plot {}: the file must end in .svg or .png",
                p.display()
            )));
        }
    }
    let sets = parse_assignments(&args.set)?;
    let x0 = exact_assignments(&args.x0, "--x0")?;
    let u_const = exact_assignments(&args.u, "--u")?;
    let u_file = args.inputs.as_deref().map(read_inputs).transpose()?;
    let specs: Vec<Spec> = args
        .specs
        .iter()
        .map(|p| Spec::load(p))
        .collect::<Result<_, _>>()?;
    for (name, _) in &sets {
        if !specs.iter().any(|s| settable(s).contains(name)) {
            return Err(CliError::input(format!(
                "--set {name}=…: `{name}` is neither a parameter nor a pole symbol of any spec given"
            )));
        }
    }
    for (name, _) in &x0 {
        if !specs
            .iter()
            .any(|s| s.state_names().iter().any(|st| refers_to(name, s, st)))
        {
            return Err(CliError::input(format!(
                "--x0 {name}=…: no spec given has a state `{name}`"
            )));
        }
    }
    let input_names = |s: &Spec| s.inputs().map(|i| i.names.clone()).unwrap_or_default();
    let file_names: Vec<String> = u_file.as_ref().map(|f| f.0.clone()).unwrap_or_default();
    for (flag, name) in u_const
        .iter()
        .map(|(n, _)| ("--u", n))
        .chain(file_names.iter().map(|n| ("--inputs", n)))
    {
        if !specs
            .iter()
            .any(|s| input_names(s).iter().any(|i| refers_to(name, s, i)))
        {
            return Err(CliError::input(format!(
                "{flag}: no spec given has an input `{name}` (inputs are named by `inputs` and \
                 need `B` in [system])"
            )));
        }
    }
    let mut channels = Vec::new();
    for spec in &specs {
        let mine: Vec<String> = args
            .set
            .iter()
            .zip(&sets)
            .filter(|(_, (n, _))| settable(spec).contains(n))
            .map(|(raw, _)| raw.clone())
            .collect();
        let values = super::place::numeric_values(spec, &mine)?;
        let x0_mine: Vec<(String, Rational)> = spec
            .state_names()
            .into_iter()
            .filter_map(|st| {
                x0.iter()
                    .rev()
                    .find(|(n, _)| refers_to(n, spec, &st))
                    .map(|(_, v)| (st, v.clone()))
            })
            .collect();
        let ch = Channel::from_spec(spec, &values, &args.poles, &x0_mine)
            .map_err(|e| sim_error(spec, e))?;
        let names = input_names(spec);
        let constant: Vec<Rational> = names
            .iter()
            .map(|i| {
                u_const
                    .iter()
                    .rev()
                    .find(|(n, _)| refers_to(n, spec, i))
                    .map(|(_, v)| v.clone())
                    .unwrap_or_default()
            })
            .collect();
        let signal = match &u_file {
            Some((header, rows))
                if names
                    .iter()
                    .any(|i| header.iter().any(|h| refers_to(h, spec, i))) =>
            {
                let cols: Vec<Option<usize>> = names
                    .iter()
                    .map(|i| header.iter().position(|h| refers_to(h, spec, i)))
                    .collect();
                simulate::InputSignal::Sequence(
                    rows.iter()
                        .map(|row| {
                            cols.iter()
                                .zip(&constant)
                                .map(|(c, k)| c.map_or_else(|| k.clone(), |c| row[c].clone()))
                                .collect()
                        })
                        .collect(),
                )
            }
            _ => simulate::InputSignal::Constant(constant),
        };
        let mut ch = ch.with_input(signal).map_err(|e| sim_error(spec, e))?;
        if let Some(control) = args.control.as_deref() {
            if !spec.control_poles.is_empty() {
                ch = ch
                    .with_feedback(spec, control)
                    .map_err(|e| sim_error(spec, e))?;
            }
        }
        channels.push(ch);
    }
    if let Some(control) = &args.control {
        if channels.iter().all(|c| c.feedback.is_none()) {
            return Err(CliError::input(format!(
                "--control {control}: no spec of the run has [[control_poles]] (an observer \
                 spec with `B` may add them)"
            )));
        }
    }
    let plant = match args.plant {
        PlantArg::Linear => PlantKind::Linear,
        PlantArg::Nonlinear => PlantKind::Nonlinear,
    };
    let mut opts = Options {
        arith: match args.arith {
            ArithArg::F64 => Arith::F64,
            ArithArg::F32 => Arith::F32,
            ArithArg::Exact => Arith::Exact,
        },
        plant,
        steps: args.steps,
        gain: match args.gain {
            GainArg::Place => GainSource::Place,
            GainArg::Exact => GainSource::Exact,
        },
        substeps: args.substeps,
        ..Options::default()
    };
    opts.disturbances = Disturbances {
        seed: args.seed,
        measurement: args.measurement_noise,
        process: args.process_noise,
        torque_std: [args.torque_noise; 3],
        torque_bias: match args.disturbance.as_slice() {
            [] => [0.0; 3],
            [x, y, z] => [*x, *y, *z],
            _ => {
                return Err(CliError::input(
                    "--disturbance: give three torques MX,MY,MZ (N·m, body axes)",
                ))
            }
        },
        gravity_gradient: args.gravity_gradient,
    };
    if plant == PlantKind::Nonlinear {
        // RK4 work bound: 1e8 substeps is about a minute in release.
        if args.steps.saturating_mul(args.substeps) > 100_000_000 {
            return Err(CliError::input(format!(
                "--steps {} × --substeps {}: at most 1e8 RK4 substeps in one run",
                args.steps, args.substeps
            )));
        }
        let (body, h) = body_from(&specs, &channels)?;
        opts.body = body;
        opts.h = h;
    }
    Ok((specs, channels, opts))
}

/// The rigid body's parameters: the first spec with all of Jx, Jy, Jz,
/// Omega gives them (else the paper's inertias and Ω = 0.00113 rad/s); the
/// sample period is the parameter `h`, which the specs must agree on.
fn body_from(specs: &[Spec], channels: &[Channel]) -> Result<(BodyParams, f64), CliError> {
    let mut body = BodyParams::PAPER;
    if let Some(ch) = channels.iter().find(|c| {
        ["Jx", "Jy", "Jz", "Omega"]
            .iter()
            .all(|n| c.value(n).is_some())
    }) {
        let v = |n: &str| {
            ch.value(n)
                .map(crate::linalg::scalar::to_f64_nearest)
                .unwrap_or(0.0)
        };
        body = BodyParams {
            jx: v("Jx"),
            jy: v("Jy"),
            jz: v("Jz"),
            omega: v("Omega"),
        };
    }
    let mut h: Option<(f64, &Path)> = None;
    for (spec, ch) in specs.iter().zip(channels) {
        match ch.value("h") {
            None => {
                return Err(CliError::input(format!(
                    "{}: key `parameters`: --plant nonlinear needs the sample period as a parameter `h`",
                    spec.path.display()
                )))
            }
            Some(v) => {
                let v = crate::linalg::scalar::to_f64_nearest(v);
                if let Some((h0, p0)) = h {
                    if h0 != v {
                        return Err(CliError::input(format!(
                            "{}: key `values.h`: h = {v} but {} has h = {h0}; the channels share one clock",
                            spec.path.display(),
                            p0.display()
                        )));
                    }
                }
                if v.is_nan() || v <= 0.0 {
                    return Err(CliError::input(format!(
                        "{}: key `values.h`: the sample period must be positive",
                        spec.path.display()
                    )));
                }
                h = Some((v, &spec.path));
            }
        }
    }
    Ok((body, h.map_or(0.5, |x| x.0)))
}

pub fn run(args: &SimulateArgs, out: &mut String) -> Result<(), CliError> {
    let specs: Vec<Spec> = args
        .specs
        .iter()
        .map(|p| Spec::load(p))
        .collect::<Result<_, _>>()?;
    if let Some(spec) = specs
        .iter()
        .find(|s| s.synthesis == crate::spec::Synthesis::Controller)
    {
        if !args.compare.is_empty() {
            return Err(CliError::input(format!(
                "{}: --compare runs observer pole sets; a controller spec runs one set's closed loop",
                spec.path.display()
            )));
        }
        let x0 = exact_assignments(&args.x0, "--x0")?;
        return run_controller(args, &specs, spec, &x0, out);
    }
    if !args.compare.is_empty() {
        return compare(args, out);
    }
    let (specs, channels, opts) = setup(args)?;
    let trace = simulate::simulate(&channels, &opts).map_err(|e| sim_error(&specs[0], e))?;
    let separations = separations(&specs, &channels)?;
    let all = trace.state_names();
    let shown: Vec<String> = if args.states.is_empty() {
        all.clone()
    } else {
        for s in &args.states {
            if !all.contains(s) {
                return Err(CliError::input(format!(
                    "--states {s}: no such state (the run has {})",
                    all.join(", ")
                )));
            }
        }
        args.states.clone()
    };
    let reports: Vec<Option<Conditioning>> = channels.iter().map(simulate::conditioning).collect();
    if let Some(path) = &args.csv {
        crate::atomic_file::write(path, &csv(&trace))
            .map_err(|e| CliError::job(format!("{}: cannot write: {e}", path.display())))?;
    }
    if let Some(path) = &args.plot {
        let mut runs = Vec::new();
        for arith in [Arith::F64, Arith::F32, Arith::Exact] {
            if arith == Arith::Exact && opts.steps > simulate::MAX_EXACT_STEPS {
                continue; // named in the title below
            }
            let o = Options {
                arith,
                ..opts.clone()
            };
            let t = simulate::simulate(&channels, &o).map_err(|e| sim_error(&specs[0], e))?;
            runs.push((arith.as_str().to_string(), t));
        }
        let refs: Vec<(String, &Trace)> = runs.iter().map(|(l, t)| (l.clone(), t)).collect();
        let title = format!(
            "{} — {} pole set, {} plant: |x − estimate| per step",
            channels
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(" + "),
            args.poles,
            opts.plant.as_str()
        ) + if opts.steps > simulate::MAX_EXACT_STEPS {
            " (no exact curve beyond 2000 steps)"
        } else {
            ""
        };
        plot::write_figure(path, &title, &refs, &shown).map_err(CliError::job)?;
    }
    if args.json {
        write_json(&trace, &channels, &reports, &separations, args.noise, out);
    } else {
        write_table(&specs, &channels, &trace, &opts, &shown, out);
        for (ch, sep) in channels.iter().zip(&separations) {
            if let (Some(fb), Some(sep)) = (&ch.feedback, sep) {
                write_separation(ch, fb, sep, out);
            }
        }
        if opts.arith != Arith::Exact && opts.plant == PlantKind::Linear {
            for (ch, rep) in channels.iter().zip(&reports) {
                if let Some(k) = rep.as_ref().and_then(|r| r.nilpotent_at) {
                    let _ = writeln!(
                        out,
                        "note: {} is deadbeat, (A + L C)^{k} = 0 exactly (n = {}), but in floating point \
                         the round-off committed in the update at step j enters the error at step j + 1 \
                         and is flushed by (A + L C)^{k} only at step j + {}: the error is clean {k} steps \
                         after the estimate became small",
                        ch.name,
                        ch.states.len(),
                        k + 1
                    );
                }
            }
        }
        write_conditioning(&channels, &reports, args.noise, out);
    }
    Ok(())
}

/// The exact closed-loop spectrum of each closed-loop channel
/// ([`simulate::closed_loop::separation`]); a failed job when it is not
/// the union of the two pole sets.
fn separations(specs: &[Spec], channels: &[Channel]) -> Result<Vec<Option<Separation>>, CliError> {
    specs
        .iter()
        .zip(channels)
        .map(|(spec, ch)| {
            if ch.feedback.is_none() {
                return Ok(None);
            }
            let sep =
                simulate::closed_loop::separation(spec, ch).map_err(|e| sim_error(spec, e))?;
            if !sep.holds() {
                return Err(CliError::job(format!(
                    "{}: the closed loop's characteristic polynomial {} is not the product of \
                     the observer's {} and the controller's {}",
                    spec.path.display(),
                    poly_text(&sep.closed_loop),
                    poly_text(&sep.observer),
                    poly_text(&sep.control)
                )));
            }
            Ok(Some(sep))
        })
        .collect()
}

/// The monic polynomial `[c_0, …, c_{d−1}]` in z, exact coefficients.
pub fn poly_text(c: &[Rational]) -> String {
    let d = c.len();
    let mut out = if d == 0 {
        "1".to_string()
    } else if d == 1 {
        "z".to_string()
    } else {
        format!("z^{d}")
    };
    for (i, q) in c.iter().enumerate().rev() {
        if *q == 0 {
            continue;
        }
        let sign = if *q < 0 { "-" } else { "+" };
        let mag = q.clone().abs();
        let z = match i {
            0 => String::new(),
            1 => " z".to_string(),
            _ => format!(" z^{i}"),
        };
        let coef = if mag == 1 && i > 0 {
            z.trim_start().to_string()
        } else {
            format!("{mag}{z}")
        };
        out.push_str(&format!(" {sign} {coef}"));
    }
    out
}

/// The closed loop's exact spectrum check, as the table prints it.
fn write_separation(
    ch: &Channel,
    fb: &simulate::closed_loop::Feedback,
    sep: &Separation,
    out: &mut String,
) {
    let _ = writeln!(
        out,
        "{}: closed-loop spectrum, exact over Q: det(zI - M) of M = [[A, B K], [-L C, A + B K + L C]] \
         = {} = ({}) x ({}): eig(A + L C) of pole set `{}` union eig(A + B K) of control pole set \
         `{}` (separation verified)",
        ch.name,
        poly_text(&sep.closed_loop),
        poly_text(&sep.observer),
        poly_text(&sep.control),
        ch.pole_set,
        fb.pole_set
    );
}

/// `--compare`: the pole sets of one spec under one noise realization.
fn compare(args: &SimulateArgs, out: &mut String) -> Result<(), CliError> {
    if args.specs.len() != 1 {
        return Err(CliError::input(
            "--compare runs the pole sets of one spec: give exactly one spec",
        ));
    }
    let mut runs: Vec<(String, Channel, Trace)> = Vec::new();
    let mut context = None;
    for set in &args.compare {
        if runs.iter().any(|(s, _, _)| s == set) {
            return Err(CliError::input(format!(
                "--compare: `{set}` is given twice"
            )));
        }
        let one = SimulateArgs {
            poles: set.clone(),
            ..args.clone()
        };
        let (specs, mut channels, opts) = setup(&one)?;
        let trace = simulate::simulate(&channels, &opts).map_err(|e| sim_error(&specs[0], e))?;
        // A closed loop's spectrum is checked exactly here too.
        separations(&specs, &channels)?;
        runs.push((set.clone(), channels.remove(0), trace));
        context = Some((specs, opts));
    }
    let Some((specs, opts)) = context else {
        return Err(CliError::input("--compare: name at least one pole set"));
    };
    let states = runs[0].2.state_names();
    let shown: Vec<String> = if args.states.is_empty() {
        states.clone()
    } else {
        for s in &args.states {
            if !states.contains(s) {
                return Err(CliError::input(format!(
                    "--states {s}: no such state (the run has {})",
                    states.join(", ")
                )));
            }
        }
        args.states.clone()
    };
    let d = &opts.disturbances;
    let mut sources = Vec::new();
    if d.measurement {
        sources.push("measurement noise ([noise].measurement)".to_string());
    }
    if d.process {
        sources.push("process noise ([noise].process through process_input)".to_string());
    }
    if d.torque_std.iter().any(|s| *s != 0.0) {
        sources.push(format!("white torque {} N·m 1σ per axis", d.torque_std[0]));
    }
    if d.torque_bias.iter().any(|t| *t != 0.0) {
        sources.push(format!("constant torque {:?} N·m", d.torque_bias));
    }
    if d.gravity_gradient {
        sources.push("gravity-gradient torque".to_string());
    }
    let _ = writeln!(
        out,
        "compare {} ({}): {} plant, {} observer, {} steps, seed {}; {}",
        specs[0].name,
        specs[0].path.display(),
        opts.plant.as_str(),
        opts.arith.as_str(),
        opts.steps,
        d.seed,
        if sources.is_empty() {
            "no noise".to_string()
        } else {
            sources.join(", ")
        }
    );
    // The steady state the Lyapunov equation predicts holds for the model
    // `tune` assumes: the linear plant with both of the spec's noises.
    let predicts = opts.plant == PlantKind::Linear && d.measurement && d.process;
    let from = opts.steps / 2;
    let _ = writeln!(
        out,
        "RMS estimation error over k = {from}..={} (the second half, past the transient){}",
        opts.steps,
        if predicts {
            "; beside it the steady-state std that the exact Lyapunov equation predicts \
             (`polesynth tune`), and their ratio"
        } else {
            ""
        }
    );
    let width = runs
        .iter()
        .map(|(s, _, _)| s.len())
        .max()
        .unwrap_or(0)
        .max(8);
    let mut header = format!("  {:width$}", "pole set");
    for st in &shown {
        let _ = write!(header, "  {st:>12}");
        if predicts {
            let _ = write!(header, "  {:>10}  {:>6}", "predicted", "ratio");
        }
    }
    let _ = writeln!(out, "{}", header.trim_end());
    for (set, ch, trace) in &runs {
        let predicted: Option<Vec<f64>> = if predicts {
            ch.noise
                .as_ref()
                .and_then(|n| n.covariance(&ch.exact_gain))
                .map(|p| crate::tune::stds(&p))
        } else {
            None
        };
        let mut line = format!("  {set:width$}");
        for st in &shown {
            let Some(c) = trace.column(st) else { continue };
            let tail = &trace.steps[from..];
            let ms = tail.iter().map(|s| s.error[c] * s.error[c]).sum::<f64>() / tail.len() as f64;
            let rms = ms.sqrt();
            let _ = write!(line, "  {:>12}", format!("{rms:.4e}"));
            if predicts {
                let own = ch.states.iter().position(|s| trace_name(trace, s) == *st);
                match (predicted.as_ref(), own) {
                    (Some(p), Some(i)) => {
                        let _ = write!(
                            line,
                            "  {:>10}  {:>6.3}",
                            format!("{:.4e}", p[i]),
                            rms / p[i]
                        );
                    }
                    _ => {
                        let _ = write!(line, "  {:>10}  {:>6}", "unstable", "—");
                    }
                }
            }
        }
        let _ = writeln!(out, "{}", line.trim_end());
    }
    if predicts {
        let _ = writeln!(
            out,
            "(one realization: the RMS of {} correlated samples scatters around the std by \
             several per cent; the ratio is not a test)",
            opts.steps - from + 1
        );
    }
    if let Some(path) = &args.plot {
        let refs: Vec<(String, &Trace)> = runs.iter().map(|(s, _, t)| (s.clone(), t)).collect();
        let title = format!(
            "{} — {} plant, one noise realization (seed {}): |x − estimate| per step",
            specs[0].name,
            opts.plant.as_str(),
            d.seed
        );
        plot::write_figure(path, &title, &refs, &shown).map_err(CliError::job)?;
        let _ = writeln!(out, "wrote {}", path.display());
    }
    Ok(())
}

/// The trace's column name of channel state `state` (qualified when the
/// trace qualifies it).
fn trace_name(trace: &Trace, state: &str) -> String {
    let names = trace.state_names();
    names
        .iter()
        .find(|n| *n == state || n.ends_with(&format!(".{state}")))
        .cloned()
        .unwrap_or_else(|| state.to_string())
}

fn csv(trace: &Trace) -> String {
    let names = trace.state_names();
    let mut s = String::from("k");
    for prefix in ["true", "estimate", "error"] {
        for n in &names {
            let _ = write!(s, ",{prefix}_{n}");
        }
    }
    s.push('\n');
    for st in &trace.steps {
        let _ = write!(s, "{}", st.k);
        for v in st.truth.iter().chain(&st.estimate).chain(&st.error) {
            // `{:e}` is the shortest representation that reads back exactly.
            let _ = write!(s, ",{v:e}");
        }
        s.push('\n');
    }
    s
}

fn num(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else {
        format!("{x:+.4e}")
    }
}

fn write_table(
    specs: &[Spec],
    channels: &[Channel],
    trace: &Trace,
    opts: &Options,
    shown: &[String],
    out: &mut String,
) {
    let chans: Vec<String> = trace
        .channels
        .iter()
        .zip(specs)
        .map(|((n, p, _), s)| format!("{n} ({}, poles `{p}`)", s.path.display()))
        .collect();
    let _ = writeln!(out, "simulate {}", chans.join(" + "));
    let plant = match opts.plant {
        PlantKind::Linear => "the spec's linear discrete model".to_string(),
        PlantKind::Nonlinear => format!(
            "the nonlinear rigid body (Jx = {}, Jy = {}, Jz = {} kg·m², Ω = {} rad/s, h = {} s, RK4 × {})",
            opts.body.jx, opts.body.jy, opts.body.jz, opts.body.omega, opts.h, opts.substeps
        ),
    };
    let _ = writeln!(
        out,
        "plant: {plant}; observer in {} arithmetic ({}), x̂(0) = 0",
        trace.arith.as_str(),
        match (trace.arith, opts.gain) {
            (Arith::Exact, _) => "exact gain",
            (_, GainSource::Place) => "gain from `place`",
            (_, GainSource::Exact) => "exact gain rounded",
        }
    );
    // The initial state and the inputs, so the run can be reproduced.
    let names = trace.state_names();
    let mut col = 0;
    for ch in channels {
        let parts: Vec<String> = ch
            .x0
            .iter()
            .zip(&ch.x0_given)
            .map(|(v, given)| {
                let name = &names[col];
                col += 1;
                if *given {
                    format!("{name} = {}", crate::linalg::scalar::exact_decimal(v))
                } else {
                    format!("{name} = 0 (not given)")
                }
            })
            .collect();
        let _ = writeln!(out, "{}: x(0): {}", ch.name, parts.join(", "));
        if let Some(fb) = &ch.feedback {
            let k: Vec<String> = fb
                .exact_gain
                .iter()
                .map(|row| {
                    let r: Vec<String> = row.iter().map(|q| q.to_string()).collect();
                    format!("[{}]", r.join(", "))
                })
                .collect();
            let _ = writeln!(
                out,
                "{}: closed loop u = K x̂ with control pole set `{}` ({}), K = [{}] exact{}",
                ch.name,
                fb.pole_set,
                fb.function_name(),
                k.join(", "),
                if trace.arith == Arith::Exact {
                    ""
                } else {
                    ", rounded to nearest"
                }
            );
        }
        if !ch.inputs.is_empty() && ch.feedback.is_none() {
            let u = match &ch.input {
                simulate::InputSignal::Constant(u) => ch
                    .inputs
                    .iter()
                    .zip(u)
                    .map(|(n, v)| format!("{n} = {}", crate::linalg::scalar::exact_decimal(v)))
                    .collect::<Vec<_>>()
                    .join(", "),
                simulate::InputSignal::Sequence(rows) => {
                    format!(
                        "{} per step from --inputs ({} rows)",
                        ch.inputs.join(", "),
                        rows.len()
                    )
                }
            };
            let _ = writeln!(out, "{}: inputs u(k): {u}", ch.name);
        }
    }
    let closed = channels.iter().any(|c| c.feedback.is_some());
    let _ = writeln!(
        out,
        "columns: estimate x̂ and error x − x̂ of each state{} (0 = exactly zero)",
        if closed {
            ", then the input u = K x̂ of each closed loop"
        } else {
            ""
        }
    );
    let cols: Vec<usize> = shown.iter().filter_map(|r| trace.column(r)).collect();
    let mut h1 = format!("{:>4}", "");
    let mut h2 = format!("{:>4}", "k");
    for r in shown {
        let _ = write!(h1, " | {:^25}", r);
        let _ = write!(h2, " | {:>12} {:>12}", "estimate", "error");
    }
    // The closed loops' inputs u = K x̂, after the states.
    for ch in channels.iter().filter(|c| c.feedback.is_some()) {
        for i in &ch.inputs {
            let _ = write!(h1, " | {:^12}", i);
            let _ = write!(h2, " | {:>12}", "u");
        }
    }
    let _ = writeln!(out, "{h1}");
    let _ = writeln!(out, "{h2}");
    for st in &trace.steps {
        let mut line = format!("{:>4}", st.k);
        for &c in &cols {
            let _ = write!(
                line,
                " | {:>12} {:>12}",
                num(st.estimate[c]),
                num(st.error[c])
            );
        }
        for u in &st.u {
            let _ = write!(line, " | {:>12}", num(*u));
        }
        let _ = writeln!(out, "{line}");
    }
    // When does each state settle: exactly, to the paper's four decimals,
    // and to 1e-8 — each "from step i" meaning for every later step of the run.
    let _ = writeln!(out);
    let last = trace.steps.len() - 1;
    for (r, &c) in shown.iter().zip(&cols) {
        let from = |ok: &dyn Fn(f64) -> bool| {
            (0..=last)
                .find(|&i| trace.steps[i..].iter().all(|s| ok(s.error[c])))
                .filter(|&i| i < last)
        };
        let show = |i: Option<usize>| i.map_or("never".to_string(), |i| format!("from step {i}"));
        let exact = from(&|e| e == 0.0);
        let four = from(&|e| e.abs() < 5e-5);
        let tight = from(&|e| e.abs() < 1e-8);
        let _ = writeln!(
            out,
            "{r}: |error| < 5e-5 (0.0000 at four decimals) {}; < 1e-8 {}; exactly 0 {}; at step {last}: {}",
            show(four),
            show(tight),
            show(exact),
            num(trace.steps[last].error[c])
        );
    }
    // A closed loop regulates the true state itself: when is it zero.
    let mut first = 0;
    for ch in channels {
        let cols = first..first + ch.states.len();
        first = cols.end;
        if ch.feedback.is_none() {
            continue;
        }
        let zero = (0..=last)
            .find(|&i| {
                trace.steps[i..]
                    .iter()
                    .all(|s| s.truth[cols.clone()].iter().all(|x| *x == 0.0))
            })
            .filter(|&i| i < last);
        let _ = writeln!(
            out,
            "{}: the true state x is exactly 0 {}",
            ch.name,
            zero.map_or("at no step of the run".to_string(), |i| format!(
                "from step {i}"
            ))
        );
    }
}

/// The noise verdict for a design whose states start at `x0` (rule in
/// docs/paper-reproduction.md): usable when the steady-state error
/// standard deviation of **every** state is below 10 % of that state's
/// initial value — the size of what is estimated. States that start at
/// zero have no size to judge by and are named as not judged. `None`
/// without a noise gain or when no state has a nonzero initial value.
pub fn verdict(states: &[String], x0: &[f64], rep: &Conditioning, sigma: f64) -> Option<String> {
    let ng = rep.noise_gain.as_ref()?;
    let judged: Vec<(&String, f64, f64)> = states
        .iter()
        .zip(x0)
        .zip(ng)
        .filter(|((_, v), _)| **v != 0.0)
        .map(|((s, v), g)| (s, g * sigma, v.abs()))
        .collect();
    let unjudged: Vec<&str> = states
        .iter()
        .zip(x0)
        .filter(|(_, v)| **v == 0.0)
        .map(|(s, _)| s.as_str())
        .collect();
    let (state, std, size) = judged
        .iter()
        .copied()
        .max_by(|a, b| (a.1 / a.2).total_cmp(&(b.1 / b.2)))?;
    let ratio = std / size;
    let mut text = if ratio < 0.1 {
        format!(
            "usable with σ = {sigma:e}: every state's error std is below 10 % of its initial value \
             (worst: {state} {std:.2e}, {:.1} % of {size:e})",
            100.0 * ratio
        )
    } else if ratio < 10.0 {
        format!(
            "NOT usable with σ = {sigma:e}: {state} error std {std:.2e} is {:.0} % of its initial value {size:e}",
            100.0 * ratio
        )
    } else {
        format!(
            "NOT usable with σ = {sigma:e}: {state} error std {std:.2e} is {ratio:.1e} times its initial value {size:e}"
        )
    };
    if !unjudged.is_empty() {
        let _ = write!(
            text,
            " (not judged, initial value 0: {})",
            unjudged.join(", ")
        );
    }
    Some(text)
}

/// The measurement noise a channel's conditioning is stated for: the
/// `--noise` σ, or the channel's `[noise]`.
fn channel_noise(ch: &Channel, given: Option<f64>) -> MeasurementNoise {
    given.map_or_else(
        || MeasurementNoise::of_stds(ch.noise.as_ref().map(|n| n.measurement_std.as_slice())),
        MeasurementNoise::given,
    )
}

fn write_conditioning(
    channels: &[Channel],
    reports: &[Option<Conditioning>],
    given: Option<f64>,
    out: &mut String,
) {
    let _ = writeln!(out);
    let _ = writeln!(out, "conditioning (exact gain; white measurement noise):");
    for (ch, rep) in channels.iter().zip(reports) {
        let noise = channel_noise(ch, given);
        let sigma = noise.sigma;
        let Some(rep) = rep else {
            let _ = writeln!(
                out,
                "  {}/{}: not computed (n > {})",
                ch.name,
                ch.pole_set,
                conditioning::MAX_STATES
            );
            continue;
        };
        let _ = writeln!(out, "  {}/{}: {}", ch.name, ch.pole_set, noise.describe());
        out.push_str(&conditioning_text(
            &ch.name,
            &ch.pole_set,
            &ch.states,
            rep,
            sigma,
        ));
        let x0: Vec<f64> = ch
            .x0
            .iter()
            .map(crate::linalg::scalar::to_f64_nearest)
            .collect();
        let verdict = noise
            .is_physical()
            .then(|| verdict(&ch.states, &x0, rep, sigma))
            .flatten();
        if let Some(v) = verdict {
            let _ = writeln!(out, "    verdict: {v}");
        }
    }
}

/// The conditioning lines of one design (shared with `derive`).
pub fn conditioning_text(
    name: &str,
    pole_set: &str,
    states: &[String],
    rep: &Conditioning,
    sigma: f64,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "  {name}/{pole_set}: ‖L‖₂ = {:.3e} (largest entry {:.3e})",
        rep.gain_norm, rep.gain_max
    );
    let tail = match rep.nilpotent_at {
        Some(k) => format!("; (A + L C)^{k} = 0 exactly"),
        None if rep.peak_step == rep.horizon => {
            " — the last step examined: still growing, the peak is later and larger".to_string()
        }
        None => String::new(),
    };
    let _ = writeln!(
        s,
        "    transient peak max_k ‖(A + L C)^k‖₂ = {:.3e} at k = {}{tail}",
        rep.peak, rep.peak_step
    );
    match &rep.noise_gain {
        Some(g) => {
            let parts: Vec<String> = states
                .iter()
                .zip(g)
                .map(|(n, v)| format!("{n} {:.3e}", v * sigma))
                .collect();
            let _ = writeln!(s, "    steady-state error std: {}", parts.join(", "));
        }
        None => {
            let _ = writeln!(s, "    no steady state: A + L C is not stable");
        }
    }
    s
}

/// The conditioning report as JSON.
pub fn conditioning_json(states: &[String], rep: &Conditioning, noise: &MeasurementNoise) -> Value {
    let sigma = noise.sigma;
    let std: Option<Map<String, Value>> = rep.noise_gain.as_ref().map(|g| {
        states
            .iter()
            .zip(g)
            .map(|(n, v)| (n.clone(), json!(v * sigma)))
            .collect()
    });
    json!({
        "gain_norm": rep.gain_norm,
        "gain_max": rep.gain_max,
        "transient_peak": rep.peak,
        "transient_peak_step": rep.peak_step,
        "nilpotent_at": rep.nilpotent_at,
        "sigma": sigma,
        "sigma_source": noise.source_name(),
        "error_std": std,
    })
}

fn write_json(
    trace: &Trace,
    channels: &[Channel],
    reports: &[Option<Conditioning>],
    separations: &[Option<Separation>],
    given: Option<f64>,
    out: &mut String,
) {
    // The inputs u of the closed-loop channels, in the order of `Step::u`.
    let input_names: Vec<String> = channels
        .iter()
        .filter(|c| c.feedback.is_some())
        .flat_map(|c| {
            let qualify = channels.len() > 1;
            c.inputs.iter().map(move |i| {
                if qualify {
                    format!("{}.{i}", c.name)
                } else {
                    i.clone()
                }
            })
        })
        .collect();
    let names = trace.state_names();
    let obj = |v: &[f64]| -> Value {
        Value::Object(
            names
                .iter()
                .zip(v)
                .map(|(n, x)| (n.clone(), json!(x)))
                .collect(),
        )
    };
    let steps: Vec<Value> = trace
        .steps
        .iter()
        .map(|s| {
            let mut step = json!({
                "k": s.k,
                "true": obj(&s.truth),
                "estimate": obj(&s.estimate),
                "error": obj(&s.error),
            });
            if !input_names.is_empty() {
                step["u"] = Value::Object(
                    input_names
                        .iter()
                        .zip(&s.u)
                        .map(|(n, x)| (n.clone(), json!(x)))
                        .collect(),
                );
            }
            step
        })
        .collect();
    let exact = |c: &[Rational]| c.iter().map(|q| q.to_string()).collect::<Vec<_>>();
    let chans: Vec<Value> = channels
        .iter()
        .zip(reports)
        .zip(separations)
        .map(|((c, r), sep)| {
            let mut chan = json!({
                "name": c.name,
                "pole_set": c.pole_set,
                "states": c.states,
                "conditioning": r
                    .as_ref()
                    .map(|r| conditioning_json(&c.states, r, &channel_noise(c, given))),
            });
            if let (Some(fb), Some(sep)) = (&c.feedback, sep) {
                chan["control"] = json!({
                    "pole_set": fb.pole_set,
                    "gain": fb.exact_gain.iter().map(|row| exact(row)).collect::<Vec<_>>(),
                    "closed_loop_charpoly": exact(&sep.closed_loop),
                    "observer_charpoly": exact(&sep.observer),
                    "control_charpoly": exact(&sep.control),
                    "separation": sep.holds(),
                });
            }
            chan
        })
        .collect();
    let doc = json!({
        "arith": trace.arith.as_str(),
        "plant": trace.plant.as_str(),
        "channels": chans,
        "steps": steps,
    });
    let _ = writeln!(out, "{doc}");
}

/// A controller spec: its closed loop x⁺ = (A + B K) x from `[initial]`
/// (`simulate::controller`). One spec at a time; the observer-only options
/// are refused.
fn run_controller(
    args: &SimulateArgs,
    specs: &[Spec],
    spec: &Spec,
    x0: &[(String, Rational)],
    out: &mut String,
) -> Result<(), CliError> {
    if specs.len() != 1 {
        return Err(CliError::input(format!(
            "{}: a controller spec is simulated alone (its closed loop u = K x); give it \
             without other specs",
            spec.path.display()
        )));
    }
    let observer_only = [
        (args.plot.is_some(), "--plot"),
        (args.csv.is_some(), "--csv"),
        (args.measurement_noise, "--measurement-noise"),
        (args.process_noise, "--process-noise"),
        (!args.u.is_empty() || args.inputs.is_some(), "--u/--inputs"),
        (args.plant == PlantArg::Nonlinear, "--plant nonlinear"),
        // Its gain is already the feedback: `--poles` names it.
        (args.control.is_some(), "--control"),
    ];
    if let Some((_, flag)) = observer_only.iter().find(|(on, _)| *on) {
        return Err(CliError::input(format!(
            "{}: {flag} applies to observer runs; a controller spec runs its closed loop \
             u = K x on the linear model",
            spec.path.display()
        )));
    }
    let values = super::place::numeric_values(spec, &args.set)?;
    let arith = match args.arith {
        ArithArg::F64 => Arith::F64,
        ArithArg::F32 => Arith::F32,
        ArithArg::Exact => Arith::Exact,
    };
    let run = simulate::controller::run(spec, &values, &args.poles, x0, args.steps, arith)
        .map_err(|e| sim_error(spec, e))?;
    if args.json {
        let obj = |names: &[String], v: &[f64]| -> Value {
            Value::Object(
                names
                    .iter()
                    .zip(v)
                    .map(|(n, x)| (n.clone(), json!(x)))
                    .collect(),
            )
        };
        let steps: Vec<Value> = run
            .steps
            .iter()
            .map(|s| json!({"k": s.k, "true": obj(&run.states, &s.x), "u": obj(&run.inputs, &s.u)}))
            .collect();
        let doc = json!({
            "arith": arith.as_str(),
            "plant": "linear",
            "channels": [{
                "name": run.name,
                "pole_set": run.pole_set,
                "states": run.states,
                "inputs": run.inputs,
                "gain": crate::tune::gain_rows(&run.gain),
            }],
            "steps": steps,
            "zero_from": run.zero_from(),
        });
        let _ = writeln!(out, "{doc}");
        return Ok(());
    }
    let _ = writeln!(
        out,
        "simulate {} ({}, poles `{}`)",
        run.name,
        spec.path.display(),
        run.pole_set
    );
    let _ = writeln!(
        out,
        "closed loop x(k+1) = (A + B K) x(k), u = K x, in {} arithmetic (exact gain{})",
        arith.as_str(),
        if arith == Arith::Exact {
            ""
        } else {
            " rounded to nearest"
        }
    );
    let mut header = format!("{:>5}", "k");
    for s in run.states.iter().chain(&run.inputs) {
        let _ = write!(header, " | {s:>12}");
    }
    let _ = writeln!(out, "{header}");
    for s in &run.steps {
        let mut line = format!("{:>5}", s.k);
        for v in s.x.iter().chain(&s.u) {
            if *v == 0.0 {
                let _ = write!(line, " | {:>12}", "0");
            } else {
                let _ = write!(line, " | {v:>+12.4e}");
            }
        }
        let _ = writeln!(out, "{line}");
    }
    match run.zero_from() {
        Some(k) => {
            let _ = writeln!(out, "state exactly zero from k = {k}");
        }
        None => {
            let _ = writeln!(out, "state not exactly zero at the last step");
        }
    }
    Ok(())
}
