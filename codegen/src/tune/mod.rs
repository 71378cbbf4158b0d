//! `polesynth tune`: noise-aware design against the Kalman bound.
//!
//! Given the spec's `[noise]` model (white process noise through G, white
//! measurement noise), at the spec's values:
//!
//! * [`kalman`] — the steady-state Kalman predictor in this crate's
//!   observer form x̂⁺ = A x̂ + L (C x̂ − y) (so L is **minus** the textbook
//!   predictor gain), its poles and its error std per state: the best any
//!   linear observer can do ([`riccati`]: doubling, residual, exact Newton
//!   refinement);
//! * [`evaluate`] — every pole set's exact steady-state error std per state
//!   (the Lyapunov equation over Q with process and measurement noise) and
//!   its ratio to the Kalman filter's;
//! * [`recommend`] — pole sets to add to the spec: the Kalman filter's own
//!   poles rounded to the fewest decimals that keep the variance penalty
//!   under [`TARGET_PENALTY`] (complex pairs as the characteristic
//!   polynomial's `coefficients`), and the best set of real poles
//!   ([`optimize`]); for one output the gain is unique for a given spectrum,
//!   so placing the Kalman filter's poles **is** the Kalman filter;
//! * [`closed_form`] — the double integrator's Kalman gain as a formula
//!   with four square roots, emitted as C and Rust;
//! * [`write`] — appending the recommended sets to the spec, comments kept.

pub mod closed_form;
pub mod lqr;
pub mod optimize;
pub mod riccati;
pub mod write;

use crate::linalg::q::to_f64;
use crate::linalg::q::{self, QMatrix};
use crate::linalg::scalar;
use crate::place::{self, NumericPoles};
use crate::spec::{Spec, Synthesis};
use crate::system::{self, EvalFailure, ExactSystem, Values};
use nalgebra::{Complex, DMatrix};
use rug::{Integer, Rational};
use std::fmt;

/// A recommended set's variance penalty target: the fewest decimals whose
/// exact error variance exceeds the Kalman filter's by at most this
/// fraction on every state (0.01 %).
pub const TARGET_PENALTY: f64 = 1e-4;
/// Most decimals tried when rounding recommended poles.
pub const MAX_DECIMALS: u32 = 15;

/// Why `tune` failed: bad input (exit 2) or the job (exit 1).
#[derive(Clone, Debug, PartialEq)]
pub enum TuneError {
    Input(String),
    Job(String),
}

impl fmt::Display for TuneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TuneError::Input(m) | TuneError::Job(m) => f.write_str(m),
        }
    }
}

/// The noise problem at exact values.
#[derive(Clone, Debug)]
pub struct NoiseProblem {
    /// A (n×n) and C (m×n).
    pub sys: ExactSystem,
    /// G (n×q).
    pub g: QMatrix,
    /// Process stds (q) and measurement stds (m), exact.
    pub process_std: Vec<Rational>,
    pub measurement_std: Vec<Rational>,
    /// Q = G diag(process²) Gᵀ and R = diag(measurement²); for a held or
    /// Tustin-discretized continuous model, Q is Van Loan's discretization
    /// of that spectral density (`van_loan`).
    pub q: QMatrix,
    /// Whether `q` came from Van Loan's method (then `g` and `process_std`
    /// describe the continuous density, not the per-step noise).
    pub van_loan: bool,
    pub r: QMatrix,
    /// State names (the spec's, or x1, x2, …).
    pub states: Vec<String>,
}

fn diag(v: &[Rational]) -> QMatrix {
    (0..v.len())
        .map(|i| {
            (0..v.len())
                .map(|j| {
                    if i == j {
                        Rational::from(&v[i] * &v[i])
                    } else {
                        Rational::new()
                    }
                })
                .collect()
        })
        .collect()
}

