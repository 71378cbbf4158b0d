//! Numeric exact pole placement at given parameter values, with verification.
//!
//! The system comes in exactly (rational entries at the spec's values). The
//! gain is computed by the decomposition in f64 ([`crate::epp`] with the
//! [`FloatBackend`]) and then verified two ways:
//!
//! * the eigenvalues of `A + L C` (or `A + B K`) in f64 and their largest
//!   distance to the requested poles;
//! * the characteristic polynomial of `A + L C` computed **exactly**, with the
//!   f64 gain converted to rationals without rounding, against the requested
//!   coefficients. For repeated poles (deadbeat above all) this is the figure
//!   to judge by: the eigenvalues of a nilpotent block move like the n-th root
//!   of a perturbation, so a gain whose coefficients are right to 1e-10 can
//!   show eigenvalues 1e-3 away from zero.
//!
//! Observability (controllability) is decided exactly, by the ranks of the
//! Kalman staircase `[B₀, A₀B₀, …]` over Q, before any floating-point work
//! ([`crate::system::check_levels`]); a rank loss is reported with the level
//! of the decomposition where it happens.

use crate::algebra::expr::Expr;
use crate::epp::{self, LevelPoles, PoleBlock};
use crate::linalg::float::FloatBackend;
use crate::linalg::q::{self, to_f64, QMatrix};
use crate::linalg::scalar;
use crate::spec::{PoleSet, PoleSpec, PoleValue, Spec};
use crate::system::values::eval_entry;
use crate::system::{self, EvalFailure, ExactSystem, Unobservable, Values};
use nalgebra::{Complex, DMatrix};
use rug::Rational;
use std::fmt;

pub mod robust;

/// Why a placement failed. All of these are failures of the job (exit 1),
/// not of the input's form.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PlaceError {
    /// The pair is not observable / controllable.
    NotObservable(Unobservable),
    /// The recursion failed in floating point (numerically singular level) or
    /// the poles do not fit the levels.
    Recursion(epp::EppError),
}

