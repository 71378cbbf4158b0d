//! Deciding whether a validity condition can vanish on the envelope's box,
//! exactly.
//!
//! For a condition polynomial `f` and a box `B` (exact rational ends), the
//! answer is one of
//!
//! * **a margin**: a rational `m > 0` with `|f(x)| ≥ m` for every `x ∈ B`,
//!   proved by interval arithmetic with exact rational ends on a finite
//!   cover of `B` by sub-boxes (each term `c·Π xₖ^eₖ` enclosed exactly,
//!   the enclosures summed; a sub-box whose enclosure excludes 0 has
//!   `|f| ≥` the enclosure's distance to 0 on it); beside it the smallest
//!   `|f|` found at an exact sample point, so the reader sees how tight `m` is;
//! * **a zero**: an exact rational point of `B` where `f = 0`, found at a
//!   sample point or by solving exactly for a variable in which `f` is
//!   linear (`x_k = −a₀/a₁` with the other coordinates at a sample point);
//! * **a sign change without a rational zero**: two exact points of `B`
//!   where `f` has opposite signs. `B` is connected and `f` continuous, so
//!   `f` vanishes on the segment between them (intermediate value theorem);
//! * **undecided** within the sub-box budget (never claimed either way).
//!
//! Only the first is a success; `derive`, `report` and `generate` exit 1 on
//! the others, naming the condition and the points.

use crate::algebra::Poly;
use crate::spec::Interval;
use rug::Rational;
use std::collections::BinaryHeap;

/// Sub-boxes examined per condition before giving up (each costs one exact
/// interval evaluation and one exact point evaluation).
pub const MAX_BOXES: usize = 4000;

/// The margin is refined until it is within this factor of the smallest
/// sampled `|f|` (or the budget is spent).
const MARGIN_TARGET: f64 = 1.02;

/// What is known about a condition on the box.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Decision {
    /// `|f| ≥ lower` on the whole box; `sampled` is the smallest `|f|`
    /// met at an exact point of the box (`lower ≤ inf |f| ≤ sampled`).
    Margin { lower: Rational, sampled: Rational },
    /// `f(point) = 0` exactly.
    Zero { point: Vec<Rational> },
    /// `f(a)` and `f(b)` have opposite signs: a zero lies between them.
    SignChange { a: Vec<Rational>, b: Vec<Rational> },
    /// Neither proved within [`MAX_BOXES`] sub-boxes; `near` is the sample
    /// point of smallest `|f|`.
    Undecided { near: Vec<Rational> },
}

/// Exact enclosure of a polynomial over a box (one interval per ring
/// variable): sum of the terms' enclosures.
pub fn enclose(f: &Poly, bx: &[Interval]) -> Interval {
    let mut lo = Rational::new();
    let mut hi = Rational::new();
    for (exps, c) in f.terms() {
        let mut t = Interval {
            lo: c.clone(),
            hi: c,
        };
        for (k, &e) in exps.iter().enumerate() {
            if e > 0 {
                t = mul(&t, &pow(&bx[k], e));
            }
        }
        lo += &t.lo;
        hi += &t.hi;
    }
    Interval { lo, hi }
}

fn mul(a: &Interval, b: &Interval) -> Interval {
    let ps = [
        Rational::from(&a.lo * &b.lo),
        Rational::from(&a.lo * &b.hi),
        Rational::from(&a.hi * &b.lo),
        Rational::from(&a.hi * &b.hi),
    ];
    let lo = ps.iter().min().cloned().unwrap_or_default();
    let hi = ps.iter().max().cloned().unwrap_or_default();
    Interval { lo, hi }
}

fn pow(x: &Interval, e: u32) -> Interval {
    let p = |q: &Rational| -> Rational {
        let mut r = Rational::from(1);
        for _ in 0..e {
            r *= q;
        }
        r
    };
    if e % 2 == 1 || x.lo >= 0 {
        Interval {
            lo: p(&x.lo),
            hi: p(&x.hi),
        }
    } else if x.hi <= 0 {
        Interval {
            lo: p(&x.hi),
            hi: p(&x.lo),
        }
    } else {
        let m = std::cmp::max(Rational::from(-&x.lo), x.hi.clone());
        Interval {
            lo: Rational::new(),
            hi: p(&m),
        }
    }
}

fn center(bx: &[Interval]) -> Vec<Rational> {
    bx.iter()
        .map(|i| Rational::from(&i.lo + &i.hi) / 2u32)
        .collect()
}

