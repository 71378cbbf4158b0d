//! Zippel's sparse modular gcd for integer polynomials.
//!
//! Brown's method (`modgcd.rs`) interpolates the gcd densely in every
//! variable: a univariate gcd per point of the dense box of degrees, 8^6
//! of them for a gcd of degree 7 in 7 variables. Zippel's method
//! interpolates one variable at a time and uses the support found so far
//! (the *skeleton*) to get each further image from as few univariate gcds
//! as the skeleton has terms per coefficient of the main variable:
//!
//! * **Normalization** (the leading-coefficient problem). The univariate
//!   images in the main variable `x` are monic; the gcd `G` is not. With
//!   `γ = gcd(lc_x A, lc_x B)` (integer content included), every image is
//!   scaled by `γ` at its point, so that what is interpolated is
//!   `Ĝ = γ·G / lc_x G`, a polynomial (lc_x G divides γ) whose leading
//!   coefficient is `γ` (Brown's and Zippel's standard fix). The contents
//!   with respect to `x` are removed first and `G` is recovered as the
//!   content's gcd times the primitive part of `Ĝ` in `x`.
//! * **Skeleton and images** (mod p). From a univariate image at a random
//!   base point, one variable after the other is added by dense Newton
//!   interpolation over `D + 1` values (D its degree bound); each value's
//!   image has the skeleton's support, and its coefficients come from
//!   univariate images at the powers `α^1, α^2, …` of one random point in
//!   the variables already interpolated: the coefficient of each `x^e` is
//!   then a transposed Vandermonde system in the skeleton's monomials
//!   evaluated at `α`, solved in quadratic time. The powers also make the
//!   evaluation of the inputs one multiplication per term and point.
//! * **Unlucky points.** A point where an input loses degree in `x` or the
//!   univariate gcd has too high a degree is discarded (the level is redone
//!   at new points); an image of too low a degree, an image with a term
//!   outside the skeleton, or a Vandermonde solution that one more point
//!   contradicts means the skeleton's base point was unlucky, and the prime
//!   is restarted from a new base point. Colliding monomial values at `α`
//!   make a new `α`.
//! * **Over Z.** Images modulo word-size primes are combined by Chinese
//!   remaindering; the candidate is tried after the first prime and
//!   whenever one more prime leaves it unchanged, and it is the gcd only if
//!   it divides both inputs exactly over Z. That trial division is the
//!   proof: whatever the primes and points, a returned gcd is exact; when
//!   the attempts run out, `None` sends the caller to Brown's method.
//!
//! The points come from a fixed-seed generator, so runs are reproducible.

use super::finite_field::{self as ff, powers, primes_below, Barrett, UPoly, Zp};
use super::gcd::{content_in, gcd_u};
use super::modgcd::crt_combine;
use super::poly::Poly;
use super::ring::Word;
use super::splitmix::SplitMix64;
use rug::{Integer, Rational};
use std::collections::BTreeMap;

/// Restarts of one prime from a new base point before the prime is given up.
const BASE_ATTEMPTS: usize = 4;
/// New points for one level before the base point is given up.
const LEVEL_ATTEMPTS: usize = 3;
/// Primes given up in a row (every restart failed) before the method is.
const PRIME_FAILURES: usize = 3;

/// The gcd of two nonzero, non-constant, primitive integer polynomials
/// without monomial content, given upper bounds of its degree in each ring
/// variable (at least three of them nonzero, one counted as the main
/// variable): primitive with a positive leading coefficient. `None` when
/// the method gave up (the caller then runs Brown's method).
pub(crate) fn sparse_gcd<K: Word>(a: &Poly, b: &Poly, bounds: &[u32]) -> Option<Poly> {
    sparse_gcd_with_primes::<K>(a, b, bounds, primes_below(1 << 31))
}

