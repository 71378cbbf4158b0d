//! The spec's system at exact parameter values: every entry evaluated over
//! Q, refused with its key when it cannot be (a pole of the entry, a value
//! too large to compute with, no faithful f64 image for an f64 command).

use super::ExactSystem;
use crate::algebra::expr::Expr;
use crate::linalg::q::QMatrix;
use crate::linalg::scalar;
use crate::spec::{Spec, Synthesis};
use rug::Rational;

/// A spec entry that could not be evaluated at the numeric values.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EvalFailure {
    /// Dotted key of the entry, e.g. `system.A[1][3]` (0-based indices, as
    /// the spec module's keys).
    pub key: String,
    /// The TOML key whose line locates it.
    pub table_key: String,
    pub message: String,
}

/// The symbol table of a numeric evaluation: names and exact values.
pub type Values = [(String, Rational)];

pub use crate::spec::eval_entry;

/// The matrix `m` at exact `values`; errors name the entry's key (`key[i][j]`).
pub fn eval_matrix(m: &[Vec<Expr>], values: &Values, key: &str) -> Result<QMatrix, EvalFailure> {
    super::map_entries(m, |i, j, e| {
        eval_entry(e, values).map_err(|err| EvalFailure {
            key: format!("{key}[{i}][{j}]"),
            table_key: key.to_string(),
            message: format!(
                "row {}, column {}: `{e}` cannot be evaluated at the given values: {err}",
                i + 1,
                j + 1
            ),
        })
    })
}

/// Why `q` has no faithful f64 image, or `None` when it has one: it rounds
/// to a finite number and, unless it is zero, to a normal one (a subnormal
/// keeps fewer than 53 significant bits, so the f64 path would start with a
/// relative error far above one rounding).
pub fn not_representable_in_f64(q: &Rational) -> Option<&'static str> {
    let x = scalar::to_f64_nearest(q);
    if !x.is_finite() {
        Some("its magnitude exceeds the largest f64 (about 1.8e308)")
    } else if *q != 0 && x.abs() < f64::MIN_POSITIVE {
        Some("it is nonzero and below the smallest normal f64 (about 2.2e-308)")
    } else {
        None
    }
}

impl ExactSystem {
    /// The spec's system at exact parameter values, for a command that
    /// computes in f64 (`place`, `simulate`, `tune`, the conditioning note):
    /// every parameter value and every matrix entry must have a faithful f64
    /// image. Without this check a value such as `1e400` reached the f64
    /// decomposition as infinity and surfaced as a rank loss or a NaN.
    /// `derive` and `generate` work exactly and use [`ExactSystem::from_spec`].
    pub fn for_f64(spec: &Spec, values: &Values) -> Result<ExactSystem, EvalFailure> {
        for (name, q) in values {
            if let Some(why) = not_representable_in_f64(q) {
                return Err(EvalFailure {
                    key: format!("values.{name}"),
                    table_key: "values".into(),
                    message: format!(
                        "the value of `{name}` is not representable in f64: {why}; \
                         the numeric commands compute in f64 (`derive` and `generate` are exact)"
                    ),
                });
            }
        }
        let sys = ExactSystem::from_spec(spec, values)?;
        let key = match spec.synthesis {
            Synthesis::Observer => "system.C",
            Synthesis::Controller => "system.B",
        };
        for (m, key) in [(&sys.a, "system.A"), (&sys.io, key)] {
            for (i, row) in m.iter().enumerate() {
                for (j, q) in row.iter().enumerate() {
                    if let Some(why) = not_representable_in_f64(q) {
                        return Err(EvalFailure {
                            key: format!("{key}[{i}][{j}]"),
                            table_key: key.to_string(),
                            message: format!(
                                "row {}, column {}: the entry's value at the given values is not \
                                 representable in f64: {why}",
                                i + 1,
                                j + 1
                            ),
                        });
                    }
                }
            }
        }
        Ok(sys)
    }

