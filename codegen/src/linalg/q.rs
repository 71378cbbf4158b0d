//! Dense matrices over Q (`rug::Rational`), for exact work at numeric
//! parameter values: the rank of the Kalman matrix (no tolerance needed), the
//! characteristic polynomial of `A + L C` with the f64 gain taken exactly,
//! the covariance recursions of `tune` and `simulate`.

use nalgebra::DMatrix;
use rug::Rational;

/// A dense row-major matrix over Q.
pub type QMatrix = Vec<Vec<Rational>>;

/// `a` rounded to f64, each entry to the nearest.
pub fn to_f64(a: &QMatrix) -> DMatrix<f64> {
    let rows = a.len();
    let cols = a.first().map_or(0, Vec::len);
    DMatrix::from_fn(rows, cols, |i, j| super::scalar::to_f64_nearest(&a[i][j]))
}

/// `a · b`.
pub fn mul(a: &QMatrix, b: &QMatrix) -> QMatrix {
    let inner = b.len();
    let cols = b.first().map_or(0, Vec::len);
    a.iter()
        .map(|row| {
            (0..cols)
                .map(|j| {
                    let mut s = Rational::new();
                    for (k, x) in row.iter().enumerate().take(inner) {
                        if *x != 0 && b[k][j] != 0 {
                            s += Rational::from(x * &b[k][j]);
                        }
                    }
                    s
                })
                .collect()
        })
        .collect()
}

/// `a + b` (same shapes).
pub fn add(a: &QMatrix, b: &QMatrix) -> QMatrix {
    a.iter()
        .zip(b)
        .map(|(ra, rb)| {
            ra.iter()
                .zip(rb)
                .map(|(x, y)| Rational::from(x + y))
                .collect()
        })
        .collect()
}

/// The transpose.
pub fn transpose(a: &QMatrix) -> QMatrix {
    let cols = a.first().map_or(0, Vec::len);
    (0..cols)
        .map(|j| a.iter().map(|row| row[j].clone()).collect())
        .collect()
}

/// The exact rank (Gaussian elimination over Q).
pub fn rank(a: &QMatrix) -> usize {
    let mut m = a.clone();
    let rows = m.len();
    let cols = m.first().map_or(0, Vec::len);
    let mut r = 0;
    for c in 0..cols {
        let Some(p) = (r..rows).find(|&i| m[i][c] != 0) else {
            continue;
        };
        m.swap(r, p);
        let pivot = m[r][c].clone();
        for i in r + 1..rows {
            if m[i][c] != 0 {
                let f = Rational::from(&m[i][c] / &pivot);
                let (top, bottom) = m.split_at_mut(i);
                for (x, y) in bottom[0][c..cols].iter_mut().zip(&top[r][c..cols]) {
                    *x -= Rational::from(&f * y);
                }
            }
        }
        r += 1;
        if r == rows {
            break;
        }
    }
    r
}

/// Coefficients `[c_0, …, c_{n−1}]` of the monic characteristic polynomial
/// `det(zI − a) = zⁿ + c_{n−1} zⁿ⁻¹ + … + c_0`, by Faddeev–LeVerrier (exact
/// over Q: the divisions by `k` are exact rational divisions).
pub fn charpoly(a: &QMatrix) -> Vec<Rational> {
    let n = a.len();
    let mut c = vec![Rational::new(); n + 1];
    c[n] = Rational::from(1);
    let mut m: QMatrix = vec![vec![Rational::new(); n]; n];
    for k in 1..=n {
        // M_k = A M_{k−1} + c_{n−k+1} I
        let mut next = mul(a, &m);
        for (i, row) in next.iter_mut().enumerate() {
            row[i] += &c[n - k + 1];
        }
        m = next;
        let am = mul(a, &m);
        let mut tr = Rational::new();
        for (i, row) in am.iter().enumerate() {
            tr += &row[i];
        }
        c[n - k] = -tr / Rational::from(k as u32);
    }
    c.truncate(n);
    c
}

/// Coefficients `[c_0, …, c_{d−1}]` of the monic polynomial with the given
/// roots; `pairs` are conjugate pairs `re ± i·im`.
pub fn poly_from_roots(reals: &[Rational], pairs: &[(Rational, Rational)]) -> Vec<Rational> {
    // Ascending coefficients, leading 1 kept at the end while multiplying.
    let mut p = vec![Rational::from(1)];
    let mul_by = |p: &Vec<Rational>, f: &[Rational]| -> Vec<Rational> {
        let mut out = vec![Rational::new(); p.len() + f.len() - 1];
        for (i, x) in p.iter().enumerate() {
            for (j, y) in f.iter().enumerate() {
                out[i + j] += Rational::from(x * y);
            }
        }
        out
    };
    for r in reals {
        p = mul_by(&p, &[Rational::from(-r), Rational::from(1)]);
    }
    for (re, im) in pairs {
        let c0 = Rational::from(re * re) + Rational::from(im * im);
        let c1 = Rational::from(-2) * re;
        p = mul_by(&p, &[c0, c1, Rational::from(1)]);
    }
    p.pop();
    p
}

