//! Brown's modular gcd for integer polynomials.
//!
//! Over Z: images modulo word-size primes (< 2^31, so products fit in a u64),
//! combined by Chinese remaindering until the combination stops changing,
//! then certified by exact trial division over Z. Modulo p: evaluate the last
//! variable at points, recurse, and interpolate (Newton) until the
//! interpolant stops changing or reaches its degree bound, then certify by
//! trial division modulo p. Images whose leading monomial (lexicographic) is
//! larger than the smallest seen are unlucky and dropped; a smaller one
//! restarts the interpolation. The certificates make the result exact
//! whatever the primes and points: randomness only affects the running time,
//! and the points come from a fixed-seed generator, so runs are reproducible.
//!
//! Contents with respect to the non-evaluated variables are removed at every
//! level (Brown's requirement for the leading-coefficient normalization), and
//! per-variable degree bounds from univariate images let variables that do
//! not occur in the gcd cost one evaluation instead of two.

use super::poly::{heap_quotient, DivisionCoefficients, Poly};
use super::ring::{by_word, Ring, Word};
use super::splitmix::SplitMix64;
use rug::Integer;
use std::collections::BTreeMap;
use std::sync::Arc;

// ---- arithmetic modulo p < 2^31 ----------------------------------------

#[inline]
fn mulm(a: u64, b: u64, p: u64) -> u64 {
    a * b % p
}

#[inline]
fn subm(a: u64, b: u64, p: u64) -> u64 {
    if a >= b {
        a - b
    } else {
        a + p - b
    }
}

fn powm(mut a: u64, mut e: u64, p: u64) -> u64 {
    let mut r = 1;
    while e > 0 {
        if e & 1 == 1 {
            r = mulm(r, a, p);
        }
        a = mulm(a, a, p);
        e >>= 1;
    }
    r
}

#[inline]
fn invm(a: u64, p: u64) -> u64 {
    powm(a, p - 2, p)
}

/// Deterministic Miller–Rabin for n < 2^32 (bases 2, 7, 61).
fn is_prime(n: u64) -> bool {
    if n < 2 {
        return false;
    }
    for sp in [2u64, 3, 5, 7, 11, 13, 61] {
        if n % sp == 0 {
            return n == sp;
        }
    }
    let (mut d, mut s) = (n - 1, 0);
    while d % 2 == 0 {
        d /= 2;
        s += 1;
    }
    'witness: for a in [2u64, 7, 61] {
        let mut x = powm(a % n, d, n);
        if x == 1 || x == n - 1 {
            continue;
        }
        for _ in 1..s {
            x = mulm(x, x, n);
            if x == n - 1 {
                continue 'witness;
            }
        }
        return false;
    }
    true
}

/// Primes below 2^31, largest first.
fn primes() -> impl Iterator<Item = u64> {
    (1u64..(1 << 30))
        .map(|i| (1u64 << 31) - 2 * i + 1)
        .filter(|&n| is_prime(n))
}

// ---- dense univariate polynomials mod p (low to high, trimmed) -----------

type UPoly = Vec<u64>;

fn u_trim(a: &mut UPoly) {
    while a.last() == Some(&0) {
        a.pop();
    }
}

fn u_eval(a: &[u64], x: u64, p: u64) -> u64 {
    a.iter().rev().fold(0, |acc, &c| (mulm(acc, x, p) + c) % p)
}

fn u_deg(a: &[u64]) -> usize {
    a.len().saturating_sub(1)
}

fn u_divrem(a: &[u64], b: &[u64], p: u64) -> (UPoly, UPoly) {
    let mut r = a.to_vec();
    if r.len() < b.len() {
        return (Vec::new(), r);
    }
    let inv = invm(*b.last().unwrap_or(&1), p);
    let mut q = vec![0; r.len() - b.len() + 1];
    for i in (0..q.len()).rev() {
        let c = mulm(r[i + b.len() - 1], inv, p);
        q[i] = c;
        if c != 0 {
            for (j, &bj) in b.iter().enumerate() {
                r[i + j] = subm(r[i + j], mulm(c, bj, p), p);
            }
        }
    }
    r.truncate(b.len() - 1);
    u_trim(&mut r);
    (q, r)
}

