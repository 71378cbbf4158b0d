//! Arithmetic in Z/p for a word-size prime p, and dense polynomials over it:
//! the engine's one implementation, used by the modular gcd (`modgcd.rs`)
//! and the factorization (`factor.rs`).
//!
//! Modelled on FLINT's `nmod` and `nmod_poly`: a modulus value ([`Zp`])
//! carried by every operation, elements as plain `u64` residues in `[0, p)`
//! (the standard representatives, not a Montgomery form: callers compare
//! them with 0, sort by them, draw them at random and lift them to Z, so a
//! residue is always its own value), and polynomials as coefficient vectors
//! from degree 0 up with no zero leading coefficient (the zero polynomial
//! is the empty vector).
//!
//! Moduli up to 2^63 are taken, so that a sum of two residues never
//! overflows. Below 2^32 a product of two residues fits in a `u64` and is
//! reduced by one 64-bit division; above, the product is formed in a `u128`.
//! No precomputed reciprocal: on the development machine the 64-bit
//! division is fast, and a floating-point reciprocal (NTL's trick) was
//! measured 1.5× slower on the modular gcd (`docs/performance.md`). The
//! engine's moduli are all below 2^31; the wide path exists so that the
//! module is correct for every prime it accepts, and is tested.

use super::splitmix::SplitMix64;
use rug::Integer;

/// The largest modulus accepted: sums of two residues stay below 2^64.
pub(crate) const MAX_MODULUS: u64 = 1 << 63;

/// The integers modulo a prime `p`, `2 < p < 2^63`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Zp {
    p: u64,
}

impl Zp {
    /// Z/p. `p` must be an odd prime below [`MAX_MODULUS`] (checked in
    /// debug builds; the engine takes its moduli from [`primes_below`] and
    /// [`primes_from`]).
    pub(crate) fn new(p: u64) -> Zp {
        debug_assert!(p > 2 && p < MAX_MODULUS && is_prime(p), "{p}");
        Zp { p }
    }

    /// `p`.
    #[inline]
    pub(crate) fn modulus(self) -> u64 {
        self.p
    }

    /// `a mod p` for any `a`.
    #[inline]
    pub(crate) fn reduce(self, a: u64) -> u64 {
        a % self.p
    }

    /// `c mod p`, in `[0, p)`, for an integer of any size and sign.
    #[inline]
    pub(crate) fn residue(self, c: &Integer) -> u64 {
        if self.p <= u64::from(u32::MAX) {
            u64::from(c.mod_u(self.p as u32))
        } else {
            let mut r = Integer::from(c % self.p);
            if r < 0 {
                r += self.p;
            }
            r.to_u64().expect("a residue is below p")
        }
    }

    #[inline]
    pub(crate) fn add(self, a: u64, b: u64) -> u64 {
        let s = a + b;
        if s >= self.p {
            s - self.p
        } else {
            s
        }
    }

    #[inline]
    pub(crate) fn sub(self, a: u64, b: u64) -> u64 {
        if a >= b {
            a - b
        } else {
            a + self.p - b
        }
    }

    #[inline]
    pub(crate) fn neg(self, a: u64) -> u64 {
        if a == 0 {
            0
        } else {
            self.p - a
        }
    }

    #[inline]
    pub(crate) fn mul(self, a: u64, b: u64) -> u64 {
        if self.p <= u64::from(u32::MAX) {
            // Both below 2^32: the product fits.
            a * b % self.p
        } else {
            (u128::from(a) * u128::from(b) % u128::from(self.p)) as u64
        }
    }

    /// `a^e` (`0^0 = 1`).
    pub(crate) fn pow(self, mut a: u64, mut e: u64) -> u64 {
        let mut r = 1;
        while e > 0 {
            if e & 1 == 1 {
                r = self.mul(r, a);
            }
            a = self.mul(a, a);
            e >>= 1;
        }
        r
    }

