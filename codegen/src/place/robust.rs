//! Robust multi-output (multi-input) placement: among the gains that place
//! a pole set exactly, one whose closed-loop eigenvectors are well
//! conditioned (docs/design.md, "Robust placement").
//!
//! Everything is written for the controller problem `eig(A₀ + B₀ X)`; an
//! observer enters as `(Aᵀ, Cᵀ)` and its gain comes back transposed, as in
//! [`crate::system::System::decompose`].
//!
//! * **Parametrization (exact).** For each requested pole `λ` the pairs
//!   `(v, w)` with `(A₀ − λI) v + B₀ w = 0` form an `m`-dimensional space
//!   `S_λ` (the rank of `[A₀ − λI, B₀]` is `n` for a controllable pair).
//!   Its basis `N_λ` is computed exactly over Q (reduced row echelon form).
//!   A complex pair `a ± ib` uses the real form `v = x + iy`,
//!   `w = s + it`: the kernel of `[[A₀−aI, bI, B₀, 0], [−bI, A₀−aI, 0, B₀]]`,
//!   of dimension `2m`.
//! * **Choice (f64).** A parameter vector per pole picks `v_i = N_v z_i`;
//!   the columns are chosen by coordinate ascent on `|det V|` with unit
//!   columns (the Kautsky–Nichols–Van Dooren method 0 / Tits–Yang update:
//!   each step is the exact maximizer over one real column or one pair, so
//!   `|det V|` never decreases and, bounded by Hadamard's inequality, the
//!   sweeps converge), from several starts; the iterate of smallest `κ(V)`
//!   over all starts and sweeps is kept.
//! * **Freezing (exact).** The chosen `z_i` are rounded to rationals with
//!   small denominators (continued fractions), `V = [N_v z_i]` and
//!   `W = [N_w z_i]` are formed exactly, and `X = W V⁻¹` over Q. Then
//!   `(A₀ + B₀ X) v_i = λ_i v_i` for every column, so the spectrum is
//!   exactly the requested one; the characteristic polynomial is checked
//!   exactly before the gain is returned.

use crate::algebra::splitmix::SplitMix64;
use crate::epp::PoleBlock;
use crate::linalg::q::{self, QMatrix};
use crate::linalg::scalar;
use crate::spec::Synthesis;
use crate::system::ExactSystem;
use nalgebra::{Complex, DMatrix, DVector, SymmetricEigen};
use rug::Rational;
use std::fmt;

/// Why no robust gain was computed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RobustError {
    /// A pole repeated more often than there are outputs (inputs): no gain
    /// makes the closed loop diagonalizable, so `κ(V)` is infinite for all.
    Multiplicity {
        pole: String,
        times: usize,
        m: usize,
    },
    /// `[A₀ − λI, B₀]` lost rank at a requested pole (the pair is not
    /// controllable / observable there, or `B₀` lacks full column rank).
    Kernel { pole: String, dim: usize, m: usize },
    /// No invertible eigenvector matrix survived the rounding to rationals.
    Singular,
}

impl fmt::Display for RobustError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RobustError::Multiplicity { pole, times, m } => write!(
                f,
                "robust placement needs each pole at most m = {m} times (the number of \
                 outputs/inputs: a closed-loop eigenvalue has at most m independent \
                 eigenvectors); {pole} is requested {times} times, so every gain that \
                 places it leaves a Jordan block and κ(V) is infinite"
            ),
            RobustError::Kernel { pole, dim, m } => write!(
                f,
                "at the pole {pole} the eigenvector space has dimension {dim}, not m = {m} \
                 (the pair loses rank there)"
            ),
            RobustError::Singular => write!(
                f,
                "the robust eigenvector choice stayed singular after rounding to rationals"
            ),
        }
    }
}

impl std::error::Error for RobustError {}