    /// The spec's system at exact parameter values.
    pub fn from_spec(spec: &Spec, values: &Values) -> Result<ExactSystem, EvalFailure> {
        let (a, b) = discrete_at(spec, values)?;
        let io = match spec.synthesis {
            Synthesis::Observer => {
                let c = eval_matrix(spec.io(), values, "system.C")?;
                // A current estimator's gain is placed with C A
                // (`field::placed_output_map`), here with the discrete A at
                // the values (the hold's, where it is computed numerically).
                match spec.emit.estimator {
                    crate::spec::Estimator::Predictor => c,
                    crate::spec::Estimator::Current => crate::linalg::q::mul(&c, &a),
                }
            }
            Synthesis::Controller => b.expect("a controller has B"),
        };
        Ok(ExactSystem {
            synthesis: spec.synthesis,
            a,
            io,
        })
    }
}

pub use crate::spec::ZOH_BITS;

/// The discrete A and B (a controller's, or an observer's known inputs) at
/// exact `values`: the spec's discrete matrices evaluated, or, for a
/// zero-order hold without closed form or with one in exponentials
/// ([`crate::spec::Discretization::held_numerically`]), the hold computed from the
/// continuous matrices at the values (exact dyadic rationals within
/// 2^-[`ZOH_BITS`] of it).
pub fn discrete_at(
    spec: &Spec,
    values: &Values,
) -> Result<(QMatrix, Option<QMatrix>), EvalFailure> {
    let numeric = spec
        .discretization
        .as_ref()
        .filter(|d| d.held_numerically());
    let Some(d) = numeric else {
        let a = eval_matrix(&spec.a, values, "system.A")?;
        let b = spec
            .b()
            .map(|b| eval_matrix(b, values, "system.B"))
            .transpose()?;
        return Ok((a, b));
    };
    let a = eval_matrix(&d.a_continuous, values, "system.A")?;
    let n = a.len();
    let b = d
        .b_continuous
        .as_ref()
        .map(|b| eval_matrix(b, values, "system.B"))
        .transpose()?;
    let h = eval_entry(&d.step, values).map_err(|err| EvalFailure {
        key: "system.step".into(),
        table_key: "system.step".into(),
        message: format!(
            "`{}` cannot be evaluated at the given values: {err}",
            d.step
        ),
    })?;
    if h <= 0 {
        return Err(EvalFailure {
            key: "system.step".into(),
            table_key: "system.step".into(),
            message: format!("the step must be positive, not {h}"),
        });
    }
    let empty: QMatrix = vec![Vec::new(); n];
    let (ad, bd, _bound) = crate::linalg::expm::zoh(&a, b.as_ref().unwrap_or(&empty), &h, ZOH_BITS)
        .map_err(|why| EvalFailure {
            key: "system.discretization".into(),
            table_key: "system.discretization".into(),
            message: format!("zero-order hold at the values: {why}"),
        })?;
    Ok((ad, b.map(|_| bd)))
}

/// The process-noise covariance of a continuous model with the zero-order
/// hold or Tustin: `[noise]` gives a spectral density `W = G diag(σ²) Gᵀ`
/// (`G` = `process_input` at the values), and the discrete covariance is
/// Van Loan's `Q_d = ∫_0^h e^{A τ} W e^{Aᵀ τ} dτ` (exact where A is
/// nilpotent, else within 2^-[`ZOH_BITS`] per entry). `None` for discrete
/// and Euler models, whose `[noise]` is per step.
pub fn van_loan_at(
    spec: &Spec,
    values: &Values,
    w: &QMatrix,
) -> Result<Option<QMatrix>, EvalFailure> {
    let Some(d) = &spec.discretization else {
        return Ok(None);
    };
    if d.method == crate::spec::DiscretizationMethod::Euler {
        return Ok(None);
    }
    let a = eval_matrix(&d.a_continuous, values, "system.A")?;
    let h = eval_entry(&d.step, values).map_err(|err| EvalFailure {
        key: "system.step".into(),
        table_key: "system.step".into(),
        message: format!(
            "`{}` cannot be evaluated at the given values: {err}",
            d.step
        ),
    })?;
    let (q, _bound) =
        crate::linalg::expm::van_loan(&a, w, &h, ZOH_BITS).map_err(|why| EvalFailure {
            key: "noise.process".into(),
            table_key: "noise".into(),
            message: format!("Van Loan discretization at the values: {why}"),
        })?;
    Ok(Some(q))
}
