//! The Rust printer: one `no_std`, dependency-free module per spec, built
//! with `quote!`, checked by `syn` and formatted by `prettyplease`.
//!
//! The module lives in the `polesynth-generated` crate and returns
//! `crate::GainError`. Statements mirror the C printer one for one (same
//! operations, same order, same constants, same `|x|` helper), so the f64
//! results are bit-identical to the C ones.

use super::ast::{
    Check, Code, Expr, FunctionAst, InputRole, Kind, Literal, Lowered, Stmt, Term, Value,
};
use super::{
    envelope_doc, function_doc, provenance, step_doc, step_envelope_doc, EmitError, Float,
    Function, Unit,
};
use crate::ir::StepProgram;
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

fn lit(l: &Literal, ty: Float) -> TokenStream {
    let suffix = match ty {
        Float::F64 => "f64",
        Float::F32 => "f32",
    };
    let t = syn::LitFloat::new(&format!("{}_{suffix}", l.magnitude), Span::call_site());
    if l.negative {
        quote!((-#t))
    } else {
        quote!(#t)
    }
}

/// A value as Rust tokens.
fn value(names: &[TokenStream], temps: &[Ident], v: &Value, ty: Float) -> TokenStream {
    match v {
        Value::Input(i) => names[*i].clone(),
        Value::Temp(t) => {
            let t = &temps[*t];
            quote!(#t)
        }
        Value::Const(l) => lit(l, ty),
    }
}

/// The Rust expression of each input of `ast`.
fn input_names(ast: &FunctionAst) -> Vec<TokenStream> {
    let usize_lit = proc_macro2::Literal::usize_unsuffixed;
    let m = ast.kind.gain_stride();
    ast.inputs
        .iter()
        .map(|i| match i.role {
            InputRole::Parameter => {
                let a = ident(&i.name);
                quote!(#a)
            }
            // Flat and row-major, as the C update takes it.
            InputRole::Gain { row, col } => {
                let k = usize_lit(row * m + col);
                quote!(gain[#k])
            }
            InputRole::State(j) => {
                let j = usize_lit(j);
                quote!(x[#j])
            }
            InputRole::Measurement(k) => {
                let k = usize_lit(k);
                quote!(y[#k])
            }
            InputRole::Input(l) => {
                let l = usize_lit(l);
                quote!(u[#l])
            }
        })
        .collect()
}

/// The statements of a function's body: its checks, definitions and, for
/// the success return, `Ok` of the written outputs (rows of `cols` for a
/// gain, a flat array for the update).
fn body(unit: &Unit, ast: &FunctionAst, factors: &[String]) -> TokenStream {
    let ty = ast.ty;
    let names = input_names(ast);
    let temps: Vec<Ident> = ast.temps.iter().map(|t| ident(t)).collect();
    let flags: Vec<Ident> = ast.flags.iter().map(|t| ident(t)).collect();
    // The unit's code table numbers the conditions for the whole unit.
    let error = |c: &Code| match c {
        Code::NonFinite => quote!(GainError::NonFiniteInput),
        Code::Overflow => quote!(GainError::Overflow),
        Code::Condition(i) => {
            let k = unit
                .codes
                .condition_index(&factors[*i])
                .expect("checked: the unit's table has every written condition");
            let k = proc_macro2::Literal::u16_unsuffixed(k as u16);
            quote!(GainError::Condition(#k))
        }
        Code::Inaccurate => quote!(GainError::Inaccurate),
        Code::OutsideEnvelope => quote!(GainError::OutsideEnvelope),
    };
    let v = |x: &Value| value(&names, &temps, x, ty);
    let abs = abs_name(ty);
    let mut outputs: Vec<TokenStream> = vec![quote!(); ast.kind.outputs()];
    let mut out = Vec::new();
    for s in &ast.body {
        out.push(match s {
            Stmt::Let { temp, expr, .. } => {
                let rhs = match expr {
                    Expr::Neg(a) => {
                        let a = v(a);
                        quote!(-#a)
                    }
                    Expr::Abs(a) => {
                        let a = v(a);
                        quote!(#abs(#a))
                    }
                    Expr::Add(a, b) => {
                        let (a, b) = (v(a), v(b));
                        quote!(#a + #b)
                    }
                    Expr::Sub(a, b) => {
                        let (a, b) = (v(a), v(b));
                        quote!(#a - #b)
                    }
                    Expr::Mul(a, b) => {
                        let (a, b) = (v(a), v(b));
                        quote!(#a * #b)
                    }
                    Expr::Div(a, b) => {
                        let (a, b) = (v(a), v(b));
                        quote!(#a / #b)
                    }
                    Expr::Select {
                        lhs,
                        op,
                        rhs,
                        then,
                        otherwise,
                    } => {
                        let (l, r, a, b) = (v(lhs), v(rhs), v(then), v(otherwise));
                        let op: TokenStream = op.symbol().parse().expect("an operator");
                        quote!(if #l #op #r { #a } else { #b })
                    }
                };
                let t = &temps[*temp];
                quote!(let #t = #rhs;)
            }
            Stmt::Flag { flag, checks, .. } => {
                // `&` on the comparisons' results, not `&&`: no
                // short-circuit, the same work on every path.
                let holds = checks.iter().map(|c| match c {
                    Check::Finite(x) => {
                        let x = v(x);
                        quote!(#x.is_finite())
                    }
                    Check::Compare { lhs, op, rhs } => {
                        let lhs = v(lhs);
                        let rhs = match rhs {
                            Term::Value(r) => v(r),
                            Term::Product(a, b) => {
                                let (a, b) = (v(a), v(b));
                                quote!((#a * #b))
                            }
                        };
                        let op: TokenStream = op.symbol().parse().expect("an operator");
                        quote!((#lhs #op #rhs))
                    }
                });
                let f = &flags[*flag];
                quote!(let #f = #(#holds)&*;)
            }
            Stmt::Branch { tests } => {
                let all = tests.iter().map(|(f, _)| &flags[*f]);
                let (last, first) = tests.split_last().expect("checked: a branch has tests");
                let first = first.iter().map(|(f, c)| {
                    let f = &flags[*f];
                    let e = error(c);
                    quote!(if !#f { #e } else)
                });
                let last = error(&last.1);
                let verdict = if tests.len() == 1 {
                    last
                } else {
                    quote!(#(#first)* { #last })
                };
                quote! {
                    if !(#(#all)&*) {
                        return Err(#verdict);
                    }
                }
            }
            Stmt::Write { output, value } => {
                outputs[*output] = v(value);
                continue;
            }
            Stmt::ReturnOk => match ast.kind {
                Kind::Gain { cols, .. } => {
                    let rows = outputs.chunks(cols.max(1)).map(|row| quote!([#(#row),*]));
                    quote!(Ok([#(#rows),*]))
                }
                Kind::Step { .. } | Kind::Law { .. } => quote!(Ok([#(#outputs),*])),
            },
        });
    }
    quote!(#(#out)*)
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

fn function(unit: &Unit, f: &Function, ty: Float) -> TokenStream {
    gain_function(
        unit,
        f,
        f.ast.get(ty),
        "",
        function_doc(unit, f),
        ty,
        quote!(),
    )
}

/// The fast path over the envelope of `f` in `ty` (`<set>_envelope`,
/// `<set>_envelope_f32`); empty without one.
fn envelope_function(unit: &Unit, f: &Function, ty: Float) -> TokenStream {
    let Some(fast) = &f.envelope else {
        return quote!();
    };
    // The box test is the C's `(lo <= x) & (x <= hi)`, comparisons joined
    // without short-circuit, not `RangeInclusive::contains` (`&&`).
    gain_function(
        unit,
        f,
        fast.ast.get(ty),
        "_envelope",
        envelope_doc(unit, f),
        ty,
        quote!(#[allow(clippy::manual_range_contains)]),
    )
}

/// A gain function `<set><suffix>` (`_f32` appended in single precision)
/// with the body of `ast`, its doc `lines` (the f32 variant points to the
/// f64 one) and `attrs`.
fn gain_function(
    unit: &Unit,
    f: &Function,
    ast: &FunctionAst,
    suffix: &str,
    mut lines: Vec<String>,
    ty: Float,
    attrs: TokenStream,
) -> TokenStream {
    let p = &f.program;
    let t = ty_tokens(ty);
    let name = match ty {
        Float::F64 => format_ident!("{}{suffix}", f.pole_set),
        Float::F32 => format_ident!("{}{suffix}_f32", f.pole_set),
    };
    let args: Vec<Ident> = ast.parameters().into_iter().map(ident).collect();
    let rows = proc_macro2::Literal::usize_unsuffixed(p.rows);
    let cols = proc_macro2::Literal::usize_unsuffixed(p.cols);
    if ty == Float::F32 && unit.precisions.contains(&Float::F64) {
        lines.insert(
            0,
            format!(
                "The f32 variant of [`{}{suffix}`]: the same operations in single precision.",
                f.pole_set
            ),
        );
        lines.insert(1, String::new());
    }
    let doc = docs(&lines);
    let factors: Vec<String> = p.guards.iter().map(|g| g.text.clone()).collect();
    let body = body(unit, ast, &factors);
    quote! {
        #doc
        #attrs
        pub fn #name(#(#args: #t),*) -> Result<[[#t; #cols]; #rows], GainError> {
            #body
        }
    }
}

/// `control_law` (and `control_law_f32`): u = K x̂.
fn law_function(
    unit: &Unit,
    s: &crate::ir::LawProgram,
    lowered: &Lowered,
    ty: Float,
) -> TokenStream {
    let ast = lowered.get(ty);
    let t = ty_tokens(ty);
    let name = match ty {
        Float::F64 => format_ident!("control_law"),
        Float::F32 => format_ident!("control_law_f32"),
    };
    let body = body(unit, ast, &[]);
    let n = proc_macro2::Literal::usize_unsuffixed(s.n);
    let p = proc_macro2::Literal::usize_unsuffixed(s.p);
    let pn = proc_macro2::Literal::usize_unsuffixed(s.p * s.n);
    let mut lines = super::law_doc(unit, s);
    if ty == Float::F32 && unit.precisions.contains(&Float::F64) {
        lines.insert(0, "The f32 variant of [`control_law`].".to_string());
        lines.insert(1, String::new());
    }
    let doc = docs(&lines);
    quote! {
        #doc
        pub fn #name(x: &[#t; #n], gain: &[#t; #pn]) -> Result<[#t; #p], GainError> {
            #body
        }
    }
}

fn step_functions(unit: &Unit, s: &StepProgram, lowered: &Lowered, ty: Float) -> TokenStream {
    let ast = lowered.get(ty);
    let t = ty_tokens(ty);
    let suffix = match ty {
        Float::F64 => "",
        Float::F32 => "_f32",
    };
    let name = format_ident!("step{suffix}");
    let params: Vec<Ident> = ast.parameters().into_iter().map(ident).collect();
    let factors: Vec<String> = s.program.guards.iter().map(|g| g.text.clone()).collect();
    let body = body(unit, ast, &factors);
    let n = proc_macro2::Literal::usize_unsuffixed(s.n);
    let m = proc_macro2::Literal::usize_unsuffixed(s.m);
    let nm = proc_macro2::Literal::usize_unsuffixed(s.n * s.m);
    let p = proc_macro2::Literal::usize_unsuffixed(s.p);
    // The known inputs, after the measurement, as in C (specs with `B`).
    let (u_param, u_arg) = if s.p > 0 {
        (quote!(u: &[#t; #p],), quote!(u,))
    } else {
        (quote!(), quote!())
    };
    let mut lines = step_doc(unit, s);
    if ty == Float::F32 && unit.precisions.contains(&Float::F64) {
        lines.insert(0, "The f32 variant of [`step`].".to_string());
        lines.insert(1, String::new());
    }
    let doc = docs(&lines);
    let mut wrappers = Vec::new();
    for f in unit.observer_functions() {
        let w = format_ident!("{}_step{suffix}", f.pole_set);
        // The gain it takes comes from the general function or, without
        // one ([emit] general = false), from the fast path.
        let gain = if unit.general {
            format!("{}{suffix}", f.pole_set)
        } else {
            format!("{}_envelope{suffix}", f.pole_set)
        };
        let line = format!(
            " [`{name}`] under the name of pole set `{}`, whose gain [`{gain}`] it takes.",
            f.pole_set
        );
        wrappers.push(quote! {
            #[doc = #line]
            #[inline]
            pub fn #w(#(#params: #t,)* x: &[#t; #n], y: &[#t; #m], #u_param gain: &[#t; #nm]) -> Result<[#t; #n], GainError> {
                #name(#(#params,)* x, y, #u_arg gain)
            }
        });
    }
    let fast = unit.step_envelope.as_ref().map(|fast| {
        let fast_name = format_ident!("step_envelope{suffix}");
        let ast = fast.ast.get(ty);
        let body = self::body(unit, ast, &factors);
        let mut lines = step_envelope_doc(unit, s, fast);
        if ty == Float::F32 && unit.precisions.contains(&Float::F64) {
            lines.insert(0, "The f32 variant of [`step_envelope`].".to_string());
            lines.insert(1, String::new());
        }
        let doc = docs(&lines);
        // The box test is the C's `(lo <= x) & (x <= hi)`, as in the
        // gains' fast paths.
        quote! {
            #doc
            #[allow(clippy::manual_range_contains)]
            pub fn #fast_name(#(#params: #t,)* x: &[#t; #n], y: &[#t; #m], #u_param gain: &[#t; #nm]) -> Result<[#t; #n], GainError> {
                #body
            }
        }
    });
    quote! {
        #doc
        pub fn #name(#(#params: #t,)* x: &[#t; #n], y: &[#t; #m], #u_param gain: &[#t; #nm]) -> Result<[#t; #n], GainError> {
            #body
        }
        #(#wrappers)*
        #fast
    }
}

/// The module text.
pub fn module(unit: &Unit) -> Result<String, EmitError> {
    let head: Vec<TokenStream> = provenance(unit)
        .iter()
        .map(|l| {
            let l = format!(" {l}");
            quote!(#![doc = #l])
        })
        .collect();
    let uses_abs = |ty: Float| unit.asts().any(|a| a.ty == ty && a.uses_abs());
    let abs64 = if uses_abs(Float::F64) {
        quote! {
            /// `|x|` exactly as the C helper computes it (no libm in `no_std`).
            fn abs_f64(x: f64) -> f64 {
                if x < 0.0 { -x } else { x }
            }
        }
    } else {
        quote!()
    };
    let abs32 = if uses_abs(Float::F32) {
        quote! {
            /// `|x|` in single precision.
            fn abs_f32(x: f32) -> f32 {
                if x < 0.0 { -x } else { x }
            }
        }
    } else {
        quote!()
    };
    let helpers = quote!(#abs64 #abs32);
    let mut fns = Vec::new();
    for f in &unit.functions {
        for &ty in unit.precisions.iter().filter(|_| unit.general) {
            fns.push(function(unit, f, ty));
        }
        for &ty in &unit.precisions {
            fns.push(envelope_function(unit, f, ty));
        }
    }
    if let (Some(s), Some(lowered)) = (&unit.step, &unit.step_ast) {
        for &ty in &unit.precisions {
            fns.push(step_functions(unit, s, lowered, ty));
        }
    }
    if let (Some(s), Some(lowered)) = (&unit.law, &unit.law_ast) {
        for &ty in &unit.precisions {
            fns.push(law_function(unit, s, lowered, ty));
        }
    }
    let file = quote! {
        #(#head)*
        #![allow(non_snake_case, unused_parens)]
        #![allow(clippy::too_many_arguments, clippy::neg_cmp_op_on_partial_ord, clippy::approx_constant, clippy::if_same_then_else)]
        use crate::GainError;
        #helpers
        #(#fns)*
    };
    let parsed: syn::File = syn::parse2(file).map_err(|e| EmitError::RustSyntax(e.to_string()))?;
    Ok(prettyplease::unparse(&parsed))
}

/// The crate root `src/lib.rs` that `generate` writes beside the modules:
/// `GainError` (with `Display` and
/// `core::error::Error`) and one `pub mod` per spec, so that the `src/`
/// directory of `generate --out DIR` compiles as a `no_std` crate by itself.
pub fn crate_root(modules: &[String]) -> String {
    let mut sorted: Vec<&String> = modules.iter().collect();
    sorted.sort();
    let list: String = sorted
        .iter()
        .map(|m| format!("#[rustfmt::skip]\npub mod {m};\n"))
        .collect();
    CRATE_ROOT.replace("{modules}", &list)
}

/// The text of [`crate_root`], `{modules}` standing for the module list.
const CRATE_ROOT: &str = r####"//! Gain functions emitted by `polesynth generate` from the specs it was given.
//!
//! This crate is checked in: reviewers see formula changes as diffs of its
//! sources. It is `no_std` and has no dependencies, so flight software can
//! vendor it as it is. Every generated function returns its gain or a
//! [`GainError`]; on error the caller's previous gain stays in force.
#![no_std]
#![forbid(unsafe_code)]

// Generated modules keep prettyplease's layout, byte for byte, so that
// `polesynth generate --check` and `cargo fmt --check` agree.
{modules}
/// Why a generated gain function refused its inputs.
///
/// The numeric codes are the negative return values of the C functions in
/// `generated/c/`, so Rust and C report failures identically; each unit's
/// header lists its codes with the action the caller should take.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GainError {
    /// An input was NaN or infinite.
    NonFiniteInput,
    /// Every input was finite, but a result (a gain entry or an updated
    /// state) overflowed to ±∞: it is not representable at these inputs.
    Overflow,
    /// Validity condition `index` of the unit (numbered from 0 in its
    /// header, the same number in every function that tests that factor)
    /// is too close to zero for the formula to hold.
    Condition(u16),
    /// The running error bound computed with the result does not prove
    /// the accuracy the function's documentation states (the inputs are
    /// too close to a cancellation, or intermediate values under- or
    /// overflow).
    Inaccurate,
    /// An input of a fast path over the envelope (`<set>_envelope`) lies
    /// outside the box its certificate covers, or is NaN.
    OutsideEnvelope,
}

impl GainError {
    /// The C return code: −1 for a non-finite input, −2 for an overflowed
    /// result, −(3 + index) for a condition (index ≤ 32763), −32767 for an
    /// unproved accuracy, −32768 for an input outside a fast path's box —
    /// every code fits a 16-bit `int`.
    pub const fn code(self) -> i32 {
        match self {
            GainError::NonFiniteInput => -1,
            GainError::Overflow => -2,
            GainError::Condition(i) => -3 - i as i32,
            GainError::Inaccurate => -32767,
            GainError::OutsideEnvelope => -32768,
        }
    }

    /// The error for a C return code, if it is one.
    pub const fn from_code(code: i32) -> Option<GainError> {
        match code {
            -1 => Some(GainError::NonFiniteInput),
            -2 => Some(GainError::Overflow),
            -32767 => Some(GainError::Inaccurate),
            -32768 => Some(GainError::OutsideEnvelope),
            c if c <= -3 && c >= -3 - 32763 => Some(GainError::Condition((-3 - c) as u16)),
            _ => None,
        }
    }
}

impl core::fmt::Display for GainError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            GainError::NonFiniteInput => f.write_str("an input is NaN or infinite"),
            GainError::Overflow => f.write_str("a result overflowed at finite inputs"),
            GainError::Condition(i) => write!(f, "validity condition {i} is too close to zero"),
            GainError::Inaccurate => {
                f.write_str("the error bound does not prove the stated accuracy")
            }
            GainError::OutsideEnvelope => {
                f.write_str("an input lies outside the certified envelope, or is NaN")
            }
        }
    }
}

/// So that `?` converts it into `Box<dyn Error>` (and any other error type
/// built on `core::error::Error`), with or without `std`.
impl core::error::Error for GainError {}

#[cfg(test)]
mod tests {
    use super::GainError;

    #[test]
    fn codes_are_negative_distinct_and_invertible() {
        let mut seen = [0i32; 66];
        let errors = [
            GainError::NonFiniteInput,
            GainError::Overflow,
            GainError::Inaccurate,
            GainError::OutsideEnvelope,
        ]
        .into_iter()
        .chain((0..62).map(GainError::Condition));
        for (k, e) in errors.enumerate() {
            let c = e.code();
            assert!(c < 0);
            assert!(!seen[..k].contains(&c));
            seen[k] = c;
            assert_eq!(GainError::from_code(c), Some(e));
        }
        assert_eq!(GainError::from_code(0), None);
        // The last condition code and the inaccurate code stay apart, and
        // every code fits a 16-bit int.
        assert_eq!(
            GainError::from_code(-32766),
            Some(GainError::Condition(32763))
        );
        assert_eq!(GainError::from_code(-32767), Some(GainError::Inaccurate));
        assert_eq!(
            GainError::from_code(-32768),
            Some(GainError::OutsideEnvelope)
        );
        assert_eq!(GainError::from_code(-32769), None);
        assert_eq!(GainError::from_code(1), None);
    }
}
"####;