    /// The inverse of `a`, and 0 for 0: `a^(p−2)` (Fermat). The modular
    /// gcd's interpolation relies on the 0 when a point repeats. (Fermat
    /// rather than Euclid: what both former copies did, at the same cost.)
    pub(crate) fn inv(self, a: u64) -> u64 {
        self.pow(a, self.p - 2)
    }

    /// The symmetric representative of `a`: in `(−p/2, p/2]`, congruent
    /// to `a`.
    #[inline]
    pub(crate) fn symmetric(self, a: u64) -> i64 {
        if a > self.p / 2 {
            a as i64 - self.p as i64
        } else {
            a as i64
        }
    }

    /// A random nonzero residue in `[1, p)`.
    #[inline]
    pub(crate) fn random_nonzero(self, rng: &mut SplitMix64) -> u64 {
        rng.next_u64() % (self.p - 1) + 1
    }
}

/// Products mod p by Barrett's reduction, for moduli below 2^32 in the
/// hottest loop of the sparse gcd (`zippel.rs`, one product per term and
/// point): with `m = ⌊(2^64 − 1)/p⌋` and `x = a·b < 2^64`, `q = ⌊x·m/2^64⌋`
/// is `⌊x/p⌋` or one less (`x·m/2^64` differs from `x/p` by less than
/// `x/2^64 < 1`), so `x − q·p < 2p` and one subtraction finishes. A 64×64-bit
/// product instead of a 64-bit division: the benchmark of
/// `docs/performance.md` measured the difference.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Barrett {
    p: u64,
    m: u64,
}

impl Barrett {
    pub(crate) fn new(f: Zp) -> Barrett {
        assert!(
            f.p <= u64::from(u32::MAX),
            "Barrett's products need p < 2^32"
        );
        Barrett {
            p: f.p,
            m: u64::MAX / f.p,
        }
    }

    /// `a·b mod p` for residues `a, b < p`.
    #[inline]
    pub(crate) fn mul(self, a: u64, b: u64) -> u64 {
        let x = a * b;
        let q = ((u128::from(x) * u128::from(self.m)) >> 64) as u64;
        let r = x - q * self.p;
        if r >= self.p {
            r - self.p
        } else {
            r
        }
    }
}

/// The symmetric representative of `c` modulo any `m > 0`: in
/// `(−m/2, m/2]`. For the lifts from Z/p^k and from a product of primes.
pub(crate) fn symmetric_mod(c: &Integer, m: &Integer) -> Integer {
    let mut r = Integer::from(c % m);
    if r < 0 {
        r += m;
    }
    if Integer::from(&r * 2u32) > *m {
        r -= m;
    }
    r
}

// ---- primes ---------------------------------------------------------------

/// Whether `n` is prime: deterministic Miller–Rabin for every `u64` (bases
/// 2, 7, 61 below 2^32; the first twelve primes above, which suffice below
/// 3.3·10^24).
pub(crate) fn is_prime(n: u64) -> bool {
    if n < 2 {
        return false;
    }
    const SMALL: [u64; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];
    for sp in SMALL.into_iter().chain([61]) {
        if n % sp == 0 {
            return n == sp;
        }
    }
    // Below 2^32 the product fits in a u64 (the common case: the moduli
    // of the gcd); above, it is formed in a u128.
    let mulmod = |a: u64, b: u64| {
        if n <= u64::from(u32::MAX) {
            a * b % n
        } else {
            (u128::from(a) * u128::from(b) % u128::from(n)) as u64
        }
    };
    let powmod = |mut a: u64, mut e: u64| {
        let mut r = 1;
        while e > 0 {
            if e & 1 == 1 {
                r = mulmod(r, a);
            }
            a = mulmod(a, a);
            e >>= 1;
        }
        r
    };
    let (mut d, mut s) = (n - 1, 0);
    while d % 2 == 0 {
        d /= 2;
        s += 1;
    }
    let small_bases = [2u64, 7, 61];
    let bases: &[u64] = if n < 1 << 32 { &small_bases } else { &SMALL };
    'witness: for &a in bases {
        let mut x = powmod(a % n, d);
        if x == 1 || x == n - 1 {
            continue;
        }
        for _ in 1..s {
            x = mulmod(x, x);
            if x == n - 1 {
                continue 'witness;
            }
        }
        return false;
    }
    true
}