impl NoiseProblem {
    /// The problem of `spec` at `values` (the parameters in order, exact).
    pub fn from_spec(spec: &Spec, values: &Values) -> Result<NoiseProblem, TuneError> {
        let line = |key: &str| {
            spec.line_of(key)
                .map(|l| format!(":{l}"))
                .unwrap_or_default()
        };
        if spec.synthesis != Synthesis::Observer {
            return Err(TuneError::Input(format!(
                "{}{}: key `synthesis`: tune designs observers against noise; this spec is a controller",
                spec.path.display(),
                line("synthesis")
            )));
        }
        if spec.emit.estimator == crate::spec::Estimator::Current {
            return Err(TuneError::Input(format!(
                "{}{}: key `emit.estimator`: tune compares pole sets against the Kalman \
                 predictor; a current estimator's gain is placed with C A and is not comparable \
                 to it here (remove `estimator = \"current\"` to tune the pole sets)",
                spec.path.display(),
                line("emit.estimator")
            )));
        }
        let Some(noise) = &spec.noise else {
            return Err(TuneError::Input(format!(
                "{}: key `noise`: the spec has no [noise] table; give `measurement` (m stds) and \
                 `process` (q stds, with `process_input`, n×q, default the identity)",
                spec.path.display()
            )));
        };
        let at = |e: EvalFailure| {
            TuneError::Input(format!(
                "{}{}: key `{}`: {}",
                spec.path.display(),
                line(&e.table_key),
                e.key,
                e.message
            ))
        };
        let sys = ExactSystem::for_f64(spec, values).map_err(at)?;
        let n = spec.n();
        let g = match &noise.process_input {
            Some(g) => system::eval_matrix(g, values, "noise.process_input").map_err(at)?,
            None => (0..n)
                .map(|i| (0..n).map(|j| Rational::from(u32::from(i == j))).collect())
                .collect(),
        };
        let w = diag(&noise.process);
        let q = q::mul(&q::mul(&g, &w), &q::transpose(&g));
        // A continuous model held (zoh) or Tustin-discretized: `q` is the
        // spectral density, discretized by Van Loan's method.
        let held = system::values::van_loan_at(spec, values, &q).map_err(at)?;
        let van_loan = held.is_some();
        let q = held.unwrap_or(q);
        Ok(NoiseProblem {
            sys,
            g,
            process_std: noise.process.clone(),
            measurement_std: noise.measurement.clone(),
            q,
            van_loan,
            r: diag(&noise.measurement),
            states: spec.state_names(),
        })
    }

    pub fn n(&self) -> usize {
        self.sys.n()
    }

    pub fn m(&self) -> usize {
        self.sys.m()
    }

    /// The exact steady-state error covariance of the gain `l`, or `None`
    /// when A + L C is not stable.
    pub fn covariance(&self, l: &QMatrix) -> Option<QMatrix> {
        riccati::error_covariance(&self.sys.a, &self.sys.io, &self.q, &self.r, l)
    }
}

/// √(P_ii) of an exact covariance, in f64.
pub fn stds(p: &QMatrix) -> Vec<f64> {
    (0..p.len())
        .map(|i| scalar::to_f64_nearest(&p[i][i]).max(0.0).sqrt())
        .collect()
}

/// The steady-state Kalman predictor, verified.
#[derive(Clone, Debug)]
pub struct Kalman {
    /// L (n×m), the refined gain (exact; 128 significant bits).
    pub gain: QMatrix,
    /// Its exact error covariance P.
    pub p: QMatrix,
    /// eig(A + L C).
    pub poles: Vec<Complex<f64>>,
    /// √P_ii per state.
    pub std: Vec<f64>,
    /// The f64 doubling's residual and step count.
    pub residual: f64,
    pub steps: usize,
    /// Agreement of the f64 solution with the exact refinement.
    pub variance_agreement: f64,
    pub gain_agreement: f64,
}

/// The eigenvalues of an exact matrix, sorted (descending real part, then
/// imaginary part), conjugates adjacent with the positive part first.
pub fn eigenvalues(f: &QMatrix) -> Vec<Complex<f64>> {
    let mut ev: Vec<Complex<f64>> = to_f64(f).complex_eigenvalues().iter().copied().collect();
    ev.sort_by(|a, b| {
        b.re.partial_cmp(&a.re)
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(b.im.partial_cmp(&a.im).unwrap_or(std::cmp::Ordering::Equal))
    });
    ev
}

/// The verified steady-state Kalman predictor of `problem`.
pub fn kalman(problem: &NoiseProblem) -> Result<Kalman, TuneError> {
    let a = to_f64(&problem.sys.a);
    let c = to_f64(&problem.sys.io);
    let q = to_f64(&problem.q);
    let r = to_f64(&problem.r);
    let sol = riccati::solve_dare(&a, &c, &q, &r).map_err(|e| TuneError::Job(e.to_string()))?;
    let refined = riccati::refine_exact(
        &problem.sys.a,
        &problem.sys.io,
        &problem.q,
        &problem.r,
        &sol.gain,
    )
    .ok_or_else(|| {
        TuneError::Job(
            "the exact check of the Kalman gain failed: its error covariance has no \
                 steady state over Q (A + L C not stable)"
                .into(),
        )
    })?;
    let f = problem.sys.closed_loop(&refined.gain);
    Ok(Kalman {
        poles: eigenvalues(&f),
        std: stds(&refined.p),
        gain: refined.gain,
        p: refined.p,
        residual: sol.residual,
        steps: sol.steps,
        variance_agreement: refined.variance_agreement,
        gain_agreement: refined.gain_agreement,
    })
}