fn u_monic(mut a: UPoly, p: u64) -> UPoly {
    if let Some(&l) = a.last() {
        let inv = invm(l, p);
        for c in &mut a {
            *c = mulm(*c, inv, p);
        }
    }
    a
}

fn u_gcd(a: &[u64], b: &[u64], p: u64) -> UPoly {
    let (mut a, mut b) = (a.to_vec(), b.to_vec());
    while !b.is_empty() {
        let (_, r) = u_divrem(&a, &b, p);
        a = b;
        b = r;
    }
    u_monic(a, p)
}

fn u_mul(a: &[u64], b: &[u64], p: u64) -> UPoly {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut r = vec![0; a.len() + b.len() - 1];
    for (i, &x) in a.iter().enumerate() {
        for (j, &y) in b.iter().enumerate() {
            r[i + j] = (r[i + j] + mulm(x, y, p)) % p;
        }
    }
    r
}

// ---- sparse multivariate polynomials mod p --------------------------------

/// Terms sorted by decreasing lexicographic key, nonzero coefficients.
type MPoly<K> = Vec<(K, u64)>;

fn mp_sort<K: Word>(mut t: Vec<(K, u64)>, p: u64) -> MPoly<K> {
    t.sort_unstable_by_key(|x| std::cmp::Reverse(x.0));
    let mut out: MPoly<K> = Vec::with_capacity(t.len());
    for (k, c) in t {
        match out.last_mut() {
            Some((lk, lc)) if *lk == k => *lc = (*lc + c) % p,
            _ => out.push((k, c)),
        }
    }
    out.retain(|(_, c)| *c != 0);
    out
}

fn mp_monic<K: Word>(mut a: MPoly<K>, p: u64) -> MPoly<K> {
    if let Some(&(_, l)) = a.first() {
        let inv = invm(l, p);
        for (_, c) in &mut a {
            *c = mulm(*c, inv, p);
        }
    }
    a
}

/// Coefficients modulo the prime `p`, for the heap division by a divisor
/// whose leading coefficient has the inverse `inv_lead`.
struct ModularCoefficients {
    p: u64,
    inv_lead: u64,
}

impl DivisionCoefficients for ModularCoefficients {
    type C = u64;
    fn zero(&self) -> u64 {
        0
    }
    fn is_zero(&self, c: &u64) -> bool {
        *c == 0
    }
    fn sub_mul(&self, acc: &mut u64, x: &u64, y: &u64) {
        *acc = subm(*acc, mulm(*x, *y, self.p), self.p);
    }
    fn div_lead(&self, c: u64, _lc: &u64) -> Option<u64> {
        Some(mulm(c, self.inv_lead, self.p))
    }
}

/// Whether `b` divides `a` modulo p (lexicographic division).
fn mp_divides<K: Word>(ring: &Ring, a: &MPoly<K>, b: &MPoly<K>, p: u64) -> bool {
    let Some(&(_, lc)) = b.first() else {
        return false;
    };
    let inv_lead = invm(lc, p);
    heap_quotient(ring, a, b, &ModularCoefficients { p, inv_lead }).is_some()
}

/// Recursive view: key without variable `v` → dense polynomial in `v`.
type Rec<K> = BTreeMap<K, UPoly>;

fn to_rec<K: Word>(ring: &Ring, a: &MPoly<K>, v: usize) -> Rec<K> {
    let mut r: Rec<K> = BTreeMap::new();
    for &(k, c) in a {
        let e = ring.exp(k, v) as usize;
        let u = r.entry(ring.key_clear(k, v)).or_default();
        if u.len() <= e {
            u.resize(e + 1, 0);
        }
        u[e] = c;
    }
    r
}

fn from_rec<K: Word>(ring: &Ring, r: &Rec<K>, v: usize, p: u64) -> MPoly<K> {
    let mut t = Vec::new();
    for (k, u) in r {
        for (e, &c) in u.iter().enumerate() {
            if c != 0 {
                t.push((ring.key_set(*k, v, e as u32), c));
            }
        }
    }
    mp_sort(t, p)
}

