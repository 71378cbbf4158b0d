//! The polynomial ring context: ordered variable names and the packed
//! monomial layout.
//!
//! A monomial is one `u128`. The top 24 bits hold the total degree, the low
//! 104 bits hold one field of `width` bits per variable, variable 0 in the most
//! significant field. Comparing two packed monomials as integers is therefore
//! the **graded lexicographic** order (total degree first, ties broken by the
//! exponent of variable 0, then variable 1, …) — the fixed order of the whole
//! engine — and comparing only the low 104 bits is the pure lexicographic
//! order the modular gcd needs. The top bit of every variable field is a guard
//! bit: an exponent never exceeds `2^(width-1) - 1`, so adding two monomials
//! cannot carry between fields and an overflow shows up in the guard bits.

use super::AlgebraError;
use std::fmt;
use std::sync::Arc;

/// A packed monomial (see the module documentation for the layout).
pub(crate) type Mono = u128;

/// Bits available for the variable fields.
const VAR_BITS: u32 = 104;
/// Mask of the variable fields (the lexicographic key of a monomial).
pub(crate) const LEX_MASK: u128 = (1u128 << VAR_BITS) - 1;
/// Largest number of variables a ring may have: each needs a field of at
/// least 6 bits (exponents up to 31).
pub const MAX_VARS: usize = (VAR_BITS / 6) as usize;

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
    guard: u128,
    field: u128,
}

