//! Compile-time derivation for polesynth.
//!
//! `rational!("…")` evaluates a constant in the spec-entry syntax (DESIGN.md
//! §4) exactly and expands to the nearest `f64` literal, so constants such as
//! `"0.00113*1/2"` enter Rust code correctly rounded, with the same parser and
//! rounding as the code generator.
//!
//! ```
//! use polesynth_macros::rational;
//! const H: f64 = rational!("1/3");
//! assert_eq!(H, 1.0 / 3.0);
//! assert_eq!(rational!("0.1 + 0.2"), 0.3); // exact sum, then rounded once
//! ```

use polesynth::algebra::expr::Expr;
use polesynth::linalg::rational::to_f64_nearest;
use proc_macro::TokenStream;
use quote::quote;
use syn::{parse_macro_input, LitStr};

/// Evaluates a constant expression exactly and expands to the nearest f64.
#[proc_macro]
pub fn rational(input: TokenStream) -> TokenStream {
    let lit = parse_macro_input!(input as LitStr);
    match evaluate(&lit.value()) {
        Ok(v) => {
            let v = proc_macro2::Literal::f64_suffixed(v);
            quote!(#v).into()
        }
        Err(msg) => syn::Error::new(lit.span(), msg).to_compile_error().into(),
    }
}

fn evaluate(src: &str) -> Result<f64, String> {
    let e = Expr::parse(src).map_err(|e| format!("cannot parse `{src}`: {e}"))?;
    let q = e
        .eval_rational(&|_| None)
        .map_err(|e| format!("`{src}` is not a constant: {e}"))?;
    let v = to_f64_nearest(&q);
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("`{src}` does not fit in an f64"))
    }
}

#[cfg(test)]
mod tests {
    use super::evaluate;

    #[test]
    fn constants_are_exact_then_rounded_once() {
        assert_eq!(evaluate("0.1 + 0.2"), Ok(0.3));
        assert_eq!(evaluate("2^-3"), Ok(0.125));
        assert!(evaluate("h").unwrap_err().contains("not a constant"));
        assert!(evaluate("1/0").is_err());
        assert!(evaluate("10^400").unwrap_err().contains("f64"));
    }
}