fn rec_content<K: Word>(r: &Rec<K>, p: u64) -> UPoly {
    let mut g: UPoly = Vec::new();
    for u in r.values() {
        g = u_gcd(&g, u, p);
        if g.len() == 1 {
            break;
        }
    }
    g
}

fn rec_div<K: Word>(r: &mut Rec<K>, d: &[u64], p: u64) {
    if d.len() <= 1 {
        return;
    }
    for u in r.values_mut() {
        *u = u_divrem(u, d, p).0;
    }
}

struct Ctx<'a> {
    ring: &'a Ring,
    p: u64,
    /// Upper bounds of the gcd's degree in each ring variable.
    bounds: &'a [u32],
    rng: SplitMix64,
}

impl Ctx<'_> {
    fn point(&mut self) -> u64 {
        // A fixed seed: reproducible and well spread.
        self.rng.next_u64() % (self.p - 1) + 1
    }

    /// Monic (lexicographic) gcd of `a` and `b` modulo p in the variables
    /// `vars`; `None` when the point budget ran out (the caller changes prime).
    fn pgcd<K: Word>(&mut self, a: &MPoly<K>, b: &MPoly<K>, vars: &[usize]) -> Option<MPoly<K>> {
        let p = self.p;
        if a.is_empty() {
            return Some(mp_monic(b.clone(), p));
        }
        if b.is_empty() {
            return Some(mp_monic(a.clone(), p));
        }
        let ring = self.ring;
        let Some((&v, rest)) = vars.split_last() else {
            return Some(vec![(K::ZERO, 1)]);
        };
        let mut ra = to_rec(ring, a, v);
        let mut rb = to_rec(ring, b, v);
        if rest.is_empty() {
            let ua = ra.remove(&K::ZERO).unwrap_or_default();
            let ub = rb.remove(&K::ZERO).unwrap_or_default();
            let mut r = Rec::<K>::new();
            r.insert(K::ZERO, u_gcd(&ua, &ub, p));
            return Some(from_rec(ring, &r, v, p));
        }
        let ca = rec_content(&ra, p);
        let cb = rec_content(&rb, p);
        rec_div(&mut ra, &ca, p);
        rec_div(&mut rb, &cb, p);
        let c = u_gcd(&ca, &cb, p);
        let lca = ra
            .last_key_value()
            .map(|(_, u)| u.clone())
            .unwrap_or_default();
        let lcb = rb
            .last_key_value()
            .map(|(_, u)| u.clone())
            .unwrap_or_default();
        let g = u_gcd(&lca, &lcb, p);
        let deg_in = |r: &Rec<K>| r.values().map(|u| u_deg(u)).max().unwrap_or(0);
        let bound = deg_in(&ra).min(deg_in(&rb)).min(self.bounds[v] as usize) + u_deg(&g);
        let mut h: Rec<K> = BTreeMap::new();
        let mut lm_h: Option<K> = None;
        let mut q: UPoly = vec![1];
        let mut tries = 0;
        while tries < 2 * bound + 20 {
            tries += 1;
            super::budget::work(ra.len() + rb.len());
            let alpha = self.point();
            if u_eval(&lca, alpha, p) == 0 || u_eval(&lcb, alpha, p) == 0 {
                continue;
            }
            let eval = |r: &Rec<K>| -> MPoly<K> {
                let mut t: MPoly<K> = r
                    .iter()
                    .map(|(k, u)| (*k, u_eval(u, alpha, p)))
                    .filter(|(_, c)| *c != 0)
                    .collect();
                t.reverse();
                t
            };
            let ce = self.pgcd(&eval(&ra), &eval(&rb), rest)?;
            let lm = ce[0].0;
            match lm_h {
                Some(l) if lm > l => continue,
                Some(l) if lm < l => {
                    h.clear();
                    q = vec![1];
                }
                _ => {}
            }
            lm_h = Some(lm);
            let ga = u_eval(&g, alpha, p);
            let mut changed = q.len() == 1;
            if q.len() == 1 {
                h = ce.iter().map(|&(k, c)| (k, vec![mulm(c, ga, p)])).collect();
            } else {
                let inv = invm(u_eval(&q, alpha, p), p);
                let mut target: BTreeMap<K, u64> =
                    ce.iter().map(|&(k, c)| (k, mulm(c, ga, p))).collect();
                for k in h.keys() {
                    target.entry(*k).or_insert(0);
                }
                for (k, cv) in target {
                    let hk = h.entry(k).or_default();
                    let d = subm(cv, u_eval(hk, alpha, p), p);
                    if d != 0 {
                        changed = true;
                        let f = mulm(d, inv, p);
                        if hk.len() < q.len() {
                            hk.resize(q.len(), 0);
                        }
                        for (i, &qi) in q.iter().enumerate() {
                            hk[i] = (hk[i] + mulm(f, qi, p)) % p;
                        }
                        u_trim(hk);
                    }
                }
                h.retain(|_, u| !u.is_empty());
            }
            q = u_mul(&q, &[p - alpha % p, 1], p);
            let determined = u_deg(&q) > bound;
            if !changed || determined {
                let mut cand = h.clone();
                let cont = rec_content(&cand, p);
                rec_div(&mut cand, &cont, p);
                let cm = from_rec(ring, &cand, v, p);
                if mp_divides(ring, a, &cm, p) && mp_divides(ring, b, &cm, p) {
                    let mut rc = Rec::<K>::new();
                    rc.insert(K::ZERO, c);
                    let cpoly = from_rec(ring, &rc, v, p);
                    return Some(mp_monic(mp_mul(ring, &cm, &cpoly, p), p));
                }
            }
        }
        None
    }
}