/// A robust gain, exact.
#[derive(Clone, Debug)]
pub struct RobustGain {
    /// The gain in the synthesis' shape (`L`, `n × m`, or `K`, `m × n`).
    pub gain: QMatrix,
    /// `κ(V)` of the chosen eigenvectors (unit complex columns), from the
    /// exact `V` rounded to f64.
    pub kappa: f64,
    /// `κ(V)` of the best start (before any sweep).
    pub start_kappa: f64,
    /// Sweeps run, over all starts.
    pub sweeps: usize,
    /// The frozen parameter vectors, one per pole block in the order of
    /// the poles: coordinates in the exact kernel basis
    /// (`crate::linalg::q::null_space` of `[A₀ − λI, B₀]`, or of the real
    /// form of a pair with `im > 0`).
    pub params: Vec<Vec<Rational>>,
}

/// κ(V) and ‖gain‖₂ of a closed loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conditioning {
    /// `None` when the closed loop is not diagonalizable (a repeated pole
    /// with fewer independent eigenvectors than its multiplicity).
    pub kappa: Option<f64>,
    /// Spectral norm of the gain.
    pub gain_norm: f64,
}

/// One requested pole of the parametrization: a real pole or a pair.
struct Block {
    pair: bool,
    /// Exact kernel basis, columns `[v; w]` (real) or `[x; y; s; t]` (pair).
    basis: Vec<Vec<Rational>>,
    /// Orthonormal f64 basis of the `v` part (`n × m`) or of `[x; y]`
    /// (`2n × 2m`), and `R` with `N_v = Q R` (coordinates `z = R⁻¹ c`).
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    /// Which copy of a repeated pole this is (0 for the first).
    copy: usize,
    /// `λ` (f64) for the starts: `(re, im)`.
    re: f64,
    im: f64,
}

/// The controller-form pair `(A₀, B₀)`.
fn controller_form(sys: &ExactSystem) -> (QMatrix, QMatrix) {
    match sys.synthesis {
        Synthesis::Controller => (sys.a.clone(), sys.io.clone()),
        Synthesis::Observer => (q::transpose(&sys.a), q::transpose(&sys.io)),
    }
}

fn pole_text(p: &PoleBlock<Rational>) -> String {
    match p {
        PoleBlock::Real(r) => scalar::exact_decimal(r),
        PoleBlock::Pair { re, im } => format!(
            "{} ± {}i",
            scalar::exact_decimal(re),
            scalar::exact_decimal(&Rational::from(im.abs_ref()))
        ),
    }
}

fn same_pole(a: &PoleBlock<Rational>, b: &PoleBlock<Rational>) -> bool {
    match (a, b) {
        (PoleBlock::Real(x), PoleBlock::Real(y)) => x == y,
        (PoleBlock::Pair { re: a, im: b }, PoleBlock::Pair { re: c, im: d }) => {
            a == c && Rational::from(b.abs_ref()) == Rational::from(d.abs_ref())
        }
        _ => false,
    }
}

/// The largest multiplicity of a pole in `poles`, with the pole.
fn worst_multiplicity(poles: &[PoleBlock<Rational>]) -> Option<(String, usize)> {
    let mut worst: Option<(String, usize)> = None;
    for (i, p) in poles.iter().enumerate() {
        let times = poles.iter().filter(|o| same_pole(p, o)).count();
        let first = poles.iter().position(|o| same_pole(p, o)) == Some(i);
        if first && worst.as_ref().is_none_or(|(_, t)| times > *t) {
            worst = Some((pole_text(p), times));
        }
    }
    worst
}

fn f64_of(rows: &[Vec<Rational>], range: std::ops::Range<usize>) -> DMatrix<f64> {
    // `rows` are basis vectors (columns of the result), `range` the entries.
    let len = range.len();
    DMatrix::from_fn(len, rows.len(), |i, j| {
        scalar::to_f64_nearest(&rows[j][range.start + i])
    })
}

