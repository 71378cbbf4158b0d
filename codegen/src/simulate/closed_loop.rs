//! The loop a flight team flies: an observer spec with `[[control_poles]]`
//! runs plant, observer and state feedback together,
//!
//! ```text
//! x(k+1) = A x(k) + B u(k) [+ G w(k)],   y(k) = C x(k) [+ v(k)],
//! x̂(k+1) = A x̂(k) + B u(k) + L (C x̂(k) − y(k)),   u(k) = K x̂(k),
//! ```
//!
//! with L of the observer pole set and K of the control pole set (the
//! exact gains at the values; in f64/f32 runs K rounded to nearest, L as
//! `--gain` says). In the coordinates (x, x̂) the loop matrix is
//!
//! ```text
//! M = [[A, B K], [−L C, A + B K + L C]],
//! ```
//!
//! and with e = x − x̂ it is block-triangular, [[A + B K, −B K], [0, A + L C]]
//! (the separation principle), so det(zI − M) = det(zI − A − B K) ·
//! det(zI − A − L C). [`separation`] does not assume this: it computes the
//! characteristic polynomial of M exactly over Q (Faddeev–LeVerrier) and
//! compares it, coefficient by coefficient, with the product of the two
//! requested polynomials, each built from the pole sets as given.

use super::controller::exact_gain;
use super::{input, job, Channel, SimError};
use crate::linalg::q::{self, QMatrix};
use crate::place::{self, NumericPoles};
use crate::spec::{Spec, CONTROL_PREFIX};
use crate::system::ExactSystem;
use rug::Rational;

/// The state feedback u = K x̂ of a closed-loop channel.
#[derive(Clone, Debug)]
pub struct Feedback {
    /// The control pole set as the spec names it (without the prefix).
    pub pole_set: String,
    /// The exact K (p×n) at the values.
    pub exact_gain: QMatrix,
    /// The requested characteristic polynomial of A + B K,
    /// `[c_0, …, c_{n−1}]`, exact.
    pub requested: Vec<Rational>,
}

impl Feedback {
    /// The feedback of control pole set `pole_set` of `spec` at `values`
    /// (the channel's, parameters and pole symbols).
    pub fn of(
        spec: &Spec,
        values: &[(String, Rational)],
        pole_set: &str,
    ) -> Result<Feedback, SimError> {
        let names: Vec<&str> = spec.control_poles.iter().map(|s| s.name.as_str()).collect();
        let Some(view) = spec.control_view() else {
            return Err(input(
                Some("control_poles"),
                format!(
                    "--control {pole_set}: {} has no [[control_poles]] (an observer spec with \
                     `B` may add them)",
                    spec.name
                ),
            ));
        };
        let Some(index) = names.iter().position(|n| *n == pole_set) else {
            return Err(input(
                None,
                format!(
                    "--control {pole_set}: no such control pole set (the spec has: {})",
                    names.join(", ")
                ),
            ));
        };
        let sys =
            ExactSystem::for_f64(&view, values).map_err(|e| input(Some(&e.key), e.message))?;
        let at_spec = |e: SimError| SimError {
            key: e.key.as_deref().map(crate::spec::control_key),
            ..e
        };
        let exact_gain = exact_gain(&view, &sys, index, values).map_err(at_spec)?;
        let requested = requested_charpoly(&view, index, values).map_err(at_spec)?;
        Ok(Feedback {
            pole_set: pole_set.to_string(),
            exact_gain,
            requested,
        })
    }

    /// The pole set's name as generated code and `derive` show it.
    pub fn function_name(&self) -> String {
        format!("{CONTROL_PREFIX}{}", self.pole_set)
    }
}

/// The monic polynomial `[c_0, …, c_{n−1}]` pole set `index` of `spec`
/// requests at `values`.
fn requested_charpoly(
    spec: &Spec,
    index: usize,
    values: &[(String, Rational)],
) -> Result<Vec<Rational>, SimError> {
    let set = &spec.pole_sets[index];
    match place::numeric_poles(set, values, index).map_err(|e| input(Some(&e.key), e.message))? {
        NumericPoles::Poles(p) => Ok(place::charpoly_of(&p)),
        NumericPoles::Polynomial(c) => Ok(c),
        NumericPoles::Unavailable(why) => Err(input(
            Some(&format!("poles[{index}]")),
            format!("pole set `{}`: {why}", set.name),
        )),
    }
}

