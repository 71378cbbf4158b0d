//! Limits at the ends of each parameter's range: how every gain entry
//! grows as one parameter → 0 and → ∞ (the others held at generic nonzero
//! values), and whether the pair loses observability (controllability) in
//! such a limit although it holds for every finite nonzero value.
//!
//! For a rational function f = N/D in a parameter p, with N and D
//! polynomials whose coefficients are polynomials in the other parameters,
//! f ~ c p^(lo(N) − lo(D)) as p → 0 and f ~ c p^(deg(N) − deg(D)) as
//! p → ∞, where lo and deg are the lowest and highest exponents of p with a
//! nonzero coefficient: at generic values of the other parameters those
//! coefficients do not vanish, so the exponent is exact. The same test on
//! det O (det of the observability matrix [C; C A; …; C A^(n−1)], square
//! for one output; for a controller the controllability matrix) tells
//! whether the pair stays observable in the limit: an exponent > 0 as
//! p → 0, or < 0 as p → ∞, means det O → 0 there (the gyro-bias model's
//! det O = h³/τ loses observability as τ → ∞, and its gains grow like τ).

use crate::algebra::{AlgebraError, RationalFunction, Ring};
use crate::derive::DerivedGain;
use crate::spec::{Spec, Synthesis};
use std::fmt::Write as _;
use std::sync::Arc;

/// The exponent e of f ~ c p^e at one end of p's range, or `None` for
/// f = 0.
fn exponent(f: &RationalFunction, k: usize, at_zero: bool) -> Option<i64> {
    if f.is_zero() {
        return None;
    }
    let end = |p: &crate::algebra::Poly| -> i64 {
        let e = if at_zero {
            p.min_exponent(k)
        } else {
            p.degree(k)
        };
        i64::from(e.unwrap_or(0))
    };
    Some(end(f.numer()) - end(f.denom()))
}

/// One entry's behaviour at the two ends of a parameter's range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Growth {
    /// e in f ~ c p^e as p → 0.
    pub at_zero: i64,
    /// e in f ~ c p^e as p → ∞.
    pub at_infinity: i64,
}

/// The growth of every nonzero entry of `g`'s gain in parameter `name`
/// (row-major order, zero entries skipped), or `None` when the gain does
/// not have `name` as an argument.
pub fn gain_growth(g: &DerivedGain, name: &str) -> Option<Vec<((usize, usize), Growth)>> {
    let k = g.ring.index_of(name)?;
    let mut out = Vec::new();
    for (i, row) in g.gain.iter().enumerate() {
        for (j, f) in row.iter().enumerate() {
            if let (Some(at_zero), Some(at_infinity)) =
                (exponent(f, k, true), exponent(f, k, false))
            {
                out.push((
                    (i, j),
                    Growth {
                        at_zero,
                        at_infinity,
                    },
                ));
            }
        }
    }
    Some(out)
}

fn matrix(
    ring: &Arc<Ring>,
    rows: &[Vec<crate::algebra::expr::Expr>],
) -> Result<Vec<Vec<RationalFunction>>, AlgebraError> {
    rows.iter()
        .map(|r| {
            r.iter()
                .map(|e| RationalFunction::from_expr(ring, e))
                .collect()
        })
        .collect()
}

/// det of a square matrix over the field of rational functions (Gaussian
/// elimination, exact).
fn det(mut m: Vec<Vec<RationalFunction>>) -> Result<RationalFunction, AlgebraError> {
    let n = m.len();
    let ring = m[0][0].ring().clone();
    let mut d = RationalFunction::one(&ring);
    for col in 0..n {
        let Some(p) = (col..n).find(|&r| !m[r][col].is_zero()) else {
            return Ok(RationalFunction::zero(&ring));
        };
        if p != col {
            m.swap(p, col);
            d = RationalFunction::zero(&ring).try_sub(&d)?;
        }
        let pivot = m[col][col].clone();
        d = d.try_mul(&pivot)?;
        for r in col + 1..n {
            if m[r][col].is_zero() {
                continue;
            }
            let f = m[r][col].try_div(&pivot)?;
            let pivot_row = m[col].clone();
            for (e, p) in m[r].iter_mut().zip(&pivot_row).skip(col) {
                *e = e.try_sub(&f.try_mul(p)?)?;
            }
        }
    }
    Ok(d)
}