fn blocks(
    a0: &QMatrix,
    b0: &QMatrix,
    poles: &[PoleBlock<Rational>],
) -> Result<Vec<Block>, RobustError> {
    let n = a0.len();
    let m = b0.first().map_or(0, Vec::len);
    let mut out = Vec::with_capacity(poles.len());
    for (i, p) in poles.iter().enumerate() {
        let copy = poles[..i].iter().filter(|o| same_pole(p, o)).count();
        let zero = Rational::new;
        let (pair, basis, re, im) = match p {
            PoleBlock::Real(l) => {
                let mat: QMatrix = (0..n)
                    .map(|r| {
                        let mut row: Vec<Rational> = a0[r].clone();
                        row[r] -= l;
                        row.extend(b0[r].iter().cloned());
                        row
                    })
                    .collect();
                (false, q::null_space(&mat), scalar::to_f64_nearest(l), 0.0)
            }
            PoleBlock::Pair { re, im } => {
                let b = Rational::from(im.abs_ref());
                let mut mat: QMatrix = Vec::with_capacity(2 * n);
                for half in 0..2 {
                    for r in 0..n {
                        let mut row = vec![zero(); 2 * n + 2 * m];
                        for c in 0..n {
                            row[half * n + c] = a0[r][c].clone();
                        }
                        row[half * n + r] -= re;
                        // First half: + b y; second half: − b x.
                        if half == 0 {
                            row[n + r] += &b;
                        } else {
                            row[r] -= &b;
                        }
                        for c in 0..m {
                            row[2 * n + half * m + c] = b0[r][c].clone();
                        }
                        mat.push(row);
                    }
                }
                (
                    true,
                    q::null_space(&mat),
                    scalar::to_f64_nearest(re),
                    scalar::to_f64_nearest(&b),
                )
            }
        };
        let want = if pair { 2 * m } else { m };
        if basis.len() != want {
            return Err(RobustError::Kernel {
                pole: pole_text(p),
                dim: if pair { basis.len() / 2 } else { basis.len() },
                m,
            });
        }
        let nv = f64_of(&basis, 0..if pair { 2 * n } else { n });
        let qr = nv.qr();
        out.push(Block {
            pair,
            basis,
            q: qr.q(),
            r: qr.r(),
            copy,
            re,
            im,
        });
    }
    Ok(out)
}

/// Columns of `V` (real form) for coefficient vectors `c` (unit, in the
/// orthonormal bases): a real pole gives `v`, a pair `x, y`.
fn assemble(blocks: &[Block], cs: &[DVector<f64>], n: usize) -> DMatrix<f64> {
    let mut v = DMatrix::zeros(n, n);
    let mut col = 0;
    for (b, c) in blocks.iter().zip(cs) {
        let u = &b.q * c;
        if b.pair {
            for i in 0..n {
                v[(i, col)] = u[i];
                v[(i, col + 1)] = u[n + i];
            }
            col += 2;
        } else {
            for i in 0..n {
                v[(i, col)] = u[i];
            }
            col += 1;
        }
    }
    v
}

/// κ(V) of the complex eigenvector matrix with unit columns, from the real
/// form (a pair's columns `x, y` with `|x|² + |y|² = 1`): the complex
/// columns `x ± iy` are the real ones times `√2` times a unitary matrix.
fn kappa_of_real_form(blocks: &[Block], v: &DMatrix<f64>) -> f64 {
    let mut scaled = v.clone();
    let mut col = 0;
    for b in blocks {
        let w = if b.pair { 2 } else { 1 };
        let norm: f64 = (col..col + w)
            .map(|j| scaled.column(j).norm_squared())
            .sum::<f64>()
            .sqrt();
        let f = if b.pair {
            std::f64::consts::SQRT_2
        } else {
            1.0
        } / norm;
        for j in col..col + w {
            let c = scaled.column(j) * f;
            scaled.set_column(j, &c);
        }
        col += w;
    }
    cond(&scaled)
}

fn cond(m: &DMatrix<f64>) -> f64 {
    let s = m.clone().singular_values();
    let (max, min) = (s.max(), s.min());
    if min > 0.0 && min.is_finite() {
        max / min
    } else {
        f64::INFINITY
    }
}

