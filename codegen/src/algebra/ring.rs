//! The polynomial ring context: ordered variable names and the packed
//! monomial layout.
//!
//! A monomial is one machine-independent packed word chosen by the ring:
//! a `u128` for rings of up to [`NARROW_VARS`] variables (the fast path
//! every ring of today's specs takes) and a 512-bit [`Wide`] word for larger
//! rings, up to [`MAX_VARS`] variables — the FLINT-style choice of the
//! representation by the ring, with one generic implementation of every
//! algorithm over the [`Word`] trait, instantiated once per word.
//!
//! In either word the top 24 bits hold the total degree and the low
//! `VAR_BITS` bits (104 or 488) hold one field of `width` bits per variable,
//! variable 0 in the most significant field. Comparing two packed monomials
//! as integers is therefore the **graded lexicographic** order (total degree
//! first, ties broken by the exponent of variable 0, then variable 1, …) —
//! the fixed order of the whole engine — and comparing only the low
//! `VAR_BITS` bits is the pure lexicographic order the modular gcd needs.
//! The top bit of every variable field is a guard bit: an exponent never
//! exceeds `2^(width-1) - 1`, so adding two monomials cannot carry between
//! fields and an overflow shows up in the guard bits.

use super::poly::{Poly, Terms};
use super::AlgebraError;
use rug::Integer;
use std::fmt;
use std::ops::{Add, BitAnd, BitOr, Not, Shl, Shr, Sub};
use std::sync::Arc;

/// A packed monomial word: `u128` or [`Wide`]. Every operation of the
/// engine that reads or builds monomials is generic over it; the ring
/// decides which instance runs ([`Ring::is_wide`]).
pub(crate) trait Word:
    Copy
    + Ord
    + Eq
    + std::hash::Hash
    + fmt::Debug
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + BitAnd<Output = Self>
    + BitOr<Output = Self>
    + Not<Output = Self>
    + Shl<u32, Output = Self>
    + Shr<u32, Output = Self>
{
    /// The zero word (the constant monomial).
    const ZERO: Self;
    /// Bits available for the variable fields.
    const VAR_BITS: u32;
    fn from_u32(x: u32) -> Self;
    /// The low 32 bits.
    fn low_u32(self) -> u32;
    fn count_ones(self) -> u32;
    /// The guard bits of the ring's layout in this word.
    fn guard(r: &Ring) -> Self;
    /// The mask of one field at the bottom of the word.
    fn field(r: &Ring) -> Self;
    /// The terms of a polynomial whose ring uses this word.
    fn terms(p: &Poly) -> &Vec<(Self, Integer)>;
    fn wrap(t: Vec<(Self, Integer)>) -> Terms;
    /// Mask of the variable fields (the lexicographic key of a monomial).
    #[inline]
    fn lex_mask() -> Self {
        !(!Self::ZERO << Self::VAR_BITS)
    }
}

impl Word for u128 {
    const ZERO: u128 = 0;
    const VAR_BITS: u32 = 104;
    #[inline]
    fn from_u32(x: u32) -> u128 {
        x as u128
    }
    #[inline]
    fn low_u32(self) -> u32 {
        self as u32
    }
    #[inline]
    fn count_ones(self) -> u32 {
        u128::count_ones(self)
    }
    #[inline]
    fn guard(r: &Ring) -> u128 {
        r.guard
    }
    #[inline]
    fn field(r: &Ring) -> u128 {
        r.field
    }
    #[inline]
    fn terms(p: &Poly) -> &Vec<(u128, Integer)> {
        match &p.terms {
            Terms::Narrow(t) => t,
            Terms::Wide(_) => unreachable!("a narrow ring's polynomial holds narrow terms"),
        }
    }
    #[inline]
    fn wrap(t: Vec<(u128, Integer)>) -> Terms {
        Terms::Narrow(t)
    }
}

/// Number of 64-bit limbs of a [`Wide`] word.
const LIMBS: usize = 8;

/// A 512-bit word, limb 0 the most significant (so that the derived
/// lexicographic order of the limb array is the numeric order).
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub(crate) struct Wide([u64; LIMBS]);

