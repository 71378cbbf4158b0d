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

use super::finite_field::{self as ff, powers, primes_below, UPoly, Zp};
use super::poly::{heap_quotient, DivisionCoefficients, Poly};
use super::ring::{by_word, Ring, Word};
use super::splitmix::SplitMix64;
use rug::Integer;
use std::collections::BTreeMap;
use std::sync::Arc;

/// What a core gcd returns for its two inputs `x, y`: the gcd and, when it
/// found that one input divides the other, which one (0 for `x`) with the
/// quotient. (Defined here, where it is produced, so that the front end in
/// `gcd.rs` imports this module and not the other way round.)
pub(crate) type CoreGcd = (Poly, Option<(usize, Poly)>);

// ---- sparse multivariate polynomials mod p --------------------------------

/// Terms sorted by decreasing lexicographic key, nonzero coefficients.
type MPoly<K> = Vec<(K, u64)>;

fn mp_sort<K: Word>(mut t: Vec<(K, u64)>, f: Zp) -> MPoly<K> {
    t.sort_unstable_by_key(|x| std::cmp::Reverse(x.0));
    let mut out: MPoly<K> = Vec::with_capacity(t.len());
    for (k, c) in t {
        match out.last_mut() {
            Some((lk, lc)) if *lk == k => *lc = f.add(*lc, c),
            _ => out.push((k, c)),
        }
    }
    out.retain(|(_, c)| *c != 0);
    out
}

fn mp_monic<K: Word>(mut a: MPoly<K>, f: Zp) -> MPoly<K> {
    if let Some(&(_, l)) = a.first() {
        let inv = f.inv(l);
        for (_, c) in &mut a {
            *c = f.mul(*c, inv);
        }
    }
    a
}

/// Coefficients modulo the prime `p`, for the heap division by a divisor
/// whose leading coefficient has the inverse `inv_lead`.
struct ModularCoefficients {
    f: Zp,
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
        *acc = self.f.sub(*acc, self.f.mul(*x, *y));
    }
    fn div_lead(&self, c: u64, _lc: &u64) -> Option<u64> {
        Some(self.f.mul(c, self.inv_lead))
    }
}

/// Whether `b` divides `a` modulo p (lexicographic division).
fn mp_divides<K: Word>(ring: &Ring, a: &MPoly<K>, b: &MPoly<K>, f: Zp) -> bool {
    let Some(&(_, lc)) = b.first() else {
        return false;
    };
    let inv_lead = f.inv(lc);
    heap_quotient(ring, a, b, &ModularCoefficients { f, inv_lead }).is_some()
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

fn from_rec<K: Word>(ring: &Ring, r: &Rec<K>, v: usize, f: Zp) -> MPoly<K> {
    let mut t = Vec::new();
    for (k, u) in r {
        for (e, &c) in u.iter().enumerate() {
            if c != 0 {
                t.push((ring.key_set(*k, v, e as u32), c));
            }
        }
    }
    mp_sort(t, f)
}

fn rec_content<K: Word>(r: &Rec<K>, f: Zp) -> UPoly {
    let mut g: UPoly = Vec::new();
    for u in r.values() {
        g = ff::gcd(f, &g, u);
        if g.len() == 1 {
            break;
        }
    }
    g
}

fn rec_div<K: Word>(r: &mut Rec<K>, d: &[u64], f: Zp) {
    if d.len() <= 1 {
        return;
    }
    for u in r.values_mut() {
        *u = ff::divrem(f, u, d).0;
    }
}

struct Ctx<'a> {
    ring: &'a Ring,
    f: Zp,
    /// Upper bounds of the gcd's degree in each ring variable.
    bounds: &'a [u32],
    rng: SplitMix64,
}

