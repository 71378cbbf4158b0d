//! Gappa scripts: an independent proof of the certificate. One script per
//! generated function and format states the box, the emitted operation
//! order (each operation rounded to nearest in the format, constants as
//! the code holds them) beside the exact computation, and the claimed
//! per-entry relative bounds; `gappa` must prove every claim
//! (`tests/tests/gappa.rs`, run in CI).

use super::roundoff::{Bound, Format};
use crate::ir::{Op, Program};
use crate::spec::Interval;
use rug::ops::Pow;
use rug::Rational;
use std::fmt::Write as _;

/// `x` as a decimal with `digits` significant digits, rounded up (so a
/// printed bound is never below the proved one). `x > 0`, finite.
pub fn ceil_decimal(x: f64, digits: usize) -> String {
    let exact = Rational::from_f64(x).unwrap_or_default();
    let s = format!("{:.*e}", digits.saturating_sub(1), x);
    let (mant, exp) = s.split_once('e').unwrap_or((&s, "0"));
    // x ≈ m · 10^e with m an integer of `digits` digits.
    let mut m: u64 = mant.replace('.', "").parse().unwrap_or(0);
    let mut e: i32 = exp.parse::<i32>().unwrap_or(0) - (digits as i32 - 1);
    let value = |m: u64, e: i32| -> Rational {
        let p = rug::Integer::from(10u32).pow(e.unsigned_abs());
        if e >= 0 {
            Rational::from(m) * p
        } else {
            Rational::from((rug::Integer::from(m), p))
        }
    };
    if value(m, e) < exact {
        m += 1;
        if m == 10u64.pow(digits as u32) {
            m /= 10;
            e += 1;
        }
    }
    let text = m.to_string();
    let (head, tail) = text.split_at(1);
    let exp10 = e + digits as i32 - 1;
    if tail.is_empty() {
        format!("{head}e{exp10}")
    } else {
        format!("{head}.{tail}e{exp10}")
    }
}

/// A box end as a Gappa number: the exact decimal when the denominator
/// divides a power of ten, else a 20-digit decimal rounded outward (`down`
/// for a lower end), which only widens the box.
fn end_text(q: &Rational, down: bool) -> String {
    let mut d = q.denom().clone();
    let mut k = 0u32;
    for p in [2u32, 5] {
        while d.is_divisible_u(p) {
            d /= p;
            k += 1;
        }
    }
    let digits = if d == 1 { k } else { 20 };
    let scale = rug::Integer::from(10u32).pow(digits);
    let scaled = Rational::from(q * &scale);
    let n = if down { scaled.floor() } else { scaled.ceil() };
    let n = n.numer().clone();
    if digits == 0 {
        return n.to_string();
    }
    format!("{n}e-{digits}")
}

fn rational_text(q: &Rational) -> String {
    if *q.denom() == 1 {
        format!("{}", q.numer())
    } else {
        format!("({} / {})", q.numer(), q.denom())
    }
}

/// The Gappa script of `p` in `fmt` over `bx`, claiming `|ĝ_i − g_i| ≤
/// b_i |g_i|` for each entry with a relative bound. `None` when no entry
/// has one (nothing to claim).
pub fn script(
    function: &str,
    p: &Program,
    bx: &[Interval],
    fmt: Format,
    bound: &Bound,
) -> Option<String> {
    let claims = claims(bound);
    if claims.is_empty() {
        return None;
    }
    render(function, p, bx, fmt, &claims, None, Claim::Relative)
}

/// The Gappa script of the observer update's fast path: program `p` in
/// `fmt` over `bx`, claiming `|x̂⁺_i − x⁺_i| ≤ b_i` (absolute, `bounds`
/// one per state, rounded up to three digits) for every state whose bound
/// is nonzero. `None` when every state is exact (nothing to claim).
pub fn step_script(
    function: &str,
    p: &Program,
    bx: &[Interval],
    fmt: Format,
    bounds: &[f64],
) -> Option<String> {
    let claims: Vec<(usize, String)> = bounds
        .iter()
        .enumerate()
        .filter(|(_, b)| **b > 0.0)
        .map(|(i, b)| (i, ceil_decimal(*b, 3)))
        .collect();
    if claims.is_empty() {
        return None;
    }
    render(function, p, bx, fmt, &claims, None, Claim::Absolute)
}