/// [`sparse_gcd`] over the given primes (the tests pass small ones, where
/// unlucky primes and points are frequent).
pub(crate) fn sparse_gcd_with_primes<K: Word>(
    a: &Poly,
    b: &Poly,
    bounds: &[u32],
    primes: impl Iterator<Item = u64>,
) -> Option<Poly> {
    let ring = a.ring().clone();
    let mut vars = a.variables();
    vars.extend(b.variables());
    vars.sort_unstable();
    vars.dedup();
    // The main variable: the largest degree bound, so that the univariate
    // images carry most of the gcd and the skeleton's coefficients are small.
    let main = *vars.iter().rev().max_by_key(|&&k| bounds[k])?;
    if bounds[main] == 0 || vars.len() < 2 {
        return None;
    }
    let ca = content_in(a, main);
    let cb = content_in(b, main);
    let content = gcd_u(&ca, &cb);
    let strip = |p: &Poly, c: &Poly| {
        if c.is_constant() {
            p.clone()
        } else {
            p.div_exact_u(c).expect("the content divides")
        }
    };
    let (a1, b1) = (strip(a, &ca), strip(b, &cb));
    let (da, db) = (a1.degree(main)?, b1.degree(main)?);
    let (lca, lcb) = (a1.coefficient_of(main, da), b1.coefficient_of(main, db));
    let integer_gcd = |x: &Poly, y: &Poly| {
        let (cx, cy) = (x.content(), y.content());
        Integer::from(cx.numer().gcd_ref(cy.numer()))
    };
    let gamma = gcd_u(&lca, &lcb).scale(&Rational::from(integer_gcd(&lca, &lcb)));
    // Columns: the main variable, then the others in ring order.
    let cols: Vec<usize> = std::iter::once(main)
        .chain(vars.iter().copied().filter(|&k| k != main))
        .collect();
    let col_bounds: Vec<usize> = cols
        .iter()
        .map(|&k| {
            (bounds[k]
                + if k == main {
                    0
                } else {
                    gamma.degree(k).unwrap_or(0)
                }) as usize
        })
        .collect();
    let mut modulus = Integer::from(1);
    let mut h: BTreeMap<K, Integer> = BTreeMap::new();
    let mut main_degree: Option<u16> = None;
    let mut failures = 0;
    let mut stale_failures = 0;
    let mut rng = SplitMix64(0x0021_99e1);
    // A give-up threshold, not a proof (the trial division is): the
    // modulus a gcd's coefficients can need stays below the inputs' and
    // γ's sizes in bits plus their degrees (Landau–Mignotte's form) and a
    // few primes' margin, and an unlucky prime whose image went undetected
    // would otherwise keep the combination changing forever. Past it,
    // Brown's method runs.
    let bits = |p: &Poly| {
        (0..p.nterms())
            .map(|i| p.coeff_int(i).significant_bits() as usize)
            .max()
            .unwrap_or(0)
    };
    let degree = |p: &Poly| p.total_degree().unwrap_or(0) as usize;
    let bit_budget = 4 * 31 + bits(a) + bits(b) + bits(&gamma) + 2 * (degree(a) + degree(b));
    for p in primes {
        if modulus.significant_bits() as usize > bit_budget {
            return None;
        }
        super::budget::work(a.nterms() + b.nterms());
        let f = Zp::new(p);
        let inputs = [&a1, &b1, &gamma].map(|x| ModTerms::new::<K>(x, &cols, f));
        if inputs[0].main_degree() != Some(da as usize)
            || inputs[1].main_degree() != Some(db as usize)
        {
            // p divides a leading coefficient: the images lose degree.
            continue;
        }
        let problem = ModProblem {
            f,
            a: &inputs[0],
            b: &inputs[1],
            gamma: &inputs[2],
            bounds: &col_bounds,
        };
        let Some(image) = problem.gcd(&mut rng) else {
            failures += 1;
            if failures == PRIME_FAILURES {
                return None;
            }
            continue;
        };
        failures = 0;
        let deg = image.iter().map(|(row, _)| row[0]).max().unwrap_or(0);
        match main_degree {
            // A larger degree than seen: an unlucky prime.
            Some(d) if deg > d => continue,
            Some(d) if deg < d => {
                h.clear();
                modulus = Integer::from(1);
            }
            _ => {}
        }
        main_degree = Some(deg);
        let image: BTreeMap<K, u64> = image
            .into_iter()
            .map(|(row, c)| {
                let key = cols
                    .iter()
                    .zip(&row)
                    .fold(K::ZERO, |key, (&k, &e)| ring.key_set(key, k, u32::from(e)));
                (key, c)
            })
            .collect();
        let first = modulus == 1;
        let changed = crt_combine(&mut h, &mut modulus, &image, f);
        if !first && changed {
            continue;
        }
        let terms: Vec<_> = h
            .iter()
            .map(|(k, c)| (ring.with_degree(*k), c.clone()))
            .collect();
        let g_hat = Poly::from_int_terms(&ring, terms, Integer::from(1));
        if g_hat.degree(main).unwrap_or(0) == 0 {
            continue;
        }
        let primitive = if gamma.is_constant() {
            g_hat.primitive_part()
        } else {
            let c = content_in(&g_hat, main);
            g_hat.div_exact_u(&c).ok()?.primitive_part()
        };
        let cand = if content.is_constant() {
            primitive
        } else {
            primitive.mul_u(&content).ok()?.primitive_part()
        };
        if a.div_integral(&cand).is_ok() && b.div_integral(&cand).is_ok() {
            return Some(cand);
        }
        if !changed {
            // Stable and still wrong: every prime so far was unlucky in the
            // same way, or the skeleton was; give the method two chances.
            stale_failures += 1;
            if stale_failures == 2 {
                return None;
            }
            h.clear();
            modulus = Integer::from(1);
            main_degree = None;
        }
    }
    None
}