impl Ctx<'_> {
    fn point(&mut self) -> u64 {
        // A fixed seed: reproducible and well spread.
        self.f.random_nonzero(&mut self.rng)
    }

    /// Monic (lexicographic) gcd of `a` and `b` modulo p in the variables
    /// `vars`; `None` when the point budget ran out (the caller changes prime).
    fn pgcd<K: Word>(&mut self, a: &MPoly<K>, b: &MPoly<K>, vars: &[usize]) -> Option<MPoly<K>> {
        let f = self.f;
        if a.is_empty() {
            return Some(mp_monic(b.clone(), f));
        }
        if b.is_empty() {
            return Some(mp_monic(a.clone(), f));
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
            r.insert(K::ZERO, ff::gcd(f, &ua, &ub));
            return Some(from_rec(ring, &r, v, f));
        }
        let ca = rec_content(&ra, f);
        let cb = rec_content(&rb, f);
        rec_div(&mut ra, &ca, f);
        rec_div(&mut rb, &cb, f);
        let c = ff::gcd(f, &ca, &cb);
        let lca = ra
            .last_key_value()
            .map(|(_, u)| u.clone())
            .unwrap_or_default();
        let lcb = rb
            .last_key_value()
            .map(|(_, u)| u.clone())
            .unwrap_or_default();
        let g = ff::gcd(f, &lca, &lcb);
        // The degree of a polynomial, 0 for the zero one.
        let deg = |u: &[u64]| ff::degree(u).unwrap_or(0);
        let deg_in = |r: &Rec<K>| r.values().map(|u| deg(u)).max().unwrap_or(0);
        let bound = deg_in(&ra).min(deg_in(&rb)).min(self.bounds[v] as usize) + deg(&g);
        let mut h: Rec<K> = BTreeMap::new();
        let mut lm_h: Option<K> = None;
        let mut q: UPoly = vec![1];
        let mut tries = 0;
        while tries < 2 * bound + 20 {
            tries += 1;
            super::budget::work(ra.len() + rb.len());
            let alpha = self.point();
            if ff::eval(f, &lca, alpha) == 0 || ff::eval(f, &lcb, alpha) == 0 {
                continue;
            }
            let eval = |r: &Rec<K>| -> MPoly<K> {
                let mut t: MPoly<K> = r
                    .iter()
                    .map(|(k, u)| (*k, ff::eval(f, u, alpha)))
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
            let ga = ff::eval(f, &g, alpha);
            let mut changed = q.len() == 1;
            if q.len() == 1 {
                h = ce.iter().map(|&(k, c)| (k, vec![f.mul(c, ga)])).collect();
            } else {
                let inv = f.inv(ff::eval(f, &q, alpha));
                let mut target: BTreeMap<K, u64> =
                    ce.iter().map(|&(k, c)| (k, f.mul(c, ga))).collect();
                for k in h.keys() {
                    target.entry(*k).or_insert(0);
                }
                for (k, cv) in target {
                    let hk = h.entry(k).or_default();
                    let d = f.sub(cv, ff::eval(f, hk, alpha));
                    if d != 0 {
                        changed = true;
                        let s = f.mul(d, inv);
                        if hk.len() < q.len() {
                            hk.resize(q.len(), 0);
                        }
                        for (i, &qi) in q.iter().enumerate() {
                            hk[i] = f.add(hk[i], f.mul(s, qi));
                        }
                        ff::trim(hk);
                    }
                }
                h.retain(|_, u| !u.is_empty());
            }
            q = ff::mul(f, &q, &[f.neg(alpha), 1]);
            let determined = deg(&q) > bound;
            if !changed || determined {
                let mut cand = h.clone();
                let cont = rec_content(&cand, f);
                rec_div(&mut cand, &cont, f);
                let cm = from_rec(ring, &cand, v, f);
                if mp_divides(ring, a, &cm, f) && mp_divides(ring, b, &cm, f) {
                    let mut rc = Rec::<K>::new();
                    rc.insert(K::ZERO, c);
                    let cpoly = from_rec(ring, &rc, v, f);
                    return Some(mp_monic(mp_mul(ring, &cm, &cpoly, f), f));
                }
            }
        }
        None
    }
}

fn mp_mul<K: Word>(ring: &Ring, a: &MPoly<K>, b: &MPoly<K>, f: Zp) -> MPoly<K> {
    let mut t = Vec::with_capacity(a.len() * b.len());
    for &(ka, ca) in a {
        super::budget::work(b.len());
        for &(kb, cb) in b {
            // Both divide the inputs, so their product's exponents fit.
            if let Some(k) = ring.mono_mul(ka, kb) {
                t.push((k, f.mul(ca, cb)));
            }
        }
    }
    mp_sort(t, f)
}

