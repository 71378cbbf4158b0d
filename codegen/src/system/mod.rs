//! The system layer, between the spec and the decomposition: a spec becomes
//! a linear model here, once, over the field its caller computes in.
//!
//! * over Q at numeric parameter values: [`ExactSystem::from_spec`], and
//!   [`ExactSystem::for_f64`] for the commands that compute in f64, which
//!   refuses values without a faithful f64 image ([`values`]);
//! * over the rational functions of the parameters:
//!   [`RationalFunctionSystem::from_spec`] (`derive`, the observer update;
//!   [`field`]);
//! * over f64, or over any backend's field: [`System::to_backend`], entry by
//!   entry (an exact system rounded to the nearest f64, or taken as constant
//!   rational functions).
//!
//! [`System::decompose`] runs the decomposition of [`crate::epp`] for the
//! synthesis with any backend. It is the one place where the duality is
//! written: an observer's `(A, C)` enters as the controller problem
//! `(Aᵀ, Cᵀ)` and its gain comes back transposed. [`levels`] decides
//! observability (controllability) and the poles each level takes, exactly,
//! at given values or at generic points of the parameters.

pub mod coefficients;
pub mod field;
pub mod levels;
pub mod values;

pub use field::{EntryError, RationalFunctionSystem};
pub use levels::{check_generic_levels, check_levels, GenericLevels, Unobservable};
pub use values::{eval_matrix, not_representable_in_f64, EvalFailure, Values};

use crate::algebra::expr::Expr;
use crate::epp::{self, EppError, PoleBlock};
use crate::linalg::q::{self, QMatrix};
use crate::linalg::Backend;
use crate::spec::Synthesis;

/// A linear discrete-time model for a synthesis, with matrices `M`.
#[derive(Clone, Debug)]
pub struct System<M> {
    pub synthesis: Synthesis,
    /// `A`, `n × n`.
    pub a: M,
    /// `C` (`m × n`) for an observer, `B` (`n × m`) for a controller.
    pub io: M,
}

/// A system with exact entries: the spec at rational parameter values.
pub type ExactSystem = System<QMatrix>;

/// The gain a decomposition gives, in the synthesis' shape.
#[derive(Clone, Debug)]
pub struct Synthesized<M> {
    /// `L` (`n × m`) for an observer, `K` (`m × n`) for a controller.
    pub gain: M,
    /// Poles per level of the decomposition (`rank B_k`).
    pub sizes: Vec<usize>,
}

impl<T> System<Vec<Vec<T>>> {
    /// Number of states.
    pub fn n(&self) -> usize {
        self.a.len()
    }

    /// Number of outputs (observer) or inputs (controller).
    pub fn m(&self) -> usize {
        match self.synthesis {
            Synthesis::Observer => self.io.len(),
            Synthesis::Controller => self.io.first().map_or(0, Vec::len),
        }
    }

    /// The system in `be`'s matrices, each entry taken through `scalar`.
    pub fn to_backend<B: Backend>(
        &self,
        be: &B,
        scalar: impl Fn(&T) -> B::Scalar,
    ) -> System<B::Matrix> {
        let matrix = |rows: &[Vec<T>]| {
            let cols = rows.first().map_or(0, Vec::len);
            be.from_fn(rows.len(), cols, &mut |i, j| scalar(&rows[i][j]))
        };
        System {
            synthesis: self.synthesis,
            a: matrix(&self.a),
            io: matrix(&self.io),
        }
    }
}

impl ExactSystem {
    /// `A + L C` or `A + B K` for a gain of the synthesis' shape.
    pub fn closed_loop(&self, gain: &QMatrix) -> QMatrix {
        let feedback = match self.synthesis {
            Synthesis::Observer => q::mul(gain, &self.io),
            Synthesis::Controller => q::mul(&self.io, gain),
        };
        q::add(&self.a, &feedback)
    }
}

impl<M: Clone> System<M> {
    /// The decomposition of this system with `poles`, run with `be`.
    ///
    /// The recursion places `eig(A₀ + B₀ X)`; a controller is that problem
    /// as it stands (`A₀ = A`, `B₀ = B`, `K = X`), an observer its dual
    /// (`A₀ = Aᵀ`, `B₀ = Cᵀ`, `L = Xᵀ`, since `eig(A + L C) = eig(Aᵀ + Cᵀ Lᵀ)`).
    pub fn decompose<B: Backend<Matrix = M>>(
        &self,
        be: &mut B,
        poles: &[PoleBlock<B::Scalar>],
    ) -> Result<Synthesized<M>, EppError> {
        let (a0, b0) = match self.synthesis {
            Synthesis::Observer => (be.transpose(&self.a), be.transpose(&self.io)),
            Synthesis::Controller => (self.a.clone(), self.io.clone()),
        };
        let dec = epp::decompose(be, &a0, &b0, poles)?;
        let gain = match self.synthesis {
            Synthesis::Observer => be.transpose(&dec.gain_t),
            Synthesis::Controller => dec.gain_t,
        };
        Ok(Synthesized {
            gain,
            sizes: dec.sizes,
        })
    }
}