/// det O of an observer with one output ([C; C A; …; C A^(n−1)]), or det
/// of [B, A B, …, A^(n−1) B] of a controller with one input, over the
/// spec's parameters; `None` with several outputs (inputs), where O is not
/// square.
pub fn determinant(spec: &Spec) -> Result<Option<RationalFunction>, AlgebraError> {
    if spec.m() != 1 {
        return Ok(None);
    }
    let ring = Ring::new(&spec.parameters)?;
    let a = matrix(&ring, &spec.a)?;
    let io = crate::system::field::placed_output_map(spec, &ring, &a).map_err(|e| e.error)?;
    let n = a.len();
    let rows = match spec.synthesis {
        Synthesis::Observer => {
            let mut rows = vec![io[0].clone()];
            for _ in 1..n {
                let last = vec![rows.last().cloned().unwrap_or_default()];
                rows.push(crate::system::field::mul_matrices(&last, &a)?.remove(0));
            }
            rows
        }
        Synthesis::Controller => {
            // Columns B, A B, …; det of the transpose is the same.
            let mut col: Vec<Vec<RationalFunction>> = io.clone();
            let mut rows = vec![col.iter().map(|r| r[0].clone()).collect::<Vec<_>>()];
            for _ in 1..n {
                col = crate::system::field::mul_matrices(&a, &col)?;
                rows.push(col.iter().map(|r| r[0].clone()).collect());
            }
            rows
        }
    };
    Ok(Some(det(rows)?))
}

fn power(p: &str, e: i64) -> String {
    match e {
        0 => "bounded, → a nonzero constant".to_string(),
        1 => format!("~ {p}"),
        e => format!("~ {p}^{e}"),
    }
}

/// The limits of one pole set's gain: per parameter of the gain, every
/// nonzero entry's growth, and the growth of det O (of the controllability
/// matrix for a controller) where that matrix is square.
pub struct Limits {
    /// Per gain parameter, in `parameters` order.
    pub parameters: Vec<ParameterLimits>,
    /// Whether det O was computed (one output; one input for a controller).
    pub determinant_checked: bool,
}

impl Growth {
    /// The exponent at one end.
    fn at(&self, at_zero: bool) -> i64 {
        if at_zero {
            self.at_zero
        } else {
            self.at_infinity
        }
    }

    /// Whether f → 0 at that end.
    fn vanishes(&self, at_zero: bool) -> bool {
        let e = self.at(at_zero);
        if at_zero {
            e > 0
        } else {
            e < 0
        }
    }

    /// Whether |f| → ∞ at that end.
    fn unbounded(&self, at_zero: bool) -> bool {
        let e = self.at(at_zero);
        if at_zero {
            e < 0
        } else {
            e > 0
        }
    }
}

/// The limits in one parameter.
pub struct ParameterLimits {
    pub name: String,
    /// The growth of each nonzero entry, with its (row, column).
    pub entries: Vec<((usize, usize), Growth)>,
    /// det O's growth (`None` when det O is not computed or is 0).
    pub determinant: Option<Growth>,
}