/// An orthonormal basis (`n × k`) of the orthogonal complement of the
/// columns of `others` (`n × (n − k)`).
fn complement(others: &DMatrix<f64>, k: usize) -> DMatrix<f64> {
    let n = others.nrows();
    let mut p = DMatrix::<f64>::identity(n, n);
    if others.ncols() > 0 {
        let qo = others.clone().qr().q();
        p -= &qo * qo.transpose();
    }
    let eig = SymmetricEigen::new(p);
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&a, &b| {
        eig.eigenvalues[b]
            .total_cmp(&eig.eigenvalues[a])
            .then(a.cmp(&b))
    });
    DMatrix::from_fn(n, k, |i, j| eig.eigenvectors[(i, idx[j])])
}

/// One sweep of the `|det V|` ascent over every block, in place.
fn sweep(blocks: &[Block], cs: &mut [DVector<f64>], n: usize) {
    let mut col = 0;
    for (bi, b) in blocks.iter().enumerate() {
        let w = if b.pair { 2 } else { 1 };
        let v = assemble(blocks, cs, n);
        let others = DMatrix::from_fn(n, n - w, |i, j| {
            let jj = if j < col { j } else { j + w };
            v[(i, jj)]
        });
        let qc = complement(&others, w);
        let next = if b.pair {
            // det ∝ xᵀ (q₁q₂ᵀ − q₂q₁ᵀ) y with [x; y] = Q c: maximize the
            // quadratic form |cᵀ G c| over unit c (its top |eigenvalue|).
            let (q1, q2) = (qc.column(0), qc.column(1));
            let rx = b.q.rows(0, n);
            let ry = b.q.rows(n, n);
            let skew = q1 * q2.transpose() - q2 * q1.transpose();
            let g = rx.transpose() * skew * ry;
            let gs = (&g + g.transpose()) * 0.5;
            let eig = SymmetricEigen::new(gs);
            let mut best = 0;
            for i in 1..eig.eigenvalues.len() {
                if eig.eigenvalues[i].abs() > eig.eigenvalues[best].abs() {
                    best = i;
                }
            }
            eig.eigenvectors.column(best).into_owned()
        } else {
            // det ∝ qᵀ v: v along the projection of q onto the space.
            b.q.transpose() * qc.column(0)
        };
        let norm = next.norm();
        if norm > 1e-300 && next.iter().all(|x| x.is_finite()) {
            cs[bi] = next / norm;
        }
        col += w;
    }
}

fn abs_det(v: &DMatrix<f64>) -> f64 {
    v.clone().determinant().abs()
}

/// Eigenvectors of an f64 closed loop `a_cl` (controller form) at the
/// blocks' poles, as starting coefficients: the right singular vectors of
/// the smallest singular values of `a_cl − λI` (the k-th copy of a repeated
/// pole takes the k-th smallest), projected onto each block's space.
fn start_from_closed_loop(blocks: &[Block], a_cl: &DMatrix<f64>) -> Vec<DVector<f64>> {
    let n = a_cl.nrows();
    blocks
        .iter()
        .map(|b| {
            let target: DVector<f64> = if b.pair {
                let mut m = DMatrix::zeros(2 * n, 2 * n);
                for i in 0..n {
                    for j in 0..n {
                        m[(i, j)] = a_cl[(i, j)];
                        m[(n + i, n + j)] = a_cl[(i, j)];
                    }
                    m[(i, i)] -= b.re;
                    m[(n + i, n + i)] -= b.re;
                    m[(i, n + i)] = b.im;
                    m[(n + i, i)] = -b.im;
                }
                smallest_right_singular(&m, 2 * b.copy)
            } else {
                let mut m = a_cl.clone();
                for i in 0..n {
                    m[(i, i)] -= b.re;
                }
                smallest_right_singular(&m, b.copy)
            };
            let c = b.q.transpose() * target;
            let norm = c.norm();
            if norm > 1e-300 {
                c / norm
            } else {
                unit(b.q.ncols(), b.copy)
            }
        })
        .collect()
}