/// An input mod p in the gcd's columns (column 0 the main variable): one
/// row of exponents per term, nonzero coefficients.
struct ModTerms {
    cols: usize,
    exps: Vec<u16>,
    coefs: Vec<u64>,
}

impl ModTerms {
    fn new<K: Word>(p: &Poly, vars: &[usize], f: Zp) -> ModTerms {
        let ring = p.ring();
        let mut exps = Vec::with_capacity(p.nterms() * vars.len());
        let mut coefs = Vec::with_capacity(p.nterms());
        for (m, c) in p.t::<K>() {
            let r = f.residue(c);
            if r != 0 {
                coefs.push(r);
                // Exponents are at most the ring's maximum, below 2^15.
                exps.extend(vars.iter().map(|&v| ring.exp(*m, v) as u16));
            }
        }
        ModTerms {
            cols: vars.len(),
            exps,
            coefs,
        }
    }

    fn row(&self, t: usize) -> &[u16] {
        &self.exps[t * self.cols..(t + 1) * self.cols]
    }

    fn max_exponent(&self, col: usize) -> usize {
        (0..self.coefs.len())
            .map(|t| self.row(t)[col] as usize)
            .max()
            .unwrap_or(0)
    }

    fn main_degree(&self) -> Option<usize> {
        (!self.coefs.is_empty()).then(|| self.max_exponent(0))
    }
}

/// An input prepared for the images of level `k`: its terms grouped by
/// their exponents in columns `0..k` (the main and the sparse columns),
/// each group with its main exponent and its monomial's value at `α`, each
/// member with its coefficient times the base point's value in columns
/// above `k` and its exponent in column `k`.
struct LevelInput {
    main: Vec<usize>,
    node: Vec<u64>,
    start: Vec<usize>,
    weight: Vec<u64>,
    exp_k: Vec<usize>,
    top_k: usize,
    degree: usize,
}

impl LevelInput {
    fn new(t: &ModTerms, k: usize, alpha: &[Vec<u64>], base: &[Vec<u64>], f: Zp) -> LevelInput {
        let mut idx: Vec<usize> = (0..t.coefs.len()).collect();
        idx.sort_unstable_by(|&x, &y| t.row(x)[..k].cmp(&t.row(y)[..k]));
        let mut out = LevelInput {
            main: Vec::new(),
            node: Vec::new(),
            start: Vec::new(),
            weight: Vec::with_capacity(idx.len()),
            exp_k: Vec::with_capacity(idx.len()),
            top_k: 0,
            degree: 0,
        };
        for (n, &i) in idx.iter().enumerate() {
            let row = t.row(i);
            if n == 0 || t.row(idx[n - 1])[..k] != row[..k] {
                out.start.push(n);
                out.main.push(row[0] as usize);
                out.degree = out.degree.max(row[0] as usize);
                let node = (1..k).fold(1, |v, l| f.mul(v, alpha[l][row[l] as usize]));
                out.node.push(node);
            }
            let w = (k + 1..t.cols).fold(t.coefs[i], |v, l| f.mul(v, base[l][row[l] as usize]));
            out.weight.push(w);
            let e = if k < t.cols { row[k] as usize } else { 0 };
            out.top_k = out.top_k.max(e);
            out.exp_k.push(e);
        }
        out.start.push(idx.len());
        out
    }