/// Distance of an interval to 0 (0 when it contains 0).
fn mignitude(i: &Interval) -> Rational {
    if i.lo > 0 {
        i.lo.clone()
    } else if i.hi < 0 {
        Rational::from(-&i.hi)
    } else {
        Rational::new()
    }
}

fn to_f64(q: &Rational) -> f64 {
    crate::linalg::scalar::to_f64_nearest(q)
}

/// A sub-box ordered for refinement: smallest proved lower bound first.
struct Cell {
    bx: Vec<Interval>,
    lower: Rational,
}

impl PartialEq for Cell {
    fn eq(&self, other: &Self) -> bool {
        self.lower == other.lower
    }
}
impl Eq for Cell {}
impl PartialOrd for Cell {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Cell {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        // BinaryHeap is a max-heap: reverse, so the smallest bound pops first.
        other.lower.cmp(&self.lower)
    }
}

/// Splits the box in two along the variable (among `vars`) of largest
/// relative width, at the exact midpoint.
fn split(bx: &[Interval], vars: &[usize]) -> Option<(Vec<Interval>, Vec<Interval>)> {
    let k = vars
        .iter()
        .copied()
        .filter(|&k| bx[k].lo < bx[k].hi)
        .max_by(|&a, &b| {
            let rel = |k: usize| {
                let w = to_f64(&Rational::from(&bx[k].hi - &bx[k].lo));
                let s = to_f64(&bx[k].lo).abs().max(to_f64(&bx[k].hi).abs());
                if s > 0.0 {
                    w / s
                } else {
                    f64::INFINITY
                }
            };
            rel(a).total_cmp(&rel(b)).then(b.cmp(&a))
        })?;
    let mid = Rational::from(&bx[k].lo + &bx[k].hi) / 2u32;
    let mut left = bx.to_vec();
    let mut right = bx.to_vec();
    left[k].hi = mid.clone();
    right[k].lo = mid;
    Some((left, right))
}

/// Exact zero of `f` on the box from the sample point `at`: for each
/// variable in which `f` is linear, `x_k = −a₀/a₁` at the other coordinates.
fn solve_linear(f: &Poly, bx: &[Interval], at: &[Rational]) -> Option<Vec<Rational>> {
    for k in f.variables() {
        if f.degree(k) != Some(1) {
            continue;
        }
        let mut a0 = Rational::new();
        let mut a1 = Rational::new();
        for (e, c) in f.coefficients_in(k) {
            let v = c.eval_rational(at).ok()?;
            if e == 0 {
                a0 = v;
            } else {
                a1 = v;
            }
        }
        if a1 == 0 {
            continue;
        }
        let x = -a0 / a1;
        if x >= bx[k].lo && x <= bx[k].hi {
            let mut p = at.to_vec();
            p[k] = x;
            if f.eval_rational(&p).ok()? == 0 {
                return Some(p);
            }
        }
    }
    None
}

