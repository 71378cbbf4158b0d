//! The LQR reference of a controller spec with `[cost]`: the optimal state
//! feedback u = K x of x⁺ = A x + B u for J = Σ xᵀ Q x + uᵀ R u, and every
//! pole set's cost against it.
//!
//! **Duality.** The control Riccati equation
//! X = Aᵀ X A + Q − Aᵀ X B (R + Bᵀ X B)⁻¹ Bᵀ X A, K = −(R + Bᵀ X B)⁻¹ Bᵀ X A,
//! is the filter equation of [`riccati`] for the pair (Aᵀ, Bᵀ): with
//! 𝒜 = Aᵀ, 𝒞 = Bᵀ, P = 𝒜 P 𝒜ᵀ + Q − 𝒜 P 𝒞ᵀ (𝒞 P 𝒞ᵀ + R)⁻¹ 𝒞 P 𝒜ᵀ and
//! L = −𝒜 P 𝒞ᵀ (𝒞 P 𝒞ᵀ + R)⁻¹ = Kᵀ. So the same doubling solver gives X and
//! K = Lᵀ, and the same exact check verifies it: the f64 gain taken exactly,
//! its cost matrix solved exactly over Q — X_K = (A + B K)ᵀ X_K (A + B K) +
//! Q + Kᵀ R K, the filter's Lyapunov equation with F = (A + B K)ᵀ — one
//! exact Newton (Hewer) step, rounded to 128 bits, and its cost matrix X₁
//! with X* ≤ X₁ ≤ X_K.
//!
//! **Cost.** A gain K with A + B K stable costs J(x₀) = x₀ᵀ X_K x₀ from x₀.
//! The figure compared is x₀ᵀ X_K x₀ for the spec's `[initial]` state when
//! it gives one (nonzero), else trace X_K (the expected cost of x₀ with
//! identity covariance). Both are exact rationals, shown in f64.

use super::riccati;
use super::TuneError;
use crate::linalg::q::{self, to_f64, QMatrix};
use crate::linalg::scalar;
use crate::place::{self, NumericPoles};
use crate::spec::{Spec, Synthesis};
use crate::system::{self, ExactSystem, Values};
use nalgebra::Complex;
use rug::Rational;

/// The LQR problem at exact values.
#[derive(Clone, Debug)]
pub struct LqrProblem {
    /// A (n×n) and B (n×p).
    pub sys: ExactSystem,
    pub q: QMatrix,
    pub r: QMatrix,
    /// The state x₀ the cost is measured from (`None`: trace).
    pub x0: Option<Vec<Rational>>,
    pub states: Vec<String>,
}

/// The verified LQR gain.
#[derive(Clone, Debug)]
pub struct Lqr {
    /// K (p×n), refined exactly (128 significant bits).
    pub gain: QMatrix,
    /// Its exact cost matrix X (n×n).
    pub x: QMatrix,
    /// The scalar cost (x₀ᵀ X x₀ or trace X), exact.
    pub cost: Rational,
    /// eig(A + B K).
    pub poles: Vec<Complex<f64>>,
    pub residual: f64,
    pub steps: usize,
    pub cost_agreement: f64,
    pub gain_agreement: f64,
}

/// One controller pole set against the LQR.
#[derive(Clone, Debug, PartialEq)]
pub enum LqrOutcome {
    /// Its exact cost and the ratio to the optimum's.
    Measured {
        cost: f64,
        ratio: f64,
    },
    /// A + B K is not stable: infinite cost.
    Unstable,
    Skipped(String),
}

/// Everything `tune` reports for a controller.
#[derive(Clone, Debug)]
pub struct LqrReport {
    pub states: Vec<String>,
    pub lqr: Lqr,
    /// "initial" or "trace": what `cost` measures.
    pub measure: &'static str,
    pub pole_sets: Vec<(String, LqrOutcome)>,
    /// The pole set of least cost, if any was measured.
    pub recommended: Option<String>,
}

fn is_symmetric(m: &QMatrix) -> bool {
    (0..m.len()).all(|i| (0..m.len()).all(|j| m[i][j] == m[j][i]))
}

