//! Rigorous round-off bounds of an emitted [`Program`] over a box.
//!
//! The program is the one the printers print: its operations in its order,
//! each rounded once to nearest in the target format, constants rounded to
//! nearest. The inputs are the exact binary numbers passed in, anywhere in
//! the box; the reference is the exact value of the same formulas at those
//! inputs. The bound is derived in `docs/certificates.md`; in short, for every
//! node `w` and every sub-box `S` this module computes
//!
//! * `V_w`, an interval enclosing the exact value of `w` over `S`
//!   (interval arithmetic in f64, every end rounded outward), and
//! * `E_w`, an upper bound of `|ŵ − w|` over `S` (rounded upward),
//!
//! by the standard model `fl(a ∘ b) = (a ∘ b)(1 + δ) + η`, `|δ| ≤ u`,
//! `|η| ≤ η₀ = λ`, the smallest normal number ([`Format::underflow_unit`]),
//! which holds with gradual underflow, flush-to-zero and
//! denormals-are-zero alike (η for `*` and `/`, and for a sum that may
//! land below the normal range, where flush-to-zero flushes it):
//!
//! | op | propagated error `P` | `E_w` |
//! |----|----------------------|-------|
//! | `a ± b` | `E_a + E_b` | `P + u·(|V_w| + P)` (`+ η₀` where `⟨V_w⟩ − P < λ` unless both operands are at least λ/(2u), multiples of λ), or `P` when exact (Sterbenz, not flushed) |
//! | `a · b` | `|V_a| E_b + |V_b| E_a + E_a E_b` | `P + u·(|V_w| + P) + η₀`, or `P` for a power of two |
//! | `a / b` | `(E_a + |V_w| E_b) / (⟨V_b⟩ − E_b)` | `P + u·(|V_w| + P) + η₀` |
//!
//! with `|V|` the largest magnitude in `V` and `⟨V⟩` the smallest (a
//! division is certified only where `⟨V_b⟩ > E_b`, so the computed divisor
//! is nonzero). No overflow: every node needs `(|V_w| + P)(1 + u) + η₀` below
//! the largest finite number. The relative bounds of a sub-box are
//! `max_i E_i / max_i ⟨V_i⟩` (normwise) and `E_i / ⟨V_i⟩` (per entry); the
//! bound over the box is the largest over a finite cover by sub-boxes,
//! refined by greedy bisection until it is within [`REFINE_TARGET`] of the
//! largest pointwise bound met (or the split budget is spent).

use crate::ir::{Op, Program};
use crate::spec::Interval;
use rug::Rational;

/// A binary floating-point format of the generated code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Binary64,
    Binary32,
}

impl Format {
    /// Unit round-off (round to nearest).
    pub fn unit_roundoff(self) -> f64 {
        match self {
            Format::Binary64 => f64::EPSILON / 2.0,
            Format::Binary32 => f64::from(f32::EPSILON) / 2.0,
        }
    }

    /// `k` of the underflow unit `λ = 2^-k` of the shared rounding model
    /// ([`Format::underflow_unit`]): 1022 for binary64, 126 for binary32.
    pub const fn underflow_bits(self) -> u32 {
        match self {
            Format::Binary64 => 1022,
            Format::Binary32 => 126,
        }
    }

    /// The underflow unit `λ` of the rounding model shared by the
    /// certificates and the generated functions' running bounds: the
    /// smallest *normal* number (2^-1022, 2^-126). It bounds the absolute
    /// error any one operation can make below the normal range under every
    /// underflow mode the contract covers: gradual underflow (at most half
    /// the subnormal spacing), flush-to-zero (a result below the normal
    /// range becomes ±0: an error below λ) and denormals-are-zero (a
    /// subnormal operand read as ±0); `docs/accuracy.md`, section 1.
    pub fn underflow_unit(self) -> f64 {
        2f64.powi(-(self.underflow_bits() as i32))
    }

    /// The largest finite number.
    pub fn max_finite(self) -> f64 {
        match self {
            Format::Binary64 => f64::MAX,
            Format::Binary32 => f64::from(f32::MAX),
        }
    }

