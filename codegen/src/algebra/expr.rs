//! The expression syntax of spec entries (docs/contract.md) and its parser.
//!
//! Grammar (precedence from loosest to tightest):
//!
//! ```text
//! expr    := term (('+' | '-') term)*
//! term    := unary (('*' | '/') unary)*
//! unary   := ('+' | '-') unary | power
//! power   := atom ('^' exponent)?          -- right-associative through `exponent`
//! exponent:= ('+' | '-')? integer | '(' ('+' | '-')? integer ')'
//! atom    := number | identifier | '(' expr ')'
//! number  := digits ('.' digits?)? (('e' | 'E') ('+' | '-')? digits)?   -- taken exactly
//!          | digits '/' digits is just division of two integers
//! ```
//!
//! `-x^2` is `-(x^2)`, as in mathematics. Decimals are exact: `"0.5"` is 1/2
//! and `"1e-3"` is 1/1000. The parser produces a small [`Expr`] tree that the
//! rational-function engine consumes; it never panics, bounds its recursion
//! depth and the size of exponents, and reports errors with a byte offset.
//!
//! ```
//! use polesynth::algebra::expr::Expr;
//! use rug::Rational;
//! let e = Expr::parse("(Jz - Jy)*Omega/Jx*h").unwrap();
//! let v = e.eval_rational(&|name: &str| match name {
//!     "Jz" => Some(Rational::from(3)), "Jy" => Some(Rational::from(1)),
//!     "Jx" => Some(Rational::from(4)), "Omega" => Some(Rational::from((1, 2))),
//!     "h" => Some(Rational::from(2)), _ => None,
//! }).unwrap();
//! assert_eq!(v, Rational::from((1, 2)));
//! ```

use rug::ops::Pow;
use rug::{Integer, Rational};
use std::fmt;

/// Deepest nesting of parentheses / unary signs the parser accepts. Hostile
/// input (10^5 nested parentheses) must give an error, not a stack overflow.
pub const MAX_DEPTH: usize = 200;
/// Largest |exponent| accepted in `x^k`. Gain formulas never need more; an
/// exponent of 10^9 would otherwise exhaust memory in the engine.
pub const MAX_EXPONENT: u32 = 1000;
/// Longest accepted numeric literal (digits), to bound big-integer work
/// (GMP reads 10^5 digits in about a millisecond). It must also admit
/// what the printers write: derived gains hold constants of hundreds of
/// digits (`(−11/3)^27`-like powers), and a limit of 400 made printed
/// formulas unparsable by this very parser (a fuzzing finding). Spec
/// expressions are bounded more tightly by the size of their constants
/// (`spec::MAX_CONSTANT_BITS`).
pub const MAX_LITERAL_LEN: usize = 100_000;

/// An expression tree over exact rationals and named symbols.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Expr {
    /// An exact rational constant.
    Num(Rational),
    /// A named symbol (a spec parameter or a pole symbol).
    Sym(String),
    Neg(Box<Expr>),
    Add(Box<Expr>, Box<Expr>),
    Sub(Box<Expr>, Box<Expr>),
    Mul(Box<Expr>, Box<Expr>),
    Div(Box<Expr>, Box<Expr>),
    /// Integer power; a negative exponent means the reciprocal.
    Pow(Box<Expr>, i32),
}

/// Drops iteratively. The parser reads `a + b + … + z` as a left-leaning
/// tree as deep as the sum is long, and printed gains are sums of tens of
/// thousands of terms (`derive::form` parses them back to count operations):
/// the compiler's recursive drop overflowed the stack on such a tree (found
/// by deriving an 8-state model with symbolic poles; regression test
/// `dropping_a_very_long_sum_does_not_overflow_the_stack`).
impl Drop for Expr {
    fn drop(&mut self) {
        fn take(e: &mut Expr, out: &mut Vec<Expr>) {
            let leaf = || Expr::Num(Rational::new());
            match e {
                Expr::Num(_) | Expr::Sym(_) => {}
                Expr::Neg(a) | Expr::Pow(a, _) => {
                    if !a.is_leaf() {
                        out.push(std::mem::replace(&mut **a, leaf()));
                    }
                }
                Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
                    for c in [a, b] {
                        if !c.is_leaf() {
                            out.push(std::mem::replace(&mut **c, leaf()));
                        }
                    }
                }
            }
        }
        // Children that are leaves drop without recursion: no allocation
        // for the common small trees.
        let mut pending = Vec::new();
        take(self, &mut pending);
        while let Some(mut e) = pending.pop() {
            take(&mut e, &mut pending);
        }
    }
}