fn mp_mul<K: Word>(ring: &Ring, a: &MPoly<K>, b: &MPoly<K>, p: u64) -> MPoly<K> {
    let mut t = Vec::with_capacity(a.len() * b.len());
    for &(ka, ca) in a {
        super::budget::work(b.len());
        for &(kb, cb) in b {
            // Both divide the inputs, so their product's exponents fit.
            if let Some(k) = ring.mono_mul(ka, kb) {
                t.push((k, mulm(ca, cb, p)));
            }
        }
    }
    mp_sort(t, p)
}

fn reduce<K: Word>(a: &Poly, p: u64) -> MPoly<K> {
    let pp = p as u32;
    let lex = K::lex_mask();
    let t = a
        .t::<K>()
        .iter()
        .map(|(m, c)| (*m & lex, c.mod_u(pp) as u64))
        .filter(|(_, c)| *c != 0)
        .collect();
    mp_sort(t, p)
}

/// The lexicographically leading integer coefficient.
fn lex_lc<K: Word>(a: &Poly) -> &Integer {
    let lex = K::lex_mask();
    let (_, c) = a
        .t::<K>()
        .iter()
        .max_by_key(|(m, _)| *m & lex)
        .expect("nonzero polynomial");
    c
}

/// Upper bounds for the degree of gcd(a, b) in each ring variable, from
/// univariate images at a random point modulo a prime. Variables that occur
/// in only one input get 0.
///
/// One point serves every variable: each term's value at the point is
/// computed once, and the image in `x_k` divides out `x_k`'s power (the
/// coordinates are nonzero mod p). This function was 6–8 % of `derive
/// --json` on a 6-state system when every variable evaluated every term
/// again. A point at which an input loses degree in `x_k` gives no bound for
/// `x_k`; up to three points are tried, then the trivial bound stays.
fn degree_bounds<K: Word>(a: &Poly, b: &Poly) -> Vec<u32> {
    let ring = &a.ring;
    let n = ring.nvars();
    let p = (1u64 << 31) - 1;
    let mut ctx = Ctx {
        ring,
        p,
        bounds: &[],
        rng: SplitMix64(0x5eed),
    };
    let (ar, br): (MPoly<K>, MPoly<K>) = (reduce(a, p), reduce(b, p));
    let degs = |x: &Poly| -> Vec<u32> { (0..n).map(|k| x.degree(k).unwrap_or(0)).collect() };
    let (dega, degb) = (degs(a), degs(b));
    let max_deg: Vec<usize> = dega
        .iter()
        .zip(&degb)
        .map(|(x, y)| *x.max(y) as usize)
        .collect();
    let mut out: Vec<u32> = dega.iter().zip(&degb).map(|(x, y)| *x.min(y)).collect();
    let mut open: Vec<usize> = (0..n).filter(|&k| out[k] > 0).collect();
    for _ in 0..3 {
        if open.is_empty() {
            break;
        }
        let pt: Vec<u64> = (0..n).map(|_| ctx.point()).collect();
        let table = |x: u64, top: usize| -> Vec<u64> {
            let mut t = Vec::with_capacity(top + 1);
            t.push(1u64);
            for e in 1..=top {
                t.push(mulm(t[e - 1], x, p));
            }
            t
        };
        let pows: Vec<Vec<u64>> = (0..n).map(|j| table(pt[j], max_deg[j])).collect();
        let inv_pows: Vec<Vec<u64>> = open
            .iter()
            .map(|&k| table(invm(pt[k], p), max_deg[k]))
            .collect();
        // Value of every term at the point.
        let values = |x: &MPoly<K>| -> Vec<u64> {
            x.iter()
                .map(|&(key, c)| {
                    (0..n).fold(c, |v, j| mulm(v, pows[j][ring.exp(key, j) as usize], p))
                })
                .collect()
        };
        let (va, vb) = (values(&ar), values(&br));
        let image = |x: &MPoly<K>, vals: &[u64], k: usize, inv: &[u64], top: usize| -> UPoly {
            let mut u = vec![0u64; top + 1];
            for (&(key, _), &v) in x.iter().zip(vals) {
                let e = ring.exp(key, k) as usize;
                u[e] = (u[e] + mulm(v, inv[e], p)) % p;
            }
            u_trim(&mut u);
            u
        };
        let mut still_open = Vec::new();
        for (&k, inv) in open.iter().zip(&inv_pows) {
            let ua = image(&ar, &va, k, inv, max_deg[k]);
            let ub = image(&br, &vb, k, inv, max_deg[k]);
            if u_deg(&ua) == dega[k] as usize && u_deg(&ub) == degb[k] as usize {
                out[k] = u_deg(&u_gcd(&ua, &ub, p)) as u32;
            } else {
                still_open.push(k);
            }
        }
        open = still_open;
    }
    out
}

