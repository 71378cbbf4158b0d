//! The Rust printer: one `no_std`, dependency-free module per spec, built
//! with `quote!`, checked by `syn` and formatted by `prettyplease`.
//!
//! The module lives in the `polesynth-generated` crate and returns
//! `crate::GainError`. Statements mirror the C printer one for one (same
//! operations, same order, same constants, same `|x|` helper), so the f64
//! results are bit-identical to the C ones.

use super::{function_doc, literal, provenance, Float, Function, Unit};
use crate::ir::{NodeId, Op, Program};
use proc_macro2::{Ident, Span, TokenStream};
use quote::{format_ident, quote};

fn ty_tokens(ty: Float) -> TokenStream {
    match ty {
        Float::F64 => quote!(f64),
        Float::F32 => quote!(f32),
    }
}

fn ident(s: &str) -> Ident {
    Ident::new(s, Span::call_site())
}

fn lit(q: &rug::Rational, ty: Float) -> Result<TokenStream, String> {
    let text = literal(&q.clone().abs(), ty).ok_or_else(|| format!("constant {q} overflows"))?;
    let suffix = match ty {
        Float::F64 => "f64",
        Float::F32 => "f32",
    };
    let l = syn::LitFloat::new(&format!("{text}_{suffix}"), Span::call_site());
    Ok(if *q < 0 { quote!((-#l)) } else { quote!(#l) })
}

fn operand(p: &Program, id: NodeId, ty: Float) -> Result<TokenStream, String> {
    Ok(match &p.nodes[id] {
        Op::Arg(i) => {
            let a = ident(&p.arguments[*i]);
            quote!(#a)
        }
        Op::Const(q) => lit(q, ty)?,
        _ => {
            let t = ident(p.temps[id].as_deref().unwrap_or("t"));
            quote!(#t)
        }
    })
}

fn statement(p: &Program, id: NodeId, ty: Float) -> Result<Option<TokenStream>, String> {
    let o = |x: NodeId| operand(p, x, ty);
    let abs = abs_name(ty);
    let rhs = match &p.nodes[id] {
        Op::Arg(_) | Op::Const(_) => return Ok(None),
        Op::Neg(a) => {
            let a = o(*a)?;
            quote!(-#a)
        }
        Op::Abs(a) => {
            let a = o(*a)?;
            quote!(#abs(#a))
        }
        Op::Add(a, b) => {
            let (a, b) = (o(*a)?, o(*b)?);
            quote!(#a + #b)
        }
        Op::Sub(a, b) => {
            let (a, b) = (o(*a)?, o(*b)?);
            quote!(#a - #b)
        }
        Op::Mul(a, b) => {
            let (a, b) = (o(*a)?, o(*b)?);
            quote!(#a * #b)
        }
        Op::Div(a, b) => {
            let (a, b) = (o(*a)?, o(*b)?);
            quote!(#a / #b)
        }
    };
    let t = ident(p.temps[id].as_deref().unwrap_or("t"));
    Ok(Some(quote!(let #t = #rhs;)))
}

fn abs_name(ty: Float) -> Ident {
    match ty {
        Float::F64 => ident("abs_f64"),
        Float::F32 => ident("abs_f32"),
    }
}

fn docs(lines: &[String]) -> TokenStream {
    let attrs = lines.iter().map(|l| {
        let l = format!(" {l}");
        quote!(#[doc = #l])
    });
    quote!(#(#attrs)*)
}

fn function(unit: &Unit, f: &Function, ty: Float) -> Result<TokenStream, String> {
    let p = &f.program;
    let t = ty_tokens(ty);
    let name = match ty {
        Float::F64 => format_ident!("{}", f.pole_set),
        Float::F32 => format_ident!("{}_f32", f.pole_set),
    };
    let args: Vec<Ident> = p.arguments.iter().map(|a| ident(a)).collect();
    let rows = proc_macro2::Literal::usize_unsuffixed(p.rows);
    let cols = proc_macro2::Literal::usize_unsuffixed(p.cols);
    let (nrows, ncols) = (p.rows, p.cols);
    let mut lines = function_doc(unit, f);
    if ty == Float::F32 {
        lines.insert(
            0,
            format!(
                "The f32 variant of [`{}`]: the same operations in single precision.",
                f.pole_set
            ),
        );
        lines.insert(1, String::new());
    }
    let doc = docs(&lines);
    let finite_check = if args.is_empty() {
        quote!()
    } else {
        quote! {
            if !(#(#args.is_finite())&&*) {
                return Err(GainError::NonFinite);
            }
        }
    };
    let mut pre = Vec::new();
    for id in 0..p.guard_prefix {
        pre.extend(statement(p, id, ty)?);
    }
    let tol = match ty {
        Float::F64 => lit(&rug::Rational::from((1, 1u64 << 40)), ty)?,
        Float::F32 => lit(&rug::Rational::from((1, 1u64 << 16)), ty)?,
    };
    let zero = lit(&rug::Rational::new(), ty)?;
    let mut guards = Vec::new();
    for g in &p.guards {
        let lhs = operand(p, g.magnitude, ty)?;
        let rhs = match g.scale {
            None => zero.clone(),
            Some(s) => {
                let s = operand(p, s, ty)?;
                quote!(#tol * #s)
            }
        };
        let index = proc_macro2::Literal::u16_unsuffixed(g.index as u16);
        guards.push(quote! {
            if !(#lhs > #rhs) {
                return Err(GainError::Condition(#index));
            }
        });
    }
    let mut post = Vec::new();
    for id in p.guard_prefix..p.nodes.len() {
        post.extend(statement(p, id, ty)?);
    }
    let computed: Vec<TokenStream> = p
        .outputs
        .iter()
        .filter(|&&o| p.nodes[o].is_operation())
        .map(|&o| operand(p, o, ty))
        .collect::<Result<_, _>>()?;
    let output_check = if computed.is_empty() {
        quote!()
    } else {
        quote! {
            if !(#(#computed.is_finite())&&*) {
                return Err(GainError::NonFinite);
            }
        }
    };
    let mut row_tokens = Vec::new();
    for r in 0..nrows {
        let entries: Vec<TokenStream> = (0..ncols)
            .map(|c| operand(p, p.outputs[r * ncols + c], ty))
            .collect::<Result<_, _>>()?;
        row_tokens.push(quote!([#(#entries),*]));
    }
    Ok(quote! {
        #doc
        pub fn #name(#(#args: #t),*) -> Result<[[#t; #cols]; #rows], GainError> {
            #finite_check
            #(#pre)*
            #(#guards)*
            #(#post)*
            #output_check
            Ok([#(#row_tokens),*])
        }
    })
}

/// The module text.
pub fn module(unit: &Unit) -> Result<String, String> {
    let head: Vec<TokenStream> = provenance(unit)
        .iter()
        .map(|l| {
            let l = format!(" {l}");
            quote!(#![doc = #l])
        })
        .collect();
    let uses_abs = unit
        .functions
        .iter()
        .any(|f| f.program.nodes.iter().any(|op| matches!(op, Op::Abs(_))));
    let helpers = if uses_abs {
        quote! {
            /// `|x|` exactly as the C helper computes it (no libm in `no_std`).
            fn abs_f64(x: f64) -> f64 {
                if x < 0.0 { -x } else { x }
            }
            /// `|x|` in single precision.
            fn abs_f32(x: f32) -> f32 {
                if x < 0.0 { -x } else { x }
            }
        }
    } else {
        quote!()
    };
    let mut fns = Vec::new();
    for f in &unit.functions {
        for ty in [Float::F64, Float::F32] {
            fns.push(function(unit, f, ty)?);
        }
    }
    let file = quote! {
        #(#head)*
        #![allow(non_snake_case, unused_parens)]
        #![allow(clippy::too_many_arguments, clippy::neg_cmp_op_on_partial_ord, clippy::approx_constant)]
        use crate::GainError;
        #helpers
        #(#fns)*
    };
    let parsed: syn::File =
        syn::parse2(file).map_err(|e| format!("internal: generated Rust does not parse: {e}"))?;
    Ok(prettyplease::unparse(&parsed))
}
