//! The resource budget of a command (`--max-terms`, `--timeout`): one
//! deadline for the whole command, and a largest polynomial, enforced by the
//! engine's cooperative checks ([`crate::algebra::budget`]).

pub use crate::algebra::budget::Exceeded;
use crate::algebra::budget::{self as engine, Limits};
use std::time::{Duration, Instant};

/// The default `--max-terms`: no gain formula worth emitting has a
/// polynomial of a million terms (the paper's channels peak in the
/// hundreds; a million terms of big integers is already hundreds of MB), so
/// hitting it means the expressions explode.
pub const DEFAULT_MAX_TERMS: usize = 1_000_000;

/// Limits shared by every derivation of one command.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    max_terms: Option<usize>,
    deadline: Option<(Instant, Duration)>,
}

impl Budget {
    /// No limits at all (the library default).
    pub fn unlimited() -> Budget {
        Budget {
            max_terms: None,
            deadline: None,
        }
    }

    /// At most `max_terms` terms in any polynomial, and `timeout` from now.
    pub fn new(max_terms: Option<usize>, timeout: Option<Duration>) -> Budget {
        Budget {
            max_terms,
            deadline: timeout.and_then(|t| Instant::now().checked_add(t).map(|d| (d, t))),
        }
    }

    /// Fails when the deadline has passed.
    pub fn check(&self) -> Result<(), Exceeded> {
        match self.deadline {
            Some((d, limit)) if Instant::now() >= d => Err(Exceeded::Time { limit }),
            _ => Ok(()),
        }
    }

    /// Runs `f` with the engine limited to what is left of this budget.
    pub fn run<R>(&self, f: impl FnOnce() -> R) -> Result<R, Exceeded> {
        self.check()?;
        let timeout = self
            .deadline
            .map(|(d, _)| d.saturating_duration_since(Instant::now()));
        let result = engine::run(
            Limits {
                max_terms: self.max_terms,
                timeout,
            },
            f,
        );
        // The engine reports the time left; the user set the whole timeout.
        match (result, self.deadline) {
            (Err(Exceeded::Time { .. }), Some((_, limit))) => Err(Exceeded::Time { limit }),
            (r, _) => r,
        }
    }
}