impl fmt::Debug for Wide {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Wide(")?;
        for l in &self.0 {
            write!(f, "{l:016x}")?;
        }
        write!(f, ")")
    }
}

impl Add for Wide {
    type Output = Wide;
    #[inline]
    fn add(self, o: Wide) -> Wide {
        let mut r = [0u64; LIMBS];
        let mut carry = false;
        for i in (0..LIMBS).rev() {
            let (s, c1) = self.0[i].overflowing_add(o.0[i]);
            let (s, c2) = s.overflowing_add(carry as u64);
            r[i] = s;
            carry = c1 || c2;
        }
        Wide(r)
    }
}

impl Sub for Wide {
    type Output = Wide;
    #[inline]
    fn sub(self, o: Wide) -> Wide {
        let mut r = [0u64; LIMBS];
        let mut borrow = false;
        for i in (0..LIMBS).rev() {
            let (s, b1) = self.0[i].overflowing_sub(o.0[i]);
            let (s, b2) = s.overflowing_sub(borrow as u64);
            r[i] = s;
            borrow = b1 || b2;
        }
        Wide(r)
    }
}

impl BitAnd for Wide {
    type Output = Wide;
    #[inline]
    fn bitand(self, o: Wide) -> Wide {
        let mut r = self.0;
        for (x, y) in r.iter_mut().zip(o.0) {
            *x &= y;
        }
        Wide(r)
    }
}

impl BitOr for Wide {
    type Output = Wide;
    #[inline]
    fn bitor(self, o: Wide) -> Wide {
        let mut r = self.0;
        for (x, y) in r.iter_mut().zip(o.0) {
            *x |= y;
        }
        Wide(r)
    }
}

impl Not for Wide {
    type Output = Wide;
    #[inline]
    fn not(self) -> Wide {
        Wide(self.0.map(|x| !x))
    }
}

impl Shl<u32> for Wide {
    type Output = Wide;
    /// Logical shift left (bits shifted past the top are lost).
    #[inline]
    fn shl(self, s: u32) -> Wide {
        let (limbs, bits) = ((s / 64) as usize, s % 64);
        let mut r = [0u64; LIMBS];
        for (i, out) in r.iter_mut().enumerate() {
            // Result limb i takes bits from source limbs i + limbs (and the
            // one below it, i + limbs + 1, for a partial shift).
            let j = i + limbs;
            if j < LIMBS {
                *out = self.0[j] << bits;
                if bits > 0 && j + 1 < LIMBS {
                    *out |= self.0[j + 1] >> (64 - bits);
                }
            }
        }
        Wide(r)
    }
}

impl Shr<u32> for Wide {
    type Output = Wide;
    /// Logical shift right.
    #[inline]
    fn shr(self, s: u32) -> Wide {
        let (limbs, bits) = ((s / 64) as usize, s % 64);
        let mut r = [0u64; LIMBS];
        for (i, out) in r.iter_mut().enumerate() {
            if i >= limbs {
                let j = i - limbs;
                *out = self.0[j] >> bits;
                if bits > 0 && j >= 1 {
                    *out |= self.0[j - 1] << (64 - bits);
                }
            }
        }
        Wide(r)
    }
}

impl Word for Wide {
    const ZERO: Wide = Wide([0; LIMBS]);
    const VAR_BITS: u32 = 64 * LIMBS as u32 - 24;
    #[inline]
    fn from_u32(x: u32) -> Wide {
        let mut r = [0u64; LIMBS];
        r[LIMBS - 1] = x as u64;
        Wide(r)
    }
    #[inline]
    fn low_u32(self) -> u32 {
        self.0[LIMBS - 1] as u32
    }
    #[inline]
    fn count_ones(self) -> u32 {
        self.0.iter().map(|l| l.count_ones()).sum()
    }
    #[inline]
    fn guard(r: &Ring) -> Wide {
        r.wide_guard
    }
    #[inline]
    fn field(r: &Ring) -> Wide {
        r.wide_field
    }
    #[inline]
    fn terms(p: &Poly) -> &Vec<(Wide, Integer)> {
        match &p.terms {
            Terms::Wide(t) => t,
            Terms::Narrow(_) => unreachable!("a wide ring's polynomial holds wide terms"),
        }
    }
    #[inline]
    fn wrap(t: Vec<(Wide, Integer)>) -> Terms {
        Terms::Wide(t)
    }
}

