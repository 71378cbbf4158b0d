//! The Rust printer: one `no_std`, dependency-free module per spec, built
//! with `quote!`, checked by `syn` and formatted by `prettyplease`.
//!
//! The module lives in the `polesynth-generated` crate and returns
//! `crate::GainError`. Statements mirror the C printer one for one (same
//! operations, same order, same constants, same `|x|` helper), so the f64
//! results are bit-identical to the C ones.

use super::{function_doc, literal, provenance, step_doc, Float, Function, Unit};
use crate::ir::{NodeId, Op, Program, StepArgument, StepProgram};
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

fn operand(
    p: &Program,
    names: &[TokenStream],
    id: NodeId,
    ty: Float,
) -> Result<TokenStream, String> {
    Ok(match &p.nodes[id] {
        Op::Arg(i) => names[*i].clone(),
        Op::Const(q) => lit(q, ty)?,
        _ => {
            let t = ident(p.temps[id].as_deref().unwrap_or("t"));
            quote!(#t)
        }
    })
}

fn statement(
    p: &Program,
    names: &[TokenStream],
    id: NodeId,
    ty: Float,
) -> Result<Option<TokenStream>, String> {
    let o = |x: NodeId| operand(p, names, x, ty);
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

/// The checks and statements of a program: finiteness of `inputs`, the
/// guards, the formulas and the finiteness of the outputs; the caller
/// builds the result from the output operands.
fn checked_body(
    unit: &Unit,
    p: &Program,
    names: &[TokenStream],
    inputs: &[TokenStream],
    ty: Float,
) -> Result<(TokenStream, Vec<TokenStream>), String> {
    let finite_check = if inputs.is_empty() {
        quote!()
    } else {
        quote! {
            if !(#(#inputs.is_finite())&&*) {
                return Err(GainError::NonFinite);
            }
        }
    };
    let mut pre = Vec::new();
    for id in 0..p.guard_prefix {
        pre.extend(statement(p, names, id, ty)?);
    }
    let tol = lit(&unit.tolerance(ty), ty)?;
    let zero = lit(&rug::Rational::new(), ty)?;
    let mut guards = Vec::new();
    for g in &p.guards {
        let lhs = operand(p, names, g.magnitude, ty)?;
        let rhs = match g.scale {
            None => zero.clone(),
            Some(s) => {
                let s = operand(p, names, s, ty)?;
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
        post.extend(statement(p, names, id, ty)?);
    }
    let computed: Vec<TokenStream> = p
        .outputs
        .iter()
        .filter(|&&o| p.nodes[o].is_operation())
        .map(|&o| operand(p, names, o, ty))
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
    let outputs = p
        .outputs
        .iter()
        .map(|&o| operand(p, names, o, ty))
        .collect::<Result<_, _>>()?;
    Ok((
        quote! {
            #finite_check
            #(#pre)*
            #(#guards)*
            #(#post)*
            #output_check
        },
        outputs,
    ))
}

fn function(unit: &Unit, f: &Function, ty: Float) -> Result<TokenStream, String> {
    let p = &f.program;
    let t = ty_tokens(ty);
    let name = match ty {
        Float::F64 => format_ident!("{}", f.pole_set),
        Float::F32 => format_ident!("{}_f32", f.pole_set),
    };
    let args: Vec<Ident> = p.arguments.iter().map(|a| ident(a)).collect();
    let names: Vec<TokenStream> = args.iter().map(|a| quote!(#a)).collect();
    let rows = proc_macro2::Literal::usize_unsuffixed(p.rows);
    let cols = proc_macro2::Literal::usize_unsuffixed(p.cols);
    let ncols = p.cols;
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
    let (body, outputs) = checked_body(unit, p, &names, &names, ty)?;
    let row_tokens: Vec<TokenStream> = outputs
        .chunks(ncols.max(1))
        .map(|row| quote!([#(#row),*]))
        .collect();
    Ok(quote! {
        #doc
        pub fn #name(#(#args: #t),*) -> Result<[[#t; #cols]; #rows], GainError> {
            #body
            Ok([#(#row_tokens),*])
        }
    })
}

fn step_functions(unit: &Unit, s: &StepProgram, ty: Float) -> Result<TokenStream, String> {
    let p = &s.program;
    let t = ty_tokens(ty);
    let suffix = match ty {
        Float::F64 => "",
        Float::F32 => "_f32",
    };
    let name = format_ident!("step{suffix}");
    let params: Vec<Ident> = p.arguments[..s.parameters]
        .iter()
        .map(|a| ident(a))
        .collect();
    let names: Vec<TokenStream> = (0..p.arguments.len())
        .map(|i| match s.argument(i) {
            StepArgument::Parameter(k) => {
                let a = &params[k];
                quote!(#a)
            }
            StepArgument::Gain(r, c) => {
                let (r, c) = (
                    proc_macro2::Literal::usize_unsuffixed(r),
                    proc_macro2::Literal::usize_unsuffixed(c),
                );
                quote!(gain[#r][#c])
            }
            StepArgument::State(j) => {
                let j = proc_macro2::Literal::usize_unsuffixed(j);
                quote!(x[#j])
            }
            StepArgument::Measurement(k) => {
                let k = proc_macro2::Literal::usize_unsuffixed(k);
                quote!(y[#k])
            }
        })
        .collect();
    let (body, outputs) = checked_body(unit, p, &names, &names, ty)?;
    let n = proc_macro2::Literal::usize_unsuffixed(s.n);
    let m = proc_macro2::Literal::usize_unsuffixed(s.m);
    let mut lines = step_doc(unit, s);
    if ty == Float::F32 {
        lines.insert(0, "The f32 variant of [`step`].".to_string());
        lines.insert(1, String::new());
    }
    let doc = docs(&lines);
    let mut wrappers = Vec::new();
    for f in &unit.functions {
        let w = format_ident!("{}_step{suffix}", f.pole_set);
        let line = format!(
            " [`{name}`] under the name of pole set `{}`, whose gain [`{}{suffix}`] it takes.",
            f.pole_set, f.pole_set
        );
        wrappers.push(quote! {
            #[doc = #line]
            #[inline]
            pub fn #w(#(#params: #t,)* x: &[#t; #n], y: &[#t; #m], gain: &[[#t; #m]; #n]) -> Result<[#t; #n], GainError> {
                #name(#(#params,)* x, y, gain)
            }
        });
    }
    Ok(quote! {
        #doc
        pub fn #name(#(#params: #t,)* x: &[#t; #n], y: &[#t; #m], gain: &[[#t; #m]; #n]) -> Result<[#t; #n], GainError> {
            #body
            Ok([#(#outputs),*])
        }
        #(#wrappers)*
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
        .programs()
        .any(|p| p.nodes.iter().any(|op| matches!(op, Op::Abs(_))));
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
    if let Some(s) = &unit.step {
        for ty in [Float::F64, Float::F32] {
            fns.push(step_functions(unit, s, ty)?);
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
