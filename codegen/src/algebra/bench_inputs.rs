//! The benchmark inputs, generated deterministically, shared by the
//! criterion benches (`codegen/benches/engine.rs`), the exporter/timer
//! (`codegen/examples/engine_bench.rs`) and, through the exported text file,
//! the SymPy comparison (`bench/sympy_compare.py`).
//!
//! Text format, one case per block:
//! ```text
//! case <name> <gcd|cancel|sum> <var>,<var>,…
//! <expression>
//! …
//! end
//! ```
//! `gcd` and `cancel` have two expressions (a, b / numerator, denominator);
//! `sum` has numerator and denominator lines alternating.

use super::splitmix::SplitMix64;
use super::{AlgebraError, Poly, RationalFunction, Ring};
use std::sync::Arc;

/// What a case measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// gcd of two polynomials.
    Gcd,
    /// numerator/denominator to canonical form.
    Cancel,
    /// sum of rational functions.
    Sum,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Gcd => "gcd",
            Kind::Cancel => "cancel",
            Kind::Sum => "sum",
        }
    }
}

/// One benchmark input.
#[derive(Clone, Debug)]
pub struct Case {
    pub name: String,
    pub kind: Kind,
    pub vars: Vec<String>,
    pub exprs: Vec<String>,
}

/// A case parsed into the engine, ready to time.
pub enum Prepared {
    Gcd(Poly, Poly),
    Cancel(Poly, Poly),
    Sum(Vec<RationalFunction>),
}

impl Case {
    pub fn prepare(&self) -> Result<Prepared, AlgebraError> {
        let ring = Ring::new(&self.vars)?;
        let poly = |s: &str| -> Result<Poly, AlgebraError> {
            RationalFunction::parse(&ring, s)?
                .to_poly()
                .ok_or(AlgebraError::NotExact)
        };
        Ok(match self.kind {
            Kind::Gcd => Prepared::Gcd(poly(&self.exprs[0])?, poly(&self.exprs[1])?),
            Kind::Cancel => Prepared::Cancel(poly(&self.exprs[0])?, poly(&self.exprs[1])?),
            Kind::Sum => Prepared::Sum(
                self.exprs
                    .chunks(2)
                    .map(|c| RationalFunction::new(&poly(&c[0])?, &poly(&c[1])?))
                    .collect::<Result<_, _>>()?,
            ),
        })
    }
}

impl Prepared {
    /// Runs the measured operation once; returns a size to keep the
    /// optimizer honest.
    pub fn run(&self) -> usize {
        match self {
            Prepared::Gcd(a, b) => a.gcd(b).map_or(0, |g| g.nterms()),
            Prepared::Cancel(n, d) => RationalFunction::new(n, d).map_or(0, |f| f.numer().nterms()),
            Prepared::Sum(fs) => {
                let ring = fs[0].ring().clone();
                fs.iter()
                    .try_fold(RationalFunction::zero(&ring), |s, f| s.try_add(f))
                    .map_or(0, |f| f.numer().nterms())
            }
        }
    }
}

/// Benchmark inputs drawn from splitmix64, identical everywhere.
struct Rng(SplitMix64);

impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0.next_u64() % n
    }

    fn coeff(&mut self) -> i64 {
        let c = self.below(19) as i64 - 9;
        if c == 0 {
            1
        } else {
            c
        }
    }
}

fn exponents(n: usize, d: u32) -> Vec<Vec<u32>> {
    if n == 0 {
        return vec![vec![]];
    }
    let mut out = Vec::new();
    for e in 0..=d {
        for mut rest in exponents(n - 1, d - e) {
            rest.insert(0, e);
            out.push(rest);
        }
    }
    out
}

/// Random polynomial of total degree `d` keeping each monomial with
/// probability `density` (percent); the top-degree monomial `x_0^d` is
/// always present so the degree is exact.
fn random_poly(ring: &Arc<Ring>, rng: &mut Rng, d: u32, density: u64) -> Poly {
    let n = ring.nvars();
    let mut terms: Vec<(Vec<u32>, rug::Rational)> = Vec::new();
    for e in exponents(n, d) {
        if e[0] == d || rng.below(100) < density {
            terms.push((e, rug::Rational::from(rng.coeff())));
        }
    }
    Poly::from_terms(ring, &terms).expect("small exponents")
}