/// Ackermann's formula for one output, exactly: the unique L with
/// det(zI − A − L C) = z^n + c_{n−1} z^{n−1} + … + c_0. `None` when (A, C)
/// is unobservable.
pub fn ackermann(a: &QMatrix, c: &QMatrix, coefficients: &[Rational]) -> Option<QMatrix> {
    let s = ackermann_vector(a, c)?;
    let n = a.len();
    // φ(A) s = A^n s + Σ c_k A^k s, by Horner on vectors: v ← A v + c_k s.
    let col = |v: &Vec<Rational>| -> QMatrix { v.iter().map(|x| vec![x.clone()]).collect() };
    let mut v: Vec<Rational> = s.clone();
    for k in (0..n).rev() {
        let av = q::mul(a, &col(&v));
        v = av
            .into_iter()
            .zip(&s)
            .map(|(row, si)| {
                let mut x = row.into_iter().next().unwrap_or_default();
                x += Rational::from(&coefficients[k] * si);
                x
            })
            .collect();
    }
    Some(v.into_iter().map(|x| vec![-x]).collect())
}

/// s = O⁻¹ eₙ, O = [C; C A; …; C A^{n−1}] (one output).
pub fn ackermann_vector(a: &QMatrix, c: &QMatrix) -> Option<Vec<Rational>> {
    let n = a.len();
    if c.len() != 1 {
        return None;
    }
    let mut rows: QMatrix = vec![c[0].clone()];
    for _ in 1..n {
        let last = rows.last().cloned().unwrap_or_default();
        let next = q::mul(&vec![last], a)
            .into_iter()
            .next()
            .unwrap_or_default();
        rows.push(next);
    }
    let inv = riccati::inverse(&rows)?;
    Some(inv.iter().map(|row| row[n - 1].clone()).collect())
}

/// The exact gain of a spec's pole set at `values`: `Ok(None)` with the
/// reason when it has no numeric poles (run-time symbols without `--set`).
pub fn pole_set_gain(
    spec: &Spec,
    problem: &NoiseProblem,
    index: usize,
    values: &Values,
) -> Result<Result<QMatrix, String>, TuneError> {
    let set = &spec.pole_sets[index];
    let one_output = problem.m() == 1;
    let placed = place::numeric_poles(set, values, index).map_err(|e| {
        TuneError::Input(format!(
            "{}: key `{}`: {}",
            spec.path.display(),
            e.key,
            e.message
        ))
    })?;
    let coefficients: Vec<Rational> = match placed {
        NumericPoles::Unavailable(why) => return Ok(Err(why)),
        NumericPoles::Polynomial(_) if !one_output => {
            return Ok(Err("the coefficient form places one output only".into()));
        }
        NumericPoles::Polynomial(c) => c,
        NumericPoles::Poles(poles) => {
            if !one_output {
                return Ok(crate::place::exact_gain(&problem.sys, &poles));
            }
            let mut reals = Vec::new();
            let mut pairs = Vec::new();
            for p in &poles {
                match p {
                    crate::epp::PoleBlock::Real(r) => reals.push(r.clone()),
                    crate::epp::PoleBlock::Pair { re, im } => pairs.push((re.clone(), im.clone())),
                }
            }
            q::poly_from_roots(&reals, &pairs)
        }
    };
    Ok(ackermann(&problem.sys.a, &problem.sys.io, &coefficients)
        .ok_or_else(|| "the pair (A, C) is unobservable at these values".to_string()))
}

/// One pole set measured against the Kalman filter.
#[derive(Clone, Debug, PartialEq)]
pub enum SetOutcome {
    /// Error std per state and its ratio to the Kalman filter's.
    Measured { std: Vec<f64>, ratio: Vec<f64> },
    /// A + L C is not stable: no steady state.
    Unstable,
    /// Not evaluated, and why.
    Skipped(String),
}