impl Expr {
    /// Depth of the tree (a leaf is 1), computed without recursion: trees
    /// from hostile input may be deep, which is what callers check.
    pub fn depth(&self) -> usize {
        let mut max = 0;
        let mut stack = vec![(self, 1usize)];
        while let Some((e, d)) = stack.pop() {
            max = max.max(d);
            match e {
                Expr::Num(_) | Expr::Sym(_) => {}
                Expr::Neg(a) | Expr::Pow(a, _) => stack.push((a, d + 1)),
                Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
                    stack.push((a, d + 1));
                    stack.push((b, d + 1));
                }
            }
        }
        max
    }

    fn is_leaf(&self) -> bool {
        matches!(self, Expr::Num(_) | Expr::Sym(_))
    }
}

/// A parse error with the byte offset in the source string.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    pub offset: usize,
    pub message: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (at character {})", self.message, self.offset + 1)
    }
}

impl std::error::Error for ParseError {}

/// An error while evaluating an expression.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EvalError {
    UnknownSymbol(String),
    DivisionByZero,
    /// The exact value could need more bits than a caller's bound (see
    /// [`Expr::value_bits_bound`]); nothing was evaluated.
    TooLarge {
        bits: u64,
        limit: u64,
    },
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EvalError::UnknownSymbol(s) => write!(f, "no value for symbol `{s}`"),
            EvalError::DivisionByZero => write!(f, "division by zero"),
            EvalError::TooLarge { bits, limit } => write!(
                f,
                "the exact value could need about {bits} bits (at most {limit} are evaluated)"
            ),
        }
    }
}

impl std::error::Error for EvalError {}

impl Expr {
    /// Parses the expression syntax of docs/contract.md.
    pub fn parse(src: &str) -> Result<Expr, ParseError> {
        parse_with(src, TreeBuilder)
    }

    /// The operation count of the tree [`Expr::parse`] would build — a
    /// binary operation 1, a negation 1 (a negative literal is a number),
    /// `x^k` `|k| − 1` plus 1 for a negative `k` — computed by the same
    /// parser without building the tree. Printed gains are sums of up to
    /// hundreds of thousands of terms, and choosing their shortest printed
    /// form measured every candidate this way: building and dropping the
    /// trees was a third of `polesynth derive --json` (perf, randrat_6_4).
    pub fn count_ops_of_source(src: &str) -> Result<usize, ParseError> {
        parse_with(src, OpCounter).map(|c| c.ops)
    }

    /// The number of leaves (symbol and number occurrences, a negative
    /// literal one number) and the operation count of the tree
    /// [`Expr::parse`] would build, by the same parser without the tree.
    pub fn leaves_and_ops_of_source(src: &str) -> Result<(usize, usize), ParseError> {
        parse_with(src, OpCounter).map(|c| (c.leaves, c.ops))
    }

    /// The symbols this expression mentions, in order of first appearance.
    pub fn symbols(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        self.visit_symbols(&mut |s| {
            if !out.contains(&s) {
                out.push(s);
            }
        });
        out
    }

    fn visit_symbols<'a>(&'a self, f: &mut impl FnMut(&'a str)) {
        // Iterative walk: trees from hostile input may be deep.
        let mut stack = vec![self];
        while let Some(e) = stack.pop() {
            match e {
                Expr::Num(_) => {}
                Expr::Sym(s) => f(s),
                Expr::Neg(a) | Expr::Pow(a, _) => stack.push(a),
                Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => {
                    stack.push(b);
                    stack.push(a);
                }
            }
        }
    }

