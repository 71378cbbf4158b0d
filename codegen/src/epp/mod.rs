//! The multi-level decomposition of exact pole placement (Zubov et al.),
//! written once for every [`Backend`].
//!
//! The recursion places the spectrum of `A₀ + B₀ X`. For an observer
//! `(A, C)` it runs on `A₀ = Aᵀ, B₀ = Cᵀ`, and `X = L₀ᵀ = Lᵀ` places
//! `eig(A + L C)`; for a controller `(A, B)` it runs on `A₀ = A, B₀ = B` and
//! `K = X` places `eig(A + B K)` (docs/design.md, sign convention).
//!
//! With `J = ceil(n/m) − 1` for equal observability indices (docs/design.md,
//! checked against the paper's (2)–(3)):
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
//! places `eig(Λ)` (the `μ (I − B_J⁺ B_J)` term of docs/design.md drops out of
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
//!
//! **Unequal observability indices.** The paper assumes every `B_k` below
//! the top has full column rank `m`. When the indices differ — the attitude
//! model observed through γ and ϑ: roll/yaw needs four steps, pitch two —
//! some `B_k` drops to rank `r_k < m`. Then `B_k = U_k W_k` with `U_k` of
//! full column rank `r_k` and `W_k` of full row rank; the level is solved
//! for `(A_k, U_k)` — whose gain `X'_k` has `r_k` rows — and
//! `X_k = W_k⁺ X'_k` gives `B_k X_k = U_k X'_k`, the same closed loop.
//! Carried through the split form: `τ_k = W_k⁺ τ'_k W_k`. The level then
//! takes `r_k` poles; in general level `k` takes `rank B_k` poles (the
//! increments of the Kalman staircase) and the top takes the rest. For
//! equal indices nothing is compressed and this is the paper's recursion.

pub mod poles;

use crate::linalg::{Backend, DualBasis, RankDeficient};
pub use poles::{LevelPoles, PoleBlock, PoleLayoutError};
use std::fmt;

/// One level of the descent.
#[derive(Clone, Debug)]
pub struct Level<M> {
    /// `A_k` (`n_k × n_k`).
    pub a: M,
    /// `B_k` as the level above produced it.
    pub b: M,
    /// `(U_k, W_k, W_k⁺)` when `B_k = U_k W_k` lost column rank.
    pub compression: Option<(M, M, M)>,
    /// `P_k`, `P_k⁻` and the left inverse `U_k⁺` of the level's (possibly
    /// compressed) `B_k`, a dual basis (absent at the top).
    pub annihilator: Option<DualBasis<M>>,
}

/// The result of the recursion: the gain and the levels it went through.
#[derive(Clone, Debug)]
pub struct Decomposition<M> {
    /// The levels `k = 0..=J`.
    pub levels: Vec<Level<M>>,
    /// Poles per level (`rank B_k`; the top takes the rest).
    pub sizes: Vec<usize>,
    /// `X = L₀ᵀ` (`m × n`): `eig(A₀ + B₀ X)` is the requested spectrum.
    pub gain_t: M,
}

/// Why the recursion could not run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EppError {
    /// `B₀` is empty or wider than `A₀`.
    Shape(String),
    /// `B_k` is zero at `level` before the states are exhausted: the pair is
    /// not observable (controllable).
    LostRank { level: usize, detail: RankDeficient },
    /// The requested poles do not fit the level structure.
    Poles(PoleLayoutError),
}

