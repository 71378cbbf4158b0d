//! Cooperative resource limits for the engine: a largest polynomial (in
//! terms) and a deadline, checked at the engine's hot spots — polynomial
//! products, sums and exact divisions, and the modular gcd's loop over
//! primes and evaluation points — so an honest but exploding computation
//! stops within a small overshoot of its limits instead of running for
//! hours or exhausting memory.
//!
//! The limits are per thread and apply only inside [`run`]. A check that
//! fails *unwinds* to `run` (with [`std::panic::resume_unwind`], which does
//! not run the panic hook, so nothing is printed) carrying an [`Exceeded`];
//! `run` returns it as an error. Unwinding instead of returning an error
//! keeps every engine signature unchanged: the engine's internal
//! `expect`s state facts about exact arithmetic ("the gcd divides"), which
//! an early `Err` from deep inside a product would turn into false panics.
//! Everything the computation built is dropped on the way out; nothing is
//! shared with the caller, so no state is left half-updated. Outside `run`
//! (the default) the checks cost one thread-local read and never fire.

use std::cell::Cell;
use std::fmt;
use std::time::{Duration, Instant};

/// What to limit. `None` is unlimited.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Limits {
    /// The most terms any polynomial may have (numerators and denominators
    /// of rational functions, intermediate products, gcd inputs).
    pub max_terms: Option<usize>,
    /// Wall-clock time from the start of [`run`].
    pub timeout: Option<Duration>,
}

/// Which limit was hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exceeded {
    /// A polynomial reached `got` terms, more than `limit`.
    Terms { limit: usize, got: usize },
    /// The computation ran past `limit`.
    Time { limit: Duration },
}

impl fmt::Display for Exceeded {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Exceeded::Terms { limit, got } => write!(
                f,
                "an intermediate polynomial reached {got} terms, over the limit of {limit} \
                 (--max-terms); the expressions of this derivation explode"
            ),
            Exceeded::Time { limit } => write!(
                f,
                "the derivation did not finish within {} s (--timeout)",
                limit.as_secs_f64()
            ),
        }
    }
}

impl std::error::Error for Exceeded {}

thread_local! {
    static MAX_TERMS: Cell<usize> = const { Cell::new(usize::MAX) };
    static DEADLINE: Cell<Option<(Instant, Duration)>> = const { Cell::new(None) };
    static WORK: Cell<u64> = const { Cell::new(0) };
}

/// Reads the clock once this many units of work have been reported: a unit
/// is one coefficient operation (a multiply-add of big integers, tens of ns
/// to a few µs), so the clock (tens of ns) is read about every millisecond.
const WORK_PER_CLOCK: u64 = 4096;

fn exceed(e: Exceeded) -> ! {
    std::panic::resume_unwind(Box::new(e))
}

/// Fails (unwinds to [`run`]) if `n` terms exceed the active limit.
#[inline]
pub(crate) fn terms(n: usize) {
    let limit = MAX_TERMS.with(Cell::get);
    if n > limit {
        exceed(Exceeded::Terms { limit, got: n });
    }
}

/// Reports `units` coefficient operations: fails (unwinds to [`run`]) past
/// the active deadline.
#[inline]
pub(crate) fn work(units: usize) {
    if DEADLINE.with(Cell::get).is_none() {
        return;
    }
    let due = WORK.with(|w| {
        let v = w.get().saturating_add(units as u64);
        if v >= WORK_PER_CLOCK {
            w.set(0);
            true
        } else {
            w.set(v);
            false
        }
    });
    if due {
        check_clock();
    }
}

/// Fails (unwinds to [`run`]) past the active deadline; reads the clock.
pub(crate) fn check_clock() {
    if let Some((deadline, limit)) = DEADLINE.with(Cell::get) {
        if Instant::now() >= deadline {
            exceed(Exceeded::Time { limit });
        }
    }
}

/// Restores the previous limits when dropped (also while unwinding).
struct Restore {
    max_terms: usize,
    deadline: Option<(Instant, Duration)>,
}

impl Drop for Restore {
    fn drop(&mut self) {
        MAX_TERMS.with(|c| c.set(self.max_terms));
        DEADLINE.with(|c| c.set(self.deadline));
    }
}

/// Runs `f` under `limits` on this thread. Nested calls keep the tighter
/// of the two limits. A panic of `f` that is not a limit passes through.
pub fn run<R>(limits: Limits, f: impl FnOnce() -> R) -> Result<R, Exceeded> {
    let restore = Restore {
        max_terms: MAX_TERMS.with(Cell::get),
        deadline: DEADLINE.with(Cell::get),
    };
    let max_terms = limits
        .max_terms
        .unwrap_or(usize::MAX)
        .min(restore.max_terms);
    let deadline = match (limits.timeout, restore.deadline) {
        (Some(t), Some(outer)) => {
            let inner = Instant::now().checked_add(t).map(|d| (d, t));
            Some(match inner {
                Some(i) if i.0 < outer.0 => i,
                _ => outer,
            })
        }
        (Some(t), None) => Instant::now().checked_add(t).map(|d| (d, t)),
        (None, outer) => outer,
    };
    MAX_TERMS.with(|c| c.set(max_terms));
    DEADLINE.with(|c| c.set(deadline));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    drop(restore);
    match result {
        Ok(r) => Ok(r),
        Err(payload) => match payload.downcast::<Exceeded>() {
            Ok(e) => Err(*e),
            Err(other) => std::panic::resume_unwind(other),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algebra::{RationalFunction, Ring};

    #[test]
    fn term_limit_stops_an_exploding_power_and_restores_the_limits() {
        let ring = Ring::new(&["a", "b", "c", "d"]).unwrap();
        let f = RationalFunction::parse(&ring, "a + b + c + d").unwrap();
        let limits = Limits {
            max_terms: Some(10_000),
            timeout: None,
        };
        // (a+b+c+d)^1000 has C(1003, 3) ≈ 1.7·10^8 terms.
        let r = run(limits, || f.pow(1000));
        assert!(
            matches!(r, Err(Exceeded::Terms { limit: 10_000, .. })),
            "{r:?}"
        );
        // Outside `run` there is no limit, and small work inside passes.
        assert_eq!(MAX_TERMS.with(Cell::get), usize::MAX);
        let ok = run(limits, || f.pow(3).unwrap().numer().nterms()).unwrap();
        assert_eq!(ok, 20);
    }

    #[test]
    fn deadline_stops_a_long_computation_promptly() {
        let ring = Ring::new(&["a", "b", "c"]).unwrap();
        let f = RationalFunction::parse(&ring, "a + b + c + 1").unwrap();
        let limits = Limits {
            max_terms: None,
            timeout: Some(Duration::from_millis(200)),
        };
        let start = Instant::now();
        let r = run(limits, || f.pow(1000));
        let took = start.elapsed();
        assert!(matches!(r, Err(Exceeded::Time { .. })), "{r:?}");
        // The overshoot is one unit of work; 2 s is generous for CI.
        assert!(took < Duration::from_secs(2), "took {took:?}");
        assert!(DEADLINE.with(Cell::get).is_none());
    }

    #[test]
    fn other_panics_pass_through() {
        let r = std::panic::catch_unwind(|| {
            run(Limits::default(), || -> () {
                std::panic::resume_unwind(Box::new(7u8))
            })
        });
        assert_eq!(*r.unwrap_err().downcast::<u8>().unwrap(), 7);
    }
}