    /// The univariate images in the main variable at the points `α^(i+1)`
    /// (`i < npts`) of the sparse columns, `c` in column `k` and the base
    /// point above. (Not from `α^0`: that point is all ones whatever `α`,
    /// and an input's leading coefficient may vanish there.)
    fn images(&self, c: u64, npts: usize, f: Zp) -> Vec<UPoly> {
        let cp = powers(f, c, self.top_k);
        let mut value: Vec<u64> = self
            .start
            .windows(2)
            .map(|w| {
                (w[0]..w[1]).fold(0, |s, m| f.add(s, f.mul(self.weight[m], cp[self.exp_k[m]])))
            })
            .collect();
        let mut acc = vec![0u64; self.degree + 1];
        let mut out = Vec::with_capacity(npts);
        let fast = Barrett::new(f);
        for (v, &m) in value.iter_mut().zip(&self.node) {
            *v = fast.mul(*v, m);
        }
        for _ in 0..npts {
            acc.fill(0);
            // Residues below 2^31: a u64 sum of up to 2^33 of them cannot
            // overflow, so the reduction waits for the end of the point.
            for ((v, &e), &m) in value.iter_mut().zip(&self.main).zip(&self.node) {
                acc[e] += *v;
                *v = fast.mul(*v, m);
            }
            let mut u: UPoly = acc.iter().map(|&s| f.reduce(s)).collect();
            ff::trim(&mut u);
            out.push(u);
        }
        out
    }
}

/// A skeleton term: exponents in every column (zero in the columns not yet
/// interpolated) and the coefficient at the current points.
type Row = (Vec<u16>, u64);

enum Fail {
    /// The points of a level were unlucky: new points.
    Point,
    /// The skeleton is wrong (its base point was unlucky): a new base point.
    Skeleton,
}

struct ModProblem<'a> {
    f: Zp,
    a: &'a ModTerms,
    b: &'a ModTerms,
    gamma: &'a ModTerms,
    /// Degree bound of `Ĝ` per column.
    bounds: &'a [usize],
}

