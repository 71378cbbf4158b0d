//! Observability (controllability) and the level structure of the
//! decomposition, decided exactly over Q — at the spec's values
//! ([`check_levels`]) or, for a derivation, at generic points of the
//! parameters ([`check_generic_levels`]) — before any floating-point or
//! symbolic work; a rank loss names the level where the recursion would
//! stop and the directions that cannot be seen (reached).

use super::ExactSystem;
use crate::linalg::q::{self, QMatrix};
use crate::linalg::scalar;
use crate::spec::{Spec, Synthesis};
use rug::Rational;
use std::fmt;

/// The pair is not observable (controllable).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Unobservable {
    pub synthesis: Synthesis,
    /// Rank of the observability (controllability) matrix.
    pub kalman_rank: usize,
    pub n: usize,
    /// The level of the decomposition where `B_k` has rank 0.
    pub level: usize,
    /// A basis of the unobservable subspace (observer: the null space of
    /// the observability matrix) or of the combinations wᵀx no input
    /// reaches (controller: the left null space of the controllability
    /// matrix), exact.
    pub basis: Vec<Vec<Rational>>,
    /// The state names the basis is written in (`x1…xn` until
    /// [`Unobservable::with_states`] names them).
    pub states: Vec<String>,
    /// Where the rank was computed: `false` at the given parameter values
    /// (`place`, `simulate`, `tune`), `true` at the generic rational points
    /// of [`check_generic_levels`] (`derive`, `generate`), which do not
    /// depend on the spec's `[values]`.
    pub at_generic_points: bool,
}

impl fmt::Display for Unobservable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Unobservable {
            synthesis,
            kalman_rank,
            n,
            level,
            basis,
            states,
            at_generic_points,
        } = self;
        let (what, matrix) = match synthesis {
            Synthesis::Observer => ("observable", "observability"),
            Synthesis::Controller => ("controllable", "controllability"),
        };
        let dirs: Vec<String> = basis.iter().map(|v| combination(v, states)).collect();
        let seen = match synthesis {
            Synthesis::Observer => format!(
                "the outputs cannot tell the states apart along {} (a change of the state \
                 in that direction changes no measurement, ever)",
                dirs.join("; along ")
            ),
            Synthesis::Controller => format!(
                "no input can move {} (each such combination of the states evolves on its own)",
                dirs.join("; nor ")
            ),
        };
        // Say where the rank was decided: a rank loss at generic points is
        // one for generic parameter values, whatever the spec's [values].
        let at = if *at_generic_points {
            "exact, at each of three generic rational parameter points, whatever the spec's \
             [values]"
        } else {
            "exact, at the given parameter values"
        };
        write!(
            f,
            "the pair is not {what}: {seen}; the {matrix} matrix has rank {kalman_rank} < \
             n = {n} ({at}; in the decomposition: level {level}, where B_{level} has rank 0, \
             needs at least 1)"
        )
    }
}

impl std::error::Error for Unobservable {}

impl Unobservable {
    /// The error with the basis written in `names` (the spec's state names).
    pub fn with_states(mut self, names: &[String]) -> Unobservable {
        if names.len() == self.states.len() {
            self.states = names.to_vec();
        }
        self
    }
}

/// `v` as a combination of named states, `omega − bias`, `theta + 1/2 psi`;
/// scaled so that its first nonzero coefficient is 1.
fn combination(v: &[Rational], states: &[String]) -> String {
    let lead = v
        .iter()
        .find(|x| **x != 0)
        .cloned()
        .unwrap_or(Rational::from(1));
    let mut out = String::new();
    for (x, s) in v.iter().zip(states) {
        if *x == 0 {
            continue;
        }
        let c = Rational::from(x / &lead);
        let neg = c < 0;
        let mag = Rational::from(c.abs_ref());
        let term = if mag == 1 {
            s.clone()
        } else {
            format!("{} {s}", scalar::exact_decimal(&mag))
        };
        if out.is_empty() {
            out = if neg { format!("−{term}") } else { term };
        } else {
            out.push_str(if neg { " − " } else { " + " });
            out.push_str(&term);
        }
    }
    format!("the direction {out}")
}

