//! The multi-level decomposition of exact pole placement (Zubov et al.),
//! written once for every [`Backend`].
//!
//! The recursion places the spectrum of `A₀ + B₀ X`. For an observer
//! `(A, C)` it runs on `A₀ = Aᵀ, B₀ = Cᵀ`, and `X = L₀ᵀ = Lᵀ` places
//! `eig(A + L C)`; for a controller `(A, B)` it runs on `A₀ = A, B₀ = B` and
//! `K = X` places `eig(A + B K)` (DESIGN.md §3, sign convention).
//!
//! With `J = ceil(n/m) − 1` (DESIGN.md §3, checked against the paper's (2)–(3)):
//!
//! ```text
//! descent,  k = 1..J:  P_{k−1} B_{k−1} = 0,  P_{k−1}⁻ its semi-inverse,
//!                      A_k = P_{k−1} A_{k−1} P_{k−1}⁻,
//!                      B_k = P_{k−1} A_{k−1} B_{k−1};
//! top:                 L_Jᵀ = Φ_J B_J⁺ − B_J⁺ A_J;
//! ascent, k = J−1..0:  B_k⁻ = B_k⁺ − L_{k+1}ᵀ P_k,
//!                      L_kᵀ = Φ_k B_k⁻ − B_k⁻ A_k.
//! ```
//!
//! [`decompose`] computes exactly these quantities, with the ascent
//! rearranged (below) so that floating point does not lose the small part of
//! the gain.
//!
//! The spectrum of `A₀ + B₀ L₀ᵀ` is `eig(Φ_0) ∪ … ∪ eig(Φ_{J−1})` together
//! with `n_J = n − J m` eigenvalues from the top level. When `n_J < m` a
//! generic `Φ_J` does not place a chosen subset of its eigenvalues, so the top
//! block is built as `Φ_J = B_J⁺ Λ B_J` with `Λ` of size `n_J × n_J`, which
//! places `eig(Λ)` (the `μ (I − B_J⁺ B_J)` term of DESIGN.md §3 drops out of
//! the gain, so it is taken as zero). Since `B_J B_J⁺ = I` the top formula
//! becomes `L_Jᵀ = B_J⁺ (Λ − A_J)`.
//!
//! **The ascent in split form.** `B_k B_k⁺ + P_k⁻ P_k = I` (the two orthogonal
//! projectors onto the range of `B_k` and its complement; this holds for an
//! orthonormal `P` with `P⁻ = Pᵀ` and for a rational `P` with the
//! Moore–Penrose `P⁻` alike), so `L_kᵀ = (L_kᵀ B_k) B_k⁺ + (L_kᵀ P_k⁻) P_k`.
//! Substituting the paper's `L_kᵀ = Φ_k B_k⁻ − B_k⁻ A_k`,
//! `B_k⁻ = B_k⁺ − L_{k+1}ᵀ P_k` and `P_k B_k = 0`, `P_k P_k⁻ = I`,
//! `B_k⁺ P_k⁻ = 0`, `P_k A_k B_k = B_{k+1}`, `P_k A_k P_k⁻ = A_{k+1}`:
//!
//! ```text
//! τ_k := L_kᵀ B_k  = Φ_k − B_k⁺ A_k B_k + τ_{k+1},      τ_J = B_J⁺ (Λ − A_J) B_J,
//! L_kᵀ P_k⁻        = L_{k+1}ᵀ A_{k+1} − Φ_k L_{k+1}ᵀ − B_k⁺ A_k P_k⁻,
//! L_kᵀ             = τ_k B_k⁺ + (L_kᵀ P_k⁻) P_k.
//! ```
//!
//! In exact arithmetic this is the paper's recursion term for term. In
//! floating point it matters: the component of the gain along `B_k` is small
//! (for one output it is `τ_0 = Σ poles − trace A`) while the gain's other
//! components can be ten orders of magnitude larger (the paper's deadbeat
//! channel: 1e9). The paper's form obtains the small component as a
//! difference of the large ones (l1 = −4 came out with an error near 1e-9);
//! the split form never forms that difference (error near 1e-15).

pub mod poles;

use crate::linalg::{Backend, RankDeficient};
pub use poles::{LevelPoles, PoleBlock, PoleLayoutError};
use std::fmt;

/// One level of the descent.
#[derive(Clone, Debug)]
pub struct Level<M> {
    /// `A_k` (`n_k × n_k`).
    pub a: M,
    /// `B_k` (`n_k × m`).
    pub b: M,
}

/// The result of the recursion: the gain and the levels it went through.
#[derive(Clone, Debug)]
pub struct Decomposition<M> {
    /// `A_k, B_k` for `k = 0..=J`.
    pub levels: Vec<Level<M>>,
    /// Annihilators `P_k` and their semi-inverses `P_k⁻` for `k = 0..J`.
    pub annihilators: Vec<(M, M)>,
    /// `X = L₀ᵀ` (`m × n`): `eig(A₀ + B₀ X)` is the requested spectrum.
    pub gain_t: M,
}