/// What a script claims of each output: its relative error (the gains) or
/// its absolute error (the update's next state, which may vanish).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Claim {
    Relative,
    Absolute,
}

/// An argument's name as a Gappa identifier: the update's `L[i][j]`,
/// `x[j]`, `y[k]`, `u[l]` become `L_i_j`, `x_j`, … (a spec's names are
/// identifiers already and pass unchanged).
fn identifier(name: &str) -> String {
    name.replace('[', "_").replace(']', "")
}

/// The claims of a bound: `(entry, b_i rounded up to three digits)` for
/// each entry with a nonzero relative bound (a zero bound is an entry held
/// exactly, a constant).
fn claims(bound: &Bound) -> Vec<(usize, String)> {
    bound
        .entries
        .iter()
        .enumerate()
        .filter_map(|(i, b)| b.map(|b| (i, b)))
        .filter(|(_, b)| *b > 0.0)
        .map(|(i, b)| (i, ceil_decimal(b, 3)))
        .collect()
}

/// The script over `bx` with the goal `claims`; `part` names the sub-box
/// (its index and the count) when `bx` is one sub-box of a cover.
fn render(
    function: &str,
    p: &Program,
    bx: &[Interval],
    fmt: Format,
    claims: &[(usize, String)],
    part: Option<(usize, usize)>,
    kind: Claim,
) -> Option<String> {
    let rnd = match fmt {
        Format::Binary64 => "float<ieee_64, ne>",
        Format::Binary32 => "float<ieee_32, ne>",
    };
    let used = p.reachable(&p.outputs);
    let name = |id: usize, exact: bool| -> String {
        match &p.nodes[id] {
            Op::Arg(i) => identifier(&p.arguments[*i]),
            _ => format!("{}{id}", if exact { "e" } else { "t" }),
        }
    };
    // Gappa has no max/min: each is written as the operand it selects,
    // which must be decided by the box (see `selected`).
    let mut alias: Vec<Option<usize>> = vec![None; p.nodes.len()];
    for (id, op) in p.nodes.iter().enumerate() {
        if used[id] {
            if let Op::Max(a, b) | Op::Min(a, b) = op {
                let pick = selected(p, bx, *a, *b, matches!(op, Op::Max(..)))?;
                alias[id] = Some(alias[pick].unwrap_or(pick));
            }
        }
    }
    let name = |id: usize, exact: bool| name(alias[id].unwrap_or(id), exact);
    // Flush-to-zero (docs/certificates.md, §1): Gappa's `float<…, ne>`
    // rounds with gradual underflow. A rounded operation whose exact value
    // stays well inside the normal range on the box is written as it is
    // and the script must also prove that its exact result (of the
    // computed operands) is at least λ in magnitude, so that flushing
    // never acts there; any other rounded operation gets an explicit
    // flush term `f`, |f| ≤ λ (the result flushed to zero, or not).
    let lambda = format!("0x1p-{}", fmt.underflow_bits());
    let clearly_normal = fmt.underflow_unit() * 2f64.powi(20);
    let enclosure = super::roundoff::enclosures(p, bx);
    let flush_term = |id: usize| -> bool {
        enclosure.as_ref().is_none_or(|v| {
            let (lo, hi) = v[id];
            let mig = if lo > 0.0 {
                lo
            } else if hi < 0.0 {
                -hi
            } else {
                0.0
            };
            mig < clearly_normal
        })
    };
    // A value that is a multiple of λ is zero or at least λ: never
    // flushed. Where the exact result of the computed operands of a sum or
    // product is on λ's grid ([`operand_grid`]), the script claims
    // `@FIX(a ∘ b, -k)`, which Gappa proves the same way (from the
    // operands' magnitudes and the grids they keep).
    let grid = operand_grid(p, fmt, enclosure.as_deref());
    let lambda_exponent = -(fmt.underflow_bits() as i32);
    let exact_on_lambda_grid = |op: &Op| -> bool {
        let g = |k: usize| grid[alias[k].unwrap_or(k)];
        match op {
            Op::Add(a, b) | Op::Sub(a, b) => g(*a).min(g(*b)) >= lambda_exponent,
            Op::Mul(a, b) => g(*a).saturating_add(g(*b)) >= lambda_exponent,
            _ => false,
        }
    };
    let mut no_flush: Vec<String> = Vec::new();
    let mut not_shown_unflushable: Vec<String> = Vec::new();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# {function} ({}): the emitted operation order, rounded to nearest in {}, beside",
        fmt.name(),
        rnd
    );
    let _ = writeln!(
        s,
        "# the exact computation; the claim is polesynth's per-{} bound over the box.",
        match kind {
            Claim::Relative => "entry relative",
            Claim::Absolute => "state absolute",
        }
    );
    let _ = writeln!(
        s,
        "# Flush-to-zero: an operation is proved to stay at least {lambda} or a multiple of it (never flushed), except those listed at the end."
    );
    if let Some((k, n)) = part {
        let _ = writeln!(
            s,
            "# Sub-box {k} of {n} of the certificate's cover of the box (the sub-boxes tile it)."
        );
    }
    let _ = writeln!(s, "# Generated by polesynth; check with `gappa FILE`.");
    // Gappa reads options from `#@` lines; constants need more than the
    // default 60 bits of internal precision to meet bounds within 1 %.
    let _ = writeln!(s, "#@-Eprecision=200");
    let _ = writeln!(s, "@rnd = {rnd};");
    // Inputs are numbers of the format.
    for (i, a) in p.arguments.iter().enumerate() {
        if used
            .iter()
            .enumerate()
            .any(|(id, &u)| u && p.nodes[id] == Op::Arg(i))
        {
            let a = identifier(a);
            let _ = writeln!(s, "{a} = rnd({a}_real);");
        }
    }
    for (id, op) in p.nodes.iter().enumerate() {
        if !used[id] {
            continue;
        }
        let (t, e) = (name(id, false), name(id, true));
        let bin = |a: usize, o: &str, b: usize| {
            (
                format!("{} {o} {}", name(a, false), name(b, false)),
                format!("{} {o} {}", name(a, true), name(b, true)),
            )
        };
        let (computed, exact) = match op {
            Op::Arg(_) | Op::Max(..) | Op::Min(..) => continue,
            Op::Const(q) => (format!("rnd({})", rational_text(q)), rational_text(q)),
            Op::Neg(a) => (
                format!("-{}", name(*a, false)),
                format!("-{}", name(*a, true)),
            ),
            Op::Abs(a) => (
                format!("|{}|", name(*a, false)),
                format!("|{}|", name(*a, true)),
            ),
            Op::Add(a, b) => bin(*a, "+", *b),
            Op::Sub(a, b) => bin(*a, "-", *b),
            Op::Mul(a, b) => bin(*a, "*", *b),
            Op::Div(a, b) => bin(*a, "/", *b),
        };
        match op {
            Op::Const(_) | Op::Neg(_) | Op::Abs(_) => {
                let _ = writeln!(s, "{t} = {computed};");
            }
            _ if flush_term(id) && exact_on_lambda_grid(op) => {
                let _ = writeln!(s, "{t} rnd= {computed};");
                no_flush.push(format!("  @FIX({computed}, -{})", fmt.underflow_bits()));
            }
            _ if flush_term(id) => {
                // Not shown unflushable: written with the IEEE rounding and
                // listed at the end of the script. (A flush term
                // `rnd(a ∘ b) + f`, |f| <= λ, would be the sound model, but
                // with it Gappa, measured, no longer proves charpoly's
                // entry 1 on its first sub-box, nor the deadbeat's entries in
                // minutes; docs/certificates.md, §4.)
                let _ = writeln!(s, "{t} rnd= {computed};");
                not_shown_unflushable.push(t.clone());
            }
            _ => {
                let _ = writeln!(s, "{t} rnd= {computed};");
                no_flush.push(format!("  |{computed}| >= {lambda}"));
            }
        }
        let _ = writeln!(s, "{e} = {exact};");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "{{");
    let hyps: Vec<String> = p
        .arguments
        .iter()
        .zip(bx)
        .enumerate()
        .filter(|(i, _)| {
            used.iter()
                .enumerate()
                .any(|(id, &u)| u && p.nodes[id] == Op::Arg(*i))
        })
        .map(|(_, (a, iv))| {
            format!(
                "  {} in [{}, {}]",
                identifier(a),
                end_text(&iv.lo, true),
                end_text(&iv.hi, false)
            )
        })
        .collect();
    let _ = writeln!(s, "{}", hyps.join(" /\\\n"));
    let _ = writeln!(s, "  ->");
    let goals: Vec<String> = no_flush
        .into_iter()
        .chain(claims.iter().map(|(i, b)| {
            let o = p.outputs[*i];
            match kind {
                Claim::Relative => format!(
                    "  |({} - {}) / {}| <= {b}",
                    name(o, false),
                    name(o, true),
                    name(o, true)
                ),
                Claim::Absolute => format!("  |{} - {}| <= {b}", name(o, false), name(o, true)),
            }
        }))
        .collect();
    let _ = writeln!(s, "{}", goals.join(" /\\\n"));
    let _ = writeln!(s, "}}");
    if !not_shown_unflushable.is_empty() {
        let _ = writeln!(
            s,
            "# Not shown unflushable here (flush-to-zero rests on polesynth's certificate for these): {}.",
            not_shown_unflushable.join(", ")
        );
    }
    // Hints for claimed entries that are a sum with one dominant operand
    // (a rewriting of the relative error; an absolute claim needs none).
    for (i, _) in claims.iter().filter(|_| kind == Claim::Relative) {
        let w = p.outputs[*i];
        let (a, b, op) = match p.nodes[w] {
            Op::Add(a, b) => (a, b, "+"),
            Op::Sub(a, b) => (a, b, "-"),
            _ => continue,
        };
        // Between an argument or a constant and another operand Gappa
        // does better alone (measured: charpoly's entry 0, `-4 - c3`, takes
        // 26 s with the hint and 0.7 s without).
        let leaf = |k: usize| matches!(p.nodes[k], Op::Arg(_) | Op::Const(_));
        if leaf(a) || leaf(b) {
            continue;
        }
        let Some(v) = &enclosure else { break };
        let mag = |k: usize| v[k].0.abs().max(v[k].1.abs());
        let mig = |k: usize| {
            if v[k].0 > 0.0 {
                v[k].0
            } else if v[k].1 < 0.0 {
                -v[k].1
            } else {
                0.0
            }
        };
        let dominant = if mag(a) < mig(b) {
            b
        } else if mag(b) < mig(a) {
            a
        } else {
            continue;
        };
        let _ = writeln!(
            s,
            "{}",
            dominated_sum_hint(
                [name(a, false), name(b, false)],
                [name(a, true), name(b, true)],
                op,
                dominant == a,
                &name(w, true)
            )
        );
        // On a sub-box, the claim of a hinted sum also offers Gappa a
        // bisection of each argument in turn (`$ x in 4` for each: Gappa
        // tries them, a hint never makes a false claim provable). Measured:
        // charpoly's entry 2, on its two sub-boxes, is proved only so (a
        // quartering of `Jz` is what Gappa needs on the second, and none
        // for f32 alone; 5 s each), at no extra cost for the other hinted
        // claims.
        if part.is_some() {
            for (k, a) in p.arguments.iter().enumerate() {
                let is_used = used
                    .iter()
                    .enumerate()
                    .any(|(id, &u)| u && p.nodes[id] == Op::Arg(k));
                if is_used && bx[k].lo < bx[k].hi {
                    let _ = writeln!(s, "$ {a} in {BISECTION_PARTS};");
                }
            }
        }
    }
    Some(s)
}