/// Exact definiteness of a symmetric matrix by symmetric elimination (LDLᵀ
/// with pivoting on the diagonal): `Some(true)` positive definite,
/// `Some(false)` positive semidefinite but singular, `None` indefinite.
fn definiteness(m: &QMatrix) -> Option<bool> {
    let n = m.len();
    let mut a = m.clone();
    let mut definite = true;
    let mut done = vec![false; n];
    for _ in 0..n {
        // The largest remaining diagonal pivot.
        let Some(k) = (0..n)
            .filter(|&i| !done[i])
            .max_by(|&i, &j| a[i][i].cmp(&a[j][j]))
        else {
            break;
        };
        if a[k][k] < 0 {
            return None;
        }
        if a[k][k] == 0 {
            // Then every remaining entry of row k must vanish.
            if (0..n).any(|j| !done[j] && a[k][j] != 0) {
                return None;
            }
            definite = false;
            done[k] = true;
            continue;
        }
        done[k] = true;
        let piv = a[k][k].clone();
        for i in 0..n {
            if done[i] || a[i][k] == 0 {
                continue;
            }
            let f = Rational::from(&a[i][k] / &piv);
            for j in 0..n {
                if !done[j] {
                    let t = Rational::from(&f * &a[k][j]);
                    a[i][j] -= t;
                }
            }
        }
    }
    Some(definite)
}

impl LqrProblem {
    /// The controller spec's LQR problem at `values`.
    pub fn from_spec(spec: &Spec, values: &Values) -> Result<LqrProblem, TuneError> {
        let line = |key: &str| {
            spec.line_of(key)
                .map(|l| format!(":{l}"))
                .unwrap_or_default()
        };
        let input = |key: &str, msg: String| {
            TuneError::Input(format!(
                "{}{}: key `{key}`: {msg}",
                spec.path.display(),
                line(key)
            ))
        };
        if spec.synthesis != Synthesis::Controller {
            return Err(input("synthesis", "the LQR is for controller specs".into()));
        }
        let Some(cost) = &spec.cost else {
            return Err(input(
                "cost",
                "tune designs a controller against a quadratic cost: give [cost] with `Q` \
                 (n×n, symmetric ≥ 0) and `R` (p×p, symmetric > 0)"
                    .into(),
            ));
        };
        let at = |e: system::EvalFailure| input(&e.key, e.message);
        let sys = ExactSystem::for_f64(spec, values).map_err(at)?;
        let qm = system::eval_matrix(&cost.q, values, "cost.Q").map_err(at)?;
        let rm = system::eval_matrix(&cost.r, values, "cost.R").map_err(at)?;
        if !is_symmetric(&qm) {
            return Err(input("cost.Q", "Q is not symmetric at the values".into()));
        }
        if !is_symmetric(&rm) {
            return Err(input("cost.R", "R is not symmetric at the values".into()));
        }
        if definiteness(&qm).is_none() {
            return Err(input(
                "cost.Q",
                "Q is not positive semidefinite at the values (exact)".into(),
            ));
        }
        if definiteness(&rm) != Some(true) {
            return Err(input(
                "cost.R",
                "R is not positive definite at the values (exact): every input must cost".into(),
            ));
        }
        let states = spec.state_names();
        let x0: Vec<Rational> = states
            .iter()
            .map(|s| {
                spec.initial
                    .iter()
                    .find(|(n, _)| n == s)
                    .map(|(_, v)| v.clone())
                    .unwrap_or_default()
            })
            .collect();
        let x0 = x0.iter().any(|v| *v != 0).then_some(x0);
        Ok(LqrProblem {
            sys,
            q: qm,
            r: rm,
            x0,
            states,
        })
    }

    /// The exact cost matrix X_K of a gain, `None` when A + B K is unstable.
    pub fn cost_matrix(&self, k: &QMatrix) -> Option<QMatrix> {
        let at = q::transpose(&self.sys.a);
        let bt = q::transpose(&self.sys.io);
        riccati::error_covariance(&at, &bt, &self.q, &self.r, &q::transpose(k))
    }