    /// The constant as the generated code holds it (exactly).
    pub fn round(self, q: &Rational) -> Option<Rational> {
        match self {
            Format::Binary64 => Rational::from_f64(crate::linalg::scalar::to_f64_nearest(q)),
            Format::Binary32 => Rational::from_f32(crate::linalg::scalar::to_f32_nearest(q)),
        }
    }

    /// Name as in JSON and the docs.
    pub fn name(self) -> &'static str {
        match self {
            Format::Binary64 => "f64",
            Format::Binary32 => "f32",
        }
    }
}

/// Bisection stops once the box bound is within this factor of the largest
/// pointwise bound found (the bound at a point is the analysis of the
/// degenerate box, so the cover cannot do better than that).
pub const REFINE_TARGET: f64 = 1.01;

/// Variables tried per split (those of largest relative width).
pub const SPLIT_CANDIDATES: usize = 3;

/// Splits per objective (normwise, then each entry).
pub const MAX_SPLITS: usize = 150;

/// A closed interval of reals with f64 ends (lo ≤ hi, possibly infinite).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Iv {
    lo: f64,
    hi: f64,
}

fn up(x: f64) -> f64 {
    if x.is_nan() {
        f64::INFINITY
    } else {
        x.next_up()
    }
}
fn down(x: f64) -> f64 {
    if x.is_nan() {
        f64::NEG_INFINITY
    } else {
        x.next_down()
    }
}