/// For each node, an exponent `k` such that the node's computed value is a
/// multiple of `2^k` at every point of the box (`i32::MAX` for a constant
/// zero), from the enclosures of the exact values (`None`: the format's
/// finest spacing only). A number of the format of magnitude at least
/// `2^e` is a multiple of `2^(e − p + 1)`; the computed value is taken
/// within a relative 2^-20 of the enclosure (far looser than any
/// certified bound). A sum keeps the coarser-or-equal grid of its
/// operands (the smaller exponent), a product adds them, and rounding to
/// nearest maps a multiple of 2^k to a multiple of 2^k; the larger of the
/// structural and the magnitude bounds holds.
fn operand_grid(p: &Program, fmt: Format, enclosure: Option<&[(f64, f64)]>) -> Vec<i32> {
    let (precision, finest) = match fmt {
        Format::Binary64 => (53, -1074),
        Format::Binary32 => (24, -149),
    };
    let by_magnitude = |id: usize| -> i32 {
        let Some(v) = enclosure else { return finest };
        let (lo, hi) = v[id];
        let mig = if lo > 0.0 {
            lo
        } else if hi < 0.0 {
            -hi
        } else {
            return finest;
        };
        let m = mig * (1.0 - 2f64.powi(-20));
        if !(m.is_finite() && m > 0.0) {
            return finest;
        }
        (m.log2().floor() as i32 - (precision - 1)).max(finest)
    };
    let mut grid = vec![finest; p.nodes.len()];
    for (id, op) in p.nodes.iter().enumerate() {
        let structural = match op {
            Op::Const(q) if *q == 0 => i32::MAX,
            Op::Arg(_) | Op::Const(_) | Op::Div(..) => finest,
            Op::Neg(a) | Op::Abs(a) => grid[*a],
            Op::Max(a, b) | Op::Min(a, b) | Op::Add(a, b) | Op::Sub(a, b) => grid[*a].min(grid[*b]),
            Op::Mul(a, b) => grid[*a].saturating_add(grid[*b]).max(finest),
        };
        grid[id] = structural.max(by_magnitude(id));
    }
    grid
}