fn vars(n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("x{i}")).collect()
}

fn det(m: &[Vec<Poly>]) -> Poly {
    // Laplace expansion along the first row: the matrices here are 4×4.
    if m.len() == 1 {
        return m[0][0].clone();
    }
    let mut acc = Poly::zero(m[0][0].ring());
    for j in 0..m.len() {
        if m[0][j].is_zero() {
            continue;
        }
        let minor: Vec<Vec<Poly>> = m[1..]
            .iter()
            .map(|row| {
                row.iter()
                    .enumerate()
                    .filter(|(k, _)| *k != j)
                    .map(|(_, p)| p.clone())
                    .collect()
            })
            .collect();
        let t = m[0][j].try_mul(&det(&minor)).expect("same ring");
        acc = if j % 2 == 0 {
            acc.try_add(&t)
        } else {
            acc.try_sub(&t)
        }
        .expect("same ring");
    }
    acc
}

fn matmul(a: &[Vec<Poly>], b: &[Vec<Poly>]) -> Vec<Vec<Poly>> {
    let ring = a[0][0].ring().clone();
    (0..a.len())
        .map(|i| {
            (0..b[0].len())
                .map(|j| {
                    (0..b.len()).fold(Poly::zero(&ring), |s, k| {
                        s.try_add(&a[i][k].try_mul(&b[k][j]).expect("same ring"))
                            .expect("same ring")
                    })
                })
                .collect()
        })
        .collect()
}

/// The roll/yaw observer by Ackermann's formula before cancellation:
/// `L = −φ(A) adj(O) e₄ / det(O)`; returns the (numerator, denominator)
/// pairs of the four gain entries. `poles` empty means deadbeat (φ(s) = s⁴),
/// otherwise φ(s) = Π (s − p_i) with symbolic poles.
fn roll_yaw_pairs(symbolic_poles: bool) -> (Vec<String>, Vec<(Poly, Poly)>) {
    let mut names: Vec<String> = ["a13", "a24", "a31", "a42", "h"].map(String::from).to_vec();
    if symbolic_poles {
        names.extend(["p1", "p2", "p3", "p4"].map(String::from));
    }
    let ring = Ring::new(&names).expect("valid names");
    let p = |s: &str| {
        RationalFunction::parse(&ring, s)
            .expect("valid")
            .to_poly()
            .expect("polynomial")
    };
    let a_txt = [
        ["1", "h", "a13*h", "0"],
        ["0", "1", "0", "a24*h"],
        ["a31*h", "0", "1", "h"],
        ["0", "a42*h", "0", "1"],
    ];
    let a: Vec<Vec<Poly>> = a_txt
        .iter()
        .map(|r| r.iter().map(|s| p(s)).collect())
        .collect();
    let mut o = vec![vec![p("1"), p("0"), p("0"), p("0")]];
    for _ in 1..4 {
        let next = matmul(&[o.last().expect("nonempty").clone()], &a).remove(0);
        o.push(next);
    }
    let eye = |i: usize, j: usize| if i == j { p("1") } else { p("0") };
    let phi = if symbolic_poles {
        (1..=4).fold(
            (0..4)
                .map(|i| (0..4).map(|j| eye(i, j)).collect())
                .collect::<Vec<Vec<Poly>>>(),
            |acc, k| {
                let shifted: Vec<Vec<Poly>> = (0..4)
                    .map(|i| {
                        (0..4)
                            .map(|j| {
                                a[i][j]
                                    .try_sub(
                                        &eye(i, j).try_mul(&p(&format!("p{k}"))).expect("ring"),
                                    )
                                    .expect("ring")
                            })
                            .collect()
                    })
                    .collect();
                matmul(&acc, &shifted)
            },
        )
    } else {
        let a2 = matmul(&a, &a);
        matmul(&a2, &a2)
    };
    // Column 4 of adj(O): cofactors C_{4,i} (adj = Cᵀ).
    let cof = |r: usize, c: usize| {
        let minor: Vec<Vec<Poly>> = (0..4)
            .filter(|&i| i != r)
            .map(|i| {
                (0..4)
                    .filter(|&j| j != c)
                    .map(|j| o[i][j].clone())
                    .collect()
            })
            .collect();
        let d = det(&minor);
        if (r + c) % 2 == 0 {
            d
        } else {
            -&d
        }
    };
    let adj_col: Vec<Vec<Poly>> = (0..4).map(|i| vec![cof(3, i)]).collect();
    let num = matmul(&phi, &adj_col);
    let d = det(&o);
    let pairs = num.into_iter().map(|row| (-&row[0], d.clone())).collect();
    (names, pairs)
}