/// The limits of `g` (see [`Limits`]).
pub fn limits(spec: &Spec, g: &DerivedGain) -> Limits {
    let det_o = determinant(spec).ok().flatten();
    let parameters = spec
        .parameters
        .iter()
        .filter_map(|name| {
            let growth = gain_growth(g, name)?;
            let det = det_o.as_ref().and_then(|d| {
                let k = d.ring().index_of(name)?;
                Some(Growth {
                    at_zero: exponent(d, k, true)?,
                    at_infinity: exponent(d, k, false)?,
                })
            });
            Some(ParameterLimits {
                name: name.clone(),
                entries: growth,
                determinant: det,
            })
        })
        .collect();
    Limits {
        parameters,
        determinant_checked: det_o.is_some(),
    }
}

/// The limits block of `derive` and `report` for one pole set: per
/// parameter of the gain, each entry's growth as the parameter → 0 and
/// → ∞, and a flagged loss of observability (controllability) in a limit.
pub fn text(spec: &Spec, g: &DerivedGain) -> String {
    let sym = spec.synthesis.gain_name();
    let pair = match spec.synthesis {
        Synthesis::Observer => ("observability", "O"),
        Synthesis::Controller => ("controllability", "[B, A B, …]"),
    };
    let lim = limits(spec, g);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "  limits (one parameter → 0 or → ∞, the others generic and nonzero):"
    );
    for ParameterLimits {
        name,
        entries: growth,
        determinant: det,
    } in &lim.parameters
    {
        for (at_zero, end) in [(true, "0"), (false, "∞")] {
            let mut parts: Vec<String> = Vec::new();
            for ((i, j), gr) in growth {
                let unbounded = gr.unbounded(at_zero);
                if !unbounded && !gr.vanishes(at_zero) {
                    continue;
                }
                let idx = if g.gain[0].len() == 1 {
                    format!("{}", i + 1)
                } else {
                    format!("{},{}", i + 1, j + 1)
                };
                let how = if unbounded { "grows" } else { "vanishes" };
                parts.push(format!(
                    "{sym}[{idx}] {how} {}",
                    power(name, gr.at(at_zero))
                ));
            }
            let gains = if parts.is_empty() {
                "every entry bounded and nonzero".to_string()
            } else {
                parts.join(", ")
            };
            let lost = det
                .filter(|d| d.vanishes(at_zero))
                .map(|d| {
                    format!(
                        "; LOSES {}: det {} {} → 0",
                        pair.0,
                        pair.1,
                        power(name, d.at(at_zero))
                    )
                })
                .unwrap_or_default();
            let _ = writeln!(out, "    {name} → {end}: {gains}{lost}");
        }
    }
    if !lim.determinant_checked {
        let _ = writeln!(
            out,
            "    ({} in a limit: not checked with {} outputs, where {} is not square)",
            pair.0,
            spec.m(),
            pair.1
        );
    }
    out
}