/// The level structure of the decomposition, decided exactly: the poles
/// each level takes (`rank B_k`, the increments of the Kalman staircase),
/// or why the pair cannot be placed.
///
/// `B_k` has the rank of the `k`-th step of the staircase
/// `r_k = rank [B₀, A₀B₀, …, A₀ᵏB₀]` minus `r_{k−1}`, so the staircase tells
/// both whether the pair is observable and at which level the recursion
/// would lose rank. `(A₀, B₀)` is `(Aᵀ, Cᵀ)` for an observer, `(A, B)` for
/// a controller, as in [`super::System::decompose`].
pub fn check_levels(sys: &ExactSystem) -> Result<Vec<usize>, Unobservable> {
    let (a0, b0) = match sys.synthesis {
        Synthesis::Observer => (q::transpose(&sys.a), q::transpose(&sys.io)),
        Synthesis::Controller => (sys.a.clone(), sys.io.clone()),
    };
    let n = sys.n();
    // [B₀, A₀B₀, …, A₀ⁿ⁻¹B₀]: Oᵀ for an observer, the controllability
    // matrix for a controller, with the rank of each prefix of blocks.
    let mut staircase: QMatrix = b0.clone();
    let mut power = b0;
    let mut ranks = vec![q::rank(&staircase)];
    for _ in 1..n {
        power = q::mul(&a0, &power);
        for (row, extra) in staircase.iter_mut().zip(&power) {
            row.extend(extra.iter().cloned());
        }
        ranks.push(q::rank(&staircase));
    }
    let mut sizes = Vec::new();
    let mut prev = 0;
    for (level, &r) in ranks.iter().enumerate() {
        let step = r - prev;
        if step == 0 {
            return Err(Unobservable {
                synthesis: sys.synthesis,
                kalman_rank: *ranks.last().unwrap_or(&r),
                n,
                level,
                // Its left null space is what cannot be seen (reached).
                basis: q::null_space(&q::transpose(&staircase)),
                states: crate::spec::default_state_names(n),
                at_generic_points: false,
            });
        }
        sizes.push(step);
        prev = r;
        if r == n {
            break;
        }
    }
    Ok(sizes)
}

/// Why [`check_generic_levels`] failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GenericLevels {
    /// The rank loss, confirmed at a second point, with the spec's state names.
    Unobservable(Unobservable),
    /// No point evaluates the model: every one hit a pole of an entry.
    Unevaluable,
}

/// A deterministic rational point for generic-rank checks: distinct primes'
/// ratios, far from the special values (0, ±1) that structured models hit.
fn generic_point(k: usize, attempt: usize) -> Rational {
    const PRIMES: [u32; 20] = [
        101, 103, 107, 109, 113, 127, 131, 137, 139, 149, 151, 157, 163, 167, 173, 179, 181, 191,
        193, 197,
    ];
    let p = PRIMES[(k + 7 * attempt) % PRIMES.len()];
    let q = PRIMES[(k + 3 + 5 * attempt) % PRIMES.len()] + 2 * attempt as u32 + 1;
    Rational::from((p, q)) + Rational::from(k as u32 + 1)
}

/// Generic observability (controllability) and equal indices, decided
/// exactly at deterministic rational points before any symbolic work: the
/// check of [`check_levels`] over the parameters' field. The generic rank is
/// at least the rank at any point, so one point at full rank proves it; a
/// rank loss is confirmed at further points.
pub fn check_generic_levels(spec: &Spec) -> Result<(), GenericLevels> {
    let mut last = None;
    for attempt in 0..3 {
        let values: Vec<(String, Rational)> = spec
            .parameters
            .iter()
            .enumerate()
            .map(|(k, n)| (n.clone(), generic_point(k, attempt)))
            .collect();
        let Ok(sys) = ExactSystem::from_spec(spec, &values) else {
            // The point hit a pole of an entry: try the next one.
            continue;
        };
        match check_levels(&sys) {
            Ok(_) => return Ok(()),
            Err(e) => {
                last = Some(Unobservable {
                    at_generic_points: true,
                    ..e.with_states(&spec.state_names())
                })
            }
        }
    }
    Err(last.map_or(GenericLevels::Unevaluable, GenericLevels::Unobservable))
}