/// gcd of two nonzero, non-constant, primitive integer polynomials without
/// monomial content: primitive, positive leading coefficient.
///
/// When one input divides the other, that input is the gcd, and its index
/// (0 for `a`) comes back with the quotient of the other by it.
pub(crate) fn modular_gcd(a: &Poly, b: &Poly) -> super::gcd::CoreGcd {
    let ring: &Arc<Ring> = &a.ring;
    let bounds = by_word!(ring, degree_bounds(a, b));
    if bounds.iter().all(|&d| d == 0) {
        // Degree 0 in every variable: the gcd is a constant, hence 1.
        return (Poly::one(ring), None);
    }
    if let Some(found) = divisor_gcd(a, b, &bounds) {
        return found;
    }
    (by_word!(ring, brown_gcd(a, b, &bounds)), None)
}

/// The gcd as computed before the easy cases came in front of it: Brown's
/// method for every input. The oracle the front end is tested against.
#[cfg(test)]
pub(crate) fn brown_gcd_oracle(a: &Poly, b: &Poly) -> Poly {
    let bounds = by_word!(a.ring, degree_bounds(a, b));
    if bounds.iter().all(|&d| d == 0) {
        return Poly::one(&a.ring);
    }
    by_word!(a.ring, brown_gcd(a, b, &bounds))
}

