//! Symbolic derivation: the decomposition of [`crate::epp`] over the field of
//! rational functions in the spec's parameters (and pole symbols), giving
//! closed-form gains and the conditions under which they hold.
//!
//! The recursion is the same code as the numeric one, run with the exact
//! backend: rational annihilators and the Moore–Penrose semi-inverse
//! `P⁻ = Pᵀ(PPᵀ)⁻¹` (docs/design.md: the paper's `Pᵀ` with a non-normalized
//! `P` does not place the poles). Every polynomial the recursion divides by
//! is recorded; together with the denominators of the result they are the
//! validity conditions, reduced to a pairwise coprime squarefree basis.

pub mod budget;
pub mod conditions;
pub mod form;
pub mod limits;
pub mod lowering;
pub mod reference;
mod robust;

use crate::algebra::{AlgebraError, Poly, RationalFunction, Ring};
use crate::epp::{self, PoleBlock};
use crate::error::ExitClass;
use crate::linalg::rational_function::ExactBackend;
use crate::spec::{PoleSpec, PoleValue, Spec};
use crate::system::field::field_matrix;
use crate::system::{self, EntryError, GenericLevels, RationalFunctionSystem, Unobservable};
use std::fmt;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The coefficient form lives with the decomposition run it splits
/// (`system`), where `place` uses it too.
pub use crate::system::coefficients::{self, CoefficientForm};
pub use conditions::Condition;

/// A derived closed-form gain for one pole set.
#[derive(Clone, Debug)]
pub struct DerivedGain {
    /// The pole set's name.
    pub pole_set: String,
    /// Function arguments in order: the spec's parameters, then the pole
    /// set's symbols. These are the ring's variables, in the same order.
    pub arguments: Vec<String>,
    /// The ring the formulas live in.
    pub ring: Arc<Ring>,
    /// `L` (n×m) for an observer, `K` (m×n) for a controller, row-major.
    pub gain: Vec<Vec<RationalFunction>>,
    /// Factors that must be nonzero for the formula to hold.
    pub conditions: Vec<Condition>,
    /// For one output (input): the gain as `base + Σ cᵢ vᵢ` in the
    /// characteristic-polynomial coefficients (see [`coefficients`]). For a
    /// symbolic pole set the `cᵢ` are the signed elementary symmetric
    /// functions of the pole symbols.
    pub coefficient_form: Option<CoefficientForm>,
    /// Wall time of the derivation (not part of any deterministic output).
    pub elapsed: Duration,
}

/// Why a derivation failed.
#[derive(Clone, Debug, PartialEq)]
pub enum DeriveError {
    /// An entry could not be brought into the field (bad input, exit 2).
    Entry { key: String, message: String },
    /// The pole set does not fit the levels (bad input, exit 2).
    Poles { key: String, message: String },
    /// The pair is not observable/controllable for generic parameter
    /// values, or the recursion lost rank identically (the job failed,
    /// exit 1). `key` is the matrix that fails to reach every level:
    /// `system.C` for an observer, `system.B` for a controller.
    Rank { key: String, loss: RankLoss },
    /// The engine failed where it should not (exit 1).
    Algebra(AlgebraError),
    /// The derivation ran out of its budget (`--max-terms`, `--timeout`;
    /// the job failed, exit 1).
    Budget(budget::Exceeded),
}

impl fmt::Display for DeriveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DeriveError::Entry { key, message } | DeriveError::Poles { key, message } => {
                write!(f, "key `{key}`: {message}")
            }
            DeriveError::Rank { loss, .. } => loss.fmt(f),
            DeriveError::Algebra(e) => write!(f, "engine: {e}"),
            DeriveError::Budget(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for DeriveError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            DeriveError::Algebra(e) => Some(e),
            DeriveError::Budget(e) => Some(e),
            DeriveError::Rank {
                loss: RankLoss::Generic(e),
                ..
            } => Some(e),
            _ => None,
        }
    }
}

impl DeriveError {
    /// The spec key the error concerns, when there is one.
    pub fn key(&self) -> Option<&str> {
        match self {
            DeriveError::Entry { key, .. } | DeriveError::Poles { key, .. } => Some(key),
            DeriveError::Rank { key, .. } => Some(key),
            DeriveError::Algebra(_) | DeriveError::Budget(_) => None,
        }
    }

