//! The Kalman gain of the double integrator in closed form.
//!
//! Model (the pitch channel): A = [[1, T], [0, 1]], C = [1, 0], one process
//! input G = (g₁, g₂)ᵀ of std σ_w (a disturbance torque through
//! (h²/2, h)/J, say), measurement std σ_v. The Kalman predictor's
//! characteristic polynomial D(z) = z² + c₁ z + c₀ is the stable spectral
//! factor of the output spectrum's numerator,
//!
//! ```text
//! k D(z) D(1/z) = σ_v² (z − 1)²(1/z − 1)² + σ_w² N(z) N(1/z),
//! N(z) = C adj(zI − A) G = g₁ (z − 1) + T g₂,
//! ```
//!
//! and matching the coefficients of z², z, 1 gives, with y = (1 + c₀)²/c₀,
//! a quadratic y² − (c/a + 2) y + (b/a)² = 0 (a = σ_v², b = −4σ_v² +
//! σ_w² g₁ u, c = 6σ_v² + σ_w²(g₁² + u²), u = T g₂ − g₁), then
//! c₀ + 1/c₀ = y − 2 and c₁ = (b/a) c₀/(1 + c₀). Written without
//! cancellation (every term below is non-negative when g₁ u ≥ 0, as for
//! the torque input), with e = σ_w²/σ_v²:
//!
//! ```text
//! k₁ = e (g₁² + u²),   k₂ = e g₁ u,   δ = e (T g₂)² (16 + e (g₁ − u)²),
//! y − 4 = (k₁ + √δ)/2,   c₀ = 2 / (y − 2 + √(y (y − 4))),   1 − c₀ = √(c₀ (y − 4)),
//! l₁ = −(2 (1 − c₀) + k₂ c₀) / (1 + c₀),
//! l₂ = −c₀ (y − 4 + k₂) / ((1 + c₀) T),
//! ```
//!
//! since for this A and C, det(zI − A − L C) = z² − (2 + l₁) z + 1 + l₁ − T l₂.
//! Four square roots, no iteration: an algebraic function of the noise stds
//! and the parameters. For G = (T²/2, T) σ_a it is Kalata's α–β tracker:
//! λ = σ_a T²/σ_v, r = (4 + λ − √(8λ + λ²))/4, α = 1 − r²,
//! β = 2(2 − α) − 4√(1 − α), and the predictor gain is −(α + β, β/T).

use crate::algebra::expr::Expr;
use crate::spec::Spec;
use rug::Rational;
use std::fmt::Write;

/// The closed-form gain (l₁, l₂) at numeric T, g₁, g₂, σ_v, σ_w; `None`
/// for σ_v ≤ 0, σ_w < 0, T = 0 or non-finite inputs.
pub fn gain(t: f64, g1: f64, g2: f64, sigma_v: f64, sigma_w: f64) -> Option<[f64; 2]> {
    if ![t, g1, g2, sigma_v, sigma_w].iter().all(|x| x.is_finite())
        || sigma_v <= 0.0
        || sigma_w < 0.0
        || t == 0.0
    {
        return None;
    }
    let e = (sigma_w / sigma_v) * (sigma_w / sigma_v);
    let u = t * g2 - g1;
    let k1 = e * (g1 * g1 + u * u);
    let k2 = e * g1 * u;
    let d = e * (t * g2) * (t * g2) * (16.0 + e * (g1 - u) * (g1 - u));
    let ym4 = (k1 + d.sqrt()) / 2.0;
    let y = 4.0 + ym4;
    let c0 = 2.0 / ((y - 2.0) + (y * ym4).sqrt());
    let omc0 = (c0 * ym4).sqrt();
    let l1 = -(2.0 * omc0 + k2 * c0) / (1.0 + c0);
    let l2 = -c0 * (ym4 + k2) / ((1.0 + c0) * t);
    Some([l1, l2])
}

/// Kalata's α–β tracking index formula: the predictor gain −(α + β, β/T)
/// for white acceleration σ_a entering through (T²/2, T).
pub fn kalata(t: f64, sigma_a: f64, sigma_v: f64) -> [f64; 2] {
    let lambda = sigma_a * t * t / sigma_v;
    let r = (4.0 + lambda - (8.0 * lambda + lambda * lambda).sqrt()) / 4.0;
    let alpha = 1.0 - r * r;
    let beta = 2.0 * (2.0 - alpha) - 4.0 * (1.0 - alpha).sqrt();
    [-(alpha + beta), -beta / t]
}