/// One input, when it divides the other and the degree bounds point to it,
/// with the index of the input divided and the quotient.
fn divisor_gcd(a: &Poly, b: &Poly, bounds: &[u32]) -> Option<super::gcd::CoreGcd> {
    let ring = &a.ring;
    // Easy case first: when the bounds equal one input's degree in every
    // variable, the gcd is that input unless an image was unlucky, and one
    // exact division decides (the usual case in a derivation: Henrici's
    // gcd of two denominators one of which divides the other). A failed
    // division costs at most one division; Brown's method follows.
    for (divided, x, y) in [(0, a, b), (1, b, a)] {
        let all_of_y = (0..ring.nvars()).all(|k| bounds[k] == y.degree(k).unwrap_or(0));
        if all_of_y {
            if let Ok(q) = x.div_integral(y) {
                // The front end passes primitive inputs with positive
                // leading coefficients, so y is the gcd as it stands.
                debug_assert!(y.content() == 1);
                return Some((y.clone(), Some((divided, q))));
            }
        }
    }
    None
}

/// Brown's modular algorithm over Z, given the per-variable degree bounds.
fn brown_gcd<K: Word>(a: &Poly, b: &Poly, bounds: &[u32]) -> Poly {
    let ring: &Arc<Ring> = &a.ring;
    let mut vars: Vec<usize> = a.variables();
    for v in b.variables() {
        if !vars.contains(&v) {
            vars.push(v);
        }
    }
    vars.sort_unstable();
    let (la, lb) = (lex_lc::<K>(a), lex_lc::<K>(b));
    let g = Integer::from(la.gcd_ref(lb));
    let mut modulus = Integer::from(1);
    let mut h: BTreeMap<K, Integer> = BTreeMap::new();
    let mut lm_h: Option<K> = None;
    let mut rng = SplitMix64(0x1234_5678);
    for p in primes() {
        super::budget::work(a.nterms() + b.nterms());
        let pp = p as u32;
        if la.mod_u(pp) == 0 || lb.mod_u(pp) == 0 {
            continue;
        }
        let mut ctx = Ctx {
            ring,
            p,
            bounds,
            rng,
        };
        let image = ctx.pgcd::<K>(&reduce(a, p), &reduce(b, p), &vars);
        rng = ctx.rng;
        let Some(image) = image else { continue };
        let lm = image[0].0;
        match lm_h {
            Some(l) if lm > l => continue,
            Some(l) if lm < l => {
                h.clear();
                modulus = Integer::from(1);
            }
            _ => {}
        }
        lm_h = Some(lm);
        let gp = g.mod_u(pp) as u64;
        let image: BTreeMap<K, u64> = image
            .into_iter()
            .map(|(k, c)| (k, mulm(c, gp, p)))
            .collect();
        let mut changed = modulus == 1;
        if modulus == 1 {
            h = image
                .iter()
                .map(|(k, &c)| (*k, symmetric(Integer::from(c), p)))
                .collect();
            modulus = Integer::from(p);
        } else {
            // x ≡ h (mod M), x ≡ c (mod p): x = h + M·((c − h)·M⁻¹ mod p).
            let minv = invm(modulus.mod_u(pp) as u64, p);
            let new_mod = Integer::from(&modulus * p);
            let half = Integer::from(&new_mod >> 1);
            let mut keys: Vec<K> = h.keys().copied().collect();
            keys.extend(image.keys().copied());
            keys.sort_unstable();
            keys.dedup();
            for k in keys {
                let c = image.get(&k).copied().unwrap_or(0);
                let hk = h.entry(k).or_default();
                let t = mulm(subm(c, hk.mod_u(pp) as u64, p), minv, p);
                if t != 0 {
                    changed = true;
                    *hk += Integer::from(&modulus * t);
                    if *hk > half {
                        *hk -= &new_mod;
                    }
                }
            }
            h.retain(|_, c| *c != 0);
            modulus = new_mod;
        }
        if !changed {
            let terms: Vec<_> = h
                .iter()
                .map(|(k, c)| (ring.with_degree(*k), c.clone()))
                .collect();
            let cand = Poly::from_int_terms(ring, terms, Integer::from(1)).primitive_part();
            if a.div_integral(&cand).is_ok() && b.div_integral(&cand).is_ok() {
                return cand;
            }
        }
    }
    unreachable!("the primes below 2^31 are exhausted")
}

fn symmetric(c: Integer, p: u64) -> Integer {
    if c > p / 2 {
        c - p
    } else {
        c
    }
}