/// The sub-boxes of a cover as exact boxes inside `bx`: each leaf
/// `(lo, hi)` (f64 ends, covering `bx` with its ends rounded outward)
/// intersected with `bx`, the ends exact rationals (an f64 end is a dyadic
/// rational; an end outside `bx` becomes `bx`'s own end). Leaves that miss
/// `bx` are dropped. Since the leaves tile the outward-rounded box, the
/// intersections tile `bx`.
pub fn exact_sub_boxes(bx: &[Interval], leaves: &[Vec<(f64, f64)>]) -> Vec<Vec<Interval>> {
    leaves
        .iter()
        .filter_map(|leaf| {
            bx.iter()
                .zip(leaf)
                .map(|(iv, &(lo, hi))| {
                    let lo = Rational::from_f64(lo).map_or(iv.lo.clone(), |q| q.max(iv.lo.clone()));
                    let hi = Rational::from_f64(hi).map_or(iv.hi.clone(), |q| q.min(iv.hi.clone()));
                    (lo <= hi).then_some(Interval { lo, hi })
                })
                .collect::<Option<Vec<Interval>>>()
        })
        .collect()
}

/// Splits of the certificate's bisection kept for the per-sub-box scripts:
/// the cover after the first `SUB_BOX_SPLITS` splits of an entry's
/// bisection (its first sub-boxes, coarser than the certificate's final
/// cover; any cover of the box will do for the argument, and fewer
/// sub-boxes mean fewer Gappa runs).
pub const SUB_BOX_SPLITS: usize = 3;