/// Largest number of variables of a ring whose monomials are one `u128`:
/// each variable needs a field of at least 6 bits (exponents up to 31).
pub const NARROW_VARS: usize = (<u128 as Word>::VAR_BITS / 6) as usize;
/// Largest number of variables a ring may have (fields of at least 6 bits
/// in the 512-bit word).
pub const MAX_VARS: usize = (<Wide as Word>::VAR_BITS / 6) as usize;

/// Runs the generic function `$f` with the monomial word of `$ring`.
macro_rules! by_word {
    ($ring:expr, $($f:ident)::+ ( $($a:expr),* $(,)? )) => {
        if $ring.is_wide() {
            $($f)::+::<$crate::algebra::ring::Wide>($($a),*)
        } else {
            $($f)::+::<u128>($($a),*)
        }
    };
}
pub(crate) use by_word;

/// An ordered set of variable names: the context every polynomial lives in.
///
/// Rings are shared through `Arc`; two rings are the same ring when their
/// variable lists are equal. Operations on polynomials from different rings
/// fail with [`AlgebraError::RingMismatch`].
///
/// ```
/// use polesynth::algebra::Ring;
/// let r = Ring::new(&["a13", "h"]).unwrap();
/// assert_eq!(r.vars(), ["a13", "h"]);
/// assert_eq!(r.index_of("h"), Some(1));
/// assert!(Ring::new(&["x", "x"]).is_err());
/// ```
#[derive(Clone)]
pub struct Ring {
    vars: Vec<String>,
    width: u32,
    wide: bool,
    guard: u128,
    field: u128,
    wide_guard: Wide,
    wide_field: Wide,
}

impl Ring {
    /// A ring over the given variables, in this order (the order decides the
    /// monomial order and the printing order). Up to [`NARROW_VARS`]
    /// variables the monomials are one `u128`; larger rings, up to
    /// [`MAX_VARS`], use the 512-bit word.
    pub fn new<S: AsRef<str>>(vars: &[S]) -> Result<Arc<Ring>, AlgebraError> {
        let vars: Vec<String> = vars.iter().map(|s| s.as_ref().to_string()).collect();
        if vars.len() > MAX_VARS {
            return Err(AlgebraError::TooManyVariables(vars.len()));
        }
        for (i, v) in vars.iter().enumerate() {
            let ok = !v.is_empty()
                && v.bytes().all(|c| c == b'_' || c.is_ascii_alphanumeric())
                && !v.as_bytes()[0].is_ascii_digit();
            if !ok {
                return Err(AlgebraError::BadVariable(v.clone()));
            }
            if vars[..i].contains(v) {
                return Err(AlgebraError::BadVariable(v.clone()));
            }
        }
        let wide = vars.len() > NARROW_VARS;
        let var_bits = if wide {
            <Wide as Word>::VAR_BITS
        } else {
            <u128 as Word>::VAR_BITS
        };
        let width = if vars.is_empty() {
            16
        } else {
            (var_bits / vars.len() as u32).min(16)
        };
        fn layout<W: Word>(n: usize, width: u32) -> (W, W) {
            let field = !(!W::ZERO << width);
            let mut guard = W::ZERO;
            for k in 0..n {
                guard = guard | (W::from_u32(1) << (width * (n - 1 - k) as u32 + width - 1));
            }
            (guard, field)
        }
        let (guard, field) = if wide {
            (0, 0)
        } else {
            layout::<u128>(vars.len(), width)
        };
        let (wide_guard, wide_field) = if wide {
            layout::<Wide>(vars.len(), width)
        } else {
            (Wide::ZERO, Wide::ZERO)
        };
        Ok(Arc::new(Ring {
            vars,
            width,
            wide,
            guard,
            field,
            wide_guard,
            wide_field,
        }))
    }

    /// The variable names in ring order.
    pub fn vars(&self) -> &[String] {
        &self.vars
    }