/// The pieces of a spec the closed form needs: the step T = A₀₁ and the
/// input column (g₁, g₂), as expressions.
#[derive(Clone, Debug)]
pub struct DoubleIntegrator {
    pub t: Expr,
    pub g1: Expr,
    pub g2: Expr,
}

fn is_const(e: &Expr, v: i64) -> bool {
    e.symbols().is_empty() && matches!(e.eval_rational(&|_| None), Ok(q) if q == v)
}

/// `Some` when the spec is an observer of the double integrator form above
/// (A = [[1, T], [0, 1]] with the entries 1, 0, 1 constant, C = [1, 0]) with
/// one measured output and one process input.
pub fn recognize(spec: &Spec) -> Option<DoubleIntegrator> {
    let noise = spec.noise.as_ref()?;
    // A hold or Tustin model's noise is a spectral density (Van Loan), not
    // the per-step noise of the closed form.
    if spec
        .discretization
        .as_ref()
        .is_some_and(|d| d.method != crate::spec::DiscretizationMethod::Euler)
    {
        return None;
    }
    let c = spec.c()?;
    if spec.n() != 2 || c.len() != 1 || noise.process.len() != 1 {
        return None;
    }
    let a = &spec.a;
    if !(is_const(&a[0][0], 1) && is_const(&a[1][0], 0) && is_const(&a[1][1], 1)) {
        return None;
    }
    if !(is_const(&c[0][0], 1) && is_const(&c[0][1], 0)) {
        return None;
    }
    let (g1, g2) = match &noise.process_input {
        Some(g) => (g[0][0].clone(), g[1][0].clone()),
        None => return None, // q = n = 2 with the identity: two inputs
    };
    Some(DoubleIntegrator {
        t: a[0][1].clone(),
        g1,
        g2,
    })
}

/// An expression as C99 / Rust f64 source (the same text is valid in both):
/// constants as exact-as-possible double literals, integer powers as
/// products, everything parenthesized.
pub fn expr_source(e: &Expr) -> String {
    match e {
        Expr::Num(q) => literal(q),
        Expr::Sym(s) => s.clone(),
        Expr::Neg(a) => format!("(-{})", expr_source(a)),
        Expr::Add(a, b) => format!("({} + {})", expr_source(a), expr_source(b)),
        Expr::Sub(a, b) => format!("({} - {})", expr_source(a), expr_source(b)),
        Expr::Mul(a, b) => format!("({} * {})", expr_source(a), expr_source(b)),
        Expr::Div(a, b) => format!("({} / {})", expr_source(a), expr_source(b)),
        Expr::Pow(a, k) => {
            let base = expr_source(a);
            let prod = if *k == 0 {
                "1.0".to_string()
            } else {
                format!(
                    "({})",
                    vec![base.as_str(); k.unsigned_abs() as usize].join(" * ")
                )
            };
            if *k < 0 {
                format!("(1.0 / {prod})")
            } else {
                prod
            }
        }
    }
}

fn literal(q: &Rational) -> String {
    let int = |z: &rug::Integer| format!("{z}.0");
    if *q.denom() == 1 {
        if *q < 0 {
            format!("(-{})", int(&q.numer().clone().abs()))
        } else {
            int(q.numer())
        }
    } else {
        let num = if *q < 0 {
            format!("(-{})", int(&q.numer().clone().abs()))
        } else {
            int(q.numer())
        };
        format!("({num} / {})", int(q.denom()))
    }
}

/// Which language to emit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Language {
    C,
    Rust,
}

/// The statements computing the gain, shared by both languages (`let` or
/// `const double` prefixes are added by the caller).
fn statements(di: &DoubleIntegrator) -> Vec<(&'static str, String)> {
    vec![
        ("t", expr_source(&di.t)),
        ("g1", expr_source(&di.g1)),
        ("g2", expr_source(&di.g2)),
        ("ratio", "sigma_w / sigma_v".into()),
        ("e", "ratio * ratio".into()),
        ("u", "t * g2 - g1".into()),
        ("k1", "e * (g1 * g1 + u * u)".into()),
        ("k2", "e * g1 * u".into()),
        ("tg2", "t * g2".into()),
        (
            "d",
            "e * tg2 * tg2 * (16.0 + e * (g1 - u) * (g1 - u))".into(),
        ),
        ("ym4", "(k1 + SQRT(d)) / 2.0".into()),
        ("y", "4.0 + ym4".into()),
        ("c0", "2.0 / ((y - 2.0) + SQRT(y * ym4))".into()),
        ("omc0", "SQRT(c0 * ym4)".into()),
    ]
}