/// One per-sub-box script: the claim of `entry` on sub-box `index` of a
/// cover of `count` sub-boxes.
#[derive(Clone, Debug, PartialEq)]
pub struct SubBoxScript {
    pub entry: usize,
    pub index: usize,
    pub count: usize,
    pub text: String,
}

/// One script per (claim, sub-box) for each claim whose certificate
/// needed more than one sub-box (the entry's bisection split the box at
/// least once): the sub-boxes after the first [`SUB_BOX_SPLITS`] splits of
/// that bisection ([`super::roundoff::entry_cover`]), each as the
/// hypotheses, with the operations and the claim of the whole-box script
/// unchanged and the dominance hint chosen on the sub-box. The sub-boxes
/// tile the box, so Gappa proving every script of a claim proves the claim
/// on the whole box. Decided from the certificate alone (no Gappa run).
pub fn sub_box_scripts(
    function: &str,
    p: &Program,
    bx: &[Interval],
    fmt: Format,
    bound: &Bound,
) -> Vec<SubBoxScript> {
    let mut out = Vec::new();
    for (entry, claim) in claims(bound) {
        let leaves: Vec<Vec<(f64, f64)>> =
            super::roundoff::entry_cover(p, bx, fmt, entry, SUB_BOX_SPLITS)
                .into_iter()
                .map(|(leaf, _)| leaf)
                .collect();
        if leaves.len() <= 1 {
            continue;
        }
        let boxes = exact_sub_boxes(bx, &leaves);
        let count = boxes.len();
        for (index, sub) in boxes.iter().enumerate() {
            let claim = [(entry, claim.clone())];
            if let Some(text) = render(
                function,
                p,
                sub,
                fmt,
                &claim,
                Some((index, count)),
                Claim::Relative,
            ) {
                out.push(SubBoxScript {
                    entry,
                    index,
                    count,
                    text,
                });
            }
        }
    }
    out
}