    /// Bad input (a key to fix) or a failed job.
    pub fn class(&self) -> ExitClass {
        match self {
            DeriveError::Entry { .. } | DeriveError::Poles { .. } => ExitClass::BadInput,
            DeriveError::Rank { .. } | DeriveError::Algebra(_) | DeriveError::Budget(_) => {
                ExitClass::JobFailed
            }
        }
    }

    /// The message without its key (the key is [`DeriveError::key`]).
    pub fn message(&self) -> String {
        match self {
            DeriveError::Entry { message, .. } | DeriveError::Poles { message, .. } => {
                message.clone()
            }
            e => e.to_string(),
        }
    }
}

/// How the pair lost rank.
#[derive(Clone, Debug, PartialEq)]
pub enum RankLoss {
    /// Unobservable (uncontrollable) for generic parameter values, with the
    /// subspace no measurement (input) reaches.
    Generic(Unobservable),
    /// No parameter point evaluates the model.
    Unevaluable,
    /// The recursion divided by a polynomial that vanishes identically.
    Recursion(String),
    /// The robust parametrization (`robust = true`) degenerates
    /// identically in the parameters, or away from the spec's values.
    Parametrization(String),
}

impl fmt::Display for RankLoss {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RankLoss::Generic(e) => write!(f, "for generic parameter values, {e}"),
            RankLoss::Unevaluable => {
                f.write_str("no parameter point evaluates the model (every entry has a pole there)")
            }
            RankLoss::Parametrization(e) => f.write_str(e),
            RankLoss::Recursion(e) => {
                write!(
                    f,
                    "the decomposition failed identically in the parameters: {e}"
                )
            }
        }
    }
}

/// The matrix a rank loss is reported at.
fn rank_key(spec: &Spec) -> &'static str {
    match spec.synthesis {
        crate::spec::Synthesis::Observer => "system.C",
        crate::spec::Synthesis::Controller => "system.B",
    }
}

impl From<AlgebraError> for DeriveError {
    fn from(e: AlgebraError) -> Self {
        DeriveError::Algebra(e)
    }
}

impl From<EntryError> for DeriveError {
    fn from(e: EntryError) -> Self {
        DeriveError::Entry {
            key: e.key,
            message: e.message,
        }
    }
}

/// The symbols of a pole set that become trailing function arguments.
pub fn pole_symbols(set: &crate::spec::PoleSet) -> Vec<String> {
    match &set.poles {
        PoleSpec::Symbols(s) => s.clone(),
        PoleSpec::Coefficients { arguments, .. } => arguments.clone(),
        PoleSpec::Values(_) => Vec::new(),
    }
}

/// Generic observability (controllability) and equal indices
/// ([`system::check_generic_levels`]), as a derivation's error.
fn check_generic_levels(spec: &Spec) -> Result<(), DeriveError> {
    match system::check_generic_levels(spec) {
        Ok(()) => Ok(()),
        Err(GenericLevels::Unobservable(e)) => Err(DeriveError::Rank {
            key: rank_key(spec).to_string(),
            loss: RankLoss::Generic(e),
        }),
        Err(GenericLevels::Unevaluable) => {
            // Every point hit a pole: an entry may be undefined identically,
            // e.g. `1/(h - h)`; that is bad input at its key (exit 2).
            let ring = Ring::new(&spec.parameters)?;
            field_matrix(&ring, &spec.a, "system.A")?;
            field_matrix(&ring, spec.c().unwrap_or(&[]), "system.C")?;
            field_matrix(&ring, spec.b().unwrap_or(&[]), "system.B")?;
            Err(DeriveError::Rank {
                key: rank_key(spec).to_string(),
                loss: RankLoss::Unevaluable,
            })
        }
    }
}

