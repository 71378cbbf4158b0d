//! Printing in the expression syntax of docs/contract.md (round-trips through
//! the parser) and in LaTeX.
//!
//! Terms appear in the engine's fixed order (decreasing graded lex), so the
//! output is a function of the value alone: byte-identical however the value
//! was computed.

use super::expr::Expr;
use super::poly::{each_terms, Poly};
use super::rational::RationalFunction;
use super::ring::{by_word, Ring, Word};
use rug::{Assign, Integer, Rational};
use std::fmt::{self, Write};

#[derive(Clone, Copy, PartialEq)]
enum Style {
    Plain,
    Latex,
}

fn latex_var(name: &str) -> String {
    // `a13` → a_{13}, `p_1` → p_{1}, `Omega` → \mathit{Omega}.
    let (base, sub) = match name.find('_') {
        Some(i) => (&name[..i], &name[i + 1..]),
        None => {
            let cut = name.trim_end_matches(|c: char| c.is_ascii_digit()).len();
            (&name[..cut], &name[cut..])
        }
    };
    let base = if base.chars().count() == 1 {
        base.to_string()
    } else {
        format!("\\mathit{{{base}}}")
    };
    if sub.is_empty() {
        base
    } else {
        format!("{base}_{{{sub}}}")
    }
}

/// Appends the monomial part of a term; false (nothing written) for the
/// constant monomial.
fn write_monomial<W: Word>(out: &mut String, ring: &Ring, m: W, style: Style) -> bool {
    let mut first = true;
    for (k, name) in ring.vars().iter().enumerate() {
        let e = ring.exp(m, k);
        if e == 0 {
            continue;
        }
        if !first {
            out.push(match style {
                Style::Plain => '*',
                Style::Latex => ' ',
            });
        }
        first = false;
        match style {
            Style::Plain => out.push_str(name),
            Style::Latex => out.push_str(&latex_var(name)),
        }
        if e > 1 {
            let _ = match style {
                Style::Plain => write!(out, "^{e}"),
                Style::Latex => write!(out, "^{{{e}}}"),
            };
        }
    }
    !first
}

/// Appends `|n/d|` (`d > 0`).
fn write_magnitude(out: &mut String, n: &Integer, d: &Integer, style: Style) {
    let n = n.as_abs();
    let _ = match style {
        _ if *d == 1 => write!(out, "{}", *n),
        Style::Plain => write!(out, "{}/{d}", *n),
        Style::Latex => write!(out, "\\frac{{{}}}{{{d}}}", *n),
    };
}

/// `scale · p`, terms in the engine's order. Written in place, with no
/// rational arithmetic per term when the coefficients stay integral (the
/// common case: printing was a fifth of `derive --json` on large gains).
fn sum(p: &Poly, scale: &Rational, style: Style) -> String {
    if p.is_zero() || *scale == 0 {
        return "0".into();
    }
    by_word!(p.ring, sum_w(p, scale, style))
}

fn sum_w<W: Word>(p: &Poly, scale: &Rational, style: Style) -> String {
    let terms = p.t::<W>();
    let mut out = String::new();
    let integral = p.den == 1 && *scale.denom() == 1;
    let mut q = Rational::new();
    let mut n = Integer::new();
    for (i, (m, c)) in terms.iter().enumerate() {
        let (num, den): (&Integer, &Integer) = if integral {
            n.assign(c * scale.numer());
            (&n, scale.denom())
        } else {
            q.assign(c);
            q /= &p.den;
            q *= scale;
            (q.numer(), q.denom())
        };
        let neg = *num < 0;
        match (i, neg) {
            (0, true) => out.push('-'),
            (0, false) => {}
            (_, true) => out.push_str(" - "),
            (_, false) => out.push_str(" + "),
        }
        let unit = *den == 1 && (*num == 1 || *num == -1);
        if *m == W::ZERO {
            write_magnitude(&mut out, num, den, style);
            continue;
        }
        let mark = out.len();
        if !unit {
            write_magnitude(&mut out, num, den, style);
            out.push(if style == Style::Plain { '*' } else { ' ' });
        }
        if !write_monomial(&mut out, &p.ring, *m, style) {
            out.truncate(mark);
            write_magnitude(&mut out, num, den, style);
        }
    }
    out
}

impl Poly {
    /// The leaves (number and symbol occurrences, as
    /// [`Expr::leaves_and_ops_of_source`] counts them) of `self.to_string()`,
    /// without printing it: by the rules of `sum`, each term has one leaf per
    /// variable it mentions, and its coefficient adds one leaf (two as a
    /// fraction `n/d`) unless it is a unit in front of a monomial. The split
    /// search of the printed forms counts the leaves of many texts it never
    /// prints (a test holds the two counts equal).
    ///
    /// ```
    /// use polesynth::algebra::{Poly, RationalFunction, Ring};
    /// let r = Ring::new(&["x", "y"]).unwrap();
    /// let p = RationalFunction::parse(&r, "x^2*y - 3/2*x + 4").unwrap().to_poly().unwrap();
    /// assert_eq!(p.to_string(), "x^2*y - 3/2*x + 4");
    /// assert_eq!(p.printed_leaves(), 6);
    /// ```
    pub fn printed_leaves(&self) -> usize {
        if self.is_zero() {
            return 1;
        }
        let integral = self.den == 1;
        let mut leaves = 0usize;
        each_terms!(&self.terms, terms => for (m, c) in terms {
            let coefficient_leaves = if integral || c.is_divisible(&self.den) {
                1
            } else {
                2
            };
            let vars = self.ring.mono_nvars(*m) as usize;
            let unit = coefficient_leaves == 1 && *c.as_abs() == self.den;
            leaves += vars
                + if vars > 0 && unit {
                    0
                } else {
                    coefficient_leaves
                };
        });
        leaves
    }
}