    /// Evaluates exactly, looking symbols up with `env`.
    pub fn eval_rational(
        &self,
        env: &dyn Fn(&str) -> Option<Rational>,
    ) -> Result<Rational, EvalError> {
        Ok(match self {
            Expr::Num(q) => q.clone(),
            Expr::Sym(s) => env(s).ok_or_else(|| EvalError::UnknownSymbol(s.clone()))?,
            Expr::Neg(a) => -a.eval_rational(env)?,
            Expr::Add(a, b) => a.eval_rational(env)? + b.eval_rational(env)?,
            Expr::Sub(a, b) => a.eval_rational(env)? - b.eval_rational(env)?,
            Expr::Mul(a, b) => a.eval_rational(env)? * b.eval_rational(env)?,
            Expr::Div(a, b) => {
                let d = b.eval_rational(env)?;
                if d == 0 {
                    return Err(EvalError::DivisionByZero);
                }
                a.eval_rational(env)? / d
            }
            Expr::Pow(a, k) => {
                let base = a.eval_rational(env)?;
                if *k < 0 && base == 0 {
                    return Err(EvalError::DivisionByZero);
                }
                rational_pow(&base, *k)
            }
        })
    }

    /// An upper bound on the size in bits (numerator plus denominator) of
    /// the exact value, given a bound `sym_bits` for each symbol's value:
    /// sums and products add sizes (plus one), `x^k` multiplies by `|k|`.
    /// Saturating; recursive, so for trees whose depth is bounded (the spec
    /// loader's are). A tower like `(h^1000)^4` at a 10^5-bit `h` is
    /// 4·10^8 bits — gigabytes of work — which a caller can refuse first.
    pub fn value_bits_bound(&self, sym_bits: &dyn Fn(&str) -> u64) -> u64 {
        match self {
            Expr::Num(q) => rational_bits(q),
            Expr::Sym(s) => sym_bits(s),
            Expr::Neg(a) => a.value_bits_bound(sym_bits),
            Expr::Pow(a, k) => a
                .value_bits_bound(sym_bits)
                .saturating_mul(u64::from(k.unsigned_abs())),
            Expr::Add(a, b) | Expr::Sub(a, b) | Expr::Mul(a, b) | Expr::Div(a, b) => a
                .value_bits_bound(sym_bits)
                .saturating_add(b.value_bits_bound(sym_bits))
                .saturating_add(1),
        }
    }

    /// Shorthand constructors used by spec transformations (e.g. Euler
    /// discretization builds `I + step*A` as an expression).
    pub fn num(q: impl Into<Rational>) -> Expr {
        Expr::Num(q.into())
    }
}

/// `base^k` for an exact rational and a (possibly negative) integer `k`.
/// The caller guarantees `base != 0` when `k < 0`.
pub fn rational_pow(base: &Rational, k: i32) -> Rational {
    let e = k.unsigned_abs();
    let (n, d) = (base.numer(), base.denom());
    let np = Integer::from(Pow::pow(n, e));
    let dp = Integer::from(Pow::pow(d, e));
    if k >= 0 {
        Rational::from((np, dp))
    } else {
        Rational::from((dp, np))
    }
}

impl fmt::Display for Expr {
    /// Prints in the input syntax, fully parenthesized where precedence needs it,
    /// so that `Expr::parse(&e.to_string()) == e` up to redundant parentheses.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn prec(e: &Expr) -> u8 {
            match e {
                Expr::Add(..) | Expr::Sub(..) => 1,
                Expr::Mul(..) | Expr::Div(..) => 2,
                Expr::Neg(..) => 3,
                Expr::Pow(..) => 4,
                Expr::Num(q) if *q < 0 || *q.denom() != 1 => 2,
                Expr::Num(_) | Expr::Sym(_) => 5,
            }
        }
        fn wrap(f: &mut fmt::Formatter<'_>, e: &Expr, need: u8) -> fmt::Result {
            if prec(e) < need {
                write!(f, "({e})")
            } else {
                write!(f, "{e}")
            }
        }
        match self {
            Expr::Num(q) => write!(f, "{q}"),
            Expr::Sym(s) => write!(f, "{s}"),
            Expr::Neg(a) => {
                write!(f, "-")?;
                wrap(f, a, 3)
            }
            Expr::Add(a, b) => {
                wrap(f, a, 1)?;
                write!(f, " + ")?;
                wrap(f, b, 2)
            }
            Expr::Sub(a, b) => {
                wrap(f, a, 1)?;
                write!(f, " - ")?;
                wrap(f, b, 2)
            }
            Expr::Mul(a, b) => {
                wrap(f, a, 2)?;
                write!(f, "*")?;
                wrap(f, b, 3)
            }
            Expr::Div(a, b) => {
                wrap(f, a, 2)?;
                write!(f, "/")?;
                wrap(f, b, 3)
            }
            Expr::Pow(a, k) => {
                wrap(f, a, 5)?;
                if *k < 0 {
                    write!(f, "^({k})")
                } else {
                    write!(f, "^{k}")
                }
            }
        }
    }
}