/// A basis of the null space {v : a v = 0} of an r×c matrix, exact:
/// reduced row echelon form, one basis vector per free column (1 there,
/// 0 in the other free columns).
pub fn null_space(a: &QMatrix) -> Vec<Vec<Rational>> {
    let cols = a.first().map_or(0, Vec::len);
    let mut m: QMatrix = a.to_vec();
    let mut pivots: Vec<usize> = Vec::new();
    let mut row = 0;
    for col in 0..cols {
        let Some(p) = (row..m.len()).find(|&i| m[i][col] != 0) else {
            continue;
        };
        m.swap(row, p);
        let inv = Rational::from(1) / m[row][col].clone();
        for x in m[row].iter_mut() {
            *x *= &inv;
        }
        for i in 0..m.len() {
            if i != row && m[i][col] != 0 {
                let f = m[i][col].clone();
                let pivot_row = m[row].clone();
                for (x, p) in m[i].iter_mut().zip(&pivot_row) {
                    *x -= Rational::from(&f * p);
                }
            }
        }
        pivots.push(col);
        row += 1;
        if row == m.len() {
            break;
        }
    }
    (0..cols)
        .filter(|c| !pivots.contains(c))
        .map(|free| {
            let mut v = vec![Rational::new(); cols];
            v[free] = Rational::from(1);
            for (r, &pc) in pivots.iter().enumerate() {
                v[pc] = -m[r][free].clone();
            }
            v
        })
        .collect()
}

/// The exact solution of `P = F P Fᵀ + Q`, or `None` when `I − F ⊗ F` is
/// singular or the solution is not a covariance (F not stable). Unknowns:
/// the n(n+1)/2 entries of the symmetric P.
pub fn lyapunov(f: &QMatrix, q: &QMatrix) -> Option<QMatrix> {
    let n = f.len();
    // Index the upper triangle.
    let idx = |i: usize, j: usize| {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        i * n - i * (i + 1) / 2 + j
    };
    let size = n * (n + 1) / 2;
    // Row for equation (i, j), i ≤ j: P_ij − Σ_{k,l} F_ik F_jl P_kl = Q_ij.
    let mut m: Vec<Vec<Rational>> = vec![vec![Rational::new(); size + 1]; size];
    for i in 0..n {
        for j in i..n {
            let r = idx(i, j);
            m[r][r] += 1u32;
            for k in 0..n {
                if f[i][k] == 0 {
                    continue;
                }
                for l in 0..n {
                    if f[j][l] == 0 {
                        continue;
                    }
                    m[r][idx(k, l)] -= Rational::from(&f[i][k] * &f[j][l]);
                }
            }
            m[r][size] = q[i][j].clone();
        }
    }
    let sol = solve(m)?;
    let p: QMatrix = (0..n)
        .map(|i| (0..n).map(|j| sol[idx(i, j)].clone()).collect())
        .collect();
    // Check exactly, and that P is a covariance (diagonal ≥ 0).
    let fp = mul(&mul(f, &p), &transpose(f));
    let back = add(&fp, q);
    if back != p || (0..n).any(|i| p[i][i] < 0) {
        return None;
    }
    // A stable F gives a positive semidefinite P; an unstable one can still
    // solve the equation, with an indefinite P. Cholesky-like check in f64
    // is enough to tell (the entries are exact; their sign pattern decides).
    let pf: DMatrix<f64> = to_f64(&p);
    if pf
        .symmetric_eigenvalues()
        .iter()
        .any(|&e| e < -1e-9 * pf.norm())
    {
        return None;
    }
    Some(p)
}

/// Gauss–Jordan elimination over Q on an augmented matrix.
fn solve(mut m: Vec<Vec<Rational>>) -> Option<Vec<Rational>> {
    let size = m.len();
    for col in 0..size {
        let pivot = (col..size).find(|&r| m[r][col] != 0)?;
        m.swap(col, pivot);
        let inv = Rational::from(1) / m[col][col].clone();
        for x in m[col].iter_mut().skip(col) {
            *x *= &inv;
        }
        let pivot_row = m[col].clone();
        for (r, row) in m.iter_mut().enumerate() {
            if r == col || row[col] == 0 {
                continue;
            }
            let factor = row[col].clone();
            for (x, p) in row.iter_mut().zip(&pivot_row).skip(col) {
                if *p != 0 {
                    *x -= Rational::from(&factor * p);
                }
            }
        }
    }
    Some(m.into_iter().map(|row| row[size].clone()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(n: i64) -> Rational {
        Rational::from(n)
    }

    #[test]
    fn charpoly_of_companion_matrix() {
        // Companion matrix of z^3 - 2z^2 + 3z - 5.
        let a = vec![
            vec![q(0), q(0), q(5)],
            vec![q(1), q(0), q(-3)],
            vec![q(0), q(1), q(2)],
        ];
        assert_eq!(charpoly(&a), vec![q(-5), q(3), q(-2)]);
    }

    #[test]
    fn roots_to_coefficients() {
        // (z - 1)(z - 2)(z^2 - 2z + 5)
        let c = poly_from_roots(&[q(1), q(2)], &[(q(1), q(2))]);
        assert_eq!(c, vec![q(10), q(-19), q(13), q(-5)]);
    }

    #[test]
    fn exact_rank() {
        let a = vec![vec![q(1), q(2)], vec![q(2), q(4)], vec![q(0), q(0)]];
        assert_eq!(rank(&a), 1);
        assert_eq!(rank(&transpose(&a)), 1);
        let i = vec![vec![q(1), q(0)], vec![q(0), q(1)]];
        assert_eq!(rank(&add(&i, &i)), 2);
    }
}