/// Decides `f ≠ 0` on `bx` (one interval per ring variable).
pub fn decide(f: &Poly, bx: &[Interval]) -> Decision {
    let vars = f.variables();
    let eval = |p: &[Rational]| f.eval_rational(p).unwrap_or_default();
    // Sample points: the corners of the box in the variables of f (up to
    // 2^6 of them) and the centre of every sub-box examined.
    let mut samples: Vec<(Vec<Rational>, Rational)> = Vec::new();
    let c0 = center(bx);
    let corner_vars: Vec<usize> = vars.iter().copied().take(6).collect();
    for mask in 0..(1u32 << corner_vars.len()) {
        let mut p = c0.clone();
        for (bit, &k) in corner_vars.iter().enumerate() {
            p[k] = if mask >> bit & 1 == 0 {
                bx[k].lo.clone()
            } else {
                bx[k].hi.clone()
            };
        }
        let v = eval(&p);
        samples.push((p, v));
    }
    let mut heap = BinaryHeap::new();
    heap.push(Cell {
        lower: mignitude(&enclose(f, bx)),
        bx: bx.to_vec(),
    });
    let mut examined = 1usize;
    loop {
        // A zero or a sign change among the samples settles it.
        if let Some((p, _)) = samples.iter().find(|(_, v)| *v == 0) {
            return Decision::Zero { point: p.clone() };
        }
        let pos = samples.iter().find(|(_, v)| *v > 0);
        let neg = samples.iter().find(|(_, v)| *v < 0);
        if let (Some((a, _)), Some((b, _))) = (pos, neg) {
            for (p, _) in [pos, neg].into_iter().flatten() {
                if let Some(z) = solve_linear(f, bx, p) {
                    return Decision::Zero { point: z };
                }
            }
            return Decision::SignChange {
                a: a.clone(),
                b: b.clone(),
            };
        }
        let (near, sampled) = samples
            .iter()
            .min_by(|x, y| x.1.clone().abs().cmp(&y.1.clone().abs()))
            .map(|(p, v)| (p.clone(), v.clone().abs()))
            .unwrap_or_default();
        let Some(worst) = heap.pop() else {
            return Decision::Undecided { near };
        };
        let proved = worst.lower > 0;
        if proved && to_f64(&sampled) <= MARGIN_TARGET * to_f64(&worst.lower) {
            return Decision::Margin {
                lower: worst.lower,
                sampled,
            };
        }
        let parts = if examined + 2 > MAX_BOXES {
            None
        } else {
            split(&worst.bx, &vars)
        };
        let Some((l, r)) = parts else {
            // Budget spent (or a point box): the proved margin stands if
            // there is one; otherwise nothing is claimed.
            return if proved {
                Decision::Margin {
                    lower: worst.lower,
                    sampled,
                }
            } else {
                Decision::Undecided { near }
            };
        };
        for part in [l, r] {
            examined += 1;
            let c = center(&part);
            let v = eval(&c);
            samples.push((c, v));
            heap.push(Cell {
                lower: mignitude(&enclose(f, &part)),
                bx: part,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::algebra::{RationalFunction, Ring};

    fn iv(lo: &str, hi: &str) -> Interval {
        let q = |s: &str| crate::spec::parse_constant(s).unwrap();
        Interval {
            lo: q(lo),
            hi: q(hi),
        }
    }

    fn poly(r: &std::sync::Arc<Ring>, s: &str) -> Poly {
        RationalFunction::parse(r, s).unwrap().to_poly().unwrap()
    }

    #[test]
    fn a_flat_plate_inside_the_box_is_found_exactly() {
        let r = Ring::new(&["Jx", "Jy", "Jz"]).unwrap();
        let f = poly(&r, "Jx + Jy - Jz");
        let bx = [iv("1", "2"), iv("1", "2"), iv("2.5", "3.5")];
        match decide(&f, &bx) {
            Decision::Zero { point } => {
                assert_eq!(f.eval_rational(&point).unwrap(), 0);
                for (x, i) in point.iter().zip(&bx) {
                    assert!(*x >= i.lo && *x <= i.hi);
                }
            }
            d => panic!("expected an exact zero, got {d:?}"),
        }
    }

    #[test]
    fn a_margin_is_a_true_lower_bound_and_tight() {
        let r = Ring::new(&["Jx", "Jy", "Jz"]).unwrap();
        let f = poly(&r, "Jx + Jy - Jz");
        let bx = [iv("1", "2"), iv("1", "2"), iv("1", "1.5")];
        // min of Jx + Jy - Jz is 1 + 1 - 1.5 = 1/2, at a corner.
        match decide(&f, &bx) {
            Decision::Margin { lower, sampled } => {
                assert!(lower <= (1, 2) && lower > 0);
                assert_eq!(sampled, Rational::from((1, 2)));
            }
            d => panic!("expected a margin, got {d:?}"),
        }
        // A nonlinear factor whose minimum is interior: x^2 - x + 1 ≥ 3/4.
        let r1 = Ring::new(&["x"]).unwrap();
        let g = poly(&r1, "x^2 - x + 1");
        match decide(&g, &[iv("-3", "3")]) {
            Decision::Margin { lower, sampled } => {
                assert!(lower <= (3, 4) && lower > 0);
                assert!(to_f64(&sampled) <= MARGIN_TARGET * to_f64(&lower));
            }
            d => panic!("expected a margin, got {d:?}"),
        }
    }

    #[test]
    fn a_zero_on_the_boundary_and_an_irrational_zero() {
        let r = Ring::new(&["h"]).unwrap();
        assert_eq!(
            decide(&poly(&r, "h"), &[iv("0", "1")]),
            Decision::Zero {
                point: vec![Rational::new()]
            }
        );
        // x^2 - 2 vanishes at sqrt(2): proved by a sign change.
        let r1 = Ring::new(&["x"]).unwrap();
        match decide(&poly(&r1, "x^2 - 2"), &[iv("1", "2")]) {
            Decision::SignChange { a, b } => {
                let f = poly(&r1, "x^2 - 2");
                let (fa, fb) = (f.eval_rational(&a).unwrap(), f.eval_rational(&b).unwrap());
                assert!(fa > 0 && fb < 0);
            }
            d => panic!("expected a sign change, got {d:?}"),
        }
    }
}