/// The odd primes below `bound` (at most [`MAX_MODULUS`]), largest first:
/// the modular gcd's moduli (`primes_below(1 << 31)` starts 2^31 − 1,
/// 2^31 − 19, 2^31 − 61).
pub(crate) fn primes_below(bound: u64) -> impl Iterator<Item = u64> {
    debug_assert!(bound <= MAX_MODULUS);
    // The largest odd number below `bound`, then down by 2 to 3.
    let top = match bound {
        0..=3 => 1,
        b if b % 2 == 0 => b - 1,
        b => b - 2,
    };
    (0..)
        .map(move |i: u64| top.wrapping_sub(2 * i))
        .take_while(move |&n| n >= 3 && n <= top)
        .filter(|&n| is_prime(n))
}

/// The odd primes from `start` upwards, smallest first: the factorization's
/// moduli (`primes_from(3)`: 3, 5, 7, 11, …).
pub(crate) fn primes_from(start: u64) -> impl Iterator<Item = u64> {
    let first = start.max(3) | 1;
    (first..MAX_MODULUS).step_by(2).filter(|&n| is_prime(n))
}

// ---- dense univariate polynomials over Z/p ----------------------------------

/// A polynomial over Z/p: coefficients from degree 0 up, no zero leading
/// coefficient; the zero polynomial is empty. Every function below takes
/// such trimmed polynomials and returns them; where an input may carry
/// zero leading coefficients it is trimmed first, which costs nothing on a
/// trimmed one.
pub(crate) type UPoly = Vec<u64>;

/// Drops zero leading coefficients.
#[inline]
pub(crate) fn trim(a: &mut UPoly) {
    while a.last() == Some(&0) {
        a.pop();
    }
}

/// The degree; `None` for the zero polynomial.
#[inline]
pub(crate) fn degree(a: &[u64]) -> Option<usize> {
    a.len().checked_sub(1)
}

/// The coefficients of an integer polynomial mod p, trimmed.
pub(crate) fn from_integers(f: Zp, u: &[Integer]) -> UPoly {
    let mut out: UPoly = u.iter().map(|c| f.residue(c)).collect();
    trim(&mut out);
    out
}

/// `a(x)` (Horner).
pub(crate) fn eval(f: Zp, a: &[u64], x: u64) -> u64 {
    a.iter().rev().fold(0, |acc, &c| f.add(f.mul(acc, x), c))
}

/// `a − b`.
pub(crate) fn sub(f: Zp, a: &[u64], b: &[u64]) -> UPoly {
    let mut out = vec![0u64; a.len().max(b.len())];
    out[..a.len()].copy_from_slice(a);
    for (o, &y) in out.iter_mut().zip(b) {
        *o = f.sub(*o, y);
    }
    trim(&mut out);
    out
}

/// `a · b` (schoolbook).
pub(crate) fn mul(f: Zp, a: &[u64], b: &[u64]) -> UPoly {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0u64; a.len() + b.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            out[i + j] = f.add(out[i + j], f.mul(x, y));
        }
    }
    // p is prime: the leading coefficients' product is nonzero unless an
    // input was not trimmed.
    trim(&mut out);
    out
}