fn ratios(std: &[f64], kalman: &[f64]) -> Vec<f64> {
    std.iter()
        .zip(kalman)
        .map(|(s, k)| {
            if *k > 0.0 {
                s / k
            } else if *s == 0.0 {
                1.0
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// Every pole set of the spec against the Kalman filter.
pub fn evaluate(
    spec: &Spec,
    problem: &NoiseProblem,
    kalman: &Kalman,
    values: &Values,
) -> Result<Vec<(String, SetOutcome)>, TuneError> {
    let mut out = Vec::new();
    for (i, set) in spec.pole_sets.iter().enumerate() {
        let outcome = match pole_set_gain(spec, problem, i, values)? {
            Err(why) => SetOutcome::Skipped(why),
            Ok(l) => match problem.covariance(&l) {
                None => SetOutcome::Unstable,
                Some(p) => {
                    let std = stds(&p);
                    SetOutcome::Measured {
                        ratio: ratios(&std, &kalman.std),
                        std,
                    }
                }
            },
        };
        out.push((set.name.clone(), outcome));
    }
    Ok(out)
}

/// How a recommended set is written in the spec.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SetForm {
    /// `values = [...]`: real poles, decimals.
    Values(Vec<String>),
    /// `coefficients = [c0, …]`: decimals (complex pairs, one output).
    Coefficients(Vec<String>),
}

/// A pole set to add to the spec.
#[derive(Clone, Debug, PartialEq)]
pub struct Recommendation {
    /// Pole set name.
    pub name: String,
    pub form: SetForm,
    /// Decimals kept.
    pub decimals: u32,
    /// The poles placed (of the rounded set).
    pub poles: Vec<Complex<f64>>,
    /// Exact error std per state of the rounded set.
    pub std: Vec<f64>,
    /// max_i (std_i / kalman_i)² − 1: the variance penalty against Kalman.
    pub penalty: f64,
    /// The comment written above the set.
    pub comment: String,
}

/// `x` rounded to `decimals` decimals (half away from zero), as the exact
/// decimal string and its value.
pub fn round_decimal(x: &Rational, decimals: u32) -> (String, Rational) {
    let scale = Integer::from(Integer::u_pow_u(10, decimals));
    let scaled = Rational::from(x * &scale);
    let (num, den) = scaled.into_numer_denom();
    let q = riccati::round_half_away(&num, &den);
    let value = Rational::from((q.clone(), scale.clone()));
    let neg = q < 0;
    let digits = q.abs().to_string();
    let d = decimals as usize;
    let text = if d == 0 {
        digits
    } else {
        let padded = format!("{digits:0>width$}", width = d + 1);
        let (int, frac) = padded.split_at(padded.len() - d);
        format!("{int}.{frac}")
    };
    (
        if neg && value != 0 {
            format!("-{text}")
        } else {
            text
        },
        value,
    )
}

/// max_i std_i²/kalman_i² − 1.
fn variance_penalty(std: &[f64], kalman: &[f64]) -> f64 {
    std.iter()
        .zip(kalman)
        .map(|(s, k)| if *k > 0.0 { (s / k).powi(2) - 1.0 } else { 0.0 })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The exact gain, covariance and stds of a one-output set given by its
/// characteristic polynomial.
fn measure_coefficients(
    problem: &NoiseProblem,
    coefficients: &[Rational],
) -> Option<(QMatrix, Vec<f64>)> {
    let l = ackermann(&problem.sys.a, &problem.sys.io, coefficients)?;
    let p = problem.covariance(&l)?;
    Some((l, stds(&p)))
}

/// A set rounded to decimals, measured exactly.
struct Rounded {
    decimals: u32,
    /// The rounded values as written.
    texts: Vec<String>,
    /// The characteristic polynomial of the rounded set.
    coefficients: Vec<Rational>,
    std: Vec<f64>,
    penalty: f64,
}

/// The fewest decimals (up to [`MAX_DECIMALS`]) at which the rounded
/// `raw` values satisfy `good` (given the exact stds); `coefficients_of`
/// turns rounded values into the characteristic polynomial.
fn round_until(
    problem: &NoiseProblem,
    kalman: &Kalman,
    raw: &[Rational],
    coefficients_of: &dyn Fn(&[Rational]) -> Vec<Rational>,
    good: &dyn Fn(&[f64]) -> bool,
) -> Option<Rounded> {
    let mut last = None;
    for d in 1..=MAX_DECIMALS {
        let (texts, vals): (Vec<String>, Vec<Rational>) =
            raw.iter().map(|x| round_decimal(x, d)).unzip();
        let coefficients = coefficients_of(&vals);
        if let Some((_, std)) = measure_coefficients(problem, &coefficients) {
            let done = good(&std);
            last = Some(Rounded {
                decimals: d,
                texts,
                coefficients,
                penalty: variance_penalty(&std, &kalman.std),
                std,
            });
            if done {
                break;
            }
        }
    }
    last
}

/// The recommended pole sets (one output; empty otherwise, see module docs).
pub fn recommend(problem: &NoiseProblem, kalman: &Kalman) -> Vec<Recommendation> {
    if problem.m() != 1 {
        return Vec::new();
    }
    let mut out = Vec::new();
    let noise_text = format!(
        "measurement std {}, process std {}",
        list(&problem.measurement_std),
        list(&problem.process_std)
    );
    // 1. The Kalman filter's own poles: real poles and the (re, im) of each
    // pair with im > 0, rounded; a pair is written through the exact
    // characteristic polynomial of the rounded poles.
    let real = kalman.poles.iter().all(|z| z.im == 0.0);
    let n_real = kalman.poles.iter().filter(|z| z.im == 0.0).count();
    let mut raw: Vec<Rational> = Vec::new();
    for z in kalman.poles.iter().filter(|z| z.im == 0.0) {
        raw.push(Rational::from_f64(z.re).unwrap_or_default());
    }
    for z in kalman.poles.iter().filter(|z| z.im > 0.0) {
        raw.push(Rational::from_f64(z.re).unwrap_or_default());
        raw.push(Rational::from_f64(z.im).unwrap_or_default());
    }
    let split = move |v: &[Rational]| -> Vec<Rational> {
        let pairs: Vec<(Rational, Rational)> = v[n_real..]
            .chunks(2)
            .map(|c| (c[0].clone(), c[1].clone()))
            .collect();
        q::poly_from_roots(&v[..n_real], &pairs)
    };
    let near_kalman = |std: &[f64]| variance_penalty(std, &kalman.std) <= TARGET_PENALTY;
    if let Some(Rounded {
        decimals,
        texts,
        coefficients: coeffs,
        std,
        penalty,
    }) = round_until(problem, kalman, &raw, &split, &near_kalman)
    {
        let poles = roots(&coeffs);
        let shown: Vec<String> = texts[..n_real]
            .iter()
            .cloned()
            .chain(
                texts[n_real..]
                    .chunks(2)
                    .map(|c| format!("{} ± {}i", c[0], c[1])),
            )
            .collect();
        let form = if real {
            SetForm::Values(texts)
        } else {
            SetForm::Coefficients(coeffs.iter().map(exact_decimal).collect())
        };
        out.push(Recommendation {
            name: "kalman".into(),
            comment: format!(
                "The steady-state Kalman filter's poles for the [noise] model ({noise_text}), \
                 written by `polesynth tune --write`: {}, rounded to {decimals} decimals{}; error \
                 variance at most {} above the Kalman filter's on every state (exact).",
                shown.join(", "),
                if real {
                    ""
                } else {
                    ", given by the exact characteristic polynomial of the rounded poles"
                },
                percent(penalty)
            ),
            form,
            decimals,
            poles,
            std,
            penalty,
        });
    }
    // 2. The best real poles, rounded until the exact cost is within a
    // relative TARGET_PENALTY of the unrounded optimum's.
    if !real {
        if let Some(best) = optimize::best_real(problem, kalman) {
            let raw: Vec<Rational> = best.iter().map(|x| optimize::exact(*x)).collect();
            let from_roots = |v: &[Rational]| q::poly_from_roots(v, &[]);
            let optimum = measure_coefficients(problem, &from_roots(&raw))
                .map(|(_, std)| optimize::cost_of_std(&std, &kalman.std));
            let close = |std: &[f64]| {
                optimum.is_some_and(|o| {
                    optimize::cost_of_std(std, &kalman.std) <= o * (1.0 + TARGET_PENALTY)
                })
            };
            if let Some(r) = round_until(problem, kalman, &raw, &from_roots, &close) {
                out.push(Recommendation {
                    name: "best_real".into(),
                    comment: format!(
                        "The real poles minimizing the mean error-variance ratio to the Kalman \
                         filter's for the [noise] model ({noise_text}), written by `polesynth \
                         tune --write`, rounded to {} decimals; error variance at most {} \
                         above the Kalman filter's on every state (exact).",
                        r.decimals,
                        percent(r.penalty)
                    ),
                    poles: roots(&r.coefficients),
                    form: SetForm::Values(r.texts),
                    decimals: r.decimals,
                    std: r.std,
                    penalty: r.penalty,
                });
            }
        }
    }
    out
}

/// The roots of z^n + c_{n−1} z^{n−1} + … + c_0 (companion eigenvalues).
pub fn roots(coefficients: &[Rational]) -> Vec<Complex<f64>> {
    let n = coefficients.len();
    let companion: QMatrix = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if j == n - 1 {
                        -coefficients[i].clone()
                    } else if i == j + 1 {
                        Rational::from(1)
                    } else {
                        Rational::new()
                    }
                })
                .collect()
        })
        .collect();
    eigenvalues(&companion)
}

