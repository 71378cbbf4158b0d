//! The reference feed-forward N̄ of a control law u = K x̂ + N̄ r.
//!
//! For the discrete loop x⁺ = (A + B K) x + B N̄ r, y_r = C_r x, a constant
//! r settles at x∞ = (I − A − B K)⁻¹ B N̄ r, so the DC gain from r to y_r is
//! C_r (I − A − B K)⁻¹ B N̄. With one input that is a scalar, and
//! N̄ = 1 / (C_r (I − A − B K)⁻¹ B) is the only value making it 1. It is
//! derived in the ring of K (parameters and pole symbols), so it is exact
//! wherever its conditions hold: K's own, the pivots of the inverse (their
//! product is det(I − A − B K), which vanishes where a closed-loop pole is
//! at z = 1) and the numerator of the DC gain. State feedback does not move
//! the plant's zeros, so that numerator vanishes identically exactly when
//! the plant u → y_r has a zero at z = 1: then no N̄ exists, and the
//! reference is refused.

use super::conditions::{self, Condition};
use super::{DeriveError, DerivedGain};
use crate::algebra::expr::Expr;
use crate::algebra::{Poly, RationalFunction, Ring};
use crate::linalg::rational_function::ExactBackend;
use crate::linalg::Backend;
use crate::spec::Spec;
use std::sync::Arc;

/// N̄ of one control pole set.
#[derive(Clone, Debug)]
pub struct ReferenceGain {
    /// The control pole set's name (as in its [`DerivedGain`]).
    pub pole_set: String,
    /// The arguments, those of K, in the same order.
    pub arguments: Vec<String>,
    /// K's ring, the formula's.
    pub ring: Arc<Ring>,
    /// The open-loop-to-closed-loop DC gain C_r (I − A − B K)⁻¹ B.
    pub dc_gain: RationalFunction,
    /// N̄ = 1 / `dc_gain`.
    pub nbar: RationalFunction,
    /// Factors that must be nonzero: K's, and those of the inverse and of
    /// the division.
    pub conditions: Vec<Condition>,
}

/// N̄ for the control gain `k` (a gain of `spec`'s control view) when
/// `spec` declares `[system] reference`; `None` otherwise.
pub fn derive(spec: &Spec, k: &DerivedGain) -> Result<Option<ReferenceGain>, DeriveError> {
    let Some(row) = spec.reference else {
        return Ok(None);
    };
    let (Some(c), Some(inputs)) = (spec.c(), spec.inputs()) else {
        // The spec checks refuse a reference without C and B.
        return Ok(None);
    };
    let ring = &k.ring;
    let entry = |key: &str, e: &Expr| {
        RationalFunction::from_expr(ring, e).map_err(|err| DeriveError::Entry {
            key: key.into(),
            message: format!("`{e}`: {err}"),
        })
    };
    let field = |key: &str, rows: &[Vec<Expr>]| {
        rows.iter()
            .map(|r| r.iter().map(|e| entry(key, e)).collect())
            .collect::<Result<Vec<Vec<RationalFunction>>, _>>()
    };
    let a = field("system.A", &spec.a)?;
    let b = field("system.B", &inputs.b)?;
    let c_r = field("system.C", &c[row..=row])?;
    let n = a.len();
    let mut backend = ExactBackend::new(ring);
    let matrix = |backend: &ExactBackend, rows: &[Vec<RationalFunction>]| {
        backend.from_fn(rows.len(), rows[0].len(), &mut |i, j| rows[i][j].clone())
    };
    let (am, bm, km, cm) = (
        matrix(&backend, &a),
        matrix(&backend, &b),
        matrix(&backend, &k.gain),
        matrix(&backend, &c_r),
    );
    let closed = backend.add(&am, &backend.mul(&bm, &km));
    let m = backend.sub(&backend.identity(n), &closed);
    let inverse = backend.inverse(&m).map_err(|_| {
        let name = control_set_name(&k.pole_set);
        let index = spec.control_poles.iter().position(|p| p.name == name);
        DeriveError::Entry {
            key: index.map_or_else(|| "control_poles".into(), |i| format!("control_poles[{i}]")),
            message: format!(
                "pole set `{name}` puts a closed-loop pole at z = 1 for every parameter value, \
                 so the loop has no DC gain and no N̄ exists"
            ),
        }
    })?;
    let dc = backend.mul(&cm, &backend.mul(&inverse, &bm));
    if let Some(e) = backend.error() {
        return Err(DeriveError::Algebra(e));
    }
    let dc_gain = backend.entry(&dc, 0, 0);
    if dc_gain.is_zero() {
        return Err(DeriveError::Entry {
            key: "system.reference".into(),
            message: format!(
                "the DC gain from the input to output {} is identically zero: the plant has a \
                 zero at z = 1, which state feedback cannot move, so no N̄ makes it 1",
                row + 1
            ),
        });
    }
    let nbar = dc_gain.inv()?;
    let pivots: Vec<Poly> = k
        .conditions
        .iter()
        .map(|c| c.factor.clone())
        .chain(backend.conditions().iter().cloned())
        .chain(std::iter::once(dc_gain.numer().clone()))
        .collect();
    let conditions = conditions::collect(std::slice::from_ref(&vec![nbar.clone()]), &pivots)?;
    Ok(Some(ReferenceGain {
        pole_set: k.pole_set.clone(),
        arguments: k.arguments.clone(),
        ring: ring.clone(),
        dc_gain,
        nbar,
        conditions,
    }))
}