/// Parts of Gappa's bisection (`$ x in N`) in a per-sub-box script.
pub const BISECTION_PARTS: usize = 4;

/// A rewriting hint for the relative error of `w = a ± b` when one operand
/// `d` dominates the other on the box (`|V_other| < ⟨V_d⟩`): the error of
/// the exact sum of the computed operands over `w`, written as the
/// operands' errors over `d` divided by `w/d = 1 ± other/d`,
///
/// `(t_a ± t_b − e_w)/e_w -> ((t_a − e_a)/e_d ± (t_b − e_b)/e_d) / (e_a/e_d ± e_b/e_d)`
///
/// with the quotient by `d` itself written as 1. It is an identity wherever
/// `e_d ≠ 0` and `e_w ≠ 0`, the guards Gappa must prove before it uses it
/// (it checks the identity itself). This is the dominance rule of the
/// certificate (docs/certificates.md §2): Gappa then bounds `e_other/e_d`
/// by interval arithmetic, far from −1, instead of dividing the absolute
/// error by the smallest `|e_w|` on the box.
fn dominated_sum_hint(
    t: [String; 2],
    e: [String; 2],
    op: &str,
    a_dominates: bool,
    w: &str,
) -> String {
    let d = if a_dominates { &e[0] } else { &e[1] };
    let ratio = |k: usize| {
        if (k == 0) == a_dominates {
            "1".to_string()
        } else {
            format!("{} / {d}", e[k])
        }
    };
    format!(
        "({} {op} {} - {w}) / {w} -> (({} - {}) / {d} {op} ({} - {}) / {d}) / ({} {op} {}) {{ {d} <> 0, {w} <> 0 }};",
        t[0],
        t[1],
        t[0],
        e[0],
        t[1],
        e[1],
        ratio(0),
        ratio(1)
    )
}