fn reduce<K: Word>(a: &Poly, f: Zp) -> MPoly<K> {
    let lex = K::lex_mask();
    let t = a
        .t::<K>()
        .iter()
        .map(|(m, c)| (*m & lex, f.residue(c)))
        .filter(|(_, c)| *c != 0)
        .collect();
    mp_sort(t, f)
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
    let f = Zp::new((1u64 << 31) - 1);
    let mut ctx = Ctx {
        ring,
        f,
        bounds: &[],
        rng: SplitMix64(0x5eed),
    };
    let (ar, br): (MPoly<K>, MPoly<K>) = (reduce(a, f), reduce(b, f));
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
        let pows: Vec<Vec<u64>> = (0..n).map(|j| powers(f, pt[j], max_deg[j])).collect();
        let inv_pows: Vec<Vec<u64>> = open
            .iter()
            .map(|&k| powers(f, f.inv(pt[k]), max_deg[k]))
            .collect();
        // Value of every term at the point.
        let values = |x: &MPoly<K>| -> Vec<u64> {
            x.iter()
                .map(|&(key, c)| {
                    (0..n).fold(c, |v, j| f.mul(v, pows[j][ring.exp(key, j) as usize]))
                })
                .collect()
        };
        let (va, vb) = (values(&ar), values(&br));
        let image = |x: &MPoly<K>, vals: &[u64], k: usize, inv: &[u64], top: usize| -> UPoly {
            let mut u = vec![0u64; top + 1];
            for (&(key, _), &v) in x.iter().zip(vals) {
                let e = ring.exp(key, k) as usize;
                u[e] = f.add(u[e], f.mul(v, inv[e]));
            }
            ff::trim(&mut u);
            u
        };
        let mut still_open = Vec::new();
        for (&k, inv) in open.iter().zip(&inv_pows) {
            let ua = image(&ar, &va, k, inv, max_deg[k]);
            let ub = image(&br, &vb, k, inv, max_deg[k]);
            if ff::degree(&ua) == Some(dega[k] as usize)
                && ff::degree(&ub) == Some(degb[k] as usize)
            {
                out[k] = ff::degree(&ff::gcd(f, &ua, &ub)).unwrap_or(0) as u32;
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
pub(crate) fn modular_gcd(a: &Poly, b: &Poly) -> CoreGcd {
    let ring: &Arc<Ring> = &a.ring;
    let bounds = by_word!(ring, degree_bounds(a, b));
    if bounds.iter().all(|&d| d == 0) {
        // Degree 0 in every variable: the gcd is a constant, hence 1.
        return (Poly::one(ring), None);
    }
    if let Some(found) = divisor_gcd(a, b, &bounds) {
        return found;
    }
    if sparse_is_cheaper(a, b, &bounds) {
        if let Some(g) = by_word!(ring, super::zippel::sparse_gcd(a, b, &bounds)) {
            return (g, None);
        }
    }
    (by_word!(ring, brown_gcd(a, b, &bounds)), None)
}

/// Below this many univariate images Brown's method runs as it is: its
/// dense images are few and it has none of the sparse method's set-up (the
/// contents and the leading coefficients' gcd over Z, the grouping of the
/// terms per level).
const SPARSE_MIN_DENSE_IMAGES: u64 = 2_000;

/// The cost model between Brown's dense and Zippel's sparse interpolation,
/// FLINT-style: both methods' work is counted in univariate images, each
/// an evaluation of the inputs and a univariate gcd. Brown's method takes
/// one per point of the dense box of the gcd's degree bounds outside the
/// main variable, `Π (d_k + 1)`. Zippel's takes, for each variable it adds,
/// `d_k + 1` values times as many points as the skeleton has terms per
/// coefficient of the main variable, at most the dense box of the variables
/// added before it and at most the gcd's estimated terms per main
/// coefficient — the smaller input's terms over its main degree, an
/// overestimate (the gcd divides it). The sparse method runs when it is
/// estimated cheaper and the dense count is large (it needs three
/// variables: with two, both counts are the same).
fn sparse_is_cheaper(a: &Poly, b: &Poly, bounds: &[u32]) -> bool {
    let Some(main) = (0..bounds.len()).rev().max_by_key(|&k| bounds[k]) else {
        return false;
    };
    let others: Vec<u64> = (0..bounds.len())
        .filter(|&k| k != main && bounds[k] > 0)
        .map(|k| u64::from(bounds[k]) + 1)
        .collect();
    if others.len() < 2 {
        return false;
    }
    let dense = others.iter().fold(1u64, |p, &d| p.saturating_mul(d));
    if dense < SPARSE_MIN_DENSE_IMAGES {
        return false;
    }
    let main_terms = |p: &Poly| p.nterms() as u64 / (u64::from(p.degree(main).unwrap_or(0)) + 1);
    let per_coefficient = main_terms(a).min(main_terms(b)).max(1);
    let mut box_so_far = 1u64;
    let mut sparse = 0u64;
    for &d in &others {
        sparse = sparse.saturating_add(d.saturating_mul(box_so_far.min(per_coefficient) + 1));
        box_so_far = box_so_far.saturating_mul(d);
    }
    sparse < dense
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

/// Zippel's method for every input with a nonzero degree bound in at least
/// two variables, over the primes from `first_prime` down (`1 << 31`: the
/// method as it runs; small ones make unlucky primes and points frequent).
/// `None` when it gave up.
#[cfg(test)]
pub(crate) fn sparse_gcd_oracle(a: &Poly, b: &Poly, first_prime: u64) -> Option<Poly> {
    let bounds = by_word!(a.ring, degree_bounds(a, b));
    if bounds.iter().all(|&d| d == 0) {
        return Some(Poly::one(&a.ring));
    }
    if bounds.iter().filter(|&&d| d > 0).count() < 2 {
        return Some(by_word!(a.ring, brown_gcd(a, b, &bounds)));
    }
    by_word!(
        a.ring,
        super::zippel::sparse_gcd_with_primes(a, b, &bounds, primes_below(first_prime))
    )
}

/// One input, when it divides the other and the degree bounds point to it,
/// with the index of the input divided and the quotient.
fn divisor_gcd(a: &Poly, b: &Poly, bounds: &[u32]) -> Option<CoreGcd> {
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
    for p in primes_below(1 << 31) {
        super::budget::work(a.nterms() + b.nterms());
        let f = Zp::new(p);
        if f.residue(la) == 0 || f.residue(lb) == 0 {
            continue;
        }
        let mut ctx = Ctx {
            ring,
            f,
            bounds,
            rng,
        };
        let image = ctx.pgcd::<K>(&reduce(a, f), &reduce(b, f), &vars);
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
        let gp = f.residue(&g);
        let image: BTreeMap<K, u64> = image.into_iter().map(|(k, c)| (k, f.mul(c, gp))).collect();
        let changed = crt_combine(&mut h, &mut modulus, &image, f);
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

/// One step of Chinese remaindering of a polynomial image: `h` (mod
/// `modulus`, symmetric representatives) and `image` (mod p) into `h` mod
/// `modulus·p`. A first image (`modulus` 1) is lifted as it stands. Whether
/// any coefficient changed (always, for a first image).
pub(crate) fn crt_combine<K: Word>(
    h: &mut BTreeMap<K, Integer>,
    modulus: &mut Integer,
    image: &BTreeMap<K, u64>,
    f: Zp,
) -> bool {
    let p = f.modulus();
    if *modulus == 1 {
        *h = image
            .iter()
            .map(|(k, &c)| (*k, Integer::from(f.symmetric(c))))
            .collect();
        *modulus = Integer::from(p);
        return true;
    }
    // x ≡ h (mod M), x ≡ c (mod p): x = h + M·((c − h)·M⁻¹ mod p).
    let minv = f.inv(f.residue(modulus));
    let new_mod = Integer::from(&*modulus * p);
    let half = Integer::from(&new_mod >> 1);
    let mut keys: Vec<K> = h.keys().copied().collect();
    keys.extend(image.keys().copied());
    keys.sort_unstable();
    keys.dedup();
    let mut changed = false;
    for k in keys {
        let c = image.get(&k).copied().unwrap_or(0);
        let hk = h.entry(k).or_default();
        let t = f.mul(f.sub(c, f.residue(hk)), minv);
        if t != 0 {
            changed = true;
            *hk += Integer::from(&*modulus * t);
            if *hk > half {
                *hk -= &new_mod;
            }
        }
    }
    h.retain(|_, c| *c != 0);
    *modulus = new_mod;
    changed
}