/// An exact decimal (a rational whose denominator divides a power of 10)
/// as its full decimal string.
pub fn exact_decimal(q: &Rational) -> String {
    let mut k = 0u32;
    let mut scaled = q.clone();
    while *scaled.denom() != 1 && k < 4096 {
        scaled *= 10u32;
        k += 1;
    }
    round_decimal(q, k).0
}

fn list(v: &[Rational]) -> String {
    let parts: Vec<String> = v
        .iter()
        .map(|x| format!("{:.4e}", scalar::to_f64_nearest(x)))
        .collect();
    parts.join(", ")
}

/// A variance fraction as a percentage for comments and text.
pub fn percent(x: f64) -> String {
    format!("{:.2e} %", x.max(0.0) * 100.0)
}

/// The whole `tune` answer.
#[derive(Clone, Debug)]
pub struct TuneReport {
    pub states: Vec<String>,
    pub kalman: Kalman,
    pub pole_sets: Vec<(String, SetOutcome)>,
    pub recommended: Vec<Recommendation>,
    /// The double integrator's closed-form gain at the values and its
    /// largest relative difference to the numeric one.
    pub closed_form: Option<([f64; 2], f64)>,
}

/// A pair that loses rank at the values, reported at `key` (the matrix
/// that fails to reach every level), as a failed job.
pub(crate) fn rank_error(spec: &Spec, key: &str, e: impl std::fmt::Display) -> TuneError {
    let line = spec
        .line_of(key)
        .map(|l| format!(":{l}"))
        .unwrap_or_default();
    TuneError::Job(format!("{}{line}: key `{key}`: {e}", spec.path.display()))
}