fn parse_with<B: Builder>(src: &str, builder: B) -> Result<B::Node, ParseError> {
    let mut p = Parser {
        src: src.as_bytes(),
        pos: 0,
        depth: 0,
        b: builder,
    };
    p.skip_ws();
    if p.at_end() {
        return Err(p.err("empty expression"));
    }
    let e = p.expr()?;
    p.skip_ws();
    if !p.at_end() {
        return Err(p.err(&format!("unexpected `{}`", p.peek_char())));
    }
    Ok(e)
}

/// What the parser makes of each rule: the tree ([`TreeBuilder`]) or only
/// its operation count ([`OpCounter`]), so both come from one grammar.
trait Builder {
    type Node;
    /// Whether numbers need their value (otherwise a plain integer literal
    /// is validated but not converted).
    const NEEDS_VALUES: bool;
    /// A number; `None` only when `NEEDS_VALUES` is false.
    fn num(&mut self, q: Option<Rational>) -> Self::Node;
    fn sym(&mut self, name: &str) -> Self::Node;
    /// Unary minus; a number stays a number (negative literals fold).
    fn neg(&mut self, e: Self::Node) -> Self::Node;
    fn binary(&mut self, op: u8, a: Self::Node, b: Self::Node) -> Self::Node;
    fn pow(&mut self, base: Self::Node, k: i32) -> Self::Node;
}

struct TreeBuilder;

impl Builder for TreeBuilder {
    type Node = Expr;
    const NEEDS_VALUES: bool = true;
    fn num(&mut self, q: Option<Rational>) -> Expr {
        Expr::Num(q.unwrap_or_default())
    }
    fn sym(&mut self, name: &str) -> Expr {
        Expr::Sym(name.to_string())
    }
    fn neg(&mut self, e: Expr) -> Expr {
        // Fold negative literals so "-1/2" prints back as it was read.
        match e {
            Expr::Num(ref q) => Expr::Num(-Rational::from(q)),
            e => Expr::Neg(Box::new(e)),
        }
    }
    fn binary(&mut self, op: u8, a: Expr, b: Expr) -> Expr {
        let (a, b) = (Box::new(a), Box::new(b));
        match op {
            b'+' => Expr::Add(a, b),
            b'-' => Expr::Sub(a, b),
            b'*' => Expr::Mul(a, b),
            _ => Expr::Div(a, b),
        }
    }
    fn pow(&mut self, base: Expr, k: i32) -> Expr {
        Expr::Pow(Box::new(base), k)
    }
}

/// Operations below a node, and whether the node is a number.
#[derive(Clone, Copy)]
struct Count {
    ops: usize,
    leaves: usize,
    num: bool,
}

struct OpCounter;

impl Builder for OpCounter {
    type Node = Count;
    const NEEDS_VALUES: bool = false;
    fn num(&mut self, _: Option<Rational>) -> Count {
        Count {
            ops: 0,
            leaves: 1,
            num: true,
        }
    }
    fn sym(&mut self, _: &str) -> Count {
        Count {
            ops: 0,
            leaves: 1,
            num: false,
        }
    }
    fn neg(&mut self, e: Count) -> Count {
        if e.num {
            e
        } else {
            Count {
                ops: e.ops + 1,
                leaves: e.leaves,
                num: false,
            }
        }
    }
    fn binary(&mut self, _: u8, a: Count, b: Count) -> Count {
        Count {
            ops: a.ops + b.ops + 1,
            leaves: a.leaves + b.leaves,
            num: false,
        }
    }
    fn pow(&mut self, base: Count, k: i32) -> Count {
        Count {
            ops: base.ops + (k.unsigned_abs() as usize).saturating_sub(1) + usize::from(k < 0),
            leaves: base.leaves,
            num: false,
        }
    }
}

struct Parser<'a, B> {
    src: &'a [u8],
    pos: usize,
    depth: usize,
    b: B,
}