/// Quotient and remainder, `a = q·b + r` with `deg r < deg b`. `b` must
/// be nonzero.
pub(crate) fn divrem(f: Zp, a: &[u64], b: &[u64]) -> (UPoly, UPoly) {
    let lead = *b.last().expect("division by the zero polynomial");
    debug_assert!(lead != 0, "untrimmed divisor");
    let mut r = a.to_vec();
    trim(&mut r);
    if r.len() < b.len() {
        return (Vec::new(), r);
    }
    let inv = f.inv(lead);
    let mut q = vec![0u64; r.len() - b.len() + 1];
    for i in (0..q.len()).rev() {
        let c = f.mul(r[i + b.len() - 1], inv);
        q[i] = c;
        if c != 0 {
            for (j, &bj) in b.iter().enumerate() {
                r[i + j] = f.sub(r[i + j], f.mul(c, bj));
            }
        }
    }
    // Every coefficient from deg b up has been cancelled.
    r.truncate(b.len() - 1);
    trim(&mut r);
    trim(&mut q);
    (q, r)
}

/// `a` divided by its leading coefficient (the zero polynomial stays).
pub(crate) fn monic(f: Zp, mut a: UPoly) -> UPoly {
    trim(&mut a);
    if let Some(&l) = a.last() {
        if l != 1 {
            let inv = f.inv(l);
            for c in &mut a {
                *c = f.mul(*c, inv);
            }
        }
    }
    a
}

/// The monic gcd (zero when both are zero).
pub(crate) fn gcd(f: Zp, a: &[u64], b: &[u64]) -> UPoly {
    let (mut a, mut b) = (a.to_vec(), b.to_vec());
    trim(&mut a);
    trim(&mut b);
    while !b.is_empty() {
        let r = divrem(f, &a, &b).1;
        a = b;
        b = r;
    }
    monic(f, a)
}

/// `(g, s, t)` with `g` the monic gcd and `s·a + t·b = g` (all zero when
/// both are zero).
pub(crate) fn ext_gcd(f: Zp, a: &[u64], b: &[u64]) -> (UPoly, UPoly, UPoly) {
    let (mut r0, mut r1) = (a.to_vec(), b.to_vec());
    trim(&mut r0);
    trim(&mut r1);
    let (mut s0, mut s1) = (vec![1u64], Vec::new());
    let (mut t0, mut t1) = (Vec::new(), vec![1u64]);
    while !r1.is_empty() {
        let (q, r) = divrem(f, &r0, &r1);
        let s = sub(f, &s0, &mul(f, &q, &s1));
        let t = sub(f, &t0, &mul(f, &q, &t1));
        (r0, r1) = (r1, r);
        (s0, s1) = (s1, s);
        (t0, t1) = (t1, t);
    }
    let Some(&l) = r0.last() else {
        return (Vec::new(), Vec::new(), Vec::new());
    };
    let inv = f.inv(l);
    let scale = |v: UPoly| -> UPoly { v.into_iter().map(|c| f.mul(c, inv)).collect() };
    (scale(r0), scale(s0), scale(t0))
}

/// `x^0, x^1, …, x^top`.
pub(crate) fn powers(f: Zp, x: u64, top: usize) -> Vec<u64> {
    let mut t = Vec::with_capacity(top + 1);
    t.push(1u64);
    for e in 1..=top {
        t.push(f.mul(t[e - 1], x));
    }
    t
}

/// Interpolation at fixed distinct nodes, for many vectors of values: the
/// inverses of the node differences (Newton's divided differences) are
/// computed once.
pub(crate) struct NewtonBasis {
    f: Zp,
    xs: Vec<u64>,
    /// `inv[j][i] = 1 / (x_i − x_{i−j})` for `j ≤ i`.
    inv: Vec<Vec<u64>>,
}

impl NewtonBasis {
    /// The nodes must be distinct.
    pub(crate) fn new(f: Zp, xs: &[u64]) -> NewtonBasis {
        let n = xs.len();
        let inv = (0..n)
            .map(|j| {
                (0..n)
                    .map(|i| {
                        if i < j || j == 0 {
                            0
                        } else {
                            f.inv(f.sub(xs[i], xs[i - j]))
                        }
                    })
                    .collect()
            })
            .collect();
        NewtonBasis {
            f,
            xs: xs.to_vec(),
            inv,
        }
    }