/// Runs `tune` on a loaded spec at `values` (parameters and run-time
/// symbols given with `--set`).
pub fn tune(spec: &Spec, values: &Values) -> Result<TuneReport, TuneError> {
    let problem = NoiseProblem::from_spec(spec, values)?;
    // Where `place` reports an unobservable pair: the matrix C.
    system::check_levels(&problem.sys).map_err(|e| rank_error(spec, "system.C", e))?;
    let kalman = kalman(&problem)?;
    let pole_sets = evaluate(spec, &problem, &kalman, values)?;
    let recommended = recommend(&problem, &kalman);
    let closed_form = closed_form::recognize(spec).and_then(|di| {
        let eval = |e: &crate::algebra::expr::Expr| {
            system::eval_matrix(&[vec![e.clone()]], values, "closed form")
                .ok()
                .map(|m| scalar::to_f64_nearest(&m[0][0]))
        };
        let (t, g1, g2) = (eval(&di.t)?, eval(&di.g1)?, eval(&di.g2)?);
        let sv = scalar::to_f64_nearest(&problem.measurement_std[0]);
        let sw = scalar::to_f64_nearest(&problem.process_std[0]);
        let l = closed_form::gain(t, g1, g2, sv, sw)?;
        let numeric = to_f64(&kalman.gain);
        let diff = (0..2)
            .map(|i| ((l[i] - numeric[(i, 0)]) / numeric[(i, 0)]).abs())
            .fold(0.0, f64::max);
        Some((l, diff))
    });
    Ok(TuneReport {
        states: problem.states.clone(),
        kalman,
        pole_sets,
        recommended,
        closed_form,
    })
}

/// The gain as f64 rows.
pub fn gain_rows(l: &QMatrix) -> Vec<Vec<f64>> {
    l.iter()
        .map(|r| r.iter().map(scalar::to_f64_nearest).collect())
        .collect()
}

/// Used by the f64 optimizer: DMatrix of an exact matrix.
pub(crate) fn f64_matrix(m: &QMatrix) -> DMatrix<f64> {
    to_f64(m)
}
