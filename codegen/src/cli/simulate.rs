//! `polesynth simulate SPEC… [--plant linear|nonlinear] [--arith f64|f32|exact]
//! [--steps N] [--poles NAME] [--csv FILE] [--plot FILE.svg|.png] [--json]`.
//!
//! Each spec is one observer channel; several specs run side by side (the
//! paper's roll/yaw and pitch channels: `polesynth simulate
//! specs/roll_yaw.toml specs/pitch.toml`). Against `--plant nonlinear` they
//! observe one rigid body. See [`crate::simulate`].

use super::{parse_assignments, CliError};
use crate::simulate::conditioning::{self, Conditioning, DEFAULT_SIGMA};
use crate::simulate::{
    self, plot, Arith, BodyParams, Channel, GainSource, Options, PlantKind, SimError, Trace,
};
use crate::spec::{PoleSpec, Spec};
use rug::Rational;
use serde_json::{json, Map, Value};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `polesynth simulate`.
#[derive(clap::Args, Debug)]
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
    /// Initial true state by name (NAME=VALUE, exact decimal); default the paper's.
    #[arg(long = "x0", value_name = "NAME=VALUE")]
    pub x0: Vec<String>,
    /// Measurement noise σ (rad) for the conditioning report.
    #[arg(long, value_name = "SIGMA", default_value_t = DEFAULT_SIGMA)]
    pub noise: f64,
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

/// A spec's state names (`x1…xn` when it gives none, as [`Channel`] uses).
fn state_names(spec: &Spec) -> Vec<String> {
    spec.states
        .clone()
        .unwrap_or_else(|| (1..=spec.n()).map(|i| format!("x{i}")).collect())
}