impl fmt::Display for EppError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EppError::Shape(s) => write!(f, "{s}"),
            EppError::LostRank { level, detail } => write!(
                f,
                "level {level} of the decomposition lost rank: B_{level} is {detail}"
            ),
            EppError::Poles(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for EppError {}

/// `J = ceil(n/m) − 1` and the poles per level for equal observability
/// indices: `m` at each level below the top, `n − J m` at the top.
pub fn level_sizes(n: usize, m: usize) -> Vec<usize> {
    let j = n.div_ceil(m) - 1;
    (0..=j).map(|k| if k < j { m } else { n - j * m }).collect()
}

/// Runs the decomposition on `(A₀, B₀)` and returns `X` with
/// `eig(A₀ + B₀ X) =` the requested poles.
pub fn decompose<Bk: Backend>(
    be: &mut Bk,
    a0: &Bk::Matrix,
    b0: &Bk::Matrix,
    poles: &[PoleBlock<Bk::Scalar>],
) -> Result<Decomposition<Bk::Matrix>, EppError> {
    let (n, n2) = be.shape(a0);
    let (nb, m) = be.shape(b0);
    if n != n2 || nb != n || m == 0 || m > n {
        return Err(EppError::Shape(format!(
            "A₀ is {n}×{n2} and B₀ is {nb}×{m}: need A₀ square and 1 ≤ m ≤ n"
        )));
    }

    // Descent: until B_k has full row rank (the top).
    let mut levels: Vec<Level<Bk::Matrix>> = Vec::new();
    let mut sizes = Vec::new();
    let (mut a, mut b) = (a0.clone(), b0.clone());
    loop {
        let k = levels.len();
        let (nk, mk) = be.shape(&b);
        let r = be.rank(&b);
        if r == 0 {
            return Err(EppError::LostRank {
                level: k,
                detail: RankDeficient {
                    shape: (nk, mk),
                    rank: 0,
                },
            });
        }
        if r == nk {
            sizes.push(nk);
            levels.push(Level {
                a,
                b,
                compression: None,
                annihilator: None,
            });
            break;
        }
        let compression = (r < mk).then(|| be.compress(&b));
        let u = compression.as_ref().map_or(&b, |(u, _, _)| u);
        let lost = |detail| EppError::LostRank { level: k, detail };
        let dual = be.annihilator(u).map_err(lost)?;
        let pa = be.mul(&dual.p, &a);
        let next_a = be.mul(&pa, &dual.p_semi);
        let next_b = be.mul(&pa, u);
        sizes.push(r);
        levels.push(Level {
            a,
            b,
            compression,
            annihilator: Some(dual),
        });
        a = next_a;
        b = next_b;
    }
    let layout = LevelPoles::arrange(&sizes, poles).map_err(EppError::Poles)?;

    // Top: X_J = B_J⁺ (Λ − A_J), τ_J = X_J B_J.
    let j = levels.len() - 1;
    let top = &levels[j];
    let bj_plus = be
        .pseudo_inverse(&top.b)
        .map_err(|detail| EppError::LostRank { level: j, detail })?;
    let lambda = layout.block(be, j);
    let mut gain_t = be.mul(&bj_plus, &be.sub(&lambda, &top.a));
    let mut tau = be.mul(&gain_t, &top.b);

    // Ascent in split form (module docs), on the effective U_k of each level:
    //   τ'_k = Φ_k − U_k⁺ A_k U_k + τ_{k+1},
    //   X'_k = τ'_k U_k⁺ + (X_{k+1} A_{k+1} − Φ_k X_{k+1} − U_k⁺ A_k P_k⁻) P_k,
    // then X_k = W_k⁺ X'_k and τ_k = W_k⁺ τ'_k W_k where B_k was compressed.
    for k in (0..j).rev() {
        let level = &levels[k];
        let Some(DualBasis {
            p,
            p_semi,
            b_plus: u_plus,
        }) = &level.annihilator
        else {
            unreachable!("only the top level has no annihilator");
        };
        let u = level.compression.as_ref().map_or(&level.b, |(u, _, _)| u);
        let phi = layout.block(be, k);
        let u_plus_a = be.mul(u_plus, &level.a);
        let tau_k = be.add(&be.sub(&phi, &be.mul(&u_plus_a, u)), &tau);
        let across = be.sub(
            &be.sub(&be.mul(&gain_t, &levels[k + 1].a), &be.mul(&phi, &gain_t)),
            &be.mul(&u_plus_a, p_semi),
        );
        let x_k = be.add(&be.mul(&tau_k, u_plus), &be.mul(&across, p));
        (gain_t, tau) = match &level.compression {
            None => (x_k, tau_k),
            Some((_, w, w_plus)) => (be.mul(w_plus, &x_k), be.mul(&be.mul(w_plus, &tau_k), w)),
        };
    }

    Ok(Decomposition {
        levels,
        sizes,
        gain_t,
    })
}
