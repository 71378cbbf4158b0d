//! From a list of requested poles to the Φ blocks of the levels.
//!
//! Levels `0..J` take `m` poles each and the top level `J` takes `n_J` (see
//! [`super::level_sizes`]). A real pole is a 1×1 block; a conjugate pair
//! `re ± i·im` is the real 2×2 block `[[re, im], [−im, re]]` and must sit
//! inside one level. Pairs are placed first, each in the first level with two
//! free slots, then real poles fill the remaining slots in the order given —
//! this succeeds whenever any arrangement does (at most `⌊c/2⌋` pairs fit a
//! level of `c` slots). With one output (`m = 1`) every level takes a single
//! real pole, so a complex pair cannot be placed this way; the
//! characteristic-polynomial form of a pole set is the route for it.

use crate::linalg::Backend;
use std::fmt;

/// A requested real pole or conjugate pair.
#[derive(Clone, Debug, PartialEq)]
pub enum PoleBlock<S> {
    Real(S),
    /// The pair `re ± i·im`.
    Pair {
        re: S,
        im: S,
    },
}

impl<S> PoleBlock<S> {
    /// How many poles the block holds.
    pub fn size(&self) -> usize {
        match self {
            PoleBlock::Real(_) => 1,
            PoleBlock::Pair { .. } => 2,
        }
    }

    /// Applies `f` to the scalars of the block.
    pub fn map<T>(&self, mut f: impl FnMut(&S) -> T) -> PoleBlock<T> {
        match self {
            PoleBlock::Real(s) => PoleBlock::Real(f(s)),
            PoleBlock::Pair { re, im } => PoleBlock::Pair {
                re: f(re),
                im: f(im),
            },
        }
    }
}

/// The poles could not be arranged into the levels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PoleLayoutError {
    /// The number of poles is not `n`.
    Count { expected: usize, got: usize },
    /// More conjugate pairs than the levels can hold.
    Pairs {
        pairs: usize,
        capacity: usize,
        /// The largest level size (1: every level takes one real pole).
        m: usize,
    },
}

impl fmt::Display for PoleLayoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PoleLayoutError::Count { expected, got } => {
                write!(f, "{got} poles given, the system has {expected} states")
            }
            PoleLayoutError::Pairs { pairs, m: 1, .. } => write!(
                f,
                "{pairs} complex pair(s) requested, but with one output every level of the \
                 decomposition takes one real pole; give the pole set as `coefficients` of the \
                 characteristic polynomial instead"
            ),
            PoleLayoutError::Pairs {
                pairs, capacity, ..
            } => write!(
                f,
                "{pairs} complex pair(s) requested, but the levels of the decomposition hold at \
                 most {capacity} pair(s) (a pair must stay inside one level)"
            ),
        }
    }
}

impl std::error::Error for PoleLayoutError {}

/// Poles arranged level by level.
#[derive(Clone, Debug, PartialEq)]
pub struct LevelPoles<S> {
    sizes: Vec<usize>,
    levels: Vec<Vec<PoleBlock<S>>>,
}

impl<S: Clone> LevelPoles<S> {
    /// Arranges `poles` into levels of the given sizes (see
    /// [`super::level_sizes`] for equal observability indices).
    pub fn arrange(sizes: &[usize], poles: &[PoleBlock<S>]) -> Result<Self, PoleLayoutError> {
        let n: usize = sizes.iter().sum();
        let got: usize = poles.iter().map(PoleBlock::size).sum();
        if got != n || sizes.is_empty() {
            return Err(PoleLayoutError::Count { expected: n, got });
        }
        let capacity = sizes.to_vec();
        let mut free = capacity.clone();
        let mut levels: Vec<Vec<PoleBlock<S>>> = vec![Vec::new(); capacity.len()];
        let pairs = poles.iter().filter(|p| p.size() == 2).count();
        let pair_capacity: usize = capacity.iter().map(|c| c / 2).sum();
        if pairs > pair_capacity {
            return Err(PoleLayoutError::Pairs {
                pairs,
                capacity: pair_capacity,
                m: capacity.iter().copied().max().unwrap_or(0),
            });
        }
        for p in poles.iter().filter(|p| p.size() == 2) {
            // Exists: pairs ≤ Σ⌊c/2⌋ and every placement uses the first fit.
            if let Some(k) = free.iter().position(|&f| f >= 2) {
                free[k] -= 2;
                levels[k].push(p.clone());
            }
        }
        for p in poles.iter().filter(|p| p.size() == 1) {
            if let Some(k) = free.iter().position(|&f| f >= 1) {
                free[k] -= 1;
                levels[k].push(p.clone());
            }
        }
        Ok(LevelPoles {
            sizes: capacity,
            levels,
        })
    }