/// The poles of a pole set as elements of the field.
fn field_poles(
    ring: &Arc<Ring>,
    set: &crate::spec::PoleSet,
    set_index: usize,
) -> Result<Vec<PoleBlock<RationalFunction>>, DeriveError> {
    let key = format!("poles[{set_index}].values");
    let conv = |e: &crate::algebra::expr::Expr| {
        RationalFunction::from_expr(ring, e).map_err(|err| DeriveError::Entry {
            key: key.clone(),
            message: format!("`{e}`: {err}"),
        })
    };
    match &set.poles {
        PoleSpec::Values(vals) => vals
            .iter()
            .map(|v| {
                Ok(match v {
                    PoleValue::Real(e) => PoleBlock::Real(conv(e)?),
                    PoleValue::Complex { re, im } => PoleBlock::Pair {
                        re: conv(re)?,
                        im: conv(im)?,
                    },
                })
            })
            .collect(),
        PoleSpec::Symbols(syms) => syms
            .iter()
            .map(|s| Ok(PoleBlock::Real(RationalFunction::var(ring, s)?)))
            .collect(),
        PoleSpec::Coefficients { .. } => Err(DeriveError::Poles {
            key: format!("poles[{set_index}].coefficients"),
            message: "internal: coefficient pole sets are derived through symbolic poles".into(),
        }),
    }
}

/// `[c_0, …, c_{n−1}]` of the monic polynomial with roots `poles` (a pair
/// re ± i·im contributes z² − 2 re z + re² + im²), in the poles' field.
fn charpoly_coefficients(
    ring: &Arc<Ring>,
    poles: &[PoleBlock<RationalFunction>],
) -> Result<Vec<RationalFunction>, DeriveError> {
    // Ascending coefficients with the leading 1 kept while multiplying.
    let mut p = vec![RationalFunction::one(ring)];
    for pole in poles {
        let factor = match pole {
            PoleBlock::Real(r) => vec![-r, RationalFunction::one(ring)],
            PoleBlock::Pair { re, im } => vec![
                re.try_mul(re)?.try_add(&im.try_mul(im)?)?,
                -&re.try_add(re)?,
                RationalFunction::one(ring),
            ],
        };
        let mut out = vec![RationalFunction::zero(ring); p.len() + factor.len() - 1];
        for (i, x) in p.iter().enumerate() {
            for (j, y) in factor.iter().enumerate() {
                out[i + j] = out[i + j].try_add(&x.try_mul(y)?)?;
            }
        }
        p = out;
    }
    p.pop();
    Ok(p)
}

/// Runs the decomposition over `ring` with the given poles; returns the
/// gain (L or K, row-major) and the recorded pivots.
fn run_recursion(
    spec: &Spec,
    ring: &Arc<Ring>,
    poles: &[PoleBlock<RationalFunction>],
    set_index: usize,
) -> Result<(Vec<Vec<RationalFunction>>, Vec<Poly>), DeriveError> {
    let set = &spec.pole_sets[set_index];
    let mut be = ExactBackend::new(ring);
    let sys = RationalFunctionSystem::from_spec(spec, ring)?.to_backend(&be, Clone::clone);
    let solved = sys.decompose(&mut be, poles).map_err(|e| match e {
        epp::EppError::Poles(e) => DeriveError::Poles {
            key: format!("poles[{set_index}].values"),
            message: format!("pole set `{}`: {e}", set.name),
        },
        e => DeriveError::Rank {
            key: rank_key(spec).to_string(),
            loss: RankLoss::Recursion(e.to_string()),
        },
    })?;
    if let Some(e) = be.error() {
        return Err(DeriveError::Algebra(e));
    }
    Ok((system::rows(&be, &solved.gain), be.conditions().to_vec()))
}

/// Names for auxiliary pole symbols: `__` cannot start a spec identifier.
fn aux_pole_names(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("__z{i}")).collect()
}

/// [`derive`] within `budget`: an exploding derivation stops with
/// [`DeriveError::Budget`] shortly after a limit is reached (the engine
/// checks it in its inner loops), having produced nothing.
pub fn derive_within(
    spec: &Spec,
    set_index: usize,
    budget: &budget::Budget,
) -> Result<DerivedGain, DeriveError> {
    budget
        .run(|| derive(spec, set_index))
        .map_err(DeriveError::Budget)?
}