/// Why the recursion could not run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EppError {
    /// `B₀` is empty or wider than `A₀`.
    Shape(String),
    /// `B_k` lost rank at `level`: for `k < J` it must have full column rank
    /// `m`, at `k = J` full row rank `n_J`.
    LostRank {
        level: usize,
        levels: usize,
        detail: RankDeficient,
    },
    /// The requested poles do not fit the level structure.
    Poles(PoleLayoutError),
}

impl fmt::Display for EppError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EppError::Shape(s) => write!(f, "{s}"),
            EppError::LostRank {
                level,
                levels,
                detail,
            } => write!(
                f,
                "level {level} of the decomposition (of 0..={}) lost rank: B_{level} is {detail}",
                levels - 1
            ),
            EppError::Poles(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for EppError {}

/// `J = ceil(n/m) − 1` and the sizes `n_k` of the levels `k = 0..=J`.
pub fn level_sizes(n: usize, m: usize) -> Vec<usize> {
    let j = n.div_ceil(m) - 1;
    (0..=j).map(|k| n - k * m).collect()
}

/// Runs the decomposition on `(A₀, B₀)` and returns `X` with
/// `eig(A₀ + B₀ X) = ` the poles in `layout` (see [`poles::LevelPoles`]).
pub fn decompose<Bk: Backend>(
    be: &mut Bk,
    a0: &Bk::Matrix,
    b0: &Bk::Matrix,
    layout: &LevelPoles<Bk::Scalar>,
) -> Result<Decomposition<Bk::Matrix>, EppError> {
    let (n, n2) = be.shape(a0);
    let (nb, m) = be.shape(b0);
    if n != n2 || nb != n || m == 0 || m > n {
        return Err(EppError::Shape(format!(
            "A₀ is {n}×{n2} and B₀ is {nb}×{m}: need A₀ square and 1 ≤ m ≤ n"
        )));
    }
    let sizes = level_sizes(n, m);
    let j = sizes.len() - 1;
    if layout.sizes()
        != sizes[..j]
            .iter()
            .map(|_| m)
            .chain([sizes[j]])
            .collect::<Vec<_>>()
    {
        return Err(EppError::Shape(format!(
            "pole layout {:?} does not match the levels {:?}",
            layout.sizes(),
            sizes
        )));
    }
    let lost = |level: usize, detail: RankDeficient| EppError::LostRank {
        level,
        levels: j + 1,
        detail,
    };

    // Descent.
    let mut levels = vec![Level {
        a: a0.clone(),
        b: b0.clone(),
    }];
    let mut annihilators = Vec::with_capacity(j);
    for k in 1..=j {
        let prev = &levels[k - 1];
        let (p, p_semi) = be.annihilator(&prev.b).map_err(|d| lost(k - 1, d))?;
        let pa = be.mul(&p, &prev.a);
        let a = be.mul(&pa, &p_semi);
        let b = be.mul(&pa, &prev.b);
        annihilators.push((p, p_semi));
        levels.push(Level { a, b });
    }

    // Top: L_Jᵀ = B_J⁺ (Λ − A_J); B_J has full row rank n_J.
    let top = &levels[j];
    let bj_plus = be.pseudo_inverse(&top.b).map_err(|d| lost(j, d))?;
    let lambda = layout.block(be, j);
    let mut gain_t = be.mul(&bj_plus, &be.sub(&lambda, &top.a));
    // τ_J = L_Jᵀ B_J = B_J⁺ (Λ − A_J) B_J.
    let mut tau = be.mul(&gain_t, &top.b);

    // Ascent, in the split form explained in the module docs:
    //   L_kᵀ = τ_k B_k⁺ + (L_{k+1}ᵀ A_{k+1} − Φ_k L_{k+1}ᵀ − B_k⁺ A_k P_k⁻) P_k,
    //   τ_k  = Φ_k − B_k⁺ A_k B_k + τ_{k+1}.
    for k in (0..j).rev() {
        let level = &levels[k];
        let (p, p_semi) = &annihilators[k];
        let bk_plus = be.pseudo_inverse(&level.b).map_err(|d| lost(k, d))?;
        let phi = layout.block(be, k);
        let bk_plus_a = be.mul(&bk_plus, &level.a);
        tau = be.add(&be.sub(&phi, &be.mul(&bk_plus_a, &level.b)), &tau);
        let across = be.sub(
            &be.sub(&be.mul(&gain_t, &levels[k + 1].a), &be.mul(&phi, &gain_t)),
            &be.mul(&bk_plus_a, p_semi),
        );
        gain_t = be.add(&be.mul(&tau, &bk_plus), &be.mul(&across, p));
    }

    Ok(Decomposition {
        levels,
        annihilators,
        gain_t,
    })
}