fn smallest_right_singular(m: &DMatrix<f64>, k: usize) -> DVector<f64> {
    let svd = m.clone().svd(false, true);
    let vt = svd.v_t.expect("requested v_t");
    let s = &svd.singular_values;
    let mut idx: Vec<usize> = (0..s.len()).collect();
    idx.sort_by(|&a, &b| s[a].total_cmp(&s[b]).then(a.cmp(&b)));
    let j = idx[k.min(idx.len() - 1)];
    vt.row(j).transpose()
}

fn unit(len: usize, k: usize) -> DVector<f64> {
    let mut c = DVector::zeros(len);
    c[k % len] = 1.0;
    c
}

/// The best rational approximation by continued fractions with
/// `|x − p/q| ≤ tol`.
fn rationalize(x: f64, tol: f64) -> Rational {
    if !x.is_finite() {
        return Rational::new();
    }
    let target = Rational::from_f64(x).unwrap_or_default();
    let (mut h0, mut h1) = (rug::Integer::from(0), rug::Integer::from(1));
    let (mut k0, mut k1) = (rug::Integer::from(1), rug::Integer::from(0));
    let mut rest = target.clone();
    for _ in 0..64 {
        let a = rest.clone().floor().numer().clone();
        let h2 = rug::Integer::from(&a * &h1) + &h0;
        let k2 = rug::Integer::from(&a * &k1) + &k0;
        let approx = Rational::from((h2.clone(), k2.clone()));
        (h0, h1, k0, k1) = (h1, h2, k1, k2);
        if Rational::from(&approx - &target).abs().to_f64() <= tol {
            return approx;
        }
        let frac = &rest - Rational::from(&a);
        if frac == 0 {
            return approx;
        }
        rest = Rational::from(1) / frac;
    }
    target
}

/// Solves `x M = W` exactly (`M` square, invertible): `None` when singular.
fn solve_right(w: &QMatrix, m: &QMatrix) -> Option<QMatrix> {
    // x M = W  ⇔  Mᵀ xᵀ = Wᵀ: Gauss–Jordan on [Mᵀ | Wᵀ].
    let n = m.len();
    let mt = q::transpose(m);
    let wt = q::transpose(w);
    let k = wt.first().map_or(0, Vec::len);
    let mut aug: QMatrix = mt
        .into_iter()
        .zip(wt)
        .map(|(mut r, x)| {
            r.extend(x);
            r
        })
        .collect();
    for c in 0..n {
        let p = (c..n).find(|&i| aug[i][c] != 0)?;
        aug.swap(c, p);
        let inv = Rational::from(1) / aug[c][c].clone();
        for x in aug[c].iter_mut() {
            *x *= &inv;
        }
        let pivot = aug[c].clone();
        for (i, row) in aug.iter_mut().enumerate() {
            if i != c && row[c] != 0 {
                let f = row[c].clone();
                for (x, p) in row.iter_mut().zip(&pivot) {
                    *x -= Rational::from(&f * p);
                }
            }
        }
    }
    let xt: QMatrix = aug.into_iter().map(|r| r[n..n + k].to_vec()).collect();
    Some(q::transpose(&xt))
}

/// Number of seeded random starts beside the closed loop's and the
/// first-basis-vector one.
const RANDOM_STARTS: usize = 6;
/// Sweeps per start at most; a start also stops when a sweep raises
/// `|det V|` by less than a relative 1e-12 (converged to round-off).
const MAX_SWEEPS: usize = 200;