impl Iv {
    fn exact(q: &Rational) -> Iv {
        let x = crate::linalg::scalar::to_f64_nearest(q);
        let r = Rational::from_f64(x);
        match r {
            Some(r) if r == *q => Iv { lo: x, hi: x },
            _ => Iv {
                lo: down(x),
                hi: up(x),
            },
        }
    }
    fn of(i: &Interval) -> Iv {
        Iv {
            lo: Iv::exact(&i.lo).lo,
            hi: Iv::exact(&i.hi).hi,
        }
    }
    /// Largest magnitude.
    fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }
    /// Smallest magnitude (0 when the interval contains 0).
    fn mig(self) -> f64 {
        if self.lo > 0.0 {
            self.lo
        } else if self.hi < 0.0 {
            -self.hi
        } else {
            0.0
        }
    }
    fn neg(self) -> Iv {
        Iv {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
    fn abs(self) -> Iv {
        Iv {
            lo: self.mig(),
            hi: self.mag(),
        }
    }
    fn add(self, b: Iv) -> Iv {
        Iv {
            lo: down(self.lo + b.lo),
            hi: up(self.hi + b.hi),
        }
    }
    fn mul(self, b: Iv) -> Iv {
        let ps = [
            self.lo * b.lo,
            self.lo * b.hi,
            self.hi * b.lo,
            self.hi * b.hi,
        ];
        // 0 · ∞ (NaN) only arises for an unbounded operand: unbounded result.
        if ps.iter().any(|p| p.is_nan()) {
            return Iv {
                lo: f64::NEG_INFINITY,
                hi: f64::INFINITY,
            };
        }
        Iv {
            lo: down(ps.iter().copied().fold(f64::INFINITY, f64::min)),
            hi: up(ps.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
        }
    }
    /// `self / b` for `b` not containing 0.
    fn div(self, b: Iv) -> Iv {
        let ps = [
            self.lo / b.lo,
            self.lo / b.hi,
            self.hi / b.lo,
            self.hi / b.hi,
        ];
        Iv {
            lo: down(ps.iter().copied().fold(f64::INFINITY, f64::min)),
            hi: up(ps.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
        }
    }
}

/// What is known of one node over a sub-box.
#[derive(Clone, Copy, Debug)]
struct Node {
    /// Encloses the exact value.
    v: Iv,
    /// `|ŵ − w| ≤ e` (absolute).
    e: f64,
    /// `|ŵ − w| ≤ r·|w|` (relative; ∞ when unknown).
    r: f64,
}

impl Node {
    /// The absolute bound, sharpened by the relative one.
    fn abs_err(&self) -> f64 {
        self.e.min(up(self.r * self.v.mag()))
    }
}

/// Sums and products of nonnegative bounds, rounded upward.
fn add_up(a: f64, b: f64) -> f64 {
    up(a + b)
}
fn mul_up(a: f64, b: f64) -> f64 {
    up(a * b)
}

/// Relative error of `x + y` when `x` dominates: `|y| ≤ K|x|` on the
/// sub-box with `K = |V_y| / ⟨V_x⟩ < 1` and `|ŷ − y| ≤ E_y` give `|err| ≤
/// R_x|x| + E_y ≤ (R_x + E_y/⟨V_x⟩)|x|` and `|x + y| ≥ (1 − K)|x|`, so
/// `(R_x + E_y/⟨V_x⟩)/(1 − K)` (∞ when no operand dominates). Unlike the
/// absolute bound over `⟨V_w⟩` it does not grow with the spread of the
/// magnitudes over the sub-box, which is what a sum of terms of very
/// different sizes and opposite signs needs (`P/(Ω³h³…) − 6Jx/(ΩhD)` of a
/// deadbeat gain); and it needs no relative bound of the small operand,
/// which may vanish (`E_y ≤ R_y|V_y| = K·R_y·⟨V_x⟩` when it has one).
fn dominant(x: Iv, rx: f64, y: Iv, ey: f64) -> f64 {
    let m = x.mig();
    if m <= 0.0 {
        return f64::INFINITY;
    }
    let k = up(y.mag() / m);
    if k.is_nan() || k >= 1.0 {
        return f64::INFINITY;
    }
    up(add_up(rx, up(ey / down(m))) / down(1.0 - k))
}

/// An operand of a sum restricted to the points where its value has one
/// sign: its enclosure cut to that sign (`None` if it never has it) and its
/// absolute error bound there.
fn signed_part(v: Iv, r: f64, e: f64, positive: bool) -> Option<(Iv, f64)> {
    let part = if positive {
        (v.hi > 0.0).then(|| Iv {
            lo: v.lo.max(0.0),
            hi: v.hi,
        })
    } else {
        (v.lo < 0.0).then(|| Iv {
            lo: v.lo,
            hi: v.hi.min(0.0),
        })
    }?;
    Some((part, e.min(up(r * part.mag()))))
}

/// Relative error of the exact sum `x + y` of computed operands, by cases
/// on the operands' signs at each point of the sub-box: where they agree
/// (or one is zero) the errors cannot cancel and `max(R_x, R_y)` holds;
/// where `x > 0 > y` (or `x < 0 < y`) the operands lie in the sign-cut
/// enclosures, and the dominance rule or the absolute bound over the
/// smallest sum is applied to those. The bound is the largest over the
/// cases that can occur. A term that changes sign on the sub-box but
/// stays small wherever its sign is opposite the other's (the `Jy − Jz`
/// factor of a roll/yaw entry, beside a term that does not vanish) is then
/// bounded by its size on that side only, not by the spread over the whole
/// sub-box.
fn sum_by_signs(x: Iv, rx: f64, ex: f64, y: Iv, ry: f64, ey: f64) -> f64 {
    let mut worst = 0.0f64;
    // x·y ≥ 0 somewhere: |err| ≤ R_x|x| + R_y|y| ≤ max(R_x, R_y)|x + y|.
    if (x.hi >= 0.0 && y.hi >= 0.0) || (x.lo <= 0.0 && y.lo <= 0.0) {
        worst = rx.max(ry);
    }
    for x_positive in [true, false] {
        let (Some((xs, exs)), Some((ys, eys))) = (
            signed_part(x, rx, ex, x_positive),
            signed_part(y, ry, ey, !x_positive),
        ) else {
            continue;
        };
        let sum = xs.add(ys);
        let by_size = if sum.mig() > 0.0 {
            up(add_up(exs, eys) / down(sum.mig()))
        } else {
            f64::INFINITY
        };
        let case = by_size
            .min(dominant(xs, rx, ys, eys))
            .min(dominant(ys, ry, xs, exs));
        worst = worst.max(case);
    }
    worst
}

/// `(1 + a)(1 + b) − 1`, rounded upward.
fn compose(a: f64, b: f64) -> f64 {
    add_up(add_up(a, b), mul_up(a, b))
}

/// Value enclosure and error bounds of every node over one sub-box, or
/// `None` where the sub-box cannot be certified (a divisor that may be
/// zero, or a possible overflow).
fn analyze(p: &Program, consts: &[Option<Node>], bx: &[Iv], fmt: Format) -> Option<Vec<Node>> {
    let u = fmt.unit_roundoff();
    // λ, the smallest normal number, is both the absolute error of one
    // operation whose result may leave the normal range and the threshold
    // of that range.
    let eta = fmt.underflow_unit();
    let normal = eta;
    // λ/(2u): from this magnitude up, every number of the format is a
    // multiple of λ.
    let grid = eta / (2.0 * u);
    let max = fmt.max_finite();
    let mut out: Vec<Node> = Vec::with_capacity(p.nodes.len());
    // Absolute bound after rounding a result within `prop` of `v`, with
    // `underflow` where the result may fall below the normal range (always
    // for products and quotients; for a sum where flush-to-zero may flush
    // it); `None` on possible overflow.
    let rounded = |v: Iv, prop: f64, underflow: bool| -> Option<f64> {
        let pre = add_up(v.mag(), prop);
        let mut e = add_up(prop, mul_up(u, pre));
        if underflow {
            e = add_up(e, eta);
        }
        (add_up(mul_up(pre, 1.0 + u), eta) < max).then_some(e)
    };
    // Relative bound after rounding a result within relative `pre` of the
    // exact value: (1 + pre)(1 + u) − 1, plus η/|w| where |ŵ| may leave the
    // normal range.
    let rel_rounded = |v: Iv, pre: f64, underflow: bool| -> f64 {
        let mut r = compose(pre, u);
        if underflow && down(v.mig() * down(1.0 - pre)) < normal {
            r = if v.mig() > 0.0 {
                add_up(r, up(eta / down(v.mig())))
            } else {
                f64::INFINITY
            };
        }
        r
    };
    let rel_of = |e: f64, v: Iv| -> f64 {
        if e == 0.0 {
            0.0
        } else if v.mig() > 0.0 {
            up(e / down(v.mig()))
        } else {
            f64::INFINITY
        }
    };
    for (id, op) in p.nodes.iter().enumerate() {
        let n = match op {
            Op::Arg(i) => Node {
                v: bx[*i],
                e: 0.0,
                r: 0.0,
            },
            Op::Const(_) => consts[id]?,
            Op::Neg(a) => Node {
                v: out[*a].v.neg(),
                ..out[*a]
            },
            Op::Abs(a) => Node {
                v: out[*a].v.abs(),
                ..out[*a]
            },
            Op::Max(a, b) | Op::Min(a, b) => {
                // max and min are exact and 1-Lipschitz in each operand:
                // |max(â, b̂) − max(a, b)| ≤ max(|â − a|, |b̂ − b|); for
                // operands of one sign the relative errors carry over the
                // same way (the larger magnitude of two within (1 ± r) of
                // theirs is within (1 ± r) of the larger).
                let (na, nb) = (out[*a], out[*b]);
                let v = if matches!(op, Op::Max(..)) {
                    Iv {
                        lo: na.v.lo.max(nb.v.lo),
                        hi: na.v.hi.max(nb.v.hi),
                    }
                } else {
                    Iv {
                        lo: na.v.lo.min(nb.v.lo),
                        hi: na.v.hi.min(nb.v.hi),
                    }
                };
                let same_sign =
                    (na.v.lo >= 0.0 && nb.v.lo >= 0.0) || (na.v.hi <= 0.0 && nb.v.hi <= 0.0);
                Node {
                    v,
                    e: na.abs_err().max(nb.abs_err()),
                    r: if same_sign {
                        na.r.max(nb.r)
                    } else {
                        f64::INFINITY
                    },
                }
            }
            Op::Add(a, b) | Op::Sub(a, b) => {
                let (na, nb) = (out[*a], out[*b]);
                // w = x + y with y = ±b.
                let y = if matches!(op, Op::Add(..)) {
                    nb.v
                } else {
                    nb.v.neg()
                };
                let v = na.v.add(y);
                let prop = add_up(na.abs_err(), nb.abs_err());
                // Sterbenz: x + y is exact when −y/2 ≤ x ≤ −2y, for
                // operands computed without error.
                let exact_inputs = na.abs_err() == 0.0 && nb.abs_err() == 0.0;
                let (x, my) = (na.v, y.neg());
                // Two computed operands of magnitude at least λ/(2u) are
                // multiples of λ (their ulp is), and so is their exact sum:
                // it is zero or at least λ, never flushed.
                let on_grid = |n: &Node| down(n.v.mig() - n.abs_err()) >= grid;
                let unflushable = on_grid(&na) && on_grid(&nb);
                // Under flush-to-zero the exact difference is flushed when
                // it is below the normal range, so Sterbenz needs |w| ≥ λ
                // (or operands on λ's grid).
                let sterbenz = exact_inputs && (v.mig() >= normal || unflushable) && {
                    let pos =
                        x.lo > 0.0 && my.lo > 0.0 && x.lo >= my.hi / 2.0 && x.hi <= 2.0 * my.lo;
                    let neg =
                        x.hi < 0.0 && my.hi < 0.0 && -x.hi >= -my.lo / 2.0 && -x.lo <= 2.0 * -my.hi;
                    pos || neg
                };
                // Relative error of the exact sum of the computed operands:
                // a convex combination of the operands' when they cannot
                // cancel (same sign), else the absolute bound over |w|.
                let same_sign = (x.lo >= 0.0 && y.lo >= 0.0) || (x.hi <= 0.0 && y.hi <= 0.0);
                let pre = if exact_inputs {
                    0.0
                } else if same_sign {
                    na.r.max(nb.r)
                } else {
                    let (ex, ey) = (na.abs_err(), nb.abs_err());
                    rel_of(prop, v)
                        .min(dominant(x, na.r, y, ey))
                        .min(dominant(y, nb.r, x, ex))
                        .min(sum_by_signs(x, na.r, ex, y, nb.r, ey))
                };
                // Gradual underflow makes a sum below the normal range
                // exact; flush-to-zero flushes it (an error below λ). The
                // computed operands' exact sum is within `prop` of `w`, so
                // it cannot be flushed where ⟨V_w⟩ − prop ≥ λ.
                let may_flush = down(v.mig() - prop) < normal && !unflushable;
                if sterbenz {
                    Node { v, e: 0.0, r: 0.0 }
                } else {
                    Node {
                        v,
                        e: rounded(v, prop, may_flush)?,
                        r: rel_rounded(v, pre, may_flush),
                    }
                }
            }
            Op::Mul(a, b) => {
                let (na, nb) = (out[*a], out[*b]);
                let v = na.v.mul(nb.v);
                let (ea, eb) = (na.abs_err(), nb.abs_err());
                let prop = add_up(
                    add_up(mul_up(na.v.mag(), eb), mul_up(nb.v.mag(), ea)),
                    mul_up(ea, eb),
                );
                let pre = compose(na.r, nb.r);
                // A product by a power of two held exactly is exact unless
                // it leaves the normal range.
                let pow2 = |k: usize| match &p.nodes[k] {
                    Op::Const(q) => {
                        let x = q.clone().abs();
                        let (num, den) = (x.numer(), x.denom());
                        ((num.is_power_of_two() && *den == 1)
                            || (*num == 1 && den.is_power_of_two()))
                            && consts[k].is_some_and(|c| c.e == 0.0)
                    }
                    _ => false,
                };
                let exact = (pow2(*a) || pow2(*b)) && down(v.mig() * down(1.0 - pre)) >= normal;
                if exact {
                    Node { v, e: prop, r: pre }
                } else {
                    Node {
                        v,
                        e: rounded(v, prop, true)?,
                        r: rel_rounded(v, pre, true),
                    }
                }
            }
            Op::Div(a, b) => {
                let (na, nb) = (out[*a], out[*b]);
                let (ea, eb) = (na.abs_err(), nb.abs_err());
                let gap = down(nb.v.mig() - eb);
                if gap.is_nan() || gap <= 0.0 {
                    return None;
                }
                let v = na.v.div(nb.v);
                let prop = up(add_up(ea, mul_up(v.mag(), eb)) / gap);
                // (1 + ra)/(1 − rb) − 1 = (ra + rb)/(1 − rb).
                let pre = if nb.r < 1.0 {
                    up(add_up(na.r, nb.r) / down(1.0 - nb.r))
                } else {
                    f64::INFINITY
                };
                Node {
                    v,
                    e: rounded(v, prop, true)?,
                    r: rel_rounded(v, pre, true),
                }
            }
        };
        // The two bounds sharpen each other.
        let r = n.r.min(rel_of(n.e, n.v));
        let n = Node {
            e: n.e.min(up(r * n.v.mag())),
            r,
            ..n
        };
        if n.e.is_nan() || n.r.is_nan() {
            return None;
        }
        out.push(n);
    }
    Some(out)
}

/// Bounds of one precision over the box.
#[derive(Clone, Debug, PartialEq)]
pub struct Bound {
    /// `max_i |ĝ_i − g_i| ≤ normwise · max_i |g_i|` on the whole box.
    pub normwise: f64,
    /// `|ĝ_i − g_i| ≤ b_i · |g_i|`, `None` where the entry may vanish on
    /// the box (or is identically zero).
    pub entries: Vec<Option<f64>>,
    /// Sub-boxes evaluated (all objectives).
    pub evaluations: usize,
}

/// Which quantity a refinement run bounds.
#[derive(Clone, Copy)]
enum Objective {
    Normwise,
    Entry(usize),
    /// `|ŵ_i − w_i|` of output `i` itself (absolute), for outputs that may
    /// vanish on the box, such as a state update.
    Absolute(usize),
}

fn objective(p: &Program, nodes: &[Node], obj: Objective) -> f64 {
    let out = |i: usize| nodes[p.outputs[i]];
    match obj {
        Objective::Normwise => {
            // Pointwise |ĝ_i − g_i| ≤ r_i |g_i| ≤ r_i max_j |g_j|, and
            // |ĝ_i − g_i| ≤ e_i ≤ (e_i / max_j ⟨V_j⟩) max_j |g_j|.
            let size = (0..p.outputs.len())
                .map(|i| out(i).v.mig())
                .fold(0.0, f64::max);
            (0..p.outputs.len())
                .map(|i| {
                    let n = out(i);
                    let by_size = if n.e == 0.0 {
                        0.0
                    } else if size > 0.0 {
                        up(n.e / down(size))
                    } else {
                        f64::INFINITY
                    };
                    n.r.min(by_size)
                })
                .fold(0.0, f64::max)
        }
        Objective::Entry(i) => {
            let n = out(i);
            if n.v.mig() > 0.0 {
                n.r
            } else {
                f64::INFINITY
            }
        }
        Objective::Absolute(i) => out(i).abs_err(),
    }
}

/// The bound of `obj` on one sub-box (∞ when not certifiable there).
fn cell_bound(p: &Program, consts: &[Option<Node>], bx: &[Iv], fmt: Format, obj: Objective) -> f64 {
    match analyze(p, consts, bx, fmt) {
        Some(nodes) => {
            let b = objective(p, &nodes, obj);
            if b.is_nan() {
                f64::INFINITY
            } else {
                b
            }
        }
        None => f64::INFINITY,
    }
}

/// A candidate split: (worse half's bound, left, its bound, right, its bound).
type Split = (f64, Vec<Iv>, f64, Vec<Iv>, f64);

fn midpoint(i: Iv) -> f64 {
    i.lo / 2.0 + i.hi / 2.0
}

/// The sub-boxes of a cover with the bound of the objective on each.
type Cells = Vec<(f64, Vec<Iv>)>;

/// Largest bound of `obj` over a cover of `bx`, by greedy bisection; returns
/// (bound, evaluations, the cover: the leaves of the bisection tree, in the
/// order the bisection left them).
fn refine(
    p: &Program,
    consts: &[Option<Node>],
    bx: &[Iv],
    fmt: Format,
    obj: Objective,
    max_splits: usize,
) -> (f64, usize, Cells) {
    let point = |b: &[Iv]| -> Vec<Iv> {
        b.iter()
            .map(|&i| {
                let m = midpoint(i);
                Iv { lo: m, hi: m }
            })
            .collect()
    };
    let mut evals = 0usize;
    let mut eval = |b: &[Iv]| {
        evals += 1;
        cell_bound(p, consts, b, fmt, obj)
    };
    let mut cells: Cells = vec![(eval(bx), bx.to_vec())];
    let mut pointwise = eval(&point(bx));
    for _ in 0..max_splits {
        let (wi, _) = cells
            .iter()
            .enumerate()
            .max_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
            .unwrap_or((0, &cells[0]));
        let worst = cells[wi].0;
        if worst <= REFINE_TARGET * pointwise || worst == 0.0 {
            break;
        }
        // Try the variables of largest relative width (all of them in up
        // to SPLIT_CANDIDATES dimensions); keep the split whose worse half
        // is smallest.
        let bxw = cells[wi].1.clone();
        let mut order: Vec<usize> = (0..bxw.len()).collect();
        let rel = |i: Iv| {
            let s = i.mag();
            if s > 0.0 {
                (i.hi - i.lo) / s
            } else {
                0.0
            }
        };
        order.sort_by(|&a, &b| rel(bxw[b]).total_cmp(&rel(bxw[a])).then(a.cmp(&b)));
        order.truncate(SPLIT_CANDIDATES);
        let mut best: Option<Split> = None;
        for k in order {
            let i = bxw[k];
            if i.lo >= i.hi || i.lo.is_nan() {
                continue;
            }
            let m = midpoint(i);
            if !(m > i.lo && m < i.hi) {
                continue;
            }
            let mut l = bxw.clone();
            let mut r = bxw.clone();
            l[k].hi = m;
            r[k].lo = m;
            let (bl, br) = (eval(&l), eval(&r));
            let key = bl.max(br);
            if best.as_ref().is_none_or(|b| key < b.0) {
                best = Some((key, l, bl, r, br));
            }
        }
        let Some((_, l, bl, r, br)) = best else {
            break;
        };
        pointwise = pointwise.max(eval(&point(&l))).max(eval(&point(&r)));
        cells.swap_remove(wi);
        cells.push((bl, l));
        cells.push((br, r));
    }
    let bound = cells.iter().map(|c| c.0).fold(0.0, f64::max);
    (bound, evals, cells)
}

/// Rigorous bounds of the program's round-off in `fmt` over `bx` (one
/// interval per argument). `None` when some part of the box cannot be
/// certified at all (a divisor or the normwise size may reach zero, or an
/// intermediate may overflow).
pub fn bound(p: &Program, bx: &[Interval], fmt: Format) -> Option<Bound> {
    let ivs: Vec<Iv> = bx.iter().map(Iv::of).collect();
    let consts = constants(p, fmt);
    let mut evaluations = 0;
    let (normwise, n, _) = refine(p, &consts, &ivs, fmt, Objective::Normwise, MAX_SPLITS);
    evaluations += n;
    if !normwise.is_finite() {
        return None;
    }
    let mut entries = Vec::with_capacity(p.outputs.len());
    for i in 0..p.outputs.len() {
        let (b, n, _) = refine(p, &consts, &ivs, fmt, Objective::Entry(i), MAX_SPLITS);
        evaluations += n;
        entries.push(b.is_finite().then_some(b));
    }
    Some(Bound {
        normwise,
        entries,
        evaluations,
    })
}

/// Rigorous absolute bounds of the program's round-off in `fmt` over `bx`:
/// `|ŵ_i − w_i| ≤ b_i` for every output `i` at every point of the box,
/// by the same analysis and bisection as [`bound`] (each output its own
/// objective). For outputs that may vanish on the box, where no relative
/// bound exists: the observer update's next state. `None` when some part
/// of the box cannot be certified (a divisor that may vanish, a possible
/// overflow).
pub fn absolute_bounds(p: &Program, bx: &[Interval], fmt: Format) -> Option<Vec<f64>> {
    let ivs: Vec<Iv> = bx.iter().map(Iv::of).collect();
    let consts = constants(p, fmt);
    (0..p.outputs.len())
        .map(|i| {
            let (b, _, _) = refine(p, &consts, &ivs, fmt, Objective::Absolute(i), MAX_SPLITS);
            b.is_finite().then_some(b)
        })
        .collect()
}

/// The cover of the box after the first `splits` splits (at most
/// [`MAX_SPLITS`]) of the bisection by which [`bound`] certifies entry `i`
/// in `fmt` (the same bisection, stopped earlier or not): each leaf of
/// the bisection tree of `Iv::of(bx)` (the box with its ends rounded
/// outward to f64) as one `(lo, hi)` per argument, with the entry's bound
/// on it. The leaves tile that box: each split cuts a leaf at an f64
/// midpoint into two closed halves sharing the cut.
pub fn entry_cover(
    p: &Program,
    bx: &[Interval],
    fmt: Format,
    i: usize,
    splits: usize,
) -> Vec<(Vec<(f64, f64)>, f64)> {
    let ivs: Vec<Iv> = bx.iter().map(Iv::of).collect();
    let consts = constants(p, fmt);
    let (_, _, cells) = refine(
        p,
        &consts,
        &ivs,
        fmt,
        Objective::Entry(i),
        splits.min(MAX_SPLITS),
    );
    cells
        .into_iter()
        .map(|(b, c)| (c.iter().map(|v| (v.lo, v.hi)).collect(), b))
        .collect()
}

/// An interval `(lo, hi)` enclosing the exact value of every node over the
/// whole box (the first fact of the analysis, in binary64 interval
/// arithmetic rounded outward); `None` where the analysis fails on the box.
pub fn enclosures(p: &Program, bx: &[Interval]) -> Option<Vec<(f64, f64)>> {
    let ivs: Vec<Iv> = bx.iter().map(Iv::of).collect();
    let consts = constants(p, Format::Binary64);
    let nodes = analyze(p, &consts, &ivs, Format::Binary64)?;
    Some(nodes.iter().map(|n| (n.v.lo, n.v.hi)).collect())
}

/// The constants of `p` as held in `fmt` (value and rounding error), by
/// node; placeholders for the other nodes.
fn constants(p: &Program, fmt: Format) -> Vec<Option<Node>> {
    p.nodes
        .iter()
        .map(|op| match op {
            Op::Const(q) => {
                let held = fmt.round(q)?;
                let mut err = Rational::from(&held - q).abs();
                // A literal held as a subnormal is read as ±0 under
                // denormals-are-zero: its error is then |q| < λ.
                let lambda = Rational::from_f64(fmt.underflow_unit())?;
                if held != 0 && held.clone().abs() < lambda {
                    err = err.max(lambda);
                }
                let e = Iv::exact(&err).hi;
                let r = if *q == 0 {
                    0.0
                } else {
                    Iv::exact(&(err / q.clone().abs())).hi
                };
                Some(Node {
                    v: Iv::exact(q),
                    e,
                    r,
                })
            }
            _ => Some(Node {
                v: Iv { lo: 0.0, hi: 0.0 },
                e: 0.0,
                r: 0.0,
            }),
        })
        .collect()
}