impl<B: Builder> Parser<'_, B> {
    fn err(&self, msg: &str) -> ParseError {
        ParseError {
            offset: self.pos,
            message: msg.to_string(),
        }
    }

    fn at_end(&self) -> bool {
        self.pos >= self.src.len()
    }

    fn peek(&self) -> Option<u8> {
        self.src.get(self.pos).copied()
    }

    fn peek_char(&self) -> char {
        // The source is a &str, so decoding from a char boundary succeeds.
        std::str::from_utf8(&self.src[self.pos..])
            .ok()
            .and_then(|s| s.chars().next())
            .unwrap_or('?')
    }

    fn skip_ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.pos += 1;
        }
    }

    fn enter(&mut self) -> Result<(), ParseError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(self.err(&format!("expression nested deeper than {MAX_DEPTH} levels")));
        }
        Ok(())
    }

    fn expr(&mut self) -> Result<B::Node, ParseError> {
        self.enter()?;
        let mut lhs = self.term()?;
        loop {
            self.skip_ws();
            match self.peek() {
                Some(op @ (b'+' | b'-')) => {
                    self.pos += 1;
                    let rhs = self.term()?;
                    lhs = self.b.binary(op, lhs, rhs);
                }
                _ => break,
            }
        }
        self.depth -= 1;
        Ok(lhs)
    }

    fn term(&mut self) -> Result<B::Node, ParseError> {
        let mut lhs = self.unary()?;
        loop {
            self.skip_ws();
            match self.peek() {
                Some(op @ (b'*' | b'/')) => {
                    self.pos += 1;
                    let rhs = self.unary()?;
                    lhs = self.b.binary(op, lhs, rhs);
                }
                _ => break,
            }
        }
        Ok(lhs)
    }

    fn unary(&mut self) -> Result<B::Node, ParseError> {
        self.skip_ws();
        match self.peek() {
            Some(b'-') => {
                self.pos += 1;
                self.enter()?;
                let e = self.unary()?;
                self.depth -= 1;
                Ok(self.b.neg(e))
            }
            Some(b'+') => {
                self.pos += 1;
                self.enter()?;
                let e = self.unary()?;
                self.depth -= 1;
                Ok(e)
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<B::Node, ParseError> {
        let base = self.atom()?;
        self.skip_ws();
        if self.peek() == Some(b'^') {
            self.pos += 1;
            let k = self.exponent()?;
            return Ok(self.b.pow(base, k));
        }
        Ok(base)
    }

    fn exponent(&mut self) -> Result<i32, ParseError> {
        self.skip_ws();
        let paren = self.peek() == Some(b'(');
        if paren {
            self.pos += 1;
            self.skip_ws();
        }
        let neg = match self.peek() {
            Some(b'-') => {
                self.pos += 1;
                true
            }
            Some(b'+') => {
                self.pos += 1;
                false
            }
            _ => false,
        };
        self.skip_ws();
        let start = self.pos;
        while matches!(self.peek(), Some(b'0'..=b'9')) {
            self.pos += 1;
        }
        if start == self.pos {
            return Err(self.err("expected an integer exponent after `^`"));
        }
        let digits = std::str::from_utf8(&self.src[start..self.pos]).unwrap_or("");
        let mag: u32 = match digits.parse::<u64>() {
            Ok(v) if v <= u64::from(MAX_EXPONENT) => v as u32,
            _ => {
                self.pos = start;
                return Err(self.err(&format!(
                    "exponent {digits} is too large (at most {MAX_EXPONENT})"
                )));
            }
        };
        if paren {
            self.skip_ws();
            if self.peek() != Some(b')') {
                return Err(self.err("expected `)` after the exponent"));
            }
            self.pos += 1;
        }
        self.skip_ws();
        if self.peek() == Some(b'.') {
            return Err(self.err("exponents must be integers"));
        }
        let k = mag as i32;
        Ok(if neg { -k } else { k })
    }

    fn atom(&mut self) -> Result<B::Node, ParseError> {
        self.skip_ws();
        match self.peek() {
            None => Err(self.err("unexpected end of expression")),
            Some(b'(') => {
                self.pos += 1;
                let e = self.expr()?;
                self.skip_ws();
                if self.peek() != Some(b')') {
                    return Err(self.err("expected `)`"));
                }
                self.pos += 1;
                Ok(e)
            }
            Some(b'0'..=b'9' | b'.') => self.number(),
            Some(c) if c == b'_' || c.is_ascii_alphabetic() => {
                let start = self.pos;
                while matches!(self.peek(), Some(c) if c == b'_' || c.is_ascii_alphanumeric()) {
                    self.pos += 1;
                }
                let name = std::str::from_utf8(&self.src[start..self.pos]).unwrap_or("");
                Ok(self.b.sym(name))
            }
            Some(_) => Err(self.err(&format!("unexpected `{}`", self.peek_char()))),
        }
    }

    fn number(&mut self) -> Result<B::Node, ParseError> {
        let start = self.pos;
        while matches!(self.peek(), Some(b'0'..=b'9')) {
            self.pos += 1;
        }
        let int_digits = start..self.pos;
        let mut frac_digits = self.pos..self.pos;
        let mut plain = true;
        if self.peek() == Some(b'.') {
            plain = false;
            self.pos += 1;
            let fs = self.pos;
            while matches!(self.peek(), Some(b'0'..=b'9')) {
                self.pos += 1;
            }
            frac_digits = fs..self.pos;
        }
        if int_digits.is_empty() && frac_digits.is_empty() {
            self.pos = start;
            return Err(self.err("expected a number"));
        }
        let mut exp10: i64 = 0;
        if matches!(self.peek(), Some(b'e' | b'E')) {
            plain = false;
            let save = self.pos;
            self.pos += 1;
            let neg = match self.peek() {
                Some(b'-') => {
                    self.pos += 1;
                    true
                }
                Some(b'+') => {
                    self.pos += 1;
                    false
                }
                _ => false,
            };
            let es = self.pos;
            while matches!(self.peek(), Some(b'0'..=b'9')) {
                self.pos += 1;
            }
            if es == self.pos {
                self.pos = save;
                return Err(self.err("expected digits in the exponent of a number"));
            }
            let digits = std::str::from_utf8(&self.src[es..self.pos]).unwrap_or("");
            exp10 = match digits.parse::<i64>() {
                Ok(v) if v <= MAX_LITERAL_LEN as i64 => v,
                _ => {
                    self.pos = start;
                    return Err(self.err("decimal exponent of a number is too large"));
                }
            };
            if neg {
                exp10 = -exp10;
            }
        }
        if int_digits.len() + frac_digits.len() > MAX_LITERAL_LEN {
            self.pos = start;
            return Err(self.err(&format!(
                "numeric literal longer than {MAX_LITERAL_LEN} digits"
            )));
        }
        if matches!(self.peek(), Some(c) if c == b'_' || c.is_ascii_alphabetic()) {
            return Err(self.err("a number may not run into a name (write `2*x`, not `2x`)"));
        }
        if plain && !B::NEEDS_VALUES {
            // An integer literal's value has no more digits than the
            // literal, which was bounded above: nothing left to check.
            return Ok(self.b.num(None));
        }
        let text = |r: std::ops::Range<usize>| std::str::from_utf8(&self.src[r]).unwrap_or("");
        let all = format!("{}{}", text(int_digits), text(frac_digits.clone()));
        let mantissa: Integer = all.parse().unwrap_or_default();
        let scale = exp10 - frac_digits.len() as i64;
        let ten = Integer::from(10);
        let q = if scale >= 0 {
            Rational::from(mantissa * Integer::from(Pow::pow(&ten, scale as u32)))
        } else {
            Rational::from((mantissa, Integer::from(Pow::pow(&ten, (-scale) as u32))))
        };
        // The value must print back as literals the parser accepts: `4e400`
        // (401 digits) or a 400-digit fraction (denominator 10^400, 401
        // digits) would print as something this parser refuses (found by
        // the expr_parser fuzz target).
        let digits = |i: &Integer| i.to_string_radix(10).trim_start_matches('-').len();
        if digits(q.numer()) > MAX_LITERAL_LEN || digits(q.denom()) > MAX_LITERAL_LEN {
            self.pos = start;
            return Err(self.err(&format!(
                "numeric literal whose value needs more than {MAX_LITERAL_LEN} digits"
            )));
        }
        Ok(self.b.num(Some(q)))
    }
}

/// The size of an exact value in bits, numerator plus denominator: the
/// measure every size bound of the crate (spec limits, evaluation refusals,
/// the fuzz targets) is stated in.
pub fn rational_bits(q: &Rational) -> u64 {
    u64::from(q.numer().significant_bits()) + u64::from(q.denom().significant_bits())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(n: i64, d: i64) -> Rational {
        Rational::from((n, d))
    }

    fn eval(s: &str) -> Rational {
        Expr::parse(s)
            .unwrap()
            .eval_rational(&|n| match n {
                "x" => Some(q(3, 2)),
                "h" => Some(q(1, 2)),
                _ => None,
            })
            .unwrap()
    }

    #[test]
    fn decimals_are_exact() {
        assert_eq!(eval("0.5"), q(1, 2));
        assert_eq!(eval("0.1"), q(1, 10));
        assert_eq!(eval("1e-3"), q(1, 1000));
        assert_eq!(eval("2.5E2"), q(250, 1));
        assert_eq!(eval(".25"), q(1, 4));
        assert_eq!(eval("0.00113"), q(113, 100000));
    }

    #[test]
    fn precedence_and_associativity() {
        assert_eq!(eval("-x^2"), -q(9, 4));
        assert_eq!(eval("(-x)^2"), q(9, 4));
        assert_eq!(eval("1 - 2 - 3"), q(-4, 1));
        assert_eq!(eval("8/4/2"), q(1, 1));
        assert_eq!(eval("2*x^-1"), q(4, 3));
        assert_eq!(eval("x^(-2)"), q(4, 9));
        assert_eq!(eval("1 + h*x"), q(7, 4));
        assert_eq!(eval("3/4"), q(3, 4));
    }

    #[test]
    fn errors_carry_positions() {
        let e = Expr::parse("1 + * 2").unwrap_err();
        assert_eq!(e.offset, 4);
        assert!(Expr::parse("").is_err());
        assert!(Expr::parse("(1 + 2").is_err());
        assert!(Expr::parse("2x").is_err());
        assert!(Expr::parse("x^1.5").is_err());
        assert!(Expr::parse("x^1000000000").is_err());
        assert!(Expr::parse("x $ y").is_err());
        assert!(Expr::parse("1e99999999999").is_err());
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let s = format!("{}1{}", "(".repeat(100_000), ")".repeat(100_000));
        assert!(Expr::parse(&s).unwrap_err().message.contains("nested"));
        let s = format!("{}1", "-".repeat(100_000));
        assert!(Expr::parse(&s).is_err());
    }

    #[test]
    fn display_round_trips() {
        for s in [
            "a - (b - c)",
            "a/(b*c)",
            "-(a + b)^3",
            "x^(-2)*y",
            "-1/2*h + 3",
            "(a - b)*c/d",
        ] {
            let e = Expr::parse(s).unwrap();
            assert_eq!(Expr::parse(&e.to_string()).unwrap(), e, "{s} -> {e}");
        }
    }

    #[test]
    fn division_by_zero_is_reported() {
        let e = Expr::parse("1/(h - h)").unwrap();
        assert_eq!(
            e.eval_rational(&|_| Some(q(1, 2))),
            Err(EvalError::DivisionByZero)
        );
    }

    #[test]
    fn dropping_a_very_long_sum_does_not_overflow_the_stack() {
        // A printed gain of an 8-state model with symbolic poles has ~10^5
        // terms; `derive::form` parses it back. The tree is as deep as the
        // sum is long; the test thread has a 2 MiB stack.
        let src = vec!["a*b^2"; 300_000].join(" + ");
        let e = Expr::parse(&src).unwrap();
        assert_eq!(e.symbols(), ["a", "b"]);
        drop(e);
        let src = vec!["-x"; 300_000].join(" * ");
        drop(Expr::parse(&src).unwrap());
    }

    #[test]
    fn value_bits_bound_bounds_the_value() {
        let e = Expr::parse("(h^10)^3 + 7/3").unwrap();
        let bits = e.value_bits_bound(&|_| 5);
        let v = e.eval_rational(&|_| Some(q(31, 1))).unwrap();
        let got = u64::from(v.numer().significant_bits() + v.denom().significant_bits());
        assert!(got <= bits, "{got} > {bits}");
        // h^30: 150; 7/3 = Div(7, 3): (3+1) + (2+1) + 1; the sum: +1.
        assert_eq!(bits, 150 + 8 + 1);
    }
}