/// The limits as `derive --json` gives them under `gains.<pole set>.limits`:
/// per gain parameter, the exponent `e` of `f ~ c p^e` of every entry at
/// each end (row-major like `matrix`, `null` for an entry that is 0), and
/// whether the pair loses observability (controllability) there (`null`
/// where det O is not computed).
pub fn json(spec: &Spec, g: &DerivedGain) -> serde_json::Value {
    use serde_json::{json, Map, Value};
    let lim = limits(spec, g);
    let cols = g.gain.first().map_or(0, Vec::len);
    let mut per = Map::new();
    for ParameterLimits {
        name,
        entries: growth,
        determinant: det,
    } in &lim.parameters
    {
        let mut at = Map::new();
        for (at_zero, key) in [(true, "at_zero"), (false, "at_infinity")] {
            let mut entries = vec![Value::Null; g.gain.len() * cols];
            for ((i, j), gr) in growth {
                entries[i * cols + j] = json!(gr.at(at_zero));
            }
            let loses = if lim.determinant_checked {
                json!(det.is_some_and(|d| d.vanishes(at_zero)))
            } else {
                Value::Null
            };
            at.insert(key.into(), json!({"entries": entries, "loses_pair": loses}));
        }
        per.insert(name.clone(), Value::Object(at));
    }
    Value::Object(per)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rug::Rational;

    fn load(rel: &str) -> Spec {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        Spec::load(&root.join(rel)).unwrap()
    }

    /// f(2t) / f(t) → 2^e as t → ∞ (and f(t/2) / f(t) → 2^-e as t → 0),
    /// the other parameters at the spec's values: the exponents against
    /// exact evaluation. At t = 2^±30 the next term of the expansion is
    /// O(2^-30) ≈ 1e-9 relative, hence the 1e-6.
    fn check_numerically(spec: &Spec, f: &RationalFunction, name: &str, g: Growth) {
        let vars = f.ring().vars().to_vec();
        let values = spec.numeric_values(&[]).unwrap();
        let at = |t: &Rational| -> Rational {
            let point: Vec<Rational> = vars
                .iter()
                .map(|v| {
                    if v == name {
                        t.clone()
                    } else {
                        let i = spec.parameters.iter().position(|p| p == v).unwrap();
                        values[i].clone()
                    }
                })
                .collect();
            f.eval_rational(&point).unwrap()
        };
        let big = Rational::from(1u64 << 30);
        let small = Rational::from((1, 1u64 << 30));
        let r_inf = (at(&(big.clone() * 2u32)) / at(&big)).to_f64();
        let r_zero = (at(&(small.clone() / 2u32)) / at(&small)).to_f64();
        assert!(
            (r_inf / 2f64.powi(g.at_infinity as i32) - 1.0).abs() < 1e-6,
            "{name} → ∞: {r_inf}"
        );
        assert!(
            (r_zero / 2f64.powi(-g.at_zero as i32) - 1.0).abs() < 1e-6,
            "{name} → 0: {r_zero}"
        );
    }

    #[test]
    fn gyro_bias_loses_observability_as_tau_grows_and_its_gains_grow_like_tau() {
        let spec = load("tests/data/gyro_bias.toml");
        let d = determinant(&spec).unwrap().unwrap();
        // det O = h^3/tau (up to sign).
        let k = d.ring().index_of("tau").unwrap();
        assert_eq!(exponent(&d, k, false), Some(-1));
        let h = d.ring().index_of("h").unwrap();
        assert_eq!(exponent(&d, h, true), Some(3));
        let g = crate::derive::derive(&spec, 0).unwrap();
        let growth = gain_growth(&g, "tau").unwrap();
        assert!(
            growth.iter().any(|(_, gr)| gr.at_infinity == 1),
            "{growth:?}"
        );
        for ((i, j), gr) in &growth {
            check_numerically(&spec, &g.gain[*i][*j], "tau", *gr);
        }
        for ((i, j), gr) in gain_growth(&g, "h").unwrap() {
            check_numerically(&spec, &g.gain[i][j], "h", gr);
        }
        let t = text(&spec, &g);
        assert!(t.contains("tau → ∞: "), "{t}");
        assert!(t.contains("LOSES observability: det O ~ tau^-1 → 0"), "{t}");
    }

    #[test]
    fn pitch_gain_grows_like_one_over_h_as_h_goes_to_zero() {
        let spec = load("specs/pitch.toml");
        let g = crate::derive::derive(&spec, 0).unwrap();
        // Deadbeat L = (-2, -1/h); det O = det [[1, 0], [1, h]] = h.
        assert_eq!(
            gain_growth(&g, "h").unwrap(),
            vec![
                (
                    (0, 0),
                    Growth {
                        at_zero: 0,
                        at_infinity: 0
                    }
                ),
                (
                    (1, 0),
                    Growth {
                        at_zero: -1,
                        at_infinity: -1
                    }
                ),
            ]
        );
        let t = text(&spec, &g);
        assert!(
            t.contains("h → 0: L[2] grows ~ h^-1; LOSES observability: det O ~ h → 0"),
            "{t}"
        );
        assert!(t.contains("h → ∞: L[2] vanishes ~ h^-1\n"), "{t}");
    }
}