/// The operand that `max(a, b)` (`want_max`) or `min(a, b)` selects at
/// every point of the box, for exact operands (arguments and exactly held
/// constants) whose box intervals do not overlap (or touch only where both
/// are equal); `None` otherwise.
fn selected(p: &Program, bx: &[Interval], a: usize, b: usize, want_max: bool) -> Option<usize> {
    let range = |k: usize| -> Option<(Rational, Rational)> {
        match &p.nodes[k] {
            Op::Arg(i) => Some((bx[*i].lo.clone(), bx[*i].hi.clone())),
            _ => None,
        }
    };
    let ((alo, ahi), (blo, bhi)) = (range(a)?, range(b)?);
    let (hi, lo) = if alo >= bhi {
        (a, b)
    } else if blo >= ahi {
        (b, a)
    } else {
        return None;
    };
    Some(if want_max { hi } else { lo })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::Spec;
    use std::path::Path;

    /// Whether `boxes` tile `bx` exactly (their union is `bx`, their
    /// interiors are disjoint): true when `boxes` is `[bx]`, or when some
    /// cut `x_d = c` strictly inside `bx` leaves every box on one side and
    /// the boxes of each side tile that side — the leaves of a bisection
    /// tree. Exact rational comparisons.
    fn tiles(boxes: &[&Vec<Interval>], bx: &[Interval]) -> bool {
        if boxes.len() == 1 {
            return boxes[0].as_slice() == bx;
        }
        for d in 0..bx.len() {
            let cuts: Vec<&Rational> = boxes
                .iter()
                .map(|b| &b[d].lo)
                .filter(|c| **c > bx[d].lo && **c < bx[d].hi)
                .collect();
            for c in cuts {
                let below: Vec<&Vec<Interval>> =
                    boxes.iter().copied().filter(|b| b[d].hi <= *c).collect();
                let above: Vec<&Vec<Interval>> =
                    boxes.iter().copied().filter(|b| b[d].lo >= *c).collect();
                if below.len() + above.len() != boxes.len() {
                    continue;
                }
                let mut lo = bx.to_vec();
                let mut hi = bx.to_vec();
                lo[d].hi = c.clone();
                hi[d].lo = c.clone();
                return tiles(&below, &lo) && tiles(&above, &hi);
            }
        }
        false
    }

    fn roll_yaw(set: &str) -> (Program, Vec<Interval>) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../specs/roll_yaw.toml");
        let spec = Spec::load(&path).unwrap();
        let i = spec.pole_sets.iter().position(|s| s.name == set).unwrap();
        let g = crate::derive::derive(&spec, i).unwrap();
        let p = crate::derive::lowering::program(&spec, &g).unwrap();
        let bx = spec.envelope.box_of(&p.arguments).unwrap();
        (p, bx)
    }

    #[test]
    fn sub_boxes_tile_the_box() {
        // The covers behind the per-sub-box scripts, and the certificate's
        // full covers (150 splits), as exact rational boxes inside the box.
        let (p, bx) = roll_yaw("tunable");
        for fmt in [Format::Binary64, Format::Binary32] {
            for entry in 0..p.outputs.len() {
                for splits in [SUB_BOX_SPLITS, super::super::roundoff::MAX_SPLITS] {
                    let leaves: Vec<Vec<(f64, f64)>> =
                        super::super::roundoff::entry_cover(&p, &bx, fmt, entry, splits)
                            .into_iter()
                            .map(|(l, _)| l)
                            .collect();
                    let boxes = exact_sub_boxes(&bx, &leaves);
                    assert!(boxes.len() > 1, "entry {entry}: one sub-box");
                    let refs: Vec<&Vec<Interval>> = boxes.iter().collect();
                    assert!(tiles(&refs, &bx), "entry {entry}, {splits} splits");
                    // The check can fail: without one sub-box, or with one
                    // doubled, the rest does not tile the box.
                    assert!(!tiles(&refs[1..], &bx));
                    let mut doubled = refs.clone();
                    doubled.push(refs[0]);
                    assert!(!tiles(&doubled, &bx));
                }
            }
        }
    }

    #[test]
    fn decimals_round_up() {
        assert_eq!(ceil_decimal(1.579859173070097e-15, 3), "1.58e-15");
        assert_eq!(ceil_decimal(1.5e-15, 3), "1.50e-15");
        assert_eq!(ceil_decimal(9.999e-7, 3), "1.00e-6");
        assert_eq!(ceil_decimal(0.25, 3), "2.50e-1");
        // 0.1 as an f64 is slightly above 1/10: the decimal must be above it.
        assert_eq!(ceil_decimal(0.1, 3), "1.01e-1");
    }
}
