//! The paper's printed deadbeat gain (28) against ours, and why they differ.
//!
//! `docs/paper-errata.md` quotes the results; this test recomputes them and
//! fails when the document's generated section is stale (regenerate with
//! `POLESYNTH_UPDATE_DOCS=1 cargo test -p polesynth-tests --test errata`).

// Entries l1..l4 index three parallel lists (paper, ours, reproduced).
#![allow(clippy::needless_range_loop)]

use polesynth::algebra::{RationalFunction, Ring};
use polesynth::derive;
use polesynth::epp::{self, PoleBlock};
use polesynth::linalg::rational_function::{ExactBackend, ExactMatrix};
use polesynth::linalg::{Backend, DualBasis, RankDeficient};
use polesynth::spec::Spec;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The paper's (28), transcribed in `tests/data/paper_eq28.txt`.
fn paper_gain(ring: &Arc<Ring>) -> Vec<RationalFunction> {
    let text = std::fs::read_to_string(root().join("tests/data/paper_eq28.txt")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (_, rhs) = l.split_once('=').unwrap();
            RationalFunction::parse(ring, rhs.trim()).unwrap()
        })
        .collect()
}

/// The deadbeat gain of the physical roll/yaw model
/// (`tests/data/roll_yaw_named.toml`: Jx, Jy, Jz, Omega, h with the paper's
/// `[names]`) as printed in the names, each entry checked exactly against
/// the gain derived in the paper's coefficients with `a31 = -a13` (the
/// physical model ties them).
fn physical_gain_in_names() -> Vec<String> {
    let spec = Spec::load(&root().join("tests/data/roll_yaw_named.toml")).unwrap();
    let g = derive::derive(&spec, 0).unwrap();
    let names: Vec<(String, polesynth::algebra::expr::Expr)> = spec
        .names
        .iter()
        .map(|n| (n.name.clone(), n.value.clone()))
        .collect();
    let nf = derive::form::NamedForms::new(&g.ring, &names).unwrap();
    let a_spec = Spec::load(&root().join("tests/data/roll_yaw_a.toml")).unwrap();
    let a_gain = derive::derive(&a_spec, 0).unwrap();
    let q = |n: i64, d: i64| rug::Rational::from((n, d));
    (0..4)
        .map(|i| {
            let r = &g.gain[i][0];
            let w = nf.rewrite(r).expect("the names apply");
            // w's ring: a13, a24, a31, a42, Jx, Jy, Jz, Omega, h. Free of
            // the inertias and Omega (the gain is scale-invariant in J).
            let vars = w.ring().vars().to_vec();
            for v in ["Jx", "Jy", "Jz", "Omega"] {
                let k = vars.iter().position(|x| x == v).unwrap();
                assert!(w.numer().degree(k) == Some(0) && w.denom().degree(k) == Some(0));
            }
            for (a13, a24, a42, h) in [
                (q(3, 7), q(-5, 11), q(2, 3), q(1, 2)),
                (q(-2, 5), q(7, 3), q(-1, 9), q(3, 4)),
            ] {
                let point = [
                    a13.clone(),
                    a24.clone(),
                    -a13.clone(),
                    a42.clone(),
                    q(1, 1),
                    q(1, 1),
                    q(1, 1),
                    q(1, 1),
                    h.clone(),
                ];
                let a_point = [a13.clone(), a24, a42, -a13, h];
                assert_eq!(
                    w.eval_rational(&point).unwrap(),
                    a_gain.gain[i][0].eval_rational(&a_point).unwrap(),
                    "l{}",
                    i + 1
                );
            }
            nf.best(r).0
        })
        .collect()
}

/// The right-hand sides of `tests/data/paper_eq28.txt` as transcribed.
fn paper_text() -> Vec<String> {
    let text = std::fs::read_to_string(root().join("tests/data/paper_eq28.txt")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split_once('=').unwrap().1.trim().to_string())
        .collect()
}

/// The paper's route: its rational annihilators with `Pᵀ` as semi-inverse.
struct TransposeSemiInverse(ExactBackend);

