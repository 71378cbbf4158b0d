//! Compile-time derivation for polesynth.
//!
//! `rational!("…")` evaluates a constant in the spec-entry syntax
//! (docs/contract.md) exactly and expands to the nearest `f64` literal, so constants such as
//! `"0.00113*1/2"` enter Rust code correctly rounded, with the same parser and
//! rounding as the code generator.
//!
//! ```
//! use polesynth_macros::rational;
//! const H: f64 = rational!("1/3");
//! assert_eq!(H, 1.0 / 3.0);
//! assert_eq!(rational!("0.1 + 0.2"), 0.3); // exact sum, then rounded once
//! ```
//!
//! `gains!(spec = "specs/roll_yaw.toml")` derives every pole set of a spec
//! at compile time and expands to `pub mod <name> { … }` holding exactly the
//! functions `polesynth generate` writes to `generated/src/<name>.rs` (same
//! code, guards and docs); see [`gains!`].

use polesynth::algebra::expr::Expr;
use polesynth::linalg::scalar::to_f64_nearest;
use proc_macro::TokenStream;
use quote::quote;
use syn::parse::{Parse, ParseStream};
use syn::{parse_macro_input, LitStr, Token};

mod expand;
mod inline;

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

/// Derives the gains of a spec at compile time.
///
/// ```
/// // Paths are relative to the calling crate (here `macros/`).
/// polesynth_macros::gains!(spec = "../specs/pitch.toml");
///
/// // Or inline, through the same validation:
/// mod inline {
///     polesynth_macros::gains! {
///         name: double_integrator,
///         parameters: [h],
///         A: [[1, h], [0, 1]],
///         C: [[1, 0]],
///         poles: { deadbeat: [0, 0], tunable: symbols[p1, p2] },
///     }
/// }
///
/// assert_eq!(pitch::deadbeat(0.5), Ok([[-2.0], [-2.0]]));
/// let inline = inline::double_integrator::tunable(0.5, 0.0, 0.0).map_err(|e| e.code());
/// assert_eq!(inline, pitch::deadbeat(0.5).map_err(|e| e.code()));
/// assert_eq!(pitch::smooth(0.0).unwrap_err().code(), -3); // the unit's condition 0: h != 0
/// ```
///
/// The path is relative to the calling crate's `CARGO_MANIFEST_DIR`. The
/// spec is validated, derived and emitted by the same code as
/// `polesynth generate`, and the expansion is the module it writes, wrapped
/// in `pub mod <spec name> { … }`. The spec file is tracked: editing it
/// rebuilds the calling crate.
///
/// **`GainError`.** A proc-macro crate cannot export types, so by default
/// the module defines its own `GainError` (the same type as
/// `polesynth_generated::GainError`: variants, `code`, `from_code`,
/// `Display`). To share one type, name it: `error = crate::roll_yaw::GainError`
/// for a second spec, or `error = ::polesynth_generated::GainError` in a
/// crate that also uses the checked-in functions.
///
/// **Inline form.** `gains! { name: pitch, parameters: [h], A: [[1, h], [0, 1]],
/// C: [[1, 0]], poles: { deadbeat: [0, 0], tunable: symbols[p1, p2] } }`
/// (also `synthesis: controller` with `B:`, `values: { h: "0.5" }`,
/// `error: path`): entries are Rust expressions or string literals in the
/// spec syntax. The input becomes the text of a TOML spec validated by the
/// same `Spec::from_str`; errors point at the offending token.
///
/// Errors of the spec (with its file, line and key), of the derivation
/// (e.g. an unobservable pair) and an unreadable file become
/// `compile_error!` at the string literal.
#[proc_macro]
pub fn gains(input: TokenStream) -> TokenStream {
    let input2 = proc_macro2::TokenStream::from(input.clone());
    if !is_file_form(&input2) {
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            inline::expand_inline(input2)
        }))
        .unwrap_or_else(|_| {
            Err(syn::Error::new(
                proc_macro2::Span::call_site(),
                "internal: the derivation panicked",
            ))
        });
        return result.unwrap_or_else(|e| e.to_compile_error()).into();
    }
    let args = parse_macro_input!(input as GainsArgs);
    let manifest_dir = match std::env::var_os("CARGO_MANIFEST_DIR") {
        Some(d) => std::path::PathBuf::from(d),
        None => {
            return syn::Error::new(args.spec.span(), "CARGO_MANIFEST_DIR is not set")
                .to_compile_error()
                .into()
        }
    };
    // The engine is not expected to panic, but a macro must never take the
    // compiler down with it: a panic becomes an error at the literal too.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        expand::expand_spec_file(&manifest_dir, &args.spec.value(), &args.options)
    }))
    .unwrap_or_else(|_| Err("internal: the derivation panicked".to_string()));
    match result {
        Ok(tokens) => tokens.into(),
        Err(msg) => syn::Error::new(args.spec.span(), msg)
            .to_compile_error()
            .into(),
    }
}

/// Whether the input starts `spec =` (the file form) rather than `key:`.
fn is_file_form(input: &proc_macro2::TokenStream) -> bool {
    let mut it = input.clone().into_iter();
    matches!(
        (it.next(), it.next()),
        (Some(proc_macro2::TokenTree::Ident(i)), Some(proc_macro2::TokenTree::Punct(p)))
            if i == "spec" && p.as_char() == '='
    ) || input.is_empty()
}

/// `spec = "path" [, error = path] [,]`
struct GainsArgs {
    spec: LitStr,
    options: expand::Options,
}

impl Parse for GainsArgs {
    fn parse(input: ParseStream) -> syn::Result<Self> {
        let mut spec = None;
        let mut options = expand::Options::default();
        while !input.is_empty() {
            let key: syn::Ident = input.parse()?;
            input.parse::<Token![=]>()?;
            match key.to_string().as_str() {
                "spec" if spec.is_none() => spec = Some(input.parse::<LitStr>()?),
                "error" if options.error.is_none() => options.error = Some(input.parse()?),
                "spec" | "error" => {
                    return Err(syn::Error::new(key.span(), format!("`{key}` given twice")))
                }
                _ => {
                    return Err(syn::Error::new(
                        key.span(),
                        format!(
                        "unknown argument `{key}`; expected `spec = \"path\"` or `error = path`"
                    ),
                    ))
                }
            }
            if input.is_empty() {
                break;
            }
            input.parse::<Token![,]>()?;
        }
        let spec = spec.ok_or_else(|| input.error("expected `spec = \"path/to/spec.toml\"`"))?;
        Ok(GainsArgs { spec, options })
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