    /// The polynomial of degree below the number of nodes taking the
    /// values `ys` at them.
    pub(crate) fn interpolate(&self, ys: &[u64]) -> UPoly {
        let (f, n) = (self.f, self.xs.len());
        debug_assert_eq!(ys.len(), n);
        let mut c = ys.to_vec();
        for j in 1..n {
            for i in (j..n).rev() {
                c[i] = f.mul(f.sub(c[i], c[i - 1]), self.inv[j][i]);
            }
        }
        // Horner in the Newton basis: r ← r·(z − x_i) + c_i.
        let mut r = vec![0u64; n];
        for i in (0..n).rev() {
            let x = self.xs[i];
            for m in (1..n).rev() {
                r[m] = f.sub(r[m - 1], f.mul(x, r[m]));
            }
            r[0] = f.sub(c[i], f.mul(x, r[0]));
        }
        trim(&mut r);
        r
    }
}

/// The derivative `a'`.
pub(crate) fn derivative(f: Zp, a: &[u64]) -> UPoly {
    let mut out: UPoly = a
        .iter()
        .enumerate()
        .skip(1)
        .map(|(i, &c)| f.mul(c, f.reduce(i as u64)))
        .collect();
    trim(&mut out);
    out
}

/// `base^e mod m` for an exponent of any size (`m` nonconstant).
pub(crate) fn powmod(f: Zp, base: &[u64], e: &Integer, m: &[u64]) -> UPoly {
    let mut r = vec![1u64];
    let base = divrem(f, base, m).1;
    for i in (0..e.significant_bits()).rev() {
        r = divrem(f, &mul(f, &r, &r), m).1;
        if e.get_bit(i) {
            r = divrem(f, &mul(f, &r, &base), m).1;
        }
    }
    r
}

#[cfg(test)]
mod tests {
    //! The field laws on random elements for moduli from 3 to just below
    //! 2^63 (both sides of 2^32, where the product changes method), checked
    //! against `rug` integers as the independent oracle; the division
    //! identity, gcd and Bézout, powers and derivatives of random dense
    //! polynomials; the prime iterators against trial division.

    use super::*;
    use proptest::prelude::*;

    /// Moduli on both sides of 2^32 (the product's two methods), the
    /// Mersenne prime 2^61 − 1 and the largest prime below 2^63.
    const PRIMES: [u64; 8] = [
        3,
        5,
        65_537,
        (1 << 31) - 1,
        4_294_967_291,
        4_294_967_311,
        (1 << 61) - 1,
        (1 << 63) - 25,
    ];

    fn cfg(default_cases: u32) -> ProptestConfig {
        let mut c = ProptestConfig::default();
        if std::env::var("PROPTEST_CASES").is_err() {
            c.cases = default_cases;
        }
        c
    }

    fn trial_division(n: u64) -> bool {
        n >= 2 && (2..).take_while(|d| d * d <= n).all(|d| n % d != 0)
    }

    /// `x mod p` by big-integer arithmetic.
    fn oracle(x: Integer, p: u64) -> u64 {
        x.div_rem_euc(Integer::from(p)).1.to_u64().unwrap()
    }

    #[test]
    fn primality_matches_trial_division_and_known_cases() {
        for n in 0..20_000u64 {
            assert_eq!(is_prime(n), trial_division(n), "{n}");
        }
        for p in PRIMES {
            assert!(is_prime(p), "{p}");
        }
        // Around 2^32, where the bases change.
        for n in (1u64 << 32) - 200..(1 << 32) + 200 {
            assert_eq!(is_prime(n), trial_division(n), "{n}");
        }
        // Strong pseudoprimes: to bases 2, 3, 5, 7 (3215031751) and to every
        // prime base up to 23 (3825123056546413051 = 149491·747451·34233211);
        // a Carmichael number; squares of primes near 2^31.
        for n in [
            3_215_031_751u64,
            3_825_123_056_546_413_051,
            561,
            2_147_483_647 * 2_147_483_647,
            4_294_967_291 * 5,
        ] {
            assert!(!is_prime(n), "{n}");
        }
    }