    /// The scalar cost of a cost matrix.
    pub fn scalar(&self, x: &QMatrix) -> Rational {
        match &self.x0 {
            Some(x0) => {
                let mut s = Rational::new();
                for i in 0..x0.len() {
                    for j in 0..x0.len() {
                        s += Rational::from(&x0[i] * &x0[j]) * &x[i][j];
                    }
                }
                s
            }
            None => {
                let mut s = Rational::new();
                for (i, row) in x.iter().enumerate() {
                    s += &row[i];
                }
                s
            }
        }
    }
}

/// The verified LQR gain of `problem`.
pub fn lqr(problem: &LqrProblem) -> Result<Lqr, TuneError> {
    let at = q::transpose(&problem.sys.a);
    let bt = q::transpose(&problem.sys.io);
    let sol = riccati::solve_dare(
        &to_f64(&at),
        &to_f64(&bt),
        &to_f64(&problem.q),
        &to_f64(&problem.r),
    )
    .map_err(|e| {
        TuneError::Job(format!(
            "LQR: {}",
            e.to_string()
                .replace("Kalman filter", "LQR closed loop")
                .replace(
                    "process noise does not excite",
                    "state weight Q does not see"
                )
                .replace("give that mode process noise", "weigh that mode in Q")
        ))
    })?;
    let refined =
        riccati::refine_exact(&at, &bt, &problem.q, &problem.r, &sol.gain).ok_or_else(|| {
            TuneError::Job(
                "the exact check of the LQR gain failed: its cost has no steady state over Q \
             (A + B K not stable)"
                    .into(),
            )
        })?;
    let gain = q::transpose(&refined.gain);
    let f = problem.sys.closed_loop(&gain);
    Ok(Lqr {
        poles: super::eigenvalues(&f),
        cost: problem.scalar(&refined.p),
        x: refined.p,
        gain,
        residual: sol.residual,
        steps: sol.steps,
        cost_agreement: refined.variance_agreement,
        gain_agreement: refined.gain_agreement,
    })
}

/// The exact gain of a controller pole set at `values`.
pub fn pole_set_gain(
    spec: &Spec,
    sys: &ExactSystem,
    index: usize,
    values: &Values,
) -> Result<Result<QMatrix, String>, TuneError> {
    let set = &spec.pole_sets[index];
    let placed = place::numeric_poles(set, values, index).map_err(|e| {
        TuneError::Input(format!(
            "{}: key `{}`: {}",
            spec.path.display(),
            e.key,
            e.message
        ))
    })?;
    Ok(match placed {
        NumericPoles::Unavailable(why) => Err(why),
        NumericPoles::Polynomial(c) => place::polynomial_gain(sys, &c).map_err(|e| e.to_string()),
        NumericPoles::Poles(poles) => crate::place::exact_gain(sys, &poles),
    })
}

/// `tune` for a controller spec with `[cost]`.
pub fn tune(spec: &Spec, values: &Values) -> Result<LqrReport, TuneError> {
    let problem = LqrProblem::from_spec(spec, values)?;
    system::check_levels(&problem.sys).map_err(|e| super::rank_error(spec, "system.B", e))?;
    let opt = lqr(&problem)?;
    let mut pole_sets = Vec::new();
    let mut best: Option<(f64, String)> = None;
    for (i, set) in spec.pole_sets.iter().enumerate() {
        let outcome = match pole_set_gain(spec, &problem.sys, i, values)? {
            Err(why) => LqrOutcome::Skipped(why),
            Ok(k) => match problem.cost_matrix(&k) {
                None => LqrOutcome::Unstable,
                Some(x) => {
                    let c = problem.scalar(&x);
                    let ratio = if opt.cost > 0 {
                        scalar::to_f64_nearest(&(Rational::from(&c / &opt.cost)))
                    } else {
                        1.0
                    };
                    let cost = scalar::to_f64_nearest(&c);
                    if best.as_ref().is_none_or(|(r, _)| ratio < *r) {
                        best = Some((ratio, set.name.clone()));
                    }
                    LqrOutcome::Measured { cost, ratio }
                }
            },
        };
        pole_sets.push((set.name.clone(), outcome));
    }
    Ok(LqrReport {
        states: problem.states.clone(),
        measure: if problem.x0.is_some() {
            "initial"
        } else {
            "trace"
        },
        lqr: opt,
        pole_sets,
        recommended: best.map(|(_, n)| n),
    })
}