    /// Block sizes per level (`m, …, m, n_J`).
    pub fn sizes(&self) -> Vec<usize> {
        self.sizes.clone()
    }

    /// The poles of level `k`.
    pub fn level(&self, k: usize) -> &[PoleBlock<S>] {
        &self.levels[k]
    }

    /// Applies `f` to every scalar (e.g. exact poles to f64).
    pub fn map<T>(&self, mut f: impl FnMut(&S) -> T) -> LevelPoles<T> {
        LevelPoles {
            sizes: self.sizes.clone(),
            levels: self
                .levels
                .iter()
                .map(|l| l.iter().map(|p| p.map(&mut f)).collect())
                .collect(),
        }
    }
}

impl<S> LevelPoles<S> {
    /// The block-diagonal real matrix whose spectrum is the poles of level `k`
    /// (Φ_k for `k < J`, Λ for the top level).
    pub fn block<Bk: Backend<Scalar = S>>(&self, be: &Bk, k: usize) -> Bk::Matrix
    where
        S: Clone,
    {
        let n = self.sizes[k];
        // Position of each block's first row.
        let mut entries: Vec<(usize, usize, S)> = Vec::new();
        let mut at = 0;
        for p in &self.levels[k] {
            match p {
                PoleBlock::Real(s) => entries.push((at, at, s.clone())),
                PoleBlock::Pair { re, im } => {
                    entries.push((at, at, re.clone()));
                    entries.push((at, at + 1, im.clone()));
                    entries.push((at + 1, at, be.neg(im)));
                    entries.push((at + 1, at + 1, re.clone()));
                }
            }
            at += p.size();
        }
        be.from_fn(n, n, &mut |i, j| {
            entries
                .iter()
                .find(|(r, c, _)| *r == i && *c == j)
                .map(|(_, _, s)| s.clone())
                .unwrap_or_else(|| be.zero())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_fill_first_then_reals() {
        let poles = [
            PoleBlock::Real(1.0),
            PoleBlock::Real(2.0),
            PoleBlock::Pair { re: 0.1, im: 0.2 },
            PoleBlock::Pair { re: 0.3, im: 0.4 },
        ];
        let lp = LevelPoles::arrange(&[3, 3], &poles).unwrap();
        assert_eq!(lp.sizes(), vec![3, 3]);
        assert_eq!(lp.level(0).len(), 2);
        assert_eq!(lp.level(1).len(), 2);
    }

    #[test]
    fn single_output_rejects_pairs() {
        let poles = [PoleBlock::Real(1.0), PoleBlock::Pair { re: 0.1, im: 0.2 }];
        let e = LevelPoles::arrange(&[1, 1, 1], &poles).unwrap_err();
        assert!(e.to_string().contains("coefficients"));
    }

    #[test]
    fn wrong_count_is_an_error() {
        let e = LevelPoles::arrange(&[1, 1, 1], &[PoleBlock::Real(1.0)]).unwrap_err();
        assert_eq!(
            e,
            PoleLayoutError::Count {
                expected: 3,
                got: 1
            }
        );
    }

    #[test]
    fn too_many_pairs_for_odd_levels() {
        // n = 6, m = 3: two levels of 3 hold two pairs at most.
        let pair = PoleBlock::Pair { re: 0.1, im: 0.2 };
        let e = LevelPoles::arrange(&[3, 3], &[pair.clone(), pair.clone(), pair]).unwrap_err();
        assert!(matches!(
            e,
            PoleLayoutError::Pairs {
                pairs: 3,
                capacity: 2,
                ..
            }
        ));
    }
}