impl Backend for TransposeSemiInverse {
    type Scalar = RationalFunction;
    type Matrix = ExactMatrix;
    fn zero(&self) -> RationalFunction {
        self.0.zero()
    }
    fn neg(&self, a: &RationalFunction) -> RationalFunction {
        self.0.neg(a)
    }
    fn from_fn(
        &self,
        r: usize,
        c: usize,
        f: &mut dyn FnMut(usize, usize) -> RationalFunction,
    ) -> ExactMatrix {
        self.0.from_fn(r, c, f)
    }
    fn shape(&self, m: &ExactMatrix) -> (usize, usize) {
        self.0.shape(m)
    }
    fn entry(&self, m: &ExactMatrix, i: usize, j: usize) -> RationalFunction {
        self.0.entry(m, i, j)
    }
    fn identity(&self, n: usize) -> ExactMatrix {
        self.0.identity(n)
    }
    fn mul(&self, a: &ExactMatrix, b: &ExactMatrix) -> ExactMatrix {
        self.0.mul(a, b)
    }
    fn add(&self, a: &ExactMatrix, b: &ExactMatrix) -> ExactMatrix {
        self.0.add(a, b)
    }
    fn sub(&self, a: &ExactMatrix, b: &ExactMatrix) -> ExactMatrix {
        self.0.sub(a, b)
    }
    fn transpose(&self, a: &ExactMatrix) -> ExactMatrix {
        self.0.transpose(a)
    }
    fn rank(&mut self, a: &ExactMatrix) -> usize {
        self.0.rank(a)
    }
    fn annihilator(&mut self, b: &ExactMatrix) -> Result<DualBasis<ExactMatrix>, RankDeficient> {
        let p = self.0.annihilator(b)?.p;
        let p_semi = self.0.transpose(&p);
        let b_plus = self.0.pseudo_inverse(b)?;
        Ok(DualBasis { p, p_semi, b_plus })
    }
    fn compress(&mut self, b: &ExactMatrix) -> (ExactMatrix, ExactMatrix, ExactMatrix) {
        self.0.compress(b)
    }
    fn pseudo_inverse(&mut self, b: &ExactMatrix) -> Result<ExactMatrix, RankDeficient> {
        self.0.pseudo_inverse(b)
    }
}

/// The paper's ascent, `B_k⁻ = B_k⁺ − L_{k+1}ᵀ P_k`, `L_kᵀ = Φ_k B_k⁻ − B_k⁻ A_k`,
/// written out here (our `epp::decompose` uses the equivalent split form,
/// which relies on `P⁻` being the Moore–Penrose inverse; with `Pᵀ` the two
/// forms differ, and this is the one the paper printed).
fn paper_recursion(spec: &Spec, ring: &Arc<Ring>) -> Vec<RationalFunction> {
    let mut be = TransposeSemiInverse(ExactBackend::new(ring));
    let a: Vec<Vec<RationalFunction>> = spec
        .a
        .iter()
        .map(|r| {
            r.iter()
                .map(|e| RationalFunction::from_expr(ring, e).unwrap())
                .collect()
        })
        .collect();
    let c = spec.c().unwrap();
    let n = a.len();
    let a0 = be.from_fn(n, n, &mut |i, j| a[j][i].clone());
    let b0 = be.from_fn(n, 1, &mut |i, _| {
        RationalFunction::from_expr(ring, &c[0][i]).unwrap()
    });
    let mut levels = vec![(a0, b0)];
    let mut ps = Vec::new();
    for _ in 1..n {
        let (ak, bk) = levels.last().unwrap().clone();
        let DualBasis { p, p_semi: pt, .. } = be.annihilator(&bk).unwrap();
        let pa = be.mul(&p, &ak);
        levels.push((be.mul(&pa, &pt), be.mul(&pa, &bk)));
        ps.push(p);
    }
    let (aj, bj) = levels.last().unwrap();
    let bjp = be.pseudo_inverse(bj).unwrap();
    let zero = be.from_fn(1, 1, &mut |_, _| RationalFunction::zero(ring));
    let mut lt = be.sub(&be.mul(&zero, &bjp), &be.mul(&bjp, aj));
    for k in (0..n - 1).rev() {
        let (ak, bk) = &levels[k];
        let bkp = be.pseudo_inverse(bk).unwrap();
        let bkm = be.sub(&bkp, &be.mul(&lt, &ps[k]));
        lt = be.sub(&be.mul(&zero, &bkm), &be.mul(&bkm, ak));
    }
    (0..n).map(|i| be.entry(&lt, 0, i)).collect()
}