/// Derives the gain of pole set `set_index` of `spec`.
pub fn derive(spec: &Spec, set_index: usize) -> Result<DerivedGain, DeriveError> {
    let start = Instant::now();
    let set = &spec.pole_sets[set_index];
    if let Some(message) = spec.symbolic_refusal() {
        return Err(DeriveError::Entry {
            key: "system.discretization".into(),
            message,
        });
    }
    check_generic_levels(spec)?;
    let mut arguments = spec.parameters.clone();
    arguments.extend(pole_symbols(set));
    let ring = Ring::new(&arguments)?;
    let (n, m) = (spec.n(), spec.m());

    // Complex pairs with one output: every level takes one real pole, so
    // they are placed through their characteristic polynomial, as the
    // `coefficients` form is.
    let single_output_pairs = m == 1
        && matches!(&set.poles, PoleSpec::Values(v)
            if v.iter().any(|p| matches!(p, PoleValue::Complex { .. })));
    let (gain, pivots, coefficient_form) = match &set.poles {
        PoleSpec::Coefficients { .. } | PoleSpec::Values(_)
            if single_output_pairs || matches!(set.poles, PoleSpec::Coefficients { .. }) =>
        {
            if m != 1 {
                return Err(DeriveError::Poles {
                    key: format!("poles[{set_index}].coefficients"),
                    message: format!(
                        "pole set `{}`: the characteristic-polynomial form needs a single \
                         output (input), where the gain is unique; this system has m = {m}",
                        set.name
                    ),
                });
            }
            let cs: Vec<RationalFunction> = match &set.poles {
                PoleSpec::Coefficients { coefficients, .. } => coefficients
                    .iter()
                    .enumerate()
                    .map(|(j, e)| {
                        RationalFunction::from_expr(&ring, e).map_err(|err| DeriveError::Entry {
                            key: format!("poles[{set_index}].coefficients[{j}]"),
                            message: format!("`{e}`: {err}"),
                        })
                    })
                    .collect::<Result<_, _>>()?,
                _ => charpoly_coefficients(&ring, &field_poles(&ring, set, set_index)?)?,
            };
            // Derive with auxiliary symbolic poles, split into the affine
            // coefficient form, and substitute the requested coefficients.
            let aux = aux_pole_names(n);
            let mut vars = arguments.clone();
            vars.extend(aux.iter().cloned());
            let aux_ring = Ring::new(&vars)?;
            let poles: Vec<PoleBlock<RationalFunction>> = aux
                .iter()
                .map(|z| Ok(PoleBlock::Real(RationalFunction::var(&aux_ring, z)?)))
                .collect::<Result<_, AlgebraError>>()?;
            let (g, piv) = run_recursion(spec, &aux_ring, &poles, set_index)?;
            let idx: Vec<usize> = aux.iter().filter_map(|z| aux_ring.index_of(z)).collect();
            let form = coefficients::split(&g, &idx, &ring)?;
            let gain = coefficients::assemble(&form, &cs)?;
            let pivots = piv
                .iter()
                .map(|p| p.in_ring(&ring))
                .collect::<Result<Vec<_>, _>>()?;
            (gain, pivots, Some(form))
        }
        _ => {
            let poles = field_poles(&ring, set, set_index)?;
            let (gain, pivots) = if set.robust {
                robust::gain(spec, &ring, &poles, set_index)?
            } else {
                run_recursion(spec, &ring, &poles, set_index)?
            };
            let form = match &set.poles {
                PoleSpec::Symbols(syms) if m == 1 => {
                    let idx: Vec<usize> = syms.iter().filter_map(|z| ring.index_of(z)).collect();
                    let base_ring = Ring::new(&spec.parameters)?;
                    Some(coefficients::split(&gain, &idx, &base_ring)?)
                }
                _ => None,
            };
            (gain, pivots, form)
        }
    };
    let conditions = conditions::collect(&gain, &pivots)?;
    Ok(DerivedGain {
        pole_set: set.name.clone(),
        arguments,
        ring,
        gain,
        conditions,
        coefficient_form,
        elapsed: start.elapsed(),
    })
}