/// The exact check of the closed loop's spectrum.
#[derive(Clone, Debug, PartialEq)]
pub struct Separation {
    /// det(zI − M) of the 2n×2n loop matrix, `[c_0, …, c_{2n−1}]`.
    pub closed_loop: Vec<Rational>,
    /// The observer set's requested polynomial (of A + L C).
    pub observer: Vec<Rational>,
    /// The control set's requested polynomial (of A + B K).
    pub control: Vec<Rational>,
}

impl Separation {
    /// Whether det(zI − M) is exactly the product of the two requested
    /// polynomials: the closed-loop spectrum is the union of the sets.
    pub fn holds(&self) -> bool {
        self.closed_loop == monic_product(&self.observer, &self.control)
    }
}

/// `[c_0, …]` of the product of two monic polynomials given as
/// `[c_0, …, c_{d−1}]` (leading 1 implied).
pub fn monic_product(p: &[Rational], q: &[Rational]) -> Vec<Rational> {
    let full = |c: &[Rational]| {
        let mut v = c.to_vec();
        v.push(Rational::from(1));
        v
    };
    let (p, q) = (full(p), full(q));
    let mut out = vec![Rational::new(); p.len() + q.len() - 1];
    for (i, x) in p.iter().enumerate() {
        for (j, y) in q.iter().enumerate() {
            out[i + j] += Rational::from(x * y);
        }
    }
    out.pop();
    out
}

/// The loop matrix M = [[A, B K], [−L C, A + B K + L C]] of a closed-loop
/// channel, exact.
pub fn loop_matrix(ch: &Channel, fb: &Feedback) -> Result<QMatrix, SimError> {
    let b =
        ch.b.as_ref()
            .ok_or_else(|| job("internal: a closed loop without B".into()))?;
    let n = ch.a.len();
    let bk = q::mul(b, &fb.exact_gain);
    let lc = q::mul(&ch.exact_gain, &ch.c);
    let mut m = vec![vec![Rational::new(); 2 * n]; 2 * n];
    for i in 0..n {
        for j in 0..n {
            m[i][j] = ch.a[i][j].clone();
            m[i][n + j] = bk[i][j].clone();
            m[n + i][j] = -lc[i][j].clone();
            m[n + i][n + j] = Rational::from(&ch.a[i][j] + &bk[i][j]) + &lc[i][j];
        }
    }
    Ok(m)
}

/// The closed-loop spectrum of `ch` (with its feedback) checked exactly:
/// det(zI − M) against the product of the requested polynomials of the
/// observer set (of `spec`) and of the control set.
pub fn separation(spec: &Spec, ch: &Channel) -> Result<Separation, SimError> {
    let fb = ch
        .feedback
        .as_ref()
        .ok_or_else(|| job("internal: separation of an open loop".into()))?;
    let index = spec
        .pole_sets
        .iter()
        .position(|s| s.name == ch.pole_set)
        .ok_or_else(|| job(format!("internal: no pole set `{}`", ch.pole_set)))?;
    let observer = requested_charpoly(spec, index, &ch.values)?;
    let closed_loop = q::charpoly(&loop_matrix(ch, fb)?);
    Ok(Separation {
        closed_loop,
        observer,
        control: fb.requested.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_product_of_monic_polynomials_is_the_convolution() {
        let q = |v: &[i32]| v.iter().map(|&x| Rational::from(x)).collect::<Vec<_>>();
        // (z − 1)(z + 2) = z² + z − 2; times z (c_0 = 0): z³ + z² − 2z.
        assert_eq!(monic_product(&q(&[-1]), &q(&[2])), q(&[-2, 1]));
        assert_eq!(monic_product(&q(&[-2, 1]), &q(&[0])), q(&[0, -2, 1]));
    }
}