/// The C99 (`Language::C`) or Rust source of the closed-form gain function
/// `<spec>_kalman_closed_form(parameters…, sigma_v, sigma_w, gain[2])`, with a header
/// comment stating the model, the formula and that it calls libm's `sqrt`.
pub fn emit(spec: &Spec, di: &DoubleIntegrator, lang: Language) -> String {
    let name = format!("{}_kalman_closed_form", spec.name);
    let mut s = String::new();
    let comment = |s: &mut String, open: &str, line: &str, close: &str| {
        let _ = writeln!(s, "{open}");
        for l in header_lines(spec, di) {
            let _ = writeln!(s, "{}", format!("{line}{l}").trim_end());
        }
        if !close.is_empty() {
            let _ = writeln!(s, "{close}");
        }
    };
    let sqrt = match lang {
        Language::C => "sqrt",
        Language::Rust => "f64::sqrt",
    };
    let args: Vec<String> = spec
        .parameters
        .iter()
        .map(String::as_str)
        .chain(["sigma_v", "sigma_w"])
        .map(str::to_string)
        .collect();
    match lang {
        Language::C => {
            comment(&mut s, "/*", " * ", " */");
            let _ = writeln!(s, "#include <math.h> /* sqrt: C99 libm, link with -lm */\n");
            let params: Vec<String> = args.iter().map(|a| format!("double {a}")).collect();
            let _ = writeln!(s, "int {name}({}, double gain[2])\n{{", params.join(", "));
            let finite: Vec<String> = args.iter().map(|a| format!("({a} - {a} == 0.0)")).collect();
            let _ = writeln!(
                s,
                "    /* NaN and infinities fail x - x == 0 */\n    if (!({})) {{\n        return -1;\n    }}",
                finite.join(" && ")
            );
            let _ = writeln!(
                s,
                "    if (!(sigma_v > 0.0) || !(sigma_w >= 0.0)) {{\n        return -2;\n    }}"
            );
            for (k, v) in statements(di) {
                let _ = writeln!(s, "    const double {k} = {};", v.replace("SQRT", sqrt));
                if k == "t" {
                    let _ = writeln!(s, "    if (t == 0.0) {{\n        return -3;\n    }}");
                }
            }
            let _ = writeln!(s, "    gain[0] = -(2.0 * omc0 + k2 * c0) / (1.0 + c0);");
            let _ = writeln!(s, "    gain[1] = -c0 * (ym4 + k2) / ((1.0 + c0) * t);");
            let _ = writeln!(s, "    return 0;\n}}");
        }
        Language::Rust => {
            comment(&mut s, "", "// ", "");
            let params: Vec<String> = args.iter().map(|a| format!("{a}: f64")).collect();
            let _ = writeln!(
                s,
                "#[allow(clippy::all, non_snake_case)]\npub fn {name}({}, gain: &mut [f64; 2]) -> i32 {{",
                params.join(", ")
            );
            let _ = writeln!(
                s,
                "    if ![{}].iter().all(|x| x.is_finite()) {{\n        return -1;\n    }}",
                args.join(", ")
            );
            let _ = writeln!(
                s,
                "    if !(sigma_v > 0.0) || !(sigma_w >= 0.0) {{\n        return -2;\n    }}"
            );
            for (k, v) in statements(di) {
                let _ = writeln!(s, "    let {k}: f64 = {};", v.replace("SQRT", sqrt));
                if k == "t" {
                    let _ = writeln!(s, "    if t == 0.0 {{\n        return -3;\n    }}");
                }
            }
            let _ = writeln!(s, "    gain[0] = -(2.0 * omc0 + k2 * c0) / (1.0 + c0);");
            let _ = writeln!(s, "    gain[1] = -c0 * (ym4 + k2) / ((1.0 + c0) * t);");
            let _ = writeln!(s, "    0\n}}");
        }
    }
    s
}