    #[test]
    fn the_prime_iterators_give_every_odd_prime_in_order() {
        let want: Vec<u64> = (3..2_000).filter(|&n| trial_division(n)).collect();
        let up: Vec<u64> = primes_from(3).take_while(|&p| p < 2_000).collect();
        assert_eq!(up, want);
        let mut down: Vec<u64> = primes_below(2_000).collect();
        down.reverse();
        assert_eq!(down, want);
        // Both ends are exclusive of the bound, inclusive of the start.
        assert_eq!(primes_below(7).collect::<Vec<_>>(), [5, 3]);
        assert_eq!(primes_below(8).collect::<Vec<_>>(), [7, 5, 3]);
        assert_eq!(primes_from(7).take(2).collect::<Vec<_>>(), [7, 11]);
        assert_eq!(primes_from(0).take(2).collect::<Vec<_>>(), [3, 5]);
        assert_eq!(primes_below(3).count(), 0);
        // The modular gcd's first moduli, largest first.
        let top: Vec<u64> = primes_below(1 << 31).take(4).collect();
        assert_eq!(
            top,
            [2_147_483_647, 2_147_483_629, 2_147_483_587, 2_147_483_579]
        );
        for &p in &top {
            assert!(trial_division(p));
        }
        assert_eq!(primes_below(MAX_MODULUS).next(), Some((1 << 63) - 25));
    }

    #[test]
    fn inverse_of_zero_is_zero_and_small_fields_are_complete() {
        // Every nonzero element of small fields has its inverse.
        for p in [3u64, 5, 7, 101] {
            let f = Zp::new(p);
            assert_eq!(f.inv(0), 0);
            for a in 1..p {
                assert_eq!(f.mul(a, f.inv(a)), 1, "{a} mod {p}");
                assert_eq!(f.inv(a), f.pow(a, p - 2));
            }
        }
    }

    #[test]
    fn the_symmetric_lift_of_a_big_modulus() {
        let m = Integer::from(15);
        let got: Vec<i32> = (-8..=8)
            .map(|c| symmetric_mod(&Integer::from(c), &m).to_i32().unwrap())
            .collect();
        assert_eq!(
            got,
            [7, -7, -6, -5, -4, -3, -2, -1, 0, 1, 2, 3, 4, 5, 6, 7, -7]
        );
        let even = Integer::from(10);
        assert_eq!(symmetric_mod(&Integer::from(5), &even), 5);
        assert_eq!(symmetric_mod(&Integer::from(6), &even), -4);
    }

    fn field() -> impl Strategy<Value = Zp> {
        prop::sample::select(PRIMES.to_vec()).prop_map(Zp::new)
    }

    /// A field and three of its elements, drawn uniformly and, one time in
    /// four, from the ends of the range (0, 1, p − 1, p − 2).
    fn elements() -> impl Strategy<Value = (Zp, [u64; 3])> {
        field().prop_flat_map(|f| {
            let p = f.modulus();
            let one = prop_oneof![
                3 => 0..p,
                1 => prop::sample::select(vec![0, 1 % p, p - 1, p - 2]),
            ];
            (Just(f), [one.clone(), one.clone(), one])
        })
    }

    /// A field and three random dense polynomials of degree below 12.
    fn polys() -> impl Strategy<Value = (Zp, [UPoly; 3])> {
        field().prop_flat_map(|f| {
            let p = f.modulus();
            let one = prop::collection::vec(0..p, 0..12).prop_map(|mut a| {
                trim(&mut a);
                a
            });
            (Just(f), [one.clone(), one.clone(), one])
        })
    }