impl fmt::Display for PlaceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlaceError::NotObservable(e) => write!(f, "{e}"),
            PlaceError::Recursion(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for PlaceError {}

impl From<Unobservable> for PlaceError {
    fn from(e: Unobservable) -> Self {
        PlaceError::NotObservable(e)
    }
}

impl PlaceError {
    /// The error with the basis written in `names` (the spec's state names).
    pub fn with_states(self, names: &[String]) -> PlaceError {
        match self {
            PlaceError::NotObservable(e) => PlaceError::NotObservable(e.with_states(names)),
            e => e,
        }
    }
}

/// The gain and how well it does what was asked.
#[derive(Clone, Debug)]
pub struct Placement {
    /// `L` (`n × m`) for an observer, `K` (`m × n`) for a controller.
    pub gain: DMatrix<f64>,
    /// Eigenvalues of `A + L C` / `A + B K` (f64), sorted by real then
    /// imaginary part.
    pub spectrum: Vec<Complex<f64>>,
    /// The requested poles, in the same order as `spectrum` is matched.
    pub requested: Vec<Complex<f64>>,
    /// Largest distance between an achieved and its matched requested pole.
    pub max_pole_distance: f64,
    /// Requested characteristic polynomial `[c_0, …, c_{n−1}]` (monic).
    pub requested_charpoly: Vec<Rational>,
    /// Exact characteristic polynomial of the closed loop with the f64 gain.
    pub achieved_charpoly: Vec<Rational>,
    /// `max_i |achieved_i − requested_i|`.
    pub charpoly_abs_error: f64,
    /// `max_i |achieved_i − requested_i| / max(1, |requested_i|)`.
    pub charpoly_rel_error: f64,
    /// True when the gain came from the exact characteristic-polynomial
    /// form rounded to f64 (complex pairs with one output, `coefficients`),
    /// not from the f64 recursion.
    pub from_polynomial: bool,
    /// Why the requested poles are not stable ([`instability`]), when set
    /// by the caller.
    pub unstable: Option<String>,
    /// κ(V) and ‖gain‖₂ ([`robust::conditioning`]), when set by the caller
    /// (`place` sets it for every multi-output / multi-input pole set).
    pub conditioning: Option<robust::Conditioning>,
    /// For a robust pole set: κ(V) and ‖gain‖₂ of the decomposition's gain
    /// that the robust choice replaced.
    pub robust_from: Option<robust::Conditioning>,
}

/// The monic characteristic polynomial `[c_0, …, c_{n−1}]` with roots `poles`.
pub fn charpoly_of(poles: &[PoleBlock<Rational>]) -> Vec<Rational> {
    let mut reals = Vec::new();
    let mut pairs = Vec::new();
    for p in poles {
        match p {
            PoleBlock::Real(r) => reals.push(r.clone()),
            PoleBlock::Pair { re, im } => pairs.push((re.clone(), im.clone())),
        }
    }
    q::poly_from_roots(&reals, &pairs)
}

/// The exact gain (`L`, n×m, or `K`, m×n) placing `poles` for `sys`: the
/// decomposition run with the exact backend at rational values (rational
/// annihilators, the Moore–Penrose semi-inverse over Q, no rounding) — the
/// gain of `derive` at the values, without the symbolic detour.
pub fn exact_gain(sys: &ExactSystem, poles: &[PoleBlock<Rational>]) -> Result<QMatrix, String> {
    system::check_levels(sys).map_err(|e| e.to_string())?;
    if needs_polynomial(sys, poles) {
        return polynomial_gain(sys, &charpoly_of(poles)).map_err(|e| e.to_string());
    }
    let ring = crate::algebra::Ring::new::<&str>(&[]).map_err(|e| e.to_string())?;
    let mut be = crate::linalg::rational_function::ExactBackend::new(&ring);
    let k = |q: &Rational| crate::algebra::RationalFunction::constant(&ring, q.clone());
    let poles: Vec<PoleBlock<crate::algebra::RationalFunction>> = poles
        .iter()
        .map(|p| match p {
            PoleBlock::Real(r) => PoleBlock::Real(k(r)),
            PoleBlock::Pair { re, im } => PoleBlock::Pair {
                re: k(re),
                im: k(im),
            },
        })
        .collect();
    let solved = sys
        .to_backend(&be, k)
        .decompose(&mut be, &poles)
        .map_err(|e| e.to_string())?;
    if let Some(e) = be.error() {
        return Err(format!("engine: {e}"));
    }
    system::rows(&be, &solved.gain)
        .iter()
        .map(|row| {
            row.iter()
                .map(|x| x.eval_rational(&[]).map_err(|e| format!("engine: {e}")))
                .collect()
        })
        .collect()
}

/// True when `poles` must be placed through the characteristic polynomial:
/// complex pairs with a single output (input), where every level of the
/// decomposition takes one real pole.
pub fn needs_polynomial(sys: &ExactSystem, poles: &[PoleBlock<Rational>]) -> bool {
    sys.m() == 1 && poles.iter().any(|p| matches!(p, PoleBlock::Pair { .. }))
}

/// The gain for a monic characteristic polynomial (one output or input):
/// exact, from the coefficient form ([`crate::system::coefficients::numeric_gain`]),
/// then rounded to f64 — the f64 recursion cannot place a complex pair in
/// levels of size one.
pub fn polynomial_gain(
    sys: &ExactSystem,
    coefficients: &[Rational],
) -> Result<QMatrix, PlaceError> {
    system::check_levels(sys)?;
    system::coefficients::numeric_gain(sys, coefficients)
        .map_err(|e| PlaceError::Recursion(epp::EppError::Shape(e)))
}

/// Places the monic characteristic polynomial `coefficients` (`c_0` first)
/// for a single-output (single-input) `sys` and verifies the f64 gain: the
/// exact characteristic polynomial of the closed loop against the
/// coefficients, and the eigenvalues against the polynomial's roots
/// (computed in f64 from its companion matrix).
pub fn place_polynomial(
    sys: &ExactSystem,
    coefficients: &[Rational],
) -> Result<Placement, PlaceError> {
    let gain = to_f64(&polynomial_gain(sys, coefficients)?);
    let c: Vec<f64> = coefficients.iter().map(scalar::to_f64_nearest).collect();
    let roots = polynomial_roots(&c);
    Ok(Placement {
        from_polynomial: true,
        ..verify_against(sys, &gain, coefficients.to_vec(), roots)
    })
}

/// The roots of the monic `z^n + c_{n−1} z^{n−1} + … + c_0` in f64, by the
/// Durand–Kerner iteration (a fixed number of sweeps, so it always ends;
/// nalgebra's eigenvalue iteration does not end on an exactly nilpotent
/// companion matrix). Repeated roots come out to about ε^(1/k), as any
/// method gives them; the requested-pole distance is only a second check
/// beside the exact characteristic polynomial.
fn polynomial_roots(c: &[f64]) -> Vec<Complex<f64>> {
    let n = c.len();
    let eval = |z: Complex<f64>| {
        let mut v = Complex::new(1.0, 0.0);
        for k in (0..n).rev() {
            v = v * z + c[k];
        }
        v
    };
    // Start on a circle enclosing every root (Cauchy's bound), off the axes.
    let radius = 1.0 + c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut z: Vec<Complex<f64>> = (0..n)
        .map(|k| {
            Complex::from_polar(
                radius,
                0.4 + 2.0 * std::f64::consts::PI * k as f64 / n as f64,
            )
        })
        .collect();
    for _ in 0..2000 {
        let mut moved = 0.0f64;
        for i in 0..n {
            let mut den = Complex::new(1.0, 0.0);
            for j in 0..n {
                if j != i {
                    den *= z[i] - z[j];
                }
            }
            if den.norm() == 0.0 {
                continue;
            }
            let step = eval(z[i]) / den;
            if step.re.is_finite() && step.im.is_finite() {
                z[i] -= step;
                moved = moved.max(step.norm());
            }
        }
        if moved <= 1e-17 * radius {
            break;
        }
    }
    // Real roots exactly real, pairs exactly conjugate, when within round-off.
    for r in &mut z {
        if r.im.abs() <= 1e-12 * radius {
            r.im = 0.0;
        }
    }
    z.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    z
}

/// Places `poles` (exact) for `sys` (exact) in f64 and verifies the result.
pub fn place(sys: &ExactSystem, poles: &[PoleBlock<Rational>]) -> Result<Placement, PlaceError> {
    let n = sys.n();
    let sizes = system::check_levels(sys)?;
    if needs_polynomial(sys, poles) {
        let gain = to_f64(&polynomial_gain(sys, &charpoly_of(poles))?);
        return Ok(Placement {
            from_polynomial: true,
            ..verify(sys, &gain, poles)
        });
    }
    // A pole set that cannot fit the levels is bad input: say so before
    // any floating-point work.
    LevelPoles::arrange(&sizes, poles)
        .map_err(|e| PlaceError::Recursion(epp::EppError::Poles(e)))?;
    // Shift by the mean eigenvalue s = trace(A)/n, exactly, before rounding.
    // The recursion is shift-invariant (P_k B_k = 0 keeps every B_k, and so
    // the gain, unchanged when A_k and the poles shift together), and for a
    // discretized model A = I + h A_c the shifted matrix holds the small part
    // h A_c to full relative precision instead of burying it under I.
    // Measured on the paper's channel (h = 0.1, 0.5, 1): l1 = −4 comes out
    // exact instead of 1 ulp off, coefficient errors equal or smaller.
    let mut shifted_sys = sys.clone();
    let mut trace = Rational::new();
    for (i, row) in shifted_sys.a.iter().enumerate() {
        trace += &row[i];
    }
    let shift = trace / Rational::from(n as u32);
    for (i, row) in shifted_sys.a.iter_mut().enumerate() {
        row[i] -= &shift;
    }
    let shifted: Vec<PoleBlock<f64>> = poles
        .iter()
        .map(|p| match p {
            PoleBlock::Real(r) => {
                PoleBlock::Real(scalar::to_f64_nearest(&Rational::from(r - &shift)))
            }
            PoleBlock::Pair { re, im } => PoleBlock::Pair {
                re: scalar::to_f64_nearest(&Rational::from(re - &shift)),
                im: scalar::to_f64_nearest(im),
            },
        })
        .collect();
    let mut be = FloatBackend::default();
    let solved = shifted_sys
        .to_backend(&be, scalar::to_f64_nearest)
        .decompose(&mut be, &shifted)
        .map_err(PlaceError::Recursion)?;
    if solved.sizes != sizes {
        // The f64 ranks disagree with the exact staircase: the problem is
        // numerically too close to a structural change to be trusted.
        return Err(PlaceError::Recursion(epp::EppError::Shape(format!(
            "in f64 the levels take {:?} poles, exactly {sizes:?}: the model is numerically \
             too close to losing observability at these values",
            solved.sizes
        ))));
    }
    let gain = solved.gain;
    Ok(verify(sys, &gain, poles))
}

/// A robust placement ([`robust`]) and the decomposition's, side by side.
#[derive(Clone, Debug)]
pub struct RobustPlacement {
    /// The robust gain rounded once to f64, verified like any placement.
    pub placement: Placement,
    /// The exact robust gain (the synthesis' shape).
    pub exact: QMatrix,
    /// The frozen parameter vectors ([`robust::RobustGain::params`]).
    pub params: Vec<Vec<Rational>>,
    /// The decomposition's gain for the same poles, for comparison.
    pub decomposition: Placement,
    /// κ(V) and ‖gain‖₂ of the decomposition's gain.
    pub decomposition_conditioning: robust::Conditioning,
}

/// Why a robust placement failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RobustPlaceError {
    /// The decomposition failed (as in [`place`]).
    Place(PlaceError),
    /// The poles admit no robust choice (a pole repeated more than m times,
    /// a rank loss at a pole).
    Robust(robust::RobustError),
}