/// Every benchmark case, deterministically.
pub fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    for (sym, tag) in [(false, "deadbeat"), (true, "poles")] {
        let (names, pairs) = roll_yaw_pairs(sym);
        for (i, (n, d)) in pairs.iter().enumerate() {
            out.push(Case {
                name: format!("rollyaw_{tag}_l{}", i + 1),
                kind: Kind::Cancel,
                vars: names.clone(),
                exprs: vec![n.to_string(), d.to_string()],
            });
        }
    }
    // Dense random pairs with a known common factor: a = f·g, b = f·h.
    let mut rng = Rng(SplitMix64(20240601));
    for (n, df, dg, density) in [(4, 3, 3, 100), (5, 3, 4, 60), (6, 4, 4, 25), (7, 4, 4, 15)] {
        let ring = Ring::new(&vars(n)).expect("valid names");
        let f = random_poly(&ring, &mut rng, df, density);
        let g = random_poly(&ring, &mut rng, dg, density);
        let h = random_poly(&ring, &mut rng, dg, density);
        let a = f.try_mul(&g).expect("ring");
        let b = f.try_mul(&h).expect("ring");
        out.push(Case {
            name: format!("dense_{n}v_deg{}", df + dg),
            kind: Kind::Gcd,
            vars: vars(n),
            exprs: vec![a.to_string(), b.to_string()],
        });
    }
    // Sum of 20 rational functions whose denominators are products of one
    // or two factors from a pool of 8 (shared factors, all different).
    let ring = Ring::new(&vars(4)).expect("valid names");
    let pool: Vec<Poly> = (0..8)
        .map(|i| random_poly(&ring, &mut rng, 1 + (i % 2), 60))
        .collect();
    let mut exprs = Vec::new();
    let mut used = Vec::new();
    while exprs.len() < 40 {
        let (i, j) = (rng.below(8) as usize, rng.below(9) as usize);
        if used.contains(&(i, j)) || used.contains(&(j, i)) {
            continue;
        }
        used.push((i, j));
        let den = if j == 8 || j == i {
            pool[i].clone()
        } else {
            pool[i].try_mul(&pool[j]).expect("ring")
        };
        exprs.push(random_poly(&ring, &mut rng, 2, 40).to_string());
        exprs.push(den.to_string());
    }
    out.push(Case {
        name: "sum20_4v".into(),
        kind: Kind::Sum,
        vars: vars(4),
        exprs,
    });
    out
}

/// The text format of the module documentation.
pub fn write(cases: &[Case]) -> String {
    let mut s = String::new();
    for c in cases {
        s.push_str(&format!(
            "case {} {} {}\n",
            c.name,
            c.kind.name(),
            c.vars.join(",")
        ));
        for e in &c.exprs {
            s.push_str(e);
            s.push('\n');
        }
        s.push_str("end\n");
    }
    s
}

/// Parses the text format.
pub fn read(text: &str) -> Result<Vec<Case>, String> {
    let mut out = Vec::new();
    let mut lines = text.lines();
    while let Some(head) = lines.next() {
        let parts: Vec<&str> = head.split_whitespace().collect();
        let [_, name, kind, vars] = parts[..] else {
            return Err(format!("bad case header `{head}`"));
        };
        let kind = match kind {
            "gcd" => Kind::Gcd,
            "cancel" => Kind::Cancel,
            "sum" => Kind::Sum,
            k => return Err(format!("unknown kind `{k}`")),
        };
        let mut exprs = Vec::new();
        for l in lines.by_ref() {
            if l == "end" {
                break;
            }
            exprs.push(l.to_string());
        }
        out.push(Case {
            name: name.into(),
            kind,
            vars: vars.split(',').map(String::from).collect(),
            exprs,
        });
    }
    Ok(out)
}