    fn add_poly(f: Zp, a: &[u64], b: &[u64]) -> UPoly {
        let zero = vec![0u64; b.len()];
        sub(f, a, &sub(f, &zero, b))
    }

    proptest! {
        #![proptest_config(cfg(500))]

        /// Z/p is a field: the operations agree with integer arithmetic
        /// reduced mod p, and obey the ring laws and inverses.
        #[test]
        fn field_axioms((f, [a, b, c]) in elements()) {
            let p = f.modulus();
            let (ia, ib) = (Integer::from(a), Integer::from(b));
            prop_assert_eq!(f.add(a, b), oracle(Integer::from(&ia + &ib), p));
            prop_assert_eq!(f.sub(a, b), oracle(Integer::from(&ia - &ib), p));
            prop_assert_eq!(f.mul(a, b), oracle(Integer::from(&ia * &ib), p));
            prop_assert_eq!(f.neg(a), oracle(Integer::from(-&ia), p));
            prop_assert_eq!(f.add(a, b), f.add(b, a));
            prop_assert_eq!(f.mul(a, b), f.mul(b, a));
            prop_assert_eq!(f.add(f.add(a, b), c), f.add(a, f.add(b, c)));
            prop_assert_eq!(f.mul(f.mul(a, b), c), f.mul(a, f.mul(b, c)));
            prop_assert_eq!(f.mul(a, f.add(b, c)), f.add(f.mul(a, b), f.mul(a, c)));
            prop_assert_eq!(f.add(a, 0), a);
            prop_assert_eq!(f.mul(a, 1), a);
            prop_assert_eq!(f.add(a, f.neg(a)), 0);
            prop_assert_eq!(f.sub(a, b), f.add(a, f.neg(b)));
            if p <= u64::from(u32::MAX) {
                prop_assert_eq!(Barrett::new(f).mul(a, b), f.mul(a, b));
            }
            if a != 0 {
                prop_assert_eq!(f.mul(a, f.inv(a)), 1);
                // Fermat: the multiplicative group has order p − 1.
                prop_assert_eq!(f.pow(a, p - 1), 1);
                prop_assert_eq!(f.inv(a), f.pow(a, p - 2));
            }
        }

        /// The symmetric lift is in (−p/2, p/2] and congruent; the integer
        /// reduction is its inverse.
        #[test]
        fn symmetric_residues((f, [a, _, _]) in elements()) {
            let p = f.modulus();
            let s = f.symmetric(a);
            prop_assert!(2 * i128::from(s) > -i128::from(p) && 2 * i128::from(s) <= i128::from(p));
            prop_assert_eq!(f.residue(&Integer::from(s)), a);
            let m = Integer::from(p);
            prop_assert_eq!(symmetric_mod(&Integer::from(s), &m), s);
            prop_assert_eq!(symmetric_mod(&(Integer::from(a) + &m * 3u32), &m), s);
        }

        /// Powers against repeated multiplication, for exponents up to 40.
        #[test]
        fn powers_are_repeated_products((f, [a, _, _]) in elements(), e in 0u64..40) {
            let mut want = 1;
            for _ in 0..e {
                want = f.mul(want, a);
            }
            prop_assert_eq!(f.pow(a, e), want);
        }

        /// Reduction of integers of any size and sign.
        #[test]
        fn integers_reduce_like_big_arithmetic(f in field(), hi in any::<i64>(), lo in any::<u64>()) {
            let x = (Integer::from(hi) << 64) + lo;
            prop_assert_eq!(f.residue(&x), oracle(x, f.modulus()));
        }

        /// `a = q b + r` with `deg r < deg b`, and evaluation is a ring
        /// homomorphism.
        #[test]
        fn division_identity((f, [a, b, _]) in polys(), x in any::<u64>()) {
            prop_assume!(!b.is_empty());
            let (q, r) = divrem(f, &a, &b);
            prop_assert!(r.len() < b.len());
            prop_assert_eq!(add_poly(f, &mul(f, &q, &b), &r), a.clone());
            prop_assert!(q.last() != Some(&0) && r.last() != Some(&0));
            let x = f.reduce(x);
            prop_assert_eq!(eval(f, &mul(f, &a, &b), x), f.mul(eval(f, &a, x), eval(f, &b, x)));
            prop_assert_eq!(eval(f, &sub(f, &a, &b), x), f.sub(eval(f, &a, x), eval(f, &b, x)));
        }

        /// The gcd is monic, divides both, is divisible by the common factor
        /// built in, and equals `s a + t b` from the extended algorithm.
        #[test]
        fn gcd_divides_and_bezout((f, [x, y, c]) in polys()) {
            let (a, b) = (mul(f, &x, &c), mul(f, &y, &c));
            let g = gcd(f, &a, &b);
            let (eg, s, t) = ext_gcd(f, &a, &b);
            prop_assert_eq!(&eg, &g);
            prop_assert_eq!(add_poly(f, &mul(f, &s, &a), &mul(f, &t, &b)), g.clone());
            if a.is_empty() && b.is_empty() {
                prop_assert!(g.is_empty());
                return Ok(());
            }
            prop_assert_eq!(g.last(), Some(&1));
            for z in [&a, &b] {
                prop_assert!(divrem(f, z, &g).1.is_empty());
            }
            if !c.is_empty() {
                prop_assert!(divrem(f, &g, &c).1.is_empty());
            }
            prop_assert_eq!(monic(f, g.clone()), g);
        }

        /// `base^e mod m` against repeated multiplication and reduction.
        #[test]
        fn powmod_is_repeated_multiplication((f, [base, m, _]) in polys(), e in 0u32..30) {
            prop_assume!(m.len() >= 2);
            let mut want = vec![1u64];
            for _ in 0..e {
                want = divrem(f, &mul(f, &want, &base), &m).1;
            }
            prop_assert_eq!(powmod(f, &base, &Integer::from(e), &m), want);
        }

        /// Interpolation through the values of a random polynomial at
        /// distinct nodes gives the polynomial back.
        #[test]
        fn newton_interpolation_recovers_the_polynomial((f, [a, _, _]) in polys(), seed in any::<u64>()) {
            let mut rng = SplitMix64(seed);
            let mut xs: Vec<u64> = Vec::new();
            let n = a.len().max(1) + (seed % 3) as usize;
            while xs.len() < n.min(f.modulus() as usize) {
                let x = rng.next_u64() % f.modulus();
                if !xs.contains(&x) {
                    xs.push(x);
                }
            }
            prop_assume!(xs.len() >= a.len().max(1));
            let ys: Vec<u64> = xs.iter().map(|&x| eval(f, &a, x)).collect();
            prop_assert_eq!(NewtonBasis::new(f, &xs).interpolate(&ys), a.clone());
            let p = powers(f, xs[0], 5);
            for (e, &v) in p.iter().enumerate() {
                prop_assert_eq!(v, f.pow(xs[0], e as u64));
            }
        }

        /// The product rule, and the derivative of x^n.
        #[test]
        fn derivative_obeys_the_product_rule((f, [a, b, _]) in polys(), n in 1usize..20) {
            let lhs = derivative(f, &mul(f, &a, &b));
            let rhs = add_poly(f, &mul(f, &derivative(f, &a), &b), &mul(f, &a, &derivative(f, &b)));
            prop_assert_eq!(lhs, rhs);
            let mut xn = vec![0u64; n + 1];
            xn[n] = 1;
            let mut want = vec![0u64; n];
            want[n - 1] = f.reduce(n as u64);
            trim(&mut want);
            prop_assert_eq!(derivative(f, &xn), want);
        }
    }
}