impl ModProblem<'_> {
    /// `Ĝ` mod p, terms with nonzero coefficients; `None` when every base
    /// point tried was unlucky.
    fn gcd(&self, rng: &mut SplitMix64) -> Option<Vec<Row>> {
        let cols = self.a.cols;
        'base: for _ in 0..BASE_ATTEMPTS {
            let base: Vec<u64> = (0..cols).map(|_| self.f.random_nonzero(rng)).collect();
            let tops: Vec<usize> = (0..cols)
                .map(|l| {
                    [self.a, self.b, self.gamma]
                        .iter()
                        .map(|t| t.max_exponent(l))
                        .max()
                        .unwrap_or(0)
                })
                .collect();
            let base_pows: Vec<Vec<u64>> = (0..cols)
                .map(|l| powers(self.f, base[l], tops[l]))
                .collect();
            // The univariate image at the base point.
            let at_base = |t: &ModTerms| {
                LevelInput::new(t, 1, &[], &base_pows, self.f).images(base[1], 1, self.f)
            };
            let Some((g, scale)) = self.image(
                &at_base(self.a)[0],
                &at_base(self.b)[0],
                &at_base(self.gamma)[0],
            ) else {
                continue;
            };
            let mut skeleton: Vec<Row> = g
                .iter()
                .enumerate()
                .filter(|(_, &c)| c != 0)
                .map(|(e, &c)| {
                    let mut row = vec![0u16; cols];
                    row[0] = e as u16;
                    (row, self.f.mul(c, scale))
                })
                .collect();
            for k in 1..cols {
                if self.bounds[k] == 0 {
                    continue;
                }
                let mut attempt = 0;
                skeleton = loop {
                    match self.level(&skeleton, k, &base, &tops, &base_pows, rng) {
                        Ok(s) => break s,
                        Err(Fail::Point) if attempt + 1 < LEVEL_ATTEMPTS => attempt += 1,
                        Err(_) => continue 'base,
                    }
                };
            }
            return Some(skeleton);
        }
        None
    }

    /// The monic univariate gcd of two images and `γ`'s value, when both
    /// images keep their degree in the main variable; `None` otherwise.
    fn image(&self, ua: &[u64], ub: &[u64], gamma: &[u64]) -> Option<(UPoly, u64)> {
        let keeps = |u: &[u64], t: &ModTerms| ff::degree(u) == t.main_degree();
        if !keeps(ua, self.a) || !keeps(ub, self.b) {
            return None;
        }
        // γ divides both leading coefficients, which do not vanish here;
        // a zero would be an unlucky point all the same.
        let scale = gamma.first().copied().filter(|&c| c != 0)?;
        Some((ff::gcd(self.f, ua, ub), scale))
    }

    /// The skeleton extended by column `k` (dense, `bounds[k] + 1` values;
    /// the base point's value is the skeleton itself).
    fn level(
        &self,
        skeleton: &[Row],
        k: usize,
        base: &[u64],
        tops: &[usize],
        base_pows: &[Vec<u64>],
        rng: &mut SplitMix64,
    ) -> Result<Vec<Row>, Fail> {
        let f = self.f;
        let d = self.bounds[k];
        // Skeleton terms grouped by main exponent.
        let mut groups: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for (s, (row, _)) in skeleton.iter().enumerate() {
            groups.entry(row[0] as usize).or_default().push(s);
        }
        let skeleton_degree = *groups.keys().last().expect("a nonzero skeleton");
        // α in the sparse columns 1..k, with distinct monomial values in
        // every group.
        let mut alpha_pows: Vec<Vec<u64>> = Vec::new();
        let mut nodes: Vec<u64> = Vec::new();
        let distinct = (0..LEVEL_ATTEMPTS).any(|_| {
            alpha_pows = (0..k)
                .map(|l| powers(f, f.random_nonzero(rng), tops[l]))
                .collect();
            nodes = skeleton
                .iter()
                .map(|(row, _)| (1..k).fold(1, |v, l| f.mul(v, alpha_pows[l][row[l] as usize])))
                .collect();
            groups.values().all(|g| {
                let mut v: Vec<u64> = g.iter().map(|&s| nodes[s]).collect();
                v.sort_unstable();
                v.windows(2).all(|w| w[0] != w[1])
            })
        });
        if !distinct {
            return Err(Fail::Point);
        }
        let largest = groups.values().map(Vec::len).max().unwrap_or(1);
        // One point more than the largest system checks the skeleton (no
        // sparse column at level 1: every point is the same).
        let npts = if k == 1 { 1 } else { largest + 1 };
        let inputs =
            [self.a, self.b, self.gamma].map(|t| LevelInput::new(t, k, &alpha_pows, base_pows, f));
        // Values of column k: the base point's, then distinct random ones.
        let mut xs = vec![base[k]];
        while xs.len() <= d {
            let c = f.random_nonzero(rng);
            if !xs.contains(&c) {
                xs.push(c);
            }
        }
        // values[j][s]: skeleton term s's coefficient at column k = xs[j].
        let mut values: Vec<Vec<u64>> = vec![skeleton.iter().map(|(_, c)| *c).collect()];
        // rhs[e group][j][i]: coefficient of x^e in the scaled image i.
        let mut rhs: BTreeMap<usize, Vec<Vec<u64>>> = BTreeMap::new();
        for &c in &xs[1..] {
            let [ia, ib, ig] = inputs.each_ref().map(|t| t.images(c, npts, f));
            let mut per_group: BTreeMap<usize, Vec<u64>> = groups
                .keys()
                .map(|&e| (e, Vec::with_capacity(npts)))
                .collect();
            for i in 0..npts {
                let (g, scale) = self.image(&ia[i], &ib[i], &ig[i]).ok_or(Fail::Point)?;
                match ff::degree(&g).unwrap_or(0).cmp(&skeleton_degree) {
                    std::cmp::Ordering::Greater => return Err(Fail::Point),
                    std::cmp::Ordering::Less => return Err(Fail::Skeleton),
                    std::cmp::Ordering::Equal => {}
                }
                for (e, &coef) in g.iter().enumerate() {
                    match per_group.get_mut(&e) {
                        Some(v) => v.push(f.mul(coef, scale)),
                        None if coef != 0 => return Err(Fail::Skeleton),
                        None => {}
                    }
                }
            }
            for (e, v) in per_group {
                rhs.entry(e).or_default().push(v);
            }
        }
        for _ in 1..xs.len() {
            values.push(vec![0; skeleton.len()]);
        }
        for (e, members) in &groups {
            let ms: Vec<u64> = members.iter().map(|&s| nodes[s]).collect();
            let per_value = &rhs[e];
            let solved = solve_transposed_vandermonde(f, &ms, per_value);
            for (j, (sol, ys)) in solved.iter().zip(per_value).enumerate() {
                // The points past this system's size check the solution:
                // terms[s] = c_s·m_s^i, one product per term and point.
                let mut terms: Vec<u64> = sol
                    .iter()
                    .zip(&ms)
                    .map(|(&cs, &m)| f.mul(cs, f.pow(m, ms.len() as u64)))
                    .collect();
                for &y in &ys[ms.len()..] {
                    let predicted = terms.iter().fold(0, |acc, &t| f.add(acc, t));
                    if predicted != y {
                        return Err(Fail::Skeleton);
                    }
                    for (t, &m) in terms.iter_mut().zip(&ms) {
                        *t = f.mul(*t, m);
                    }
                }
                // The points start at α^1: the systems' unknowns are
                // c_s·m_s, and m_s is nonzero.
                for ((&s, &bs), &m) in members.iter().zip(sol).zip(&ms) {
                    values[j + 1][s] = f.mul(bs, f.inv(m));
                }
            }
        }
        let newton = ff::NewtonBasis::new(f, &xs);
        let mut out = Vec::new();
        for (s, (row, _)) in skeleton.iter().enumerate() {
            let ys: Vec<u64> = values.iter().map(|v| v[s]).collect();
            for (e, &c) in newton.interpolate(&ys).iter().enumerate() {
                if c != 0 {
                    let mut r = row.clone();
                    r[k] = e as u16;
                    out.push((r, c));
                }
            }
        }
        if out.is_empty() {
            return Err(Fail::Skeleton);
        }
        Ok(out)
    }
}