fn generated_section() -> String {
    let spec = Spec::load(&root().join("tests/data/roll_yaw_a.toml")).unwrap();
    let ours = derive::derive(&spec, 0).unwrap();
    let ring = ours.ring.clone();
    let paper = paper_gain(&ring);
    let transposed = paper_recursion(&spec, &ring);
    let named = physical_gain_in_names();
    let mut s = String::new();
    writeln!(
        s,
        "| entry | the paper's printed (28) | the correct gain (polesynth) | from the physical model, in the paper's names |"
    )
    .unwrap();
    writeln!(s, "|---|---|---|---|").unwrap();
    for i in 0..4 {
        writeln!(
            s,
            "| l{} | `{}` | `{}` | `{}` |",
            i + 1,
            paper_text()[i],
            derive::form::best(&ours.gain[i][0]).0,
            named[i]
        )
        .unwrap();
    }
    writeln!(s).unwrap();
    writeln!(
        s,
        "| entry | polesynth (Moore–Penrose P⁻) | paper's (28) minus ours |"
    )
    .unwrap();
    writeln!(s, "|---|---|---|").unwrap();
    for i in 0..4 {
        let d = paper[i].try_sub(&ours.gain[i][0]).unwrap();
        writeln!(
            s,
            "| l{} | `{}` | `{}` |",
            i + 1,
            derive::form::best(&ours.gain[i][0]).0,
            derive::form::best(&d).0
        )
        .unwrap();
    }
    writeln!(s).unwrap();
    let same = (0..4).filter(|&i| transposed[i] == paper[i]).count();
    writeln!(
        s,
        "Re-running the paper's recursion with its own choices — the rational annihilators (15), (19), (23) and Pᵀ in place of P⁻ — reproduces {same} of the 4 printed entries of (28) exactly."
    )
    .unwrap();
    for i in 0..4 {
        if transposed[i] != paper[i] {
            let d = paper[i].try_sub(&transposed[i]).unwrap();
            writeln!(
                s,
                "- l{}: printed minus reproduced = `{}`",
                i + 1,
                derive::form::best(&d).0
            )
            .unwrap();
        }
    }
    s
}

const BEGIN: &str = "<!-- BEGIN GENERATED by tests/tests/errata.rs -->\n";
const END: &str = "<!-- END GENERATED -->";

#[test]
fn papers_28_does_not_place_the_poles_and_ours_does() {
    let spec = Spec::load(&root().join("tests/data/roll_yaw_a.toml")).unwrap();
    let ours = derive::derive(&spec, 0).unwrap();
    let ring = ours.ring.clone();
    let paper = paper_gain(&ring);
    // The trace argument: deadbeat with C = [1 0 0 0] forces l1 = −trace A = −4.
    assert_eq!(ours.gain[0][0], RationalFunction::constant(&ring, -4));
    assert_ne!(paper[0], ours.gain[0][0]);
    assert_eq!(
        paper[0].try_sub(&ours.gain[0][0]).unwrap(),
        RationalFunction::parse(&ring, "-a13^2").unwrap()
    );
    // The recursion with Pᵀ does not equal ours either: the semi-inverse matters.
    let transposed = paper_recursion(&spec, &ring);
    assert_ne!(transposed[0], ours.gain[0][0]);
    // And it is exactly what the paper printed: (28) is the recursion run
    // with Pᵀ for a non-normalized P.
    assert_eq!(transposed, paper, "the paper's route reproduces (28)");

    let doc_path = root().join("docs/paper-errata.md");
    let doc = std::fs::read_to_string(&doc_path).unwrap_or_default();
    let section = generated_section();
    let (Some(b), Some(e)) = (doc.find(BEGIN), doc.find(END)) else {
        panic!("docs/paper-errata.md lacks the generated markers");
    };
    let current = &doc[b + BEGIN.len()..e];
    if current != section {
        if std::env::var("POLESYNTH_UPDATE_DOCS").is_ok() {
            let updated = format!("{}{BEGIN}{section}{}", &doc[..b], &doc[e..]);
            std::fs::write(&doc_path, updated).unwrap();
        } else {
            panic!(
                "docs/paper-errata.md is stale; regenerate with POLESYNTH_UPDATE_DOCS=1\n{section}"
            );
        }
    }
}

#[test]
fn paper_recursion_helper_places_nothing_wrong_with_our_split_form() {
    // Sanity for the helper: with the Moore–Penrose semi-inverse the paper's
    // ascent equals our split-form decomposition term for term.
    let spec = Spec::load(&root().join("tests/data/roll_yaw_a.toml")).unwrap();
    let ours = derive::derive(&spec, 0).unwrap();
    let ring = ours.ring.clone();
    let mut be = ExactBackend::new(&ring);
    let a: Vec<Vec<RationalFunction>> = spec
        .a
        .iter()
        .map(|r| {
            r.iter()
                .map(|e| RationalFunction::from_expr(&ring, e).unwrap())
                .collect()
        })
        .collect();
    let a0 = be.from_fn(4, 4, &mut |i, j| a[j][i].clone());
    let b0 = be.from_fn(4, 1, &mut |i, _| {
        if i == 0 {
            RationalFunction::one(&ring)
        } else {
            RationalFunction::zero(&ring)
        }
    });
    let zeros: Vec<PoleBlock<RationalFunction>> = (0..4)
        .map(|_| PoleBlock::Real(RationalFunction::zero(&ring)))
        .collect();
    let dec = epp::decompose(&mut be, &a0, &b0, &zeros).unwrap();
    for i in 0..4 {
        assert_eq!(be.entry(&dec.gain_t, 0, i), ours.gain[i][0]);
    }
}