    /// Number of variables.
    pub fn nvars(&self) -> usize {
        self.vars.len()
    }

    /// True when the monomials of this ring are 512-bit words (more than
    /// [`NARROW_VARS`] variables).
    pub fn is_wide(&self) -> bool {
        self.wide
    }

    /// Position of a variable.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.vars.iter().position(|v| v == name)
    }

    /// Largest exponent of one variable in one monomial.
    pub fn max_exponent(&self) -> u32 {
        (1u32 << (self.width - 1)) - 1
    }

    pub(crate) fn same(a: &Arc<Ring>, b: &Arc<Ring>) -> bool {
        Arc::ptr_eq(a, b) || a.vars == b.vars
    }

    #[inline]
    fn shift(&self, k: usize) -> u32 {
        self.width * (self.vars.len() - 1 - k) as u32
    }

    /// Exponent of variable `k` in `m`.
    #[inline]
    pub(crate) fn exp<W: Word>(&self, m: W, k: usize) -> u32 {
        ((m >> self.shift(k)) & W::field(self)).low_u32()
    }

    /// Total degree of `m`.
    #[inline]
    pub(crate) fn deg<W: Word>(m: W) -> u32 {
        (m >> W::VAR_BITS).low_u32()
    }

    /// `m` with the exponent of variable `k` replaced by `e` (total degree kept
    /// consistent). The caller guarantees `e <= max_exponent()`.
    #[inline]
    pub(crate) fn with_exp<W: Word>(&self, m: W, k: usize, e: u32) -> W {
        let old = self.exp(m, k);
        let cleared = m & !(W::field(self) << self.shift(k));
        let d = Self::deg(m) - old + e;
        ((cleared & W::lex_mask()) | (W::from_u32(e) << self.shift(k)))
            | (W::from_u32(d) << W::VAR_BITS)
    }

    /// The monomial with the given exponents, or an overflow error.
    pub(crate) fn mono<W: Word>(&self, exps: &[u32]) -> Result<W, AlgebraError> {
        let mut m = W::ZERO;
        let mut d: u32 = 0;
        for (k, &e) in exps.iter().enumerate() {
            if e > self.max_exponent() {
                return Err(AlgebraError::ExponentOverflow);
            }
            m = m | (W::from_u32(e) << self.shift(k));
            d += e;
        }
        Ok(m | (W::from_u32(d) << W::VAR_BITS))
    }

    /// The exponent vector of `m`.
    pub(crate) fn exps<W: Word>(&self, m: W) -> Vec<u32> {
        (0..self.vars.len()).map(|k| self.exp(m, k)).collect()
    }

    /// `a·b`, or `None` when an exponent would overflow its field.
    #[inline]
    pub(crate) fn mono_mul<W: Word>(&self, a: W, b: W) -> Option<W> {
        let s = a + b;
        if s & W::guard(self) != W::ZERO {
            None
        } else {
            Some(s)
        }
    }

    /// `b / a` when `a` divides `b`.
    #[inline]
    pub(crate) fn mono_div<W: Word>(&self, b: W, a: W) -> Option<W> {
        if Self::deg(a) > Self::deg(b) {
            return None;
        }
        // Setting the guard bits of b makes every field subtraction borrow-free;
        // a guard bit that was consumed marks a field where a's exponent is larger.
        let guard = W::guard(self);
        let lex = W::lex_mask();
        let t = ((b & lex) | guard) - (a & lex);
        if t & guard != guard {
            return None;
        }
        Some(b - a)
    }

    /// `bits · (2^w − 1)` for a word whose set bits are at least `w` apart
    /// with room above the top one: every set bit becomes a run of `w`
    /// ones starting at it.
    #[inline]
    fn spread<W: Word>(bits: W, w: u32) -> W {
        (bits << w) - bits
    }

    /// Number of variables with a nonzero exponent in `m`, without reading
    /// the fields one by one: a field below its guard bit reaches the guard
    /// bit when `2^(width−1) − 1` is added exactly when it is nonzero, and
    /// the sum stays inside the field.
    #[inline]
    pub(crate) fn mono_nvars<W: Word>(&self, m: W) -> u32 {
        let guard = W::guard(self);
        let below_guard = Self::spread(guard >> (self.width - 1), self.width - 1);
        (((m & W::lex_mask()) + below_guard) & guard).count_ones()
    }

    /// The sum of the exponents of every variable over `monomials`, for
    /// monomials whose exponents are at most 1 in the variables `mask`
    /// selects (a mask of whole fields): the number of monomials each
    /// such variable occurs in. The monomials are added as whole words —
    /// at most `2^width − 1` of them before the fields are read out, so no
    /// field carries into the next — instead of reading every field of
    /// every monomial.
    pub(crate) fn occurrence_counts<W: Word>(
        &self,
        monomials: impl Iterator<Item = W>,
        mask: W,
    ) -> Vec<usize> {
        let n = self.vars.len();
        let mut counts = vec![0usize; n];
        let batch = (1usize << self.width) - 1;
        let mut acc = W::ZERO;
        let mut in_acc = 0usize;
        let spill = |acc: &mut W, counts: &mut Vec<usize>| {
            for (k, c) in counts.iter_mut().enumerate() {
                *c += self.exp(*acc, k) as usize;
            }
            *acc = W::ZERO;
        };
        for m in monomials {
            acc = acc + (m & mask);
            in_acc += 1;
            if in_acc == batch {
                spill(&mut acc, &mut counts);
                in_acc = 0;
            }
        }
        spill(&mut acc, &mut counts);
        counts
    }

    /// The mask of the fields of the variables `ks`.
    pub(crate) fn fields_mask<W: Word>(&self, ks: &[usize]) -> W {
        ks.iter()
            .fold(W::ZERO, |m, &k| m | (W::field(self) << self.shift(k)))
    }

    /// Exponent-wise minimum (the gcd of two monomials).
    pub(crate) fn mono_min<W: Word>(&self, a: W, b: W) -> W {
        let lex = W::lex_mask();
        self.with_total_degree(self.lex_min(a & lex, b & lex))
    }

    /// Exponent-wise minimum of two lexicographic keys (no degree field),
    /// all fields at once: with the guard bits set in `a`, a field's guard
    /// bit survives the subtraction of `b` exactly where `a`'s exponent is
    /// at least `b`'s (no field borrows from the next), and spreading
    /// those guard bits, moved to the bottom of their fields, over the
    /// field selects `b`'s fields there.
    #[inline]
    pub(crate) fn lex_min<W: Word>(&self, a: W, b: W) -> W {
        let guard = W::guard(self);
        let a_at_least_b = ((a | guard) - b) & guard;
        let take_b = Self::spread(a_at_least_b >> (self.width - 1), self.width);
        (b & take_b) | (a & !take_b)
    }

    /// The monomial of a lexicographic key: its fields with their sum as
    /// the total degree.
    pub(crate) fn with_total_degree<W: Word>(&self, key: W) -> W {
        let d: u32 = (0..self.vars.len()).map(|k| self.exp(key, k)).sum();
        key | (W::from_u32(d) << W::VAR_BITS)
    }

    /// A lexicographic key (no degree field) with the field of variable `k`
    /// cleared.
    #[inline]
    pub(crate) fn key_clear<W: Word>(&self, key: W, k: usize) -> W {
        key & !(W::field(self) << self.shift(k))
    }

    /// Lexicographic key with variable `k` set to `e` (field assumed clear).
    #[inline]
    pub(crate) fn key_set<W: Word>(&self, key: W, k: usize, e: u32) -> W {
        key | (W::from_u32(e) << self.shift(k))
    }

    /// Rebuilds the total-degree field from the variable fields (the modular
    /// gcd works with bare lexicographic keys).
    pub(crate) fn with_degree<W: Word>(&self, lex: W) -> W {
        self.with_total_degree(lex & W::lex_mask())
    }
}

impl PartialEq for Ring {
    fn eq(&self, other: &Self) -> bool {
        self.vars == other.vars
    }
}

impl Eq for Ring {}

impl fmt::Debug for Ring {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Ring{:?}", self.vars)
    }
}