fn header_lines(spec: &Spec, di: &DoubleIntegrator) -> Vec<String> {
    vec![
        format!(
            "{}_kalman_closed_form: steady-state Kalman predictor gain of the spec `{}`",
            spec.name, spec.name
        ),
        "(generated by polesynth tune; see docs/noise-design.md).".into(),
        String::new(),
        format!(
            "Model: A = [[1, T], [0, 1]], C = [1, 0], T = {}, process input G = ({}, {}),",
            di.t, di.g1, di.g2
        ),
        "white process noise of std sigma_w, white measurement noise of std sigma_v.".into(),
        "Observer form x+ = A x + L (C x - y): writes gain = L (2x1) placing".into(),
        "eig(A + L C) at the Kalman filter's poles, the stable spectral factor of".into(),
        "sigma_v^2 |z - 1|^4 + sigma_w^2 |g1 (z - 1) + T g2|^2 on |z| = 1.".into(),
        "Returns 0; -1 for a non-finite input, -2 for sigma_v <= 0 or sigma_w < 0,".into(),
        "-3 for T = 0 (gain untouched). Calls sqrt from libm (C99 <math.h>, -lm);".into(),
        "the Rust function calls f64::sqrt (std).".into(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tune::riccati::solve_dare;
    use nalgebra::DMatrix;

    fn numeric(t: f64, g1: f64, g2: f64, sv: f64, sw: f64) -> [f64; 2] {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, t, 0.0, 1.0]);
        let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let g = DMatrix::from_row_slice(2, 1, &[g1, g2]);
        let q = &g * g.transpose() * (sw * sw);
        let r = DMatrix::from_element(1, 1, sv * sv);
        let s = solve_dare(&a, &c, &q, &r).unwrap();
        [s.gain[(0, 0)], s.gain[(1, 0)]]
    }

    /// The closed form against the doubling solution over a grid of steps,
    /// noise ratios (the poles from 0.2 to 0.9999) and input shapes:
    /// Kalata's (T²/2, T), Euler's (0, T), and a skewed one (T², T/2)
    /// (g₁u ≥ 0 in all). Tolerance 1e-8 relative: the DARE's own f64
    /// conditioning at the poles nearest 1 (its residual is 1e-16, but the
    /// gain of a near-double pole moves by √ of that).
    #[test]
    fn closed_form_matches_the_riccati_solution_on_a_grid() {
        let mut worst = 0.0f64;
        for &t in &[0.01, 0.1, 0.5, 2.0] {
            for &ratio in &[1e-6, 1e-4, 1e-2, 1.0, 1e2] {
                for shape in 0..3 {
                    let (g1, g2) = match shape {
                        0 => (t * t / 2.0, t),
                        1 => (0.0, t),
                        _ => (t * t, t / 2.0),
                    };
                    let sv = 1e-3;
                    let sw = ratio * sv / (t * t);
                    let cf = gain(t, g1, g2, sv, sw).unwrap();
                    let nu = numeric(t, g1, g2, sv, sw);
                    for i in 0..2 {
                        let rel = ((cf[i] - nu[i]) / nu[i]).abs();
                        worst = worst.max(rel);
                        assert!(
                            rel < 1e-8,
                            "T {t} ratio {ratio} shape {shape}: {cf:?} vs {nu:?}"
                        );
                    }
                }
            }
        }
        eprintln!("closed form vs doubling, worst relative difference {worst:.1e}");
    }

    /// Kalata's tracking-index formulas give the same gain where the model
    /// is his (white acceleration through (T²/2, T)); and the issue's scale
    /// example: 1 mrad at T = 0.5 s with σ_a = 1e-6 rad/s² gives a rate
    /// std of about 4.7e-6 rad/s.
    #[test]
    fn closed_form_is_kalatas_formula() {
        for &t in &[0.1, 0.5, 1.0] {
            for &sa in &[1e-8, 1e-6, 1e-4, 1e-2] {
                let sv = 1e-3;
                let cf = gain(t, t * t / 2.0, t, sv, sa).unwrap();
                let k = kalata(t, sa, sv);
                for i in 0..2 {
                    // Kalata's r = (4 + λ − √(8λ + λ²))/4 cancels for small λ:
                    // about 1e-16/λ relative, hence the looser 1e-6.
                    assert!(
                        ((cf[i] - k[i]) / k[i]).abs() < 1e-6,
                        "T {t} σa {sa}: {cf:?} vs {k:?}"
                    );
                }
            }
        }
        let (t, sa, sv) = (0.5, 1e-6, 1e-3);
        let l = gain(t, t * t / 2.0, t, sv, sa).unwrap();
        let a = DMatrix::from_row_slice(2, 2, &[1.0, t, 0.0, 1.0]);
        let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let g = DMatrix::from_row_slice(2, 1, &[t * t / 2.0, t]);
        let lm = DMatrix::from_row_slice(2, 1, &l);
        let f = &a + &lm * &c;
        let q = &g * g.transpose() * (sa * sa) + &lm * lm.transpose() * (sv * sv);
        let p = crate::tune::optimize::lyapunov_f64(&f, &q).unwrap();
        let rate = p[(1, 1)].sqrt();
        assert!((rate - 4.7e-6).abs() < 0.05e-6, "rate std {rate}");
    }
}