/// The names a spec accepts in `--set`.
fn settable(spec: &Spec) -> Vec<String> {
    let mut names = spec.parameters.clone();
    for p in &spec.pole_sets {
        if let PoleSpec::Symbols(s) = &p.poles {
            names.extend(s.iter().cloned());
        }
    }
    names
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
    if !(args.noise.is_finite() && args.noise >= 0.0) {
        return Err(CliError::input(format!(
            "--noise {}: σ must be finite and ≥ 0",
            args.noise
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
    let x0: Vec<(String, Rational)> = parse_assignments(&args.x0)
        .map_err(|_| CliError::input("--x0: expected NAME=VALUE, e.g. --x0 gamma=0.1"))?
        .into_iter()
        .map(|(k, v)| {
            simulate::parse_decimal(&v)
                .map(|q| (k.clone(), q))
                .ok_or_else(|| CliError::input(format!("--x0 {k}={v}: not a constant")))
        })
        .collect::<Result<_, _>>()?;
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
        if !specs.iter().any(|s| state_names(s).contains(name)) {
            return Err(CliError::input(format!(
                "--x0 {name}=…: no spec given has a state `{name}`"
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
        let ch =
            Channel::from_spec(spec, &values, &args.poles, &x0).map_err(|e| sim_error(spec, e))?;
        channels.push(ch);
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
                .map(crate::linalg::rational::to_f64_nearest)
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
                let v = crate::linalg::rational::to_f64_nearest(v);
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
    let (specs, channels, opts) = setup(args)?;
    let trace = simulate::simulate(&channels, &opts).map_err(|e| sim_error(&specs[0], e))?;
    let reports: Vec<Option<Conditioning>> = channels.iter().map(simulate::conditioning).collect();
    if let Some(path) = &args.csv {
        write_atomic(path, &csv(&trace))?;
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
            "{} — {} pole set, {} plant: |ω − estimate| per step",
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
        plot::write_figure(path, &title, &refs).map_err(CliError::job)?;
    }
    if args.json {
        write_json(&trace, &channels, &reports, args.noise, out);
    } else {
        write_table(&specs, &trace, &opts, out);
        if opts.arith != Arith::Exact && opts.plant == PlantKind::Linear {
            for (ch, rep) in channels.iter().zip(&reports) {
                if let Some(n) = rep.as_ref().and_then(|r| r.nilpotent_at) {
                    let _ = writeln!(
                        out,
                        "note: {} is deadbeat, (A + L C)^{n} = 0 exactly, but in floating point the round-off \
                         committed at step j is flushed only at step j + {}: the error is clean {n} steps \
                         after the estimate became small (docs/paper-reproduction.md §3)",
                        ch.name,
                        n + 1
                    );
                }
            }
        }
        write_conditioning(&channels, &reports, args.noise, out);
    }
    Ok(())
}

/// Writes `text` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, text: &str) -> Result<(), CliError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, text)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            CliError::job(format!("{}: cannot write: {e}", path.display()))
        })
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

fn write_table(specs: &[Spec], trace: &Trace, opts: &Options, out: &mut String) {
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
    let _ = writeln!(
        out,
        "columns: estimate ω̂ and error ω̃ = ω − ω̂ of each rate (0 = exactly zero)"
    );
    let rates = plot::rate_states(trace);
    let cols: Vec<usize> = rates.iter().filter_map(|r| trace.column(r)).collect();
    let mut h1 = format!("{:>4}", "");
    let mut h2 = format!("{:>4}", "k");
    for r in &rates {
        let _ = write!(h1, " | {:^25}", r);
        let _ = write!(h2, " | {:>12} {:>12}", "estimate", "error");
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
        let _ = writeln!(out, "{line}");
    }
    // When does each rate settle: exactly, to the paper's four decimals,
    // and to 1e-8 — each "from step i" meaning for every later step of the run.
    let _ = writeln!(out);
    let last = trace.steps.len() - 1;
    for (r, &c) in rates.iter().zip(&cols) {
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
}

/// The noise verdict for a design whose states start at `x0` (rule in
/// docs/paper-reproduction.md): usable when every rate's steady-state error
/// standard deviation is below 10 % of the largest initial rate — the size
/// of what is estimated. `None` without rates or initial values.
pub fn verdict(states: &[String], x0: &[f64], rep: &Conditioning, sigma: f64) -> Option<String> {
    let ng = rep.noise_gain.as_ref()?;
    let is_rate = |s: &str| s.starts_with("omega") || s.ends_with("_dot");
    let scale = states
        .iter()
        .zip(x0)
        .filter(|(s, _)| is_rate(s))
        .map(|(_, v)| v.abs())
        .fold(0.0, f64::max);
    if scale == 0.0 {
        return None;
    }
    let worst = states
        .iter()
        .zip(ng)
        .filter(|(s, _)| is_rate(s))
        .map(|(s, g)| (s.clone(), g * sigma))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    Some(if worst.1 < 0.1 * scale {
        format!(
            "usable with σ = {sigma:e} rad: the worst rate error std ({} {:.2e} rad/s) is below 10 % of the {scale:e} rad/s being estimated",
            worst.0, worst.1
        )
    } else {
        format!(
            "NOT usable with σ = {sigma:e} rad: {} error std {:.2e} rad/s is {:.1e} times the {scale:e} rad/s being estimated",
            worst.0,
            worst.1,
            worst.1 / scale
        )
    })
}

fn write_conditioning(
    channels: &[Channel],
    reports: &[Option<Conditioning>],
    sigma: f64,
    out: &mut String,
) {
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "conditioning (exact gain; white measurement noise σ = {sigma:e} rad on each output):"
    );
    for (ch, rep) in channels.iter().zip(reports) {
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
            .map(crate::linalg::rational::to_f64_nearest)
            .collect();
        if let Some(v) = verdict(&ch.states, &x0, rep, sigma) {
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
pub fn conditioning_json(states: &[String], rep: &Conditioning, sigma: f64) -> Value {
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
        "error_std": std,
    })
}

fn write_json(
    trace: &Trace,
    channels: &[Channel],
    reports: &[Option<Conditioning>],
    sigma: f64,
    out: &mut String,
) {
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
            json!({
                "k": s.k,
                "true": obj(&s.truth),
                "estimate": obj(&s.estimate),
                "error": obj(&s.error),
            })
        })
        .collect();
    let chans: Vec<Value> = channels
        .iter()
        .zip(reports)
        .map(|(c, r)| {
            json!({
                "name": c.name,
                "pole_set": c.pole_set,
                "states": c.states,
                "conditioning": r.as_ref().map(|r| conditioning_json(&c.states, r, sigma)),
            })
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