/// A matrix of the spec's expressions taken entry by entry into a field;
/// the first entry that fails (in row order) is the error.
fn map_entries<T, E>(
    m: &[Vec<Expr>],
    mut entry: impl FnMut(usize, usize, &Expr) -> Result<T, E>,
) -> Result<Vec<Vec<T>>, E> {
    m.iter()
        .enumerate()
        .map(|(i, row)| {
            row.iter()
                .enumerate()
                .map(|(j, e)| entry(i, j, e))
                .collect()
        })
        .collect()
}

/// The entries of a backend's matrix as rows.
pub fn rows<B: Backend>(be: &B, m: &B::Matrix) -> Vec<Vec<B::Scalar>> {
    let (rows, cols) = be.shape(m);
    (0..rows)
        .map(|i| (0..cols).map(|j| be.entry(m, i, j)).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algebra::{RationalFunction, Ring};
    use crate::linalg::rational_function::ExactBackend;
    use rug::Rational;

    fn q(n: i64, d: i64) -> Rational {
        Rational::from((n, d))
    }

    fn qm(rows: &[&[i64]]) -> QMatrix {
        rows.iter()
            .map(|r| r.iter().map(|&x| q(x, 1)).collect())
            .collect()
    }

    /// The gain over Q (constant rational functions), in the synthesis' shape.
    fn exact_gain(sys: &ExactSystem, poles: &[Rational]) -> QMatrix {
        let ring = Ring::new::<&str>(&[]).unwrap();
        let mut be = ExactBackend::new(&ring);
        let k = |x: &Rational| RationalFunction::constant(&ring, x.clone());
        let poles: Vec<PoleBlock<RationalFunction>> =
            poles.iter().map(|p| PoleBlock::Real(k(p))).collect();
        let solved = sys.to_backend(&be, k).decompose(&mut be, &poles).unwrap();
        assert!(be.error().is_none());
        rows(&be, &solved.gain)
            .iter()
            .map(|r| r.iter().map(|x| x.eval_rational(&[]).unwrap()).collect())
            .collect()
    }

    #[test]
    fn an_observer_is_the_transposed_dual_controller() {
        // A chain of three integrators seen through two outputs: the levels
        // take 2 and 1 poles.
        let a = qm(&[&[1, 1, 0], &[0, 1, 1], &[0, 0, 1]]);
        let c = qm(&[&[1, 0, 0], &[0, 0, 1]]);
        let poles = [q(1, 2), q(-1, 3), q(1, 5)];
        let observer = ExactSystem {
            synthesis: Synthesis::Observer,
            a: a.clone(),
            io: c.clone(),
        };
        let controller = ExactSystem {
            synthesis: Synthesis::Controller,
            a: q::transpose(&a),
            io: q::transpose(&c),
        };
        assert_eq!(check_levels(&observer), Ok(vec![2, 1]));
        assert_eq!(check_levels(&controller), Ok(vec![2, 1]));
        let l = exact_gain(&observer, &poles);
        let k = exact_gain(&controller, &poles);
        assert_eq!((l.len(), l[0].len()), (3, 2));
        assert_eq!(l, q::transpose(&k));
        // eig(A + L C) is the requested spectrum, exactly.
        let want = q::poly_from_roots(&poles, &[]);
        assert_eq!(q::charpoly(&observer.closed_loop(&l)), want);
        assert_eq!(q::charpoly(&controller.closed_loop(&k)), want);
    }

    #[test]
    fn an_unobservable_pair_names_the_unseen_direction() {
        // x2 never reaches the output and evolves on its own.
        let sys = ExactSystem {
            synthesis: Synthesis::Observer,
            a: qm(&[&[1, 0], &[0, 2]]),
            io: qm(&[&[1, 0]]),
        };
        let e = check_levels(&sys).unwrap_err();
        assert_eq!((e.kalman_rank, e.n, e.level), (1, 2, 1));
        assert_eq!(e.basis, vec![vec![q(0, 1), q(1, 1)]]);
        assert!(e.to_string().contains("along the direction x2"), "{e}");
    }
}