/// The spec's name of a control view's pole set `control_<set>`.
fn control_set_name(view_name: &str) -> &str {
    view_name
        .strip_prefix(crate::spec::CONTROL_PREFIX)
        .unwrap_or(view_name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rug::Rational;

    const SPEC: &str = r#"
name = "track"
synthesis = "observer"
parameters = ["h"]
[values]
h = "1/10"
[system]
A = [["1", "h"], ["0", "1"]]
B = [["h^2/2"], ["h"]]
C = [["1", "0"]]
reference = 1
[[poles]]
name = "obs"
values = ["0", "0"]
[[control_poles]]
name = "deadbeat"
values = ["0", "0"]
[[control_poles]]
name = "sym"
symbols = ["p1", "p2"]
"#;

    fn spec(text: &str) -> Spec {
        Spec::from_str(std::path::Path::new("track.toml"), text).expect("spec")
    }

    /// The DC gain C_r (I − A − B K)⁻¹ B N̄, evaluated over Q at `point`
    /// from the matrices themselves (not from `dc_gain`), is exactly 1.
    fn dc_gain_at(spec: &Spec, k: &DerivedGain, nbar: &RationalFunction, point: &[Rational]) {
        use crate::linalg::q;
        let at = |e: &Expr| {
            RationalFunction::from_expr(&k.ring, e)
                .unwrap()
                .eval_rational(point)
                .unwrap()
        };
        let n = spec.n();
        let b: Vec<Rational> = spec.inputs().unwrap().b.iter().map(|r| at(&r[0])).collect();
        let kv: Vec<Rational> = k.gain[0]
            .iter()
            .map(|r| r.eval_rational(point).unwrap())
            .collect();
        // [I − A − B K | −B] (x∞; 1) = 0: the steady state for r = 1/N̄.
        let m: q::QMatrix = (0..n)
            .map(|i| {
                let mut row: Vec<Rational> = (0..n)
                    .map(|j| {
                        let id = Rational::from(u32::from(i == j));
                        id - at(&spec.a[i][j]) - b[i].clone() * &kv[j]
                    })
                    .collect();
                row.push(-b[i].clone());
                row
            })
            .collect();
        let null = q::null_space(&m);
        assert_eq!(null.len(), 1, "I − A − B K is invertible here");
        let x: Vec<Rational> = null[0][..n]
            .iter()
            .map(|v| v.clone() / &null[0][n])
            .collect();
        let c = &spec.c().unwrap()[spec.reference.unwrap()];
        let dc: Rational = (0..n).map(|j| at(&c[j]) * &x[j]).sum();
        assert_eq!(dc * nbar.eval_rational(point).unwrap(), 1);
    }

    #[test]
    fn nbar_gives_unit_dc_gain_exactly() {
        let s = spec(SPEC);
        let view = s.control_view().unwrap();
        // The deadbeat set, and the symbolic one at two pole values.
        for i in [0, 1] {
            let k = super::super::derive(&view, i).unwrap();
            let r = derive(&s, &k).unwrap().unwrap();
            let mut point = vec![Rational::from((1, 10))];
            point.extend(
                ["1/3", "-2/5"][..k.arguments.len() - 1]
                    .iter()
                    .map(|v| v.parse::<Rational>().unwrap()),
            );
            dc_gain_at(&s, &k, &r.nbar, &point);
        }
    }

    /// Each refusal is at `system.reference`, a bad input (exit 2), and
    /// says why.
    #[test]
    fn refusals_name_the_reference_key() {
        let refused = |text: String, why: &str| {
            let e = Spec::from_str(std::path::Path::new("track.toml"), &text).unwrap_err();
            assert_eq!(
                (e.key.as_str(), e.kind),
                ("system.reference", crate::spec::SpecErrorKind::BadReference)
            );
            assert!(e.message.contains(why), "{}", e.message);
        };
        refused(
            SPEC.replace("reference = 1", "reference = 2"),
            "output 2 does not exist",
        );
        refused(
            SPEC.replace("reference = 1", "reference = 0"),
            "output 0 does not exist",
        );
        let no_law = SPEC.split("[[control_poles]]").next().unwrap().to_string();
        refused(no_law, "no [[control_poles]]");
        refused(
            SPEC.replace(
                r#"B = [["h^2/2"], ["h"]]"#,
                r#"B = [["h^2/2", "0"], ["h", "1"]]"#,
            ),
            "2 inputs",
        );
        let controller = r#"
name = "c"
synthesis = "controller"
parameters = []
[system]
A = [["0", "1"], ["0", "0"]]
B = [["0"], ["1"]]
reference = 1
[[poles]]
name = "deadbeat"
values = ["0", "0"]
"#;
        refused(controller.into(), "a controller spec has no C");
    }

    /// A plant u → y_r with a zero at z = 1 — y = x2 − x1 for the chain
    /// x1⁺ = x2, x2⁺ = u: G(z) = (z − 1)/z² — has DC gain 0 under every K.
    #[test]
    fn zero_at_one_has_no_nbar() {
        let s = spec(
            &SPEC
                .replace(
                    r#"A = [["1", "h"], ["0", "1"]]"#,
                    r#"A = [["0", "1"], ["0", "0"]]"#,
                )
                .replace(r#"B = [["h^2/2"], ["h"]]"#, r#"B = [["0"], ["h"]]"#)
                .replace(r#"C = [["1", "0"]]"#, r#"C = [["-1", "1"]]"#),
        );
        let view = s.control_view().unwrap();
        let k = super::super::derive(&view, 0).unwrap();
        match derive(&s, &k) {
            Err(DeriveError::Entry { key, message }) => {
                assert_eq!(key, "system.reference");
                assert!(message.contains("zero at z = 1"), "{message}");
            }
            other => panic!("expected a refusal, got {other:?}"),
        }
    }
}