/// The robust gain for `poles` (`Real` or `Pair` blocks, exact), starting
/// also from the closed loop of `start` (a gain in the synthesis' shape,
/// e.g. the decomposition's), when given.
pub fn robust_gain(
    sys: &ExactSystem,
    poles: &[PoleBlock<Rational>],
    start: Option<&DMatrix<f64>>,
) -> Result<RobustGain, RobustError> {
    let (a0, b0) = controller_form(sys);
    let n = a0.len();
    let m = b0.first().map_or(0, Vec::len);
    if let Some((pole, times)) = worst_multiplicity(poles) {
        if times > m {
            return Err(RobustError::Multiplicity { pole, times, m });
        }
    }
    let blocks = blocks(&a0, &b0, poles)?;

    let mut starts: Vec<Vec<DVector<f64>>> = Vec::new();
    if let Some(g) = start {
        let x = match sys.synthesis {
            Synthesis::Controller => g.clone(),
            Synthesis::Observer => g.transpose(),
        };
        let a_cl = q::to_f64(&a0) + q::to_f64(&b0) * x;
        starts.push(start_from_closed_loop(&blocks, &a_cl));
    }
    starts.push(blocks.iter().map(|b| unit(b.q.ncols(), b.copy)).collect());
    let mut rng = SplitMix64(0x5eed_0032);
    for _ in 0..RANDOM_STARTS {
        starts.push(
            blocks
                .iter()
                .map(|b| {
                    let c = DVector::from_fn(b.q.ncols(), |_, _| rng.unit_f64() - 0.5);
                    let norm = c.norm();
                    c / norm
                })
                .collect(),
        );
    }

    let mut best: Option<(f64, Vec<DVector<f64>>)> = None;
    let mut start_kappa = f64::INFINITY;
    let mut sweeps = 0;
    for mut cs in starts {
        let v = assemble(&blocks, &cs, n);
        let k0 = kappa_of_real_form(&blocks, &v);
        start_kappa = start_kappa.min(k0);
        let mut consider = |k: f64, cs: &[DVector<f64>]| {
            if k.is_finite() && best.as_ref().is_none_or(|(b, _)| k < *b) {
                best = Some((k, cs.to_vec()));
            }
        };
        consider(k0, &cs);
        let mut det = abs_det(&v);
        for _ in 0..MAX_SWEEPS {
            sweep(&blocks, &mut cs, n);
            sweeps += 1;
            let v = assemble(&blocks, &cs, n);
            consider(kappa_of_real_form(&blocks, &v), &cs);
            let next = abs_det(&v);
            let converged = next <= det * (1.0 + 1e-12);
            det = det.max(next);
            if converged {
                break;
            }
        }
    }
    let (best_kappa, cs) = best.ok_or(RobustError::Singular)?;

    // Freeze: coordinates in the exact bases, scaled to a largest entry of
    // 1 (a column's scale does not change the gain), rounded to rationals.
    // The coarsest rounding that keeps κ(V) within 1% of the f64 choice:
    // smaller denominators give smaller closed-form gains in `derive`.
    let tolerances = [1e-4, 1e-6, 1e-9, 1e-13, 0.0];
    for (attempt, tol) in tolerances.into_iter().enumerate() {
        let last = attempt + 1 == tolerances.len();
        let mut params = Vec::with_capacity(blocks.len());
        let mut v: QMatrix = vec![Vec::with_capacity(n); n];
        let mut w: QMatrix = vec![Vec::with_capacity(n); m];
        for (b, c) in blocks.iter().zip(&cs) {
            let z = b.r.clone().try_inverse().map(|ri| ri * c);
            let Some(z) = z else {
                return Err(RobustError::Singular);
            };
            let scale = z.amax();
            let zq: Vec<Rational> = z.iter().map(|x| rationalize(x / scale, tol)).collect();
            let combine = |entry: usize| -> Rational {
                let mut s = Rational::new();
                for (vec, zi) in b.basis.iter().zip(&zq) {
                    s += Rational::from(&vec[entry] * zi);
                }
                s
            };
            let parts: &[(usize, usize)] = if b.pair {
                &[(0, 2 * n), (n, 2 * n + m)]
            } else {
                &[(0, n)]
            };
            for &(vo, wo) in parts {
                for (i, row) in v.iter_mut().enumerate() {
                    row.push(combine(vo + i));
                }
                for (i, row) in w.iter_mut().enumerate() {
                    row.push(combine(wo + i));
                }
            }
            params.push(zq);
        }
        let Some(x) = solve_right(&w, &v) else {
            continue;
        };
        // The exact check: A₀ + B₀ X has exactly the requested spectrum.
        let closed = q::add(&a0, &q::mul(&b0, &x));
        if q::charpoly(&closed) != super::charpoly_of(poles) {
            continue;
        }
        let kappa = kappa_of_real_form(&blocks, &q::to_f64(&v));
        let close = kappa <= 1.01 * best_kappa;
        if !last && !close {
            continue;
        }
        let gain = match sys.synthesis {
            Synthesis::Controller => x,
            Synthesis::Observer => q::transpose(&x),
        };
        return Ok(RobustGain {
            gain,
            kappa,
            start_kappa,
            sweeps,
            params,
        });
    }
    Err(RobustError::Singular)
}

