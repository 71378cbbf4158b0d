//! The worst round-off error actually met: sampling plus a local search,
//! every error measured against exact rational evaluation at the binary
//! inputs. This is what the certificate's tightness is judged by (and a
//! soundness check: no error found may exceed the bound).

use super::roundoff::Format;
use crate::algebra::splitmix::SplitMix64;
use crate::ir::Program;
use crate::spec::Interval;
use rug::Rational;

/// Random points per search in the report (then as many local-search
/// steps per objective, half that).
pub const DEFAULT_SAMPLES: usize = 2000;

/// The worst errors found.
#[derive(Clone, Debug, PartialEq)]
pub struct Observed {
    /// Largest `max_i |ĝ_i − g_i| / max_i |g_i|` found.
    pub normwise: f64,
    /// Largest `|ĝ_i − g_i| / |g_i|` found per entry (over points where
    /// `g_i ≠ 0`).
    pub entries: Vec<f64>,
    /// Points evaluated exactly.
    pub points: usize,
}

/// The format's number nearest to `x`, moved inside `[lo, hi]`.
fn representable(x: f64, lo: f64, hi: f64, fmt: Format) -> f64 {
    match fmt {
        Format::Binary64 => x.clamp(lo, hi),
        Format::Binary32 => {
            let mut y = x.clamp(lo, hi) as f32;
            if f64::from(y) < lo {
                y = y.next_up();
            }
            if f64::from(y) > hi {
                y = y.next_down();
            }
            f64::from(y)
        }
    }
}

/// The program evaluated in `fmt`, operation by operation (the semantics of
/// the printed code; guards not applied).
pub fn evaluate(p: &Program, x: &[f64], fmt: Format) -> Vec<f64> {
    match fmt {
        Format::Binary64 => p.eval_f64(x).unwrap_or_default(),
        Format::Binary32 => p
            .eval_f32(x)
            .map(|v| v.into_iter().map(f64::from).collect())
            .unwrap_or_default(),
    }
}

/// Errors at one point: (normwise, per entry); `None` where the exact
/// formula divides by zero or the computation is not finite.
fn errors(p: &Program, x: &[f64], fmt: Format) -> Option<(f64, Vec<f64>)> {
    let exact_in: Vec<Rational> = x
        .iter()
        .map(|&v| Rational::from_f64(v))
        .collect::<Option<_>>()?;
    let exact = p.eval_outputs_exact(&exact_in)?;
    let computed = evaluate(p, x, fmt);
    let mut abs_err = Vec::with_capacity(exact.len());
    for (c, e) in computed.iter().zip(&exact) {
        let c = Rational::from_f64(*c)?;
        abs_err.push(Rational::from(&c - e).abs());
    }
    let size = exact.iter().map(|e| e.clone().abs()).max()?;
    let worst = abs_err.iter().max()?.clone();
    let to = crate::linalg::scalar::to_f64_nearest;
    let normwise = if worst == 0 {
        0.0
    } else if size == 0 {
        f64::INFINITY
    } else {
        to(&(worst / size))
    };
    let entries = abs_err
        .iter()
        .zip(&exact)
        .map(|(a, e)| {
            if *a == 0 {
                0.0
            } else if *e == 0 {
                f64::NAN
            } else {
                to(&Rational::from(a / e).abs())
            }
        })
        .collect();
    Some((normwise, entries))
}

/// Worst errors over `samples` random points of the box (and its corners),
/// then a local search from the worst points of each objective: random
/// moves of one coordinate at shrinking relative scales, kept when the
/// error grows.
pub fn worst_error(
    p: &Program,
    bx: &[Interval],
    fmt: Format,
    samples: usize,
    seed: u64,
) -> Observed {
    let to = crate::linalg::scalar::to_f64_nearest;
    let lo: Vec<f64> = bx.iter().map(|i| to(&i.lo)).collect();
    let hi: Vec<f64> = bx.iter().map(|i| to(&i.hi)).collect();
    // Keep the ends inside the box after rounding to f64.
    let lo: Vec<f64> = lo
        .iter()
        .zip(bx)
        .map(|(&l, i)| {
            if Rational::from_f64(l).is_some_and(|r| r < i.lo) {
                l.next_up()
            } else {
                l
            }
        })
        .collect();
    let hi: Vec<f64> = hi
        .iter()
        .zip(bx)
        .map(|(&h, i)| {
            if Rational::from_f64(h).is_some_and(|r| r > i.hi) {
                h.next_down()
            } else {
                h
            }
        })
        .collect();
    let d = bx.len();
    let k = p.outputs.len();
    let mut rng = SplitMix64(seed);
    let mut obs = Observed {
        normwise: 0.0,
        entries: vec![0.0; k],
        points: 0,
    };
    // Best point per objective (0 = normwise, 1 + i = entry i).
    let mut best: Vec<(f64, Vec<f64>)> = vec![(-1.0, Vec::new()); k + 1];
    let record = |x: &[f64],
                  obs: &mut Observed,
                  best: &mut Vec<(f64, Vec<f64>)>|
     -> Option<(f64, Vec<f64>)> {
        obs.points += 1;
        let (n, e) = errors(p, x, fmt)?;
        if n.is_finite() {
            obs.normwise = obs.normwise.max(n);
            if n > best[0].0 {
                best[0] = (n, x.to_vec());
            }
        }
        for (i, &ei) in e.iter().enumerate() {
            if ei.is_finite() {
                obs.entries[i] = obs.entries[i].max(ei);
                if ei > best[1 + i].0 {
                    best[1 + i] = (ei, x.to_vec());
                }
            }
        }
        Some((n, e))
    };
    let corners = if d <= 10 { 1usize << d } else { 0 };
    for mask in 0..corners {
        let x: Vec<f64> = (0..d)
            .map(|j| {
                let v = if mask >> j & 1 == 0 { lo[j] } else { hi[j] };
                representable(v, lo[j], hi[j], fmt)
            })
            .collect();
        record(&x, &mut obs, &mut best);
    }
    for _ in 0..samples {
        let x: Vec<f64> = (0..d)
            .map(|j| representable(lo[j] + rng.unit_f64() * (hi[j] - lo[j]), lo[j], hi[j], fmt))
            .collect();
        record(&x, &mut obs, &mut best);
    }
    // Local search per objective.
    let steps = samples / 2;
    for objective in 0..=k {
        let (mut val, mut x) = best[objective].clone();
        if x.is_empty() {
            continue;
        }
        for s in 0..steps {
            let j = (rng.next_u64() % d as u64) as usize;
            if lo[j] == hi[j] {
                continue;
            }
            // Relative scale from 1e-2 of the width down to a few ulps.
            let frac = (s as f64) / (steps.max(1) as f64);
            let scale = (hi[j] - lo[j]) * 10f64.powf(-2.0 - 12.0 * frac);
            let mut y = x.clone();
            y[j] = representable(
                x[j] + (rng.unit_f64() * 2.0 - 1.0) * scale,
                lo[j],
                hi[j],
                fmt,
            );
            if let Some((n, e)) = record(&y, &mut obs, &mut best) {
                let v = if objective == 0 { n } else { e[objective - 1] };
                if v.is_finite() && v > val {
                    val = v;
                    x = y;
                }
            }
        }
    }
    obs
}