/// The solutions `c` of `Σ_s c_s·m_s^i = y_i` (`i < m.len()`) for each
/// right-hand side `y`, the nodes `m` distinct: with `M(z) = Π (z − m_s)`
/// and `q_s = M / (z − m_s)`, `Σ_i q_{s,i} y_i = c_s·q_s(m_s)` (Zippel's
/// quadratic solver).
fn solve_transposed_vandermonde(f: Zp, m: &[u64], ys: &[Vec<u64>]) -> Vec<Vec<u64>> {
    let t = m.len();
    let mut master: UPoly = vec![1];
    for &ms in m {
        master = ff::mul(f, &master, &[f.neg(ms), 1]);
    }
    let mut out = vec![vec![0u64; t]; ys.len()];
    let mut q = vec![0u64; t];
    for (s, &ms) in m.iter().enumerate() {
        // Synthetic division of M by z − m_s.
        q[t - 1] = 1;
        for i in (1..t).rev() {
            q[i - 1] = f.add(master[i], f.mul(ms, q[i]));
        }
        let inv = f.inv(ff::eval(f, &q, ms));
        for (sol, y) in out.iter_mut().zip(ys) {
            let dot = q
                .iter()
                .zip(y)
                .fold(0, |acc, (&qi, &yi)| f.add(acc, f.mul(qi, yi)));
            sol[s] = f.mul(dot, inv);
        }
    }
    out
}