/// Whether the printed polynomial is a single factor (`h` or `h^2`), so it
/// needs no parentheses as a divisor.
fn is_atom(p: &Poly) -> bool {
    p.nterms() == 1 && *p.coeff_int(0) == 1 && p.is_integral() && p.variables().len() <= 1
}

fn write_rf(f: &mut impl Write, r: &RationalFunction, style: Style) -> fmt::Result {
    let top = sum(r.numer(), r.content(), style);
    if r.denom().is_one() {
        return f.write_str(&top);
    }
    let bottom = sum(r.denom(), &Rational::from(1), style);
    match style {
        Style::Latex => write!(f, "\\frac{{{top}}}{{{bottom}}}"),
        Style::Plain => {
            if r.numer().nterms() > 1 {
                write!(f, "({top})")?;
            } else {
                f.write_str(&top)?;
            }
            if is_atom(r.denom()) {
                write!(f, "/{bottom}")
            } else {
                write!(f, "/({bottom})")
            }
        }
    }
}

impl fmt::Display for Poly {
    /// The expression syntax, e.g. `x^2 - 1/2*x*y + 3`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&sum(self, &Rational::from(1), Style::Plain))
    }
}

impl fmt::Display for RationalFunction {
    /// The expression syntax, e.g. `(a*h + 1)/(h^2 - 2)`; parses back to
    /// the same function.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write_rf(f, self, Style::Plain)
    }
}

impl Poly {
    /// LaTeX, e.g. `a_{13} h^{2} - \frac{1}{2}`.
    pub fn to_latex(&self) -> String {
        sum(self, &Rational::from(1), Style::Latex)
    }
}

impl RationalFunction {
    /// LaTeX, e.g. `\frac{a h + 1}{h^{2} - 2}`.
    ///
    /// ```
    /// use polesynth::algebra::{RationalFunction, Ring};
    /// let r = Ring::new(&["a13", "h"]).unwrap();
    /// let f = RationalFunction::parse(&r, "-(a13*h + 1)/(2*h^2)").unwrap();
    /// assert_eq!(f.to_latex(), "\\frac{-\\frac{1}{2} a_{13} h - \\frac{1}{2}}{h^{2}}");
    /// ```
    pub fn to_latex(&self) -> String {
        let mut s = String::new();
        // Writing to a String cannot fail.
        let _ = write_rf(&mut s, self, Style::Latex);
        s
    }
}

impl Expr {
    /// LaTeX of the expression as written (no expansion), for printed forms
    /// chosen for reading, e.g. a split into powers of a variable.
    ///
    /// ```
    /// use polesynth::algebra::expr::Expr;
    /// let e = Expr::parse("(-6*Jy)/(h*(Jx + Jy))*Omega^(-1) - 1/2").unwrap();
    /// assert_eq!(
    ///     e.to_latex(),
    ///     "\\frac{-6 \\mathit{Jy}}{h \\left(\\mathit{Jx} + \\mathit{Jy}\\right)} \\mathit{Omega}^{-1} - \\frac{1}{2}"
    /// );
    /// ```
    pub fn to_latex(&self) -> String {
        latex_expr(self)
    }
}

fn is_sum(e: &Expr) -> bool {
    matches!(e, Expr::Add(..) | Expr::Sub(..))
}

fn paren(s: String) -> String {
    format!("\\left({s}\\right)")
}

fn latex_num(q: &Rational) -> String {
    let (n, d) = (q.numer(), q.denom());
    let sign = if *q < 0 { "-" } else { "" };
    if *d == 1 {
        format!("{sign}{}", Integer::from(n.abs_ref()))
    } else {
        format!("{sign}\\frac{{{}}}{{{d}}}", Integer::from(n.abs_ref()))
    }
}

fn latex_expr(e: &Expr) -> String {
    match e {
        Expr::Num(q) => latex_num(q),
        Expr::Sym(s) => latex_var(s),
        Expr::Neg(a) => {
            let inner = latex_expr(a);
            if is_sum(a) {
                format!("-{}", paren(inner))
            } else {
                format!("-{inner}")
            }
        }
        Expr::Add(a, b) => {
            let r = latex_expr(b);
            match r.strip_prefix('-') {
                Some(rest) if !is_sum(b) => format!("{} - {rest}", latex_expr(a)),
                _ => format!("{} + {r}", latex_expr(a)),
            }
        }
        Expr::Sub(a, b) => {
            let r = latex_expr(b);
            let r = if is_sum(b) || r.starts_with('-') {
                paren(r)
            } else {
                r
            };
            format!("{} - {r}", latex_expr(a))
        }
        Expr::Mul(a, b) => {
            let l = latex_expr(a);
            let l = if is_sum(a) { paren(l) } else { l };
            let r = latex_expr(b);
            let r = if is_sum(b) || r.starts_with('-') {
                paren(r)
            } else {
                r
            };
            let sep = if matches!(**b, Expr::Num(_)) {
                " \\cdot "
            } else {
                " "
            };
            format!("{l}{sep}{r}")
        }
        Expr::Div(a, b) => format!("\\frac{{{}}}{{{}}}", latex_expr(a), latex_expr(b)),
        Expr::Pow(a, k) => {
            let base = latex_expr(a);
            let base = if matches!(**a, Expr::Sym(_)) {
                base
            } else {
                paren(base)
            };
            format!("{base}^{{{k}}}")
        }
    }
}