impl Ring {
    /// A ring over the given variables, in this order (the order decides the
    /// monomial order and the printing order).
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
        let width = if vars.is_empty() {
            16
        } else {
            (VAR_BITS / vars.len() as u32).min(16)
        };
        let field = (1u128 << width) - 1;
        let mut guard = 0u128;
        for k in 0..vars.len() {
            guard |= 1u128 << (width * (vars.len() - 1 - k) as u32 + width - 1);
        }
        Ok(Arc::new(Ring {
            vars,
            width,
            guard,
            field,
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
    pub(crate) fn exp(&self, m: Mono, k: usize) -> u32 {
        ((m >> self.shift(k)) & self.field) as u32
    }

    /// Total degree of `m`.
    #[inline]
    pub(crate) fn deg(m: Mono) -> u32 {
        (m >> VAR_BITS) as u32
    }

    /// `m` with the exponent of variable `k` replaced by `e` (total degree kept
    /// consistent). The caller guarantees `e <= max_exponent()`.
    #[inline]
    pub(crate) fn with_exp(&self, m: Mono, k: usize, e: u32) -> Mono {
        let old = self.exp(m, k);
        let cleared = m & !(self.field << self.shift(k));
        let d = Self::deg(m) - old + e;
        ((cleared & LEX_MASK) | ((e as u128) << self.shift(k))) | ((d as u128) << VAR_BITS)
    }

    /// The monomial with the given exponents, or an overflow error.
    pub(crate) fn mono(&self, exps: &[u32]) -> Result<Mono, AlgebraError> {
        let mut m: u128 = 0;
        let mut d: u128 = 0;
        for (k, &e) in exps.iter().enumerate() {
            if e > self.max_exponent() {
                return Err(AlgebraError::ExponentOverflow);
            }
            m |= (e as u128) << self.shift(k);
            d += e as u128;
        }
        Ok(m | (d << VAR_BITS))
    }

    /// The exponent vector of `m`.
    pub(crate) fn exps(&self, m: Mono) -> Vec<u32> {
        (0..self.vars.len()).map(|k| self.exp(m, k)).collect()
    }

    /// `a·b`, or `None` when an exponent would overflow its field.
    #[inline]
    pub(crate) fn mono_mul(&self, a: Mono, b: Mono) -> Option<Mono> {
        let s = a + b;
        if s & self.guard != 0 {
            None
        } else {
            Some(s)
        }
    }

    /// `b / a` when `a` divides `b`.
    #[inline]
    pub(crate) fn mono_div(&self, b: Mono, a: Mono) -> Option<Mono> {
        if Self::deg(a) > Self::deg(b) {
            return None;
        }
        // Setting the guard bits of b makes every field subtraction borrow-free;
        // a guard bit that was consumed marks a field where a's exponent is larger.
        let t = ((b & LEX_MASK) | self.guard) - (a & LEX_MASK);
        if t & self.guard != self.guard {
            return None;
        }
        Some(b - a)
    }

    /// Number of variables with a nonzero exponent in `m`, without reading
    /// the fields one by one: a field below its guard bit reaches the guard
    /// bit when `2^(width−1) − 1` is added exactly when it is nonzero, and
    /// the sum stays inside the field.
    #[inline]
    pub(crate) fn mono_nvars(&self, m: Mono) -> u32 {
        let below_guard = (self.guard >> (self.width - 1)) * ((1u128 << (self.width - 1)) - 1);
        (((m & LEX_MASK) + below_guard) & self.guard).count_ones()
    }

    /// The sum of the exponents of every variable over `monomials`, for
    /// monomials whose exponents are at most 1 in the variables `mask`
    /// selects (a mask of whole fields): the number of monomials each
    /// such variable occurs in. The monomials are added as whole words —
    /// at most `2^width − 1` of them before the fields are read out, so no
    /// field carries into the next — instead of reading every field of
    /// every monomial.
    pub(crate) fn occurrence_counts(
        &self,
        monomials: impl Iterator<Item = Mono>,
        mask: u128,
    ) -> Vec<usize> {
        let n = self.vars.len();
        let mut counts = vec![0usize; n];
        let batch = (1usize << self.width) - 1;
        let mut acc = 0u128;
        let mut in_acc = 0usize;
        let spill = |acc: &mut u128, counts: &mut Vec<usize>| {
            for (k, c) in counts.iter_mut().enumerate() {
                *c += self.exp(*acc, k) as usize;
            }
            *acc = 0;
        };
        for m in monomials {
            acc += m & mask;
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
    pub(crate) fn fields_mask(&self, ks: &[usize]) -> u128 {
        ks.iter().fold(0, |m, &k| m | (self.field << self.shift(k)))
    }

    /// Exponent-wise minimum (the gcd of two monomials).
    pub(crate) fn mono_min(&self, a: Mono, b: Mono) -> Mono {
        self.with_total_degree(self.lex_min(a & LEX_MASK, b & LEX_MASK))
    }

    /// Exponent-wise minimum of two lexicographic keys (no degree field),
    /// all fields at once: with the guard bits set in `a`, a field's guard
    /// bit survives the subtraction of `b` exactly where `a`'s exponent is
    /// at least `b`'s (no field borrows from the next), and multiplying
    /// those guard bits, moved to the bottom of their fields, by the field
    /// mask selects `b`'s fields there.
    #[inline]
    pub(crate) fn lex_min(&self, a: u128, b: u128) -> u128 {
        let a_at_least_b = ((a | self.guard) - b) & self.guard;
        let take_b = (a_at_least_b >> (self.width - 1)) * self.field;
        (b & take_b) | (a & !take_b)
    }

    /// The monomial of a lexicographic key: its fields with their sum as
    /// the total degree.
    pub(crate) fn with_total_degree(&self, key: u128) -> Mono {
        let d: u128 = (0..self.vars.len()).map(|k| self.exp(key, k) as u128).sum();
        key | (d << VAR_BITS)
    }

    /// A lexicographic key (no degree field) with the field of variable `k`
    /// cleared.
    #[inline]
    pub(crate) fn key_clear(&self, key: u128, k: usize) -> u128 {
        key & !(self.field << self.shift(k))
    }

    /// Lexicographic key with variable `k` set to `e` (field assumed clear).
    #[inline]
    pub(crate) fn key_set(&self, key: u128, k: usize, e: u32) -> u128 {
        key | ((e as u128) << self.shift(k))
    }

    /// Rebuilds the total-degree field from the variable fields (the modular
    /// gcd works with bare lexicographic keys).
    pub(crate) fn with_degree(&self, lex: u128) -> Mono {
        let lex = lex & LEX_MASK;
        let d: u128 = (0..self.vars.len())
            .map(|k| (lex >> self.shift(k)) & self.field)
            .sum();
        lex | (d << VAR_BITS)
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