impl fmt::Display for RobustPlaceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RobustPlaceError::Place(e) => write!(f, "{e}"),
            RobustPlaceError::Robust(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RobustPlaceError {}

/// Places `poles` robustly ([`robust::robust_gain`], started also from the
/// decomposition's eigenvectors): the gain is exact over Q and rounded to
/// f64 once; the decomposition's placement comes along for comparison.
pub fn place_robust(
    sys: &ExactSystem,
    poles: &[PoleBlock<Rational>],
) -> Result<RobustPlacement, RobustPlaceError> {
    let decomposition = place(sys, poles).map_err(RobustPlaceError::Place)?;
    let decomposition_conditioning = robust::conditioning(sys, &decomposition.gain, poles);
    let found = robust::robust_gain(sys, poles, Some(&decomposition.gain))
        .map_err(RobustPlaceError::Robust)?;
    let gain = to_f64(&found.gain);
    Ok(RobustPlacement {
        placement: verify(sys, &gain, poles),
        exact: found.gain,
        params: found.params,
        decomposition,
        decomposition_conditioning,
    })
}

/// Verification of a gain of the right shape against requested poles.
pub fn verify(sys: &ExactSystem, gain: &DMatrix<f64>, poles: &[PoleBlock<Rational>]) -> Placement {
    let mut wanted: Vec<Complex<f64>> = Vec::new();
    for p in poles {
        match p {
            PoleBlock::Real(r) => wanted.push(Complex::new(scalar::to_f64_nearest(r), 0.0)),
            PoleBlock::Pair { re, im } => {
                let (re, im) = (scalar::to_f64_nearest(re), scalar::to_f64_nearest(im).abs());
                wanted.push(Complex::new(re, -im));
                wanted.push(Complex::new(re, im));
            }
        }
    }
    verify_against(sys, gain, charpoly_of(poles), wanted)
}

/// Verification against a requested characteristic polynomial (exact) and
/// the requested poles (f64).
fn verify_against(
    sys: &ExactSystem,
    gain: &DMatrix<f64>,
    requested_charpoly: Vec<Rational>,
    wanted: Vec<Complex<f64>>,
) -> Placement {
    let exact_gain: QMatrix = (0..gain.nrows())
        .map(|i| {
            (0..gain.ncols())
                .map(|j| Rational::from_f64(gain[(i, j)]).unwrap_or_default())
                .collect()
        })
        .collect();
    let closed = sys.closed_loop(&exact_gain);
    let achieved_charpoly = q::charpoly(&closed);

    let mut abs_err = 0.0f64;
    let mut rel_err = 0.0f64;
    for (got, want) in achieved_charpoly.iter().zip(&requested_charpoly) {
        let d = Rational::from(got - want).abs().to_f64();
        abs_err = abs_err.max(d);
        rel_err = rel_err.max(d / want.clone().abs().to_f64().max(1.0));
    }

    let mut spectrum: Vec<Complex<f64>> = to_f64(&closed)
        .complex_eigenvalues()
        .iter()
        .copied()
        .collect();
    spectrum.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    let (requested, max_pole_distance) = match_poles(&spectrum, wanted);
    Placement {
        gain: gain.clone(),
        spectrum,
        requested,
        max_pole_distance,
        requested_charpoly,
        achieved_charpoly,
        charpoly_abs_error: abs_err,
        charpoly_rel_error: rel_err,
        from_polynomial: false,
        unstable: None,
        conditioning: None,
        robust_from: None,
    }
}

/// Matches each achieved eigenvalue with a requested pole (closest pairs
/// first) and returns the requested poles in the order of `achieved`, with the
/// largest matched distance.
fn match_poles(achieved: &[Complex<f64>], wanted: Vec<Complex<f64>>) -> (Vec<Complex<f64>>, f64) {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, a) in achieved.iter().enumerate() {
        for (j, w) in wanted.iter().enumerate() {
            pairs.push(((a - w).norm(), i, j));
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    let mut used_a = vec![false; achieved.len()];
    let mut used_w = vec![false; wanted.len()];
    let mut out = vec![Complex::new(f64::NAN, f64::NAN); achieved.len()];
    let mut worst = 0.0f64;
    for (d, i, j) in pairs {
        if !used_a[i] && !used_w[j] {
            used_a[i] = true;
            used_w[j] = true;
            out[i] = wanted[j];
            worst = worst.max(d);
        }
    }
    (out, worst)
}

/// How a pole set turns into exact numeric poles.
#[derive(Clone, Debug, PartialEq)]
pub enum NumericPoles {
    Poles(Vec<PoleBlock<Rational>>),
    /// `coefficients`: the monic characteristic polynomial, `[c_0, …, c_{n−1}]`.
    Polynomial(Vec<Rational>),
    /// The pole set cannot be placed numerically as given; the reason.
    Unavailable(String),
}

/// The exact poles of a pole set at `values` (which may include pole symbols).
pub fn numeric_poles(
    set: &PoleSet,
    values: &Values,
    set_index: usize,
) -> Result<NumericPoles, EvalFailure> {
    let key = format!("poles[{set_index}]");
    let fail = |what: &str, e: &Expr, err: crate::algebra::expr::EvalError| EvalFailure {
        key: format!("{key}.{what}"),
        table_key: key.clone(),
        message: format!("`{e}` cannot be evaluated: {err}"),
    };
    match &set.poles {
        PoleSpec::Values(vals) => {
            let mut out = Vec::with_capacity(vals.len());
            for v in vals {
                out.push(match v {
                    PoleValue::Real(e) => {
                        PoleBlock::Real(eval_entry(e, values).map_err(|x| fail("values", e, x))?)
                    }
                    PoleValue::Complex { re, im } => PoleBlock::Pair {
                        re: eval_entry(re, values).map_err(|x| fail("values", re, x))?,
                        im: eval_entry(im, values).map_err(|x| fail("values", im, x))?,
                    },
                });
            }
            Ok(NumericPoles::Poles(out))
        }
        PoleSpec::Symbols(syms) => {
            if let Some(why) = without_values(syms, values, "symbolic poles") {
                return Ok(NumericPoles::Unavailable(why));
            }
            Ok(NumericPoles::Poles(
                syms.iter()
                    .map(|s| {
                        let v = values.iter().find(|(n, _)| n == s).map(|(_, v)| v.clone());
                        PoleBlock::Real(v.unwrap_or_default())
                    })
                    .collect(),
            ))
        }
        PoleSpec::Coefficients {
            coefficients,
            arguments,
        } => {
            if let Some(why) = without_values(arguments, values, "run-time coefficient arguments") {
                return Ok(NumericPoles::Unavailable(why));
            }
            let mut out = Vec::with_capacity(coefficients.len());
            for (j, e) in coefficients.iter().enumerate() {
                out.push(
                    eval_entry(e, values).map_err(|x| fail(&format!("coefficients[{j}]"), e, x))?,
                );
            }
            Ok(NumericPoles::Polynomial(out))
        }
    }
}

/// Why `names` cannot be evaluated at `values` (`what` without values,
/// and the `--set` flags that would give them), or `None` when all have one.
fn without_values(names: &[String], values: &Values, what: &str) -> Option<String> {
    let missing: Vec<String> = names
        .iter()
        .filter(|s| !values.iter().any(|(n, _)| n == *s))
        .map(|s| format!("--set {s}=…"))
        .collect();
    (!missing.is_empty()).then(|| {
        format!(
            "{what} without values: give them with {}",
            missing.join(" ")
        )
    })
}

/// Why the pole set is not stable at `values` (some |p| ≥ 1), decided
/// exactly; `None` when every pole is strictly inside the unit circle, or
/// when the poles are not numeric at `values` (symbolic poles or run-time
/// coefficients without values: the generated code takes them at run time).
///
/// A real pole is checked as |p| ≥ 1, a pair as re² + im² ≥ 1, and a
/// `coefficients` set by the Schur–Cohn recursion over Q ([`schur_stable`]).
/// The message says what fails to decay: an observer's estimation error,
/// a controller's closed-loop state.
pub fn instability(
    set: &PoleSet,
    values: &Values,
    set_index: usize,
    synthesis: crate::spec::Synthesis,
) -> Option<String> {
    let one = Rational::from(1);
    let decays = match synthesis {
        crate::spec::Synthesis::Observer => "the estimation error",
        crate::spec::Synthesis::Controller => "the closed-loop state",
    };
    match numeric_poles(set, values, set_index).ok()? {
        NumericPoles::Poles(poles) => {
            let bad: Vec<String> = poles
                .iter()
                .filter_map(|p| match p {
                    PoleBlock::Real(r) => (Rational::from(r.abs_ref()) >= one).then(|| format!("{r}")),
                    PoleBlock::Pair { re, im } => {
                        let m2 = Rational::from(re * re) + Rational::from(im * im);
                        (m2 >= one).then(|| format!("{re} ± {}i (|p|² = {m2})", Rational::from(im.abs_ref())))
                    }
                })
                .collect();
            (!bad.is_empty()).then(|| {
                format!(
                    "pole set `{}` is not stable: {} on or outside the unit circle (|p| ≥ 1), so \
                     {decays} does not decay",
                    set.name,
                    bad.join(", ")
                )
            })
        }
        NumericPoles::Polynomial(c) => (!schur_stable(&c)).then(|| {
            format!(
                "pole set `{}` is not stable: its characteristic polynomial has a root with |p| ≥ 1 \
                 (Schur–Cohn test, exact), so {decays} does not decay",
                set.name
            )
        }),
        NumericPoles::Unavailable(_) => None,
    }
}

/// Whether every root of the monic `z^n + c_{n−1} z^{n−1} + … + c_0`
/// (`coefficients = [c_0, …]`) lies strictly inside the unit circle: the
/// Schur–Cohn recursion, exact over Q. With `a` the coefficients (leading
/// `a_n`), the roots are inside iff |a_0| < |a_n| and the same holds for
/// `(a_n p(z) − a_0 p*(z)) / z`, `p*` the reversed polynomial.
pub fn schur_stable(coefficients: &[Rational]) -> bool {
    let mut a: Vec<Rational> = coefficients.to_vec();
    a.push(Rational::from(1));
    while a.len() > 1 {
        let n = a.len() - 1;
        let (a0, an) = (a[0].clone(), a[n].clone());
        if Rational::from(a0.abs_ref()) >= Rational::from(an.abs_ref()) {
            return false;
        }
        // b_i = a_n a_{i+1} − a_0 a_{n−1−i}, i = 0..n−1.
        a = (0..n)
            .map(|i| Rational::from(&an * &a[i + 1]) - Rational::from(&a0 * &a[n - 1 - i]))
            .collect();
    }
    true
}

/// [`instability`] of pole set `set_index` at the spec's `[values]`
/// (`None` when a parameter has no value: then nothing can be decided).
pub fn instability_at_spec_values(spec: &Spec, set_index: usize) -> Option<String> {
    let values: Vec<(String, Rational)> = spec
        .parameters
        .iter()
        .cloned()
        .zip(spec.numeric_values(&[]).ok()?)
        .collect();
    instability(
        &spec.pole_sets[set_index],
        &values,
        set_index,
        spec.synthesis,
    )
}

#[cfg(test)]
mod stability_tests {
    use super::*;

    fn q(s: &str) -> Rational {
        crate::spec::parse_constant(s).unwrap()
    }

    #[test]
    fn schur_cohn_agrees_with_the_roots() {
        // (z − 0.5)(z − 0.6): inside; z − 1.2: outside; z² + 1: on the circle;
        // z² − 1.6 z + 0.68: the pair 0.8 ± 0.2i, |p|² = 0.68.
        assert!(schur_stable(&[q("0.3"), q("-1.1")]));
        assert!(!schur_stable(&[q("-1.2")]));
        assert!(!schur_stable(&[q("1"), q("0")]));
        assert!(schur_stable(&[q("0.68"), q("-1.6")]));
        // Polynomials built from known roots: stable exactly when every
        // root has |p| < 1 (reals and pairs on a grid that includes the
        // circle itself, where the test must say "not stable").
        let reals = ["-1.5", "-1", "-0.5", "0", "0.9", "1", "1.2"];
        let pairs = [
            ("0.6", "0.8"),
            ("0.5", "0.5"),
            ("0", "1.1"),
            ("-0.9", "0.1"),
        ];
        for r1 in reals {
            for r2 in reals {
                for (re, im) in pairs {
                    let c = q::poly_from_roots(&[q(r1), q(r2)], &[(q(re), q(im))]);
                    let inside = |x: Rational| x < 1;
                    let want = inside(Rational::from(q(r1).abs_ref()))
                        && inside(Rational::from(q(r2).abs_ref()))
                        && inside(q(re) * q(re) + q(im) * q(im));
                    assert_eq!(schur_stable(&c), want, "{r1} {r2} {re}±{im}i");
                }
            }
        }
    }
}