/// κ(V) (unit complex eigenvector columns; a repeated pole's eigenspace
/// by an orthonormal basis) and ‖gain‖₂ of the closed loop of an f64 gain
/// in the synthesis' shape, at the requested `poles`. `V` is the
/// eigenvector matrix of the controller form `A + B K`, for an observer of
/// its dual `Aᵀ + Cᵀ Lᵀ` (SciPy's `place_poles` reports the same).
pub fn conditioning(
    sys: &ExactSystem,
    gain: &DMatrix<f64>,
    poles: &[PoleBlock<Rational>],
) -> Conditioning {
    let gain_norm = gain.clone().singular_values().max();
    let n = sys.n();
    let m = sys.m();
    // The controller form: for an observer the dual closed loop
    // Aᵀ + Cᵀ Lᵀ (whose eigenvectors are the left eigenvectors of A + L C),
    // the problem the robust choice and SciPy's `place_poles` solve.
    let a_cl: DMatrix<f64> = {
        let (a0, b0) = controller_form(sys);
        let x = match sys.synthesis {
            Synthesis::Observer => gain.transpose(),
            Synthesis::Controller => gain.clone(),
        };
        q::to_f64(&a0) + q::to_f64(&b0) * x
    };
    let scale = a_cl.norm().max(1.0);
    let ac: DMatrix<Complex<f64>> = a_cl.map(|x| Complex::new(x, 0.0));
    let mut cols: Vec<DVector<Complex<f64>>> = Vec::with_capacity(n);
    let mut done: Vec<&PoleBlock<Rational>> = Vec::new();
    for p in poles {
        if done.iter().any(|o| same_pole(p, o)) {
            continue;
        }
        done.push(p);
        let times = poles.iter().filter(|o| same_pole(p, o)).count();
        if times > m {
            return Conditioning {
                kappa: None,
                gain_norm,
            };
        }
        let lambdas: Vec<Complex<f64>> = match p {
            PoleBlock::Real(r) => vec![Complex::new(scalar::to_f64_nearest(r), 0.0)],
            PoleBlock::Pair { re, im } => {
                let (re, im) = (scalar::to_f64_nearest(re), scalar::to_f64_nearest(im).abs());
                vec![Complex::new(re, im), Complex::new(re, -im)]
            }
        };
        for l in lambdas {
            let mut shifted = ac.clone();
            for i in 0..n {
                shifted[(i, i)] -= l;
            }
            let svd = shifted.svd(false, true);
            let vt = svd.v_t.expect("requested v_t");
            let s = &svd.singular_values;
            let mut idx: Vec<usize> = (0..s.len()).collect();
            idx.sort_by(|&a, &b| s[a].total_cmp(&s[b]).then(a.cmp(&b)));
            // A diagonalizable eigenvalue of multiplicity k has k singular
            // values of `A_cl − λI` at round-off level; a Jordan block
            // leaves some of them of the size of the matrix.
            if s[idx[times - 1]] > 1e-6 * scale {
                return Conditioning {
                    kappa: None,
                    gain_norm,
                };
            }
            for &j in &idx[..times] {
                cols.push(vt.row(j).adjoint());
            }
        }
    }
    if cols.len() != n {
        return Conditioning {
            kappa: None,
            gain_norm,
        };
    }
    let v = DMatrix::from_columns(&cols);
    let s = v.singular_values();
    let kappa = if s.min() > 0.0 {
        Some(s.max() / s.min())
    } else {
        None
    };
    Conditioning { kappa, gain_norm }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(s: &str) -> Rational {
        crate::spec::parse_constant(s).unwrap()
    }

    #[test]
    fn continued_fractions_stop_at_the_tolerance() {
        // 1/3 in f64 is not 1/3; the first convergent within 1e-9 is.
        assert_eq!(rationalize(1.0 / 3.0, 1e-9), q("1/3"));
        // π's convergents 22/7, 333/106, 355/113 are 1.3e-3, 8.3e-5 and
        // 2.7e-7 off: the first within the tolerance is taken.
        assert_eq!(rationalize(std::f64::consts::PI, 1e-4), q("333/106"));
        assert_eq!(rationalize(std::f64::consts::PI, 1e-6), q("355/113"));
        // Tolerance 0: the f64 value itself, exactly.
        let x = 0.1f64;
        assert_eq!(rationalize(x, 0.0), Rational::from_f64(x).unwrap());
    }

    #[test]
    fn right_division_is_exact() {
        let m = vec![vec![q("2"), q("1")], vec![q("1"), q("1")]];
        let w = vec![vec![q("1"), q("0")]];
        let x = solve_right(&w, &m).unwrap();
        assert_eq!(q::mul(&x, &m), w);
        let singular = vec![vec![q("1"), q("2")], vec![q("2"), q("4")]];
        assert!(solve_right(&w, &singular).is_none());
    }

    fn double_chain() -> ExactSystem {
        // Two decoupled double integrators (h = 1/2), two inputs.
        let z = || q("0");
        let one = || q("1");
        ExactSystem {
            synthesis: Synthesis::Controller,
            a: vec![
                vec![one(), q("1/2"), z(), z()],
                vec![z(), one(), z(), z()],
                vec![z(), z(), one(), q("1/2")],
                vec![z(), z(), z(), one()],
            ],
            io: vec![
                vec![q("1/8"), z()],
                vec![q("1/2"), z()],
                vec![z(), q("1/8")],
                vec![z(), q("1/2")],
            ],
        }
    }

    #[test]
    fn places_exactly_and_refuses_more_than_m_repeats() {
        let sys = double_chain();
        let poles = vec![
            PoleBlock::Pair {
                re: q("1/2"),
                im: q("1/4"),
            },
            PoleBlock::Real(q("1/3")),
            PoleBlock::Real(q("1/3")),
        ];
        let r = robust_gain(&sys, &poles, None).unwrap();
        let closed = sys.closed_loop(&r.gain);
        assert_eq!(q::charpoly(&closed), crate::place::charpoly_of(&poles));
        // A pole twice with m = 2: the closed loop is diagonalizable.
        assert!(conditioning(&sys, &q::to_f64(&r.gain), &poles)
            .kappa
            .is_some());
        // Distinct poles: the measure on the f64 gain agrees with the one
        // of the exact V (1e-6 relative: one rounding of the gain to f64,
        // κ < 1e3, unit eigenvectors unique up to phase).
        let distinct = vec![
            PoleBlock::Pair {
                re: q("1/2"),
                im: q("1/4"),
            },
            PoleBlock::Real(q("1/3")),
            PoleBlock::Real(q("-1/5")),
        ];
        let r = robust_gain(&sys, &distinct, None).unwrap();
        assert_eq!(
            q::charpoly(&sys.closed_loop(&r.gain)),
            crate::place::charpoly_of(&distinct)
        );
        let k = conditioning(&sys, &q::to_f64(&r.gain), &distinct)
            .kappa
            .unwrap();
        assert!((k - r.kappa).abs() <= 1e-6 * k, "{k} vs {}", r.kappa);
        let thrice = vec![PoleBlock::Real(q("0")); 3]
            .into_iter()
            .chain([PoleBlock::Real(q("1/2"))])
            .collect::<Vec<_>>();
        match robust_gain(&sys, &thrice, None) {
            Err(RobustError::Multiplicity { times: 3, m: 2, .. }) => {}
            other => panic!("{other:?}"),
        }
    }
}
